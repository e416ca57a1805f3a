"""Primary-ray comparison of intersection methods on one view, against the float64 reference.

A *view* is a scene's first sensor plus its ``algebraic`` shapes (native shapes are ignored: this
compares the algebraic intersection only). For every method the same pixel-centre camera rays are
intersected by :func:`mitsuba_algebraic.intersect.intersect` in each shape's object space (nearest
shape wins), shaded identically by :func:`mitsuba_algebraic.evidence.reference.shade` (float64 normals
from the analytic gradient at the method's hit points, so images differ only where the hits
differ), and compared with :func:`mitsuba_algebraic.evidence.reference.reference_intersect` (float64) on the
very same float32-rounded object-space rays:

- SSIM of the shaded images (``skimage.metrics.structural_similarity``, ``data_range=1``),
- depth error ``|t - t_ref|`` on pixels both hit (heat map; RMSE, median, max, share of
  "wrong sheet" hits above ``settings.COMPARE_WRONG_SHEET``),
- hit/miss disagreement (map; false misses and false hits in % of the pixels),
- the time of one primary-ray frame (intersection plus the same shading in Dr.Jit), kernel
  compilation excluded: a first run per method compiles (its compile time, from Dr.Jit's
  kernel history, is reported separately), then the median over round-robin repetitions
  (:func:`time_frames`).

With ``direct=True`` every method is also compared with the direct march of ``f``
(``basis="direct"``), the baseline the paper measured against, so both comparisons are reported.

Method specs (a small grammar, parsed without ``eval``)
-------------------------------------------------------
::

    SPEC     := HEAD [ "/" SEGMENTS ] { "/" KEY "=" VALUE }
    HEAD     := BASIS | ROOT_FINDER
    BASIS    := monomial | bernstein | lagrange | chebyshev | direct     (the paper's march)
    ROOT_FINDER := isolate | march
    SEGMENTS := single | uniform | adaptive (isolate only) | any registered scheme
    KEY      := step | segment_length | max_segments | root_finder

e.g. ``chebyshev/uniform``, ``monomial/single``, ``direct``, ``bernstein/single/step=0.01``,
``isolate`` (= ``isolate/adaptive``), ``isolate/uniform``, ``bernstein/adaptive/root_finder=isolate``.
A spec that starts with a basis is the paper's march unless it sets ``root_finder``
(:func:`mitsuba_algebraic.intersect.methods.method_from`); omitted fields take the option type's defaults
(``segments="uniform"``, ``step=0.005`` for the march); ``direct`` takes only ``step``. Parsing and
validation live in :func:`mitsuba_algebraic.intersect.methods.parse` (the shape's ``method`` parameter reads
the same grammar), so newly registered bases, schemes and root finders are accepted by name.
"""
import csv
import dataclasses
import functools
import math
import time
from pathlib import Path

import numpy as np

from .. import intersect, settings
from ..intersect import methods as method_options  # compare() has an argument named methods
from . import rays, reference, timing

#: Files :func:`run` writes into its output folder: the figure and the CSV.
OUTPUT_FILES = ("compare.png", "compare.csv")

#: Columns of the CSV written by :func:`write_csv`.
CSV_COLUMNS = (
    "method", "basis", "segments", "segment_length", "max_segments", "step", "root_finder",
    "width", "height", "reference_hits", "hits", "ssim", "depth_rmse", "depth_median_abs", "depth_max_abs",
    "wrong_sheet_pct", "false_miss_pct", "false_hit_pct", "disagreement_pct",
    "ssim_vs_direct", "depth_rmse_vs_direct", "disagreement_pct_vs_direct",
    "frame_ms", "kernel_ms", "frame_ms_min", "kernel_ms_min", "first_run_ms", "compile_ms", "kernels_compiled",
    "kernels_from_disk", "reps")


# ---------------------------------------------------------------------- method specs
def parse_method(spec):
    """Parse a method spec (see the module docstring) into an option type of
    :mod:`mitsuba_algebraic.intersect.methods` (:func:`mitsuba_algebraic.intersect.methods.parse`)."""
    return method_options.parse(spec)


def method_label(method):
    """Canonical spec of a method (:func:`mitsuba_algebraic.intersect.methods.label`);
    ``parse_method(method_label(m)) == m``."""
    return method_options.label(method)


