"""Reliability under extreme and hostile input (issue 13): no hang, no crash, no silently wrong image.

Hangs are bounded by a subprocess timeout, crashes are told by the exit signal of a subprocess,
wrong images are compared with the unscaled polynomial, a tight box, or the float64 reference
(mitsuba_algebraic.evidence.reference). Images are small (32x24 or 48x36).
"""
import json
import os
import pathlib
import subprocess
import sys
import textwrap

import mitsuba as mi
import numpy as np
import pytest

from mitsuba_algebraic import intersect, settings
from mitsuba_algebraic.evidence import reference
from mitsuba_algebraic.intersect import march, methods
from mitsuba_algebraic.surfaces.polynomial import Surface

ROOT = pathlib.Path(__file__).resolve().parent.parent
SPHERE = "x^2 + y^2 + z^2 - 1"
QUARTIC = "x^4 + y^4 + z^4 - 1"
METHODS = {
    "chebyshev/uniform": dict(basis="chebyshev", segments="uniform"),
    "direct": dict(basis="direct"),
    "bernstein/uniform/isolate": dict(basis="bernstein", segments="uniform", root_finder="isolate"),
    "bernstein/adaptive/isolate": dict(basis="bernstein", segments="adaptive", root_finder="isolate"),
}
# Hit depths and unit normals of two runs of the same surface agree to float32 round-off of t ~ 5
# (measured <= 1e-5 for depth, <= 1e-6 for normals); 1e-4 leaves margin and still catches any
# wrong sheet (>= 1e-2) or wrong normal.
TOL = 1e-4
# Subprocess budget: importing Mitsuba and compiling the kernels takes ~5-15 s on 2 loaded cores;
# a hang (the cases never return) is far beyond it.
TIMEOUT = 240

PRELUDE = """
import json, math
import mitsuba as mi, drjit as dr, numpy as np
mi.set_variant("llvm_ad_rgb")
import mitsuba_algebraic
T = mi.ScalarTransform4f
def scene(shape, w=8, h=6):
    return mi.load_dict({"type": "scene", "integrator": {"type": "algebraic_path", "max_depth": 3},
        "sensor": {"type": "perspective", "to_world": T().look_at(origin=[0, 1, 5], target=[0, 0, 0], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": w, "height": h}},
        "s": dict(type="algebraic", **shape), "light": {"type": "constant"}})
"""


def run_python(code):
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-c", PRELUDE + textwrap.dedent(code)], capture_output=True, text=True,
                          check=False, timeout=TIMEOUT, env=env, cwd=ROOT)


