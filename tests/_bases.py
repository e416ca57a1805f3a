"""Shared checks for the four basis test files (test_monomial/bernstein/lagrange/chebyshev).

Each check takes the basis name and an *independent* float64 reference evaluator
``ref(coeffs, s)`` built from numpy.polynomial or an explicit formula, never from the code under
test. Tolerances (u = unit round-off):
- coefficients from an exact fit: ``10 cond(H) eps |c|`` (backward-stable Householder QR gives a
  forward error <= O(cond) eps; Golub & Van Loan §5.3.8); measured <= 3 cond eps |c|;
- values of a fitted or evaluated polynomial: ``16 (N + 1) u max|p|`` (the Horner / Clenshaw /
  de Casteljau / barycentric error bounds grow linearly in N, e.g. Higham, Accuracy and Stability,
  §5.1); measured <= 50 u max|p| (float32, N <= 12).
"""
import mitsuba as mi
import numpy as np

from mitsuba_algebraic import bases as basis
from mitsuba_algebraic import numerics as polyutils

EPS64 = 2.0 ** -53
U32 = 2.0 ** -24
DEGREES = range(1, 13)
TEST_S = np.concatenate([np.linspace(0.0, 1.0, 41), np.random.default_rng(0).random(80)])


def ref_matrix(ref, n, s):
    """Reference basis matrix: ref applied to the unit coefficient vectors."""
    return np.stack([ref(np.eye(n + 1)[i], s) for i in range(n + 1)], axis=1)


def sup_norm(ref, c):
    return np.max(np.abs(ref(c, np.linspace(0.0, 1.0, 2001))))


def no_slack(c):
    return 0.0


def check_numpy_fit(name, ref, n, seed, ref_slack=no_slack):
    """Fit from the N+1 node values reproduces a random polynomial (float64). ``ref_slack(c)``:
    absolute error of the reference itself (for references that fit, like Lagrange's)."""
    rng = np.random.default_rng(seed)
    b = basis.get(name, n)
    nodes = polyutils.chebyshev_lobatto_nodes(n)
    c_true = rng.normal(size=n + 1)
    fit = np.array(b.fit(list(ref(c_true, nodes))))
    cond = np.linalg.cond(ref_matrix(ref, n, nodes))
    slack = ref_slack(c_true)
    assert np.max(np.abs(fit - c_true)) <= 10 * cond * EPS64 * np.linalg.norm(c_true) + slack
    assert np.max(np.abs(ref(fit, TEST_S) - ref(c_true, TEST_S))) <= \
        16 * (n + 1) * EPS64 * sup_norm(ref, c_true) + 2 * slack


def check_drjit_fit(name, ref, n, seed):
    """The same fit traced on float32 Dr.Jit Floats, evaluated by the basis' own algorithm."""
    rng = np.random.default_rng(seed)
    b = basis.get(name, n)
    nodes = polyutils.chebyshev_lobatto_nodes(n)
    c_true = rng.normal(size=n + 1)
    values = [mi.Float(float(v)) for v in ref(c_true, nodes)]
    got = b.evaluate(b.fit(values), mi.Float(TEST_S)).numpy()
    assert np.max(np.abs(got - ref(c_true, TEST_S))) <= 16 * (n + 1) * U32 * sup_norm(ref, c_true)


def check_evaluate(name, ref, n, seed, ref_slack=no_slack):
    """evaluate() agrees with the reference on numpy float64 and on float32 Dr.Jit."""
    rng = np.random.default_rng(seed)
    b = basis.get(name, n)
    c = rng.normal(size=n + 1)
    scale = sup_norm(ref, c)
    expected = ref(c, TEST_S)
    assert np.max(np.abs(b.evaluate(list(c), TEST_S) - expected)) <= 16 * (n + 1) * EPS64 * scale + ref_slack(c)
    c32 = np.float32(c).astype(np.float64)
    got = b.evaluate([mi.Float(float(v)) for v in c32], mi.Float(TEST_S)).numpy()
    assert np.max(np.abs(got - ref(c32, np.float32(TEST_S).astype(np.float64)))) <= 16 * (n + 1) * U32 * scale


def bernstein_reference(c, s):
    """Explicit binomial sum in float64."""
    from math import comb
    n = len(c) - 1
    s = np.asarray(s, dtype=np.float64)
    return sum(comb(n, i) * s ** i * (1.0 - s) ** (n - i) * c[i] for i in range(n + 1))


def check_to_bernstein(name, ref, n, seed, ref_slack=no_slack):
    """to_bernstein() gives the Bernstein coefficients of the same polynomial; its rounding on
    float32 stays within to_bernstein_error()."""
    rng = np.random.default_rng(seed)
    b = basis.get(name, n)
    c = rng.normal(size=n + 1)
    # Independent reference: least-squares Bernstein coefficients on 4N+1 points (float64).
    s = np.linspace(0.0, 1.0, 4 * n + 1)
    hb = ref_matrix(bernstein_reference, n, s)
    b_ref = np.linalg.lstsq(hb, ref(c, s), rcond=None)[0]
    # the least-squares reference's own error, plus that of ref
    slack = 1e3 * np.linalg.cond(hb) * EPS64 * np.max(np.abs(b_ref))
    slack += np.linalg.norm(np.linalg.pinv(hb), 2) * ref_slack(c)
    assert np.max(np.abs(np.array(b.to_bernstein(list(c))) - b_ref)) <= slack
    c32 = np.float32(c).astype(np.float64)
    b_ref32 = np.linalg.lstsq(hb, ref(c32, s), rcond=None)[0]
    coeffs = [mi.Float(float(v)) for v in c32]
    got = np.array([v.numpy()[0] for v in b.to_bernstein(coeffs)])
    bound = np.array([v.numpy()[0] for v in b.to_bernstein_error(coeffs)])
    assert np.all(np.abs(got - b_ref32) <= bound + slack)
