"""The shared (thin) base class of the four polynomial bases (their registry: :mod:`.bases`).

A :class:`Basis` instance fixes a basis and a degree ``N``; coefficients are plain lists of
``N + 1`` Dr.Jit Floats or numpy float64 values, parametrised by the segment-local ``s`` in
``[0, 1]``. Subclasses (in ``monomial``, ``bernstein``, ``lagrange``, ``chebyshev``) only plug in
the module's pure functions; everything here is basis-independent.

Conversion to Bernstein form (:meth:`Basis.to_bernstein`) is a linear map ``b = T c`` on the
same ``[0, 1]``. ``T`` is mathematically exact (the isolator relies on that for certified root
isolation via the Bernstein convex-hull property); its float64 constants carry at most the error
reported in the matrix's error bound, and :meth:`Basis.to_bernstein_error` bounds the rounding
of applying it in the coefficients' precision.
"""
import functools

import drjit as dr
import numpy as np

from .. import numerics as polyutils
from .. import settings

__all__ = ["Basis"]


class Basis:
    """A polynomial basis of fixed degree on the segment-local parameter ``s`` in ``[0, 1]``.

    Parameters
    ----------
    degree : int
        ``1 <= degree <= settings.MAX_DEGREE``.

    Notes
    -----
    Subclasses set ``name`` and the static functions ``_fit``, ``_evaluate``, ``_basis_matrix``
    and ``_bernstein_matrix`` (``n -> (T, dT)``: float64 conversion matrix and an elementwise
    bound on its error), and are made available by name with :func:`register`.
    """

    name = None

    def __init__(self, degree: int):
        if isinstance(degree, bool) or not isinstance(degree, (int, np.integer)):
            raise TypeError(f"{type(self).__name__}: degree must be an int, got {type(degree).__name__}")
        if not 1 <= degree <= settings.MAX_DEGREE:
            raise ValueError(f"{type(self).__name__}: degree must be in 1..{settings.MAX_DEGREE}, got {degree}")
        self.degree = int(degree)

    def __repr__(self):
        return f"{type(self).__name__}(degree={self.degree})"

    def nodes(self):
        """The fitting nodes: ``polyutils.chebyshev_lobatto_nodes(degree)`` (float64, on [0, 1])."""
        return polyutils.chebyshev_lobatto_nodes(self.degree)

    def basis_matrix(self, s):
        """float64 ``H[j, i] = h_i(s_j)`` for the points ``s``."""
        return type(self)._basis_matrix(self.degree, np.asarray(s, dtype=np.float64))

    def fit(self, values):
        """Coefficients interpolating ``values`` (f at :meth:`nodes`), by the QR solve."""
        if len(values) != self.degree + 1:
            raise ValueError(f"{self!r}.fit(): expected {self.degree + 1} values, got {len(values)}")
        return type(self)._fit(values)

    def evaluate(self, coeffs, s):
        """Evaluate the polynomial with ``coeffs`` at ``s`` (the module's stable algorithm)."""
        return type(self)._evaluate(coeffs, s)

    def bernstein_matrix(self):
        """``(T, dT)``: float64 matrix with ``b = T c`` and an elementwise bound on its error."""
        return _conversion(type(self), self.degree)

    def to_bernstein(self, coeffs):
        """Exact conversion of ``coeffs`` to Bernstein coefficients on the same ``[0, 1]``.

        Returns a list of the same kind as ``coeffs`` (Dr.Jit Floats or numpy values).
        """
        t, _ = self.bernstein_matrix()
        return [polyutils.combine(tuple(float(v) for v in row), coeffs) for row in t]

    def to_bernstein_error(self, coeffs):
        """Upper bound on ``|to_bernstein(coeffs)[j] - (T_exact c)[j]|`` per coefficient.

        Covers the float64 error of ``T``, the rounding of ``T`` to the coefficients' precision
        and the rounding of the dot products (``gamma_k = k u / (1 - k u)``, N. J. Higham,
        *Accuracy and Stability of Numerical Algorithms*, 2nd ed., §3.1), with ``u = 2^-24`` for
        float32 Dr.Jit arrays and ``2^-53`` otherwise. Not included: errors already in ``coeffs``.
        """
        is_f32 = dr.is_array_v(coeffs[0]) and dr.type_v(coeffs[0]) == dr.VarType.Float32
        e = _error_matrix(type(self), self.degree, 2.0 ** -24 if is_f32 else 2.0 ** -53)
        mags = [abs(c) for c in coeffs]
        return [polyutils.combine(tuple(float(v) for v in row), mags) for row in e]


@functools.cache
def _conversion(cls, n):
    t, dt = cls._bernstein_matrix(n)
    return np.asarray(t, dtype=np.float64), np.asarray(dt, dtype=np.float64)


@functools.cache
def _error_matrix(cls, n, u):
    t, dt = _conversion(cls, n)
    k = np.count_nonzero(t, axis=1)[:, None] + 1
    gamma = k * (u + 2.0 ** -53) / (1.0 - k * u)
    # Rounded up a little so the float64 evaluation of the bound does not under-estimate it.
    return (gamma * np.abs(t) + dt) * (1.0 + 1e-6)