def render_aov(equation, half, w=32, h=24, integrator="algebraic_aov", spp=1, **params):
    T = mi.ScalarTransform4f
    sc = mi.load_dict({
        "type": "scene", "integrator": {"type": integrator},
        "sensor": {"type": "perspective", "fov": 40,
                   "to_world": T().look_at(origin=[0, 1, 5], target=[0, 0, 0], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": w, "height": h, "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": spp}},
        "s": dict(type="algebraic", equation=equation, bbox_min=[-half] * 3, bbox_max=[half] * 3, **params),
        "light": {"type": "constant"}})
    return np.array(mi.render(sc, spp=spp))


def assert_same_aov(got, ref):
    """Channels of algebraic_aov: 3 depth, 4-6 normal, 7 hit."""
    assert np.array_equal(got[..., 7], ref[..., 7])
    assert np.abs(got[..., 3] - ref[..., 3]).max() < TOL
    assert np.abs(got[..., 4:7] - ref[..., 4:7]).max() < TOL


# --- hangs ------------------------------------------------------------------------------------

def test_march_terminates_for_tiny_steps_and_long_extents():
    """The issue's hangs (a float32 t that stops moving beyond 2^24 steps) in one subprocess."""
    proc = run_python("""
        from mitsuba_algebraic import march
        out = {}
        # More than 2^24 steps at the given step: widened to span / MARCH_MAX_STEPS, still finds the root.
        for step, t1, root in ((1e-7, 1.0, 0.999), (1e-12, 1.0, 0.999), (1e-45, 1.0, 0.5), (1.0, 3e7, 2.9e7)):
            t, found = march.march_first_root(lambda t: t - root, mi.Float(0.0), t1, mi.Float(step))
            out[str(step)] = [bool(found[0]), float(t[0]) / root]
        # Big boxes that hung (direct at +-1e5 under algebraic_path, the default method at +-1e6).
        for key, shape in (("direct", dict(basis="direct")), ("default", {})):
            half = 1e5 if key == "direct" else 1e6
            img = mi.render(scene(dict(equation="x^2+y^2+z^2-1", bbox_min=[-half] * 3, bbox_max=[half] * 3, **shape)),
                            spp=2)
            out[key] = float(np.array(img)[..., :3].mean())
        print(json.dumps(out))
    """)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    for key in ("1e-07", "1e-12", "1e-45", "1.0"):
        found, ratio = out[key]
        # A widened step still refines the root to float32 resolution (Illinois iterations).
        assert found and abs(ratio - 1.0) < 1e-5, (key, out[key])
    assert out["direct"] > 0.0 and out["default"] > 0.0


@pytest.mark.parametrize("step", [6e-8, 1e-12, 1e-45])
def test_step_too_small_for_the_box_is_refused_at_load(variant, step):
    with pytest.raises(RuntimeError, match=r"parameter 'step': step=.* smallest accepted step for this box is") as err:
        mi.load_dict(dict(type="algebraic", equation=SPHERE, bbox_min=[-1.1] * 3, bbox_max=[1.1] * 3,
                          basis="direct", step=step))
    smallest = float(str(err.value).rsplit(" is ", 1)[1].split()[0])
    # The quoted value is the bound: it loads, and half of it does not.
    mi.load_dict(dict(type="algebraic", equation=SPHERE, bbox_min=[-1.1] * 3, bbox_max=[1.1] * 3,
                      basis="direct", step=smallest * 1.001))
    with pytest.raises(RuntimeError, match="parameter 'step'"):
        mi.load_dict(dict(type="algebraic", equation=SPHERE, bbox_min=[-1.1] * 3, bbox_max=[1.1] * 3,
                          basis="direct", step=smallest / 2))


def test_intersect_refuses_a_step_too_small_for_the_box(variant):
    s = Surface.from_equation(SPHERE)
    with pytest.raises(ValueError, match="step=1e-09"):
        intersect.intersect(s, methods.March(step=1e-9), mi.Vector3f(0, 0, 5), mi.Vector3f(0, 0, -1), np.inf,
                            (-1.1,) * 3, (1.1,) * 3)
    assert march.min_step((0, 0, 0), (3, 4, 0)) == 5.0 / settings.MARCH_MAX_STEPS


# --- crashes ----------------------------------------------------------------------------------

def test_singular_or_non_finite_to_world_is_a_clear_error_not_a_crash():
    """Each transform that segfaulted (rc 139) or hid the shape is refused naming to_world."""
    proc = run_python("""
        nan, inf = float("nan"), float("inf")
        cases = {"scale 0": T().scale(0.0), "one axis 0": T().scale([1.0, 0.0, 1.0]), "1e-45": T().scale(1e-45),
                 "nan": T(mi.ScalarMatrix4f([[nan, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])),
                 "inf": T().translate([inf, 0.0, 0.0])}
        out = {}
        for key, tw in cases.items():
            try:
                mi.render(scene(dict(equation="x^2+y^2+z^2-1", bbox_min=[-1.1] * 3, bbox_max=[1.1] * 3, to_world=tw)))
                out[key] = "rendered"
            except Exception as error:
                out[key] = str(error).splitlines()[-1]
        print(json.dumps(out))
    """)
    assert proc.returncode == 0, f"rc {proc.returncode} (negative: killed by signal {-proc.returncode})"
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    for key, message in out.items():
        assert "ValueError: algebraic shape: parameter 'to_world'" in message, (key, message)


def test_singular_to_world_update_is_refused_and_the_last_valid_one_kept(variant):
    T = mi.ScalarTransform4f
    before = render_aov(SPHERE, 1.1, w=16, h=12)
    sc = mi.load_dict({
        "type": "scene", "integrator": {"type": "algebraic_aov"},
        "sensor": {"type": "perspective", "fov": 40,
                   "to_world": T().look_at(origin=[0, 1, 5], target=[0, 0, 0], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": 16, "height": 12, "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": 1}},
        "s": dict(type="algebraic", equation=SPHERE, bbox_min=[-1.1] * 3, bbox_max=[1.1] * 3)})
    params = mi.traverse(sc)
    for bad in (mi.Transform4f().scale(0.0), mi.Transform4f().scale([1.0, 1.0, float("nan")])):
        params["s.to_world"] = bad
        with pytest.raises(ValueError, match="parameter 'to_world'"):
            params.update()
    assert_same_aov(np.array(mi.render(sc, spp=1)), before)
    # A valid update after a refused one still applies.
    params["s.to_world"] = mi.Transform4f().translate([5.0, 0.0, 0.0])
    params.update()
    assert np.array(mi.render(sc, spp=1))[..., 7].max() == 0.0  # moved out of view


# --- silently wrong images --------------------------------------------------------------------

@pytest.mark.parametrize("factor", ["1e19", "1e-19", "1e30", "1e-30"])
@pytest.mark.parametrize("method", ["chebyshev/uniform", "bernstein/adaptive/isolate"])
def test_scaled_sphere_renders_like_the_unscaled_one(variant, factor, method):
    scaled = f"{factor}*x^2 + {factor}*y^2 + {factor}*z^2 - {factor}"
    assert_same_aov(render_aov(scaled, 1.1, **METHODS[method]), render_aov(SPHERE, 1.1, **METHODS[method]))


@pytest.mark.parametrize("method", list(METHODS))
def test_quartic_scaled_to_overflow_float32_renders_like_the_unscaled_one(variant, method):
    got = render_aov("1e37*(x^4 + y^4 + z^4) - 1e37", 1.5, **METHODS[method])
    ref = render_aov(QUARTIC, 1.5, **METHODS[method])
    assert 0.3 < ref[..., 7].mean() < 0.5  # the isolator hit 100 % of the pixels
    assert_same_aov(got, ref)


@pytest.mark.parametrize("half", [1000.0, 1e5])
@pytest.mark.parametrize("method", list(METHODS))
def test_generous_box_renders_like_a_tight_box(variant, method, half):
    """Camera rays (aov) and path-traced bounces (rays leaving the surface) alike."""
    params = METHODS[method]
    assert_same_aov(render_aov(SPHERE, half, **params), render_aov(SPHERE, 1.1, **params))
    got = render_aov(SPHERE, half, w=16, h=12, integrator="algebraic_path", spp=8, **params)
    ref = render_aov(SPHERE, 1.1, w=16, h=12, integrator="algebraic_path", spp=8, **params)
    # Same seed and the same hits: equal up to Mitsuba's film accumulation (~5e-7).
    assert np.abs(got - ref).max() < 1e-4


def test_camera_rays_in_a_huge_box_match_the_float64_reference(variant):
    T = mi.ScalarTransform4f
    sensor = mi.load_dict({"type": "perspective", "fov": 40,
                           "to_world": T().look_at(origin=[0, 1, 5], target=[0, 0, 0], up=[0, 1, 0]),
                           "film": {"type": "hdrfilm", "width": 96, "height": 72}})
    o, d = reference.camera_rays(sensor)
    o32, d32 = o.astype(np.float32), d.astype(np.float32)
    s = Surface.from_equation(SPHERE)
    # The unit sphere's zero set is the same in any box containing it: the reference in a tight one.
    ref = reference.reference_images(s, o32.astype(np.float64), d32.astype(np.float64), (72, 96),
                                     bbox_min=(-1.1,) * 3, bbox_max=(1.1,) * 3)
    for params in METHODS.values():
        t, hit = intersect.intersect(s, methods.method_from(**params), mi.Vector3f(*o32.T), mi.Vector3f(*d32.T),
                                     np.inf, (-1e4,) * 3, (1e4,) * 3)
        hit = np.array(hit).reshape(72, 96)
        assert np.array_equal(hit, ref["hit"])  # the issue: 40 false hits, 3 false misses in 6912
        assert np.abs(np.array(t).reshape(72, 96)[hit] - ref["depth"][hit]).max() < TOL


# --- errors -------------------------------------------------------------------------------------

def test_huge_equation_error_quotes_a_short_excerpt(variant):
    text = "x^2 + y^2 + z^2 - 1 + " + "1" * 10_000_000
    with pytest.raises(RuntimeError) as err:
        mi.load_dict(dict(type="algebraic", equation=text, bbox_min=[-1] * 3, bbox_max=[1] * 3))
    message = str(err.value).splitlines()[-1]
    assert "parameter 'equation'" in message and f"({len(text)} characters)" in message
    assert len(message) < 400


# --- the degree limit -----------------------------------------------------------------------------

def _dense_plane_rays(n, half, degree, seed=5):
    """Rays toward the box and the closed-form first hit on (x + y + z)^degree = 1 (planes s = +-1)."""
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(n, 3))
    o = (6.0 * u / np.linalg.norm(u, axis=1, keepdims=True)).astype(np.float32)
    d = rng.uniform(-half, half, size=(n, 3)) - o
    d = (d / np.linalg.norm(d, axis=1, keepdims=True)).astype(np.float32)
    o64, d64 = o.astype(np.float64), d.astype(np.float64)
    with np.errstate(divide="ignore"):
        inv = 1.0 / d64
    t_a, t_b = (-half - o64) * inv, (half - o64) * inv
    t_near = np.maximum(np.minimum(t_a, t_b).max(axis=1), 0.0)
    t_far = np.maximum(t_a, t_b).min(axis=1)
    s0, sd = o64.sum(axis=1), d64.sum(axis=1)
    best = np.full(n, np.inf)
    for level in ((1.0, -1.0) if degree % 2 == 0 else (1.0,)):
        t = (level - s0) / sd
        best = np.where((t >= t_near) & (t <= t_far) & (t < best), t, best)
    return o, d, best


def test_dense_polynomial_of_the_largest_accepted_degree_is_right_with_the_isolator(variant):
    degree, half = settings.MAX_DEGREE, 2.0
    o, d, ref = _dense_plane_rays(1024, half, degree)
    s = Surface.from_equation(f"(x + y + z)^{degree} - 1")
    t, hit = intersect.intersect(s, methods.method_from(**METHODS["bernstein/adaptive/isolate"]), mi.Vector3f(*o.T),
                                 mi.Vector3f(*d.T), np.inf, (-half,) * 3, (half,) * 3)
    t, hit = np.array(t), np.array(hit)
    assert 0.2 < np.isfinite(ref).mean() < 0.9
    assert np.array_equal(hit, np.isfinite(ref))
    # Right sheet on every ray (scripts/dense_degree.py's criterion); the depth error itself is
    # limited by f's conditioning at this degree (measured max 4e-4).
    assert np.abs(t[hit] - ref[hit]).max() < settings.COMPARE_WRONG_SHEET


def test_degree_above_the_limit_is_refused(variant):
    with pytest.raises(RuntimeError, match=f"exceeds the maximum {settings.MAX_DEGREE}"):
        mi.load_dict(dict(type="algebraic", equation=f"(x + y + z)^{settings.MAX_DEGREE + 1} - 1",
                          bbox_min=[-2] * 3, bbox_max=[2] * 3))
