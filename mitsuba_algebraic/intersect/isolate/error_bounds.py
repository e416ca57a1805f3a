"""Error bounds of the samples of f along a ray.

Item 1 of the error model in :mod:`mitsuba_algebraic.intersect.isolate`.

:func:`sample_relative_segment` (the default, ``settings.ISOLATE_ERROR_BOUND = "relative"``),
:func:`sample` and :func:`segment_error` bound ``|f~ - f|`` for the samples the isolator fits;
the rounding helpers (``U``, :func:`unit_roundoff`, :func:`gamma`, ``MARGIN``) are shared by
the fit and the search.
"""

import drjit as dr

__all__ = ["ERROR_BOUNDS", "MARGIN", "U", "gamma", "max_abs", "sample", "sample_relative",
           "sample_relative_segment", "segment_error", "unit_roundoff"]

#: float32 unit roundoff.
U = 2.0 ** -24

#: Accepted ``error_bound`` values (see ``settings.ISOLATE_ERROR_BOUND``).
ERROR_BOUNDS = ("relative", "sample", "segment")

#: Margin on the float64-computed constants and the ulp-size node enlargements.
MARGIN = 1.01


def unit_roundoff(value):
    """Unit roundoff of a Dr.Jit value's precision (float32 unless it is a Float64 array)."""
    return 2.0 ** -53 if dr.is_array_v(value) and dr.type_v(value) == dr.VarType.Float64 else U


def gamma(k, u=U):
    """``gamma_k = k u / (1 - k u)`` (Higham §3.1)."""
    return k * u / (1.0 - k * u)


def max_abs(coeffs):
    """``max_i |coeffs[i]|`` per lane."""
    out = dr.abs(coeffs[0])
    for c in coeffs[1:]:
        out = dr.maximum(out, dr.abs(c))
    return out


def _coordinate_bounds(o, d, t0, t1, u=U):
    """``(Delta, Y)`` per coordinate: ``Delta_c = 5 u (|o_c| + t1 |d_c|)`` bounds the rounding of
    ``o_c + t d_c`` (and of ``t`` itself) for ``0 <= t <= t1``; ``Y_c >= |x~_c| + Delta_c`` over
    ``[t0, t1]`` (``|x_c(t)|`` is convex, so its maximum is at an end). ``u``: the unit roundoff
    of the arithmetic (float32 unless the coordinates are computed in float64)."""
    deltas, coords = [], []
    for c in range(3):
        delta = (5.0 * u) * (dr.abs(o[c]) + t1 * dr.abs(d[c]))
        y = dr.maximum(dr.abs(dr.fma(t0, d[c], o[c])), dr.abs(dr.fma(t1, d[c], o[c]))) + delta
        deltas.append(delta)
        coords.append(y * (1.0 + 8.0 * u))
    return deltas, coords


