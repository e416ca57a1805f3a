"""Stability suite: measured facts about where each intersection method fails and where it holds.

Every figure is measured against the float64 reference (``reference.reference_intersect``) on the
very same float32-rounded rays, never against the engine itself. Thresholds sit a factor of about
three (or several binomial standard deviations) away from the values measured on llvm_ad_rgb when
the suite was written (quoted in each docstring), so a test fails when the behaviour it pins down
changes, not on noise. Ray counts are small (a few thousand) to keep the file under a minute.

Shorthand: ``|Δt|`` is the absolute ray-parameter error on rays both the method and the reference
hit (unit directions, object-space units); a ray is *wrong* when the hit/miss verdict differs or
``|Δt|`` exceeds ``WRONG_DT`` (the method answered a different root); ``w`` is the reference's
distance from the first root to the next one along the ray (the thickness of the first sheet).
"""

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from mitsuba_algebraic import bases as basis_module
from mitsuba_algebraic import intersect, settings
from mitsuba_algebraic.evidence import reference
from mitsuba_algebraic.intersect import isolate, methods, segments
from mitsuba_algebraic.surfaces import presets

STEP = settings.DEFAULT_STEP
#: |Δt| above which a hit is a wrong answer: 0.2 march steps, far above float32 root errors
#: (< 1e-4 here) and far below sheet spacings that a march resolves (> 1 step). Stricter on
#: purpose than ``settings.COMPARE_WRONG_SHEET`` (two steps), which the compare tool and
#: ``scripts/engine_accuracy.py`` use to count hits on another sheet.
WRONG_DT = 1e-3
PHI = (1 + 5 ** 0.5) / 2
SQRT2 = 2 ** 0.5


def _f32(a):
    return np.asarray(a, dtype=np.float64).astype(np.float32).astype(np.float64)


def _method(basis, segments="uniform", step=STEP):
    """The paper's march in ``basis`` (``direct``: the direct march; ``segments`` then unused)."""
    return methods.Direct(step=step) if basis == "direct" else methods.March(basis=basis, segments=segments, step=step)


ALL = [(b, s) for b in basis_module.names() for s in ("single", "uniform")] + [("direct", "single")]


def _engine(surface, method, o, d, bbox=None):
    """The engine on float32 rays (numpy float64 in, numpy float64 t and bool hit out)."""
    lo, hi = surface.bbox if bbox is None else bbox
    oo = mi.Point3f(*(mi.Float(o[:, i]) for i in range(3)))
    dd = mi.Vector3f(*(mi.Float(d[:, i]) for i in range(3)))
    t, hit = intersect.intersect(surface, method, oo, dd, mi.Float(np.inf), tuple(lo), tuple(hi))
    dr.eval(t, hit)
    return np.array(t, dtype=np.float64), np.array(hit, dtype=bool)


def _view(eye, target, fov, width, height):
    sensor = mi.load_dict({"type": "perspective", "fov": fov,
                           "to_world": mi.ScalarTransform4f().look_at(origin=eye, target=target, up=(0, 0, 1)),
                           "film": {"type": "hdrfilm", "width": width, "height": height}})
    o, d = reference.camera_rays(sensor)
    return _f32(o), _f32(d)


def _random_rays(seed, n, bbox, inside_fraction):
    """``reference.random_rays`` rounded to float32 (the rays both the engine and the reference see)."""
    o, d = reference.random_rays(np.random.default_rng(seed), n, bbox, inside_fraction)
    return _f32(o), _f32(d)

def _sheet_thickness(surface, o, d, t_ref, hit_ref, bbox=None):
    """``w``: reference distance from the first root to the next (inf if none or no hit)."""
    lo, hi = surface.bbox if bbox is None else bbox
    eps = 1e-9
    w = np.full(hit_ref.shape, np.inf)
    idx = np.nonzero(hit_ref)[0]
    t2, h2 = reference.reference_intersect(surface, o[idx] + (t_ref[idx] + eps)[:, None] * d[idx], d[idx],
                                           np.inf, lo, hi)
    w[idx] = np.where(h2, t2 + eps, np.inf)
    return w


def _wrong(t, hit, t_ref, hit_ref):
    with np.errstate(invalid="ignore"):
        return (hit != hit_ref) | (hit & hit_ref & (np.abs(t - t_ref) > WRONG_DT))


