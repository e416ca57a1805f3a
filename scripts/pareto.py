"""Speed vs accuracy: every intersection method, and a marching-cubes mesh, against the float64 reference.

For each surface (a fixed view of it) this renders the primary-ray first hits of every method
the engine accepts -- for every option type of ``mitsuba_algebraic.intersect.methods`` (the paper's march
with a fitted basis, the direct march, the certified isolator, and any registered one) its bases x
its segmenting schemes (``methods.option_types()`` and each type's ``accepted_bases()`` /
``accepted_segments()``), with march steps {0.005, 0.01, 0.02, 0.05} where it marches --
and measures

- time per frame: ``intersect.intersect`` on all pixel rays plus ``dr.eval`` / ``dr.sync_thread``
  (trace + launch + wait), median of ``--reps`` rounds after one warm-up run per method; a round
  runs every method and mesh once, so load changes on a shared machine hit all alike (kernel
  compilation excluded; the warm-up's excess over the median is reported as ``compile_ms``),
- error vs ``reference.reference_images`` (numpy float64): 1-SSIM of the shaded image (the same
  ``reference.shade`` for all, normals = float64 gradient at each method's hit point), depth RMSE
  and median |Δt| on pixels both hit, and the hit/miss mismatch rate.

The mesh peer (``mitsuba_algebraic.evidence.mesh_peer``) is the alternative a Mitsuba user has today:
marching cubes at several grid resolutions, loaded as an ``mi.Mesh`` and traced by
``scene.ray_intersect_preliminary`` (Embree on the LLVM variants); its per-frame time is the
first-hit pass, and its build time (grid sampling + marching cubes + scene/BVH build) and memory are
reported separately (hollow marker at build + one frame). Its shading uses the interpolated
marching-cubes vertex normals, as a mesh render would.

Writes ``results/pareto/pareto.csv``, one chart per surface (``pareto_<surface>.png``: log-log time vs
1-SSIM, vs depth RMSE and vs hit/miss mismatch, Pareto front highlighted) and ``pareto_summary.png``
(per method: time relative to the direct march at step 0.005 vs 1-SSIM, both geometric means over
the surfaces; ``pareto_summary.csv`` adds the worst 1-SSIM and on which surface).

Usage::

    python scripts/pareto.py --quick        # a few minutes on 2 cores
    python scripts/pareto.py                # default sweep, 640x360 (~10 min on 2 cores)
    python scripts/pareto.py --full         # 1280x720 and the 512^3 mesh (~40 min)
"""
import argparse
import csv
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

STEPS = (0.005, 0.01, 0.02, 0.05)
QUICK_STEPS = (0.005, 0.05)
#: Floors for the log axes (an exact match has 1-SSIM ~ 1e-11 or depth error 0).
SSIM_FLOOR = 1e-8
DEPTH_FLOOR = 1e-8
MISMATCH_FLOOR = 1e-3
COLUMNS = ("surface", "degree", "kind", "label", "spec", "basis", "segments", "root_finder", "step", "mesh_resolution",
           "width", "height", "frame_ms", "compile_ms", "build_s", "scene_s", "mesh_mb", "peak_rss_mb",
           "one_minus_ssim", "depth_rmse", "median_abs_dt", "mismatch_pct", "false_miss_pct", "false_hit_pct",
           "front_ssim", "front_depth", "front_mismatch", "hardware")


def surfaces():
    """The benchmark surfaces: ``(key, description, surface, eye, target, fov)``."""
    from mitsuba_algebraic.surfaces import presets

    barth = presets.get("barth_sextic")
    kummer = presets.get("kummer_quartic")
    return [
        ("barth_sextic", "Barth sextic close-up (deg 6, nodes, thin parts)", barth, (0.0, -3.2, 0.6), (0.0, 0.0, 0.3),
         20.0),
        ("clebsch_cubic", "Clebsch cubic (deg 3, smooth)", presets.get("clebsch_cubic"), (3.0, -4.0, 2.5),
         (0.0, 0.0, 0.0), 40.0),
        ("kummer_far", "Kummer quartic moved to (50, 0, 0) (deg 4, 16 nodes)", kummer.translated((50.0, 0.0, 0.0),
         "kummer_far"), (56.0, -8.0, 5.0), (50.0, 0.0, 0.0), 40.0),
        ("chmutov8", "Chmutov octic (deg 8, thin walls)", presets.get("chmutov", degree=8), (2.2, -3.0, 1.8),
         (0.0, 0.0, 0.0), 40.0),
        ("barth_decic", "Barth decic (deg 10, 300 nodes, thin spikes)", presets.get("barth_decic"), (2.5, -5.0, 2.0),
         (0.0, 0.0, 0.0), 40.0),
        ("sarti_dodecic", "Sarti dodecic (deg 12, 600 nodes)", presets.get("sarti_dodecic"), (3.0, -7.0, 3.0),
         (0.0, 0.0, 0.0), 40.0),
    ]


