"""Float64 reference intersector and reference images, independent of the Dr.Jit engine.

Everything here is numpy in double precision on the CPU; only :func:`camera_rays` touches
Mitsuba (to turn a sensor into pixel-centre rays). The reference serves as ground truth
for the engine's accuracy figures, the comparison renders and the stability tests.

Algorithm (per ray, vectorized over rays)
-----------------------------------------
1. Clip the ray to the region of interest (slab test in float64) and to ``[0, tmax]``.
2. Split the clipped extent ``[t_near, t_far]`` into pieces of at most
   ``settings.REFERENCE_PIECE_LENGTH`` object-space units (at most
   ``settings.REFERENCE_MAX_PIECES``).
3. On each piece, g(t) = f(o + t d) is a polynomial of degree <= N. Sample it at
   ``2N + 2`` Chebyshev points of the first kind and compute its Chebyshev coefficients by
   the discrete orthogonality of T_j on those points (a DCT); this is exact for degree <= N
   and backward stable (the condition number of the Chebyshev–Vandermonde matrix on these
   nodes is sqrt(2)).
4. Drop trailing coefficients at round-off level (the effective degree along this ray may
   be lower than N, e.g. where the top-degree form of f vanishes at d), then take all
   roots as eigenvalues of the Chebyshev colleague matrix, batched over pieces of equal
   effective degree with :func:`numpy.linalg.eigvals`.
5. Keep near-real eigenvalues inside the piece as candidates, merge candidates closer than
   ``REFERENCE_MERGE_TOL`` into clusters, and evaluate f itself between consecutive
   clusters. A cluster is a crossing iff the sign of f differs on its two sides, i.e. the
   cluster has odd total multiplicity. Tangent (even-multiplicity) roots, complex pairs
   close to the real axis and sheets thinner than the merge tolerance (relative to the
   piece) therefore are not hits, which is what a sign-change march would also see.
6. The first crossing of the first piece that has one is polished by bracket-safeguarded
   Newton iteration on f itself (Newton step, bisection whenever the step leaves the
   sign-change bracket), to full double precision.

Why pieces: the computed Chebyshev coefficients carry a perturbation of about
``eps * max|g|`` over the piece, which shifts a pair of roots a distance delta apart
(g ~ a (t - r)(t - r - delta), minimum a delta^2 / 4) into the complex plane once
a delta^2 / 4 < eps max|g|. Since max|g| over a piece grows like its length to the power N,
short pieces keep that floor (and the eigenvalue error of nearly double roots) near the
noise of evaluating f itself. The crossing decision uses f directly, so the pieces only
have to locate the roots.
"""
import numpy as np

from .. import settings
from .rays import to_numpy

__all__ = ["camera_rays", "chebyshev_candidates", "chebyshev_fit_matrix", "chebyshev_nodes", "clip_to_box",
           "clip_to_sphere", "colleague_matrices", "film_shape", "polish_root", "random_rays", "reference_images",
           "reference_intersect", "reference_normals", "shade"]


