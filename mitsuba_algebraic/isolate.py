"""Certified first-root isolation in the Bernstein form, and adaptive segments (issue 5).

``root_finder="isolate"`` replaces the fixed-step march. On a segment, f is sampled at the
``N + 1`` Chebyshev–Lobatto nodes, each sample with a rigorous bound on its error; the
Bernstein coefficients ``b_0..b_N`` of the interpolant (segment-local ``s`` in [0, 1]) come from a
float64-precomputed inverse of the collocation matrix; and a depth-first de Casteljau
subdivision in float32 (``settings.ISOLATE_DOUBLE``: float64), left half first, finds the first
root. With ``E`` the node's error bound:

* a node whose coefficients are all certainly of one sign (all ``b_i > E`` or all ``b_i < -E``) is
  root-free (convex-hull property of the Bernstein form) and skipped;
* a node whose end values ``b_0 = p(lo)``, ``b_N = p(hi)`` are certainly of opposite signs and
  none of whose perturbations within ``E`` has two sign changes (Descartes' rule of signs /
  variation diminishing) holds exactly one simple root; every node left of it was certified
  empty, so it is the first root, refined by safeguarded Newton iteration to float32 accuracy in
  t;
* any other node is halved, until ``settings.ISOLATE_MAX_DEPTH``.

Error model (what is guaranteed)
--------------------------------
``u = 2^-24`` (``2^-53`` for float64 steps), ``gamma_k = k u / (1 - k u)`` (N. J. Higham, *Accuracy and Stability of Numerical
Algorithms*, 2nd ed., §3.1, §5.1).

1. *Samples*: the computed value of f at the rounded point ``o + t d`` differs from the exact f
   at the exact point by at most ``eps``, bounded a priori per segment. Default
   (``settings.ISOLATE_SAMPLE_PRECISION = "float64"``): the point, f and the bound are computed
   in float64 (:func:`sample_relative_segment` with ``wide=True``, ``u = 2^-53``), so ``eps`` is
   tiny and the float32 search is limited only by the coefficients' rounding (item 2). With
   ``"float32"``: the point is computed in float64 and rounded to float32, a *relative*
   coordinate error, so ``eps <= (gamma_K + gamma_N) f_abs(Y)`` (``f_abs`` with absolute
   coefficients, non-decreasing in every ``Y_c >= |x~_c|``, here ``Y_c`` the largest ``|x~_c|``
   over the segment's samples; ``K`` the most roundings on a term's path, counted from the
   evaluation plan), one evaluation per sample plus one of ``f_abs`` per segment;
   alternatives: :func:`sample` (float32 point, mean value theorem with the computed gradient,
   five evaluations) or one bound per segment (:func:`segment_error`); see
   ``settings.ISOLATE_ERROR_BOUND``. The ray is re-based at its region entry first (one float32
   rounding of the origin), so the coordinates' rounding scales with the region of interest,
   not the camera distance: *the certificate is for the ray from ``fl(o + t_near d)``.*
2. *Fit*: ``b = M f~`` in the samples' precision; its rounding is at most
   ``gamma_{N+2} ||M||_inf max|f~|``. A float64 fit is then rounded to float32 once,
   ``|b - fl(b)| <= u |fl(b)|``: a perturbation of the polynomial, which subdivision (non-negative,
   row-stochastic) does not amplify, unlike an error in the samples (item 3).
3. *Subdivision*: the exact coefficients of a level-``l`` node are ``S M f`` (``S``: the
   subdivision matrix), so the sample errors reach them amplified by at most
   ``rho_l = max_{k,i} sum_j |(S_{l,k} M)_ij|`` (:func:`amplification`: exhaustive over the dyadic
   nodes of each level, non-increasing with depth: 46.7, 5.05, 2.37, ... -> 2.10 for N = 6), and
   each de Casteljau split adds at most ``3 N u max|c|`` (tracked per node). Splits at 1/2 are
   exact in the parameter; nodes recomputed from the segment are enlarged by a few ulps to the
   left, so nodes overlap instead of leaving gaps; segments overlap likewise.

Hence ``E = rho_l eps + (fit and split rounding)`` (times 1.01 for the float64 constants)
and: **a node is discarded only if the exact interpolant of the exact samples has no zero in it,
so no root of f along the (re-based) ray — sign-changing or of any multiplicity — is lost,
provided f's evaluation stays within the stated model** (finite values, no overflow).
Not guaranteed: the *position* of a tangent (even-multiplicity) root, of a root cluster, or of a
grazing near-root narrower than the resolution ``E / |p'|``. Such a node is never isolated. At
the depth limit it is answered by its certain sign change if it has one (``BRACKET``: the first
root lies in the node, ``2^-ISOLATE_MAX_DEPTH`` of the segment wide); otherwise, and as soon as
every coefficient of a node
(past the levels where ``rho_l`` still shrinks) lies within ``E`` (f is numerically zero there),
it is reported as a *possible* root at the node's left end: a hit, because a certified method
must not discard it, and never after the first true root. These possible roots are the
isolator's false hits (grazing rays, rays past singular points); ``segments="adaptive"``
removes most of them. With float32 samples it first *escalates*: the segment is sampled again
with f and its bound in float64 and fitted in float64 (as by default), which resolves near-zero
values that float32 cannot.

Adaptive segments
-----------------
``segments="adaptive"`` fits the whole extent once and keeps it whole where the certificate
succeeds (empty, or an isolated first root: most rays). Where it fails (a possible root, or a
bracket at the search's depth limit, ``settings.ADAPTIVE_SEARCH_DEPTH`` on refittable segments),
it refits **from fresh samples of f** on a sub-segment from the failed node's left end (the part
left of it is already certified empty), about four times the node's width (at most
``settings.ADAPTIVE_MAX_LEVEL`` halvings in all); after an empty sub-segment the next one starts
at its end, ``settings.ADAPTIVE_GROW`` levels wider, up to the rest of the extent. At the last
level a possible root of float32 samples escalates to float64 samples once (above). ``settings.ADAPTIVE_MAX_FITS``
caps the fits per ray (a ray reaching it reports a possible root: a hit, nothing is discarded). This differs from
de Casteljau subdivision of one fit: a sub-node inherits its segment's coefficient errors, which
are set by the long segment (its largest coefficient's float32 rounding; with float32 samples its
largest ``f_abs``), whereas a refit samples only nearby, so these errors shrink. It is the automatic splitting rule the paper asks
for; ``single`` and ``uniform`` isolate on the paper's segments without refits.

Dr.Jit: all loops are ``dr.while_loop`` (the search is stackless: the node ``(level, k)``, its
coefficients and its right sibling's; the next node after an empty right child, ``k + 1`` with
its trailing zero bits stripped by ``dr.tzcnt``, is recomputed from the segment inside a
symbolic ``dr.if_stmt``, skipped where no lane of a packet needs it; so is the float64
escalation of float32 samples). Python loops run only over
coefficients and samples.

References: J. M. Lane and R. F. Riesenfeld, "Bounds on a polynomial", BIT 21 (1981); C. Reimers
and J. Seland, "Ray casting algebraic surfaces using the frustum form", Computer Graphics Forum
27(2), 2008; jsurf/SURFER (Descartes' rule with Bernstein subdivision); W. H. Press et al.,
*Numerical Recipes*, 3rd ed., §9.4 (safeguarded Newton).
"""
import functools
import types
import weakref

