"""segments: slab clipping against a float64 reference and explicit cases; sphere clipping against
the closed-form ray/sphere intersection; the single/uniform segmenting schemes; the planner registry."""
import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from mitsuba_algebraic.intersect import methods, segments

BOX = ((-1.0, -2.0, -0.5), (1.0, 2.0, 0.5))


def clip(o, d, tmax=np.inf, active=True):
    t0, t1, valid = segments.clip_ray(mi.Vector3f(o), mi.Vector3f(d), mi.Float(tmax), *BOX, mi.Bool(active))
    return t0.numpy(), t1.numpy(), valid.numpy()


def brute_force_extent(o, d, tmax):
    """Inside-box test on a fine t grid (float64): an independent estimate of [t_near, t_far]."""
    t = np.linspace(0.0, min(tmax, 10.0), 200001)
    p = o[:, None] + t[None] * d[:, None]
    inside = np.all((p >= np.array(BOX[0])[:, None]) & (p <= np.array(BOX[1])[:, None]), axis=0)
    return (t[inside].min(), t[inside].max()) if inside.any() else None


def test_clip_matches_brute_force_on_random_rays(variant):
    rng = np.random.default_rng(0)
    n = 60
    o = rng.uniform(-3, 3, (3, n))
    d = rng.normal(size=(3, n))
    d[0, :10] = 0.0  # parallel to the x faces
    d[1, 5:15] = 0.0
    o[:, 20:30] = rng.uniform(-0.4, 0.4, (3, 10))  # starting inside
    tmax = np.where(np.arange(n) % 3 == 0, 2.0, np.inf)
    t0, t1, valid = clip(o, d, tmax)
    step = 10.0 / 200000
    for r in range(n):
        ref = brute_force_extent(o[:, r], d[:, r], tmax[r])
        if ref is None:
            assert not valid[r]
            continue
        assert valid[r]
        # the grid resolves the extent to one grid step; float32 adds ~1e-6
        assert abs(t0[r] - ref[0]) <= step + 1e-5 and abs(t1[r] - ref[1]) <= step + 1e-5


