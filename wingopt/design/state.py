"""The designer's state: one immutable snapshot of everything the page edits.

A :class:`DesignState` holds the stiffness (draggable control points, a named
profile family with its parameters, or a profile loaded from a scene file),
the loads, the end conditions and the resolution written to exported files.
It builds the :class:`~wingopt.Scene` the solver sees and writes the scene as
TOML (read back by :func:`wingopt.io.load_scene` and ``wingopt solve``) and
kappa as CSV.  No web framework is imported here: the page, the tests and the
command line share this module.

Units are nondimensional (L = 1): kappa means kappa / (F L^2) at F = 1.
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass, field, replace

import numpy as np

from wingopt.model import profiles
from wingopt.model.scene import Scene
from wingopt.model.stiffness import Stiffness

__all__ = [
    "DesignState",
    "KappaError",
    "PARAM_RANGES",
    "profile_parameters",
    "stiffness_table",
    "parse_kappa_text",
    "read_kappa_csv",
    "KAPPA_MIN",
    "KAPPA_MAX",
    "INTERPOLATION",
]

#: Bounds a dragged or typed control point is kept in (log scale, always > 0).
KAPPA_MIN, KAPPA_MAX = 1e-4, 1e2
#: Most control points the page edits (a longer sampled kappa is kept exactly as a loaded one).
MAX_POINTS = 41
#: Interpolation between control points: monotone cubic, never below the smaller neighbour.
INTERPOLATION = "pchip"
#: Slider ranges (start, end, default) of the named profiles' parameters.
PARAM_RANGES = {"c": (0.2, 5.0, 1.0), "shift": (0.4, 0.95, 0.8), "smoothness": (0.0, 0.1, 0.0)}


class KappaError(ValueError):
    """A stiffness the designer refuses (non-positive, non-finite, malformed).

    Examples
    --------
    >>> from wingopt.design import KappaError, parse_kappa_text
    >>> try:
    ...     parse_kappa_text("0.1, -1")
    ... except KappaError as exc:
    ...     print(exc)
    kappa must be > 0 (a bending stiffness); point 2 is -1
    >>> issubclass(KappaError, ValueError)
    True
    """


def profile_parameters(name: str) -> dict:
    """Numeric keyword parameters of the named profile ``name``: ``{param: (start, end, default)}``."""
    factory = profiles.NAMED[name]
    out = {}
    for p in inspect.signature(factory).parameters.values():
        if p.kind is not p.KEYWORD_OR_POSITIONAL and p.kind is not p.KEYWORD_ONLY:
            continue
        if p.name in PARAM_RANGES:
            out[p.name] = PARAM_RANGES[p.name]
        elif isinstance(p.default, (int, float)) and not isinstance(p.default, bool):
            d = float(p.default)
            out[p.name] = (0.0, 2 * d, d) if d > 0 else (0.0, 1.0, d)
    return out


def _checked_kappa(values) -> np.ndarray:
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.size < 2:
        raise KappaError(f"kappa needs at least 2 control points, got {v.size}")
    if not np.all(np.isfinite(v)):
        raise KappaError("kappa must be finite (no NaN or inf)")
    if np.any(v <= 0):
        i = int(np.argmin(v))
        raise KappaError(f"kappa must be > 0 (a bending stiffness); point {i + 1} is {v[i]:g}")
    return v


def parse_kappa_text(text: str, n: int | None = None) -> np.ndarray:
    """Control-point values typed as ``"0.1, 0.05 0.08"``; refuses non-positive entries.

    Raises :class:`KappaError` naming the first bad entry; with ``n``, also when the count
    is not ``n``.

    Examples
    --------
    >>> from wingopt.design import parse_kappa_text
    >>> parse_kappa_text("0.1, 0.05 0.08").tolist()
    [0.1, 0.05, 0.08]
    >>> parse_kappa_text("0.1, abc")
    Traceback (most recent call last):
    ...
    wingopt.design.state.KappaError: entry 2 ('abc') is not a number
    """
    parts = [q for q in str(text).replace(";", ",").replace(",", " ").split() if q]
    vals = []
    for i, q in enumerate(parts):
        try:
            vals.append(float(q))
        except ValueError:
            raise KappaError(f"entry {i + 1} ({q!r}) is not a number") from None
    if n is not None and len(vals) != n:
        raise KappaError(f"give {n} values (one per control point), got {len(vals)}")
    return _checked_kappa(vals)


def read_kappa_csv(path) -> tuple[np.ndarray, np.ndarray]:
    """Read a kappa CSV written by :meth:`DesignState.kappa_csv` (columns ``s, kappa``)."""
    rows = []
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            parts = [q.strip() for q in line.split(",")]
            try:
                rows.append((float(parts[0]), float(parts[1])))
            except (ValueError, IndexError):
                if rows:
                    raise ValueError(f"{path}: unreadable row {line!r}") from None
    if len(rows) < 2:
        raise ValueError(f"{path}: a kappa CSV needs at least 2 rows of s, kappa")
    a = np.asarray(rows)
    return a[:, 0], _checked_kappa(a[:, 1])


def is_kappa_csv(path) -> bool:
    """True when the CSV's header names a ``kappa`` column (else it is an outline)."""
    with open(path, encoding="utf-8", errors="replace") as fh:
        for line in fh:
            line = line.strip()
            if line and not line.startswith("#"):
                return "kappa" in line.lower()
    return False


