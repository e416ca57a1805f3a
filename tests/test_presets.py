"""Tests for mitsuba_algebraic.surfaces.presets: catalogue, degrees, known points, and the
published node (ordinary double point) counts re-counted numerically."""
import math

import numpy as np
import pytest

from mitsuba_algebraic import settings
from mitsuba_algebraic.surfaces import presets

PHI = (1 + math.sqrt(5)) / 2
SQRT2 = math.sqrt(2)

DEGREES = {"sphere": 2, "torus": 4, "clebsch_cubic": 3, "cayley_cubic": 3, "kummer_quartic": 4,
           "barth_sextic": 6, "togliatti_quintic": 5, "endrass_octic": 8, "chmutov": 6,
           "barth_decic": 10, "sarti_dodecic": 12}


# --- an independent float64 evaluator of a term dict and its derivatives ------------
class _Poly:
    """f, grad f and Hessian of a term dict by explicit monomial sums (no Horner),
    from tables of the powers x^k, y^k, z^k."""

    def __init__(self, terms):
        self.e = np.array(list(terms), dtype=np.int64)  # (T, 3) exponents
        self.c = np.array(list(terms.values()))
        self.n = int(self.e.max()) + 1
        self._tables = {}
        for d in [(0, 0, 0)] + [tuple(int(a == k) for k in range(3)) for a in range(3)] + \
                [tuple(int(a == k) + int(b == k) for k in range(3)) for a in range(3) for b in range(a, 3)]:
            coeff = self.c.copy()
            for a in range(3):
                for k in range(d[a]):
                    coeff = coeff * (self.e[:, a] - k)
            e = self.e - np.array(d)
            keep = np.all(e >= 0, axis=1) & (coeff != 0)
            self._tables[d] = (e[keep], coeff[keep])

    def _powers(self, x):
        return np.stack([x ** k for k in range(self.n)], axis=-1)  # (P, 3, n)

    def _sum(self, pw, d):
        e, coeff = self._tables[d]
        return (pw[:, 0, e[:, 0]] * pw[:, 1, e[:, 1]] * pw[:, 2, e[:, 2]]) @ coeff

    def f(self, x):
        return self._sum(self._powers(x), (0, 0, 0))

    def scale(self, x):
        """sum |c| |monomial|: the magnitude f is computed from (rounding reference)."""
        pw = self._powers(np.abs(x))
        return (pw[:, 0, self.e[:, 0]] * pw[:, 1, self.e[:, 1]] * pw[:, 2, self.e[:, 2]]) @ np.abs(self.c)

    def grad(self, x):
        pw = self._powers(x)
        return np.stack([self._sum(pw, tuple(int(a == k) for k in range(3))) for a in range(3)], -1)

    def hessian(self, x):
        pw = self._powers(x)
        h = np.empty(x.shape[:1] + (3, 3))
        for a in range(3):
            for b in range(a, 3):
                h[:, a, b] = h[:, b, a] = self._sum(pw, tuple(int(a == k) + int(b == k) for k in range(3)))
        return h


def find_nodes(surface, n, box=None, iterations=40):
    """Real affine nodes in ``box``: Newton on grad f = 0 from an n^3 grid, kept where
    f and grad f vanish to round-off (relative to sum|terms|) and the Hessian has rank 3
    (an *ordinary* double point); duplicates closer than 1e-6 (relative) are merged."""
    p = _Poly(surface.terms)
    lo, hi = (np.array(v, dtype=float) for v in (box or surface.bbox))
    # offset the grid so no start sits on a symmetry plane (where Hessians degenerate)
    axes = [np.linspace(lo[a], hi[a], n) + 0.0137 * (a + 1) for a in range(3)]
    x = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    for _ in range(iterations):
        h = p.hessian(x)
        ok = np.abs(np.linalg.det(h)) > 1e-300
        step = np.zeros_like(x)
        step[ok] = np.linalg.solve(h[ok], p.grad(x[ok])[..., None])[..., 0]
        x = x - step
        x = x[np.all(np.isfinite(x), axis=1) & np.all(np.abs(x) < 1e6, axis=1)]
    x = x[np.all((x >= lo) & (x <= hi), axis=1)]
    s = p.scale(x) + 1.0
    h = p.hessian(x)
    hn = np.linalg.norm(h, axis=(1, 2))
    keep = ((np.abs(p.f(x)) < 1e-10 * s) & (np.linalg.norm(p.grad(x), axis=1) < 1e-8 * s)
            & (np.abs(np.linalg.det(h)) > 1e-6 * hn ** 3))
    x = x[keep]
    _, first = np.unique(np.round(x, 6), axis=0, return_index=True)
    nodes = []  # greedy merge: rounding alone splits points straddling a rounding boundary
    for p in x[np.sort(first)]:
        if all(np.linalg.norm(p - q) > 1e-6 * (1 + np.linalg.norm(p)) for q in nodes):
            nodes.append(p)
    return np.array(nodes).reshape(-1, 3)


