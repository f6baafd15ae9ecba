"""Bifurcation diagrams: every branch reachable over a parameter range, with stability.

:func:`diagram` traces the discrete equilibria of a scene along one parameter
(``"force"``, ``"chord"``, ``"pressure"`` or ``"stiffness_factor"``) by
pseudo-arclength continuation on the KKT system of the project's own
midpoint discretisation (:mod:`wingopt.solvers.kkt`: the gradient of the same
Lagrangian IPOPT minimises, with exact sparse Jacobians), so it passes folds
and adapts its step.

Along every branch it watches two things:

- the parameter component of the tangent: a sign change is a **fold**, located
  by the Illinois (regula falsi) method on that component;
- the reduced-Hessian inertia (:mod:`wingopt.solvers.stability`, the number of
  unstable directions): a change that is not a fold is a **branch point**
  (bifurcation), located by bisection in arclength.

At each branch point the null vector of the bordered Jacobian orthogonal to
the known tangent gives the emanating branch, and both of its halves are traced
(the buckled branches leaving the straight rod; the symmetry-breaking pairs of
a symmetric kappa).  The starting solutions come from the exact
one-dimensional discrete shooting scan (:func:`wingopt.equilibria`) at both
ends of the range where it applies (pinned-pinned, p = 0, load control); for
other scenes (clamped ends, pressure, chord) the known solutions at the ends
(the trivial rods and the branch search of :func:`wingopt.equilibria`) are the
starts of a **deflated Newton** search (Farrell, Birkisson & Funke 2015) that
finds disconnected branches; each is then continued.

Mirror images y -> -y (a symmetry when p = 0 and the clamp angles are 0) are
not traced twice unless ``mirrors=True``.

This module holds the results and the driver; the continuation itself is
:mod:`wingopt.forward.tracer`, the drawing :mod:`wingopt.plotting.diagram`.
"""

from __future__ import annotations

import csv
import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm.std import tqdm

from wingopt import plotting  # its drawing module (and matplotlib) loads when a diagram is drawn
from wingopt.forward.assemble import arc_guess, check_segments
from wingopt.forward.branches import equilibria
from wingopt.forward.single import solve_midpoint
from wingopt.forward.tracer import ContinuationProblem, Tracer
from wingopt.model.scene import NondimensionalScene, Scene, as_scene, checked_nd
from wingopt.results.shape import Shape
from wingopt.results.status import Status

__all__ = [
    "diagram",
    "Diagram",
    "Branch",
    "SpecialPoint",
    "shape_measure",
    "PARAMETERS",
    "MEASURES",
    "SEGMENTS_ADVICE",
]

log = logging.getLogger(__name__)

PARAMETERS = ("force", "chord", "pressure", "stiffness_factor")
#: scalar measures for :meth:`Diagram.plot` and :meth:`Branch.measure`
MEASURES = ("phi0", "chord", "area", "action", "force", "max_height", "bending_energy")
#: Above this many segments a diagram costs far more than its curves need (the midpoint
#: shape error falls as 1/N^2: N = 100-400 already resolves a diagram's measures).
SEGMENTS_ADVICE = 1000


# ============================================================================ results
@dataclass(frozen=True)
class SpecialPoint:
    """A fold or a branch point on a traced branch.

    Attributes
    ----------
    kind : {"fold", "bifurcation"}
    value : float
        Parameter value (the scene's units).
    shape : Shape
        The equilibrium there (one zero reduced eigenvalue: its ``stable`` is
        that of the side it was located from).
    branch : int
        Index of the branch it was found on.
    index : int
        Position of the point in ``branches[branch].shapes``.
    unstable_directions : tuple of int
        Unstable directions just before and just after it along the branch.
    """

    kind: str
    value: float
    shape: Shape = field(repr=False)
    branch: int
    index: int
    unstable_directions: tuple

    def measure(self, name: str) -> float:
        """One of :data:`MEASURES` at the point (``"phi0"`` in degrees)."""
        return shape_measure(self.shape, name)


