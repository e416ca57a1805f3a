"""Tests of the ``algebraic`` shape plugin (mitsuba_algebraic/plugin/shape.py).

References are independent of the code under test: Mitsuba's native ``sphere`` (ray distances,
normals, shading frames, tangents) and closed-form ray/sphere distances.
"""
import drjit as dr
import mitsuba as mi
import numpy as np
import pytest
from _rays import random_rays

from mitsuba_algebraic.evidence import reference
from mitsuba_algebraic.intersect import methods
from mitsuba_algebraic.plugin import tracing

SPHERE = "x^2 + y^2 + z^2 - 1"
BOX = dict(bbox_min=[-1.1, -1.1, -1.1], bbox_max=[1.1, 1.1, 1.1])

# The engine's float32 roots (marched, then refined) and Mitsuba's float32 sphere intersection
# both carry errors of a few ulps of the ray distance t ~ 5: 1e-4 leaves ~2 orders of margin over
# the measured ~3e-6 while still catching any wrong transform or parameter (errors >= 1e-2).
T_TOL = 1e-4
# Unit normals from the analytic gradient at p(t): an error |dt| ~ 1e-5 in p moves a unit sphere's
# normal by ~|dt|; 1e-4 again leaves margin over the measured ~3e-6.
N_TOL = 1e-4


def shape_dict(**params):
    d = {"type": "algebraic"}
    d.update(params)
    return d


def sphere_dict(**params):
    return shape_dict(equation=SPHERE, **BOX, **params)


def load_shape(**params):
    return mi.load_dict(shape_dict(**params))


def scene_with(alg, native=None):
    """A scene with the algebraic shape ``alg`` (and optionally a native shape); returns (scene, alg, native)."""
    d = {"type": "scene", "alg": alg}
    if native is not None:
        d["native"] = native
    scene = mi.load_dict(d)
    from mitsuba_algebraic.plugin.shape import AlgebraicShape
    shapes = {("alg" if isinstance(s, AlgebraicShape) else "native"): s for s in scene.shapes()}
    return scene, shapes["alg"], shapes.get("native")


def np3(v):
    return np.array(v, dtype=np.float64)


@pytest.fixture(params=methods.basis_choices() + ("default",))
def method(request):
    """Shape parameters of every paper basis (the march; ``direct``) and of the default (isolator)."""
    return {} if request.param == "default" else {"basis": request.param}


# ----------------------------------------------------------------------------- loading
def test_loads_from_dict_with_equation():
    shape = load_shape(**sphere_dict(), bsdf={"type": "dielectric"})
    assert shape.surface.degree == 2
    assert shape.method == methods.Isolate()  # no method parameters: the certified isolator, adaptive
    assert shape.bbox_min == (-1.1, -1.1, -1.1) and shape.bbox_max == (1.1, 1.1, 1.1)
    assert "dielectric" in shape.bsdf().class_name().lower()


def test_loads_preset_with_its_default_box():
    from mitsuba_algebraic.surfaces import presets
    shape = load_shape(surface="barth_sextic", basis="monomial", segments="single", step=0.01)
    expected = presets.get("barth_sextic")
    assert shape.surface.degree == 6
    assert shape.bbox_min == tuple(expected.bbox[0]) and shape.bbox_max == tuple(expected.bbox[1])
    assert (shape.method.basis, shape.method.segments, shape.method.step) == ("monomial", "single", 0.01)


def test_preset_box_can_be_overridden():
    shape = load_shape(surface="barth_sextic", bbox_min=[-1, -1, -1], bbox_max=[1, 1, 1])
    assert shape.bbox_min == (-1, -1, -1) and shape.bbox_max == (1, 1, 1)


def test_preset_with_configurable_degree():
    shape = load_shape(surface="chmutov", surface_degree=4)
    assert shape.surface.degree == 4


