"""Tests of the certified first-root isolator and of adaptive segments (``mitsuba_algebraic.intersect.isolate``).

References are independent of the code under test: polynomials are built from known roots or
random coefficients in float64 with numpy (``numpy.polynomial``), ray hits come from the float64
reference intersector (``reference.reference_intersect``) and from the closed-form sphere.
"""
import drjit as dr
import mitsuba as mi
import numpy as np
import pytest
from numpy.polynomial import polynomial as npoly

from mitsuba_algebraic import numerics as polyutils
from mitsuba_algebraic.bases import bernstein
from mitsuba_algebraic.evidence import rays, reference
from mitsuba_algebraic.intersect import isolate, march, segments
from mitsuba_algebraic.surfaces import presets

MODES = ("single", "uniform", "adaptive")


def _fit_float32(poly64_values, double=False):
    """Round float64 samples to float32 and fit them (in float64 if ``double``: the fit and the
    search are precision-generic); the value error is the true rounding."""
    vals32 = poly64_values.astype(np.float32)
    err = np.abs(vals32.astype(np.float64) - poly64_values).max(axis=0)
    Float = mi.Float64 if double else mi.Float
    coeffs, rounding = isolate.certified_fit([Float(v) for v in vals32])
    return coeffs, Float(err), rounding


def _samples_from_roots(roots, scale=1.0):
    """Values of ``scale * prod(s - r)`` at the Chebyshev–Lobatto nodes, shape (N+1, lanes)."""
    nodes = polyutils.chebyshev_lobatto_nodes(roots.shape[1])
    return np.stack([scale * np.prod(x - roots, axis=1) for x in nodes])


def _real_roots_in_unit(coeffs64):
    """Sorted real roots in [0, 1] of a float64 monomial polynomial (numpy companion matrix)."""
    r = npoly.polyroots(coeffs64)
    r = r[np.abs(r.imag) < 1e-9].real
    return np.sort(r[(r >= 0.0) & (r <= 1.0)])


def test_fit_matrix_interpolates_bernstein_form():
    # M inverts the Bernstein collocation matrix: fitting the basis values returns the identity.
    for n in (2, 6, 12):
        nodes = polyutils.chebyshev_lobatto_nodes(n)
        h = bernstein.bern_basis_matrix(n, nodes)
        np.testing.assert_allclose(isolate.fit_matrix(n) @ h, np.eye(n + 1), atol=1e-9)


def test_amplification_is_non_increasing_and_starts_at_the_fit_norm():
    for n in (3, 6, 10):
        rho = isolate.amplification(n)
        assert all(a >= b for a, b in zip(rho, rho[1:]))
        # Level 0 is ||M||_inf (times the documented 1 % margin).
        assert rho[0] == pytest.approx(np.abs(isolate.fit_matrix(n)).sum(axis=1).max() * 1.01)
        # Deep nodes see the sample errors roughly like point values (Lebesgue-constant size).
        assert rho[-1] < 4.0


def test_escalation_resolves_rays_past_singular_points():
    # Endrass' octic has 168 nodes; float32 f cancels heavily near them (f_abs >> |f|), so the
    # float32 bound leaves many grazing rays "possible". The float64 escalation must resolve
    # them without losing a hit (measured: no extra hit on these rays; 0.47 % of camera rays
    # were extra hits before the escalation).
    surface = presets.get("endrass_octic")
    origin, direction = _random_rays(surface.bbox, 2000, np.random.default_rng(21))
    origin, direction = origin.astype(np.float32).astype(np.float64), direction.astype(np.float32).astype(np.float64)
    _, hit_ref = reference.reference_intersect(surface, origin, direction)
    _, hit = _first_hit(surface, origin, direction, "adaptive", "float32")
    assert not np.any(hit_ref & ~hit)
    assert np.mean(hit & ~hit_ref) <= 0.002


