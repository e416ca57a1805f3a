"""Gradients through the ``algebraic`` shape (implicit-function-theorem hit distance).

The camera and a point light sit together inside a closed surface: every camera ray hits the
inside of the surface and every point it sees is lit (the shadow ray runs back along the camera
ray), so there are no silhouettes and no shadow boundaries and the interior derivative is the
whole derivative of the image. References: central finite differences of renders at a fixed seed
(identical sample positions, so the difference holds no Monte Carlo noise), Mitsuba's native
``sphere`` (its own differentiable intersection), and closed-form ray/sphere distances.
"""
import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

#: Central-difference step. The images are smooth in the parameters: the O(h^2) truncation
#: error is ~1e-4 relative here, the float32 rounding of the mean image ~1e-7 / (2h) ~ 5e-6.
FD_STEP = 1e-2
#: AD vs central differences, relative: measured 1e-4..1e-3 (truncation); 1e-2 still fails for
#: any missing term (a lost dt/dtheta changes these gradients by 30-100 %).
FD_RTOL = 1e-2
#: prb's differential pass draws its own seed (Mitsuba refuses the primal one), so its pixel
#: sample positions differ from the primal renders' and AD differs from central differences by
#: that noise: measured up to 0.5 % at 12x12 pixels, 1 spp.
PRB_RTOL = 2e-2
#: Algebraic vs native sphere gradients, relative: two different float32 intersections (the
#: march's root vs Mitsuba's quadratic) of the same surface, the same samples; measured below 1e-4.
NATIVE_RTOL = 1e-2


def _inside_scene(shape, origin, target, integrator="algebraic_path", size=12):
    return mi.load_dict({
        "type": "scene",
        "integrator": {"type": integrator, "max_depth": 2},
        "sensor": {"type": "perspective", "fov": 30,
                   "to_world": mi.ScalarTransform4f().look_at(origin=origin, target=target, up=[0, 0, 1]),
                   "film": {"type": "hdrfilm", "width": size, "height": size, "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": 1}},
        "light": {"type": "point", "position": origin, "intensity": {"type": "rgb", "value": 1.0}},
        "shape": shape,
    })


