"""Input checks shared by the public entry points (errors name the argument)."""

from __future__ import annotations

import math
import numbers

import numpy as np

__all__ = ["real"]


def real(name: str, value, *, positive: bool = False, allow_none: bool = False):
    """``value`` as a finite float, or raise naming ``name``.

    Parameters
    ----------
    name : str
        Argument name used in the error message.
    value : real number (or a 0-d/size-1 array)
    positive : bool
        Also require ``value > 0``.
    allow_none : bool
        Pass ``None`` through.

    Raises
    ------
    TypeError
        Not a real number (strings and booleans included).
    ValueError
        NaN, infinite, or (with ``positive``) not > 0.
    """
    if value is None and allow_none:
        return None
    if type(value) is float and math.isfinite(value) and not (positive and value <= 0):
        return value  # a finite float already (what float() of it returns)
    if isinstance(value, np.ndarray) and value.size == 1 and value.dtype.kind in "iuf":
        value = value.reshape(()).item()
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    out = float(value)
    if not math.isfinite(out) or (positive and out <= 0):
        raise ValueError(f"{name} must be finite{' and > 0' if positive else ''}, got {out!r}")
    return out