import drjit as dr
import numpy as np

from . import bernstein
from . import polyutils
from . import segments
from . import settings
from .surface import Surface

#: Planner options used when :func:`first_hit` gets no ``method``.
_DEFAULT_PLAN_OPTIONS = types.SimpleNamespace(segment_length=settings.DEFAULT_SEGMENT_LENGTH,
                                              max_segments=settings.DEFAULT_MAX_SEGMENTS)

#: float32 unit roundoff.
U = 2.0 ** -24

#: Accepted ``error_bound`` values (see ``settings.ISOLATE_ERROR_BOUND``).
_ERROR_BOUNDS = ("relative", "sample", "segment")

#: Accepted ``precision`` values (see ``settings.ISOLATE_SAMPLE_PRECISION``).
_PRECISIONS = ("float64", "float32")

#: Per-lane status of a search.
EMPTY, ROOT, POSSIBLE, BRACKET, _PENDING = 0, 1, 2, 3, 4

#: Roundings per lerp of ``bernstein.bern_split`` (``fma(s, b - a, a)``: the subtraction, the
#: rounded product's contribution and the fma), in units of ``u max|b|``.
_LERP_ROUNDINGS = 3

#: Margin on the float64-computed constants and the ulp-size node enlargements.
_MARGIN = 1.01


def _unit(value):
    """Unit roundoff of a Dr.Jit value's precision (float32 unless it is a Float64 array)."""
    return 2.0 ** -53 if dr.is_array_v(value) and dr.type_v(value) == dr.VarType.Float64 else U


def _gamma(k, u=U):
    return k * u / (1.0 - k * u)


@functools.lru_cache(maxsize=None)
def fit_matrix(degree):
    """float64 ``M`` with ``b = M f``: Bernstein coefficients (on [0, 1]) of the interpolant of
    the values ``f`` at ``polyutils.chebyshev_lobatto_nodes(degree)``."""
    nodes = polyutils.chebyshev_lobatto_nodes(degree)
    return np.linalg.inv(bernstein.bern_basis_matrix(degree, nodes))


@functools.lru_cache(maxsize=None)
def amplification(degree, levels=None):
    """``rho[l]``: bound on how much a sample error reaches a level-``l`` node's coefficients.

    ``rho[l] = max over k, i of sum_j |(S_{l,k} M)_ij|`` where ``S_{l,k}`` maps Bernstein
    coefficients on [0, 1] to those on ``[k/2^l, (k+1)/2^l]``; computed exhaustively in float64
    for ``l <= levels`` (``settings.ISOLATE_AMPLIFICATION_LEVELS``). Deeper nodes use the last
    entry: ``S_child = S' S_parent`` with ``S'`` non-negative and row-stochastic, so row sums never
    grow with depth.

    Returns
    -------
    tuple of float
    """
    levels = settings.ISOLATE_AMPLIFICATION_LEVELS if levels is None else levels
    rho = []
    for level in range(levels + 1):
        node = _node_matrices(degree, level)
        r = max(float(np.abs(c).sum(axis=1).max()) for c in node)
        rho.append(min(r, rho[-1]) if rho else r)
    return tuple(v * _MARGIN for v in rho)


