"""Ray batches between numpy (the float64 reference) and Dr.Jit (the engine), for the evidence tools.

The engine traces float32 rays; a comparison gives the float64 reference the same rays
(:func:`float32_rounded`). :func:`to_point` / :func:`to_vector` upload ``(n, 3)`` arrays as
3-vectors of the active Mitsuba variant (Dr.Jit values pass through unchanged), and
:func:`to_numpy` reads them back.
"""
import numpy as np

__all__ = ["float32_rounded", "to_numpy", "to_point", "to_rays", "to_vector"]


def float32_rounded(a) -> np.ndarray:
    """``a`` rounded to float32 once, as float64: the rays the engine sees."""
    return np.asarray(a, dtype=np.float64).astype(np.float32).astype(np.float64)


def _upload(a, kind):
    import mitsuba as mi

    cls = getattr(mi, kind)
    if not isinstance(a, np.ndarray):
        return a if isinstance(a, cls) else cls(a)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"rays: expected an (n, 3) array, got shape {a.shape}")
    return cls(*(mi.Float(np.ascontiguousarray(a[:, i], dtype=np.float32)) for i in range(3)))


def to_point(a):
    """``mi.Point3f`` from an ``(n, 3)`` numpy array (rounded to float32), or ``a`` if already Dr.Jit."""
    return _upload(a, "Point3f")


def to_vector(a):
    """``mi.Vector3f`` from an ``(n, 3)`` numpy array (rounded to float32), or ``a`` if already Dr.Jit."""
    return _upload(a, "Vector3f")


def to_rays(o, d):
    """``(mi.Point3f, mi.Vector3f)`` origins and directions from ``(n, 3)`` arrays."""
    return to_point(o), to_vector(d)


def to_numpy(v) -> np.ndarray:
    """A Dr.Jit 3-vector as an ``(n, 3)`` float64 numpy array."""
    return np.stack([np.asarray(c, dtype=np.float64) for c in v], axis=1)
