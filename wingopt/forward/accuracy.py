"""Accuracy-driven solves: :func:`solve_to_tolerance` chooses N for a target shape error.

The result is sixth-order Richardson on N, 2N, 4N with an error estimate from
a fourth level 8N (:mod:`.richardson`, which also holds ``scheme="richardson"``,
:func:`solve_richardson`); N comes from the rules of :mod:`.tolerance_plan` and
is raised until the estimate meets the requested tolerance.  The pinned-pinned
p = 0 load-control model takes a lean path (one stacked Newton solve of the
four levels, their values computed on the stacked arrays); every other case,
and every case the lean path declines, takes the general path
(:func:`general_tolerance_solve`: per-level Shapes, IPOPT where Newton declines).

The public names of the two helper modules are importable from here too.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time

import numpy as np

from ..discretisation.midpoint import grid, pack, scene_joint_stiffness
from ..model.scene import NondimensionalScene, Scene, nondimensional_of
from ..results.shape import Shape, segments_cross
from ..results.status import Status
from ..solvers import newton
from ..solvers.options import SolverOptions
from ..solvers.raw import RawSolution
from .assemble import build_shape, check_segments, model_spec, residuals
from .branches import scan_single_wing, scan_stable_wing
from .classify import branch_label, crosses_itself
from .richardson import (
    COARSE_SEARCH_SEGMENTS,
    NEWTON_STATUSES,
    SHARP_SAFETY,
    assess_stability,
    coarse_wing,
    extrapolate_sharp,
    levels_consistent,
    newton_applies,
    solve_levels,
    solve_richardson,
    with_branch,
)
from .single import solve_midpoint
from .tolerance_plan import (
    PLAN_AIM,
    TolerancePlan,
    grid_alignment,
    plan_samples,
    planned_segments,
    tolerance_levels,
)

__all__ = [
    "solve_richardson",
    "solve_to_tolerance",
    "general_tolerance_solve",
    "grid_alignment",
    "tolerance_levels",
    "TolerancePlan",
    "extrapolate_sharp",
    "planned_segments",
    "newton_applies",
    "with_branch",
    "shooting_scan_level",
    "PLAN_AIM",
    "COARSE_SEARCH_SEGMENTS",
    "SHOOTING_SCAN_SEGMENTS",
    "SINGLE_SCAN_SEGMENTS",
    "NEWTON_STATUSES",
]


log = logging.getLogger(__name__)

_max = np.maximum.reduce  # ndarray.max without its Python-level wrapper (the same reduction)
try:  # np.interp's own routine for real samples, without its Python-level wrapper (the same values)
    from numpy._core.multiarray import interp as _interp
except ImportError:  # pragma: no cover - another numpy layout
    _interp = np.interp


#: the lean first solve's shooting scans: a coarse one of at least SINGLE_SCAN_SEGMENTS segments,
#: then, where it does not find exactly one root, one of at least SHOOTING_SCAN_SEGMENTS
SHOOTING_SCAN_SEGMENTS = 32
SINGLE_SCAN_SEGMENTS = 16


def shooting_scan_level(levels: tuple, floor: int = SHOOTING_SCAN_SEGMENTS) -> int:
    """The resolution of the lean branch scan: the coarsest level from ``floor`` up to
    ``COARSE_SEARCH_SEGMENTS`` (its stiffness is already sampled), else ``floor``."""
    return min([m for m in levels if floor <= m <= COARSE_SEARCH_SEGMENTS], default=floor)


def _lerp(x: np.ndarray, xp: np.ndarray, fp) -> np.ndarray:
    """``np.interp(x, xp, fp)``: for real ``fp`` by its compiled routine directly (the same values)."""
    fp = np.asarray(fp)
    return np.interp(x, xp, fp) if fp.dtype.kind == "c" else _interp(x, xp, fp)


def _resample(src: np.ndarray, src_n: int, m: int) -> np.ndarray:
    """Segment angles on m segments from angles on ``src_n`` (the same as :func:`initial_angles` does)."""
    if m == src_n:
        return np.asarray(src, float).copy()
    return _lerp((np.arange(m) + 0.5) / m, (np.arange(src_n) + 0.5) / src_n, src)


def _stacked_start(src: np.ndarray, src_n: int, ms: tuple, known: dict, stack=None) -> np.ndarray:
    """The stacked Newton start on the levels ``ms``: ``known[m]`` where given, else :func:`_resample`
    of ``src`` -- those by one interpolation at the midpoints of all of them (the same values:
    the interpolation is pointwise, and exact at the source's own midpoints).  ``stack``, the
    levels' :class:`~wingopt.solvers.newton.PinnedLevels`, gives the midpoints (j + 0.5) / N_k
    of all levels in one division."""
    if known:
        return np.concatenate([known[m] if m in known else _resample(src, src_n, m) for m in ms])
    if stack is None:
        mids = np.concatenate([(np.arange(m) + 0.5) / m for m in ms])
    else:
        # (each unknown's index j in its level as a double, i - start: exact, the value that the
        # int stack.local + 0.5 casts)
        level = stack.level
        mids = (np.arange(stack.ntot, dtype=float) - stack.starts_float[level] + 0.5) / (
            stack.ns_float[level]
        )
    xp = (np.arange(src_n, dtype=float) + 0.5) / float(src_n)  # (the ints' doubles + 0.5)
    return _lerp(mids, xp, src)


class _LeanLevels:
    """The values of the stacked levels N, 2N, 4N, 8N of one lean Newton solve (nondimensional, then scaled).

    Built from :class:`~wingopt.solvers.newton.PinnedLevels` and its converged
    angles: the node positions and angles of every level, and per level the
    scalars, the branch label and the area sign -- all by a few calls on the
    stacked arrays, with the same formulas as :func:`~.assemble.level_values`
    (positions and angles agree to the last bit, scalars to round-off).
    """

    def __init__(
        self, stack, theta: np.ndarray, lam: np.ndarray, scene: Scene, nd: NondimensionalScene
    ):
        ms, off = stack.segments, stack.offsets
        K = len(ms)
        self.stack, self.theta, self.lam, self.scene = stack, theta, lam, scene
        layout = stack.layout
        mean = np.add.reduceat(theta, stack.starts) / stack.ns_float
        th = theta
        if (
            _max(np.abs(mean)) > math.pi
        ):  # a level turned by whole turns (as level_values undoes it)
            turns = np.round(mean / (2 * math.pi)) if np.all(np.isfinite(mean)) else np.zeros(K)
            th = theta - (2 * math.pi) * turns[stack.level]
        self.th = th
        # nodes: per-level cumulative sums of h cos, h sin into one (2, N_total + K) array
        L = scene.length
        hcs = np.empty((2, stack.ntot))
        np.multiply(stack.h, np.cos(theta), out=hcs[0])
        np.multiply(stack.h, np.sin(theta), out=hcs[1])
        xy = np.zeros((2, stack.ntot + K))
        node0 = layout.node0  # first node of each level (and the end)
        mid = 0.5 * (th[1:] + th[:-1])
        phi = np.empty(stack.ntot + K)  # node angles (node_angles, pinned ends)
        for k in range(K):
            a, b, p = off[k], off[k + 1], node0[k]
            hcs[:, a:b].cumsum(axis=1, out=xy[:, p + 1 : p + 1 + b - a])
            phi[p + 1 : p + b - a] = mid[a : b - 1]
            # (plain floats: the same IEEE operations as on numpy scalars)
            t0, t1, u1, u0 = th.item(a), th.item(a + 1), th.item(b - 2), th.item(b - 1)
            phi[p] = t0 - (t1 - t0) / 8
            phi[p + b - a] = u0 + (u0 - u1) / 8
        self.xy, self.node0, self.phi = xy, node0, phi
        # dimensional positions and the node angles in one (3, N_total + K) array, so that one
        # Richardson combination serves both
        xyp = np.empty((3, xy.shape[1]))
        np.multiply(xy, L, out=xyp[:2])
        xyp[2] = phi
        self.xyp = xyp
        self.xyd = xyp[:2]
        # scalars per level (level_values' formulas; p = 0, load control)
        F = nd.force
        dth = th[1:] - th[:-1]
        bend = 0.5 * np.add.reduceat(stack.kin * dth * dth, stack.starts)
        seg_node = layout.seg_node  # node at the start of each segment
        area = 0.5 * np.add.reduceat(
            hcs[0] * xy[1, seg_node] - hcs[1] * xy[0, seg_node], stack.starts
        )
        ends = layout.ends
        chord = xy[0, ends]
        F0 = scene.force_unit
        # the six scalars per level in plain floats: the products the scaled (6, K) array had
        chord_l, area_l, bend_l = chord.tolist(), area.tolist(), bend.tolist()
        LL, FL = L * L, F0 * L
        self.scalars = [
            [F * F0] * K,
            [c * L for c in chord_l],
            [a * LL for a in area_l],
            [b * FL for b in bend_l],
            [(b + F * c) * FL for b, c in zip(bend_l, chord_l)],
            [v * F0 for v in lam.tolist()],
        ]
        # branch labels (classify) from per-level extremes
        nodes = layout.nodes
        ymax, ymin = np.maximum.reduceat(xy[1], nodes), np.minimum.reduceat(xy[1], nodes)
        turning = np.maximum.reduceat(phi, nodes) - np.minimum.reduceat(phi, nodes)
        max_cos = np.maximum.reduceat(np.cos(phi), nodes)
        # the crossing test on the nodes every level shares with the coarsest one (every
        # (N_k / N_0)-th node: the same points to the discretisation error), so it is run once,
        # on the coarsest level, for all four (segments_cross decimates long polylines likewise)
        a0, b1 = node0[0], node0[1]
        turning_l = turning.tolist()
        # (crosses_itself's own test of the turning, on the level's: the same extremes)
        crossed = turning_l[0] >= math.pi - 1e-12 and segments_cross(xy[0, a0:b1], xy[1, a0:b1])
        crossing = [crossed] * K
        self.branch = [
            branch_label(*v)
            for v in zip(
                ymax.tolist(),
                ymin.tolist(),
                turning_l,
                chord_l,
                max_cos.tolist(),
                area_l,
                crossing,
            )
        ]
        # np.sign of each area (NaN for NaN, which equals no sign)
        self.area_sign = [
            1.0 if a > 0 else -1.0 if a < 0 else 0.0 if a == 0 else math.nan for a in area_l
        ]

    def level_xy(self, k: int) -> np.ndarray:
        """Dimensional node positions (2, N_k + 1) of level k."""
        return self.xyd[:, self.node0[k] : self.node0[k + 1]]

    def level_xyp(self, k: int) -> np.ndarray:
        """Dimensional node positions and node angles (3, N_k + 1) of level k."""
        return self.xyp[:, self.node0[k] : self.node0[k + 1]]

    def level_phi(self, k: int) -> np.ndarray:
        return self.phi[self.node0[k] : self.node0[k + 1]]

    def level_theta(self, k: int) -> np.ndarray:
        return self.th[self.stack.offsets[k] : self.stack.offsets[k + 1]]

    def consistent(self, wing: bool) -> bool:
        """Every level on the finest level's branch (a wing, if ``wing``) with its area sign."""
        ref = "wing" if wing else self.branch[-1]
        last = self.area_sign[-1]
        return all(b == ref for b in self.branch) and all(a == last for a in self.area_sign)


def _richardson3(a, b, c):
    """R2 and R1 of three levels' values at common points: (16 R1 - R0) / 15 and (4 c - b) / 3.

    (The constants are floats: on arrays numpy casts an int to the same double, but finds its
    loop for a Python float, which other array operations of a solve have looked up already.)
    """
    r0 = (4.0 * b - a) / 3.0
    r1 = (4.0 * c - b) / 3.0
    return (16.0 * r1 - r0) / 15.0, r1


def _lean_estimate(lv: _LeanLevels):
    """(R2 positions (2, N+1), R2 node angles, R2 scalars, estimate) as :func:`extrapolate_sharp` has them."""
    q0, q1, q2 = (lv.level_xyp(k) for k in range(3))
    p1, p2, p3 = q1[:2], q2[:2], lv.level_xy(3)
    # positions and node angles in one combination (the same formulas, row by row)
    r2p, r1p = _richardson3(q0, q1[:, ::2], q2[:, ::4])
    r2, phi = r2p[:2], r2p[2]
    d = r2 - r1p[:2]
    d_r1 = float(_max(np.hypot(d[0], d[1])))
    r2f, r1f = _richardson3(p1, p2[:, ::2], p3[:, ::4])
    d = r2f - r1f
    d_r1_fine = float(_max(np.hypot(d[0], d[1])))
    d = r2 - r2f[:, ::2]
    dd = float(_max(np.hypot(d[0], d[1])))
    rho = d_r1 / d_r1_fine if d_r1_fine > 0 else math.inf
    est = SHARP_SAFETY * dd if rho >= 4.0 else max(SHARP_SAFETY * dd, d_r1)
    # the six scalars in plain floats: the same formulas as _richardson3, so the same values
    scalars = [_richardson3(row[0], row[1], row[2])[0] for row in lv.scalars]
    return r2, phi, scalars, est


def _lean_tolerance_solve(
    scene: Scene,
    nd: NondimensionalScene,
    plan: TolerancePlan,
    n: int,
    initial,
    max_segments: int,
    probe=None,
):
    """The accuracy-driven solve of the pinned-pinned p = 0 load-control model by the lean path, or None.

    A first solve (``initial`` None) starts from a lean branch scan on at least
    ``SINGLE_SCAN_SEGMENTS`` segments (:func:`~.branches.scan_single_wing`: its one root),
    else on at least ``SHOOTING_SCAN_SEGMENTS`` (:func:`~.branches.scan_stable_wing`); a
    warm solve from a converged ``initial`` Shape (its level angles where it
    has them).  The four levels are solved by one stacked Newton solve
    (:class:`~wingopt.solvers.newton.PinnedLevels`), their values computed
    on the stacked arrays (:class:`_LeanLevels`), re-planned from the sharp
    estimate until it meets the tolerance; the finest level is classified once
    and one Shape is built.  The result is the discrete solution, N and error
    estimate the general path computes (same levels, same formulas), with the
    same fields.  None -- the caller then runs the general path, which reports
    saddles, missing wings and failures -- when the scan finds no stable wing,
    Newton fails, the levels disagree, the cap is reached or the finest level
    is not stable.  ``probe``: the joint-stiffness cache key's samples of the
    scene's profile, when the caller has them (see
    :func:`~wingopt.discretisation.midpoint.scene_joint_stiffness`).
    """
    nondimensional_of(scene, nd)
    t0 = time.perf_counter()
    L, F = scene.length, nd.force
    searched = initial is None
    ms = tolerance_levels(n)
    kappas = scene_joint_stiffness(scene, ms, probe)
    if searched:
        # a coarse scan first: one root on one side of its chord is the start; else the scan on
        # SHOOTING_SCAN_SEGMENTS or more tells several roots apart.  A single candidate is taken
        # unchecked: its levels are labelled and the finest classified below, and the path
        # declines as the scan would if it is no stable wing
        ns = shooting_scan_level(ms, SINGLE_SCAN_SEGMENTS)
        src = scan_single_wing(
            kappas[ms.index(ns)] if ns in ms else scene_joint_stiffness(scene, ns, probe), F
        )
        if src is None:
            ns = shooting_scan_level(ms)
            src = scan_stable_wing(
                kappas[ms.index(ns)] if ns in ms else scene_joint_stiffness(scene, ns, probe),
                F,
                checked=False,
            )
        if src is None:
            return None
        src_n, known = ns, {}
    else:
        src, src_n, known = (
            initial.segment_angle,
            initial.segments,
            initial._internals.level_angles or {},
        )
    while True:
        stack = newton.PinnedLevels(ms, kappas, F)
        theta, lam, it, status, ok = stack.solve(_stacked_start(src, src_n, ms, known, stack))
        if not ok:
            return None
        lv = _LeanLevels(stack, theta, lam, scene, nd)
        if not lv.consistent(wing=searched):
            return None
        xy, phi, scalars, est = _lean_estimate(lv)
        rel = est / L
        if rel <= plan.tolerance:
            break
        n_next = plan.next_segments(n, rel, True)
        if tolerance_levels(n_next)[-1] > max_segments:
            return None
        n, src_n, src, known = n_next, ms[-1], theta[stack.offsets[-2] :], {}
        ms = tolerance_levels(n)
        kappas = scene_joint_stiffness(scene, ms, probe)
    if stack.finest_inertia(theta, lam) != 0:
        return None
    a = stack.offsets[-2]
    nf = ms[-1]
    x_f, y_f = (
        lv.xy[0, lv.node0[3] : lv.node0[4]].copy(),
        lv.xy[1, lv.node0[3] : lv.node0[4]].copy(),
    )
    th_f = lv.level_theta(3)
    elapsed = time.perf_counter() - t0
    raw = RawSolution(
        theta=theta[a:].copy(),
        x=x_f,
        y=y_f,
        force=F,
        reaction=float(lam[-1]),
        objective=float("nan"),
        status=status,
        success=True,
        nit=it,
        wall_time=elapsed,
        multipliers=lam[-1:].copy(),
        parameters=pack(nd, kappas[-1]),
        spec=model_spec(nd, nf),
    )
    branch = lv.branch[-1]
    force, chord, area, bend, action, reaction = scalars
    x, y = xy[0], xy[1]
    msg = (
        f"{status}: {branch} equilibrium; Richardson on N = {n}, {2 * n}, {4 * n} (error estimate against "
        f"N = {2 * n}, {4 * n}, {8 * n}): {est:.2e}; result: stable {branch}"
    )
    return build_shape(
        scene,
        nd,
        raw,
        s=grid(L, n + 1),
        x=x,
        y=y,
        phi=phi,
        # (in units L = 1, F = 1 the joint samples themselves: a fresh array, x * 1 * 1 * 1 is x)
        kappa=(
            kappas[0]
            if L == 1.0 and scene.force_unit == 1.0
            else kappas[0] * scene.force_unit * L * L
        ),
        segment_angle=lv.level_theta(0).copy(),
        scalars=(force, chord, area, bend, action, reaction),
        status=Status.SUCCESS,
        message=msg,
        stability=(True, 0, float("nan")),
        branch=branch,
        self_intersecting=crosses_itself(x, y, phi),
        residuals=residuals(th_f, x_f, y_f, kappas[-1], nd, F, float(lam[-1])),
        segments=n,
        scheme="richardson",
        nit=4 * it,
        wall_time=elapsed,
        error_estimate=rel,
        level_angles={m: lv.level_theta(k).copy() for k, m in enumerate(ms)},
    )


def solve_to_tolerance(
    scene: Scene,
    tolerance: float,
    *,
    initial=None,
    options=None,
    start_segments: int = 8,
    max_segments: int = 40000,
    nd: NondimensionalScene | None = None,
) -> Shape:
    """Solve to a target max shape error (relative to the margin length).

    Parameters
    ----------
    scene : Scene
    tolerance : float
        Target max |r - r_exact| / L over the nodes, in [1e-13, 1).
    initial : Shape, optional
        Warm start.  A previous tolerance solve also passes on its resolution,
        so a sweep does not search for N again at every step.
    start_segments, max_segments : int
        The coarsest N tried and the cap on the finest level 4N.
    nd : NondimensionalScene, optional
        ``scene.nondimensional()``, when the caller has it (a solve nondimensionalises its
        scene once).

    Returns
    -------
    Shape
        Sixth-order Richardson result on N, 2N, 4N (N an even multiple of the
        breakpoint alignment, see :func:`grid_alignment`) with
        ``error_estimate`` (relative to L) from a fourth level 8N (see
        :func:`extrapolate_sharp`).  For breakpoints that fit no grid the
        second-order midpoint result is returned with its own estimate.
        ``success`` (and so ``converged``) is False, with a message, if the tolerance was
        not met within ``max_segments``.

    Notes
    -----
    A first solve takes N from a calibrated rule (against the smallest
    stiffness, see ``PLAN_A``), aiming the estimate at 0.8 of the tolerance,
    and re-plans from the estimate when it is missed.  For the pinned-pinned
    p = 0 load-control model with the default backend, first solves and solves
    from a converged Shape run the lean path :func:`_lean_tolerance_solve`;
    every other case, and every case it declines, takes the general path
    :func:`general_tolerance_solve` (the same N, levels and result).
    """
    plan = TolerancePlan.of(scene, tolerance, max_segments)
    nd = nondimensional_of(scene, nd)
    # a first solve samples kappa for its N plan; where the scene's profile is the nondimensional
    # one (L = 1, F0 = 1, a profile of length 1) those samples are its joint-stiffness cache key
    # too (the key's own points)
    samples = None
    if initial is None and plan.order == 4:
        # (start_segments checked before the profile is sampled, as first_segments checks it)
        check_segments(start_segments)
        samples = plan_samples(nd)
    n = plan.first_segments(nd, initial, start_segments, samples)
    if _lean_path_applies(nd, plan, n, initial, options):
        probe = (
            samples.tobytes()
            if samples is not None
            and nd.stiffness is scene.stiffness
            and scene.stiffness.length == 1.0
            else None
        )
        lean = _lean_tolerance_solve(scene, nd, plan, n, initial, max_segments, probe)
        if lean is not None:
            return lean
    return _general_tolerance_solve(
        scene, plan, nd, n, initial, options, start_segments, max_segments
    )


def general_tolerance_solve(
    scene: Scene,
    tolerance: float,
    *,
    initial=None,
    options=None,
    start_segments: int = 8,
    max_segments: int = 40000,
    nd: NondimensionalScene | None = None,
) -> Shape:
    """:func:`solve_to_tolerance` by its general path alone (any model and backend; no lean path).

    The same N, levels and result as :func:`solve_to_tolerance`, reached by
    per-level Shapes (and IPOPT where Newton declines): the independent code
    path that the lean paths are checked against.  Parameters as for
    :func:`solve_to_tolerance`.
    """
    plan = TolerancePlan.of(scene, tolerance, max_segments)
    nd = nondimensional_of(scene, nd)
    n = plan.first_segments(nd, initial, start_segments)
    return _general_tolerance_solve(
        scene, plan, nd, n, initial, options, start_segments, max_segments
    )


def _general_tolerance_solve(
    scene: Scene,
    plan: TolerancePlan,
    nd: NondimensionalScene,
    n: int,
    initial,
    options,
    start_segments: int,
    max_segments: int,
) -> Shape:
    """The general path of :func:`solve_to_tolerance` (any model and backend) from the base N ``n``."""
    nondimensional_of(scene, nd)
    # the backends in order: the default (Newton where it applies, IPOPT where it declines),
    # then IPOPT alone.  Newton is a root finder: it follows a saddle where IPOPT, a minimiser,
    # slides off it (and the coarse search's wing may not stay stable on the fine levels), so
    # unstable results are IPOPT's, exactly as with backend="ipopt"
    chain = [options]
    if newton_applies(options):
        chain.append(dataclasses.replace(options or SolverOptions(), backend="ipopt"))
    for opts in chain:
        levels = _LevelCache(scene, nd, opts)
        failed = levels.anchor(initial, plan.levels(n))
        if failed is not None:
            return failed
        shape = _refine_to_tolerance(
            levels, plan, n, searched=initial is None and nd.control == "load"
        )
        if shape is not None:
            return shape
    raise AssertionError("the IPOPT backend always returns a result")  # pragma: no cover


# ----------------------------------------------------------------------------- tolerance-solve steps
def _lean_path_applies(
    nd: NondimensionalScene, plan: TolerancePlan, n: int, initial, options
) -> bool:
    """Whether a solve may take :func:`_lean_tolerance_solve`: the pinned-pinned p = 0 load-control model
    with Newton, grid-aligned levels, and no start or a converged Shape as the start."""
    return (
        plan.order == 4
        and (initial is None or (isinstance(initial, Shape) and initial.converged))
        and newton_applies(options)
        and nd.pinned_pinned
        and nd.pressure == 0
        and nd.control == "load"
        and not nd.veins
        and tolerance_levels(n)[-1] <= plan.max_segments
    )


class _LevelCache:
    """The level Shapes of a tolerance solve by resolution, solved from one start (warm, or by branch search)."""

    def __init__(self, scene: Scene, nd: NondimensionalScene, options):
        nondimensional_of(scene, nd)
        self.scene, self.nd, self.options = scene, nd, options
        self.shapes = {}
        self.start, self.warm = None, True

    def anchor(self, initial, ms: tuple):
        """Set the start for the levels ``ms``: the failed search's Shape, else None.

        A converged ``initial`` is a sweep step (all levels in one warm solve).
        Otherwise the exact discrete branch search on a coarse level, where it
        applies and finds a stable wing, else one branch search (or a solve from
        the user's start) on the finest level.  A saddle cannot be warm-started
        with a minimiser (IPOPT would leave it): each level then repeats the
        branch search, which finds it by exact discrete shooting.
        """
        if isinstance(initial, Shape) and initial.converged:
            self.start, self.warm = initial, True
            return None
        anchor = coarse_wing(self.scene, self.nd, ms, self.options) if initial is None else None
        if anchor is None:
            anchor = solve_midpoint(
                self.scene,
                ms[-1],
                initial=initial,
                options=self.options,
                nd=self.nd,
                stability=initial is None,
            )
        if not anchor.converged:
            return anchor
        self.shapes[anchor.segments] = anchor
        self.start, self.warm = anchor, anchor.stable is not False
        return None

    def get(self, ms: tuple) -> list:
        """The Shapes on ``ms``: cached, else by one warm multi-level solve, else level by level."""
        cache = self.shapes
        if all(m in cache for m in ms):
            return [cache[m] for m in ms]
        if self.warm:
            got = solve_levels(self.scene, self.nd, tuple(ms), self.start, self.options)
            if all(sh.converged for sh in got):
                for m, sh in zip(ms, got):
                    cache.setdefault(m, sh)
                return [cache[m] for m in ms]
            if not cache:  # the warm start failed: fall back to the branch search
                anchor = solve_midpoint(self.scene, ms[-1], options=self.options, nd=self.nd)
                cache[anchor.segments] = anchor
                self.start, self.warm = anchor, anchor.stable is not False
                return self.get(ms)
        for m in ms:
            if m not in cache:
                cache[m] = (
                    solve_midpoint(
                        self.scene,
                        m,
                        initial=self.start,
                        options=self.options,
                        stability=False,
                        nd=self.nd,
                    )
                    if self.warm
                    else solve_midpoint(self.scene, m, options=self.options, nd=self.nd)
                )
        return [cache[m] for m in ms]


def _refine_to_tolerance(levels: _LevelCache, plan: TolerancePlan, n: int, searched: bool):
    """Raise N from ``n`` until the estimate meets the tolerance: the Shape, or None if Newton's levels are unstable."""
    L, cache, options = levels.scene.length, levels.shapes, levels.options
    while True:
        ms = plan.levels(n)
        shape, est = plan.extrapolate(levels.get(ms))
        shape = dataclasses.replace(
            shape,
            _internals=dataclasses.replace(
                shape._internals,
                level_angles={m: cache[m].segment_angle for m in ms if m in cache},
            ),
        )
        rel = est / L
        consistent = levels_consistent([cache[m] for m in ms if m in cache])
        log.debug("tolerance solve: N=%d estimate %.3g", n, rel)
        if consistent and rel <= plan.tolerance:
            return _accepted(shape, cache[ms[-1]], rel, options, searched)
        n_next = plan.next_segments(n, rel, consistent)
        if plan.levels(n_next)[-1] > plan.max_segments:
            shape = _finish(shape, cache[ms[-1]], rel, options, searched)
            return dataclasses.replace(
                shape,
                success=False,
                status=Status.TOLERANCE_NOT_MET,
                message=(
                    f"tolerance {plan.tolerance:g} not reached: estimate {rel:.2e} with N up to "
                    f"{ms[-1]} (max_segments={plan.max_segments})"
                ),
            )
        n = n_next


def _accepted(shape: Shape, finest: Shape, rel: float, options, searched: bool):
    """The finished result that met the tolerance, or None when its levels are Newton's and not stable."""
    shape = _finish(shape, finest, rel, options, searched)
    if newton_applies(options) and finest.solver_status.exact_root and not shape.stable:
        log.info(
            "tolerance solve: Newton levels unstable at N=%d; IPOPT takes over", finest.segments
        )
        return None
    return shape


def _finish(shape: Shape, finest: Shape, rel: float, options, searched: bool) -> Shape:
    if finest.unstable_directions < 0 and finest.converged:
        finest = assess_stability(finest, options)
    return with_branch(
        dataclasses.replace(
            shape,
            stable=finest.stable,
            unstable_directions=finest.unstable_directions,
            stability_eigenvalue=finest.stability_eigenvalue,
            error_estimate=rel,
        ),
        searched,
    )
