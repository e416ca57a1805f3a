#!/usr/bin/env python3
"""Whole-process benchmark of ``mitsuba-algebraic render`` against surf on the Barth sextic (issue 11).

Each timed run is one fresh process, measured from spawn to exit (interpreter start, imports,
variant set-up, scene load, render, EXR + PNG write), all cases in the SAME run, round-robin
(every round runs each case once, so load from other jobs on a shared machine hits all alike);
reported are the median and best wall time and the median CPU time (user + system, less
sensitive to other jobs) per case, the ratios of the median wall times, and, in-process, the
write stage of the old CLI (Mitsuba's Bitmap: PIZ EXR, PNG level 5) against the new one on the
rendered frame. Cases:

``cli``
    ``mitsuba-algebraic render scenes/figure1.xml --res 1920x1080 --spp 1 -D method=isolate``
    (the frame of issue 11, with the certified isolator and adaptive segments: the whole Barth sextic
    in its box [-2, 2]^3, path traced with max_depth 2, Mitsuba's default Gaussian
    reconstruction filter), with ``--timings`` so the CLI's own stage times are reported too.
``cli-box``
    The same scene with ``<rfilter type="box"/>`` in its film (a temporary copy): one sample per
    pixel without splatting into neighbours, which is what surf computes.
``surf-box``
    surf (Debian package ``surf-alggeo``) rendering the same surface clipped to the same cube
    [-2, 2]^3, turned toward the figure1 view, 1920x1080, one ray per pixel, PPM output.
``surf-sphere2``
    surf's set-up behind the issue's 0.39 s: the surface clipped to surf's sphere of radius 2
    at the default scale (a small picture in the middle of the frame; about 5 % of the pixels).

Usage::

    python3 scripts/bench_cli.py                      # 5 rounds
    python3 scripts/bench_cli.py --rounds 7 --out results/cli/bench_cli.txt
    python3 scripts/bench_cli.py --baseline /path/to/other/checkout   # also time that checkout's CLI
"""
import argparse
import json
import os
import pathlib
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
WIDTH, HEIGHT = 1920, 1080
BARTH = ("4*(phi^2*x^2 - y^2)*(phi^2*y^2 - z^2)*(phi^2*z^2 - x^2) - (1 + 2*phi)*(x^2 + y^2 + z^2 - 1)^2")
CLI_ARGS = ["--res", f"{WIDTH}x{HEIGHT}", "--spp", "1", "-D", "method=isolate",
            "-q", "--timings"]
#: surf: scale 0.25 shows the cube [-2, 2]^3 about as large as figure1's camera does; the rotation
#: turns it toward figure1's view direction (5.2, 3.4, 7.6).
SURF_VIEWS = {
    "surf-box": "scale_x = 0.25; scale_y = 0.25; scale_z = 0.25; clip = cube; radius = 2;\n"
                "rot_x = 0.35; rot_y = 0.6;",
    "surf-sphere2": "clip = sphere; radius = 2;",
}


def find_surf():
    """Path of surf's executable (Debian installs it as ``surf-alggeo``), or exit with how to get it."""
    for name in ("surf-alggeo", "surf"):
        path = shutil.which(name)
        if not path:
            continue
        done = subprocess.run([path, "--help"], capture_output=True, text=True, timeout=30, check=False)
        if "surf" in done.stdout:
            return path
    sys.exit("bench_cli: surf (the algebraic-surface renderer) is not on PATH; install it with\n"
             "    sudo apt-get install surf-alggeo    (Debian/Ubuntu; the command is surf-alggeo)")


def surf_script(view, out):
    return (f"width = {WIDTH};\nheight = {HEIGHT};\ndouble phi = (1 + sqrt(5)) / 2;\nsurface = {BARTH};\n"
            f"{view}\ndraw_surface;\nfilename = \"{out}\";\ncolor_file_format = ppm;\nsave_color_image;\n")


def box_filter_scene(tmp):
    """figure1.xml with a box reconstruction filter in its film, as a temporary file."""
    text = (ROOT / "scenes" / "figure1.xml").read_text()
    text, count = re.subn(r'(<film type="hdrfilm">)', r'\1\n            <rfilter type="box"/>', text)
    if count != 1:
        sys.exit("bench_cli: scenes/figure1.xml has no <film type=\"hdrfilm\"> to add a box filter to")
    path = tmp / "figure1_box.xml"
    path.write_text(text)
    return path


def cli_command(python, scene, out):
    return [python, "-m", "mitsuba_algebraic.cli", "render", str(scene), "-o", str(out)] + CLI_ARGS


