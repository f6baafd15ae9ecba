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
"""
from __future__ import annotations

import csv
import logging
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import scipy.sparse
import scipy.sparse.linalg

from wingopt.discretisation.midpoint import joint_stiffness, pack
from wingopt.forward.assemble import arc_guess, check_segments, make_shape, model_spec
from wingopt.model.scene import Scene
from wingopt.results.shape import Shape
from wingopt.results.status import Status
from wingopt.solvers.kkt import get_kkt
from wingopt.solvers.raw import RawSolution

__all__ = ["diagram", "Diagram", "Branch", "SpecialPoint", "PARAMETERS", "MEASURES"]

log = logging.getLogger(__name__)

PARAMETERS = ("force", "chord", "pressure", "stiffness_factor")
#: scalar measures for :meth:`Diagram.plot` and :meth:`Branch.measure`
MEASURES = ("phi0", "chord", "area", "action", "force", "max_height", "bending_energy")
_LABELS = {"force": "F", "chord": "chord d", "pressure": "p", "stiffness_factor": "stiffness factor c",
           "phi0": r"$\phi(0)$ (deg)", "area": "area A", "action": "action S", "max_height": "max y",
           "bending_energy": "bending energy"}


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
        """A scalar per point: one of :data:`MEASURES` (``"phi0"`` in degrees)."""
        return np.array([_measure(sh, name) for sh in self.shapes])

    def at(self, value: float) -> list:
        """Shapes where the branch crosses ``value`` (linear interpolation of the angles between the
        two neighbouring points: for plotting and comparisons at the resolution of the trace)."""
        out = []
        v = self.values
        for i in range(len(v) - 1):
            a, b = v[i] - value, v[i + 1] - value
            if a == 0 or a * b < 0:
                out.append(self.shapes[i] if a == 0 else (self.shapes[i], self.shapes[i + 1], a / (a - b)))
        if len(v) and v[-1] == value:
            out.append(self.shapes[-1])
        return out


def _measure(sh: Shape, name: str) -> float:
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
        return (f"Diagram({self.parameter} in [{self.range[0]:g}, {self.range[1]:g}], "
                f"{len(self.branches)} branches, {kinds.count('fold')} folds, "
                f"{kinds.count('bifurcation')} bifurcations, {self.status.name}, N={self.segments})")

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
        measures = [m for m in ("phi0_deg", "chord", "area", "action", "force", "pressure", "max_height")
                    if m != self.parameter]

        def value(sh, m):
            if m == "phi0_deg":
                return _measure(sh, "phi0")
            if m == "max_height":
                return _measure(sh, "max_height")
            return getattr(sh, m)

        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["branch", "index", self.parameter, "stable", "unstable_directions", "label", "point",
                        *measures])
            for k, br in enumerate(self.branches):
                for i, (v, sh) in enumerate(zip(br.values, br.shapes)):
                    w.writerow([k, i, repr(float(v)), sh.stable, int(sh.unstable_directions), sh.branch,
                                marks.get((k, i), ""), *(repr(float(value(sh, m))) for m in measures)])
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
        plt, fig, ax = _plot_axes(ax, path)
        colors = plt.get_cmap("tab10")
        for k, br in enumerate(self.branches):
            if br.label not in exclude and len(br) >= 2:
                _plot_branch(ax, br, k, measure, colors(k % 10))
        for kind, (mk, col) in {"fold": ("o", "k"), "bifurcation": ("s", "r")}.items():
            pts = [p for p in self.points if p.kind == kind and self.branches[p.branch].label not in exclude]
            if pts:
                ax.plot([p.value for p in pts], [_measure(p.shape, measure) for p in pts], mk, color=col,
                        mfc="none", ms=7, mew=1.5, label=kind + "s", ls="none")
        _plot_labels(ax, self.parameter, measure, title)
        for j, item in enumerate(insets or ()):
            sh, v = self._inset_point(item)
            _plot_inset(ax, sh, v, j, max(len(insets), 4), self.parameter, measure)
        if path is not None:
            (fig or ax.figure).tight_layout()
            (fig or ax.figure).savefig(path, dpi=120)
            if fig is not None:
                plt.close(fig)
        return ax

    def _inset_point(self, item):
        """(Shape, parameter value) of an inset item: a point index, or (branch, value) for the nearest traced point."""
        if isinstance(item, (int, np.integer)):
            p = self.points[int(item)]
            return p.shape, p.value
        k, val = item
        br = self.branches[k]
        i = int(np.argmin(np.abs(br.values - val)))
        return br.shapes[i], float(br.values[i])


# ============================================================================ plotting steps
def _plot_axes(ax, path):
    """(pyplot, the figure made here or None, axes): a new figure unless ``ax`` is given (Agg when only saving)."""
    import matplotlib
    if ax is None and path is not None:
        import os
        if "MPLBACKEND" not in os.environ:
            matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig = None
    if ax is None:
        fig, ax = plt.subplots(figsize=(7.5, 4.8))
    return plt, fig, ax


def _plot_branch(ax, br: Branch, k: int, measure: str, col):
    """Draw branch ``k`` in colour ``col``: one line per run of equal stability (stable solid, unstable dashed)."""
    v, m, st = br.values, br.measure(measure), br.stable
    start = 0
    for i in range(1, len(v) + 1):
        if i == len(v) or st[i] != st[start]:
            j = min(i + 1, len(v))
            ax.plot(v[start:j], m[start:j], "-" if st[start] else "--", color=col, lw=1.6 if st[start] else 1.1,
                    label=f"{k}: {br.label}" if start == 0 else None)
            start = i


def _plot_labels(ax, parameter: str, measure: str, title):
    """Axis labels, the stable / unstable legend entries, the legend and the title."""
    ax.set_xlabel(_LABELS.get(parameter, parameter))
    ax.set_ylabel(_LABELS.get(measure, measure))
    ax.plot([], [], "k-", label="stable")
    ax.plot([], [], "k--", lw=1.1, label="unstable")
    ax.legend(fontsize=7, frameon=False, loc="best", ncol=2)
    if title:
        ax.set_title(title, fontsize=10)


def _plot_inset(ax, sh: Shape, v: float, j: int, n: int, parameter: str, measure: str):
    """Draw shape ``sh`` (at parameter ``v``) as inset j of n along the top, linked to its point."""
    box = [0.02 + j * 0.96 / n, 0.74, 0.8 / n, 0.24]
    ia = ax.inset_axes(box)
    ia.plot(sh.x, sh.y, "-" if sh.stable else "--", color="k", lw=1.2)
    ia.plot([0, sh.chord], [0, 0], ":", color="0.5", lw=0.8)
    ia.set_aspect("equal", adjustable="datalim")
    ia.set_xticks([])
    ia.set_yticks([])
    ia.set_title(f"{_LABELS.get(parameter, parameter)}={v:.3g}", fontsize=6, pad=1)
    ax.annotate("", xy=(v, _measure(sh, measure)), xytext=(box[0] + box[2] / 2, box[1]),
                textcoords="axes fraction", arrowprops=dict(arrowstyle="-", color="0.6", lw=0.6))


# ============================================================================ the discrete problem
class _Problem:
    """The KKT system along the parameter: u = (w, lam, mu), P(mu) linear in mu."""

    def __init__(self, scene: Scene, parameter: str, lo: float, segments: int):
        self.scene, self.parameter, self.segments = scene, parameter, segments
        nd = scene.nondimensional()
        self.nd = nd
        self.L, self.F0 = scene.length, scene.force_unit
        first = self.nd_at(lo)
        pressure_term = parameter == "pressure" or nd.pressure != 0
        self.spec = model_spec(first, segments, pressure_term)
        self.kkt = get_kkt(self.spec)
        self.kappa_j = joint_stiffness(nd, segments)
        n = segments
        self.P0 = pack(first, self.kappa_j)
        self.dP = np.zeros_like(self.P0)
        if parameter == "force":
            self.P0[n + 1], self.dP[n + 1] = 0.0, 1.0 / self.F0
        elif parameter == "pressure":
            self.P0[n + 2], self.dP[n + 2] = 0.0, self.L / self.F0
        elif parameter == "chord":
            self.P0[n + 3], self.dP[n + 3] = 0.0, 1.0 / self.L
        else:
            self.P0[:n + 1], self.dP[:n + 1] = 0.0, self.kappa_j
        # reflection y -> -y maps equilibria to equilibria (then mirror images are not traced twice)
        self.symmetric = (parameter != "pressure" and nd.pressure == 0 and not nd.veins
                          and all(getattr(nd, e) == "pinned" or getattr(nd, e + "_angle") == 0
                                  for e in ("start", "end")))
        self.n_z = self.kkt.n_z
        self.solves = 0

    # ---------------------------------------------------------------- parameter maps
    def params(self, mu: float) -> np.ndarray:
        return self.P0 + mu * self.dP

    def nd_at(self, mu: float) -> Scene:
        if self.parameter == "force":
            return self.nd.replace(force=mu / self.F0)
        if self.parameter == "pressure":
            return self.nd.replace(pressure=mu * self.L / self.F0)
        if self.parameter == "chord":
            return self.nd.replace(chord=mu / self.L)
        return self.nd

    def scene_at(self, mu: float) -> Scene:
        sc = self.scene
        try:
            if self.parameter == "force":
                return sc.replace(force=mu)
            if self.parameter == "pressure":
                return sc.replace(pressure=mu)
            if self.parameter == "chord":
                return sc.replace(chord=mu)
            return sc.replace(stiffness=sc.stiffness.scaled(mu))
        except ValueError:
            return sc

    # ---------------------------------------------------------------- evaluation
    def evaluate(self, u):
        z, mu = u[:-1], float(u[-1])
        R, Jz, Jp = self.kkt.evaluate(z, self.params(mu))
        return R, Jz, np.asarray(Jp @ self.dP).ravel()

    def state(self, theta, mu) -> np.ndarray:
        """u from segment angles (least-squares multipliers), polished at fixed mu."""
        w = self.kkt.lift(theta)
        lam = self.kkt.multipliers(w, self.params(mu))
        return np.concatenate([w, lam, [mu]])

    def newton_fixed(self, u, max_iterations=30, deflate=None, max_step=0.5):
        """Newton at fixed mu (optionally deflated); returns (u, converged, iterations)."""
        u = u.copy()
        n = self.segments
        for it in range(1, max_iterations + 1):
            R, Jz, _ = self.evaluate(u)
            res = float(np.max(np.abs(R)))
            try:
                lu = scipy.sparse.linalg.splu(Jz.tocsc())
                d = -lu.solve(R)
            except RuntimeError:
                return u, False, it
            self.solves += 1
            if not np.all(np.isfinite(d)):
                return u, False, it
            if deflate:
                th = u[:n]
                g = np.zeros(n)
                for known in deflate:
                    diff = th - known
                    r2 = float(np.dot(diff, diff)) / n
                    if r2 == 0:
                        return u, False, it
                    # m = 1/r2 + 1 (shift 1, power 2): grad log m = (-2 diff / (n r2^2)) / m
                    g += (-2.0 * diff / (n * r2 * r2)) / (1.0 / r2 + 1.0)
                denom = 1.0 - float(np.dot(g, d[:n]))
                if abs(denom) > 1e-12:
                    d = d / denom
            size = float(np.max(np.abs(d[:n])))
            if size > max_step:
                d *= max_step / size
            u[:-1] += d
            if size < 1e-11 and res < 1e-7:
                return u, True, it
        R = self.kkt.residual(u[:-1], self.params(float(u[-1])))
        return u, bool(np.max(np.abs(R)) < 1e-9), max_iterations

    def state_of(self, shape: Shape, values=None) -> np.ndarray:
        """The continuation state u of a Shape this problem made."""
        raw = shape.raw
        mu = float(self.value_of(raw.parameters))
        return np.concatenate([self.kkt.lift(raw.theta), raw.multipliers, [mu]])

    def value_of(self, params: np.ndarray) -> float:
        i = int(np.argmax(np.abs(self.dP)))
        return float((params[i] - self.P0[i]) / self.dP[i])

    def raw(self, u) -> RawSolution:
        n, kkt = self.segments, self.kkt
        w, lam, mu = u[:kkt.n_w], u[kkt.n_w:-1], float(u[-1])
        theta = w[:n]
        h = 1.0 / n
        x = np.concatenate([[0.0], np.cumsum(h * np.cos(theta))])
        y = np.concatenate([[0.0], np.cumsum(h * np.sin(theta))])
        P = self.params(mu)
        iy = kkt.n_lifting
        force = float(lam[iy + 1]) if self.spec.control == "displacement" else float(P[n + 1])
        return RawSolution(theta=theta.copy(), x=x, y=y, force=force, reaction=float(lam[iy]),
                           objective=float("nan"), status="Arclength_Continuation", success=True, nit=0,
                           wall_time=0.0, multipliers=lam.copy(), parameters=P, spec=self.spec)

    def shape(self, u, neg: int) -> Shape:
        mu = float(u[-1])
        kappa_j = self.kappa_j * (mu if self.parameter == "stiffness_factor" else 1.0)
        sh = make_shape(self.raw(u), self.nd_at(mu), self.scene, kappa_j, stability=False)
        return replace(sh, stable=None if neg < 0 else neg == 0, unstable_directions=int(neg),
                       scene=self.scene_at(mu),
                       message=f"pseudo-arclength continuation: {sh.branch} equilibrium, "
                               f"{neg} unstable direction(s)")

    def inertia(self, u, Jz=None) -> int:
        z, mu = u[:-1], float(u[-1])
        return int(self.kkt.inertia(z, self.params(mu), Jz)[0])


# ============================================================================ the tracer
class _Tracer:
    def __init__(self, prob: _Problem, lo: float, hi: float, *, ds: float, ds_min: float, ds_max: float,
                 max_steps: int, mirrors: bool):
        self.p = prob
        self.lo, self.hi = lo, hi
        self.span = max(hi - lo, 1e-12)
        n = prob.segments
        self.W = np.zeros(prob.n_z + 1)
        self.W[:n] = 1.0 / n
        self.W[-1] = 1.0 / self.span ** 2
        self.ds0, self.ds_min, self.ds_max, self.max_steps = ds, ds_min, ds_max, max_steps
        self.mirrors = mirrors
        self.branches = []      # dicts: us, negs, origin, end, success, specials [(index, kind, negs)]
        self.points = []        # (kind, branch, index)
        self.queue = []         # (u_bp, direction, origin)
        self.accepted = 0

    # ---------------------------------------------------------------- geometry
    def coords(self, u):
        n = self.p.segments
        return np.concatenate([u[:n] / math.sqrt(n), [u[-1] / self.span]])

    def mirror(self, u):
        c = self.coords(u)
        c[:-1] *= -1
        return c

    def wnorm(self, v):
        return math.sqrt(float(np.dot(self.W * v, v)))

    def _distance_to(self, c, k, skip_last: int = 0):
        P = self.branches[k]["coords"]
        if skip_last:
            P = P[:-skip_last] if len(P) > skip_last else P[:0]
        if len(P) == 0:
            return np.inf
        if len(P) == 1:
            return float(np.linalg.norm(P[0] - c))
        a, b = P[:-1], P[1:]
        ab = b - a
        L2 = np.einsum("ij,ij->i", ab, ab)
        t = np.clip(np.einsum("ij,ij->i", c - a, ab) / np.maximum(L2, 1e-300), 0, 1)
        d = np.linalg.norm(a + t[:, None] * ab - c, axis=1)
        # a chord of the traced curve misses it by about |ab|^2 * curvature / 8: allow 2 % of |ab|
        return float(np.min(d - 0.02 * np.sqrt(L2)))

    def on_branch(self, u, tol, exclude=None):
        """Index of a traced branch (or mirror image) passing within ``tol`` of u, else None."""
        cands = [self.coords(u)]
        if self.p.symmetric and not self.mirrors:
            cands.append(self.mirror(u))
        for k in range(len(self.branches)):
            if k == exclude:
                continue
            for c in cands:
                if self._distance_to(c, k) < tol:
                    return k
        return None

    # ---------------------------------------------------------------- linear algebra
    def _bordered(self, u, row):
        R, Jz, Rmu = self.p.evaluate(u)
        A = scipy.sparse.hstack([Jz, scipy.sparse.csc_matrix(Rmu[:, None])])
        B = scipy.sparse.vstack([A, scipy.sparse.csr_matrix(row[None, :])]).tocsc()
        return R, Jz, B

    def tangent(self, u, t_prev):
        _, Jz, B = self._bordered(u, self.W * t_prev)
        rhs = np.zeros(B.shape[0])
        rhs[-1] = 1.0
        x = scipy.sparse.linalg.splu(B).solve(rhs)
        self.p.solves += 1
        return x / self.wnorm(x), Jz

    def corrector(self, pred, t, max_iterations=8):
        """Newton on [R(u); W t . (u - pred)] = 0 from pred; (u, converged, iterations)."""
        u = pred.copy()
        c = self.W * t
        n = self.p.segments
        for it in range(1, max_iterations + 1):
            R, _, B = self._bordered(u, c)
            rhs = np.concatenate([R, [float(np.dot(c, u - pred))]])
            if it > 2 and float(np.max(np.abs(rhs))) < 1e-13:
                return u, True, it      # at round-off (steps near a branch point need not shrink further)
            try:
                d = -scipy.sparse.linalg.splu(B).solve(rhs)
            except RuntimeError:
                return u, False, it
            self.p.solves += 1
            if not np.all(np.isfinite(d)):
                return u, False, it
            u = u + d
            size = max(float(np.max(np.abs(d[:n]))), abs(float(d[-1])) / self.span)
            if size > 0.5:
                return u, False, it
            if size < 1e-11:
                res = float(np.max(np.abs(self.p.kkt.residual(u[:-1], self.p.params(float(u[-1]))))))
                return u, res < 1e-7, it
        return u, False, max_iterations

    def initial_tangent(self, u, sign):
        e = np.zeros_like(u)
        e[-1] = 1.0
        _, _, B = self._bordered(u, e)
        rhs = np.zeros(B.shape[0])
        rhs[-1] = 1.0
        try:
            x = scipy.sparse.linalg.splu(B).solve(rhs)
        except RuntimeError:       # a fold exactly at the seed: any kernel direction
            x = self.null_vector(u, None)
        self.p.solves += 1
        return sign * x / self.wnorm(x)

    def null_vector(self, u, t):
        """Kernel direction of the bordered Jacobian [A; (W t)^T] (of A alone when t is None)."""
        row = self.W * t if t is not None else np.zeros_like(u)
        _, _, B = self._bordered(u, row)
        if t is None:
            B = B[:-1, :]
            M = (B.T @ B).tocsc() + scipy.sparse.identity(B.shape[1]) * 1e-13
        else:
            M = B
        lu = scipy.sparse.linalg.splu(M.tocsc())
        x = np.random.default_rng(7).standard_normal(M.shape[0])
        for _ in range(4):
            x = lu.solve(x / np.linalg.norm(x))
            self.p.solves += 1
        if t is not None:
            x -= np.dot(self.W * t, x) * t
        return x / self.wnorm(x)

    # ---------------------------------------------------------------- special points
    def _fold_locate(self, u, t, ds):
        """Illinois on the parameter component of the tangent over arclength in (0, ds)."""
        s0 = t[-1]
        a, fa = 0.0, 1.0
        b, fb = ds, None
        res = {}

        def f(s):
            v, ok, _ = self.corrector(u + s * t, t, max_iterations=30)
            if not ok:
                return None
            tv, Jz = self.tangent(v, t)
            res[s] = (v, tv, Jz)
            return tv[-1] / s0

        fb = f(b)
        if fb is None or fb > 0:
            return None
        fa = 1.0
        side = 0
        for _ in range(60):
            s = (a * fb - b * fa) / (fb - fa)
            if not (a < s < b):
                s = 0.5 * (a + b)
            fs = f(s)
            if fs is None:
                break
            if fs > 0:
                a, fa = s, fs
                if side == -1:
                    fb *= 0.5
                side = -1
            else:
                b, fb = s, fs
                if side == 1:
                    fa *= 0.5
                side = 1
            if abs(fs) < 1e-12 or b - a < 1e-13:
                break
        best = min(res, key=lambda k: abs(res[k][1][-1]))
        v, tv, Jz = res[best]
        return v, tv, Jz

    def _bp_locate(self, u, t, neg, ds, t1):
        """Bisection in arclength on the inertia count over (0, ds)."""
        a, b = 0.0, ds
        vb = None
        for _ in range(50):
            if b - a < 1e-10 * max(1.0, ds):
                break
            s = 0.5 * (a + b)
            v, ok, _ = self.corrector(u + s * t, t, max_iterations=30)
            if not ok:
                break
            if self.p.inertia(v) != neg:
                b, vb = s, v
            else:
                a = s
        if vb is None:
            vb, ok, _ = self.corrector(u + b * t, t)
            if not ok:
                return None
        # the bordered Jacobian is singular at the branch point itself: take the branch's tangent
        # from the two ends of the step instead
        tv = t + t1
        tv /= self.wnorm(tv)
        _, Jz, _ = self.p.evaluate(vb)
        return vb, tv, Jz

    # ---------------------------------------------------------------- tracing
    def _boundary_point(self, u, u1):
        mu0, mu1 = float(u[-1]), float(u1[-1])
        bound = self.hi if mu1 > self.hi else self.lo
        w = (bound - mu0) / (mu1 - mu0)
        guess = u + w * (u1 - u)
        guess[-1] = bound
        v, ok, _ = self.p.newton_fixed(guess, max_iterations=15)
        return v if ok else None

    def trace(self, u0, t0, origin, prefix=None):
        """Trace one branch from u0 along t0; returns its index."""
        k = len(self.branches)
        br = {"us": [], "negs": [], "origin": origin, "end": "step limit", "success": False, "coords": np.zeros((0, 0))}
        self.branches.append(br)
        if prefix is not None:
            self._add(k, prefix, self.p.inertia(prefix))
        u, t = u0, t0
        neg = self.p.inertia(u)
        self._add(k, u, neg)
        ds = self.ds0
        steps = 0
        while steps < self.max_steps:
            steps += 1
            step = self._step(u, t, ds)
            if step is None:
                ds *= 0.5
                if ds < self.ds_min:
                    br["end"] = "corrector failed"
                    break
                continue
            u1, t1, Jz1, its = step
            neg1 = self.p.inertia(u1, Jz1)
            fold = t[-1] != 0 and np.sign(t1[-1]) != np.sign(t[-1])
            dneg = (neg1 - neg) if neg >= 0 and neg1 >= 0 else 0
            if (abs(dneg) > 1 or (fold and abs(dneg) != 1)) and ds > 4 * self.ds_min:
                ds *= 0.5          # isolate one event per step
                continue
            self._record_special(k, self._locate_special(u, t, t1, neg, ds, fold, dneg))
            end = self._advance(k, u, u1, neg1, ds, steps)
            if end is not None:
                br["end"], br["success"] = end
                break
            u, t, neg = u1, t1, neg1
            ds = self._adapted_step(ds, its)
        log.info("branch %d (%s): %d points, %s", k, origin, len(br["us"]), br["end"])
        return k

    def _add(self, k, u, neg, kind=None):
        """Append state u (``neg`` unstable directions) to branch k, as a special point of ``kind`` if given."""
        br = self.branches[k]
        br["us"].append(u)
        br["negs"].append(neg)
        c = self.coords(u)[None, :]
        br["coords"] = c if br["coords"].size == 0 else np.vstack([br["coords"], c])
        if kind:
            self.points.append((kind, k, len(br["us"]) - 1))

    def _step(self, u, t, ds):
        """One predictor-corrector step of length ds: (u1, t1, Jz1, corrector iterations), or None if rejected."""
        u1, ok, its = self.corrector(u + ds * t, t)
        if not ok:
            return None
        t1, Jz1 = self.tangent(u1, t)
        ok = float(np.dot(self.W * t1, t)) > 0.9 or ds <= self.ds_min
        if not (ok and self.wnorm(u1 - u) < 2.5 * ds):
            return None
        return u1, t1, Jz1, its

    def _locate_special(self, u, t, t1, neg, ds, fold, dneg):
        """(kind, located point or None) of the event in the step u -> u + ds t, or None if there is none to locate."""
        if fold:
            return "fold", self._fold_locate(u, t, ds)
        if dneg and not (abs(t1[-1]) / self.span < 1e-3 and abs(t[-1]) > abs(t1[-1])):
            # (an inertia change next to a nearly vertical tangent is a fold the next step will find)
            return "bifurcation", self._bp_locate(u, t, neg, ds, t1)
        return None

    def _record_special(self, k, special):
        """Add a located special point inside the range to branch k (queueing the branch switch at a bifurcation)."""
        if special and special[1] is not None and self.lo <= special[1][0][-1] <= self.hi:
            kind, (v, tv, Jzv) = special
            self._add(k, v, self.p.inertia(v, Jzv), kind)
            if kind == "bifurcation":
                self._queue_switch(v, tv, k)

    def _advance(self, k, u, u1, neg1, ds, steps):
        """Accept u1 on branch k: None to go on, else (end, success) when it left the range, joined or closed."""
        mu1 = float(u1[-1])
        if mu1 > self.hi or mu1 < self.lo:
            v = self._boundary_point(u, u1)
            if v is not None:
                self._add(k, v, self.p.inertia(v))
            return "left the range", v is not None
        self._add(k, u1, neg1)
        self.accepted += 1
        joined = self.on_branch(u1, 1e-4, exclude=k)
        if joined is not None:
            return f"joined branch {joined}", True
        if steps > 4 and np.linalg.norm(self.coords(u1) - self.branches[k]["coords"][0]) < 0.5 * ds:
            return "closed loop", True
        return None

    def _adapted_step(self, ds, its):
        """The next arclength step after a corrector that took ``its`` iterations."""
        if its <= 2:
            return min(1.6 * ds, self.ds_max)
        if its >= 5:
            return max(0.6 * ds, self.ds_min)
        return ds

    def _queue_switch(self, v, tv, k):
        # the same branch point reached again (from an emanating branch)?
        for kind, kb, i in self.points[:-1]:
            if kind == "bifurcation" and np.linalg.norm(self.coords(self.branches[kb]["us"][i]) - self.coords(v)) < 1e-5:
                return
        try:
            d = self.null_vector(v, tv)
        except RuntimeError:
            log.warning("branch point at %g: no null vector, not switched", v[-1])
            return
        mu = float(v[-1])
        if d[0] < 0:            # the half that starts upwards (a wing above the chord) first
            d = -d
        for sign in (1.0, -1.0):
            self.queue.append((v, sign * d, f"bifurcation at {self.p.parameter}={mu:.6g} on branch {k}"))

    def switch(self, v, d, origin):
        """Start the emanating branch at v in direction d (unless it is already traced)."""
        for sigma in (0.02, 0.01, 0.005, 0.0025):
            u1, ok, _ = self.corrector(v + sigma * d, d)
            if ok and self.wnorm(u1 - v) > 0.3 * sigma:
                break
        else:
            log.warning("branch switching at %s failed", origin)
            return None
        if self.on_branch(u1, 0.25 * sigma) is not None:
            return None
        if not (self.lo <= u1[-1] <= self.hi):
            return None
        t1, _ = self.tangent(u1, d)
        return self.trace(u1, t1, origin, prefix=v)

    def seed(self, u, sign, origin):
        t = self.initial_tangent(u, sign)
        if self.on_branch(u, 1e-6) is not None:
            # on a traced branch -- or at a branch point where another branch crosses it: one trial step decides
            trial, ok, _ = self.corrector(u + self.ds0 * t, t)
            if not ok or self.on_branch(trial, 0.1 * self.ds0) is not None:
                return None
        return self.trace(u, t, origin)

    def run_queue(self):
        while self.queue:
            v, d, origin = self.queue.pop(0)
            self.switch(v, d, origin)


# ============================================================================ seeds
def _exact_scan_applies(nd: Scene) -> bool:
    return nd.pinned_pinned and nd.pressure == 0 and nd.control == "load" and not nd.veins


def _known_solutions(prob: _Problem, mu: float, angles: int):
    """Segment angles of known equilibria at mu: the exact scan, else the branch search and trivial rods."""
    from wingopt.forward.branches import equilibria
    nd = prob.nd_at(mu)
    thetas = []
    n = prob.segments
    if nd.control == "load":
        sc = prob.scene_at(mu)
        if prob.parameter == "stiffness_factor":
            sc = prob.scene.replace(stiffness=prob.scene.stiffness.scaled(mu))
        try:
            found = equilibria(sc, n, angles=angles)
        except Exception as exc:     # pragma: no cover - report, do not stop the diagram
            log.warning("equilibria at %g failed: %s", mu, exc)
            found = []
        thetas += [np.asarray(sh.segment_angle, float) for sh in found]
    else:
        from wingopt.forward.solve import solve
        sh = solve(prob.scene_at(mu), n)
        if sh.success:
            thetas.append(np.asarray(sh.segment_angle, float))
        thetas.append(arc_guess(nd, n))
    level = all(getattr(nd, e) == "pinned" or getattr(nd, e + "_angle") == 0 for e in ("start", "end"))
    if level and nd.pressure == 0 and not nd.veins and not prob.symmetric:
        # y -> -y is a symmetry at this end only (e.g. p = 0 in a pressure diagram): the mirror images
        # found by the scan's (0, pi) convention are distinct branches once p moves
        thetas += [-th for th in thetas if np.ptp(th) > 1e-9]
    if level and nd.control == "load":
        thetas.append(np.zeros(n))
        if nd.pinned_pinned:
            thetas.append(np.full(n, math.pi))
    return thetas


def _deflation(prob: _Problem, mu: float, known: list, max_solutions: int = 12, amplitude: float = 0.4):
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
        except Exception:       # pragma: no cover - a degenerate start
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
def diagram(scene: Scene, parameter: str, range_, segments: int = 100, *, ds: float = 0.02,
            ds_min: float = 1e-6, ds_max: float = 0.08, max_steps: int = 2000, mirrors: bool = False,
            deflation: bool | None = None, trivial: bool = True, angles: int = 360,
            ends=("start", "stop"), max_deflated: int = 8) -> Diagram:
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

    Returns
    -------
    Diagram
    """
    t_start = time.perf_counter()
    start, stop = _checked_range(scene, parameter, range_)
    lo, hi = min(start, stop), max(start, stop)
    segments = check_segments(segments)
    prob = _Problem(scene, parameter, start, segments)
    tracer = _Tracer(prob, lo, hi, ds=ds, ds_min=ds_min, ds_max=ds_max, max_steps=max_steps, mirrors=mirrors)
    deflated = 0
    for end in ends:
        mu = start if end == "start" else stop
        states, n_deflated = _seed_states(prob, mu, angles, trivial, deflation, max_deflated)
        deflated += n_deflated
        for u in states:
            tracer.seed(u, 1.0 if (mu == lo) else -1.0, f"{end} seed at {parameter}={mu:g}")
            tracer.run_queue()
    branches, points = _assemble(prob, tracer)
    return _diagram_result(prob, (start, stop), branches, points, deflated, time.perf_counter() - t_start)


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
        raise ValueError(f"a chord range must lie inside (-L, L) = (-{scene.length}, {scene.length})")
    if parameter != "chord" and scene.control == "displacement" and parameter == "force":
        raise ValueError("a force diagram needs a load-control scene (chord=None)")
    return start, stop