@dataclass(frozen=True)
class Branch:
    """One traced branch: the parameter and an equilibrium at each point.

    Attributes
    ----------
    values : ndarray, shape (n,)
        Parameter along the branch (the scene's units).
    shapes : tuple of Shape, length n
        The equilibria, each with its ``stable`` / ``unstable_directions``.
    origin : str
        Where it was started (``"start seed"``, ``"stop seed"``, ``"deflation"``,
        ``"bifurcation at F=..."``).
    end : str
        Why tracing stopped: ``"left the range"``, ``"closed loop"``,
        ``"joined branch k"``, ``"step limit"`` or ``"corrector failed"``.
    success : bool
        The tracing ended cleanly (not a corrector failure or the step limit).
    """

    values: np.ndarray
    shapes: tuple = field(repr=False)
    origin: str
    end: str
    success: bool

    def __len__(self):
        return len(self.shapes)

    @property
    def stable(self) -> np.ndarray:
        """Stability at each point (bool array; unassessed counts as unstable)."""
        return np.array([bool(sh.stable) for sh in self.shapes])

    @property
    def label(self) -> str:
        """The most common branch label of its shapes (``"wing"``, ``"straight"``, ...)."""
        names = [sh.branch for sh in self.shapes]
        return max(set(names), key=names.count) if names else ""

    def measure(self, name: str) -> np.ndarray:
        """A scalar per point: one of :data:`MEASURES` (``"phi0"`` in degrees, unwrapped along the
        branch: a branch through phi(0) = 180 degrees runs on to 181, not back to -179)."""
        if name == "phi0":
            return np.degrees(np.unwrap(np.array([float(sh.phi[0]) for sh in self.shapes])))
        return np.array([shape_measure(sh, name) for sh in self.shapes])

    def at(self, value: float) -> list:
        """Shapes where the branch crosses ``value`` (linear interpolation of the angles between the
        two neighbouring points: for plotting and comparisons at the resolution of the trace)."""
        out = []
        v = self.values
        for i in range(len(v) - 1):
            a, b = v[i] - value, v[i + 1] - value
            if a == 0 or a * b < 0:
                out.append(
                    self.shapes[i] if a == 0 else (self.shapes[i], self.shapes[i + 1], a / (a - b))
                )
        if len(v) and v[-1] == value:
            out.append(self.shapes[-1])
        return out


def shape_measure(sh: Shape, name: str) -> float:
    """One of :data:`MEASURES` of a Shape (``"phi0"`` in degrees)."""
    if name == "phi0":
        return float(np.degrees(sh.phi[0]))
    if name == "max_height":
        return float(np.max(sh.y))
    if name not in MEASURES:
        raise ValueError(f"measure must be one of {MEASURES}, got {name!r}")
    return float(getattr(sh, name))


