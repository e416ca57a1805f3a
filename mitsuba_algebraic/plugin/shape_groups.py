"""Algebraic shapes that share a surface, a method and an object region, traced by one kernel.

A scene query unrolls one copy of a shape's intersection (a root search with its own loops)
per shape, so with many shapes the traced code, the kernel's compile time and its run time
grow with their number. Shapes that differ only in ``to_world`` (and BSDF, normals
orientation, id) need one copy: a symbolic loop over the group's shapes gathers each one's
world-to-object transform and world box from arrays, and each ray runs the shared
intersection only for the shapes whose box it meets before its nearest hit so far (it skips
to the next such box with slab tests alone, whole clusters of ~sqrt(n) neighbouring shapes at a
time where it misses their union box). The code is traced once per group, whatever
its size; a ray's cost is about 2 sqrt(n) slab tests plus one root search per box it meets.

Two surfaces are the same if their terms and their values at fixed points agree (so named
parameters with different values never share a group); the method and the object box must
be equal. A group of one shape goes through the shape's own ``ray_intersect_preliminary`` /
``ray_test``.
"""
import math
import weakref

import drjit as dr
import mitsuba as mi
import numpy as np

from .. import intersect

VARIANT = mi.variant()

#: Points (object space, scaled into the box) at which surfaces are compared.
_PROBES = np.array([[0.137, 0.781, 0.412], [0.593, 0.254, 0.968], [0.846, 0.619, 0.073],
                    [0.312, 0.047, 0.557], [0.705, 0.903, 0.286]])


def slab_lanes(lo, hi, ray, tmax, active):
    """Lanes whose ray segment [0, tmax] overlaps the world box [lo, hi] (slab test).

    Written out rather than ``mi.BoundingBox3f.ray_intersect``: that binding is shared by
    the variants of one backend and accepts only the ``Ray3f`` of the variant imported
    first (an ``llvm_ad_mono`` ray fails on it after ``llvm_ad_rgb``).
    """
    o, d = mi.Vector3f(ray.o), mi.Vector3f(ray.d)
    d_rcp = dr.rcp(d)
    t1, t2 = (lo - o) * d_rcp, (hi - o) * d_rcp
    t_near = dr.max(dr.minimum(t1, t2))
    t_far = dr.min(dr.maximum(t1, t2))
    # Axis-parallel rays: inside the slab, or no hit (as Mitsuba's BoundingBox::ray_intersect).
    parallel_ok = dr.all((d != 0) | ((o > lo) & (o < hi)))
    return active & parallel_ok & (t_far >= t_near) & (t_far >= 0) & (t_near <= tmax)


def _morton_order(centres):
    """Indices sorting ``centres`` (n × 3) along a Morton (Z-order) curve of their bounding box."""
    lo, hi = centres.min(axis=0), centres.max(axis=0)
    cells = ((centres - lo) / np.where(hi > lo, hi - lo, 1.0) * 1023).astype(np.uint64)
    code = np.zeros(len(centres), dtype=np.uint64)
    for bit in range(10):
        for axis in range(3):
            code |= ((cells[:, axis] >> np.uint64(bit)) & np.uint64(1)) << np.uint64(3 * bit + axis)
    return np.argsort(code, kind="stable")


def _surface_key(shape):
    """What must agree for two shapes to share a kernel; unique per shape if unknown."""
    if to_object_rows(shape) is None:
        return ("unique", id(shape))
    surface = shape.surface
    lo, hi = (np.array(corner) for corner in shape.region_box())
    points = lo + _PROBES * (hi - lo)
    try:
        values = surface.evaluate(points[:, 0], points[:, 1], points[:, 2])
        fingerprint = tuple(float(v) for v in np.asarray(values, dtype=np.float64))
        terms = repr(getattr(surface, "terms", None))
    except (TypeError, ValueError, RuntimeError):
        return ("unique", id(shape))
    return (terms, fingerprint, surface.degree, shape.method, shape.region_box(), shape.clip_sphere,
            shape.flip_normals)


#: shape -> (JIT indices of its to_world matrix, world-to-object rows as float64).
_ROWS = weakref.WeakKeyDictionary()


def to_object_rows(shape):
    """The top 3 rows of the shape's world-to-object matrix (float64 inverse of ``to_world``),
    cached; None where they cannot be read now.

    Reading a JIT transform is not possible inside some symbolic loops (a variable with
    pending side effects of the render cannot be evaluated there): the rows are cached when
    first read (at load, see :mod:`mitsuba_algebraic.plugin.loading`, and on every query outside
    loops), keyed by the JIT variables of ``to_world`` so an edit is noticed. A shape whose
    rows cannot be read is traced on its own.
    """
    matrix = shape.to_world.matrix
    key = tuple(matrix[i][j].index for i in range(4) for j in range(4))
    cached = _ROWS.get(shape)
    if cached is not None and cached[0] == key:
        return cached[1]
    try:
        rows = np.linalg.inv(np.array(matrix, dtype=np.float64).reshape(4, 4))[:3].ravel()
    except RuntimeError:
        return None
    _ROWS[shape] = (key, rows)
    return rows


