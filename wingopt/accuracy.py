"""Higher order and accuracy-driven solves: Richardson extrapolation of the midpoint scheme.

The midpoint-segment scheme's node positions have an error expansion in even
powers of h = 1/N for smooth kappa (and for kappa with jumps once the harmonic
dual-cell average is used and the jumps sit on the joints of every level).
With solutions on N, 2N and 4N segments, at the N + 1 coarse nodes,

    R1 = (4 r_4N - r_2N) / 3,   R0 = (4 r_2N - r_N) / 3      (fourth order)
    R2 = (16 R1 - R0) / 15                                   (sixth order)

``scheme="richardson"`` returns R2 with the error estimate max |R2 - R1|,
which bounds R2's error when the expansion holds (it is R1's error to leading
order).  :func:`solve_to_tolerance` doubles N until that estimate meets the
requested tolerance.
"""
from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np

from .forward import check_segments, solve
from .scene import Scene
from .result import Shape, self_intersects

__all__ = ["solve_richardson", "solve_to_tolerance"]

log = logging.getLogger(__name__)


def _extrapolate(coarse: Shape, mid: Shape, fine: Shape) -> tuple[Shape, float]:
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
        fine, s=coarse.s.copy(), x=out["x"], y=out["y"], phi=out["phi"], kappa=coarse.kappa.copy(),
        segment_angle=coarse.segment_angle.copy(), segments=n, scheme="richardson",
        converged=coarse.converged and mid.converged and fine.converged,
        iterations=coarse.iterations + mid.iterations + fine.iterations,
        solve_time=coarse.solve_time + mid.solve_time + fine.solve_time,
        error_estimate=est, self_intersecting=self_intersects(out["x"], out["y"]),
        message=f"{fine.message}; Richardson on N = {n}, {2 * n}, {4 * n}, error estimate {est:.2e}",
        **scalars)
    return shape, est


def _assess_stability(shape: Shape, options) -> None:
    """Fill in the reduced-Hessian stability of a shape solved with ``stability=False``."""
    from .solver import SolverOptions, get_nlp
    raw = shape.raw
    if raw is None or raw.spec is None or not raw.success:
        return
    n_neg, ev = get_nlp(raw.spec, options or SolverOptions()).stability(raw)
    shape.stable = None if n_neg < 0 else n_neg == 0
    shape.unstable_directions, shape.stability_eigenvalue = int(n_neg), ev


def _levels_consistent(shapes) -> bool:
    ref = shapes[-1]
    return all(sh.converged and sh.branch == ref.branch and np.sign(sh.area) == np.sign(ref.area)
               for sh in shapes)


def solve_richardson(scene: Scene, segments: int, *, initial=None, strict=False, options=None) -> Shape:
    """Sixth-order Richardson solve on ``segments``, 2x and 4x segments (see module docstring).

    The finest level is solved first (branch search under load control unless
    ``initial`` is given); the coarser levels start from it.
    """
    segments = check_segments(segments)
    fine = solve(scene, 4 * segments, initial=initial, strict=strict, options=options)
    mid = solve(scene, 2 * segments, initial=fine, options=options, stability=False)
    coarse = solve(scene, segments, initial=fine, options=options, stability=False)
    shape, _ = _extrapolate(coarse, mid, fine)
    if not _levels_consistent([coarse, mid, fine]):
        shape.converged = False
        shape.message = "Richardson levels landed on different branches; refine segments"
    return shape


def solve_to_tolerance(scene: Scene, tolerance: float, *, initial=None, strict=False, options=None,
                       start_segments: int = 16, max_segments: int = 40000) -> Shape:
    """Solve to a target max shape error (relative to the margin length).

    Parameters
    ----------
    scene : Scene
    tolerance : float
        Target max |r - r_exact| / L over the nodes, in (1e-13, 1).
    start_segments, max_segments : int
        The coarsest N tried and the cap on the finest level 4N.

    Returns
    -------
    Shape
        Sixth-order Richardson result with ``error_estimate`` (relative to L).
        ``converged`` is False, with a message, if the tolerance was not met
        within ``max_segments``.
    """
    try:
        tolerance = float(tolerance)
    except (TypeError, ValueError):
        raise TypeError(f"tolerance must be a number, got {type(tolerance).__name__}") from None
    if not (1e-13 <= tolerance < 1):
        raise ValueError(f"tolerance must lie in [1e-13, 1), got {tolerance}")
    n = check_segments(start_segments)
    L = scene.length
    # one branch search at a resolution that resolves the shape, then warm starts
    # (a warm-started anchor skips the stability test: only the finest level's is reported,
    # and it is assessed once, after the loop; the branch search always classifies)
    anchor = solve(scene, max(64, 4 * n), initial=initial, strict=strict, options=options,
                   stability=initial is None)
    if not anchor.converged:
        return anchor
    cache = {anchor.segments: anchor}

    def level(m):
        if m not in cache:
            cache[m] = solve(scene, m, initial=anchor, options=options, stability=False)
        return cache[m]

    while True:
        shape, est = _extrapolate(level(n), level(2 * n), level(4 * n))
        rel = est / L
        consistent = _levels_consistent([cache[n], cache[2 * n], cache[4 * n]])
        log.debug("tolerance solve: N=%d estimate %.3g", n, rel)
        if consistent and rel <= tolerance:
            shape.error_estimate = rel
            finest = cache[4 * n]
            if finest.unstable_directions < 0 and finest.converged:
                _assess_stability(finest, options)
            shape.stable, shape.unstable_directions = finest.stable, finest.unstable_directions
            shape.stability_eigenvalue = finest.stability_eigenvalue
            return shape
        if 8 * n > max_segments:
            finest = cache[4 * n]
            if finest.unstable_directions < 0 and finest.converged:
                _assess_stability(finest, options)
            shape.stable, shape.unstable_directions = finest.stable, finest.unstable_directions
            shape.stability_eigenvalue = finest.stability_eigenvalue
            shape.error_estimate = rel
            shape.converged = False
            shape.message = (f"tolerance {tolerance:g} not reached: estimate {rel:.2e} with N up to "
                             f"{4 * n} (max_segments={max_segments})")
            if strict:
                from .forward import SolveError
                raise SolveError(shape.message)
            return shape
        n *= 2
