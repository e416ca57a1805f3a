"""Ray/algebraic-surface intersection: :func:`intersect`.

The ray is clipped to the region of interest (:func:`mitsuba_algebraic.intersect.segments.clip_ray`: a box
or a sphere), then the method (an option type of :mod:`mitsuba_algebraic.intersect.methods`) finds the
first root. A *ray* method (:class:`~mitsuba_algebraic.intersect.methods.Isolate`,
:class:`~mitsuba_algebraic.intersect.methods.Direct`) gets the clipped extent and does its own segmenting.
For a *segment* method (:class:`~mitsuba_algebraic.intersect.methods.March`) the extent is split into
segments (``segments``), on each segment ``f`` is sampled at the ``N + 1`` Chebyshev–Lobatto
nodes and fitted in the chosen basis (QR solve), and the method's ``segment_root`` (the march,
step ``ds = step / (segment length)``) runs in the segment-local ``s``; the loop over segments
stops at the first segment with a root (the paper's Section 2–3). Steps and lengths are
object-space distances (``d`` need not be unit length).
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import drjit as dr

from .. import bases as basis_module
from ..surfaces.polynomial import Surface
from . import bounds, march, methods, segments


def intersect(surface: Surface, method: methods.Method, o: Any, d: Any, tmax: Any,
              bbox_min: Sequence[float] | None, bbox_max: Sequence[float] | None, active: Any = True,
              sphere: segments.Sphere | None = None) -> tuple[Any, Any]:
    """Smallest ``t`` in ``[t_near, min(t_far, tmax)]`` with ``f(o + t d) = 0``.

    Parameters
    ----------
    surface : Surface
        Provides ``.degree`` and ``.along_ray(o, d)`` (``g(t) = f(o + t d)`` on Dr.Jit Floats).
    method : methods.Method
        An option type of :mod:`mitsuba_algebraic.intersect.methods` (e.g. ``methods.Isolate()``).
    o, d : Array3f
        Object-space ray origin and direction (``d`` need not be unit length).
    tmax : Float or float
    bbox_min, bbox_max : 3-sequences of float or None
        Region of interest, an axis-aligned box (``None`` with ``sphere``). Rays are also clipped
        to the part of the region's box where the surface can be
        (:func:`mitsuba_algebraic.intersect.bounds.tight_box`).
    active : Bool or bool
    sphere : segments.Sphere, optional
        Region of interest, a ball (instead of the box).

    Returns
    -------
    (t, hit)
        ``t`` (Float, ``inf`` on a miss) and ``hit`` (Bool).

    Notes
    -----
    Works inside Dr.Jit symbolic loops (all loops here are ``dr.while_loop``; Python loops run
    only over polynomial coefficients, at trace time).
    """
    if not isinstance(method, methods.Method):
        raise TypeError(f"intersect(): method must be a methods.Method option type, got {type(method).__name__}")
    # Clip to where the surface can be (cached per surface and box): accuracy and cost then do not
    # depend on how generous the user's region is.
    if sphere is not None:
        c, r = sphere.center, sphere.radius
        bbox_min, bbox_max = [x - r for x in c], [x + r for x in c]
    tight_min, tight_max = bounds.tight_box(surface, bbox_min, bbox_max)
    if hasattr(method, "step"):
        march.check_step(method.step, tight_min, tight_max)
    if surface.variable_coefficients:
        # The tight box follows parameter values: keep it out of the traced code as literals.
        Float = dr.value_t(type(o))
        tight_min, tight_max = ([dr.opaque(Float, v) for v in corner] for corner in (tight_min, tight_max))
    t_near, t_far, valid = segments.clip_ray(o, d, tmax, tight_min, tight_max, active)
    if sphere is not None:
        ball_near, ball_far, ball_valid = segments.clip_ray(o, d, tmax, None, None, active, sphere=sphere)
        t_near, t_far = dr.maximum(t_near, ball_near), dr.minimum(t_far, ball_far)
        valid &= ball_valid & (t_near <= t_far)
    if method.segment_root is None:
        return method.ray_root(surface, o, d, t_near, t_far, valid)
    Float = type(t_near)
    g = surface.along_ray(o, d)
    length_scale = dr.norm(d)
    fit_basis = basis_module.get(method.basis, surface.degree)
    nodes = [float(x) for x in fit_basis.nodes()]
    plan = segments.plan(method.segments, segments.Extent(g, t_near, t_far, length_scale, valid), method)
    UInt32 = dr.uint32_array_t(Float)

    def seg_cond(i, t, hit, g_end):
        return valid & ~hit & (i < plan.count)

    def seg_body(i, t, hit, g_end):
        a, b = plan.bounds(i)
        h = b - a
        # The end nodes are sampled exactly at a and b (shared bit-identically with neighbours).
        coeffs = fit_basis.fit([g(a) if x == 0.0 else g(b) if x == 1.0 else g(dr.fma(x, h, a)) for x in nodes])
        # March continuously across segments: start from the previous fit's value at its end.
        g_start = dr.select(i == 0, fit_basis.evaluate(coeffs, Float(0.0)), g_end)
        s, found = method.segment_root(fit_basis, coeffs, method.step / (h * length_scale),
                                       seg_cond(i, t, hit, g_end), g_start)
        t = dr.select(found, dr.fma(s, h, a), t)
        return i + 1, t, hit | found, fit_basis.evaluate(coeffs, Float(1.0))

    _, t, hit, _ = dr.while_loop(
        state=(UInt32(0), dr.full(Float, float("inf"), dr.width(t_near)), dr.mask_t(Float)(False), Float(0.0)),
        cond=seg_cond, body=seg_body, labels=("i", "t", "hit", "g_end"), label="segments")
    return t, hit
