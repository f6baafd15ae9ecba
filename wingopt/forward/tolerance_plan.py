"""The resolution rules of a tolerance solve: grid alignment, the first N and the re-planned N.

A :class:`TolerancePlan` holds the checked tolerance, the grid alignment q of
the stiffness breakpoints and vein junctions (:func:`grid_alignment`), the
extrapolation order (4: Richardson on grid-aligned levels, :func:`tolerance_levels`;
2: the second-order midpoint result when no grid fits) and the cap on N.  The
first N comes from a calibrated rule (:func:`planned_segments`) or a previous
tolerance solve's resolution; a missed estimate re-plans N at the scheme's order.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..discretisation.midpoint import PROBE_POINTS
from ..model.scene import NondimensionalScene, Scene, checked_nd
from ..results.shape import Shape
from .assemble import check_segments
from .richardson import extrapolate_sharp, second_order

__all__ = [
    "TolerancePlan",
    "grid_alignment",
    "tolerance_levels",
    "planned_segments",
    "plan_samples",
    "PLAN_AIM",
]


def grid_alignment(scene: Scene, limit: int = 4096) -> int | None:
    """Smallest q such that every breakpoint of the stiffness and every vein junction sits on a joint when q divides N.

    1 for a profile without breakpoints; None if no q <= ``limit`` works
    (then Richardson's expansion does not hold and the tolerance solve falls
    back to the second-order scheme with its own error estimate).
    """
    if not scene.stiffness.breakpoints and not scene.veins:
        return 1
    bps = np.asarray(
        list(scene.stiffness.unit_breakpoints) + [v.s / scene.length for v in scene.veins],
        dtype=float,
    )
    for q in range(1, limit + 1):
        if np.all(np.abs(bps * q - np.round(bps * q)) < 1e-9 * q):
            return q
    return None


#: the calibrated planning rule of first solves: N = A (0.035 / kappa_min)^0.2 tol^-0.135
#: (nondimensional kappa), fitted to the N the estimate needs on the benchmark and test profiles
#: (A from 1.4 for a uniform kappa to 5 for the Fig. 5 profiles; the exponent of tol, 0.135 rather
#: than 1/6, because the error falls faster than N^-6 before the asymptotic range).  A low guess
#: costs one more Newton solve, a high one overshoots: A = 2.9 sits at the upper middle.
PLAN_A, PLAN_K, PLAN_KPOWER, PLAN_TPOWER = 2.9, 0.035, 0.2, 0.135
PLAN_AIM = 0.8  # re-planning aims the estimate at this fraction of the tolerance


#: where the rule samples the smallest stiffness: linspace(0, 1, 65) to the last bit, the points
#: of the joint-stiffness cache key (so that these samples can serve as a key)
_PLAN_GRID = PROBE_POINTS


def plan_samples(nd: NondimensionalScene) -> np.ndarray:
    """kappa(s) of ``nd`` as its profile gives it on the 65 points where :func:`planned_segments` samples it."""
    return np.asarray(checked_nd("nd", nd).stiffness.function(_PLAN_GRID), dtype=float)


def planned_segments(nd: NondimensionalScene, tolerance: float, samples=None) -> float:
    """N for a first solve at ``tolerance`` from the calibrated rule (see ``PLAN_A``).

    ``samples``: :func:`plan_samples` of ``nd``, when the caller has them.
    """
    checked_nd("nd", nd)
    if samples is None:
        samples = plan_samples(nd)
    kmin = float(np.minimum.reduce(samples, axis=None))  # (ndarray.min's reduction)
    return PLAN_A * (PLAN_K / kmin) ** PLAN_KPOWER * tolerance**-PLAN_TPOWER


def _next_segments(n: int, rel: float, tolerance: float, consistent: bool, up) -> int:
    """The next N after an estimate ``rel`` above ``tolerance`` at N (sixth order, aimed at PLAN_AIM)."""
    if not (consistent and np.isfinite(rel) and rel > 0):
        return up(2 * n)
    predicted = n * (rel / (PLAN_AIM * tolerance)) ** (1 / 6) * 1.02
    return up(max(predicted, n + 1))


def tolerance_levels(n: int) -> tuple:
    """The four resolutions N, 2N, 4N, 8N of a tolerance solve with base N (see :func:`extrapolate_sharp`)."""
    return (n, 2 * n, 4 * n, 8 * n)


def _checked_tolerance(tolerance) -> float:
    """The tolerance as a float in [1e-13, 1) (TypeError / ValueError otherwise)."""
    try:
        tolerance = float(tolerance)
    except (TypeError, ValueError):
        raise TypeError(f"tolerance must be a number, got {type(tolerance).__name__}") from None
    if not (1e-13 <= tolerance < 1):
        raise ValueError(f"tolerance must lie in [1e-13, 1), got {tolerance}")
    return tolerance


@dataclasses.dataclass(frozen=True)
class TolerancePlan:
    """The resolution rules of one tolerance solve: tolerance, grid alignment q, extrapolation order, cap."""

    tolerance: float
    q: int
    order: (
        int  # 4: Richardson on the grid-aligned levels; 2: second order (breakpoints off any grid)
    )
    max_segments: int

    @classmethod
    def of(cls, scene: Scene, tolerance, max_segments: int) -> TolerancePlan:
        """The plan of ``scene`` (tolerance checked)."""
        tolerance = _checked_tolerance(tolerance)
        q = grid_alignment(scene)
        return cls(tolerance, q or 1, 4 if q is not None else 2, max_segments)

    def up(self, m) -> int:
        """m rounded up to a multiple of q."""
        return int(self.q * math.ceil(m / self.q))

    def levels(self, n: int) -> tuple:
        """The resolutions solved for base N."""
        return tolerance_levels(n) if self.order == 4 else (2 * n, 4 * n)

    def extrapolate(self, shapes) -> tuple[Shape, float]:
        """(result, error estimate in the scene's length unit) from the level Shapes."""
        return extrapolate_sharp(*shapes) if self.order == 4 else second_order(*shapes)

    def first_segments(
        self, nd: NondimensionalScene, initial, start_segments: int, samples=None
    ) -> int:
        """The first base N: a previous tolerance solve's (scaled by its estimate), else the calibrated rule
        (``samples``: :func:`plan_samples` of ``nd``, when the caller has them)."""
        checked_nd("nd", nd)
        n = self.up(check_segments(start_segments))
        if (
            isinstance(initial, Shape)
            and initial.scheme == "richardson"
            and initial.segments % self.q == 0
        ):
            n = initial.segments
            est0 = initial.error_estimate / initial.length
            if np.isfinite(est0) and est0 > self.tolerance:
                n = self.up(n * (est0 / self.tolerance) ** (1 / self.order) * 1.1)
        elif initial is None:
            n = max(n, self.up(8))
            if self.order == 4:
                n = max(n, self.up(planned_segments(nd, self.tolerance, samples)))
        return n

    def next_segments(self, n: int, rel: float, consistent: bool) -> int:
        """The next base N after the estimate ``rel`` (relative to L) missed the tolerance at N."""
        if self.order == 4:
            return _next_segments(n, rel, self.tolerance, consistent, self.up)
        predicted = (
            n * (rel / self.tolerance) ** (1 / self.order) * 1.1
            if consistent and rel > 0
            else 2 * n
        )
        return self.up(max(2 * n, predicted)) if predicted > 2.5 * n else 2 * n
