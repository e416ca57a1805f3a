"""Ray clipping to the region of interest, and the segmenting schemes that split a ray's extent.

:func:`clip_ray` intersects a ray with the region of interest (an axis-aligned box, or a ball
given as a :class:`Sphere`: the round cut of the SURFER galleries) and ``[0, tmax]``. A
*segmenting scheme* then splits the clipped extent ``[t_near, t_far]`` into segments, on each of
which the engine fits one polynomial.

Built-in schemes
----------------
``single``
    One segment, the whole extent (the paper's "single segment").
``uniform``
    Segments of ``method.segment_length`` object-space units, at most ``method.max_segments`` of
    them (the paper's unit-length multi-segment scheme, default 10). If the extent is longer than
    ``max_segments * segment_length``, the segments are stretched to ``extent / max_segments`` so
    that they still cover it. A last piece shorter than ``settings.SEGMENT_MERGE_FRACTION`` of a
    segment (float32 rounding of an extent that is an exact multiple) is merged into its
    predecessor.

Adding a scheme (the hook)
--------------------------
A scheme is a *planner* ``planner(extent, method) -> SegmentPlan`` registered under a name with
:func:`register` (the method option types of :mod:`mitsuba_algebraic.intersect.methods` validate
``segments`` against :func:`names`). ``extent`` is an :class:`Extent`: ``g`` (the
surface along the ray, ``g(t) = f(o + t d)``, usable for adaptive decisions), ``t_near``,
``t_far``, ``length_scale`` (object-space length per unit of ``t``, i.e. ``|d|``) and ``active``.
The returned :class:`SegmentPlan` holds ``count``, the per-lane number of segments (a Dr.Jit
UInt32), and ``bounds``, a callable ``bounds(i) -> (a, b)`` that the engine calls *inside* its
symbolic loop over segments with the UInt32 segment index ``i`` (``0 <= i < count``). Segments
must be visited in increasing ``t`` and tile ``[t_near, t_far]`` (segment ``i``'s end bit-identical
to segment ``i + 1``'s start); ``bounds`` may do any
Dr.Jit computation (it is traced once), e.g. evaluate ``g``, but must not loop over rays in
Python. The engine stops at the first segment with a root.
"""
from typing import Callable, NamedTuple

import drjit as dr

from .. import settings

__all__ = ["Extent", "SegmentPlan", "Sphere", "clip_ray", "names", "plan", "register"]


class Extent(NamedTuple):
    """A ray's clipped extent as seen by a planner (see the module docstring)."""

    g: Callable
    t_near: object
    t_far: object
    length_scale: object
    active: object


class Sphere(NamedTuple):
    """A spherical region of interest: ``|p - center| <= radius`` (object space)."""

    center: tuple
    radius: float


class SegmentPlan(NamedTuple):
    """A planner's result: per-lane segment ``count`` and ``bounds(i) -> (a, b)``."""

    count: object
    bounds: Callable


_PLANNERS = {}


def register(name: str, planner: Callable) -> None:
    """Register a segmenting scheme ``planner(extent, method) -> SegmentPlan`` under ``name``."""
    if not isinstance(name, str) or not callable(planner):
        raise TypeError("segments.register(): expected a str name and a callable planner")
    _PLANNERS[name] = planner


def names() -> tuple[str, ...]:
    """Names of the registered segmenting schemes."""
    return tuple(_PLANNERS)


def plan(name, extent, method):
    """Run the scheme ``name`` on ``extent``; ``ValueError`` (listing the schemes) if unknown."""
    if name not in _PLANNERS:
        raise ValueError(f"segments: unknown segmenting scheme {name!r}; accepted: {', '.join(names())}")
    return _PLANNERS[name](extent, method)


