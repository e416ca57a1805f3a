"""monomial: QR fit from Chebyshev–Lobatto samples and Horner evaluation vs numpy.polynomial."""
import _bases
import numpy as np
import pytest
from numpy.polynomial import polynomial as P

from mitsuba_algebraic import bases as basis
from mitsuba_algebraic.bases import monomial


def ref(c, s):
    return P.polyval(s, c)


@pytest.mark.parametrize("n", _bases.DEGREES)
def test_fit_reproduces_random_polynomial_float64(n):
    _bases.check_numpy_fit("monomial", ref, n, seed=n)


@pytest.mark.parametrize("n", _bases.DEGREES)
def test_fit_reproduces_random_polynomial_drjit_float32(variant, n):
    _bases.check_drjit_fit("monomial", ref, n, seed=100 + n)


@pytest.mark.parametrize("n", _bases.DEGREES)
def test_horner_matches_numpy_polyval(variant, n):
    _bases.check_evaluate("monomial", ref, n, seed=200 + n)


@pytest.mark.parametrize("n", [1, 4, 12])
def test_to_bernstein_is_exact_conversion(variant, n):
    _bases.check_to_bernstein("monomial", ref, n, seed=300 + n)


def test_basis_matrix_is_vandermonde_on_unit_interval():
    s = np.array([0.0, 0.25, 1.0])
    assert np.array_equal(monomial.mono_basis_matrix(2, s), [[1, 0, 0], [1, 0.25, 0.0625], [1, 1, 1]])


def test_get_returns_monomial_class():
    b = basis.get("monomial", 3)
    assert isinstance(b, monomial.Monomial) and b.degree == 3