def test_loads_from_xml_with_all_parameters():
    scene = mi.load_string("""
        <scene version="3.0.0">
            <shape type="algebraic" id="s">
                <string name="equation" value="x^2 + y^2 + z^2 - 1"/>
                <point name="bbox_min" value="-1.1, -1.1, -1.1"/>
                <point name="bbox_max" value="1.1, 1.1, 1.1"/>
                <string name="basis" value="bernstein"/>
                <string name="segments" value="uniform"/>
                <float name="segment_length" value="0.5"/>
                <integer name="max_segments" value="4"/>
                <float name="step" value="0.01"/>
                <string name="root_finder" value="march"/>
                <boolean name="flip_normals" value="true"/>
                <transform name="to_world"><translate x="1"/></transform>
                <bsdf type="roughconductor"/>
            </shape>
        </scene>""")
    shape = scene.shapes()[0]
    m = shape.method
    assert (m.basis, m.segments, m.segment_length, m.max_segments, m.step, m.root_finder) == \
        ("bernstein", "uniform", 0.5, 4, 0.01, "march")
    assert shape.flip_normals
    assert np.allclose(np3(shape.bbox().min).ravel(), [-0.1, -1.1, -1.1])
    assert "conductor" in shape.bsdf().class_name().lower()


def test_isolate_alone_is_valid_and_paper_methods_keep_their_parameters():
    assert load_shape(**sphere_dict(root_finder="isolate")).method == methods.Isolate()
    assert load_shape(**sphere_dict(root_finder="isolate", basis="bernstein", segments="uniform",
                                    max_segments=4)).method == methods.Isolate(segments="uniform", max_segments=4)
    assert load_shape(**sphere_dict(basis="direct", step=0.002)).method == methods.Direct(step=0.002)
    assert load_shape(**sphere_dict(basis="bernstein")).method == methods.March(basis="bernstein")


def test_method_string_selects_the_same_methods_as_the_flat_parameters():
    for spec, flat in (("isolate", {}), ("monomial/single/step=0.01", dict(basis="monomial", segments="single",
                                                                            step=0.01)),
                       ("direct", dict(basis="direct")), ("isolate/uniform", dict(segments="uniform"))):
        assert load_shape(**sphere_dict(method=spec)).method == load_shape(**sphere_dict(**flat)).method


# ----------------------------------------------------------------------------- sphere region
def test_sphere_region_replaces_the_preset_box_and_sets_bbox_and_uv_centre():
    T = mi.ScalarTransform4f
    shape = load_shape(surface="barth_sextic", clip_center=[0.5, 0, 0], clip_radius=1.5,
                       to_world=T().translate([0, 0, 2]))
    assert shape.bbox_min is None and shape.bbox_max is None
    assert tuple(shape.clip_sphere.center) == (0.5, 0.0, 0.0) and shape.clip_sphere.radius == 1.5
    assert np.allclose(np3(shape.bbox().min).ravel(), [-1.0, -1.5, 0.5])
    assert np.allclose(np3(shape.bbox().max).ravel(), [2.0, 1.5, 3.5])
    assert shape.region_center() == (0.5, 0.0, 0.0)


def test_sphere_region_from_xml_without_a_box():
    scene = mi.load_string("""
        <scene version="3.0.0">
            <shape type="algebraic">
                <string name="equation" value="x^2 + y^2 + z^2 - 1"/>
                <float name="clip_radius" value="2"/>
            </shape>
        </scene>""")
    shape = scene.shapes()[0]
    assert tuple(shape.clip_sphere.center) == (0.0, 0.0, 0.0) and shape.clip_sphere.radius == 2.0
    assert "clip_radius = 2.0" in str(shape) and "root_finder = isolate" in str(shape)


