"""Ray marching for the first root of a univariate function, with in-step refinement.

:func:`march_first_root` steps ``g`` from ``t0`` to ``t1`` with a fixed step (the paper's
root finder, Section 3), stops at the first sign change and then refines the root inside that
step with ``settings.REFINE_ITERATIONS`` Illinois iterations, so the result is not quantised to
the step. The engine uses it both on a fitted polynomial (in the segment-local ``s``, step
``ds``) and, for ``basis="direct"``, on ``f`` itself along the ray.

Known limitation (inherent to marching with a fixed step): two roots closer than one step,
e.g. a ray grazing the surface, produce no sign change and are missed.

Termination: the march counts its steps with an exact integer (``UInt32``) against a step count
fixed before the loop, at most ``settings.MARCH_MAX_STEPS``; a step too small for that bound over
``[t0, t1]`` is widened to ``(t1 - t0) / MARCH_MAX_STEPS``, so every lane stops after at most that
many steps whatever ``step`` and the extent are (a float32 position ``t += step`` stalls once the
step is below its ulp). :func:`check_step` refuses such a step up front for a region of interest,
so that the engine never widens a user's step silently.
"""
import math
import numbers

import drjit as dr

from .. import settings


def _float_type(*args):
    for a in args:
        if dr.is_array_v(a):
            if dr.type_v(a) == dr.VarType.Float64:
                return dr.float64_array_t(type(a))
            return dr.float32_array_t(type(a))
    raise TypeError("march_first_root(): t0, t1, step or active must be a Dr.Jit array "
                    "(to fix the backend and precision)")


def min_step(bbox_min, bbox_max):
    """Smallest march step (object space) accepted for the box ``[bbox_min, bbox_max]``.

    A ray's extent in the box is at most its diagonal ``D``; marching it with ``step`` takes
    ``D / step`` steps, which must not exceed ``settings.MARCH_MAX_STEPS``.
    """
    diagonal = math.sqrt(sum((float(b) - float(a)) ** 2 for a, b in zip(bbox_min, bbox_max)))
    return diagonal / settings.MARCH_MAX_STEPS


def check_step(step, bbox_min, bbox_max, name="step"):
    """Raise ``ValueError`` (naming ``name`` and the smallest accepted value) if ``step`` would need
    more than ``settings.MARCH_MAX_STEPS`` march steps across the box ``[bbox_min, bbox_max]``.

    Parameters
    ----------
    step : float
        March step in object-space units (already checked to be a positive finite number).
    bbox_min, bbox_max : 3-sequences of float
        Region of interest (object space).
    name : str
        Parameter name used in the message.
    """
    if isinstance(step, bool) or not isinstance(step, numbers.Real):
        raise TypeError(f"{name} must be a positive finite number, got {type(step).__name__}")
    smallest = min_step(bbox_min, bbox_max)
    if not (math.isfinite(step) and step >= smallest):
        raise ValueError(
            f"{name}={step!r} is too small for the region of interest [{tuple(bbox_min)}, {tuple(bbox_max)}]: "
            f"a ray across it would take more than settings.MARCH_MAX_STEPS = {settings.MARCH_MAX_STEPS} march "
            f"steps; the smallest accepted {name} for this box is {smallest:.6g}")


