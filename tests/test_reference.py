"""Validation of the float64 reference intersector (``mitsuba_algebraic.evidence.reference``).

The reference is the ground truth of every accuracy figure, so it is checked here against
references that share none of its code: numpy's own Chebyshev root finder, closed-form
sphere roots, ``numpy.roots`` on a hand-built torus quartic, and a very fine float64
sign-change march of the Barth sextic written out by hand (paper, equation (1)).
"""
import numpy as np
import numpy.polynomial.chebyshev as npc
import pytest

from mitsuba_algebraic.evidence import reference
from mitsuba_algebraic.surfaces import presets

PHI = (1.0 + 5.0 ** 0.5) / 2.0
BOX = ((-2.0, -2.0, -2.0), (2.0, 2.0, 2.0))


class NumpySurface:
    """Test double with the Surface interface the reference uses (degree, bbox,
    numpy evaluate / gradient), built from hand-written lambdas."""

    def __init__(self, f, grad, degree, bbox=BOX):
        self._f, self._grad, self.degree, self.bbox = f, grad, degree, bbox

    def evaluate(self, x, y, z):
        return self._f(x, y, z)

    def gradient(self, x, y, z):
        return self._grad(x, y, z)


def _barth(x, y, z):
    p = PHI ** 2
    sextic = 4 * (p * x * x - y * y) * (p * y * y - z * z) * (p * z * z - x * x)
    return sextic - (1 + 2 * PHI) * (x * x + y * y + z * z - 1) ** 2


def _barth_gradient(x, y, z):
    p, k = PHI ** 2, 1 + 2 * PHI
    a, b, c, r = p * x * x - y * y, p * y * y - z * z, p * z * z - x * x, x * x + y * y + z * z - 1
    return (4 * (2 * p * x * b * c - 2 * x * a * b) - 4 * k * r * x,
            4 * (-2 * y * b * c + 2 * p * y * a * c) - 4 * k * r * y,
            4 * (-2 * z * a * c + 2 * p * z * a * b) - 4 * k * r * z)


SPHERE = NumpySurface(lambda x, y, z: x * x + y * y + z * z - 1.0, lambda x, y, z: (2 * x, 2 * y, 2 * z), 2)
TORUS_R, TORUS_r = 1.0, 0.4
TORUS = NumpySurface(
    lambda x, y, z: (x * x + y * y + z * z + TORUS_R ** 2 - TORUS_r ** 2) ** 2 - 4 * TORUS_R ** 2 * (x * x + y * y),
    lambda x, y, z: tuple(4 * (x * x + y * y + z * z + TORUS_R ** 2 - TORUS_r ** 2) * v - s * 8 * TORUS_R ** 2 * v
                          for v, s in ((x, 1), (y, 1), (z, 0))),
    4, bbox=((-1.5, -1.5, -0.5), (1.5, 1.5, 0.5)))
BARTH = NumpySurface(_barth, _barth_gradient, 6)


def _random_rays(rng, n, radius=4.0, spread=1.5, inside_fraction=0.25, centre=(0.0, 0.0, 0.0)):
    """Unit-direction rays from a sphere of ``radius`` around ``centre`` toward uniform
    points of the cube ``centre +- spread``; the first ``inside_fraction`` start uniformly
    inside that cube in uniform random directions."""
    centre = np.asarray(centre, dtype=np.float64)
    o = rng.normal(size=(n, 3))
    o *= radius / np.linalg.norm(o, axis=1, keepdims=True)
    d = rng.uniform(-spread, spread, size=(n, 3)) - o
    m = int(n * inside_fraction)
    o[:m] = rng.uniform(-spread, spread, size=(m, 3))
    d[:m] = rng.normal(size=(m, 3))
    return centre + o, d / np.linalg.norm(d, axis=1, keepdims=True)


def _sphere_roots(o, d):
    """Both roots of |o + t d|^2 = 1 for unit d (stable form), NaN where none."""
    b = np.sum(o * d, axis=1)
    c = np.sum(o * o, axis=1) - 1.0
    disc = b * b - c
    sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
    q = -b - np.copysign(sq, b)
    r1, r2 = q, c / q
    return np.minimum(r1, r2), np.maximum(r1, r2), disc


