"""The alternative a Mitsuba user has today: a marching-cubes mesh of the surface, traced by Mitsuba.

:func:`build_mesh` samples f on a regular grid over the surface's box (float64 numpy, in x-slabs
so a 512³ grid needs only the float32 grid itself, 512 MiB), extracts the zero level set with
scikit-image's :func:`skimage.measure.marching_cubes` and reports the build time and memory.
:func:`orient` gives the vertices the analytic normal of the surface
(scikit-image's normals point toward decreasing f and ignore anisotropic spacing) and winds the
faces to match; :func:`to_mitsuba` turns the triangles into an ``mi.Mesh`` (with those vertex
normals, for smooth shading) and :func:`intersect_mesh` traces rays against it with
``scene.ray_intersect`` (Embree on the LLVM variants, OptiX on CUDA).

The mesh is in the surface's object space; the error of its first hits against the exact
surface is O(h²) for grid spacing h on smooth parts (linear interpolation of f along cell
edges), larger near singular points and features thinner than a cell, which it loses.
"""
import os
import threading
import time
from dataclasses import dataclass

import numpy as np

from .. import settings
from . import rays


@dataclass(frozen=True)
class MeshPeer:
    """A marching-cubes mesh of a surface and what building it cost.

    Attributes
    ----------
    vertices : numpy.ndarray
        float32, shape ``(V, 3)``, object space.
    faces : numpy.ndarray
        uint32, shape ``(F, 3)``.
    normals : numpy.ndarray
        float32, shape ``(V, 3)``, outward unit vertex normals: the analytic gradient of f at the
        vertices (toward f > 0), see :func:`orient`; the faces wind the same way.
    resolution : int
        Samples per axis of the grid.
    spacing : tuple of float
        Grid spacing per axis (object-space units), h.
    sample_seconds, extract_seconds : float
        Wall time of sampling f on the grid and of the marching cubes.
    peak_rss_delta : int
        Peak resident set size during the build minus the RSS before it (bytes, sampled).
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    resolution: int
    spacing: tuple
    sample_seconds: float
    extract_seconds: float
    peak_rss_delta: int

    @property
    def build_seconds(self):
        """Sampling plus extraction wall time (the Mitsuba/Embree BVH build is timed by :func:`to_mitsuba`)."""
        return self.sample_seconds + self.extract_seconds

    @property
    def mesh_bytes(self):
        """Bytes of the float32 positions + uint32 faces handed to Mitsuba (normals excluded)."""
        return int(self.vertices.nbytes + self.faces.nbytes)


def _rss():
    """Current resident set size in bytes (Linux /proc; 0 elsewhere)."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


class _PeakRss:
    """Context manager polling the RSS from a thread; ``.delta`` = peak minus start (bytes)."""

    def __enter__(self):
        self.start = self.peak = _rss()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._poll, daemon=True)
        self._thread.start()
        return self

    def _poll(self):
        while not self._stop.wait(settings.MESH_PEER_RSS_POLL):
            self.peak = max(self.peak, _rss())

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self.peak = max(self.peak, _rss())
        self.delta = self.peak - self.start
        return False