def test_certified_empty_never_discards_a_sign_changing_root():
    rng = np.random.default_rng(5)
    lanes, n = 3000, 6
    roots = rng.uniform(-0.5, 1.5, (lanes, n))
    # A third of the lanes get a cluster (t - a)(t - a - eps) q(t) with eps down to 1e-6.
    a = rng.uniform(0.0, 1.0, lanes)
    eps = 10.0 ** rng.uniform(-6, -2, lanes)
    cluster = np.arange(lanes) % 3 == 0
    roots[cluster, 0], roots[cluster, 1] = a[cluster], a[cluster] + eps[cluster]
    coeffs, err, rounding = _fit_float32(_samples_from_roots(roots))
    s, status = isolate.first_root(coeffs, err, rounding)
    status, s = status.numpy(), s.numpy()
    inside = (roots >= 0.0) & (roots <= 1.0)
    # Odd number of roots in [0, 1] <=> sign change between p(0) and p(1); any simple root inside
    # changes sign (all roots here are simple).
    has_root = inside.any(axis=1)
    assert not np.any((status == isolate.Status.EMPTY) & has_root)
    # A possible root is never reported after the first true root (everything left of it was
    # certified empty; 1e-6 covers the ulp-size node overlaps).
    first = np.where(inside, roots, np.inf).min(axis=1)
    possible = status == isolate.Status.POSSIBLE
    assert np.all(s[possible] <= first[possible] + 1e-6)
    # Certified roots are the first one. The tolerance: a float32 value error e moves a root of
    # a cluster of width w by about e / |p'| ~ e / w; 2e-3 covers the 1e-6 clusters.
    found = status == isolate.Status.ROOT
    assert np.all(np.abs(s[found] - first[found]) < 2e-3)
    assert np.median(np.abs(s[found] - first[found])) < 1e-6


def test_random_coefficient_polynomials_agree_with_numpy_roots():
    rng = np.random.default_rng(11)
    lanes, n = 2000, 8
    mono = rng.normal(size=(lanes, n + 1))
    nodes = polyutils.chebyshev_lobatto_nodes(n)
    values = np.stack([npoly.polyval(x, mono.T) for x in nodes])
    coeffs, err, rounding = _fit_float32(values)
    s, status = isolate.first_root(coeffs, err, rounding)
    s, status = s.numpy(), status.numpy()
    firsts = np.array([(_real_roots_in_unit(c)[:1].tolist() or [np.inf])[0] for c in mono])
    has = np.isfinite(firsts)
    assert not np.any((status == isolate.Status.EMPTY) & has)
    found = (status == isolate.Status.ROOT) & has
    # Float32 accuracy: the polynomials are O(1) on [0, 1], so the root error is ~u / |p'|.
    err_s = np.abs(s[found] - firsts[found])
    assert np.quantile(err_s, 0.99) < 1e-4 and np.median(err_s) < 1e-6
    assert found.sum() > 0.95 * has.sum()


@pytest.mark.parametrize("double", (False, True))
def test_two_roots_closer_than_the_march_step_are_resolved(double):
    rng = np.random.default_rng(3)
    lanes, step = 2000, 0.005
    # Both roots inside one march step [j step, (j+1) step]: no sign change between steps.
    j = rng.integers(10, 190, lanes)
    a = (j + rng.uniform(0.05, 0.15, lanes)) * step
    delta = rng.uniform(0.4, 0.8, lanes) * step
    roots = np.stack([a, a + delta, rng.uniform(1.2, 2.0, lanes), rng.uniform(-1.0, -0.2, lanes)], axis=1)
    coeffs, err, rounding = _fit_float32(_samples_from_roots(roots, scale=10.0), double)
    s, status = isolate.first_root(coeffs, err, rounding)
    coeffs32 = [mi.Float(c) for c in coeffs]
    _, found = march.march_first_root(lambda x: bernstein.bern_evaluate(coeffs32, x), 0.0, 1.0, step,
                                      dr.full(mi.Bool, True, lanes))
    assert not np.any(found.numpy())
    s, status = s.numpy(), status.numpy()
    # Never missed; an isolated pair returns its first root; a node that cannot be resolved above
    # the error bound is a possible root, reported at its left end: never after the first root.
    assert np.all(status != isolate.Status.EMPTY)
    root = status == isolate.Status.ROOT
    np.testing.assert_allclose(s[root], a[root], atol=1e-5)
    assert np.all(s[~root] <= a[~root] + 1e-6) and np.all(s[~root] > a[~root] - 0.05)
    # Between the roots |p| ~ 10 (delta/2)^2 ~ 1e-5. A float64 search is limited only by the
    # samples' float32 rounding (~1e-7 here): nearly all pairs are isolated (the rest sit within
    # the resolution E/|p'| ~ 1e-5 of a dyadic split point). A float32 search adds coefficient
    # rounding ~u ||M|| max|f| ~ 1e-5, the size of |p| itself: most pairs are possible roots.
    if double:
        assert root.mean() > 0.99
        assert np.all(s[~root] > a[~root] - 1e-4)