# ---------------------------------------------------------------------- the view
@dataclasses.dataclass
class ShapeView:
    """One algebraic shape of a view: its surface, region of interest (box, or sphere with
    ``bbox_min = bbox_max = None``), method and object-space rays."""

    surface: object
    bbox_min: object
    bbox_max: object
    sphere: object
    method: object
    to_world: np.ndarray  # 4x4 float64
    o: np.ndarray  # object-space origins (n, 3), float32-rounded, as float64
    d: np.ndarray  # object-space directions (n, 3), float32-rounded, as float64


@dataclasses.dataclass
class View:
    """Pixel-centre primary rays of a sensor and the algebraic shapes they see."""

    shape: tuple  # (H, W)
    o_world: np.ndarray  # (n, 3) world origins (on the sensor's near clip plane)
    d_world: np.ndarray  # (n, 3) unit world directions (shading)
    shapes: list
    # the rays as Dr.Jit arrays, uploaded once by _prepare
    _dr_rays: object = dataclasses.field(default=None, repr=False)
    _dr_dw: object = dataclasses.field(default=None, repr=False)


def view_from_scene(scene, resolution=None):
    """The :class:`View` of a loaded scene's first sensor.

    Parameters
    ----------
    scene : mitsuba.Scene
        Loaded on a JIT variant with the ``algebraic`` plugin registered.
    resolution : (int, int), optional
        ``(W, H)`` film override.

    Raises
    ------
    ValueError
        If the scene has no sensor or no ``algebraic`` shape.
    """
    from ..plugin import tracing  # plugin module: needs the active variant
    if not scene.sensors():
        raise ValueError("compare: the scene has no sensor")
    sensor = scene.sensors()[0]
    if resolution is not None:
        set_resolution(sensor, resolution)
    shapes = tracing.algebraic_shapes(scene)
    if not shapes:
        raise ValueError("compare: the scene has no 'algebraic' shape to compare")
    o, d = reference.camera_rays(sensor)
    views = []
    for shape in shapes:
        g = shape.geometry()
        m = g.to_world
        inv = np.linalg.inv(m)
        # round to float32 once: engine and reference see bit-identical rays
        o_obj = rays.float32_rounded(o @ inv[:3, :3].T + inv[:3, 3])
        d_obj = rays.float32_rounded(d @ inv[:3, :3].T)
        views.append(ShapeView(g.surface, g.bbox_min, g.bbox_max, g.clip_sphere, g.method, m, o_obj, d_obj))
    return View(reference.film_shape(sensor), o, d, views)


def set_resolution(sensor, resolution):
    """Set a sensor's film to ``resolution = (W, H)`` (full crop window)."""
    import mitsuba as mi
    params = mi.traverse(sensor)
    size = mi.ScalarVector2u(*resolution)
    params["film.size"] = size
    params["film.crop_size"] = size
    params["film.crop_offset"] = mi.ScalarPoint2u(0, 0)
    params.update()


def load_view(path, defines=(), resolution=None):
    """Load a scene XML (``defines``: ``(key, value)`` pairs for ``$key``) and return its :class:`View`.

    A Mitsuba JIT variant must be set and :func:`mitsuba_algebraic.register` called.
    """
    import mitsuba as mi
    scene = mi.load_file(str(path), **{k: str(v) for k, v in dict(defines).items()})
    return view_from_scene(scene, resolution)


# ---------------------------------------------------------------------- images
def _shaded(view, t, hit, which):
    """Shaded image from per-pixel t, hit and shape index (float64 normals, reference.shade)."""
    n = np.zeros((t.size, 3))
    for k, s in enumerate(view.shapes):
        rows = np.nonzero(hit & (which == k))[0]
        if rows.size == 0:
            continue
        p = s.o[rows] + t[rows, None] * s.d[rows]
        n_obj = reference.reference_normals(s.surface, p)
        n_w = n_obj @ np.linalg.inv(s.to_world)[:3, :3]  # inverse transpose (row vectors)
        n[rows] = n_w / np.maximum(np.linalg.norm(n_w, axis=1, keepdims=True), 1e-300)
    return reference.shade(n, hit, view.d_world)


def _nearest(ts):
    """Nearest of per-shape hit distances (list of (n,) arrays, inf on misses)."""
    stack = np.stack(ts)
    which = np.argmin(stack, axis=0)
    t = stack[which, np.arange(stack.shape[1])]
    return t, np.isfinite(t), which


def _image(view, t, hit, which):
    h, w = view.shape
    return {"depth": np.where(hit, t, np.inf).reshape(h, w), "hit": hit.reshape(h, w),
            "shaded": _shaded(view, t, hit, which).reshape(h, w)}


