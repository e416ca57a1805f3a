"""Reproduce the paper's Figure 2: the Barth sextic close-up rendered with every basis.

The view is ``scenes/figure2.xml`` (a close-up of the Barth sextic, paper eq. (1), on its thin
parts where cones meet at the nodes). Primary rays only, shaded identically for every method by
``reference.shade`` (headlight + key light on the analytic normal), as in
``mitsuba_algebraic.evidence.compare``:

- (a-d) one polynomial segment per ray in the monomial, Bernstein, Lagrange and Chebyshev bases,
- (e) the direct march of f (the paper's baseline),
- (f-i) the same four bases on unit-length segments (at most 10 per ray, the paper's Figure 2f),
- the float64 reference (``reference.reference_intersect``),

all marched with the paper's step 0.005. Each panel gives its SSIM against the float64 reference
and against the direct march (the paper compared with the direct march). Writes
``results/figure2/figure2.png`` (the panel grid), ``results/figure2/figure2_errors.png`` (the
depth-error heat maps with false misses/hits) and ``results/figure2/figure2.csv`` (every figure of
``compare.metrics`` per method).

Box sweep: the single-segment error depends on how long the segment is, i.e. on the region of
interest. ``--sweep 2,3,4`` (default) reruns the single-segment fits, one uniform fit and the
direct march with the box ``[-h, h]^3`` for each half-width ``h`` (2 is the preset's) at
``--sweep-res`` and writes ``results/figure2/figure2_sweep.csv``; ``--sweep ""`` skips it.

Usage::

    python scripts/figure2.py [--res 400x400] [--sweep 2,3,4] [--sweep-res 200x200] [--quick] [-o results/figure2]
"""
import argparse
import csv
import io
import sys
import time
from pathlib import Path

import numpy as np
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
BASES = ("monomial", "bernstein", "lagrange", "chebyshev")
PAPER_PANELS = "abcd"


def methods(step):
    """The nine methods of the figure: single segment per basis, direct, uniform per basis."""
    single = [f"{b}/single/step={step:g}" for b in BASES]
    multi = [f"{b}/uniform/segment_length=1/max_segments=10/step={step:g}" for b in BASES]
    return single + [f"direct/step={step:g}"] + multi


def panel_title(letter, label, row):
    return (f"({letter}) {label}\nSSIM {row['ssim']:.5f} ref / {row['ssim_vs_direct']:.5f} direct")


def short(label):
    """A method label without the defaults repeated in every panel."""
    return label.split("/step=")[0]


