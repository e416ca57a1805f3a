"""The certified search: depth-first Bernstein subdivision to the first root node, and its refinement.

:func:`isolate_dfs` classifies nodes by the convex-hull property and Descartes' rule of signs
(see :mod:`mitsuba_algebraic.intersect.isolate`), :func:`refine` polishes an isolated root by safeguarded
Newton iteration, :func:`first_root` chains the two on one polynomial.
"""
import dataclasses
import enum
from typing import NamedTuple, Optional

import drjit as dr

from ... import settings
from ...bases import bernstein
from . import fit
from .error_bounds import MARGIN, max_abs, unit_roundoff

__all__ = ["NodeSearch", "Refinement", "Root", "Status", "first_root", "isolate_dfs", "node_bounds", "refine"]

#: Roundings per lerp of ``bernstein.bern_split`` (``fma(s, b - a, a)``: the subtraction, the
#: rounded product's contribution and the fma), in units of ``u max|b|``.
_LERP_ROUNDINGS = 3


class Status(enum.IntEnum):
    """Per-lane status of a search, stored in a UInt32 (Dr.Jit takes the ``.value``)."""

    #: No root of the exact interpolant in the segment.
    EMPTY = 0
    #: The node isolates the first root.
    ROOT = 1
    #: f is numerically zero in the node (or unresolved at the depth limit): a possible root.
    POSSIBLE = 2
    #: At the depth limit, not isolated, but with certainly opposite end values: the first root is in it.
    BRACKET = 3
    #: Still searching (never returned).
    PENDING = 4


class NodeSearch(NamedTuple):
    """Result of :func:`isolate_dfs`."""

    level: object
    k: object
    status: object
    node: list
    steps: Optional[object] = None


class Refinement(NamedTuple):
    """Result of :func:`refine`."""

    x: object
    evaluations: Optional[object] = None


class Root(NamedTuple):
    """Result of :func:`first_root`."""

    s: object
    status: object


@dataclasses.dataclass
class _DfsState:
    """Loop state of :func:`isolate_dfs`: the node, its tracked rounding, the stored right sibling."""

    level: object
    k: object
    status: object
    node: list
    node_r: object
    sib: list
    sib_r: object
    steps: Optional[object] = None


@dataclasses.dataclass
class _NewtonState:
    """Loop state of :func:`refine`: iteration, sign-change bracket, iterate and last step."""

    it: object
    lo: object
    hi: object
    x: object
    step: object
    evaluations: Optional[object] = None


def _classify(c, err):
    """Sign pattern of ``c`` under perturbations within ``err``.

    Returns
    -------
    (empty, single, bracket, unresolved) : Bools
        ``empty``: all coefficients certainly of one sign. ``single``: no perturbation has two or
        more sign changes, i.e. no indices ``i < j < k`` whose coefficients can take the signs
        ``s, -s, s`` (a coefficient with ``|c_i| <= err`` can take either; scanned with prefix
        flags). ``bracket``: ``c_0`` and ``c_N`` certainly of opposite signs. ``unresolved``: every
        coefficient within ``err``.
    """
    all_pos = all_neg = unresolved = None
    seen_p = seen_n = pn = np_ = twice = None
    for ci in c:
        pos, neg = ci > err, ci < -err
        can_p, can_n = ~neg, ~pos
        if all_pos is None:
            all_pos, all_neg, unresolved = pos, neg, can_p & can_n
            seen_p, seen_n = can_p, can_n
            pn = np_ = twice = pos & neg  # all False
            continue
        all_pos, all_neg, unresolved = all_pos & pos, all_neg & neg, unresolved & can_p & can_n
        twice = twice | (pn & can_p) | (np_ & can_n)
        pn, np_ = pn | (seen_p & can_n), np_ | (seen_n & can_p)
        seen_p, seen_n = seen_p | can_p, seen_n | can_n
    empty = all_pos | all_neg
    bracket = ((c[0] > err) & (c[-1] < -err)) | ((c[0] < -err) & (c[-1] > err))
    return empty, ~empty & ~twice, bracket, unresolved


def _level_table(level, table, Float):
    """``table[min(level, len(table) - 1)]`` as a Float (a select chain over the few levels)."""
    out = Float(table[-1])
    for lv in range(len(table) - 2, -1, -1):
        out = dr.select(level == lv, table[lv], out)
    return out


