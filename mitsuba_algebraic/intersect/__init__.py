"""Ray/surface intersection: clip the ray to the region of interest, find the first root of f.

:func:`intersect` (:mod:`.dispatch`) runs a method, an option type of :mod:`.methods` (one per root
finder: ``March``, ``Direct``, ``Isolate``); :mod:`.segments` clips to the region and plans segments,
:mod:`.march` is the paper's march, :mod:`.isolate` the certified isolator, :mod:`.bounds` the tight region boxes.
"""
from . import bounds, dispatch, isolate, march, methods, segments
from .dispatch import intersect

__all__ = ["bounds", "dispatch", "intersect", "isolate", "march", "methods", "segments"]
