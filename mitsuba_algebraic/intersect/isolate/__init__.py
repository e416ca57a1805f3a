"""Certified first-root isolation in the Bernstein form, and adaptive segments.

``root_finder="isolate"`` replaces the fixed-step march. On a segment, f is sampled at the
``N + 1`` Chebyshev–Lobatto nodes, each sample with a rigorous bound on its error; the
Bernstein coefficients ``b_0..b_N`` of the interpolant (segment-local ``s`` in [0, 1]) come from a
float64-precomputed inverse of the collocation matrix; and a depth-first de Casteljau
subdivision in float32, left half first, finds the first root. With ``E`` the node's error bound:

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
``u = 2^-24`` (``2^-53`` for float64 samples and fits), ``gamma_k = k u / (1 - k u)`` (N. J. Higham,
*Accuracy and Stability of Numerical Algorithms*, 2nd ed., §3.1, §5.1).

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
largest ``f_abs``), whereas a refit samples only nearby, so these errors shrink. It is the automatic
splitting rule the paper asks for; ``single`` and ``uniform`` isolate on the paper's segments without refits.

Dr.Jit: all loops are ``dr.while_loop`` (the search is stackless: the node ``(level, k)``, its
coefficients and its right sibling's; the next node after an empty right child, ``k + 1`` with
its trailing zero bits stripped by ``dr.tzcnt``, is recomputed from the segment inside a
symbolic ``dr.if_stmt``, skipped where no lane of a packet needs it; so is the float64
escalation of float32 samples). Python loops run only over
coefficients and samples.

Modules: :mod:`.error_bounds` (item 1: error bounds of the samples), :mod:`.fit` (item 2 and the
amplification of item 3: the certified fit), :mod:`.search` (the subdivision search and the
refinement of an isolated root), :mod:`.adaptive` (:func:`first_hit`: segments, refits, float64
escalation).

References: J. M. Lane and R. F. Riesenfeld, "Bounds on a polynomial", BIT 21 (1981); C. Reimers
and J. Seland, "Ray casting algebraic surfaces using the frustum form", Computer Graphics Forum
27(2), 2008; jsurf/SURFER (Descartes' rule with Bernstein subdivision); W. H. Press et al.,
*Numerical Recipes*, 3rd ed., §9.4 (safeguarded Newton).
"""
from .adaptive import ERROR_BOUNDS, PRECISIONS, Counted, WorkStats, first_hit, first_hit_counted
from .error_bounds import sample, sample_relative, sample_relative_segment, segment_error
from .fit import Fit, amplification, certified_fit, fit_matrix
from .search import NodeSearch, Refinement, Root, Status, first_root, isolate_dfs, refine

__all__ = [
    "ERROR_BOUNDS", "PRECISIONS", "Counted", "Fit", "NodeSearch", "Refinement", "Root", "Status", "WorkStats",
    "amplification", "certified_fit", "first_hit", "first_hit_counted", "first_root", "fit_matrix", "isolate_dfs",
    "refine", "sample", "sample_relative", "sample_relative_segment", "segment_error",
]
