"""Result layer: the equilibrium margin as a scipy-style object.

A :class:`Shape` carries node arrays in the user's units, the loads, IPOPT's
report, stability, the branch label and residual checks.  A failed solve is
still a Shape (``success=False``, ``message`` holds IPOPT's status), so it can
be inspected.
"""

from __future__ import annotations

import csv
import io
import json
import math
import warnings
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from .. import _json
from .._lazy import LazyModule
from .status import CONVERGED, SolverStatus, Status, succeeded

__all__ = [
    "Shape",
    "ShapeInternals",
    "SweepStart",
    "self_intersects",
    "segments_cross",
    "hausdorff",
    "SCALAR_PAIRS",
]

#: Loaded on first use (``import wingopt`` does not need it).
interpolate = LazyModule("scipy.interpolate")

_ARRAYS = ("s", "x", "y", "phi", "kappa")
_SCALARS = (
    "force",
    "pressure",
    "chord",
    "reaction",
    "area",
    "bending_energy",
    "action",
    "success",
    "status",
    "solver_status",
    "message",
    "nit",
    "wall_time",
    "stable",
    "unstable_directions",
    "stability_eigenvalue",
    "branch",
    "self_intersecting",
    "segments",
    "scheme",
    "length",
    "control",
    "error_estimate",
)


@dataclass(frozen=True)
class SweepStart:
    """Where a sweep step started: the scene and level angles of the Shape it was solved from.

    A tolerance solve from a converged Shape records its start here (in the Shape's
    private ``_internals``), so the next step of the sweep can predict its start by
    the secant through the last two steps (see
    :func:`wingopt.forward.lean.secant_prediction`).  The history travels with the
    result: a solve depends on its arguments only.

    Attributes
    ----------
    scene : Scene
        The start's scene.
    level_angles : dict
        Resolution N -> segment angles, shape (N,), of the start's levels.

    Examples
    --------
    >>> import wingopt
    >>> from wingopt.forward.lean import sweep_start_of
    >>> scene = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.05), force=1.0, pressure=0.5,
    ...                       end="clamped", end_angle=-1.0)
    >>> first = wingopt.solve(scene, tolerance=1e-2)
    >>> start = sweep_start_of(first)      # what a step solved from ``first`` records
    >>> start.scene is first.scene, len(start.level_angles)      # N, 2N, 4N and 8N
    (True, 4)
    """

    scene: object
    level_angles: dict


@dataclass(frozen=True, eq=False)
class ShapeInternals:
    """What a solve keeps with its :class:`Shape` for the solves that start from it.

    Not part of the result: a Shape's fields are what a solve found, its
    ``_internals`` what the next warm start, sweep step or refinement reads.  Only
    :func:`wingopt.forward.assemble.build_shape` makes one; the solver's modules change
    it with :func:`dataclasses.replace`.  Shapes compare and print without it.

    Attributes
    ----------
    scene : Scene or None
        The scene solved (public as :attr:`Shape.scene`).
    raw : RawSolution or None
        The nondimensional solution of the finest level, as the solver returned it.
    level_angles : dict or None
        Richardson and tolerance solves: resolution N -> segment angles (N,) of each level.
    sweep_start : SweepStart or None
        A tolerance solve started from a converged Shape: that start (for the next step's secant).

    Examples
    --------
    >>> import wingopt
    >>> scene = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.05), force=1.0, pressure=0.5,
    ...                       end="clamped", end_angle=-1.0)
    >>> first = wingopt.solve(scene, tolerance=1e-2)
    >>> step = wingopt.solve(scene.replace(pressure=0.55), tolerance=1e-2, initial=first)
    >>> first._internals.sweep_start is None, step._internals.sweep_start.scene is first.scene
    (True, True)
    >>> sorted(step._internals.sweep_start.level_angles) == sorted(first._internals.level_angles)
    True
    """

    scene: object = None
    raw: object = None
    level_angles: dict | None = None
    sweep_start: SweepStart | None = None