def _random_rays(box, count, rng):
    """Rays from outside the box towards random points inside it (float64 numpy)."""
    lo, hi = np.asarray(box[0]), np.asarray(box[1])
    centre, radius = 0.5 * (lo + hi), 0.5 * np.linalg.norm(hi - lo)
    u = rng.normal(size=(count, 3))
    origin = centre + 2.0 * radius * u / np.linalg.norm(u, axis=1)[:, None]
    target = rng.uniform(lo, hi, (count, 3))
    direction = target - origin
    return origin, direction / np.linalg.norm(direction, axis=1)[:, None]


def _clipped(surface, origin, direction):
    """``(o, d, t_near, t_far, valid)``: the rays on Dr.Jit, clipped to the surface's box."""
    o, d = rays.to_vector(origin), rays.to_vector(direction)
    return (o, d) + tuple(segments.clip_ray(o, d, float("inf"), *surface.bbox, True))


def _first_hit(surface, origin, direction, mode, precision=None):
    o, d, t_near, t_far, valid = _clipped(surface, origin, direction)
    t, hit = isolate.first_hit(surface, o, d, t_near, t_far, valid, mode, precision=precision)
    return t.numpy(), hit.numpy()


@pytest.fixture(params=("float64", "float32"))
def precision(request):
    """Both sample precisions (``settings.ISOLATE_SAMPLE_PRECISION``)."""
    return request.param


@pytest.mark.parametrize("name", presets.names())
def test_presets_never_lose_a_reference_hit(name, precision):
    surface = presets.get(name)
    origin, direction = _random_rays(surface.bbox, 400, np.random.default_rng(len(name)))
    # The float32 rays are what the engine sees; give the reference the same rays.
    origin, direction = origin.astype(np.float32).astype(np.float64), direction.astype(np.float32).astype(np.float64)
    t_ref, hit_ref = reference.reference_intersect(surface, origin, direction)
    t, hit = _first_hit(surface, origin, direction, "adaptive", precision)
    assert not np.any(hit_ref & ~hit)
    # Extra hits are possible roots where |f| is below the certified error bound even from
    # float64 samples (grazing rays, rays past the singular points of the degree >= 8 presets);
    # common hits agree to float32 accuracy. Measured on 3000 such rays per preset of degree
    # >= 6, either precision: no extra hit (2.75 % on endrass_octic before the float64
    # escalation); the limit leaves room for 2 rays.
    assert np.mean(hit == hit_ref) >= 0.995
    both = hit & hit_ref
    assert np.median(np.abs(t[both] - t_ref[both])) < 1e-5


@pytest.mark.parametrize("mode", MODES)
def test_sphere_hits_match_closed_form(mode):
    surface = presets.get("sphere")
    rng = np.random.default_rng(7)
    origin, direction = _random_rays(surface.bbox, 2000, rng)
    origin[:200] = rng.uniform(-0.5, 0.5, (200, 3))  # rays starting inside the sphere
    origin, direction = origin.astype(np.float32).astype(np.float64), direction.astype(np.float32).astype(np.float64)
    t, hit = _first_hit(surface, origin, direction, mode)
    # |o + t d|^2 = 1 with |d| = 1: t = -b -+ sqrt(b^2 - c); the first root >= t_near.
    b = np.sum(origin * direction, axis=1)
    c = np.sum(origin * origin, axis=1) - 1.0
    disc = b * b - c
    root = np.sqrt(np.maximum(disc, 0.0))
    t_ref = np.where(-b - root >= 0.0, -b - root, -b + root)
    hit_ref = (disc > 0.0) & (t_ref >= 0.0)
    grazing = np.abs(disc) < 1e-4
    assert np.all((hit == hit_ref)[~grazing])
    both = hit & hit_ref & ~grazing
    np.testing.assert_allclose(t[both], t_ref[both], atol=1e-4)


