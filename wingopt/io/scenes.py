"""Scene files: a margin problem declared in TOML, no Python needed.

A scene file has these tables (see ``problems/scenes/*.toml`` for examples)::

    name = "two-bump wing"            # optional label

    [stiffness]                       # required
    kind = "gaussian_bumps"           # constant | gaussian_bumps | domains | samples | profile
    base = 0.01                       # gaussian_bumps: base, bumps = [[a, c, w], ...], scale
    bumps = [[0.05, 0.2, 0.12], [0.05, 0.8, 0.12]]
    # constant: value;  domains: values, boundaries, smoothness;
    # samples: s, values, interpolation ("linear" | "spline");  profile: name (wingopt.profiles.NAMED)
    scale = 1.0                       # optional overall factor, any kind

    [loads]                           # required: force (load control) and/or chord
    force = 1.0                       # pinching force F (> 0)
    chord = 0.3                       # optional: displacement control, end-to-end distance
    pressure = 0.0                    # blade pressure p (> 0 outward, < 0 tension)

    [boundary]                        # optional, default pinned-pinned
    start = "pinned"                  # pinned | clamped
    end = "clamped"
    end_angle_deg = -110.0            # or end_angle (radians); required for a clamped end

    [[veins]]                         # optional, one table per vein (wingopt.Vein)
    s = 0.55                          # junction: arc length from the anterior hinge (0 < s < L)
    anchor = [0.4, 0.05]              # the vein's proximal end (x, y); hinge at the origin, chord along +x
    tension = 0.1                     # cable tension t >= 0 (force units)

    [model]                           # optional
    terms = ["bending", "pinching", "pressure"]   # "pressure" must be listed to use pressure != 0

    [solve]                           # optional
    segments = 400

    [series]                          # optional: solve a sweep instead of one scene
    parameter = "force"               # force | chord | pressure | stiffness_factor
    values = [0.6, 0.8, 1.0]          # or start, stop, num

Errors are :class:`ValueError` (or :class:`TypeError` for a wrong type) naming
the file and the key, e.g. ``scene.toml: [loads] force must be > 0``.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np

from wingopt.model import profiles
from wingopt.model.scene import Scene
from wingopt.model.stiffness import Stiffness
from wingopt.model.veins import Vein

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["load_scene", "parse_scene", "SCHEMA"]

log = logging.getLogger(__name__)

_NUM = (int, float)
_STIFFNESS_KEYS = {
    "constant": {"value": _NUM},
    "gaussian_bumps": {"base": _NUM, "bumps": list},
    "domains": {"values": list, "boundaries": list},
    "samples": {"s": list, "values": list},
    "profile": {"name": str},
}
_STIFFNESS_OPTIONAL = {
    "constant": {},
    "gaussian_bumps": {},
    "domains": {"smoothness": _NUM},
    "samples": {"interpolation": str},
    "profile": {},
}
SCHEMA = {
    "": {
        "name": str,
        "description": str,
        "stiffness": dict,
        "loads": dict,
        "boundary": dict,
        "model": dict,
        "solve": dict,
        "series": dict,
        "output": dict,
        "veins": list,
    },
    "loads": {"force": _NUM, "chord": _NUM, "pressure": _NUM},
    "boundary": {
        "start": str,
        "end": str,
        "start_angle": _NUM,
        "end_angle": _NUM,
        "start_angle_deg": _NUM,
        "end_angle_deg": _NUM,
    },
    "model": {"terms": list},
    "veins": {"s": _NUM, "anchor": list, "tension": _NUM},
    "solve": {"segments": int},
    "series": {"parameter": str, "values": list, "start": _NUM, "stop": _NUM, "num": int},
    "output": {"dir": str},
}
TERMS = ("bending", "pinching", "pressure")


def _err(where, msg):
    return ValueError(f"{where}: {msg}")


def _type_name(t):
    if t is _NUM:
        return "a number"
    return {str: "a string", list: "an array", dict: "a table", int: "an integer"}.get(t, str(t))


def _check_table(where, table_name, table, allowed, required=()):
    label = f"[{table_name}]" if table_name else "top level"
    for key, value in table.items():
        if key not in allowed:
            known = ", ".join(sorted(allowed))
            raise _err(where, f"unknown key {key!r} in {label} (known keys: {known})")
        expect = allowed[key]
        ok = isinstance(value, expect) and not (isinstance(value, bool) and expect in (_NUM, int))
        if not ok:
            raise TypeError(
                f"{where}: {label} {key} must be {_type_name(expect)}, "
                f"got {type(value).__name__} {value!r}"
            )
        if expect is _NUM and not math.isfinite(float(value)):
            raise _err(where, f"{label} {key} must be finite, got {value!r}")
    for key in required:
        if key not in table:
            raise _err(where, f"missing key {key!r} in {label}")


def _numbers(where, key, seq, *, positive=False):
    arr = []
    for v in seq:
        if isinstance(v, bool) or not isinstance(v, _NUM):
            raise TypeError(f"{where}: [stiffness] {key} must contain only numbers, got {v!r}")
        arr.append(float(v))
    arr = np.asarray(arr, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise _err(where, f"[stiffness] {key} must be finite")
    if positive and np.any(arr <= 0):
        raise _err(
            where, f"[stiffness] {key} must be > 0 (a bending stiffness), got {arr.tolist()}"
        )
    return arr


def _stiffness(where, table) -> Stiffness:
    if "kind" not in table:
        raise _err(
            where, f"missing key 'kind' in [stiffness] (one of {', '.join(_STIFFNESS_KEYS)})"
        )
    kind = table["kind"]
    if not isinstance(kind, str) or kind not in _STIFFNESS_KEYS:
        raise _err(
            where, f"[stiffness] kind must be one of {', '.join(_STIFFNESS_KEYS)}, got {kind!r}"
        )
    allowed = {
        "kind": str,
        "scale": _NUM,
        "name": str,
        **_STIFFNESS_KEYS[kind],
        **_STIFFNESS_OPTIONAL[kind],
    }
    _check_table(where, "stiffness", table, allowed, required=tuple(_STIFFNESS_KEYS[kind]))
    scale = float(table.get("scale", 1.0))
    if scale <= 0:
        raise _err(where, f"[stiffness] scale must be > 0, got {scale}")
    name = table.get("name")
    try:
        if kind == "constant":
            value = float(table["value"])
            if value <= 0:
                raise _err(
                    where, f"[stiffness] value must be > 0 (a bending stiffness), got {value}"
                )
            k = Stiffness.constant(value * scale, name=name or "uniform")
            scale = 1.0
        elif kind == "gaussian_bumps":
            base = float(table["base"])
            if base <= 0:
                raise _err(where, f"[stiffness] base must be > 0 (a bending stiffness), got {base}")
            bumps = table["bumps"]
            for b in bumps:
                if not isinstance(b, list) or len(b) != 3:
                    raise _err(
                        where,
                        f"[stiffness] bumps must be [amplitude, centre, width] triples, got {b!r}",
                    )
            rows = [_numbers(where, "bumps", b) for b in bumps]
            k = Stiffness.gaussian_bumps(
                base, [tuple(r) for r in rows], scale=scale, name=name or "bumps"
            )
            scale = 1.0
        elif kind == "domains":
            values = _numbers(where, "values", table["values"], positive=True)
            bounds = _numbers(where, "boundaries", table["boundaries"])
            k = Stiffness.domains(
                values,
                bounds,
                smoothness=float(table.get("smoothness", 0.02)),
                name=name or "domains",
            )
        elif kind == "samples":
            s = _numbers(where, "s", table["s"])
            values = _numbers(where, "values", table["values"], positive=True)
            k = Stiffness.from_samples(
                s, values, kind=table.get("interpolation", "linear"), name=name or "samples"
            )
        else:
            pname = table["name"]
            if pname not in profiles.NAMED:
                raise _err(
                    where,
                    f"[stiffness] name {pname!r} is not a named profile "
                    f"(known: {', '.join(sorted(profiles.NAMED))})",
                )
            k = profiles.named(pname)
    except (ValueError, TypeError) as exc:
        if str(exc).startswith(where):
            raise
        raise _err(where, f"[stiffness] ({kind}): {exc}") from None
    if scale != 1.0:
        k = k.scaled(scale)
    try:
        k.validated(np.linspace(0.0, k.length, 2001))
    except ValueError as exc:
        raise _err(where, f"[stiffness]: {exc} (a bending stiffness must be positive)") from None
    return k


def _loads(where, loads, length):
    """(force, chord, pressure) from the [loads] table."""
    if "force" not in loads and "chord" not in loads:
        raise _err(
            where,
            "missing load in [loads]: give force (load control) or chord (displacement control)",
        )
    force = float(loads.get("force", 1.0))
    if force <= 0:
        raise _err(where, f"[loads] force must be > 0 (a pinching force), got {force}")
    chord = loads.get("chord")
    if chord is not None and not abs(float(chord)) < length:
        raise _err(
            where, f"[loads] chord must satisfy |chord| < margin length {length}, got {chord}"
        )
    return force, None if chord is None else float(chord), float(loads.get("pressure", 0.0))


def _terms(where, model, pressure):
    """The energy terms of [model], checked against the loads."""
    terms = model.get("terms", ["bending", "pinching"] + (["pressure"] if pressure else []))
    for t in terms:
        if t not in TERMS:
            raise _err(where, f"[model] terms: unknown term {t!r} (known: {', '.join(TERMS)})")
    for t in ("bending", "pinching"):
        if t not in terms:
            raise _err(where, f"[model] terms must include {t!r} (the margin model needs it)")
    if pressure != 0.0 and "pressure" not in terms:
        raise _err(where, "[loads] pressure is non-zero but [model] terms does not list 'pressure'")
    return list(terms)


def _boundary(where, bc):
    """Scene keywords start, end, start_angle, end_angle from the [boundary] table."""
    kw = {}
    for end in ("start", "end"):
        cond = bc.get(end, "pinned")
        if cond not in ("pinned", "clamped"):
            raise _err(where, f"[boundary] {end} must be 'pinned' or 'clamped', got {cond!r}")
        kw[end] = cond
        rad, deg = bc.get(f"{end}_angle"), bc.get(f"{end}_angle_deg")
        if rad is not None and deg is not None:
            raise _err(where, f"[boundary] give {end}_angle or {end}_angle_deg, not both")
        angle = math.radians(deg) if deg is not None else (None if rad is None else float(rad))
        if cond == "clamped" and angle is None:
            raise _err(
                where, f"[boundary] {end} = 'clamped' needs {end}_angle_deg (or {end}_angle)"
            )
        if cond == "pinned" and angle is not None:
            raise _err(where, f"[boundary] {end}_angle given but {end} is 'pinned'")
        kw[f"{end}_angle"] = angle
    return kw


def _veins(where, tables) -> tuple:
    """The veins of the [[veins]] tables (each with s, anchor and tension)."""
    out = []
    for i, table in enumerate(tables):
        if not isinstance(table, dict):
            raise TypeError(
                f"{where}: [[veins]] must be tables (one [[veins]] per vein), got {table!r}"
            )
        label = f"veins {i + 1}"
        _check_table(where, label, table, SCHEMA["veins"], required=("s", "anchor", "tension"))
        anchor = table["anchor"]
        if len(anchor) != 2 or any(isinstance(v, bool) or not isinstance(v, _NUM) for v in anchor):
            raise _err(where, f"[{label}] anchor must be two numbers [x, y], got {anchor!r}")
        try:
            out.append(
                Vein(
                    s=float(table["s"]),
                    anchor=(float(anchor[0]), float(anchor[1])),
                    tension=float(table["tension"]),
                )
            )
        except (ValueError, TypeError) as exc:
            raise _err(where, f"[{label}] {exc}") from None
    return tuple(out)


def _series(where, st, terms, chord):
    """{"parameter", "values"} from the [series] table."""
    if "parameter" not in st:
        raise _err(where, "missing key 'parameter' in [series]")
    if st["parameter"] not in ("force", "chord", "pressure", "stiffness_factor"):
        raise _err(
            where,
            f"[series] parameter must be force, chord, pressure or stiffness_factor, "
            f"got {st['parameter']!r}",
        )
    if "values" in st:
        values = [float(v) for v in st["values"]]
    elif all(k in st for k in ("start", "stop", "num")):
        values = np.linspace(float(st["start"]), float(st["stop"]), int(st["num"])).tolist()
    else:
        raise _err(where, "[series] needs values = [...] or start, stop and num")
    if not values:
        raise _err(where, "[series] values must not be empty")
    if st["parameter"] == "pressure" and "pressure" not in terms:
        raise _err(where, "[series] parameter 'pressure' needs 'pressure' in [model] terms")
    if st["parameter"] == "force" and chord is not None:
        raise _err(where, "[series] parameter 'force' needs load control: remove [loads] chord")
    return {"parameter": st["parameter"], "values": values}


def parse_scene(data: dict, where: str = "<scene>") -> tuple[Scene, dict]:
    """Build a scene from an already-parsed TOML mapping.

    Parameters
    ----------
    data : dict
        The parsed file.
    where : str
        Name used in error messages (the file path).

    Returns
    -------
    (Scene, dict)
        The scene and the settings: ``name``, ``segments``, ``terms``,
        ``series`` (None or {"parameter", "values"}), ``output_dir``.

    Examples
    --------
    >>> from wingopt.io import parse_scene
    >>> scene, settings = parse_scene({"stiffness": {"kind": "constant", "value": 0.1},
    ...                                "loads": {"force": 2.0}, "solve": {"segments": 120}})
    >>> scene.force, settings["segments"], settings["series"]
    (2.0, 120, None)
    >>> parse_scene({"stiffness": {"kind": "constant", "value": 0.1}})
    Traceback (most recent call last):
    ...
    ValueError: <scene>: missing [loads] table (give force, or chord for displacement control)
    """
    if not isinstance(data, dict):
        raise TypeError(f"data must be a mapping, got {type(data).__name__}")
    _check_table(where, "", data, SCHEMA[""])
    if "stiffness" not in data:
        raise _err(where, "missing [stiffness] table")
    if "loads" not in data:
        raise _err(where, "missing [loads] table (give force, or chord for displacement control)")
    for t in ("loads", "boundary", "model", "solve", "series", "output"):
        _check_table(where, t, data.get(t, {}), SCHEMA[t])
    kappa = _stiffness(where, data["stiffness"])
    force, chord, pressure = _loads(where, data["loads"], kappa.length)
    terms = _terms(where, data.get("model", {}), pressure)
    kw = _boundary(where, data.get("boundary", {}))
    segments = data.get("solve", {}).get("segments", 400)
    if segments < 4:
        raise _err(where, f"[solve] segments must be >= 4, got {segments}")
    series = _series(where, data["series"], terms, chord) if "series" in data else None
    veins = _veins(where, data.get("veins", []))
    try:
        scene = Scene(
            stiffness=kappa, force=force, chord=chord, pressure=pressure, veins=veins, **kw
        )
    except (ValueError, TypeError) as exc:
        raise _err(where, str(exc)) from None
    settings = {
        "name": data.get("name", Path(where).stem),
        "description": data.get("description", ""),
        "segments": int(segments),
        "terms": terms,
        "series": series,
        "output_dir": data.get("output", {}).get("dir"),
    }
    return scene, settings


def load_scene(path) -> tuple[Scene, dict]:
    """Read a TOML scene file.

    Parameters
    ----------
    path : str or Path
        The ``.toml`` file.

    Returns
    -------
    (Scene, dict)
        The scene and its settings (see :func:`parse_scene`).

    Raises
    ------
    ValueError
        Unreadable TOML, unknown key, missing table or load, bad value; the
        message names the file and the key.
    TypeError
        A value of the wrong type (the message names file and key).

    Examples
    --------
    >>> import os, tempfile
    >>> from wingopt.io import load_scene
    >>> path = os.path.join(tempfile.mkdtemp(), "veined.toml")
    >>> with open(path, "w") as fh:
    ...     _ = fh.write('''
    ... [stiffness]
    ... kind = "constant"
    ... value = 0.05
    ... [loads]
    ... force = 1.0
    ... [[veins]]
    ... s = 0.5
    ... anchor = [0.2, 0.0]
    ... tension = 0.1
    ... ''')
    >>> scene, settings = load_scene(path)
    >>> scene.force, len(scene.veins), scene.veins[0].tension
    (1.0, 1, 0.1)
    """
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{p}: scene file not found")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{p}: not valid TOML: {exc}") from None
    return parse_scene(data, str(p))
