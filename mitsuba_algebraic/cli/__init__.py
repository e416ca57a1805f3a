"""Command line of mitsuba-algebraic: ``mitsuba-algebraic COMMAND ...``.

Commands:

``render SCENE.xml [-o OUT.exr] [--preview P.png | --no-preview] [--force] [--spp N] [--res WxH] ...``
    Renders a Mitsuba XML scene (algebraic shapes included) to a float32 OpenEXR image (all film
    channels, uncompressed) plus an sRGB PNG preview, in passes of at most
    ``settings.CLI_MAX_LANES_PER_PASS`` rays (the image is split into crop windows when its pixels
    alone exceed that), showing progress, and prints the render time. Every argument is checked
    before the scene is loaded or rendered: the resolution, spp and seed ranges, the variant (JIT
    variants only), that the outputs can be written, are not the scene file, and that the preview
    does not replace a PNG this command did not write (``--force`` allows it), and that the image
    and one pass fit in the available memory. Ctrl-C ends the process (nothing is written): at once
    between passes, at the end of the pass during one (Mitsuba's handler cancels the integrator).

``compare SCENE.xml --methods SPEC... [--reference] [--res WxH] [-D key=value]... [-o OUTDIR]``
    Compares intersection methods on the scene's primary rays against the float64 reference
    (and the direct march with ``--reference``): OUTDIR/compare.png and OUTDIR/compare.csv; see
    :mod:`mitsuba_algebraic.evidence.compare`.

Each command is a pair of functions: ``add_<name>_command(subparsers)`` declares its arguments
and sets ``run=<function(args)>`` as parser default; adding a command means writing such a
pair and listing the ``add_`` function in :data:`COMMANDS`.
"""
import argparse
import math
import os
import pathlib
import resource
import signal
import sys
import time

from .. import settings
from ..evidence import compare
from . import compare_command, imagefiles
from .arguments import (
    existing_file,
    exr_path,
    parse_define,
    parse_resolution,
    parse_seed,
    parse_spp,
    parse_variant,
    png_path,
    same_file,
    shorten,
    use_variant,
    writable_problem,
)

#: When this module was imported (the ``setup`` stage of ``--timings`` starts here).
_IMPORTED = time.perf_counter()


# ---------------------------------------------------------------------- checks before rendering
def output_problems(args):
    """Errors about the render's outputs (``args.output``, ``args.preview``), checked before loading."""
    problems = []
    for flag, path in (("-o", args.output), ("--preview", args.preview)):
        if path is None:
            continue
        if same_file(path, args.scene):
            problems.append(f"{flag} {path} is the scene file itself; choose another name")
            continue
        problem = writable_problem(path)
        if problem:
            problems.append(f"{flag}: {problem}")
    preview = args.preview
    if preview is not None and preview.is_file() and not args.force and not imagefiles.is_preview(preview):
        problems.append(f"{preview} exists and is not a preview written by mitsuba-algebraic; refusing to "
                        "overwrite it (use --preview PATH, --no-preview, or --force)")
    return problems


def available_memory():
    """Bytes this process may still allocate: MemAvailable, capped by the address-space limit.

    Returns ``None`` where neither is known (non-Linux without a limit).
    """
    candidates = []
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    candidates.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    limit = resource.getrlimit(resource.RLIMIT_AS)[0]
    if limit != resource.RLIM_INFINITY:
        used = 0
        try:
            with open("/proc/self/status") as fh:
                for line in fh:
                    if line.startswith("VmSize:"):
                        used = int(line.split()[1]) * 1024
        except (OSError, ValueError, IndexError):
            pass
        candidates.append(max(limit - used, 0))
    return min(candidates) if candidates else None


def memory_needed(width, height, channels, tiles):
    """Bytes a render needs: the float32 image and its 8-bit preview (three copies while it is
    compressed) on the host, plus the largest pass (``settings.CLI_BYTES_PER_LANE`` per traced ray
    and the film's storage of its window)."""
    lanes = max(w * h * count for (_, _, w, h), passes in tiles for count in passes)
    window = max(w * h for (_, _, w, h), _ in tiles)
    preview = 3 * width * height  # pixels, filtered rows and their bytes for zlib: three copies
    return 4 * width * height * channels + 3 * preview + lanes * settings.CLI_BYTES_PER_LANE \
        + 4 * window * (channels + 2)


