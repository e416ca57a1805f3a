"""intersect.intersect: first hits on a sphere and a torus against float64 closed-form / numpy
roots, for every basis x segment mode of the paper's march and ``direct``; registered option types."""
import dataclasses
from typing import ClassVar

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from mitsuba_algebraic import bases as basis_module
from mitsuba_algebraic import intersect, settings
from mitsuba_algebraic.intersect import methods
from mitsuba_algebraic.surfaces.polynomial import Surface

TOL_T = 1e-4  # the accuracy target on t
U32 = 2.0 ** -24
# Well-posedness in float32: evaluating f in float32 perturbs it by ~u * S (S = sum of |terms|, its
# max along the ray's extent, since a fit spreads errors over the segment), which moves a simple
# root by ~u * S / |g'| and makes hit/miss undecidable where |g| ~ u * S at an extremum. Measured
# over all methods here, |t - t_ref| <= 13 u S / |g'| (worst: monomial, single segment, torus), so
# NOISE_FACTOR = 32 leaves a 2.5x margin: rays whose root would move by more than TOL_T under a
# perturbation of NOISE_FACTOR * u * S, or where |g| falls below it at an extremum or at the extent's
# ends, are ill-posed in float32 and excluded. So are root pairs closer than 1.5 march steps, which
# no fixed-step march can see (the paper's method; documented in march.py).
NOISE_FACTOR = 32.0

R_MAJOR, R_MINOR = 1.0, 0.4
SPHERE_BOX = ((-1.5, -1.5, -1.5), (1.5, 1.5, 1.5))
TORUS_BOX = ((-1.5, -1.5, -0.5), (1.5, 1.5, 0.5))
METHODS = [("direct", None)] + [(b, s) for b in basis_module.names() for s in ("single", "uniform")]


def paper_method(basis, segments=None):
    """The paper's march (a fitted basis) or its direct march, chosen explicitly."""
    return methods.Direct() if basis == "direct" else methods.March(basis=basis, segments=segments or "uniform")


def sphere_poly(o, d):
    """Exact univariate coefficients (ascending) of |o + t d|^2 - 1, and the abs-term sum S(t)."""
    a, b, c = (d * d).sum(0), 2 * (o * d).sum(0), (o * o).sum(0) - 1.0
    coeffs = np.stack([c, b, a])

    def scale(t):
        p = o[:, :, None] + t[None] * d[:, :, None]  # t: (rays, samples)
        return (p * p).sum(0) + 1.0
    return coeffs, scale


def torus_poly(o, d):
    """(|p|^2 + R^2 - r^2)^2 - 4 R^2 (x^2 + y^2) along the ray, exact ascending quartic."""
    k = R_MAJOR ** 2 - R_MINOR ** 2
    a2, a1, a0 = (d * d).sum(0), 2 * (o * d).sum(0), (o * o).sum(0) + k
    b2, b1, b0 = d[0] ** 2 + d[1] ** 2, 2 * (o[0] * d[0] + o[1] * d[1]), o[0] ** 2 + o[1] ** 2
    q = 4 * R_MAJOR ** 2
    coeffs = np.stack([a0 * a0 - q * b0, 2 * a0 * a1 - q * b1, a1 * a1 + 2 * a0 * a2 - q * b2,
                       2 * a1 * a2, a2 * a2])

    def scale(t):
        p = o[:, :, None] + t[None] * d[:, :, None]
        r2 = (p * p).sum(0)
        return (r2 + abs(k)) ** 2 + q * (p[0] ** 2 + p[1] ** 2)
    return coeffs, scale