@dataclass(frozen=True)
class DesignState:
    """Everything the page edits, as one immutable snapshot.

    Attributes
    ----------
    mode : {"points", "profile", "scene"}
        Which stiffness is live: the control points, the named profile
        ``profile`` with ``params``, or ``loaded`` (a stiffness from a scene file).
    s, kappa : tuple of float
        Control points (s in [0, 1], first 0 and last 1; kappa > 0), joined by a
        monotone cubic (``pchip``) in kappa.
    profile : str
        Key of :data:`wingopt.profiles.NAMED`.
    params : tuple of (name, value)
        The profile family's parameters.
    scale : float
        Overall stiffness factor on the profile (profile and scene modes).
    control : {"force", "chord"}
        Load control (F given) or displacement control (chord given).
    force, chord, pressure : float
    start, end : {"pinned", "clamped"}
    start_angle_deg, end_angle_deg : float
        Clamping angles (used only for a clamped end).
    segments : int
        Resolution written to exported scene files (``[solve] segments``).

    Examples
    --------
    >>> from wingopt.design import DesignState
    >>> st = DesignState().with_points([0, 0.5, 1], [0.1, 0.05, 0.1]).replace(force=1.5)
    >>> st.mode, st.kappa, st.scene().force
    ('points', (0.1, 0.05, 0.1), 1.5)
    >>> print(st.kappa_csv())
    # kappa / (F L^2) along the margin; wingopt design reads it back
    s,kappa
    0.0,0.1
    0.5,0.05
    1.0,0.1
    <BLANKLINE>
    """

    mode: str = "points"
    s: tuple = tuple(np.linspace(0.0, 1.0, 11).tolist())
    kappa: tuple = tuple(profiles.fig2c_nonuniform()(np.linspace(0.0, 1.0, 11)).tolist())
    profile: str = "fig2c_nonuniform"
    params: tuple = ()
    scale: float = 1.0
    control: str = "force"
    force: float = 1.0
    chord: float = 0.3
    pressure: float = 0.0
    start: str = "pinned"
    end: str = "pinned"
    start_angle_deg: float = 100.0
    end_angle_deg: float = -100.0
    segments: int = 400
    name: str = "designed wing"
    loaded: Stiffness | None = field(default=None, compare=False, repr=False)

    # ------------------------------------------------------------------ edits
    def replace(self, **changes) -> DesignState:
        """A new state with ``changes`` applied and checked (raises KappaError / ValueError)."""
        new = replace(self, **changes)
        new.check()
        return new

    def check(self) -> None:
        """Raise :class:`KappaError` or ValueError for a state the solver must not see."""
        if self.mode not in ("points", "profile", "scene"):
            raise ValueError(f"mode must be points, profile or scene, got {self.mode!r}")
        s = np.asarray(self.s, dtype=float)
        _checked_kappa(self.kappa)
        if (
            s.shape != (len(self.kappa),)
            or abs(s[0]) > 1e-12
            or abs(s[-1] - 1) > 1e-12
            or np.any(np.diff(s) <= 0)
        ):
            raise KappaError("control points must run strictly increasing from s = 0 to s = 1")
        if self.mode == "profile" and self.profile not in profiles.NAMED:
            raise ValueError(f"unknown profile {self.profile!r}")
        if self.mode == "scene" and self.loaded is None:
            raise ValueError("mode 'scene' needs a loaded stiffness")
        if not (self.scale > 0 and math.isfinite(self.scale)):
            raise KappaError(f"scale must be > 0, got {self.scale}")
        if not self.force > 0:
            raise ValueError(f"F must be > 0, got {self.force}")
        if self.control == "chord" and not abs(self.chord) < 1:
            raise ValueError(f"the chord must satisfy |d| < L = 1, got {self.chord}")
        if self.control not in ("force", "chord"):
            raise ValueError(f"control must be force or chord, got {self.control!r}")
        for end in (self.start, self.end):
            if end not in ("pinned", "clamped"):
                raise ValueError(f"an end must be pinned or clamped, got {end!r}")

    def with_points(self, s, kappa) -> DesignState:
        """Control points from a drag or a table: s clamped into [0, 1] with fixed ends and
        sorted, kappa kept in [KAPPA_MIN, KAPPA_MAX]; refuses non-positive kappa."""
        k = _checked_kappa(kappa)
        s = np.asarray(s, dtype=float)
        if s.shape != k.shape or not np.all(np.isfinite(s)):
            raise KappaError("control points need one finite s per kappa")
        order = np.argsort(s, kind="stable")
        s, k = s[order], k[order]
        s = np.clip(s, 0.0, 1.0)
        s[0], s[-1] = 0.0, 1.0
        gap = 1e-3
        for i in range(1, len(s) - 1):  # keep points strictly increasing
            s[i] = min(max(s[i], s[i - 1] + gap), 1.0 - gap * (len(s) - 1 - i))
        k = np.clip(k, KAPPA_MIN, KAPPA_MAX)
        return self.replace(mode="points", s=tuple(s.tolist()), kappa=tuple(k.tolist()))

    def resampled(self, n: int) -> DesignState:
        """Control points: ``n`` equally spaced samples of the current kappa (mode unchanged)."""
        s = np.linspace(0.0, 1.0, int(n))
        k = np.clip(self.stiffness()(s), KAPPA_MIN, KAPPA_MAX)
        return self.replace(s=tuple(s.tolist()), kappa=tuple(k.tolist()))

    # ------------------------------------------------------------------ model
    def stiffness(self) -> Stiffness:
        """The live kappa(s) on [0, 1]."""
        if self.mode == "points":
            return Stiffness.from_samples(
                np.asarray(self.s), np.asarray(self.kappa), kind=INTERPOLATION, name=self.name
            )
        if self.mode == "profile":
            k = profiles.named(self.profile, **dict(self.params))
        else:
            k = self.loaded
        return k if self.scale == 1.0 else k.scaled(self.scale)

    def scene(self) -> Scene:
        """The :class:`~wingopt.Scene` of this state (raises ValueError for a bad one)."""
        self.check()
        kw = {}
        for end in ("start", "end"):
            cond = getattr(self, end)
            kw[end] = cond
            kw[f"{end}_angle"] = (
                math.radians(getattr(self, f"{end}_angle_deg")) if cond == "clamped" else None
            )
        return Scene(
            stiffness=self.stiffness(),
            force=float(self.force),
            chord=float(self.chord) if self.control == "chord" else None,
            pressure=float(self.pressure),
            **kw,
        )

    @classmethod
    def from_scene(
        cls, scene: Scene, settings: dict | None = None, n_points: int = 11
    ) -> DesignState:
        """A state holding ``scene`` (nondimensional, L = 1): sampled kappa becomes control points."""
        if scene.stiffness.length != 1.0:  # the designer works with L = 1
            scene = scene.nondimensional().unit_scene()
            k0 = scene.stiffness
            scene = scene.replace(stiffness=Stiffness.from_function(k0.function, name=k0.name))
        k = scene.stiffness
        desc = k.description or {}
        settings = settings or {}
        base = dict(
            force=float(scene.force),
            pressure=float(scene.pressure),
            control="chord" if scene.chord is not None else "force",
            chord=float(scene.chord) if scene.chord is not None else 0.3,
            start=scene.start,
            end=scene.end,
            name=settings.get("name", cls.name),
            segments=int(settings.get("segments", 400)),
        )
        for end in ("start", "end"):
            a = getattr(scene, f"{end}_angle")
            if a is not None:
                base[f"{end}_angle_deg"] = math.degrees(a)
        if (
            desc.get("kind") == "samples"
            and desc.get("interpolation") == INTERPOLATION
            and "factor" not in desc
            and len(desc["s"]) <= MAX_POINTS
        ):
            s = np.asarray(desc["s"], float) / k.length
            return cls(mode="points", s=tuple(s.tolist()), kappa=tuple(desc["values"]), **base)
        state = cls(mode="scene", loaded=k, **base)
        return state.resampled(n_points)

    # ------------------------------------------------------------------ export
    def to_toml(self) -> str:
        """The scene as a TOML scene file (:func:`wingopt.io.load_scene` reads it back exactly)."""
        table = stiffness_table(self.stiffness(), self.profile if self.mode == "profile" else None)
        lines = [
            "# Written by wingopt design.  Solve it with:  wingopt solve FILE.toml",
            f"name = {_toml(self.name)}",
            "",
            "[stiffness]",
        ]
        lines += [f"{key} = {_toml(value)}" for key, value in table.items()]
        lines += ["", "[loads]"]
        if self.control == "chord":
            lines.append(f"chord = {_toml(float(self.chord))}")
        else:
            lines.append(f"force = {_toml(float(self.force))}")
        lines.append(f"pressure = {_toml(float(self.pressure))}")
        lines += ["", "[boundary]", f"start = {_toml(self.start)}", f"end = {_toml(self.end)}"]
        for end in ("start", "end"):
            if getattr(self, end) == "clamped":
                lines.append(f"{end}_angle_deg = {_toml(float(getattr(self, f'{end}_angle_deg')))}")
        lines += ["", "[solve]", f"segments = {int(self.segments)}", ""]
        return "\n".join(lines)

    def kappa_csv(self, n: int | None = None) -> str:
        """kappa as CSV (``s,kappa``): the control points, or ``n`` (default 201) samples."""
        if self.mode == "points" and n is None:
            s, k = np.asarray(self.s), np.asarray(self.kappa)
        else:
            s = np.linspace(0.0, 1.0, n or 201)
            k = self.stiffness()(s)
        rows = ["# kappa / (F L^2) along the margin; wingopt design reads it back", "s,kappa"]
        rows += [f"{a!r},{b!r}" for a, b in zip(s.tolist(), k.tolist())]
        return "\n".join(rows) + "\n"


