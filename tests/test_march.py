"""march.march_first_root: first sign change, exact zeros, last partial step, refinement below
the step, masks; against closed-form roots."""
import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from mitsuba_algebraic.intersect import march

STEP = 0.005


def test_simple_roots_are_refined_far_below_the_step(variant):
    rng = np.random.default_rng(0)
    r = rng.uniform(0.01, 2.99, 2000)
    roots = mi.Float(r)
    t, found = march.march_first_root(lambda t: (t - roots) * (t + 1.0) * (t - roots - 0.5), mi.Float(0.0),
                                      mi.Float(3.0), STEP, mi.Bool(True))
    assert found.numpy().all()
    # float32 resolution near t ~ 3 is 2.4e-7; refinement must reach ~ that, not STEP / 2
    assert np.max(np.abs(t.numpy() - r)) <= 2e-6


def test_first_of_several_roots_and_per_lane_steps(variant):
    t, found = march.march_first_root(lambda t: (t - 0.7) * (t - 1.2) * (t - 2.9), mi.Float(0.0), 3.0,
                                      mi.Float(0.01, 0.005, 0.001), True)
    assert found.numpy().all() and np.allclose(t.numpy(), 0.7, atol=1e-6)


def test_exact_zero_at_start_and_at_a_sample_point(variant):
    # g(t0) == 0: root at t0. A root landing exactly on a sample t0 + k step is found exactly.
    t, found = march.march_first_root(lambda t: t - 0.25, mi.Float(0.25, 0.0), 1.0, mi.Float(0.1, 0.125), True)
    assert found.numpy().all() and np.array_equal(t.numpy(), [0.25, 0.25])


def test_root_in_the_last_partial_step_and_at_t1(variant):
    # t1 = 1.0023 is not a multiple of the step: the last partial step must be marched.
    t, found = march.march_first_root(lambda t: t - mi.Float(1.001, 1.0023), 0.0, mi.Float(1.0023), STEP, True)
    assert found.numpy().all() and np.allclose(t.numpy(), [1.001, 1.0023], atol=1e-6)


def test_no_root_no_hit(variant):
    roots = mi.Float(1.5, -0.5, 2.0)
    t, found = march.march_first_root(lambda t: t - roots, 0.0, mi.Float(1.0, 1.0, 1.9999), STEP, True)
    assert not found.numpy().any() and np.all(np.isinf(t.numpy()))


def test_inactive_lanes_and_empty_intervals_find_nothing(variant):
    t, found = march.march_first_root(lambda t: t - 0.5, mi.Float(0.0, 0.0, 1.0), mi.Float(1.0, 1.0, 0.0),
                                      STEP, mi.Bool(True, False, True))
    assert found.numpy().tolist() == [True, False, False]


def test_tangent_pair_closer_than_a_step_is_missed_documented_limitation(variant):
    # Two roots 1e-3 apart between samples: no sign change, like any fixed-step march (paper, Sec. 3).
    t, found = march.march_first_root(lambda t: (t - 0.5011) * (t - 0.5021), mi.Float(0.0), 1.0, STEP, True)
    assert not found.numpy().any()


def test_runs_on_float64_and_inside_an_outer_symbolic_loop(variant):
    Float64 = dr.llvm.ad.Float64
    t, found = march.march_first_root(lambda t: t * t - 2.0, Float64(0.0), Float64(2.0), STEP, True)
    assert abs(t.numpy()[0] - np.sqrt(2.0)) <= 1e-12

    def body(i, acc):
        t, found = march.march_first_root(lambda t: t - 0.3 * mi.Float(i + 1), mi.Float(0.0), 1.0, STEP, True)
        return i + 1, acc + t

    _, acc = dr.while_loop(state=(mi.UInt32(0), mi.Float(0.0, 0.0)), cond=lambda i, acc: i < 3, body=body)
    assert np.allclose(acc.numpy(), 0.3 + 0.6 + 0.9, atol=1e-5)


def test_needs_a_drjit_type_to_fix_the_backend():
    with pytest.raises(TypeError, match="Dr.Jit"):
        march.march_first_root(lambda t: t, 0.0, 1.0, STEP, True)
