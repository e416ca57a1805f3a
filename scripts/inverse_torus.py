#!/usr/bin/env python3
"""Inverse rendering: recover a torus' radii R, r and its translation from images, with ``prb``.

The target is the ``torus`` preset with R = 1, r = 0.4, translated by ``TARGET_T``. Each of the
``VIEWS`` cameras sits inside the tube (looking outward or at the axis), with a point light at it: the
camera sees only the inside of the surface (no silhouettes) and every point it sees is lit (no
shadow boundaries), so ``prb``'s interior derivatives are the whole derivative of the image
(``prb`` does not differentiate visibility; see the README, "Differentiable rendering"). Starting
from R = 0.85, r = 0.33 and no translation, Adam (learning rate 0.01, times 0.99 per iteration)
minimises the L2 difference to the target images
(rendered at higher spp) over the five parameters. Progress is printed per iteration; the loss and
parameter curves go to ``results/inverse/inverse_torus.png`` and the numbers to
``results/inverse/inverse_torus.json``.

Usage::

    python3 scripts/inverse_torus.py                 # 120 iterations, 4 views of 40x40 px, ~3 min on 2 cores
    python3 scripts/inverse_torus.py --iterations 200 --res 64
"""
import argparse
import json
import math
import os
import time

import drjit as dr
import mitsuba as mi

mi.set_variant("llvm_ad_rgb")

import mitsuba_algebraic  # noqa: E402,F401  (registers the plugins)

TARGET = {"R": 1.0, "r": 0.4}
TARGET_T = (0.06, -0.04, 0.03)
START = {"R": 0.85, "r": 0.33}


def _views():
    """(camera position, look-at target) in world space: four cameras on the tube's centre circle, all
    inside the tube of every iterate, two looking outward along the tube (they see the outer wall,
    concave from inside: no ray grazes the inner one) and two looking straight at the axis with a
    narrow field (their rays meet the inner wall, of angular radius asin((R - r) / R) = 37 degrees,
    face on): no occlusion boundary is in view, and both walls are seen."""
    views = []
    for k, tilt in enumerate((0.25, -0.2, -0.25, 0.2)):
        phi = math.pi / 2 * k + 0.3
        radial, tangent = (math.cos(phi), math.sin(phi)), (-math.sin(phi), math.cos(phi))
        position = [radial[0], radial[1], 0.0]
        if k % 2 == 0:
            direction = [0.75 * radial[i] + 0.6 * tangent[i] for i in range(2)] + [tilt]
        else:
            direction = [-radial[0], -radial[1], tilt]
        views.append((position, [p + d for p, d in zip(position, direction)]))
    return views


VIEWS = _views()


