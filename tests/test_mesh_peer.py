"""Tests of the marching-cubes mesh peer against closed forms (the unit sphere)."""
import numpy as np
import pytest

from mitsuba_algebraic import settings
from mitsuba_algebraic.evidence import mesh_peer
from mitsuba_algebraic.surfaces import presets
from mitsuba_algebraic.surfaces.polynomial import Surface


def _sphere_rays(n, seed=1):
    """Unit rays from distance 3 toward random points of the disc |b| < 1.3 facing them, and
    their closed-form first hit on the unit sphere (t = 3 - sqrt(1 - b²) if |b| < 1)."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    u = np.cross(d, rng.normal(size=(n, 3)))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    b = 1.3 * np.sqrt(rng.uniform(size=n))
    o = b[:, None] * u - 3.0 * d
    with np.errstate(invalid="ignore"):
        t = np.where(b < 1.0, 3.0 - np.sqrt(1.0 - b * b), np.inf)
    return o, d, b, t


@pytest.fixture(scope="module")
def sphere_meshes():
    s = presets.get("sphere")
    return {r: mesh_peer.build_mesh(s, r) for r in (32, 64)}


def test_sphere_mesh_first_hits_converge_like_h_squared(sphere_meshes):
    """Marching cubes interpolates f linearly along cell edges, so on a smooth surface its
    vertices and the flat triangles between them are O(h²) from the surface. Measured max |Δt|
    on rays away from the silhouette: 1.3 h² (h = 0.097) and 1.6 h² (h = 0.048); asserted <= 2 h²,
    and the median error must shrink by >= 3x when h halves (4.1x measured; O(h) would give 2x)."""
    o, d, b, t_exact = _sphere_rays(3000)
    core = b < 0.9  # away from the silhouette, where |Δt| is dominated by the grazing angle
    medians = {}
    for res, peer in sphere_meshes.items():
        scene, mesh, seconds = mesh_peer.to_mitsuba(peer)
        t, hit = mesh_peer.intersect_mesh(scene, o, d)
        assert hit[core].all()
        h = max(peer.spacing)
        err = np.abs(t[core] - t_exact[core])
        assert err.max() <= 2.0 * h * h, (res, err.max(), h)
        medians[res] = np.median(err)
    assert medians[32] >= 3.0 * medians[64], medians


def test_sphere_mesh_is_hit_where_the_sphere_is(sphere_meshes):
    """In Mitsuba the mesh is hit exactly where the closed form says, outside a band of two cells
    around the silhouette (|b| in [1 - 2h, 1 + 2h]) where the polygonal outline may differ."""
    o, d, b, t_exact = _sphere_rays(3000, seed=2)
    peer = sphere_meshes[64]
    scene, mesh, _ = mesh_peer.to_mitsuba(peer)
    t, hit, n = mesh_peer.intersect_mesh(scene, o, d, normals=True)
    band = np.abs(b - 1.0) <= 2 * max(peer.spacing)
    np.testing.assert_array_equal(hit[~band], b[~band] < 1.0)
    # interpolated vertex normals are within a few degrees of the sphere's radial normal
    p = o[hit & ~band] + t[hit & ~band, None] * d[hit & ~band]
    cosine = np.abs(np.sum(n[hit & ~band] * p / np.linalg.norm(p, axis=1, keepdims=True), axis=1))
    assert cosine.min() > np.cos(np.radians(5.0))
    assert mesh.face_count() == peer.faces.shape[0] and mesh.vertex_count() == peer.vertices.shape[0]


def test_build_reports_geometry_sizes_and_costs(sphere_meshes):
    peer = sphere_meshes[32]
    assert peer.vertices.dtype == np.float32 and peer.faces.dtype == np.uint32
    assert peer.faces.max() < peer.vertices.shape[0]
    assert peer.mesh_bytes == 12 * (peer.vertices.shape[0] + peer.faces.shape[0])
    assert peer.build_seconds > 0
    np.testing.assert_allclose(peer.spacing, 3.0 / 31)
    # every vertex is on an edge of the grid, inside the box
    assert np.all(np.abs(peer.vertices) <= 1.5 + 1e-6)


def test_peak_rss_sees_a_known_allocation():
    # peak_rss_delta's probe, on an allocation of known size: 64 MiB, every page written (numpy
    # maps large blocks fresh from the OS, so they are resident only once touched).
    with mesh_peer._PeakRss() as rss:
        block = np.ones(8 << 20)
    assert rss.delta >= 56 << 20
    del block


def test_chunked_sampling_equals_direct_evaluation(monkeypatch):
    s = presets.get("torus")
    monkeypatch.setattr(settings, "MESH_PEER_CHUNK", 100)  # 17x17 slabs -> one x-slice per batch
    values, _, origin = mesh_peer.sample_grid(s, 17)
    lo, hi = s.bbox
    axes = [np.linspace(lo[a], hi[a], 17) for a in range(3)]
    x, y, z = np.meshgrid(*axes, indexing="ij")
    np.testing.assert_allclose(values, s.evaluate(x, y, z).astype(np.float32), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(origin, lo)


def test_bad_input():
    s = presets.get("sphere")
    for bad in (1, 2.5, True, "64"):
        with pytest.raises(ValueError, match="resolution"):
            mesh_peer.build_mesh(s, bad)
    with pytest.raises(ValueError, match="no sign change"):
        mesh_peer.build_mesh(Surface.from_equation("x^2 + y^2 + z^2 + 1", bbox=((-1, -1, -1), (1, 1, 1))), 8)
    with pytest.raises(ValueError, match="bbox"):
        mesh_peer.build_mesh(Surface.from_equation("x^2 + y^2 + z^2 - 1"), 8)


def _torus_normal(p):
    """Closed-form outward unit normal of the preset torus (axis z, R = TORUS_R): from the nearest
    point of the core circle to p."""
    ring = p.copy()
    ring[:, 2] = 0.0
    ring *= presets.TORUS_R / np.linalg.norm(ring, axis=1, keepdims=True)
    n = p - ring
    return n / np.linalg.norm(n, axis=1, keepdims=True)


@pytest.fixture(scope="module")
def torus_mesh():
    """The torus on its non-cubic box [-1.5, 1.5]^2 x [-0.5, 0.5]: 40 samples per axis give the
    spacing 0.077 in x and y but 0.026 in z (anisotropic, where scikit-image's normals are wrong)."""
    return mesh_peer.build_mesh(presets.get("torus"), 40)


def test_vertex_normals_are_the_outward_normal_on_a_non_cubic_box(torus_mesh):
    """scikit-image's own normals on this grid point inward and are skewed by the spacing
    (median |cos| 0.94 to the true normal, measured); the mesh's normals must be the outward
    analytic normal at the vertices: every cosine > 0 and median > 0.999 (vertices lie O(h^2) off
    the surface, so their normals match the closed form at the vertex to ~1e-4)."""
    assert torus_mesh.spacing[2] < 0.5 * torus_mesh.spacing[0]
    cos = np.sum(torus_mesh.normals * _torus_normal(torus_mesh.vertices.astype(np.float64)), axis=1)
    assert np.median(cos) > 0.999, np.median(cos)
    assert cos.min() > 0.0, cos.min()
    np.testing.assert_allclose(np.linalg.norm(torus_mesh.normals, axis=1), 1.0, atol=1e-6)


def test_face_winding_agrees_with_the_normals(torus_mesh):
    """Mitsuba takes a triangle's geometric normal from its winding: every face must wind so that
    (v1 - v0) x (v2 - v0) points outward (positive cosine to the closed form at its centroid)."""
    v = torus_mesh.vertices.astype(np.float64)
    f = torus_mesh.faces.astype(np.int64)
    fn = mesh_peer.face_normals(v, f)
    area = np.linalg.norm(fn, axis=1)
    keep = area > 1e-12
    cos = np.sum(fn[keep] / area[keep, None] * _torus_normal(v[f[keep]].mean(axis=1)), axis=1)
    assert cos.min() > 0.0, cos.min()
    assert np.median(cos) > 0.99


def test_mesh_shading_normals_in_mitsuba_face_the_camera_on_the_torus(torus_mesh):
    """Render level: rays from outside that hit the torus mesh see shading normals (interpolated
    vertex normals, as Mitsuba shades them) facing them and within 2 degrees of the closed form
    for the median hit."""
    rng = np.random.default_rng(3)
    target = rng.uniform(-1.2, 1.2, size=(4000, 3)) * [1.0, 1.0, 0.3]
    o = np.tile([0.3, -0.2, 3.0], (len(target), 1))
    d = target - o
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    scene, _, _ = mesh_peer.to_mitsuba(torus_mesh)
    t, hit, n = mesh_peer.intersect_mesh(scene, o, d, normals=True)
    assert hit.sum() > 500
    p = o[hit] + t[hit, None] * d[hit]
    assert np.all(np.sum(n[hit] * d[hit], axis=1) < 0.0)
    assert np.median(np.sum(n[hit] * _torus_normal(p), axis=1)) > np.cos(np.radians(2.0))
