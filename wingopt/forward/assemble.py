"""Helpers of the forward solve: resolution checks, model choice, starts and the Shape assembly."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.special import ellipe, ellipk

from ..caches import cached
from ..discretisation.kinematics import ModelSpec
from ..discretisation.midpoint import (
    first_integral_residual,
    moments,
    node_angles,
    pack,
    scene_joint_stiffness,
    vein_energy,
    vein_loads,
    vein_moment,
    vein_segments,
)
from ..model.scene import NondimensionalScene, Scene, checked_nd, checked_scene
from ..results.shape import Shape, ShapeInternals
from ..results.status import Status, succeeded
from ..solvers.raw import RawSolution
from ..solvers.scene_newton import Polished, polish
from .classify import (
    FLAT_HEIGHT,
    WOUND_TURNING,
    branch_label,
    classify,
    crosses_itself,
    one_sided,
)

__all__ = [
    "DEFAULT_SEGMENTS",
    "SolveError",
    "check_segments",
    "model_spec",
    "classify",
    "branch_label",
    "one_sided",
    "WOUND_TURNING",
    "FLAT_HEIGHT",
    "make_shape",
    "build_shape",
    "level_values",
    "LevelValues",
    "crosses_itself",
    "initial_angles",
    "arc_guess",
    "chord_table",
    "residuals",
    "LevelPlan",
]


DEFAULT_SEGMENTS = 400


class SolveError(RuntimeError):
    """Raised by ``solve(..., strict=True)`` when IPOPT fails or no wing exists.

    Examples
    --------
    >>> import wingopt
    >>> stiff = wingopt.Scene(stiffness=wingopt.Stiffness.constant(1.0), force=1.0)   # below buckling
    >>> try:
    ...     wingopt.solve(stiff, 50, strict=True)
    ... except wingopt.SolveError as err:
    ...     print("no wing:", "no wing branch" in str(err))
    no wing: True
    """


def check_segments(segments) -> int:
    if isinstance(segments, bool) or not isinstance(segments, (int, np.integer)):
        raise TypeError(f"segments must be an integer, got {type(segments).__name__}")
    if segments < 4:
        raise ValueError(f"segments must be >= 4, got {segments}")
    return int(segments)


def model_spec(
    nd: NondimensionalScene, segments: int, pressure_term: bool | None = None
) -> ModelSpec:
    """The smallest model the nondimensional scene needs (veins and pressure: the lifted formulation)."""
    checked_nd("nd", nd)
    with_p = (nd.pressure != 0.0) if pressure_term is None else bool(pressure_term)
    if not nd.veins:
        return ModelSpec(
            segments=segments,
            start=nd.start,
            end=nd.end,
            control=nd.control,
            pressure=with_p,
            formulation="lifted" if with_p else "angles",
        )
    return ModelSpec(
        segments=segments,
        start=nd.start,
        end=nd.end,
        control=nd.control,
        pressure=with_p,
        formulation="lifted",
        veins=tuple(k for k, _ in vein_segments(nd, segments)),
    )


class LevelValues:
    """What an intermediate Richardson level contributes, without a full :class:`Shape`.

    Dimensional node positions, node angles and the scalars the extrapolation
    combines; ``success``, ``branch`` and ``area`` for the level-consistency test.
    """

    __slots__ = (
        "segments",
        "length",
        "x",
        "y",
        "phi",
        "kappa",
        "segment_angle",
        "force",
        "chord",
        "area",
        "bending_energy",
        "action",
        "reaction",
        "success",
        "nit",
        "wall_time",
        "branch",
        "solver_status",
        "level_angles",
    )

    def __init__(self, **kw):
        self.level_angles = None
        for k, v in kw.items():
            setattr(self, k, v)

    @property
    def converged(self) -> bool:
        """The level is an equilibrium (its solver converged)."""
        return bool(self.success)

    @property
    def s(self) -> np.ndarray:
        """Arc length at the nodes (made on demand)."""
        return np.linspace(0.0, self.length, self.segments + 1)


def level_values(
    raw: RawSolution, nd: NondimensionalScene, scene: Scene, kappa_j: np.ndarray
) -> LevelValues:
    """The :class:`LevelValues` of a raw solution (the scalars exactly as :func:`make_shape` has them)."""
    checked_nd("nd", nd)
    checked_scene("scene", scene)
    n = raw.theta.size
    h = 1.0 / n
    mean = float(raw.theta.sum()) / n
    turns = round(mean / (2 * math.pi)) if nd.pinned_pinned and math.isfinite(mean) else 0
    th = raw.theta - 2 * math.pi * turns if turns else raw.theta
    x, y = raw.x, raw.y
    F, lam, p = raw.force, raw.reaction, nd.pressure
    phi = node_angles(th, nd)
    m = moments(th, kappa_j, nd)
    bend = 0.5 * h * float(np.dot(m[1:-1], m[1:-1] / kappa_j[1:-1])) if n > 1 else 0.0
    if nd.start == "clamped":
        bend += float(kappa_j[0] * (th[0] - nd.start_angle) ** 2 / h)
    if nd.end == "clamped":
        bend += float(kappa_j[-1] * (nd.end_angle - th[-1]) ** 2 / h)
    area = float(h / 2 * (np.dot(np.cos(th), y[:-1]) - np.dot(np.sin(th), x[:-1])))
    action = bend - p * area + (F * x[-1] if nd.control == "load" else 0.0)
    if nd.veins:
        action += vein_energy(x, y, vein_loads(nd, n))
    L, F0 = scene.length, scene.force_unit
    return LevelValues(
        segments=n,
        length=L,
        x=x * L,
        y=y * L,
        phi=phi,
        kappa=kappa_j * F0 * L * L,
        segment_angle=th,
        force=F * F0,
        chord=float(x[-1] * L),
        area=area * L * L,
        bending_energy=bend * F0 * L,
        action=action * F0 * L,
        reaction=lam * F0,
        success=bool(raw.success),
        nit=raw.nit,
        wall_time=raw.wall_time,
        branch=classify(x, y, phi),
        solver_status=raw.status,
    )


def residuals(
    theta: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    kappa_j: np.ndarray,
    nd: NondimensionalScene,
    force: float,
    reaction: float,
) -> dict:
    """The residual checks of a nondimensional solution: ``first_integral``, ``end_position``, ``torque``.

    Parameters
    ----------
    theta : ndarray, shape (N,)
        Segment angles.
    x, y : ndarray, shape (N+1,)
        Nondimensional node positions.
    kappa_j : ndarray, shape (N+1,)
        Nondimensional joint stiffness.
    nd : NondimensionalScene
        The nondimensional scene.
    force, reaction : float
        Nondimensional F and lam of the solution.

    Returns
    -------
    dict
        The maxima of the discrete first integral's residual, of the end-position error and of
        the end-torque balance.
    """
    n = theta.size
    F, lam, p = force, reaction, checked_nd("nd", nd).pressure
    if nd.start == "pinned" and nd.end == "pinned":
        m0 = mn = 0.0  # the end moments of moments(): 0 at pinned ends (its interior is not needed)
    else:
        m = moments(theta, kappa_j, nd)
        m0, mn = m.item(0), m.item(-1)
    loads = vein_loads(nd, n) if nd.veins else None
    fi = first_integral_residual(
        theta, x, y, kappa_j[1:-1], force=F, pressure=p, reaction=lam, moment0=m0, veins=loads
    )
    # (ndarray.max's reduction, without its Python-level wrapper)
    first_integral = float(np.maximum.reduce(np.abs(fi), axis=None)) if n > 2 else 0.0
    # the end balance in plain floats (the same IEEE operations as on numpy scalars)
    xn, yn = x.item(-1), y.item(-1)
    end_rhs = m0 - F * yn + lam * xn
    if p != 0:  # (on the numpy scalars, as the pressure term always was)
        c0, c1 = x[-1] / 2, y[-1] / 2
        end_rhs = end_rhs + 0.5 * p * ((x[-1] - c0) ** 2 + (y[-1] - c1) ** 2 - (c0 * c0 + c1 * c1))
    if loads is not None:
        end_rhs += vein_moment(x, y, loads)[-1]
    torque = float(abs(mn - end_rhs))
    end_err = abs(yn) + (abs(xn - nd.chord) if nd.chord is not None else 0.0)
    return {"first_integral": first_integral, "end_position": float(end_err), "torque": torque}


def make_shape(
    raw: RawSolution,
    nd: NondimensionalScene,
    scene: Scene,
    kappa_j: np.ndarray,
    *,
    stability: bool = True,
    nlp=None,
    scheme: str = "midpoint",
    check_crossing: bool = True,
) -> Shape:
    """Turn a nondimensional raw solution into a dimensional :class:`Shape`.

    ``check_crossing=False`` skips the self-intersection test (for intermediate
    Richardson levels, whose extrapolated shape is tested instead).
    """
    lv = level_values(raw, nd, scene, kappa_j)
    n, th = lv.segments, lv.segment_angle
    x, y = raw.x, raw.y
    if stability and nlp is not None and raw.success:
        n_neg, ev = nlp.stability(raw)
        stable = None if n_neg < 0 else n_neg == 0
    else:
        n_neg, ev, stable = -1, float("nan"), None
    if raw.success:
        status, message = Status.SUCCESS, f"{raw.status}: {lv.branch} equilibrium"
    else:
        status, message = Status.NOT_CONVERGED, f"{raw.status}: the solver did not converge"
    return build_shape(
        scene,
        nd,
        raw,
        s=lv.s,
        x=lv.x,
        y=lv.y,
        phi=lv.phi,
        kappa=lv.kappa,
        segment_angle=th.copy(),
        scalars=(lv.force, lv.chord, lv.area, lv.bending_energy, lv.action, lv.reaction),
        status=status,
        message=message,
        stability=(stable, int(n_neg), ev),
        branch=lv.branch,
        self_intersecting=crosses_itself(x, y, lv.phi) if check_crossing else lv.branch == "looped",
        residuals=residuals(th, x, y, kappa_j, nd, raw.force, raw.reaction),
        segments=n,
        scheme=scheme,
        nit=raw.nit,
        wall_time=raw.wall_time,
    )


def build_shape(
    scene: Scene,
    nd: NondimensionalScene,
    raw: RawSolution,
    *,
    s,
    x,
    y,
    phi,
    kappa,
    segment_angle,
    scalars: tuple,
    status: Status,
    message: str,
    stability: tuple,
    branch: str,
    self_intersecting: bool,
    residuals: dict,
    segments: int,
    scheme: str,
    nit: int,
    wall_time: float,
    error_estimate: float = float("nan"),
    level_angles: dict | None = None,
) -> Shape:
    """The one constructor of a forward :class:`~wingopt.results.Shape` (dimensional arrays in).

    ``scalars`` is (force, chord, area, bending_energy, action, reaction) in the scene's units,
    ``stability`` (stable, unstable_directions, stability_eigenvalue); ``success`` follows from
    ``status`` and the pressure, length and control from the scenes.
    """
    checked_scene("scene", scene)
    checked_nd("nd", nd)
    force, chord, area, bend, action, reaction = scalars
    stable, n_neg, ev = stability
    return Shape(
        s=s,
        x=x,
        y=y,
        phi=phi,
        kappa=kappa,
        segment_angle=segment_angle,
        force=force,
        pressure=nd.pressure * scene.force_unit / scene.length,
        chord=chord,
        reaction=reaction,
        area=area,
        bending_energy=bend,
        action=action,
        success=succeeded(status),
        status=status,
        solver_status=raw.status,
        message=message,
        nit=nit,
        wall_time=wall_time,
        stable=stable,
        unstable_directions=n_neg,
        stability_eigenvalue=ev,
        branch=branch,
        self_intersecting=self_intersecting,
        residuals=residuals,
        segments=segments,
        scheme=scheme,
        length=scene.length,
        control=nd.control,
        error_estimate=error_estimate,
        _internals=ShapeInternals(scene=scene, raw=raw, level_angles=level_angles),
    )


def initial_angles(initial, segments: int, length: float = 1.0) -> np.ndarray:
    """Segment angles (N,) from a user's initial guess.

    ``initial`` may be a :class:`Shape` (any resolution), an array of N segment
    angles, an array of node angles (N+1), or a callable phi(s) on [0, L].
    """
    mid = (np.arange(segments) + 0.5) / segments
    if isinstance(initial, Shape):
        if initial.segments == segments:
            return np.asarray(initial.segment_angle, float).copy()
        sm = (np.arange(initial.segments) + 0.5) / initial.segments
        return np.interp(mid, sm, initial.segment_angle)
    if callable(initial):
        th = np.asarray(initial(mid * length), dtype=float)
    else:
        th = np.asarray(initial, dtype=float)
        if th.ndim != 1 or th.size < 2:
            raise ValueError(
                f"initial must be a Shape, a callable phi(s) or a 1-D array of angles, got shape {th.shape}"
            )
        if th.size != segments:
            src = (
                (np.arange(th.size) + 0.5) / th.size
                if th.size != segments + 1
                else np.linspace(0, 1, th.size)
            )
            th = np.interp(mid, src, th)
    if th.shape != (segments,) or not np.all(np.isfinite(th)):
        raise ValueError("initial must give finite angles at the segment midpoints")
    return th


@cached(maxsize=1)
def chord_table() -> tuple[np.ndarray, np.ndarray]:
    """Amplitudes a and chords 2E(m)/K(m) - 1 (m = sin^2(a/2)) of the uniform elastica, shapes (400,).

    x(1) of the first mode theta(s) = a cos(pi s) to first order; read backwards, it gives the
    amplitude of a plain arc with a given chord (:func:`arc_guess`).
    """
    grid = np.linspace(1e-3, math.radians(175), 400)
    mm = np.sin(grid / 2) ** 2
    return grid, 2 * ellipe(mm) / ellipk(mm) - 1


def arc_guess(nd: NondimensionalScene, segments: int) -> np.ndarray:
    """A plain first-mode arc theta(s) = a cos(pi s) (plus clamp terms) with chord near the target."""
    checked_nd("nd", nd)
    mid = (np.arange(segments) + 0.5) / segments
    target = 0.6 if nd.chord is None else nd.chord
    grid, chords = chord_table()
    a = float(np.interp(-target, -chords, grid))
    th = a * np.cos(math.pi * mid)
    if nd.start == "clamped":
        th += (nd.start_angle - a) * (1 - mid) ** 2
    if nd.end == "clamped":
        th += (nd.end_angle + a) * mid**2
    return th


@dataclass(frozen=True)
class LevelPlan:
    """The levels of one solve round: what travels down to the solvers and comes back up as Shapes.

    Built once per round from the scene and its nondimensional form (:meth:`of`): the
    resolutions, their model specs, joint stiffness (sampled once for all levels), packed
    parameters and starting angles.  :meth:`polish` hands them to
    :func:`wingopt.solvers.polish`; :meth:`results` turns the levels' raw solutions into the
    per-level values and, for the finest level, the full :class:`~wingopt.results.Shape`.
    """

    scene: Scene
    nd: NondimensionalScene
    segments: tuple
    specs: tuple
    kappas: tuple
    params: tuple
    thetas: tuple

    def __post_init__(self):
        checked_scene("scene", self.scene)
        checked_nd("nd", self.nd)

    @classmethod
    def of(cls, scene: Scene, nd: NondimensionalScene, segments, thetas) -> LevelPlan:
        """The plan of the resolutions ``segments`` with starting angles ``thetas`` (one per level)."""
        checked_scene("scene", scene)
        checked_nd("nd", nd)
        ms = tuple(int(m) for m in segments)
        kappas = tuple(scene_joint_stiffness(scene, ms))
        return cls(
            scene,
            nd,
            ms,
            tuple(model_spec(nd, m) for m in ms),
            kappas,
            tuple(pack(nd, k) for k in kappas),
            tuple(thetas),
        )

    def with_starts(self, thetas) -> LevelPlan:
        """The same levels from other starting angles."""
        return dataclasses.replace(self, thetas=tuple(thetas))

    def polish(self, **newton) -> Polished:
        """All levels by Newton on the first-integral equations at once (:func:`wingopt.solvers.polish`)."""
        return polish(self.specs, list(self.thetas), list(self.params), check=False, **newton)

    def results(self, raws) -> list:
        """Per-level values of every level but the finest, then the finest level's Shape (not yet classified)."""
        nd, scene, kappas = self.nd, self.scene, self.kappas
        return [level_values(raw, nd, scene, k) for raw, k in zip(raws[:-1], kappas[:-1])] + [
            make_shape(raws[-1], nd, scene, kappas[-1], stability=False, check_crossing=False)
        ]
