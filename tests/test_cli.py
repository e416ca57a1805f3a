"""Tests of the command line (mitsuba_algebraic/cli.py): ``mitsuba-algebraic render``."""
import pathlib

import mitsuba as mi
import numpy as np
import pytest

from mitsuba_algebraic import cli

SCENES = pathlib.Path(__file__).resolve().parent.parent / "scenes"

TINY_SCENE = """<scene version="3.0.0">
    <default name="radius2" value="1"/>
    <integrator type="algebraic_path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
        <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/></film>
    </sensor>
    <shape type="algebraic">
        <string name="equation" value="x^2 + y^2 + z^2 - $radius2"/>
        <point name="bbox_min" value="-1.5, -1.5, -1.5"/>
        <point name="bbox_max" value="1.5, 1.5, 1.5"/>
    </shape>
    <emitter type="constant"/>
</scene>
"""


@pytest.fixture
def tiny_scene(tmp_path, variant):
    path = tmp_path / "tiny.xml"
    path.write_text(TINY_SCENE)
    return path


def read_exr(path):
    bitmap = mi.Bitmap(str(path))
    return bitmap, np.array(bitmap)


def test_render_writes_exr_and_png(tiny_scene, tmp_path, capsys):
    out = tmp_path / "out" / "tiny.exr"
    status = cli.main(["render", str(tiny_scene), "-o", str(out), "--spp", "2", "--res", "24x16"])
    assert status == 0
    bitmap, pixels = read_exr(out)
    assert tuple(bitmap.size()) == (24, 16)
    assert bitmap.channel_count() == 3 and pixels.shape == (16, 24, 3)
    assert np.all(np.isfinite(pixels))
    # Constant environment of radiance 1 around a diffuse sphere of albedo 0.5: the corners show
    # the environment (exactly 1), the centre the sphere (0.5 in expectation; 2 spp are noisy).
    assert np.allclose(pixels[0, 0], 1.0, atol=1e-3)
    assert 0.2 < pixels[8, 12].mean() < 0.8
    png = mi.Bitmap(str(out.with_suffix(".png")))
    assert tuple(png.size()) == (24, 16) and png.component_format() == mi.Struct.Type.UInt8
    captured = capsys.readouterr()
    assert "2/2 spp" in captured.err and "Rendered" in captured.out and " s -> " in captured.out


def test_defines_and_scene_sampler_count(tiny_scene, tmp_path):
    out = tmp_path / "small.exr"
    assert cli.main(["render", str(tiny_scene), "-o", str(out), "-D", "radius2=0.25", "--res", "32x32", "-q"]) == 0
    _, pixels = read_exr(out)
    # A sphere of radius 0.5 at distance 4 under the default 45 degree field of view spans about
    # 2 * atan(0.5 / 4) / 45 deg * 32 = 10 pixels: rows 6 px off the centre see the environment.
    assert np.allclose(pixels[16, 16 + 8], 1.0, atol=1e-3)
    assert pixels[16, 16].mean() < 0.8


def test_plan_passes_split_spp_exactly():
    assert sum(cli.plan_passes(37, 100)) == 37
    assert cli.plan_passes(1, 100) == [1]
    assert all(p >= 1 for p in cli.plan_passes(5, 10**7))
    # Each pass stays within the lane budget when possible.
    assert max(cli.plan_passes(64, 10**6)) * 10**6 <= 2 * cli.settings.CLI_MAX_LANES_PER_PASS


@pytest.mark.parametrize("scene", sorted(p.name for p in SCENES.glob("*.xml")))
def test_shipped_scenes_render(scene, tmp_path, variant):
    out = tmp_path / "scene.exr"
    assert cli.main(["render", str(SCENES / scene), "-o", str(out), "--spp", "1", "--res", "12x8", "-q"]) == 0
    _, pixels = read_exr(out)
    assert pixels.shape[:2] == (8, 12) and np.all(np.isfinite(pixels))


@pytest.mark.parametrize("scene", sorted(p.name for p in SCENES.glob("*.xml")))
def test_shipped_scenes_default_to_the_isolator_and_take_paper_methods_by_spec(scene, variant):
    from mitsuba_algebraic import methods
    from mitsuba_algebraic.shape import AlgebraicShape

    def shape_methods(**defines):
        loaded = mi.load_file(str(SCENES / scene), resx=8, resy=8, **defines)
        return [s.method for s in loaded.shapes() if isinstance(s, AlgebraicShape)]

    assert shape_methods() and set(shape_methods()) == {methods.Isolate()}
    assert set(shape_methods(method="monomial/single")) == {methods.March(basis="monomial", segments="single")}
    assert set(shape_methods(method="direct/step=0.01")) == {methods.Direct(step=0.01)}


@pytest.mark.parametrize("args, words", [
    (["--res", "24"], ["--res", "WIDTHxHEIGHT"]),
    (["--res", "0x10"], ["--res"]),
    (["-D", "radius2"], ["-D", "key=value"]),
    (["--variant", "no_such_variant"], ["--variant", "llvm_ad_rgb"]),
    (["--spp", "0"], ["--spp"]),
    (["-o", "out.png"], [".exr"]),
])
def test_bad_arguments_exit_with_a_clear_message(args, words, tiny_scene, capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["render", str(tiny_scene)] + args)
    assert info.value.code == 2
    err = capsys.readouterr().err
    for word in words:
        assert word in err


def test_missing_scene_file(tmp_path, capsys):
    with pytest.raises(SystemExit):
        cli.main(["render", str(tmp_path / "nope.xml")])
    assert "does not exist" in capsys.readouterr().err


def test_unloadable_scene_reports_the_error(tmp_path, capsys, variant):
    path = tmp_path / "bad.xml"
    path.write_text('<scene version="3.0.0"><shape type="algebraic"><string name="basis" value="x"/></shape></scene>')
    assert cli.main(["render", str(path), "-o", str(tmp_path / "bad.exr")]) == 1
    assert "cannot load" in capsys.readouterr().err
