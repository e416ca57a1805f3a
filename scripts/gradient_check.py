#!/usr/bin/env python3
"""AD against central finite differences for the algebraic shape, the numbers of the README.

Runs the views of ``tests/test_gradients.py`` (camera and point light inside the closed surface, so
interior derivatives are the whole derivative): for each case and integrator, the forward- and
reverse-mode derivative of the mean image and the central difference (step
``test_gradients.FD_STEP``) at the same seed, and the relative differences. ``prbvolpath`` supports
reverse mode only; under ``prb`` the forward mode of a to_world scale raises inside Dr.Jit (README,
"Differentiable rendering"), so it is not run.

Usage::

    python3 scripts/gradient_check.py [--json results/gradients/gradient_check.json]
"""
import argparse
import json
import os
import sys

import drjit as dr  # noqa: F401
import mitsuba as mi

mi.set_variant("llvm_ad_rgb")

import mitsuba_algebraic  # noqa: E402,F401

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))
import test_gradients as cases  # noqa: E402

RUNS = [("algebraic_path", case, cases.BOTH) for case in cases.CASES] + \
       [("prb", case, modes) for case, modes in cases.PRB_CASES.items()] + \
       [("prbvolpath", case, ("backward",)) for case in ("sphere_parameter", "torus_r")]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", help="write the rows to this file")
    args = ap.parse_args()
    rows = []
    print(f"{'integrator':>15} {'case':>19} {'forward':>10} {'backward':>10} {'central FD':>10} {'rel. fwd':>9} "
          f"{'rel. bwd':>9}")
    for integrator, case, modes in RUNS:
        shape, origin, target, key, make, x0 = cases.CASES[case]
        scene = cases._inside_scene(shape, origin, target, integrator=integrator)
        forward, backward, fd = cases._gradients(scene, key, make, x0, modes)
        rel_f = None if forward is None else abs(forward - fd) / abs(fd)
        rel_b = abs(backward - fd) / abs(fd)
        rows.append(dict(integrator=integrator, case=case, forward=forward, backward=backward, fd=fd,
                         rel_forward=rel_f, rel_backward=rel_b))
        fmt = lambda v, spec: "—".rjust(len(format(0.0, spec))) if v is None else format(v, spec)  # noqa: E731
        print(f"{integrator:>15} {case:>19} {fmt(forward, '10.6f')} {backward:10.6f} {fd:10.6f} "
              f"{fmt(rel_f, '9.1e')} {rel_b:9.1e}", flush=True)
    if args.json:
        os.makedirs(os.path.dirname(args.json) or ".", exist_ok=True)
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
