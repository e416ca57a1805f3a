"""mitsuba-algebraic: algebraic surfaces as a Mitsuba 3 shape.

The numerical engine (parser, surfaces, polynomial bases, segments, root finders) is
importable without a Mitsuba variant. The Mitsuba plugins (shape ``algebraic``,
integrators ``algebraic_path`` and ``algebraic_aov``), the scene API that lets Mitsuba's
Python integrators see algebraic shapes (:mod:`.plugin.scene_api`), the load check
(:mod:`.plugin.loading`) and the render guard (:mod:`.plugin.guard`) are installed for the active
variant on import, and again by every ``mi.set_variant(...)`` (wrapped to call
:func:`register`); after a variant change by other means, call :func:`register`.

Layout: :mod:`.surfaces` (equations, polynomials, presets) -> :mod:`.bases` (fitting bases) ->
:mod:`.intersect` (option types, segments, march, the certified :mod:`.intersect.isolate`) ->
:mod:`.plugin` (the Mitsuba shape and integrators) -> :mod:`.evidence` (reference, comparison, timing)
-> :mod:`.cli`; with :mod:`.settings` and :mod:`.numerics` below all. ``import mitsuba_algebraic``
imports only :mod:`.settings` and the plugins; the subpackages load on first access, and the module
names of the flat layout (``presets``, ``methods``, ``reference`` ...) stay as lazy aliases of their
new modules: attribute access and ``from mitsuba_algebraic import presets`` work, an ``import`` of the
old dotted path does not.
"""
import functools
import importlib

import mitsuba as mi

from . import settings

#: Subpackages and top-level modules, imported on first attribute access.
_SUBMODULES = ("surfaces", "bases", "intersect", "plugin", "evidence", "cli", "numerics")

#: Names of the flat layout (before the subpackages), kept as lazy aliases of their modules.
_FLAT_NAMES = {
    "polyutils": "numerics",
    "parser": "surfaces.parser",
    "surface": "surfaces.polynomial",
    "presets": "surfaces.presets",
    "parametric": "surfaces.parametric",
    "basis": "bases",
    "monomial": "bases.monomial",
    "bernstein": "bases.bernstein",
    "lagrange": "bases.lagrange",
    "chebyshev": "bases.chebyshev",
    "methods": "intersect.methods",
    "segments": "intersect.segments",
    "march": "intersect.march",
    "bounds": "intersect.bounds",
    "isolate": "intersect.isolate",
    "shape": "plugin.shape",
    "shape_groups": "plugin.shape_groups",
    "tracing": "plugin.tracing",
    "scene_api": "plugin.scene_api",
    "guard": "plugin.guard",
    "loading": "plugin.loading",
    "integrator": "plugin.integrator",
    "reference": "evidence.reference",
    "rays": "evidence.rays",
    "timing": "evidence.timing",
    "compare": "evidence.compare",
    "mesh_peer": "evidence.mesh_peer",
    "arguments": "cli.arguments",
    "compare_command": "cli.compare_command",
    "imagefiles": "cli.imagefiles",
}

__all__ = ["register", "settings", *_SUBMODULES]


def __getattr__(name):
    target = _FLAT_NAMES.get(name, name if name in _SUBMODULES else None)
    if target is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(f"{__name__}.{target}")
    globals()[name] = module
    return module


def __dir__():
    return sorted(set(globals()) | set(_SUBMODULES) | set(_FLAT_NAMES))


#: Modules holding Mitsuba plugins; they bind to the active variant when imported.
_PLUGIN_MODULES = ("plugin.shape", "plugin.shape_groups", "plugin.tracing", "plugin.scene_api", "plugin.guard",
                   "plugin.loading", "plugin.integrator")
_registered_variant = None


def register() -> None:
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