def test_fit_matrix_recovers_chebyshev_coefficients_of_random_polynomials():
    """Interpolation on 2N+2 first-kind Chebyshev points is exact for degree <= N
    (compared with numpy.polynomial.chebyshev.chebval)."""
    rng = np.random.default_rng(1)
    for degree in (1, 2, 6, 12, 20):
        c = rng.normal(size=(50, degree + 1))
        count = 2 * degree + 2
        x = reference.chebyshev_nodes(count)
        values = npc.chebval(x, c.T)  # (50, count)
        fitted = values @ reference.chebyshev_fit_matrix(degree, count).T
        # round-off of a sum of count terms of size ~|c|: 1e-13 absolute is ~100 ulp
        np.testing.assert_allclose(fitted, c, atol=1e-13 * np.abs(c).sum(axis=1, keepdims=True).max())


def test_candidates_match_numpy_chebroots():
    """Batched colleague-matrix roots equal numpy's chebroots (real roots in [-1, 1])."""
    rng = np.random.default_rng(2)
    for degree in (1, 2, 3, 6, 10):
        c = rng.normal(size=(40, degree + 1))
        cand = reference.chebyshev_candidates(c)
        for row in range(c.shape[0]):
            roots = npc.chebroots(c[row])
            real = np.sort(roots[(np.abs(roots.imag) <= 1e-5) & (np.abs(roots.real) <= 1.0)].real)
            got = cand[row][np.isfinite(cand[row]) & (np.abs(cand[row]) <= 1.0)]
            assert got.shape == real.shape
            # both are eigenvalues of the same well-scaled matrix: agreement to ~1e-10
            np.testing.assert_allclose(got, real, atol=1e-9)


def test_candidates_drop_roundoff_leading_coefficients():
    """A degree-6 array whose true degree is 2 yields exactly the degree-2 roots."""
    c = np.zeros((1, 7))
    c[0, :3] = npc.chebfromroots([-0.5, 0.25])
    c[0, 6] = 1e-17
    cand = reference.chebyshev_candidates(c)
    np.testing.assert_allclose(cand[0][np.isfinite(cand[0])], [-0.5, 0.25], atol=1e-14)


def test_clip_to_box_handles_axis_parallel_rays_and_inside_origins():
    o = np.array([[-3.0, 0.0, 0.0], [0.0, 0.0, 0.0], [-3.0, 2.5, 0.0], [-3.0, 2.0, 0.0], [3.0, 0.0, 0.0]])
    d = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -2.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    t_near, t_far, valid = reference.clip_to_box(o, d, np.inf, *BOX)
    np.testing.assert_array_equal(valid, [True, True, False, True, False])
    np.testing.assert_allclose(t_near[valid], [1.0, 0.0, 1.0])
    np.testing.assert_allclose(t_far[valid], [5.0, 1.0, 5.0])
    _, t_far, _ = reference.clip_to_box(o[:1], d[:1], 2.0, *BOX)
    assert t_far[0] == 2.0


def test_clip_to_sphere_matches_the_quadratic_formula():
    rng = np.random.default_rng(4)
    o = rng.uniform(-4, 4, (3000, 3))
    d = rng.uniform(-1.5, 1.5, (3000, 3)) - o
    d[::7] *= 3.0  # not unit length
    centre, radius = np.array([0.5, -0.25, 0.1]), 1.7
    t_near, t_far, valid = reference.clip_to_sphere(o, d, np.inf, centre, radius)
    q = o - centre
    a, b, c = np.sum(d * d, axis=1), np.sum(q * d, axis=1), np.sum(q * q, axis=1) - radius ** 2
    disc = b * b - a * c
    r0 = np.maximum((-b - np.sqrt(np.maximum(disc, 0))) / a, 0.0)
    r1 = (-b + np.sqrt(np.maximum(disc, 0))) / a
    expected = (disc >= 0) & (r0 <= r1)
    assert expected.sum() > 1000 and (~expected).sum() > 100
    np.testing.assert_array_equal(valid, expected)
    np.testing.assert_allclose(t_near[valid], r0[valid], atol=1e-12)
    np.testing.assert_allclose(t_far[valid], r1[valid], atol=1e-12)
    _, t_far2, _ = reference.clip_to_sphere(o, d, 0.5, centre, radius)
    assert np.all(t_far2[valid] <= 0.5)


