"""chebyshev: QR fit from Chebyshev–Lobatto samples and Clenshaw evaluation of T_i(2s - 1)
vs numpy.polynomial.chebyshev."""
import _bases
import numpy as np
import pytest
from numpy.polynomial import chebyshev as C

from mitsuba_algebraic import bases as basis
from mitsuba_algebraic.bases import chebyshev


def ref(c, s):
    return C.chebval(2.0 * np.asarray(s) - 1.0, c)


@pytest.mark.parametrize("n", _bases.DEGREES)
def test_fit_reproduces_random_polynomial_float64(n):
    _bases.check_numpy_fit("chebyshev", ref, n, seed=n)


@pytest.mark.parametrize("n", _bases.DEGREES)
def test_fit_reproduces_random_polynomial_drjit_float32(variant, n):
    _bases.check_drjit_fit("chebyshev", ref, n, seed=100 + n)


@pytest.mark.parametrize("n", _bases.DEGREES)
def test_clenshaw_matches_numpy_chebval(variant, n):
    _bases.check_evaluate("chebyshev", ref, n, seed=200 + n)


@pytest.mark.parametrize("n", [1, 4, 12])
def test_to_bernstein_is_exact_conversion(variant, n):
    _bases.check_to_bernstein("chebyshev", ref, n, seed=300 + n)


def test_domain_is_unit_interval_mapped_to_minus_one_one():
    # T_i(2s - 1) at s = 0, 1/2, 1 is (-1)^i, cos(i pi / 2), 1.
    h = chebyshev.cheb_basis_matrix(3, [0.0, 0.5, 1.0])
    assert np.allclose(h, [[1, -1, 1, -1], [1, 0, -1, 0], [1, 1, 1, 1]], atol=1e-15)


def test_get_returns_chebyshev_class():
    assert isinstance(basis.get("chebyshev", 5), chebyshev.Chebyshev)
