"""``mitsuba-algebraic compare``: the command line of :mod:`mitsuba_algebraic.evidence.compare` (arguments,
output checks before loading, the printed summary); the comparison itself is in that module."""
import argparse
import sys
import time
from pathlib import Path

from .. import settings
from ..evidence import compare
from ..intersect import methods as method_options
from . import arguments


def _method_arg(text):
    try:
        compare.parse_method(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from error
    return text


def _reps_arg(text):
    if not text.isdigit():
        raise argparse.ArgumentTypeError(f"invalid --reps {text!r}: expected an integer >= 0 (0: no timing)")
    return int(text)


def add_compare_command(subparsers):
    """Declare ``mitsuba-algebraic compare`` on ``subparsers`` (see :mod:`mitsuba_algebraic.cli`)."""
    p = subparsers.add_parser(
        "compare", help="compare intersection methods on a scene's view against the float64 reference",
        description="Intersect the primary rays of a scene's first sensor with its algebraic shapes by each "
                    "method, shade them identically and compare with the float64 reference: SSIM, depth error "
                    "and hit/miss disagreement maps, timings. Writes OUTDIR/compare.png and OUTDIR/compare.csv. "
                    "Method spec: HEAD[/SEGMENTS][/KEY=VALUE...], HEAD a basis in "
                    f"{', '.join(method_options.basis_choices())} (the paper's march) or "
                    f"{', '.join(method_options.root_finders())}, KEY in {', '.join(method_options.SPEC_KEYS)}; "
                    "e.g. isolate, chebyshev/uniform, monomial/single, direct, bernstein/single/step=0.01.")
    p.add_argument("scene", type=arguments.existing_file, metavar="SCENE.xml", help="Mitsuba 3 XML scene file")
    p.add_argument("--methods", nargs="+", type=_method_arg, required=True, metavar="SPEC",
                   help="method specs to compare, e.g. chebyshev/uniform monomial/single direct")
    p.add_argument("--reference", action="store_true",
                   help="also compare every method with the direct march of f (the paper's baseline), "
                        "besides the float64 reference")
    p.add_argument("-o", "--output", type=Path, default=Path("compare"), metavar="OUTDIR",
                   help="output folder, created if missing; compare.png and compare.csv in it are replaced "
                        "(default: ./compare). Checked before anything is loaded")
    p.add_argument("--res", type=arguments.parse_resolution, default=None, metavar="WxH",
                   help="film resolution override, e.g. 320x240 (default: the scene's film)")
    p.add_argument("-D", dest="defines", type=arguments.parse_define, action="append", default=[], metavar="key=value",
                   help="set a scene parameter $key (repeatable)")
    p.add_argument("--reps", type=_reps_arg, default=settings.COMPARE_TIMING_REPS, metavar="N",
                   help=f"timed repetitions per method after a compiling run (default "
                        f"{settings.COMPARE_TIMING_REPS}; 0: no timing)")
    p.add_argument("--variant", type=arguments.parse_variant, default=settings.CLI_DEFAULT_VARIANT, metavar="V",
                   help=f"Mitsuba variant (default: {settings.CLI_DEFAULT_VARIANT})")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    p.set_defaults(run=run_compare)
    return p


def run_compare(args):
    """Run ``mitsuba-algebraic compare`` (see :func:`add_compare_command`); returns the exit status."""
    # before loading or rendering: the folder, then the files in it (e.g. a directory named compare.csv)
    problems = [arguments.writable_problem(args.output, "folder")] + [arguments.writable_problem(args.output / name)
                                                                for name in compare.OUTPUT_FILES]
    problem = next((p for p in problems if p), None)
    if problem is not None:
        print(f"mitsuba-algebraic compare: error: -o {args.output}: {problem}", file=sys.stderr)
        return 2
    if not arguments.use_variant(args.variant, "compare"):
        return 2
    start = time.perf_counter()

    def say(message):
        print(f"[compare {time.perf_counter() - start:6.1f} s] {message}", file=sys.stderr, flush=True)

    try:
        result, png, csv_path = compare.run(args.scene, args.methods, args.output, direct=args.reference,
                                    defines=args.defines, resolution=args.res, reps=args.reps,
                                    progress=None if args.quiet else say)
    except (RuntimeError, ValueError, TypeError) as error:
        print(f"mitsuba-algebraic compare: error: {args.scene}: {arguments.shorten(error)}", file=sys.stderr)
        return 1
    for row in result.rows:
        line = (f"{row['method']}: SSIM {row['ssim']:.5f}, depth RMSE {row['depth_rmse']:.2e}, false miss "
                f"{row['false_miss_pct']:.3f} %, false hit {row['false_hit_pct']:.3f} %")
        if "ssim_vs_direct" in row:
            line += f", SSIM vs direct {row['ssim_vs_direct']:.5f}"
        if "kernel_ms" in row:
            line += f", {row['kernel_ms']:.1f} ms kernel / {row['frame_ms']:.1f} ms frame"
        print(line)
    print(f"Compared {len(result.rows)} methods on {args.scene} ({result.reference['hit'].shape[1]}x"
          f"{result.reference['hit'].shape[0]}) -> {png}, {csv_path}")
    return 0