def write_panels(result, path, errors=False, dpi=100):
    """2x5 grid: top single segments + direct march, bottom uniform segments + reference."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    from mitsuba_algebraic import settings
    from mitsuba_algebraic.evidence import compare

    h, w = result.reference["hit"].shape
    scale = 1.0 / 100.0  # inches per pixel: panels at (about) native resolution at dpi 100
    fig, axes = plt.subplots(2, 5, figsize=(5 * w * scale + 0.2, 2 * h * scale + 1.0), layout="constrained")
    lo, hi = settings.COMPARE_DEPTH_ERROR_RANGE
    cmap = plt.get_cmap("magma").with_extremes(bad=(0.3, 0.42, 0.3))  # green-grey: not both hit
    order = [0, 1, 2, 3, 4, 5, 6, 7, 8, None]
    letters = "abcdefghi"
    heat = None
    for k, (ax, idx) in enumerate(zip(axes.ravel(), order)):
        ax.set_xticks([])
        ax.set_yticks([])
        if idx is None:
            ax.imshow(result.reference["shaded"], cmap="gray", vmin=0, vmax=1, interpolation="nearest")
            ax.set_title("float64 reference", fontsize=7)
            continue
        image, row = result.images[idx], result.rows[idx]
        if errors:
            err = np.ma.masked_invalid(np.clip(compare.depth_error(image, result.reference), lo, hi))
            heat = ax.imshow(err, cmap=cmap, norm=LogNorm(lo, hi), interpolation="nearest")
            dis = compare.disagreement(image, result.reference)
            overlay = np.zeros(dis.shape + (4,))
            overlay[dis == 1] = (1.0, 0.15, 0.15, 1.0)
            overlay[dis == 2] = (0.1, 0.85, 1.0, 1.0)
            ax.imshow(overlay, interpolation="nearest")
            ax.set_title(f"({letters[k]}) {short(result.labels[idx])}\nRMSE {row['depth_rmse']:.1e}, "
                         f"miss {row['false_miss_pct']:.2f}%", fontsize=7)
        else:
            ax.imshow(image["shaded"], cmap="gray", vmin=0, vmax=1, interpolation="nearest")
            ax.set_title(panel_title(letters[k], short(result.labels[idx]), row), fontsize=7)
    if errors and heat is not None:
        bar = fig.colorbar(heat, ax=axes.ravel().tolist(), shrink=0.8, aspect=30, pad=0.01)
        bar.set_label("|Δt| vs float64 reference (world units); red: false miss, cyan: false hit, "
                      "green-grey: both miss", fontsize=6)
        bar.ax.tick_params(labelsize=6)
    path.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    fig.savefig(buffer, dpi=dpi)
    plt.close(fig)
    # a 256-colour palette keeps the committed PNGs small (the noisy heat maps compress badly)
    Image.open(buffer).convert("RGB").quantize(colors=256, dither=Image.Dither.NONE).save(path, optimize=True)
    return path


def sweep(compare, scene, res, halves, step, say):
    """Rows of :func:`compare.compare_methods` per box half-width (single segments, one uniform fit, direct)."""
    import dataclasses
    specs = [f"{b}/single/step={step:g}" for b in BASES] + [f"chebyshev/uniform/step={step:g}",
                                                           f"direct/step={step:g}"]
    rows = []
    for half in halves:
        view = compare.load_view(scene, resolution=res)
        view.shapes = [dataclasses.replace(s, bbox_min=(-half,) * 3, bbox_max=(half,) * 3) for s in view.shapes]
        result = compare.compare_methods(view, specs, direct=True, reps=0)
        rows += [{"box_half_width": half, **row} for row in result.rows]
        say(f"box [-{half:g}, {half:g}]^3: " + ", ".join(f"{short(r['method'])} {r['ssim']:.4f}" for r in result.rows))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", type=Path, default=ROOT / "scenes" / "figure2.xml")
    ap.add_argument("--res", default="400x400", help="WxH (default 400x400, the scene's film)")
    ap.add_argument("--step", type=float, default=None, help="march step (default settings.DEFAULT_STEP = 0.005)")
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--quick", action="store_true", help="160x160, sweep at 100x100")
    ap.add_argument("--sweep", default="2,3,4", help="box half-widths of the sweep, comma-separated ('' skips)")
    ap.add_argument("--sweep-res", default="200x200", help="WxH of the sweep (default 200x200)")
    ap.add_argument("-o", "--out", type=Path, default=ROOT / "results" / "figure2")
    args = ap.parse_args(argv)

    import mitsuba as mi
    mi.set_variant(args.variant)
    import mitsuba_algebraic
    mitsuba_algebraic.register()
    from mitsuba_algebraic import settings
    from mitsuba_algebraic.cli import arguments
    from mitsuba_algebraic.evidence import compare

    res = (160, 160) if args.quick else arguments.parse_resolution(args.res)
    step = settings.DEFAULT_STEP if args.step is None else args.step
    start = time.perf_counter()
    view = compare.load_view(args.scene, resolution=res)

    def say(message):
        print(f"[figure2 {time.perf_counter() - start:6.1f} s] {message}", file=sys.stderr, flush=True)

    report = []

    def emit(text):
        print(text)
        report.append(text)

    result = compare.compare_methods(view, methods(step), direct=True, reps=0, progress=say)
    png = write_panels(result, args.out / "figure2.png")
    err_png = write_panels(result, args.out / "figure2_errors.png", errors=True, dpi=80)
    csv_path = compare.write_csv(result.rows, args.out / "figure2.csv")
    emit(f"Barth sextic close-up ({args.scene.name}), {res[0]}x{res[1]} primary rays, step {step}, "
         f"{args.variant} (float32) vs float64 reference and vs the direct march\n")
    emit("| panel | method | SSIM vs reference | SSIM vs direct | depth RMSE | wrong sheet % | false miss % "
         "| false hit % |")
    emit("|---|---|---|---|---|---|---|---|")
    for letter, row in zip("abcdefghi", result.rows):
        emit(f"| {letter} | {short(row['method'])} | {row['ssim']:.5f} | {row['ssim_vs_direct']:.5f} | "
             f"{row['depth_rmse']:.2e} | {row['wrong_sheet_pct']:.3f} | {row['false_miss_pct']:.3f} | "
             f"{row['false_hit_pct']:.3f} |")
    halves = [float(h) for h in args.sweep.split(",") if h.strip()]
    if halves:
        sweep_res = (100, 100) if args.quick else arguments.parse_resolution(args.sweep_res)
        rows = sweep(compare, args.scene, sweep_res, halves, step, say)
        sweep_csv = args.out / "figure2_sweep.csv"
        with open(sweep_csv, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=("box_half_width",) + compare.CSV_COLUMNS, extrasaction="ignore")
            writer.writeheader()
            for r in rows:
                writer.writerow({k: (f"{r[k]:.6g}" if isinstance(r.get(k), float) else r.get(k, ""))
                                 for k in writer.fieldnames})
        emit(f"\nBox sweep, {sweep_res[0]}x{sweep_res[1]}: SSIM vs float64 reference (wrong sheet %)\n")
        labels = list(dict.fromkeys(short(r["method"]) for r in rows))
        emit("| box | " + " | ".join(labels) + " |")
        emit("|---|" + "---|" * len(labels))
        for half in halves:
            cells = {short(r["method"]): r for r in rows if r["box_half_width"] == half}
            emit(f"| [-{half:g}, {half:g}]³ | " + " | ".join(
                f"{cells[m]['ssim']:.4f} ({cells[m]['wrong_sheet_pct']:.3f})" for m in labels) + " |")
        say(f"wrote {sweep_csv}")
    (args.out / "figure2.md").write_text("\n".join(report) + "\n")
    print(f"\nwrote {png}, {err_png}, {csv_path}, {args.out / 'figure2.md'} in {time.perf_counter() - start:.0f} s",
          file=sys.stderr)


if __name__ == "__main__":
    main()