def clip_to_box(o, d, tmax, bbox_min, bbox_max):
    """Clip rays to an axis-aligned box and to ``[0, tmax]`` (slab test in float64).

    Parameters
    ----------
    o, d : numpy.ndarray
        Ray origins and directions, shape ``(n, 3)``; ``d`` need not be unit length.
    tmax : float or numpy.ndarray
        Largest ray parameter, scalar or shape ``(n,)``.
    bbox_min, bbox_max : sequence of 3 floats
        Box corners.

    Returns
    -------
    t_near, t_far : numpy.ndarray
        Clipped extent, shape ``(n,)``; ``t_near >= 0``.
    valid : numpy.ndarray of bool
        Whether the extent is non-empty.

    Notes
    -----
    Kay–Kajiya slab method. Direction components that are exactly zero are handled
    explicitly (the slab is either the whole line or empty) instead of relying on
    ``0 * inf``.
    """
    o = np.asarray(o, dtype=np.float64)
    d = np.asarray(d, dtype=np.float64)
    lo = np.asarray(bbox_min, dtype=np.float64)
    hi = np.asarray(bbox_max, dtype=np.float64)
    zero = d == 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / np.where(zero, 1.0, d)
        t0 = (lo - o) * inv
        t1 = (hi - o) * inv
    inside = (o >= lo) & (o <= hi)
    slab_lo = np.where(zero, np.where(inside, -np.inf, np.inf), np.minimum(t0, t1))
    slab_hi = np.where(zero, np.where(inside, np.inf, -np.inf), np.maximum(t0, t1))
    t_near = np.maximum(slab_lo.max(axis=1), 0.0)
    t_far = np.minimum(slab_hi.min(axis=1), np.broadcast_to(np.asarray(tmax, dtype=np.float64), t_near.shape))
    valid = (t_near <= t_far) & np.isfinite(t_near) & np.isfinite(t_far) & np.any(d != 0.0, axis=1)
    return t_near, t_far, valid


def clip_to_sphere(o, d, tmax, center, radius):
    """Clip rays to the ball ``|p - center| <= radius`` and to ``[0, tmax]`` (float64).

    Parameters and returns as :func:`clip_to_box`. The half chord is measured from the ray's
    closest approach to the centre (no cancellation for origins far from the ball).
    """
    o = np.asarray(o, dtype=np.float64)
    d = np.asarray(d, dtype=np.float64)
    q = o - np.asarray(center, dtype=np.float64)
    dd = np.sum(d * d, axis=1)
    moving = dd > 0.0
    dd = np.where(moving, dd, 1.0)
    t_mid = -np.sum(q * d, axis=1) / dd
    closest = q + t_mid[:, None] * d
    h2 = float(radius) ** 2 - np.sum(closest * closest, axis=1)
    half = np.sqrt(np.maximum(h2, 0.0) / dd)
    t_near = np.maximum(t_mid - half, 0.0)
    t_far = np.minimum(t_mid + half, np.broadcast_to(np.asarray(tmax, dtype=np.float64), t_near.shape))
    valid = moving & (h2 >= 0.0) & (t_near <= t_far)
    return t_near, t_far, valid


def chebyshev_fit_matrix(degree, count):
    """Matrix C with ``coeffs = values @ C.T``: Chebyshev coefficients 0..degree of the
    polynomial sampled at the ``count`` first-kind Chebyshev points (descending on [-1, 1]).

    Notes
    -----
    Discrete orthogonality of T_j on the points cos(pi (k + 1/2) / count) (Trefethen,
    *Approximation Theory and Approximation Practice*, ch. 3/4; Mason & Handscomb,
    *Chebyshev Polynomials*, sec. 4.6): exact for polynomials of degree < count.
    """
    theta = np.pi * (np.arange(count) + 0.5) / count
    c = (2.0 / count) * np.cos(np.outer(np.arange(degree + 1), theta))
    c[0] *= 0.5
    return c


def chebyshev_nodes(count):
    """The ``count`` Chebyshev points of the first kind on [-1, 1] (descending)."""
    return np.cos(np.pi * (np.arange(count) + 0.5) / count)


def colleague_matrices(coeffs):
    """Batched Chebyshev colleague matrices.

    Parameters
    ----------
    coeffs : numpy.ndarray
        Chebyshev coefficients, shape ``(b, n + 1)`` with ``n >= 1`` and a non-zero last
        column.

    Returns
    -------
    numpy.ndarray
        Shape ``(b, n, n)``; their eigenvalues are the roots of the series.

    Notes
    -----
    Good (1961), "The colleague matrix, a Chebyshev analogue of the companion matrix";
    the symmetrically scaled form of :func:`numpy.polynomial.chebyshev.chebcompanion`.
    """
    coeffs = np.asarray(coeffs, dtype=np.float64)
    b, n = coeffs.shape[0], coeffs.shape[1] - 1
    if n == 1:
        return (-coeffs[:, 0] / coeffs[:, 1]).reshape(b, 1, 1)
    mat = np.zeros((n, n))
    off = np.full(n - 1, 0.5)
    off[0] = np.sqrt(0.5)
    mat[np.arange(n - 1), np.arange(1, n)] = off
    mat[np.arange(1, n), np.arange(n - 1)] = off
    scl = np.array([1.0] + [np.sqrt(0.5)] * (n - 1))
    mats = np.repeat(mat[None], b, axis=0)
    mats[:, :, -1] -= (coeffs[:, :-1] / coeffs[:, -1:]) * (scl / scl[-1]) * 0.5
    return mats


