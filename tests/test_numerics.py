"""polyutils: Chebyshev–Lobatto nodes, barycentric weights, QR precompute + back-substitution;
and the shared Basis behaviour (basis.get) over all four bases."""
import mitsuba as mi
import numpy as np
import pytest

from mitsuba_algebraic import bases as basis
from mitsuba_algebraic import numerics as polyutils
from mitsuba_algebraic import settings
from mitsuba_algebraic.bases import monomial


@pytest.fixture(params=basis.names())
def fitted_basis(request):
    return basis.get(request.param, 5)


@pytest.mark.parametrize("n", [1, 2, 3, 8, 13, 24])
def test_nodes_are_chebyshev_lobatto_on_unit_interval(n):
    x = polyutils.chebyshev_lobatto_nodes(n)
    k = np.arange(n + 1)
    assert x.shape == (n + 1,) and x[0] == 0.0 and x[-1] == 1.0
    assert np.all(np.diff(x) > 0)
    assert np.allclose(x, (1 - np.cos(np.pi * k / n)) / 2, rtol=0, atol=1e-15)
    assert np.max(np.abs(x + x[::-1] - 1.0)) <= 2.0 ** -52  # symmetric about 1/2 to round-off
    if n % 2 == 0:
        assert x[n // 2] == 0.5


@pytest.mark.parametrize("n,exc", [(0, ValueError), (-3, ValueError), (2.0, TypeError), (True, TypeError)])
def test_nodes_reject_bad_degree(n, exc):
    with pytest.raises(exc, match="n must"):
        polyutils.chebyshev_lobatto_nodes(n)


@pytest.mark.parametrize("n", [1, 4, 9])
def test_barycentric_weights_are_proportional_to_the_generic_formula(n):
    x = polyutils.chebyshev_lobatto_nodes(n)
    generic = np.array([1.0 / np.prod([x[j] - x[k] for k in range(n + 1) if k != j]) for j in range(n + 1)])
    ratio = polyutils.barycentric_weights(n) / generic
    assert np.allclose(ratio, ratio[0], rtol=1e-12)


@pytest.mark.parametrize("n", [1, 5, 12])
def test_qr_factors_reconstruct_the_basis_matrix(n):
    qt, r = polyutils.qr_factors(monomial.mono_basis_matrix, n)
    q, r = np.array(qt).T, np.array(r)
    h = np.vander(polyutils.chebyshev_lobatto_nodes(n), n + 1, increasing=True)
    assert np.allclose(q.T @ q, np.eye(n + 1), atol=1e-14)
    assert np.array_equal(r, np.triu(r))
    assert np.allclose(q @ r, h, atol=1e-14)
    assert polyutils.qr_factors(monomial.mono_basis_matrix, n) is polyutils.qr_factors(monomial.mono_basis_matrix, n)


@pytest.mark.parametrize("n", [1, 6])
def test_solve_qr_solves_the_system_on_numpy_and_drjit(variant, n):
    rng = np.random.default_rng(n)
    h = np.vander(polyutils.chebyshev_lobatto_nodes(n), n + 1, increasing=True)
    f = rng.normal(size=n + 1)
    factors = polyutils.qr_factors(monomial.mono_basis_matrix, n)
    expected = np.linalg.solve(h, f)
    # forward error of a backward-stable solve: <= ~cond(H) eps |c|
    tol64 = 10 * np.linalg.cond(h) * 2.0 ** -53 * np.linalg.norm(expected)
    assert np.allclose(polyutils.solve_qr(factors, list(f)), expected, rtol=0, atol=tol64)
    f32 = np.float32(f)
    got = [v.numpy()[0] for v in polyutils.solve_qr(factors, [mi.Float(float(v)) for v in f32])]
    # float32: error <= ~cond(H) u |c|
    tol = 10 * np.linalg.cond(h) * 2.0 ** -24 * np.linalg.norm(expected)
    assert np.allclose(got, np.linalg.solve(h, np.float64(f32)), rtol=0, atol=tol)


def test_solve_qr_rejects_wrong_number_of_values():
    with pytest.raises(ValueError, match="expected 4 values"):
        polyutils.solve_qr(polyutils.qr_factors(monomial.mono_basis_matrix, 3), [1.0, 2.0])


def test_every_basis_fits_and_evaluates_through_the_class(fitted_basis):
    p = np.polynomial.Polynomial([0.3, -1.0, 2.0, 0.5, -0.25, 1.0])
    coeffs = fitted_basis.fit(list(p(fitted_basis.nodes())))
    s = np.linspace(0, 1, 17)
    assert np.allclose(fitted_basis.evaluate(coeffs, s), p(s), atol=1e-12)
    from mitsuba_algebraic.bases.bernstein import bern_evaluate
    assert np.allclose(bern_evaluate(fitted_basis.to_bernstein(coeffs), s), p(s), atol=1e-12)
    with pytest.raises(ValueError, match="expected 6 values"):
        fitted_basis.fit([1.0, 2.0])


def test_get_rejects_unknown_names_and_degrees():
    with pytest.raises(ValueError, match="monomial, bernstein, lagrange, chebyshev"):
        basis.get("hermite", 3)
    with pytest.raises(ValueError, match="degree"):
        basis.get("monomial", settings.MAX_DEGREE + 1)
    with pytest.raises(ValueError, match="degree"):
        basis.get("monomial", 0)
    with pytest.raises(TypeError, match="degree"):
        basis.get("monomial", 2.5)
    with pytest.raises(TypeError, match="name"):
        basis.get(None, 2)
