"""Scene queries that see native Mitsuba geometry and ``algebraic`` shapes alike.

On Mitsuba 3.9.1 a Python shape is a :class:`mi.Mesh` holding one zero-area triangle:
the native ray tracer never reports a hit on it (checked for Embree in
tests/test_tracing.py; native hits on it are masked out anyway) and never calls Python
code. Integrators of this package therefore route every ray query through this module,
which merges ``scene.ray_intersect_preliminary`` / ``scene.ray_test`` with the
intersection routines of each :class:`~mitsuba_algebraic.plugin.shape.AlgebraicShape`.

The same functions back :mod:`mitsuba_algebraic.plugin.scene_api`, which installs them as
``mi.Scene``'s methods; here they call Mitsuba's native (C++) queries directly.
"""
import functools

import drjit as dr
import mitsuba as mi
import numpy as np

from . import shape_groups

VARIANT = mi.variant()

#: Attribute under which a patched method of ``mi.Scene`` (see
#: :mod:`mitsuba_algebraic.plugin.scene_api`) keeps Mitsuba's original method.
ORIGINAL = "_mitsuba_algebraic_original"


def native_method(cls, name):
    """Mitsuba's own ``cls.name``, also after :mod:`mitsuba_algebraic.plugin.scene_api` patched it."""
    method = getattr(cls, name)
    return getattr(method, ORIGINAL, method)


#: The classes whose methods :mod:`mitsuba_algebraic.plugin.scene_api` replaces.
_OWNERS = {"ray_intersect": "Scene", "ray_intersect_preliminary": "Scene", "ray_test": "Scene",
           "sample_emitter_direction": "Scene", "compute_surface_interaction": "PreliminaryIntersection3f"}


def native(name):
    """Mitsuba's native (C++) ``name`` of the active variant, e.g. ``native("ray_test")``:
    it sees native geometry only."""
    return native_method(getattr(mi, _OWNERS[name]), name)


def _shape_class():
    """The ``AlgebraicShape`` class of the shape module.

    Imported and looked up at call time: the shape module needs a Mitsuba variant at import, and
    ``mitsuba_algebraic.register()`` reloads it after a variant change, which rebinds the class.
    """
    from . import shape

    return shape.AlgebraicShape


class ShapeList(list):
    """The algebraic shapes of a scene together with their world bounding boxes.

    The boxes are read once, as Python floats, when the list is built (outside any
    symbolic loop): inside ``dr.while_loop`` a shape's JIT ``bbox()`` could not be
    evaluated, whereas literal boxes can be used freely. ``groups`` puts shapes that share
    a surface, method and object box together, to be traced by one kernel.
    """

    def __init__(self, shapes):
        super().__init__(shapes)
        self.boxes = {id(shape): _scalar_box(shape.bbox()) for shape in shapes}
        self._groups = None

    @property
    def groups(self):
        """The shapes in :class:`~mitsuba_algebraic.plugin.shape_groups.Group` s (built on first use)."""
        if self._groups is None:
            self._groups = shape_groups.groups(self, _world_boxes(self))
        return self._groups


def _scalar_box(box):
    """``((xmin, ymin, zmin), (xmax, ymax, zmax))`` as Python floats (evaluates JIT boxes)."""
    return tuple(tuple(float(dr.slice(c)) if dr.is_jit_v(c) else float(c) for c in corner)
                 for corner in (box.min, box.max))


def algebraic_shapes(scene):
    """The algebraic shapes of a scene, with their world boxes for per-ray culling.

    Call it once per render, outside symbolic loops (the integrators call it at the top of
    ``sample``) and pass the result to :func:`ray_intersect` / :func:`ray_test`.

    Parameters
    ----------
    scene : mi.Scene

    Returns
    -------
    ShapeList
        A list of ``AlgebraicShape`` in the order of ``scene.shapes()`` (empty if there
        are none), with the attribute ``boxes``.
    """
    cls = _shape_class()
    return ShapeList([shape for shape in scene.shapes() if isinstance(shape, cls)])


def _world_boxes(shapes):
    """World boxes of ``shapes``: cached on a ShapeList, else read now (outside loops only)."""
    cached = getattr(shapes, "boxes", {})
    return [cached.get(id(shape)) or _scalar_box(shape.bbox()) for shape in shapes]