def _outside_scene(shape, integrator):
    """A sphere of radius 2 seen from outside filling the view, lit by a smooth environment map:
    no silhouettes, and its reflected rays never meet the (convex) sphere again."""
    v, u = np.meshgrid(np.linspace(0, 1, 16), np.linspace(0, 1, 32), indexing="ij")
    env = np.stack([0.2 + u, 0.3 + v, 0.5 + 0.5 * u * v], axis=-1).astype(np.float32)
    return mi.load_dict({
        "type": "scene",
        "integrator": {"type": integrator, "max_depth": 2},
        "sensor": {"type": "perspective", "fov": 30,
                   "to_world": mi.ScalarTransform4f().look_at(origin=[0.2, 0.1, 4], target=[0, 0, 0], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": 12, "height": 12, "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": 1}},
        "env": {"type": "envmap", "bitmap": mi.Bitmap(env)},
        "shape": shape,
    })


def _sphere(**extra):
    shape = {"type": "algebraic", "equation": "x^2 + y^2 + z^2 - R^2", "R": 2.0,
             "bbox_min": [-3, -3, -3], "bbox_max": [3, 3, 3], "flip_normals": True}
    shape.update(extra)
    return shape


def _render_mean(scene, params, key, value):
    params[key] = value
    params.update()
    return dr.mean(mi.render(scene, params, seed=3, spp=1), axis=None)


BOTH = ("forward", "backward")


def _gradients(scene, key, make, x0, modes=BOTH):
    """(forward-mode, backward-mode, central-difference) d mean(image) / dx at x0 (None: mode not run)."""
    params = mi.traverse(scene)
    forward = None
    if "forward" in modes:
        x = mi.Float(x0)
        dr.enable_grad(x)
        loss = _render_mean(scene, params, key, make(x))
        dr.forward(x)
        forward = dr.grad(loss).array[0]
    x = mi.Float(x0)
    dr.enable_grad(x)
    loss = _render_mean(scene, params, key, make(x))
    dr.backward(loss)
    backward = dr.grad(x)[0]
    with dr.suspend_grad():
        plus = _render_mean(scene, params, key, make(mi.Float(x0 + FD_STEP))).array[0]
        minus = _render_mean(scene, params, key, make(mi.Float(x0 - FD_STEP))).array[0]
    # Leaves the shape with a detached value: a gradient-enabled one would keep this scene alive
    # (through the AD graph, which Python's garbage collector cannot see) and break forward mode
    # in later scenes (see the README, "Differentiable rendering").
    _render_mean(scene, params, key, make(mi.Float(x0)))
    return forward, backward, (plus - minus) / (2 * FD_STEP)


def _translate(x):
    return mi.Transform4f().translate(mi.Vector3f(x, 0.5 * x, -x))


def _scale(x):
    return mi.Transform4f().scale(mi.Vector3f(x, x, x))


CASES = {
    "sphere_parameter": (_sphere(), [0.3, -0.2, 0.1], [1, 1, 0.5], "shape.R", lambda x: x, 2.0),
    "sphere_translation": (_sphere(), [0.3, -0.2, 0.1], [1, 1, 0.5], "shape.to_world", _translate, 0.0),
    "sphere_scale": (_sphere(), [0.3, -0.2, 0.1], [1, 1, 0.5], "shape.to_world", _scale, 1.0),
    # Inside the torus tube (R = 1, r = 0.4), looking along it.
    "torus_R": ({"type": "algebraic", "surface": "torus", "flip_normals": True}, [1.0, 0.0, 0.05],
                [1.0, 1.0, 0.0], "shape.R", lambda x: x, 1.0),
    "torus_r": ({"type": "algebraic", "surface": "torus", "flip_normals": True}, [1.0, 0.0, 0.05],
                [1.0, 1.0, 0.0], "shape.r", lambda x: x, 0.4),
}


@pytest.mark.parametrize("case", CASES)
def test_forward_and_backward_gradients_match_central_differences(case):
    shape, origin, target, key, make, x0 = CASES[case]
    forward, backward, fd = _gradients(_inside_scene(shape, origin, target), key, make, x0)
    assert abs(fd) > 1e-3  # the view depends on the parameter
    assert forward == pytest.approx(fd, rel=FD_RTOL)
    assert backward == pytest.approx(fd, rel=FD_RTOL)


def _scaled(make, radius):
    return lambda x: make(x) @ mi.Transform4f().scale(radius)


#: Forward mode of a to_world *scale* under prb raises inside Dr.Jit ("edge ... lies outside of
#: the current dr.isolate_grad() scope"; README, "Differentiable rendering"): reverse mode only.
PRB_CASES = {"sphere_parameter": BOTH, "sphere_translation": BOTH, "sphere_scale": ("backward",),
             "torus_r": BOTH}


@pytest.mark.parametrize("case", PRB_CASES)
def test_prb_gradients_match_central_differences(case):
    shape, origin, target, key, make, x0 = CASES[case]
    forward, backward, fd = _gradients(_inside_scene(shape, origin, target, integrator="prb"), key, make, x0,
                                       modes=PRB_CASES[case])
    assert abs(fd) > 1e-3
    if forward is not None:
        assert forward == pytest.approx(fd, rel=PRB_RTOL)
    assert backward == pytest.approx(fd, rel=PRB_RTOL)


@pytest.mark.parametrize("case", ("sphere_parameter", "torus_r"))
def test_prbvolpath_backward_gradients_match_central_differences(case):
    # prbvolpath itself supports reverse mode only (it raises in forward mode).
    shape, origin, target, key, make, x0 = CASES[case]
    scene = _inside_scene(shape, origin, target, integrator="prbvolpath")
    _, backward, fd = _gradients(scene, key, make, x0, modes=("backward",))
    assert backward == pytest.approx(fd, rel=PRB_RTOL)


def _scaled(make, radius):
    return lambda x: make(x) @ mi.Transform4f().scale(radius)


@pytest.mark.parametrize("integrator, view", [("prb", "inside"), ("prb_basic", "outside")])
@pytest.mark.parametrize("make, x0", [(_translate, 0.0), (_scale, 1.0)], ids=["translation", "scale"])
def test_gradients_equal_those_of_the_native_sphere(integrator, view, make, x0):
    # The same sphere: a unit sphere under to_world = make(x) @ scale(radius).
    if view == "inside":
        radius, build = 1.5, lambda shape: _inside_scene(shape, [0.3, -0.2, 0.1], [1, 1, 0.5], integrator)
    else:
        radius, build = 2.0, lambda shape: _outside_scene(shape, integrator)
    modes = BOTH if make is _translate else ("backward",)  # see PRB_CASES
    algebraic = _gradients(build(_sphere(R=1.0, flip_normals=view == "inside")), "shape.to_world",
                           _scaled(make, radius), x0, modes)
    native = _gradients(build({"type": "sphere", "flip_normals": view == "inside"}), "shape.to_world",
                        _scaled(make, radius), x0, modes)
    assert abs(native[1]) > 1e-3
    assert algebraic[1] == pytest.approx(native[1], rel=NATIVE_RTOL)
    if algebraic[0] is not None:
        assert algebraic[0] == pytest.approx(native[0], rel=NATIVE_RTOL)


@pytest.mark.parametrize("integrator", ["prb", "prb_basic"])
def test_radius_gradient_equals_the_native_sphere_scale_gradient(integrator):
    # Centred at the origin, radius R and a native unit sphere scaled by R are the same surface.
    algebraic = _gradients(_outside_scene(_sphere(R=2.0, flip_normals=False), integrator), "shape.R",
                           lambda x: x, 2.0)
    native = _gradients(_outside_scene({"type": "sphere"}, integrator), "shape.to_world", _scale, 2.0,
                        ("backward",))
    # Against the native backward gradient: on Mitsuba 3.9.1 the native sphere's forward-mode
    # gradient of a to_world scale comes out 0 (its backward one matches central differences).
    assert abs(native[1]) > 1e-3
    assert algebraic[0] == pytest.approx(native[1], rel=NATIVE_RTOL)
    assert algebraic[1] == pytest.approx(native[1], rel=NATIVE_RTOL)


def _hit(shape, ray):
    pi = shape.ray_intersect_preliminary(ray, 0, True)
    return shape.compute_surface_interaction(ray, pi)


def test_hit_distance_position_and_normal_derivatives_are_closed_form():
    # Ray (0.3, 0.1, -3) + t (0, 0, 1) on the sphere of radius R: t = 3 - sqrt(R^2 - 0.1),
    # dt/dR = -R / sqrt(R^2 - 0.1); p moves along the ray; n = p / R.
    shape = mi.load_dict(_sphere(R=1.0, flip_normals=False))
    R = mi.Float(1.0)
    dr.enable_grad(R)
    params = mi.traverse(shape)
    params["R"] = R
    params.update()
    ray = mi.Ray3f(mi.Point3f(0.3, 0.1, -3.0), mi.Vector3f(0, 0, 1))
    si = _hit(shape, ray)
    dr.forward(R, flags=dr.ADFlag.ClearNone)
    root = (1.0 - 0.1) ** 0.5
    assert dr.grad(si.t)[0] == pytest.approx(-1.0 / root, rel=1e-3)
    assert dr.grad(si.p.z)[0] == pytest.approx(-1.0 / root, rel=1e-3)
    expected_dn = (-0.3, -0.1, -1.0 / root + root)  # d(p/R)/dR = dp/dR - p at R = 1
    for axis, value in enumerate(expected_dn):
        assert dr.grad(si.n[axis])[0] == pytest.approx(value, abs=1e-3)


def test_translation_moves_the_hit_by_the_translation():
    shape = mi.load_dict(_sphere(R=1.0, flip_normals=False))
    tz = mi.Float(0.0)
    dr.enable_grad(tz)
    params = mi.traverse(shape)
    params["to_world"] = mi.Transform4f().translate(mi.Vector3f(0, 0, tz))
    params.update()
    si = _hit(shape, mi.Ray3f(mi.Point3f(0.3, 0.1, -3.0), mi.Vector3f(0, 0, 1)))
    dr.forward(tz, flags=dr.ADFlag.ClearNone)
    assert dr.grad(si.t)[0] == pytest.approx(1.0, rel=1e-3)
    # p moves along the ray by dt: dp = (0, 0, 1); n = (p - c) / R with dc = (0, 0, 1): dn = 0.
    assert dr.grad(si.p.z)[0] == pytest.approx(1.0, rel=1e-3)
    assert max(abs(dr.grad(si.n)[axis][0]) for axis in range(3)) < 1e-3


def test_root_search_is_not_recorded_on_the_ad_tape():
    # Only the Newton step's few operations depend on R: a recorded march would add thousands.
    shape = mi.load_dict(_sphere(R=1.0))
    R = mi.Float(1.0)
    dr.enable_grad(R)
    params = mi.traverse(shape)
    params["R"] = R
    params.update()
    ray = mi.Ray3f(mi.Point3f(0.3, 0.1, -3.0), mi.Vector3f(0, 0, 1))
    pi = shape.ray_intersect_preliminary(ray, 0, True)
    assert not dr.grad_enabled(pi.t)
    assert dr.grad_enabled(shape.compute_surface_interaction(ray, pi).t)
