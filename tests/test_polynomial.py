"""Tests for mitsuba_algebraic.surfaces.polynomial: Dr.Jit float32 vs numpy float64 evaluation,
gradient vs finite differences and Dr.Jit AD, symbolic loops, rays, validation."""
import math

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from mitsuba_algebraic import settings
from mitsuba_algebraic.surfaces import presets
from mitsuba_algebraic.surfaces.polynomial import Surface

U32 = 2.0 ** -24  # float32 unit round-off

SURFACE_NAMES = ("sphere", "torus", "clebsch_cubic", "barth_sextic", "togliatti_quintic",
                 "endrass_octic", "barth_decic", "sarti_dodecic")


@pytest.fixture(scope="module", params=SURFACE_NAMES)
def surface(request):
    return presets.get(request.param)


def _points(surface, n=500, seed=0):
    lo, hi = surface.bbox
    return np.random.default_rng(seed).uniform(lo, hi, size=(n, 3)).T


def _abs_scale(terms, x, y, z):
    """sum |c| |x^i y^j z^k|: bounds the rounding error of any summation order."""
    return sum(abs(c) * np.abs(x) ** i * np.abs(y) ** j * np.abs(z) ** k for (i, j, k), c in terms.items())


def _naive(terms, x, y, z):
    """Independent float64 reference: term-by-term sum with numpy powers."""
    return sum(c * x ** i * y ** j * z ** k for (i, j, k), c in terms.items())


def test_numpy_evaluation_matches_term_by_term_sum(surface):
    x, y, z = _points(surface)
    scale = _abs_scale(surface.terms, x, y, z)
    err = np.abs(surface.evaluate(x, y, z) - _naive(surface.terms, x, y, z))
    # Both are float64 sums of the same terms: error <= ~2 (N + #terms) u64 * scale.
    assert np.all(err <= 4 * (surface.degree + len(surface.terms)) * 2.0 ** -53 * scale)


def test_drjit_float32_matches_numpy_float64(surface, variant):
    x, y, z = _points(surface)
    got = surface.evaluate(mi.Float(x), mi.Float(y), mi.Float(z))
    assert type(got) is mi.Float
    # float32 inputs are rounded too (relative u32 each, amplified by the degree), plus
    # Horner's own rounding: bound 4 (N + #terms) u32 * sum|terms|.
    ref = surface.evaluate(np.float32(x).astype(np.float64), np.float32(y).astype(np.float64),
                           np.float32(z).astype(np.float64))
    scale = _abs_scale(surface.terms, x, y, z)
    err = np.abs(np.array(got, dtype=np.float64) - ref)
    assert np.all(err <= 4 * (surface.degree + len(surface.terms)) * U32 * scale)


def test_drjit_float64_matches_numpy(surface, variant):
    x, y, z = _points(surface, n=200)
    F64 = dr.llvm.ad.Float64
    got = np.array(surface.evaluate(F64(x), F64(y), F64(z)))
    scale = _abs_scale(surface.terms, x, y, z)
    assert np.all(np.abs(got - surface.evaluate(x, y, z)) <= 4 * (surface.degree + len(surface.terms))
                  * 2.0 ** -52 * scale)


def test_gradient_matches_central_differences(surface):
    x, y, z = _points(surface, n=200, seed=1)
    h = 1e-5
    grads = surface.gradient(x, y, z)
    for axis, g in enumerate(grads):
        e = np.zeros(3)
        e[axis] = h
        fd = (surface.evaluate(x + e[0], y + e[1], z + e[2]) - surface.evaluate(x - e[0], y - e[1], z - e[2])) / (2 * h)
        # Central differences: O(h^2 f''') truncation plus O(u64 scale / h) rounding;
        # relative to the gradient-term scale N * sum|terms| / |p| this is ~1e-7.
        scale = surface.degree * _abs_scale(surface.terms, x, y, z) / np.maximum(np.abs([x, y, z][axis]), 0.1)
        assert np.all(np.abs(g - fd) <= 1e-6 * scale), axis


def test_gradient_drjit_matches_autodiff(variant):
    s = presets.get("barth_sextic")
    x, y, z = (mi.Float(v) for v in _points(s, n=100, seed=2))
    dr.enable_grad(x, y, z)
    f = s.evaluate(x, y, z)
    dr.backward(f)
    analytic = s.gradient(dr.detach(x), dr.detach(y), dr.detach(z))
    for g_ad, g in zip((dr.grad(x), dr.grad(y), dr.grad(z)), analytic):
        np.testing.assert_allclose(np.array(g_ad), np.array(g), rtol=1e-4, atol=1e-3)