def _node_matrices(degree, level):
    """Rows of the samples-to-coefficients matrices of every level-``level`` dyadic node:
    ``node[i][k]`` maps the N+1 samples to coefficient ``i`` of node ``k`` (fit, then de Casteljau
    cuts at the node's ends)."""
    m = fit_matrix(degree)
    n = 1 << level
    k = np.arange(n, dtype=np.float64)[:, None]
    rows = [np.broadcast_to(m[i], (n, degree + 1)) for i in range(degree + 1)]
    left, _ = bernstein.bern_split(rows, (k + 1.0) / n)
    _, node = bernstein.bern_split(left, k / (k + 1.0))
    return node


_ABS_SURFACES = weakref.WeakKeyDictionary()


def _abs_surface(surface):
    """The surface with absolute coefficients (``f_abs``), cached per surface."""
    if surface not in _ABS_SURFACES:
        _ABS_SURFACES[surface] = Surface({m: abs(c) for m, c in surface.terms.items()})
    return _ABS_SURFACES[surface]


def _coordinate_bounds(o, d, t0, t1, u=U):
    """``(Delta, Y)`` per coordinate: ``Delta_c = 5 u (|o_c| + t1 |d_c|)`` bounds the rounding of
    ``o_c + t d_c`` (and of ``t`` itself) for ``0 <= t <= t1``; ``Y_c >= |x~_c| + Delta_c`` over
    ``[t0, t1]`` (``|x_c(t)|`` is convex, so its maximum is at an end). ``u``: the unit roundoff
    of the arithmetic (float32 unless the coordinates are computed in float64)."""
    deltas, coords = [], []
    for c in range(3):
        delta = (5.0 * u) * (dr.abs(o[c]) + t1 * dr.abs(d[c]))
        y = dr.maximum(dr.abs(dr.fma(t0, d[c], o[c])), dr.abs(dr.fma(t1, d[c], o[c]))) + delta
        deltas.append(delta)
        coords.append(y * (1.0 + 8.0 * u))
    return deltas, coords


def sample(surface, o, d, t):
    """``f(o + t d)`` in float32 and a bound on its error (per lane), for
    ``settings.ISOLATE_ERROR_BOUND = "sample"``.

    Parameters
    ----------
    surface : Surface
    o, d : 3-sequences of Dr.Jit Floats
    t : Float
        Ray parameter, ``t >= 0``. With ``o``, ``d``, ``t`` Float64 the point, f and the bound are
        computed in float64 (``u = 2^-53``).

    Returns
    -------
    (value, error) : (Float, Float)
        ``value`` computed as :meth:`Surface.along_ray` does, and ``error`` bounding
        ``|value - f(o + t d)|`` (exact ``f`` at the exact point).

    Notes
    -----
    With ``x~`` the computed point, ``Delta``/``Y`` from :func:`_coordinate_bounds` (``Y_c``
    floored at a quarter of ``max_c Y_c``: raising a ``Y_c`` only increases the bounds),
    ``r = max_c Delta_c / Y_c`` and ``K = Surface.roundings``::

        error = sum_c Delta_c |df~/dx_c (x~)| + f_abs(Y) (gamma_K + gamma_4K r N + r^2 N^2)

    ``gamma_K f_abs(|x~|)`` bounds the evaluation (nested Horner, Higham §5.1); the mean value
    theorem over the box ``x~ +- Delta`` with the computed gradient bounds the coordinates'
    rounding; the rest bounds the gradient's own rounding and its variation over that box, by
    Euler's identity ``sum_c Y_c d_c f_abs(Y) <= N f_abs(Y)`` (second order in ``u``). Costs the
    gradient (3 evaluations) and ``f_abs`` (1) per sample.
    """
    n, k, u = surface.degree, surface.roundings, _unit(t)
    point = [o[c] + t * d[c] for c in range(3)]
    deltas, coords = _coordinate_bounds(o, d, t, t, u)
    floor = 0.25 * dr.maximum(dr.maximum(coords[0], coords[1]), coords[2])
    coords = [dr.maximum(y, floor) for y in coords]
    ratio = dr.maximum(dr.maximum(deltas[0], deltas[1]), deltas[2]) / floor  # >= max_c Delta_c / Y_c
    grad = surface.gradient(*point)
    first = deltas[0] * dr.abs(grad[0]) + deltas[1] * dr.abs(grad[1]) + deltas[2] * dr.abs(grad[2])
    f_abs = _abs_surface(surface).evaluate(*coords)
    error = first + f_abs * (_gamma(k, u) + ratio * n * (_gamma(4 * k, u) + ratio * n))
    return surface.evaluate(*point), error * (1.0 + 2.0 * _gamma(k, u))