def reference_image(view):
    """Float64 reference: dict of ``depth``, ``hit``, ``shaded`` images (H, W)."""
    ts = [reference.reference_intersect(s.surface, s.o, s.d, np.inf, s.bbox_min, s.bbox_max, s.sphere)[0]
          for s in view.shapes]
    return _image(view, *_nearest(ts))


def _frame(view, method):
    """One primary-ray frame in Dr.Jit: (t, hit, shade value, shape index), not evaluated."""
    import drjit as dr
    import mitsuba as mi
    light = np.asarray(settings.REFERENCE_LIGHT_DIR, dtype=np.float64)
    light = [float(c) for c in light / np.linalg.norm(light)]
    a, hw, kw = settings.REFERENCE_SHADING_WEIGHTS
    dw = view._dr_dw
    t_best, which, normal = dr.inf, mi.UInt32(0), mi.Vector3f(0.0)
    for k, (s, (o, d)) in enumerate(zip(view.shapes, view._dr_rays)):
        m = s.method if method is None else method
        t, hit = intersect.intersect(s.surface, m, o, d, mi.Float(np.inf), s.bbox_min, s.bbox_max,
                                     sphere=s.sphere)
        p = dr.fma(d, t, o)
        grad = mi.Vector3f(*s.surface.gradient(p.x, p.y, p.z))
        inv = np.linalg.inv(s.to_world)[:3, :3]
        n_w = mi.Vector3f(*[sum(float(inv[j, i]) * grad[j] for j in range(3)) for i in range(3)])
        closer = hit & (t < t_best)
        t_best = dr.select(closer, t, t_best)
        which = dr.select(closer, k, which)
        normal = dr.select(closer, dr.normalize(n_w), normal)
    hit = dr.isfinite(t_best)
    nd = dr.dot(normal, dw)
    facing = dr.select(nd > 0.0, -normal, normal)
    value = a + hw * dr.abs(nd) + kw * dr.maximum(dr.dot(facing, mi.Vector3f(*light)), 0.0)
    value = dr.select(hit, dr.clip(value, 0.0, 1.0), 0.0)
    return t_best, hit, value, which


def _prepare(view):
    """Upload the rays to Dr.Jit once (cached on the view), so frames time the intersection only."""
    import drjit as dr
    if view._dr_rays is None:
        view._dr_rays = [rays.to_rays(s.o, s.d) for s in view.shapes]
        view._dr_dw = rays.to_vector(view.d_world)
        dr.eval(view._dr_rays, view._dr_dw)
        dr.sync_thread()


def _run_frame(view, method):
    """Trace, launch and wait for one frame; (outputs, wall ms, JIT kernel history entries)."""
    import drjit as dr
    dr.sync_thread()
    dr.kernel_history()  # drop older entries
    with dr.scoped_set_flag(dr.JitFlag.KernelHistory, True):
        start = time.perf_counter()
        out = _frame(view, method)
        dr.eval(out)
        dr.sync_thread()
        wall = 1e3 * (time.perf_counter() - start)
        history = [h for h in dr.kernel_history() if h.get("type") == dr.KernelType.JIT]
    return out, wall, history


def _check_reps(reps, least):
    if isinstance(reps, bool) or not isinstance(reps, int) or reps < least:
        raise ValueError(f"reps must be an int >= {least}, got {reps!r}")


