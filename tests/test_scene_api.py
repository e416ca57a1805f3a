"""Tests of ``mitsuba_algebraic.plugin.scene_api``: Mitsuba's Python integrators see algebraic shapes.

References are Mitsuba's native ``sphere`` rendered by the same integrator, compared by block
means at equal spp with the noise model of tests/test_integrator.py (``assert_blocks_agree``:
z-scores of 8×8-pixel block means, max |z| < 5, rms z < 2). The sphere scene holds the
sphere, its shadow on the native floor (cast by a native area light) and its image in a
native mirror, so camera rays, bounces and shadow rays all meet the algebraic shape.
"""
import drjit as dr
import mitsuba as mi
import numpy as np
import pytest
from test_integrator import (
    DIFFUSE,
    GLASS,
    algebraic_sphere,
    assert_blocks_agree,
    block_z,
    cornell_scene,
    native_sphere,
    render,
    sphere_scene,
)

from mitsuba_algebraic.plugin import scene_api, tracing


def register_tutorial_integrator():
    """Register ``tutorial_direct`` for the active variant: direct illumination written the way
    Mitsuba's tutorials teach (subclass ``mi.SamplingIntegrator``; ``scene.ray_intersect``,
    ``scene.sample_emitter_direction(..., test_visibility=True)``, ``bsdf.eval``), plus emitters
    hit by camera rays."""

    class TutorialIntegrator(mi.SamplingIntegrator):
        def sample(self, scene, sampler, ray, medium=None, active=True):
            si = scene.ray_intersect(ray, active)
            result = dr.select(si.is_valid(), si.emitter(scene).eval(si), 0)
            bsdf = si.bsdf(ray)
            ds, weight = scene.sample_emitter_direction(si, sampler.next_2d(), True, si.is_valid())
            value = bsdf.eval(mi.BSDFContext(), si, si.to_local(ds.d), si.is_valid())
            result += dr.select(si.is_valid() & (ds.pdf > 0), value * weight, 0)
            return mi.Spectrum(result), si.is_valid(), []

    mi.register_integrator("tutorial_direct", lambda props: TutorialIntegrator(props))


#: A scattering, absorbing interior (mean free path 0.67, a third of the sphere's diameter).
MEDIUM = {"type": "homogeneous", "albedo": {"type": "rgb", "value": [0.9, 0.6, 0.3]}, "sigma_t": 1.5}


# --------------------------------------------------------------------------- Python integrators

@pytest.mark.parametrize("integrator", [{"type": "prb"}, {"type": "prb_basic"}, {"type": "tutorial_direct"},
                                        {"type": "prb", "max_depth": 3, "hide_emitters": True}])
def test_python_integrator_renders_algebraic_sphere_like_native(integrator):
    register_tutorial_integrator()
    # spp = 64 at 32×32, as the algebraic_path tests (measured max |z| 1.6, rms 0.8 for prb).
    native = sphere_scene(native_sphere(DIFFUSE))
    ours = sphere_scene(algebraic_sphere(DIFFUSE))
    assert_blocks_agree(native, integrator, ours, integrator, spp=64)


def test_prb_renders_several_algebraic_shapes_like_native_ones():
    # Three spheres of one surface (traced as one group, tests/test_shape_groups.py) and the
    # floor's shadows and mirror images of them; spp = 64 as above.
    T = mi.ScalarTransform4f
    places = {"sphere": T().translate([-1.2, -0.4, 0.3]).scale(0.6),
              "second": T().translate([0.3, -0.5, -0.6]).scale(0.5),
              "third": T().translate([1.4, -0.3, 0.4]).scale(0.7)}

    def scene(make):
        first, *others = places.items()
        return sphere_scene(make(DIFFUSE, first[1]), extra={k: make(GLASS if k == "third" else DIFFUSE, v)
                                                            for k, v in others})

    ours = scene(algebraic_sphere)
    assert [len(g.shapes) for g in tracing.algebraic_shapes(ours).groups] == [3]
    assert_blocks_agree(scene(native_sphere), {"type": "prb"}, ours, {"type": "prb"}, spp=64)


