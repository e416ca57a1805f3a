"""Tests of the integrators ``algebraic_path`` and ``algebraic_aov``.

References are Mitsuba's own ``path`` and ``aov`` integrators, on native shapes.

Noise model of the image comparisons (``assert_blocks_agree``): images are 32×32 with a box
reconstruction filter, so every sample lands in exactly one pixel and pixels are independent.
Two native renders (seeds 0, 1) and ours (seed 2) are, if the estimators agree, three
independent estimates of one image. Per block of n = 8×8 pixels the per-pixel variance σ² is
the sample variance across the three images averaged over the block, and the block mean of
ours minus the mean of the two native block means has standard deviation √(1.5 σ²/n).
Thresholds on these z-scores (16 blocks × 3 channels per image):

- Z_MAX = 5: a Gaussian exceeds 5σ with probability 6e-7; path-tracing noise is heavier
  tailed, and native-vs-native comparisons of the scenes below (seeds 2..5 against 0, 1)
  measured max |z| between 0.97 and 2.9.
- Z_RMS_MAX = 2: catches a small bias present in every block; the RGB z-scores of a block are
  strongly correlated (gray scenes), so the RMS fluctuates more than 48 independent values
  would: native-vs-native measured 0.46 to 1.35.

The seeds are fixed, so the tests are deterministic.
"""
import mitsuba as mi
import numpy as np
import pytest

RES = 32
BLOCK = 8
Z_MAX = 5.0
Z_RMS_MAX = 2.0
#: Absolute floor of the tolerance, for blocks without noise (e.g. uniformly black).
ABS_FLOOR = 1e-4

UNIT_SPHERE = "x^2 + y^2 + z^2 - 1"


# --------------------------------------------------------------------------- helpers

def render(scene, integrator, spp, seed):
    return np.array(mi.render(scene, integrator=mi.load_dict(integrator), spp=spp, seed=seed))


def block_means(image):
    h, w, c = image.shape
    return image.reshape(h // BLOCK, BLOCK, w // BLOCK, BLOCK, c).mean(axis=(1, 3))


def block_z(native_a, native_b, ours):
    """z-scores of block means of ``ours`` against the mean of the two native renders.

    Under the hypothesis that all three images are independent estimates of the same image,
    the per-pixel variance σ² of a block is estimated from the three (sample variance across
    the images, averaged over the block's pixels), and ours - (native_a + native_b)/2 has
    variance 1.5 σ²/n for a block of n pixels.
    """
    h, w, c = native_a.shape
    stack = np.stack([native_a, native_b, ours])
    var_pixel = stack.var(axis=0, ddof=1).reshape(h // BLOCK, BLOCK, w // BLOCK, BLOCK, c).mean(axis=(1, 3))
    sigma_diff = np.sqrt(1.5 * var_pixel / BLOCK ** 2) + ABS_FLOOR
    return (block_means(ours) - 0.5 * (block_means(native_a) + block_means(native_b))) / sigma_diff


def assert_blocks_agree(scene_native, native, scene_ours, ours, spp):
    """Native renders with seeds 0 and 1, ours with seed 2; block means agree within noise."""
    a = render(scene_native, native, spp, seed=0)
    b = render(scene_native, native, spp, seed=1)
    c = render(scene_ours, ours, spp, seed=2)
    z = block_z(a, b, c)
    assert np.abs(z).max() < Z_MAX, f"max |z| = {np.abs(z).max():.2f}\n{np.round(z[..., 0], 1)}"
    assert np.sqrt(np.mean(z ** 2)) < Z_RMS_MAX, f"rms z = {np.sqrt(np.mean(z ** 2)):.2f}"
    return a, c


def film(res=RES):
    return {"type": "hdrfilm", "width": res, "height": res, "rfilter": {"type": "box"},
            "pixel_format": "rgb"}


def cornell_scene(environment=True):
    """Mitsuba's Cornell box with a glass, a rough metal and a mirror sphere (no algebraic shape)."""
    d = mi.cornell_box()
    d["sensor"]["film"] = film()
    del d["small-box"], d["large-box"]
    d["glass"] = {"type": "sphere", "center": [-0.45, -0.65, -0.2], "radius": 0.35,
                  "bsdf": {"type": "dielectric"}}
    d["rough"] = {"type": "sphere", "center": [0.45, -0.65, 0.2], "radius": 0.35,
                  "bsdf": {"type": "roughconductor", "alpha": 0.2}}
    d["mirror"] = {"type": "sphere", "center": [0.2, 0.3, -0.5], "radius": 0.25,
                   "bsdf": {"type": "conductor"}}
    # The box is open towards the camera, so the environment is seen and lights the scene.
    if environment:
        d["env"] = {"type": "constant", "radiance": {"type": "rgb", "value": 0.5}}
    return mi.load_dict(d)


def sphere_scene(sphere, floor_bsdf=None, mirror=True, light=True, environment=0.05, extra=None):
    """A sphere on a floor, lit by an area light from the upper right (its shadow falls to the
    lower left), with a mirror behind it to the left (its reflection) and a dim environment."""
    T = mi.ScalarTransform4f
    floor_bsdf = floor_bsdf or {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.6, 0.6, 0.6]}}
    d = {
        "type": "scene",
        "sensor": {"type": "perspective", "fov": 45,
                   "to_world": T().look_at(origin=[0.0, 2.5, 7.0], target=[0.0, -0.4, -0.5], up=[0, 1, 0]),
                   "film": film(), "sampler": {"type": "independent"}},
        "sphere": sphere,
        "floor": {"type": "rectangle", "bsdf": floor_bsdf,
                  "to_world": T().translate([0, -1, 0]).rotate([1, 0, 0], -90).scale(4)},
        "env": {"type": "constant", "radiance": {"type": "rgb", "value": environment}},
    }
    if light:
        d["light"] = {"type": "rectangle",
                      "to_world": T().translate([2.5, 3.0, 1.0]).rotate([1, 0, 0], 90).scale(0.6),
                      "emitter": {"type": "area", "radiance": {"type": "rgb", "value": 15.0}}}
    if mirror:
        d["mirror"] = {"type": "rectangle", "bsdf": {"type": "conductor"},
                       "to_world": T().translate([-0.5, 0.5, -2.0]).rotate([0, 1, 0], 20).scale([2, 1.5, 1])}
    d.update(extra or {})
    return mi.load_dict(d)


