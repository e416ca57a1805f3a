"""This package's integrators: ``algebraic_path`` and ``algebraic_aov``.

Native Mitsuba integrators never call Python code, so they cannot intersect the
``algebraic`` shape (Mitsuba's Python integrators can, through
:mod:`mitsuba_algebraic.plugin.scene_api`). ``algebraic_path`` is Mitsuba's ``path`` in
Python (same estimator, same sampler order), ``algebraic_aov`` its ``aov`` for depth
and normals; they route every ray query (camera rays, bounces and shadow rays) through
:mod:`mitsuba_algebraic.plugin.tracing`, which merges native geometry with the algebraic
shapes of the scene.
"""
import drjit as dr
import mitsuba as mi

from .. import settings
from . import tracing

VARIANT = mi.variant()

#: ``max_depth = -1`` (infinite) is stored as the largest 32-bit depth, as in Mitsuba.
_INFINITE_DEPTH = 0xFFFFFFFF

def _get_int(props, name, default):
    """``props[name]`` as an int; Properties.get would also hand back a float or string."""
    value = props.get(name, default)
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError(f"integrator parameter '{name}' must be an integer, got {value!r}")
    return value


def mis_weight(pdf_a, pdf_b):
    """Power-heuristic MIS weight pdf_a² / (pdf_a² + pdf_b²), 0 where undefined.

    Notes
    -----
    Veach and Guibas, "Optimally combining sampling techniques for Monte Carlo
    rendering", SIGGRAPH 1995; as ``mis_weight`` in Mitsuba's ``path.cpp``.
    """
    a2 = dr.square(pdf_a)
    b2 = dr.square(pdf_b)
    w = a2 / (a2 + b2)
    return dr.detach(dr.select(dr.isfinite(w), w, 0))