def test_sample_emitter_direction_with_visibility_sees_algebraic_shadows():
    # Points on the floor around the sphere, the same emitter samples in both scenes: the
    # visibility-tested weights and pdfs agree with those of the native sphere's scene.
    def query(sphere):
        scene = sphere_scene(sphere, mirror=False)
        n = 4096
        rng = np.random.default_rng(3)
        ref = dr.zeros(mi.SurfaceInteraction3f, n)
        ref.p = mi.Point3f(rng.uniform(-3, 1, n), np.full(n, -0.999), rng.uniform(-2, 2, n))
        ref.n = mi.Normal3f(0, 1, 0)
        sample = mi.Point2f(rng.uniform(0, 1, n), rng.uniform(0, 1, n))
        ds, weight = scene.sample_emitter_direction(ref, sample, True)
        return np.array(weight), np.array(ds.pdf)

    weight, pdf = query(algebraic_sphere(DIFFUSE))
    weight_ref, pdf_ref = query(native_sphere(DIFFUSE))
    shadowed = (pdf_ref == 0)
    assert 0.1 < shadowed.mean() < 0.9
    # Samples grazing the silhouette may differ by the root finder's accuracy.
    assert np.mean((pdf == 0) != shadowed) < 0.002
    agree = (pdf == 0) == shadowed
    assert np.allclose(weight[:, agree], weight_ref[:, agree], rtol=1e-5, atol=1e-6)


def test_dielectric_sphere_with_scattering_interior_under_prbvolpath_matches_native():
    # spp = 64: measured max |z| 2.5, rms 0.8. Control: the same comparison rejects the
    # sphere without its medium (clear glass: measured max |z| 6.7).
    def scene(sphere, medium=True):
        d = sphere(GLASS)
        if medium:
            d["interior"] = MEDIUM
        return sphere_scene(d, mirror=False)

    integrator = {"type": "prbvolpath", "max_depth": 8}
    a, _ = assert_blocks_agree(scene(native_sphere), integrator, scene(algebraic_sphere), integrator, spp=64)
    b = render(scene(native_sphere), integrator, 64, seed=1)
    clear = render(scene(algebraic_sphere, medium=False), integrator, 64, seed=2)
    assert np.abs(block_z(a, b, clear)).max() > 5


def test_algebraic_path_warns_once_that_it_ignores_media(log_messages):
    d = algebraic_sphere(GLASS)
    d["interior"] = MEDIUM
    scene = sphere_scene(d, mirror=False)
    integrator = mi.load_dict({"type": "algebraic_path"})
    for seed in range(2):
        mi.render(scene, integrator=integrator, spp=1, seed=seed)
    found = [text for level, text in log_messages if level == mi.LogLevel.Warn and "media" in text]
    assert len(found) == 1 and "'sphere'" in found[0] and "prbvolpath" in found[0]


def test_interaction_fields_match_the_shapes_own_method():
    # PreliminaryIntersection3f.compute_surface_interaction on mixed lanes: algebraic hits
    # get the shape's own interaction, native hits Mitsuba's.
    scene = sphere_scene(algebraic_sphere(DIFFUSE))
    shape = tracing.algebraic_shapes(scene)[0]
    rng = np.random.default_rng(0)
    target = rng.uniform(-1.5, 1.5, size=(3, 512))
    o = np.array([[0.0], [2.5], [7.0]])
    d = target - o
    ray = mi.Ray3f(mi.Point3f(np.repeat(o, 512, axis=1)), mi.Vector3f(d / np.linalg.norm(d, axis=0)))
    pi = scene.ray_intersect_preliminary(ray)
    si = pi.compute_surface_interaction(ray)
    on_shape = np.array(si.shape == mi.ShapePtr(shape))
    assert 0.2 < on_shape.mean() < 0.8
    own = shape.compute_surface_interaction(ray, shape.ray_intersect_preliminary(ray))
    assert np.allclose(np.array(si.n)[:, on_shape], np.array(own.n)[:, on_shape], atol=1e-6)
    assert np.allclose(np.array(si.uv)[:, on_shape], np.array(own.uv)[:, on_shape], atol=1e-6)
    native = tracing.native("ray_intersect")(scene, ray)
    elsewhere = ~on_shape & np.array(native.is_valid())
    assert elsewhere.mean() > 0.2
    assert np.array_equal(np.array(si.is_valid())[~on_shape], np.array(native.is_valid())[~on_shape])
    assert np.allclose(np.array(si.p)[:, elsewhere], np.array(native.p)[:, elsewhere], atol=1e-5)


