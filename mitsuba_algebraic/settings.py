"""Tolerances, defaults and limits of mitsuba-algebraic, in one place.

Every numeric literal that changes behaviour (march step, degree limit, refinement
iterations, default segment length ...) lives here so that the engine, the plugins and
the tests agree on it. :func:`override` changes some for a ``with`` block, :func:`reset`
restores :data:`DEFAULTS`.
"""
import contextlib

#: Largest total degree of a polynomial accepted by the parser and the fitters. Measured by
#: scripts/dense_degree.py on dense (x + y + z)^N - 1 against its closed-form planes (4096 rays):
#: in a box [-2, 2]^3 the certified isolator is right on every ray up to N = 14 (0.3 % wrong at 16,
#: 46 % at 24), the float32 march methods up to N = 6 (0.02 % at 8, 1 % at 10, 12 % at 12); in
#: [-1.2, 1.2]^3 the isolator up to N = 20, the march up to 10. Above 14 no method is right on
#: dense polynomials, whose expanded float32/float64 evaluation cancels catastrophically.
MAX_DEGREE = 14

#: Default march step along the ray (object-space units), the paper's 0.005.
DEFAULT_STEP = 0.005

#: Default length of a segment for ``segments="uniform"`` (the paper's unit length).
DEFAULT_SEGMENT_LENGTH = 1.0

#: Default maximum number of segments per ray for ``segments="uniform"`` (the paper's 10).
DEFAULT_MAX_SEGMENTS = 10

# --- plugin/shape.py (PLUGIN) -----------------------------------------------------------------

#: Below this |n·r̂| (unit normal vs. unit radial direction from the region centre) the uv tangents
#: of the spherical parameterisation are projected orthogonally onto the tangent plane instead of
#: radially (the radial projection divides by n·r̂).
SHAPE_RADIAL_TANGENT_EPS = 1e-3

#: Largest accepted condition number (largest / smallest singular value) of ``to_world``'s linear
#: part: 2^23 = 1 / float32 epsilon, beyond which the float32 world-to-object transform of a ray
#: loses every digit along the shortest axis.
SHAPE_MAX_TRANSFORM_CONDITION = float(1 << 23)

# --- evidence/reference.py (EVIDENCE): float64 reference intersector --------------------------

#: Longest piece (object-space units) of the clipped ray extent interpolated by one
#: Chebyshev series in the reference; keeps the coefficient round-off (~eps * max|g| over
#: the piece) near the noise of evaluating f itself.
REFERENCE_PIECE_LENGTH = 0.25

#: Most pieces per ray in the reference (longer extents get longer pieces).
REFERENCE_MAX_PIECES = 64

#: Trailing Chebyshev coefficients below this fraction of max|c| are round-off and dropped.
REFERENCE_TRIM_TOL = 1e-13

#: Eigenvalues with |imag| up to this (piece-local units, piece = [-1, 1]) are root
#: candidates; the sign test on f decides which are crossings, so generous is safe.
REFERENCE_IMAG_TOL = 1e-5

#: Candidates closer than this (piece-local units) form one cluster (multiplicity > 1).
REFERENCE_MERGE_TOL = 1e-7

#: Slack beyond [-1, 1] (piece-local) within which candidates count for a piece, so a
#: root on a piece boundary is seen by both neighbours.
REFERENCE_WINDOW = 1e-8

#: Rays per batch in the reference (bounds the memory of its per-piece arrays, ~200 MB).
REFERENCE_CHUNK = 16384

#: Iteration cap of the safeguarded Newton polish (bisection alone needs < 60 in double).
REFERENCE_NEWTON_ITERATIONS = 100

#: World-space direction toward the key light of :func:`reference.shade`.
REFERENCE_LIGHT_DIR = (0.4, 0.8, 0.45)

#: (ambient, headlight, key light) weights of :func:`reference.shade`.
REFERENCE_SHADING_WEIGHTS = (0.1, 0.55, 0.35)

# --- evidence/compare.py (EVIDENCE): primary-ray comparison of methods ------------------------

#: |Δt| (world units, unit camera directions) above which a hit on the wrong sheet is counted:
#: two default march steps, far above the refined root error of a right-sheet hit (~1e-5).
COMPARE_WRONG_SHEET = 1e-2