_NO_INTERNALS = ShapeInternals()

#: Public names of Shape that moved into its :class:`ShapeInternals` (read with a
#: DeprecationWarning; the names go in the next release).
MOVED_TO_INTERNALS = ("raw", "level_angles", "sweep_start")


def _internal(name: str):
    def read(self):
        warnings.warn(
            f"Shape.{name} is internal to the solver and goes in the next release "
            f"(a Shape's fields and Shape.scene are its public result)",
            DeprecationWarning,
            stacklevel=2,
        )
        return getattr(self._internals, name)

    read.__name__ = name
    read.__doc__ = f"Deprecated: the solver's {name} (read with a DeprecationWarning)."
    return property(read)


@dataclass(frozen=True)
class Shape:
    """An equilibrium margin.

    Attributes
    ----------
    s, x, y, phi, kappa : ndarray, shape (segments + 1,)
        Arc length, node positions, tangent angle (radians) and stiffness at the
        nodes, in the scene's units.  r(0) = (0, 0); the chord runs along +x.
    segment_angle : ndarray, shape (segments,)
        The discrete unknowns: tangent angle of each straight segment.
    force, pressure, chord : float
        Pinching force F, pressure p and end-to-end distance x(L).
    reaction : float
        Vertical end reaction lam (0 for pinned-pinned).
    area : float
        Blade area A between margin and chord (positive above the chord).
    bending_energy, action : float
        E_bend and the minimised action (E_bend + F x(L) - p A under load
        control, E_bend - p A under displacement control).
    success : bool
        The result is what was asked for: the discrete equations were solved (IPOPT or
        Newton converged, and for accuracy-driven solves the error estimate meets the
        target) and, for :func:`wingopt.solve` under load control, the result is a stable
        wing.  Its ``NO_STABLE_WING`` and ``NO_WING`` results are converged equilibria
        with ``success=False`` (:attr:`converged` is True).  A function of ``status``
        (:func:`wingopt.results.succeeded`): a Shape whose two disagree cannot be made.
    status : Status
        The outcome, for code to branch on (:class:`~wingopt.results.Status`):
        ``SUCCESS``, ``NO_STABLE_WING`` or ``NO_WING`` for a load-control branch
        search, ``NOT_CONVERGED``, ``TOLERANCE_NOT_MET``, ``LEVELS_DISAGREE``.
    solver_status : SolverStatus
        The solver's own report (:class:`~wingopt.results.status.SolverStatus`: IPOPT's
        return status, ``NEWTON_KKT_CONVERGED`` or ``DISCRETE_SHOOTING_ROOT``, ...); a str
        that prints as the solver's name for it.
    message : str
        What was found, for a person.
    nit, wall_time : int, float
        Solver iterations (IPOPT's, or Newton's on the finest level) and seconds.
    converged : bool
        (Property.)  The result is an equilibrium of the discrete equations to the
        accuracy asked for: ``success``, or a load-control branch search's
        ``NO_STABLE_WING`` / ``NO_WING`` result -- a solved saddle or straight rod that
        is not the stable wing :func:`wingopt.solve` was asked for.  A failed solve,
        or a tolerance that was not met, is not converged.  ``success`` answers "is
        this what I asked for?", ``converged`` "is this an equilibrium?" (a sweep or a
        warm start may continue from it).
    stable : bool or None
        The reduced Hessian is positive definite (a local minimum of the action
        under the scene's control); None if not assessed.
    unstable_directions : int
        Number of negative reduced-Hessian eigenvalues (-1: not assessed).
    branch : str
        ``"wing"`` (above the chord: one side of it, blade area A > 0, not crossing
        itself), ``"straight"``, ``"inverted"`` (the rod folded back over its hinge:
        straight, or bent by veins with its tangent pointing backwards throughout),
        ``"below"`` (one side of the chord but A <= 0: the margin traced below the
        chord, the mirror side, where the pressure acts with the opposite sign),
        ``"looped"`` (crosses itself, or its ends meet), ``"buckled"`` (crosses the chord) or
        ``"wound"`` (turns more than 2 pi).  Only a ``"wing"`` is a wing
        (:func:`wingopt.forward.classify.branch_label` is the one rule).
    self_intersecting : bool
        The margin crosses itself.
    residuals : dict
        ``first_integral``, ``end_position``, ``torque``: nondimensional maxima.
    segments, scheme, length, control : int, str, float, str
        Resolution N, discretisation (``"midpoint"`` or ``"richardson"``), rod length L
        and ``"load"`` or ``"displacement"``.
    error_estimate : float
        Estimated max node distance to the exact margin (NaN if not estimated): relative
        to L for a ``tolerance`` solve, in the scene's length unit for ``scheme="richardson"``.
    scene : Scene or None
        (Property.)  The scene solved, in its own units (None for a Shape read from a file).

    What the solver keeps for the solves that start from a Shape (the finest level's raw
    solution, the angles of every level, a sweep step's start) is in its private
    ``_internals`` (a ``wingopt.results.shape.ShapeInternals``), not in its fields:
    ``raw``, ``level_angles`` and ``sweep_start`` still read, with a DeprecationWarning,
    until the next release.

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.05), force=1.0), 100)
    >>> shape.x.shape, shape.success
    ((101,), True)
    >>> bool(np.isclose(shape.x[-1], shape.chord) and abs(shape.y[-1]) < 1e-12)   # r(L) = (d, 0)
    True

    Below the buckling load the search finds only the straight rod: an equilibrium
    (``converged``), but not a wing (``success`` False).

    >>> rod = wingopt.solve(wingopt.Scene(stiffness=wingopt.Stiffness.constant(1.0), force=1.0), 50)
    >>> rod.status.name, rod.success, rod.converged
    ('NO_WING', False, True)
    """

    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    phi: np.ndarray
    kappa: np.ndarray
    segment_angle: np.ndarray
    force: float
    pressure: float
    chord: float
    reaction: float
    area: float
    bending_energy: float
    action: float
    success: bool
    status: Status
    solver_status: SolverStatus
    message: str
    nit: int
    wall_time: float
    stable: bool | None
    unstable_directions: int
    stability_eigenvalue: float
    branch: str
    self_intersecting: bool
    residuals: dict
    segments: int
    scheme: str = "midpoint"
    length: float = 1.0
    control: str = "load"
    error_estimate: float = float("nan")
    _internals: ShapeInternals = field(default=_NO_INTERNALS, repr=False, compare=False)

    def __post_init__(self):
        if not isinstance(self.status, Status):
            raise TypeError(f"status must be a wingopt.Status, got {type(self.status).__name__}")
        if bool(self.success) != succeeded(self.status):
            raise ValueError(
                f"success={self.success!r} disagrees with status {self.status.name} "
                f"(success is a function of status: wingopt.results.status.SUCCEEDS)"
            )

    # ------------------------------------------------------------------ views
    def __repr__(self) -> str:
        flag = "" if self.success else f" FAILED: {self.status.name}"
        st = {True: "stable", False: "unstable", None: "stability n/a"}[self.stable]
        return (
            f"Shape({self.branch}, {st}{flag}, N={self.segments}, F={self.force:.6g}, "
            f"chord={self.chord:.6g}, area={self.area:.6g}, phi(0)={np.degrees(self.phi[0]):.3f} deg)"
        )

    @property
    def scene(self):
        """The scene solved, in its own units (None for a Shape read from a file)."""
        return self._internals.scene

    raw = _internal("raw")
    level_angles = _internal("level_angles")
    sweep_start = _internal("sweep_start")

    @property
    def converged(self) -> bool:
        """An equilibrium of the discrete equations to the accuracy asked for: ``success``, or a
        load-control branch search's ``NO_STABLE_WING`` / ``NO_WING`` equilibrium (a solved saddle
        or straight rod, returned with ``success=False`` because it is not the stable wing asked for)."""
        return self.status in CONVERGED

    @property
    def points(self) -> np.ndarray:
        """Node positions, shape (segments + 1, 2)."""
        return np.column_stack([self.x, self.y])

    @property
    def max_height(self) -> float:
        """max y over the nodes."""
        return float(np.max(self.y))

    def sample(self, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, y, phi) at arc length(s) ``s`` (cubic interpolation through the nodes)."""
        s = np.asarray(s, dtype=float)
        if np.any(s < -1e-12 * self.length) or np.any(s > self.length * (1 + 1e-12)):
            raise ValueError(f"s must lie in [0, {self.length}]")
        out = []
        for arr in (self.x, self.y, self.phi):
            out.append(interpolate.CubicSpline(self.s, arr)(s))
        return tuple(out)

    # ------------------------------------------------------------------ I/O
    def metadata(self) -> dict:
        meta = {}
        for name in _SCALARS:
            v = getattr(self, name)
            meta[name] = (
                v.name if isinstance(v, Status) else (v.item() if isinstance(v, np.generic) else v)
            )
        meta["residuals"] = {k: float(v) for k, v in self.residuals.items()}
        if self.scene is not None:
            meta["scene"] = self.scene.describe()
        return meta

    def save(self, path, metadata: bool = True) -> Path:
        """Write ``.npz``, or a plain ``.csv`` (header ``s,x,y,phi,kappa``, one row per node).

        A CSV's metadata (:meth:`metadata`, strict JSON: NaN as null) goes to the ``.json`` of
        the same stem beside it, unless ``metadata=False`` (a caller that writes its own JSON
        with a ``"shapes"`` list whose entries name their ``"file"``, as ``wingopt solve`` does).
        Returns the path of the CSV or NPZ.
        """
        path = Path(path)
        meta = self.metadata()
        if path.suffix == ".npz":
            np.savez(
                path,
                s=self.s,
                x=self.x,
                y=self.y,
                phi=self.phi,
                kappa=self.kappa,
                segment_angle=self.segment_angle,
                metadata=_json.dumps(meta, indent=None),
            )
        elif path.suffix == ".csv":
            buf = io.StringIO()
            w = csv.writer(buf, lineterminator="\n")
            w.writerow(_ARRAYS)
            for row in zip(*(getattr(self, a) for a in _ARRAYS)):
                w.writerow([repr(float(v)) for v in row])
            path.write_text(buf.getvalue())
            if metadata:
                _json.write(path.with_suffix(".json"), dict(meta, file=path.name))
        else:
            raise ValueError(f"path must end in .csv or .npz, got {path.name!r}")
        return path

    @classmethod
    def load(cls, path) -> Shape:
        """Read a file written by :meth:`save` (or a ``wingopt solve`` CSV with its JSON)."""
        path = Path(path)
        if path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as d:
                arrays = {k: d[k] for k in (*_ARRAYS, "segment_angle")}
                meta = json.loads(str(d["metadata"]))
        elif path.suffix == ".csv":
            lines = path.read_text().splitlines()
            if lines and lines[0].startswith("# "):  # files of older versions
                meta, lines = json.loads(lines[0][2:]), lines[1:]
            else:
                meta = _csv_metadata(path)
            if not lines or lines[0].split(",") != list(_ARRAYS):
                raise ValueError(
                    f"{path}: not a wingopt shape CSV (expected the header {','.join(_ARRAYS)})"
                )
            data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
            arrays = {a: data[:, i] for i, a in enumerate(_ARRAYS)}
            xs, ys = arrays["x"], arrays["y"]
            arrays["segment_angle"] = np.arctan2(np.diff(ys), np.diff(xs))
        else:
            raise ValueError(f"path must end in .csv or .npz, got {path.name!r}")
        meta.pop("scene", None)
        residuals = {k: _json.number(v) for k, v in meta.pop("residuals", {}).items()}
        kwargs = {f.name: meta[f.name] for f in fields(cls) if f.name in meta}
        for f in fields(cls):
            if f.name in kwargs and f.type == "float":
                kwargs[f.name] = _json.number(kwargs[f.name])
        kwargs["status"] = (
            Status[kwargs["status"]]
            if isinstance(kwargs.get("status"), str)
            else Status(kwargs.get("status", 0))
        )
        if "solver_status" in kwargs:
            kwargs["solver_status"] = SolverStatus.parse(kwargs["solver_status"])
        kwargs["success"] = succeeded(kwargs["status"])  # a function of status (older files agree)
        return cls(**arrays, residuals=residuals, **kwargs)


def _csv_metadata(path: Path) -> dict:
    """The metadata of a shape CSV: its own ``.json``, or the entry naming it in the ``"shapes"``
    list of the JSON of a series (``name_03.csv`` -> ``name.json``)."""
    stem = path.stem
    candidates = [path.with_suffix(".json")]
    if "_" in stem and stem.rsplit("_", 1)[1].isdigit():
        candidates.append(path.with_name(stem.rsplit("_", 1)[0] + ".json"))
    for cand in candidates:
        if not cand.is_file():
            continue
        meta = json.loads(cand.read_text())
        if "shapes" in meta:
            hits = [m for m in meta["shapes"] if m.get("file") == path.name]
            if hits:
                return hits[0]
        elif meta.get("file", path.name) == path.name and "status" in meta:
            return meta
    raise ValueError(
        f"{path}: no metadata JSON beside it (looked for {', '.join(c.name for c in candidates)})"
    )


def self_intersects(x: np.ndarray, y: np.ndarray, max_segments: int = 4000) -> bool:
    """True if the open polyline (x, y), shape (n,), crosses itself.

    Non-adjacent segment pairs are tested exactly; polylines longer than
    ``max_segments`` are first decimated (a crossing at coarser resolution).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 1.5 * np.pi, 40)
    >>> self_intersects(np.cos(t), np.sin(t))                              # three quarters of a circle
    False
    >>> self_intersects(np.array([0, 1, 1, 0.5, 0.5]), np.array([0, 0, 1, 1, -1]))   # a loop
    True
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.size < 4:
        return False
    # fast exact path: a polyline whose turning angles all have one sign and add up to at
    # most pi is a convex arc, which cannot cross itself
    ang = np.arctan2(np.diff(y), np.diff(x))
    turn = np.angle(np.exp(1j * np.diff(ang)))
    if (np.all(turn >= 0) or np.all(turn <= 0)) and abs(np.sum(turn)) <= np.pi:
        return False
    return segments_cross(x, y, max_segments)


