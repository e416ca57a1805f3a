"""How rays are intersected: one validated option type per root finder, and the flat form.

Option types
------------
:class:`Isolate` (``root_finder="isolate"``, the default)
    Certified first-root isolation in the Bernstein form (:mod:`mitsuba_algebraic.intersect.isolate`):
    ``segments`` (``adaptive``, or a fixed scheme: ``single``, ``uniform``), ``segment_length``,
    ``max_segments``. ``basis`` is implied (``bernstein``); it fits the Bernstein form itself.
:class:`March` (``root_finder="march"`` with a fitted basis, the paper's method)
    ``basis`` (``monomial``, ``bernstein``, ``lagrange``, ``chebyshev``), ``segments``
    (``single``, ``uniform``), ``segment_length``, ``max_segments``, ``step``.
:class:`Direct` (``basis="direct"``, the paper's reference: march ``f`` itself)
    ``step`` only. Its ``root_finder`` is ``march``.

``segment_length`` and ``max_segments`` are read by the ``uniform`` scheme (and by any
registered scheme that wants them); ``adaptive`` chooses its own segments and refuses them.

The flat form
-------------
Scenes, dicts and method specs give flat keywords (``basis``, ``segments``, ``segment_length``,
``max_segments``, ``step``, ``root_finder``); :func:`method_from` picks the option type:
``root_finder`` if given, else ``march`` when ``basis`` or ``step`` is given (the paper's
methods keep their old spelling: ``basis="chebyshev"``, ``basis="direct"``), else ``isolate``.
A keyword that does not belong to the chosen type is refused, naming the types it belongs to.
:func:`parse` reads the one-string form ``HEAD[/SEGMENTS][/KEY=VALUE...]`` (``HEAD`` a basis or a
root finder name: ``isolate``, ``chebyshev/uniform``, ``direct/step=0.002``) without ``eval``, and
:func:`label` writes it back.

Accepted names come from the registries: :func:`mitsuba_algebraic.bases.names`,
:func:`mitsuba_algebraic.intersect.segments.names` and the option types registered here (:func:`register`);
:func:`root_finders`, :func:`basis_choices` and :func:`segment_choices` list them.
"""
import dataclasses
import math
import numbers
import re
from typing import ClassVar, Optional

import drjit as dr

from .. import bases as basis_module
from .. import settings
from . import isolate, march, segments

__all__ = ["DEFAULT_ROOT_FINDER", "Direct", "Isolate", "March", "Method", "PARAMETERS", "SPEC_KEYS", "basis_choices",
           "label", "method_from", "option_types", "parse", "register", "root_finders", "segment_choices",
           "unregister"]

#: The flat keywords of :func:`method_from` (and the shape's method parameters).
PARAMETERS = ("basis", "segments", "segment_length", "max_segments", "step", "root_finder")

#: Keys of the one-string form (``KEY=VALUE``), see :func:`parse`.
SPEC_KEYS = ("step", "segment_length", "max_segments", "root_finder")

#: ``root_finder`` when the flat form names neither it nor a march parameter (``basis``, ``step``).
DEFAULT_ROOT_FINDER = "isolate"

_MARCH_KEYS = ("basis", "step")
_NUMBER = re.compile(r"^[+]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")
_INTEGER = re.compile(r"^\d+$")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def _check_positive_real(name, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"Method: {name} must be a positive finite number, got {type(value).__name__}")
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"Method: {name} must be a positive finite number, got {value!r}")
    return float(value)


def _check_count(name, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"Method: {name} must be an int >= 1, got {type(value).__name__}")
    if value < 1:
        raise ValueError(f"Method: {name} must be an int >= 1, got {value}")
    return int(value)


def _check_choice(name, value, accepted, owner=""):
    if not isinstance(value, str):
        raise TypeError(f"Method: {name} must be a str, one of {', '.join(accepted)}; got {type(value).__name__}")
    if value not in accepted:
        raise ValueError(f"Method: unknown {name} {value!r}{owner}; accepted: {', '.join(accepted)}")


def _check_segments(method):
    accepted = method.accepted_segments()
    if isinstance(method.segments, str) and method.segments not in accepted:
        owners = [c.describe for c in _TYPES if method.segments in c.accepted_segments()]
        if owners:
            raise ValueError(f"Method: segments={method.segments!r} does not apply to {method.describe} (accepted "
                             f"with it: {', '.join(accepted)}); it belongs to {' and '.join(owners)}")
    _check_choice("segments", method.segments, accepted, f" for {method.describe}")


