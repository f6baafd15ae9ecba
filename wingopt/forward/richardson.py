"""Richardson levels: the midpoint scheme solved on N, 2N, 4N (and 8N) and extrapolated.

The midpoint-segment scheme's node positions have an error expansion in even
powers of h = 1/N for smooth kappa (and for kappa with jumps once the harmonic
dual-cell average is used and the jumps sit on the joints of every level).
With solutions on N, 2N and 4N segments, at the N + 1 coarse nodes,

    R1 = (4 r_4N - r_2N) / 3,   R0 = (4 r_2N - r_N) / 3      (fourth order)
    R2 = (16 R1 - R0) / 15                                   (sixth order)

``scheme="richardson"`` (:func:`solve_richardson`) returns R2 with the error
estimate max |R2 - R1|, which bounds R2's error when the expansion holds (it is
R1's error to leading order).  The levels are solved together, warm-started
from one of them (by Newton on the analytic KKT system where it applies, else
by one multi-level IPOPT problem).  :func:`extrapolate_sharp` adds a fourth
level 8N for the sharper estimate of the tolerance solve
(:mod:`.accuracy`); breakpoints that fit no grid get the second-order result
with its own estimate.
"""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np

from ..model.scene import NondimensionalScene, Scene, nondimensional_of
from ..results.shape import Shape
from ..results.status import EXACT_ROOTS, Status, succeeded
from ..solvers import newton
from ..solvers.ipopt import get_bundle, get_nlp
from ..solvers.options import SolverOptions
from .assemble import LevelPlan, check_segments, initial_angles, model_spec
from .branches import find_wing
from .classify import classify, crosses_itself, search_status
from .single import solve_midpoint

__all__ = [
    "solve_richardson",
    "assess_stability",
    "coarse_wing",
    "levels_consistent",
    "solve_levels",
    "second_order",
    "extrapolate_sharp",
    "newton_applies",
    "with_branch",
    "COARSE_SEARCH_SEGMENTS",
    "NEWTON_STATUSES",
    "SHARP_SAFETY",
]

log = logging.getLogger(__name__)


COARSE_SEARCH_SEGMENTS = (
    64  # the exact discrete branch search runs on the finest level up to this resolution
)
#: Solver statuses of an exact root of the discrete equations (``SolverStatus.exact_root``).
NEWTON_STATUSES = EXACT_ROOTS


def _extrapolate(
    coarse: Shape, mid: Shape, fine: Shape, base: Shape | None = None
) -> tuple[Shape, float]:
    """R2 and max |R2 - R1| from three levels; the result is ``base`` (default ``fine``, a Shape) updated."""
    base = fine if base is None else base
    n = coarse.segments
    take2 = slice(None, None, 2)
    take4 = slice(None, None, 4)
    out = {}
    est = 0.0
    for name in ("x", "y", "phi"):
        a, b, c = getattr(coarse, name), getattr(mid, name)[take2], getattr(fine, name)[take4]
        r0 = (4 * b - a) / 3
        r1 = (4 * c - b) / 3
        r2 = (16 * r1 - r0) / 15
        out[name] = r2
        if name != "phi":
            out["d" + name] = r2 - r1
    est = float(np.max(np.hypot(out["dx"], out["dy"])))
    scalars = {}
    for name in ("force", "chord", "area", "bending_energy", "action", "reaction"):
        a, b, c = getattr(coarse, name), getattr(mid, name), getattr(fine, name)
        r0, r1 = (4 * b - a) / 3, (4 * c - b) / 3
        scalars[name] = (16 * r1 - r0) / 15
    shape = dataclasses.replace(
        base,
        s=coarse.s.copy(),
        x=out["x"],
        y=out["y"],
        phi=out["phi"],
        kappa=coarse.kappa.copy(),
        segment_angle=coarse.segment_angle.copy(),
        segments=n,
        scheme="richardson",
        **_joint_status(base, (coarse, mid, fine)),
        nit=coarse.nit + mid.nit + fine.nit,
        wall_time=coarse.wall_time + mid.wall_time + fine.wall_time,
        error_estimate=est,
        self_intersecting=crosses_itself(out["x"], out["y"], out["phi"]),
        branch=classify(out["x"] / base.length, out["y"] / base.length, out["phi"]),
        message=f"{base.message}; Richardson on N = {n}, {2 * n}, {4 * n}, error estimate {est:.2e}",
        **scalars,
    )
    return shape, est


def _joint_status(base: Shape, levels) -> dict:
    """Status and success of a result extrapolated from ``levels``: the status of ``base``
    when every level is an equilibrium, else NOT_CONVERGED."""
    if all(sh.converged for sh in levels):
        return {"status": base.status, "success": base.success}
    return {"status": Status.NOT_CONVERGED, "success": False}


def newton_applies(options) -> bool:
    """Whether the Newton paths may answer: the default backend (``options`` None or ``backend="auto"``)."""
    return options is None or options.backend == "auto"


