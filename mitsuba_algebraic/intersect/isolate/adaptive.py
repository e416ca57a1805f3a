"""The isolator along a ray: segments, refits and float64 escalation (:func:`first_hit`).

See :mod:`mitsuba_algebraic.intersect.isolate` ("Adaptive segments") for the rule; here the loop over
segments (one ``dr.while_loop`` with a named state, :class:`_SegmentState`) samples f
(:mod:`.error_bounds`), fits (:mod:`.fit`) and searches (:mod:`.search`) each segment.
"""
import dataclasses
import functools
import types
from typing import NamedTuple

import drjit as dr

from ... import numerics as polyutils
from ... import settings
from ...surfaces.polynomial import Surface
from .. import segments
from .error_bounds import (
    ERROR_BOUNDS,
    MARGIN,
    U,
    max_abs,
    sample,
    sample_relative_segment,
    segment_error,
    unit_roundoff,
)
from .fit import certified_fit
from .search import Status, isolate_dfs, node_bounds, refine

__all__ = ["PRECISIONS", "Counted", "WorkStats", "first_hit", "first_hit_counted"]

#: Planner options used when :func:`first_hit` gets no ``method``.
_DEFAULT_PLAN_OPTIONS = types.SimpleNamespace(segment_length=settings.DEFAULT_SEGMENT_LENGTH,
                                              max_segments=settings.DEFAULT_MAX_SEGMENTS)

#: Accepted ``precision`` values (see ``settings.ISOLATE_SAMPLE_PRECISION``).
PRECISIONS = ("float64", "float32")


@dataclasses.dataclass
class WorkStats:
    """Per-lane UInt32 work counters of :func:`first_hit_counted`.

    ``fits``: fitted segments; ``f_evals``: samples of f (``N + 1`` per fit; the error bound
    costs one more evaluation per fit with ``relative``, four per sample with ``sample``, four
    per fit with ``segment``); ``splits``: de Casteljau subdivisions (one per search step);
    ``bern_evals``: de Casteljau evaluations while refining.
    """

    fits: object
    f_evals: object
    splits: object
    bern_evals: object


class Counted(NamedTuple):
    """Result of :func:`first_hit_counted`: :func:`first_hit`'s ``(t, hit)`` and the work done."""

    t: object
    hit: object
    stats: WorkStats


@dataclasses.dataclass
class _SegmentState:
    """Loop state of the segment loop: the current segment and what the search recorded.

    ``i``: the plan's segment; ``lo_t``/``hi_t``: the current (sub-)segment; ``level``: its refit
    level; ``run``: lanes still searching; ``precise``: sampling in float64; ``fits``: fits so
    far; ``rec_*``: the segment, node, status and coefficients of the answer; ``splits``: search
    steps (counted only by :func:`first_hit_counted`).
    """

    i: object
    lo_t: object
    hi_t: object
    level: object
    run: object
    precise: object
    fits: object
    rec_t0: object
    rec_span: object
    rec_level: object
    rec_k: object
    rec_status: object
    rec_node: list
    splits: object = None


