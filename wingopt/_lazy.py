"""Modules loaded on first use: :class:`LazyModule`.

``import wingopt`` loads only what a solve needs; a module that only some functions use
(scipy.interpolate for a sampled stiffness, scipy.ndimage for smoothing a margin) is named at
module level as ``interpolate = LazyModule("scipy.interpolate")`` and imported the first time an
attribute is read (``interpolate.CubicSpline``).  After that it is Python's own cached module.
"""

from __future__ import annotations

import importlib

__all__ = ["LazyModule"]


class LazyModule:
    """A module imported on first attribute access.

    Examples
    --------
    >>> from wingopt._lazy import LazyModule
    >>> colorsys = LazyModule("colorsys")
    >>> colorsys
    <LazyModule 'colorsys'>
    >>> colorsys.rgb_to_hsv(1.0, 0.0, 0.0)
    (0.0, 1.0, 1.0)
    """

    __slots__ = ("_name",)

    def __init__(self, name: str):
        self._name = name

    def __getattr__(self, attr):
        return getattr(importlib.import_module(self._name), attr)

    def __repr__(self) -> str:
        return f"<LazyModule {self._name!r}>"
