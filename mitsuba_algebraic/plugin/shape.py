"""The Mitsuba shape plugin ``algebraic``: the zero set of a polynomial f(x, y, z) in a box or ball.

On Mitsuba 3.9.1 ``mi.Shape`` cannot be subclassed from Python, but ``mi.Mesh`` can. The shape
is therefore a mesh holding a single zero-area triangle (so Mitsuba's own ray tracing never
reports it, while the scene still has a valid acceleration structure and a bounding box that
covers the shape). The actual geometry is intersected by :func:`mitsuba_algebraic.intersect.intersect`
in object space; integrators written in Python reach it through :mod:`mitsuba_algebraic.plugin.scene_api`.
"""
import math
import weakref
from typing import NamedTuple, Optional

import drjit as dr
import mitsuba as mi
import numpy as np

from .. import intersect, settings
from ..intersect import bounds, march, methods, segments
from ..surfaces import parametric, parser, presets
from ..surfaces import polynomial as surface_module

#: The Mitsuba variant the class below was built against (see ``mitsuba_algebraic.register``).
VARIANT = mi.variant()

#: Scalar (non-object) parameters the plugin reads; anything else that is not a nested BSDF
#: or medium is rejected.
PARAMETERS = ("equation", "surface", "surface_degree", "bbox_min", "bbox_max", "clip_center", "clip_radius",
              "method") + methods.PARAMETERS + ("to_world", "flip_normals")

_FLOAT_TYPES = (mi.Properties.Type.Float, mi.Properties.Type.Integer)

#: Every live shape of this variant; :mod:`mitsuba_algebraic.plugin.scene_api` dispatches
#: ``PreliminaryIntersection3f.compute_surface_interaction`` over them.
LIVE = weakref.WeakSet()

#: Name of the one-value face attribute every shape carries: Mitsuba's loader merges meshes
#: sharing a BSDF (``merge`` shape, ``optimize=True``) but leaves meshes with attributes alone.
KEEP_ATTRIBUTE = "face_algebraic"

#: Names an equation parameter may not take: the plugin's own parameters and the keys the shape
#: (a Mesh) puts in ``mi.traverse``.
RESERVED_NAMES = PARAMETERS + ("bsdf", "interior", "exterior", "vertex_positions", "vertex_normals",
                               "vertex_texcoords", "faces", KEEP_ATTRIBUTE)


def _typed(props, name, types, default, what):
    """``props[name]`` if it has one of ``types`` (a TypeError naming it otherwise), else ``default``."""
    if name not in props:
        return default
    if props.type(name) not in types:
        raise TypeError(f"algebraic shape: parameter '{name}' must be {what}, got {props.type(name).name.lower()} "
                        f"{props.get(name)!r}")
    return props.get(name)


def _point(props, name):
    value = _typed(props, name, (mi.Properties.Type.Vector,), None, "a point (3 floats)")
    if value is None:
        return None
    value = tuple(float(c) for c in value)
    if not all(math.isfinite(c) for c in value):
        raise ValueError(f"algebraic shape: parameter '{name}' must be finite, got {value}")
    return value


def _to_scalar_transform(transform):
    """Mitsuba's property holds a double-precision transform; the variant works in single precision.

    The inverse is taken from the property (computed in double precision), not re-inverted in float.
    """
    return mi.ScalarTransform4f(mi.ScalarMatrix4f(transform.matrix), mi.ScalarMatrix4f(transform.inverse_transpose))


def _check_to_world(matrix):
    """Raise ``ValueError`` naming ``to_world`` unless the 4x4 ``matrix`` (as the variant holds it)
    is finite, affine and invertible with a condition number below
    ``settings.SHAPE_MAX_TRANSFORM_CONDITION``.

    Rays are intersected in object space through the inverse: a singular ``to_world`` (a zero
    scale) has none (Mitsuba then divides by zero and crashes), a NaN/inf entry hides the shape
    silently. A surface squashed to zero thickness is refused rather than drawn as nothing.
    """
    m = np.asarray(matrix, dtype=np.float64).reshape(4, 4)
    if not np.all(np.isfinite(m)):
        raise ValueError(f"algebraic shape: parameter 'to_world' must be finite, got {m.tolist()}")
    if not np.array_equal(m[3], [0.0, 0.0, 0.0, 1.0]):
        raise ValueError(f"algebraic shape: parameter 'to_world' must be affine (last row 0, 0, 0, 1), "
                         f"got {m.tolist()}")
    sv = np.linalg.svd(m[:3, :3], compute_uv=False)
    limit = settings.SHAPE_MAX_TRANSFORM_CONDITION
    # The inverse is applied in float32: its entries (1 / smallest singular value) must not overflow.
    if not (sv[-1] > 0.0 and sv[0] <= limit * sv[-1] and 1.0 / sv[-1] < float(np.finfo(np.float32).max)):
        raise ValueError(f"algebraic shape: parameter 'to_world' is singular or too ill-conditioned to invert "
                         f"in float32 (singular values of its linear part {sv.tolist()}; accepted: all > 0 with "
                         f"largest / smallest <= settings.SHAPE_MAX_TRANSFORM_CONDITION = {limit:g}); "
                         "a zero scale is not supported, remove the shape instead")


