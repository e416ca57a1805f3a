"""Chebyshev basis ``T_i(2 s - 1)`` on the segment-local ``s`` in ``[0, 1]``.

The paper's ``T_i(x) = cos(i arccos x)`` live on ``x`` in [-1, 1]; the segment's [0, 1] is mapped
there by ``x = 2 s - 1`` (shifted Chebyshev polynomials). Pure functions:
:func:`cheb_basis_matrix`, :func:`cheb_fit`, :func:`cheb_evaluate` (Clenshaw),
:func:`cheb_bernstein_matrix`; and the class :class:`Chebyshev`.
"""
from fractions import Fraction

import numpy as np

from .. import numerics as polyutils
from . import monomial
from .base import Basis

__all__ = ["Chebyshev", "cheb_basis_matrix", "cheb_bernstein_matrix", "cheb_evaluate", "cheb_fit"]


def cheb_basis_matrix(n, s):
    """float64 ``H[j, i] = T_i(2 s_j - 1)`` (domain ``s`` in [0, 1])."""
    return np.polynomial.chebyshev.chebvander(2.0 * np.asarray(s, dtype=np.float64) - 1.0, n)


def cheb_fit(values):
    """Chebyshev coefficients (of ``T_i(2s - 1)``) interpolating ``values`` at the
    Chebyshev–Lobatto nodes, by back-substitution on the precomputed float64 QR of ``H``."""
    return polyutils.solve_qr(polyutils.qr_factors(cheb_basis_matrix, len(values) - 1), values)


def cheb_evaluate(coeffs, s):
    """Evaluate ``sum_i coeffs[i] T_i(2 s - 1)`` by Clenshaw's recurrence.

    Notes
    -----
    ``b_k = c_k + 2 x b_{k+1} - b_{k+2}``, ``p = c_0 + x b_1 - b_2`` with ``x = 2 s - 1``
    (C. W. Clenshaw, "A note on the summation of Chebyshev series", Math. Comp. 9, 1955;
    the same recurrence as ``numpy.polynomial.chebyshev.chebval``).
    """
    x = 2.0 * s - 1.0
    if len(coeffs) == 1:
        return coeffs[0] + 0.0 * x
    x2 = 2.0 * x
    b1, b2 = coeffs[-1], 0.0
    for c in reversed(coeffs[1:-1]):
        b1, b2 = polyutils.fma(x2, b1, c - b2), b1
    return polyutils.fma(x, b1, coeffs[0] - b2)


def _shifted_chebyshev_monomials(n):
    """Integer monomial coefficients (in ``s``) of ``T_i(2 s - 1)``, ``i = 0..n``."""
    rows = [[1] + [0] * n, [-1, 2] + [0] * (n - 1)][: n + 1]
    for _ in range(2, n + 1):
        prev, prev2 = rows[-1], rows[-2]
        # T_{k+1} = 2 (2s - 1) T_k - T_{k-1}
        rows.append([-2 * prev[j] + (4 * prev[j - 1] if j else 0) - prev2[j] for j in range(n + 1)])
    return rows


def cheb_bernstein_matrix(n):
    """``(T, dT)``: float64 Chebyshev-to-Bernstein matrix (exact rationals, correctly rounded)
    and its half-ulp error bound."""
    mono = monomial.mono_to_bernstein_fractions(n)
    cheb = _shifted_chebyshev_monomials(n)
    t = np.array([[float(sum((mono[j][k] * cheb[i][k] for k in range(n + 1)), Fraction(0)))
                   for i in range(n + 1)] for j in range(n + 1)])
    return t, np.abs(t) * 2.0 ** -53


class Chebyshev(Basis):
    """Shifted Chebyshev basis ``T_i(2s - 1)`` on [0, 1]; evaluation by Clenshaw."""

    name = "chebyshev"
    _fit = staticmethod(cheb_fit)
    _evaluate = staticmethod(cheb_evaluate)
    _basis_matrix = staticmethod(cheb_basis_matrix)
    _bernstein_matrix = staticmethod(cheb_bernstein_matrix)
