"""bernstein: QR fit, de Casteljau evaluation vs the explicit binomial sum, de Casteljau split."""
import _bases
import mitsuba as mi
import numpy as np
import pytest

from mitsuba_algebraic import bases as basis
from mitsuba_algebraic.bases import bernstein

ref = _bases.bernstein_reference


@pytest.mark.parametrize("n", _bases.DEGREES)
def test_fit_reproduces_random_polynomial_float64(n):
    _bases.check_numpy_fit("bernstein", ref, n, seed=n)


@pytest.mark.parametrize("n", _bases.DEGREES)
def test_fit_reproduces_random_polynomial_drjit_float32(variant, n):
    _bases.check_drjit_fit("bernstein", ref, n, seed=100 + n)


@pytest.mark.parametrize("n", _bases.DEGREES)
def test_de_casteljau_matches_binomial_sum(variant, n):
    _bases.check_evaluate("bernstein", ref, n, seed=200 + n)


@pytest.mark.parametrize("n", [1, 4, 12])
def test_to_bernstein_is_identity(variant, n):
    _bases.check_to_bernstein("bernstein", ref, n, seed=300 + n)


@pytest.mark.parametrize("n", [1, 3, 6, 12])
@pytest.mark.parametrize("split", [0.5, 0.137, 0.9])
def test_split_halves_reproduce_the_original(variant, n, split):
    rng = np.random.default_rng(n)
    c = rng.normal(size=n + 1)
    u = np.linspace(0.0, 1.0, 33)
    scale = _bases.sup_norm(ref, c)
    left, right = bernstein.bern_split(list(c), split)
    tol64 = 16 * (n + 1) * _bases.EPS64 * scale
    assert np.max(np.abs(ref(np.array(left), u) - ref(c, split * u))) <= tol64
    assert np.max(np.abs(ref(np.array(right), u) - ref(c, split + (1 - split) * u))) <= tol64
    # Dr.Jit, per-lane split points; the halves' end points meet at p(split).
    s = mi.Float(np.full(4, split))
    left, right = bernstein.bern_split([mi.Float(float(v)) for v in c], s)
    tol32 = 16 * (n + 1) * _bases.U32 * scale
    assert abs(left[-1].numpy()[0] - ref(c, split)) <= tol32
    assert left[-1].numpy()[0] == right[0].numpy()[0]
    assert left[0].numpy()[0] == np.float32(c[0]) and right[-1].numpy()[0] == np.float32(c[-1])


def test_get_returns_bernstein_class():
    assert isinstance(basis.get("bernstein", 2), bernstein.Bernstein)