def first_hit(surface: Surface, o, d, t_near, t_far, active, segments_mode: str = "adaptive", method=None,
              max_level: "int | None" = None, max_depth: "int | None" = None, error_bound: "str | None" = None,
              precision: "str | None" = None):
    """Smallest certified root of ``f(o + t d)`` in ``[t_near, t_far]``.

    Parameters
    ----------
    surface : Surface
    o, d : Array3f
    t_near, t_far : Float
        Clipped extent (:func:`segments.clip_ray`).
    active : Bool
    segments_mode : str
        ``adaptive`` (refit on sub-segments where a certificate fails, see
        :mod:`mitsuba_algebraic.intersect.isolate`) or a registered planner (``single``, ``uniform``: fixed
        segments, no refits).
    method : methods.Isolate or None
        Supplies ``segment_length`` / ``max_segments`` to planners (default: the settings').
    max_level, max_depth : int or None
        Deepest refit level (``settings.ADAPTIVE_MAX_LEVEL``; 0 unless adaptive) and subdivision
        depth (``settings.ISOLATE_MAX_DEPTH``).
    error_bound : str or None
        ``relative`` (:func:`sample_relative`), ``sample`` (:func:`sample`) or ``segment``
        (:func:`segment_error`); default ``settings.ISOLATE_ERROR_BOUND``. ``ValueError`` for
        anything else. It bounds float32 samples; float64 samples use :func:`sample_relative`
        with ``wide=True`` for ``relative`` and :func:`sample` in float64 otherwise.
    precision : str or None
        Precision of the samples of f (``settings.ISOLATE_SAMPLE_PRECISION``): ``float64`` (every
        segment sampled and fitted in float64, see :mod:`mitsuba_algebraic.intersect.isolate`) or
        ``float32`` (float32 samples, escalating to float64 where a certificate fails).
        ``ValueError`` for anything else.

    Returns
    -------
    (t, hit) : (Float, Bool)
        ``t`` (``inf`` on a miss) and ``hit``; possible roots (see
        :mod:`mitsuba_algebraic.intersect.isolate`) count as hits.
    """
    out = _first_hit(surface, o, d, t_near, t_far, active, segments_mode, method, max_level, max_depth,
                     error_bound, precision, count=False)
    return out.t, out.hit


def first_hit_counted(surface: Surface, o, d, t_near, t_far, active, segments_mode: str = "adaptive", method=None,
                      max_level: "int | None" = None, max_depth: "int | None" = None,
                      error_bound: "str | None" = None, precision: "str | None" = None) -> Counted:
    """:func:`first_hit` (same parameters) that also counts the work per lane (:class:`WorkStats`)."""
    return _first_hit(surface, o, d, t_near, t_far, active, segments_mode, method, max_level, max_depth,
                      error_bound, precision, count=True)