def test_every_overload_of_the_scene_queries_sees_the_shape():
    # The positional layouts of Mitsuba 3.9.1's overloads, and keywords.
    scene = sphere_scene(algebraic_sphere(DIFFUSE), mirror=False)
    shape = tracing.algebraic_shapes(scene)[0]
    ray = mi.Ray3f(mi.Point3f(0, 0, 5), mi.Vector3f(0, 0, -1))
    on = mi.Bool(True)
    flags = mi.RayFlags.All
    for si in (scene.ray_intersect(ray), scene.ray_intersect(ray, on), scene.ray_intersect(ray, active=on),
               scene.ray_intersect(ray, flags, False), scene.ray_intersect(ray, flags, False, on),
               scene.ray_intersect(ray, flags, False, False, 0, 0, on),
               scene.ray_intersect(ray, ray_flags=flags, coherent=True, active=on)):
        assert np.allclose(np.array(si.t), 4.0, atol=1e-4) and np.array(si.shape == mi.ShapePtr(shape)).all()
    for pi in (scene.ray_intersect_preliminary(ray), scene.ray_intersect_preliminary(ray, True),
               scene.ray_intersect_preliminary(ray, True, on),
               scene.ray_intersect_preliminary(ray, True, False, 0, 0, on),
               scene.ray_intersect_preliminary(ray, coherent=False, reorder=False, active=on)):
        assert np.allclose(np.array(pi.t), 4.0, atol=1e-4) and np.array(pi.shape == mi.ShapePtr(shape)).all()
    for hit in (scene.ray_test(ray), scene.ray_test(ray, on), scene.ray_test(ray, False, on),
                scene.ray_test(ray, active=on)):
        assert np.array(hit).all()
    off = mi.Bool(False)
    assert not np.array(scene.ray_test(ray, off)).any()
    assert not np.array(scene.ray_intersect(ray, flags, False, off).is_valid()).any()
    assert not np.array(scene.ray_intersect_preliminary(ray, False, off).is_valid()).any()


# --------------------------------------------------------------------------- invisible elsewhere

@pytest.mark.parametrize("integrator", ["path", "prb", "algebraic_path"])
def test_scene_without_algebraic_shapes_renders_as_without_the_package(integrator):
    # Mitsuba's accumulation is not bitwise deterministic (identical renders differ by up to
    # ~5e-7; measured here 0 to 1.2e-7): 1e-6 relative is far below any change in the estimator.
    scene = cornell_scene()
    ours = render(scene, {"type": integrator}, 16, seed=4)
    scene_api.uninstall()
    try:
        plain = render(scene, {"type": integrator}, 16, seed=4)
    finally:
        scene_api.install()
    assert np.abs(ours - plain).max() <= 1e-6 * max(1.0, np.abs(plain).max())


def test_patched_methods_fall_through_to_mitsuba_without_algebraic_shapes(monkeypatch):
    scene = cornell_scene()
    calls = []
    original = tracing.ray_intersect_preliminary
    monkeypatch.setattr(tracing, "ray_intersect_preliminary",
                        lambda *args, **kwargs: calls.append(1) or original(*args, **kwargs))
    ray = mi.Ray3f(mi.Point3f(0, 1, 3.9), mi.Vector3f(0, 0, -1))
    assert np.array(scene.ray_intersect(ray).is_valid()).all()
    assert np.array(scene.ray_intersect_preliminary(ray, True).is_valid()).all()
    assert calls == []
    assert mi.Scene.ray_intersect_preliminary is not tracing.native("ray_intersect_preliminary")


# --------------------------------------------------------------------------- loading

TWO_SPHERES_XML = """<scene version="3.0.0">
    <bsdf type="diffuse" id="shared"/>
    {shapes}
</scene>"""


def xml_sphere(x, bsdf):
    return f"""<shape type="algebraic">
        <string name="equation" value="x^2 + y^2 + z^2 - 1"/>
        <point name="bbox_min" value="-1.1, -1.1, -1.1"/> <point name="bbox_max" value="1.1, 1.1, 1.1"/>
        <transform name="to_world"><translate x="{x}"/></transform>
        {bsdf}
    </shape>"""


def hits_per_shape(scene):
    """Number of camera rays (64×64, looking down -z from z = 8) hitting each algebraic shape."""
    shapes = tracing.algebraic_shapes(scene)
    s = np.linspace(-3.5, 3.5, 64)
    x, y = np.meshgrid(s, s)
    o = np.stack([x.ravel(), y.ravel(), np.full(x.size, 8.0)])
    ray = mi.Ray3f(mi.Point3f(o), mi.Vector3f(0, 0, -1))
    si = scene.ray_intersect(ray)
    return [int(dr.count(si.shape == mi.ShapePtr(shape))[0]) for shape in shapes]