def _from_root(coeffs, level, k):
    """Bernstein coefficients on the dyadic node ``[k/2^level, (k+1)/2^level]`` (enlarged to
    the left by a few ulps) from the segment's: two de Casteljau subdivisions, at
    ``(k+1)/2^level`` (exact) keeping the left part, then at ``k/(k+1)`` rounded *down* keeping
    the right part, so that the computed node covers the dyadic one."""
    Float = type(coeffs[0])
    scale = 1.0 / Float(dr.uint32_array_t(Float)(1) << level)
    kf = Float(k)
    left, _ = bernstein.bern_split(coeffs, (kf + 1.0) * scale)
    _, node = bernstein.bern_split(left, kf / (kf + 1.0) * (1.0 - 2.0 ** -21))
    return node


def isolate_dfs(coeffs, value_error, rounding, active=True, max_depth=None, counter=None):
    """Depth-first search for the first certified root node of a Bernstein polynomial.

    Parameters
    ----------
    coeffs : list of Float
        Bernstein coefficients on the segment-local [0, 1] (from :func:`certified_fit`).
    value_error : Float
        Bound on the samples' errors (amplified per level by :func:`amplification`).
    rounding : Float
        Bound on the coefficients' own rounding (from :func:`certified_fit`).
    active : Bool or bool
    max_depth : int, UInt32 or None
        Subdivision depth limit (``settings.ISOLATE_MAX_DEPTH``), per lane if a UInt32.
    counter : UInt32 or None
        If given, the start value of a per-lane count of search steps (work statistics).

    Returns
    -------
    NodeSearch
        The node ``[k/2^level, (k+1)/2^level]``, its Bernstein coefficients ``node``, ``steps``
        (the counter advanced by the search steps; ``None`` without ``counter``) and
        ``status`` (a :class:`Status`): ``EMPTY`` (no root of the exact interpolant in [0, 1]), ``ROOT`` (the node
        isolates the first root), ``BRACKET`` (at the depth limit, not isolated, but with
        certainly opposite end values: the first root is in it) or ``POSSIBLE`` (the first node
        that cannot be resolved above the error bound).

    Notes
    -----
    Stackless: the state is the node ``(level, k)``, its coefficients and those of the right
    sibling of the last node descended into. Each step classifies the node and performs one de
    Casteljau split at 1/2 (:func:`bernstein.bern_split`); descending keeps the left half and
    stores the right one, which follows an empty left child. After an empty right child the
    next node in depth-first order, ``(level', k')`` from ``k + 1`` with its trailing zero bits
    stripped (``dr.tzcnt``), is recomputed from the segment's coefficients (:func:`_from_root`)
    inside a symbolic ``dr.if_stmt``, which the LLVM and CUDA backends skip where no lane of a
    packet/warp needs it. Every split adds at most ``3 N u max|c|`` to the tracked rounding of
    its halves.
    """
    Float = type(coeffs[0])
    UInt32 = dr.uint32_array_t(Float)
    Bool = dr.mask_t(Float)
    n = len(coeffs) - 1
    max_depth = settings.ISOLATE_MAX_DEPTH if max_depth is None else max_depth
    rho = fit.amplification(n)
    # Above this level the bound still shrinks markedly with depth, so a node whose coefficients
    # all lie within it is halved rather than given up on; from it on, rho[settled] bounds all.
    settled = next(lv for lv, r in enumerate(rho) if r <= 1.25 * rho[-1])
    rho = rho[:settled + 1]
    split_rounding = _LERP_ROUNDINGS * n * unit_roundoff(coeffs[0]) * MARGIN
    root_rounding = dr.fma(max_abs(coeffs), 2.0 * split_rounding, rounding)
    width = dr.width(coeffs[0])

    def climb(level, k, node, node_r):
        return _from_root(coeffs, level, k), root_rounding

    def keep(level, k, node, node_r):
        return node, node_r

    def cond(s):
        return s.status == Status.PENDING.value

    def body(s):
        level, k, node, node_r, sib, sib_r = s.level, s.k, s.node, s.node_r, s.sib, s.sib_r
        err = dr.fma(_level_table(level, rho, Float), value_error, node_r)
        empty, single, bracket, unresolved = _classify(node, err)
        at_limit = level >= max_depth
        root = ~empty & bracket & single
        limit_bracket = ~empty & ~root & bracket & at_limit
        possible = ~empty & ~root & ~limit_bracket & ((unresolved & (level >= settled)) | at_limit)
        descend = ~empty & ~root & ~possible & ~limit_bracket
        # Next node after an empty one: k + 1 with its trailing zero bits stripped.
        k1 = k + 1
        shift = dr.minimum(dr.tzcnt(k1), level)
        k_next, level_next = k1 >> shift, level - shift
        finished = empty & (level_next == 0)
        move = empty & ~finished
        # An empty left child (even k: only ever reached by descending left) is followed by its
        # right sibling, kept from that descent; any other move climbs (recomputed from the root).
        sibling = move & (shift == 0)
        left, right = bernstein.bern_split(node, 0.5)
        node_max = max_abs(node)
        half_r = dr.fma(node_max, split_rounding, node_r)
        sib = [dr.select(descend, rc, c) for rc, c in zip(right, sib)]
        sib_r = dr.select(descend, half_r, sib_r)
        node = [dr.select(descend, lc, dr.select(sibling, sc, c)) for lc, sc, c in zip(left, sib, node)]
        node_r = dr.select(descend, half_r, dr.select(sibling, sib_r, node_r))
        level = dr.select(descend, level + 1, dr.select(move, level_next, level))
        k = dr.select(descend, 2 * k, dr.select(move, k_next, k))
        node, node_r = dr.if_stmt(args=(level, k, node, node_r), cond=move & ~sibling,
                                  true_fn=climb, false_fn=keep, label="isolate_climb")
        status = dr.select(root, UInt32(Status.ROOT.value), dr.select(possible, UInt32(Status.POSSIBLE.value),
                           dr.select(limit_bracket, UInt32(Status.BRACKET.value),
                                     dr.select(finished, UInt32(Status.EMPTY.value), UInt32(Status.PENDING.value)))))
        steps = None if s.steps is None else s.steps + 1
        return (_DfsState(level, k, status, node, node_r, sib, sib_r, steps),)

    start = [Float(c) for c in coeffs]
    status0 = dr.select(Bool(active), UInt32(Status.PENDING.value), UInt32(Status.EMPTY.value))
    state = _DfsState(dr.zeros(UInt32, width), dr.zeros(UInt32, width), status0, start, Float(rounding), start,
                      Float(rounding), None if counter is None else UInt32(counter))
    (out,) = dr.while_loop(state=(state,), cond=cond, body=body, label="isolate_dfs")
    return NodeSearch(out.level, out.k, out.status, out.node, out.steps)