def _not_algebraic(pi, shapes):
    """Mask of native hits that are not on an algebraic shape's placeholder triangle.

    Embree never reports the zero-area triangle (tests/test_tracing.py checks it);
    this guards against backends that might.
    """
    return _algebraic_index(pi, shapes, True) == 0


def _registry_id(shape):
    """Dr.Jit's registry id of ``shape`` (what a ``ShapePtr`` array holds), as an int."""
    return int(dr.reinterpret_array(mi.UInt32, mi.ShapePtr(shape))[0])


def _algebraic_index(pi, shapes, active):
    """Per lane: 1 + the index in ``shapes`` of the algebraic shape ``pi`` hit, 0 elsewhere.

    One gather from a table indexed by registry id, so the cost per lane does not grow
    with the number of shapes.
    """
    ids = [_registry_id(shape) for shape in shapes]
    table = np.zeros(max(ids) + 1, dtype=np.uint32)
    table[ids] = np.arange(1, len(ids) + 1, dtype=np.uint32)
    raw = dr.reinterpret_array(mi.UInt32, pi.shape)
    inside = mi.Bool(active) & (raw < len(table))
    return dr.gather(mi.UInt32, mi.UInt32(table), raw, inside)


def ray_intersect_preliminary(scene, ray, shapes, coherent=False, active=True):
    """Nearest preliminary hit among native geometry and algebraic shapes.

    Parameters
    ----------
    scene : mi.Scene
    ray : mi.Ray3f
        World-space rays; ``ray.maxt`` bounds the search.
    shapes : list of AlgebraicShape
        Usually ``algebraic_shapes(scene)``.
    coherent : bool or mi.Bool
        Passed to Mitsuba's native query.
    active : mi.Bool
        Lanes to trace.

    Returns
    -------
    mi.PreliminaryIntersection3f
        Native hits and algebraic hits (``shape`` = the AlgebraicShape), whichever is
        nearer; :func:`compute_surface_interaction` expands it.

    Notes
    -----
    Each algebraic shape is intersected only on lanes whose ray meets its world box
    before the nearest hit found so far (the box test is a cheap slab test, the shape's
    intersection a root search), and with ``maxt`` shortened to that hit; shapes sharing
    a surface, method and object box share one traced intersection
    (:mod:`mitsuba_algebraic.plugin.shape_groups`).
    """
    active = mi.Bool(active)
    pi = native("ray_intersect_preliminary")(scene, ray, coherent, active)
    if not shapes:
        return pi
    hit = active & pi.is_valid() & _not_algebraic(pi, shapes)
    pi.valid = hit
    pi.t = dr.select(hit, pi.t, dr.inf)
    for group in _groups(shapes):
        pi_group = group.ray_intersect_preliminary(ray, pi.t, active)
        pi[pi_group.is_valid()] = pi_group
    return pi


def _groups(shapes):
    groups = getattr(shapes, "groups", None)
    return groups if groups is not None else shape_groups.groups(shapes, _world_boxes(shapes))