def view_rays(eye, target, fov, width, height):
    """Pixel-centre rays of a perspective camera (z up), float32-rounded, as float64 numpy."""
    import mitsuba as mi

    from mitsuba_algebraic.evidence import rays, reference

    sensor = mi.load_dict({"type": "perspective", "fov": fov,
                           "to_world": mi.ScalarTransform4f().look_at(origin=eye, target=target, up=(0, 0, 1)),
                           "film": {"type": "hdrfilm", "width": width, "height": height}})
    o, d = reference.camera_rays(sensor)
    return rays.float32_rounded(o), rays.float32_rounded(d)


def methods(steps):
    """Every option type's combinations of names (``mitsuba_algebraic.intersect.methods``' listings, data-driven):
    its bases x its segmenting schemes, x ``steps`` where it marches."""
    from mitsuba_algebraic.intersect import methods as options

    out = []
    for cls in options.option_types():
        names = cls.parameter_names()
        for basis in cls.accepted_bases():
            for seg in cls.accepted_segments() or (None,):
                for step in steps if "step" in names else (None,):
                    kwargs = {"root_finder": cls.root_finder, "basis": basis, "segments": seg, "step": step}
                    out.append(options.method_from(**{k: v for k, v in kwargs.items() if v is not None}))
    return out


def label(method):
    """Short method label, e.g. ``chebyshev/uniform h=0.005`` or ``bernstein/adaptive/isolate``."""
    if method.basis == "direct":
        return f"direct h={method.step:g}"
    if method.root_finder == "march":
        return f"{method.basis}/{method.segments} h={method.step:g}"
    return f"{method.basis}/{method.segments}/{method.root_finder}"


def errors(ref, o, d, t, hit, normals, shape):
    """Error figures of one image against the reference images."""
    from skimage.metrics import structural_similarity

    from mitsuba_algebraic.evidence import reference

    ref_hit, ref_t = ref["hit"].ravel(), ref["depth"].ravel()
    shaded = reference.shade(normals, hit, d).reshape(shape)
    both = hit & ref_hit
    dt = np.abs(t[both] - ref_t[both])
    n = ref_hit.size
    return {
        "one_minus_ssim": 1.0 - structural_similarity(ref["shaded"], shaded, data_range=1.0),
        "depth_rmse": float(np.sqrt(np.mean(dt ** 2))) if dt.size else float("nan"),
        "median_abs_dt": float(np.median(dt)) if dt.size else float("nan"),
        "mismatch_pct": 100.0 * np.mean(hit != ref_hit),
        "false_miss_pct": 100.0 * np.sum(ref_hit & ~hit) / n,
        "false_hit_pct": 100.0 * np.sum(hit & ~ref_hit) / n,
    }


def engine_frame(surface, method, rays):
    """A callable running one first-hit frame of ``method`` (trace + launch + wait) -> (t, hit)."""
    import drjit as dr
    import mitsuba as mi

    from mitsuba_algebraic import intersect

    oo, dd = rays
    lo, hi = surface.bbox

    def frame():
        t, hit = intersect.intersect(surface, method, oo, dd, mi.Float(math.inf), tuple(lo), tuple(hi))
        dr.eval(t, hit)
        dr.sync_thread()
        return t, hit

    return frame


def mesh_frame(surface, resolution, rays):
    """Build and load the marching-cubes mesh peer; (frame callable, build figures, t, hit, normals)."""
    import drjit as dr
    import mitsuba as mi

    from mitsuba_algebraic.evidence import mesh_peer

    peer = mesh_peer.build_mesh(surface, resolution)
    scene, _, scene_s = mesh_peer.to_mitsuba(peer)
    ray = mi.Ray3f(rays[0], rays[1])

    def frame():
        out = mesh_peer.trace(scene, ray)
        dr.sync_thread()
        return out

    t, hit, n = mesh_peer.intersect_mesh(scene, rays[0], rays[1], normals=True)
    figures = {"build_s": peer.build_seconds + scene_s, "scene_s": scene_s, "mesh_mb": peer.mesh_bytes / 2 ** 20,
               "peak_rss_mb": peer.peak_rss_delta / 2 ** 20}
    return frame, figures, t, hit, n


