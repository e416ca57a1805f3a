#!/usr/bin/env python3
"""Cost of a ``prb`` gradient pass through an algebraic shape against a marching-cubes mesh of it.

One run renders the same scene (a torus seen from outside, an environment light and a point light,
``prb`` with ``max_depth`` 3) twice per round: with the ``algebraic`` torus (preset ``torus``,
differentiated by its parameter ``R``), and with a ``RES^3`` marching-cubes mesh of it
(:mod:`mitsuba_algebraic.evidence.mesh_peer`, differentiated by its ``vertex_positions``). A pass is
``mi.render`` (primal) plus ``dr.backward`` of an L2 image loss (prb's adjoint pass)
(the mesh's pass includes its acceleration-structure rebuild after the vertex update, which a mesh
optimisation pays too; a third variant differentiates the mesh's BSDF, with no rebuild), evaluated
and synchronised; each variant runs once untimed (kernel compilation), then ``--reps``
round-robin rounds. Reported: median and best wall time per pass, the ratio algebraic / mesh,
and the growth of the process' peak resident memory over each variant's timed passes (prb keeps
no per-bounce AD graph; the root search is not recorded on the AD tape, so repeated passes do
not accumulate memory).

Usage::

    python3 scripts/bench_gradients.py                 # 128x128 pixels, 4 spp, 128^3 mesh
    python3 scripts/bench_gradients.py --res 256 --spp 16
"""
import argparse
import json
import resource
import statistics
import time

import drjit as dr
import mitsuba as mi

mi.set_variant("llvm_ad_rgb")

import mitsuba_algebraic  # noqa: E402,F401  (registers the plugins)
from mitsuba_algebraic.evidence import mesh_peer
from mitsuba_algebraic.surfaces import presets  # noqa: E402

BSDF = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.7, 0.5, 0.3]}}


def scene_with(shape, size, spp):
    return mi.load_dict({
        "type": "scene",
        "integrator": {"type": "prb", "max_depth": 3},
        "sensor": {"type": "perspective", "fov": 40,
                   "to_world": mi.ScalarTransform4f().look_at(origin=[0, -3.2, 2.2], target=[0, 0, 0], up=[0, 0, 1]),
                   "film": {"type": "hdrfilm", "width": size, "height": size},
                   "sampler": {"type": "independent", "sample_count": spp}},
        "env": {"type": "constant", "radiance": {"type": "rgb", "value": 0.5}},
        "light": {"type": "point", "position": [1.5, -2.0, 3.0], "intensity": {"type": "rgb", "value": 8.0}},
        "shape": shape,
    })


def rss_mib():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class Variant:
    """A scene, the key of the differentiated parameter, and a target image."""

    def __init__(self, name, scene, key):
        self.name, self.scene, self.key = name, scene, key
        self.params = mi.traverse(scene)
        self.target = mi.render(scene, seed=99)
        dr.eval(self.target)
        self.times = []
        self.rss_growth = 0.0

    def gradient_pass(self, seed):
        value = self.params[self.key]
        dr.enable_grad(value)
        self.params.update()
        img = mi.render(self.scene, self.params, seed=seed)
        loss = dr.mean(dr.square(img - self.target), axis=None)
        dr.backward(loss)
        grad = dr.grad(value)
        dr.eval(loss, grad)
        dr.sync_thread()
        dr.disable_grad(value)
        return loss, grad


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--res", type=int, default=128, help="image width = height (default 128)")
    ap.add_argument("--spp", type=int, default=4, help="samples per pixel (default 4)")
    ap.add_argument("--mesh", type=int, default=128, help="marching-cubes grid resolution (default 128)")
    ap.add_argument("--reps", type=int, default=5, help="timed rounds (default 5)")
    ap.add_argument("--json", help="write the results to this file")
    args = ap.parse_args()

    peer = mesh_peer.build_mesh(presets.get("torus"), args.mesh)
    _, mesh, _ = mesh_peer.to_mitsuba(peer, bsdf=BSDF)
    variants = [
        Variant("algebraic", scene_with({"type": "algebraic", "surface": "torus", "bsdf": BSDF}, args.res, args.spp),
                "shape.R"),
        Variant(f"mesh {args.mesh}^3", scene_with(mesh, args.res, args.spp), f"{mesh.id()}.vertex_positions"),
        # The same mesh differentiated by its BSDF: no acceleration-structure rebuild in the pass.
        Variant("mesh, bsdf", scene_with(mesh, args.res, args.spp), f"{mesh.id()}.bsdf.reflectance.value"),
    ]
    for v in variants:  # compile
        v.gradient_pass(seed=0)
    for rep in range(args.reps):
        for v in variants:
            before = rss_mib()
            t0 = time.perf_counter()
            v.gradient_pass(seed=rep + 1)
            v.times.append(time.perf_counter() - t0)
            v.rss_growth += rss_mib() - before

    rows = {}
    for v in variants:
        rows[v.name] = dict(median_s=statistics.median(v.times), best_s=min(v.times), peak_rss_growth_mib=v.rss_growth)
        print(f"{v.name:>14}: median {rows[v.name]['median_s']:.3f} s, best {rows[v.name]['best_s']:.3f} s per "
              f"forward+backward pass; peak RSS growth over the timed passes {v.rss_growth:.1f} MiB")
    alg, mesh_row = rows["algebraic"], rows[variants[1].name]
    ratio = alg["median_s"] / mesh_row["median_s"]
    bsdf_ratio = alg["median_s"] / rows["mesh, bsdf"]["median_s"]
    print(f"ratio algebraic / mesh-by-bsdf (median): {bsdf_ratio:.2f}")
    print(f"ratio algebraic / mesh (median): {ratio:.2f}  (best: {alg['best_s'] / mesh_row['best_s']:.2f}); "
          f"{args.res}x{args.res} px, {args.spp} spp, mesh {peer.faces.shape[0]} triangles, "
          f"mesh build {peer.build_seconds:.2f} s (not in the pass)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(dict(args=vars(args), rows=rows, ratio=ratio, bsdf_ratio=bsdf_ratio,
                           triangles=int(peer.faces.shape[0])), f, indent=2)


if __name__ == "__main__":
    main()
