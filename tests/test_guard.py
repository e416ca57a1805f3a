"""Tests of ``mitsuba_algebraic.plugin.guard``: who is warned that algebraic shapes are not seen.

Messages are captured from Mitsuba's logger. The rule under test: integrators written in
Python see algebraic shapes (no warning); Mitsuba's C++ integrators do not (one warning per
render, naming the integrator that sees them); C++ wrappers are judged by what they hold.
"""
import importlib

import mitsuba as mi
import pytest

from mitsuba_algebraic.plugin import guard


def floor():
    return {"type": "rectangle",
            "to_world": mi.ScalarTransform4f().translate([0, -0.9, 0]).rotate([1, 0, 0], -90).scale(3)}


def small_scene(integrator, algebraic=True):
    d = {"type": "scene", "f": floor(), "integrator": integrator,
         "sensor": {"type": "perspective", "film": {"type": "hdrfilm", "width": 8, "height": 8},
                    "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 5], target=[0, 0, 0],
                                                               up=[0, 1, 0])}}
    if algebraic:
        d["blob"] = {"type": "algebraic", "equation": "x^2 + y^2 + z^2 - 1",
                     "bbox_min": mi.ScalarPoint3f(-1.1), "bbox_max": mi.ScalarPoint3f(1.1)}
    return mi.load_dict(d)


def warnings_about_algebraic(messages):
    return [text for level, text in messages if level == mi.LogLevel.Warn and "'algebraic' shape" in text]


@pytest.mark.parametrize("integrator, equivalent", [
    ({"type": "path"}, "'algebraic_path'"),
    ({"type": "volpath"}, "'prbvolpath'"),
    ({"type": "volpathmis"}, "'prbvolpath'"),
    ({"type": "direct"}, "max_depth=2"),
    ({"type": "aov", "aovs": "dd:depth"}, "'algebraic_aov'"),
    ({"type": "depth"}, "'algebraic_aov'"),
    ({"type": "ptracer"}, "'algebraic_path'"),
])
def test_cpp_integrator_on_algebraic_scene_warns_naming_the_equivalent(log_messages, integrator, equivalent):
    scene = small_scene(integrator)
    mi.render(scene, spp=1)
    found = warnings_about_algebraic(log_messages)
    assert len(found) == 1, found
    assert "blob" in found[0] and equivalent in found[0]


def test_integrator_passed_to_render_is_the_one_checked(log_messages):
    scene = small_scene({"type": "path"})
    mi.render(scene, integrator=mi.load_dict({"type": "algebraic_path"}), spp=1)
    assert warnings_about_algebraic(log_messages) == []
    mi.render(scene, mi.traverse(scene), integrator=mi.load_dict({"type": "direct"}), spp=1)
    assert len(warnings_about_algebraic(log_messages)) == 1


def test_direct_render_call_of_a_cpp_integrator_warns(log_messages):
    scene = small_scene({"type": "path"})
    scene.integrator().render(scene, scene.sensors()[0], seed=0, spp=1)
    assert len(warnings_about_algebraic(log_messages)) == 1


@pytest.mark.parametrize("integrator, algebraic", [
    ({"type": "algebraic_path"}, True),
    ({"type": "algebraic_aov"}, True),
    ({"type": "prb"}, True),
    ({"type": "prb_basic"}, True),
    ({"type": "prbvolpath"}, True),
    ({"type": "moment", "nested": {"type": "algebraic_path"}}, True),
    ({"type": "path"}, False),
])
def test_no_warning_when_every_shape_is_seen(log_messages, integrator, algebraic):
    scene = small_scene(integrator, algebraic)
    assert guard.check_integrator(scene)
    mi.render(scene, spp=1)
    scene.integrator().render(scene, scene.sensors()[0], seed=0, spp=1)
    assert warnings_about_algebraic(log_messages) == []


def test_moment_around_a_cpp_integrator_warns_naming_it(log_messages):
    scene = small_scene({"type": "moment", "a": {"type": "algebraic_path"}, "b": {"type": "path"}})
    assert guard.blind_integrators(scene.integrator()) == ["PathIntegrator"]
    mi.render(scene, spp=1)
    found = warnings_about_algebraic(log_messages)
    assert len(found) == 1 and "PathIntegrator" in found[0] and "MomentIntegrator" not in found[0]


def test_render_guard_is_installed_once_across_reloads():
    importlib.reload(guard)
    for wrapped in (mi.render, mi.Integrator.render):
        assert getattr(wrapped, "_mitsuba_algebraic_render_guard", False)
        assert not getattr(wrapped.__wrapped__, "_mitsuba_algebraic_render_guard", False)


def test_projective_integrator_is_warned_that_silhouettes_are_not_sampled(log_messages):
    scene = small_scene({"type": "prb_projective"})
    assert guard.check_integrator(scene)
    assert guard.check_integrator(scene)  # once per integrator
    found = [text for level, text in log_messages if level == mi.LogLevel.Warn and "silhouette" in text]
    assert len(found) == 1 and "blob" in found[0] and "interior terms" in found[0]
