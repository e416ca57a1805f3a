"""Tests of mitsuba_algebraic/surfaces/parametric.py: surfaces whose coefficients are polynomials in parameters.

References: the same equation with the values written in as literals (parsed exactly by
parser.parse) and closed-form derivatives of the torus coefficients.
"""
import drjit as dr
import numpy as np
import pytest

from mitsuba_algebraic.surfaces import parser
from mitsuba_algebraic.surfaces.parametric import ParametricSurface
from mitsuba_algebraic.surfaces.polynomial import Surface

TORUS = "(x^2 + y^2 + z^2 + R^2 - r^2)^2 - 4*R^2*(x^2 + y^2)"
Float, Float64 = dr.llvm.ad.Float, dr.llvm.ad.Float64


def test_surface_at_values_evaluates_like_the_literal_equation():
    surface = ParametricSurface.from_equation(TORUS).surface({"R": 1.25, "r": 0.5}, Float64)
    literal = parser.parse(TORUS.replace("R", "1.25").replace("r", "0.5"))
    rng = np.random.default_rng(2)
    x, y, z = rng.uniform(-2, 2, (3, 100))
    expected = sum(c * x ** i * y ** j * z ** k for (i, j, k), c in literal.items())
    got = np.array(surface.evaluate(Float64(x), Float64(y), Float64(z)))
    # Normalised like a literal Surface: by the power of two that puts the largest |c| in [1, 2).
    assert surface.scale == Surface(literal).scale == 0.5
    assert np.allclose(got, surface.scale * expected, rtol=1e-12, atol=1e-12)


def test_attached_coefficients_keep_the_value_and_carry_the_derivative():
    shape = ParametricSurface.from_equation(TORUS)
    R, r = Float(1.25), Float(0.5)
    dr.enable_grad(R, r)
    detached = shape.surface({"R": R, "r": r}, Float64)
    attached = shape.attached(detached, {"R": R, "r": r})
    # Constant term (R^2 - r^2)^2: d/dR = 4 R (R^2 - r^2); x^2 term 2(R^2 - r^2) - 4R^2: d/dR = -4R.
    c0, c2 = attached.terms[(0, 0, 0)], attached.terms[(2, 0, 0)]
    assert c0[0] == detached.terms[(0, 0, 0)][0]
    dr.forward(R, flags=dr.ADFlag.ClearNone)
    # The coefficients are normalised by detached.scale, their derivatives with them.
    assert dr.grad(c0)[0] == pytest.approx(detached.scale * 4 * 1.25 * (1.25 ** 2 - 0.5 ** 2), rel=1e-6)
    assert dr.grad(c2)[0] == pytest.approx(detached.scale * -4 * 1.25, rel=1e-6)


@pytest.mark.parametrize("values, message", [
    ({"R": 1.0}, "no value for 'r'"),
    ({"R": 1.0, "r": 0.4, "q": 2.0}, "'q' not used"),
    ({"R": float("nan"), "r": 0.4}, "must be a finite number"),
    ({"R": 1e30, "r": 0.4}, "not finite in float32"),
])
def test_bad_values_are_rejected_naming_the_parameter(values, message):
    with pytest.raises(ValueError, match=message):
        ParametricSurface.from_equation(TORUS).coefficient_values(values)
