"""bounds.tight_box: the shrunk region of interest contains the zero set and lies in the box.

References: closed-form extents of a sphere and of planes, and a dense float64 grid of f.
"""
import numpy as np
import pytest

from mitsuba_algebraic import settings
from mitsuba_algebraic.intersect import bounds
from mitsuba_algebraic.surfaces import presets
from mitsuba_algebraic.surfaces.polynomial import Surface

SPHERE = "x^2 + y^2 + z^2 - 1"


@pytest.mark.parametrize("half", [1.1, 1000.0, 1e5, 1e10])
def test_generous_box_around_a_sphere_shrinks_to_the_sphere(half):
    lo, hi = bounds.tight_box(Surface.from_equation(SPHERE), [-half] * 3, [half] * 3)
    # Contains the unit sphere and is at most 2 / BOUNDS_RESOLUTION of the hull (plus one
    # cell of the octree level where subdivision stopped) too large.
    slack = 1.0 + 4.0 / settings.BOUNDS_RESOLUTION + 0.1
    for a, b in zip(lo, hi):
        assert -min(half, slack) <= a <= -1.0 and 1.0 <= b <= min(half, slack)


def test_planes_keep_their_extent_along_the_plane():
    lo, hi = bounds.tight_box(Surface.from_equation("x - 0.3"), [-10.0] * 3, [10.0] * 3)
    assert lo[0] <= 0.3 <= hi[0] and hi[0] - lo[0] < 2.0
    assert lo[1:] == (-10.0, -10.0) and hi[1:] == (10.0, 10.0)


def test_no_zero_in_the_box_keeps_the_box():
    box = ((-2.0, -2.0, -2.0), (2.0, 2.0, 2.0))
    assert bounds.tight_box(Surface.from_equation("x^2 + y^2 + z^2 + 1"), *box) == box


@pytest.mark.parametrize("name", ["barth_sextic", "torus", "kummer_quartic", "clebsch_cubic"])
def test_every_grid_zero_crossing_lies_in_the_tight_box(name):
    s = presets.get(name)
    lo, hi = bounds.tight_box(s, *s.bbox)
    assert all(a0 <= a <= b <= b0 for a0, a, b, b0 in zip(s.bbox[0], lo, hi, s.bbox[1]))
    axes = [np.linspace(a, b, 65) for a, b in zip(*s.bbox)]
    x, y, z = np.meshgrid(*axes, indexing="ij")
    f = s.evaluate(x, y, z)
    # A grid edge along x with a sign change has a zero between its end points.
    crossing = np.sign(f[1:]) != np.sign(f[:-1])
    xs = x[1:][crossing], x[:-1][crossing]
    assert np.all(np.maximum(*xs) >= lo[0]) and np.all(np.minimum(*xs) <= hi[0])
    for axis, c in ((1, y), (2, z)):
        pts = c[1:][crossing]
        assert np.all(pts >= lo[axis] - 1e-12) and np.all(pts <= hi[axis] + 1e-12)


def test_result_is_cached_per_surface_and_box():
    s = Surface.from_equation(SPHERE)
    assert bounds.tight_box(s, [-3.0] * 3, [3.0] * 3) is bounds.tight_box(s, (-3, -3, -3), (3, 3, 3))