def sample_relative(surface, o, d, t0, span, x, wide=False):
    """``f`` at the ray point ``o + t d``, ``t = t0 + x span``, and a bound on its error, for
    ``settings.ISOLATE_ERROR_BOUND = "relative"`` (the default).

    Parameters
    ----------
    surface : Surface
    o, d : 3-sequences of float32 Dr.Jit Floats
    t0, span : Float
        The segment ``[t0, t0 + span]`` (``t0 >= 0``, ``span >= 0``).
    x : float
        Segment-local node in [0, 1] (a Python float, used in float64).
    wide : bool
        Evaluate f and the bound in float64 at the float64 point (no rounding to float32; then
        ``u = 2^-53`` in ``gamma_K``, the floor of ``Y`` below is ``2^-4 max_c L_c`` and
        ``u' = 2^-46 >= 4 u64 2^4 + u64`` covers the float64 point's error relative to ``Y``)
        and return Float64 values.

    Returns
    -------
    (value, error) : (Float, Float)
        ``value`` = the float32 evaluation of f at ``x~ = fl32(o + t d)`` (the point computed in
        float64 from the float32 inputs) and ``error`` bounding ``|value - f(o + t d)|`` (exact
        ``f`` at the exact point, exact ``t``).

    Notes
    -----
    The float64 point differs from the exact one by ``Delta_c <= 4 u64 L_c``,
    ``L_c = |o_c| + (t0 + span) |d_c|``; rounding it to float32 adds at most ``u |x~_c|``. With
    ``Y_c = max(|x~_c|, 2^-12 max_c L_c) (1 + 4u)``, every coordinate of the exact point is
    ``x~_c + e_c`` with ``|e_c| <= u' Y_c``, ``u' = u (1 + 2^-13)``. For a monomial ``a`` of degree
    ``|a| <= N``, ``|(x~ + e)^a - x~^a| <= Y^a ((1 + u')^|a| - 1) <= gamma_N(u') Y^a`` (the
    majorant is increasing in every ``|x~_c| <= Y_c``), so summed with ``|c_a|`` the point's
    error costs at most ``gamma_N(u') f_abs(Y)``, and the evaluation at ``x~`` at most
    ``gamma_K f_abs(|x~|) <= gamma_K f_abs(Y)`` (Higham §5.1; ``K`` from
    ``Surface.roundings``)::

        error = (gamma_K + gamma_N(u')) f_abs(Y) (1 + 2 gamma_K)

    (the last factor covers ``f_abs``'s own float32 evaluation). No gradient is needed: unlike
    :func:`sample`'s absolute coordinate error, a *relative* one is bounded through ``f_abs``.
    :func:`sample_relative_segment` bounds all samples of a segment with one ``f_abs``.
    """
    values, eps = sample_relative_segment(surface, o, d, t0, span, (x,), wide)
    return values[0], eps


def sample_relative_segment(surface, o, d, t0, span, nodes, wide=False):
    """:func:`sample_relative` at every segment-local node in ``nodes``, with ONE bound for all
    of them (the one used by :func:`first_hit`: one ``f_abs`` evaluation per segment).

    Returns
    -------
    (values, error) : (list of Float, Float)
        The values as :func:`sample_relative` computes them, and a bound on every sample's
        error: :func:`sample_relative`'s with ``Y_c`` from ``max_j |x~_{j,c}|`` over the
        samples. ``f_abs`` has non-negative coefficients, so it is non-decreasing in each
        ``Y_c >= 0`` and this bound is at least the largest per-sample one (never below it: the
        certificate, which uses only the maximum over the samples, is unchanged), at the cost of
        one evaluation of ``f_abs`` per segment instead of one per sample.
    """
    Float = type(t0)
    Wide = dr.float64_array_t(Float)
    n, k = surface.degree, surface.roundings
    # The floor on Y turns the float64 point's absolute error (4 u64 L) into a relative one; float64
    # values afford a higher floor (a tighter u') since f_abs(Y) rarely grows by it.
    floor_ratio = 2.0 ** -4 if wide else 2.0 ** -12
    u, u_point = (2.0 ** -53, 2.0 ** -46) if wide else (U, U * (1.0 + 2.0 ** -13))
    t0w, spanw = Wide(t0), Wide(span)
    o_wide, d_wide = [Wide(c) for c in o], [Wide(c) for c in d]
    values, largest = [], None
    for x in nodes:
        t = dr.fma(x, spanw, t0w)
        point = [dr.fma(t, d_wide[c], o_wide[c]) for c in range(3)]
        point = point if wide else [Float(p) for p in point]
        values.append(surface.evaluate(*point))
        mags = [dr.abs(p) for p in point]
        largest = mags if largest is None else [dr.maximum(a, b) for a, b in zip(largest, mags)]
    t1 = t0 + span
    scale = [dr.abs(o[c]) + t1 * dr.abs(d[c]) for c in range(3)]
    floor = (floor_ratio * (1.0 - 4.0 * U)) * dr.maximum(dr.maximum(scale[0], scale[1]), scale[2])
    # f_abs in float32 even for float64 samples: it has no cancellation (relative error <=
    # gamma_K), and the coordinates, rounded to float32, are raised by 4 ulps to stay >= Y.
    coords = [Float(dr.maximum(m, floor)) * (1.0 + 4.0 * U) for m in largest]
    f_abs = _abs_surface(surface).evaluate(*coords)
    factor = (_gamma(k, u) + _gamma(n, u_point)) * (1.0 + 2.0 * _gamma(k)) * _MARGIN
    return values, f_abs * factor