# --- catalogue ----------------------------------------------------------------------
def test_names_cover_the_required_presets():
    assert set(DEGREES) <= set(presets.names())


@pytest.mark.parametrize("name", sorted(DEGREES))
def test_degree_box_and_parse(name):
    s = presets.get(name)
    assert s.degree == DEGREES[name]
    assert s.name == name and s.equation == presets.equation(name)
    lo, hi = s.bbox
    assert all(a < b for a, b in zip(lo, hi))


@pytest.mark.parametrize("degree", [2, 3, 4, 5, 8, 12])
def test_chmutov_degree_is_configurable(degree):
    s = presets.get("chmutov", degree=degree)
    assert s.degree == degree and s.name == f"chmutov{degree}"
    # Coefficients of T_d(x) agree with numpy's Chebyshev-to-power conversion.
    ref = np.polynomial.chebyshev.cheb2poly([0] * degree + [1])
    got = [s.terms.get((i, 0, 0), 0.0) / s.scale + (0.0 if i else -2 * ref[0]) for i in range(degree + 1)]
    np.testing.assert_allclose(got, ref, atol=1e-12)


def test_bad_names_and_degrees():
    with pytest.raises(ValueError, match="accepted names: sphere, torus"):
        presets.get("klein_bottle")
    with pytest.raises(ValueError, match="fixed degree"):
        presets.get("barth_sextic", degree=6)
    for bad in (1, settings.MAX_DEGREE + 1):
        with pytest.raises(ValueError, match="degree must be in 2"):
            presets.get("chmutov", degree=bad)
    with pytest.raises(TypeError, match="int"):
        presets.get("chmutov", degree=6.0)


# --- known points -----------------------------------------------------------------
def _assert_on_surface(s, points, tol=1e-12):
    p = _Poly(s.terms)
    x = np.array(points, dtype=float)
    assert np.all(np.abs(p.f(x)) <= tol * (p.scale(x) + 1)), p.f(x)


def _assert_nodes(s, points, tol=1e-12):
    _assert_on_surface(s, points, tol)
    p = _Poly(s.terms)
    x = np.array(points, dtype=float)
    assert np.all(np.linalg.norm(p.grad(x), axis=1) <= tol * 10 * (p.scale(x) + 1))


def test_sphere_and_torus_points():
    _assert_on_surface(presets.get("sphere"), [(1, 0, 0), (0.6, 0.8, 0), (0, 0, -1)])
    R, r = presets.TORUS_R, presets.TORUS_r
    _assert_on_surface(presets.get("torus"), [(R + r, 0, 0), (0, R - r, 0), (R, 0, r), (0, -R, -r)])


def test_clebsch_cubic_contains_lines():
    # Real lines of MathWorld's chart (found as common zeros of the restriction's four
    # coefficients); f vanishes identically along each of them.
    s = presets.get("clebsch_cubic")
    t = np.linspace(-3, 3, 13)[:, None]
    for p0, d in CLEBSCH_LINES:
        _assert_on_surface(s, np.array(p0) + t * np.array(d), tol=1e-11)


def test_cayley_cubic_four_nodes():
    s = presets.get("cayley_cubic")
    known = [(0, SQRT2, 1), (0, -SQRT2, 1), (SQRT2, 0, -1), (-SQRT2, 0, -1)]
    _assert_nodes(s, known)
    found = find_nodes(s, 8)
    assert len(found) == 4
    np.testing.assert_allclose(sorted(map(tuple, found)), sorted(known), atol=1e-9)


def test_kummer_quartic_sixteen_nodes():
    nodes = find_nodes(presets.get("kummer_quartic"), 12)
    assert len(nodes) == 16  # MathWorld: 16 real nodes for 1/3 < mu^2 < 3, mu^2 != 1


def test_barth_sextic_nodes():
    s = presets.get("barth_sextic")
    # 20 nodes at the vertices of a dodecahedron (radius sqrt3), 30 at the edge
    # midpoints of another (radius 1); 15 more are at infinity.
    vertices = [(1, 1, 1), (-1, 1, -1), (0, 1 / PHI, PHI), (PHI, 0, 1 / PHI), (1 / PHI, PHI, 0)]
    midpoints = [(0, 0, 1), (1, 0, 0), (0.5 / PHI, 0.5, PHI / 2), (PHI / 2, -0.5 / PHI, 0.5)]
    _assert_nodes(s, vertices + midpoints)
    nodes = find_nodes(s, 12)
    assert len(nodes) == 50
    radii = np.sort(np.linalg.norm(nodes, axis=1))
    np.testing.assert_allclose(radii[:30], 1.0, atol=1e-6)
    np.testing.assert_allclose(radii[30:], math.sqrt(3), atol=1e-6)