def _abs_dt(t, hit, t_ref, hit_ref):
    both = hit & hit_ref
    return np.abs(t[both] - t_ref[both])


# --- single vs multi segment: the paper's Figure 2 close-up ------------------------------------
@pytest.fixture(scope="module")
def barth_closeup():
    """The Barth sextic close-up of Figure 2 (nodes, thin parts), 64x36 pixel rays, with reference."""
    s = presets.get("barth_sextic")
    o, d = _view((0.0, -3.2, 0.6), (0.0, 0.0, 0.3), 20.0, 64, 36)
    t_ref, hit_ref = reference.reference_intersect(s, o, d)
    return s, o, d, t_ref, hit_ref


@pytest.mark.parametrize("basis", basis_module.names())
def test_single_segment_fit_loses_accuracy_on_barth_closeup_where_uniform_segments_hold(barth_closeup, basis):
    """Single-segment fits are less accurate than unit-length multi-segment fits, in every basis.

    Measured (p99 |Δt| single / uniform): monomial 8.5e-4 / 2.9e-6, Bernstein 1.3e-5 / 1.1e-6,
    Lagrange 1.1e-5 / 1.1e-6, Chebyshev 1.8e-5 / 1.5e-6 (direct march 7e-7). Asserted: single's p99
    is at least 4x uniform's (measured 10-300x), and uniform's p99 stays within 5e-6 (its
    measured worst 2.9e-6, i.e. a few float32 ulps of t ~ 3 plus the march's refinement): the fit
    error, not the root finder, is what a single segment adds. Both verdicts agree with the
    reference on hit/miss (no wrong sheets) except monomial single (0.1 % of pixels).
    """
    s, o, d, t_ref, hit_ref = barth_closeup
    p99 = {}
    for seg in ("single", "uniform"):
        t, hit = _engine(s, _method(basis, seg), o, d)
        p99[seg] = np.percentile(_abs_dt(t, hit, t_ref, hit_ref), 99)
        assert np.mean(hit != hit_ref) <= (0.005 if basis == "monomial" and seg == "single" else 0.0)
    assert p99["single"] >= 4 * p99["uniform"], p99
    assert p99["uniform"] <= 5e-6, p99


def test_monomial_single_segment_is_the_noisy_one_on_barth_closeup(barth_closeup):
    """The paper's Figure 1: the monomial single-segment fit is visibly noisy, the other bases are not.

    Measured median |Δt|: monomial single 8.3e-5; Bernstein / Lagrange / Chebyshev single 4e-7 - 1e-6.
    Asserted: monomial single's median is >= 1e-5 (a visible depth/normal error at this zoom) and
    >= 10x every other basis' single-segment median (measured 80-200x).
    """
    s, o, d, t_ref, hit_ref = barth_closeup
    med = {b: np.median(_abs_dt(*_engine(s, _method(b, "single"), o, d), t_ref, hit_ref)) for b in basis_module.names()}
    assert med["monomial"] >= 1e-5, med
    for b in basis_module.names():
        if b != "monomial":
            assert med["monomial"] >= 10 * med[b], med


# --- far from the origin ----------------------------------------------------------------------
@pytest.fixture(scope="module")
def kummer_far():
    """The Kummer quartic at the origin and its expanded translate to x = 20, each seen by the same
    48x27 camera moved along, with the float64 references:
    ``(base, far, (o0, d0, t0_ref, h0_ref), (o1, d1, t1_ref, h1_ref))``."""
    base = presets.get("kummer_quartic")
    far = base.translated((20.0, 0.0, 0.0), name=f"{base.name}+20.0")
    eye, width, height = np.array([0.5, -1.6, 0.6]) * np.linalg.norm(np.subtract(*base.bbox)), 48, 27
    o0, d0 = _view(tuple(eye), (0.0, 0.0, 0.0), 40.0, width, height)
    o1, d1 = _view(tuple(eye + [20.0, 0.0, 0.0]), (20.0, 0.0, 0.0), 40.0, width, height)
    t0_ref, h0_ref = reference.reference_intersect(base, o0, d0)
    t1_ref, h1_ref = reference.reference_intersect(far, o1, d1)
    return base, far, (o0, d0, t0_ref, h0_ref), (o1, d1, t1_ref, h1_ref)