def native_sphere(bsdf, to_world=None):
    d = {"type": "sphere", "bsdf": bsdf}
    if to_world is not None:
        d["to_world"] = to_world
    return d


def algebraic_sphere(bsdf, to_world=None, **method):
    d = {"type": "algebraic", "equation": UNIT_SPHERE,
         "bbox_min": mi.ScalarPoint3f(-1.1), "bbox_max": mi.ScalarPoint3f(1.1), "bsdf": bsdf, **method}
    if to_world is not None:
        d["to_world"] = to_world
    return d


DIFFUSE = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.8, 0.3, 0.2]}}

#: The shape's intersection methods the render tests run: the paper's march (chosen explicitly) and
#: the default, the certified isolator (float64 samples inside the render's kernels).
METHODS = {"march": {"basis": "chebyshev", "segments": "uniform"}, "isolate": {}}


# --------------------------------------------------------------------------- parameters

def test_parameters_default_to_those_of_path():
    integrator = mi.load_dict({"type": "algebraic_path"})
    assert integrator.max_depth == 0xFFFFFFFF  # -1, as path's uint32 mapping
    assert integrator.rr_depth == 5
    assert integrator.hide_emitters is False
    assert "max_depth = -1" in integrator.to_string()


@pytest.mark.parametrize("params, message", [
    ({"max_depth": -2}, "'max_depth' must be -1"),
    ({"rr_depth": 0}, "'rr_depth' must be >= 1"),
    ({"max_depth": 2.5}, "'max_depth' must be an integer"),
    ({"rr_depth": "5"}, "'rr_depth' must be an integer"),
    ({"hide_emitters": 1}, "hide_emitters"),
])
def test_bad_parameters_raise_naming_the_parameter(params, message):
    # Mitsuba's loader wraps the plugin's ValueError/TypeError in a RuntimeError with its text.
    with pytest.raises((ValueError, TypeError, RuntimeError), match=message):
        mi.load_dict({"type": "algebraic_path", **params})


def test_integrators_load_from_xml():
    path = mi.load_string("""<integrator version="3.0.0" type="algebraic_path">
        <integer name="max_depth" value="3"/> <integer name="rr_depth" value="2"/>
        <boolean name="hide_emitters" value="true"/></integrator>""")
    assert (path.max_depth, path.rr_depth, path.hide_emitters) == (3, 2, True)
    aov = mi.load_string("""<integrator version="3.0.0" type="algebraic_aov">
        <string name="normal" value="geometric"/></integrator>""")
    assert aov.normal == "geometric"


