"""Polynomial bases for the per-segment fits, and their registry.

One module per basis (:mod:`.monomial`, :mod:`.bernstein`, :mod:`.lagrange`, :mod:`.chebyshev`): pure
functions plus a :class:`Basis` subclass (:mod:`.base`). :func:`get` returns an instance by name,
:func:`names` lists the registered bases, :func:`register` adds one.
"""
import functools

from .base import Basis
from .bernstein import Bernstein
from .chebyshev import Chebyshev
from .lagrange import Lagrange
from .monomial import Monomial

__all__ = ["Basis", "Bernstein", "Chebyshev", "Lagrange", "Monomial", "get", "names", "register", "unregister"]

_REGISTRY = {}


def register(cls: type) -> type:
    """Make a :class:`Basis` subclass available by its ``name`` (to :func:`get`, :func:`names` and
    the ``basis`` parameter of ``methods.March``); returns ``cls``, so it also works as a decorator."""
    if not (isinstance(cls, type) and issubclass(cls, Basis) and isinstance(cls.name, str)):
        raise TypeError("bases.register(): expected a subclass of bases.Basis with a str class attribute name")
    _REGISTRY[cls.name] = cls
    _instance.cache_clear()
    return cls


def unregister(cls: type) -> None:
    """Remove a basis added with :func:`register`."""
    if _REGISTRY.get(cls.name) is cls:
        del _REGISTRY[cls.name]
    _instance.cache_clear()


def names() -> tuple[str, ...]:
    """Names of the registered fitted bases (``monomial``, ``bernstein``, ``lagrange``, ``chebyshev``)."""
    return tuple(_REGISTRY)

def get(name: str, degree: int) -> Basis:
    """A :class:`Basis` instance by name.

    Parameters
    ----------
    name : str
        One of :func:`names`: ``monomial``, ``bernstein``, ``lagrange``, ``chebyshev``.
    degree : int
        Polynomial degree, ``1..settings.MAX_DEGREE``.

    Raises
    ------
    ValueError
        Unknown ``name`` (the message lists the accepted names) or degree out of range.
    """
    if not isinstance(name, str):
        raise TypeError(f"bases.get(): name must be a str, got {type(name).__name__}")
    if name not in _REGISTRY:
        raise ValueError(f"bases.get(): unknown basis {name!r}; accepted: {', '.join(names())}")
    return _instance(name, degree)


@functools.cache
def _instance(name, degree):
    return _REGISTRY[name](degree)


for _cls in (Monomial, Bernstein, Lagrange, Chebyshev):
    register(_cls)
del _cls