def test_far_from_origin_float32_f_degrades_every_method_alike_not_the_monomial_basis(kummer_far):
    """Moving the Kummer quartic to x = 20 costs accuracy in float32 f, equally for every basis.

    The surface is the expanded equation of the translated quartic (coefficients up to 1.6e5 that
    cancel to O(1) near the surface), viewed by the same camera moved along. Measured median |Δt|
    (48x27 view): at the origin 3.4e-7 - 6.8e-7 for every method; at x = 20 1.7e-4 (direct march)
    and 2.7e-4 - 2.9e-4 (every fitted basis, single or uniform; monomial / Chebyshev ratio 1.0).
    The fits are ~1.6x the direct march because they sample f at N + 1 points and interpolate
    between them, the march compares signs of f itself. Segment fits are done in the
    segment-local parameter s in [0, 1], so the monomial basis' conditioning does not depend on
    where the segment lies: what degrades is f itself, evaluated in float32 from expanded
    monomials, which every method samples. Asserted: (a) the float64 reference of the translated
    equation equals the reference of the original on the shifted rays (the ground truth is intact);
    (b) the direct march's median grows >= 30x (measured ~440x); (c) every fitted method's median at
    x = 20 is within 3x of the direct march's; (d) monomial / Chebyshev within [0.5, 2].
    """
    base, far, (o0, d0, t0_ref, h0_ref), (o1, d1, t1_ref, h1_ref) = kummer_far
    t1_shift, h1_shift = reference.reference_intersect(base, o1 - [20.0, 0.0, 0.0], d1)
    assert h1_ref.mean() > 0.2 and np.array_equal(h1_ref, h1_shift)
    np.testing.assert_allclose(t1_ref[h1_ref], t1_shift[h1_ref], atol=1e-8)

    def median(surface, o, d, t_ref, h_ref, basis, seg):
        return np.median(_abs_dt(*_engine(surface, _method(basis, seg), o, d), t_ref, h_ref))

    near_direct = median(base, o0, d0, t0_ref, h0_ref, "direct", "single")
    far_direct = median(far, o1, d1, t1_ref, h1_ref, "direct", "single")
    assert far_direct >= 30 * near_direct, (near_direct, far_direct)
    far_fit = {(b, s): median(far, o1, d1, t1_ref, h1_ref, b, s)
               for b in basis_module.names() for s in ("single", "uniform")}
    for key, value in far_fit.items():
        assert far_direct / 3 <= value <= 3 * far_direct, (key, value, far_direct)
    for seg in ("single", "uniform"):
        ratio = far_fit["monomial", seg] / far_fit["chebyshev", seg]
        assert 0.5 <= ratio <= 2.0, (seg, ratio)


def test_far_from_origin_the_isolator_keeps_its_accuracy_with_float64_samples(kummer_far):
    """The same translated Kummer quartic through ``root_finder="isolate"``: with float64 samples of
    f (the default) the isolator does not degrade, with float32 samples it degrades like the march.

    This pins the cause found above on f's float32 evaluation. Measured median |Δt| (48x27 view):
    float64 samples 2.9e-7 at the origin and 3.5e-7 at x = 20, the direct march 1.7e-4 at x = 20;
    float32 samples (``precision="float32"``) 3.2e-7 and 7.9e-5 (at x = 50 they escalate to float64
    and recover, 4.4e-7). Asserted, with room for a few-fold variation: float64 far <= 3x its near
    and <= 1/30 of the direct march far; float32 far >= 30x its near; no hit/miss mismatch at x = 20
    for either precision (the certificate loses no root).
    """
    base, far, (o0, d0, t0_ref, h0_ref), (o1, d1, t1_ref, h1_ref) = kummer_far

    def isolate_median(surface, o, d, t_ref, h_ref, precision):
        oo = mi.Point3f(*(mi.Float(o[:, i]) for i in range(3)))
        dd = mi.Vector3f(*(mi.Float(d[:, i]) for i in range(3)))
        t_near, t_far, valid = segments.clip_ray(oo, dd, float("inf"), *surface.bbox, True)
        t, hit = isolate.first_hit(surface, oo, dd, t_near, t_far, valid, "adaptive", precision=precision)
        t, hit = np.array(t, dtype=np.float64), np.array(hit, dtype=bool)
        assert np.array_equal(hit, h_ref), precision
        return np.median(_abs_dt(t, hit, t_ref, h_ref))

    far_direct = np.median(_abs_dt(*_engine(far, _method("direct", "single"), o1, d1), t1_ref, h1_ref))
    near64, far64 = (isolate_median(base, o0, d0, t0_ref, h0_ref, "float64"),
                     isolate_median(far, o1, d1, t1_ref, h1_ref, "float64"))
    assert far64 <= 3 * near64 and far64 <= far_direct / 30, (near64, far64, far_direct)
    near32, far32 = (isolate_median(base, o0, d0, t0_ref, h0_ref, "float32"),
                     isolate_median(far, o1, d1, t1_ref, h1_ref, "float32"))
    assert far32 >= 30 * near32, (near32, far32)