def test_plane_clipped_to_a_sphere_is_a_disc(method):
    """z = 0 clipped to the ball of radius 1 about (0.2, -0.1, 0.3): hits exactly where the ray's
    crossing of z = 0 lies inside the ball's circle of radius sqrt(1 - 0.3^2) about (0.2, -0.1)."""
    centre, radius = np.array([0.2, -0.1, 0.3]), 1.0
    shape = load_shape(equation="z", clip_center=centre.tolist(), clip_radius=radius, **method)
    rng = np.random.default_rng(11)
    n = 4000
    xy = rng.uniform(-1.5, 1.5, size=(n, 2))  # where the ray crosses z = 0
    o = np.column_stack([xy + rng.uniform(-0.5, 0.5, size=(n, 2)), np.full(n, 3.0)])
    d = np.column_stack([xy, np.zeros(n)]) - o
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o, d = o.astype(np.float32).astype(np.float64), d.astype(np.float32).astype(np.float64)
    rays = mi.Ray3f(mi.Point3f(*o.T), mi.Vector3f(*d.T))
    pi = shape.ray_intersect_preliminary(rays)
    hit, t = np.array(pi.is_valid()), np.array(pi.t)
    t_plane = -o[:, 2] / d[:, 2]
    p = o + t_plane[:, None] * d
    rim = np.sqrt(radius ** 2 - centre[2] ** 2)
    dist = np.linalg.norm(p[:, :2] - centre[:2], axis=1)
    inside = dist < rim
    clear = np.abs(dist - rim) > 1e-4  # float32 rays: the rim itself is ill-conditioned
    assert inside.sum() > n // 4 and (~inside).sum() > n // 4
    assert np.array_equal(hit[clear], inside[clear])
    assert np.max(np.abs(t[hit & clear] - t_plane[hit & clear])) < T_TOL


def test_sphere_clipped_shape_hits_where_the_float64_reference_does():
    """Clebsch cubic (extends to infinity) clipped to a ball: every ray well away from the ball's
    boundary and from grazing the surface agrees with reference.reference_intersect(sphere=...)."""
    from mitsuba_algebraic.intersect.segments import Sphere
    from mitsuba_algebraic.surfaces import presets
    surface = presets.get("clebsch_cubic")
    ball = Sphere((0.1, 0.0, -0.1), 1.2)
    shape = load_shape(surface="clebsch_cubic", clip_center=list(ball.center), clip_radius=ball.radius)
    rays = random_rays(3000, seed=5)
    o, d = np3(rays.o).T, np3(rays.d).T
    pi = shape.ray_intersect_preliminary(rays)
    hit, t = np.array(pi.is_valid()), np.array(pi.t)
    t_ref, hit_ref = reference.reference_intersect(surface, o, d, sphere=ball)
    assert hit_ref.sum() > 300
    # Exclude hits within 1e-3 of the ball's surface (the cut's rim, where the clip decides).
    p = o + np.where(hit_ref, t_ref, 0.0)[:, None] * d
    near_rim = np.abs(np.linalg.norm(p - np.array(ball.center), axis=1) - ball.radius) < 1e-3
    ok = ~(hit_ref & near_rim)
    assert np.mean(hit[ok] == hit_ref[ok]) > 0.999
    both = hit & hit_ref & ok
    assert np.median(np.abs(t[both] - t_ref[both])) < 1e-5


