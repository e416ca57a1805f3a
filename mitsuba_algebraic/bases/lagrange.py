"""Lagrange basis on the Chebyshev–Lobatto nodes of the segment-local ``s`` in ``[0, 1]``.

``L_i^N(s) = prod_{k != i} (s - x_k) / (x_i - x_k)`` with ``x_k =
polyutils.chebyshev_lobatto_nodes(N)``, so the coefficients are the values at the nodes.
Pure functions: :func:`lag_basis_matrix`, :func:`lag_fit`, :func:`lag_evaluate` (barycentric),
:func:`lag_bernstein_matrix`; and the class :class:`Lagrange`.
"""
import numpy as np

from .. import numerics as polyutils
from . import bernstein
from .base import Basis

__all__ = ["Lagrange", "lag_basis_matrix", "lag_bernstein_matrix", "lag_evaluate", "lag_fit"]


def lag_basis_matrix(n, s):
    """float64 ``H[j, i] = L_i^n(s_j)`` (domain ``s`` in [0, 1]); the identity at the nodes."""
    x = polyutils.chebyshev_lobatto_nodes(n)
    s = np.asarray(s, dtype=np.float64)
    h = np.ones((s.size, n + 1))
    for i in range(n + 1):
        for k in range(n + 1):
            if k != i:
                h[:, i] *= (s - x[k]) / (x[i] - x[k])
    return h


def lag_fit(values):
    """Lagrange coefficients interpolating ``values`` at the Chebyshev–Lobatto nodes.

    Goes through the same QR back-substitution as the other bases; ``H`` is the identity, its
    Householder factors are exactly ``±I`` and :func:`polyutils.solve_qr` skips exact zeros and
    ±1 factors, so the traced solve is just (double) negations of the inputs.
    """
    return polyutils.solve_qr(polyutils.qr_factors(lag_basis_matrix, len(values) - 1), values)


def lag_evaluate(coeffs, s):
    """Evaluate the interpolant through ``(x_k, coeffs[k])`` by the barycentric formula.

    ``p(s) = sum_k w_k c_k / (s - x_k) / sum_k w_k / (s - x_k)`` with the Chebyshev–Lobatto
    weights of :func:`polyutils.barycentric_weights`; where ``s`` equals a node exactly the
    node's coefficient is returned (the formula would divide by zero there).

    Notes
    -----
    The "second (true) form" of the barycentric formula, J.-P. Berrut and L. N. Trefethen,
    "Barycentric Lagrange interpolation", SIAM Review 46(3), 2004, eq. (4.2); forward stable for
    Chebyshev points (N. J. Higham, IMA J. Numer. Anal. 24, 2004).
    """
    n = len(coeffs) - 1
    x = polyutils.chebyshev_lobatto_nodes(n)
    w = polyutils.barycentric_weights(n)
    num = den = exact_value = at_node = None
    # numpy only: where s is a node the (discarded) quotient may divide by zero.
    with np.errstate(divide="ignore", invalid="ignore"):
        for k in range(n + 1):
            diff = s - float(x[k])
            hit = diff == 0.0
            q = float(w[k]) / polyutils.select(hit, 1.0, diff)
            num = q * coeffs[k] if num is None else polyutils.fma(q, coeffs[k], num)
            den = q if den is None else den + q
            exact_value = coeffs[k] if exact_value is None else polyutils.select(hit, coeffs[k], exact_value)
            at_node = hit if at_node is None else at_node | hit
        return polyutils.select(at_node, exact_value, num / den)


def lag_bernstein_matrix(n):
    """``(T, dT)``: float64 Lagrange-to-Bernstein matrix ``T = H_B(x)^-1`` (Bernstein basis
    matrix on the nodes, inverted in float64) and the first-order perturbation bound
    ``cond(H_B) u |T|_max`` on its entries (Higham, *Accuracy and Stability*, §7.1)."""
    hb = bernstein.bern_basis_matrix(n, polyutils.chebyshev_lobatto_nodes(n))
    t = np.linalg.solve(hb, np.eye(n + 1))
    err = 4.0 * (n + 1) * np.linalg.cond(hb) * 2.0 ** -53 * np.abs(t).max()
    return t, np.full_like(t, err)


class Lagrange(Basis):
    """Lagrange basis on the Chebyshev–Lobatto nodes of [0, 1]; barycentric evaluation."""

    name = "lagrange"
    _fit = staticmethod(lag_fit)
    _evaluate = staticmethod(lag_evaluate)
    _basis_matrix = staticmethod(lag_basis_matrix)
    _bernstein_matrix = staticmethod(lag_bernstein_matrix)