# --- thin features and the march step ---------------------------------------------------------
@pytest.fixture(scope="module")
def decic_rays():
    """4000 random rays at the Barth decic (degree 10, thin spikes) with reference and sheet thickness."""
    s = presets.get("barth_decic")
    o, d = _random_rays(7, 4000, s.bbox, 0.0)
    t_ref, hit_ref = reference.reference_intersect(s, o, d)
    return s, o, d, t_ref, hit_ref, _sheet_thickness(s, o, d, t_ref, hit_ref)


@pytest.mark.parametrize("basis, segments", [("direct", "single"), ("chebyshev", "uniform"), ("lagrange", "uniform")])
def test_coarse_step_misses_thin_features_that_a_fine_step_catches(decic_rays, basis, segments):
    """Marching with step 0.05 steps over first sheets 0.01-0.04 thick; step 0.005 catches them all.

    On the Barth decic about 3 % of random rays' first sheet is 0.01-0.04 thick (measured 193 of
    6000). A fixed-step march lands a sample inside a sheet of thickness w with probability about
    w / step (random phase), so step 0.05 catches about half of them (measured 0.59 for the direct
    march and the uniform fits alike) and step 0.005 < w catches all (measured 1.0). Asserted: fine
    step catches >= 98 %, coarse step <= 80 % (> 4 binomial standard deviations from 0.59).
    """
    s, o, d, t_ref, hit_ref, w = decic_rays
    thin = (w > 0.01) & (w < 0.04)
    assert thin.sum() >= 60
    caught = {}
    for step in (0.005, 0.05):
        t, hit = _engine(s, _method(basis, segments, step), o, d)
        caught[step] = np.mean((hit & ~_wrong(t, hit, t_ref, hit_ref))[thin])
    assert caught[0.005] >= 0.98, caught
    assert caught[0.05] <= 0.80, caught


# --- high degree ------------------------------------------------------------------------------
@pytest.fixture(scope="module", params=["barth_decic", "sarti_dodecic"])
def high_degree(request):
    s = presets.get(request.param)
    o, d = _random_rays(11, 2000, s.bbox, 0.25)
    t_ref, hit_ref = reference.reference_intersect(s, o, d)
    return s, o, d, t_ref, hit_ref


def test_high_degree_single_segment_fits_fail_where_uniform_segments_and_direct_hold(high_degree):
    """Degree 10 and 12: every basis fails on one segment per ray; unit segments fix all of them.

    Measured share of wrong rays (hit/miss differs or wrong sheet), 2000 random rays, 25 % starting
    inside: single segment monomial 25 % / 30 % (decic / dodecic), Bernstein 3 % / 2.3 %, Lagrange
    2.7 % / 2.1 %, Chebyshev 3.4 % / 2.5 %; uniform segments and the direct march 0 / 0 (with p99
    |Δt| <= 2e-4). Asserted: single >= 1 % for every basis, monomial single >= 3x Chebyshev single
    (measured 7-12x), uniform and direct <= 0.25 % (5 rays).
    """
    s, o, d, t_ref, hit_ref = high_degree
    wrong = {(b, g): np.mean(_wrong(*_engine(s, _method(b, g), o, d), t_ref, hit_ref)) for b, g in ALL}
    for b in basis_module.names():
        assert wrong[b, "single"] >= 0.01, (s.name, b, wrong)
        assert wrong[b, "uniform"] <= 0.0025, (s.name, b, wrong)
    assert wrong["direct", "single"] <= 0.0025, wrong
    assert wrong["monomial", "single"] >= 3 * wrong["chebyshev", "single"], wrong