def assess_stability(shape: Shape, options) -> Shape:
    """The shape with the reduced-Hessian stability of a level solved with ``stability=False``."""
    raw = shape._internals.raw
    if raw is None or raw.spec is None or not raw.success:
        return shape
    if newton_applies(options) and newton.supports(raw.spec):
        n_neg, ev = newton.stability(raw)  # analytic Hessian: no IPOPT build for this level
    else:
        n_neg, ev = get_nlp(raw.spec, options or SolverOptions()).stability(raw)
    return dataclasses.replace(
        shape,
        stable=None if n_neg < 0 else n_neg == 0,
        unstable_directions=int(n_neg),
        stability_eigenvalue=ev,
    )


def levels_consistent(shapes) -> bool:
    ref = shapes[-1]
    return all(
        sh.converged and sh.branch == ref.branch and np.sign(sh.area) == np.sign(ref.area)
        for sh in shapes
    )


def solve_richardson(
    scene: Scene,
    segments: int,
    *,
    initial=None,
    options=None,
    nd: NondimensionalScene | None = None,
) -> Shape:
    """Sixth-order Richardson solve on ``segments``, 2x and 4x segments (see module docstring).

    The finest level is solved first (branch search under load control unless
    ``initial`` is given); the coarser levels start from it.  ``nd`` is
    ``scene.nondimensional()`` when the caller has it.
    """
    segments = check_segments(segments)
    nd = nondimensional_of(scene, nd)
    levels = (segments, 2 * segments, 4 * segments)
    shapes = _richardson_by_newton(scene, nd, levels, initial, options)
    if shapes is not None:
        coarse, mid, fine = shapes
    else:
        fine = solve_midpoint(scene, 4 * segments, initial=initial, options=options, nd=nd)
        if fine.converged and fine.stable is not False:
            coarse, mid, _ = solve_levels(scene, nd, levels, fine, options)
        else:  # a saddle (or a failure): re-find each level rather than let a minimiser leave it
            coarse, mid = (
                solve_midpoint(scene, m, options=options, stability=False, nd=nd)
                for m in levels[:2]
            )
    shape, _ = _extrapolate(coarse, mid, fine)
    shape = dataclasses.replace(
        shape,
        _internals=dataclasses.replace(
            shape._internals,
            level_angles={sh.segments: sh.segment_angle for sh in (coarse, mid, fine)},
        ),
    )
    if not levels_consistent([coarse, mid, fine]):
        return dataclasses.replace(
            shape,
            success=False,
            status=Status.LEVELS_DISAGREE,
            message="Richardson levels landed on different branches; refine segments",
        )
    return with_branch(shape, searched=initial is None and scene.control == "load")


def _richardson_by_newton(scene: Scene, nd: NondimensionalScene, levels: tuple, initial, options):
    """The three levels by Newton on the analytic KKT system, or None where that does not apply.

    It applies to the p = 0 model with the default backend, started from a
    converged Shape or (pinned-pinned, load control, no start) from the exact
    discrete branch search on a coarse level.  None also when Newton fails or
    the finest level is not stable: the caller then takes the IPOPT path.
    """
    if not (newton_applies(options) and newton.supports(model_spec(nd, levels[0]))):
        return None
    start = (
        initial
        if isinstance(initial, Shape) and initial.converged
        else (coarse_wing(scene, nd, levels, options) if initial is None else None)
    )
    if start is None:
        return None
    shapes = solve_levels(scene, nd, levels, start, options)
    if not all(sh.success and sh.solver_status.exact_root for sh in shapes):
        return None
    shapes[-1] = assess_stability(shapes[-1], options)
    if not shapes[-1].stable:  # unstable results are IPOPT's (see solve_to_tolerance)
        return None
    return shapes


def coarse_wing(scene: Scene, nd: NondimensionalScene, levels: tuple, options) -> Shape | None:
    """The stable wing from the exact discrete branch search on a coarse level, or None.

    Only for the pinned-pinned p = 0 load-control model with the default
    backend; the level is the finest of ``levels`` up to ``COARSE_SEARCH_SEGMENTS``.  No
    solver is built (roots classified by the analytic reduced Hessian).  None
    when the search finds no clear stable wing: the caller then searches on its
    finest level with IPOPT.
    """
    nondimensional_of(scene, nd)
    if not (
        newton_applies(options)
        and nd.pinned_pinned
        and nd.pressure == 0
        and nd.control == "load"
        and not nd.veins
    ):
        return None
    wing = find_wing(
        scene,
        max([m for m in levels if m <= COARSE_SEARCH_SEGMENTS], default=min(levels)),
        options,
        polish="newton",
        nd=nd,
    )
    return wing if wing.success and wing.stable and wing.branch == "wing" else None