@dataclass(frozen=True)
class Diagram:
    """A bifurcation diagram (the result of :func:`diagram`).

    Attributes
    ----------
    parameter : str
    range : (float, float)
    branches : tuple of Branch
    points : tuple of SpecialPoint
        Folds and branch points, in the order found.
    success, status, message : bool, Status, str
        ``SUCCESS`` when every branch was traced to an end of the range (or
        closed, or joined another); ``NOT_CONVERGED`` when one stopped early.
    nit : int
        Newton iterations (linear solves of the bordered KKT system) in total.
    wall_time : float
    segments : int
    scene : Scene
    stats : dict
        ``points`` (continuation points accepted), ``solves`` (Newton iterations),
        ``deflation_solutions`` and timings.

    Examples
    --------
    The uniform rod around its buckling load: the straight rod (stable below the
    bifurcation, unstable above), the wing growing out of it, and the inverted rod.

    >>> import numpy as np, wingopt
    >>> scene = wingopt.Scene(stiffness=wingopt.Stiffness.constant(1 / np.pi**2), force=1.0)
    >>> d = wingopt.diagram(scene, "force", (0.9, 1.1), segments=12)
    >>> d.status.name, sorted(b.label for b in d.branches), [p.kind for p in d.special("bifurcation")]
    ('SUCCESS', ['inverted', 'straight', 'wing'], ['bifurcation'])
    >>> [(sh.branch, sh.stable) for _, sh in d.solutions_at(1.05)]
    [('inverted', True), ('straight', False), ('wing', True)]
    """

    parameter: str
    range: tuple
    branches: tuple = field(repr=False)
    points: tuple = field(repr=False)
    success: bool
    status: Status
    message: str
    nit: int
    wall_time: float
    segments: int
    scene: Scene = field(repr=False, default=None)
    stats: dict = field(repr=False, default_factory=dict)
    _problem: object = field(repr=False, default=None, compare=False)

    def __repr__(self):
        kinds = [p.kind for p in self.points]
        return (
            f"Diagram({self.parameter} in [{self.range[0]:g}, {self.range[1]:g}], "
            f"{len(self.branches)} branches, {kinds.count('fold')} folds, "
            f"{kinds.count('bifurcation')} bifurcations, {self.status.name}, N={self.segments})"
        )

    def special(self, kind: str) -> list:
        """The special points of one kind, sorted by value."""
        return sorted((p for p in self.points if p.kind == kind), key=lambda p: p.value)

    def solutions_at(self, value: float, *, exclude=()) -> list:
        """Every crossing of ``value`` by a branch, solved there exactly: list of (branch index, Shape).

        Each crossing is interpolated between its two neighbouring points and
        polished by Newton's method on the same discrete equations at the fixed
        parameter, then classified by the reduced-Hessian inertia.
        """
        prob = self._problem
        out = []
        for k, br in enumerate(self.branches):
            if br.label in exclude:
                continue
            for hit in br.at(value):
                if isinstance(hit, Shape):
                    out.append((k, hit))
                    continue
                a, b, w = hit
                ua, ub = prob.state_of(a, br.values), prob.state_of(b, br.values)
                guess = (1 - w) * ua + w * ub
                guess[-1] = value
                u, ok, _ = prob.newton_fixed(guess, max_iterations=20)
                if ok:
                    out.append((k, prob.shape(u, prob.inertia(u))))
        return out

    # ------------------------------------------------------------------ output
    def to_csv(self, path) -> Path:
        """One row per traced point: branch, parameter, stability, measures, special-point kind.

        Plain numbers (``repr`` of Python floats), one column per name: the parameter's own
        column is not repeated among the measures (a force diagram has one ``force`` column).
        """
        path = Path(path)
        marks = {(p.branch, p.index): p.kind for p in self.points}
        measures = [
            m
            for m in ("phi0_deg", "chord", "area", "action", "force", "pressure", "max_height")
            if m != self.parameter
        ]

        def value(sh, m, phi0):
            if m == "phi0_deg":
                return phi0  # unwrapped along the branch (Branch.measure)
            if m == "max_height":
                return shape_measure(sh, "max_height")
            return getattr(sh, m)

        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(
                [
                    "branch",
                    "index",
                    self.parameter,
                    "stable",
                    "unstable_directions",
                    "label",
                    "point",
                    *measures,
                ]
            )
            for k, br in enumerate(self.branches):
                phi0 = br.measure("phi0")
                for i, (v, sh) in enumerate(zip(br.values, br.shapes)):
                    w.writerow(
                        [
                            k,
                            i,
                            repr(float(v)),
                            sh.stable,
                            int(sh.unstable_directions),
                            sh.branch,
                            marks.get((k, i), ""),
                            *(repr(float(value(sh, m, phi0[i]))) for m in measures),
                        ]
                    )
        return path

    def plot(self, measure: str = "phi0", ax=None, insets=None, path=None, exclude=(), title=None):
        """Plot ``measure`` against the parameter: stable solid, unstable dashed, special points marked.

        Parameters
        ----------
        measure : str
            One of :data:`MEASURES`.
        ax : matplotlib Axes, optional
        insets : sequence, optional
            Points whose shapes are drawn as small insets: indices into
            ``points``, or ``(branch, value)`` pairs (the nearest traced point).
        path : str or Path, optional
            Save the figure there (PNG).
        exclude : sequence of str
            Branch labels to leave out (e.g. ``("inverted",)``).

        Returns
        -------
        matplotlib Axes
        """
        shown = [
            (k, br)
            for k, br in enumerate(self.branches)
            if br.label not in exclude and len(br) >= 2
        ]
        points = {}
        for kind in ("fold", "bifurcation"):
            pts = [
                p
                for p in self.points
                if p.kind == kind and self.branches[p.branch].label not in exclude
            ]
            points[kind] = (
                [p.value for p in pts],  # on the branch's (unwrapped) curve
                [self.branches[p.branch].measure(measure)[p.index] for p in pts],
            )
        shapes = [self._inset_point(item) for item in insets or ()]
        return plotting.diagram.draw_diagram(
            [(k, br.label, br.values, br.measure(measure), br.stable) for k, br in shown],
            points,
            [(sh, v, shape_measure(sh, measure)) for sh, v in shapes],
            parameter=self.parameter,
            measure=measure,
            ax=ax,
            path=path,
            title=title,
            reverse=self.range[0] > self.range[1],
        )

    def _inset_point(self, item):
        """(Shape, parameter value) of an inset item: a point index, or (branch, value) for the nearest traced point."""
        if isinstance(item, (int, np.integer)):
            p = self.points[int(item)]
            return p.shape, p.value
        k, val = item
        br = self.branches[k]
        i = int(np.argmin(np.abs(br.values - val)))
        return br.shapes[i], float(br.values[i])