# ----------------------------------------------------------------------------- bad parameters
BAD = [
    (dict(equation=SPHERE, surface="sphere", **BOX), ["equation", "surface"]),
    (dict(basis="chebyshev"), ["equation", "surface"]),
    (sphere_dict(basis="legendre"), ["basis", "chebyshev", "direct"]),
    (sphere_dict(segments="adaptive_foo"), ["segments", "uniform"]),
    (sphere_dict(root_finder="newton_foo"), ["root_finder", "march"]),
    (sphere_dict(root_finder="isolate", basis="chebyshev"), ["basis", "isolate", "bernstein"]),
    (sphere_dict(root_finder="isolate", step=0.01), ["step", "isolate", "march"]),
    (sphere_dict(basis="direct", segments="uniform"), ["segments", "direct"]),
    (sphere_dict(method="chebyshev/uniform", step=0.01), ["method", "step", "not both"]),
    (sphere_dict(method="chebyshev/adaptive"), ["method", "adaptive", "isolate"]),
    (sphere_dict(method=3), ["method", "string"]),
    (sphere_dict(clip_radius=1.0), ["bbox_min", "clip_radius", "not both"]),
    (dict(equation=SPHERE, clip_radius=-1.0), ["clip_radius"]),
    (dict(equation=SPHERE, clip_radius=0.0), ["clip_radius"]),
    (dict(equation=SPHERE, clip_center=[0, 0, 0]), ["clip_center", "clip_radius"]),
    (dict(equation=SPHERE, clip_radius="big"), ["clip_radius", "float"]),
    (dict(surface="no_such_surface"), ["surface", "barth_sextic"]),
    (dict(surface="barth_sextic", surface_degree=4), ["surface_degree"]),
    (sphere_dict(surface_degree=4), ["surface_degree"]),
    (dict(equation="x^2 + @ y", **BOX), ["equation"]),
    (dict(equation="   ", **BOX), ["equation"]),
    (dict(equation=SPHERE), ["bbox_min"]),
    (dict(equation=SPHERE, bbox_min=[-1, -1, -1]), ["bbox_max"]),
    (dict(equation=SPHERE, bbox_min=[1, -1, -1], bbox_max=[-1, 1, 1]), ["bbox_min", "bbox_max"]),
    (dict(equation=SPHERE, bbox_min=[-1, 0, -1], bbox_max=[1, 0, 1]), ["bbox_min", "bbox_max"]),
    (sphere_dict(step=0.0), ["step"]),
    (sphere_dict(step=-0.01), ["step"]),
    (sphere_dict(segments="uniform", segment_length=0.0), ["segment_length"]),
    (sphere_dict(basis="chebyshev", max_segments=0), ["max_segments"]),
    (sphere_dict(step="fine"), ["step"]),
    (sphere_dict(basis="chebyshev", max_segments=2.5), ["max_segments"]),
    (sphere_dict(colour="red"), ["colour", "accepted"]),
    (sphere_dict(emitter={"type": "area"}), ["emitter", "not supported"]),
]


@pytest.mark.parametrize("params, words", BAD, ids=[f"{i}-{'-'.join(w)}" for i, (_, w) in enumerate(BAD)])
def test_bad_parameters_are_rejected_naming_the_parameter(params, words):
    # Mitsuba's loader re-raises the plugin's ValueError/TypeError as a RuntimeError with its message.
    with pytest.raises(RuntimeError) as info:
        load_shape(**params)
    message = str(info.value)
    assert "Error" in message  # ValueError or TypeError from the plugin, not a crash elsewhere
    for word in words:
        assert word in message


def test_direct_construction_raises_value_error():
    from mitsuba_algebraic.plugin.shape import AlgebraicShape
    props = mi.Properties("algebraic")
    props["equation"] = SPHERE
    props["bbox_min"] = mi.ScalarPoint3f(-1, -1, -1)
    props["bbox_max"] = mi.ScalarPoint3f(1, 1, 1)
    props["basis"] = "nope"
    with pytest.raises(ValueError, match="basis"):
        AlgebraicShape(props)


