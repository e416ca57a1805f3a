"""No algebraic shape lost at load: a check after ``mi.load_dict`` / ``load_file`` / ``load_string``.

Mitsuba's loader could drop an algebraic shape without a word in two ways:

- mesh merging (``optimize=True``, the default) folds meshes sharing a BSDF into one plain
  ``Mesh``; every ``AlgebraicShape`` carries a face attribute, which makes the merge skip it
  (see ``shape.KEEP_ATTRIBUTE``);
- a ``shapegroup`` referenced by an ``instance`` is traced by Mitsuba's C++ only (the
  instance transforms rays in C++ and calls the group's native acceleration structure),
  so an algebraic shape inside it would be invisible to every integrator.

The wrapped loaders compare the algebraic shapes created during the call with those of the
loaded scene and raise ``ValueError`` naming each missing one and the alternative (place it
in the scene directly, with the instance's transform in its ``to_world``). Loading a lone
shape or anything that is not a scene is not checked. Installed on import; idempotent.
"""
import functools

import mitsuba as mi

from . import shape_groups, tracing

VARIANT = mi.variant()

_MARKER = "_mitsuba_algebraic_load_check"
_LOADERS = ("load_dict", "load_file", "load_string")


def _live():
    from . import shape  # at call time: it needs a Mitsuba variant at import

    return list(shape.LIVE)


def check_scene(scene, created):
    """Raise ``ValueError`` if a shape of ``created`` is not among ``scene``'s shapes (and
    cache each shape's transform for :mod:`mitsuba_algebraic.plugin.shape_groups`).

    Parameters
    ----------
    scene : mi.Scene
    created : list of AlgebraicShape
        The shapes created while ``scene`` was loaded.
    """
    shapes = tracing.algebraic_shapes(scene)
    for shape in shapes:
        shape_groups.to_object_rows(shape)  # cached now, outside any symbolic loop
    in_scene = {id(shape) for shape in shapes}
    missing = [shape for shape in created if id(shape) not in in_scene]
    if missing:
        names = ", ".join(repr(shape.id()) for shape in missing)
        raise ValueError(
            f"mitsuba_algebraic: the 'algebraic' shape(s) {names} are not direct children of the scene "
            "(inside a 'shapegroup' used by an 'instance'?). Instances are traced by Mitsuba's C++ only, "
            "which cannot see algebraic shapes: place each algebraic shape in the scene itself, with the "
            "instance's transform composed into its 'to_world' (one shape per instance).")


def _checked(loader):
    @functools.wraps(loader)
    def load(*args, **kwargs):
        before = _live()  # strong references: no id is reused while loading
        result = loader(*args, **kwargs)
        if _live() and isinstance(result, mi.Scene):
            known = {id(shape) for shape in before}
            check_scene(result, [shape for shape in _live() if id(shape) not in known])
        return result

    setattr(load, _MARKER, True)
    return load


def install():
    """Wrap Mitsuba's scene loaders with :func:`check_scene` (idempotent)."""
    for name in _LOADERS:
        loader = getattr(mi, name)
        if not getattr(loader, _MARKER, False):
            setattr(mi, name, _checked(loader))


# Without a variant there is nothing to patch yet; register() reloads this module after set_variant.
if VARIANT is not None:
    install()
