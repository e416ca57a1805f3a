"""Reproduce the paper's Table 1: time of one 1920x1080 primary-ray frame of the Barth sextic.

Per basis one frame with a single segment per ray and one with at most 10 unit-length segments,
plus the direct march of f, all with the paper's march step 0.005, on the view of
``scenes/figure1.xml`` (the whole Barth sextic, paper Figure 1). A frame is the intersection
(``intersect.intersect``) plus the same shading for every method (analytic normal, headlight +
key light, ``compare._frame``). All methods are measured side by side in one process with
``compare.time_frames``: one compiling run each (compile time reported separately), then
``--reps`` round-robin rounds; the medians are reported, as ratios to the direct march next to
the paper's ratios (RTX 4060 laptop GPU, Falcor, Nsight dispatch times).

``kernel_ms`` (summed Dr.Jit kernel execution time, the analogue of the paper's dispatch time)
gives the ratios; ``frame_ms`` (wall time incl. tracing the Python code and launching) is in the
CSV too. Absolute times are only meaningful with the hardware line printed with them.

A second, smaller table isolates the per-step cost: one evaluation of a degree-6 polynomial in
each basis (Horner, de Casteljau, barycentric, Clenshaw) or of f itself, plus the sign test, in
a Dr.Jit loop (``table1_eval.csv``, also in the markdown).

Writes ``results/table1/table1.csv``, ``results/table1/table1_eval.csv`` and
``results/table1/table1.md``.

Usage::

    python scripts/table1.py                       # 1920x1080, 10 rounds (about 2 min on 2 cores)
    python scripts/table1.py --res 480x270 --reps 2
    python scripts/table1.py --quick               # 480x270, 2 rounds
"""
import argparse
import csv
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASES = ("monomial", "bernstein", "lagrange", "chebyshev")
#: The paper's Table 1 (ms per 1920x1080 frame): (single segment, multi segment); direct march.
PAPER_MS = {"monomial": (7.46, 9.62), "bernstein": (400.1, 401.96), "lagrange": (33.65, 33.2),
            "chebyshev": (10.33, 12.2)}
PAPER_DIRECT_MS = 14.32
PAPER_HARDWARE = "NVIDIA RTX 4060 laptop GPU (Falcor, Nsight dispatch times)"
COLUMNS = ("basis", "segments", "method", "hardware", "width", "height", "reps", "kernel_ms", "frame_ms", "ratio",
           "frame_ratio", "kernel_ms_min", "ratio_min", "paper_ms", "paper_ratio", "first_run_ms", "compile_ms",
           "kernels_compiled", "kernels_from_disk")


def configs(step):
    """(basis, segments, spec) of the table's rows: per basis single and uniform, then direct."""
    rows = []
    for basis in BASES:
        rows.append((basis, "single", f"{basis}/single/step={step:g}"))
        rows.append((basis, "multi", f"{basis}/uniform/segment_length=1/max_segments=10/step={step:g}"))
    rows.append(("direct", "-", f"direct/step={step:g}"))
    return rows


def hardware(variant):
    """One line naming the CPU, its cores, Dr.Jit's threads and the backend."""
    import drjit as dr
    import mitsuba as mi
    model = platform.processor() or "unknown CPU"
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        model = next((ln.split(":", 1)[1].strip() for ln in out.splitlines() if ln.startswith("Model name")), model)
    except (OSError, subprocess.CalledProcessError):
        pass
    llvm = ".".join(str(v) for v in dr.detail.llvm_version()) if variant.startswith("llvm") else "-"
    return (f"{model}, {os.cpu_count()} logical cores, Dr.Jit {dr.__version__} {variant} "
            f"(LLVM {llvm}, {dr.thread_count()} threads), Mitsuba {mi.__version__}")