# ----------------------------------------------------------------------------- intersection
def compare_with_native_sphere(alg, native, rays, centre=(0, 0, 0), radius=1.0):
    """t, hit masks and normals of the algebraic sphere vs Mitsuba's sphere for the same rays."""
    scene_native = mi.load_dict({"type": "scene", "s": native})
    pi = alg.ray_intersect_preliminary(rays)
    si = alg.compute_surface_interaction(rays, pi)
    ref = scene_native.ray_intersect(rays)
    # Evaluate now: the lazily recorded native computation refers to the scene, freed on return.
    dr.eval(pi, si, ref)
    hit, hit_ref = np.array(pi.is_valid()), np.array(ref.is_valid())
    assert hit_ref.sum() > len(hit_ref) // 3  # the rays do sample the sphere
    both = hit & hit_ref
    # Masks may only differ on grazing rays (closest approach within 1e-3 radius of the sphere),
    # where the hit is ill-conditioned.
    o, d = np3(rays.o) - np3(centre)[:, None], np3(rays.d)
    closest = np.linalg.norm(o - np.sum(o * d, axis=0) * d, axis=0)
    grazing = np.abs(closest - radius) < 1e-3 * radius
    assert np.all((hit == hit_ref) | grazing)
    dt = np.abs(np.array(pi.t)[both] - np.array(ref.t)[both])
    dn = np.linalg.norm(np3(si.n) - np3(ref.n), axis=0)[both]
    assert np.array_equal(np.isfinite(np.array(pi.t)), hit)
    return dt.max(), dn.max(), si, ref, both


def test_matches_native_sphere(method):
    scene, alg, _ = scene_with(sphere_dict(**method))
    dt, dn, si, ref, both = compare_with_native_sphere(alg, {"type": "sphere"}, random_rays(1000))
    assert dt < T_TOL and dn < N_TOL
    # Same uv parameterisation, tangents and hence shading frame as the native sphere.
    assert np.abs(np3(si.wi) - np3(ref.wi))[:, both].max() < 10 * N_TOL
    dpdu, dpdu_ref = np3(si.dp_du)[:, both], np3(ref.dp_du)[:, both]
    assert np.abs(dpdu - dpdu_ref).max() < 1e-3 * np.abs(dpdu_ref).max()


def test_matches_native_sphere_under_to_world():
    T = mi.ScalarTransform4f
    to_world = T().translate([0.3, -0.2, 0.5]) @ T().rotate([0.6, 0.0, 0.8], 40) @ T().scale(1.7)
    scene, alg, _ = scene_with(sphere_dict(to_world=to_world))
    rays = random_rays(1000, seed=1, radius=8.0, centre=(0.3, -0.2, 0.5), spread=1.7)
    dt, dn, *_ = compare_with_native_sphere(alg, {"type": "sphere", "to_world": to_world}, rays,
                                            centre=(0.3, -0.2, 0.5), radius=1.7)
    assert dt < 1.7 * T_TOL and dn < N_TOL


def test_normals_point_outward_for_rays_from_inside_too():
    """Normals point to f > 0 (outward for the sphere), also seen from inside: dielectrics need it."""
    scene, alg, _ = scene_with(sphere_dict())
    rng = np.random.default_rng(2)
    d = rng.normal(size=(3, 500))
    d /= np.linalg.norm(d, axis=0)
    rays = mi.Ray3f(mi.Point3f(rng.uniform(-0.3, 0.3, size=(3, 500)).astype(np.float32)),
                    mi.Vector3f(d.astype(np.float32)))
    si = alg.compute_surface_interaction(rays, alg.ray_intersect_preliminary(rays))
    assert np.all(np.array(si.is_valid()))
    p, n = np3(si.p), np3(si.n)
    assert np.all(np.sum(p * n, axis=0) > 0.99)
    assert np.all(np.array(si.wi.z) < 0)  # the ray arrives from inside, as for Mitsuba's sphere


def test_flip_normals_reverses_the_normal():
    rays = random_rays(500, seed=3)
    _, plain, _ = scene_with(sphere_dict())
    _, flipped, _ = scene_with(sphere_dict(flip_normals=True))
    si = plain.compute_surface_interaction(rays, plain.ray_intersect_preliminary(rays))
    si_f = flipped.compute_surface_interaction(rays, flipped.ray_intersect_preliminary(rays))
    hit = np.array(si.is_valid())
    assert hit.any()
    assert np.allclose(np3(si_f.n)[:, hit], -np3(si.n)[:, hit], atol=1e-6)
    assert np.allclose(np3(si_f.sh_frame.n)[:, hit], -np3(si.sh_frame.n)[:, hit], atol=1e-6)