def test_first_hit_runs_inside_a_symbolic_loop():
    surface = presets.get("torus")
    origin, direction = _random_rays(surface.bbox, 256, np.random.default_rng(1))
    o, d, t_near, t_far, valid = _clipped(surface, origin, direction)
    expected, _ = isolate.first_hit(surface, o, d, t_near, t_far, valid, "adaptive")

    def body(i, t):
        t_i, _ = isolate.first_hit(surface, o, d, t_near, t_far, valid, "adaptive")
        return i + 1, dr.minimum(t, t_i)

    _, t = dr.while_loop((mi.UInt32(0), dr.full(mi.Float, float("inf"), 256)), lambda i, t: i < 2, body)
    np.testing.assert_array_equal(t.numpy(), expected.numpy())


def test_stats_count_the_work():
    surface = presets.get("barth_sextic")
    origin, direction = _random_rays(surface.bbox, 500, np.random.default_rng(2))
    o, d, t_near, t_far, valid = _clipped(surface, origin, direction)
    t, hit, stats = isolate.first_hit_counted(surface, o, d, t_near, t_far, valid, "adaptive")
    fits = stats.fits.numpy()
    assert np.all(fits[valid.numpy()] >= 1)
    np.testing.assert_array_equal(stats.f_evals.numpy(), fits * (surface.degree + 1))
    assert np.all(stats.splits.numpy() >= fits)
    # Every isolated hit is refined (at least one evaluation), misses are not.
    bern = stats.bern_evals.numpy()
    assert np.all(bern[~hit.numpy()] == 0) and np.median(bern[hit.numpy()]) >= 1
    # Counting does not change the answer.
    t_plain, hit_plain = isolate.first_hit(surface, o, d, t_near, t_far, valid, "adaptive")
    np.testing.assert_array_equal(t.numpy(), t_plain.numpy())
    np.testing.assert_array_equal(hit.numpy(), hit_plain.numpy())


def test_unknown_segment_mode_error_bound_and_precision_are_rejected():
    surface = presets.get("sphere")
    o, d = mi.Vector3f(0, 0, -3), mi.Vector3f(0, 0, 1)
    t_near, t_far, valid = segments.clip_ray(o, d, float("inf"), *surface.bbox, True)
    with pytest.raises(ValueError, match="uniform"):
        isolate.first_hit(surface, o, d, t_near, t_far, valid, "bogus")
    with pytest.raises(ValueError, match="sample"):
        isolate.first_hit(surface, o, d, t_near, t_far, valid, "adaptive", error_bound="bogus")
    with pytest.raises(ValueError, match="float64, float32"):
        isolate.first_hit(surface, o, d, t_near, t_far, valid, "adaptive", precision="half")