class Group:
    """Shapes intersected by one traced kernel.

    Parameters
    ----------
    shapes : list of AlgebraicShape
        Sharing :func:`_surface_key`.
    boxes : list of ((3 floats), (3 floats))
        Their world boxes.
    """

    def __init__(self, shapes, boxes):
        corners = np.array([list(lo) + list(hi) for lo, hi in boxes], dtype=np.float64)
        # Spatial order (Morton code of the box centres), so consecutive shapes form compact clusters.
        order = _morton_order(0.5 * (corners[:, :3] + corners[:, 3:]))
        self.shapes = [shapes[i] for i in order]
        self.boxes = [boxes[i] for i in order]
        corners = corners[order]
        first = self.shapes[0]
        self.surface, self.method = first.surface, first.method
        self.bbox_min, self.bbox_max, self.sphere = first.bbox_min, first.bbox_max, first.clip_sphere
        rows = np.array([to_object_rows(shape) for shape in self.shapes])
        self._rows = [mi.Float(rows[:, c]) for c in range(12)]
        self._corners = [mi.Float(corners[:, c]) for c in range(6)]
        # Clusters of ~sqrt(n) consecutive shapes with their union boxes: a ray skips a missed
        # cluster with one slab test (about 2 sqrt(n) tests per ray instead of n).
        n = len(self.shapes)
        self.cluster_size = max(1, math.isqrt(n - 1) + 1) if n > 1 else 1
        starts = range(0, n, self.cluster_size)
        union = np.array([np.concatenate([corners[s:s + self.cluster_size, :3].min(axis=0),
                                          corners[s:s + self.cluster_size, 3:].max(axis=0)]) for s in starts])
        self._cluster_corners = [mi.Float(union[:, c]) for c in range(6)]
        self._pointers = mi.ShapePtr(self.shapes)
        # to_world and its inverse transpose per shape (float64 from the world-to-object rows), for
        # one surface-interaction call over the whole group.
        to_object = np.zeros((n, 4, 4))
        to_object[:, :3, :] = rows.reshape(n, 3, 4)
        to_object[:, 3, 3] = 1.0
        to_world = np.linalg.inv(to_object)
        self._to_world = [mi.Float(to_world[:, i, j]) for i in range(4) for j in range(4)]
        self._inverse_transpose = [mi.Float(to_object[:, j, i]) for i in range(4) for j in range(4)]

    def compute_surface_interaction(self, ray, pi, ray_flags, active, k):
        """Surface interactions of hits on the group's shape ``k`` (per lane), by one call of the first
        shape's method with each lane's transform: the shapes share surface, method, region and
        ``flip_normals``, so only the transform (and the shape pointer) differ."""
        def matrix(entries):
            return mi.Matrix4f(*[dr.gather(mi.Float, e, k, active) for e in entries])

        state = (matrix(self._to_world), matrix(self._inverse_transpose), ())
        si = self.shapes[0].compute_surface_interaction(ray, pi, ray_flags, active, state=state)
        si.shape = dr.select(si.is_valid(), dr.gather(mi.ShapePtr, self._pointers, k, active),
                             dr.zeros(mi.ShapePtr))
        return si

    def _gathered(self, k):
        """World box (lo, hi) and world-to-object rows of shape ``k`` on each lane."""
        box = [dr.gather(mi.Float, c, k) for c in self._corners]
        m = [dr.gather(mi.Float, r, k) for r in self._rows]
        return mi.Vector3f(*box[:3]), mi.Vector3f(*box[3:]), m

    @staticmethod
    def _to_object(m, ray):
        o = mi.Vector3f(*[dr.fma(m[4 * i], ray.o.x, dr.fma(m[4 * i + 1], ray.o.y,
                                                           dr.fma(m[4 * i + 2], ray.o.z, m[4 * i + 3])))
                          for i in range(3)])
        d = mi.Vector3f(*[dr.fma(m[4 * i], ray.d.x, dr.fma(m[4 * i + 1], ray.d.y, m[4 * i + 2] * ray.d.z))
                          for i in range(3)])
        return o, d

    def _box_hit(self, k, ray, t_best, active):
        lo, hi, _ = self._gathered(k)
        return slab_lanes(lo, hi, ray, dr.minimum(ray.maxt, t_best), active)

    def _cluster_hit(self, c, ray, t_best, active):
        box = [dr.gather(mi.Float, corner, c) for corner in self._cluster_corners]
        return slab_lanes(mi.Vector3f(*box[:3]), mi.Vector3f(*box[3:]), ray, dr.minimum(ray.maxt, t_best), active)

    def _loop(self, ray, t_best, active, any_hit):
        """Symbolic loop over the shapes: nearest hit (or, with ``any_hit``, occlusion).

        Each lane first skips, with slab tests only, to the next shape whose box it meets
        before its nearest hit so far; the root search then runs once per such box, not
        once per shape of the group.
        """
        n = len(self.shapes)
        width = dr.width(ray)
        last = n - 1

        size = self.cluster_size

        def skip(k, t_best, lanes):
            def step(k):
                # At a cluster's first shape (whose own box was missed), a missed cluster is
                # skipped whole; a shape's box lies inside its cluster's box.
                cluster = k // size
                jump = (k % size == 0) & ~self._cluster_hit(cluster, ray, t_best, lanes)
                return (dr.select(jump, (cluster + 1) * size, k + 1),)
            return dr.while_loop((k,), lambda k: lanes & (k < n) & ~self._box_hit(dr.minimum(k, last), ray,
                                                                                    t_best, lanes),
                                 step, labels=("k",), label="mitsuba_algebraic group: next box")[0]

        def searching(k, t_best, best, hit_any):
            return active & ~hit_any & (k < n)

        def body(k, t_best, best, hit_any):
            lanes = active & ~hit_any
            k = skip(k, t_best, lanes)
            lanes &= k < n
            index = dr.minimum(k, last)
            _, _, m = self._gathered(index)
            tmax = dr.minimum(ray.maxt, t_best)
            o, d = self._to_object(m, ray)
            t, hit = intersect.intersect(self.surface, self.method, o, d, tmax, self.bbox_min, self.bbox_max,
                                         lanes, sphere=self.sphere)
            closer = lanes & hit & (t <= tmax) & (t < t_best)
            if any_hit:
                hit_any = hit_any | closer
            return k + 1, dr.select(closer, t, t_best), dr.select(closer, index, best), hit_any

        state = (dr.zeros(mi.UInt32, width), mi.Float(t_best), dr.zeros(mi.UInt32, width),
                 dr.zeros(mi.Bool, width))
        _, t_best, best, hit_any = dr.while_loop(state, searching, body,
                                                 labels=("k", "t_best", "best", "hit_any"),
                                                 label="mitsuba_algebraic group: shapes")
        return t_best, best, hit_any

    def ray_intersect_preliminary(self, ray, t_best, active):
        """Preliminary hits nearer than ``t_best`` (``valid`` only where one is found)."""
        if len(self.shapes) == 1:
            return self._single_preliminary(ray, t_best, active)
        t, best, _ = self._loop(ray, t_best, active, any_hit=False)
        found = active & (t < t_best)
        pi = dr.zeros(mi.PreliminaryIntersection3f, dr.width(ray))
        pi.t = dr.select(found, t, dr.inf)
        pi.valid = found
        pi.shape = dr.select(found, dr.gather(mi.ShapePtr, self._pointers, best, found), dr.zeros(mi.ShapePtr))
        return pi

    def _single_box(self):
        """The one shape's world box, as opaque arrays where it has them: literal corners would
        recompile every kernel after an edit of its to_world."""
        return getattr(self.shapes[0], "opaque_world_box", None) or self.boxes[0]

    def _single_preliminary(self, ray, t_best, active):
        shape, box = self.shapes[0], self._single_box()
        tmax = dr.minimum(ray.maxt, t_best)
        lanes = slab_lanes(mi.Vector3f(*box[0]), mi.Vector3f(*box[1]), ray, tmax, active)
        ray_shape = mi.Ray3f(ray)
        ray_shape.maxt = tmax
        pi = shape.ray_intersect_preliminary(ray_shape, 0, lanes)
        pi.valid = lanes & pi.is_valid() & (pi.t < t_best)
        return pi

    def ray_test(self, ray, active):
        """Whether a shape of the group blocks the ray within ``ray.maxt``."""
        if len(self.shapes) == 1:
            box = self._single_box()
            lanes = slab_lanes(mi.Vector3f(*box[0]), mi.Vector3f(*box[1]), ray, ray.maxt, active)
            return lanes & self.shapes[0].ray_test(ray, lanes)
        return self._loop(ray, dr.full(mi.Float, dr.inf, dr.width(ray)), active, any_hit=True)[2]


def groups(shapes, boxes):
    """Split ``shapes`` (with their world ``boxes``) into :class:`Group` s, in first-seen order."""
    members = {}
    for shape, box in zip(shapes, boxes):
        members.setdefault(_surface_key(shape), []).append((shape, box))
    return [Group([s for s, _ in group], [b for _, b in group]) for group in members.values()]