def solve_levels(scene: Scene, nd: NondimensionalScene, ms: tuple, start: Shape, options) -> list:
    """Shapes on the resolutions ``ms``, warm-started from ``start``.

    By Newton on the analytic KKT system where it applies (all levels in one
    stacked solve), else -- and whenever Newton fails -- by one cached
    multi-level IPOPT problem.
    """
    nondimensional_of(scene, nd)
    known = start._internals.level_angles or {}
    plan = LevelPlan.of(
        scene,
        nd,
        ms,
        [known[m] if m in known else initial_angles(start, m, scene.length) for m in ms],
    )
    thetas, params = list(plan.thetas), list(plan.params)
    raws = None
    if newton_applies(options) and all(newton.supports(sp) for sp in plan.specs):
        raws = newton.solve_levels(plan.specs, thetas, params)
        if not all(r.success for r in raws):
            log.debug("Newton levels %s failed (%s); IPOPT takes over", ms, raws[0].status)
            raws = None
    if raws is None:
        raws = get_bundle(plan.specs, options or SolverOptions()).solve(thetas, params)
    # only the finest level becomes a full Shape (the result is built from it); the others
    # contribute their positions and scalars to the extrapolation
    return plan.results(raws)


def with_branch(shape: Shape, searched: bool = False) -> Shape:
    """The shape with its stability and branch stated at the end of its message.

    ``searched``: the result answers a load-control branch search, so its
    status says whether a stable wing was found (as :func:`~.branches.find_wing` does).
    """
    if not shape.converged:
        return shape
    kind = {True: "stable", False: "unstable", None: "unclassified"}[shape.stable]
    status = search_status(shape) if searched else shape.status
    return dataclasses.replace(
        shape,
        status=status,
        success=succeeded(status),
        message=f"{shape.message}; result: {kind} {shape.branch}",
    )


def second_order(mid: Shape, fine: Shape) -> tuple[Shape, float]:
    """The finest midpoint solution, with the conservative estimate max |r_4n - r_2n|."""
    dx = fine.x[::2] - mid.x
    dy = fine.y[::2] - mid.y
    est = float(np.max(np.hypot(dx, dy)))
    shape = dataclasses.replace(
        fine,
        error_estimate=est,
        message=(
            f"{fine.message}; stiffness breakpoints or vein junctions off the joints: second-order midpoint result on "
            f"N = {fine.segments}, error estimate max|r(N) - r(N/2)| = {est:.2e}"
        ),
    )
    return shape, est


def _r2_positions(coarse, mid, fine):
    """Sixth-order positions (x, y) at the coarse nodes and max |R2 - R1|."""
    out = []
    for name in ("x", "y"):
        a, b, c = getattr(coarse, name), getattr(mid, name)[::2], getattr(fine, name)[::4]
        r0, r1 = (4 * b - a) / 3, (4 * c - b) / 3
        r2 = (16 * r1 - r0) / 15
        out.append(r2)
        out.append(r2 - r1)
    return out[0], out[2], float(np.max(np.hypot(out[1], out[3])))


SHARP_SAFETY = 1.25  # the estimate is this times |R2(N) - R2(2N)|


def extrapolate_sharp(l0, l1, l2, l3) -> tuple[Shape, float]:
    """R2 on N, 2N, 4N (the result) with an error estimate from R2 on 2N, 4N, 8N.

    R2(N) - R2(2N) is R2(N)'s error up to R2(2N)'s, which is 64 times smaller
    in the asymptotic range, so 1.25 |R2(N) - R2(2N)| bounds R2(N)'s error as
    long as R2 gains at least 5x from N to 2N: a sharp estimate (about 1.25x
    the error), so a target is met without overshooting it.  It is used when
    the fourth-order differences |R2 - R1| fall from N to 2N (ratio >= 4; 16 in
    the asymptotic range); otherwise, where the levels are not yet converging
    (near buckling, say), the estimate is the larger of it and |R2 - R1| of N
    (R1's error, the estimate of ``scheme="richardson"``).
    """
    shape, d_r1 = _extrapolate(l0, l1, l2, base=l3)
    x2, y2, d_r1_fine = _r2_positions(l1, l2, l3)
    d = float(np.max(np.hypot(shape.x - x2[::2], shape.y - y2[::2])))
    rho = d_r1 / d_r1_fine if d_r1_fine > 0 else math.inf
    est = SHARP_SAFETY * d if rho >= 4.0 else max(SHARP_SAFETY * d, d_r1)
    n = l0.segments
    shape = dataclasses.replace(
        shape,
        error_estimate=est,
        wall_time=l0.wall_time + l1.wall_time + l2.wall_time + l3.wall_time,
        nit=l0.nit + l1.nit + l2.nit + l3.nit,
        **_joint_status(l3, (l0, l1, l2, l3)),
        message=(
            f"{l3.message}; Richardson on N = {n}, {2 * n}, {4 * n} (error estimate "
            f"against N = {2 * n}, {4 * n}, {8 * n}): {est:.2e}"
        ),
    )
    return shape, est