def test_surface_interaction_fields():
    scene, alg, _ = scene_with(sphere_dict())
    rays = random_rays(500, seed=4)
    rays.time = mi.Float(0.25)
    si = alg.compute_surface_interaction(rays, alg.ray_intersect_preliminary(rays))
    hit = np.array(si.is_valid())
    p = np3(si.p)[:, hit]
    assert np.abs(np.sum(p * p, axis=0) - 1).max() < 1e-4  # on the surface
    assert np.allclose(p, np3(rays.o)[:, hit] + np3(si.t)[hit] * np3(rays.d)[:, hit], atol=1e-5)
    frame = si.sh_frame
    for a, b in ((frame.s, frame.t), (frame.s, frame.n), (frame.t, frame.n)):
        assert np.abs(np.sum(np3(a) * np3(b), axis=0)[hit]).max() < 1e-5
    n = np3(si.n)[:, hit]
    for tangent in (si.dp_du, si.dp_dv):
        tangent = np3(tangent)[:, hit]
        cos = np.sum(tangent * n, axis=0) / np.maximum(np.linalg.norm(tangent, axis=0), 1e-12)
        assert np.abs(cos).max() < 1e-4
    uv = np3(si.uv)[:, hit]
    assert uv.min() >= 0 and uv.max() <= 1
    assert np.allclose(np3(si.wi)[:, hit], np3(si.to_local(-rays.d))[:, hit], atol=1e-6)
    assert np.allclose(np.array(si.time), 0.25)
    assert np.all(np.array(si.shape == mi.ShapePtr(alg))[hit])
    assert not np.any(np.array(si.shape == mi.ShapePtr(alg))[~hit])
    assert np.all(np.isinf(np.array(si.t)[~hit]))


def test_ray_test_agrees_with_preliminary_and_respects_maxt():
    scene, alg, _ = scene_with(sphere_dict())
    ray = mi.Ray3f(mi.Point3f(0, 0, 5), mi.Vector3f(0, 0, -1))
    pi = alg.ray_intersect_preliminary(ray)
    assert np.allclose(np.array(pi.t), 4.0, atol=T_TOL) and bool(np.array(alg.ray_test(ray))[0])
    ray.maxt = 3.9  # closed form: the hit is at t = 4
    assert not np.array(alg.ray_intersect_preliminary(ray).is_valid())[0]
    assert not np.array(alg.ray_test(ray))[0]
    assert not np.array(alg.ray_test(ray, False))[0]


def test_native_ray_tracing_never_reports_the_placeholder_triangle():
    # The placeholder spans the box diagonal: aim rays across that diagonal.
    scene, alg, _ = scene_with(sphere_dict())
    s = np.linspace(-1.0, 1.0, 201)
    o = np.stack([s - 0.5, s + 0.5, s]).astype(np.float32)
    d = np.tile(np.array([[1.0], [-1.0], [0.0]], dtype=np.float32) / np.sqrt(2), (1, s.size))
    # Mitsuba's own query (mi.Scene.ray_intersect itself sees algebraic shapes once patched).
    si = tracing.native("ray_intersect")(scene, mi.Ray3f(mi.Point3f(o), mi.Vector3f(d)))
    assert not np.any(np.array(si.is_valid()))