def test_plane_clipped_to_a_sphere_is_a_disc():
    """f = z in the ball of radius 1 about the origin: the first hit is the plane exactly where the
    ray crosses it within |(x, y)| < 1, else none."""
    plane = NumpySurface(lambda x, y, z: z, lambda x, y, z: (0 * x, 0 * y, 0 * z + 1), 1)
    rng = np.random.default_rng(6)
    xy = rng.uniform(-1.6, 1.6, (3000, 2))
    o = np.column_stack([xy + rng.uniform(-0.3, 0.3, (3000, 2)), np.full(3000, 2.5)])
    d = np.column_stack([xy, np.zeros(3000)]) - o
    t, hit = reference.reference_intersect(plane, o, d, sphere=((0.0, 0.0, 0.0), 1.0))
    inside = np.linalg.norm(xy, axis=1) < 1.0
    assert inside.sum() > 500 and (~inside).sum() > 500
    np.testing.assert_array_equal(hit, inside)
    np.testing.assert_allclose(t[hit], 1.0, atol=1e-12)  # o + 1 * d = (xy, 0)
    with pytest.raises(ValueError, match="not both"):
        reference.reference_intersect(plane, o, d, np.inf, *BOX, sphere=((0.0, 0.0, 0.0), 1.0))


def test_sphere_first_hits_match_closed_form():
    """Random rays (a quarter starting inside the box, some inside the sphere): hit/miss
    equals the sign of the discriminant and t equals the smallest root >= 0 to 1e-12
    (both are double-precision results for |t| <= 6; rays with |disc| < 1e-9 are
    tangent to double precision and excluded)."""
    rng = np.random.default_rng(3)
    o, d = _random_rays(rng, 4000)
    t, hit = reference.reference_intersect(SPHERE, o, d, np.inf, *BOX)
    r1, r2, disc = _sphere_roots(o, d)
    expected = np.where(r1 >= 0, r1, np.where(r2 >= 0, r2, np.inf))
    clear = np.abs(disc) > 1e-9
    np.testing.assert_array_equal(hit[clear], np.isfinite(expected[clear]))
    both = clear & hit
    assert both.sum() > 1000
    np.testing.assert_allclose(t[both], expected[both], rtol=0, atol=1e-12)
    inside = np.sum(o * o, axis=1) < 1.0
    assert inside.sum() > 50 and np.all(hit[inside])  # rays starting inside find the exit
    t3, hit3 = reference.reference_intersect(SPHERE, o, 3.0 * d, np.inf, *BOX)  # d need not be unit
    np.testing.assert_array_equal(hit3, hit)
    np.testing.assert_allclose(3.0 * t3[hit], t[hit], atol=1e-12)


def test_sphere_grazing_rays_are_classified_by_impact_parameter():
    """Rays passing at distance 1 -/+ 1e-6 from the centre hit/miss; the two roots of the
    hitting ones are 2 sqrt(2e-6) ~ 3e-3 apart, far above the merge tolerance. An exactly
    tangent ray (double root) may go either way, but if it hits it hits at the tangent
    point to within sqrt(eps)."""
    rng = np.random.default_rng(4)
    n = 500
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(u, rng.normal(size=(n, 3)))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    for b, should_hit in ((1.0 - 1e-6, True), (1.0 + 1e-6, False)):
        o = b * v - 3.0 * u
        t, hit = reference.reference_intersect(SPHERE, o, u, np.inf, *BOX)
        assert np.all(hit == should_hit)
        if should_hit:
            np.testing.assert_allclose(t, 3.0 - np.sqrt(1.0 - b * b), atol=1e-9)
    t, hit = reference.reference_intersect(SPHERE, v - 3.0 * u, u, np.inf, *BOX)
    assert np.all(np.abs(t[hit] - 3.0) < 1e-7)


def test_tmax_limits_the_extent():
    o = np.array([[0.0, 0.0, -3.0]] * 3)
    d = np.array([[0.0, 0.0, 1.0]] * 3)
    t, hit = reference.reference_intersect(SPHERE, o, d, np.array([1.5, 2.5, np.inf]), *BOX)
    np.testing.assert_array_equal(hit, [False, True, True])
    np.testing.assert_allclose(t[1:], [2.0, 2.0], atol=1e-14)


def _torus_quartic(o, d):
    """Coefficients (highest first) of the torus implicit along one ray, by hand."""
    a = np.array([d @ d, 2 * o @ d, o @ o + TORUS_R ** 2 - TORUS_r ** 2])
    w = np.array([d[0] ** 2 + d[1] ** 2, 2 * (o[0] * d[0] + o[1] * d[1]), o[0] ** 2 + o[1] ** 2])
    return np.polysub(np.polymul(a, a), 4 * TORUS_R ** 2 * w)