class AlgebraicPathIntegrator(mi.SamplingIntegrator):
    r"""Path tracer ``algebraic_path``: Mitsuba's ``path`` that also sees algebraic shapes.

    A unidirectional path tracer with multiple importance sampling (power heuristic)
    between BSDF and emitter sampling, Russian roulette, delta and null BSDFs. It
    follows the order of operations of Mitsuba 3.9.1's ``src/integrators/path.cpp``
    (including the order in which sampler dimensions are drawn), so on a scene without
    algebraic shapes it computes the same estimator as ``path``. Every ray query goes
    through :mod:`mitsuba_algebraic.plugin.tracing`, which culls each algebraic shape per ray
    by its world bounding box.

    ============== ====== ========= ================================================
    Parameter      Type   Default   Meaning
    ============== ====== ========= ================================================
    max_depth      int    -1        Longest path depth; -1 is infinite, 1 renders
                                    only directly visible emitters, 2 direct
                                    illumination, 0 a black image.
    rr_depth       int    5         Depth at which Russian roulette starts (>= 1).
    hide_emitters  bool   false     Hide directly visible emitters (area lights are
                                    skipped, the environment becomes transparent).
    ============== ====== ========= ================================================

    Invalid values raise ``ValueError`` (``max_depth`` < -1, ``rr_depth`` < 1); values
    of the wrong type raise ``TypeError``. Polarized variants are not supported.

    Example::

        {
            'type': 'scene',
            'integrator': {'type': 'algebraic_path', 'max_depth': 8},
            'sphere': {'type': 'algebraic', 'equation': 'x^2 + y^2 + z^2 - 1',
                       'bbox_min': [-1.1, -1.1, -1.1], 'bbox_max': [1.1, 1.1, 1.1]},
            # ... sensor, emitters, other shapes
        }
    """

    def __init__(self, props):
        super().__init__(props)
        self._media_warned = set()
        if mi.is_polarized:
            raise ValueError(f"algebraic_path does not support polarized variants "
                             f"(active variant: {mi.variant()})")
        max_depth = _get_int(props, "max_depth", settings.PATH_MAX_DEPTH)
        if max_depth < -1:
            raise ValueError(f"algebraic_path: 'max_depth' must be -1 (infinite) or >= 0, "
                             f"got {max_depth}")
        rr_depth = _get_int(props, "rr_depth", settings.PATH_RR_DEPTH)
        if rr_depth < 1:
            raise ValueError(f"algebraic_path: 'rr_depth' must be >= 1, got {rr_depth}")
        self.max_depth = _INFINITE_DEPTH if max_depth == -1 else max_depth
        self.rr_depth = rr_depth
        # Mitsuba's Properties already reject a non-boolean value here.
        self.hide_emitters = props.get("hide_emitters", False)

    def to_string(self):
        max_depth = -1 if self.max_depth == _INFINITE_DEPTH else self.max_depth
        return (f"AlgebraicPathIntegrator[max_depth = {max_depth}, rr_depth = {self.rr_depth}, "
                f"hide_emitters = {self.hide_emitters}]")

    def _warn_about_media(self, scene):
        """Log once per scene that participating media are ignored (as Mitsuba's ``path``)."""
        if id(scene) in self._media_warned:
            return
        media = [shape.id() for shape in scene.shapes()
                 if shape.interior_medium() is not None or shape.exterior_medium() is not None]
        if media:
            self._media_warned.add(id(scene))
            mi.Log(mi.LogLevel.Warn,
                   f"algebraic_path ignores participating media (as Mitsuba's 'path'): the media of "
                   f"{', '.join(repr(m) for m in media)} are not rendered; use 'prbvolpath', which sees "
                   f"algebraic shapes and their interior/exterior media.")

    @dr.syntax
    def _skip_area_emitters(self, scene, ray, si, shapes, active):
        """Continue camera rays through directly visible area emitters (``hide_emitters``).

        As ``skip_area_emitters`` in Mitsuba's ``integrator.cpp``, but the interaction is
        computed from the continued ray itself: ``path.cpp`` evaluates the continued ray's
        preliminary hit with the original camera ray, which puts hits on native spheres
        slightly off (measured: up to 0.15 per pixel at equal seeds behind an area light).
        """
        skip = active & si.is_valid() & (si.shape.emitter() != None)  # noqa: E711 (drjit)
        while skip:
            si_next = tracing.ray_intersect(scene, si.spawn_ray(ray.d), shapes, skip)
            si[skip] = si_next
            skip &= si.is_valid() & (si.shape.emitter() != None)  # noqa: E711
        return si

    @dr.syntax
    def sample(self, scene, sampler, ray, medium=None, active=True):
        if dr.hint(self.max_depth == 0, mode="scalar"):
            return mi.Spectrum(0), mi.Bool(False), []

        shapes = tracing.algebraic_shapes(scene)
        self._warn_about_media(scene)
        bsdf_ctx = mi.BSDFContext()

        # --------------------- Configure loop state ----------------------
        ray = mi.Ray3f(ray)
        throughput = mi.Spectrum(1)
        result = mi.Spectrum(0)
        eta = mi.Float(1)
        depth = mi.UInt32(0)
        active = mi.Bool(active)
        # With hide_emitters == False the environment is visible.
        valid_ray = mi.Bool((not self.hide_emitters) and scene.environment() is not None)
        prev_si = dr.zeros(mi.Interaction3f)
        prev_bsdf_pdf = mi.Float(1)
        prev_bsdf_delta = mi.Bool(True)

        si = tracing.ray_intersect(scene, ray, shapes, active)
        if dr.hint(self.hide_emitters, mode="scalar"):
            si = self._skip_area_emitters(scene, ray, si, shapes, active)

        while active:
            # ---------------------- Direct emission ----------------------
            ds = mi.DirectionSample3f(scene, si=si, ref=prev_si)
            em_pdf = dr.select(prev_bsdf_delta, 0,
                               scene.pdf_emitter_direction(prev_si, ds, ~prev_bsdf_delta))
            mis_bsdf = mis_weight(prev_bsdf_pdf, em_pdf)
            result = dr.fma(throughput, ds.emitter.eval(si, prev_bsdf_pdf > 0) * mis_bsdf, result)

            # Continue tracing the path at this point?
            active_next = (depth + 1 < self.max_depth) & si.is_valid()
            bsdf = si.bsdf(ray)

            # ---------------------- Emitter sampling ----------------------
            active_em = active_next & mi.has_flag(bsdf.flags(), mi.BSDFFlags.Smooth)
            ds, em_weight = scene.sample_emitter_direction(si, sampler.next_2d(), False, active_em)
            active_em &= ds.pdf != 0
            # Our own visibility test, so that algebraic shapes cast shadows.
            occluded = tracing.ray_test(scene, si.spawn_ray_to(ds.p), shapes, active_em)
            active_em &= ~occluded
            wo = si.to_local(ds.d)

            # ------ Evaluate BSDF * cos(theta) and sample direction -------
            sample_1 = sampler.next_1d()
            sample_2 = sampler.next_2d()
            bsdf_val, bsdf_pdf, bsdf_sample, bsdf_weight = bsdf.eval_pdf_sample(
                bsdf_ctx, si, wo, sample_1, sample_2)

            # --------------- Emitter sampling contribution ----------------
            mis_em = dr.select(ds.delta, 1, mis_weight(ds.pdf, bsdf_pdf))
            result[active_em] = dr.fma(throughput, bsdf_val * em_weight * mis_em, result)

            # ---------------------- BSDF sampling ----------------------
            ray = si.spawn_ray(si.to_world(bsdf_sample.wo))

            # ------ Update loop variables based on current interaction ------
            throughput *= bsdf_weight
            eta *= bsdf_sample.eta
            valid_ray |= (active & si.is_valid()
                          & ~mi.has_flag(bsdf_sample.sampled_type, mi.BSDFFlags.Null))
            prev_si = mi.Interaction3f(si)
            prev_bsdf_pdf = bsdf_sample.pdf
            prev_bsdf_delta = mi.has_flag(bsdf_sample.sampled_type, mi.BSDFFlags.Delta)

            # -------------------- Stopping criterion ---------------------
            depth[si.is_valid()] += 1
            throughput_max = dr.max(mi.unpolarized_spectrum(throughput))
            rr_prob = dr.minimum(throughput_max * dr.square(eta), 0.95)
            rr_active = depth >= self.rr_depth
            rr_continue = sampler.next_1d() < rr_prob
            throughput[rr_active] *= dr.rcp(dr.detach(rr_prob))
            active = active_next & (~rr_active | rr_continue) & (throughput_max != 0)

            si = tracing.ray_intersect(scene, ray, shapes, active)

        return dr.select(valid_ray, result, 0), valid_ray, []


