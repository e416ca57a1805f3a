"""Surfaces with named parameters: f(x, y, z; p) whose coefficients are polynomials in p.

:class:`ParametricSurface` holds the equation's parametric form (from
:func:`parser.parse_parametric`) and instantiates a :class:`~mitsuba_algebraic.surfaces.polynomial.Surface`
for given parameter values. Its coefficients are then width-1 Dr.Jit ``Float64`` arrays, not
Python floats: traced code refers to them as variables, so a new parameter value does not
recompile any kernel; with Dr.Jit parameter values that carry gradients, the coefficients carry
them too.
"""
import math
from collections.abc import Mapping
from numbers import Real

import drjit as dr

from . import parser
from .polynomial import Surface, normalising_scale


def _float64_type(value):
    """The Dr.Jit Float64 type on the backend (and AD mode) of ``value``."""
    return dr.float64_array_t(type(value))


class ParametricSurface:
    """An algebraic surface whose coefficients are polynomials in named parameters.

    Parameters
    ----------
    names : tuple of str
        Parameter names, in the order of the exponent tuples of ``terms``.
    terms : dict[tuple[int, int, int], dict[tuple[int, ...], float]]
        As returned by :func:`parser.parse_parametric`.
    name : str
        Display name of the instantiated surfaces.
    bbox : None or ((xmin, ymin, zmin), (xmax, ymax, zmax))
        Default region of interest.

    Attributes
    ----------
    names, terms, name, bbox, equation (str or None)
    """

    def __init__(self, names, terms, name="", bbox=None):
        self.names = tuple(names)
        self.terms = {m: dict(c) for m, c in terms.items()}
        self.name = name
        self.bbox = bbox
        self.equation = None

    @classmethod
    def from_equation(cls, text, name="", bbox=None):
        """Parse ``text`` with :func:`parser.parse_parametric`."""
        names, terms = parser.parse_parametric(text)
        surface = cls(names, terms, name=name, bbox=bbox)
        surface.equation = text
        return surface

    def _check_values(self, values):
        if not isinstance(values, Mapping):
            raise TypeError(f"parameter values must be a dict name -> value, got {type(values).__name__}")
        missing = [n for n in self.names if n not in values]
        unknown = [n for n in values if n not in self.names]
        if missing or unknown:
            raise ValueError("equation parameters: " + "; ".join(
                part for part in (f"no value for {', '.join(map(repr, missing))}" if missing else "",
                                  f"{', '.join(map(repr, unknown))} not used by the equation" if unknown else "")
                if part))

    def coefficient_values(self, values):
        """The coefficients ``{(i, j, k): float}`` at Python-number parameter ``values`` (float64).

        Raises
        ------
        ValueError
            For a missing or unused parameter, a non-finite value, or a coefficient outside float32.
        """
        self._check_values(values)
        point = []
        for n in self.names:
            v = values[n]
            if isinstance(v, bool) or not isinstance(v, Real) or not math.isfinite(float(v)):
                raise ValueError(f"equation parameter {n!r} must be a finite number, got {v!r}")
            point.append(float(v))
        out = {}
        for m, poly in self.terms.items():
            c = math.fsum(k * math.prod(p ** e for p, e in zip(point, exps)) for exps, k in poly.items())
            if not math.isfinite(c) or abs(c) > parser.FLOAT32_MAX:
                raise ValueError(f"equation parameters {dict(zip(self.names, point))}: the coefficient of "
                                 f"x^{m[0]} y^{m[1]} z^{m[2]} is {c!r}, not finite in float32")
            out[m] = c
        return out

    def coefficient_expressions(self, values):
        """The coefficients as Dr.Jit expressions of Dr.Jit parameter ``values`` (width-1 Floats).

        Computed in Float64 with the values' AD mode, so they carry the parameters' gradients.
        """
        self._check_values(values)
        float64 = _float64_type(values[self.names[0]])
        point = [float64(values[n]) for n in self.names]
        out = {}
        for m, poly in self.terms.items():
            acc = float64(0.0)
            for exps, k in poly.items():
                term = float64(k)
                for p, e in zip(point, exps):
                    if e:
                        term = term * p ** e if e > 1 else term * p
                acc = acc + term
            out[m] = acc
        return out

    def surface(self, values, float64_type):
        """A :class:`Surface` at parameter ``values``, its coefficients opaque width-1 ``float64_type``.

        Parameters
        ----------
        values : dict[str, float or Dr.Jit Float]
            One value per parameter; Dr.Jit values are read back (call outside kernels).
        float64_type : type
            The Dr.Jit Float64 type of the coefficients (e.g. ``drjit.llvm.ad.Float64``).
        """
        numbers = {n: float(dr.detach(v)[0]) if dr.is_array_v(v) else v for n, v in values.items()}
        coeffs = self.coefficient_values(numbers)
        # Normalised as Surface normalises Python coefficients (a power of two, exact), before the
        # values become Dr.Jit variables, so no scale factor enters traced code.
        scale = normalising_scale(coeffs.values()) if any(coeffs.values()) else 1.0
        surface = Surface({m: dr.opaque(float64_type, c * scale) for m, c in coeffs.items()}, name=self.name,
                          bbox=self.bbox)
        surface.equation = self.equation
        surface.scale = scale
        # The isolator's f_abs, built here, outside any symbolic loop (see Surface.absolute).
        surface.absolute()
        return surface

    def attached(self, detached, values):
        """``detached`` (from :meth:`surface`) with coefficients that carry the gradients of ``values``.

        Each coefficient is ``c + scale * (e - detach(e))`` for its expression ``e`` in the parameters
        (``scale`` the detached surface's normalisation): the primal value is exactly the detached
        coefficient, the derivative that of the normalised ``e``.
        """
        exprs = self.coefficient_expressions(values)
        scale = detached.scale
        terms = {m: c + scale * (exprs[m] - dr.detach(exprs[m])) for m, c in detached.terms.items()}
        surface = Surface(terms, name=self.name, bbox=self.bbox)
        surface.equation = self.equation
        surface.scale = scale
        return surface