def stiffness_table(k: Stiffness, profile_key: str | None = None, samples: int = 401) -> dict:
    """The ``[stiffness]`` table of a scene file for ``k``.

    Exact for constant, Gaussian-bump, domain, sampled and named profiles (with an
    overall ``scale``); any other callable is written as ``samples`` of ``pchip``
    interpolation on ``samples`` points.
    """
    desc = dict(k.description or {})
    factor = float(desc.get("factor", 1.0))
    kind = desc.get("kind")
    if kind == "constant":
        out = {"kind": "constant", "value": float(desc["value"]) * factor}
        return out
    if kind == "gaussian_bumps":
        return {
            "kind": "gaussian_bumps",
            "base": float(desc["base"]),
            "bumps": [[float(v) for v in b] for b in desc["bumps"]],
            "scale": float(desc.get("scale", 1.0)) * factor,
        }
    if kind == "domains":
        out = {
            "kind": "domains",
            "values": [float(v) for v in desc["values"]],
            "boundaries": [float(b) for b in desc["boundaries"]],
            "smoothness": float(desc.get("smoothness", 0.02)),
        }
    elif kind == "samples" and k.length == 1.0:
        out = {
            "kind": "samples",
            "s": [float(v) for v in desc["s"]],
            "values": [float(v) for v in desc["values"]],
            "interpolation": desc.get("interpolation", "linear"),
        }
    elif kind == "profile" and (profile_key or _profile_key(desc.get("name"))):
        out = {"kind": "profile", "name": profile_key or _profile_key(desc.get("name"))}
    else:
        s = np.linspace(0.0, k.length, samples)
        return {
            "kind": "samples",
            "s": (s / k.length).tolist(),
            "values": k(s).tolist(),
            "interpolation": "pchip",
        }
    if factor != 1.0:
        out["scale"] = factor
    return out


def _profile_key(display_name):
    for key, factory in profiles.NAMED.items():
        try:
            if factory().name == display_name:
                return key
        except TypeError:  # pragma: no cover - every named profile has defaults
            continue
    return None


def _toml(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"cannot write {v!r} to a scene file")
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")