def compute_surface_interaction(pi, ray, shapes, ray_flags=mi.RayFlags.All, active=True):
    """Expand preliminary hits of native and algebraic shapes into full interactions.

    Lanes on native shapes go to Mitsuba's own ``compute_surface_interaction``; lanes on
    an algebraic shape of ``shapes`` to its group's interaction (one call of the shape's
    method with each lane's transform, :meth:`.shape_groups.Group.compute_surface_interaction`),
    through one ``dr.switch`` over the groups: neither the traced code nor the cost per lane
    grows with the number of shapes of one kind. Differentiated shapes get one masked call
    each (see the comment in the body).

    Parameters
    ----------
    pi : mi.PreliminaryIntersection3f
    ray : mi.Ray3f
        The ray of ``pi``.
    shapes : list of AlgebraicShape
        The algebraic shapes ``pi.shape`` may point to.
    ray_flags : int
    active : mi.Bool

    Returns
    -------
    mi.SurfaceInteraction3f
    """
    active = mi.Bool(active) & pi.is_valid()
    if not shapes:
        return native("compute_surface_interaction")(pi, ray, ray_flags, active)
    index = _algebraic_index(pi, shapes, active)
    algebraic = index > 0
    si = native("compute_surface_interaction")(pi, ray, ray_flags, active & ~algebraic)
    if dr.grad_enabled([shape.differentiable_state() for shape in shapes]):
        # Differentiated shapes: one masked call per shape. Through a symbolic call (dr.switch),
        # forward-mode AD cannot follow the shape variables it captures implicitly (Dr.Jit raises),
        # and passing them as arguments breaks reverse mode inside prb's loop.
        for i, shape in enumerate(shapes):
            lanes = algebraic & (index == i + 1)
            si[lanes] = shape.compute_surface_interaction(ray, pi, ray_flags, lanes)
        return si
    # One callable per shape group (a group's shapes differ only by transform), so the dispatch does
    # not grow with the number of shapes of one kind.
    groups = _groups(shapes)
    position = {id(shape): i for i, shape in enumerate(shapes)}
    unit_of = np.zeros(len(shapes) + 1, dtype=np.uint32)
    member_of = np.zeros(len(shapes) + 1, dtype=np.uint32)
    for u, group in enumerate(groups):
        for k, shape in enumerate(group.shapes):
            unit_of[position[id(shape)] + 1], member_of[position[id(shape)] + 1] = u, k
    unit = dr.gather(mi.UInt32, mi.UInt32(unit_of), index, algebraic)
    member = dr.gather(mi.UInt32, mi.UInt32(member_of), index, algebraic)
    targets = [functools.partial(_group_interaction, group) for group in groups]
    if len(targets) == 1:
        si_shape = targets[0](ray, pi, ray_flags, algebraic, member)
    else:
        si_shape = dr.switch(unit, targets, ray, pi, ray_flags, algebraic, member)
    si[algebraic] = si_shape
    return si


def _group_interaction(group, ray, pi, ray_flags, active, member):
    if len(group.shapes) == 1:
        return group.shapes[0].compute_surface_interaction(ray, pi, ray_flags, active)
    return group.compute_surface_interaction(ray, pi, ray_flags, active, member)


def ray_intersect(scene, ray, shapes, active=True, ray_flags=mi.RayFlags.All, coherent=False):
    """Nearest surface interaction among native geometry and algebraic shapes.

    Parameters
    ----------
    scene : mi.Scene
    ray : mi.Ray3f
        World-space rays; ``ray.maxt`` bounds the search.
    shapes : list of AlgebraicShape
        Usually ``algebraic_shapes(scene)``, computed once per render (a plain list
        works too, but only outside symbolic loops: its boxes are read on each call).
    active : mi.Bool
        Lanes to trace.
    ray_flags : int
        Passed to native shapes (algebraic shapes compute every field).
    coherent : bool or mi.Bool

    Returns
    -------
    mi.SurfaceInteraction3f
        Full interaction of the nearest hit; invalid (``t = inf``) where nothing is hit.
    """
    pi = ray_intersect_preliminary(scene, ray, shapes, coherent, active)
    return compute_surface_interaction(pi, ray, shapes, ray_flags, active)


def ray_test(scene, ray, shapes, active=True):
    """Occlusion test of shadow rays against native geometry and algebraic shapes.

    Parameters
    ----------
    scene : mi.Scene
    ray : mi.Ray3f
        World-space shadow rays (e.g. ``si.spawn_ray_to(ds.p)``); occluders are
        searched in (0, ``ray.maxt``).
    shapes : list of AlgebraicShape
    active : mi.Bool

    Returns
    -------
    mi.Bool
        True on lanes where something blocks the ray.
    """
    active = mi.Bool(active)
    occluded = native("ray_test")(scene, ray, active)
    for group in _groups(shapes):
        # Lanes already occluded are skipped.
        occluded |= group.ray_test(ray, active & ~occluded)
    return occluded


def sample_emitter_direction(scene, ref, sample, shapes, active=True):
    """``scene.sample_emitter_direction(ref, sample, test_visibility=True)`` with shadows of
    algebraic shapes.

    Mitsuba tests visibility inside C++ (native geometry only); here the direction is
    sampled without it and the shadow ray goes through :func:`ray_test`. Occluded samples
    get zero weight and zero pdf, as in Mitsuba's ``Scene::sample_emitter_direction``.

    Returns
    -------
    (mi.DirectionSample3f, mi.Spectrum)
    """
    active = mi.Bool(active)
    ds, weight = native("sample_emitter_direction")(scene, ref, sample, False, active)
    occluded = ray_test(scene, ref.spawn_ray_to(ds.p), shapes, active & (ds.pdf != 0))
    weight[occluded] = 0
    ds.pdf[occluded] = 0
    return ds, weight
