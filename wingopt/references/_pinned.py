"""Pinned-pinned, p = 0, load-control shooting: one unknown, ``phi(0)``.

``kappa phi' = -F y`` makes ``y(1; phi0) = 0`` a scalar root problem.  A
vectorised fixed-step RK4 scan brackets its roots, ``brentq`` on the
``solve_ivp`` shooting function polishes them (:class:`PinnedRoots`), and
:func:`pinned_first_root` picks the wing root (margin above the chord) nearest
to a hint.
"""

from __future__ import annotations

import logging
import math
from dataclasses import replace

import numpy as np
from scipy import optimize

from ._common import Kappa, brackets, scan_grid
from ._first_integral import Case, Params, build_result, integrate_state
from .solution import ReferenceSolution

__all__ = ["PinnedRoots", "pinned_first_root", "rk4_pinned_y1"]

logger = logging.getLogger(__name__)


def rk4_pinned_y1(K: Kappa, force: float, phi0: np.ndarray, steps_per_unit: int | None = None):
    """Fixed-step RK4 of the pinned-pinned (p = 0) first-integral ODE, vectorised in phi0.

    Parameters
    ----------
    K : Kappa
        The stiffness.
    force : float
        Pinching force F.
    phi0 : ndarray, any shape
        Starting angles.
    steps_per_unit : int or None
        RK4 steps per unit length; default from the pendulum frequency ``sqrt(F/min kappa)``.

    Returns
    -------
    ndarray, shape ``phi0.shape``
        ``y(1)`` for every starting angle.
    """
    omega = math.sqrt(abs(force) / K.min) if force != 0 else 1.0
    n_total = steps_per_unit or int(min(20000, max(800, 60.0 * omega)))
    phi = np.array(phi0, dtype=float)
    x = np.zeros_like(phi)
    y = np.zeros_like(phi)
    for a, b in K.segments():
        n = max(8, math.ceil(n_total * (b - a)))
        h = (b - a) / n
        nodes = a + h * np.arange(n + 1)
        kn = K.f(nodes)
        km = K.f(nodes[:-1] + 0.5 * h)
        for i in range(n):
            k0, k1, k2 = kn[i], km[i], kn[i + 1]
            # stage 1
            d1p = -force * y / k0
            c1, s1 = np.cos(phi), np.sin(phi)
            # stage 2
            p2 = phi + 0.5 * h * d1p
            y2 = y + 0.5 * h * s1
            d2p = -force * y2 / k1
            c2, s2 = np.cos(p2), np.sin(p2)
            # stage 3
            p3 = phi + 0.5 * h * d2p
            y3 = y + 0.5 * h * s2
            d3p = -force * y3 / k1
            c3, s3 = np.cos(p3), np.sin(p3)
            # stage 4
            p4 = phi + h * d3p
            y4 = y + h * s3
            d4p = -force * y4 / k2
            c4, s4 = np.cos(p4), np.sin(p4)
            phi = phi + h / 6.0 * (d1p + 2 * d2p + 2 * d3p + d4p)
            x = x + h / 6.0 * (c1 + 2 * c2 + 2 * c3 + c4)
            y = y + h / 6.0 * (s1 + 2 * s2 + 2 * s3 + s4)
    return y


