"""lagrange: fit at the Chebyshev–Lobatto nodes and barycentric evaluation vs
numpy.polynomial.polynomial.polyfit through the nodes."""
import _bases
import mitsuba as mi
import numpy as np
import pytest
from numpy.polynomial import polynomial as P

from mitsuba_algebraic import bases as basis
from mitsuba_algebraic import numerics as polyutils
from mitsuba_algebraic.bases import lagrange


def ref(c, s):
    """polyfit through the nodes, on [0, 1] mapped to [-1, 1] (Polynomial.fit) for conditioning."""
    n = len(c) - 1
    nodes = polyutils.chebyshev_lobatto_nodes(n)
    return np.polynomial.Polynomial.fit(nodes, c, n, domain=[0.0, 1.0])(s)


def ref_slack(c):
    """The reference's own error: a least-squares fit is accurate to ~cond(V) eps |c| (V: the
    Vandermonde matrix of the mapped nodes); factor 10 for the constant in that bound."""
    n = len(c) - 1
    v = P.polyvander(2.0 * polyutils.chebyshev_lobatto_nodes(n) - 1.0, n)
    return 10 * np.linalg.cond(v) * _bases.EPS64 * np.linalg.norm(c)


@pytest.mark.parametrize("n", _bases.DEGREES)
def test_fit_reproduces_random_polynomial_float64(n):
    _bases.check_numpy_fit("lagrange", ref, n, seed=n, ref_slack=ref_slack)


@pytest.mark.parametrize("n", _bases.DEGREES)
def test_fit_reproduces_random_polynomial_drjit_float32(variant, n):
    _bases.check_drjit_fit("lagrange", ref, n, seed=100 + n)


@pytest.mark.parametrize("n", _bases.DEGREES)
def test_barycentric_matches_polyfit_interpolant(variant, n):
    _bases.check_evaluate("lagrange", ref, n, seed=200 + n, ref_slack=ref_slack)


@pytest.mark.parametrize("n", [1, 4, 12])
def test_to_bernstein_is_exact_conversion(variant, n):
    _bases.check_to_bernstein("lagrange", ref, n, seed=300 + n, ref_slack=ref_slack)


@pytest.mark.parametrize("n", [1, 2, 7])
def test_fit_is_the_identity(variant, n):
    values = [mi.Float(1.5 * k - 2.0) for k in range(n + 1)]
    assert [v.numpy()[0] for v in lagrange.lag_fit(values)] == [1.5 * k - 2.0 for k in range(n + 1)]


@pytest.mark.parametrize("n", [1, 5, 12])
def test_evaluation_exactly_at_a_node_returns_its_coefficient(variant, n):
    rng = np.random.default_rng(n)
    c = np.float32(rng.normal(size=n + 1)).astype(np.float64)
    nodes = polyutils.chebyshev_lobatto_nodes(n)
    assert np.array_equal(lagrange.lag_evaluate(list(c), nodes), c)
    # float32 nodes: s equals the traced node constant exactly
    got = lagrange.lag_evaluate([mi.Float(float(v)) for v in c], mi.Float(nodes)).numpy()
    assert np.array_equal(got, np.float32(c))


def test_get_returns_lagrange_class():
    assert isinstance(basis.get("lagrange", 4), lagrange.Lagrange)