def test_evaluate_inside_symbolic_loop(variant):
    # Sum f over 8 steps along +x inside a dr.while_loop; compare with a numpy loop.
    s = presets.get("barth_sextic")
    x0, y0, z0 = _points(s, n=64, seed=3)
    i = mi.UInt32(0)
    acc = mi.Float(0.0)
    x, y, z = mi.Float(x0), mi.Float(y0), mi.Float(z0)

    def body(i, acc, x):
        return i + 1, acc + s.evaluate(x, y, z), x + 0.01

    i, acc, x = dr.while_loop((i, acc, x), lambda i, acc, x: i < 8, body, mode="symbolic")
    ref = sum(s.evaluate(x0 + 0.01 * k, y0, z0) for k in range(8))
    scale = sum(_abs_scale(s.terms, x0 + 0.01 * k, y0, z0) for k in range(8))
    assert np.all(np.abs(np.array(acc) - ref) <= 1e-5 * scale)


def test_along_ray_numpy_and_drjit(variant):
    s = presets.get("torus")
    rng = np.random.default_rng(4)
    o, d, t = rng.normal(size=(3, 50)), rng.normal(size=(3, 50)), rng.uniform(0, 2, 50)
    g = s.along_ray(o, d)
    np.testing.assert_allclose(g(t), s.evaluate(*(o + t * d)), rtol=1e-14)
    g32 = s.along_ray(mi.Vector3f(o), mi.Vector3f(d))
    np.testing.assert_allclose(np.array(g32(mi.Float(t))), s.evaluate(*(o + t * d)), rtol=1e-4, atol=1e-4)
    with pytest.raises(TypeError, match="3-sequences"):
        s.along_ray(1.0, d)


def test_constant_partial_derivative_broadcasts(variant):
    s = Surface({(1, 0, 0): 2.0, (0, 2, 0): 1.0})
    gx, gy, gz = s.gradient(np.zeros(4), np.ones(4), 0.0)
    assert gx.shape == gy.shape == gz.shape == (4,)
    # scale = 1/2 puts the largest |coefficient| (2) at 1.
    assert s.scale == 0.5
    assert np.all(gx == 1.0) and np.all(gy == 1.0) and np.all(gz == 0.0)
    gx, gy, gz = s.gradient(mi.Float([1, 2, 3]), mi.Float([1, 2, 3]), 0.0)
    assert type(gz) is mi.Float and dr.width(gz) == 3 and list(gx) == [1, 1, 1]
    assert isinstance(s.evaluate(1.0, 2.0, 3.0), np.float64)


def test_horner_multiplication_count():
    # Dense univariate degree n costs exactly n multiplications (Horner).
    assert Surface.from_equation("x^5 + x^4 + x^3 + x^2 + x + 1").multiplications == 5
    # Even-only exponents run in x^2: (x^2)^3 ... costs 1 square + 3 fma.
    assert Surface.from_equation("x^6 + x^4 + x^2 + 1").multiplications == 4
    barth = presets.get("barth_sextic")
    naive = sum(max(sum(m) - 1, 0) + 1 for m in barth.terms)  # powers by repeated products
    assert barth.multiplications < naive / 2


def test_rounding_depth_counts_the_longest_rounding_path():
    # Dense Horner of degree 5: the leading coefficient's rounding plus 5 fma.
    assert Surface.from_equation("x^5 + x^4 + x^3 + x^2 + x + 1").roundings == 6
    # In u = x^2 (one rounding, inherited by every product with u): 1 + 3 x (1 + 1).
    assert Surface.from_equation("x^6 + x^4 + x^2 + 1").roundings == 7
    # A single product chain: 2 (coefficient) * x * y * z, each product rounding once.
    assert Surface.from_equation("2*x*y*z").roundings == 4


def test_float32_evaluation_error_is_within_gamma_k(surface, variant):
    # The a-priori bound the isolator certifies with: |fl(f)(x) - f(x)| <= gamma_K f_abs(|x|) at
    # float32 points x, K = surface.roundings (Higham, Lemma 3.1). Reference: numpy float64.
    x, y, z = (np.float32(c).astype(np.float64) for c in _points(surface, n=4000, seed=3))
    got = np.array(surface.evaluate(mi.Float(x), mi.Float(y), mi.Float(z)), dtype=np.float64)
    k = surface.roundings
    gamma = k * U32 / (1 - k * U32)
    scale = _abs_scale(surface.terms, x, y, z)
    # The float64 reference's own error (~1e-15 scale) is far below the float32 bound.
    assert np.all(np.abs(got - _naive(surface.terms, x, y, z)) <= gamma * scale * (1 + 1e-6))


def test_attributes_and_text():
    s = Surface.from_equation("x^2 + y^2 + z^2 - 1", name="ball", bbox=((-1, -1, -1), (1, 1, 1)))
    assert s.degree == 2 and s.name == "ball" and s.equation == "x^2 + y^2 + z^2 - 1"
    assert s.bbox == ((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0))
    assert s.to_string() == "x^2 + y^2 + z^2 - 1"
    assert "ball" in repr(s) and "degree=2" in repr(s)
    # Normalised: -2.5 / 2 (the power of two putting the largest |c| in [1, 2)).
    assert Surface({(0, 0, 3): -2.5}).to_string() == "-1.25*z^3"
    assert Surface({(1, 0, 0): 1.0}).equation is None


