#!/usr/bin/env python3
"""Benchmark of the certified isolator against the paper's marching methods.

Primary rays of a fixed pinhole camera that sees the whole surface (default: the Barth sextic)
are intersected, in ONE run, by

* ``direct``: the paper's reference march of f itself, step 0.005;
* every marching variant: each fitted basis x ``single``/``uniform`` segments, step 0.005;
* ``isolate`` with ``adaptive`` and with ``uniform`` (and ``single``) segments, and ``adaptive``
  with the other sample precision (``settings.ISOLATE_SAMPLE_PRECISION``: float32 samples with
  float64 escalation when the default is float64);
* optionally (``--mesh RES``) the alternative users have today: a marching-cubes mesh at
  ``RES^3`` traced by Mitsuba (``mesh_peer``), with its build time reported separately.

Each method runs once untimed (kernel compilation), then in ``--reps`` round-robin rounds
(``mitsuba_algebraic.evidence.timing.round_robin``: each round calls every method once, so load changes on a
shared machine hit all alike); a timed call is
``dr.eval`` + ``dr.sync_thread`` around the intersection, so Python tracing is included (as in a
render). Reported: median and best wall time, the process CPU time of the best call (robust when
other jobs share the cores), ratios to ``direct``, hit/miss agreement and median
|dt| against the float64 reference (``reference.reference_intersect``) on a random subset of the
pixels, and per-ray work: samples of f and polynomial evaluations (isolate: counted per lane;
marching: computed from the hit position, see ``_march_work``).

Usage::

    python3 scripts/bench_isolate.py            # --quick: 480x270
    python3 scripts/bench_isolate.py --full     # 1920x1080 (the paper's Table 1 size)
"""
import argparse
import json
import math
import time

import drjit as dr
import mitsuba as mi
import numpy as np