def chebyshev_candidates(coeffs, window=None):
    """Near-real roots inside ``[-1 - window, 1 + window]`` of a batch of Chebyshev series.

    Parameters
    ----------
    coeffs : numpy.ndarray
        Shape ``(b, n + 1)``.
    window : float, optional
        Slack beyond [-1, 1]; default ``settings.REFERENCE_WINDOW``.

    Returns
    -------
    numpy.ndarray
        Shape ``(b, n)``, real parts of the eigenvalues with ``|imag| <=
        settings.REFERENCE_IMAG_TOL`` inside the window, sorted ascending, padded with NaN.

    Notes
    -----
    Trailing coefficients below ``settings.REFERENCE_TRIM_TOL * max|c|`` are dropped first
    (they are round-off, and dividing by them would only produce huge spurious roots).
    Series that are identically zero have no candidates, nor have series with
    ``|c_0| > sum_{j>0} |c_j|`` (up to the window and round-off), which cannot vanish on
    the window since ``|T_j| <= 1`` there. The eigenvalue problems are
    batched per effective degree (a Python loop over degree, not over rays).
    """
    window = settings.REFERENCE_WINDOW if window is None else window
    coeffs = np.asarray(coeffs, dtype=np.float64)
    b, n = coeffs.shape[0], coeffs.shape[1] - 1
    out = np.full((b, max(n, 1)), np.nan)
    scale = np.abs(coeffs).max(axis=1, keepdims=True)
    significant = np.abs(coeffs) > settings.REFERENCE_TRIM_TOL * scale
    significant &= scale > 0.0
    # effective degree: index of the last significant coefficient (-1 if none)
    eff = np.where(significant.any(axis=1), n - np.argmax(significant[:, ::-1], axis=1), -1)
    # exclusion: |T_j| <= 1 on [-1, 1] (and <= 1 + j^2 window just outside), so a series
    # with |c_0| > sum_{j>0} |c_j| has no root there; most pieces are skipped this way
    margin = 1.0 + (n * n + 1) * window + settings.REFERENCE_TRIM_TOL
    bound = margin * np.abs(coeffs[:, 1:]).sum(axis=1) + settings.REFERENCE_TRIM_TOL * scale[:, 0]
    rootless = np.abs(coeffs[:, 0]) > bound
    eff = np.where(rootless, -1, eff)
    for deg in range(1, n + 1):
        rows = np.nonzero(eff == deg)[0]
        if rows.size == 0:
            continue
        eig = np.linalg.eigvals(colleague_matrices(coeffs[rows, : deg + 1]))
        keep = (np.abs(eig.imag) <= settings.REFERENCE_IMAG_TOL) & (np.abs(eig.real) <= 1.0 + window)
        out[rows, :deg] = np.where(keep, eig.real, np.nan)
    return np.sort(out, axis=1)


def _along(surface, o, d, t):
    """f(o + t d) for t of shape (m,) or (m, k), rays o, d of shape (m, 3)."""
    t = np.asarray(t, dtype=np.float64)
    shape = t.shape
    if t.size == 0:
        return np.zeros(shape)
    tt = t.reshape(shape[0], -1)
    p = [(o[:, i : i + 1] + tt * d[:, i : i + 1]).ravel() for i in range(3)]
    return np.asarray(surface.evaluate(p[0], p[1], p[2]), dtype=np.float64).reshape(shape)


