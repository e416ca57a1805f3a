"""Tests of ``mitsuba_algebraic.plugin.shape_groups``: many shapes of one surface, one traced kernel.

The reference is a scene of Mitsuba's native spheres with the same transforms; hit
distances agree to the float32 root refinement (T_TOL as in tests/test_tracing.py).
"""
import _rays
import mitsuba as mi
import numpy as np

from mitsuba_algebraic.plugin import tracing

T_TOL = 1e-4
BOX = {"bbox_min": [-1.1] * 3, "bbox_max": [1.1] * 3}


def spheres(kind, count=12, seed=0):
    """``count`` spheres of radius 0.3–0.6 at random places in [-2, 2]^3 (they may overlap)."""
    rng = np.random.default_rng(seed)
    T = mi.ScalarTransform4f
    shapes = {}
    for i in range(count):
        to_world = T().translate(rng.uniform(-2, 2, 3).tolist()).scale(float(rng.uniform(0.3, 0.6)))
        if kind == "native":
            shapes[f"s{i}"] = {"type": "sphere", "to_world": to_world}
        else:
            shapes[f"s{i}"] = {"type": "algebraic", "equation": "x^2 + y^2 + z^2 - 1", "to_world": to_world, **BOX}
    return shapes


def test_shapes_of_one_surface_form_one_group_and_others_their_own():
    extra = {"same_written_otherwise": {"type": "algebraic", "equation": "z^2 + y*y + x^2 - 1", **BOX},
             "other_box": {"type": "algebraic", "equation": "x^2 + y^2 + z^2 - 1",
                           "bbox_min": [-1.2] * 3, "bbox_max": [1.2] * 3},
             "other_surface": {"type": "algebraic", "equation": "x^2 + y^2 + z^2 - 0.5", **BOX},
             "other_method": {"type": "algebraic", "equation": "x^2 + y^2 + z^2 - 1", "basis": "bernstein", **BOX}}
    scene = mi.load_dict({"type": "scene", **spheres("algebraic"), **extra})
    sizes = sorted(len(g.shapes) for g in tracing.algebraic_shapes(scene).groups)
    assert sizes == [1, 1, 1, 13]


def test_grouped_shapes_intersect_like_native_spheres():
    ours = mi.load_dict({"type": "scene", **spheres("algebraic")})
    ref = mi.load_dict({"type": "scene", **spheres("native")})
    shapes = tracing.algebraic_shapes(ours)
    assert len(shapes.groups) == 1
    ray = _rays.random_rays(4000, 5, radius=6.0, spread=2.5)
    pi = tracing.ray_intersect_preliminary(ours, ray, shapes)
    pi_ref = ref.ray_intersect_preliminary(ray)
    hit, hit_ref = np.array(pi.is_valid()), np.array(pi_ref.is_valid())
    assert 0.2 < hit_ref.mean() < 0.8
    assert np.mean(hit != hit_ref) < 0.005  # grazing rays
    both = hit & hit_ref
    assert np.abs(np.array(pi.t)[both] - np.array(pi_ref.t)[both]).max() < T_TOL
    # The nearest of overlapping spheres is the one reported (same index in both scenes).
    index = np.full(4000, -1)
    index_ref = np.full(4000, -1)
    for i, (shape, shape_ref) in enumerate(zip(shapes, ref.shapes())):
        index[np.array(pi.shape == mi.ShapePtr(shape)) & hit] = i
        index_ref[np.array(pi_ref.shape == mi.ShapePtr(shape_ref)) & hit_ref] = i
    assert np.mean(index[both] != index_ref[both]) < 0.005
    occluded = np.array(tracing.ray_test(ours, ray, shapes))
    assert np.mean(occluded != np.array(ref.ray_test(ray))) < 0.005