def sample_grid(surface, resolution, bbox=None):
    """f on a ``resolution``³ grid spanning the box (float64 evaluation, float32 storage).

    Returns ``(values, spacing, origin)``: ``values[i, j, k] = f(x_i, y_j, z_k)`` of shape
    ``(resolution,) * 3``. Evaluated in x-slabs of about ``settings.MESH_PEER_CHUNK`` points so the
    float64 temporaries stay small.
    """
    if isinstance(resolution, bool) or not isinstance(resolution, (int, np.integer)) or resolution < 2:
        raise ValueError(f"mesh_peer: resolution must be an int >= 2 (samples per axis), got {resolution!r}")
    bbox = surface.bbox if bbox is None else bbox
    if bbox is None:
        raise ValueError("mesh_peer: the surface has no bbox; pass bbox=((xmin, ymin, zmin), (xmax, ymax, zmax))")
    lo, hi = np.asarray(bbox[0], dtype=np.float64), np.asarray(bbox[1], dtype=np.float64)
    n = int(resolution)
    axes = [np.linspace(lo[a], hi[a], n) for a in range(3)]
    values = np.empty((n, n, n), dtype=np.float32)
    yy, zz = np.meshgrid(axes[1], axes[2], indexing="ij")
    yy, zz = yy.ravel(), zz.ravel()
    slab = max(1, settings.MESH_PEER_CHUNK // (n * n))
    for i0 in range(0, n, slab):
        xs = axes[0][i0:i0 + slab]
        x = np.repeat(xs, n * n)
        y, z = np.tile(yy, xs.size), np.tile(zz, xs.size)
        values[i0:i0 + xs.size] = np.asarray(surface.evaluate(x, y, z), dtype=np.float64).reshape(xs.size, n, n)
    spacing = tuple(float((hi[a] - lo[a]) / (n - 1)) for a in range(3))
    return values, spacing, lo


def build_mesh(surface, resolution, bbox=None):
    """Marching-cubes mesh of ``surface``'s zero set in its box at ``resolution`` samples per axis.

    Parameters
    ----------
    surface : Surface
        Needs numpy float64 ``evaluate`` and, unless ``bbox`` is given, ``.bbox``.
    resolution : int
        Samples per axis (>= 2); spacing h = box extent / (resolution - 1).
    bbox : pair of 3-sequences, optional
        Region to mesh; default ``surface.bbox``.

    Returns
    -------
    MeshPeer

    Raises
    ------
    ValueError
        Bad resolution, no box, or no zero crossing on the grid.

    Notes
    -----
    Lewiner et al., "Efficient implementation of Marching Cubes' cases with topological
    guarantees", J. Graphics Tools 8 (2003), as implemented by
    :func:`skimage.measure.marching_cubes`. The mesh is open where the surface leaves the box.
    """
    from skimage.measure import marching_cubes

    with _PeakRss() as rss:
        t0 = time.perf_counter()
        values, spacing, origin = sample_grid(surface, resolution, bbox)
        t1 = time.perf_counter()
        if not (values.min() < 0.0 < values.max()):
            name = surface.name or "surface"
            raise ValueError(f"mesh_peer: f has no sign change on the {resolution}³ grid of {name}")
        verts, faces, _, _ = marching_cubes(values, level=0.0, spacing=spacing, allow_degenerate=False)
        del values
        verts = (verts + origin).astype(np.float32)
        faces, normals = orient(surface, verts, faces)
        t2 = time.perf_counter()
    return MeshPeer(vertices=verts, faces=faces.astype(np.uint32), normals=normals.astype(np.float32),
                    resolution=int(resolution), spacing=spacing, sample_seconds=t1 - t0,
                    extract_seconds=t2 - t1, peak_rss_delta=int(rss.delta))


def face_normals(vertices, faces):
    """Unnormalised face normals ``(v1 - v0) x (v2 - v0)`` (float64, length = twice the area)."""
    v = np.asarray(vertices, dtype=np.float64)
    return np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])


