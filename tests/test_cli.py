"""Tests of the command line (mitsuba_algebraic/cli/__init__.py): ``mitsuba-algebraic render``."""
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
    assert "pass 2/2 (100.0%)" in captured.err and "Rendered" in captured.out and " s -> " in captured.out
    # it says which files it writes, before rendering and after
    assert str(out) in captured.err and str(out.with_suffix(".png")) in captured.out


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


@pytest.mark.parametrize("width, height, spp", [(4096, 4096, 64), (1920, 1080, 1), (3000, 7, 5), (1449, 1449, 3)])
def test_plan_tiles_bounds_every_pass_and_covers_each_pixel_once(width, height, spp):
    """Issue 13: at 4096^2, 64 spp every pass traced 16.7 M rays although the bound is 2^21. Now
    every pass of every crop window traces at most the bound, the windows' interiors cover each
    pixel exactly once, and each window gets all spp."""
    border = 2
    tiles = cli.plan_tiles(width, height, spp, border)
    bound = cli.settings.CLI_MAX_LANES_PER_PASS
    cover = np.zeros((height, width), dtype=np.int32)
    for window, passes in tiles:
        assert sum(passes) == spp
        assert max(passes) * window[2] * window[3] <= bound
        x, y, w, h = cli.tile_interior(window, width, height, border, len(tiles) == 1)
        assert window[0] <= x and x + w <= window[0] + window[2] and window[1] <= y and y + h <= window[1] + window[3]
        cover[y:y + h, x:x + w] += 1
    assert np.all(cover == 1)
    assert (len(tiles) == 1) == (width * height <= bound)


def test_tiled_render_equals_the_full_frame(tiny_scene, tmp_path, monkeypatch):
    """With a lane bound of 300 the 24x16 frame is rendered in 4 crop windows grown by the filter
    radius (2 px). Each kept pixel gets the samples a full-frame render gives it: the environment
    is exactly 1 in both (a pixel missed by the windows would be garbage), and the small sphere's
    pixels agree within the 4-spp noise (mean |diff| over the image ~0.01 measured, 0.03 asserted)."""
    args = ["--spp", "4", "--res", "24x16", "-D", "radius2=0.1", "-q"]
    full, tiled = tmp_path / "full.exr", tmp_path / "tiled.exr"
    assert cli.main(["render", str(tiny_scene), "-o", str(full)] + args) == 0
    monkeypatch.setattr(cli.settings, "CLI_MAX_LANES_PER_PASS", 300)
    assert len(cli.plan_tiles(24, 16, 4, 2)) == 4
    assert cli.main(["render", str(tiny_scene), "-o", str(tiled)] + args) == 0
    _, a = read_exr(full)
    _, b = read_exr(tiled)
    assert np.all(np.isfinite(b)) and b.shape == a.shape
    # the sphere (radius 0.32 at distance 4) spans ~2.4 px around the centre, the filter 2 px more
    y, x = np.mgrid[0:16, 0:24]
    background = np.hypot(x + 0.5 - 12, y + 0.5 - 8) > 6
    np.testing.assert_allclose(a[background], 1.0, atol=1e-4)
    np.testing.assert_allclose(b[background], 1.0, atol=1e-4)
    assert np.mean(np.abs(a - b)) < 0.03, np.mean(np.abs(a - b))


def test_preview_pixels_match_mitsubas_srgb_conversion(variant, monkeypatch):
    """The preview's sRGB curve, clamping and rounding against Mitsuba's own Bitmap.convert (the
    former preview path): at most 1 step of 255 apart (rounding), on values spanning [-0.5, 2];
    blocks of 96 values exercise the blocked conversion."""
    monkeypatch.setattr(cli.settings, "CLI_PREVIEW_BLOCK", 96)
    rng = np.random.default_rng(2)
    image = rng.uniform(-0.5, 2.0, size=(21, 13, 4)).astype(np.float32)
    ours = cli.preview_pixels(image)
    theirs = np.array(mi.Bitmap(np.ascontiguousarray(image[..., :3]), mi.Bitmap.PixelFormat.RGB).convert(
        mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.UInt8, srgb_gamma=True))
    assert ours.shape == (21, 13, 3) and ours.dtype == np.uint8
    assert np.max(np.abs(ours.astype(int) - theirs)) <= 1
    assert cli.preview_pixels(image[..., :1]).shape == (21, 13)


AOV_SCENE = """<scene version="3.0.0">
    <integrator type="aov"><string name="aovs" value="dd.y:depth,nn:sh_normal"/></integrator>
    <sensor type="perspective">
        <transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="6"/>
            <string name="pixel_format" value="rgba"/></film>
    </sensor>
    <shape type="sphere"/>
</scene>
"""


def test_exr_channel_names_are_mitsubas(tmp_path, variant):
    """An AOV render: the EXR's channels carry the names Mitsuba gives the developed bitmap of the
    same film (reference: ``film.bitmap()`` after a full-size render), found without developing it."""
    path = tmp_path / "aov.xml"
    path.write_text(AOV_SCENE)
    out = tmp_path / "aov.exr"
    assert cli.main(["render", str(path), "-o", str(out), "-q", "--spp", "1"]) == 0
    scene = mi.load_file(str(path))
    mi.render(scene, spp=1)
    bitmap = scene.sensors()[0].film().bitmap()
    expected = [bitmap.struct_()[i].name for i in range(bitmap.channel_count())]
    written, _ = read_exr(out)
    names = [written.struct_()[i].name for i in range(written.channel_count())]
    assert len(expected) == 8 and sorted(names) == sorted(expected)