def _isolate_methods():
    """``isolate`` in every segmenting scheme it accepts (empty if no such root finder is registered)."""
    out = {}
    for seg in ("single", "uniform", "adaptive"):
        try:
            out[seg] = methods.Isolate(segments=seg)
        except ValueError:
            continue
    return out


@pytest.mark.skipif(not _isolate_methods(), reason="no 'isolate' root finder registered")
def test_high_degree_isolate_never_misses_a_crossing_and_adaptive_segments_help_most(high_degree):
    """The certified isolator (issue 5) on degree 10 / 12: no lost roots; fewer wrong answers the
    finer its segments adapt.

    Measured with the isolator as of 13:05: false misses 0 of 2000 rays in every scheme (its
    "empty" verdict is certified); wrong rays single / uniform / adaptive 53 / 21 / 1.9 % (decic)
    and 65 / 35 / 14 % (dodecic), all of them early "possible roots" (false or too-early hits where
    f is within its error bound of zero), which adaptive refits from fresh samples mostly remove
    (adaptive: 0 false hits; its remaining wrong rays hit an earlier near-zero of f).
    Asserted: false misses <= 1 ray in 2000 in every scheme; wrong share adaptive <= uniform <=
    single (adaptive is the automatic splitting rule the paper asks for; it must not do worse
    than the paper's unit segments).
    """
    s, o, d, t_ref, hit_ref = high_degree
    wrong = {}
    for seg, method in _isolate_methods().items():
        t, hit = _engine(s, method, o, d)
        assert np.sum(hit_ref & ~hit) <= 1, (s.name, seg, np.sum(hit_ref & ~hit))
        wrong[seg] = np.mean(_wrong(t, hit, t_ref, hit_ref))
    order = [wrong[k] for k in ("adaptive", "uniform", "single") if k in wrong]
    assert order == sorted(order), (s.name, wrong)


