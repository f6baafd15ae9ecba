"""Warm-started series (continuation) in F, d, p or an overall stiffness factor.

Each step starts IPOPT from the previous shape, so a sweep pays only solve
time on the cached NLP.  Events along the way are reported, not hidden:

- ``"fold"``: the force passes an extremum along a chord series, or a
  load-control step leaves the branch it was on (a fold of the wing branch);
- ``"stability change"``: the reduced-Hessian inertia changes;
- ``"branch jump"``: the branch label changes or the shape jumps;
- ``"failed"``: IPOPT did not converge at that step.

Under load control with ``follow="wing"`` (the default) a step that lands off
the stable wing is redone with the branch search of :func:`wingopt.solve`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from tqdm.std import tqdm

from wingopt.forward.solve import solve
from wingopt.model.scene import Scene, as_scene
from wingopt.results.shape import Shape
from wingopt.results.status import Status

__all__ = ["Series", "series", "PARAMETERS"]

log = logging.getLogger(__name__)

PARAMETERS = ("force", "chord", "pressure", "stiffness_factor")


@dataclass(frozen=True)
class Series:
    """Shapes along a parameter sweep (frozen; change with :func:`dataclasses.replace`).

    Attributes
    ----------
    parameter : str
        One of ``PARAMETERS``.
    values : ndarray, shape (n,)
        Parameter values, in sweep order (read-only).
    shapes : tuple of Shape, length n
    events : tuple of dict
        Each with ``kind``, ``index``, ``value`` and ``detail``.
    success : bool
        Every step of the series succeeded (each Shape's own check holds).
    status : Status
        ``SUCCESS``, else the status of the first step that did not succeed.
    message : str
        What the sweep found, for a person: steps, failures and events.
    nit : int
        Solver iterations over all steps.
    wall_time : float
        Seconds over all steps.

    Examples
    --------
    >>> import wingopt
    >>> scene = wingopt.Scene(stiffness=wingopt.profiles.asymmetric_bump(), force=1.2)
    >>> ser = wingopt.series(scene, "force", [1.2, 1.3], segments=40)
    >>> ser.success, ser.status.name, len(ser)
    (True, 'SUCCESS', 2)
    """

    parameter: str
    values: np.ndarray
    shapes: tuple
    events: tuple = ()
    success: bool = True
    status: Status = Status.SUCCESS
    message: str = ""
    nit: int = 0
    wall_time: float = 0.0

    def __len__(self):
        return len(self.shapes)

    def __iter__(self):
        return iter(self.shapes)

    def __getitem__(self, i) -> Shape:
        return self.shapes[i]

    def column(self, name: str) -> np.ndarray:
        """A scalar attribute of every shape, e.g. ``column("area")``, shape (n,)."""
        return np.array([getattr(sh, name) for sh in self.shapes], dtype=float)

    @classmethod
    def of(cls, parameter: str, values, shapes, events=()) -> Series:
        """The Series of these steps, with ``success``, ``status`` and ``message`` judged from them."""
        values = np.array(values, dtype=float)
        values.setflags(write=False)
        shapes, events = tuple(shapes), tuple(events)
        failed = [(i, sh) for i, sh in enumerate(shapes) if not sh.success]
        kinds = {}
        for e in events:
            kinds[e["kind"]] = kinds.get(e["kind"], 0) + 1
        text = f"{len(shapes)} steps in {parameter}"
        if values.size:
            text += f" from {values[0]:.6g} to {values[-1]:.6g}"
        if failed:
            i, sh = failed[0]
            text += (
                f"; {len(failed)} failed, the first at {parameter} = {values[i]:.6g} "
                f"({sh.status.name}: {sh.message})"
            )
        else:
            text += "; every step succeeded"
        if kinds:
            text += "; events: " + ", ".join(f"{n} {k}" for k, n in kinds.items())
        return cls(
            parameter=parameter,
            values=values,
            shapes=shapes,
            events=events,
            success=not failed,
            status=failed[0][1].status if failed else Status.SUCCESS,
            message=text,
            nit=int(sum(max(sh.nit, 0) for sh in shapes)),
            wall_time=float(sum(sh.wall_time for sh in shapes)),
        )


def _jump(a: Shape, b: Shape) -> float:
    """Largest change of tangent angle between two shapes (resampled to a's segments)."""
    mid = lambda n: (np.arange(n) + 0.5) / n
    return float(
        np.max(
            np.abs(a.segment_angle - np.interp(mid(a.segments), mid(b.segments), b.segment_angle))
        )
    )


def _scene_at(scene: Scene, parameter: str, value: float) -> Scene:
    if parameter == "force":
        return scene.replace(force=value)
    if parameter == "chord":
        return scene.replace(chord=value)
    if parameter == "pressure":
        return scene.replace(pressure=value)
    return scene.replace(stiffness=scene.stiffness.scaled(value))


def series(
    scene: Scene,
    parameter: str,
    values,
    segments: int | None = None,
    *,
    initial=None,
    follow: str = "wing",
    progress: bool = False,
    jump_tolerance: float = 0.5,
    **solve_options,
) -> Series:
    """Solve ``scene`` along ``values`` of ``parameter``, warm-starting each step.

    Parameters
    ----------
    scene : Scene
        The base scene; ``parameter`` overrides one field.  A ``"chord"`` series
        is displacement control.
    parameter : {"force", "chord", "pressure", "stiffness_factor"}
    values : array_like, shape (n,)
        Parameter values in sweep order (small steps track a branch).
    segments : int, optional
        Resolution of every solve (default 400); not with ``tolerance=``.
    initial : Shape, optional
        Start of the first step (else the default branch search).
    follow : {"wing", "branch"}
        ``"wing"``: under load control, redo a step that left the stable wing
        with the branch search.  ``"branch"``: plain warm-started continuation.
    progress : bool
        Show a tqdm bar.
    jump_tolerance : float
        A step whose segment angles move by more than this (radians) while the
        parameter moves by one step counts as a jump.

    Returns
    -------
    Series

    Examples
    --------
    >>> import wingopt
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> sweep = wingopt.series(wingopt.Scene(stiffness=k, force=1.0), "force", [1.0, 1.1, 1.2], 100)
    >>> sweep.success, sweep.status.name
    (True, 'SUCCESS')
    >>> [round(sh.chord, 3) for sh in sweep.shapes]     # a larger force pinches the chord
    [0.262, 0.168, 0.097]
    """
    scene = as_scene("scene", scene)
    if parameter not in PARAMETERS:
        raise ValueError(f"parameter must be one of {PARAMETERS}, got {parameter!r}")
    if follow not in ("wing", "branch"):
        raise ValueError(f"follow must be 'wing' or 'branch', got {follow!r}")
    values = np.atleast_1d(np.asarray(values, dtype=float))
    if values.ndim != 1 or values.size == 0 or not np.all(np.isfinite(values)):
        raise ValueError("values must be a non-empty 1-D array of finite numbers")
    if parameter == "chord" and scene.control == "load":
        log.debug("chord series: displacement control")
    shapes, events = [], []
    prev = initial
    for i, v in enumerate(
        tqdm(values, desc=f"{parameter} series", disable=not progress, leave=False)
    ):
        sc = _scene_at(scene, parameter, float(v))
        sh = solve(sc, segments, initial=prev, **solve_options)
        if (
            prev is not None
            and sc.control == "load"
            and follow == "wing"
            and not (
                sh.success
                and sh.branch == "wing"
                and sh.stable is not False
                and np.sign(sh.area) == np.sign(prev.area)
                and _jump(sh, prev) <= jump_tolerance
            )
        ):
            landed = sh.branch if sh.success else "no convergence"
            sh = solve(sc, segments, **solve_options)
            if prev.branch == "wing" and prev.stable:
                events.append(
                    {
                        "kind": "fold",
                        "index": i,
                        "value": float(v),
                        "detail": f"the wing branch ended: the warm start landed on '{landed}'; "
                        f"the branch search returned '{sh.branch}' (stable={sh.stable})",
                    }
                )
        if not sh.converged:
            events.append({"kind": "failed", "index": i, "value": float(v), "detail": sh.message})
        if shapes:
            last = shapes[-1]
            if sh.stable != last.stable:
                events.append(
                    {
                        "kind": "stability change",
                        "index": i,
                        "value": float(v),
                        "detail": f"stable {last.stable} -> {sh.stable}",
                    }
                )
            jump = _jump(sh, last)
            if sh.branch != last.branch or jump > jump_tolerance:
                events.append(
                    {
                        "kind": "branch jump",
                        "index": i,
                        "value": float(v),
                        "detail": f"{last.branch} -> {sh.branch}, max angle change {jump:.3g} rad",
                    }
                )
            if parameter == "chord" and len(shapes) >= 2:
                f0, f1, f2 = shapes[-2].force, last.force, sh.force
                if (f1 - f0) * (f2 - f1) < 0:
                    events.append(
                        {
                            "kind": "fold",
                            "index": i - 1,
                            "value": float(values[i - 1]),
                            "detail": f"force extremum F = {f1:.6g} along the chord series",
                        }
                    )
        if sh.converged:
            prev = sh
        shapes.append(sh)
    for e in events:
        log.info("series event: %s", e)
    return Series.of(parameter, values, shapes, events)