def test_torus_first_hits_match_numpy_roots_of_the_exact_quartic():
    """Against numpy.roots on the hand-built quartic: equal hit/miss and t to 1e-8 on
    rays whose quartic has no nearly-double root in the extent (|Im| or gap < 1e-3;
    numpy.roots loses half the digits there, so those are tangent-ish and skipped)."""
    rng = np.random.default_rng(5)
    o, d = _random_rays(rng, 2000, radius=3.0, spread=1.3)
    t, hit = reference.reference_intersect(TORUS, o, d, np.inf, *TORUS.bbox)
    t_near, t_far, valid = reference.clip_to_box(o, d, np.inf, *TORUS.bbox)
    checked = 0
    for i in range(o.shape[0]):
        roots = np.roots(_torus_quartic(o[i], d[i]))
        if not valid[i]:
            assert not hit[i]
            continue
        near = roots[(roots.real > t_near[i] - 1e-3) & (roots.real < t_far[i] + 1e-3)]
        real = np.sort(near[np.abs(near.imag) < 1e-3].real)
        if np.any(np.abs(near.imag) < 1e-3) and (np.any((np.abs(near.imag) > 0) & (np.abs(near.imag) < 1e-3))
                                                  or np.any(np.diff(real) < 1e-3)
                                                  or np.any(np.abs(real - t_near[i]) < 1e-6)):
            continue
        checked += 1
        inside = real[(real >= t_near[i]) & (real <= t_far[i])]
        assert hit[i] == (inside.size > 0), i
        if inside.size:
            assert abs(t[i] - inside[0]) < 1e-8, i
    assert checked > 0.95 * valid.sum() and hit.sum() > 500


def _fine_march(f, o, d, t_near, t_far, step, block=512):
    """Plain float64 sign-change march of f with the given step, then bisection to
    double precision. Returns (t, hit)."""
    n = o.shape[0]
    t_hit = np.full(n, np.inf)
    todo = np.nonzero(t_far > t_near)[0]
    start = t_near.copy()
    prev = f(*(o + start[:, None] * d).T)
    lo_b, hi_b = np.zeros(n), np.zeros(n)
    k0 = 0
    while todo.size:
        k = k0 + np.arange(1, block + 1)
        ts = np.minimum(start[todo, None] + step * k[None, :], t_far[todo, None])
        p = o[todo, None, :] + ts[..., None] * d[todo, None, :]
        vals = f(p[..., 0], p[..., 1], p[..., 2])
        seq = np.concatenate([prev[todo, None], vals], axis=1)
        change = np.sign(seq[:, :-1]) * np.sign(seq[:, 1:]) <= 0
        found = change.any(axis=1)
        j = np.argmax(change, axis=1)
        tprev = np.concatenate([np.where(k0 == 0, start[todo], start[todo] + step * k0)[:, None], ts], axis=1)
        lo_b[todo[found]] = tprev[found, j[found]]
        hi_b[todo[found]] = tprev[found, j[found] + 1]
        t_hit[todo[found]] = 0.0
        prev[todo] = vals[:, -1]
        finished = found | (ts[:, -1] >= t_far[todo])
        todo = todo[~finished]
        k0 += block
    sel = np.isfinite(t_hit)
    lo, hi = lo_b[sel], hi_b[sel]
    os, ds = o[sel], d[sel]
    f_lo = np.sign(f(*(os + lo[:, None] * ds).T))
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        same = np.sign(f(*(os + mid[:, None] * ds).T)) == f_lo
        lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
    t_hit[sel] = np.where(f_lo == 0, lo_b[sel], 0.5 * (lo + hi))
    return t_hit, np.isfinite(t_hit)


