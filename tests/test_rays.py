"""rays: numpy <-> Dr.Jit ray batches; the float32 rounding against numpy's own astype."""
import mitsuba as mi
import numpy as np
import pytest

from mitsuba_algebraic.evidence import rays


def test_round_trip_is_the_float32_rounding():
    a = np.random.default_rng(0).normal(size=(100, 3)) * 1e3
    v = rays.to_vector(a)
    assert isinstance(v, mi.Vector3f) and isinstance(rays.to_point(a), mi.Point3f)
    back = rays.to_numpy(v)
    assert back.dtype == np.float64 and back.shape == (100, 3)
    np.testing.assert_array_equal(back, a.astype(np.float32).astype(np.float64))
    np.testing.assert_array_equal(rays.float32_rounded(a), back)


def test_to_rays_and_dr_values_pass_through():
    o, d = rays.to_rays(np.zeros((4, 3)), np.ones((4, 3)))
    assert isinstance(o, mi.Point3f) and isinstance(d, mi.Vector3f)
    assert rays.to_vector(d) is d
    np.testing.assert_array_equal(rays.to_numpy(rays.to_point(d)), np.ones((4, 3)))


def test_wrong_shape_is_refused():
    with pytest.raises(ValueError, match=r"\(n, 3\)"):
        rays.to_vector(np.zeros((3, 4)))
