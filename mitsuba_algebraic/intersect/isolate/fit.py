"""The certified fit: Bernstein coefficients of the interpolant of f's samples, with bounds.

Item 2 of the error model in :mod:`mitsuba_algebraic.intersect.isolate` (:func:`certified_fit`: the
coefficients' own rounding) and the amplification of item 3 (:func:`amplification`: how much a
sample error reaches a subdivided node's coefficients).
"""
import functools
from typing import NamedTuple

import drjit as dr
import numpy as np

from ... import numerics as polyutils
from ... import settings
from ...bases import bernstein
from .error_bounds import MARGIN, gamma, max_abs, unit_roundoff

__all__ = ["Fit", "amplification", "certified_fit", "fit_matrix"]


class Fit(NamedTuple):
    """Result of :func:`certified_fit`."""

    #: Bernstein coefficients on the segment-local [0, 1] (list of Float).
    coeffs: list
    #: Bound on the coefficients' own rounding (Float).
    rounding: object


@functools.cache
def fit_matrix(degree):
    """float64 ``M`` with ``b = M f``: Bernstein coefficients (on [0, 1]) of the interpolant of
    the values ``f`` at ``polyutils.chebyshev_lobatto_nodes(degree)``."""
    nodes = polyutils.chebyshev_lobatto_nodes(degree)
    return np.linalg.inv(bernstein.bern_basis_matrix(degree, nodes))


@functools.cache
def amplification(degree, levels=None):
    """``rho[l]``: bound on how much a sample error reaches a level-``l`` node's coefficients.

    ``rho[l] = max over k, i of sum_j |(S_{l,k} M)_ij|`` where ``S_{l,k}`` maps Bernstein
    coefficients on [0, 1] to those on ``[k/2^l, (k+1)/2^l]``; computed exhaustively in float64
    for ``l <= levels`` (``settings.ISOLATE_AMPLIFICATION_LEVELS``). Deeper nodes use the last
    entry: ``S_child = S' S_parent`` with ``S'`` non-negative and row-stochastic, so row sums never
    grow with depth.

    Returns
    -------
    tuple of float
    """
    levels = settings.ISOLATE_AMPLIFICATION_LEVELS if levels is None else levels
    rho = []
    for level in range(levels + 1):
        node = _node_matrices(degree, level)
        r = max(float(np.abs(c).sum(axis=1).max()) for c in node)
        rho.append(min(r, rho[-1]) if rho else r)
    return tuple(v * MARGIN for v in rho)


def _node_matrices(degree, level):
    """Rows of the samples-to-coefficients matrices of every level-``level`` dyadic node:
    ``node[i][k]`` maps the N+1 samples to coefficient ``i`` of node ``k`` (fit, then de Casteljau
    cuts at the node's ends)."""
    m = fit_matrix(degree)
    n = 1 << level
    k = np.arange(n, dtype=np.float64)[:, None]
    rows = [np.broadcast_to(m[i], (n, degree + 1)) for i in range(degree + 1)]
    left, _ = bernstein.bern_split(rows, (k + 1.0) / n)
    _, node = bernstein.bern_split(left, k / (k + 1.0))
    return node


def certified_fit(values):
    """Bernstein coefficients interpolating ``values`` at the Chebyshev–Lobatto nodes, with a
    bound on their own rounding.

    Parameters
    ----------
    values : list of Float
        ``f`` at ``polyutils.chebyshev_lobatto_nodes(N)`` (ascending on [0, 1]); float32 or
        float64 Dr.Jit arrays (the fit runs in their precision). Their errors reach the
        coefficients as :func:`amplification` describes.

    Returns
    -------
    Fit
        ``coeffs = M values`` (dot products with the float64-precomputed inverse ``M`` of the
        Bernstein collocation matrix, rounded to the values' precision) and
        ``rounding = gamma_{N+2} ||M||_inf max|values|`` bounding their rounding (Higham §3.1; the ``+ 1``
        covers rounding ``M`` itself).
    """
    n = len(values) - 1
    u = unit_roundoff(values[0])
    m = fit_matrix(n)
    coeffs = []
    for row in m:
        acc = None
        for mij, v in zip(row, values):
            acc = float(mij) * v if acc is None else dr.fma(float(mij), v, acc)
        coeffs.append(acc)
    vmax = max_abs(values)
    norm = float(np.abs(m).sum(axis=1).max())
    return Fit(coeffs, vmax * (gamma(n + 2, u) * norm * MARGIN))
