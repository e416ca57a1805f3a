"""Tests of the primary-ray comparison (``mitsuba_algebraic.evidence.compare``).

Pinned down: the method-spec grammar (good specs give the right ``Method``, bad ones a
ValueError naming the accepted values); that the view's rays and transforms are right (the
reference depth of a moved, scaled sphere equals the closed-form ray/sphere distance); that the
direct march agrees with the float64 reference on a sphere (SSIM ~ 1, no disagreement) and the
written PNG/CSV hold those figures; that the Dr.Jit frame shades exactly as ``reference.shade``;
and that a deliberately bad method (a march step far coarser than a thin torus tube) is measured
as worse than a fine one.
"""
import csv

import mitsuba as mi
import numpy as np
import pytest

from mitsuba_algebraic import settings
from mitsuba_algebraic.cli import compare_command
from mitsuba_algebraic.evidence import compare
from mitsuba_algebraic.intersect import methods

SCENE = """<scene version="3.0.0">
    <default name="step" value="0.005"/>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="{cam}" target="{target}" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/></film>
    </sensor>
    <shape type="algebraic">
        <string name="equation" value="{equation}"/>
        <point name="bbox_min" value="{lo}"/>
        <point name="bbox_max" value="{hi}"/>
        <float name="step" value="$step"/>
        {transform}
    </shape>
</scene>
"""


def write_scene(tmp_path, name, equation, lo, hi, cam="0, 0, 4", target="0, 0, 0", transform=""):
    path = tmp_path / f"{name}.xml"
    path.write_text(SCENE.format(equation=equation, lo=lo, hi=hi, cam=cam, target=target, transform=transform))
    return path


@pytest.fixture
def sphere_scene(tmp_path, variant):
    return write_scene(tmp_path, "sphere", "x^2 + y^2 + z^2 - 1", "-1.5, -1.5, -1.5", "1.5, 1.5, 1.5")


# ---------------------------------------------------------------------- grammar
@pytest.mark.parametrize("spec, expected", [
    # a spec that starts with a basis is the paper's march, as before the isolator became the default
    ("chebyshev/uniform", methods.March(basis="chebyshev", segments="uniform")),
    ("monomial/single", methods.March(basis="monomial", segments="single")),
    ("direct", methods.Direct()),
    ("bernstein/single/step=0.01", methods.March(basis="bernstein", segments="single", step=0.01)),
    (" lagrange / uniform / max_segments=4 / segment_length=0.5 ",
     methods.March(basis="lagrange", segments="uniform", max_segments=4, segment_length=0.5)),
    ("direct/step=2e-3", methods.Direct(step=0.002)),
    ("chebyshev", methods.March(basis="chebyshev")),
    ("isolate", methods.Isolate()),
    ("isolate/single", methods.Isolate(segments="single")),
    ("bernstein/adaptive/root_finder=isolate", methods.Isolate()),
])
def test_parse_method_accepts_grammar(spec, expected):
    method = compare.parse_method(spec)
    assert method == expected
    # the canonical label parses back to the same method
    assert compare.parse_method(compare.method_label(method)) == method


@pytest.mark.parametrize("spec, words", [
    ("fourier/single", ["basis", "monomial", "chebyshev", "direct"]),
    ("chebyshev/zigzag", ["segments", "single", "uniform"]),
    ("chebyshev/single/stepsize=0.1", ["stepsize", "step", "segment_length", "max_segments", "root_finder"]),
    ("chebyshev/single/step=abc", ["step", "positive"]),
    ("chebyshev/single/step=-1", ["step", "positive"]),
    ("chebyshev/single/step=0", ["step", "positive"]),
    ("chebyshev/uniform/max_segments=2.5", ["max_segments", "integer"]),
    ("chebyshev/uniform/max_segments=0", ["max_segments"]),
    ("chebyshev/single/step=0.1/step=0.2", ["step", "twice"]),
    ("chebyshev/single/root_finder=nope", ["root_finder", "march"]),
    ("direct/uniform", ["direct", "segments"]),
    ("isolate/step=0.01", ["step", "isolate", "march"]),
    ("chebyshev/adaptive", ["adaptive", "isolate"]),
    ("chebyshev/uniform/root_finder=isolate", ["basis", "isolate", "bernstein"]),
    ("chebyshev//single", ["empty"]),
    ("", ["basis", "monomial"]),
    ("step=0.1", ["basis", "chebyshev"]),
    ("chebyshev/step=0.1/single", ["KEY=VALUE"]),
    ("__import__('os')", ["basis", "chebyshev"]),
])
def test_parse_method_rejects_bad_specs(spec, words):
    with pytest.raises(ValueError) as info:
        compare.parse_method(spec)
    for word in words:
        assert word in str(info.value)


