"""Tests of ``mitsuba_algebraic.plugin.tracing``: merged scene queries and culling.

References are scenes in which Mitsuba's native ``sphere`` stands where the algebraic unit
sphere is (same ``to_world``).
"""
import _rays
import drjit as dr
import mitsuba as mi
import numpy as np

from mitsuba_algebraic.plugin import tracing

UNIT_SPHERE = "x^2 + y^2 + z^2 - 1"
N_RAYS = 4000
#: Hit distances agree to float32 root refinement: |Δt| ≤ 1e-4 at distances ≈ 3–6
#: (2e-5 relative, ~50 float32 ulps; measured ≤ 6e-6); normals to 1e-3 (position error /
#: radius plus the float32 gradient; measured ≤ 5e-6).
T_TOL = 1e-4
N_TOL = 1e-3


def algebraic_sphere(to_world=None, **extra):
    d = {"type": "algebraic", "equation": UNIT_SPHERE,
         "bbox_min": mi.ScalarPoint3f(-1.1), "bbox_max": mi.ScalarPoint3f(1.1), **extra}
    if to_world is not None:
        d["to_world"] = to_world
    return d


def native_sphere(to_world=None):
    d = {"type": "sphere"}
    if to_world is not None:
        d["to_world"] = to_world
    return d


def transforms():
    T = mi.ScalarTransform4f
    return {"left": T().translate([-1.2, 0.0, 0.0]).scale(0.8),
            "right": T().translate([0.9, 0.2, -0.3]).rotate([0, 0.6, 0.8], 40).scale(1.1)}


def floor():
    return {"type": "rectangle",
            "to_world": mi.ScalarTransform4f().translate([0, -0.9, 0]).rotate([1, 0, 0], -90).scale(3)}


def random_rays(n=N_RAYS, seed=0, spread=2.5):
    """Rays from a sphere of radius 5 towards random points of [-spread, spread]^3."""
    return _rays.random_rays(n, seed, radius=5.0, spread=spread)

def shape_index(si, shapes):
    """Per lane: index of the hit shape in ``shapes`` (by identity), -1 on a miss."""
    index = mi.Int32(-1)
    for i, shape in enumerate(shapes):
        index = dr.select(si.is_valid() & (si.shape == mi.ShapePtr(shape)), i, index)
    return np.array(index)


# --------------------------------------------------------------------------- shape lists

def test_algebraic_shapes_lists_only_algebraic_shapes_with_their_boxes():
    scene = mi.load_dict({"type": "scene", "a": algebraic_sphere(transforms()["right"]),
                          "s": native_sphere(), "f": floor()})
    shapes = tracing.algebraic_shapes(scene)
    assert len(shapes) == 1 and shapes[0].id() == "a"
    box = shapes[0].bbox()
    lo, hi = shapes.boxes[id(shapes[0])]
    assert np.allclose(lo, [box.min.x[0], box.min.y[0], box.min.z[0]])
    assert np.allclose(hi, [box.max.x[0], box.max.y[0], box.max.z[0]])
    assert tracing.algebraic_shapes(mi.load_dict({"type": "scene", "f": floor()})) == []


def test_placeholder_triangle_is_never_hit_by_native_queries():
    # The shape's zero-area triangle runs from its box's min corner to its max corner; aim
    # rays straight at points on that segment, from all directions.
    scene = mi.load_dict({"type": "scene", "a": algebraic_sphere(transforms()["right"])})
    lo, hi = tracing.algebraic_shapes(scene).boxes[id(scene.shapes()[0])]
    rng = np.random.default_rng(1)
    s = rng.uniform(0, 1, size=N_RAYS)
    target = np.array(lo)[:, None] + s * (np.array(hi) - np.array(lo))[:, None]
    d = rng.normal(size=(3, N_RAYS))
    d /= np.linalg.norm(d, axis=0)
    ray = mi.Ray3f(mi.Point3f(target - 3 * d), mi.Vector3f(d))
    assert dr.count(tracing.native("ray_intersect_preliminary")(scene, ray).is_valid())[0] == 0
    assert dr.count(tracing.native("ray_test")(scene, ray))[0] == 0


# --------------------------------------------------------------------------- ray_intersect

def compare_with_native(algebraic_dicts, native_dicts, others, seed):
    """Trace the same rays through a scene with algebraic shapes and through its native twin."""
    ours = mi.load_dict({"type": "scene", **algebraic_dicts, **others})
    ref = mi.load_dict({"type": "scene", **native_dicts, **others})
    ray = random_rays(seed=seed)
    si = tracing.ray_intersect(ours, ray, tracing.algebraic_shapes(ours), True)
    si_ref = ref.ray_intersect(ray)
    # Evaluate while the scenes are alive (the lazy arrays read their buffers).
    dr.eval(si, si_ref, si.to_world(si.wi), si_ref.to_world(si_ref.wi))
    # Shapes in declaration order, native twin first (they share ids), then the others.
    order = list(algebraic_dicts) + list(others)

    def by_id(scene):
        return [next(s for s in scene.shapes() if s.id() == key) for key in order]

    return si, si_ref, shape_index(si, by_id(ours)), shape_index(si_ref, by_id(ref))


