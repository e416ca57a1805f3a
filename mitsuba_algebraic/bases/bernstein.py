"""Bernstein basis ``B_i^N(s) = C(N, i) s^i (1 - s)^(N - i)`` on the segment-local ``s`` in ``[0, 1]``.

Pure functions: :func:`bern_basis_matrix`, :func:`bern_fit`, :func:`bern_evaluate`
(de Casteljau), :func:`bern_split` (de Casteljau subdivision), :func:`bern_bernstein_matrix`;
and the class :class:`Bernstein`. Coefficients are lists of Dr.Jit Floats or numpy float64 values.
"""
from math import comb

import numpy as np

from .. import numerics as polyutils
from .base import Basis

__all__ = ["Bernstein", "bern_basis_matrix", "bern_bernstein_matrix", "bern_evaluate", "bern_fit", "bern_split"]


def bern_basis_matrix(n, s):
    """float64 ``H[j, i] = C(n, i) s_j^i (1 - s_j)^(n - i)`` (domain ``s`` in [0, 1])."""
    s = np.asarray(s, dtype=np.float64)[:, None]
    i = np.arange(n + 1)[None, :]
    binom = np.array([comb(n, k) for k in range(n + 1)], dtype=np.float64)[None, :]
    return binom * s ** i * (1.0 - s) ** (n - i)


def bern_fit(values):
    """Bernstein coefficients (on [0, 1]) interpolating ``values`` at the Chebyshev–Lobatto
    nodes, by back-substitution on the precomputed float64 QR of ``H``."""
    return polyutils.solve_qr(polyutils.qr_factors(bern_basis_matrix, len(values) - 1), values)


def _lerp(a, b, s):
    # a + s (b - a): one subtraction and one fused multiply-add per point of the triangle.
    return polyutils.fma(s, b - a, a)


def bern_evaluate(coeffs, s):
    """Evaluate ``sum_i coeffs[i] B_i^N(s)`` by the de Casteljau algorithm (O(N^2)).

    Notes
    -----
    P. de Casteljau (1959); G. Farin, *Curves and Surfaces for CAGD*, 5th ed., 2002, §4.2.
    Each level linearly interpolates neighbours, ``b_i <- b_i + s (b_{i+1} - b_i)``.
    """
    b = list(coeffs)
    for level in range(len(b) - 1, 0, -1):
        b = [_lerp(b[i], b[i + 1], s) for i in range(level)]
    return b[0]


def bern_split(coeffs, s):
    """Subdivide at ``s``: Bernstein coefficients of the polynomial on ``[0, s]`` and ``[s, 1]``,
    each re-parametrised to [0, 1].

    Returns
    -------
    (left, right) : tuple of lists
        ``left(u) = p(s u)`` and ``right(u) = p(s + (1 - s) u)``.

    Notes
    -----
    The two outer edges of the de Casteljau triangle (Farin, *Curves and Surfaces for CAGD*,
    §4.6 "Subdivision").
    """
    b = list(coeffs)
    left, right = [b[0]], [b[-1]]
    for level in range(len(b) - 1, 0, -1):
        b = [_lerp(b[i], b[i + 1], s) for i in range(level)]
        left.append(b[0])
        right.append(b[-1])
    return left, right[::-1]


def bern_bernstein_matrix(n):
    """``(I, 0)``: the Bernstein coefficients are already Bernstein."""
    return np.eye(n + 1), np.zeros((n + 1, n + 1))


class Bernstein(Basis):
    """Bernstein basis on [0, 1]; evaluation by de Casteljau."""

    name = "bernstein"
    _fit = staticmethod(bern_fit)
    _evaluate = staticmethod(bern_evaluate)
    _basis_matrix = staticmethod(bern_basis_matrix)
    _bernstein_matrix = staticmethod(bern_bernstein_matrix)
