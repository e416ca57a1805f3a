#!/usr/bin/env python3
"""Benchmark of the scene API patch (issue 9): its cost on scenes without algebraic shapes,
and how the cost of a scene grows with the number of algebraic shapes.

Part 1, ``overhead``: Mitsuba's Cornell box (no algebraic shape) rendered by ``path`` (C++),
``prb`` and ``prbvolpath`` (Python, through the patched ``mi.Scene`` methods) with the patch
installed and with Mitsuba's original methods put back (``scene_api.uninstall()``), in
round-robin rounds in one process. Reported: median frame times, their ratio, and the
largest pixel difference between the two images (same seed). Run twice: once with no
algebraic shape alive in the process (the patched methods fall through at once), once
while another scene holding an algebraic shape is alive (``--with-other-scene``: the
patched ``compute_surface_interaction`` cannot tell which scene a hit came from and
dispatches over every live algebraic shape).

Part 2, ``shapes``: N algebraic unit spheres (N = 1, 20, 100 by default) on a grid in front
of a native floor and area light, scaled so that together they cover the same part of the
image whatever N (so the rays do the same work), rendered by ``prb`` and
``algebraic_path``. Reported per N: the first render's wall time minus a steady one
(tracing + kernel compilation, with an empty kernel cache), the steady frame time (median),
their process CPU times (robust when other jobs share the cores), and the same for native
spheres of the same layout (Mitsuba's ``sphere``) as the reference of "the work the rays do".

Part 3 (with part 2), ``dispatch``: the CPU time of the full surface interaction of coherent
camera rays through the ``dr.switch`` over the N shapes, against one direct call of one
shape's method on all lanes.

Usage::

    python3 scripts/bench_scene_api.py                 # both parts: results/scene_api/{overhead,shapes}.json
    python3 scripts/bench_scene_api.py --skip shapes --reps 9   # the overhead only
    python3 scripts/bench_scene_api.py --counts 1 20   # fewer shapes
"""
import argparse
import json
import math
import os
import pathlib
import statistics
import tempfile
import time

# Dr.Jit keeps compiled kernels on disk under $HOME/.drjit: a fresh HOME makes the first
# render of each configuration pay its compilation, as in a new installation.
os.environ["HOME"] = tempfile.mkdtemp(prefix="bench_scene_api_")

import drjit as dr  # noqa: E402
import mitsuba as mi  # noqa: E402
import numpy as np  # noqa: E402

mi.set_variant("llvm_ad_rgb")

from mitsuba_algebraic.plugin import scene_api  # noqa: E402

RESULTS = pathlib.Path(__file__).resolve().parent.parent / "results" / "scene_api"


def timed_render(scene, integrator, spp, seed=0, cpu=None):
    """Wall time of one render (and its image); appends the process CPU time to ``cpu``."""
    start, start_cpu = time.perf_counter(), time.process_time()
    image = mi.render(scene, integrator=integrator, spp=spp, seed=seed)
    dr.eval(image)
    dr.sync_thread()
    if cpu is not None:
        cpu.append(time.process_time() - start_cpu)
    return time.perf_counter() - start, np.array(image)


def cornell(res):
    d = mi.cornell_box()
    d["sensor"]["film"]["width"] = d["sensor"]["film"]["height"] = res
    return mi.load_dict(d)


def overhead(res, spp, reps, integrators):
    scene = cornell(res)
    rows = []
    for name in integrators:
        integrator = mi.load_dict({"type": name, "max_depth": 6})
        times = {"patched": [], "original": []}
        images = {}
        for state in ("patched", "original"):  # warm-up: compile both kernels
            (scene_api.install if state == "patched" else scene_api.uninstall)()
            timed_render(scene, integrator, spp)
        for _ in range(reps):
            for state in ("patched", "original"):
                (scene_api.install if state == "patched" else scene_api.uninstall)()
                t, images[state] = timed_render(scene, integrator, spp, seed=1)
                times[state].append(t)
        scene_api.install()
        patched, original = statistics.median(times["patched"]), statistics.median(times["original"])
        rows.append({"integrator": name, "patched_s": patched, "original_s": original,
                     "ratio": patched / original,
                     "max_abs_diff": float(np.abs(images["patched"] - images["original"]).max())})
        print(f"  {name:12s} patched {patched * 1e3:8.1f} ms  original {original * 1e3:8.1f} ms  "
              f"ratio {patched / original:.3f}  max |diff| {rows[-1]['max_abs_diff']:.2e}", flush=True)
    return rows


def grid_scene(n, kind, res):
    """n spheres on a near-square grid in [-2, 2] x [-1, 1.5]; radii shrink as 1/sqrt(n)."""
    T = mi.ScalarTransform4f
    cols = math.ceil(math.sqrt(n * 1.6))
    rows = math.ceil(n / cols)
    pitch = min(4.0 / cols, 2.5 / rows)
    radius = 0.42 * pitch
    d = {"type": "scene",
         "sensor": {"type": "perspective", "fov": 50,
                    "to_world": T().look_at(origin=[0, 0.5, 6], target=[0, 0.25, 0], up=[0, 1, 0]),
                    "film": {"type": "hdrfilm", "width": res, "height": res}},
         "floor": {"type": "rectangle", "bsdf": {"type": "diffuse"},
                   "to_world": T().translate([0, -1.2, 0]).rotate([1, 0, 0], -90).scale(5)},
         "light": {"type": "rectangle", "emitter": {"type": "area", "radiance": {"type": "rgb", "value": 10}},
                   "to_world": T().translate([2, 4, 2]).rotate([1, 0, 0], 90)},
         "env": {"type": "constant", "radiance": {"type": "rgb", "value": 0.1}}}
    for i in range(n):
        r, c = divmod(i, cols)
        centre = [-2 + pitch * (c + 0.5), 1.5 - pitch * (r + 0.5), 0.0]
        to_world = T().translate(centre).scale(radius)
        bsdf = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.2 + 0.6 * (i % 3 == 0), 0.4, 0.6]}}
        if kind == "native":
            d[f"s{i}"] = {"type": "sphere", "to_world": to_world, "bsdf": bsdf}
        else:
            d[f"s{i}"] = {"type": "algebraic", "equation": "x^2 + y^2 + z^2 - 1", "to_world": to_world,
                          "bbox_min": [-1.05] * 3, "bbox_max": [1.05] * 3, "bsdf": bsdf}
    return mi.load_dict(d)