@pytest.mark.parametrize("name", ("barth_sextic", "endrass_octic", "sarti_dodecic"))
def test_sample_error_bounds_cover_the_float32_evaluation(name):
    surface = presets.get(name)
    origin, direction = _random_rays(surface.bbox, 4000, np.random.default_rng(9))
    o32, d32 = origin.astype(np.float32), direction.astype(np.float32)
    t_near, t_far, valid = segments.clip_ray(mi.Vector3f(*[mi.Float(o32[:, i]) for i in range(3)]),
                                             mi.Vector3f(*[mi.Float(d32[:, i]) for i in range(3)]),
                                             float("inf"), *surface.bbox, True)
    keep = valid.numpy()
    o32, d32 = o32[keep], d32[keep]
    t0, t1 = t_near.numpy()[keep], t_far.numpy()[keep]
    o = [mi.Float(o32[:, i]) for i in range(3)]
    d = [mi.Float(d32[:, i]) for i in range(3)]
    seg = isolate.segment_error(surface, o, d, mi.Float(t0), mi.Float(t1))
    span = (t1 - t0).astype(np.float32)
    for x in (0.0, 0.3, 0.77, 1.0):
        t32 = (t0 + x * (t1 - t0)).astype(np.float32)
        value, error = isolate.sample(surface, o, d, mi.Float(t32))
        # Exact f at the exact point o + t d of the float32 inputs (float64 is exact enough:
        # its own error is ~1e-16 f_abs, far below the float32 bound).
        p = o32.astype(np.float64) + t32.astype(np.float64)[:, None] * d32.astype(np.float64)
        exact = surface.evaluate(p[:, 0], p[:, 1], p[:, 2])
        actual = np.abs(value.numpy() - exact)
        assert np.all(actual <= error.numpy())
        assert np.all(actual <= seg.numpy())
        # sample_relative's t is t0 + x span in float64.
        rel_value, rel = isolate.sample_relative(surface, o, d, mi.Float(t0), mi.Float(span), x)
        t64 = t0.astype(np.float64) + x * span.astype(np.float64)
        p = o32.astype(np.float64) + t64[:, None] * d32.astype(np.float64)
        exact = surface.evaluate(p[:, 0], p[:, 1], p[:, 2])
        assert np.all(np.abs(rel_value.numpy() - exact) <= rel.numpy())
    # The per-segment bound (one f_abs from the samples' largest coordinates) covers every
    # sample's float32 error and is never below the per-sample bound of any of them.
    nodes = (0.0, 0.3, 0.77, 1.0)
    values, seg_rel = isolate.sample_relative_segment(surface, o, d, mi.Float(t0), mi.Float(span), nodes)
    for x, value in zip(nodes, values):
        _, rel = isolate.sample_relative(surface, o, d, mi.Float(t0), mi.Float(span), x)
        t64 = t0.astype(np.float64) + x * span.astype(np.float64)
        p = o32.astype(np.float64) + t64[:, None] * d32.astype(np.float64)
        exact = surface.evaluate(p[:, 0], p[:, 1], p[:, 2])
        assert np.all(np.abs(value.numpy() - exact) <= seg_rel.numpy())
        assert np.all(rel.numpy() <= seg_rel.numpy())


@pytest.mark.parametrize("name", ("barth_sextic", "endrass_octic", "sarti_dodecic"))
def test_float64_sample_bound_covers_the_float64_evaluation(name):
    # The default precision's samples: point, f and the bound in float64. Reference: f at the
    # exact point in numpy longdouble (64-bit mantissa, 2^11 times finer than float64; the
    # point's float64 rounding alone is bounded by u' = 2^-38 of its size), term by term.
    if np.finfo(np.longdouble).nmant < 63:
        pytest.skip("numpy longdouble is not extended precision on this platform")
    surface = presets.get(name)
    origin, direction = _random_rays(surface.bbox, 2000, np.random.default_rng(19))
    o, d, t_near, t_far, valid = _clipped(surface, origin, direction)
    keep = valid.numpy()
    o = [mi.Float(c.numpy()[keep]) for c in o]
    d = [mi.Float(c.numpy()[keep]) for c in d]
    t0, span = mi.Float(t_near.numpy()[keep]), mi.Float((t_far - t_near).numpy()[keep])
    nodes = tuple(float(x) for x in polyutils.chebyshev_lobatto_nodes(surface.degree))
    values, bound = isolate.sample_relative_segment(surface, o, d, t0, span, nodes, wide=True)
    ld = np.longdouble
    o_l = [c.numpy().astype(ld) for c in o]
    d_l = [c.numpy().astype(ld) for c in d]
    for x, value in zip(nodes, values):
        t = t0.numpy().astype(ld) + ld(x) * span.numpy().astype(ld)
        p = [oc + t * dc for oc, dc in zip(o_l, d_l)]
        exact = sum(ld(c) * p[0] ** i * p[1] ** j * p[2] ** k for (i, j, k), c in surface.terms.items())
        actual = np.abs(value.numpy().astype(ld) - exact)
        assert np.all(actual <= bound.numpy().astype(ld))