def _explain_march_disagreements(o, d, t, hit, tm, hm, step):
    """Rays where the march is not at the reference root; asserts each is a root pair
    the march stepped over. Returns their count.

    Every march hit must be a reference hit (the march brackets a real sign change of f).
    Where the reference root comes first (or alone), the march stepped over a root pair
    closer than one step: checked by evaluating f directly (it changes sign between just
    before the reference root and the midpoint to the next reference root), and that next
    root lies within one step."""
    assert np.all(hit[hm])
    dt = np.full(t.shape, np.inf)
    dt[hm] = np.abs(t[hm] - tm[hm])
    odd = hit & ~(hm & (dt < 1e-9))  # bisection to 60 halvings of the step: ~1e-13
    if odd.any():
        eps_t = 1e-9
        o2 = o[odd] + (t[odd] + eps_t)[:, None] * d[odd]
        t_next, h_next = reference.reference_intersect(BARTH, o2, d[odd], np.inf, *BOX)
        assert np.all(h_next) and np.all(t_next + eps_t < step)
        before = _barth(*(o[odd] + (t[odd] - eps_t)[:, None] * d[odd]).T)
        between = _barth(*(o[odd] + (t[odd] + eps_t + 0.5 * t_next)[:, None] * d[odd]).T)
        assert np.all(np.sign(before) != np.sign(between))
        assert np.all(~hm[odd] | (tm[odd] > t[odd]))
    return int(odd.sum())


@pytest.fixture(scope="module")
def barth_rays():
    rng = np.random.default_rng(6)
    o, d = _random_rays(rng, 2000, radius=4.0, spread=1.6)
    t, hit = reference.reference_intersect(BARTH, o, d, np.inf, *BOX)
    t_near, t_far, _ = reference.clip_to_box(o, d, np.inf, *BOX)
    return o, d, t, hit, t_near, t_far


def test_barth_sextic_agrees_with_a_fine_float64_march(barth_rays):
    """Barth sextic (hand-written equation (1)) on 2000 random rays (a quarter starting
    inside the box) vs a float64 sign-change march with step 1e-4 plus bisection: the same
    hits at the same t (< 1e-9), up to at most 0.5 % of rays where the march stepped over
    a sheet thinner than 1e-4 (explained ray by ray; in practice none on these rays)."""
    o, d, t, hit, t_near, t_far = barth_rays
    tm, hm = _fine_march(_barth, o, d, t_near, t_far, 1e-4)
    assert hit.sum() > 800
    assert _explain_march_disagreements(o, d, t, hit, tm, hm, 1e-4) <= 0.005 * o.shape[0]


def test_coarse_march_misses_only_thin_root_pairs_the_reference_resolves(barth_rays):
    """With a coarse step (0.05) the march steps over thin parts of the Barth sextic; every
    such ray is a reference root pair closer than the step (so the reference is right and
    the march wrong there), and there are some."""
    o, d, t, hit, t_near, t_far = barth_rays
    tm, hm = _fine_march(_barth, o, d, t_near, t_far, 0.05)
    assert _explain_march_disagreements(o, d, t, hit, tm, hm, 0.05) > 0


def test_barth_preset_is_equation_1_and_gives_the_same_reference_hits(barth_rays):
    """The package's Surface (numpy side) works with the reference and equals the
    hand-written equation (1): same hits, t to 1e-12 (different float64 evaluation order)."""
    o, d, t, hit, _, _ = barth_rays
    surface = presets.get("barth_sextic")
    p = np.random.default_rng(9).uniform(-2, 2, size=(1000, 3))
    np.testing.assert_allclose(surface.evaluate(*p.T) / surface.scale, _barth(*p.T), rtol=1e-12, atol=1e-11)
    tp, hp = reference.reference_intersect(surface, o, d, np.inf, *BOX)
    np.testing.assert_array_equal(hp, hit)
    np.testing.assert_allclose(tp[hit], t[hit], atol=1e-12)


@pytest.mark.parametrize("name", ["clebsch_cubic", "kummer_quartic", "togliatti_quintic", "endrass_octic",
                                  "barth_decic", "sarti_dodecic"])
def test_reference_matches_a_fine_march_on_presets_of_degree_3_to_12(name):
    """200 random rays per preset (a quarter inside its box) against the step-1e-4 float64
    march of surface.evaluate: identical hits and t to 1e-9, except rays where the march
    stepped over a sheet thinner than its step (at most 2 of 200 rays)."""
    surface = presets.get(name)
    lo, hi = (np.asarray(v, dtype=np.float64) for v in surface.bbox)
    half = 0.5 * (hi - lo).min()  # inside rays and targets in the largest centred cube
    o, d = _random_rays(np.random.default_rng(10), 200, radius=1.5 * np.linalg.norm(0.5 * (hi - lo)),
                        spread=half, centre=0.5 * (lo + hi))
    t, hit = reference.reference_intersect(surface, o, d)
    t_near, t_far, _ = reference.clip_to_box(o, d, np.inf, lo, hi)
    tm, hm = _fine_march(surface.evaluate, o, d, t_near, t_far, 1e-4)
    assert np.all(hit[hm]) and hit.sum() > 50
    dt = np.full(200, np.inf)
    dt[hm] = np.abs(t[hm] - tm[hm])
    assert np.sum(hit & ~(dt < 1e-9)) <= 2


