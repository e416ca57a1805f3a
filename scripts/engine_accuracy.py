"""Accuracy of the Dr.Jit engine against the float64 reference on random rays.

For one surface (default: the Barth sextic, paper eq. (1)) this casts random rays, from a
sphere around the region of interest toward random points inside it plus a fraction that
start inside it, through every basis x {single, uniform} segment mode and the direct march
(``intersect.intersect`` on the chosen variant, float32), and compares each with
``reference.reference_intersect`` (numpy float64) on the very same float32-rounded rays:

- hit agreement (%), false misses and false hits (% of all rays); false misses are split
  into those on rays whose first reference sheet is thinner than the march step (the
  reference re-exits within one step: every fixed-step march, ``direct`` included, may
  step over those) and the rest ("fit misses", the fitted polynomial's fault),
- on rays both hit: median, 99th percentile and max |Δt| (object-space units, unit
  directions), and the share of "wrong sheet" hits (|Δt| > ``--wrong-root``).

Writes a CSV (default ``results/engine_accuracy.csv``) and prints a markdown table.

Usage::

    python scripts/engine_accuracy.py [--surface barth_sextic] [--rays 20000] [--quick]
"""
import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
COLUMNS = ("surface", "basis", "segments", "root_finder", "step", "rays", "reference_hits", "hit_agreement_pct",
           "false_miss_pct", "fit_miss_pct", "false_hit_pct", "median_abs_dt", "p99_abs_dt", "max_abs_dt",
           "wrong_root_pct", "seconds")


def engine_intersect(mi, dr, intersect, surface, method, o, d, bbox):
    """Run the engine on float32 rays; returns numpy float64 t and bool hit."""
    from mitsuba_algebraic.evidence import rays

    oo, dd = rays.to_rays(o, d)
    t, hit = intersect.intersect(surface, method, oo, dd, mi.Float(np.inf), tuple(bbox[0]), tuple(bbox[1]))
    dr.eval(t, hit)
    return np.array(t, dtype=np.float64), np.array(hit, dtype=bool)


def thin_sheets(reference, surface, o, d, t_ref, hit_ref, bbox, step):
    """Rays whose first reference sheet is thinner than ``step`` (next root within a step)."""
    eps = 1e-9
    thin = np.zeros(hit_ref.shape, dtype=bool)
    idx = np.nonzero(hit_ref)[0]
    t_next, h_next = reference.reference_intersect(surface, o[idx] + (t_ref[idx] + eps)[:, None] * d[idx], d[idx],
                                                   np.inf, bbox[0], bbox[1])
    thin[idx] = h_next & (t_next + eps < step)
    return thin


def compare(t_ref, hit_ref, thin, t, hit, wrong_root):
    """Agreement figures of one method against the reference (see module docstring)."""
    n = hit_ref.size
    both = hit & hit_ref
    dt = np.abs(t[both] - t_ref[both])
    return {
        "hit_agreement_pct": 100.0 * np.mean(hit == hit_ref),
        "false_miss_pct": 100.0 * np.sum(hit_ref & ~hit) / n,
        "fit_miss_pct": 100.0 * np.sum(hit_ref & ~hit & ~thin) / n,
        "false_hit_pct": 100.0 * np.sum(hit & ~hit_ref) / n,
        "median_abs_dt": float(np.median(dt)) if dt.size else float("nan"),
        "p99_abs_dt": float(np.percentile(dt, 99)) if dt.size else float("nan"),
        "max_abs_dt": float(dt.max()) if dt.size else float("nan"),
        "wrong_root_pct": 100.0 * np.mean(dt > wrong_root) if dt.size else float("nan"),
    }


