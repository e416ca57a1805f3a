"""Mitsuba's public scene API, made to see ``algebraic`` shapes from Python.

Mitsuba's C++ never calls into a Python shape, but every call made *from Python* to a
method of ``mi.Scene`` or ``mi.PreliminaryIntersection3f`` is looked up on the Python
class. This module replaces, on those classes of the active variant,

- ``Scene.ray_intersect_preliminary``, ``Scene.ray_intersect``, ``Scene.ray_test``,
- ``Scene.sample_emitter_direction`` (with ``test_visibility=True``: the shadow ray is
  tested here, Mitsuba tests it inside C++ against native geometry only),
- ``PreliminaryIntersection3f.compute_surface_interaction`` (lanes on an algebraic shape
  go to the shape's own method),

by versions that merge native hits with those of the scene's algebraic shapes (see
:mod:`mitsuba_algebraic.plugin.tracing`). So Mitsuba's Python integrators (``prb``,
``prb_basic``, ``prbvolpath``, ...) and user-written ones see algebraic shapes.
``eval_emitter_direction`` and ``pdf_emitter_direction`` test no visibility and stay
as they are.

On a scene without algebraic shapes each replacement calls Mitsuba's original method
with the caller's arguments unchanged (one Python-level check per call, none per ray),
so images and kernels are those of plain Mitsuba. Installed for the active variant on
import (``mitsuba_algebraic.register()`` after ``mi.set_variant``); idempotent.
"""

import mitsuba as mi

from . import tracing

VARIANT = mi.variant()


def _live_shapes():
    """Every live ``AlgebraicShape`` of the active variant (empty if none was created)."""
    from . import shape  # at call time: it needs a Mitsuba variant at import

    return list(shape.LIVE)


def _scene_shapes(scene):
    """The algebraic shapes of ``scene``; an empty list, without looking, if none exist."""
    if not _live_shapes():
        return []
    return tracing.algebraic_shapes(scene)


def _active(args, kwargs, position):
    """The ``active`` argument: keyword, or positional at ``position`` among ``args``."""
    if "active" in kwargs:
        return kwargs["active"]
    return args[position] if len(args) > position else True


# Positional layouts of the overloads (after ``ray``), as bound by Mitsuba 3.9.1:
#   ray_intersect_preliminary(coherent, active) | (coherent, reorder, hint, bits, active)
#   ray_intersect(active) | (ray_flags, coherent, active) | (ray_flags, coherent, reorder, hint, bits, active)
#   ray_test(active) | (coherent, active)

def ray_intersect_preliminary(self, ray, *args, **kwargs):
    shapes = _scene_shapes(self)
    if not shapes:
        return tracing.native("ray_intersect_preliminary")(self, ray, *args, **kwargs)
    coherent = kwargs.get("coherent", args[0] if args else False)
    active = _active(args, kwargs, 1 if len(args) <= 2 else 4)
    return tracing.ray_intersect_preliminary(self, ray, shapes, coherent, active)


def ray_intersect(self, ray, *args, **kwargs):
    shapes = _scene_shapes(self)
    if not shapes:
        return tracing.native("ray_intersect")(self, ray, *args, **kwargs)
    if len(args) <= 1 and "ray_flags" not in kwargs:
        ray_flags, coherent, active = mi.RayFlags.All, False, _active(args, kwargs, 0)
    else:
        ray_flags = kwargs.get("ray_flags", args[0] if args else mi.RayFlags.All)
        coherent = kwargs.get("coherent", args[1] if len(args) > 1 else False)
        active = _active(args, kwargs, 2 if len(args) <= 3 else 5)
    return tracing.ray_intersect(self, ray, shapes, active, ray_flags, coherent)


def ray_test(self, ray, *args, **kwargs):
    shapes = _scene_shapes(self)
    if not shapes:
        return tracing.native("ray_test")(self, ray, *args, **kwargs)
    return tracing.ray_test(self, ray, shapes, _active(args, kwargs, 0 if len(args) <= 1 else 1))


def sample_emitter_direction(self, ref, sample, test_visibility=True, active=True):
    shapes = _scene_shapes(self) if test_visibility else []
    if not shapes:
        return tracing.native("sample_emitter_direction")(self, ref, sample, test_visibility, active)
    return tracing.sample_emitter_direction(self, ref, sample, shapes, active)


def compute_surface_interaction(self, ray, ray_flags=mi.RayFlags.All, active=True):
    shapes = _live_shapes()
    if not shapes:
        return tracing.native("compute_surface_interaction")(self, ray, ray_flags, active)
    return tracing.compute_surface_interaction(self, ray, shapes, ray_flags, active)


_SCENE_METHODS = (ray_intersect_preliminary, ray_intersect, ray_test, sample_emitter_direction)


def _install(cls, function):
    """Put ``function`` on ``cls`` under its name, remembering Mitsuba's original."""
    original = tracing.native_method(cls, function.__name__)
    # Copy the original's documentation, so help() still shows Mitsuba's overloads.
    function.__doc__ = (f"{function.__name__}: Mitsuba's method, extended by mitsuba_algebraic to "
                        f"algebraic shapes.\n\n{original.__doc__ or ''}")
    setattr(function, tracing.ORIGINAL, original)
    setattr(cls, function.__name__, function)


def install():
    """Patch the active variant's ``mi.Scene`` / ``mi.PreliminaryIntersection3f`` (idempotent)."""
    for function in _SCENE_METHODS:
        _install(mi.Scene, function)
    _install(mi.PreliminaryIntersection3f, compute_surface_interaction)


def uninstall():
    """Put Mitsuba's original methods back (for benchmarks and tests of the patch)."""
    for cls, function in [(mi.Scene, f) for f in _SCENE_METHODS] + [
            (mi.PreliminaryIntersection3f, compute_surface_interaction)]:
        setattr(cls, function.__name__, tracing.native_method(cls, function.__name__))


# Without a variant there is nothing to patch yet; register() reloads this module after set_variant.
if VARIANT is not None:
    install()