def pareto_front(x, y):
    """Mask of the points not dominated by another (smaller x and y both, one strictly)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    front = np.zeros(x.size, dtype=bool)
    for i in range(x.size):
        if not (np.isfinite(x[i]) and np.isfinite(y[i])):
            continue
        dominated = (x <= x[i]) & (y <= y[i]) & ((x < x[i]) | (y < y[i]))
        front[i] = not dominated.any()
    return front


def _colour(row):
    palette = {"monomial": "tab:blue", "bernstein": "tab:orange", "lagrange": "tab:green", "chebyshev": "tab:red",
               "direct": "black", "mesh": "tab:purple"}
    return palette.get(row["basis"], "tab:gray")


def _marker(row):
    if row["kind"] == "mesh":
        return "s"
    if row["root_finder"] != "march":
        return "*"
    return {"single": "o", "uniform": "^"}.get(row["segments"], "D")


def _legend_handles(plt, mesh_label):
    """Legend entries for the marker shapes (segments / root finder) and colours (basis, mesh)."""
    return [plt.Line2D([], [], ls="", marker=m, c=c, label=lab) for lab, m, c in (
        ("single segment", "o", "gray"), ("uniform segments", "^", "gray"), ("other segments", "D", "gray"),
        ("other root finder", "*", "gray"), (mesh_label, "s", "tab:purple"), ("monomial", "o", "tab:blue"),
        ("bernstein", "o", "tab:orange"), ("lagrange", "o", "tab:green"), ("chebyshev", "o", "tab:red"),
        ("direct march", "o", "black"))]


def plot_surface(rows, title, path, hardware):
    """Log-log chart: frame time vs 1-SSIM and vs depth RMSE, Pareto front joined and labelled."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(21, 6.5))
    for ax, key, floor, name, front_key in ((axes[0], "one_minus_ssim", SSIM_FLOOR, "1 - SSIM (shaded)", "front_ssim"),
                                            (axes[1], "depth_rmse", DEPTH_FLOOR, "depth RMSE (pixels both hit)",
                                             "front_depth"),
                                            (axes[2], "mismatch_pct", MISMATCH_FLOOR,
                                             "hit/miss mismatch (% of pixels)", "front_mismatch")):
        for r in rows:
            y = max(r[key], floor)
            size = 30 + 600 * min(r["step"], 0.05) if r["kind"] == "algebraic" and r["root_finder"] == "march" else 60
            ax.scatter(r["frame_ms"], y, c=_colour(r), marker=_marker(r), s=size, alpha=0.75,
                       edgecolors="k" if r[front_key] else "none", linewidths=1.2, zorder=3)
            if r["kind"] == "mesh":
                build_ms = 1e3 * r["build_s"] + r["frame_ms"]
                ax.scatter(build_ms, y, facecolors="none", edgecolors="tab:purple", marker="s", s=60, zorder=3)
                ax.plot([r["frame_ms"], build_ms], [y, y], ":", c="tab:purple", lw=0.8)
                ax.annotate(f"mesh {r['mesh_resolution']}³ ({r['mesh_mb']:.2g} MB, build {r['build_s']:.2g} s)",
                            (build_ms, y), fontsize=7, color="tab:purple", xytext=(4, 2), textcoords="offset points")
        front = sorted((r for r in rows if r[front_key]), key=lambda r: r["frame_ms"])
        ax.step([r["frame_ms"] for r in front], [max(r[key], floor) for r in front], where="post", c="k", lw=1,
                alpha=0.6, zorder=2)
        last = None
        for r in front:
            point = (r["frame_ms"], max(r[key], floor))
            # skip labels of near-ties (within 25 % in both axes of the last labelled point)
            if last is not None and all(0.8 < a / b < 1.25 for a, b in zip(point, last)):
                continue
            ax.annotate(r["label"], point, fontsize=7, xytext=(4, -9), textcoords="offset points")
            last = point
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("time per frame, first-hit primary rays (ms)")
        ax.set_ylabel(f"{name} (floor {floor:g})")
        ax.grid(True, which="both", alpha=0.3)
    handles = _legend_handles(plt, "mesh (frame)")
    handles.append(plt.Line2D([], [], ls="", marker="s", mfc="none", c="tab:purple", label="mesh build + 1 frame"))
    axes[2].legend(handles=handles, fontsize=7, loc="best")
    fig.suptitle(f"{title} -- marker size ~ march step; black edge: Pareto front\n{hardware}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def summary(rows):
    """Per label over all surfaces: geometric means of the time ratio to ``direct h=0.005`` and of
    1-SSIM (floored at ``SSIM_FLOOR``), and the worst 1-SSIM; Pareto front on the two means."""
    keys = sorted({r["surface"] for r in rows})
    base = {r["surface"]: r["frame_ms"] for r in rows if r["label"] == "direct h=0.005"}
    out = []
    for lab in dict.fromkeys(r["label"] for r in rows):
        mine = {r["surface"]: r for r in rows if r["label"] == lab}
        if set(mine) != set(keys) or not set(keys) <= set(base):
            continue
        first = next(iter(mine.values()))
        out.append({"label": lab, "kind": first["kind"], "basis": first["basis"], "segments": first["segments"],
                    "root_finder": first["root_finder"], "step": first["step"],
                    "time_ratio": _gmean([mine[k]["frame_ms"] / base[k] for k in keys]),
                    "gmean_one_minus_ssim": _gmean([max(mine[k]["one_minus_ssim"], SSIM_FLOOR) for k in keys]),
                    "worst_one_minus_ssim": max(mine[k]["one_minus_ssim"] for k in keys),
                    "worst_surface": max(keys, key=lambda k: mine[k]["one_minus_ssim"])})
    front = pareto_front([r["time_ratio"] for r in out], [r["gmean_one_minus_ssim"] for r in out])
    for r, f in zip(out, front):
        r["front"] = bool(f)
    return out


def _gmean(values):
    return math.exp(float(np.mean(np.log(values))))


def plot_summary(srows, path, hardware, nsurf):
    """Log-log summary chart over all surfaces (see :func:`summary`)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(11, 7))
    for r in srows:
        y = r["gmean_one_minus_ssim"]
        ax.scatter(r["time_ratio"], y, c=_colour(r), marker=_marker(r), s=80, alpha=0.8,
                   edgecolors="k" if r["front"] else "none", zorder=3)
        if r["front"] or r["kind"] == "mesh":
            ax.annotate(r["label"], (r["time_ratio"], y), fontsize=7, xytext=(4, 3), textcoords="offset points")
    front = sorted((r for r in srows if r["front"]), key=lambda r: r["time_ratio"])
    ax.step([r["time_ratio"] for r in front], [r["gmean_one_minus_ssim"] for r in front], where="post", c="k", lw=1,
            alpha=0.6)
    ax.axvline(1.0, c="k", ls=":", lw=0.8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("time per frame / direct march h=0.005 (geometric mean over surfaces; mesh: render only)")
    ax.set_ylabel(f"1 - SSIM, geometric mean over the {nsurf} surfaces (each floored at {SSIM_FLOOR:g})")
    ax.grid(True, which="both", alpha=0.3)
    handles = _legend_handles(plt, "mesh")
    ax.legend(handles=handles, fontsize=7, loc="best")
    ax.set_title(f"All surfaces: speed vs accuracy (black edge: Pareto front)\n{hardware}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cpu_name():
    """The CPU model (Linux /proc/cpuinfo), else the platform's machine name."""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _fmt(v):
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, float):
        return f"{v:.6g}"
    return v