def _first_hit(surface, o, d, t_near, t_far, active, segments_mode, method, max_level, max_depth, error_bound,
               precision, count):
    Float = type(t_near)
    UInt32 = dr.uint32_array_t(Float)
    Bool = dr.mask_t(Float)
    Wide = dr.float64_array_t(Float)
    n = surface.degree
    adaptive = segments_mode == "adaptive"
    if max_level is None:
        max_level = settings.ADAPTIVE_MAX_LEVEL if adaptive else 0
    max_depth = settings.ISOLATE_MAX_DEPTH if max_depth is None else int(max_depth)
    error_bound = settings.ISOLATE_ERROR_BOUND if error_bound is None else error_bound
    if error_bound not in ERROR_BOUNDS:
        raise ValueError(f"isolate.first_hit(): unknown error_bound {error_bound!r}; accepted: "
                         f"{', '.join(ERROR_BOUNDS)}")
    precision = settings.ISOLATE_SAMPLE_PRECISION if precision is None else precision
    if precision not in PRECISIONS:
        raise ValueError(f"isolate.first_hit(): unknown precision {precision!r}; accepted: "
                         f"{', '.join(PRECISIONS)}")
    # Re-base the ray at its region entry: the coordinates' rounding then scales with the region, not
    # with the camera distance (the certificate is for this float32-rebased ray).
    o = [dr.fma(t_near, d[c], o[c]) for c in range(3)]
    g = surface.along_ray(o, d)
    extent = (t_far - t_near) * (1.0 + 2.0 ** -22)
    width = dr.width(t_near)
    plan = segments.plan("single" if adaptive else segments_mode,
                         segments.Extent(g, dr.zeros(Float, width), extent, dr.norm(d), active),
                         _DEFAULT_PLAN_OPTIONS if method is None else method)
    nodes = [float(x) for x in polyutils.chebyshev_lobatto_nodes(n)]
    wide = precision == "float64"
    per_sample = error_bound != "segment"
    zero_u = dr.zeros(UInt32, width)
    zero_f = dr.zeros(Float, width)
    o_wide, d_wide = [Wide(c) for c in o], [Wide(c) for c in d]

    def sample_narrow(t0, span):
        if error_bound == "relative":
            values, eps = sample_relative_segment(surface, o, d, t0, span, nodes)
        elif per_sample:
            values, errors = zip(*[sample(surface, o, d, dr.fma(x, span, t0)) for x in nodes])
            values, eps = list(values), functools.reduce(dr.maximum, errors)
        else:
            values = [g(dr.fma(x, span, t0)) for x in nodes]
            eps = segment_error(surface, o, d, t0, (t0 + span) * (1.0 + 2.0 ** -20))
        coeffs, rounding = certified_fit(values)
        return coeffs, Float(eps), rounding

    def sample_wide(t0, span):
        # float64 samples (the default, or the escalation of float32 ones): f and its bound in
        # float64 at the segment's nodes (t in float64).
        if error_bound == "relative":
            wide_values, eps = sample_relative_segment(surface, o, d, t0, span, nodes, wide=True)
        else:
            t0w, spanw = Wide(t0), Wide(span)
            wide_values, wide_eps = zip(*[sample(surface, o_wide, d_wide, dr.fma(x, spanw, t0w)) for x in nodes])
            eps = functools.reduce(dr.maximum, wide_eps)
        # Fit in float64, then round the coefficients to float32: that rounding (|b - fl(b)| <=
        # u |fl(b)|) is a perturbation of the polynomial, which subdivision does not amplify,
        # whereas rounding the values first would be amplified by rho_0.
        coeffs, rounding = certified_fit(list(wide_values))
        coeffs = [Float(c) for c in coeffs]
        rounding = Float(rounding) * MARGIN + max_abs(coeffs) * (unit_roundoff(coeffs[0]) * MARGIN)
        return coeffs, Float(eps) * MARGIN, rounding

    def cond(s):
        return s.run

    def body(s):
        i, lo_t, hi_t, level, run, precise, fits = s.i, s.lo_t, s.hi_t, s.level, s.run, s.precise, s.fits
        a, b = plan.bounds(i)
        t0 = lo_t
        # Enlarge by a few ulps so consecutive segments overlap instead of leaving a gap.
        span = (hi_t - lo_t) * (1.0 + 2.0 ** -22)
        if wide:
            coeffs, eps, rounding = sample_wide(t0, span)
        else:
            coeffs, eps, rounding = dr.if_stmt(args=(t0, span), cond=precise, true_fn=sample_wide,
                                               false_fn=sample_narrow, label="isolate_sample")
        # Before the last refit level a failure is refit anyway: no need to dive deep.
        depth = dr.select(level < max_level, UInt32(min(settings.ADAPTIVE_SEARCH_DEPTH, max_depth)), max_depth)
        found = isolate_dfs(coeffs, eps, rounding, run, depth, s.splits)
        node_level, node_k, status = found.level, found.k, found.status
        fits = dr.select(run, fits + 1, fits)
        # Out of fits (a safety cap, rarely reached): report a possible root at the segment start.
        exhausted = run & (fits >= settings.ADAPTIVE_MAX_FITS) & (status == Status.EMPTY.value)
        status = dr.select(exhausted, UInt32(Status.POSSIBLE.value), status)
        node_level, node_k = dr.select(exhausted, 0, node_level), dr.select(exhausted, 0, node_k)
        # A possible root is f numerically zero within the float32 bound (or unresolved at the
        # search depth): redo the segment from float64 samples (bound ~2^-29 smaller) before
        # refitting or giving up; the rest of the ray stays in float64.
        escalate = run & ~precise & ~exhausted & (status == Status.POSSIBLE.value)
        failed = (status == Status.POSSIBLE.value) | (status == Status.BRACKET.value)
        refit = failed & (level < max_level) & ~escalate & ~exhausted
        stop = run & ~refit & ~escalate & (status != Status.EMPTY.value)
        precise = precise | escalate
        # Refit from the failed node's left end (everything left of it is certified empty; rounded
        # down so that no gap opens) over four times the node's width, so that the fresh samples
        # are local, but at least one halving of the segment.
        jump = dr.clip(dr.int32_array_t(Float)(node_level) - 2, 1, dr.int32_array_t(Float)(max_level - level))
        jump = UInt32(jump)
        node_lo, _ = node_bounds(node_level, node_k, Float)
        refit_lo = dr.maximum(dr.fma(node_lo, span, t0) * (1.0 - 2.0 ** -22), t0)
        refit_hi = dr.minimum(dr.fma(span, 1.0 / Float(UInt32(1) << jump), refit_lo), b)
        # After an empty segment the next one, from its end, is ``settings.ADAPTIVE_GROW`` levels
        # wider (the whole rest of the plan's segment once back at level 0).
        advance = run & (status == Status.EMPTY.value)
        seg_done = hi_t >= b
        i = dr.select(advance & seg_done, i + 1, i)
        a_next, b_next = plan.bounds(i)
        grow = settings.ADAPTIVE_GROW
        up = dr.select(level > grow, level - grow, 0)
        grow_hi = dr.select(up == 0, b, dr.minimum(dr.fma(hi_t - lo_t, float(2 ** grow), hi_t), b))
        lo_t = dr.select(refit, refit_lo, dr.select(advance, dr.select(seg_done, a_next, hi_t), lo_t))
        hi_t = dr.select(refit, refit_hi, dr.select(advance, dr.select(seg_done, b_next, grow_hi), hi_t))
        level = dr.select(refit, level + jump, dr.select(advance, dr.select(seg_done, 0, up), level))
        return (_SegmentState(
            i=i, lo_t=lo_t, hi_t=hi_t, level=level, run=run & ~stop & (i < plan.count), precise=precise, fits=fits,
            rec_t0=dr.select(stop, t0, s.rec_t0), rec_span=dr.select(stop, span, s.rec_span),
            rec_level=dr.select(stop, node_level, s.rec_level), rec_k=dr.select(stop, node_k, s.rec_k),
            rec_status=dr.select(stop, status, s.rec_status),
            rec_node=[dr.select(stop, c, r) for c, r in zip(found.node, s.rec_node)], splits=found.steps),)

    a0, b0 = plan.bounds(zero_u)
    state = _SegmentState(
        i=zero_u, lo_t=Float(a0), hi_t=Float(b0), level=zero_u, run=Bool(active) & (plan.count > 0),
        precise=dr.full(Bool, wide, width), fits=zero_u, rec_t0=zero_f, rec_span=zero_f, rec_level=zero_u,
        rec_k=zero_u, rec_status=dr.full(UInt32, Status.EMPTY.value, width), rec_node=[zero_f] * (n + 1),
        splits=zero_u if count else None)
    (out,) = dr.while_loop(state=(state,), cond=cond, body=body, label="isolate_segments")
    t0, span = out.rec_t0, out.rec_span
    lo, hi = node_bounds(out.rec_level, out.rec_k, Float)
    # A few float32 ulps of t (measured from the original origin), in node-local units; Newton's
    # last step then typically lands far closer.
    tol = Float(settings.ISOLATE_REFINE_ULPS * U) * (t_near + t0 + span) / dr.maximum((hi - lo) * span, 1e-30)
    is_root = (out.rec_status == Status.ROOT.value) | (out.rec_status == Status.BRACKET.value)
    refined = refine(out.rec_node, tol, is_root, zero_u if count else None)
    s = dr.select(is_root, dr.fma(refined.x, hi - lo, lo), lo)
    hit = out.rec_status != Status.EMPTY.value
    t = dr.select(hit, dr.clip(t_near + dr.fma(s, span, t0), t_near, t_far), float("inf"))
    stats = None
    if count:
        stats = WorkStats(fits=out.fits, f_evals=out.fits * (n + 1), splits=out.splits,
                          bern_evals=refined.evaluations)
    return Counted(t, hit, stats)