def test_bad_parameter_raises_value_error_from_the_class():
    from mitsuba_algebraic.plugin import integrator
    props = mi.Properties("algebraic_path")
    props["max_depth"] = -3
    with pytest.raises(ValueError, match="max_depth"):
        integrator.AlgebraicPathIntegrator(props)
    props = mi.Properties("algebraic_aov")
    props["normal"] = "bent"
    with pytest.raises(ValueError, match="'normal' must be one of"):
        integrator.AlgebraicAOVIntegrator(props)


# --------------------------------------------------------------------------- native scenes

@pytest.fixture(scope="module")
def cornell():
    return cornell_scene()


@pytest.mark.parametrize("params", [
    {},
    {"max_depth": 1},
    {"max_depth": 2},
    {"hide_emitters": True},
    {"rr_depth": 1, "max_depth": 8},
])
def test_matches_native_path_without_algebraic_shapes(cornell, params):
    # spp = 128: block means of 8×8 px then carry 8192 samples; measured max |z| 1.9–2.7.
    assert_blocks_agree(cornell, {"type": "path", **params}, cornell,
                        {"type": "algebraic_path", **params}, spp=128)


def test_same_samples_give_native_path_image(cornell):
    # The loop draws sampler dimensions in path.cpp's order, so with the same seed the two
    # estimators coincide sample by sample (measured: bit-identical on llvm_ad_rgb). Allow
    # rounding differences on a few pixels in case the JIT contracts operations differently.
    a = render(cornell, {"type": "path"}, 16, seed=3)
    b = render(cornell, {"type": "algebraic_path"}, 16, seed=3)
    differs = np.abs(a - b) > 1e-4 * (1 + np.abs(a))
    assert differs.mean() < 0.01


def test_max_depth_zero_renders_black(cornell):
    image = render(cornell, {"type": "algebraic_path", "max_depth": 0}, 4, seed=0)
    assert np.all(image == 0)


def test_hide_emitters_with_direct_emission_only_renders_black(cornell):
    image = render(cornell, {"type": "algebraic_path", "max_depth": 1, "hide_emitters": True}, 4, seed=0)
    assert np.all(image == 0)
    visible = render(cornell, {"type": "algebraic_path", "max_depth": 1}, 4, seed=0)
    assert visible.max() > 1  # the area light and the environment are seen otherwise


# --------------------------------------------------------------------------- algebraic sphere

@pytest.mark.parametrize("method", METHODS)
def test_algebraic_sphere_matches_native_sphere_with_shadow_and_reflection(method):
    # spp = 64. The view holds the sphere, its shadow on the floor and its mirror image.
    native = sphere_scene(native_sphere(DIFFUSE))
    ours = sphere_scene(algebraic_sphere(DIFFUSE, **METHODS[method]))
    assert_blocks_agree(native, {"type": "path"}, ours, {"type": "algebraic_path"}, spp=64)


def test_transformed_algebraic_sphere_matches_native_sphere():
    T = mi.ScalarTransform4f
    to_world = T().translate([0.4, -0.35, 0.3]).rotate([0, 0.6, 0.8], 30).scale(0.65)
    native = sphere_scene(native_sphere(DIFFUSE, to_world))
    ours = sphere_scene(algebraic_sphere(DIFFUSE, to_world))
    assert_blocks_agree(native, {"type": "path"}, ours, {"type": "algebraic_path"}, spp=64)


def test_algebraic_shape_reflected_in_rough_metal_floor():
    floor = {"type": "roughconductor", "alpha": 0.05}
    native = sphere_scene(native_sphere(DIFFUSE), floor_bsdf=floor, mirror=False)
    ours = sphere_scene(algebraic_sphere(DIFFUSE), floor_bsdf=floor, mirror=False)
    assert_blocks_agree(native, {"type": "path"}, ours, {"type": "algebraic_path"}, spp=64)


def test_hide_emitters_sees_algebraic_shape_behind_an_area_light():
    # Camera rays that hit an area light first are continued through it (skip_area_emitters
    # in path.cpp); behind the light panel they must find the algebraic sphere.
    T = mi.ScalarTransform4f
    panel = {"type": "rectangle", "to_world": T().translate([-0.3, 0.3, 2.5]).scale(0.6),
             "emitter": {"type": "area", "radiance": {"type": "rgb", "value": 3.0}}}

    native = sphere_scene(native_sphere(DIFFUSE), mirror=False, extra={"panel": panel})
    ours = sphere_scene(algebraic_sphere(DIFFUSE), mirror=False, extra={"panel": panel})
    params = {"hide_emitters": True}
    assert_blocks_agree(native, {"type": "path", **params}, ours,
                        {"type": "algebraic_path", **params}, spp=64)