def clip_reference(o, d, box):
    """float64 slab test with explicit parallel handling, t_near clamped to 0."""
    lo, hi = np.array(box[0])[:, None], np.array(box[1])[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        ta, tb = (lo - o) / d, (hi - o) / d
    par = d == 0
    inside = (o >= lo) & (o <= hi)
    near = np.where(par, np.where(inside, -np.inf, np.inf), np.minimum(ta, tb)).max(0)
    far = np.where(par, np.where(inside, np.inf, -np.inf), np.maximum(ta, tb)).min(0)
    near = np.maximum(near, 0.0)
    return near, far, near <= far


def reference(poly, o, d, box, step):
    """First root in the extent (float64, np.roots) and a mask of well-posed rays."""
    coeffs, scale = poly(o, d)
    t_near, t_far, valid = clip_reference(o, d, box)
    n = o.shape[1]
    t_ref = np.full(n, np.inf)
    ok = valid.copy()
    span = np.where(valid, t_far - t_near, 0.0)
    grid = np.where(valid, t_near, 0.0)[:, None] + np.linspace(0.0, 1.0, 33)[None] * span[:, None]
    noise = NOISE_FACTOR * U32 * scale(grid).max(1)
    for r in np.nonzero(valid)[0]:
        c = coeffs[:, r]
        lo, hi = t_near[r], t_far[r]
        roots = np.roots(c[::-1])
        real = np.sort(roots[np.abs(roots.imag) <= 1e-9 * (1 + np.abs(roots))].real)
        real = real[(real >= lo) & (real <= hi)]
        crit = np.roots(np.polynomial.polynomial.polyder(c)[::-1])
        crit = crit[np.abs(crit.imag) <= 1e-9].real
        end = real[0] if real.size else hi
        checks = np.concatenate([[lo, hi], crit[(crit >= lo) & (crit <= end)]])
        well = np.all(np.abs(np.polynomial.polynomial.polyval(checks, c)) >= noise[r])
        if real.size:
            slope = abs(np.polynomial.polynomial.polyval(real[0], np.polynomial.polynomial.polyder(c)))
            well &= noise[r] / slope <= TOL_T
            if real.size > 1:
                well &= real[1] - real[0] >= 1.5 * step / np.linalg.norm(d[:, r])
            t_ref[r] = real[0]
        ok[r] = well
    ok |= ~valid  # misses of the box are well-posed too
    return t_ref, ok


def random_rays(rng, n, box, kind):
    lo, hi = np.array(box[0])[:, None], np.array(box[1])[:, None]
    if kind == "outside":
        o = rng.normal(size=(3, n))
        o = 3.0 * o / np.linalg.norm(o, axis=0)
        d = rng.uniform(lo, hi, (3, n)) * 0.9 - o
    elif kind == "inside":
        o = rng.uniform(lo, hi, (3, n))
        d = rng.normal(size=(3, n))
    elif kind == "parallel":  # one or two direction components exactly zero
        o = rng.uniform(lo * 1.2, hi * 1.2, (3, n))
        d = rng.normal(size=(3, n))
        zero = rng.integers(0, 3, n)
        d[zero, np.arange(n)] = 0.0
        half = np.arange(0, n, 2)
        d[(zero[half] + 1) % 3, half] = 0.0
        o[np.nonzero(d != 0)] -= 2.5 * np.sign(d[d != 0])  # start outside along the moving axes
    # non-unit directions: lengths in [0.5, 2]
    d = d / np.linalg.norm(d, axis=0) * rng.uniform(0.5, 2.0, n)
    return o, d


def grazing_sphere_rays(rng, n):
    """Rays at impact parameter p near 1: hits with half-chord c = sqrt(1 - p^2) in [0.02, 0.2]
    (disc = c^2 >= 4e-4 vs float32 noise ~ u * (|o|^2 + 1) ~ 1e-6 on it) and near misses with
    p - 1 in [1e-3, 1e-2] (min f = p^2 - 1 >= 2e-3)."""
    u = rng.normal(size=(3, n))
    u /= np.linalg.norm(u, axis=0)
    v = np.cross(u.T, rng.normal(size=(n, 3))).T
    v /= np.linalg.norm(v, axis=0)
    half = n // 2
    p = np.concatenate([np.sqrt(1 - rng.uniform(0.02, 0.2, half) ** 2), 1 + rng.uniform(1e-3, 1e-2, n - half)])
    o = p * v - 3.0 * u
    return o, u


def grazing_torus_rays(rng, n):
    """Rays tangent to the torus at random surface points, pushed 1e-3..3e-2 along ±normal."""
    th, ph = rng.uniform(0, 2 * np.pi, (2, n))
    ring = R_MAJOR + R_MINOR * np.cos(ph)
    point = np.stack([ring * np.cos(th), ring * np.sin(th), R_MINOR * np.sin(ph)])
    normal = np.stack([np.cos(ph) * np.cos(th), np.cos(ph) * np.sin(th), np.sin(ph)])
    tangent = np.cross(normal.T, rng.normal(size=(n, 3))).T
    tangent /= np.linalg.norm(tangent, axis=0)
    offset = rng.uniform(1e-3, 3e-2, n) * rng.choice([-1.0, 1.0], n)
    return point + offset * normal - 2.0 * tangent, tangent


SURFACES = {
    "sphere": ("x^2 + y^2 + z^2 - 1", sphere_poly, SPHERE_BOX, grazing_sphere_rays),
    "torus": (f"(x^2 + y^2 + z^2 + {R_MAJOR ** 2 - R_MINOR ** 2})^2 - {4 * R_MAJOR ** 2}*(x^2 + y^2)",
              torus_poly, TORUS_BOX, grazing_torus_rays),
}


@pytest.fixture(scope="module", params=sorted(SURFACES))
def scene(request, variant_llvm_ad_rgb):
    equation, poly, box, grazing = SURFACES[request.param]
    rng = np.random.default_rng(7)
    parts = [random_rays(rng, 1000, box, "outside"), random_rays(rng, 800, box, "inside"),
             random_rays(rng, 600, box, "parallel"), grazing(rng, 800)]
    o = np.concatenate([p[0] for p in parts], axis=1)
    d = np.concatenate([p[1] for p in parts], axis=1)
    kind = np.repeat(["outside", "inside", "parallel", "grazing"], [p[0].shape[1] for p in parts])
    t_ref, ok = reference(poly, o, d, box, settings.DEFAULT_STEP)
    return dict(name=request.param, surface=Surface.from_equation(equation), box=box,
                o=o, d=d, kind=kind, t_ref=t_ref, ok=ok)


def test_reference_keeps_most_rays_of_every_kind(scene):
    # The well-posedness filter must not hollow out the hard cases it is meant to test.
    for kind in ("outside", "inside", "parallel", "grazing"):
        sel = scene["kind"] == kind
        assert scene["ok"][sel].mean() > 0.8, kind
        assert np.isfinite(scene["t_ref"][sel & scene["ok"]]).sum() > 50, kind


@pytest.mark.parametrize("basis,mode", METHODS)
def test_first_hit_matches_float64_roots(scene, basis, mode):
    method = paper_method(basis, mode)
    t, hit = intersect.intersect(scene["surface"], method, mi.Vector3f(scene["o"]), mi.Vector3f(scene["d"]),
                                 mi.Float(np.inf), *scene["box"])
    t, hit = t.numpy(), hit.numpy()
    ok, t_ref = scene["ok"], scene["t_ref"]
    ref_hit = np.isfinite(t_ref)
    assert np.array_equal(hit[ok], ref_hit[ok])
    assert np.all(np.isinf(t[~hit]))
    both = ok & ref_hit
    assert np.max(np.abs(t[both] - t_ref[both])) <= TOL_T


@pytest.mark.parametrize("basis", basis_module.names())
def test_roots_on_segment_boundaries_are_not_lost(variant, basis):
    """Roots within +-1e-6 of the boundary t = 1 between two unit segments (where two fits meet)."""
    sphere = Surface.from_equation("x^2 + y^2 + z^2 - 0.25")
    eps = np.linspace(-1e-6, 1e-6, 2001)
    o = mi.Vector3f(mi.Float(-1.5 + eps), 0.0, 0.0)
    t, hit = intersect.intersect(sphere, methods.March(basis=basis), o, mi.Vector3f(1.0, 0.0, 0.0),
                                 np.inf, (-2.0,) * 3, (2.0,) * 3)
    assert hit.numpy().all()
    assert np.max(np.abs(t.numpy() - (1.0 - np.float32(-1.5 + eps) - 1.5))) <= 1e-5


@pytest.mark.parametrize("method", [methods.March(), methods.Direct(), methods.Isolate()], ids=methods.label)
def test_tmax_clips_and_inactive_lanes_miss(variant, method):
    sphere = Surface.from_equation("x^2 + y^2 + z^2 - 1")
    o, d = mi.Vector3f([-3, -3, -3], [0, 0, 0], [0, 0, 0]), mi.Vector3f(1, 0, 0)
    t, hit = intersect.intersect(sphere, method, o, d, mi.Float(1.5, 2.5, 5.0), *SPHERE_BOX,
                                 mi.Bool(True, True, False))
    assert hit.numpy().tolist() == [False, True, False]
    assert abs(t.numpy()[1] - 2.0) < 1e-5


@pytest.mark.parametrize("basis", ["direct", "chebyshev"])
def test_intersect_inside_an_outer_symbolic_loop(variant, basis):
    """The integrator calls intersect once per bounce inside a dr.while_loop (llvm_ad_rgb)."""
    assert mi.Float is dr.llvm.ad.Float
    sphere = Surface.from_equation("x^2 + y^2 + z^2 - 1")
    method = paper_method(basis)
    y = np.linspace(-0.9, 0.9, 257)
    o0 = mi.Vector3f(-3.0, mi.Float(y), 0.0)
    d = mi.Vector3f(1.0, 0.0, 0.0)

    def body(depth, o, total, active):
        t, hit = intersect.intersect(sphere, method, o, d, mi.Float(np.inf), *SPHERE_BOX, active)
        total = total + dr.select(hit, t, 0.0)
        o = o + d * dr.select(hit, t + 1e-3, 0.0)  # step just past the hit, as a bounce would
        return depth + 1, o, total, active & hit

    _, _, total, _ = dr.while_loop(state=(mi.UInt32(0), o0, mi.Float(0.0), mi.Bool(True)),
                                   cond=lambda depth, o, total, active: active & (depth < 2), body=body)
    c = np.sqrt(1 - y ** 2)
    expected = (3 - c) + (2 * c - 1e-3)  # entry from x = -3, then exit from just inside
    assert np.max(np.abs(total.numpy() - expected)) < TOL_T


def test_registered_option_types_plug_in(variant):
    """A segment type runs inside the engine's segment loop; a ray type gets the clipped extent
    and may bring its own segments modes; method_from finds both by root_finder."""
    sphere = Surface.from_equation("x^2 + y^2 + z^2 - 1")
    o, d = mi.Vector3f(-3.0, 0.0, 0.0), mi.Vector3f(2.0, 0.0, 0.0)
    calls = []

    @dataclasses.dataclass(frozen=True)
    class SegmentTest(methods.March):
        root_finder: ClassVar[str] = "test_segment"
        describe: ClassVar[str] = "root_finder='test_segment'"

    @dataclasses.dataclass(frozen=True)
    class RayTest(methods.Method):
        root_finder: ClassVar[str] = "test_ray"
        describe: ClassVar[str] = "root_finder='test_ray'"
        basis: ClassVar[str] = "none"
        segments: str = "test_mode"

        @classmethod
        def accepted_bases(cls):
            return ("none",)

        def ray_root(self, surface, o, d, t_near, t_far, active):
            calls.append(self.segments)
            return t_near, active

    methods.register(SegmentTest)
    methods.register(RayTest)
    try:
        assert methods.root_finders()[-2:] == ("test_segment", "test_ray")
        m = methods.method_from(root_finder="test_segment", basis="monomial")
        assert type(m) is SegmentTest
        t, hit = intersect.intersect(sphere, m, o, d, np.inf, *SPHERE_BOX)
        assert hit.numpy()[0] and abs(t.numpy()[0] - 1.0) < 1e-5
        t, hit = intersect.intersect(sphere, methods.method_from(root_finder="test_ray"), o, d, np.inf, *SPHERE_BOX)
        # t_near of the box shrunk to the surface (bounds.tight_box): between the user box's
        # t_near (0.75) and the sphere (1.0).
        assert calls == ["test_mode"] and 0.75 <= t.numpy()[0] < 1.0
        with pytest.raises(ValueError, match="step.*test_ray"):
            methods.method_from(root_finder="test_ray", step=0.1)
    finally:
        methods.unregister(SegmentTest)
        methods.unregister(RayTest)
    assert "test_ray" not in methods.root_finders()
    with pytest.raises(TypeError):
        methods.register(int)


def test_intersect_refuses_a_flat_dict_as_method(variant):
    sphere = Surface.from_equation("x^2 + y^2 + z^2 - 1")
    with pytest.raises(TypeError, match="methods.Method"):
        intersect.intersect(sphere, {"basis": "chebyshev"}, mi.Vector3f(-3, 0, 0), mi.Vector3f(1, 0, 0), np.inf,
                            *SPHERE_BOX)