def _seed_states(prob: _Problem, mu: float, angles: int, trivial: bool, deflation, max_deflated: int):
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


def _assemble(prob: _Problem, tracer: _Tracer) -> tuple:
    """(Branch list, SpecialPoint list) from the tracer's branches of at least two points."""
    branches, points, index_map = [], [], {}
    for k, br in enumerate(tracer.branches):
        if len(br["us"]) < 2:
            continue
        index_map[k] = len(branches)
        shapes = tuple(prob.shape(u, neg) for u, neg in zip(br["us"], br["negs"]))
        branches.append(Branch(values=np.array([float(u[-1]) for u in br["us"]]), shapes=shapes,
                               origin=br["origin"], end=br["end"], success=br["success"]))
    for kind, k, i in tracer.points:
        if k not in index_map:
            continue
        br = tracer.branches[k]
        before = br["negs"][i - 1] if i > 0 else br["negs"][i]
        after = br["negs"][i + 1] if i + 1 < len(br["negs"]) else br["negs"][i]
        kb = index_map[k]
        points.append(SpecialPoint(kind=kind, value=float(br["us"][i][-1]), shape=branches[kb].shapes[i],
                                   branch=kb, index=i, unstable_directions=(int(before), int(after))))
    return branches, points


def _diagram_result(prob: _Problem, range_: tuple, branches: list, points: list, deflated: int,
                    elapsed: float) -> Diagram:
    """The Diagram with its status, message and statistics."""
    parameter, n = prob.parameter, prob.segments
    lo, hi = min(range_), max(range_)
    bad = [k for k, b in enumerate(branches) if not b.success]
    kinds = [p.kind for p in points]
    msg = (f"{len(branches)} branches, {kinds.count('fold')} folds, {kinds.count('bifurcation')} "
           f"bifurcations over {parameter} in [{lo:g}, {hi:g}] (N = {n}, {prob.solves} Newton solves, "
           f"{elapsed:.2f} s)")
    if bad:
        msg += f"; branches {bad} stopped early ({', '.join(branches[k].end for k in bad)})"
    stats = {"points": sum(len(b) for b in branches), "solves": prob.solves,
             "deflation_solutions": deflated, "special_points": len(points),
             "solves_per_point": prob.solves / max(1, sum(len(b) for b in branches))}
    return Diagram(parameter=parameter, range=range_, branches=tuple(branches), points=tuple(points),
                   success=not bad, status=Status.SUCCESS if not bad else Status.NOT_CONVERGED, message=msg,
                   nit=prob.solves, wall_time=elapsed, segments=n, scene=prob.scene, stats=stats, _problem=prob)