def evaluation_costs(lanes, steps, reps, step):
    """Nanoseconds per evaluation of a fitted degree-6 polynomial in each basis, and of the Barth
    sextic's f along a ray (what the direct march evaluates), each in a Dr.Jit loop of ``steps``
    evaluations per lane that keeps a running sign-change count (as a march does); compile run
    excluded, median of ``reps`` runs. This isolates the per-step cost that dominates a frame."""
    import drjit as dr
    import mitsuba as mi
    import numpy as np

    from mitsuba_algebraic import bases as basis_module
    from mitsuba_algebraic.surfaces import presets

    surface = presets.get("barth_sextic")
    rng = np.random.default_rng(1)
    coeffs = [mi.Float(rng.normal(size=lanes).astype(np.float32)) for _ in range(surface.degree + 1)]
    o = mi.Point3f(*(mi.Float(rng.uniform(-2, 2, lanes).astype(np.float32)) for _ in range(3)))
    d = dr.normalize(mi.Vector3f(*(mi.Float(rng.normal(size=lanes).astype(np.float32)) for _ in range(3))))
    dr.eval(coeffs, o, d)
    UInt32 = mi.UInt32
    evaluators = {name: (lambda b: lambda s: b.evaluate(coeffs, s))(basis_module.get(name, surface.degree))
                  for name in BASES}
    g = surface.along_ray(o, d)
    evaluators["direct (f along the ray)"] = lambda s: g(s * (steps * step))
    evaluators["loop only (s - 1/2)"] = lambda s: s - 0.5

    def run(evaluate):
        def body(i, prev, changes):
            value = evaluate(mi.Float(i) / steps)
            return i + 1, value, changes + dr.select((value > 0) != (prev > 0), 1, 0)
        state = (UInt32(0), dr.zeros(mi.Float, lanes), dr.zeros(UInt32, lanes))
        out = dr.while_loop(state=state, cond=lambda i, prev, changes: i < steps, body=body)
        dr.kernel_history()
        with dr.scoped_set_flag(dr.JitFlag.KernelHistory, True):
            dr.eval(out[2])
            dr.sync_thread()
            return sum(h["execution_time"] for h in dr.kernel_history() if h.get("type") == dr.KernelType.JIT)

    result = {}
    for name, evaluate in evaluators.items():
        run(evaluate)  # compile
        result[name] = 1e6 * float(np.median([run(evaluate) for _ in range(reps)])) / (lanes * steps)
    return result