@pytest.mark.parametrize("scene", sorted(p.name for p in SCENES.glob("*.xml")))
def test_shipped_scenes_render(scene, tmp_path, variant):
    out = tmp_path / "scene.exr"
    assert cli.main(["render", str(SCENES / scene), "-o", str(out), "--spp", "1", "--res", "12x8", "-q"]) == 0
    _, pixels = read_exr(out)
    assert pixels.shape[:2] == (8, 12) and np.all(np.isfinite(pixels))


@pytest.mark.parametrize("scene", sorted(p.name for p in SCENES.glob("*.xml")))
def test_shipped_scenes_default_to_the_isolator_and_take_paper_methods_by_spec(scene, variant):
    from mitsuba_algebraic.intersect import methods
    from mitsuba_algebraic.plugin.shape import AlgebraicShape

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
    (["--spp", "99999999999"], ["--spp", "16777216"]),
    (["-o", "out.png"], [".exr"]),
    (["--res", "70000x10"], ["--res", "65536"]),
    (["--seed", "-1"], ["--seed", "4294967295"]),
    (["--seed", "99999999999"], ["--seed", "4294967295"]),
    (["--variant", "scalar_rgb"], ["--variant", "unsupported", "llvm_ad_rgb"]),
    (["--preview", "p.jpg"], ["--preview", ".png"]),
    (["-D", "x" * 5000], ["-D", "5000 characters"]),
])
def test_bad_arguments_exit_with_a_clear_message(args, words, tiny_scene, capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["render", str(tiny_scene)] + args)
    assert info.value.code == 2
    err = capsys.readouterr().err
    for word in words:
        assert word in err
    assert len(err) < 2000  # a short excerpt of bad input, not all of it


def test_missing_scene_file(tmp_path, capsys):
    with pytest.raises(SystemExit):
        cli.main(["render", str(tmp_path / "nope.xml")])
    assert "does not exist" in capsys.readouterr().err


def test_unloadable_scene_reports_the_error(tmp_path, capsys, variant):
    path = tmp_path / "bad.xml"
    path.write_text('<scene version="3.0.0"><shape type="algebraic"><string name="basis" value="x"/></shape></scene>')
    assert cli.main(["render", str(path), "-o", str(tmp_path / "bad.exr")]) == 1
    assert "cannot load" in capsys.readouterr().err


def test_the_scene_file_is_never_an_output(tmp_path, variant, capsys):
    """A scene named scene.exr rendered to -o scene.exr would have been overwritten."""
    path = tmp_path / "scene.exr"
    path.write_text(TINY_SCENE)
    assert cli.main(["render", str(path), "-o", str(path)]) == 2
    assert "scene file" in capsys.readouterr().err and path.read_text() == TINY_SCENE


def test_outputs_that_cannot_be_written_are_refused_before_loading(tiny_scene, tmp_path, capsys):
    (tmp_path / "dir.exr").mkdir()
    assert cli.main(["render", str(tiny_scene), "-o", str(tmp_path / "dir.exr")]) == 2
    assert "is a directory" in capsys.readouterr().err
    (tmp_path / "file").write_text("x")
    assert cli.main(["render", str(tiny_scene), "-o", str(tmp_path / "file" / "out.exr")]) == 2
    assert "not a directory" in capsys.readouterr().err


def test_the_preview_never_replaces_an_unrelated_png(tiny_scene, tmp_path, monkeypatch, capsys):
    """``-o notes.exr`` used to overwrite an unrelated notes.png silently. Now: refused with
    nothing written; a render replaces a preview it wrote itself; --force replaces anything;
    --no-preview writes the EXR only."""
    monkeypatch.chdir(tmp_path)
    notes = tmp_path / "notes.png"
    notes.write_bytes(b"my notes")
    args = ["render", str(tiny_scene), "-o", "notes.exr", "--res", "8x6", "--spp", "1", "-q"]
    assert cli.main(args) == 2
    assert "--force" in capsys.readouterr().err
    assert notes.read_bytes() == b"my notes" and not (tmp_path / "notes.exr").exists()
    assert cli.main(args + ["--no-preview"]) == 0
    assert (tmp_path / "notes.exr").exists() and notes.read_bytes() == b"my notes"
    assert cli.main(args + ["--preview", "mine.png"]) == 0
    assert cli.main(args + ["--preview", "mine.png"]) == 0  # its own preview: replaced
    assert "mine.png" in capsys.readouterr().out
    assert cli.main(args + ["--force"]) == 0
    assert notes.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_compare_output_folder_is_checked_before_loading(tiny_scene, tmp_path, capsys):
    """``compare -o`` naming an existing file used to fail after the whole comparison."""
    taken = tmp_path / "taken"
    taken.write_text("a file")
    assert cli.main(["compare", str(tiny_scene), "--methods", "isolate", "-o", str(taken), "--reps", "0"]) == 2
    assert "not a directory" in capsys.readouterr().err and taken.read_text() == "a file"


def test_memory_that_is_not_there_is_reported(tiny_scene, monkeypatch, capsys):
    monkeypatch.setattr(cli, "available_memory", lambda: 1 << 30)
    assert cli.main(["render", str(tiny_scene), "--res", "20000x20000", "-q"]) == 2
    err = capsys.readouterr().err
    assert "--res 20000x20000" in err and "1.00 GiB is available" in err