def test_adaptive_removes_false_possible_roots_of_single_fits(precision):
    # One fit of the whole extent of Endrass' octic leaves possible roots (rays past its singular
    # points) that refits from local samples resolve. Measured on these 3000 rays: 89 extra hits
    # with single, none with adaptive, in either precision.
    surface = presets.get("endrass_octic")
    origin, direction = _random_rays(surface.bbox, 3000, np.random.default_rng(4))
    origin, direction = origin.astype(np.float32).astype(np.float64), direction.astype(np.float32).astype(np.float64)
    _, hit_ref = reference.reference_intersect(surface, origin, direction)
    false_hits = {}
    for mode in ("single", "adaptive"):
        _, hit = _first_hit(surface, origin, direction, mode, precision)
        assert not np.any(hit_ref & ~hit)
        false_hits[mode] = np.sum(hit & ~hit_ref)
    assert false_hits["adaptive"] <= 3 < false_hits["single"]


@pytest.mark.parametrize("error_bound", ("sample", "segment"))
def test_other_error_bound_modes_never_lose_a_hit(error_bound):
    surface = presets.get("barth_sextic")
    origin, direction = _random_rays(surface.bbox, 1000, np.random.default_rng(6))
    origin, direction = origin.astype(np.float32).astype(np.float64), direction.astype(np.float32).astype(np.float64)
    t_ref, hit_ref = reference.reference_intersect(surface, origin, direction)
    o, d, t_near, t_far, valid = _clipped(surface, origin, direction)
    t, hit = isolate.first_hit(surface, o, d, t_near, t_far, valid, "adaptive", error_bound=error_bound,
                               precision="float32")
    t, hit = t.numpy(), hit.numpy()
    assert not np.any(hit_ref & ~hit)
    both = hit & hit_ref
    assert np.median(np.abs(t[both] - t_ref[both])) < 1e-5


@pytest.mark.parametrize("mode", MODES)
def test_intersect_dispatches_to_the_isolator(mode):
    from mitsuba_algebraic import intersect
    from mitsuba_algebraic.intersect import methods
    surface = presets.get("sphere")
    origin, direction = _random_rays(surface.bbox, 1000, np.random.default_rng(8))
    origin = origin.astype(np.float32).astype(np.float64)
    direction = (2.5 * direction).astype(np.float32).astype(np.float64)  # not unit length
    tmax = np.where(np.arange(1000) % 4 == 0, 0.5, np.inf)  # some rays end before the sphere
    method = methods.Isolate(segments=mode)
    o, d = rays.to_vector(origin), rays.to_vector(direction)
    t, hit = intersect.intersect(surface, method, o, d, mi.Float(tmax), *surface.bbox)
    t, hit = t.numpy(), hit.numpy()
    # |o + t d| = 1: a t^2 + 2 b t + c = 0, first root.
    a = np.sum(direction * direction, axis=1)
    b = np.sum(origin * direction, axis=1)
    c = np.sum(origin * origin, axis=1) - 1.0
    disc = b * b - a * c
    t_ref = (-b - np.sqrt(np.maximum(disc, 0.0))) / a
    hit_ref = (disc > 0.0) & (t_ref <= tmax)
    grazing = np.abs(disc) < 1e-4 * a
    assert np.all((hit == hit_ref)[~grazing])
    both = hit & hit_ref & ~grazing
    np.testing.assert_allclose(t[both], t_ref[both], atol=1e-4)


def test_adaptive_segments_need_the_isolator():
    from mitsuba_algebraic.intersect import methods
    with pytest.raises(ValueError, match="segments.*isolate"):
        methods.method_from(basis="bernstein", segments="adaptive", root_finder="march")


def test_isolator_takes_only_the_bernstein_basis():
    from mitsuba_algebraic.intersect import methods
    assert methods.method_from(root_finder="isolate") == methods.method_from(root_finder="isolate", basis="bernstein")
    with pytest.raises(ValueError, match="basis"):
        methods.method_from(basis="chebyshev", root_finder="isolate")
    with pytest.raises(ValueError, match="basis"):
        methods.method_from(basis="direct", root_finder="isolate")