@pytest.mark.parametrize("bsdf", ['<bsdf type="diffuse"/>', '<ref id="shared"/>'])
@pytest.mark.parametrize("loader", ["load_string", "load_file"])
def test_two_algebraic_shapes_with_identical_bsdfs_survive_xml_loading(bsdf, loader, tmp_path):
    # load_file is the CLI's loader (mitsuba-algebraic render).
    xml = TWO_SPHERES_XML.format(shapes=xml_sphere(-1.5, bsdf) + xml_sphere(1.5, bsdf))
    if loader == "load_file":
        (tmp_path / "two.xml").write_text(xml)
        scene = mi.load_file(str(tmp_path / "two.xml"))
    else:
        scene = mi.load_string(xml)
    hits = hits_per_shape(scene)
    # Each unit sphere covers π / 7² of the 7×7 window: ~262 of 4096 rays.
    assert len(hits) == 2 and all(240 < h < 290 for h in hits)


def test_two_algebraic_shapes_with_identical_bsdfs_survive_dict_loading():
    T = mi.ScalarTransform4f
    bsdf = {"type": "diffuse"}
    scene = mi.load_dict({"type": "scene",
                          "a": algebraic_sphere(bsdf, T().translate([-1.5, 0, 0])),
                          "b": algebraic_sphere(bsdf, T().translate([1.5, 0, 0])),
                          # Two native meshes with the same BSDF, which Mitsuba does merge (behind).
                          "c": {"type": "cube", "bsdf": bsdf, "to_world": T().translate([0, 0, -5])},
                          "d": {"type": "cube", "bsdf": bsdf, "to_world": T().translate([3, 0, -5])}})
    hits = hits_per_shape(scene)
    assert len(hits) == 2 and all(240 < h < 290 for h in hits)
    assert sum(type(shape).__name__ == "Mesh" for shape in scene.shapes()) == 1


def test_algebraic_shape_in_an_instanced_shapegroup_is_refused_at_load():
    group = {"type": "shapegroup", "blob": algebraic_sphere(DIFFUSE)}
    with pytest.raises(ValueError, match="'blob'.*shapegroup.*to_world"):
        mi.load_dict({"type": "scene", "group": group,
                      "inst": {"type": "instance", "shapegroup": {"type": "ref", "id": "group"}}})
    xml = TWO_SPHERES_XML.format(shapes=f"""<shape type="shapegroup" id="g">{xml_sphere(0, '')}</shape>
        <shape type="instance"><ref id="g"/></shape>""")
    with pytest.raises(ValueError, match="shapegroup"):
        mi.load_string(xml)


# --------------------------------------------------------------------------- variants

def test_scalar_variant_is_refused_naming_the_supported_ones():
    import mitsuba_algebraic
    try:
        mi.set_variant("scalar_rgb")
        with pytest.raises(Exception, match="'scalar_rgb' is not supported.*llvm_ad_rgb"):
            mi.load_dict(algebraic_sphere(DIFFUSE))
    finally:
        mi.set_variant("llvm_ad_rgb")
        mitsuba_algebraic.register()


def test_switching_variants_in_one_process_renders_in_each():
    import mitsuba_algebraic
    means = {}
    try:
        for variant in ("llvm_ad_mono", "llvm_ad_rgb"):
            # mi.set_variant is wrapped to call mitsuba_algebraic.register() (an explicit call,
            # as the README also allows, is then a no-op).
            mi.set_variant(variant)
            scene = sphere_scene(algebraic_sphere(DIFFUSE))
            for integrator in ("algebraic_path", "prb"):
                image = np.array(mi.render(scene, integrator=mi.load_dict({"type": integrator}), spp=4))
                means[variant, integrator] = image.mean()
    finally:
        mi.set_variant("llvm_ad_rgb")
        mitsuba_algebraic.register()
    # Mono is the luminance of the RGB image: the means agree to the noise of 4 spp.
    assert all(0.05 < m < 0.2 for m in means.values()), means
    assert abs(means["llvm_ad_mono", "prb"] - means["llvm_ad_rgb", "prb"]) < 0.02
