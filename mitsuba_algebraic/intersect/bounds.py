"""Tight region of interest: the part of the user's box where the surface can be.

The box a user gives (``bbox_min``, ``bbox_max``) says where the surface is of interest, not how
precisely to intersect it; but the engine's accuracy and cost depend on how long a ray's extent in
the box is (float32 fits and sample bounds over long segments, march steps). :func:`tight_box`
shrinks the box, once per surface and box, to the axis-aligned hull of the cells of an octree
subdivision in which f can vanish, so that a generous box around a small surface intersects like
a tight one. The shrunk box contains every point of the zero set inside the user's box.

Each cell's range of f is enclosed by interval arithmetic term by term in float64 (each monomial
``c x^i y^j z^k`` over a box is an exact interval product; their sum encloses f, R. E. Moore,
*Interval Analysis*, 1966), padded for rounding; a cell is dropped only where the enclosure
excludes 0. Subdivision stops once the cells are ``settings.BOUNDS_RESOLUTION`` times smaller
than the hull of the kept cells, or when more than ``settings.BOUNDS_MAX_CELLS`` would be kept.
"""
import weakref

import numpy as np

from .. import settings

_CACHE = weakref.WeakKeyDictionary()


def _power_range(lo, hi, e):
    """Exact range of v^e for v in [lo, hi] (arrays)."""
    if e == 0:
        return np.ones_like(lo), np.ones_like(hi)
    a, b = lo ** e, hi ** e
    low, high = np.minimum(a, b), np.maximum(a, b)
    if e % 2 == 0:
        low = np.where((lo < 0) & (hi > 0), 0.0, low)
    return low, high


def _may_vanish(terms, lo, hi):
    """Mask of the cells ``[lo, hi]`` (arrays (n, 3)) on which f may be zero."""
    total_lo = np.zeros(len(lo))
    total_hi = np.zeros(len(lo))
    magnitude = np.zeros(len(lo))
    with np.errstate(over="ignore", invalid="ignore"):
        for (i, j, k), c in terms.items():
            p_lo, p_hi = np.full(len(lo), c), np.full(len(lo), c)
            for axis, e in enumerate((i, j, k)):
                if e == 0:
                    continue
                v_lo, v_hi = _power_range(lo[:, axis], hi[:, axis], e)
                cands = np.stack([p_lo * v_lo, p_lo * v_hi, p_hi * v_lo, p_hi * v_hi])
                p_lo, p_hi = cands.min(axis=0), cands.max(axis=0)
            total_lo += p_lo
            total_hi += p_hi
            magnitude += np.maximum(np.abs(p_lo), np.abs(p_hi))
        # Outward padding for float64 rounding of the products and sums (generous: 1e-12 relative).
        pad = 1e-12 * magnitude
        excluded = (total_lo - pad > 0.0) | (total_hi + pad < 0.0)
    return ~excluded  # NaN / overflow keeps the cell


def _split(lo, hi):
    mid = 0.5 * (lo + hi)
    out_lo, out_hi = [], []
    for corner in range(8):
        pick = np.array([(corner >> a) & 1 for a in range(3)], dtype=bool)
        out_lo.append(np.where(pick, mid, lo))
        out_hi.append(np.where(pick, hi, mid))
    return np.concatenate(out_lo), np.concatenate(out_hi)


def tight_box(surface, bbox_min, bbox_max):
    """The hull of the part of ``[bbox_min, bbox_max]`` where ``surface`` can vanish.

    Parameters
    ----------
    surface : Surface
    bbox_min, bbox_max : 3-sequences of float

    Returns
    -------
    (lo, hi)
        Tuples of Python floats inside the given box; the given box itself if the surface has no
        point in it (nothing is hit either way) or cannot be shrunk.
    """
    key = (tuple(float(v) for v in bbox_min), tuple(float(v) for v in bbox_max))
    per_surface = _CACHE.setdefault(surface, {})
    if key not in per_surface:
        per_surface[key] = _compute(surface.float_terms(), *key)
    return per_surface[key]


def _compute(terms, box_lo, box_hi):
    lo, hi = np.array([box_lo]), np.array([box_hi])
    for _ in range(settings.BOUNDS_MAX_LEVEL):
        child_lo, child_hi = _split(lo, hi)
        keep = _may_vanish(terms, child_lo, child_hi)
        if not keep.any():
            return box_lo, box_hi
        if keep.sum() > settings.BOUNDS_MAX_CELLS:
            break
        lo, hi = child_lo[keep], child_hi[keep]
        hull = hi.max(axis=0) - lo.min(axis=0)
        if np.all(hi[0] - lo[0] <= hull / settings.BOUNDS_RESOLUTION):
            break
    return tuple(float(v) for v in lo.min(axis=0)), tuple(float(v) for v in hi.max(axis=0))