# ============================================================================ seeds
def _exact_scan_applies(nd: NondimensionalScene) -> bool:
    checked_nd("nd", nd)
    return nd.pinned_pinned and nd.pressure == 0 and nd.control == "load" and not nd.veins


def _known_solutions(prob: ContinuationProblem, mu: float, angles: int):
    """Segment angles of known equilibria at mu: the exact scan, else the branch search and trivial rods."""
    nd = prob.nd_at(mu)
    thetas = []
    n = prob.segments
    if nd.control == "load":
        sc = prob.scene_at(mu)
        if prob.parameter == "stiffness_factor":
            sc = prob.scene.replace(stiffness=prob.scene.stiffness.scaled(mu))
        try:
            found = equilibria(sc, n, angles=angles)
        except Exception as exc:  # pragma: no cover - report, do not stop the diagram
            log.warning("equilibria at %g failed: %s", mu, exc)
            found = []
        thetas += [np.asarray(sh.segment_angle, float) for sh in found]
    else:
        sh = solve_midpoint(prob.scene_at(mu), n)
        if sh.success:
            thetas.append(np.asarray(sh.segment_angle, float))
        thetas.append(arc_guess(nd, n))
    level = all(
        getattr(nd, e) == "pinned" or getattr(nd, e + "_angle") == 0 for e in ("start", "end")
    )
    if level and nd.pressure == 0 and not nd.veins and not prob.symmetric:
        # y -> -y is a symmetry at this end only (e.g. p = 0 in a pressure diagram): the mirror images
        # found by the scan's (0, pi) convention are distinct branches once p moves
        thetas += [-th for th in thetas if np.ptp(th) > 1e-9]
    if level and nd.control == "load":
        thetas.append(np.zeros(n))
        if nd.pinned_pinned:
            thetas.append(np.full(n, math.pi))
    return thetas


def _deflation(
    prob: ContinuationProblem,
    mu: float,
    known: list,
    max_solutions: int = 12,
    amplitude: float = 0.4,
):
    """Deflated Newton at fixed mu from perturbations of the known solutions; returns new states u."""
    n = prob.segments
    s = (np.arange(n) + 0.5) / n
    modes = [np.cos(math.pi * s), np.sin(math.pi * s), np.sin(2 * math.pi * s)]
    found_theta = [u[:n].copy() for u in known]
    new = []
    starts = [u[:n] + sg * amplitude * m for u in known for m in modes for sg in (1.0, -1.0)]
    while starts and len(new) < max_solutions:
        th0 = starts.pop(0)
        try:
            u0 = prob.state(th0, mu)
        except Exception:  # pragma: no cover - a degenerate start
            continue
        v, ok, _ = prob.newton_fixed(u0, max_iterations=40, deflate=found_theta)
        if not ok:
            continue
        v, ok, _ = prob.newton_fixed(v, max_iterations=10)
        th = v[:n]
        if not ok or any(np.sqrt(np.mean((th - f) ** 2)) < 1e-6 for f in found_theta):
            continue
        if prob.symmetric and any(np.sqrt(np.mean((th + f) ** 2)) < 1e-6 for f in found_theta):
            continue
        found_theta.append(th.copy())
        new.append(v)
        starts += [th + sg * amplitude * m for m in modes for sg in (1.0, -1.0)]
    return new


