"""Accuracy-driven solves of pressure and clamped scenes without an IPOPT build.

:func:`solve_to_tolerance_lean` is the lean path of ``solve(scene, tolerance=e)``
for every scene except the pinned-pinned p = 0 model without veins (which has its own,
:func:`wingopt.forward.accuracy._lean_tolerance_solve`); scenes with veins take it too.  It uses the level set
N, 2N, 4N, 8N, the sharp Richardson estimate and the re-planning of
:mod:`.tolerance_plan` (the first N with the changes below), and solves the levels with
:func:`wingopt.solvers.polish` -- Newton on the exact
first-integral form of the same discrete equations as the IPOPT model, all
four levels in one triangular band solve per step.

Starts
------
- a sweep step (``initial`` a converged tolerance solve): the previous levels'
  angles, or the secant through the last two steps when ``initial`` recorded
  the start it came from (its :class:`~wingopt.results.SweepStart`) and the
  scene changed in the same one scalar (F, p, d or a clamp angle) both times
  -- one Newton iteration fewer (:func:`secant_prediction`);
- a first solve under load control: the branch search of
  :func:`~.branches.find_wing` for these scenes -- a displacement-control sweep
  of the chord from 0.97 L to 0.03 L (the same 32 chords), each F(d) = F
  crossing polished under load control, the stable wing of lowest action
  (self-crossing margins last) -- on a coarse level (the solve's own level with
  N in ``CHORD_SCAN_RANGE`` if it has one, else ``CHORD_SCAN_SEGMENTS`` segments), with all
  chords solved at once by Newton from plain arcs rather than one after the
  other by IPOPT.  The chords get ``SCAN_ITERATIONS`` (with veins ``VEIN_SCAN_ITERATIONS``)
  Newton steps (enough to place F(d) to about 1e-4 where the last step is below
  ``SCAN_STEP``; the crossings are polished to round-off afterwards); a crossing
  is taken between two such neighbouring chords on the same branch (angles
  within ``SCAN_JUMP``), and chords still moving bracket none.

Resolution: the accuracy module's plan and re-planning from the sharp
estimate, with two changes for first solves.  The calibrated rule was fitted
to pinned-pinned p = 0 scenes; clamped ends and pressure have smaller error
constants (the rule's N gave errors 15-30x below the tolerance on the
benchmark scenes), so a first solve starts at ``LEAN_PLAN`` times the rule's
N, and one whose estimate still lands more than ``OVERSHOOT`` times below the
tolerance is redone once on the N the estimate predicts for 0.8 of the
tolerance (kept only if that meets the tolerance too).  A low start costs
one more round, as in the general path.  Sweep steps keep their start's N.

Stability: on every level the parity of the reduced-Hessian inertia, from the
sign of the Newton Jacobian's determinant (which flips whenever one eigenvalue
of the reduced Hessian crosses zero), and on a first solve the inertia of the
coarsest level counted densely (:func:`wingopt.solvers.scene_newton.stability`).
A sweep step from a stable start relies on the determinant's sign alone -- the
test function of numerical continuation: a stability change within one step
flips it unless two eigenvalues cross zero in the same step (steps that move
the angles by more than ``CONTINUATION_STEP`` are counted densely).  A result is
only returned when every level is a stable wing; otherwise -- and whenever
Newton fails, the levels disagree or the search finds no stable wing --
:func:`solve_to_tolerance_lean` returns None and the caller takes the general
IPOPT path, which reports saddles, missing wings and failures.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time

import numpy as np

from ..discretisation.midpoint import pack, scene_joint_stiffness
from ..model.scene import NondimensionalScene, Scene, checked_nd, nondimensional_of
from ..results.shape import Shape, SweepStart
from ..solvers.scene_newton import polish, stability
from .assemble import LevelPlan, chord_table, crosses_itself, level_values, model_spec
from .branches import SWEEP_CHORDS, chord_crossings
from .richardson import newton_applies, with_branch
from .tolerance_plan import PLAN_AIM, TolerancePlan, planned_segments

__all__ = [
    "solve_to_tolerance_lean",
    "lean_applies",
    "scan_wing",
    "secant_prediction",
    "sweep_start_of",
    "CHORD_SCAN_SEGMENTS",
    "CHORD_SCAN_RANGE",
]

log = logging.getLogger(__name__)

CHORD_SCAN_SEGMENTS = 16  # resolution of the first solve's branch search ...
CHORD_SCAN_RANGE = (12, 24)  # ... or the solve's own level in this range, if it has one
SCAN_ITERATIONS = 3  # Newton iterations per chord; the crossings are polished afterwards
VEIN_SCAN_ITERATIONS = 6  # ... with veins (the plain arcs ignore them, so they start further off)
SCAN_STEP = 5e-3  # a chord whose last Newton step was longer (radians) brackets no crossing
LEAN_PLAN = (
    0.8  # first solves start at this fraction of the calibrated rule's N (see module docstring)
)
CONTINUATION_STEP = (
    0.25  # a sweep step moving the angles further (radians) has its inertia counted densely
)
OVERSHOOT = (
    10.0  # a first solve whose estimate is this far below the tolerance is redone on a coarser N
)
SCAN_JUMP = (
    0.6  # neighbouring chords whose angles differ by more (radians) are on different branches
)


def lean_applies(nd: NondimensionalScene, initial, options) -> bool:
    """Whether :func:`solve_to_tolerance_lean` may try ``nd`` (nondimensional) with this start and options.

    Not the pinned-pinned p = 0 model without veins (the accuracy module's own fast path);
    only the default backend; a first solve under load control, or a sweep
    step from a converged tolerance solve.
    """
    checked_nd("nd", nd)
    if not newton_applies(options) or (nd.pinned_pinned and nd.pressure == 0 and not nd.veins):
        return False
    if initial is None:
        return nd.control == "load"
    return isinstance(initial, Shape) and initial.converged and initial.scheme == "richardson"


def _unit_arcs(nd: NondimensionalScene, chords: np.ndarray, segments: int) -> np.ndarray:
    """:func:`~.assemble.arc_guess` for many chords at once, shape (len(chords), N)."""
    grid, table = chord_table()
    a = np.interp(-chords, -table, grid)[:, None]
    mid = ((np.arange(segments) + 0.5) / segments)[None, :]
    th = a * np.cos(math.pi * mid)
    if nd.start == "clamped":
        th = th + (nd.start_angle - a) * (1 - mid) ** 2
    if nd.end == "clamped":
        th = th + (nd.end_angle + a) * mid**2
    return th


def _dense_unstable(raw) -> int:
    return stability(raw)[0]


def scan_wing(
    scene: Scene,
    nd: NondimensionalScene,
    segments: int = CHORD_SCAN_SEGMENTS,
    polish_single: bool = True,
):
    """The stable wing of a load-control scene on ``segments`` segments, or None.

    The vectorised chord sweep described in the module docstring.  With
    ``polish_single=False`` a single crossing is returned as its unpolished
    seed (the caller polishes it on its own levels and checks there that it is
    a stable wing); several crossings are always polished here to choose
    between them.

    Returns
    -------
    ndarray, shape (segments,), or None
        Segment angles of the stable wing of lowest action (self-crossing margins
        last), or None when the sweep finds no stable wing.
    """
    nondimensional_of(scene, nd)
    k = scene_joint_stiffness(scene, segments)
    nd_d = nd.replace(chord=float(SWEEP_CHORDS[0]))
    spec_d = model_spec(nd_d, segments)
    arcs = _unit_arcs(nd, SWEEP_CHORDS, segments)
    base = pack(nd_d, k)
    params = []
    for d in SWEEP_CHORDS:
        pr = base.copy()
        pr[segments + 3] = d
        params.append(pr)
    lanes = polish(
        [spec_d] * SWEEP_CHORDS.size,
        list(arcs),
        params,
        check=False,
        max_iterations=VEIN_SCAN_ITERATIONS if nd.veins else SCAN_ITERATIONS,
    )
    usable = lanes.level_success | (lanes.last_step < SCAN_STEP)
    thetas = [lanes.theta(i) for i in range(SWEEP_CHORDS.size)]
    # a crossing needs two (nearly) solved neighbours on one branch (angles within SCAN_JUMP)
    linked = [
        bool(usable[i] and usable[i + 1])
        and not np.max(np.abs(thetas[i + 1] - thetas[i])) > SCAN_JUMP
        for i in range(SWEEP_CHORDS.size - 1)
    ]
    seeds = [th for _, th in chord_crossings(SWEEP_CHORDS, lanes.forces, thetas, nd.force, linked)]
    if not seeds:
        return None
    if len(seeds) == 1 and not polish_single:
        return seeds[0]
    spec = model_spec(nd, segments)
    prm = pack(nd, k)
    polished = polish([spec] * len(seeds), seeds, [prm] * len(seeds), check=False)
    best = []
    for r, parity in zip(polished.raws, polished.stable_parity):
        if not r.success:
            continue
        lv = level_values(r, nd, scene, k)
        if lv.branch != "wing" or not parity or _dense_unstable(r) != 0:
            continue
        best.append((crosses_itself(r.x, r.y, lv.phi), lv.action, r.theta))
    if not best:
        return None
    best.sort(key=lambda b: (b[0], b[1]))
    return best[0][2]


_SECANT_FIELDS = ("force", "pressure", "chord", "start_angle", "end_angle")


def sweep_start_of(initial) -> SweepStart | None:
    """The :class:`~wingopt.results.SweepStart` a solve from ``initial`` records (None for a first solve)."""
    if isinstance(initial, Shape) and initial._internals.level_angles and initial.scene is not None:
        return SweepStart(scene=initial.scene, level_angles=initial._internals.level_angles)
    return None


def secant_prediction(scene: Scene, initial: Shape):
    """Level angles for a sweep step by the secant through the last two steps, or None.

    Applies when ``initial`` is a tolerance solve that recorded its own start
    (its :class:`~wingopt.results.shape.ShapeInternals`), and the scene differs from
    both in the same one scalar (a sweep in F, p, d or a clamp angle); the
    prediction only changes Newton's start.

    Returns
    -------
    dict or None
        Resolution N -> predicted segment angles, shape (N,).
    """
    start = getattr(getattr(initial, "_internals", None), "sweep_start", None)
    if start is None or initial.scene is None or not initial._internals.level_angles:
        return None
    s0, s1 = start.scene, initial.scene
    changed = [f for f in _SECANT_FIELDS if getattr(s1, f) != getattr(scene, f)]
    if len(changed) != 1 or s0.stiffness is not s1.stiffness or s1.stiffness is not scene.stiffness:
        return None
    f = changed[0]
    others = [g for g in _SECANT_FIELDS if g != f]
    if any(getattr(s0, g) != getattr(s1, g) for g in others) or (s0.start, s0.end) != (
        scene.start,
        scene.end,
    ):
        return None
    v0, v1, v2 = getattr(s0, f), getattr(s1, f), getattr(scene, f)
    if v0 is None or v1 is None or v2 is None or v1 == v0:
        return None
    ratio = (v2 - v1) / (v1 - v0)
    if not (0 < ratio <= 2):
        return None
    a0, a1 = start.level_angles, initial._internals.level_angles
    out = {}
    for m, t1 in a1.items():
        t0 = a0.get(m)
        if t0 is None or t0.size != t1.size:
            return None
        out[m] = t1 + ratio * (t1 - t0)
    return out


def _interp(theta: np.ndarray, m: int) -> np.ndarray:
    n = theta.size
    if n == m:
        return theta
    return np.interp((np.arange(m) + 0.5) / m, (np.arange(n) + 0.5) / n, theta)


def solve_to_tolerance_lean(
    scene: Scene,
    tolerance: float,
    *,
    initial=None,
    options=None,
    start_segments: int = 8,
    max_segments: int = 40000,
    nd: NondimensionalScene | None = None,
) -> Shape | None:
    """``solve_to_tolerance`` for pressure and clamped scenes by Newton, or None (take the general path).

    Parameters
    ----------
    scene : Scene
    tolerance : float
        Target max |r - r_exact| / L over the nodes, in [1e-13, 1).
    initial : Shape, optional
        A converged tolerance solve to start from (a sweep step).
    options : SolverOptions, optional
        Only the default backend takes this path.
    start_segments, max_segments : int
        As for :func:`wingopt.forward.accuracy.solve_to_tolerance`.
    nd : NondimensionalScene, optional
        ``scene.nondimensional()``, when the caller has it (a solve nondimensionalises its
        scene once).

    Returns
    -------
    Shape or None
        Sixth-order Richardson result with the sharp ``error_estimate``, as the
        general path computes it (same levels, estimate and re-planning; the
        levels solved by Newton), except that a first solve far more accurate
        than asked is redone on a coarser N (see module docstring); stable
        wing only.  None when this path does not apply or declines.
    """
    nd = nondimensional_of(scene, nd)
    # declined before the plan is built: the other paths check the tolerance
    if not lean_applies(nd, initial, options):
        return None
    plan = TolerancePlan.of(scene, tolerance, max_segments)
    # grid-aligned levels (Richardson); with veins off every grid also second order (the Hessian stays O(N))
    if not (plan.order == 4 or (plan.order == 2 and nd.veins and not nd.pressure)):
        return None
    t_start = time.perf_counter()
    L = scene.length
    n = plan.first_segments(nd, initial, start_segments)
    n_min = max(plan.up(8), plan.up(start_segments))
    if initial is None and plan.order == 4:
        n = max(n_min, plan.up(LEAN_PLAN * planned_segments(nd, plan.tolerance)))
    if plan.levels(n)[-1] > max_segments:
        return None
    searched = initial is None
    if searched:
        levels = plan.levels(n)
        # the scan on a level of the solve where one is coarse enough, else CHORD_SCAN_SEGMENTS; kappa sampled
        # once on the finest grid for all of them (when nested)
        scan_n = next(
            (m for m in levels if CHORD_SCAN_RANGE[0] <= m <= CHORD_SCAN_RANGE[1]),
            CHORD_SCAN_SEGMENTS,
        )
        scene_joint_stiffness(scene, levels if scan_n in levels else levels + (scan_n,))
        src = scan_wing(scene, nd, scan_n, polish_single=False)
        if src is None:
            log.debug(
                "lean tolerance solve: no stable wing in the coarse chord sweep; general path"
            )
            return None
        known, secant = {}, False
    else:
        known = secant_prediction(scene, initial)
        secant = known is not None
        if not secant:
            known = dict(initial._internals.level_angles or {})
        src = np.asarray(initial.segment_angle, dtype=float)
    kept = None  # an accepted result while a coarser N is tried (first solves that overshoot)
    while True:
        ms = plan.levels(n)
        round_ = LevelPlan.of(
            scene,
            nd,
            ms,
            [known[m] if m in known and known[m].size == m else _interp(src, m) for m in ms],
        )
        levels = round_.polish()
        if secant and not levels.success:
            # the secant prediction misled Newton: start again from the previous solution itself
            known, secant = dict(initial._internals.level_angles or {}), False
            round_ = round_.with_starts(
                [known[m] if m in known and known[m].size == m else _interp(src, m) for m in ms]
            )
            levels = round_.polish()
        raws = levels.raws
        got = None
        if levels.success:
            got = round_.results(raws)
            if not all(
                g.branch == "wing" and np.sign(g.area) == np.sign(got[-1].area) for g in got
            ):
                got = None
        else:
            log.debug(
                "lean tolerance solve: Newton failed on %s (%s)", ms, [str(r.status) for r in raws]
            )
        if got is None:
            if kept is None:
                return None  # the general path takes over
            ms, levels, got, shape, rel = kept
            break
        shape, est = plan.extrapolate(got)
        rel = est / L
        if rel <= plan.tolerance:
            rate = 6 if plan.order == 4 else 2  # the error's order in 1/N
            n_down = plan.up(
                max(n_min, n * (rel / (PLAN_AIM * plan.tolerance)) ** (1 / rate) * 1.02)
            )
            if searched and kept is None and rel < plan.tolerance / OVERSHOOT and n_down < n:
                # far more accurate than asked: the planning rule's N is too fine for this scene
                kept = (ms, levels, got, shape, rel)
                n, known, src, secant = n_down, {}, raws[-1].theta, False
                continue
            break
        if kept is not None:  # the coarser N missed the tolerance: keep the accepted result
            ms, levels, got, shape, rel = kept
            break
        n_next = plan.next_segments(n, rel, True)
        if plan.levels(n_next)[-1] > max_segments:
            return None
        n, known, src, secant = n_next, {}, raws[-1].theta, False
    raws = levels.raws
    if not levels.stable_parity.all():
        log.debug("lean tolerance solve: a level is not stable (Jacobian sign); general path")
        return None
    # a sweep step from a stable start: the determinant's sign on every level is the continuation test
    # (an eigenvalue crossing zero flips it); a first solve counts the inertia densely on N
    prev = None if searched else initial.scene
    continued = (
        prev is not None
        and initial.stable is True
        and initial.unstable_directions == 0
        and (prev.start, prev.end, prev.control) == (scene.start, scene.end, scene.control)
        and float(
            np.max(np.abs(raws[0].theta - _interp(np.asarray(initial.segment_angle, float), ms[0])))
        )
        < CONTINUATION_STEP
    )
    if not continued and _dense_unstable(raws[0]) != 0:
        return None
    how = (
        "parity on every level, continued from a stable start"
        if continued
        else f"reduced-Hessian inertia on N = {ms[0]}, its parity on every level"
    )
    shape = dataclasses.replace(
        shape,
        stable=True,
        unstable_directions=0,
        stability_eigenvalue=float("nan"),
        error_estimate=rel,
        wall_time=time.perf_counter() - t_start,
        message=f"{shape.message}; levels by Newton on the first-integral equations; stable ({how})",
        _internals=dataclasses.replace(
            shape._internals,
            level_angles={g.segments: g.segment_angle for g in got},
            sweep_start=sweep_start_of(initial),
        ),
    )
    return with_branch(shape, searched=searched)