@pytest.mark.parametrize("terms, error, message", [
    ([((1, 0, 0), 1.0)], TypeError, "must be a dict"),
    ({(1, 0): 1.0}, TypeError, "tuple of three ints"),
    ({(1.0, 0, 0): 1.0}, TypeError, "tuple of three ints"),
    ({(True, 0, 0): 1.0}, TypeError, "tuple of three ints"),
    ({(-1, 0, 0): 1.0}, ValueError, "negative exponent"),
    ({(1, 0, 0): "1"}, TypeError, "real number"),
    ({(1, 0, 0): True}, TypeError, "real number"),
    ({(1, 0, 0): math.nan}, ValueError, "not finite"),
    ({(1, 0, 0): 1e39}, ValueError, "not finite in float32"),
    ({(0, 0, 0): 1.0, (1, 0, 0): 0.0}, ValueError, "constant"),
    ({}, ValueError, "constant"),
    ({(settings.MAX_DEGREE + 1, 0, 0): 1.0}, ValueError, "exceeds settings.MAX_DEGREE"),
])
def test_constructor_validates_terms(terms, error, message):
    with pytest.raises(error, match=message):
        Surface(terms)


@pytest.mark.parametrize("bbox, error", [
    (((1, 0, 0), (0, 1, 1)), ValueError),
    (((0, 0, 0), (1, 1, math.inf)), ValueError),
    (((0, 0), (1, 1)), ValueError),
    ((0, 1), TypeError),
    ("box", TypeError),
])
def test_constructor_validates_bbox(bbox, error):
    with pytest.raises(error, match="bbox"):
        Surface({(1, 0, 0): 1.0}, bbox=bbox)


def test_constructor_validates_name_and_mixed_inputs(variant):
    with pytest.raises(TypeError, match="name"):
        Surface({(1, 0, 0): 1.0}, name=3)
    s = Surface({(1, 0, 0): 1.0})
    with pytest.raises(TypeError, match="mix"):
        s.evaluate(mi.Float(1.0), np.ones(1), 0.0)
    with pytest.raises(TypeError, match="numpy-convertible"):
        s.evaluate("a", 0.0, 0.0)


def test_drjit_coefficients_evaluate_like_float_coefficients():
    # Parameter-valued coefficients (width-1 Float64) against numpy's float64 polyval of the terms.
    barth = presets.get("barth_sextic")
    opaque = Surface({m: dr.opaque(dr.llvm.ad.Float64, c) for m, c in barth.terms.items()})
    rng = np.random.default_rng(5)
    x, y, z = rng.uniform(-2, 2, (3, 200))
    expected = sum(c * x ** i * y ** j * z ** k for (i, j, k), c in barth.terms.items())
    got32 = np.array(opaque.evaluate(dr.llvm.ad.Float(x), dr.llvm.ad.Float(y), dr.llvm.ad.Float(z)))
    got64 = np.array(opaque.evaluate(dr.llvm.ad.Float64(x), dr.llvm.ad.Float64(y), dr.llvm.ad.Float64(z)))
    scale = sum(abs(c) * np.abs(x) ** i * np.abs(y) ** j * np.abs(z) ** k for (i, j, k), c in barth.terms.items())
    assert np.all(np.abs(got64 - expected) <= 1e-13 * scale)
    assert np.all(np.abs(got32 - expected) <= 1e-5 * scale)  # float32 inputs: coefficients cast to float32
    assert np.allclose(opaque.evaluate(x, y, z), expected, rtol=0, atol=1e-12 * scale.max())
    assert opaque.to_string() == barth.to_string()


def test_translated_surface_is_the_same_polynomial_moved():
    base = Surface.from_equation("x^2 + 2*y^2 + z^2 - x*y*z - 1", bbox=((-2, -2, -2), (2, 2, 2)))
    moved = base.translated((1.5, -2.0, 0.25), name="moved")
    rng = np.random.default_rng(4)
    x, y, z = rng.uniform(-2, 2, (3, 200))
    # As given (before each one's power-of-two normalisation): f_moved(p + offset) = f(p).
    got = moved.evaluate(x + 1.5, y - 2.0, z + 0.25) / moved.scale
    np.testing.assert_allclose(got, base.evaluate(x, y, z) / base.scale, rtol=1e-9, atol=1e-9)
    assert moved.bbox == ((-0.5, -4.0, -1.75), (3.5, 0.0, 2.25)) and moved.name == "moved"
    with pytest.raises(ValueError, match="from an equation"):
        Surface({(2, 0, 0): 1.0, (0, 0, 0): -1.0}).translated((1, 0, 0))