class PinnedRoots:
    """Accurate root polishing of ``y(1; phi0) = 0`` for pinned-pinned, p = 0, load control.

    Parameters
    ----------
    K : Kappa
        The stiffness.
    force : float
        Pinching force F.
    method : str
        ``solve_ivp`` method.
    rtol, atol : float
        ``solve_ivp`` tolerances.

    Attributes
    ----------
    nfev : int
        Trajectory integrations so far.
    """

    def __init__(self, K: Kappa, force: float, method: str, rtol: float, atol: float):
        self.K, self.force, self.method, self.rtol, self.atol = K, force, method, rtol, atol
        self.nfev = 0
        self.case = Case("pinned", "pinned", None, None, force, None, 0.0)

    def y1(self, phi0: float) -> float:
        """``y(1)`` of the trajectory starting at ``phi0`` (one integration)."""
        self.nfev += 1
        P = Params(phi0, 0.0, self.force, 0.0, 0.0, 0.0)
        z, _ = integrate_state(
            self.K, P, dense=False, method=self.method, rtol=self.rtol, atol=self.atol
        )
        return float(z[2])

    def polish(self, a: float, b: float) -> tuple[float | None, str]:
        """The root in ``[a, b]`` and how it was found, or ``(None, why)`` if the bracket is lost."""
        if a == b:
            return a, "root on the scan grid"
        fa, fb = self.y1(a), self.y1(b)
        scale = 1e-13
        if fa == 0.0 or (abs(fa) < scale and abs(fa) <= abs(fb)):
            return a, "root at bracket end"
        if fb == 0.0 or abs(fb) < scale:
            return b, "root at bracket end"
        if fa * fb > 0.0:
            return None, f"bracket [{a:.6g}, {b:.6g}] lost its sign change at full accuracy"
        root = optimize.brentq(self.y1, a, b, xtol=1e-14, rtol=4 * np.finfo(float).eps, maxiter=200)
        return float(root), "brentq"

    def solution(
        self, phi0: float, n_out: int, message: str, success: bool = True
    ) -> ReferenceSolution:
        """The result for starting angle ``phi0`` on ``n_out`` nodes."""
        P = Params(phi0, 0.0, self.force, 0.0, 0.0, 0.0)
        return build_result(
            self.K,
            self.case,
            P,
            method=self.method,
            rtol=self.rtol,
            atol=self.atol,
            n_out=n_out,
            converged_hint=success,
            message=message,
            nfev=self.nfev,
        )


def pinned_first_root(
    K: Kappa,
    force: float,
    hint: float | None,
    method: str,
    rtol: float,
    atol: float,
    n_out: int,
    n_scan: int = 181,
) -> ReferenceSolution:
    """Scan phi0 in (0, pi), polish brackets and return the chosen wing root as a solution.

    Brackets are tried nearest to ``hint`` first (else in scan order); the first
    wing root wins, else the first root found (``success`` True, the message says
    it is not a wing).  Without a sign change ``success`` is False and the scan
    point with least ``|y(1)|`` is returned.
    """
    roots = PinnedRoots(K, force, method, rtol, atol)
    grid = scan_grid(0.0, math.pi, n_scan)
    vals = rk4_pinned_y1(K, force, grid)
    found = brackets(grid, vals)
    if not found:
        best = float(grid[np.argmin(np.abs(vals))])
        msg = (
            f"no sign change of y(1; phi0) for phi0 in (0, pi) at force={force:g} "
            f"(below buckling?); returning the scan point phi0={best:.4g} with least |y(1)|"
        )
        logger.warning(msg)
        return roots.solution(best, n_out, msg, success=False)
    if hint is not None:
        found.sort(key=lambda ab: abs(0.5 * (ab[0] + ab[1]) - hint))
    fallback = None
    for a, b in found:
        root, how = roots.polish(a, b)
        if root is None:
            logger.debug(how)
            continue
        sol = roots.solution(root, n_out, f"pinned-pinned root by scan + {how}")
        if sol.is_wing:
            logger.debug(
                "pinned-pinned wing root phi0=%.12g after %d integrations", root, roots.nfev
            )
            return sol
        fallback = fallback or sol
    if fallback is not None:
        fallback = replace(
            fallback,
            message=fallback.message + "; no first-mode wing root found, returning a non-wing root",
        )
        logger.warning(fallback.message)
        return fallback
    msg = "every bracket lost its sign change at full accuracy"
    logger.warning(msg)
    return roots.solution(float(found[0][0]), n_out, msg, success=False)