def test_parse_method_rejects_non_strings():
    with pytest.raises(ValueError, match="string"):
        compare.parse_method(3)


# ---------------------------------------------------------------------- view and reference
def test_view_rays_and_transform_match_closed_form(tmp_path, variant):
    """A unit sphere scaled by 0.8 and moved to (0.3, -0.2, 0): the reference depth seen
    through the view equals the closed-form world-space ray/sphere distance."""
    transform = ('<transform name="to_world"><scale value="0.8"/><translate x="0.3" y="-0.2"/></transform>')
    path = write_scene(tmp_path, "moved", "x^2 + y^2 + z^2 - 1", "-1.5, -1.5, -1.5", "1.5, 1.5, 1.5",
                       transform=transform)
    view = compare.load_view(path)
    ref = compare.reference_image(view)
    o = view.o_world - np.array([0.3, -0.2, 0.0])  # origins lie on the near clip plane
    d = view.d_world
    b = np.sum(d * o, axis=1)
    disc = b * b - (np.sum(o * o, axis=1) - 0.64)
    expected = np.where(disc > 0, -b - np.sqrt(np.maximum(disc, 0.0)), np.inf).reshape(view.shape)
    assert np.array_equal(ref["hit"], np.isfinite(expected))
    # float32-rounded rays: 1e-5 is ~20 float32 ulps at t ~ 3.5
    assert np.allclose(ref["depth"][ref["hit"]], expected[ref["hit"]], atol=1e-5)


# ---------------------------------------------------------------------- comparison
def test_a_sphere_clipped_shape_is_compared_inside_its_ball(tmp_path, variant):
    """The plane z = 0 clipped to the unit ball, seen from above: the reference is the disc of
    radius 1 (closed form), and the isolator and the direct march agree with it."""
    path = tmp_path / "disc.xml"
    path.write_text("""<scene version="3.0.0">
        <sensor type="perspective">
            <float name="fov" value="50"/>
            <transform name="to_world"><lookat origin="0, 0, 3" target="0, 0, 0" up="0, 1, 0"/></transform>
            <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/></film>
        </sensor>
        <shape type="algebraic">
            <string name="equation" value="z"/>
            <float name="clip_radius" value="1"/>
        </shape>
    </scene>""")
    view = compare.load_view(path)
    ref = compare.reference_image(view)
    o, d = view.o_world, view.d_world
    p = o + (-o[:, 2] / d[:, 2])[:, None] * d
    r = np.linalg.norm(p[:, :2], axis=1).reshape(view.shape)
    clear = np.abs(r - 1.0) > 1e-3
    assert np.array_equal(ref["hit"][clear], (r < 1.0)[clear]) and 100 < ref["hit"].sum() < r.size - 100
    result = compare.compare_methods(view, ["isolate", "direct"], reps=0)
    for row in result.rows:
        assert row["disagreement_pct"] == 0.0 and row["ssim"] > 0.999


def test_direct_march_agrees_with_reference_and_outputs(sphere_scene, tmp_path):
    out = tmp_path / "out"
    result, png, csv_path = compare.run(sphere_scene, ["direct", "chebyshev/single"], out, direct=True, reps=1)
    assert png == out / "compare.png" and png.stat().st_size > 0
    bitmap = mi.Bitmap(str(png))
    assert bitmap.size()[0] > 0 and bitmap.size()[1] > 0
    with open(csv_path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["method"] for r in rows] == ["direct", "chebyshev/single"]  # the given direct is the baseline
    assert set(compare.CSV_COLUMNS) == set(rows[0])
    for r in rows:
        # a sphere is a simple quadric: both methods find the float64 root to float32 accuracy
        assert float(r["ssim"]) > 0.999
        assert float(r["disagreement_pct"]) == 0.0
        assert float(r["depth_rmse"]) < 1e-4
        assert int(r["reference_hits"]) == int(r["hits"]) > 100
        assert float(r["frame_ms"]) > 0 and int(r["reps"]) == 1
    assert float(rows[0]["ssim_vs_direct"]) == 1.0 and float(rows[0]["disagreement_pct_vs_direct"]) == 0.0


def test_dr_frame_shading_matches_reference_shade(sphere_scene):
    """The timed Dr.Jit frame shades as reference.shade does (float32 vs float64 round-off)."""
    view = compare.load_view(sphere_scene)
    image = compare.engine_image(view, compare.parse_method("chebyshev/uniform"))
    assert image["hit"].any()
    assert np.allclose(image["shaded_dr"], image["shaded"], atol=1e-4)