class Method:
    """Base of the option types (frozen dataclasses; see the module docstring).

    A subclass sets the class attributes ``root_finder`` (its name) and ``describe`` (how errors
    name it), implements :meth:`accepted_bases` (the ``basis`` values it takes; :func:`method_from`
    picks the type by them, and without a ``basis`` the first registered type of the root finder)
    and either ``segment_root`` (a static
    ``segment_root(basis, coeffs, ds, active, g_start) -> (s, found)`` run by
    :func:`mitsuba_algebraic.intersect.intersect` on each fitted segment; the type then has the
    fields ``basis``, ``segments``, ``segment_length``, ``max_segments``, ``step``) or
    :meth:`ray_root` (one call per ray on the clipped extent).
    """

    root_finder: ClassVar[str]
    describe: ClassVar[str]
    segment_root: ClassVar[object] = None

    @classmethod
    def accepted_bases(cls) -> tuple[str, ...]:
        """``basis`` values of this type."""
        raise NotImplementedError

    @classmethod
    def accepted_segments(cls) -> tuple[str, ...]:
        """``segments`` values of this type (empty if it has no ``segments``)."""
        return ()

    def ray_root(self, surface, o, d, t_near, t_far, active):
        """First root ``(t, hit)`` in ``[t_near, t_far]`` (ray finders only)."""
        raise NotImplementedError

    @classmethod
    def parameter_names(cls) -> tuple[str, ...]:
        """The flat keywords this type takes (``root_finder``, ``basis`` and its fields)."""
        return ("root_finder", "basis") + tuple(f.name for f in dataclasses.fields(cls))

    def parameters(self) -> dict:
        """The flat keywords that rebuild this method with :func:`method_from`."""
        return {"root_finder": self.root_finder, "basis": self.basis, **dataclasses.asdict(self)}


def _march_segment(fit_basis, coeffs, ds, active, g_start):
    return march.march_first_root(lambda s: fit_basis.evaluate(coeffs, s), 0.0, 1.0, ds, active, g_start)


@dataclasses.dataclass(frozen=True)
class March(Method):
    """The paper's method: fit f along the ray per segment, march the fit with a fixed step.

    Parameters
    ----------
    basis : str
        A fitted basis, one of :func:`mitsuba_algebraic.bases.names`.
    segments : str
        One of :func:`mitsuba_algebraic.intersect.segments.names` (``single``, ``uniform``).
    segment_length : float
        Object-space length of a ``uniform`` segment (> 0).
    max_segments : int
        Most ``uniform`` segments per ray (>= 1); longer extents stretch the segments.
    step : float
        March step, object-space length (> 0); the paper's 0.005.
    """

    root_finder: ClassVar[str] = "march"
    describe: ClassVar[str] = "root_finder='march' with a fitted basis"
    segment_root: ClassVar[object] = staticmethod(_march_segment)
    basis: str = "chebyshev"
    segments: str = "uniform"
    segment_length: float = settings.DEFAULT_SEGMENT_LENGTH
    max_segments: int = settings.DEFAULT_MAX_SEGMENTS
    step: float = settings.DEFAULT_STEP

    @classmethod
    def accepted_bases(cls):
        return basis_module.names()

    @classmethod
    def accepted_segments(cls):
        return segments.names()

    def __post_init__(self):
        _check_choice("basis", self.basis, self.accepted_bases(), f" for {self.describe}")
        _check_segments(self)
        # Canonical Python types (numpy scalars are accepted), so equal methods compare equal.
        object.__setattr__(self, "segment_length", _check_positive_real("segment_length", self.segment_length))
        object.__setattr__(self, "max_segments", _check_count("max_segments", self.max_segments))
        object.__setattr__(self, "step", _check_positive_real("step", self.step))


@dataclasses.dataclass(frozen=True)
class Direct(Method):
    """The paper's reference: march f itself along the whole clipped extent (no fit, no segments).

    Parameters
    ----------
    step : float
        March step, object-space length (> 0).
    """

    root_finder: ClassVar[str] = "march"
    describe: ClassVar[str] = "basis='direct'"
    basis: ClassVar[str] = "direct"
    step: float = settings.DEFAULT_STEP

    @classmethod
    def accepted_bases(cls):
        return ("direct",)

    def __post_init__(self):
        object.__setattr__(self, "step", _check_positive_real("step", self.step))

    def ray_root(self, surface, o, d, t_near, t_far, active):
        return march.march_first_root(surface.along_ray(o, d), t_near, t_far, self.step / dr.norm(d), active)