def sweep_surface(entry, method_list, resolutions, width, height, reps, hardware):
    """All methods and meshes on one surface's view: the rows (with Pareto flags) of that surface."""
    from mitsuba_algebraic.evidence import rays as ray_batches
    from mitsuba_algebraic.evidence import reference, timing
    from mitsuba_algebraic.evidence.compare import method_label

    key, title, surface, eye, target, fov = entry
    o, d = view_rays(eye, target, fov, width, height)
    t0 = time.perf_counter()
    ref = reference.reference_images(surface, o, d, (height, width))
    print(f"[pareto] {key}: reference {ref['hit'].mean():.0%} hits in {time.perf_counter() - t0:.1f} s",
          file=sys.stderr, flush=True)
    rays = ray_batches.to_rays(o, d)
    base = {"surface": key, "degree": surface.degree, "width": width, "height": height, "build_s": float("nan"),
            "scene_s": float("nan"), "mesh_mb": float("nan"), "peak_rss_mb": float("nan"), "mesh_resolution": "",
            "hardware": hardware}
    rows, frames = [], []
    for i, method in enumerate(method_list, 1):
        frame = engine_frame(surface, method, rays)
        t0 = time.perf_counter()
        t, hit = frame()  # compiles the kernel (or loads it from Dr.Jit's cache)
        first = time.perf_counter() - t0
        t, hit = np.array(t, dtype=np.float64), np.array(hit, dtype=bool)
        normals = reference.reference_normals(surface, o + np.where(hit, t, 0.0)[:, None] * d)
        params = method.parameters()
        row = dict(base, kind="algebraic", label=label(method), spec=method_label(method), basis=method.basis,
                   segments=params.get("segments", "-"), root_finder=method.root_finder,
                   step=params.get("step", float("nan")), first_ms=1e3 * first)
        row.update(errors(ref, o, d, t, hit, normals, (height, width)))
        rows.append(row)
        frames.append(frame)
        print(f"[pareto]   {i}/{len(method_list)} {row['label']}: 1-SSIM {row['one_minus_ssim']:.2e}, "
              f"mismatch {row['mismatch_pct']:.2f} %, first run {row['first_ms']:.0f} ms", file=sys.stderr, flush=True)
    for res in resolutions:
        t0 = time.perf_counter()
        frame, figures, t, hit, n = mesh_frame(surface, res, rays)
        t1 = time.perf_counter()
        frame()
        row = dict(base, kind="mesh", label=f"mesh {res}^3", spec=f"mesh/{res}", basis="mesh", segments="",
                   root_finder="", step=float("nan"), mesh_resolution=res, first_ms=1e3 * (time.perf_counter() - t1))
        row.update(figures)
        row.update(errors(ref, o, d, t, hit, n, (height, width)))
        rows.append(row)
        frames.append(frame)
        print(f"[pareto]   mesh {res}^3: build {row['build_s']:.1f} s, {row['mesh_mb']:.0f} MB, 1-SSIM "
              f"{row['one_minus_ssim']:.2e} ({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
    print(f"[pareto]   timing {len(frames)} frames x {reps} rounds", file=sys.stderr, flush=True)
    # Every frame already ran once above (its first_ms): no warm-up round.
    for row, timed in zip(rows, timing.round_robin(frames, reps, warmup=False)):
        row["frame_ms"] = 1e3 * timed.median_s
        row["compile_ms"] = max(row["first_ms"] - row["frame_ms"], 0.0)
    mark_fronts(rows)
    return rows


def mark_fronts(rows):
    """Set the ``front_*`` flags of one surface's rows (time vs each error measure)."""
    for key, front_key in (("one_minus_ssim", "front_ssim"), ("depth_rmse", "front_depth"),
                           ("mismatch_pct", "front_mismatch")):
        front = pareto_front([r["frame_ms"] for r in rows], [r[key] for r in rows])
        for r, f in zip(rows, front):
            r[front_key] = bool(f)


def write_outputs(rows, out, titles):
    """Charts, CSVs and the markdown summary from all rows."""
    keys = list(dict.fromkeys(r["surface"] for r in rows))
    hardware = rows[0]["hardware"] if rows else ""
    for key in keys:
        plot_surface([r for r in rows if r["surface"] == key], titles.get(key, key), out / f"pareto_{key}.png",
                     hardware)
    srows = summary(rows)
    if srows:
        plot_summary(srows, out / "pareto_summary.png", hardware, len(keys))
        with open(out / "pareto_summary.csv", "w", newline="") as fh:
            cols = ("label", "kind", "time_ratio", "gmean_one_minus_ssim", "worst_one_minus_ssim", "worst_surface",
                    "front")
            writer = csv.DictWriter(fh, fieldnames=cols)
            writer.writeheader()
            for r in srows:
                writer.writerow({k: _fmt(r[k]) for k in cols})
    print_markdown(rows, srows)


def read_rows(path):
    """Rows of a ``pareto.csv`` with numbers and flags converted back."""
    text = {"surface", "kind", "label", "spec", "basis", "segments", "root_finder", "hardware"}
    rows = []
    with open(path, newline="") as fh:
        for raw in csv.DictReader(fh):
            row = {}
            for k, v in raw.items():
                if k in text:
                    row[k] = v
                elif k.startswith("front_"):
                    row[k] = v == "1"
                elif k == "mesh_resolution":
                    row[k] = int(v) if v else ""
                else:
                    row[k] = float(v)
            rows.append(row)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="96x54 view, steps 0.005/0.05, meshes 32/64, 3 reps")
    ap.add_argument("--full", action="store_true", help="1280x720 view and meshes up to 512^3 (~40 min)")
    ap.add_argument("--width", type=int, default=None)
    ap.add_argument("--height", type=int, default=None)
    ap.add_argument("--reps", type=int, default=None, help="timed rounds (median; default 5, quick 3)")
    ap.add_argument("--mesh", type=int, nargs="*", default=None, help="mesh resolutions (samples per axis)")
    ap.add_argument("--surfaces", nargs="*", default=None, help="subset of surface keys")
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--replot", action="store_true", help="only redraw the charts from OUT/pareto.csv")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "pareto")
    args = ap.parse_args(argv)

    import drjit as dr
    import mitsuba as mi
    mi.set_variant(args.variant)

    todo = surfaces()
    titles = {entry[0]: entry[1] for entry in todo}
    if args.replot:
        write_outputs(read_rows(args.out / "pareto.csv"), args.out, titles)
        return
    width, height = (96, 54) if args.quick else (1280, 720) if args.full else (640, 360)
    width, height = args.width or width, args.height or height
    reps = args.reps or (3 if args.quick else 5)
    resolutions = args.mesh if args.mesh is not None else (
        (32, 64) if args.quick else (64, 128, 256, 512) if args.full else (64, 128, 256))
    if args.surfaces:
        unknown = set(args.surfaces) - set(titles)
        if unknown:
            ap.error(f"unknown surface(s) {sorted(unknown)}; accepted: {', '.join(titles)}")
        todo = [s for s in todo if s[0] in args.surfaces]
    method_list = methods(QUICK_STEPS if args.quick else STEPS)
    hardware = f"{cpu_name()}, {mi.variant()}, {dr.thread_count()} threads, {width}x{height} rays, median of {reps}"
    args.out.mkdir(parents=True, exist_ok=True)
    print(f"[pareto] {len(todo)} surfaces x ({len(method_list)} methods + {len(resolutions)} meshes), {hardware}",
          file=sys.stderr, flush=True)
    rows = []
    t_start = time.perf_counter()
    for i, entry in enumerate(todo, 1):
        print(f"[pareto] surface {i}/{len(todo)}", file=sys.stderr, flush=True)
        srows = sweep_surface(entry, method_list, resolutions, width, height, reps, hardware)
        rows.extend(srows)
        print(f"[pareto] {entry[0]}: front (1-SSIM) = {', '.join(r['label'] for r in srows if r['front_ssim'])} "
              f"[{time.perf_counter() - t_start:.0f} s so far]", file=sys.stderr, flush=True)
    with open(args.out / "pareto.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS)
        writer.writeheader()
        for r in rows:
            writer.writerow({k: _fmt(r[k]) for k in COLUMNS})
    write_outputs(rows, args.out, titles)
    print(f"[pareto] wrote {args.out} in {time.perf_counter() - t_start:.0f} s", file=sys.stderr)


def print_markdown(rows, srows):
    """Pareto fronts per surface and the summary front, as markdown."""
    print("| surface | Pareto front, time vs 1-SSIM (fastest first) |\n|---|---|")
    for key in dict.fromkeys(r["surface"] for r in rows):
        front = sorted((r for r in rows if r["surface"] == key and r["front_ssim"]), key=lambda r: r["frame_ms"])
        print(f"| {key} | " + "; ".join(f"{r['label']} ({r['frame_ms']:.1f} ms, {r['one_minus_ssim']:.1e})"
                                         for r in front) + " |")
    if srows:
        print("\n| method | time / direct h=0.005 (gmean) | 1-SSIM (gmean) | worst 1-SSIM (surface) | front |\n"
              "|---|---|---|---|---|")
        for r in sorted(srows, key=lambda r: r["time_ratio"]):
            print(f"| {r['label']} | {r['time_ratio']:.2f} | {r['gmean_one_minus_ssim']:.1e} | "
                  f"{r['worst_one_minus_ssim']:.1e} ({r['worst_surface']}) | {'yes' if r['front'] else ''} |")


if __name__ == "__main__":
    main()
