"""Ray/algebraic-surface intersection: :class:`Method` (validated options) and :func:`intersect`.

For a fitted basis, the ray's extent inside the region of interest is split into segments
(``segments``), on each segment ``f`` is sampled at the ``N + 1`` Chebyshev–Lobatto nodes and
fitted in the chosen basis (QR solve), and the fitted polynomial is marched in the
segment-local ``s`` with the step ``ds = step / (segment length)``; the loop over segments stops
at the first segment with a root (the paper's Section 2–3). ``basis="direct"`` marches ``f``
itself over the whole extent (the paper's reference). Steps and lengths are object-space
distances (``d`` need not be unit length).

Root finders are pluggable (:func:`register_root_finder`): a *segment* finder
``finder(basis, coeffs, ds, active, g_start) -> (s, found)`` works on one fitted segment in the
segment-local ``s`` in [0, 1] inside the engine's loop over segments (``basis`` is a
:class:`mitsuba_algebraic.basis.Basis`; ``basis.to_bernstein`` gives Bernstein coefficients;
``g_start`` is the value to take at ``s = 0``: the previous segment's polynomial at its end, so no
sign change is lost between two fits), ``march`` is one; a *ray* finder
``finder(surface, method, o, d, t_near, t_far, active) -> (t, hit)`` gets the clipped extent and
does its own segmenting (e.g. adaptive refits), and may bring extra ``segments`` names that only
it understands. List new names in ``settings.ROOT_FINDERS``.
"""
import math
import numbers
from dataclasses import dataclass
from typing import Callable, NamedTuple, Optional

import drjit as dr

from . import basis as basis_module
from . import bounds
from . import march
from . import segments
from . import settings


def _march_segment(basis, coeffs, ds, active, g_start):
    return march.march_first_root(lambda s: basis.evaluate(coeffs, s), 0.0, 1.0, ds, active, g_start)


class _RootFinder(NamedTuple):
    segment: Optional[Callable]
    ray: Optional[Callable]
    segment_modes: tuple
    bases: tuple = ()


_ROOT_FINDERS = {"march": _RootFinder(_march_segment, None, ())}


def register_root_finder(name, *, segment=None, ray=None, segment_modes=(), bases=()):
    """Register a root finder under ``name`` (see the module docstring).

    Parameters
    ----------
    name : str
    segment : callable, optional
        ``segment(basis, coeffs, ds, active, g_start) -> (s, found)``, run on each fitted
        segment of any registered segmenting scheme.
    ray : callable, optional
        ``ray(surface, method, o, d, t_near, t_far, active) -> (t, hit)``, run once per ray on the
        clipped extent; exactly one of ``segment`` and ``ray`` must be given.
    segment_modes : tuple of str
        ``segments`` values accepted only with this (ray) finder, e.g. ``("adaptive",)``.
    bases : tuple of str
        The only ``basis`` values this finder accepts (default: all), e.g. ``("bernstein",)``.
    """
    if not isinstance(name, str) or (segment is None) == (ray is None):
        raise TypeError("intersect.register_root_finder(): expected a str name and exactly one of segment=, ray=")
    if segment_modes and ray is None:
        raise ValueError("intersect.register_root_finder(): segment_modes need a ray finder")
    _ROOT_FINDERS[name] = _RootFinder(segment, ray, tuple(segment_modes), tuple(bases))


def _check_positive_real(name, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"Method: {name} must be a positive finite number, got {type(value).__name__}")
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"Method: {name} must be a positive finite number, got {value!r}")


def _check_choice(name, value, accepted):
    if not isinstance(value, str):
        raise TypeError(f"Method: {name} must be a str, one of {', '.join(accepted)}; got {type(value).__name__}")
    if value not in accepted:
        raise ValueError(f"Method: unknown {name} {value!r}; accepted: {', '.join(accepted)}")