def refine(node, tol, active=True, counter=None):
    """Root in [0, 1] of the Bernstein polynomial ``node`` whose end coefficients have opposite
    signs, by safeguarded Newton iteration.

    Parameters
    ----------
    node : list of Float
    tol : Float or float
        Stop once a step is shorter than ``tol`` (node-local units).
    active : Bool or bool
    counter : UInt32 or None
        If given, the start value of a per-lane count of evaluations (work statistics).

    Returns
    -------
    Refinement
        ``x`` (Float) and ``evaluations`` (the counter advanced; ``None`` without ``counter``).

    Notes
    -----
    Each evaluation is one de Casteljau subdivision at the iterate
    (:func:`bernstein.bern_split`), which yields ``p(x)`` and, from the triangle's second-last
    level, ``p'(x) = N (right[1] - left[N - 1])`` (Farin, *Curves and Surfaces for CAGD*, §4.3).
    The first iterate is the control polygon's first zero crossing; a Newton step that
    leaves the current sign-change bracket, or does not halve it, is replaced by bisection
    (the safeguard of ``rtsafe``, Press et al., *Numerical Recipes*, 3rd ed., §9.4), so the
    bracket at least halves every two steps; simple roots converge quadratically (3-5
    evaluations from an isolating node). ``settings.ISOLATE_REFINE_ITERATIONS`` caps them.
    """
    Float = type(node[0])
    UInt32 = dr.uint32_array_t(Float)
    Bool = dr.mask_t(Float)
    n = len(node) - 1
    width = dr.width(node[0])
    active = Bool(active)
    negative_start = node[0] < 0.0

    def evaluate(x):
        left, right = bernstein.bern_split(node, x)
        return right[0], n * (right[1] - left[n - 1])

    def cond(s):
        return active & (s.it <= settings.ISOLATE_REFINE_ITERATIONS) & (dr.abs(s.step) > tol)

    def body(s):
        lo, hi, x = s.lo, s.hi, s.x
        # Evaluate at the iterate here, not after choosing it: the last iterate (its Newton step
        # from the previous one shorter than ``tol``) is returned without being evaluated.
        fx, dfx = evaluate(x)
        # The root lies where p changes from the sign of p(0) to the other.
        right_of_root = (fx < 0.0) != negative_start
        lo, hi = dr.select(right_of_root, lo, x), dr.select(right_of_root, x, hi)
        newton = x - fx / dfx
        # Non-strict: a converged Newton step that rounds onto a bracket end is accepted (and
        # ends the loop) instead of restarting bisection from a wide bracket.
        bisect = ~((newton >= lo) & (newton <= hi)) | (2.0 * dr.abs(fx) > dr.abs(s.step * dfx))
        x_new = dr.select(fx == 0.0, x, dr.select(bisect, 0.5 * (lo + hi), newton))
        evaluations = None if s.evaluations is None else s.evaluations + 1
        return (_NewtonState(s.it + 1, lo, hi, x_new, x_new - x, evaluations),)

    # Start at the control polygon's first zero crossing (it converges to the root under
    # subdivision, so on an isolating node it is already close).
    num, den = Float(node[0]), Float(node[0] - node[-1])
    for i in range(n - 1, -1, -1):
        a, b = node[i], node[i + 1]
        cross = (a < 0.0) != (b < 0.0)
        num, den = dr.select(cross, dr.fma(Float(i), a - b, a), num), dr.select(cross, n * (a - b), den)
    x0 = dr.clip(num / den, 0.0, 1.0)
    state = _NewtonState(dr.zeros(UInt32, width), dr.zeros(Float, width), dr.full(Float, 1.0, width), x0,
                         dr.full(Float, 1.0, width), None if counter is None else UInt32(counter))
    (out,) = dr.while_loop(state=(state,), cond=cond, body=body, label="isolate_refine")
    return Refinement(out.x, out.evaluations)


