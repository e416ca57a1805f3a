"""Surfaces: the equation parser, the polynomial :class:`Surface` (f, its gradient, f along a
ray), the presets and parametric forms.
"""
from . import parametric, parser, polynomial, presets
from .polynomial import Surface

__all__ = ["Surface", "parametric", "parser", "polynomial", "presets"]