@dataclasses.dataclass(frozen=True)
class Isolate(Method):
    """Certified first-root isolation (:mod:`mitsuba_algebraic.intersect.isolate`); the default method.

    Parameters
    ----------
    segments : str
        ``adaptive`` (one fit, refit only where the certificate fails) or a fixed scheme of
        :func:`mitsuba_algebraic.intersect.segments.names` (``single``, ``uniform``: no refits).
    segment_length, max_segments : float, int
        As for :class:`March`, read by ``uniform``; refused with ``adaptive``.
    """

    root_finder: ClassVar[str] = "isolate"
    describe: ClassVar[str] = "root_finder='isolate'"
    # A ray finder, not a per-segment one: the certificate needs the samples' error bounds, and
    # ``adaptive`` refits on sub-segments it chooses itself. It fits the Bernstein form itself
    # (converting another basis' fit would cost the same O(N^2) and add that fit's rounding to
    # the bound), hence basis="bernstein" only.
    basis: ClassVar[str] = "bernstein"
    segments: str = "adaptive"
    segment_length: float = settings.DEFAULT_SEGMENT_LENGTH
    max_segments: int = settings.DEFAULT_MAX_SEGMENTS

    @classmethod
    def accepted_bases(cls):
        return ("bernstein",)

    @classmethod
    def accepted_segments(cls):
        return ("adaptive",) + segments.names()

    def __post_init__(self):
        _check_segments(self)
        object.__setattr__(self, "segment_length", _check_positive_real("segment_length", self.segment_length))
        object.__setattr__(self, "max_segments", _check_count("max_segments", self.max_segments))
        if self.segments == "adaptive":
            for key, default in (("segment_length", settings.DEFAULT_SEGMENT_LENGTH),
                                 ("max_segments", settings.DEFAULT_MAX_SEGMENTS)):
                if getattr(self, key) != default:
                    raise ValueError(f"Method: {key} does not apply to segments='adaptive' (it chooses its own "
                                     "segments); it is read by segments='uniform'")

    def ray_root(self, surface, o, d, t_near, t_far, active):
        return isolate.first_hit(surface, o, d, t_near, t_far, active, self.segments, self)


_TYPES = [March, Direct, Isolate]


def register(cls: type) -> type:
    """Register an option type (a frozen dataclass subclass of :class:`Method`, see its docstring).

    A type registered later wins over earlier ones with the same ``root_finder`` and basis.
    """
    if not (isinstance(cls, type) and issubclass(cls, Method) and dataclasses.is_dataclass(cls)):
        raise TypeError("methods.register(): expected a dataclass subclass of methods.Method")
    if not isinstance(getattr(cls, "root_finder", None), str):
        raise TypeError("methods.register(): the option type needs a str class attribute root_finder")
    if (cls.segment_root is None) == (cls.ray_root is Method.ray_root):
        raise TypeError("methods.register(): the option type needs exactly one of segment_root and ray_root")
    _TYPES.append(cls)
    return cls


def unregister(cls: type) -> None:
    """Remove an option type added with :func:`register`."""
    _TYPES.remove(cls)


def option_types(root_finder: Optional[str] = None) -> tuple[type, ...]:
    """The registered option types (of one ``root_finder``, if given), in registration order."""
    return tuple(c for c in _TYPES if root_finder is None or c.root_finder == root_finder)


def root_finders() -> tuple[str, ...]:
    """Names of the registered root finders."""
    return tuple(dict.fromkeys(c.root_finder for c in _TYPES))


def basis_choices(root_finder: Optional[str] = None) -> tuple[str, ...]:
    """``basis`` values accepted (with ``root_finder``, if given)."""
    return tuple(dict.fromkeys(b for c in option_types(root_finder) for b in c.accepted_bases()))


def segment_choices(root_finder: Optional[str] = None) -> tuple[str, ...]:
    """``segments`` values accepted (with ``root_finder``, if given)."""
    return tuple(dict.fromkeys(s for c in option_types(root_finder) for s in c.accepted_segments()))


def _own(cls):
    return cls.parameter_names()[2:]


