"""Strict JSON for the files other tools read (``JSON.parse``, jq, ``json.loads``).

JSON has no NaN or infinity: :func:`jsonable` writes a NaN as ``null`` and an infinity as the
string ``"Infinity"`` or ``"-Infinity"`` (an unbounded interval end means something, a missing
number does not); numpy scalars and arrays become Python numbers and lists, enums their name,
anything else its ``str``.  :func:`dumps` and :func:`write` then serialise with
``allow_nan=False``, so a non-finite number that slipped through fails here, not in a reader.
:func:`number` reads such a value back as a float.
"""

from __future__ import annotations

import enum
import json
import math
from pathlib import Path

import numpy as np

__all__ = ["jsonable", "dumps", "write", "number"]

INFINITY = "Infinity"


def jsonable(obj):
    """``obj`` with every value JSON can hold strictly (see the module docstring)."""
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        if math.isnan(v):
            return None
        if math.isinf(v):
            return INFINITY if v > 0 else "-" + INFINITY
        return v
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, enum.Enum):
        return obj.name
    if isinstance(obj, Path):
        return str(obj)
    return str(obj)


def dumps(obj, indent: int | None = 2) -> str:
    """Strict JSON text of ``obj`` (no ``NaN``/``Infinity`` tokens)."""
    return json.dumps(jsonable(obj), indent=indent, allow_nan=False)


def write(path, obj, indent: int | None = 2) -> Path:
    """Write ``obj`` as strict JSON to ``path``; returns the path."""
    path = Path(path)
    path.write_text(dumps(obj, indent=indent) + "\n", encoding="utf-8")
    return path


def number(value) -> float:
    """A float from a value :func:`jsonable` wrote: ``None`` is NaN, ``"Infinity"`` is inf."""
    if value is None:
        return math.nan
    if isinstance(value, str):
        return float(value)  # "Infinity", "-Infinity" (and "nan") parse as floats
    return float(value)