def time_frames(view, methods, reps, progress=None, budget_s=None):
    """Time one primary-ray frame per method, side by side, kernel compilation excluded.

    Every method first runs once (compiling its kernel, or loading it from Dr.Jit's cache: that
    run's wall time and the codegen + backend time from ``dr.kernel_history`` are reported
    separately); then ``reps`` rounds run every method once each, round-robin, so that load
    changes on a shared machine hit all methods alike. A run is trace + launch +
    ``dr.sync_thread``.

    Parameters
    ----------
    view : View
    methods : sequence of methods.Method or None
        ``None``: each shape's own method.
    reps : int
        Timed rounds (>= 1).
    progress : callable, optional
        ``progress(message)`` after the compiling round (with the time budget) and each round.
    budget_s : float, optional
        If the timed rounds would take longer (estimated from the compiling round), run fewer
        rounds (at least one) so that they fit.

    Returns
    -------
    list of dict
        Per method: ``frame_ms`` (median wall), ``kernel_ms`` (median summed kernel execution
        time, the analogue of the paper's dispatch timings), ``frame_ms_min`` and ``kernel_ms_min``
        (the fastest round: less sensitive to other load on a shared machine), ``first_run_ms``, ``compile_ms``,
        ``kernels_compiled`` (kernels found neither in memory nor in Dr.Jit's on-disk cache; the
        compile time is ~0 for those loaded from disk), ``kernels_from_disk``, ``reps``.
    """
    _check_reps(reps, 1)
    _prepare(view)
    say = progress or (lambda message: None)

    def first_run(timed):
        _, wall, history = timed.first
        return {"first_run_ms": wall,
                "compile_ms": sum(h.get("codegen_time", 0.0) + h.get("backend_time", 0.0) for h in history),
                "kernels_compiled": sum(1 for h in history if not (h.get("cache_hit") or h.get("cache_disk"))),
                "kernels_from_disk": sum(1 for h in history if h.get("cache_disk"))}

    def plan(timings):
        # Timed rounds that fit the budget, estimated from the compiling round less its compile time.
        firsts = [first_run(t) for t in timings]
        per_round = max(sum(f["first_run_ms"] - f["compile_ms"] for f in firsts), 0.0) / 1e3
        rounds = reps
        if budget_s is not None and per_round * reps > budget_s:
            rounds = max(1, int(budget_s // per_round)) if per_round > 0 else reps
            say(f"time budget {budget_s:.0f} s: reduced to {rounds} timed rounds")
        say(f"compiled {len(timings)} frame kernels; {rounds} timed rounds will take about {rounds * per_round:.0f} s")
        return rounds

    def kept(out):
        # _run_frame's own wall time (trace + launch + sync) and the kernels' execution time.
        _, wall, history = out
        return wall, sum(h.get("execution_time", 0.0) for h in history)

    timings = timing.round_robin([functools.partial(_run_frame, view, m) for m in methods], reps, keep=kept,
                                 plan=plan, progress=lambda done, rounds: say(f"round {done}/{rounds} done"))
    rows = []
    for timed in timings:
        walls, kernels = zip(*timed.kept)
        rows.append({"frame_ms": float(np.median(walls)), "kernel_ms": float(np.median(kernels)),
                     "kernel_ms_min": float(np.min(kernels)), "frame_ms_min": float(np.min(walls)),
                     **first_run(timed), "reps": len(walls)})
    return rows


def engine_image(view, method=None):
    """The engine's image of ``method`` (``None``: each shape's own method).

    Returns
    -------
    dict
        ``depth``, ``hit``, ``shaded`` (numpy float64 shading, as the reference's) and
        ``shaded_dr`` (the Dr.Jit frame's own shading, the one :func:`time_frames` times).
    """
    _prepare(view)
    (t, hit, value, which), _, _ = _run_frame(view, method)
    t = np.array(t, dtype=np.float64)
    hit = np.array(hit, dtype=bool)
    image = _image(view, t, hit, np.array(which, dtype=np.int64))
    image["shaded_dr"] = np.array(value, dtype=np.float64).reshape(view.shape)
    return image


# ---------------------------------------------------------------------- metrics
def ssim(a, b):
    """SSIM of two shaded images in [0, 1] (scikit-image, ``data_range=1``)."""
    from skimage.metrics import structural_similarity
    return float(structural_similarity(np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64),
                                       data_range=1.0))


def depth_error(image, ref):
    """``|t - t_ref|`` where both hit, NaN elsewhere (H, W)."""
    both = image["hit"] & ref["hit"]
    out = np.full(both.shape, np.nan)
    out[both] = np.abs(image["depth"][both] - ref["depth"][both])
    return out


def disagreement(image, ref):
    """Hit/miss disagreement map (H, W) int8: 0 agree, 1 false miss (ref hits), 2 false hit."""
    out = np.zeros(ref["hit"].shape, dtype=np.int8)
    out[ref["hit"] & ~image["hit"]] = 1
    out[~ref["hit"] & image["hit"]] = 2
    return out


def metrics(image, ref):
    """Figures of ``image`` against ``ref`` (both dicts of ``depth``, ``hit``, ``shaded``).

    Returns
    -------
    dict
        ``ssim``; on pixels both hit ``depth_rmse``, ``depth_median_abs``, ``depth_max_abs``
        (NaN if none) and ``wrong_sheet_pct`` (share with |Δt| > ``settings.COMPARE_WRONG_SHEET``);
        ``false_miss_pct``, ``false_hit_pct``, ``disagreement_pct`` (% of all pixels);
        ``reference_hits``, ``hits``.
    """
    err = depth_error(image, ref)
    e = err[np.isfinite(err)]
    dis = disagreement(image, ref)
    n = dis.size
    return {
        "ssim": ssim(image["shaded"], ref["shaded"]),
        "depth_rmse": float(np.sqrt(np.mean(e ** 2))) if e.size else math.nan,
        "depth_median_abs": float(np.median(e)) if e.size else math.nan,
        "depth_max_abs": float(e.max()) if e.size else math.nan,
        "wrong_sheet_pct": 100.0 * float(np.mean(e > settings.COMPARE_WRONG_SHEET)) if e.size else math.nan,
        "false_miss_pct": 100.0 * int(np.count_nonzero(dis == 1)) / n,
        "false_hit_pct": 100.0 * int(np.count_nonzero(dis == 2)) / n,
        "disagreement_pct": 100.0 * int(np.count_nonzero(dis)) / n,
        "reference_hits": int(np.count_nonzero(ref["hit"])),
        "hits": int(np.count_nonzero(image["hit"])),
    }


# ---------------------------------------------------------------------- comparison
def _method_fields(method):
    """The method's flat parameters for a CSV row; those that do not apply are blank ('-' segments
    for direct, no segment_length/max_segments unless uniform)."""
    fields = {key: "" for key in method_options.PARAMETERS}
    fields.update(method.parameters())
    if "segments" not in method.parameters():
        fields["segments"] = "-"
    elif method.segments != "uniform":
        fields.update(segment_length="", max_segments="")
    return fields


@dataclasses.dataclass
class Comparison:
    """Result of :func:`compare`: ``rows`` (one dict per method, :data:`CSV_COLUMNS`), the
    reference and per-method images, and the direct-march image (or None)."""

    rows: list
    reference: dict
    images: list
    labels: list
    direct: object = None


def compare_methods(view, methods, direct=False, reps=settings.COMPARE_TIMING_REPS, progress=None):
    """Compare methods on a view against the float64 reference (and the direct march).

    Parameters
    ----------
    view : View
    methods : sequence of str or methods.Method
        Specs are parsed with :func:`parse_method`.
    direct : bool
        Also compare every method with the direct march (``*_vs_direct`` columns): the first
        ``direct`` method given, else ``methods.Direct()`` (default step) added as a row.
    reps : int
        Timing repetitions per method (0: no timing).
    progress : callable, optional
        ``progress(message)`` after each step.

    Returns
    -------
    Comparison
    """
    parsed = [m if isinstance(m, method_options.Method) else parse_method(m) for m in methods]
    if not parsed:
        raise ValueError("compare: give at least one method")
    if min(view.shape) < settings.COMPARE_MIN_SIZE:
        raise ValueError(f"compare: the view is {view.shape[1]}x{view.shape[0]} pixels; SSIM needs at least "
                         f"{settings.COMPARE_MIN_SIZE} in each direction")
    say = progress or (lambda message: None)
    start = time.perf_counter()
    ref = reference_image(view)
    say(f"reference (float64): {int(ref['hit'].sum())} of {ref['hit'].size} pixels hit, "
        f"{time.perf_counter() - start:.1f} s")
    direct_method = None
    if direct:
        direct_method = next((m for m in parsed if m.basis == "direct"), None)
        if direct_method is None:
            direct_method = method_options.Direct()
            parsed.append(direct_method)
    _check_reps(reps, 0)
    # timing first: its first round compiles the kernels the images then reuse
    timings = time_frames(view, parsed, reps, say) if reps else [None] * len(parsed)
    images = [engine_image(view, m) for m in parsed]
    direct_image = images[parsed.index(direct_method)] if direct else None
    rows = []
    for m, image, frame_timing in zip(parsed, images, timings):
        row = {"method": method_label(m), **_method_fields(m), "width": view.shape[1], "height": view.shape[0]}
        row.update(metrics(image, ref))
        if direct_image is not None:
            vs = metrics(image, direct_image)
            row.update(ssim_vs_direct=vs["ssim"], depth_rmse_vs_direct=vs["depth_rmse"],
                       disagreement_pct_vs_direct=vs["disagreement_pct"])
        row.update(frame_timing or {})
        rows.append(row)
        timing_text = f", {row['frame_ms']:.1f} ms/frame" if reps else ""
        say(f"{row['method']}: SSIM {row['ssim']:.4f}, depth RMSE {row['depth_rmse']:.2e}, "
            f"disagreement {row['disagreement_pct']:.3f} %{timing_text}")
    return Comparison(rows, ref, images, [method_label(m) for m in parsed], direct_image)


# ---------------------------------------------------------------------- output
def write_csv(rows, path):
    """Write comparison rows to ``path`` (columns :data:`CSV_COLUMNS`; missing values empty)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=CSV_COLUMNS, extrasaction="ignore")
        writer.writeheader()
        for r in rows:
            writer.writerow({k: (f"{r[k]:.6g}" if isinstance(r.get(k), float) else r.get(k, "")) for k in CSV_COLUMNS})
    return path


def write_figure(result, path, dpi=settings.COMPARE_FIGURE_DPI):
    """Side-by-side PNG: columns reference + methods; rows shaded image (SSIM in the title),
    log-scale depth-error heat map (shared colour bar, world units), hit disagreement."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap, LogNorm
    from matplotlib.patches import Patch

    lo, hi = settings.COMPARE_DEPTH_ERROR_RANGE
    cols = 1 + len(result.images)
    h, w = result.reference["hit"].shape
    cell = 2.2
    fig, axes = plt.subplots(3, cols, figsize=(cell * cols + 0.8, cell * 3 * h / w + 1.2), squeeze=False,
                             layout="constrained")
    cmap = plt.get_cmap("magma").with_extremes(bad=(0.35, 0.55, 0.35))  # not both hit
    dis_cmap = ListedColormap([(0.0, 0.0, 0.0), (0.9, 0.1, 0.1), (0.1, 0.8, 0.95), (0.45, 0.45, 0.45)])
    heat = None
    for c in range(cols):
        if c == 0:
            image, title, row = result.reference, "float64 reference", None
        else:
            image, row = result.images[c - 1], result.rows[c - 1]
            title = f"{result.labels[c - 1]}\nSSIM {row['ssim']:.4f}"
        axes[0, c].imshow(image["shaded"], cmap="gray", vmin=0.0, vmax=1.0, interpolation="nearest")
        axes[0, c].set_title(title, fontsize=7)
        if row is None:
            for r, text in ((1, "depth error |Δt|\nvs reference"), (2, "hit/miss\ndisagreement\nvs reference")):
                axes[r, c].text(0.5, 0.5, text, ha="center", va="center", fontsize=8)
                axes[r, c].set_axis_off()
        else:
            err = np.clip(depth_error(image, result.reference), lo, hi)
            err = np.ma.masked_invalid(err)
            heat = axes[1, c].imshow(err, cmap=cmap, norm=LogNorm(lo, hi), interpolation="nearest")
            axes[1, c].set_title(f"RMSE {row['depth_rmse']:.1e}", fontsize=7)
            dis = disagreement(image, result.reference).astype(np.int64)
            dis = np.where((dis == 0) & result.reference["hit"], 3, dis)
            axes[2, c].imshow(dis, cmap=dis_cmap, vmin=0, vmax=3, interpolation="nearest")
            axes[2, c].set_title(f"miss {row['false_miss_pct']:.2f}% / false hit {row['false_hit_pct']:.2f}%",
                                 fontsize=7)
        for r in range(3):
            axes[r, c].set_xticks([])
            axes[r, c].set_yticks([])
    if heat is not None:
        bar = fig.colorbar(heat, ax=axes[1, :].tolist(), shrink=0.9, aspect=15, pad=0.01)
        bar.set_label("|Δt| (world units; green: not both hit)", fontsize=7)
        bar.ax.tick_params(labelsize=6)
    fig.legend(handles=[Patch(color=dis_cmap(3), label="both hit"), Patch(color=dis_cmap(0), label="both miss"),
                        Patch(color=dis_cmap(1), label="false miss"), Patch(color=dis_cmap(2), label="false hit")],
               loc="outside lower center", ncol=4, fontsize=7, frameon=False)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def run(scene_path, methods, outdir, direct=False, defines=(), resolution=None,
        reps=settings.COMPARE_TIMING_REPS, progress=None):
    """Load a scene, :func:`compare` the methods and write ``compare.png`` and ``compare.csv`` to ``outdir``.

    Returns
    -------
    (Comparison, Path, Path)
        The result and the paths of the PNG and the CSV.
    """
    view = load_view(scene_path, defines, resolution)
    result = compare_methods(view, methods, direct=direct, reps=reps, progress=progress)
    outdir = Path(outdir)
    png = write_figure(result, outdir / OUTPUT_FILES[0])
    csv_path = write_csv(result.rows, outdir / OUTPUT_FILES[1])
    return result, png, csv_path


# ---------------------------------------------------------------------- command line