def markdown(rows, res, reps, hw):
    """The table: ours (ms, ratio to direct) next to the paper's, plus the compile times."""
    by = {(r["basis"], r["segments"]): r for r in rows}
    lines = [f"Primary-ray frame of the Barth sextic, {res[0]}x{res[1]}, step {rows[0]['step']:g}, median of "
             f"{reps} rounds, kernel compilation excluded. Ours: {hw}. Paper: {PAPER_HARDWARE}.", "",
             "| Basis | single: ours ms | single: ours ratio | single: paper ratio | multi: ours ms | "
             "multi: ours ratio | multi: paper ratio |", "|---|---|---|---|---|---|---|"]
    for basis in BASES:
        s, m = by[(basis, "single")], by[(basis, "multi")]
        lines.append(f"| {basis.capitalize()} | {s['kernel_ms']:.1f} | {s['ratio']:.2f} ({s['ratio_min']:.2f}) | "
                     f"{s['paper_ratio']:.2f} | {m['kernel_ms']:.1f} | {m['ratio']:.2f} ({m['ratio_min']:.2f}) | "
                     f"{m['paper_ratio']:.2f} |")
    d = by[("direct", "-")]
    lines.append(f"| Direct ray march | {d['kernel_ms']:.1f} | 1 | 1 ({PAPER_DIRECT_MS} ms) | | | |")
    lines += ["", "Ours: median Dr.Jit kernel time per frame; ratios are median over median (in brackets: fastest "
              "round over fastest round, less sensitive to other load); the paper's are to its 14.32 ms direct "
              "march. Kernel compilation (first run of each frame kernel: codegen + LLVM backend time; a kernel "
              "found in Dr.Jit's on-disk cache from an earlier run is loaded instead, at ~0 compile time):", "",
              "| Method | first run ms | compile ms | kernels compiled | loaded from disk cache |",
              "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['method']} | {r['first_run_ms']:.0f} | {r['compile_ms']:.0f} | {r['kernels_compiled']} | "
                     f"{r['kernels_from_disk']} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", type=Path, default=ROOT / "scenes" / "figure1.xml")
    ap.add_argument("--res", default="1920x1080", help="WxH (default 1920x1080, the paper's)")
    ap.add_argument("--reps", type=int, default=10, help="timed round-robin rounds (default 10)")
    ap.add_argument("--budget", type=float, default=420.0,
                    help="most seconds for the timed rounds; fewer rounds are run if needed (default 420)")
    ap.add_argument("--step", type=float, default=None, help="march step (default settings.DEFAULT_STEP = 0.005)")
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--quick", action="store_true", help="480x270, 2 rounds")
    ap.add_argument("--no-eval-costs", dest="eval_costs", action="store_false",
                    help="skip the per-step evaluation cost table (table1_eval.csv)")
    ap.add_argument("-o", "--out", type=Path, default=ROOT / "results" / "table1")
    args = ap.parse_args(argv)
    if args.reps < 1:
        ap.error("--reps must be >= 1")

    import mitsuba as mi
    mi.set_variant(args.variant)
    import mitsuba_algebraic
    mitsuba_algebraic.register()
    from mitsuba_algebraic import settings
    from mitsuba_algebraic.cli import arguments
    from mitsuba_algebraic.evidence import compare

    res, reps = ((480, 270), 2) if args.quick else (arguments.parse_resolution(args.res), args.reps)
    step = settings.DEFAULT_STEP if args.step is None else args.step
    start = time.perf_counter()

    def say(message):
        print(f"[table1 {time.perf_counter() - start:6.1f} s] {message}", file=sys.stderr, flush=True)

    hw = hardware(args.variant)
    say(f"{res[0]}x{res[1]}, {len(configs(step))} methods, {reps} rounds; {hw}")
    view = compare.load_view(args.scene, resolution=res)
    rows_in = configs(step)
    methods = [compare.parse_method(spec) for _, _, spec in rows_in]
    timings = compare.time_frames(view, methods, reps, progress=say, budget_s=args.budget)
    direct = timings[-1]
    rows = []
    for (basis, seg, _), m, t in zip(rows_in, methods, timings):
        paper = PAPER_DIRECT_MS if basis == "direct" else PAPER_MS[basis][0 if seg == "single" else 1]
        rows.append({"basis": basis, "segments": seg, "method": compare.method_label(m), "width": res[0],
                     "height": res[1], "step": step, "hardware": hw, **t, "ratio": t["kernel_ms"] / direct["kernel_ms"],
                     "frame_ratio": t["frame_ms"] / direct["frame_ms"],
                     "ratio_min": t["kernel_ms_min"] / direct["kernel_ms_min"], "paper_ms": paper,
                     "paper_ratio": paper / PAPER_DIRECT_MS})
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "table1.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
        writer.writeheader()
        for r in rows:
            writer.writerow({k: (f"{r[k]:.6g}" if isinstance(r[k], float) else r[k]) for k in COLUMNS})
    text = markdown(rows, res, rows[0]["reps"], hw)
    if args.eval_costs:
        lanes, steps = (1 << 16, 128) if args.quick else (1 << 20, 256)
        costs = evaluation_costs(lanes, steps, 3, step)
        with open(args.out / "table1_eval.csv", "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(("evaluation", "ns_per_evaluation", "ratio_to_direct", "lanes", "steps", "hardware"))
            for name, ns in costs.items():
                writer.writerow((name, f"{ns:.4g}", f"{ns / costs['direct (f along the ray)']:.4g}", lanes, steps, hw))
        text += ("\nPer-step cost in isolation (one evaluation + sign test in a Dr.Jit loop, degree 6, "
                 f"{lanes} lanes x {steps} steps, median of 3, compile excluded):\n\n"
                 "| Evaluation | ns per evaluation (all lanes, amortised) | ratio to f |\n|---|---|---|\n")
        text += "".join(f"| {name} | {ns:.3f} | {ns / costs['direct (f along the ray)']:.2f} |\n"
                        for name, ns in costs.items())
    (args.out / "table1.md").write_text(text)
    print(text)
    say(f"wrote {args.out / 'table1.csv'} and {args.out / 'table1.md'}")


if __name__ == "__main__":
    main()