def shape_counts(counts, res, spp, reps, integrators):
    rows = []
    for n in counts:
        for kind in ("native", "algebraic"):
            scene = grid_scene(n, kind, res)
            for name in integrators:
                integrator = mi.load_dict({"type": name, "max_depth": 3})
                dr.flush_kernel_cache()
                first_cpu, cpu = [], []
                first, _ = timed_render(scene, integrator, spp, cpu=first_cpu)
                steady = statistics.median(timed_render(scene, integrator, spp, seed=s, cpu=cpu)[0]
                                           for s in range(1, reps + 1))
                steady_cpu = statistics.median(cpu)
                rows.append({"shapes": n, "kind": kind, "integrator": name, "first_s": first,
                             "steady_s": steady, "compile_s": first - steady, "steady_cpu_s": steady_cpu,
                             "compile_cpu_s": first_cpu[0] - steady_cpu})
                print(f"  N={n:4d} {kind:9s} {name:15s} first {first:7.2f} s  steady {steady * 1e3:8.1f} ms  "
                      f"compile ~{first - steady:6.2f} s  (CPU: steady {steady_cpu * 1e3:8.1f} ms, "
                      f"compile {first_cpu[0] - steady_cpu:6.2f} s)", flush=True)
            del scene
    return rows


def dispatch_cost(counts, res, reps):
    """CPU time of the surface interaction of coherent camera rays (res² pixels) on the N-sphere
    grid: through the ``dr.switch`` over the N shapes, and as one direct call of one shape's method
    on all lanes (what a single target costs)."""

    from mitsuba_algebraic.plugin import tracing
    rows = []
    for n in counts:
        scene = grid_scene(n, "algebraic", res)
        shapes = tracing.algebraic_shapes(scene)
        pixel = np.arange(res * res)
        sample = mi.Point2f((pixel % res + 0.5) / res, (pixel // res + 0.5) / res)
        ray = mi.Ray3f(scene.sensors()[0].sample_ray(0.0, 0.5, sample, mi.Point2f(0.5))[0])
        pi = scene.ray_intersect_preliminary(ray)
        index = tracing._algebraic_index(pi, shapes, pi.is_valid())
        dr.eval(pi, index)
        # Bound now (default arguments): each count's rays and shapes, not the last loop iteration's.
        calls = {"switch": lambda index=index, shapes=shapes, ray=ray, pi=pi: dr.switch(
                     index - 1, [s.compute_surface_interaction for s in shapes], ray, pi,
                     mi.RayFlags.All, index > 0),
                 "direct": lambda shapes=shapes, ray=ray, pi=pi, index=index: shapes[0].compute_surface_interaction(
                     ray, pi, mi.RayFlags.All, index > 0)}
        row = {"shapes": n}
        for name, call in calls.items():
            times = []
            for rep in range(reps + 1):
                start = time.process_time()
                si = call()
                dr.eval(si)
                dr.sync_thread()
                if rep:  # the first call compiles
                    times.append(time.process_time() - start)
            row[f"{name}_cpu_s"] = statistics.median(times)
        rows.append(row)
        print(f"  N={n:4d} surface interaction: switch {row['switch_cpu_s'] * 1e3:7.1f} ms, "
              f"one direct call {row['direct_cpu_s'] * 1e3:7.1f} ms (CPU)", flush=True)
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--res", type=int, default=128)
    parser.add_argument("--spp", type=int, default=8)
    parser.add_argument("--reps", type=int, default=5)
    parser.add_argument("--counts", type=int, nargs="+", default=[1, 20, 100])
    parser.add_argument("--skip", choices=("overhead", "shapes"), default=None,
                        help="leave out one part (the dispatch measurement runs with the shapes part)")
    args = parser.parse_args()
    RESULTS.mkdir(parents=True, exist_ok=True)
    if args.skip != "overhead":
        out = {"args": vars(args)}
        print("overhead on a scene without algebraic shapes (none alive in the process):", flush=True)
        out["overhead_alone"] = overhead(args.res, args.spp, args.reps, ("path", "prb", "prbvolpath"))
        other = grid_scene(1, "algebraic", 8)  # kept alive during the next measurement
        print("... while another scene holds an algebraic shape:", flush=True)
        out["overhead_with_other_scene"] = overhead(args.res, args.spp, args.reps, ("path", "prb", "prbvolpath"))
        del other
        write(out, "overhead.json")
    if args.skip != "shapes":
        out = {"args": vars(args)}
        print("cost versus the number of shapes:", flush=True)
        out["shapes"] = shape_counts(args.counts, args.res, args.spp, args.reps, ("prb", "algebraic_path"))
        print("surface interaction dispatch:", flush=True)
        out["dispatch"] = dispatch_cost(args.counts, 2 * args.res, args.reps)
        write(out, "shapes.json")


def write(out, name):
    path = RESULTS / name
    path.write_text(json.dumps(out, indent=1))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