# ----------------------------------------------------------------------------- box, transform, printing
def test_bbox_is_the_transformed_box():
    T = mi.ScalarTransform4f
    to_world = T().translate([1, 2, 3]) @ T().rotate([0, 0, 1], 90) @ T().scale([2, 1, 1])
    scene, alg, _ = scene_with(shape_dict(equation=SPHERE, bbox_min=[-1, -2, -3], bbox_max=[1, 2, 3],
                                          to_world=to_world))
    box = alg.bbox()
    # x' = -y + 1, y' = 2x + 2, z' = z + 3 (rotation by 90 degrees about z after scaling x by 2)
    assert np.allclose(np3(box.min).ravel(), [-1, 0, 0], atol=1e-5)
    assert np.allclose(np3(box.max).ravel(), [3, 4, 6], atol=1e-5)
    scene_box = scene.bbox()
    assert np.allclose(np3(scene_box.min), [-1, 0, 0], atol=1e-5)
    assert np.allclose(np3(scene_box.max), [3, 4, 6], atol=1e-5)


def test_to_string_describes_the_shape():
    scene, alg, _ = scene_with(shape_dict(surface="barth_sextic", basis="lagrange"))
    text = str(alg)
    for word in ("AlgebraicShape", "barth_sextic", "degree = 6", "lagrange", "to_world", "bsdf"):
        assert word in text
    assert "x^2 + y^2 + z^2 - 1" in str(load_shape(**sphere_dict()))


def test_traverse_update_of_to_world_moves_the_hit():
    scene, alg, _ = scene_with(sphere_dict())
    params = mi.traverse(scene)
    assert "alg.to_world" in params
    ray = mi.Ray3f(mi.Point3f(0, 0, 5), mi.Vector3f(0, 0, -1))
    assert np.allclose(np.array(alg.ray_intersect_preliminary(ray).t), 4.0, atol=T_TOL)
    params["alg.to_world"] = mi.ScalarTransform4f().translate([0, 0, 1.5])
    params.update()
    # Closed form: the unit sphere now centred at z = 1.5 is hit at t = 5 - 2.5.
    assert np.allclose(np.array(alg.ray_intersect_preliminary(ray).t), 2.5, atol=T_TOL)
    assert np.allclose(np3(alg.bbox().max).ravel(), [1.1, 1.1, 2.6], atol=1e-5)


# --- named equation parameters -------------------------------------------------------------------
RADIUS_SPHERE = dict(equation="x^2 + y^2 + z^2 - R^2", **BOX)


def test_equation_parameter_sets_the_surface():
    ray = mi.Ray3f(mi.Point3f(0, 0, 5), mi.Vector3f(0, 0, -1))
    alg = load_shape(**RADIUS_SPHERE, R=0.5)
    assert np.allclose(np.array(alg.ray_intersect_preliminary(ray).t), 4.5, atol=T_TOL)  # 5 - R


def test_equation_parameter_from_xml():
    alg = mi.load_string("""<scene version="3.0.0"><shape type="algebraic" id="s">
        <string name="equation" value="x^2 + y^2 + z^2 - R^2"/><float name="R" value="0.75"/>
        <point name="bbox_min" value="-1.1, -1.1, -1.1"/><point name="bbox_max" value="1.1, 1.1, 1.1"/>
        </shape></scene>""").shapes()[0]
    assert mi.traverse(alg)["R"][0] == pytest.approx(0.75)


@pytest.mark.parametrize("params, words", [
    (dict(), ("'R'", "no value", "<float name=\"R\"")),
    (dict(R=1.0, Q=2.0), ("'Q'", "not used", "parameters are R")),
    (dict(R=1.0, equation="x^2 + y^2 + z^2 - step^2"), ("'step'", "collide")),
    (dict(R="one"), ("'R'", "must be a float")),
])
def test_bad_equation_parameters_are_rejected_naming_them(params, words):
    with pytest.raises(Exception) as info:
        load_shape(**{**RADIUS_SPHERE, **params})
    for word in words:
        assert word in str(info.value)


def test_float_property_without_parameters_in_the_equation_is_rejected():
    with pytest.raises(Exception, match="'R' not used by the equation .the equation has no parameters"):
        load_shape(**sphere_dict(R=1.0))