def test_clip_parallel_ray_inside_and_outside_a_slab(variant):
    o = np.array([[-5.0, -5.0, -5.0], [0.0, 2.5, 2.0], [0.0, 0.0, 0.5]])
    d = np.array([[1.0, 1.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    t0, t1, valid = clip(o, d)
    assert valid.tolist() == [True, False, True]  # y = 2 and z = 0.5 lie on faces: still inside
    assert np.allclose(t0[[0, 2]], 4.0) and np.allclose(t1[[0, 2]], 6.0)


def test_clip_origin_inside_starts_at_zero_and_tmax_clips(variant):
    o = np.zeros((3, 3))
    d = np.array([[1.0, -2.0, 0.5], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    t0, t1, valid = clip(o, d, tmax=np.array([0.25, np.inf, np.inf]))
    assert valid.all() and np.all(t0 == 0.0)
    assert np.allclose(t1, [0.25, 0.5, 2.0])


def test_clip_invalid_cases(variant):
    o = np.array([[-5.0, 0.0, 5.0, 0.0], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    d = np.array([[1.0, 0.0, 1.0, 1.0], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    # inactive lane; zero direction; pointing away from the box; tmax before the box is left
    t0, t1, valid = clip(o, d, tmax=np.array([np.inf, np.inf, np.inf, 1.0]),
                         active=np.array([False, True, True, True]))
    assert valid.tolist() == [False, False, False, True]


def sphere_closed_form(o, d, centre, radius, tmax):
    """[t_near, t_far] of |o + t d - c| <= r in float64 by the quadratic formula, clipped to [0, tmax]."""
    q = o - np.asarray(centre)[:, None]
    a, b, c = (d * d).sum(0), (q * d).sum(0), (q * q).sum(0) - radius ** 2
    disc = b * b - a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    t0, t1 = np.maximum((-b - root) / a, 0.0), np.minimum((-b + root) / a, tmax)
    return t0, t1, (disc >= 0) & (t0 <= t1)


def test_sphere_clip_matches_the_closed_form(variant):
    rng = np.random.default_rng(3)
    n = 5000
    centre, radius = (0.3, -0.2, 0.5), 1.3
    o = rng.uniform(-4, 4, (3, n))
    o[:, :50] *= 50.0  # far origins: the half-chord form keeps float32 accuracy there
    d = rng.normal(size=(3, n)) * rng.uniform(0.2, 3.0, n)  # not unit length
    target = rng.uniform(-1.5, 1.5, (3, n)) + np.array(centre)[:, None]
    d[:, :2500] = target[:, :2500] - o[:, :2500]  # half of the rays aim at the ball
    tmax = np.where(np.arange(n) % 5 == 0, 2.0, np.inf)
    o, d = o.astype(np.float32).astype(np.float64), d.astype(np.float32).astype(np.float64)
    sphere = segments.Sphere(centre, radius)
    t0, t1, valid = segments.clip_ray(mi.Vector3f(o), mi.Vector3f(d), mi.Float(tmax), None, None, True,
                                      sphere=sphere)
    t0, t1, valid = t0.numpy(), t1.numpy(), valid.numpy()
    r0, r1, rvalid = sphere_closed_form(o, d, centre, radius, tmax)
    # Near-tangent rays (|half chord| under 1e-3 of the radius) may go either way in float32.
    q = o - np.array(centre)[:, None]
    impact = np.linalg.norm(q - ((q * d).sum(0) / (d * d).sum(0)) * d, axis=0)
    decided = (np.abs(impact - radius) > 1e-3 * radius) & (np.abs(r1 - r0) > 1e-4)
    assert rvalid.sum() > 1000 and (~rvalid).sum() > 1000
    assert np.array_equal(valid[decided], rvalid[decided])
    both = valid & rvalid & decided
    scale = np.maximum(1.0, np.linalg.norm(q, axis=0) / np.linalg.norm(d, axis=0))  # |t| of the ball
    assert np.max(np.abs(t0[both] - r0[both]) / scale[both]) < 1e-5
    assert np.max(np.abs(t1[both] - r1[both]) / scale[both]) < 1e-5


def test_sphere_clip_invalid_cases_and_exactly_one_region(variant):
    sphere = segments.Sphere((0.0, 0.0, 0.0), 1.0)
    o = mi.Vector3f([-5.0, 0.0, 5.0, 0.0, -5.0], [0.0, 0.0, 0.0, 0.0, 2.0], 0.0)
    d = mi.Vector3f([1.0, 0.0, 1.0, 1.0, 1.0], 0.0, 0.0)
    # inactive; zero direction; moving away; origin inside (t_near = 0); passing beside the ball
    t0, t1, valid = segments.clip_ray(o, d, mi.Float(np.inf), None, None, mi.Bool([False, True, True, True, True]),
                                      sphere=sphere)
    assert valid.numpy().tolist() == [False, False, False, True, False]
    assert t0.numpy()[3] == 0.0 and abs(t1.numpy()[3] - 1.0) < 1e-6
    with pytest.raises(ValueError, match="exactly one"):
        segments.clip_ray(o, d, np.inf, *BOX, sphere=sphere)
    with pytest.raises(ValueError, match="exactly one"):
        segments.clip_ray(o, d, np.inf, None, None)


def plan(mode, t_near, t_far, length_scale=1.0, **kw):
    method = methods.March(segments=mode, **kw)
    extent = segments.Extent(None, mi.Float(t_near), mi.Float(t_far), mi.Float(length_scale), mi.Bool(True))
    p = segments.plan(mode, extent, method)
    count = p.count.numpy()
    bounds = [tuple(v.numpy() for v in p.bounds(mi.UInt32(i))) for i in range(int(count.max()))]
    return count, bounds


def test_single_is_one_segment_over_the_extent(variant):
    count, bounds = plan("single", [0.5, 2.0], [3.0, 40.0])
    assert np.all(count == 1)  # a literal, broadcast over lanes
    assert np.allclose(bounds[0][0], [0.5, 2.0]) and np.allclose(bounds[0][1], [3.0, 40.0])


def test_uniform_unit_segments_tile_the_extent(variant):
    count, bounds = plan("uniform", [1.0, 0.0, 0.0], [4.5, 3.0, 0.2])
    assert count.tolist() == [4, 3, 1]
    a = np.array([b[0] for b in bounds]).T
    b = np.array([b[1] for b in bounds]).T
    assert np.allclose(a[0], [1.0, 2.0, 3.0, 4.0]) and np.allclose(b[0], [2.0, 3.0, 4.0, 4.5])
    assert np.allclose(a[1, :3], [0.0, 1.0, 2.0]) and b[1, 2] == 3.0  # exact multiple: no sliver
    assert b[2, 0] == np.float32(0.2)


def test_uniform_stretches_segments_beyond_max_segments(variant):
    count, bounds = plan("uniform", [0.0], [25.0], max_segments=10)
    assert count.tolist() == [10]
    assert np.allclose([b[1][0] - b[0][0] for b in bounds], 2.5) and bounds[-1][1][0] == 25.0


def test_uniform_segment_length_is_object_space(variant):
    # |d| = 2: one object-space unit is 0.5 in t.
    count, bounds = plan("uniform", [0.0], [2.0], length_scale=2.0)
    assert count.tolist() == [4] and np.allclose(bounds[1][0], 0.5)


def test_registry_accepts_a_custom_scheme_and_rejects_unknown_names(variant):
    def halves(extent, method):
        mid = 0.5 * (extent.t_near + extent.t_far)
        return segments.SegmentPlan(mi.UInt32(2), lambda i: (dr.select(i == 0, extent.t_near, mid),
                                                             dr.select(i == 0, mid, extent.t_far)))
    segments.register("test_halves", halves)
    try:
        assert "test_halves" in segments.names()
        count, bounds = plan("test_halves", [0.0], [3.0])
        assert count.tolist() == [2] and np.allclose(bounds[1], [[1.5], [3.0]])
    finally:
        segments._PLANNERS.pop("test_halves")
    with pytest.raises(ValueError, match="single, uniform"):
        segments.plan("octree", None, None)
    with pytest.raises(TypeError):
        segments.register(3, halves)