def march_first_root(g, t0, t1, step, active=True, g_t0=None):
    """First root of ``g`` in ``[t0, t1]`` by fixed-step marching plus Illinois refinement.

    Parameters
    ----------
    g : callable
        ``Float -> Float``, traced inside Dr.Jit symbolic loops (must be pure).
    t0, t1 : Float or float
        Interval (per lane); nothing is found where ``t1 < t0``.
    step : Float or float
        March step (per lane), ``> 0``; the last, partial step ends exactly at ``t1``. Widened to
        ``(t1 - t0) / settings.MARCH_MAX_STEPS`` where it is smaller (see the module docstring).
    active : Bool or bool
    g_t0 : Float, optional
        Value to use for ``g(t0)`` instead of evaluating it. The engine passes the previous
        segment's polynomial at its end, so that a sign change across a segment boundary (where
        two fits differ by round-off) is not lost.

    Returns
    -------
    (t, found)
        ``t`` (``inf`` where not found) and ``found`` (Bool).

    Notes
    -----
    A step ``[t_a, t_b]`` brackets a root when the signs of ``g(t_a)`` and ``g(t_b)`` differ or
    ``g(t_b) == 0`` exactly (signs, not the product, are compared so that tiny values cannot
    underflow to a false zero). ``g(t0) == 0`` exactly is a root at ``t0``. The sample points are
    ``t0 + k step`` from an integer counter ``k < n``, ``n = ceil((t1 - t0) / step)`` (no drift from
repeated addition, and no stall: ``k`` is exact where a float32 counter stops at 2^24). Refinement: the
    Illinois variant of regula falsi (M. Dowell and P. Jarratt, "A modified regula falsi method
    for computing the root of an equation", BIT 11, 1971), which keeps the bracket and converges
    superlinearly; the loop stops early on an exact zero.
    """
    Float = _float_type(t0, t1, step, active)
    Bool = dr.mask_t(Float)
    UInt32 = dr.uint32_array_t(Float)
    t0, t1 = Float(t0), Float(t1)
    active = Bool(active)
    span = dr.maximum(t1 - t0, 0.0)
    # Bound the step count (termination whatever step is; NaN/denormal steps are widened too).
    step = dr.maximum(Float(step), span * (1.0 / settings.MARCH_MAX_STEPS))
    count = UInt32(dr.clip(dr.ceil(span / step), 1.0, float(settings.MARCH_MAX_STEPS)))

    def crossed(ga, gb):
        return ((ga < 0.0) != (gb < 0.0)) | (gb == 0.0)

    def sample(k):
        return dr.select(k >= count, t1, dr.minimum(dr.fma(Float(k), step, t0), t1))

    # Minimal state (the loop masks every state variable per step): the sample positions are
    # recomputed from the counter k after the loop, bit-identically.
    def march_cond(k, ga, gb, run):
        return run

    def march_body(k, ga, gb, run):
        k = k + 1
        ga, gb = gb, g(sample(k))
        return k, ga, gb, ~crossed(ga, gb) & (k < count)

    g0 = g(t0) if g_t0 is None else Float(g_t0)
    k, ga, gb, _ = dr.while_loop(
        state=(UInt32(0), g0, Float(g0), active & (g0 != 0.0) & (t0 < t1)),
        cond=march_cond, body=march_body, labels=("k", "ga", "gb", "run"), label="march")
    found = active & crossed(ga, gb)  # also true for g(t0) == 0 (then ga == gb == 0, k == 0)
    ta = dr.select(k == 0, t0, sample(dr.maximum(k, 1) - 1))
    tb = sample(k)

    # Illinois on the bracket with end points (a, fa) and (b, fb); b is the latest iterate.
    def refine_cond(it, a, fa, b, fb):
        return found & (fb != 0.0) & (it < settings.REFINE_ITERATIONS)

    def refine_body(it, a, fa, b, fb):
        c = b - fb * (b - a) / (fb - fa)
        # Rounding can put c a hair outside the bracket; clamp it back.
        c = dr.clip(c, dr.minimum(a, b), dr.maximum(a, b))
        fc = g(c)
        flip = (fc < 0.0) != (fb < 0.0)
        a, fa = dr.select(flip, b, a), dr.select(flip, fb, fa * 0.5)
        return it + 1, a, fa, c, fc

    _, _, _, t, _ = dr.while_loop(
        state=(UInt32(0), ta, ga, tb, gb),
        cond=refine_cond, body=refine_body,
        labels=("it", "a", "fa", "b", "fb"), label="march_refine")
    return dr.select(found, t, float("inf")), found