# ============================================================================ entry point
def diagram(
    scene: Scene,
    parameter: str,
    range_,
    segments: int = 100,
    *,
    ds: float = 0.02,
    ds_min: float = 1e-6,
    ds_max: float = 0.08,
    max_steps: int = 2000,
    mirrors: bool = False,
    deflation: bool | None = None,
    trivial: bool = True,
    angles: int = 360,
    ends=("start", "stop"),
    max_deflated: int = 8,
    progress: bool = False,
) -> Diagram:
    """The bifurcation diagram of ``scene`` in ``parameter`` over ``range_``.

    Parameters
    ----------
    scene : Scene
        The base scene; ``parameter`` overrides one field (a ``"chord"``
        diagram is under displacement control, F comes out).
    parameter : {"force", "chord", "pressure", "stiffness_factor"}
    range_ : (float, float)
        Start and stop values, in the scene's units (``stiffness_factor``
        multiplies kappa).
    segments : int
        Midpoint segments of the discretisation.
    ds, ds_min, ds_max : float
        Initial, smallest and largest arclength step.  The arclength metric is
        the RMS of the segment angles plus the parameter in units of the range.
    max_steps : int
        Steps per branch.
    mirrors : bool
        Also trace the mirror images y -> -y of branches (a symmetry for
        p = 0 with pinned or zero-angle clamped ends).
    deflation : bool, optional
        Deflated Newton at the ends of the range from the known solutions
        (default: where the exact one-dimensional scan does not apply).
    trivial : bool
        Trace the straight (and, pinned-pinned, the inverted) rods too.
    angles : int
        Scan angles of the exact discrete shooting for the seeds.
    ends : tuple of {"start", "stop"}
        Ends of the range seeded with known and deflated solutions.
    max_deflated : int
        New solutions the deflated search may add at each end.
    progress : bool
        Show a tqdm bar of the continuation steps (and the branches traced).

    A reversed range (start > stop) is a direction: the same interval is traced, the
    stop end is seeded second, and :meth:`Diagram.plot` runs its x axis from start to stop.
    More than :data:`SEGMENTS_ADVICE` segments logs a warning (far above what the curves need).

    Returns
    -------
    Diagram

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> scene = wingopt.Scene(stiffness=wingopt.Stiffness.constant(1 / np.pi**2), force=1.0)
    >>> d = wingopt.diagram(scene, "force", (0.9, 1.1), segments=12)
    >>> d.success, [p.kind for p in d.points]
    (True, ['bifurcation'])

    The uniform rod buckles at the scheme's own 4 N^2 sin^2(pi / 2N) kappa (F_cr = 1 in the
    continuum):

    >>> bool(abs(d.points[0].value - 4 * 12**2 * np.sin(np.pi / 24) ** 2 / np.pi**2) < 1e-6)
    True
    """
    t_start = time.perf_counter()
    scene = as_scene("scene", scene)
    start, stop = _checked_range(scene, parameter, range_)
    lo, hi = min(start, stop), max(start, stop)
    segments = check_segments(segments)
    if segments > SEGMENTS_ADVICE:
        log.warning(
            "diagram with %d segments: far above what its curves need (the midpoint error "
            "falls as 1/N^2; N = 100-400 resolves them); each step costs O(N), expect a long run",
            segments,
        )
    prob = ContinuationProblem(scene, parameter, start, segments)
    tracer = Tracer(
        prob, lo, hi, ds=ds, ds_min=ds_min, ds_max=ds_max, max_steps=max_steps, mirrors=mirrors
    )
    if progress:
        tracer.bar = tqdm(desc=f"diagram in {parameter}", unit="step", dynamic_ncols=True)
    deflated = 0
    try:
        for end in ends:
            mu = start if end == "start" else stop
            if tracer.bar is not None:
                tracer.bar.set_postfix_str(f"seeding {parameter} = {mu:g}")
            states, n_deflated = _seed_states(prob, mu, angles, trivial, deflation, max_deflated)
            deflated += n_deflated
            for u in states:
                tracer.seed(u, 1.0 if (mu == lo) else -1.0, f"{end} seed at {parameter}={mu:g}")
                tracer.run_queue()
                if tracer.bar is not None:
                    tracer.bar.set_postfix_str(f"{len(tracer.branches)} branches")
    finally:
        if tracer.bar is not None:
            tracer.bar.close()
    branches, points = _assemble(prob, tracer)
    return _diagram_result(
        prob, (start, stop), branches, points, deflated, time.perf_counter() - t_start
    )


def _checked_range(scene: Scene, parameter: str, range_) -> tuple:
    """(start, stop) as floats, after checking the scene, the parameter and the range (TypeError / ValueError)."""
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a wingopt.Scene, got {type(scene).__name__}")
    if parameter not in PARAMETERS:
        raise ValueError(f"parameter must be one of {PARAMETERS}, got {parameter!r}")
    try:
        start, stop = (float(v) for v in range_)
    except (TypeError, ValueError):
        raise ValueError(f"range must be (start, stop), got {range_!r}") from None
    if not (math.isfinite(start) and math.isfinite(stop)) or start == stop:
        raise ValueError(f"range must be two different finite numbers, got {range_!r}")
    lo, hi = min(start, stop), max(start, stop)
    if parameter in ("force", "stiffness_factor") and lo <= 0:
        raise ValueError(f"a {parameter} range must be positive, got {range_!r}")
    if parameter == "chord" and max(abs(lo), abs(hi)) >= scene.length:
        raise ValueError(
            f"a chord range must lie inside (-L, L) = (-{scene.length}, {scene.length})"
        )
    if parameter != "chord" and scene.control == "displacement" and parameter == "force":
        raise ValueError("a force diagram needs a load-control scene (chord=None)")
    return start, stop