def _along_derivative(surface, o, d, t):
    """g(t) = f(o + t d) and g'(t) = grad f . d, for t of shape (m,)."""
    p = o + t[:, None] * d
    g = np.asarray(surface.evaluate(p[:, 0], p[:, 1], p[:, 2]), dtype=np.float64)
    fx, fy, fz = surface.gradient(p[:, 0], p[:, 1], p[:, 2])
    dg = np.asarray(fx) * d[:, 0] + np.asarray(fy) * d[:, 1] + np.asarray(fz) * d[:, 2]
    return g, dg


def polish_root(surface, o, d, lo, hi, t0):
    """Bracket-safeguarded Newton iteration on g(t) = f(o + t d).

    Parameters
    ----------
    surface : Surface
        Provides ``evaluate`` and ``gradient`` on numpy float64.
    o, d : numpy.ndarray
        Shape ``(m, 3)``.
    lo, hi : numpy.ndarray
        Brackets, shape ``(m,)``, with a sign change of g between them (or g = 0 at one).
    t0 : numpy.ndarray
        Starting points inside the brackets.

    Returns
    -------
    numpy.ndarray
        The polished roots, shape ``(m,)``.

    Notes
    -----
    "rtsafe" (Press et al., *Numerical Recipes*, 3rd ed., sec. 9.4): a Newton step is taken
    when it stays strictly inside the current bracket, otherwise the bracket is bisected;
    the bracket shrinks every iteration, so it converges for any sign-change bracket.
    """
    lo, hi, t = (np.array(a, dtype=np.float64) for a in (lo, hi, t0))
    g_lo = np.sign(_along(surface, o, d, lo))
    # relative convergence tolerance in t; the bracket's magnitude sets the scale
    tol_all = 4.0 * np.finfo(np.float64).eps * (np.abs(lo) + np.abs(hi) + np.finfo(np.float64).tiny)
    active = np.arange(lo.size)
    for _ in range(settings.REFERENCE_NEWTON_ITERATIONS):
        if active.size == 0:
            break
        oa, da, ta = o[active], d[active], t[active]
        g, dg = _along_derivative(surface, oa, da, ta)
        same = np.sign(g) == g_lo[active]
        lo[active] = np.where(same, ta, lo[active])
        hi[active] = np.where(same, hi[active], ta)
        with np.errstate(divide="ignore", invalid="ignore"):
            tn = ta - g / dg
        bad = ~np.isfinite(tn) | (tn <= lo[active]) | (tn >= hi[active])
        tn = np.where(bad, 0.5 * (lo[active] + hi[active]), tn)
        tol = tol_all[active]
        done = (g == 0.0) | (np.abs(tn - ta) <= tol) | (hi[active] - lo[active] <= tol)
        t[active] = np.where(g == 0.0, ta, tn)
        active = active[~done]
    return t