def orient(surface, vertices, faces):
    """Outward unit vertex normals and faces wound the same way.

    scikit-image's ``marching_cubes`` normals come from the grid's finite differences: they point
    toward decreasing f and ignore an anisotropic ``spacing``. Instead, every vertex gets the
    analytic gradient of f (float64, :meth:`Surface.gradient`), i.e. the normal toward f > 0 in
    object-space units; where the gradient vanishes (a singular point) or is not finite, the
    area-weighted mean of the adjacent faces' normals is used. The faces are then reversed if most
    of them (by area) wind against those normals, so that winding and shading normals agree.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Faces ``(F, 3)`` and unit vertex normals ``(V, 3)`` float64.
    """
    v = np.asarray(vertices, dtype=np.float64)
    grad = np.stack([np.asarray(g, dtype=np.float64) * np.ones(len(v))
                     for g in surface.gradient(v[:, 0], v[:, 1], v[:, 2])], axis=1)
    length = np.linalg.norm(grad, axis=1)
    fn = face_normals(v, faces)
    weight = np.einsum("ij,ij->i", fn, grad[faces].sum(axis=1))
    if np.sum(np.sign(weight) * np.linalg.norm(fn, axis=1)) < 0.0:
        faces = faces[:, ::-1]
        fn = -fn
    good = np.isfinite(length) & (length > settings.MESH_PEER_MIN_GRADIENT * np.nanmax(length, initial=0.0))
    normals = np.zeros_like(v)
    normals[good] = grad[good] / length[good, None]
    if not good.all():
        summed = np.zeros_like(v)
        for k in range(3):
            np.add.at(summed, faces[:, k], fn)
        bad = ~good
        normals[bad] = summed[bad] / np.maximum(np.linalg.norm(summed[bad], axis=1, keepdims=True), 1e-300)
    return np.ascontiguousarray(faces), normals


def to_mitsuba(peer, bsdf=None):
    """Load the mesh into a Mitsuba scene (active variant).

    Parameters
    ----------
    peer : MeshPeer
    bsdf : dict, optional
        BSDF of the mesh (default diffuse).

    Returns
    -------
    (scene, mesh, seconds)
        The ``mi.Scene`` holding only the mesh, the ``mi.Mesh``, and the wall time of creating
        both (mesh upload + acceleration-structure build).
    """
    import drjit as dr
    import mitsuba as mi

    t0 = time.perf_counter()
    mesh = mi.Mesh(f"mesh_peer_{peer.resolution}", vertex_count=peer.vertices.shape[0],
                   face_count=peer.faces.shape[0], has_vertex_normals=True)
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(peer.vertices.ravel())
    params["vertex_normals"] = mi.Float(peer.normals.ravel())
    params["faces"] = mi.UInt32(peer.faces.ravel())
    params.update()
    if bsdf is not None:
        mesh.set_bsdf(mi.load_dict(bsdf))
    scene = mi.load_dict({"type": "scene", "mesh": mesh})
    dr.eval()
    return scene, mesh, time.perf_counter() - t0


def intersect_mesh(scene, o, d, normals=False):
    """First hits of rays on the scene (``scene.ray_intersect``), as numpy arrays.

    Parameters
    ----------
    scene : mi.Scene
    o, d : mi.Point3f / mi.Vector3f or numpy arrays of shape ``(n, 3)``
    normals : bool
        Also return the shading normals (interpolated vertex normals).

    Returns
    -------
    t : numpy.ndarray
        Ray parameter (``inf`` on a miss), float64.
    hit : numpy.ndarray of bool
    n : numpy.ndarray, shape ``(n, 3)``, only if ``normals``
    """
    import drjit as dr
    import mitsuba as mi

    ray = mi.Ray3f(*rays.to_rays(o, d))
    if not normals:
        t, hit = trace(scene, ray)
        return np.array(t, dtype=np.float64), np.array(hit, dtype=bool)
    si = scene.ray_intersect(ray, mi.RayFlags.All, True)
    hit = si.is_valid()
    t = dr.select(hit, si.t, float("inf"))
    n = si.sh_frame.n
    dr.eval(t, hit, n)
    return (np.array(t, dtype=np.float64), np.array(hit, dtype=bool),
            np.array(n, dtype=np.float64).T.reshape(-1, 3))


def trace(scene, ray):
    """One first-hit pass: ``scene.ray_intersect_preliminary`` (coherent), evaluated.

    Returns ``(t, hit)`` as Dr.Jit arrays (``t = inf`` on a miss); this is the pass the
    benchmarks time against the algebraic intersector.
    """
    import drjit as dr

    pi = scene.ray_intersect_preliminary(ray, True)
    hit = pi.is_valid()
    t = dr.select(hit, pi.t, float("inf"))
    dr.eval(t, hit)
    return t, hit