def _seed_states(
    prob: ContinuationProblem, mu: float, angles: int, trivial: bool, deflation, max_deflated: int
):
    """(distinct converged states at mu from the known and deflated solutions, number found by deflation)."""
    n = prob.segments
    thetas = _known_solutions(prob, mu, angles)
    if not trivial:
        thetas = [th for th in thetas if np.ptp(th) > 1e-9]
    states = []
    for th in thetas:
        u, ok, _ = prob.newton_fixed(prob.state(th, mu), max_iterations=30)
        if ok and not any(np.max(np.abs(u[:n] - v[:n])) < 1e-8 for v in states):
            states.append(u)
    use_deflation = (not _exact_scan_applies(prob.nd_at(mu))) if deflation is None else deflation
    if not (use_deflation and states):
        return states, 0
    more = _deflation(prob, mu, states, max_solutions=max_deflated)
    return states + more, len(more)


def _assemble(prob: ContinuationProblem, tracer: Tracer) -> tuple:
    """(Branch list, SpecialPoint list) from the tracer's branches of at least two points."""
    branches, points, index_map = [], [], {}
    for k, br in enumerate(tracer.branches):
        if len(br["us"]) < 2:
            continue
        index_map[k] = len(branches)
        shapes = tuple(prob.shape(u, neg) for u, neg in zip(br["us"], br["negs"]))
        branches.append(
            Branch(
                values=np.array([float(u[-1]) for u in br["us"]]),
                shapes=shapes,
                origin=br["origin"],
                end=br["end"],
                success=br["success"],
            )
        )
    for kind, k, i in tracer.points:
        if k not in index_map:
            continue
        br = tracer.branches[k]
        before = br["negs"][i - 1] if i > 0 else br["negs"][i]
        after = br["negs"][i + 1] if i + 1 < len(br["negs"]) else br["negs"][i]
        kb = index_map[k]
        points.append(
            SpecialPoint(
                kind=kind,
                value=float(br["us"][i][-1]),
                shape=branches[kb].shapes[i],
                branch=kb,
                index=i,
                unstable_directions=(int(before), int(after)),
            )
        )
    return branches, points


def _diagram_result(
    prob: ContinuationProblem,
    range_: tuple,
    branches: list,
    points: list,
    deflated: int,
    elapsed: float,
) -> Diagram:
    """The Diagram with its status, message and statistics."""
    parameter, n = prob.parameter, prob.segments
    lo, hi = min(range_), max(range_)
    bad = [k for k, b in enumerate(branches) if not b.success]
    kinds = [p.kind for p in points]
    msg = (
        f"{len(branches)} branches, {kinds.count('fold')} folds, {kinds.count('bifurcation')} "
        f"bifurcations over {parameter} in [{lo:g}, {hi:g}] (N = {n}, {prob.solves} Newton solves, "
        f"{elapsed:.2f} s)"
    )
    ends = {}
    for b in branches:
        ends[b.end] = ends.get(b.end, 0) + 1
    if bad:
        msg += f"; branches {bad} stopped early ({', '.join(branches[k].end for k in bad)})"
    log.info("diagram: %s; branch ends: %s", msg, ", ".join(f"{n} {e}" for e, n in ends.items()))
    stats = {
        "points": sum(len(b) for b in branches),
        "solves": prob.solves,
        "deflation_solutions": deflated,
        "special_points": len(points),
        "solves_per_point": prob.solves / max(1, sum(len(b) for b in branches)),
    }
    return Diagram(
        parameter=parameter,
        range=range_,
        branches=tuple(branches),
        points=tuple(points),
        success=not bad,
        status=Status.SUCCESS if not bad else Status.NOT_CONVERGED,
        message=msg,
        nit=prob.solves,
        wall_time=elapsed,
        segments=n,
        scene=prob.scene,
        stats=stats,
        _problem=prob,
    )
