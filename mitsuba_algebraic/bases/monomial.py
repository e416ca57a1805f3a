"""Monomial basis ``M_i(s) = s^i`` on the segment-local ``s`` in ``[0, 1]``.

Pure functions (numpy.polynomial style): :func:`mono_basis_matrix`, :func:`mono_fit`,
:func:`mono_evaluate` (Horner), :func:`mono_bernstein_matrix`; and the class :class:`Monomial`.
Coefficients are lists of Dr.Jit Floats or numpy float64 values, lowest order first.
"""
from fractions import Fraction
from math import comb

import numpy as np

from .. import numerics as polyutils
from .base import Basis

__all__ = ["Monomial", "mono_basis_matrix", "mono_bernstein_matrix", "mono_evaluate", "mono_fit",
           "mono_to_bernstein_fractions"]


def mono_basis_matrix(n, s):
    """float64 Vandermonde matrix ``H[j, i] = s_j^i``, ``i = 0..n`` (domain ``s`` in [0, 1])."""
    return np.vander(np.asarray(s, dtype=np.float64), n + 1, increasing=True)


def mono_fit(values):
    """Monomial coefficients (in ``s`` on [0, 1]) interpolating ``values`` at the
    Chebyshev–Lobatto nodes, by back-substitution on the precomputed float64 QR of ``H``.

    Parameters
    ----------
    values : sequence
        ``f(s_k)`` at ``polyutils.chebyshev_lobatto_nodes(len(values) - 1)``.

    Returns
    -------
    list
        ``len(values)`` coefficients, same kind as ``values``.
    """
    return polyutils.solve_qr(polyutils.qr_factors(mono_basis_matrix, len(values) - 1), values)


def mono_evaluate(coeffs, s):
    """Evaluate ``sum_i coeffs[i] s^i`` by Horner's scheme.

    Notes
    -----
    Horner's rule (W. G. Horner, 1819; N. J. Higham, *Accuracy and Stability of Numerical
    Algorithms*, 2nd ed., SIAM 2002, §5.1), one fused multiply-add per coefficient on Dr.Jit.
    """
    acc = coeffs[-1]
    for c in reversed(coeffs[:-1]):
        acc = polyutils.fma(acc, s, c)
    return acc


def mono_to_bernstein_fractions(n):
    """Exact rational matrix ``T`` with ``b = T a`` (monomial ``a`` -> Bernstein ``b``, on [0, 1]).

    Notes
    -----
    ``b_j = sum_{i <= j} C(j, i) / C(n, i) a_i`` (R. T. Farouki and V. T. Rajan, "Algorithms for
    polynomials in Bernstein form", CAGD 5, 1988, eq. (13)).
    """
    return [[Fraction(comb(j, i), comb(n, i)) if i <= j else Fraction(0) for i in range(n + 1)]
            for j in range(n + 1)]


def mono_bernstein_matrix(n):
    """``(T, dT)``: float64 monomial-to-Bernstein matrix, each entry correctly rounded from the
    exact rational, and its error bound (half an ulp)."""
    t = np.array([[float(v) for v in row] for row in mono_to_bernstein_fractions(n)])
    return t, np.abs(t) * 2.0 ** -53


class Monomial(Basis):
    """Monomial basis ``s^i`` on [0, 1]; evaluation by Horner's scheme."""

    name = "monomial"
    _fit = staticmethod(mono_fit)
    _evaluate = staticmethod(mono_evaluate)
    _basis_matrix = staticmethod(mono_basis_matrix)
    _bernstein_matrix = staticmethod(mono_bernstein_matrix)