def method_from(**kwargs) -> Method:
    """An option type from the flat keywords (see the module docstring).

    Raises
    ------
    ValueError
        Unknown keyword or choice, a keyword that does not belong to the chosen root finder
        (the message names the keyword and the root finders it belongs to), or a bad number.
    TypeError
        Wrong type (e.g. a string for ``step``).
    """
    unknown = [k for k in kwargs if k not in PARAMETERS]
    if unknown:
        raise ValueError(f"Method: unknown parameter(s) {', '.join(map(repr, unknown))}; "
                         f"accepted: {', '.join(PARAMETERS)}")
    finder = kwargs.pop("root_finder", None)
    if finder is None:
        finder = "march" if any(k in kwargs for k in _MARCH_KEYS) else DEFAULT_ROOT_FINDER
    _check_choice("root_finder", finder, root_finders())
    candidates = option_types(finder)
    name = kwargs.pop("basis", None)
    if name is None:
        cls = candidates[0]
    else:
        _check_choice("basis", name, basis_choices())
        matching = [c for c in candidates if name in c.accepted_bases()]
        if not matching:
            raise ValueError(f"Method: basis={name!r} does not apply to root_finder={finder!r} (accepted with it: "
                             f"{', '.join(basis_choices(finder))})")
        cls = matching[-1]
        if "basis" in _own(cls):
            kwargs["basis"] = name
    for key in kwargs:
        if key not in _own(cls):
            owners = [c.describe for c in _TYPES if key in _own(c)]
            raise ValueError(f"Method: parameter {key!r} does not apply to {cls.describe}; it belongs to "
                             f"{' and '.join(dict.fromkeys(owners))}")
    if kwargs.get("segments", getattr(cls, "segments", None)) == "adaptive":
        for key in ("segment_length", "max_segments"):
            if key in kwargs:
                raise ValueError(f"Method: parameter {key!r} does not apply to segments='adaptive' (it chooses its "
                                 "own segments); it is read by segments='uniform'")
    return cls(**kwargs)


# ---------------------------------------------------------------------- one-string form
def _spec_value(spec, key, text):
    if key in ("step", "segment_length"):
        if not _NUMBER.match(text):
            raise ValueError(f"method spec {spec!r}: {key} must be a positive decimal number, got {text!r}")
        return float(text)
    if key == "max_segments":
        if not _INTEGER.match(text):
            raise ValueError(f"method spec {spec!r}: max_segments must be a positive integer, got {text!r}")
        return int(text)
    if not _NAME.match(text):
        raise ValueError(f"method spec {spec!r}: {key} must be a name, got {text!r}")
    return text


def parse(spec: str) -> Method:
    """Parse ``HEAD[/SEGMENTS][/KEY=VALUE...]`` into an option type (see the module docstring).

    ``HEAD`` is a basis (:func:`basis_choices`) or a root finder (:func:`root_finders`);
    ``KEY`` one of ``step``, ``segment_length``, ``max_segments``, ``root_finder``. Nothing is
    evaluated: numbers must be plain decimals.

    Raises
    ------
    ValueError
        Malformed spec, unknown or repeated key, bad number, or a choice :func:`method_from`
        refuses; the message names the spec, the field and the accepted values.
    """
    heads = tuple(dict.fromkeys(basis_choices() + root_finders()))
    if not isinstance(spec, str):
        raise ValueError(f"method spec must be a string like 'isolate' or 'chebyshev/uniform', "
                         f"got {type(spec).__name__}")
    parts = [p.strip() for p in spec.strip().split("/")]
    keys = SPEC_KEYS
    if not parts[0] or "=" in parts[0]:
        raise ValueError(f"method spec {spec!r}: the first field must be a basis or a root finder "
                         f"({', '.join(heads)}), got {parts[0]!r}")
    head = parts[0]
    args = {"basis": head} if head in basis_choices() or head not in root_finders() else {"root_finder": head}
    for index, part in enumerate(parts[1:], 1):
        if not part:
            raise ValueError(f"method spec {spec!r}: empty field (doubled or trailing '/')")
        key, sep, value = (p.strip() for p in part.partition("="))
        if not sep:
            if index != 1:
                raise ValueError(f"method spec {spec!r}: {part!r} must be KEY=VALUE with KEY one of "
                                 f"{', '.join(keys)} (the segments scheme comes right after the first field)")
            args["segments"] = part
            continue
        if key not in keys:
            raise ValueError(f"method spec {spec!r}: unknown key {key!r}; accepted keys: {', '.join(keys)}")
        if key in args:
            raise ValueError(f"method spec {spec!r}: {key} given twice")
        args[key] = _spec_value(spec, key, value)
    try:
        return method_from(**args)
    except (TypeError, ValueError) as error:
        raise ValueError(f"method spec {spec!r}: {str(error).removeprefix('Method: ')}") from error


def label(method: Method) -> str:
    """Canonical spec of ``method``: ``parse(label(m)) == m``; fields at their defaults are left out
    (besides the segments scheme)."""
    values = method.parameters()
    default = type(method)()
    if isinstance(method, Isolate):
        parts = ["isolate", method.segments]
    elif "segments" in values:
        parts = [method.basis, method.segments]
        if method.root_finder != March.root_finder:
            parts.append(f"root_finder={method.root_finder}")
    else:
        parts = [method.basis]
    for key in ("step", "segment_length", "max_segments"):
        if key in values and values[key] != getattr(default, key):
            value = values[key]
            parts.append(f"{key}={value:g}" if isinstance(value, float) else f"{key}={value}")
    return "/".join(parts)