def pinhole_rays(bbox, width, height, fov_deg=40.0):
    """Pixel-centre rays of a pinhole camera looking at the centre of ``bbox`` from direction
    (4.5, 3.2, 5.5), far enough that the box's bounding sphere fills the vertical field of view."""
    lo, hi = np.asarray(bbox[0], dtype=np.float64), np.asarray(bbox[1], dtype=np.float64)
    centre, radius = 0.5 * (lo + hi), 0.5 * np.linalg.norm(hi - lo)
    view = np.array([4.5, 3.2, 5.5]) / np.linalg.norm([4.5, 3.2, 5.5])
    half = math.radians(fov_deg) / 2.0
    eye = centre + view * radius / math.sin(half)
    forward = -view
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    idx = dr.arange(mi.UInt32, width * height)
    px = (mi.Float(idx % width) + 0.5) / width * 2.0 - 1.0
    py = 1.0 - (mi.Float(idx // width) + 0.5) / height * 2.0
    tan = math.tan(half)
    vec = lambda v: mi.Vector3f(*[float(c) for c in v])  # noqa: E731
    d = dr.normalize(vec(forward) + px * (tan * width / height) * vec(right) + py * tan * vec(up))
    o = vec(eye) + 0.0 * d
    dr.eval(o, d)
    return o, d


def _march_work(surface, method, t, hit, t_near, t_far, valid, length_scale):
    """Per-ray samples of f and polynomial evaluations of a march, from where it stopped.

    ``direct``: one f evaluation per step up to the hit (or the extent's end), plus
    ``settings.REFINE_ITERATIONS`` on a hit. Fitted: ``N + 1`` samples per segment visited and
    one polynomial evaluation per step (+ refinement)."""
    from mitsuba_algebraic import settings
    end = np.where(hit, t, t_far)
    step = method.step / length_scale
    steps = np.where(valid, np.ceil(np.maximum(end - t_near, 0.0) / step) + 1, 0)
    refine = np.where(hit, settings.REFINE_ITERATIONS, 0)
    if method.basis == "direct":
        return steps + refine, np.zeros_like(steps)
    span = np.maximum(t_far - t_near, 0.0)
    if method.segments == "single":
        visited = np.where(valid, 1, 0)
    else:
        length = np.maximum(method.segment_length / length_scale, span / method.max_segments)
        visited = np.where(valid, np.minimum(np.floor((end - t_near) / length) + 1, method.max_segments), 0)
    return visited * (surface.degree + 1), steps + visited + refine


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    size = ap.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="480x270 (default)")
    size.add_argument("--full", action="store_true", help="1920x1080")
    ap.add_argument("--surface", default="barth_sextic", help="preset name (default barth_sextic)")
    ap.add_argument("--reps", type=int, default=5, help="timed repetitions per method (default 5)")
    ap.add_argument("--reference-rays", type=int, default=20000,
                    help="pixels compared with the float64 reference (default 20000; 0 = skip)")
    ap.add_argument("--mesh", type=int, default=0, metavar="RES",
                    help="also trace a marching-cubes mesh with RES^3 grid samples (default 0: skip)")
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--json", help="also write the results to this JSON file")
    args = ap.parse_args()

    mi.set_variant(args.variant)
    from mitsuba_algebraic import intersect, settings
    from mitsuba_algebraic.evidence import mesh_peer, rays, reference, timing
    from mitsuba_algebraic.intersect import isolate, segments
    from mitsuba_algebraic.intersect import methods as options
    from mitsuba_algebraic.surfaces import presets

    width, height = (1920, 1080) if args.full else (480, 270)
    surface = presets.get(args.surface)
    bbox_min, bbox_max = surface.bbox
    o, d = pinhole_rays(surface.bbox, width, height)
    t_near, t_far, valid = segments.clip_ray(o, d, float("inf"), bbox_min, bbox_max, True)
    length_scale = dr.norm(d)
    dr.eval(t_near, t_far, valid, length_scale)

    methods = [("direct", options.Direct())]
    for b in options.March.accepted_bases():
        for seg in ("single", "uniform"):
            methods.append((f"march {b}/{seg}", options.March(basis=b, segments=seg)))
    for seg in ("adaptive", "uniform", "single"):
        methods.append((f"isolate {seg}", options.Isolate(segments=seg)))
    # The other sample precision (settings.ISOLATE_SAMPLE_PRECISION), by isolate.first_hit.
    other = next(p for p in ("float64", "float32") if p != settings.ISOLATE_SAMPLE_PRECISION)
    methods.append((f"isolate adaptive {other}", ("adaptive", other)))

    mesh_note = ""
    if args.mesh:
        peer = mesh_peer.build_mesh(surface, args.mesh)
        scene, _, bvh_seconds = mesh_peer.to_mitsuba(peer)
        ray = mi.Ray3f(mi.Point3f(o), d)
        methods.append((f"mesh {args.mesh}^3", "mesh"))
        mesh_note = (f"mesh {args.mesh}^3: {peer.faces.shape[0]} triangles, built in "
                     f"{peer.build_seconds:.1f} s + {bvh_seconds:.1f} s (BVH); its row times one first-hit pass")

    def runner(method):
        if method == "mesh":
            return lambda: mesh_peer.trace(scene, ray)
        if isinstance(method, tuple):  # (segments, precision): clip and isolate, as intersect() does
            def run():
                near, far, inside = segments.clip_ray(o, d, float("inf"), bbox_min, bbox_max, True)
                return isolate.first_hit(surface, o, d, near, far, inside, method[0], precision=method[1])
            return run
        return lambda: intersect.intersect(surface, method, o, d, float("inf"), bbox_min, bbox_max)

    rng = np.random.default_rng(0)
    nvalid = valid.numpy()
    sub = np.sort(rng.choice(width * height, min(args.reference_rays, width * height), replace=False))
    if args.reference_rays:
        on, dn = rays.to_numpy(o)[sub], rays.to_numpy(d)[sub]
        start = time.perf_counter()
        t_ref, hit_ref = reference.reference_intersect(surface, on, dn)
        ref_seconds = time.perf_counter() - start

    tn, tf, ls = t_near.numpy(), t_far.numpy(), length_scale.numpy()
    rows = []
    timings = timing.round_robin([timing.evaluated(runner(method)) for _, method in methods], args.reps)
    for (name, method), timed in zip(methods, timings):
        t, hit = (v.numpy() for v in timed.first)
        row = {"method": name, "median_ms": 1e3 * timed.median_s, "best_ms": 1e3 * timed.min_s,
               "cpu_ms": 1e3 * timed.cpu_min_s}
        if method == "mesh":
            f_evals = poly = np.zeros(width * height)
        elif isinstance(method, tuple) or method.root_finder == "isolate":
            seg, precision = method if isinstance(method, tuple) else (method.segments, None)
            stats = isolate.first_hit_counted(surface, o, d, t_near, t_far, valid, seg, precision=precision).stats
            f_evals = stats.f_evals.numpy()
            poly = stats.splits.numpy() + stats.bern_evals.numpy()
        else:
            f_evals, poly = _march_work(surface, method, t, hit, tn, tf, nvalid, ls)
        row["f_evals_per_ray"] = float(np.mean(f_evals[nvalid]))
        row["poly_evals_per_ray"] = float(np.mean(poly[nvalid]))
        if args.reference_rays:
            h = hit[sub]
            both = h & hit_ref
            row["hit_agreement"] = float(np.mean(h == hit_ref))
            row["median_dt"] = float(np.median(np.abs(t[sub][both] - t_ref[both]))) if both.any() else float("nan")
        rows.append(row)
        print(f"  {name:26s} {row['median_ms']:9.1f} ms", flush=True)

    direct, direct_cpu = rows[0]["median_ms"], rows[0]["cpu_ms"]
    fastest_march = min(r["median_ms"] for r in rows if r["method"].startswith("march"))
    print(f"\n{surface.name}, {width}x{height} primary rays ({int(nvalid.sum())} enter the box), "
          f"{args.reps} timed reps, variant {args.variant}, {dr.thread_count()} threads")
    if args.reference_rays:
        print(f"float64 reference on {len(sub)} random pixels ({ref_seconds:.1f} s)")
    if mesh_note:
        print(mesh_note)
    print(f"floor: N + 1 = {surface.degree + 1} samples of f per segment\n")
    print(f"{'method':26s} {'median ms':>10s} {'best ms':>9s} {'cpu ms':>8s} {'direct/x':>9s} {'cpu d/x':>8s} "
          f"{'march*/x':>9s} {'f/ray':>7s} {'poly/ray':>9s} {'agree %':>8s} {'med |dt|':>9s}")
    for r in rows:
        r["speedup_vs_direct"] = direct / r["median_ms"]
        r["cpu_speedup_vs_direct"] = direct_cpu / r["cpu_ms"]
        r["speedup_vs_fastest_march"] = fastest_march / r["median_ms"]
        print(f"{r['method']:26s} {r['median_ms']:10.1f} {r['best_ms']:9.1f} {r['cpu_ms']:8.1f} "
              f"{r['speedup_vs_direct']:9.2f} {r['cpu_speedup_vs_direct']:8.2f} {r['speedup_vs_fastest_march']:9.2f} "
              f"{r['f_evals_per_ray']:7.1f} {r['poly_evals_per_ray']:9.1f} "
              f"{100 * r.get('hit_agreement', float('nan')):8.3f} {r.get('median_dt', float('nan')):9.2e}")
    print("\nmarch* = the fastest marching variant (by median); cpu d/x = direct's CPU time / this one's; "
          "f/ray = samples of f per ray entering the box (isolate's error bound costs one more "
          "evaluation, of f_abs, per segment; by default samples are float64, see "
          "settings.ISOLATE_SAMPLE_PRECISION); poly/ray = polynomial "
          "evaluations (isolate: de Casteljau splits + refinement evaluations).")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"surface": surface.name, "width": width, "height": height, "reps": args.reps,
                       "rows": rows}, fh, indent=2)


if __name__ == "__main__":
    main()
