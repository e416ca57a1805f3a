"""The render guard: a scene with algebraic shapes rendered by an integrator that cannot see them.

Integrators written in Python (Mitsuba's ``prb``, ``prb_basic``, ``prbvolpath``, this
package's, user-written ones) query the scene through the Python API, which
:mod:`mitsuba_algebraic.plugin.scene_api` extends to algebraic shapes: they see them. Mitsuba's
C++ integrators (``path``, ``volpath``, ``direct``, ``aov``, ``depth``, ``ptracer``, ...)
never call into Python and render the scene *without* its algebraic shapes.

Decision: that is a warning, not an error (the render is what the C++ integrator
computes, for instance a reference of the native geometry alone); the warning names the
integrator that sees the shapes. It is logged once per render, from :func:`mi.render`
and from a direct ``integrator.render(scene, sensor)`` call alike. C++ wrappers such as
``moment`` are judged by the integrators they hold. Mitsuba's projective integrators
(``prb_projective``, ``direct_projective``) see the shapes, but their silhouette sampling
does not: they get a warning (once per integrator) that gradients hold interior terms only.
"""
import functools
import inspect
import re
import sys
import threading

import mitsuba as mi

from . import tracing

VARIANT = mi.variant()

_MARKER = "_mitsuba_algebraic_render_guard"

#: Mitsuba's C++ integrators (class names) and the integrator that sees algebraic shapes.
EQUIVALENTS = {
    "PathIntegrator": "'algebraic_path' (or 'prb')",
    "VolumetricPathIntegrator": "'prbvolpath'",
    "VolpathMisIntegratorImpl": "'prbvolpath'",
    "DirectIntegrator": "'algebraic_path' with max_depth=2 (or 'prb' with max_depth=2)",
    "AOVIntegrator": "'algebraic_aov' (depth and normals)",
    "DepthIntegrator": "'algebraic_aov' (channel depth.T)",
    "ParticleTracerIntegrator": "'algebraic_path' (a path tracer; no light tracer sees them)",
    "StokesIntegrator": "none (polarized variants are not supported)",
}
#: C++ integrators that only wrap others (judged by the nested integrators).
WRAPPERS = ("MomentIntegrator",)

_state = threading.local()


def _is_native(integrator):
    """Whether ``integrator`` is one of Mitsuba's C++ plugins (its Python type is a binding)."""
    return type(integrator).__module__ == "mitsuba"


def blind_integrators(integrator):
    """Class names of the C++ integrators in ``integrator`` (itself or, for wrappers such as
    ``moment``, the nested ones) that cannot see algebraic shapes; empty if it sees them."""
    if not _is_native(integrator):
        return []
    name = integrator.class_name()
    if name not in WRAPPERS:
        return [name]
    # A wrapper prints its nested integrators as "ClassName[...]"; Python ones have their
    # own names (AlgebraicPathIntegrator, PRBIntegrator), which the word boundary keeps apart.
    nested = re.findall(r"\b(\w+Integrator)\[", str(integrator))
    return [n for n in nested if n != name and (n in EQUIVALENTS or n in WRAPPERS)]


def check_integrator(scene, integrator=None):
    """Warn if ``scene`` holds algebraic shapes that ``integrator`` cannot see.

    Parameters
    ----------
    scene : mi.Scene
    integrator : mi.Integrator, optional
        Defaults to the scene's integrator.

    Returns
    -------
    bool
        True if the integrator sees every shape of the scene (no warning logged).
    """
    if integrator is None:
        integrator = scene.integrator()
    blind = [] if integrator is None else blind_integrators(integrator)
    projective = integrator is not None and any(c.__name__ == "PSIntegrator" for c in type(integrator).__mro__)
    if not (blind or projective):
        return True
    shapes = tracing.algebraic_shapes(scene)
    if not shapes:
        return True
    names = ", ".join(shape.id() or "<unnamed>" for shape in shapes)
    if projective:
        # Once per integrator: an optimisation loop renders with it at every iteration.
        if getattr(integrator, _MARKER, False):
            return True
        setattr(integrator, _MARKER, True)
        mi.Log(mi.LogLevel.Warn,
               f"mitsuba_algebraic: the projective integrator {type(integrator).__name__} renders the "
               f"'algebraic' shape(s) ({names}), but its silhouette (boundary) sampling does not know them: "
               f"gradients hold the interior terms only (as with 'prb').")
        return True
    instead = "; ".join(f"instead of {n} use {EQUIVALENTS.get(n, 'a Python integrator')}" for n in blind)
    mi.Log(mi.LogLevel.Warn,
           f"mitsuba_algebraic: the scene holds {len(shapes)} 'algebraic' shape(s) ({names}) that the "
           f"C++ integrator {', '.join(blind)} cannot see (Mitsuba's C++ integrators trace native geometry "
           f"only); they will be missing from the image: {instead}.")
    return False


def _guarded(render, get_scene_and_integrator):
    """``render`` preceded by :func:`check_integrator`, once per (possibly nested) render call."""
    @functools.wraps(render)
    def guarded(*args, **kwargs):
        outer = not getattr(_state, "checking", False)
        if outer:
            # Look the check up at call time so a reloaded module's version runs.
            sys.modules[__name__].check_integrator(*get_scene_and_integrator(args, kwargs))
        _state.checking = True
        try:
            return render(*args, **kwargs)
        finally:
            _state.checking = not outer

    setattr(guarded, _MARKER, True)
    return guarded


def install_render_guard():
    """Wrap :func:`mi.render` and the active variant's ``mi.Integrator.render`` (idempotent).

    Assigning ``mi.render`` survives ``mi.set_variant`` on Mitsuba 3.9.1; the integrator
    class is per variant (``mitsuba_algebraic.register()`` installs it for a new one). The
    check runs at render time, not at load time, because the integrator passed to
    ``mi.render`` may differ from the scene's.
    """
    render = mi.render
    if not getattr(render, _MARKER, False):
        signature = inspect.signature(render)

        def from_mi_render(args, kwargs):
            bound = signature.bind(*args, **kwargs)
            return bound.arguments["scene"], bound.arguments.get("integrator")

        mi.render = _guarded(render, from_mi_render)
    method = mi.Integrator.render
    if not getattr(method, _MARKER, False):
        def from_method(args, kwargs):
            scene = kwargs.get("scene", args[1] if len(args) > 1 else None)
            return scene, args[0]

        mi.Integrator.render = _guarded(method, from_method)


# Without a variant there is nothing to patch yet; register() reloads this module after set_variant.
if VARIANT is not None:
    install_render_guard()
