"""Basis-independent numerics shared by the polynomial bases.

* :func:`chebyshev_lobatto_nodes` — the fitting grid on ``[0, 1]`` (the paper's Section 2.1).
* :func:`qr_factors` / :func:`solve_qr` — the float64 QR factorisation of a basis matrix ``H``
  on those nodes, computed once per (basis, degree), and the per-ray solve ``R c = Qᵀ f`` by
  back-substitution with the factors baked in as Python floats (so a Dr.Jit trace sees them as
  literals and Python loops over coefficients unroll at trace time).
* :func:`barycentric_weights` — Chebyshev–Lobatto weights for the barycentric formula.
* :func:`fma`, :func:`select` — tiny helpers so the same code runs on Dr.Jit arrays and on numpy.

Every function taking coefficient or value lists accepts lists of Dr.Jit Floats (any backend,
symbolic loops included) and lists of numpy float64 arrays/scalars alike.
"""
import functools

import drjit as dr
import numpy as np

__all__ = ["barycentric_weights", "chebyshev_lobatto_nodes", "combine", "fma", "qr_factors", "select", "solve_qr"]


def fma(a, b, c):
    """Return ``a * b + c``; a fused multiply-add when any operand is a Dr.Jit array.

    Parameters
    ----------
    a, b, c : drjit array, numpy array or float
    """
    if dr.is_array_v(a) or dr.is_array_v(b) or dr.is_array_v(c):
        return dr.fma(a, b, c)
    return a * b + c


def select(cond, a, b):
    """``a`` where ``cond`` else ``b``: :func:`drjit.select` on Dr.Jit masks, :func:`numpy.where`
    otherwise."""
    if dr.is_array_v(cond):
        return dr.select(cond, a, b)
    return np.where(cond, a, b)


def chebyshev_lobatto_nodes(n):
    """The ``n + 1`` Chebyshev–Lobatto (Chebyshev points of the second kind) nodes on ``[0, 1]``.

    Parameters
    ----------
    n : int
        Polynomial degree, ``n >= 1``.

    Returns
    -------
    numpy.ndarray
        float64 array of shape ``(n + 1,)``, ascending, ``x[0] == 0``, ``x[n] == 1``.

    Notes
    -----
    ``x_k = (1 - cos(pi k / n)) / 2``, written as ``(1 + sin(pi (2k - n) / (2n))) / 2`` so the
    grid is exactly symmetric about 1/2 in floating point (the trick of Chebfun's ``chebpts``;
    L. N. Trefethen, *Approximation Theory and Approximation Practice*, SIAM 2013, ch. 2).
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise TypeError(f"chebyshev_lobatto_nodes(): n must be an int, got {type(n).__name__}")
    if n < 1:
        raise ValueError(f"chebyshev_lobatto_nodes(): n must be >= 1, got {n}")
    k = np.arange(n + 1, dtype=np.float64)
    return 0.5 * (1.0 + np.sin(np.pi * (2.0 * k - n) / (2.0 * n)))


def barycentric_weights(n):
    """Barycentric weights of the ``n + 1`` Chebyshev–Lobatto nodes (any interval).

    Returns
    -------
    numpy.ndarray
        ``w_k = (-1)^k``, halved at ``k = 0`` and ``k = n`` (float64, shape ``(n + 1,)``).

    Notes
    -----
    J.-P. Berrut and L. N. Trefethen, "Barycentric Lagrange interpolation", SIAM Review 46(3),
    2004, eq. (5.4). A common factor cancels in the barycentric formula, so the interval and the
    node ordering (ascending here) do not matter.
    """
    w = np.where(np.arange(n + 1) % 2 == 0, 1.0, -1.0)
    w[0] *= 0.5
    w[-1] *= 0.5
    return w


@functools.cache
def qr_factors(basis_matrix, n):
    """float64 QR factors of ``H = basis_matrix(n, chebyshev_lobatto_nodes(n))``, cached.

    Parameters
    ----------
    basis_matrix : callable
        ``basis_matrix(n, s) -> H`` with ``H[j, i] = h_i(s_j)`` (e.g. ``monomial.mono_basis_matrix``).
    n : int
        Degree.

    Returns
    -------
    (qt, r) : tuple of tuples of float
        ``qt[i][j] = Q[j, i]`` and the upper-triangular ``r[i][j] = R[i, j]``, as Python floats
        ready to be baked into a trace.
    """
    h = basis_matrix(n, chebyshev_lobatto_nodes(n))
    q, r = np.linalg.qr(h)
    qt = tuple(tuple(float(v) for v in row) for row in q.T)
    rr = tuple(tuple(float(v) for v in row) for row in r)
    return qt, rr


def combine(row, values):
    """Linear combination ``sum_j row[j] * values[j]`` with Python-float constants ``row``.

    Exact-zero constants are skipped and ±1 are not multiplied, so a traced Dr.Jit expression
    only contains the operations that matter (e.g. the identity solve of the Lagrange basis).
    """
    acc = None
    for q, v in zip(row, values):
        if q == 0.0:
            continue
        term = v if q == 1.0 else (-v if q == -1.0 else q * v)
        acc = term if acc is None else acc + term
    return acc if acc is not None else 0.0 * values[0]


def solve_qr(factors, values):
    """Solve ``H c = f`` as ``R c = Qᵀ f`` by back-substitution.

    Parameters
    ----------
    factors : tuple
        ``(qt, r)`` from :func:`qr_factors`.
    values : sequence
        ``f``: the ``n + 1`` samples (Dr.Jit Floats or numpy float64 values).

    Returns
    -------
    list
        The ``n + 1`` coefficients, same kind as ``values``.

    Notes
    -----
    Householder QR (numpy/LAPACK ``geqrf``) then back-substitution, as in the paper's Section 2.1;
    see G. H. Golub and C. F. Van Loan, *Matrix Computations*, 4th ed., §5.3. The loops run in
    Python at trace time, so on Dr.Jit they unroll into straight-line code with literal constants.
    """
    qt, r = factors
    n1 = len(qt)
    if len(values) != n1:
        raise ValueError(f"solve_qr(): expected {n1} values (degree {n1 - 1}), got {len(values)}")
    y = [combine(row, values) for row in qt]
    c = [None] * n1
    for i in range(n1 - 1, -1, -1):
        acc = y[i]
        for j in range(i + 1, n1):
            if r[i][j] != 0.0:
                acc = acc - r[i][j] * c[j]
        c[i] = acc if r[i][i] == 1.0 else (-acc if r[i][i] == -1.0 else acc / r[i][i])
    return c

