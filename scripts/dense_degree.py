"""Accuracy of every intersection method on dense polynomials (x + y + z)^N - 1, by degree.

The zero set is the plane pair x + y + z = +-1 (N even) or the plane x + y + z = 1 (N odd), so the
first hit along a ray is known in closed form. 4096 random rays (from a sphere of radius 6 toward
random points of the box [-2, 2]^3, float32) are intersected by each method on ``llvm_ad_rgb``;
"wrong" counts rays whose hit/miss disagrees with the closed form or whose |dt| > 1e-2
(settings.COMPARE_WRONG_SHEET). Usage: ``python scripts/dense_degree.py [--box B] [N ...]`` (box
[-B, B]^3, default 2; degrees may exceed settings.MAX_DEGREE, which is raised for the run);
writes results/dense_degree_B.csv.
"""
import csv
import pathlib
import sys

import mitsuba as mi
import numpy as np

mi.set_variant("llvm_ad_rgb")

from mitsuba_algebraic import intersect, settings
from mitsuba_algebraic.intersect import methods, segments
from mitsuba_algebraic.surfaces.polynomial import Surface

METHODS = {
    "chebyshev/uniform": methods.March(),
    "bernstein/uniform": methods.March(basis="bernstein"),
    "direct": methods.Direct(),
    "bernstein/adaptive/isolate": methods.Isolate(),
}


def rays(n, half, seed=1):
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(n, 3))
    o = 6.0 * u / np.linalg.norm(u, axis=1, keepdims=True)
    d = rng.uniform(-half, half, size=(n, 3)) - o
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return o.astype(np.float32).astype(np.float64), d.astype(np.float32).astype(np.float64)


def closed_form(o, d, degree, lo, hi):
    t_near, t_far, valid = segments.clip_ray(mi.Vector3f(*o.T), mi.Vector3f(*d.T), np.inf, lo, hi)
    t_near, t_far, valid = np.array(t_near), np.array(t_far), np.array(valid)
    s0, sd = o.sum(axis=1), d.sum(axis=1)
    best = np.full(len(o), np.inf)
    for level in ((1.0, -1.0) if degree % 2 == 0 else (1.0,)):
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (level - s0) / sd
        ok = valid & (t >= t_near) & (t <= t_far)
        best = np.where(ok & (t < best), t, best)
    return best


def main(degrees, half):
    # Measure beyond the accepted limit too: this script is what settings.MAX_DEGREE is chosen from.
    settings.MAX_DEGREE = max(settings.MAX_DEGREE, *degrees)
    lo, hi = (-half,) * 3, (half,) * 3
    o, d = rays(4096, half)
    rows = []
    for degree in degrees:
        surface = Surface.from_equation(f"(x + y + z)^{degree} - 1")
        ref = closed_form(o, d, degree, lo, hi)
        for name, method in METHODS.items():
            t, hit = intersect.intersect(surface, method, mi.Vector3f(*o.T), mi.Vector3f(*d.T), np.inf, lo, hi)
            t, hit = np.array(t, dtype=np.float64), np.array(hit)
            ref_hit = np.isfinite(ref)
            with np.errstate(invalid="ignore"):
                far = np.abs(t - ref) > settings.COMPARE_WRONG_SHEET
            wrong = (hit != ref_hit) | (hit & ref_hit & far)
            rows.append(dict(box=half, degree=degree, method=name, wrong_percent=100.0 * wrong.mean(),
                             false_miss_percent=100.0 * (ref_hit & ~hit).mean(),
                             false_hit_percent=100.0 * (hit & ~ref_hit).mean()))
            print(degree, name, f"wrong {rows[-1]['wrong_percent']:.3f} %", flush=True)
    out = pathlib.Path(__file__).resolve().parent.parent / "results" / f"dense_degree_{half:g}.csv"
    out.parent.mkdir(exist_ok=True)
    with open(out, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


if __name__ == "__main__":
    args = sys.argv[1:]
    half = 2.0
    if args[:1] == ["--box"]:
        half, args = float(args[1]), args[2:]
    main([int(a) for a in args] or [2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24], half)