def view_scene(origin, target, res, spp):
    return mi.load_dict({
        "type": "scene",
        "integrator": {"type": "prb", "max_depth": 3},
        "sensor": {"type": "perspective", "fov": 40,
                   "to_world": mi.ScalarTransform4f().look_at(origin=origin, target=target, up=[0, 0, 1]),
                   "film": {"type": "hdrfilm", "width": res, "height": res},
                   "sampler": {"type": "independent", "sample_count": spp}},
        "light": {"type": "point", "position": origin, "intensity": {"type": "rgb", "value": 0.5}},
        "torus": {"type": "algebraic", "surface": "torus", "flip_normals": True,
                  "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.8, 0.6, 0.4]}}},
    })


def set_torus(params, R, r, t):
    params["torus.R"] = R
    params["torus.r"] = r
    params["torus.to_world"] = mi.Transform4f().translate(t)
    params.update()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--iterations", type=int, default=120)
    ap.add_argument("--res", type=int, default=40, help="image width = height per view (default 40)")
    ap.add_argument("--spp", type=int, default=4, help="samples per pixel per iteration (default 4)")
    ap.add_argument("--lr", type=float, default=0.01, help="Adam learning rate (default 0.01)")
    ap.add_argument("--decay", type=float, default=0.99, help="learning-rate factor per iteration (default 0.99)")
    ap.add_argument("--out", default="results/inverse", help="output folder (default results/inverse)")
    args = ap.parse_args()

    scenes = [view_scene(o, t, args.res, args.spp) for o, t in VIEWS]
    params = [mi.traverse(s) for s in scenes]
    targets = []
    for scene, p in zip(scenes, params):
        set_torus(p, TARGET["R"], TARGET["r"], mi.Vector3f(TARGET_T))
        targets.append(mi.render(scene, seed=1234, spp=8 * args.spp))
    dr.eval(targets)

    opt = mi.ad.Adam(lr=args.lr)
    opt["R"] = mi.Float(START["R"])
    opt["r"] = mi.Float(START["r"])
    opt["t"] = mi.Vector3f(0.0, 0.0, 0.0)
    history = []
    t_start = time.perf_counter()
    for it in range(args.iterations):
        loss_total = 0.0
        for view, (scene, p, target) in enumerate(zip(scenes, params, targets)):
            set_torus(p, opt["R"], opt["r"], opt["t"])
            img = mi.render(scene, p, seed=it * len(scenes) + view)
            loss = dr.mean(dr.square(img - target), axis=None) / len(scenes)
            dr.backward(loss)
            loss_total += loss.array[0]
        opt.step()
        opt.set_learning_rate(args.lr * args.decay ** (it + 1))
        # Keep the iterate a ring torus whose tube holds the cameras.
        opt["r"] = dr.clip(opt["r"], 0.2, 0.6)
        opt["R"] = dr.clip(opt["R"], opt["r"] + 0.1, 1.5)
        row = dict(iteration=it, loss=loss_total, R=opt["R"][0], r=opt["r"][0],
                   t=[opt["t"][i][0] for i in range(3)], seconds=time.perf_counter() - t_start)
        history.append(row)
        print(f"iter {it:3d}  loss {loss_total:.3e}  R {row['R']:.4f}  r {row['r']:.4f}  "
              f"t ({row['t'][0]:+.4f}, {row['t'][1]:+.4f}, {row['t'][2]:+.4f})  {row['seconds']:.1f} s", flush=True)

    final = history[-1]
    errors = dict(R=abs(final["R"] - TARGET["R"]), r=abs(final["r"] - TARGET["r"]),
                  t=max(abs(a - b) for a, b in zip(final["t"], TARGET_T)))
    print(f"final errors: |dR| {errors['R']:.4f}, |dr| {errors['r']:.4f}, max |dt| {errors['t']:.4f}; "
          f"{final['seconds']:.1f} s for {args.iterations} iterations")
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "inverse_torus.json"), "w") as f:
        json.dump(dict(args=vars(args), target=dict(TARGET, t=TARGET_T), start=dict(START, t=[0, 0, 0]),
                       history=history, final_errors=errors), f, indent=1)
    plot(history, os.path.join(args.out, "inverse_torus.png"))


def plot(history, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    its = [h["iteration"] for h in history]
    fig, (ax_loss, ax_radii, ax_t) = plt.subplots(1, 3, figsize=(13, 3.6))
    ax_loss.semilogy(its, [h["loss"] for h in history])
    ax_loss.set(title=f"L2 image loss ({len(VIEWS)} views)", xlabel="iteration")
    for key, colour in (("R", "C0"), ("r", "C1")):
        ax_radii.plot(its, [h[key] for h in history], colour, label=key)
        ax_radii.axhline(TARGET[key], color=colour, ls="--", lw=0.8)
    ax_radii.set(title="radii (dashed: target)", xlabel="iteration")
    ax_radii.legend()
    for i, name in enumerate("xyz"):
        ax_t.plot(its, [h["t"][i] for h in history], f"C{i + 2}", label=f"t{name}")
        ax_t.axhline(TARGET_T[i], color=f"C{i + 2}", ls="--", lw=0.8)
    ax_t.set(title="translation (dashed: target)", xlabel="iteration")
    ax_t.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