#: Range of the log-scale depth-error heat maps (float32 resolution near t ~ 5 up to a wrong sheet).
COMPARE_DEPTH_ERROR_RANGE = (1e-7, 1e-1)

#: Timed repetitions per method after the first (compiling) run; the median is reported.
COMPARE_TIMING_REPS = 3

#: Resolution of the side-by-side PNG.
COMPARE_FIGURE_DPI = 110

#: Smallest image side compared: scikit-image's SSIM uses a 7x7 window.
COMPARE_MIN_SIZE = 7

# --- intersect/march.py, intersect/segments.py (INTERSECT) ------------------------------------

#: Illinois (modified regula falsi) iterations that refine a root inside the march step where
#: the sign change was found. From a 0.005 bracket, 8 iterations reach float32 resolution on
#: simple roots (superlinear convergence); the loop stops early on an exact zero.
REFINE_ITERATIONS = 8

#: Most march steps per ray (``march.march_first_root`` never takes more; ``march.check_step``
#: refuses a ``step`` below ``box diagonal / MARCH_MAX_STEPS``). 2^20 keeps a worst-case ray
#: near a second on the CPU (~0.6 ns per step and lane) and every sample index exact in float32.
MARCH_MAX_STEPS = 1 << 20

#: ``bounds.tight_box``: the octree stops once its cells are this many times smaller than the hull
#: of the kept cells (the shrunk box is then at most ~2/BOUNDS_RESOLUTION of its size too large).
BOUNDS_RESOLUTION = 32

#: ``bounds.tight_box``: most octree levels (2^-40 of the box: far below float32 resolution).
BOUNDS_MAX_LEVEL = 40

#: ``bounds.tight_box``: subdivision stops (keeping the last level) before more cells than this
#: would be kept, bounding its load-time cost (~1 s for 300-term polynomials).
BOUNDS_MAX_CELLS = 1 << 11

#: ``segments="uniform"``: a last segment shorter than this fraction of the segment length
#: (float32 rounding of an extent that is a multiple of it) is merged into its predecessor.
SEGMENT_MERGE_FRACTION = 1e-3

# --- cli/__init__.py, cli/imagefiles.py (CLI) -------------------------------------------------

#: Variant of ``mitsuba-algebraic render`` unless ``--variant`` is given.
CLI_DEFAULT_VARIANT = "llvm_ad_rgb"

#: Most rays (pixels × spp) traced by one ``mi.render`` pass of the CLI, bounding memory.
CLI_MAX_LANES_PER_PASS = 1 << 21

#: The CLI renders in about this many passes (fewer if spp is smaller) to show progress.
CLI_PROGRESS_PASSES = 8

#: Largest film side the CLI accepts (pixels). Larger images are rendered in crop windows (so no
#: film storage exceeds Dr.Jit's 32-bit sizes); what bounds them is memory, checked up front.
CLI_MAX_SIDE = 1 << 16

#: Most samples per pixel the CLI accepts (Mitsuba's sample counts are 32-bit).
CLI_MAX_SPP = 1 << 24

#: Bytes of memory one traced lane (ray) of a pass may need, for the CLI's up-front memory check.
#: Measured: the CLI's peak RSS on ``scenes/figure1.xml`` (isolator, max_depth 2, 1 spp,
#: llvm_ad_rgb) grew by 107 MB from 64x64 to 1448x1448 (2^21 lanes), 58 MB of which are the image
#: and the film storage: ~25 B per lane. 256 B leaves room for integrators that keep more state
#: per lane (evaluated loops, AD).
CLI_BYTES_PER_LANE = 256

#: Float values per block of the preview's sRGB conversion (bounds its temporaries).
CLI_PREVIEW_BLOCK = 1 << 22

#: Fraction of the available memory (MemAvailable, or the address-space limit) a render may plan to use.
CLI_MEMORY_FRACTION = 0.8

#: Scanlines per write of the uncompressed EXR writer (bounds its temporary buffer).
CLI_EXR_ROWS_PER_WRITE = 64

