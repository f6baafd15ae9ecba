"""The one registry of wingopt's caches, which :func:`wingopt.clear_caches` empties.

wingopt keeps what is expensive to rebuild and does not change the result:
built IPOPT problems, CasADi KKT functions, the band structure of Newton
solves, sampled joint stiffness and a few constant tables.  Every such cache is
declared here:

- :func:`cached` -- :func:`functools.lru_cache` for a module-level function,
  registered;
- :func:`cache_dict` -- a registered ``dict`` for caches keyed by hand.

:func:`clear` empties every registered cache, and every ``functools`` cache
found at module level in a loaded ``wingopt`` module (so a cache declared with
plain :func:`functools.lru_cache` is not missed).  No cache holds a result of a
previous solve: what a solve returns depends on its arguments only.

Examples
--------
>>> from wingopt import caches
>>> @caches.cached(maxsize=4)
... def square(n):
...     return n * n
>>> square(3)
9
>>> square.cache_info().currsize
1
>>> caches.clear()
>>> square.cache_info().currsize
0
"""

from __future__ import annotations

import functools
import sys
import threading
import types
from collections.abc import Callable

from ._lazy import LazyModule

__all__ = ["cached", "cache_dict", "clear", "registered"]

_LOCK = threading.Lock()
_REGISTRY: list = []  # functools-wrapped functions and dicts


def cached(maxsize: int = 128) -> Callable:
    """:func:`functools.lru_cache` (``maxsize`` entries) whose cache :func:`clear` empties.

    Examples
    --------
    >>> from wingopt import caches
    >>> @caches.cached(maxsize=2)
    ... def cube(n):
    ...     return n ** 3
    >>> cube(2), cube(2), cube.cache_info().hits
    (8, 8, 1)
    >>> cube in caches.registered()
    True
    """
    if isinstance(maxsize, bool) or not isinstance(maxsize, int) or maxsize < 1:
        raise ValueError(f"maxsize must be a positive integer, got {maxsize!r}")

    def wrap(fn):
        out = functools.lru_cache(maxsize=maxsize)(fn)
        with _LOCK:
            _REGISTRY.append(out)
        return out

    return wrap


def cache_dict() -> dict:
    """A new ``dict`` for a hand-keyed cache, registered so that :func:`clear` empties it.

    Examples
    --------
    >>> from wingopt import caches
    >>> table = caches.cache_dict()
    >>> table[("grid", 11)] = [0.0, 0.1]
    >>> caches.clear()
    >>> table
    {}
    """
    out: dict = {}
    with _LOCK:
        _REGISTRY.append(out)
    return out


def _module_caches() -> list:
    """``functools`` caches at module level in the loaded ``wingopt`` modules.

    A module named at module level (``interpolate = LazyModule("scipy.interpolate")``, or a plain
    module) is passed over: reading an attribute of a :class:`~wingopt._lazy.LazyModule` imports
    the module, and a module is not a cache.
    """
    found = []
    for name, mod in list(sys.modules.items()):
        if mod is None or not (name == "wingopt" or name.startswith("wingopt.")):
            continue
        for obj in list(vars(mod).values()):
            if isinstance(obj, (LazyModule, types.ModuleType)):
                continue
            if callable(getattr(obj, "cache_clear", None)) and callable(
                getattr(obj, "cache_info", None)
            ):
                found.append(obj)
    return found


def registered() -> list:
    """Every cache :func:`clear` empties: registered ones, then module-level ``functools`` caches.

    Examples
    --------
    >>> from wingopt import caches
    >>> all(isinstance(c, dict) or hasattr(c, "cache_clear") for c in caches.registered())
    True
    >>> any(isinstance(c, dict) for c in caches.registered())      # the hand-keyed ones
    True
    """
    with _LOCK:
        out = list(_REGISTRY)
    seen = {id(c) for c in out}
    return out + [c for c in _module_caches() if id(c) not in seen]


def clear() -> None:
    """Empty every cache in :func:`registered`.

    :func:`wingopt.clear_caches` calls it.  A result never depends on what a cache holds, so
    clearing costs time only.

    Examples
    --------
    >>> import wingopt
    >>> from wingopt import caches
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.05)), 40)
    >>> caches.clear()
    >>> sum(len(c) if isinstance(c, dict) else c.cache_info().currsize for c in caches.registered())
    0
    >>> again = wingopt.solve(wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.05)), 40)
    >>> bool(abs(again.chord - shape.chord) < 1e-12)
    True
    """
    for c in registered():
        if isinstance(c, dict):
            c.clear()
        else:
            c.cache_clear()
