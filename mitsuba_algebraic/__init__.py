"""mitsuba-algebraic: algebraic surfaces as a Mitsuba 3 shape.

The numerical engine (parser, surfaces, polynomial bases, segments, root finders) is
importable without a Mitsuba variant. The Mitsuba plugins (shape ``algebraic``,
integrators ``algebraic_path`` and ``algebraic_aov``), the scene API that lets Mitsuba's
Python integrators see algebraic shapes (:mod:`.scene_api`), the load check
(:mod:`.loading`) and the render guard (:mod:`.guard`) are installed for the active
variant on import, and again by every ``mi.set_variant(...)`` (wrapped to call
:func:`register`); after a variant change by other means, call :func:`register`.
"""
import functools
import importlib

import mitsuba as mi

from . import settings
from . import parser
from . import surface
from . import parametric
from . import presets
from . import polyutils
from . import basis
from . import monomial
from . import bernstein
from . import lagrange
from . import chebyshev
from . import segments
from . import march
from . import isolate
from . import methods
from . import intersect
from . import reference
from . import compare
from . import mesh_peer

#: Modules holding Mitsuba plugins; they bind to the active variant when imported.
_PLUGIN_MODULES = ("shape", "shape_groups", "tracing", "scene_api", "guard", "loading", "integrator")
_registered_variant = None


def register():
    """Register the ``algebraic`` shape and the ``algebraic_path``/``algebraic_aov``
    integrators for the active Mitsuba variant and patch its scene API (re-binding them
    after a variant change: ``mi.set_variant(v)`` then ``register()``).

    Raises
    ------
    ValueError
        If no Mitsuba variant is set.
    """
    global _registered_variant
    variant = mi.variant()
    if variant is None:
        raise ValueError("mitsuba_algebraic.register(): no Mitsuba variant is set; call mi.set_variant(...) first")
    if variant == _registered_variant:
        return
    for name in _PLUGIN_MODULES:
        module = importlib.import_module(f"{__name__}.{name}")
        # Each plugin module records the variant its classes were built against.
        if getattr(module, "VARIANT", variant) != variant:
            importlib.reload(module)
    _registered_variant = variant


_SET_VARIANT_HOOK = "_mitsuba_algebraic_registers"


def _install_set_variant_hook():
    """Make ``mi.set_variant(...)`` also call :func:`register` (idempotent).

    Switching variants in one process then needs nothing more; a switch that does not go
    through ``mi.set_variant`` (e.g. ``mi.variant_context``) still needs ``register()``.
    """
    set_variant = mi.set_variant
    if getattr(set_variant, _SET_VARIANT_HOOK, False):
        return

    @functools.wraps(set_variant)
    def set_variant_and_register(*args, **kwargs):
        set_variant(*args, **kwargs)
        register()

    setattr(set_variant_and_register, _SET_VARIANT_HOOK, True)
    mi.set_variant = set_variant_and_register


_install_set_variant_hook()
if mi.variant() is not None:
    register()