def _children_cpu():
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_case(command, env):
    """Wall seconds and CPU seconds (user + system) of one process, and its stderr (the CLI's
    ``--timings`` line)."""
    cpu = _children_cpu()
    start = time.perf_counter()
    done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=600, check=False)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        sys.exit(f"bench_cli: {' '.join(command)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return seconds, _children_cpu() - cpu, done.stderr


def write_stage(exr, rounds):
    """In-process seconds (median) of writing the rendered frame the old way (Mitsuba's Bitmap:
    PIZ-compressed EXR, then sRGB conversion and PNG at zlib level 5, as the CLI did before) and
    the new way (:mod:`mitsuba_algebraic.cli.imagefiles`), alternating."""
    import mitsuba as mi
    import numpy as np
    mi.set_variant("llvm_ad_rgb")
    from mitsuba_algebraic import cli
    from mitsuba_algebraic.cli import imagefiles
    image = np.ascontiguousarray(np.array(mi.Bitmap(str(exr)), dtype=np.float32))
    out = exr.parent
    times = {"old exr": [], "old png": [], "new exr": [], "new png": []}
    for _ in range(rounds):
        start = time.perf_counter()
        mi.Bitmap(image, mi.Bitmap.PixelFormat.RGB).write(str(out / "old.exr"))
        times["old exr"].append(time.perf_counter() - start)
        start = time.perf_counter()
        rgb = mi.Bitmap(image, mi.Bitmap.PixelFormat.RGB)
        rgb.convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.UInt8, srgb_gamma=True).write(str(out / "old.png"))
        times["old png"].append(time.perf_counter() - start)
        start = time.perf_counter()
        imagefiles.write_exr(out / "new.exr", image, ["R", "G", "B"])
        times["new exr"].append(time.perf_counter() - start)
        start = time.perf_counter()
        imagefiles.write_png(out / "new.png", cli.preview_pixels(image))
        times["new png"].append(time.perf_counter() - start)
    return {k: statistics.median(v) for k, v in times.items()}


def parse_timings(stderr):
    line = next((ln for ln in stderr.splitlines() if ln.startswith("timings: ")), "")
    return {k: float(v) for k, v in re.findall(r"(\w+) ([0-9.]+) s", line)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=5, help="timed rounds after one warm-up round (default 5)")
    parser.add_argument("--out", type=pathlib.Path, default=None, help="also write the report to this file")
    parser.add_argument("--baseline", type=pathlib.Path, default=None,
                        help="another checkout of this repository whose CLI is timed as case 'baseline'")
    parser.add_argument("--write-stage", type=pathlib.Path, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.rounds < 1:
        parser.error("--rounds must be >= 1")
    if args.write_stage is not None:
        print(json.dumps(write_stage(args.write_stage, args.rounds)))
        return
    surf = find_surf()
    python = sys.executable
    with tempfile.TemporaryDirectory(prefix="bench_cli_") as tmp:
        tmp = pathlib.Path(tmp)
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        cases = {
            "cli": (cli_command(python, ROOT / "scenes" / "figure1.xml", tmp / "cli.exr"), env),
            "cli-box": (cli_command(python, box_filter_scene(tmp), tmp / "cli_box.exr"), env),
        }
        if args.baseline is not None:
            base_env = dict(os.environ, PYTHONPATH=str(args.baseline.resolve()))
            command = [python, "-m", "mitsuba_algebraic.cli", "render", str(args.baseline / "scenes" / "figure1.xml"),
                       "-o", str(tmp / "baseline.exr")] + [a for a in CLI_ARGS if a != "--timings"]
            cases["baseline"] = (command, base_env)
        for name, view in SURF_VIEWS.items():
            script = tmp / f"{name}.pic"
            script.write_text(surf_script(view, tmp / f"{name}.ppm"))
            cases[name] = ([surf, "-q", str(script)], dict(os.environ))
        walls = {name: [] for name in cases}
        cpus = {name: [] for name in cases}
        stages = {name: [] for name in cases}
        for round_index in range(args.rounds + 1):  # round 0: warm-up (kernel cache, page cache)
            for name, (command, case_env) in cases.items():
                seconds, cpu, stderr = run_case(command, case_env)
                if round_index:
                    walls[name].append(seconds)
                    cpus[name].append(cpu)
                    stages[name].append(parse_timings(stderr))
        # in a child with this checkout's package first on the path, like the CLI cases
        child = subprocess.run([python, __file__, "--write-stage", str(tmp / "cli.exr"), "--rounds", str(args.rounds)],
                               env=env, capture_output=True, text=True, timeout=600, check=True)
        writes = json.loads(child.stdout)
    load = os.getloadavg()
    title = (f"bench_cli: whole-process wall time, {WIDTH}x{HEIGHT}, Barth sextic, {args.rounds} rounds "
             f"(round-robin, after a warm-up round), {os.cpu_count()} CPUs, load average at the end {load[0]:.2f}")
    lines = [title, "", f"{'case':14s} {'median s':>9s} {'best s':>8s} {'cpu s':>7s}   stage medians (CLI --timings)"]
    for name in cases:
        med = statistics.median(walls[name])
        cpu = statistics.median(cpus[name])
        keys = list(stages[name][0]) if stages[name] and stages[name][0] else []
        detail = ", ".join(f"{k} {statistics.median(s[k] for s in stages[name]):.3f}" for k in keys)
        if keys:
            other = med - sum(statistics.median(s[k] for s in stages[name]) for k in keys)
            detail += f", interpreter+imports {other:.3f}"
        lines.append(f"{name:14s} {med:9.3f} {min(walls[name]):8.3f} {cpu:7.2f}   {detail}")
    lines.append("")
    lines.append("every round (wall s / cpu s), in run order:")
    for name in cases:
        lines.append(f"  {name:14s} " + "  ".join(f"{w:.2f}/{c:.2f}" for w, c in zip(walls[name], cpus[name])))
    lines.append("")
    lines.append("writing the cli frame in-process (median s): " + ", ".join(f"{k} {v:.3f}" for k, v in writes.items()))
    lines.append("")
    for ours in [n for n in cases if n.startswith(("cli", "baseline"))]:
        for theirs in SURF_VIEWS:
            ratio = statistics.median(walls[ours]) / statistics.median(walls[theirs])
            lines.append(f"ratio {ours} / {theirs}: {ratio:.2f}")
    report = "\n".join(lines)
    print(report)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(report + "\n")


if __name__ == "__main__":
    main()