def markdown(rows):
    """The rows as a markdown table."""
    head = ("basis", "segments", "root finder", "hit agree %", "false miss %", "of which fit %", "false hit %",
            "median |Δt|", "p99 |Δt|", "max |Δt|", "wrong sheet %")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lines.append("| " + " | ".join([
            r["basis"], r["segments"], r["root_finder"], f"{r['hit_agreement_pct']:.3f}", f"{r['false_miss_pct']:.3f}",
            f"{r['fit_miss_pct']:.3f}", f"{r['false_hit_pct']:.3f}", f"{r['median_abs_dt']:.2e}",
            f"{r['p99_abs_dt']:.2e}", f"{r['max_abs_dt']:.2e}", f"{r['wrong_root_pct']:.3f}"]) + " |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--surface", default="barth_sextic", help="preset name (default barth_sextic)")
    ap.add_argument("--rays", type=int, default=20000, help="number of random rays (default 20000)")
    ap.add_argument("--inside-fraction", type=float, default=0.25, help="share of rays starting inside the box")
    ap.add_argument("--step", type=float, default=None, help="march step (default settings.DEFAULT_STEP)")
    ap.add_argument("--wrong-root", type=float, default=None,
                    help="|Δt| above which a hit counts as the wrong sheet (default settings.COMPARE_WRONG_SHEET, "
                         "two march steps)")
    ap.add_argument("--seed", type=int, default=12345)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--quick", action="store_true", help="2000 rays")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "engine_accuracy.csv")
    args = ap.parse_args(argv)
    if args.rays < 1 or not 0.0 <= args.inside_fraction <= 1.0:
        ap.error("--rays must be >= 1 and --inside-fraction in [0, 1]")

    import drjit as dr
    import mitsuba as mi
    mi.set_variant(args.variant)
    from mitsuba_algebraic import intersect, settings
    from mitsuba_algebraic.evidence import rays, reference
    from mitsuba_algebraic.intersect import methods
    from mitsuba_algebraic.surfaces import presets

    step = settings.DEFAULT_STEP if args.step is None else args.step
    if args.wrong_root is None:
        args.wrong_root = settings.COMPARE_WRONG_SHEET
    n = 2000 if args.quick else args.rays
    surface = presets.get(args.surface)
    bbox = surface.bbox
    o, d = reference.random_rays(np.random.default_rng(args.seed), n, bbox, args.inside_fraction)
    # both sides see the same rays: round to float32 first, as the engine does
    o, d = rays.float32_rounded(o), rays.float32_rounded(d)

    t0 = time.perf_counter()
    t_ref, hit_ref = reference.reference_intersect(surface, o, d, np.inf, bbox[0], bbox[1])
    thin = thin_sheets(reference, surface, o, d, t_ref, hit_ref, bbox, step)
    print(f"[engine_accuracy] {surface.name or args.surface} (degree {surface.degree}), {n} rays: reference "
          f"{hit_ref.sum()} hits ({thin.sum()} on sheets thinner than the step) in {time.perf_counter() - t0:.1f} s",
          file=sys.stderr, flush=True)

    # Every (basis, segments) combination of the paper's march, the isolator's schemes, the direct march.
    configs = [methods.March(basis=basis, segments=seg, step=step)
               for basis in methods.March.accepted_bases() for seg in methods.March.accepted_segments()]
    configs += [methods.Isolate(segments=seg) for seg in ("single", "uniform", "adaptive")]
    configs.append(methods.Direct(step=step))
    rows = []
    for i, method in enumerate(configs, 1):
        basis, finder = method.basis, method.root_finder
        seg = method.parameters().get("segments", "-")
        t0 = time.perf_counter()
        t, hit = engine_intersect(mi, dr, intersect, surface, method, o, d, bbox)
        row = {"surface": args.surface, "basis": basis, "segments": seg, "root_finder": finder, "step": step, "rays": n,
               "reference_hits": int(hit_ref.sum()), "seconds": time.perf_counter() - t0}
        row.update(compare(t_ref, hit_ref, thin, t, hit, args.wrong_root))
        rows.append(row)
        print(f"[engine_accuracy] {i}/{len(configs)} {basis}/{seg}/{finder}: "
              f"agreement {row['hit_agreement_pct']:.3f} %, "
              f"median |dt| {row['median_abs_dt']:.2e} ({row['seconds']:.1f} s incl. compile)",
              file=sys.stderr, flush=True)

    args.out.parent.mkdir(parents=True, exist_ok=True)
    with open(args.out, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS)
        writer.writeheader()
        for r in rows:
            writer.writerow({k: (f"{r[k]:.6g}" if isinstance(r[k], float) else r[k]) for k in COLUMNS})
    print(f"{surface.name or args.surface}, {n} random rays ({args.inside_fraction:.0%} starting inside the box), "
          f"step {step}, {args.variant} vs float64 reference; |Δt| on rays both hit, wrong sheet: |Δt| > "
          f"{args.wrong_root}; reference hits {int(hit_ref.sum())}, of which {int(thin.sum())} on sheets thinner "
          f"than the step\n")
    print(markdown(rows))
    print(f"\nwrote {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