def test_coarse_step_on_thin_torus_is_measured_worse(tmp_path, variant):
    """A tube of radius 0.05 seen from above is crossed along chords of at most 0.1: a march
    step of 0.4 steps over most of them, the default 0.005 does not."""
    path = write_scene(tmp_path, "thin_torus", "(x^2 + y^2 + z^2 + 1 - 0.0025)^2 - 4*(x^2 + y^2)",
                       "-1.2, -1.2, -0.2", "1.2, 1.2, 0.2", cam="0, 3.5, 2.5", target="0, 0, 0")
    view = compare.load_view(path)
    result = compare.compare_methods(view, ["direct", "direct/step=0.4"], reps=0)
    fine, coarse = result.rows
    assert fine["reference_hits"] > 20
    assert coarse["ssim"] < fine["ssim"]
    assert coarse["false_miss_pct"] > fine["false_miss_pct"]
    assert coarse["disagreement_pct"] > fine["disagreement_pct"]
    # the fine march misses at most grazing pixels, where the chord is under a step
    assert fine["false_miss_pct"] < 0.5 * coarse["false_miss_pct"]


def test_time_frames_reports_and_respects_budget(sphere_scene):
    view = compare.load_view(sphere_scene)
    methods = [compare.parse_method("direct"), compare.parse_method("monomial/single")]
    messages = []
    timings = compare.time_frames(view, methods, 4, progress=messages.append, budget_s=1e-9)
    # a budget far below one round still runs one round, and says so
    assert [t["reps"] for t in timings] == [1, 1]
    assert any("reduced to 1" in m for m in messages)
    for t in timings:
        # Every frame launches at least one kernel: it takes time, and its first run traces and
        # assembles it (Dr.Jit reports a positive codegen time even for cached kernels), which is
        # part of that run's wall time.
        assert 0 < t["kernel_ms_min"] <= t["kernel_ms"] and t["frame_ms"] > 0
        assert 0 < t["compile_ms"] < t["first_run_ms"]


def test_compare_rejects_bad_input(sphere_scene, tmp_path, variant):
    view = compare.load_view(sphere_scene)
    with pytest.raises(ValueError, match="at least one method"):
        compare.compare_methods(view, [])
    with pytest.raises(ValueError, match="basis"):
        compare.compare_methods(view, ["nurbs"])
    with pytest.raises(ValueError, match="at least 7"):
        compare.compare_methods(compare.load_view(sphere_scene, resolution=(6, 32)), ["direct"])
    with pytest.raises(ValueError, match="reps"):
        compare.time_frames(view, [None], 0)
    empty = tmp_path / "empty.xml"
    empty.write_text('<scene version="3.0.0"><sensor type="perspective"/></scene>')
    with pytest.raises(ValueError, match="no 'algebraic' shape"):
        compare.load_view(empty)
    assert settings.COMPARE_WRONG_SHEET > settings.DEFAULT_STEP


# ---------------------------------------------------------------------- command line
def compare_cli(argv):
    """The ``compare`` subcommand on its own parser (as ``mitsuba-algebraic`` declares it)."""
    import argparse
    parser = argparse.ArgumentParser(prog="mitsuba-algebraic")
    compare_command.add_compare_command(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.run(args)


def test_command_writes_outputs(sphere_scene, tmp_path, capsys):
    out = tmp_path / "cmd"
    status = compare_cli(["compare", str(sphere_scene), "--methods", "chebyshev/uniform", "monomial/single",
                          "--reference", "-D", "step=0.01", "--res", "24x16", "--reps", "1", "-o", str(out)])
    assert status == 0
    with open(out / "compare.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    # --reference appends the direct march; the scene's $step does not change the specs' steps
    assert [r["method"] for r in rows] == ["chebyshev/uniform", "monomial/single", "direct"]
    assert {r["width"] for r in rows} == {"24"} and {r["height"] for r in rows} == {"16"}
    assert all(r["ssim_vs_direct"] != "" for r in rows)
    captured = capsys.readouterr()
    assert "SSIM vs direct" in captured.out and "compare.png" in captured.out


def test_command_rejects_bad_method(sphere_scene, tmp_path, capsys):
    with pytest.raises(SystemExit):
        compare_cli(["compare", str(sphere_scene), "--methods", "chebyshev/sideways", "-o", str(tmp_path)])
    assert "single" in capsys.readouterr().err


def test_mitsuba_algebraic_compare_entry_point(sphere_scene, tmp_path):
    from mitsuba_algebraic import cli
    out = tmp_path / "entry"
    assert cli.main(["compare", str(sphere_scene), "--methods", "direct", "--reps", "0", "-q", "-o", str(out)]) == 0
    assert (out / "compare.png").is_file() and (out / "compare.csv").is_file()