def test_one_interaction_call_per_group_gives_each_shape_its_own_frame():
    # The surface interaction of a group is one call with each lane's transform: positions and
    # normals as Mitsuba's native spheres, and si.shape the sphere actually hit.
    ours = mi.load_dict({"type": "scene", **spheres("algebraic")})
    ref = mi.load_dict({"type": "scene", **spheres("native")})
    ray = _rays.random_rays(4000, 6, radius=6.0, spread=2.5)
    si, si_ref = ours.ray_intersect(ray), ref.ray_intersect(ray)
    both = np.array(si.is_valid()) & np.array(si_ref.is_valid())
    assert both.mean() > 0.2
    np.testing.assert_allclose(np.array(si.p)[:, both], np.array(si_ref.p)[:, both], atol=5e-4)
    cos = np.sum(np.array(si.n)[:, both] * np.array(si_ref.n)[:, both], axis=0)
    assert np.quantile(cos, 0.999) > 0.9999 and cos.min() > 0.99
    shapes, index_ok = tracing.algebraic_shapes(ours), np.zeros(4000, dtype=bool)
    for shape, shape_ref in zip(shapes, ref.shapes()):
        index_ok |= np.array(si.shape == mi.ShapePtr(shape)) & np.array(si_ref.shape == mi.ShapePtr(shape_ref))
    assert np.mean(index_ok[both]) > 0.995


def test_flip_normals_splits_a_group():
    shapes = spheres("algebraic", count=3)
    shapes["s1"]["flip_normals"] = True
    scene = mi.load_dict({"type": "scene", **shapes})
    assert sorted(len(g.shapes) for g in tracing.algebraic_shapes(scene).groups) == [1, 2]


def test_grouped_shape_moved_through_traverse_is_hit_where_it_now_is():
    ours = mi.load_dict({"type": "scene", **spheres("algebraic", count=4)})
    params = mi.traverse(ours)
    T = mi.ScalarTransform4f
    params["s2.to_world"] = mi.Transform4f(T().translate([0.0, 0.0, 4.0]).scale(0.5))
    params.update()
    native = spheres("native", count=4)
    native["s2"]["to_world"] = T().translate([0.0, 0.0, 4.0]).scale(0.5)
    ref = mi.load_dict({"type": "scene", **native})
    ray = mi.Ray3f(mi.Point3f(0, 0, 10), mi.Vector3f(0, 0, -1))
    pi = ours.ray_intersect_preliminary(ray)
    assert np.allclose(np.array(pi.t), np.array(ref.ray_intersect_preliminary(ray).t), atol=T_TOL)
    assert np.allclose(np.array(pi.t), 5.5, atol=T_TOL)


def test_a_group_of_sphere_clipped_shapes_cuts_each_at_its_own_ball():
    # Three copies of the plane z = 0 clipped to the unit ball about their origin, moved apart:
    # one group; a ray straight down hits exactly where it passes within 1 of a copy's centre.
    T = mi.ScalarTransform4f
    centres = [(-2.5, 0.0), (0.0, 0.5), (2.5, -0.5)]
    plane = {"type": "algebraic", "equation": "z", "clip_radius": 1.0}
    scene = mi.load_dict({"type": "scene", **{f"p{i}": {**plane, "to_world": T().translate([cx, cy, 0.0])}
                                              for i, (cx, cy) in enumerate(centres)}})
    assert [len(g.shapes) for g in tracing.algebraic_shapes(scene).groups] == [3]
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-4, 4, 4000), rng.uniform(-2, 2, 4000)
    # Keep away from the rims, where float32 rounding may decide either way.
    dist = np.min([np.hypot(x - cx, y - cy) for cx, cy in centres], axis=0)
    keep = np.abs(dist - 1.0) > 1e-3
    x, y, dist = x[keep], y[keep], dist[keep]
    ray = mi.Ray3f(mi.Point3f(mi.Float(x), mi.Float(y), mi.Float(np.full_like(x, 5.0))), mi.Vector3f(0, 0, -1))
    si = scene.ray_intersect(ray)
    hit = si.is_valid().numpy()
    np.testing.assert_array_equal(hit, dist < 1.0)
    np.testing.assert_allclose(si.t.numpy()[hit], 5.0, atol=T_TOL)