def _first_crossings(surface, o, d, a, b, cand, slack_lo, slack_hi):
    """First odd-multiplicity cluster of candidate roots on each piece.

    ``slack_lo`` / ``slack_hi`` (per piece, piece-local units) extend the piece beyond
    -1 / +1: ``REFERENCE_WINDOW`` toward a neighbouring piece, 0 at the ends of the ray's
    extent (roots outside ``[t_near, t_far]`` never count, so a ray starting on the
    surface does not hit it at t_near).

    Returns (found, lo, hi, start) in ray-parameter units; lo/hi bracket a sign change.
    """
    cand = np.where((cand >= -1.0 - slack_lo[:, None]) & (cand <= 1.0 + slack_hi[:, None]), cand, np.nan)
    cand = np.sort(cand, axis=1)
    m, k = cand.shape
    mid, half = 0.5 * (a + b), 0.5 * (b - a)
    finite = np.isfinite(cand)
    gap = np.diff(cand, axis=1)
    start = finite.copy()
    start[:, 1:] &= ~(gap < settings.REFERENCE_MERGE_TOL)
    count = finite.sum(axis=1)
    # outermost samples: beyond the outermost candidates by the slack (which is 0 at the
    # extent's ends, where candidates are confined to [-1, 1] and the samples are -1 / +1)
    first = np.where(count > 0, np.minimum(cand[:, 0], -1.0), -1.0) - slack_lo
    last = np.where(count > 0, np.maximum(np.nanmax(np.where(finite, cand, -np.inf), axis=1), 1.0), 1.0) + slack_hi
    samples = np.full((m, k + 1), np.nan)
    samples[:, 0] = first
    samples[:, 1:k] = np.where(start[:, 1:], 0.5 * (cand[:, :-1] + cand[:, 1:]), np.nan)
    samples[:, k] = last
    samples = np.sort(samples, axis=1)
    reps = np.sort(np.where(start, cand, np.nan), axis=1)
    reps = np.concatenate([reps, np.full((m, 1), np.nan)], axis=1)
    ok = np.isfinite(samples)
    values = np.full(samples.shape, np.nan)
    ts = mid[:, None] + half[:, None] * samples
    rows, cols = np.nonzero(ok)
    values[rows, cols] = _along(surface, o[rows], d[rows], ts[rows, cols])
    s0, s1 = np.sign(values[:, :-1]), np.sign(values[:, 1:])
    cross = ((s0 * s1 < 0) | ((s0 != 0) & (s1 == 0))) & ok[:, :-1] & ok[:, 1:]
    found = cross.any(axis=1)
    c = np.argmax(cross, axis=1)
    idx = np.arange(m)
    lo, hi = ts[idx, c], ts[idx, c + 1]
    rep = reps[idx, c]
    start_t = np.where(np.isfinite(rep) & (rep > samples[idx, c]) & (rep < samples[idx, c + 1]),
                       mid + half * rep, 0.5 * (lo + hi))
    start_t = np.where(values[idx, c + 1] == 0.0, hi, start_t)
    return found, lo, hi, start_t


def reference_intersect(surface, o, d, tmax=np.inf, bbox_min=None, bbox_max=None, sphere=None):
    """First odd-multiplicity root of f(o + t d) in the clipped ray extent, in float64.

    Parameters
    ----------
    surface : Surface
        Needs ``degree`` and numpy float64 ``evaluate`` / ``gradient``.
    o, d : array_like
        Object-space ray origins and directions, shape ``(n, 3)`` (d need not be unit).
    tmax : float or array_like, optional
        Largest ray parameter (scalar or ``(n,)``).
    bbox_min, bbox_max : sequence of 3 floats, optional
        Region of interest; default ``surface.bbox`` (unless ``sphere`` is given).
    sphere : (center, radius), optional
        A ball as the region of interest instead of the box (e.g. a ``segments.Sphere``).

    Returns
    -------
    t : numpy.ndarray
        Shape ``(n,)``, ``+inf`` where there is no hit.
    hit : numpy.ndarray of bool
        Shape ``(n,)``.

    Raises
    ------
    ValueError
        If no box is given and the surface has none, or o/d are not of shape (n, 3).

    Notes
    -----
    See the module docstring: Chebyshev interpolation on pieces of the extent, roots from
    batched colleague-matrix eigenvalues, odd-multiplicity test by the sign of f on both
    sides of each root cluster, polish by safeguarded Newton on f.

    Roots count in ``(t_near, t_far]``: a root exactly at t_near (a ray leaving the surface
    at its origin) is not a hit. Tangent rays (even multiplicity) are not hits; sheets
    thinner than ``REFERENCE_MERGE_TOL`` times the half-piece (~1e-8 units) count as
    tangencies.

    Accuracy is that of ``surface.evaluate`` in float64. For a surface far from the origin
    its expanded monomials cancel (Barth sextic moved to x = 100: |Δt| up to ~4e-6); there,
    intersect the untranslated surface with translated rays (or pass ``to_world`` to
    :func:`reference_images`) to keep the reference at ~1e-12.
    """
    o = np.asarray(o, dtype=np.float64)
    d = np.asarray(d, dtype=np.float64)
    if o.ndim != 2 or o.shape[1] != 3 or d.shape != o.shape:
        raise ValueError(f"reference_intersect: o and d must both have shape (n, 3), got {o.shape} and {d.shape}")
    if sphere is not None and (bbox_min is not None or bbox_max is not None):
        raise ValueError("reference_intersect: give a box (bbox_min, bbox_max) or a sphere, not both")
    if sphere is None and (bbox_min is None or bbox_max is None):
        if getattr(surface, "bbox", None) is None:
            raise ValueError("reference_intersect: pass bbox_min/bbox_max, the surface has no default bbox")
        bbox_min, bbox_max = surface.bbox
    tmax = np.broadcast_to(np.asarray(tmax, dtype=np.float64), o.shape[:1])
    t_out = np.full(o.shape[0], np.inf)
    chunk = settings.REFERENCE_CHUNK  # bounds the memory of the per-piece sample arrays
    for i in range(0, o.shape[0], chunk):
        t_out[i:i + chunk] = _intersect_chunk(surface, o[i:i + chunk], d[i:i + chunk], tmax[i:i + chunk],
                                              bbox_min, bbox_max, sphere)
    return t_out, np.isfinite(t_out)