def _gib(n):
    return f"{n / 2**30:.2f} GiB"


# ---------------------------------------------------------------------- planning
def plan_passes(spp, pixels):
    """Split ``spp`` samples per pixel over ``pixels`` pixels into passes: at most
    ``settings.CLI_MAX_LANES_PER_PASS`` rays each where ``pixels`` allows (see :func:`plan_tiles`)
    and about ``settings.CLI_PROGRESS_PASSES`` of them (visible progress).

    Returns
    -------
    list of int
        Samples per pixel of each pass, summing to ``spp``.
    """
    per_pass_max = max(1, settings.CLI_MAX_LANES_PER_PASS // max(pixels, 1))
    count = max(math.ceil(spp / per_pass_max), min(spp, settings.CLI_PROGRESS_PASSES))
    base, extra = divmod(spp, count)
    return [base + (1 if i < extra else 0) for i in range(count)]


def plan_tiles(width, height, spp, border):
    """Crop windows and passes so that no pass traces more than ``settings.CLI_MAX_LANES_PER_PASS`` rays.

    An image of at most that many pixels is one window; a larger one is cut into square tiles
    whose windows, grown by ``border`` pixels on each side (the reconstruction filter's radius, so
    the kept pixels get every sample a full-frame render would give them), fit the bound.

    Returns
    -------
    list of ((x, y, w, h), list of int)
        Per tile: the rendered window (grown by the border, clipped to the image) and its passes
        (:func:`plan_passes`). The kept part of each window is :func:`tile_interior`.
    """
    bound = settings.CLI_MAX_LANES_PER_PASS
    if width * height <= bound:
        return [((0, 0, width, height), plan_passes(spp, width * height))]
    side = max(1, math.isqrt(bound) - 2 * border)
    tiles = []
    for y0 in range(0, height, side):
        for x0 in range(0, width, side):
            x1, y1 = min(x0 + side, width), min(y0 + side, height)
            ex0, ey0 = max(0, x0 - border), max(0, y0 - border)
            ex1, ey1 = min(width, x1 + border), min(height, y1 + border)
            window = (ex0, ey0, ex1 - ex0, ey1 - ey0)
            tiles.append((window, plan_passes(spp, window[2] * window[3])))
    return tiles


def tile_interior(window, width, height, border, single):
    """The pixels ``(x, y, w, h)`` a window contributes (its interior; the whole window if ``single``)."""
    x, y, w, h = window
    if single:
        return window
    x0 = x if x == 0 else x + border
    y0 = y if y == 0 else y + border
    x1 = x + w if x + w == width else x + w - border
    y1 = y + h if y + h == height else y + h - border
    return x0, y0, x1 - x0, y1 - y0


# ---------------------------------------------------------------------- render
def add_render_command(subparsers):
    """Declare ``mitsuba-algebraic render``."""
    p = subparsers.add_parser(
        "render", help="render a Mitsuba XML scene to EXR (+ PNG preview)",
        description="Render a Mitsuba XML scene (with 'algebraic' shapes) to a float32 OpenEXR image and an sRGB "
                    "PNG preview, showing progress and the render time. Arguments and outputs are checked before "
                    "anything is loaded; the preview never replaces a PNG this command did not write unless "
                    "--force is given.")
    p.add_argument("scene", type=existing_file, metavar="SCENE.xml", help="Mitsuba 3 XML scene file")
    p.add_argument("-o", "--output", type=exr_path, default=None, metavar="OUT.exr",
                   help="output image, float32 OpenEXR, uncompressed (default: SCENE's name with .exr, in the "
                        "current directory)")
    p.add_argument("--preview", type=png_path, default=None, metavar="PREVIEW.png",
                   help="sRGB 8-bit PNG preview (default: OUT with .png)")
    p.add_argument("--no-preview", action="store_true", help="write no PNG preview")
    p.add_argument("--force", action="store_true",
                   help="overwrite an existing preview PNG even if this command did not write it")
    p.add_argument("--spp", type=parse_spp, default=None, metavar="N",
                   help=f"samples per pixel, 1 to {settings.CLI_MAX_SPP} (default: the scene's sampler)")
    p.add_argument("--variant", type=parse_variant, default=settings.CLI_DEFAULT_VARIANT, metavar="V",
                   help=f"Mitsuba JIT variant, llvm_* or cuda_* (default: {settings.CLI_DEFAULT_VARIANT})")
    p.add_argument("--res", type=parse_resolution, default=None, metavar="WxH",
                   help="film resolution override, e.g. 640x480 (default: the scene's film)")
    p.add_argument("-D", dest="defines", type=parse_define, action="append", default=[], metavar="key=value",
                   help="set a scene parameter $key (repeatable), e.g. -D method=monomial/single")
    p.add_argument("--seed", type=parse_seed, default=0,
                   help="seed of the first pass, a uint32; pass i uses seed + i (default: 0)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    p.add_argument("--timings", action="store_true",
                   help="print the seconds of each stage (setup: from importing this module to loading, "
                        "load, render, channel_names, exr, png) to stderr")
    p.set_defaults(run=run_render)


def _set_window(sensor, window):
    """Render only the crop window ``(x, y, w, h)`` of the sensor's film."""
    import mitsuba as mi
    params = mi.traverse(sensor)
    params["film.crop_offset"] = mi.ScalarPoint2u(window[0], window[1])
    params["film.crop_size"] = mi.ScalarVector2u(window[2], window[3])
    params.update()


def render_passes(scene, spp, seed=0, progress=None):
    """Render ``scene``'s first sensor with ``spp`` samples per pixel, in passes and crop windows of
    at most ``settings.CLI_MAX_LANES_PER_PASS`` rays (:func:`plan_tiles`).

    Parameters
    ----------
    scene : mi.Scene
    spp : int
    seed : int
        Seed of the first pass; the i-th pass (over all windows) uses ``seed + i``.
    progress : callable, optional
        Called after each pass as ``progress(done_fraction, elapsed_s, passes_done, passes)``.

    Returns
    -------
    (numpy.ndarray, float)
        The ``(H, W, C)`` float32 image (per pixel the spp-weighted mean of the passes) and the wall
        time in seconds, every kernel waited for.
    """
    import drjit as dr
    import mitsuba as mi
    import numpy as np
    sensor = scene.sensors()[0]
    film = sensor.film()
    width, height = (int(v) for v in film.crop_size())
    origin = tuple(int(v) for v in film.crop_offset())
    border = math.ceil(film.rfilter().radius())
    tiles = plan_tiles(width, height, spp, border)
    single = len(tiles) == 1
    total_work = sum(w * h * sum(p) for (_, _, w, h), p in tiles)
    runs = sum(len(p) for _, p in tiles)
    start = time.perf_counter()
    image, run, done = None, 0, 0
    try:
        for window, passes in tiles:
            if not single:
                _set_window(sensor, (origin[0] + window[0], origin[1] + window[1], window[2], window[3]))
            total = None
            for count in passes:
                # mi.render's own result holds the colour (and alpha) channels only; the film's
                # develop() has every channel, AOVs included (the unused result is never evaluated)
                # Mitsuba's render installs its own SIGINT handlers and leaves one installed:
                # re-arm the default action before every pass (see run_render)
                signal.signal(signal.SIGINT, signal.SIG_DFL)
                mi.render(scene, spp=count, seed=seed + run)
                # develop() has every channel, AOVs included (mi.render's result drops them)
                part = film.develop() * count
                total = part if total is None else total + part
                dr.eval(total)
                dr.sync_thread()  # honest timing: the LLVM backend launches asynchronously
                if scene.integrator().should_stop():
                    # Ctrl-C during the pass (while tracing or running its kernels): Mitsuba's handler
                    # cancelled the integrator and swallowed the signal. End now, by the signal, as the
                    # default action does between passes; nothing has been written yet.
                    signal.signal(signal.SIGINT, signal.SIG_DFL)
                    os.kill(os.getpid(), signal.SIGINT)
                run += 1
                done += window[2] * window[3] * count
                if progress is not None:
                    progress(done / total_work, time.perf_counter() - start, run, runs)
            tile = np.array(total / spp, dtype=np.float32)
            if image is None:
                image = np.empty((height, width, tile.shape[2]), dtype=np.float32)
            x, y, w, h = tile_interior(window, width, height, border, single)
            image[y:y + h, x:x + w] = tile[y - window[1]:y - window[1] + h, x - window[0]:x - window[0] + w]
    finally:
        if not single:
            _set_window(sensor, (origin[0], origin[1], width, height))
    return image, time.perf_counter() - start


def _progress_printer(stream):
    tty = stream.isatty()

    def report(fraction, elapsed, run, runs):
        left = elapsed * (1.0 - fraction) / fraction
        start, end = ("\r", "\n" if run == runs else "") if tty else ("", "\n")
        note = " (1st pass includes kernel compilation)" if run == 1 and runs > 1 else ""
        stream.write(f"{start}  pass {run}/{runs} ({100 * fraction:5.1f}%), {elapsed:6.1f} s elapsed, "
                     f"~{left:6.1f} s left{note}{end}")
        stream.flush()
    return report


def film_channel_names(film, integrator, channels):
    """Names of the ``channels`` channels :func:`mi.render` returns for ``film`` and ``integrator``.

    Mitsuba names them when it develops a bitmap; to avoid developing the full film again, the
    (already rendered) film is re-prepared with a 1x1 crop and that bitmap is asked. The film's crop
    is restored.
    """
    import mitsuba as mi
    params = mi.traverse(film)
    offset, size = mi.ScalarPoint2u(film.crop_offset()), mi.ScalarVector2u(film.crop_size())
    params["crop_size"] = mi.ScalarVector2u(1, 1)
    params.update()
    try:
        film.prepare(integrator.aov_names())
        bitmap = film.bitmap()
        struct = bitmap.struct_()
        names = [struct[i].name for i in range(bitmap.channel_count())]
    finally:
        params["crop_offset"] = offset
        params["crop_size"] = size
        params.update()
    if len(names) != channels:
        names = [f"channel{i}" for i in range(channels)]
    return names


def preview_pixels(image):
    """8-bit sRGB preview (H, W, 3) or (H, W) of an (H, W, C) float image: the first three channels
    (or the first of a one- or two-channel image), clamped to [0, 1] after the sRGB transfer curve.
    Computed with Dr.Jit (vectorised on the active variant's backend)."""
    import drjit as dr
    import mitsuba as mi
    import numpy as np
    rgb = image[..., :3] if image.shape[2] >= 3 else image[..., :1]
    pixels = np.empty(rgb.shape, dtype=np.uint8)
    rows = max(1, settings.CLI_PREVIEW_BLOCK // (rgb.shape[1] * rgb.shape[2]))
    for y in range(0, rgb.shape[0], rows):  # in blocks: temporaries stay small at any resolution
        x = dr.clip(mi.Float(np.ascontiguousarray(rgb[y:y + rows]).ravel()), 0.0, 1.0)
        srgb = dr.select(x <= 0.0031308, 12.92 * x, 1.055 * dr.power(x, 1.0 / 2.4) - 0.055)
        pixels[y:y + rows] = np.array(mi.UInt32(dr.fma(srgb, 255.0, 0.5)), dtype=np.uint8).reshape(
            pixels[y:y + rows].shape)
    return pixels if rgb.shape[2] == 3 else pixels[..., 0]


def write_images(image, exr, channel_names, preview=None, timings=None):
    """Write ``image`` ((H, W, C) float32) to ``exr`` (uncompressed float32 OpenEXR, channels named
    ``channel_names``) and, unless ``preview`` is None, its 8-bit sRGB PNG (:func:`preview_pixels`).

    ``timings``, a dict, receives the seconds of ``exr`` and ``png``.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    timings = {} if timings is None else timings
    written = []
    for path in (exr, preview):
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    imagefiles.write_exr(exr, image, channel_names)
    written.append(exr)
    timings["exr"] = time.perf_counter() - start
    if preview is not None:
        start = time.perf_counter()
        imagefiles.write_png(preview, preview_pixels(image))
        written.append(preview)
        timings["png"] = time.perf_counter() - start
    return written


def _fail(message, status=1):
    print(f"mitsuba-algebraic render: error: {message}", file=sys.stderr)
    return status


def _render_problems(sensor, scene, spp, seed, width, height):
    """Errors about a loaded scene's render (image size, seed range, memory), or an empty list."""
    film = sensor.film()
    channels = film.base_channels_count() + len(scene.integrator().aov_names())
    problems = []
    tiles = plan_tiles(width, height, spp, math.ceil(film.rfilter().radius()))
    runs = sum(len(p) for _, p in tiles)
    if seed + runs - 1 > 0xFFFFFFFF:
        problems.append(f"--seed {seed}: this render takes {runs} passes with seeds seed..seed+{runs - 1}, which "
                        f"must stay within a uint32; use --seed <= {0xFFFFFFFF - runs + 1}")
    need, have = memory_needed(width, height, channels, tiles), available_memory()
    if have is not None and need > settings.CLI_MEMORY_FRACTION * have:
        problems.append(f"--res {width}x{height}, {spp} spp needs about {_gib(need)} of memory "
                        f"({channels}-channel float32 image {_gib(4 * width * height * channels)} plus passes of at "
                        f"most {settings.CLI_MAX_LANES_PER_PASS} rays); only {_gib(have)} is available "
                        f"(MemAvailable or the address-space limit); lower --res")
    return problems


def run_render(args):
    """Run ``mitsuba-algebraic render`` (see :func:`add_render_command`); returns the exit status."""
    args.output = args.output or pathlib.Path(args.scene.stem + ".exr")
    if args.no_preview:
        if args.preview is not None:
            return _fail("--preview and --no-preview exclude each other", 2)
    elif args.preview is None:
        args.preview = args.output.with_suffix(".png")
    problems = output_problems(args)
    if problems:
        return _fail("; ".join(problems), 2)
    if not use_variant(args.variant, "render"):
        return 2
    import mitsuba as mi

    timings = {"setup": time.perf_counter() - _IMPORTED}
    start = time.perf_counter()
    try:
        scene = mi.load_file(str(args.scene), **dict(args.defines))
    except (RuntimeError, ValueError, TypeError) as error:
        return _fail(f"cannot load {args.scene}: {shorten(error)}")
    timings["load"] = time.perf_counter() - start
    if not scene.sensors():
        return _fail(f"{args.scene} has no sensor")
    sensor = scene.sensors()[0]
    if args.res is not None:
        compare.set_resolution(sensor, args.res)
    spp = args.spp or sensor.sampler().sample_count()
    width, height = (int(v) for v in sensor.film().crop_size())
    problems = _render_problems(sensor, scene, spp, args.seed, width, height)
    if problems:
        return _fail("; ".join(problems), 2)
    files = [str(p) for p in (args.output, args.preview) if p is not None]
    if not args.quiet:
        print(f"Rendering {args.scene} ({width}x{height}, {spp} spp, {args.variant}) -> {', '.join(files)}; "
              "Ctrl-C stops it", file=sys.stderr)
    # Ctrl-C: the default action ends the process at once (nothing has been written yet); inside
    # mi.render Mitsuba 3.9.1's own handler takes over, cancels the integrator and swallows the
    # signal: render_passes then ends the process after that pass.
    previous = signal.signal(signal.SIGINT, signal.SIG_DFL)
    try:
        image, seconds = render_passes(scene, spp, args.seed, None if args.quiet else _progress_printer(sys.stderr))
    finally:
        signal.signal(signal.SIGINT, previous)
    timings["render"] = seconds
    start = time.perf_counter()
    names = film_channel_names(sensor.film(), scene.integrator(), image.shape[2])
    timings["channel_names"] = time.perf_counter() - start
    written = write_images(image, args.output, names, args.preview, timings)
    print(f"Rendered {args.scene} ({width}x{height}, {spp} spp) in {seconds:.2f} s -> "
          f"{', '.join(str(p) for p in written)}")
    if args.timings:
        print("timings: " + ", ".join(f"{k} {v:.3f} s" for k, v in timings.items()), file=sys.stderr)
    return 0


#: ``add_<name>_command(subparsers)`` functions, one per subcommand.
COMMANDS = [add_render_command, compare_command.add_compare_command]


def build_parser():
    """The ``argparse`` parser with one subparser per entry of :data:`COMMANDS`."""
    parser = argparse.ArgumentParser(prog="mitsuba-algebraic",
                                     description="Render algebraic surfaces with Mitsuba 3.")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for add in COMMANDS:
        add(subparsers)
    return parser


def main(argv=None):
    """Console entry point ``mitsuba-algebraic``; returns the exit status.

    Run as the command (``argv`` None), the process ends right after the command with
    ``os._exit`` once stdout and stderr are flushed: the interpreter's teardown of Dr.Jit and LLVM
    costs ~0.2 s and saves nothing (the outputs are closed, Dr.Jit writes its kernel cache when
    it compiles). Called with an ``argv`` list (scripts, tests) it returns normally.
    """
    args = build_parser().parse_args(argv)
    status = args.run(args)
    if argv is None:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    return status