class AlgebraicAOVIntegrator(mi.SamplingIntegrator):
    r"""AOV integrator ``algebraic_aov``: depth, normal and hit mask of the first hit.

    Like Mitsuba's ``aov`` integrator (``depth`` and ``sh_normal``/``geo_normal`` AOVs),
    but camera rays see algebraic shapes too, so comparison renders can use it.

    ========= ====== ========= ====================================================
    Parameter Type   Default   Meaning
    ========= ====== ========= ====================================================
    normal    string shading   ``shading`` (``si.sh_frame.n``) or ``geometric``
                               (``si.n``) normal in the normal channels.
    ========= ====== ========= ====================================================

    Output channels of ``mi.render`` (an ``hdrfilm`` with ``pixel_format`` ``rgb``;
    with ``rgba`` an alpha channel, the hit coverage, follows B):

    ===== ========== ==============================================================
    index name       value (pixel averages over the film's reconstruction filter)
    ===== ========== ==============================================================
    0-2   R, G, B    preview: 0.5 * normal + 0.5 on hits, 0 elsewhere (RGB variants)
    3     depth.T    ray distance t to the first hit (camera rays have unit
                     direction), 0 on a miss — Mitsuba ``aov`` ``depth``
    4-6   nn.X/Y/Z   world-space unit normal, 0 on a miss
    7     hit.H      1 where the camera ray hits a surface, 0 elsewhere
    ===== ========== ==============================================================

    Example::

        {'type': 'algebraic_aov', 'normal': 'geometric'}
    """

    def __init__(self, props):
        super().__init__(props)
        normal = props.get("normal", "shading")
        if normal not in settings.AOV_NORMALS:
            raise ValueError(f"algebraic_aov: 'normal' must be one of {settings.AOV_NORMALS}, "
                             f"got {normal!r}")
        self.normal = normal

    def aov_names(self):
        return ["depth.T", "nn.X", "nn.Y", "nn.Z", "hit.H"]

    def to_string(self):
        return f"AlgebraicAOVIntegrator[normal = {self.normal}]"

    def sample(self, scene, sampler, ray, medium=None, active=True):
        si = tracing.ray_intersect(scene, mi.Ray3f(ray), tracing.algebraic_shapes(scene), active)
        hit = si.is_valid()
        n = si.sh_frame.n if self.normal == "shading" else si.n
        n = dr.select(hit, n, 0)
        preview = mi.Spectrum(dr.select(hit, 0.5 * n + 0.5, 0)) if mi.is_rgb else mi.Spectrum(0)
        aovs = [dr.select(hit, si.t, 0), n.x, n.y, n.z, dr.select(hit, 1.0, 0.0)]
        return preview, hit, aovs


mi.register_integrator("algebraic_path", lambda props: AlgebraicPathIntegrator(props))
mi.register_integrator("algebraic_aov", lambda props: AlgebraicAOVIntegrator(props))
