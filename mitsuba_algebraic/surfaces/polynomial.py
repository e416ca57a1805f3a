"""Algebraic surfaces: a polynomial f(x, y, z), its analytic gradient, evaluable on
Dr.Jit arrays (any backend/precision, inside symbolic loops) and on numpy float64."""
from __future__ import annotations

import math
import re
from collections.abc import Mapping
from functools import reduce
from numbers import Real

import drjit as dr
import numpy as np

from .. import settings
from . import parser


def _plan(terms):
    """Nested sparse Horner scheme for ``terms``: z outermost, then y, then x.

    Each variable is replaced by v^g, g the gcd of its exponents (e.g. x^2 for the
    even Barth sextic), so gaps between consecutive exponents are usually 1.
    Returns ``(gx, gy, gz, [(k, [(j, [(i, c), ...]), ...]), ...])`` with exponents
    divided by g and sorted descending.
    """
    g = [reduce(math.gcd, (m[a] for m in terms), 0) or 1 for a in range(3)]
    nested = {}
    for (i, j, k), c in terms.items():
        nested.setdefault(k // g[2], {}).setdefault(j // g[1], []).append((i // g[0], c))
    plan = [(k, [(j, sorted(xs, reverse=True)) for j, xs in sorted(ys.items(), reverse=True)])
            for k, ys in sorted(nested.items(), reverse=True)]
    return g[0], g[1], g[2], plan


def _horner(pairs, power, fma, mul):
    """Sum of c * u^e over ``pairs`` (descending e) by sparse Horner: acc = acc*u^gap + c,
    with ``power(n)`` returning u^n."""
    acc, prev = None, None
    for e, c in pairs:
        acc = c if acc is None else fma(acc, power(prev - e), c)
        prev = e
    return acc if prev == 0 else mul(acc, power(prev))


def _run(plan, x, y, z, mul, fma):
    """Evaluate a plan from :func:`_plan` with the given multiply / fused multiply-add."""
    gx, gy, gz, outer = plan
    cache = {}

    def power(v, n, key):
        # v^n by repeated squaring, memoised per evaluation (gaps repeat).
        if (key, n) not in cache:
            if n == 1:
                cache[key, n] = v
            else:
                half = power(v, n // 2, key)
                sq = mul(half, half)
                cache[key, n] = mul(sq, v) if n % 2 else sq
        return cache[key, n]

    def pu(n):
        return power(u, n, "u")

    def pv(n):
        return power(v, n, "v")

    def pw(n):
        return power(w, n, "w")

    try:
        u, v, w = power(x, gx, "x"), power(y, gy, "y"), power(z, gz, "z")
        return _horner([(k, _horner([(j, _horner(xs, pu, fma, mul)) for j, xs in ys], pv, fma, mul))
                        for k, ys in outer], pw, fma, mul)
    finally:
        # The recursive `power` closure is a reference cycle that would keep the cached
        # (array-sized) powers alive until the garbage collector runs: free them now.
        cache.clear()


class _Path:
    """Stand-in operand of :func:`_trace`: the most roundings on any term's path to this value."""

    def __init__(self, roundings):
        self.roundings = roundings


def _roundings(value):
    # A Python-float coefficient is rounded once, to the working precision.
    return value.roundings if isinstance(value, _Path) else 1


def _trace(plan):
    """``(multiplications, roundings)`` of one evaluation of ``plan`` by :func:`_run`: the products
    it performs (fma included), and the most roundings on any term's path (a product or fma
    rounds once, a coefficient once). With ``K`` the latter, the computed value is
    ``sum_a c_a x^a (1 + theta_a)``, ``|theta_a| <= gamma_K`` (Higham, *Accuracy and Stability of
    Numerical Algorithms*, 2nd ed., Lemma 3.1), for inputs ``x`` taken as exact."""
    count = 0

    def mul(a, b):
        nonlocal count
        count += 1
        return _Path(_roundings(a) + _roundings(b) + 1)

    def fma(a, b, c):
        nonlocal count
        count += 1
        return _Path(max(_roundings(a) + _roundings(b), _roundings(c)) + 1)

    roundings = _roundings(_run(plan, _Path(0), _Path(0), _Path(0), mul, fma))
    return count, roundings


def _derivative(terms, axis):
    out = {}
    for m, c in terms.items():
        if m[axis]:
            d = list(m)
            d[axis] -= 1
            out[tuple(d)] = c * m[axis]
    return out


def _validate_terms(terms):
    if not isinstance(terms, Mapping):
        raise TypeError(f"Surface: terms must be a dict {{(i, j, k): coefficient}}, got {type(terms).__name__}")
    clean = {}
    for m, c in terms.items():
        if (not isinstance(m, tuple) or len(m) != 3
                or not all(isinstance(e, (int, np.integer)) and not isinstance(e, bool) for e in m)):
            raise TypeError(f"Surface: term key {m!r} must be a tuple of three ints (i, j, k)")
        if min(m) < 0:
            raise ValueError(f"Surface: term key {m!r} has a negative exponent")
        if _is_parameter_value(c):
            # A coefficient that depends on equation parameters: kept (its value may be 0 now but not
            # after the next edit), never read back here (it may be AD-attached).
            clean[tuple(int(e) for e in m)] = c
            continue
        if isinstance(c, bool) or not isinstance(c, Real):
            raise TypeError(f"Surface: coefficient of {m!r} must be a real number or a width-1 Dr.Jit Float, "
                            f"got {type(c).__name__}")
        c = float(c)
        if not math.isfinite(c) or abs(c) > parser.FLOAT32_MAX:
            raise ValueError(f"Surface: coefficient {c!r} of {m!r} is not finite in float32")
        if c != 0.0:
            clean[tuple(int(e) for e in m)] = c
    degree = max((sum(m) for m in clean), default=0)
    if degree == 0:
        raise ValueError("Surface: the polynomial is constant (degree 0); its zero set is not a surface")
    if degree > settings.MAX_DEGREE:
        raise ValueError(f"Surface: degree {degree} exceeds settings.MAX_DEGREE = {settings.MAX_DEGREE}")
    return dict(sorted(clean.items(), key=lambda mc: (-sum(mc[0]), tuple(-e for e in mc[0])))), degree


def normalising_scale(coefficients):
    """The power of two that puts the largest of the (Python-float, not all zero) ``coefficients``
    in [1, 2) in magnitude (see :func:`_normalise`)."""
    return math.ldexp(1.0, 1 - math.frexp(max(abs(c) for c in coefficients))[1])


def _normalise(terms):
    """``(terms * scale, scale)`` with ``scale`` the power of two that puts the largest |coefficient|
    in [1, 2) (:func:`normalising_scale`).

    The zero set, hence the surface, is the same for every nonzero multiple of f; scaling by a power
    of two is exact. Without it a polynomial such as ``1e19 (x^2 + y^2 + z^2 - 1)`` has a gradient
    whose squared norm overflows float32 (zero normals), ``1e-19 (...)`` one that underflows, and
    ``1e37 (x^4 + y^4 + z^4 - 1)`` overflows f itself inside its box.
    """
    if any(dr.is_array_v(c) for c in terms.values()):
        # Parameter-valued coefficients come normalised (ParametricSurface.surface scales the
        # values before they become Dr.Jit variables): a Python factor here would enter traced
        # code as a literal.
        return terms, 1.0
    scale = normalising_scale(terms.values())
    return {m: c * scale for m, c in terms.items()}, scale


def _is_parameter_value(c):
    """Whether ``c`` is a Dr.Jit floating-point scalar array of width 1 (a parameter-valued coefficient)."""
    return dr.is_array_v(c) and dr.is_float_v(c) and dr.depth_v(c) == 1 and dr.width(c) == 1


def _as_float(c):
    """A coefficient as a Python float (reads a Dr.Jit coefficient back; outside kernels only)."""
    return float(dr.detach(c)[0]) if dr.is_array_v(c) else c


def _cast_plan(plan, array_type, convert):
    """``plan`` with every Dr.Jit coefficient converted by ``convert(c)`` (others unchanged)."""
    gx, gy, gz, outer = plan

    def leaf(c):
        return convert(c) if dr.is_array_v(c) and type(c) is not array_type else c

    return gx, gy, gz, [(k, [(j, [(i, leaf(c)) for i, c in xs]) for j, xs in ys]) for k, ys in outer]


def _validate_bbox(bbox):
    if bbox is None:
        return None
    try:
        lo, hi = bbox
        lo = tuple(float(v) for v in lo)
        hi = tuple(float(v) for v in hi)
    except (TypeError, ValueError):
        raise TypeError("Surface: bbox must be None or ((xmin, ymin, zmin), (xmax, ymax, zmax))") from None
    if len(lo) != 3 or len(hi) != 3:
        raise ValueError("Surface: bbox corners must have three coordinates each")
    if not all(math.isfinite(v) for v in lo + hi) or not all(a < b for a, b in zip(lo, hi)):
        raise ValueError(f"Surface: bbox {bbox!r} must be finite with min < max on every axis")
    return lo, hi


def _term_string(m, c, first):
    mono = "*".join(f"{v}^{e}" if e > 1 else v for v, e in zip("xyz", m) if e)
    mag = abs(c)
    num = str(int(mag)) if mag.is_integer() and mag < 2.0 ** 53 else repr(mag)  # exact either way
    body = mono if mag == 1.0 and mono else f"{num}*{mono}" if mono else num
    if first:
        return ("-" if c < 0 else "") + body
    return (" - " if c < 0 else " + ") + body


class Surface:
    """An algebraic surface f(x, y, z) = 0 of total degree N with analytic gradient.

    Parameters
    ----------
    terms : dict[tuple[int, int, int], float or Dr.Jit Float]
        Sparse monomials {(i, j, k): c} for c * x^i y^j z^k (zeros are dropped). Python-float
        coefficients are stored and evaluated multiplied by ``scale``, a power of two that puts the
        largest |c| in [1, 2): the same surface, with f, its gradient and its error bounds in
        float32 range whatever constant multiplies the polynomial. A coefficient may be a width-1
        Dr.Jit Float (an opaque value computed from equation parameters, see
        :mod:`mitsuba_algebraic.surfaces.parametric`, which normalises the values itself): it enters traced
        code as a variable, not a literal, so changing it does not recompile kernels, and it
        carries AD gradients.
    name : str
        Display name.
    bbox : None or ((xmin, ymin, zmin), (xmax, ymax, zmax))
        Default region of interest (object space).

    Attributes
    ----------
    terms, degree, name, equation (str or None), bbox, multiplications, roundings, scale
        ``terms`` (what :meth:`evaluate`, :meth:`gradient` and :meth:`to_string` use) are
        ``scale`` times the given coefficients, exactly (``scale`` is a power of two).
        ``multiplications`` counts the products (fma included) of one ``evaluate``;
        ``roundings`` is the most roundings on any term's path through ``evaluate`` or
        ``gradient`` (the ``K`` of their a-priori error bound ``gamma_K f_abs``).

    Notes
    -----
    ``evaluate`` uses a nested sparse Horner scheme (Horner in x inside Horner in y
    inside Horner in z, each variable replaced by v^gcd of its exponents; see
    Peña & Sauer, "On the multivariate Horner scheme", SIAM J. Numer. Anal. 37, 2000).
    Its cost is about one fused multiply-add per term, so the Barth sextic's 17 terms
    cost 19 products instead of the ~60 of term-by-term power products. On Dr.Jit
    arrays it uses ``dr.fma``; on numpy arrays ``a*b + c`` in float64.
    """

    def __init__(self, terms: Mapping, name: str = "", bbox: tuple | None = None) -> None:
        if not isinstance(name, str):
            raise TypeError(f"Surface: name must be a str, got {type(name).__name__}")
        terms, self.degree = _validate_terms(terms)
        self.terms, self.scale = _normalise(terms)
        self.name = name
        self.equation = None
        self.bbox = _validate_bbox(bbox)
        self._plan = _plan(self.terms)
        self._absolute = None
        self._grad_plans = tuple(_plan(d) if d else None for d in (_derivative(self.terms, a) for a in range(3)))
        self.multiplications, roundings = _trace(self._plan)
        self.roundings = max([roundings] + [_trace(p)[1] for p in self._grad_plans if p is not None])

    @classmethod
    def from_equation(cls, text: str, name: str = "", bbox: tuple | None = None) -> Surface:
        """Build a surface from an equation string (see :func:`parser.parse`)."""
        surface = cls(parser.parse(text), name=name, bbox=bbox)
        surface.equation = text
        return surface

    # --- evaluation -----------------------------------------------------------------
    @staticmethod
    def _kind(x, y, z):
        """Return (is_drjit, x, y, z) with numpy inputs converted to float64 arrays."""
        values = (x, y, z)
        if any(dr.is_array_v(v) for v in values):
            for v in values:
                if not dr.is_array_v(v) and not isinstance(v, (int, float)):
                    raise TypeError("Surface: mix of Dr.Jit arrays and "
                                    f"{type(v).__name__}; pass Dr.Jit arrays or Python numbers")
            return True, x, y, z
        try:
            return (False,) + tuple(np.asarray(v, dtype=np.float64) for v in values)
        except (TypeError, ValueError):
            raise TypeError("Surface: coordinates must be Dr.Jit arrays or numpy-convertible reals") from None

    @staticmethod
    def _eval_plan(plan, x, y, z):
        is_dr, x, y, z = Surface._kind(x, y, z)
        if plan is None:
            result = 0.0
        elif is_dr:
            # Parameter-valued coefficients follow the precision of the coordinates.
            ref = type(max((v for v in (x, y, z) if dr.is_array_v(v)), key=dr.width))
            result = _run(_cast_plan(plan, ref, ref), x, y, z, lambda a, b: a * b, dr.fma)
        else:
            result = _run(_cast_plan(plan, None, _as_float), x, y, z, lambda a, b: a * b, lambda a, b, c: a * b + c)
        # A constant (e.g. a linear term's derivative) is broadcast to the input's kind;
        # `type(...) is float` because np.float64 is a float subclass.
        if type(result) is float:
            if is_dr:
                arrays = [v for v in (x, y, z) if dr.is_array_v(v)]
                ref = max(arrays, key=dr.width)
                return dr.full(type(ref), result, dr.width(ref))
            return np.full(np.broadcast(x, y, z).shape, result)
        # numpy: scalar inputs give a float64 scalar rather than a 0-d array
        return result if is_dr or np.ndim(result) else np.float64(result)

    def translated(self, offset, name: str | None = None) -> Surface:
        """This surface moved by ``offset`` (x -> x - ox, ...), re-expanded by the parser from
        :attr:`equation`, with its default box moved alike.

        The expanded coefficients grow like ``|offset|^N`` and cancel to O(1) values near the
        surface: a test case for evaluation accuracy far from the origin (the float64 reference
        keeps its digits, float32 evaluation loses some).

        Raises
        ------
        ValueError
            If the surface was not built from an equation.
        """
        if self.equation is None:
            raise ValueError("Surface.translated(): needs a surface built from an equation (Surface.from_equation)")
        text = self.equation
        for var, off in zip("xyz", offset):
            if off:
                text = re.sub(rf"\b{var}\b", f"({var} - {float(off)!r})", text)
        bbox = None if self.bbox is None else tuple(tuple(a + float(o) for a, o in zip(corner, offset))
                                                    for corner in self.bbox)
        return Surface.from_equation(text, name=self.name if name is None else name, bbox=bbox)

    def absolute(self) -> Surface:
        """The surface with the absolute values of these coefficients (``f_abs`` of the isolator's error
        bounds), built once and cached.

        A Dr.Jit (parameter-valued) coefficient gives an evaluated variable, not a lazy ``|c|`` that
        would be recorded inside whichever symbolic loop first asks for it and then reused outside
        it (LLVM rejects such code): :class:`~.parametric.ParametricSurface` calls this at once.
        """
        if self._absolute is None:
            self._absolute = Surface({m: dr.opaque(type(c), abs(_as_float(c))) if dr.is_array_v(c) else abs(c)
                                      for m, c in self.terms.items()})
        return self._absolute

    @property
    def variable_coefficients(self) -> bool:
        """Whether some coefficient is a Dr.Jit variable (parameter-valued, see :mod:`.parametric`)."""
        return any(dr.is_array_v(c) for c in self.terms.values())

    def float_terms(self) -> dict:
        """The (normalised) coefficients as Python floats (reads Dr.Jit ones back: outside kernels)."""
        return {m: float(_as_float(c)) for m, c in self.terms.items()}

    def evaluate(self, x, y, z):
        """f(x, y, z) (normalised: ``scale`` times the given polynomial) on Dr.Jit arrays (returns the
        same type) or numpy float64.

        Parameters
        ----------
        x, y, z : drjit Float / numpy array / float
            Coordinates (object space); Dr.Jit inputs may be mixed with Python numbers.

        Returns
        -------
        Same kind as the inputs: a Dr.Jit Float of their type, or numpy float64.

        Notes
        -----
        Nested sparse Horner (see the class Notes); only arithmetic, so it records
        into Dr.Jit symbolic loops and AD graphs.
        """
        return self._eval_plan(self._plan, x, y, z)

    def gradient(self, x, y, z):
        """Analytic gradient (df/dx, df/dy, df/dz) of the normalised f, same kinds as :meth:`evaluate`.

        Notes
        -----
        The three partial derivatives are differentiated exactly once, term by term,
        in ``__init__`` and evaluated with the same nested Horner scheme.
        """
        return tuple(self._eval_plan(p, x, y, z) for p in self._grad_plans)

    def along_ray(self, o, d):
        """Return g(t) = f(o + t d) for ray origins ``o`` and directions ``d``.

        Parameters
        ----------
        o, d : 3-sequences (e.g. drjit Array3f, tuples of drjit Floats or numpy arrays)

        Returns
        -------
        callable
            ``g(t)`` evaluating f at o + t*d, same kinds as :meth:`evaluate`.
        """
        try:
            ox, oy, oz = o[0], o[1], o[2]
            dx, dy, dz = d[0], d[1], d[2]
        except (TypeError, IndexError, KeyError):
            raise TypeError("Surface.along_ray: o and d must be 3-sequences") from None

        def g(t):
            return self.evaluate(ox + t * dx, oy + t * dy, oz + t * dz)

        return g

    # --- text -----------------------------------------------------------------------
    def to_string(self) -> str:
        """The expanded (normalised) polynomial as an equation string that :func:`parser.parse` reads
        back to exactly the same terms (coefficients printed with ``repr``)."""
        return "".join(_term_string(m, _as_float(c), n == 0) for n, (m, c) in enumerate(self.terms.items()))

    def __repr__(self):
        text = self.to_string()
        if len(text) > 80:
            text = text[:77] + "..."
        return (f"Surface(name={self.name!r}, degree={self.degree}, terms={len(self.terms)}, "
                f"bbox={self.bbox}, f={text!r})")