@pytest.mark.parametrize("preset, defaults", [
    ("torus", {"R": 1.0, "r": 0.4}), ("kummer_quartic", {"mu": 1.3}), ("sphere", {"radius": 1.0})])
def test_presets_expose_their_parameters(preset, defaults):
    scene, alg, _ = scene_with(shape_dict(surface=preset))
    params = mi.traverse(scene)
    for name, value in defaults.items():
        assert params[f"alg.{name}"][0] == pytest.approx(value)
        assert params.flags(f"alg.{name}") & mi.ParamFlags.NonDifferentiable == 0


def _render(scene):
    return np.array(mi.render(scene, seed=1, spp=2))


def _torus_scene(**torus):
    return mi.load_dict({
        "type": "scene", "integrator": {"type": "algebraic_path", "max_depth": 3},
        "sensor": {"type": "perspective", "fov": 40,
                   "to_world": mi.ScalarTransform4f().look_at(origin=[0, -3, 2], target=[0, 0, 0], up=[0, 0, 1]),
                   "film": {"type": "hdrfilm", "width": 24, "height": 16}},
        "light": {"type": "constant"},
        "alg": {"type": "algebraic", "surface": "torus", **torus}})


def test_parameter_edited_through_traverse_renders_like_a_fresh_load():
    scene = _torus_scene()
    params = mi.traverse(scene)
    params["alg.R"] = 0.8
    params["alg.r"] = 0.3
    params.update()
    edited = _render(scene)
    fresh = _render(_torus_scene(R=0.8, r=0.3))
    assert np.abs(edited - _render(_torus_scene())).max() > 0.05  # the edit changed the image
    # Mitsuba's film accumulation alone differs by up to ~5e-7 between identical renders.
    assert np.abs(edited - fresh).max() < 1e-5


def test_editing_parameters_and_to_world_compiles_no_kernel():
    scene = _torus_scene()
    params = mi.traverse(scene)
    _render(scene)
    params["alg.r"] = 0.35  # first edit: may compile the update's own small kernels
    params["alg.to_world"] = mi.ScalarTransform4f().translate([0.1, 0, 0])
    params.update()
    _render(scene)
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        dr.kernel_history()  # clears the history
        params["alg.r"] = 0.3
        params["alg.R"] = 0.9
        params["alg.to_world"] = mi.ScalarTransform4f().translate([0, 0.2, 0.1]).scale(1.1)
        params.update()
        _render(scene)
        kernels = [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, False)
    assert kernels
    assert all(k["cache_hit"] for k in kernels)


@pytest.mark.parametrize("method", [dict(basis="chebyshev", segments="uniform"),
                                    dict(basis="bernstein", root_finder="isolate", segments="adaptive")],
                         ids=["march", "isolate"])
def test_parametric_preset_hits_like_its_literal_equation(method):
    # The torus preset (parameters R, r as opaque coefficients) against the same torus written with
    # literal coefficients: the same hits; |dt| from r = 0.4 being float32 in one, float64 in the other.
    from mitsuba_algebraic.surfaces import presets
    parametric = load_shape(surface="torus", **method)
    literal = load_shape(equation=presets.equation("torus"), bbox_min=[-1.5, -1.5, -0.5], bbox_max=[1.5, 1.5, 0.5],
                         **method)
    rng = np.random.default_rng(4)
    o = rng.uniform(-3, 3, (3, 4000))
    d = rng.uniform(-1, 1, (3, 4000)) - o
    d /= np.linalg.norm(d, axis=0)
    ray = mi.Ray3f(mi.Point3f(*o), mi.Vector3f(*d))
    ta = np.array(parametric.ray_intersect_preliminary(ray).t)
    tb = np.array(literal.ray_intersect_preliminary(ray).t)
    assert np.array_equal(np.isfinite(ta), np.isfinite(tb))
    assert np.isfinite(ta).sum() > 1000
    hit = np.isfinite(ta)
    assert np.abs(ta[hit] - tb[hit]).max() < T_TOL