def sample(surface, o, d, t):
    """``f(o + t d)`` in float32 and a bound on its error (per lane), for
    ``settings.ISOLATE_ERROR_BOUND = "sample"``.

    Parameters
    ----------
    surface : Surface
    o, d : 3-sequences of Dr.Jit Floats
    t : Float
        Ray parameter, ``t >= 0``. With ``o``, ``d``, ``t`` Float64 the point, f and the bound are
        computed in float64 (``u = 2^-53``).

    Returns
    -------
    (value, error) : (Float, Float)
        ``value`` computed as :meth:`Surface.along_ray` does, and ``error`` bounding
        ``|value - f(o + t d)|`` (exact ``f`` at the exact point).

    Notes
    -----
    With ``x~`` the computed point, ``Delta``/``Y`` from :func:`_coordinate_bounds` (``Y_c``
    floored at a quarter of ``max_c Y_c``: raising a ``Y_c`` only increases the bounds),
    ``r = max_c Delta_c / Y_c`` and ``K = Surface.roundings``::

        error = sum_c Delta_c |df~/dx_c (x~)| + f_abs(Y) (gamma_K + gamma_4K r N + r^2 N^2)

    ``gamma_K f_abs(|x~|)`` bounds the evaluation (nested Horner, Higham §5.1); the mean value
    theorem over the box ``x~ +- Delta`` with the computed gradient bounds the coordinates'
    rounding; the rest bounds the gradient's own rounding and its variation over that box, by
    Euler's identity ``sum_c Y_c d_c f_abs(Y) <= N f_abs(Y)`` (second order in ``u``). Costs the
    gradient (3 evaluations) and ``f_abs`` (1) per sample.
    """
    n, k, u = surface.degree, surface.roundings, unit_roundoff(t)
    point = [o[c] + t * d[c] for c in range(3)]
    deltas, coords = _coordinate_bounds(o, d, t, t, u)
    floor = 0.25 * dr.maximum(dr.maximum(coords[0], coords[1]), coords[2])
    coords = [dr.maximum(y, floor) for y in coords]
    ratio = dr.maximum(dr.maximum(deltas[0], deltas[1]), deltas[2]) / floor  # >= max_c Delta_c / Y_c
    grad = surface.gradient(*point)
    first = deltas[0] * dr.abs(grad[0]) + deltas[1] * dr.abs(grad[1]) + deltas[2] * dr.abs(grad[2])
    f_abs = surface.absolute().evaluate(*coords)
    error = first + f_abs * (gamma(k, u) + ratio * n * (gamma(4 * k, u) + ratio * n))
    return surface.evaluate(*point), error * (1.0 + 2.0 * gamma(k, u))


def sample_relative(surface, o, d, t0, span, x, wide=False):
    """``f`` at the ray point ``o + t d``, ``t = t0 + x span``, and a bound on its error, for
    ``settings.ISOLATE_ERROR_BOUND = "relative"`` (the default).

    Parameters
    ----------
    surface : Surface
    o, d : 3-sequences of float32 Dr.Jit Floats
    t0, span : Float
        The segment ``[t0, t0 + span]`` (``t0 >= 0``, ``span >= 0``).
    x : float
        Segment-local node in [0, 1] (a Python float, used in float64).
    wide : bool
        Evaluate f and the bound in float64 at the float64 point (no rounding to float32; then
        ``u = 2^-53`` in ``gamma_K``, the floor of ``Y`` below is ``2^-4 max_c L_c`` and
        ``u' = 2^-46 >= 4 u64 2^4 + u64`` covers the float64 point's error relative to ``Y``)
        and return Float64 values.

    Returns
    -------
    (value, error) : (Float, Float)
        ``value`` = the float32 evaluation of f at ``x~ = fl32(o + t d)`` (the point computed in
        float64 from the float32 inputs) and ``error`` bounding ``|value - f(o + t d)|`` (exact
        ``f`` at the exact point, exact ``t``).

    Notes
    -----
    The float64 point differs from the exact one by ``Delta_c <= 4 u64 L_c``,
    ``L_c = |o_c| + (t0 + span) |d_c|``; rounding it to float32 adds at most ``u |x~_c|``. With
    ``Y_c = max(|x~_c|, 2^-12 max_c L_c) (1 + 4u)``, every coordinate of the exact point is
    ``x~_c + e_c`` with ``|e_c| <= u' Y_c``, ``u' = u (1 + 2^-13)``. For a monomial ``a`` of degree
    ``|a| <= N``, ``|(x~ + e)^a - x~^a| <= Y^a ((1 + u')^|a| - 1) <= gamma_N(u') Y^a`` (the
    majorant is increasing in every ``|x~_c| <= Y_c``), so summed with ``|c_a|`` the point's
    error costs at most ``gamma_N(u') f_abs(Y)``, and the evaluation at ``x~`` at most
    ``gamma_K f_abs(|x~|) <= gamma_K f_abs(Y)`` (Higham §5.1; ``K`` from
    ``Surface.roundings``)::

        error = (gamma_K + gamma_N(u')) f_abs(Y) (1 + 2 gamma_K)

    (the last factor covers ``f_abs``'s own float32 evaluation). No gradient is needed: unlike
    :func:`sample`'s absolute coordinate error, a *relative* one is bounded through ``f_abs``.
    :func:`sample_relative_segment` bounds all samples of a segment with one ``f_abs``.
    """
    values, eps = sample_relative_segment(surface, o, d, t0, span, (x,), wide)
    return values[0], eps