@dataclass(frozen=True)
class Method:
    """How rays are intersected with an algebraic surface.

    Parameters
    ----------
    basis : str
        ``monomial``, ``bernstein``, ``lagrange``, ``chebyshev`` (fit per segment) or ``direct``
        (march f itself; ``segments`` is then irrelevant).
    segments : str
        Segmenting scheme, one of :func:`mitsuba_algebraic.segments.names` (``single``,
        ``uniform``, ...), or ``adaptive`` with ``root_finder="isolate"``.
    segment_length : float
        Object-space length of a ``uniform`` segment (> 0).
    max_segments : int
        Most segments per ray for ``uniform`` (>= 1); longer extents stretch the segments.
    step : float
        March step, object-space length (> 0); the paper's 0.005.
    root_finder : str
        ``march`` (the paper's), ``isolate`` (certified first-root isolation,
        :mod:`mitsuba_algebraic.isolate`; needs ``basis="bernstein"``), or a finder registered
        with :func:`register_root_finder` (validated first: it may accept extra ``segments``
        values or restrict ``basis``).

    Raises
    ------
    ValueError
        Unknown choice or out-of-range number; the message names the parameter and what is accepted.
    TypeError
        Wrong type (e.g. a string for ``step``, a float for ``max_segments``).
    """

    basis: str = "chebyshev"
    segments: str = "uniform"
    segment_length: float = settings.DEFAULT_SEGMENT_LENGTH
    max_segments: int = settings.DEFAULT_MAX_SEGMENTS
    step: float = settings.DEFAULT_STEP
    root_finder: str = "march"

    def __post_init__(self):
        _check_choice("basis", self.basis, settings.BASIS_CHOICES)
        _check_choice("root_finder", self.root_finder, tuple(_ROOT_FINDERS))
        _check_choice("segments", self.segments, segments.names() + _ROOT_FINDERS[self.root_finder].segment_modes)
        only = _ROOT_FINDERS[self.root_finder].bases
        if only and self.basis not in only:
            raise ValueError(f"Method: root_finder={self.root_finder!r} needs basis in {', '.join(only)}; "
                             f"got basis={self.basis!r}")
        _check_positive_real("segment_length", self.segment_length)
        if isinstance(self.max_segments, bool) or not isinstance(self.max_segments, numbers.Integral):
            raise TypeError(f"Method: max_segments must be an int >= 1, got {type(self.max_segments).__name__}")
        if self.max_segments < 1:
            raise ValueError(f"Method: max_segments must be an int >= 1, got {self.max_segments}")
        _check_positive_real("step", self.step)
        # Canonical Python types (numpy scalars are accepted), so equal Methods compare equal.
        object.__setattr__(self, "segment_length", float(self.segment_length))
        object.__setattr__(self, "max_segments", int(self.max_segments))
        object.__setattr__(self, "step", float(self.step))
        if self.basis == "direct" and self.root_finder != "march":
            raise ValueError(f"Method: basis='direct' marches f itself and needs root_finder='march', "
                             f"got root_finder={self.root_finder!r}")


def intersect(surface, method, o, d, tmax, bbox_min, bbox_max, active=True):
    """Smallest ``t`` in ``[t_near, min(t_far, tmax)]`` with ``f(o + t d) = 0``.

    Parameters
    ----------
    surface : Surface
        Provides ``.degree`` and ``.along_ray(o, d)`` (``g(t) = f(o + t d)`` on Dr.Jit Floats).
    method : Method
    o, d : Array3f
        Object-space ray origin and direction (``d`` need not be unit length).
    tmax : Float or float
    bbox_min, bbox_max : 3-sequences of float
        Region of interest (axis-aligned box); rays are clipped to the part of it where the
        surface can be (:func:`mitsuba_algebraic.bounds.tight_box`).
    active : Bool or bool

    Returns
    -------
    (t, hit)
        ``t`` (Float, ``inf`` on a miss) and ``hit`` (Bool).

    Notes
    -----
    Works inside Dr.Jit symbolic loops (all loops here are ``dr.while_loop``; Python loops run
    only over polynomial coefficients, at trace time).
    """
    if not isinstance(method, Method):
        raise TypeError(f"intersect(): method must be an intersect.Method, got {type(method).__name__}")
    # Clip to where the surface can be (cached per surface and box): accuracy and cost then do not
    # depend on how generous the user's box is.
    bbox_min, bbox_max = bounds.tight_box(surface, bbox_min, bbox_max)
    if method.basis == "direct" or method.root_finder == "march":
        march.check_step(method.step, bbox_min, bbox_max)
    t_near, t_far, valid = segments.clip_ray(o, d, tmax, bbox_min, bbox_max, active)
    Float = type(t_near)
    g = surface.along_ray(o, d)
    length_scale = dr.norm(d)
    if method.basis == "direct":
        return march.march_first_root(g, t_near, t_far, method.step / length_scale, valid)

    finder = _ROOT_FINDERS[method.root_finder]
    if finder.ray is not None:
        return finder.ray(surface, method, o, d, t_near, t_far, valid)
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
        s, found = finder.segment(fit_basis, coeffs, method.step / (h * length_scale),
                                  seg_cond(i, t, hit, g_end), g_start)
        t = dr.select(found, dr.fma(s, h, a), t)
        return i + 1, t, hit | found, fit_basis.evaluate(coeffs, Float(1.0))

    _, t, hit, _ = dr.while_loop(
        state=(UInt32(0), dr.full(Float, float("inf"), dr.width(t_near)), dr.mask_t(Float)(False), Float(0.0)),
        cond=seg_cond, body=seg_body, labels=("i", "t", "hit", "g_end"), label="segments")
    return t, hit