def node_bounds(level, k, Float):
    """``(k / 2^level, (k + 1) / 2^level)`` (exact)."""
    scale = 1.0 / Float(dr.uint32_array_t(Float)(1) << level)
    kf = Float(k)
    return kf * scale, (kf + 1.0) * scale


def first_root(coeffs, value_error, rounding=0.0, active=True, max_depth=None, tol=2.0 ** -24):
    """First root in [0, 1] of a Bernstein polynomial with certified coefficient errors.

    Parameters
    ----------
    coeffs : list of Float
        Bernstein coefficients on [0, 1].
    value_error : Float or float
        Bound on the error of the samples the coefficients were fitted from (amplified by
        :func:`amplification`); 0 if the coefficients are exact.
    rounding : Float or float
        Further absolute error of the coefficients (e.g. from :func:`certified_fit`); the
        subdivisions' rounding is added by the search.
    active : Bool or bool
    max_depth : int or None
    tol : float
        Refinement tolerance in ``s``.

    Returns
    -------
    Root
        ``s`` (``inf`` where ``EMPTY``) and ``status`` (``Status.EMPTY``/``ROOT``/``POSSIBLE``, UInt32).
    """
    Float = type(coeffs[0])
    found = isolate_dfs(coeffs, Float(value_error), Float(rounding), active, max_depth)
    lo, hi = node_bounds(found.level, found.k, Float)
    status = dr.select(found.status == Status.BRACKET.value, Status.ROOT.value, found.status)
    u = refine(found.node, tol / (hi - lo), status == Status.ROOT.value).x
    s = dr.select(status == Status.ROOT.value, dr.fma(u, hi - lo, lo), lo)
    return Root(dr.select(status == Status.EMPTY.value, float("inf"), s), status)