def test_barth_along_a_direction_where_the_sextic_form_vanishes():
    """Along d = (1, phi, 0)/|.| the degree-6 part of f vanishes (phi^2 x^2 = y^2), so g has
    degree < 6 and the top Chebyshev coefficients are round-off; the reference must trim
    them and still match the fine march."""
    rng = np.random.default_rng(7)
    d = np.tile(np.array([1.0, PHI, 0.0]) / np.hypot(1.0, PHI), (300, 1))
    o = rng.uniform(-1.6, 1.6, size=(300, 3)) - 2.5 * d
    t, hit = reference.reference_intersect(BARTH, o, d, np.inf, *BOX)
    t_near, t_far, _ = reference.clip_to_box(o, d, np.inf, *BOX)
    tm, hm = _fine_march(_barth, o, d, t_near, t_far, 1e-4)
    both = hit & hm
    agree = (hit == hm)
    agree[both] = np.abs(t[both] - tm[both]) < 1e-9
    assert hit.sum() > 100 and agree.mean() > 0.99


def test_normals_are_unit_gradients():
    p = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.6, 0.8, 0.0], [0.0, 0.0, 0.0]])
    n = reference.reference_normals(SPHERE, p)
    np.testing.assert_allclose(n[:3], p[:3], atol=1e-15)
    np.testing.assert_array_equal(n[3], 0.0)  # singular point: zero gradient


def test_shade_is_orientation_independent_and_black_on_misses():
    rng = np.random.default_rng(8)
    n = rng.normal(size=(100, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    d = rng.normal(size=(100, 3))
    hit = rng.uniform(size=100) < 0.7
    s = reference.shade(n, hit, d)
    np.testing.assert_array_equal(s, reference.shade(-n, hit, d))
    assert np.all(s[~hit] == 0.0) and np.all((s[hit] > 0.0) & (s[hit] <= 1.0))


def test_camera_rays_and_reference_images_of_a_translated_sphere():
    """Pixel-centre rays from a Mitsuba perspective sensor looking down -z at a sphere
    moved to (0.3, 0, 0) by to_world: the centre ray's depth matches the closed form, and
    depths agree with the same sphere written in world coordinates."""
    mi = pytest.importorskip("mitsuba")
    sensor = mi.load_dict({
        "type": "perspective", "fov": 40,
        "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 5], target=[0, 0, 0], up=[0, 1, 0]),
        "film": {"type": "hdrfilm", "width": 33, "height": 17},
    })
    o, d = reference.camera_rays(sensor)
    shape = reference.film_shape(sensor)
    assert shape == (17, 33) and o.shape == (17 * 33, 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-6)
    # origins lie on the near-clip plane, on the line through the camera centre along d
    np.testing.assert_allclose(np.cross(o - [0.0, 0.0, 5.0], d), 0.0, atol=1e-6)
    to_world = np.eye(4)
    to_world[0, 3] = 0.3
    images = reference.reference_images(SPHERE, o, d, shape, to_world=to_world)
    moved = NumpySurface(lambda x, y, z: (x - 0.3) ** 2 + y * y + z * z - 1.0,
                         lambda x, y, z: (2 * (x - 0.3), 2 * y, 2 * z), 2, bbox=((-1.7, -2, -2), (2.3, 2, 2)))
    direct = reference.reference_images(moved, o, d, shape)
    np.testing.assert_array_equal(images["hit"], direct["hit"])
    np.testing.assert_allclose(images["depth"][images["hit"]], direct["depth"][direct["hit"]], atol=1e-12)
    np.testing.assert_allclose(images["normal"], direct["normal"], atol=1e-12)
    centre = 8 * 33 + 16  # the ray through the image centre is the optical axis
    r1, _, _ = _sphere_roots(o[centre:centre + 1] - [0.3, 0, 0], d[centre:centre + 1])
    assert abs(images["depth"].ravel()[centre] - r1[0]) < 1e-12
    assert images["hit"].ravel()[centre] and not images["hit"][0, 0]
    assert images["shaded"].shape == shape and images["shaded"][0, 0] == 0.0