def _intersect_chunk(surface, o, d, tmax, bbox_min, bbox_max, sphere):
    """:func:`reference_intersect` on one chunk of rays; returns t (inf on a miss)."""
    n = o.shape[0]
    t_out = np.full(n, np.inf)
    if sphere is None:
        t_near, t_far, valid = clip_to_box(o, d, tmax, bbox_min, bbox_max)
    else:
        t_near, t_far, valid = clip_to_sphere(o, d, tmax, *sphere)
    rays = np.nonzero(valid)[0]
    if rays.size == 0:
        return t_out
    degree = int(surface.degree)
    length = (t_far[rays] - t_near[rays]) * np.linalg.norm(d[rays], axis=1)
    pieces = np.clip(np.ceil(length / settings.REFERENCE_PIECE_LENGTH), 1, settings.REFERENCE_MAX_PIECES)
    pieces = pieces.astype(np.int64)
    ray_of = np.repeat(rays, pieces)
    offsets = np.cumsum(pieces) - pieces
    k = np.arange(ray_of.size) - np.repeat(offsets, pieces)
    kk = np.repeat(pieces, pieces)
    span = t_far[ray_of] - t_near[ray_of]
    a = t_near[ray_of] + span * (k / kk)
    b = np.where(k + 1 == kk, t_far[ray_of], t_near[ray_of] + span * ((k + 1) / kk))
    op, dp = o[ray_of], d[ray_of]
    count = 2 * degree + 2
    nodes = chebyshev_nodes(count)
    ts = 0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * nodes[None, :]
    coeffs = _along(surface, op, dp, ts) @ chebyshev_fit_matrix(degree, count).T
    w = settings.REFERENCE_WINDOW
    found, lo, hi, t0 = _first_crossings(surface, op, dp, a, b, chebyshev_candidates(coeffs),
                                         np.where(k == 0, 0.0, w), np.where(k + 1 == kk, 0.0, w))
    # first piece (in ray order) with a crossing, per ray
    piece_ids = np.arange(ray_of.size)
    first_piece = np.full(n, ray_of.size, dtype=np.int64)
    np.minimum.at(first_piece, ray_of[found], piece_ids[found])
    hit_rays = np.nonzero(first_piece < ray_of.size)[0]
    if hit_rays.size == 0:
        return t_out
    sel = first_piece[hit_rays]
    t = polish_root(surface, o[hit_rays], d[hit_rays], lo[sel], hi[sel], t0[sel])
    t_out[hit_rays] = np.clip(t, t_near[hit_rays], t_far[hit_rays])
    return t_out