# --- grazing rays -----------------------------------------------------------------------------
def test_grazing_rays_on_the_sphere_hold_down_to_the_step_then_miss_never_false_hit():
    """Rays passing at distance b from the unit sphere's centre: chord c = 2 sqrt(1 - b²).

    Measured, 200 random rays per gap 1 - b: c = 0.028 (1 - b = 1e-4, 5.7 steps) every method hits
    every ray, median |Δt| 1.1e-6 (direct) to 8e-6 (monomial single), the root's sensitivity
    1/|g'| = 1/c times f's float32 noise; c = 0.0028 (1 - b = 1e-6, 0.57 steps) 47-50 % are
    missed by every method (a march lands inside the chord with probability c / step = 0.57);
    rays passing 1e-6 and 1e-4 outside: no hits. Asserted: c = 0.028 all hit with median |Δt| <=
    3e-5; c = 0.0028 miss share in [0.25, 0.75]; outside no hit at all (a false hit there would be a
    sign change invented by rounding).
    """
    s = presets.get("sphere")
    rng = np.random.default_rng(3)
    gaps = (-1e-4, -1e-6, 1e-6, 1e-4)
    n = 200
    d = rng.normal(size=(n * len(gaps), 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    u = np.cross(d, rng.normal(size=d.shape))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    b = np.repeat(1.0 + np.array(gaps), n)
    o, d = _f32(b[:, None] * u - 2.5 * d), _f32(d)
    t_ref, hit_ref = reference.reference_intersect(s, o, d)
    group = np.repeat(np.arange(len(gaps)), n)
    assert hit_ref[group == 0].all() and hit_ref[group == 1].all() and not hit_ref[group >= 2].any()
    for basis, seg in ALL:
        t, hit = _engine(s, _method(basis, seg), o, d)
        g0 = group == 0
        assert hit[g0].all(), (basis, seg)
        assert np.median(np.abs(t[g0] - t_ref[g0])) <= 3e-5, (basis, seg)
        assert 0.25 <= np.mean(~hit[group == 1]) <= 0.75, (basis, seg, np.mean(~hit[group == 1]))
        assert not hit[group >= 2].any(), (basis, seg)


# --- rays starting inside the region ----------------------------------------------------------
def test_rays_starting_inside_the_region_agree_with_the_reference():
    """Rays whose origin is inside the box (t_near = 0) on the Barth sextic: 3000 random origins
    and directions plus 1000 rays from the centre (inside the central cell, f < 0).

    Measured: hit/miss agreement 100 % for every method except monomial single (99.97 %); p99 |Δt|
    with uniform segments 1.7e-6 - 3.8e-6, direct 1.4e-6, single segments 1e-5 - 7e-4. Asserted:
    agreement >= 99.8 % for all, p99 |Δt| <= 1e-5 for uniform segments and the direct march (the
    close-up test's float32 level), no wrong sheets for them.
    """
    s = presets.get("barth_sextic")
    o, d = _random_rays(5, 3000, s.bbox, 1.0)
    rng = np.random.default_rng(6)
    dc = rng.normal(size=(1000, 3))
    o = np.concatenate([o, np.zeros((1000, 3))])
    d = np.concatenate([d, _f32(dc / np.linalg.norm(dc, axis=1, keepdims=True))])
    assert s.evaluate(0.0, 0.0, 0.0) < 0
    t_ref, hit_ref = reference.reference_intersect(s, o, d)
    assert 0.15 < hit_ref.mean() < 0.9
    for basis, seg in ALL:
        t, hit = _engine(s, _method(basis, seg), o, d)
        assert np.mean(hit == hit_ref) >= 0.998, (basis, seg)
        if seg == "uniform" or basis == "direct":
            assert np.percentile(_abs_dt(t, hit, t_ref, hit_ref), 99) <= 1e-5, (basis, seg)
            assert not _wrong(t, hit, t_ref, hit_ref).any(), (basis, seg)


# --- near singular points ---------------------------------------------------------------------
NODES = {
    "barth_sextic": [(1, 1, 1), (0, 0, 1), (1 / PHI, PHI, 0), (PHI / 2, -0.5 / PHI, 0.5)],
    "cayley_cubic": [(0, SQRT2, 1), (0, -SQRT2, 1), (SQRT2, 0, -1), (-SQRT2, 0, -1)],
}


@pytest.mark.parametrize("name", sorted(NODES))
def test_near_nodes_every_method_fails_exactly_where_the_root_pair_is_closer_than_the_step(name):
    """Rays passing 1e-3 from a node (Barth's dodecahedron / edge-midpoint nodes, Cayley's four).

    Near an ordinary double point the surface is a double cone, so a ray through its axis region
    crosses two nappes a distance w ~ δ apart. Measured (1500 rays, δ = 1e-3): rays whose first
    sheet is w >= 2 steps thick are answered correctly by uniform segments and the direct march
    (wrong share <= 0.1 %); rays with w < step / 2 are answered wrongly by every method, the direct
    march included (33-79 %: the march steps over the pair and reports a later sheet or a miss).
    Asserted: w >= 2 steps wrong share <= 0.5 % for uniform and direct; w < step / 2 wrong share
    >= 25 % for every method (no basis fixes what the fixed step misses). Rays exactly through a
    node are not tested: there the root is double and even the reference's crossing verdict is
    decided by float32 rounding of the ray.
    """
    s = presets.get(name)
    rng = np.random.default_rng(5)
    n, delta = 1500, 1e-3
    p = np.array(NODES[name], dtype=np.float64)[rng.integers(0, len(NODES[name]), n)]
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    off = rng.normal(size=(n, 3))
    off -= np.sum(off * d, axis=1, keepdims=True) * d
    off /= np.linalg.norm(off, axis=1, keepdims=True)
    o, d = _f32(p + delta * off - 0.7 * d), _f32(d)
    t_ref, hit_ref = reference.reference_intersect(s, o, d)
    w = _sheet_thickness(s, o, d, t_ref, hit_ref)
    thick, close = w >= 2 * STEP, w < STEP / 2
    assert thick.sum() >= 300 and close.sum() >= 100, (thick.sum(), close.sum())
    for basis, seg in ALL:
        wrong = _wrong(*_engine(s, _method(basis, seg), o, d), t_ref, hit_ref)
        if seg == "uniform" or basis == "direct":
            assert wrong[thick].mean() <= 0.005, (basis, seg, wrong[thick].mean())
        assert wrong[close].mean() >= 0.25, (basis, seg, wrong[close].mean())