def assert_interactions_agree(si, si_ref, index, index_ref):
    # Rays grazing a sphere may hit in one and miss in the other: allow 0.5 % of lanes.
    same = index == index_ref
    assert same.mean() > 0.995, f"{(~same).sum()} lanes hit different shapes"
    hit = same & (index >= 0)
    assert hit.sum() > N_RAYS // 4
    t, t_ref = np.array(si.t), np.array(si_ref.t)
    assert np.abs(t[hit] - t_ref[hit]).max() < T_TOL
    assert np.abs(np.array(si.p) - np.array(si_ref.p))[:, hit].max() < T_TOL
    assert np.abs(np.array(si.n) - np.array(si_ref.n))[:, hit].max() < N_TOL
    assert np.abs(np.array(si.sh_frame.n) - np.array(si_ref.sh_frame.n))[:, hit].max() < N_TOL
    wi, wi_ref = np.array(si.to_world(si.wi)), np.array(si_ref.to_world(si_ref.wi))
    assert np.abs(wi - wi_ref)[:, hit].max() < 1e-5
    assert np.all(np.isinf(t[index < 0]))


def test_ray_intersect_matches_native_sphere_and_floor():
    si, si_ref, index, index_ref = compare_with_native(
        {"a": algebraic_sphere()}, {"a": native_sphere()}, {"f": floor()}, seed=2)
    assert_interactions_agree(si, si_ref, index, index_ref)
    assert (index == 0).sum() > 300 and (index == 1).sum() > 300  # both shapes are seen


def test_ray_intersect_picks_the_nearest_of_overlapping_shapes():
    # Two overlapping transformed algebraic spheres, a native sphere among them and a floor:
    # every pair occludes the other from some directions.
    tf = transforms()
    native_mid = {"type": "sphere", "center": [0.0, 0.0, 0.9], "radius": 0.6}
    si, si_ref, index, index_ref = compare_with_native(
        {"l": algebraic_sphere(tf["left"]), "r": algebraic_sphere(tf["right"])},
        {"l": native_sphere(tf["left"]), "r": native_sphere(tf["right"])},
        {"m": native_mid, "f": floor()}, seed=3)
    assert_interactions_agree(si, si_ref, index, index_ref)
    assert all((index == k).sum() > 50 for k in range(4))


def test_ray_intersect_respects_maxt_and_active():
    scene = mi.load_dict({"type": "scene", "a": algebraic_sphere()})
    shapes = tracing.algebraic_shapes(scene)
    ray = mi.Ray3f(mi.Point3f([0, 0, 0], [0, 0, 0], [5, 5, 5]), mi.Vector3f(0, 0, -1))
    ray.maxt = mi.Float([10, 3.5, 10])
    si = tracing.ray_intersect(scene, ray, shapes, mi.Bool([True, True, False]))
    assert np.allclose(np.array(si.t), [4, np.inf, np.inf], atol=T_TOL)


def test_flip_normals_reverses_the_normal():
    scene = mi.load_dict({"type": "scene", "a": algebraic_sphere(flip_normals=True)})
    ray = mi.Ray3f(mi.Point3f(0, 0, 5), mi.Vector3f(0, 0, -1))
    si = tracing.ray_intersect(scene, ray, tracing.algebraic_shapes(scene), True)
    assert np.allclose(np.array(si.n)[:, 0], [0, 0, -1], atol=N_TOL)


# --------------------------------------------------------------------------- ray_test

def test_ray_test_matches_native_occlusion():
    tf = transforms()
    others = {"f": floor()}
    ours = mi.load_dict({"type": "scene", "l": algebraic_sphere(tf["left"]),
                         "r": algebraic_sphere(tf["right"]), **others})
    ref = mi.load_dict({"type": "scene", "l": native_sphere(tf["left"]),
                        "r": native_sphere(tf["right"]), **others})
    ray = random_rays(seed=4)
    # Shadow rays of random length: some end before the first surface, some behind it.
    ray.maxt = mi.Float(np.random.default_rng(5).uniform(1.0, 9.0, N_RAYS))
    occluded = np.array(tracing.ray_test(ours, ray, tracing.algebraic_shapes(ours), True))
    occluded_ref = np.array(ref.ray_test(ray))
    assert (occluded != occluded_ref).mean() < 0.005  # grazing rays and ends on a surface
    assert 0.2 < occluded_ref.mean() < 0.8
    assert not np.array(tracing.ray_test(ours, ray, tracing.algebraic_shapes(ours), False)).any()


# --------------------------------------------------------------------------- culling

def test_shapes_are_only_asked_about_rays_that_meet_their_box(monkeypatch):
    scene = mi.load_dict({"type": "scene", "a": algebraic_sphere(transforms()["left"]), "f": floor()})
    shapes = tracing.algebraic_shapes(scene)
    lo, hi = shapes.boxes[id(shapes[0])]
    box = mi.BoundingBox3f(mi.Point3f(*lo), mi.Point3f(*hi))
    ray = random_rays(seed=6, spread=4.0)
    in_box = np.array(box.ray_intersect(ray)[0])
    floor_hit = np.array(tracing.native("ray_intersect")(scene, ray).t)

    cls = type(shapes[0])
    asked = {}
    for method in ("ray_intersect_preliminary", "ray_test"):
        original = getattr(cls, method)

        def spy(self, ray, *args, _original=original, _method=method, **kwargs):
            active = kwargs.get("active", args[-1] if args else True)
            asked[_method] = np.array(mi.Bool(active) & dr.ones(mi.Bool, dr.width(ray)))
            return _original(self, ray, *args, **kwargs)

        monkeypatch.setattr(cls, method, spy)

    tracing.ray_intersect(scene, ray, shapes, True)
    # Lanes outside the box, and lanes whose floor hit lies before the box, are culled.
    t_near = np.array(box.ray_intersect(ray)[1])
    expected = in_box & (t_near <= floor_hit)
    assert 0.1 < in_box.mean() < 0.9
    assert np.array_equal(asked["ray_intersect_preliminary"], expected)
    tracing.ray_test(scene, ray, shapes, True)
    assert not (asked["ray_test"] & ~in_box).any()