#: zlib level of the PNG preview (1: fastest; 1080p RGB in ~0.1 s, ~20 % larger than level 6).
CLI_PNG_ZLIB_LEVEL = 1

#: Bytes of input per thread of the PNG preview's parallel deflate (pieces end in a sync flush,
#: about 5 bytes each; 1 MiB pieces cost < 0.1 % in size).
CLI_DEFLATE_BLOCK = 1 << 20

#: Bytes read from an existing PNG to find the preview mark (signature, IHDR and tEXt come first).
CLI_PREVIEW_SNIFF_BYTES = 256

#: Longest excerpt of a user's input quoted in an error message (characters).
CLI_ERROR_EXCERPT = 60

#: Longest error message (e.g. Mitsuba's loader error, which may repeat a bad input) the CLI prints.
CLI_ERROR_MESSAGE = 600

# --- intersect/isolate/ (ISOLATE): certified first-root isolation, adaptive segments ----------

#: Deepest de Casteljau midpoint-subdivision level per fitted segment (dyadic intervals of width
#: 2^-depth of the segment). A node that reaches it without being certified empty or isolated is
#: answered by its certain sign change (a root) or reported as a possible root. At most 23, so
#: that node indices stay exact in float32.
ISOLATE_MAX_DEPTH = 20

#: Levels up to which the error-amplification table (max over every dyadic sub-interval of the
#: fit-then-subdivide matrix's absolute row sums) is computed exhaustively; deeper levels reuse the
#: last entry, which is a valid bound because subdividing further never increases it.
ISOLATE_AMPLIFICATION_LEVELS = 10

#: Cap on the safeguarded Newton iterations refining an isolated root (the loop stops once a
#: step is below float32 resolution in t, typically after 3-5 evaluations).
ISOLATE_REFINE_ITERATIONS = 60

#: The refinement stops once a Newton step is below this many float32 ulps of t.
ISOLATE_REFINE_ULPS = 16

#: ``segments="adaptive"``: deepest refit level (segments of 2^-level of the extent, refit from
#: fresh samples of f only where a certificate fails; a refit jumps to about four times the
#: failed node's width, so few refits are needed). Deeper levels matter on degree >= 8
#: surfaces; on the Barth sextic levels beyond 3 change under 0.01 % of the hits.
ADAPTIVE_MAX_LEVEL = 8

#: ``segments="adaptive"``: subdivision depth limit on segments that can still be refit (a failed
#: certificate is refit from fresh samples rather than chased down to ``ISOLATE_MAX_DEPTH``).
ADAPTIVE_SEARCH_DEPTH = 6

#: ``segments="adaptive"``: safety cap on the fits per ray (each empty segment is followed by one
#: fit of the rest of the extent, so a ray needs a few); a ray that reaches it reports a possible
#: root at its current segment's start (a hit: nothing is discarded uncertified).
ADAPTIVE_MAX_FITS = 64

#: ``segments="adaptive"``: after an empty (refit) segment the next one starts at its end and is
#: 2^ADAPTIVE_GROW times as wide (ADAPTIVE_GROW levels up; the rest of the extent at level 0).
#: 2 measured best on the degree 8-12 presets (1: more fits; the whole rest at once: repeated
#: failures near silhouettes).
ADAPTIVE_GROW = 2

#: Precision of the samples of f. ``"float64"``: on every segment the point, f and its error
#: bound (``"relative"``'s, with u = 2^-53) are computed in float64 and fitted in float64; only
#: the Bernstein coefficients are rounded to float32 for the search, a perturbation of the
#: polynomial that subdivision does not amplify. ``"float32"``: float32 samples (bound from
#: ISOLATE_ERROR_BOUND), escalating a segment to float64 where its certificate fails; on the
#: LLVM backend it measured within +-8 % of float64 on degree <= 6 but 1.15x slower on the Barth
#: sextic and 1.3-1.5x from degree 8 on (the ``isolate adaptive float32`` row of
#: ``scripts/bench_isolate.py``); it may be the better choice where float64 arithmetic is slow
#: (consumer GPUs; untested here).
ISOLATE_SAMPLE_PRECISION = "float64"