def segment_error(surface, o, d, t0, t1):
    """One bound on the error of every float32 sample ``f(o + t d)``, ``t0 <= t <= t1``, for
    ``settings.ISOLATE_ERROR_BOUND = "segment"``.

    Returns
    -------
    Float
        ``sum_c Delta_c d_c f_abs(Y) + gamma_K f_abs(Y)`` with ``Delta``/``Y`` from
        :func:`_coordinate_bounds` over the segment: the mean value theorem with
        ``|d_c f| <= d_c f_abs(|x|) <= d_c f_abs(Y)`` (absolute coefficients, so the partials of
        ``f_abs`` are non-decreasing), plus the nested-Horner evaluation bound. Costs ``f_abs`` and
        its gradient once per segment (4 evaluations); looser than :func:`sample` where the
        segment is long compared with the distance to the surface.
    """
    k = surface.roundings
    deltas, coords = _coordinate_bounds(o, d, t0, t1)
    absolute = _abs_surface(surface)
    grad = absolute.gradient(*coords)
    first = deltas[0] * grad[0] + deltas[1] * grad[1] + deltas[2] * grad[2]
    return (first + _gamma(k) * absolute.evaluate(*coords)) * (1.0 + 2.0 * _gamma(2 * k))


def certified_fit(values):
    """Bernstein coefficients interpolating ``values`` at the Chebyshev–Lobatto nodes, with a
    bound on their own rounding.

    Parameters
    ----------
    values : list of Float
        ``f`` at ``polyutils.chebyshev_lobatto_nodes(N)`` (ascending on [0, 1]); float32 or
        float64 Dr.Jit arrays (the fit runs in their precision). Their errors reach the
        coefficients as :func:`amplification` describes.

    Returns
    -------
    (coeffs, rounding) : (list of Float, Float)
        ``coeffs = M values`` (dot products with the float64-precomputed inverse ``M`` of the
        Bernstein collocation matrix, rounded to the values' precision) and
        ``gamma_{N+2} ||M||_inf max|values|`` bounding their rounding (Higham §3.1; the ``+ 1``
        covers rounding ``M`` itself).
    """
    n = len(values) - 1
    u = _unit(values[0])
    m = fit_matrix(n)
    coeffs = []
    for row in m:
        acc = None
        for mij, v in zip(row, values):
            acc = float(mij) * v if acc is None else dr.fma(float(mij), v, acc)
        coeffs.append(acc)
    vmax = dr.abs(values[0])
    for v in values[1:]:
        vmax = dr.maximum(vmax, dr.abs(v))
    norm = float(np.abs(m).sum(axis=1).max())
    return coeffs, vmax * (_gamma(n + 2, u) * norm * _MARGIN)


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