def test_togliatti_quintic_has_pentagonal_nodes():
    s = presets.get("togliatti_quintic")
    nodes = find_nodes(s, 12)
    assert len(nodes) >= 15
    # The node set is invariant under the rotation by 72 degrees about the z axis.
    c, si = math.cos(2 * math.pi / 5), math.sin(2 * math.pi / 5)
    rotated = nodes @ np.array([[c, si, 0], [-si, c, 0], [0, 0, 1]])
    _assert_nodes(s, rotated, tol=1e-9)


def test_chmutov_points():
    for d in (4, 6):
        s = presets.get("chmutov", degree=d)
        # T_d(1) = 1, T_d(cos(pi/d)) = -1, T_d(cos(pi/(2d))) = 0
        a, b = math.cos(math.pi / d), math.cos(math.pi / (2 * d))
        _assert_on_surface(s, [(1, a, b), (b, b, b), (a, b, 1), (-b, 1, -a)])


def test_endrass_octic_points():
    s = presets.get("endrass_octic")
    nodes = find_nodes(s, 10)
    assert len(nodes) >= 40
    # D8 symmetry of the construction: x <-> y and x -> -x map nodes to nodes.
    _assert_nodes(s, nodes[:, [1, 0, 2]], tol=1e-9)
    _assert_nodes(s, nodes * np.array([-1, 1, 1]), tol=1e-9)


def test_barth_decic_and_sarti_dodecic_points():
    for name in ("barth_decic", "sarti_dodecic"):
        s = presets.get(name)
        nodes = find_nodes(s, 8)
        assert len(nodes) >= 20, name
        # Both are symmetric under coordinate sign changes and cyclic permutations.
        _assert_nodes(s, -nodes, tol=1e-9)
        _assert_nodes(s, nodes[:, [1, 2, 0]], tol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("name, box, n, count", [
    ("togliatti_quintic", None, 30, 31),  # all 31 are affine
    ("endrass_octic", None, 36, 144),  # + 24 at infinity = 168
    ("barth_decic", None, 30, 300),  # + 45 at infinity = 345 (MathWorld: 300 for w = 1)
])
def test_full_node_counts(name, box, n, count):
    assert len(find_nodes(presets.get(name), n, box=box)) == count


@pytest.mark.slow
def test_sarti_dodecic_inner_node_shells():
    # Orbits of the icosahedral symmetry: the six innermost shells hold 30, 20, 60, 60, 60,
    # 60 nodes (out to radius 1.893 < 2). Larger runs find shells of 30, 120, 60, 60 more
    # (radii phi^2, sqrt 11, 5.515, 9.014) and 40 nodes at infinity: 600 in all.
    nodes = find_nodes(presets.get("sarti_dodecic"), 30, box=((-2, -2, -2), (2, 2, 2)))
    r = np.linalg.norm(nodes, axis=1)
    radii, counts = np.unique(np.round(r, 4), return_counts=True)
    np.testing.assert_allclose(radii, [1 / PHI ** 2, 1 / math.sqrt(3), 0.8665, 1.1832, SQRT2, 1.893],
                               atol=1e-4)
    assert list(counts) == [30, 20, 60, 60, 60, 60]


# Rational real lines (point, direction) of the Clebsch cubic in MathWorld's chart,
# found by solving for the lines x = p + t d on which all four coefficients of the
# cubic f(p + t d) vanish (22 lines with d = (1, a, b); the rest have d_x = 0).
CLEBSCH_LINES = [
    ((0, 0, -1 / 3), (1, -1, 0)),
    ((0, 1 / 9, 0), (1, 1 / 3, 0)),
    ((0, 1 / 3, 0), (1, -1, 0)),
    ((0, 1 / 3, 2 / 3), (1, 0, -1)),
    ((0, 0, -1 / 3), (1, 0, 3)),
]


@pytest.mark.parametrize("name", sorted(presets.PARAMETERS))
def test_parametric_presets_at_their_defaults_are_the_presets(name):
    # Same zero set: the coefficients are proportional (Kummer's by 3 - mu^2, the others by 1).
    surface, defaults = presets.parametric(name)
    assert set(surface.names) == set(defaults)
    got = surface.coefficient_values(defaults)
    preset = presets.get(name)
    expected = {m: c / preset.scale for m, c in preset.terms.items()}  # as given, before normalisation
    assert got.keys() == expected.keys()
    ratio = got[next(iter(expected))] / next(iter(expected.values()))
    for m, c in expected.items():
        assert got[m] == pytest.approx(ratio * c, rel=1e-12)
    assert ratio == pytest.approx(3 - presets.KUMMER_MU ** 2 if name == "kummer_quartic" else 1.0, rel=1e-12)


def test_presets_without_parameters_have_none():
    assert presets.parametric("barth_sextic") == (None, {})