GLASS = {"type": "dielectric", "int_ior": 1.5}


def checker():
    return {"type": "diffuse", "reflectance": {"type": "checkerboard",
                                               "to_uv": mi.ScalarTransform4f().scale(6)}}


#: Glass on a checkered floor under a bright environment only: a point light source would
#: fill the floor with caustic fireflies, whereas the refracted checkers are what we test.
GLASS_VIEW = dict(mirror=False, light=False, environment=1.0)


@pytest.mark.parametrize("method", METHODS)
def test_dielectric_algebraic_sphere_refracts_like_native(method):
    # The checkered floor seen through the glass sphere depends on the normal's orientation
    # (see the control below); rays inside the sphere start on its surface.
    native = sphere_scene(native_sphere(GLASS), floor_bsdf=checker(), **GLASS_VIEW)
    ours = sphere_scene(algebraic_sphere(GLASS, **METHODS[method]), floor_bsdf=checker(), **GLASS_VIEW)
    assert_blocks_agree(native, {"type": "path"}, ours, {"type": "algebraic_path"}, spp=64)


def test_flipped_normals_change_the_dielectric_image():
    # Control for the test above: with inward normals the glass treats entering rays as
    # leaving ones (eta inverted, total internal reflection at grazing angles), and the same
    # comparison must reject the image (measured max |z| 6.7, rms z 3.4).
    native = sphere_scene(native_sphere(GLASS), floor_bsdf=checker(), **GLASS_VIEW)
    flipped = sphere_scene(dict(algebraic_sphere(GLASS), flip_normals=True), floor_bsdf=checker(),
                           **GLASS_VIEW)
    with pytest.raises(AssertionError):
        assert_blocks_agree(native, {"type": "path"}, flipped, {"type": "algebraic_path"}, spp=64)


# --------------------------------------------------------------------------- AOVs

def test_aov_channel_layout():
    integrator = mi.load_dict({"type": "algebraic_aov"})
    assert integrator.aov_names() == ["depth.T", "nn.X", "nn.Y", "nn.Z", "hit.H"]
    image = render(cornell_scene(environment=False), {"type": "algebraic_aov"}, 1, seed=0)
    assert image.shape == (RES, RES, 3 + 5)


@pytest.mark.parametrize("normal, native_aov", [("shading", "sh_normal"), ("geometric", "geo_normal")])
def test_aov_of_algebraic_sphere_matches_native_aov(normal, native_aov):
    # One sample per pixel (box filter): with the same seed both integrators trace the same
    # camera rays, so pixels compare one to one. Interior pixels differ by the root finder's
    # accuracy only; pixels whose ray grazes the silhouette may hit in one and miss in the other.
    T = mi.ScalarTransform4f
    to_world = T().translate([0.2, 0.1, 0.0]).scale(0.9)

    def scene(sphere):
        return mi.load_dict({"type": "scene", "sphere": sphere, "sensor": {
            "type": "perspective", "fov": 40, "film": film(64),
            "to_world": T().look_at(origin=[0, 0, 4], target=[0, 0, 0], up=[0, 1, 0])}})

    ref = render(scene(native_sphere(DIFFUSE, to_world)),
                 {"type": "aov", "aovs": f"dd:depth,nn:{native_aov},ii:shape_index"}, 1, seed=0)
    ours = render(scene(algebraic_sphere(DIFFUSE, to_world)),
                  {"type": "algebraic_aov", "normal": normal}, 1, seed=0)
    # One sample per pixel: a shape index > 0 (its value depends on the scene registry) is a hit.
    ref_depth, ref_n, ref_hit = ref[..., 0], ref[..., 1:4], (ref[..., 4] > 0).astype(np.float32)
    depth, n, hit = ours[..., 3], ours[..., 4:7], ours[..., 7]

    assert np.mean(hit != ref_hit) < 0.005  # a few silhouette rays out of 4096
    both = (hit == 1) & (ref_hit == 1)
    assert both.sum() > 1000
    # 1e-4 at a distance of ~3: ~40 float32 ulps (measured 2.6e-6); the normal error is the
    # position error over the radius 0.9, plus float32 rounding (measured 2.8e-6).
    assert np.abs(depth - ref_depth)[both].max() < 1e-4
    assert np.abs(n - ref_n)[both].max() < 2e-4
    assert np.all(depth[hit == 0] == 0) and np.all(n[hit == 0] == 0)
    preview = ours[..., :3]
    assert np.allclose(preview[both], 0.5 * n[both] + 0.5, atol=1e-6)