def sample_relative_segment(surface, o, d, t0, span, nodes, wide=False):
    """:func:`sample_relative` at every segment-local node in ``nodes``, with ONE bound for all
    of them (the one used by :func:`first_hit`: one ``f_abs`` evaluation per segment).

    Returns
    -------
    (values, error) : (list of Float, Float)
        The values as :func:`sample_relative` computes them, and a bound on every sample's
        error: :func:`sample_relative`'s with ``Y_c`` from ``max_j |x~_{j,c}|`` over the
        samples. ``f_abs`` has non-negative coefficients, so it is non-decreasing in each
        ``Y_c >= 0`` and this bound is at least the largest per-sample one (never below it: the
        certificate, which uses only the maximum over the samples, is unchanged), at the cost of
        one evaluation of ``f_abs`` per segment instead of one per sample.
    """
    Float = type(t0)
    Wide = dr.float64_array_t(Float)
    n, k = surface.degree, surface.roundings
    # The floor on Y turns the float64 point's absolute error (4 u64 L) into a relative one; float64
    # values afford a higher floor (a tighter u') since f_abs(Y) rarely grows by it.
    floor_ratio = 2.0 ** -4 if wide else 2.0 ** -12
    u, u_point = (2.0 ** -53, 2.0 ** -46) if wide else (U, U * (1.0 + 2.0 ** -13))
    t0w, spanw = Wide(t0), Wide(span)
    o_wide, d_wide = [Wide(c) for c in o], [Wide(c) for c in d]
    values, largest = [], None
    for x in nodes:
        t = dr.fma(x, spanw, t0w)
        point = [dr.fma(t, d_wide[c], o_wide[c]) for c in range(3)]
        point = point if wide else [Float(p) for p in point]
        values.append(surface.evaluate(*point))
        mags = [dr.abs(p) for p in point]
        largest = mags if largest is None else [dr.maximum(a, b) for a, b in zip(largest, mags)]
    t1 = t0 + span
    scale = [dr.abs(o[c]) + t1 * dr.abs(d[c]) for c in range(3)]
    floor = (floor_ratio * (1.0 - 4.0 * U)) * dr.maximum(dr.maximum(scale[0], scale[1]), scale[2])
    # f_abs in float32 even for float64 samples: it has no cancellation (relative error <=
    # gamma_K), and the coordinates, rounded to float32, are raised by 4 ulps to stay >= Y.
    coords = [Float(dr.maximum(m, floor)) * (1.0 + 4.0 * U) for m in largest]
    f_abs = surface.absolute().evaluate(*coords)
    factor = (gamma(k, u) + gamma(n, u_point)) * (1.0 + 2.0 * gamma(k)) * MARGIN
    return values, f_abs * factor


def segment_error(surface, o, d, t0, t1):
    """One bound on the error of every float32 sample ``f(o + t d)``, ``t0 <= t <= t1``, for
    ``settings.ISOLATE_ERROR_BOUND = "segment"``.

    Returns
    -------
    Float
        ``sum_c Delta_c d_c f_abs(Y) + gamma_K f_abs(Y)`` with ``Delta``/``Y`` from
        :func:`_coordinate_bounds` over the segment: the mean value theorem with
        ``|d_c f| <= d_c f_abs(|x|) <= d_c f_abs(Y)`` (absolute coefficients, so the partials of
        ``f_abs`` are non-decreasing), plus the nested-Horner evaluation bound. Costs ``f_abs`` and
        its gradient once per segment (4 evaluations); looser than :func:`sample` where the
        segment is long compared with the distance to the surface.
    """
    k = surface.roundings
    deltas, coords = _coordinate_bounds(o, d, t0, t1)
    absolute = surface.absolute()
    grad = absolute.gradient(*coords)
    first = deltas[0] * grad[0] + deltas[1] * grad[1] + deltas[2] * grad[2]
    return (first + gamma(k) * absolute.evaluate(*coords)) * (1.0 + 2.0 * gamma(2 * k))