def _max_abs(coeffs):
    out = dr.abs(coeffs[0])
    for c in coeffs[1:]:
        out = dr.maximum(out, dr.abs(c))
    return out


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
        If given, incremented per search step (debug statistics); returned as a 5th value.

    Returns
    -------
    (level, k, status, node[, counter])
        The node ``[k/2^level, (k+1)/2^level]``, its Bernstein coefficients ``node`` and
        ``status``: ``EMPTY`` (no root of the exact interpolant in [0, 1]), ``ROOT`` (the node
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
    rho = amplification(n)
    # Above this level the bound still shrinks markedly with depth, so a node whose coefficients
    # all lie within it is halved rather than given up on; from it on, rho[settled] bounds all.
    settled = next(lv for lv, r in enumerate(rho) if r <= 1.25 * rho[-1])
    rho = rho[:settled + 1]
    split_rounding = _LERP_ROUNDINGS * n * _unit(coeffs[0]) * _MARGIN
    root_rounding = dr.fma(_max_abs(coeffs), 2.0 * split_rounding, rounding)
    with_counter = counter is not None
    width = dr.width(coeffs[0])
    status0 = dr.select(Bool(active), UInt32(_PENDING), UInt32(EMPTY))

    def climb(level, k, node, node_r):
        return _from_root(coeffs, level, k), root_rounding

    def keep(level, k, node, node_r):
        return node, node_r

    def cond(level, k, status, node, node_r, sib, sib_r, *rest):
        return status == _PENDING

    def body(level, k, status, node, node_r, sib, sib_r, *rest):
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
        node_max = _max_abs(node)
        half_r = dr.fma(node_max, split_rounding, node_r)
        sib = [dr.select(descend, rc, c) for rc, c in zip(right, sib)]
        sib_r = dr.select(descend, half_r, sib_r)
        node = [dr.select(descend, lc, dr.select(sibling, sc, c)) for lc, sc, c in zip(left, sib, node)]
        node_r = dr.select(descend, half_r, dr.select(sibling, sib_r, node_r))
        level = dr.select(descend, level + 1, dr.select(move, level_next, level))
        k = dr.select(descend, 2 * k, dr.select(move, k_next, k))
        node, node_r = dr.if_stmt(args=(level, k, node, node_r), cond=move & ~sibling,
                                  true_fn=climb, false_fn=keep, label="isolate_climb")
        status = dr.select(root, UInt32(ROOT), dr.select(possible, UInt32(POSSIBLE),
                           dr.select(limit_bracket, UInt32(BRACKET),
                                     dr.select(finished, UInt32(EMPTY), UInt32(_PENDING)))))
        if with_counter:
            rest = (rest[0] + 1,)
        return (level, k, status, node, node_r, sib, sib_r) + tuple(rest)

    start = [Float(c) for c in coeffs]
    state = (dr.zeros(UInt32, width), dr.zeros(UInt32, width), status0, start, Float(rounding), start,
             Float(rounding))
    if with_counter:
        state += (UInt32(counter),)
    out = dr.while_loop(state=state, cond=cond, body=body, label="isolate_dfs")
    return out[:4] + out[7:]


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
        If given, incremented per evaluation and returned as a 2nd value.

    Returns
    -------
    Float (and the counter)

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
    with_counter = counter is not None
    active = Bool(active)
    negative_start = node[0] < 0.0

    def evaluate(x):
        left, right = bernstein.bern_split(node, x)
        return right[0], n * (right[1] - left[n - 1])

    def cond(it, lo, hi, x, step, *rest):
        return active & (it <= settings.ISOLATE_REFINE_ITERATIONS) & (dr.abs(step) > tol)

    def body(it, lo, hi, x, step, *rest):
        # Evaluate at the iterate here, not after choosing it: the last iterate (its Newton step
        # from the previous one shorter than ``tol``) is returned without being evaluated.
        fx, dfx = evaluate(x)
        # The root lies where p changes from the sign of p(0) to the other.
        right_of_root = (fx < 0.0) != negative_start
        lo, hi = dr.select(right_of_root, lo, x), dr.select(right_of_root, x, hi)
        newton = x - fx / dfx
        # Non-strict: a converged Newton step that rounds onto a bracket end is accepted (and
        # ends the loop) instead of restarting bisection from a wide bracket.
        bisect = ~((newton >= lo) & (newton <= hi)) | (2.0 * dr.abs(fx) > dr.abs(step * dfx))
        x_new = dr.select(fx == 0.0, x, dr.select(bisect, 0.5 * (lo + hi), newton))
        if with_counter:
            rest = (rest[0] + 1,)
        return (it + 1, lo, hi, x_new, x_new - x) + tuple(rest)

    # Start at the control polygon's first zero crossing (it converges to the root under
    # subdivision, so on an isolating node it is already close).
    num, den = Float(node[0]), Float(node[0] - node[-1])
    for i in range(n - 1, -1, -1):
        a, b = node[i], node[i + 1]
        cross = (a < 0.0) != (b < 0.0)
        num, den = dr.select(cross, dr.fma(Float(i), a - b, a), num), dr.select(cross, n * (a - b), den)
    x0 = dr.clip(num / den, 0.0, 1.0)
    state = (dr.zeros(UInt32, width), dr.zeros(Float, width), dr.full(Float, 1.0, width), x0,
             dr.full(Float, 1.0, width))
    if with_counter:
        state += (UInt32(counter),)
    out = dr.while_loop(state=state, cond=cond, body=body, label="isolate_refine")
    return (out[3], out[5]) if with_counter else out[3]


def _node_bounds(level, k, Float):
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
    (s, status)
        ``s`` (``inf`` where ``EMPTY``) and ``status`` (``EMPTY``/``ROOT``/``POSSIBLE``, UInt32).
    """
    Float = type(coeffs[0])
    level, k, status, node = isolate_dfs(coeffs, Float(value_error), Float(rounding), active, max_depth)
    lo, hi = _node_bounds(level, k, Float)
    status = dr.select(status == BRACKET, ROOT, status)
    u = refine(node, tol / (hi - lo), status == ROOT)
    s = dr.select(status == ROOT, dr.fma(u, hi - lo, lo), lo)
    return dr.select(status == EMPTY, float("inf"), s), status


def first_hit(surface, o, d, t_near, t_far, active, segments_mode="adaptive", method=None,
              max_level=None, max_depth=None, double=None, error_bound=None, precision=None, stats=False):
    """Smallest certified root of ``f(o + t d)`` in ``[t_near, t_far]``.

    Parameters
    ----------
    surface : Surface
    o, d : Array3f
    t_near, t_far : Float
        Clipped extent (:func:`segments.clip_ray`).
    active : Bool
    segments_mode : str
        ``adaptive`` (refit on sub-segments where a certificate fails, see the module
        docstring) or a registered planner (``single``, ``uniform``: fixed segments, no refits).
    method : methods.Isolate or None
        Supplies ``segment_length`` / ``max_segments`` to planners (default: the settings').
    max_level, max_depth : int or None
        Deepest refit level (``settings.ADAPTIVE_MAX_LEVEL``; 0 unless adaptive) and subdivision
        depth (``settings.ISOLATE_MAX_DEPTH``).
    double : bool or None
        Fit, search and refine in float64 (``settings.ISOLATE_DOUBLE``); f is sampled in the
        rays' precision either way.
    error_bound : str or None
        ``relative`` (:func:`sample_relative`), ``sample`` (:func:`sample`) or ``segment``
        (:func:`segment_error`); default ``settings.ISOLATE_ERROR_BOUND``. ``ValueError`` for
        anything else. It bounds float32 samples; float64 samples use :func:`sample_relative`
        with ``wide=True`` for ``relative`` and :func:`sample` in float64 otherwise.
    precision : str or None
        Precision of the samples of f (``settings.ISOLATE_SAMPLE_PRECISION``): ``float64`` (every
        segment sampled and fitted in float64, see the module docstring) or ``float32``
        (float32 samples, escalating to float64 where a certificate fails). ``ValueError`` for
        anything else.
    stats : bool
        Also return a dict of per-lane UInt32 counters: ``fits`` (fitted segments), ``f_evals``
        (samples of f: ``N + 1`` per fit; the error bound costs one more evaluation per fit
        with ``relative``, four per sample with ``sample``, four per fit with ``segment``), ``splits``
        (de Casteljau subdivisions, one per search step) and ``bern_evals`` (de Casteljau
        evaluations while refining).

    Returns
    -------
    (t, hit[, stats])
        ``t`` (``inf`` on a miss) and ``hit``; possible roots (see the module docstring) count as
        hits.
    """
    Float = type(t_near)
    UInt32 = dr.uint32_array_t(Float)
    Bool = dr.mask_t(Float)
    n = surface.degree
    adaptive = segments_mode == "adaptive"
    if max_level is None:
        max_level = settings.ADAPTIVE_MAX_LEVEL if adaptive else 0
    max_depth = settings.ISOLATE_MAX_DEPTH if max_depth is None else int(max_depth)
    # Re-base the ray at its region entry: the coordinates' rounding then scales with the region, not
    # with the camera distance (the certificate is for this float32-rebased ray).
    o = [dr.fma(t_near, d[c], o[c]) for c in range(3)]
    g = surface.along_ray(o, d)
    extent = (t_far - t_near) * (1.0 + 2.0 ** -22)
    plan = segments.plan("single" if adaptive else segments_mode,
                         segments.Extent(g, dr.zeros(Float, dr.width(t_near)), extent, dr.norm(d), active),
                         _DEFAULT_PLAN_OPTIONS if method is None else method)
    nodes = [float(x) for x in polyutils.chebyshev_lobatto_nodes(n)]
    double = settings.ISOLATE_DOUBLE if double is None else bool(double)
    error_bound = settings.ISOLATE_ERROR_BOUND if error_bound is None else error_bound
    if error_bound not in _ERROR_BOUNDS:
        raise ValueError(f"isolate.first_hit(): unknown error_bound {error_bound!r}; accepted: "
                         f"{', '.join(_ERROR_BOUNDS)}")
    precision = settings.ISOLATE_SAMPLE_PRECISION if precision is None else precision
    if precision not in _PRECISIONS:
        raise ValueError(f"isolate.first_hit(): unknown precision {precision!r}; accepted: "
                         f"{', '.join(_PRECISIONS)}")
    wide = precision == "float64"
    per_sample = error_bound != "segment"
    Search = dr.float64_array_t(Float) if double else Float
    width = dr.width(t_near)
    zero_u = dr.zeros(UInt32, width)
    zero_f = dr.zeros(Float, width)
    zero_s = dr.zeros(Search, width)

    Wide = dr.float64_array_t(Float)
    o_wide, d_wide = [Wide(c) for c in o], [Wide(c) for c in d]

    def sample_narrow(t0, span):
        if error_bound == "relative":
            values, eps = sample_relative_segment(surface, o, d, t0, span, nodes)
            values = [Search(v) for v in values]
        elif per_sample:
            values, errors = zip(*[sample(surface, o, d, dr.fma(x, span, t0)) for x in nodes])
            values, eps = [Search(v) for v in values], functools.reduce(dr.maximum, errors)
        else:
            values = [Search(g(dr.fma(x, span, t0))) for x in nodes]
            eps = segment_error(surface, o, d, t0, (t0 + span) * (1.0 + 2.0 ** -20))
        coeffs, rounding = certified_fit(values)
        return coeffs, Search(eps), rounding

    def sample_wide(t0, span):
        # float64 samples (the default, or the escalation of float32 ones): f and its bound in
        # float64 at the segment's nodes (t in float64).
        if error_bound == "relative":
            wide_values, eps = sample_relative_segment(surface, o, d, t0, span, nodes, wide=True)
        else:
            t0w, spanw = Wide(t0), Wide(span)
            wide_values, wide_eps = zip(*[sample(surface, o_wide, d_wide, dr.fma(x, spanw, t0w)) for x in nodes])
            eps = functools.reduce(dr.maximum, wide_eps)
        # Fit in float64, then round the coefficients to the search precision: that rounding
        # (|b - fl(b)| <= u |fl(b)|) is a perturbation of the polynomial, which subdivision does not
        # amplify, whereas rounding the values first would be amplified by rho_0.
        coeffs, rounding = certified_fit(list(wide_values))
        coeffs = [Search(c) for c in coeffs]
        rounding = Search(rounding) * _MARGIN + _max_abs(coeffs) * (_unit(coeffs[0]) * _MARGIN)
        return coeffs, Search(eps) * _MARGIN, rounding

    def cond(i, lo_t, hi_t, level, run, *rest):
        return run

    def body(i, lo_t, hi_t, level, run, precise, fits, rec_t0, rec_d, rec_level, rec_k, rec_status, rec_b,
             counters):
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
        out = isolate_dfs(coeffs, eps, rounding, run, depth, counters[1] if stats else None)
        node_level, node_k, status, node = out[:4]
        fits = dr.select(run, fits + 1, fits)
        # Out of fits (a safety cap, rarely reached): report a possible root at the segment start.
        exhausted = run & (fits >= settings.ADAPTIVE_MAX_FITS) & (status == EMPTY)
        status = dr.select(exhausted, UInt32(POSSIBLE), status)
        node_level, node_k = dr.select(exhausted, 0, node_level), dr.select(exhausted, 0, node_k)
        # A possible root is f numerically zero within the float32 bound (or unresolved at the
        # search depth): redo the segment from float64 samples (bound ~2^-29 smaller) before
        # refitting or giving up; the rest of the ray stays in float64.
        escalate = run & ~precise & ~exhausted & (status == POSSIBLE)
        refit = ((status == POSSIBLE) | (status == BRACKET)) & (level < max_level) & ~escalate & ~exhausted
        stop = run & ~refit & ~escalate & (status != EMPTY)
        precise = precise | escalate
        # Refit from the failed node's left end (everything left of it is certified empty; rounded
        # down so that no gap opens) over four times the node's width, so that the fresh samples
        # are local, but at least one halving of the segment.
        jump = dr.clip(dr.int32_array_t(Float)(node_level) - 2, 1, dr.int32_array_t(Float)(max_level - level))
        jump = UInt32(jump)
        node_lo, _ = _node_bounds(node_level, node_k, Float)
        refit_lo = dr.maximum(dr.fma(node_lo, span, t0) * (1.0 - 2.0 ** -22), t0)
        refit_hi = dr.minimum(dr.fma(span, 1.0 / Float(UInt32(1) << jump), refit_lo), b)
        # After an empty segment the next one, from its end, is ``settings.ADAPTIVE_GROW`` levels wider (the whole
        # rest of the plan's segment once back at level 0).
        advance = run & (status == EMPTY)
        seg_done = hi_t >= b
        i = dr.select(advance & seg_done, i + 1, i)
        a_next, b_next = plan.bounds(i)
        grow = settings.ADAPTIVE_GROW
        up = dr.select(level > grow, level - grow, 0)
        grow_hi = dr.select(up == 0, b, dr.minimum(dr.fma(hi_t - lo_t, float(2 ** grow), hi_t), b))
        lo_t = dr.select(refit, refit_lo, dr.select(advance, dr.select(seg_done, a_next, hi_t), lo_t))
        hi_t = dr.select(refit, refit_hi, dr.select(advance, dr.select(seg_done, b_next, grow_hi), hi_t))
        level = dr.select(refit, level + jump, dr.select(advance, dr.select(seg_done, 0, up), level))
        rec_t0, rec_d = dr.select(stop, t0, rec_t0), dr.select(stop, span, rec_d)
        rec_level, rec_k = dr.select(stop, node_level, rec_level), dr.select(stop, node_k, rec_k)
        rec_status = dr.select(stop, status, rec_status)
        rec_b = [dr.select(stop, c, r) for c, r in zip(node, rec_b)]
        if stats:
            counters = (fits, out[4])
        run = run & ~stop & (i < plan.count)
        return (i, lo_t, hi_t, level, run, precise, fits, rec_t0, rec_d, rec_level, rec_k, rec_status, rec_b,
                counters)

    counters = (zero_u, zero_u) if stats else ()
    a0, b0 = plan.bounds(zero_u)
    state = (zero_u, Float(a0), Float(b0), zero_u, Bool(active) & (plan.count > 0), dr.full(Bool, wide, width), zero_u,
             zero_f, zero_f, zero_u, zero_u, dr.full(UInt32, EMPTY, width), [zero_s] * (n + 1), counters)
    out = dr.while_loop(state=state, cond=cond, body=body, label="isolate_segments")
    t0, span, level, k, status, node, counters = out[7:]
    lo, hi = _node_bounds(level, k, Search)
    # A few float32 ulps of t (measured from the original origin), in node-local units; Newton's
    # last step then typically lands far closer.
    tol = Search(settings.ISOLATE_REFINE_ULPS * U) * Search(t_near + t0 + span) / dr.maximum((hi - lo) * span, 1e-30)
    is_root = (status == ROOT) | (status == BRACKET)
    if stats:
        u, bern_evals = refine(node, tol, is_root, zero_u)
    else:
        u = refine(node, tol, is_root)
    s = Float(dr.select(is_root, dr.fma(u, hi - lo, lo), lo))
    hit = status != EMPTY
    t = dr.select(hit, dr.clip(t_near + dr.fma(s, span, t0), t_near, t_far), float("inf"))
    if not stats:
        return t, hit
    fits = counters[0]
    return t, hit, {"fits": fits, "f_evals": fits * (n + 1), "splits": counters[1],
                    "bern_evals": bern_evals}