def segments_cross(
    x: np.ndarray, y: np.ndarray, max_segments: int = 4000, *, scalar_pairs: int | None = None
) -> bool:
    """:func:`self_intersects` without its convex-arc shortcut: the exact test of every non-adjacent
    segment pair (for callers that already know the polyline turns by pi or more).

    Polylines of up to ``scalar_pairs`` segments (default :data:`SCALAR_PAIRS`) are tested in plain
    floats, longer ones by chunked numpy arrays: the same comparisons and formulas, so the same answer.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.size < 4:
        return False
    if x.size - 1 > max_segments:
        idx = np.unique(np.linspace(0, x.size - 1, max_segments + 1).round().astype(int))
        x, y = x[idx], y[idx]
    n = x.size - 1
    if n < 3:
        return False
    if n <= (SCALAR_PAIRS if scalar_pairs is None else scalar_pairs):
        return _segments_cross_scalar(x.tolist(), y.tolist())
    p = np.column_stack([x[:-1], y[:-1]])
    q = np.column_stack([x[1:], y[1:]])
    lo, hi = np.minimum(p, q), np.maximum(p, q)
    d = q - p
    chunk = max(1, 2_000_000 // n)
    for i0 in range(0, n, chunk):
        i = np.arange(i0, min(n, i0 + chunk))[:, None]
        j = np.arange(n)[None, :]
        mask = j > i + 1
        box = (
            (lo[i, 0] <= hi[j, 0])
            & (lo[j, 0] <= hi[i, 0])
            & (lo[i, 1] <= hi[j, 1])
            & (lo[j, 1] <= hi[i, 1])
        )
        cand = np.argwhere(mask & box)
        if cand.size == 0:
            continue
        a, b = cand[:, 0] + i0, cand[:, 1]

        # shared end point of the whole curve (closed loops touching) is not a crossing
        def orient(o, u, v):
            return (u[:, 0] - o[:, 0]) * (v[:, 1] - o[:, 1]) - (u[:, 1] - o[:, 1]) * (
                v[:, 0] - o[:, 0]
            )

        o1, o2 = orient(p[a], q[a], p[b]), orient(p[a], q[a], q[b])
        o3, o4 = orient(p[b], q[b], p[a]), orient(p[b], q[b], q[a])
        scale = np.hypot(d[a, 0], d[a, 1]) * np.hypot(d[b, 0], d[b, 1])
        eps = 1e-12 * scale
        hit = (o1 * o2 < -(eps**2)) & (o3 * o4 < -(eps**2))
        if np.any(hit):
            return True
    return False


#: up to this many segments the pairs are tested in plain floats: as fast as the arrays at 48
#: segments, and several times faster as a process's first pair test (no first numpy calls)
SCALAR_PAIRS = 48


def _segments_cross_scalar(X: list, Y: list) -> bool:
    """The chunked pair test of :func:`segments_cross` in plain floats (the same comparisons and formulas).

    The bounding box of every segment is taken once; a pair's box test compares them.
    """
    n = len(X) - 1
    X0, X1, Y0, Y1 = X[:-1], X[1:], Y[:-1], Y[1:]
    LOX, HIX = list(map(min, X0, X1)), list(map(max, X0, X1))
    LOY, HIY = list(map(min, Y0, Y1)), list(map(max, Y0, Y1))
    for i in range(n - 2):
        lox, hix, loy, hiy = LOX[i], HIX[i], LOY[i], HIY[i]
        ax, ay, bx, by = X[i], Y[i], X[i + 1], Y[i + 1]
        dxi, dyi = bx - ax, by - ay
        for j in range(i + 2, n):
            if not (lox <= HIX[j] and LOX[j] <= hix and loy <= HIY[j] and LOY[j] <= hiy):
                continue
            cx, cy, ex, ey = X[j], Y[j], X[j + 1], Y[j + 1]
            o1 = dxi * (cy - ay) - dyi * (cx - ax)
            o2 = dxi * (ey - ay) - dyi * (ex - ax)
            dxj, dyj = ex - cx, ey - cy
            o3 = dxj * (ay - cy) - dyj * (ax - cx)
            o4 = dxj * (by - cy) - dyj * (bx - cx)
            eps = 1e-12 * (math.hypot(dxi, dyi) * math.hypot(dxj, dyj))
            if o1 * o2 < -(eps**2) and o3 * o4 < -(eps**2):
                return True
    return False


def hausdorff(a, b, densify: int = 4000) -> float:
    """Symmetric Hausdorff distance between two polylines ``(K, 2)`` and ``(M, 2)``.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.results import hausdorff
    >>> line = np.c_[np.linspace(0, 1, 11), np.zeros(11)]
    >>> float(hausdorff(line, line + [0.0, 0.01]))
    0.01
    """

    def dense(p):
        p = np.asarray(p, dtype=float)
        t = np.r_[0, np.cumsum(np.hypot(*np.diff(p, axis=0).T))]
        tt = np.linspace(0, t[-1], max(densify, p.shape[0]))
        return np.column_stack([np.interp(tt, t, p[:, 0]), np.interp(tt, t, p[:, 1])])

    A, B = dense(a), dense(b)
    return float(max(cKDTree(B).query(A)[0].max(), cKDTree(A).query(B)[0].max()))