def reference_normals(surface, points):
    """Unit normals ∇f / |∇f| at points, shape ``(n, 3)`` (not oriented toward any viewer).

    Points where the gradient vanishes (singular points) get a zero normal.
    """
    p = np.asarray(points, dtype=np.float64)
    grad = np.stack([np.asarray(g, dtype=np.float64) for g in surface.gradient(p[:, 0], p[:, 1], p[:, 2])], axis=1)
    norm = np.linalg.norm(grad, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(norm > 0.0, grad / norm, 0.0)


def random_rays(rng, n, bbox, inside_fraction):
    """Random test rays for a box, float64 numpy ``(n, 3)`` origins and unit directions.

    Rays start on a sphere of 1.5x the box's half-diagonal around its centre and aim at
    uniform points in the box; the first ``inside_fraction`` of them instead start uniformly
    inside the box in uniform random directions.

    Parameters
    ----------
    rng : numpy.random.Generator
    n : int
    bbox : pair of 3-sequences
        ``(bbox_min, bbox_max)``.
    inside_fraction : float
        Share of rays starting inside the box, in [0, 1].
    """
    lo, hi = np.asarray(bbox[0], dtype=np.float64), np.asarray(bbox[1], dtype=np.float64)
    centre, radius = 0.5 * (lo + hi), 0.75 * np.linalg.norm(hi - lo)
    o = rng.normal(size=(n, 3))
    o = centre + radius * o / np.linalg.norm(o, axis=1, keepdims=True)
    d = rng.uniform(lo, hi, size=(n, 3)) - o
    m = int(round(n * inside_fraction))
    o[:m] = rng.uniform(lo, hi, size=(m, 3))
    d[:m] = rng.normal(size=(m, 3))
    return o, d / np.linalg.norm(d, axis=1, keepdims=True)


def camera_rays(sensor):
    """Pixel-centre primary rays of a Mitsuba sensor, as float64 numpy arrays.

    Parameters
    ----------
    sensor : mitsuba.Sensor
        Any sensor of a JIT variant (e.g. ``llvm_ad_rgb``).

    Returns
    -------
    o, d : numpy.ndarray
        World-space origins and unit directions, shape ``(H * W, 3)`` in row-major pixel
        order (index ``y * W + x``), where ``(W, H) = sensor.film().crop_size()``;
        use :func:`film_shape` for ``(H, W)``.

    Notes
    -----
    Uses ``sensor.sample_ray`` at the film positions ``((x + 0.5) / W, (y + 0.5) / H)``
    with a centred aperture sample, the same mapping Mitsuba's sampling integrators use
    for the crop window.
    """
    # the only Mitsuba-dependent helper: imported here so the rest needs no variant
    import drjit as dr
    import mitsuba as mi

    w, h = (int(v) for v in sensor.film().crop_size())
    idx = dr.arange(mi.UInt32, w * h)
    pos = mi.Point2f((mi.Float(idx % w) + 0.5) / w, (mi.Float(idx // w) + 0.5) / h)
    ray, _ = sensor.sample_ray(0.0, 0.0, pos, mi.Point2f(0.5, 0.5))
    return to_numpy(ray.o), to_numpy(ray.d)


def film_shape(sensor):
    """``(H, W)`` of a sensor's film crop window, the image shape of :func:`camera_rays`."""
    w, h = (int(v) for v in sensor.film().crop_size())
    return h, w


def shade(normals, hit, d):
    """The fixed simple shading used identically for every method's images.

    ``ambient + headlight * |n · d̂| + key * max(0, n_f · L)`` with n_f the normal turned
    toward the viewer and L = ``settings.REFERENCE_LIGHT_DIR`` (world space, normalized);
    background (``hit`` false) is 0.

    Parameters
    ----------
    normals : numpy.ndarray
        Shape ``(n, 3)``, unit normals (any orientation).
    hit : numpy.ndarray of bool
        Shape ``(n,)``.
    d : numpy.ndarray
        Ray directions, shape ``(n, 3)``.

    Returns
    -------
    numpy.ndarray
        Grey values in [0, 1], shape ``(n,)``.
    """
    n = np.asarray(normals, dtype=np.float64)
    d = np.asarray(d, dtype=np.float64)
    dn = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    nd = np.sum(n * dn, axis=1)
    facing = n * np.where(nd > 0.0, -1.0, 1.0)[:, None]
    light = np.asarray(settings.REFERENCE_LIGHT_DIR, dtype=np.float64)
    light = light / np.linalg.norm(light)
    a, h, k = settings.REFERENCE_SHADING_WEIGHTS
    value = a + h * np.abs(nd) + k * np.maximum(facing @ light, 0.0)
    return np.where(np.asarray(hit, dtype=bool), np.clip(value, 0.0, 1.0), 0.0)


def reference_images(surface, o, d, shape, tmax=np.inf, bbox_min=None, bbox_max=None, to_world=None, sphere=None):
    """Reference depth / normal / hit / shaded images of a view.

    Parameters
    ----------
    surface : Surface
        The surface (object space).
    o, d : numpy.ndarray
        World-space rays, shape ``(H * W, 3)`` (e.g. from :func:`camera_rays`).
    shape : tuple of int
        ``(H, W)``.
    tmax : float, optional
        Largest ray parameter.
    bbox_min, bbox_max : sequence of 3 floats, optional
        Object-space region of interest; default ``surface.bbox``.
    to_world : array_like, optional
        4x4 object-to-world matrix (affine); identity if omitted. Rays are mapped to object
        space with its inverse, which preserves the ray parameter t.
    sphere : (center, radius), optional
        Object-space ball as the region of interest instead of the box.

    Returns
    -------
    dict
        ``hit`` (H, W) bool; ``depth`` (H, W) ray parameter t (world distance for unit
        world directions), ``inf`` on misses; ``normal`` (H, W, 3) world-space unit
        normals (normalized gradient, zero on misses); ``position`` (H, W, 3) world-space
        hit points (NaN on misses); ``shaded`` (H, W) from :func:`shade`.
    """
    o = np.asarray(o, dtype=np.float64)
    d = np.asarray(d, dtype=np.float64)
    h, w = (int(v) for v in shape)
    if o.shape != (h * w, 3) or d.shape != (h * w, 3):
        raise ValueError(f"reference_images: o and d must have shape ({h * w}, 3) for shape {shape}, "
                         f"got {o.shape} and {d.shape}")
    m = np.eye(4) if to_world is None else np.asarray(to_world, dtype=np.float64)
    inv = np.linalg.inv(m)
    o_obj = o @ inv[:3, :3].T + inv[:3, 3]
    d_obj = d @ inv[:3, :3].T
    t, hit = reference_intersect(surface, o_obj, d_obj, tmax, bbox_min, bbox_max, sphere)
    p_obj = o_obj + np.where(hit, t, 0.0)[:, None] * d_obj
    n_obj = reference_normals(surface, p_obj)
    n_world = n_obj @ inv[:3, :3]  # inverse-transpose: n_w = inv^T n_o (row vectors)
    n_world /= np.maximum(np.linalg.norm(n_world, axis=1, keepdims=True), 1e-300)
    n_world = np.where(hit[:, None], n_world, 0.0)
    position = np.where(hit[:, None], o + np.where(hit, t, 0.0)[:, None] * d, np.nan)
    return {
        "hit": hit.reshape(h, w),
        "depth": t.reshape(h, w),
        "normal": n_world.reshape(h, w, 3),
        "position": position.reshape(h, w, 3),
        "shaded": shade(n_world, hit, d).reshape(h, w),
    }