#: Error bound of float32 samples of f (``ISOLATE_SAMPLE_PRECISION = "float32"``; with float64
#: samples ``"relative"`` selects its float64 form, ``"sample"`` and ``"segment"`` ``"sample"``'s).
#: ``"relative"``: the point in float64 rounded to float32 (a relative coordinate error),
#: (gamma_K + gamma_N) f_abs (1 extra evaluation, of f_abs, per segment; about as tight as
#: "sample" on the presets). ``"sample"``: float32 point, a-priori gamma_K f_abs plus the computed
#: gradient for the coordinates' rounding (about 4 extra evaluations per sample).
#: ``"segment"``: one bound per segment from f_abs and its gradient at the segment's coordinate
#: bounds (4 evaluations per segment; loosest).
ISOLATE_ERROR_BOUND = "relative"

# --- evidence/mesh_peer.py (EVIDENCE): marching-cubes mesh peer -------------------------------

#: Grid points of f evaluated per numpy batch when sampling the marching-cubes grid (bounds the
#: float64 temporaries to ~100 MB whatever the resolution; a 512^3 grid is sampled in slabs).
MESH_PEER_CHUNK = 1 << 21

#: A mesh-peer vertex whose |grad f| is below this fraction of the largest |grad f| on the mesh
#: (a singular point) takes the mean of its faces' normals instead of the gradient direction.
MESH_PEER_MIN_GRADIENT = 1e-9

#: Seconds between RSS samples while a mesh is built (peak-memory estimate).
MESH_PEER_RSS_POLL = 0.01

# --- surfaces/parser.py (SURFACES) ------------------------------------------------------------

#: Longest accepted equation text, in characters (hostile-input guard).
PARSER_MAX_LENGTH = 100_000

#: Longest excerpt of a bad input quoted in an error message (characters).
ERROR_EXCERPT_CHARS = 60

#: Deepest accepted parenthesis nesting; keeps the recursive-descent parser far below Python's
#: recursion limit (about 5 frames per level).
PARSER_MAX_NESTING = 64

#: Most monomial products one parse may perform: bounds expansion to about 1 s of CPU while
#: admitting any single dense power such as (x+y+z+1)^14 (about 16 000 products).
PARSER_MAX_WORK = 300_000

# --- plugin/integrator.py (PLUGIN) ------------------------------------------------------------

#: Defaults of ``algebraic_path``, those of Mitsuba's ``path`` (-1 = infinite depth).
PATH_MAX_DEPTH = -1
PATH_RR_DEPTH = 5

#: Normals ``algebraic_aov`` can write: the shading frame's normal or the geometric one.
AOV_NORMALS = ("shading", "geometric")

# --- plugin/shape.py / plugin/scene_api.py (CITIZEN): variants --------------------------------

#: Prefixes of the Mitsuba variants the ``algebraic`` shape runs on (the JIT ones; scalar
#: variants would trace one ray per Python call and are refused at load).
JIT_VARIANT_PREFIXES = ("llvm_", "cuda_")

# --- the settings as a whole ------------------------------------------------------------------

#: The values above as shipped (names in upper case), for :func:`reset` and :func:`override`.
DEFAULTS = {name: value for name, value in globals().items() if name.isupper() and name != "DEFAULTS"}


def reset():
    """Restore every setting to its shipped value (:data:`DEFAULTS`)."""
    globals().update(DEFAULTS)


@contextlib.contextmanager
def override(**values):
    """Set settings for the duration of a ``with`` block, then restore the previous values.

    Settings are read where they are used, at trace time: kernels traced inside the block use
    the new values. Unknown names raise ``ValueError`` naming them and the accepted ones.

    Examples
    --------
    >>> from mitsuba_algebraic import settings
    >>> with settings.override(ISOLATE_MAX_DEPTH=16):
    ...     settings.ISOLATE_MAX_DEPTH
    16
    """
    unknown = sorted(set(values) - set(DEFAULTS))
    if unknown:
        raise ValueError(f"settings.override(): unknown setting(s) {', '.join(unknown)}; accepted: "
                         f"{', '.join(sorted(DEFAULTS))}")
    previous = {name: globals()[name] for name in values}
    globals().update(values)
    try:
        yield
    finally:
        globals().update(previous)