class Geometry(NamedTuple):
    """What an ``algebraic`` shape intersects, as plain values (:meth:`AlgebraicShape.geometry`)."""

    surface: surface_module.Surface
    bbox_min: Optional[tuple]
    bbox_max: Optional[tuple]
    clip_sphere: Optional[segments.Sphere]
    method: methods.Method
    to_world: np.ndarray  # 4x4 float64


class AlgebraicShape(mi.Mesh):
    r"""Algebraic surface ``algebraic``: the zero set f(x, y, z) = 0 of a polynomial in a region.

    Rays are transformed to object space (``to_world`` inverse, without renormalising the direction,
    so ray distances are unchanged), clipped to the region of interest (the box
    ``[bbox_min, bbox_max]`` or the ball of ``clip_radius`` about ``clip_center``) and the first
    root of f along the ray is found. By default by certified isolation
    (``root_finder="isolate"``, :mod:`mitsuba_algebraic.intersect.isolate`: f is interpolated in the
    Bernstein form with rigorous error bounds and subdivided until the first root is isolated;
    adaptive segments). The paper's methods ("Real-time rendering of algebraic surfaces") are
    selected with ``basis``: f restricted to the ray (or to each of its segments) is interpolated at
    Chebyshev–Lobatto nodes by a univariate polynomial of the surface's degree in that basis, which
    is then ray-marched for its first sign change (``basis="direct"`` marches f itself).

    Which method parameters apply (:mod:`mitsuba_algebraic.intersect.methods`; any other is refused, naming
    the root finders it belongs to): ``root_finder="isolate"``: ``segments``, ``segment_length``,
    ``max_segments`` (``basis`` may only be ``bernstein``); ``root_finder="march"`` with a fitted
    basis: ``basis``, ``segments``, ``segment_length``, ``max_segments``, ``step``;
    ``basis="direct"``: ``step``. Without ``root_finder`` the march is chosen when ``basis`` or
    ``step`` is given, else the isolator. ``method`` gives the same choice as one string.

    .. list-table::
       :header-rows: 1

       * - Parameter
         - Type
         - Description
       * - ``equation``
         - string
         - The polynomial in ``x``, ``y``, ``z`` (e.g. ``"x^2 + y^2 + z^2 - 1"``). Exactly one of
           ``equation`` and ``surface``.
       * - ``surface``
         - string
         - Name of a preset surface (see ``mitsuba_algebraic.surfaces.presets.names()``), e.g. ``"barth_sextic"``.
       * - ``surface_degree``
         - integer
         - Degree of presets whose degree is configurable (e.g. ``chmutov``); only with ``surface``.
       * - ``bbox_min``, ``bbox_max``
         - point
         - Region of interest in object space, a box. Presets give defaults; required with
           ``equation`` unless ``clip_radius`` is given. Must satisfy ``bbox_min < bbox_max`` in
           every coordinate.
       * - ``clip_radius``
         - float
         - Region of interest, a ball of this radius (> 0) instead of the box (a preset's default
           box is then unused); SURFER-style round cuts. Not together with ``bbox_min``/``bbox_max``.
       * - ``clip_center``
         - point
         - Centre of the ball (default 0, 0, 0); only with ``clip_radius``.
       * - ``root_finder``
         - string
         - ``isolate`` (the default: certified first-root isolation by Bernstein subdivision) or
           ``march`` (the paper's fixed-step march; the default when ``basis`` or ``step`` is given).
       * - ``segments``
         - string
         - How the clipped ray is split: with ``isolate`` ``adaptive`` (default: one fit, refit
           where a certificate fails), ``single`` or ``uniform``; with ``march`` ``single`` or
           ``uniform`` (default). Not with ``basis="direct"``.
       * - ``segment_length``
         - float
         - Length of a ``uniform`` segment in object-space units (default 1.0, the paper's), > 0;
           ``isolate`` or ``march``, not with ``segments="adaptive"``.
       * - ``max_segments``
         - integer
         - Largest number of ``uniform`` segments per ray (default 10, the paper's), ≥ 1; as
           ``segment_length``.
       * - ``basis``
         - string
         - ``march`` only: ``monomial``, ``bernstein``, ``lagrange``, ``chebyshev`` (default) or
           ``direct`` (march f itself, the paper's reference). With ``isolate`` only ``bernstein``
           (implied).
       * - ``step``
         - float
         - March step along the ray in object-space units (default 0.005, the paper's), > 0 and
           at least ``march.min_step`` of the box shrunk to the surface (``bounds.tight_box``): its
           diagonal / ``settings.MARCH_MAX_STEPS``; ``march`` only.
       * - ``method``
         - string
         - The method as one string instead of the parameters above,
           ``HEAD[/SEGMENTS][/KEY=VALUE...]`` (the ``compare`` command's specs), e.g. ``isolate``,
           ``chebyshev/uniform``, ``monomial/single``, ``direct/step=0.002``; scenes forward it
           from one ``<default>``.
       * - ``to_world``
         - transform
         - Object-to-world transform (default: identity); finite, affine and invertible in float32
           (condition number <= ``settings.SHAPE_MAX_TRANSFORM_CONDITION``), also when edited
           through ``mi.traverse``. A zero scale is refused.
       * - ``flip_normals``
         - boolean
         - Reverse the normal (default: false).
       * - *name*
         - float
         - An equation parameter: every identifier of ``equation`` other than ``x``, ``y``, ``z`` and
           the constants (e.g. ``R`` in ``x^2 + y^2 + z^2 - R^2``) needs a float property of that name;
           presets give defaults for theirs (``presets.PARAMETERS``: sphere ``radius``, torus ``R``,
           ``r``, kummer_quartic ``mu``). ``mi.traverse`` key ``<id>.<name>``, differentiable.
       * - (nested)
         - bsdf
         - The surface's BSDF, as for any shape. A nested ``emitter`` is not supported.

    The geometric normal is ``∇f / |∇f|`` from the analytic gradient: it points from the inside
    ``f < 0`` to the outside ``f > 0`` (for ``x^2 + y^2 + z^2 - 1`` outward, as Mitsuba's ``sphere``),
    which is what dielectrics use to tell inside from outside; ``flip_normals`` reverses it. At
    singular points (``∇f = 0``) the normal faces the incoming ray. ``uv`` is the spherical
    parameterisation of the object-space point about the region's centre (u: azimuth around z, v: polar
    angle from +z, both in [0, 1]); ``dp_du``/``dp_dv`` are the matching tangents on the surface.

    Differentiable: ``to_world`` and the equation parameters (``mi.traverse``). The root search runs
    detached; :meth:`compute_surface_interaction` re-attaches the hit distance by the implicit function
    theorem (one Newton step with zero primal correction), so t, p, n, uv and the frames carry
    interior derivatives; visibility (silhouettes) is not differentiated.

    Example (Python dict)::

        import mitsuba as mi
        mi.set_variant("llvm_ad_rgb")
        import mitsuba_algebraic
        shape = mi.load_dict({
            "type": "algebraic",
            "surface": "barth_sextic",  # its default box; the certified isolator by default
            "to_world": mi.ScalarTransform4f().rotate([1, 0, 0], -90),
            "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.7, 0.5, 0.3]}},
        })

    Example (XML)::

        <shape type="algebraic">
            <string name="equation" value="x^2 + y^2 - z^2 - 0.1"/>
            <float name="clip_radius" value="1.5"/>            <!-- a ball about the origin -->
            <string name="basis" value="chebyshev"/>           <!-- the paper's march -->
            <string name="segments" value="uniform"/>
            <bsdf type="diffuse"/>
        </shape>
    """

    def __init__(self, props):
        name = props.id() or "algebraic"
        if not dr.is_jit_v(mi.Float):
            jit = [v for v in mi.variants() if v.startswith(settings.JIT_VARIANT_PREFIXES)]
            raise ValueError(f"algebraic shape: the active variant {mi.variant()!r} is not supported; use a JIT "
                             f"variant: {', '.join(jit)}")
        self._parametric, defaults = self._read_parametric(props)
        self._check_properties(props, self._parametric)
        mi.Mesh.__init__(self, name, 3, 1, props)
        self.add_attribute(KEEP_ATTRIBUTE, 1, [1.0])
        LIVE.add(self)
        if self._parametric is None:
            self.surface = self._read_surface(props)
            self._values = {}
        else:
            self._values = self._read_values(props, self._parametric, defaults)
            self.surface = self._instantiate()
        self.preset = props.get("surface") if "surface" in props else None
        self.bbox_min, self.bbox_max, self.clip_sphere = self._read_region(props, self.surface)
        self.method = self._read_method(props)
        if hasattr(self.method, "step"):
            try:
                march.check_step(self.method.step, *bounds.tight_box(self.surface, *self.region_box()))
            except ValueError as error:
                raise ValueError(f"algebraic shape: parameter 'step': {error}") from error
        self.flip_normals = bool(_typed(props, "flip_normals", (mi.Properties.Type.Bool,), False, "a boolean"))
        to_world = _typed(props, "to_world", (mi.Properties.Type.Transform,), None, "a transform")
        self.to_world = mi.Transform4f(_to_scalar_transform(to_world) if to_world is not None
                                       else mi.ScalarTransform4f())
        self._update_transform()
        self._valid_to_world = mi.Transform4f(self.to_world)

    # ------------------------------------------------------------------ parameters
    @staticmethod
    def _check_properties(props, parametric_surface):
        """Reject unknown parameters and unsupported nested objects before Mitsuba attaches them."""
        names = parametric_surface.names if parametric_surface is not None else ()
        unknown = []
        for key in props.keys():
            if props.type(key) == mi.Properties.Type.Object:
                obj = props.get(key)
                if isinstance(obj, mi.Emitter):
                    raise ValueError(f"algebraic shape: a nested emitter ('{key}') is not supported; area lights "
                                     "on algebraic surfaces are not implemented (use a native emitter shape)")
                if isinstance(obj, mi.Sensor):
                    raise ValueError(f"algebraic shape: a nested sensor ('{key}') is not supported")
                if not isinstance(obj, (mi.BSDF, mi.Medium)):
                    raise ValueError(f"algebraic shape: unsupported nested object '{key}' ({type(obj).__name__}); "
                                     "accepted: a bsdf (and interior/exterior media)")
            elif key not in PARAMETERS and key not in names:
                unknown.append(key)
        floats = [k for k in unknown if props.type(k) in _FLOAT_TYPES]
        if floats:
            uses = (f"the equation's parameters are {', '.join(names)}" if names
                    else "the equation has no parameters")
            raise ValueError(f"algebraic shape: float parameter(s) {', '.join(repr(k) for k in floats)} not used by "
                             f"the equation ({uses}; accepted parameters: {', '.join(PARAMETERS)})")
        if unknown:
            raise ValueError(f"algebraic shape: unknown parameter(s) {', '.join(repr(k) for k in unknown)}; "
                             f"accepted parameters: {', '.join(PARAMETERS)} and a nested bsdf")

    @staticmethod
    def _read_method(props):
        string, integer = (mi.Properties.Type.String,), (mi.Properties.Type.Integer,)
        kinds = dict(basis=(string, "a string"), segments=(string, "a string"),
                     segment_length=(_FLOAT_TYPES, "a float"), max_segments=(integer, "an integer"),
                     step=(_FLOAT_TYPES, "a float"), root_finder=(string, "a string"))
        args = {key: _typed(props, key, types, None, what) for key, (types, what) in kinds.items() if key in props}
        for key in ("segment_length", "step"):
            if key in args:
                args[key] = float(args[key])
        spec = _typed(props, "method", string, None, "a string")
        if spec is not None:
            if args:
                raise ValueError(f"algebraic shape: give the method either as 'method' ({spec!r}) or as the "
                                 f"parameters {', '.join(methods.PARAMETERS)}, not both (got {', '.join(args)})")
            try:
                return methods.parse(spec)
            except ValueError as error:
                raise ValueError(f"algebraic shape: parameter 'method': {error}") from error
        try:
            # The option types validate choices (the registries' names) and ranges, and hold the
            # defaults (settings.DEFAULT_*); no method parameter gives the certified isolator.
            return methods.method_from(**args)
        except (TypeError, ValueError) as error:
            raise type(error)(f"algebraic shape: {str(error).removeprefix('Method: ')}") from error

    @staticmethod
    def _read_parametric(props):
        """``(ParametricSurface, defaults)`` for an equation or preset with named parameters, else ``(None, {})``."""
        string = (mi.Properties.Type.String,)
        equation = _typed(props, "equation", string, None, "a string")
        preset = _typed(props, "surface", string, None, "a string")
        degree = _typed(props, "surface_degree", (mi.Properties.Type.Integer,), None, "an integer")
        try:
            if (equation is None) == (preset is None) or (equation is not None and degree is not None):
                raise ValueError("invalid combination")
            if preset is not None:
                return presets.parametric(preset, degree=degree)
            surface = parametric.ParametricSurface.from_equation(equation, name=props.id())
        except ValueError:
            AlgebraicShape._read_surface(props)  # raises the error message naming the parameter
            raise
        if not surface.names:
            return None, {}
        clash = [n for n in surface.names if n in RESERVED_NAMES]
        if clash:
            raise ValueError(f"algebraic shape: equation parameter name(s) {', '.join(map(repr, clash))} collide with "
                             f"the shape's own parameters ({', '.join(RESERVED_NAMES)}); rename them in 'equation'")
        return surface, {}

    @staticmethod
    def _read_values(props, surface, defaults):
        """One opaque width-1 ``mi.Float`` per equation parameter (a float property, else the preset default)."""
        values, missing = {}, []
        for n in surface.names:
            if n in props:
                value = _typed(props, n, _FLOAT_TYPES, None, "a float (an equation parameter)")
            elif n in defaults:
                value = defaults[n]
            else:
                missing.append(n)
                continue
            if not math.isfinite(float(value)):
                raise ValueError(f"algebraic shape: equation parameter '{n}' must be finite, got {value!r}")
            values[n] = dr.opaque(mi.Float, float(value))
        if missing:
            raise ValueError(f"algebraic shape: equation parameter(s) {', '.join(map(repr, missing))} have no value; "
                             "give each as a float property of the same name, e.g. "
                             f"<float name=\"{missing[0]}\" value=\"1\"/> or \"{missing[0]}\": 1.0")
        return values

    def _instantiate(self):
        """The detached search surface at the current parameter values (opaque Float64 coefficients)."""
        try:
            surface = self._parametric.surface(self._values, dr.float64_array_t(mi.Float))
        except ValueError as error:
            raise ValueError(f"algebraic shape '{self.id()}': {error}") from error
        return surface

    @staticmethod
    def _read_surface(props):
        string = (mi.Properties.Type.String,)
        equation = _typed(props, "equation", string, None, "a string")
        preset = _typed(props, "surface", string, None, "a string")
        degree = _typed(props, "surface_degree", (mi.Properties.Type.Integer,), None, "an integer")
        if (equation is None) == (preset is None):
            raise ValueError("algebraic shape: give exactly one of the parameters 'equation' (a polynomial in x, y, z) "
                             f"and 'surface' (a preset: {', '.join(presets.names())})")
        if equation is not None:
            if degree is not None:
                raise ValueError("algebraic shape: parameter 'surface_degree' only applies to a preset 'surface', "
                                 "not to an 'equation'")
            if not equation.strip():
                raise ValueError("algebraic shape: parameter 'equation' is empty")
            try:
                return surface_module.Surface.from_equation(equation, name=props.id())
            except ValueError as error:
                raise ValueError(f"algebraic shape: parameter 'equation' ({parser.excerpt(equation)}): "
                                 f"{error}") from error
        try:
            return presets.get(preset, degree=degree)
        except ValueError as error:
            what = "surface_degree" if degree is not None and preset in presets.names() else "surface"
            raise ValueError(f"algebraic shape: parameter '{what}': {error}") from error

    @staticmethod
    def _read_region(props, surface):
        """``(bbox_min, bbox_max, None)`` for a box, ``(None, None, segments.Sphere)`` for a ball."""
        radius = _typed(props, "clip_radius", _FLOAT_TYPES, None, "a float")
        center = _point(props, "clip_center")
        if radius is None:
            if center is not None:
                raise ValueError("algebraic shape: parameter 'clip_center' needs 'clip_radius' (the spherical "
                                 "region of interest)")
            return AlgebraicShape._read_box(props, surface) + (None,)
        given = [key for key in ("bbox_min", "bbox_max") if key in props]
        if given:
            raise ValueError(f"algebraic shape: give the region of interest either as a box ('bbox_min', "
                             f"'bbox_max') or as a sphere ('clip_radius', 'clip_center'), not both (got "
                             f"{', '.join(given)} and 'clip_radius')")
        radius = float(radius)
        if not (math.isfinite(radius) and radius > 0):
            raise ValueError(f"algebraic shape: parameter 'clip_radius' must be a positive finite float, got {radius}")
        return None, None, segments.Sphere(center if center is not None else (0.0, 0.0, 0.0), radius)

    @staticmethod
    def _read_box(props, surface):
        lo, hi = _point(props, "bbox_min"), _point(props, "bbox_max")
        default = surface.bbox
        for key, value in (("bbox_min", lo), ("bbox_max", hi)):
            if value is None and default is None:
                raise ValueError(f"algebraic shape: parameter '{key}' is required with an 'equation' "
                                 "(the region of interest in object space), unless 'clip_radius' gives a sphere")
        lo = lo if lo is not None else tuple(float(c) for c in default[0])
        hi = hi if hi is not None else tuple(float(c) for c in default[1])
        if not all(a < b for a, b in zip(lo, hi)):
            raise ValueError(f"algebraic shape: empty or inverted box: parameters 'bbox_min' {lo} and 'bbox_max' "
                             f"{hi} must satisfy bbox_min < bbox_max in every coordinate")
        return lo, hi

    # ------------------------------------------------------------------ transform
    def _update_transform(self):
        """Check ``to_world`` (see :func:`_check_to_world`), cache the world-to-object transform and the
        world box; span the placeholder triangle over it."""
        _check_to_world(self.to_world.matrix)
        if not dr.grad_enabled(self.to_world):
            # As Mitsuba's native shapes: a new transform must not be baked into kernels as literals.
            dr.make_opaque(self.to_world)
        self._to_object = self.to_world.inverse()
        matrix = np.array(self.to_world.matrix, dtype=np.float64).reshape(4, 4)
        lo, hi = self.region_box()
        corners = np.array(np.meshgrid(*zip(lo, hi), indexing="ij")).reshape(3, -1)
        world = matrix[:3, :3] @ corners + matrix[:3, 3:]
        lo, hi = world.min(axis=1).tolist(), world.max(axis=1).tolist()
        # Cached: bbox() is called inside the integrators' symbolic loops, where reductions are not allowed.
        self._world_bbox = mi.BoundingBox3f(mi.Point3f(*lo), mi.Point3f(*hi))
        #: The same box as opaque arrays, for the per-ray culling in tracing (literals would
        #: recompile every kernel after each edit of to_world).
        self.opaque_world_box = (dr.opaque(mi.Vector3f, lo), dr.opaque(mi.Vector3f, hi))
        # A zero-area triangle (v2 == v0) from the box's min to max corner: Mitsuba never reports a
        # hit on it, but the scene's bounding box (used by environment emitters) covers the shape.
        params = mi.traverse(self)
        params["vertex_positions"] = mi.Float(lo + hi + lo)
        params["faces"] = mi.UInt32([0, 1, 2])
        params.update()

    def traverse(self, callback):
        # Moving the surface or changing its parameters moves silhouettes: differentiable and
        # discontinuous, as the to_world of Mitsuba's native shapes.
        flags = mi.ParamFlags.Differentiable | mi.ParamFlags.Discontinuous
        callback.put("to_world", self.to_world, flags)
        for name, value in self._values.items():
            callback.put(name, value, flags)
        super().traverse(callback)

    def parameters_changed(self, keys=()):
        if "to_world" in keys:
            try:
                self._update_transform()
            except ValueError:
                # Keep the shape renderable with its last valid transform, restored in place: the
                # scene parameters hold a reference to self.to_world and write into it.
                mi.set_property(self.to_world, self._valid_to_world)
                self._update_transform()
                raise
            self._valid_to_world = mi.Transform4f(self.to_world)
        changed = [k for k in keys if k in self._values]
        for name in changed:
            value = self._values[name]
            if dr.width(value) != 1:
                raise ValueError(f"algebraic shape '{self.id()}': equation parameter '{name}' must be a single "
                                 f"value (width 1), got width {dr.width(value)}")
            # A literal would be baked into the traced code: every new value would recompile. (Only
            # the AD step reads the values, the search reads opaque coefficients; an AD-attached value
            # is left alone: making it opaque would add an AD edge outside prb's isolate_grad scope.)
            if not dr.grad_enabled(value):
                dr.make_opaque(value)
        if changed:
            self.surface = self._instantiate()
        super().parameters_changed([k for k in keys if k not in self._values])

    def bbox(self):
        """World-space bounding box of the shape's region under ``to_world`` (an ``mi.BoundingBox3f``)."""
        return self._world_bbox

    def geometry(self):
        """The shape's surface, region, method and ``to_world`` (a 4x4 float64 array) as a
        :class:`Geometry`: what tools outside the plugin (e.g. :mod:`mitsuba_algebraic.evidence.compare`)
        need to intersect it themselves. Outside symbolic loops only (reads the transform)."""
        matrix = np.array(self.to_world.matrix, dtype=np.float64).reshape(4, 4)
        return Geometry(self.surface, self.bbox_min, self.bbox_max, self.clip_sphere, self.method, matrix)

    def region_box(self):
        """Object-space box ``(lo, hi)`` that holds the region of interest (the box, or the sphere's)."""
        if self.clip_sphere is None:
            return self.bbox_min, self.bbox_max
        c, r = self.clip_sphere
        return tuple(x - r for x in c), tuple(x + r for x in c)

    def region_center(self):
        """Object-space centre of the region of interest (the uv parameterisation's centre)."""
        if self.clip_sphere is not None:
            return tuple(self.clip_sphere.center)
        return tuple((a + b) / 2 for a, b in zip(self.bbox_min, self.bbox_max))

    # ------------------------------------------------------------------ ray queries
    def _intersect(self, ray, active):
        """First hit ``(t, hit)`` of world rays, found in object space; ``d`` is not renormalised
        there, so the object-space t is the world-space t."""
        # The root search is never differentiated (nor recorded on the AD tape): its t is piecewise
        # constant in the parameters; compute_surface_interaction attaches the derivative (IFT).
        with dr.suspend_grad():
            o = self._to_object @ ray.o
            d = self._to_object @ ray.d
            t, hit = intersect.intersect(self.surface, self.method, o, d, ray.maxt, self.bbox_min, self.bbox_max,
                                         active, sphere=self.clip_sphere)
            hit = hit & active & (t <= ray.maxt)
            return dr.select(hit, t, dr.inf), hit

    def differentiable_state(self):
        """The variables the interaction is differentiated by: ``(to_world matrix, its inverse transpose,
        equation parameter values)``. Callers that dispatch ``compute_surface_interaction`` through a
        symbolic call (``dr.switch``) pass it as an argument (``state=``): forward-mode AD cannot follow
        variables a symbolic call captures implicitly."""
        return self.to_world.matrix, self.to_world.inverse_transpose, tuple(self._values.values())

    def _unpack(self, state):
        """``(to_world, to_object, values)`` from :meth:`differentiable_state`'s tuple (None: the attributes)."""
        if state is None:
            return self.to_world, self._to_object, self._values
        to_world = mi.Transform4f(state[0], state[1])
        return to_world, to_world.inverse(), dict(zip(self._values, state[2]))

    def _attached_surface(self, values):
        """The surface whose coefficients carry the gradients of the equation parameters (if any has them)."""
        if self._parametric is not None and dr.grad_enabled(list(values.values())):
            return self._parametric.attached(self.surface, values)
        return self.surface

    def _attach_distance(self, ray, t, surface, valid, to_world, to_object):
        """``t`` with the derivative of the root by the implicit function theorem; primal value unchanged.

        For ``g(t; theta) = f(o + t d; theta)``, ``o`` and ``d`` the object-space ray (through the
        attached world-to-object transform), one Newton step ``t - (g - detach(g)) / detach(g')``
        at the detached root has the value ``t`` and the derivative ``dt = -dg / g'`` with
        ``g' = grad f . d``. Where ``g'`` is 0 (a tangent ray, a singular point) the derivative is
        unbounded and left at 0.
        """
        if not dr.grad_enabled(ray, to_world) and surface is self.surface:
            return t
        o = to_object @ ray.o
        d = to_object @ ray.d
        po = o + dr.detach(t) * d
        g = surface.evaluate(po.x, po.y, po.z)
        slope = dr.detach(dr.dot(mi.Vector3f(*self.surface.gradient(*dr.detach(po))), dr.detach(d)))
        ok = valid & (slope != 0)
        return dr.select(ok, t - (g - dr.detach(g)) / dr.select(ok, slope, 1.0), t)

    def ray_intersect_preliminary(self, ray, prim_index=0, active=True):
        """First intersection of world-space rays with the surface.

        Parameters
        ----------
        ray : mi.Ray3f
            World-space rays; hits are searched in ``(0, ray.maxt]`` inside the region of interest.
        prim_index : int
            Ignored (the shape has one primitive); kept for Mitsuba's Python-shape signature.
        active : mi.Bool
            Lanes to trace.

        Returns
        -------
        mi.PreliminaryIntersection3f
            ``t`` (+inf on a miss), ``valid`` (the hit mask, what ``is_valid()`` returns on
            Mitsuba 3.9.1), ``shape`` = this shape on hits, ``prim_index`` 0.
        """
        t, hit = self._intersect(ray, mi.Bool(active))
        pi = dr.zeros(mi.PreliminaryIntersection3f)
        pi.t = t
        pi.valid = hit
        pi.prim_uv = mi.Point2f(0.0)
        pi.prim_index = mi.UInt32(0)
        pi.shape_index = mi.UInt32(0)
        pi.shape = dr.select(hit, mi.ShapePtr(self), dr.zeros(mi.ShapePtr))
        return pi

    def ray_test(self, ray, active=True):
        """Whether world-space rays hit the surface within ``ray.maxt`` (an ``mi.Bool``)."""
        return self._intersect(ray, mi.Bool(active))[1]

    def compute_surface_interaction(self, ray, pi, ray_flags=mi.RayFlags.All, active=True, state=None):
        """Full surface interaction at the preliminary hit ``pi`` of ``ray``.

        Every field is computed regardless of ``ray_flags`` (all of them are cheap next to the
        intersection itself). Lanes that are inactive or missed get ``t = inf`` and no shape.

        Returns
        -------
        mi.SurfaceInteraction3f
            ``p = ray(t)``; ``n`` = world-space normalised analytic gradient (see the class notes for
            its orientation); ``sh_frame = Frame3f(n)``; spherical ``uv`` with tangents ``dp_du``,
            ``dp_dv``; ``wi`` in the local frame; ``time``, ``wavelengths``, ``shape``, ``prim_index``.
        """
        valid = mi.Bool(active) & dr.isfinite(pi.t)
        to_world, to_object, values = self._unpack(state)
        surface = self._attached_surface(values)
        t = self._attach_distance(ray, dr.detach(dr.select(valid, pi.t, 0.0)), surface, valid, to_world, to_object)
        p = ray(t)
        po = to_object @ p
        grad = mi.Vector3f(*surface.gradient(po.x, po.y, po.z))

        n = dr.normalize(mi.Vector3f(to_world @ mi.Normal3f(grad)))
        degenerate = ~dr.all(dr.isfinite(n)) | (dr.squared_norm(grad) == 0)
        n = dr.select(degenerate, -ray.d, n)
        if self.flip_normals:
            n = -n

        # Spherical parameterisation about the region's centre (object space).
        centre = mi.Point3f(*self.region_center())
        q = po - centre
        r = dr.norm(q)
        r_xy = dr.norm(mi.Point2f(q.x, q.y))
        phi = dr.atan2(q.y, q.x)
        theta = dr.atan2(r_xy, q.z)
        uv = mi.Point2f(phi * dr.inv_two_pi + 0.5, theta * dr.inv_pi)
        sin_t, cos_t = dr.sincos(theta)
        sin_p, cos_p = dr.sincos(phi)
        radial = mi.Vector3f(sin_t * cos_p, sin_t * sin_p, cos_t)
        du = mi.Vector3f(-r_xy * sin_p, r_xy * cos_p, 0.0) * dr.two_pi
        dv = mi.Vector3f(r * cos_t * cos_p, r * cos_t * sin_p, -r * sin_t) * dr.pi
        # Move along the sphere's tangents, then radially back onto the surface: the tangent
        # vectors of p(u, v) on the surface. Where the surface is almost radial (grazing),
        # project orthogonally instead of dividing by ~0.
        n_obj = dr.normalize(grad)
        n_radial = dr.dot(n_obj, radial)
        radial_ok = dr.abs(n_radial) > settings.SHAPE_RADIAL_TANGENT_EPS
        along = dr.select(radial_ok, radial, n_obj)
        denom = dr.select(radial_ok, n_radial, 1.0)
        du = du - along * (dr.dot(n_obj, du) / denom)
        dv = dv - along * (dr.dot(n_obj, dv) / denom)
        du = dr.select(degenerate, 0.0, du)
        dv = dr.select(degenerate, 0.0, dv)

        si = dr.zeros(mi.SurfaceInteraction3f, dr.width(ray))
        si.t = dr.select(valid, t, dr.inf)
        si.p = p
        si.n = mi.Normal3f(n)
        si.uv = uv
        si.dp_du = to_world @ du
        si.dp_dv = to_world @ dv
        # Shading frame aligned with dp_du (as Mitsuba's initialize_sh_frame), so anisotropic
        # BSDFs follow the parameterisation; any frame about n where dp_du vanishes (poles).
        s_axis = si.dp_du - n * dr.dot(n, si.dp_du)
        frame = mi.Frame3f(n)
        s_ok = dr.squared_norm(s_axis) > 0
        frame.s = dr.select(s_ok, dr.normalize(s_axis), frame.s)
        frame.t = dr.select(s_ok, dr.cross(n, frame.s), frame.t)
        si.sh_frame = frame
        si.wi = si.to_local(-ray.d)
        si.time = ray.time
        si.wavelengths = ray.wavelengths
        si.prim_index = mi.UInt32(0)
        si.shape = dr.select(valid, mi.ShapePtr(self), dr.zeros(mi.ShapePtr))
        return si

    # ------------------------------------------------------------------ printing
    def to_string(self):
        s = self.surface
        source = f'surface = "{self.preset}"' if self.preset else f'equation = "{s.equation}"'
        region = (f"bbox_min = {list(self.bbox_min)}, bbox_max = {list(self.bbox_max)}" if self.clip_sphere is None
                  else f"clip_center = {list(self.clip_sphere.center)}, clip_radius = {self.clip_sphere.radius}")
        method = ", ".join(f"{k} = {v}" for k, v in self.method.parameters().items())
        lines = [
            "AlgebraicShape[",
            f"  id = \"{self.id()}\",",
            f"  {source},",
            f"  degree = {s.degree},",
            f"  {region},",
            f"  {method},",
            f"  flip_normals = {self.flip_normals},",
            *([f"  parameters = {dict((n, float(v[0])) for n, v in self._values.items())},"] if self._values else []),
            "  to_world = " + str(self.to_world).replace("\n", "\n  ") + ",",
            "  bsdf = " + str(self.bsdf()).replace("\n", "\n  "),
            "]",
        ]
        return "\n".join(lines)


mi.register_shape("algebraic", lambda props: AlgebraicShape(props))