def clip_ray(o, d, tmax, bbox_min, bbox_max, active=True, sphere=None):
    """Clip the ray ``o + t d`` to the region of interest and to ``[0, tmax]``.

    Parameters
    ----------
    o, d : Array3f or 3-sequence of Dr.Jit Floats
        Origin and direction (``d`` need not be unit length).
    tmax : Float or float
        Largest ``t`` of interest (may be ``inf``).
    bbox_min, bbox_max : 3-sequences of float or None
        Box corners (``None`` with ``sphere``).
    active : Bool or bool
    sphere : Sphere, optional
        A ball as the region of interest instead of the box.

    Returns
    -------
    (t_near, t_far, valid)
        ``0 <= t_near <= t_far <= tmax`` where ``valid``; ``valid`` is false for inactive lanes,
        rays missing the region, ``d == 0`` and empty extents;
        ``t_far`` is finite where ``valid``.

    Notes
    -----
    Box: slab test (T. L. Kay and J. T. Kajiya, "Ray tracing complex scenes", SIGGRAPH 1986;
    A. Williams et al., "An efficient and robust ray-box intersection algorithm", JGT 10(1),
    2005). A direction component equal to zero is handled explicitly (the ray is inside that slab
    for all ``t`` or for none) instead of relying on ``0 * inf``.
    Sphere: the half chord from the ray's closest approach to the centre (E. Haines et al.,
    "Precision improvements for ray/sphere intersection", Ray Tracing Gems, 2019), which avoids
    the cancellation of the quadratic's discriminant for origins far from the ball.
    """
    if (sphere is None) == (bbox_min is None or bbox_max is None):
        raise ValueError("segments.clip_ray(): give exactly one region of interest: bbox_min and bbox_max, or sphere")
    Float = type(o[0] + d[0])
    if sphere is None:
        t_lo, t_hi = _clip_box(o, d, tmax, bbox_min, bbox_max, Float)
    else:
        t_lo, t_hi = _clip_sphere(o, d, tmax, sphere, Float)
    moving = (d[0] != 0.0) | (d[1] != 0.0) | (d[2] != 0.0)
    valid = active & moving & (t_lo <= t_hi) & dr.isfinite(t_hi)
    return t_lo, t_hi, valid


def _clip_box(o, d, tmax, bbox_min, bbox_max, Float):
    inf = float("inf")
    t_lo, t_hi = Float(0.0), Float(tmax)
    for k in range(3):
        # Python floats, or width-1 Dr.Jit values (a box that changes without recompiling).
        lo, hi = (v if dr.is_array_v(v) else float(v) for v in (bbox_min[k], bbox_max[k]))
        parallel = d[k] == 0.0
        inv = dr.rcp(dr.select(parallel, 1.0, d[k]))
        ta, tb = (lo - o[k]) * inv, (hi - o[k]) * inv
        inside = (o[k] >= lo) & (o[k] <= hi)
        near = dr.select(parallel, dr.select(inside, -inf, inf), dr.minimum(ta, tb))
        far = dr.select(parallel, dr.select(inside, inf, -inf), dr.maximum(ta, tb))
        t_lo, t_hi = dr.maximum(t_lo, near), dr.minimum(t_hi, far)
    return t_lo, t_hi


def _clip_sphere(o, d, tmax, sphere, Float):
    q = [o[k] - float(sphere.center[k]) for k in range(3)]
    dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    t_mid = -(q[0] * d[0] + q[1] * d[1] + q[2] * d[2]) / dd
    # Closest approach to the centre, then the half chord from the right triangle there.
    p = [dr.fma(t_mid, d[k], q[k]) for k in range(3)]
    h2 = float(sphere.radius) ** 2 - (p[0] * p[0] + p[1] * p[1] + p[2] * p[2])
    half = dr.sqrt(dr.maximum(h2, 0.0) / dd)
    # A miss (h2 < 0) and d == 0 (dd == 0: NaN) give an empty extent.
    miss = ~(h2 >= 0.0)
    t_lo = dr.select(miss, float("inf"), dr.maximum(Float(0.0), t_mid - half))
    t_hi = dr.select(miss, -float("inf"), dr.minimum(Float(tmax), t_mid + half))
    return t_lo, t_hi


def _single(extent, method):
    UInt32 = dr.uint32_array_t(type(extent.t_near))
    return SegmentPlan(UInt32(1), lambda i: (extent.t_near, extent.t_far))


def _uniform(extent, method):
    Float = type(extent.t_near)
    UInt32 = dr.uint32_array_t(Float)
    span = extent.t_far - extent.t_near
    # segment_length is in object-space units; convert to t (|d| may differ from 1).
    length = dr.maximum(method.segment_length / extent.length_scale, span / method.max_segments)
    pieces = dr.ceil(span / length - settings.SEGMENT_MERGE_FRACTION)
    count = UInt32(dr.clip(pieces, 1.0, float(method.max_segments)))

    def bounds(i):
        # The same expression for b of segment i and a of segment i + 1: bit-identical boundaries.
        a = dr.fma(Float(i), length, extent.t_near)
        b = dr.minimum(dr.fma(Float(i + 1), length, extent.t_near), extent.t_far)
        b = dr.select(i + 1 >= count, extent.t_far, b)
        return a, b

    return SegmentPlan(count, bounds)


register("single", _single)
register("uniform", _uniform)
