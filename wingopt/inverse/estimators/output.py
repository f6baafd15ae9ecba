"""Method ``"output"``: output least squares with CasADi/IPOPT.

``log kappa`` (piecewise linear on ``nodes`` points, or the three-domain profile with
``profile="domains"``) is fitted so that the discrete equilibrium (midpoint-segment
scheme, first-integral form) matches the contour; started from the closed form where it
is positive and from the moment least squares elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from wingopt.discretisation.midpoint import first_integral_residual
from wingopt.imaging.smoothing import SmoothMargin
from wingopt.inverse.estimate import FittedCurve, StiffnessEstimate, positive_kappa
from wingopt.inverse.estimators.base import estimate_from_kappa
from wingopt.inverse.estimators.closed import closed_form
from wingopt.inverse.estimators.lsq import interp_matrix, moment_least_squares, second_difference
from wingopt.solvers.options import SolverOptions

__all__ = ["OutputFit", "output_least_squares"]


@dataclass(frozen=True)
class OutputFit:
    """Output least squares: log kappa on ``nodes`` points fitted so that its equilibrium
    matches the contour (``profile="domains"``: a three-domain profile).

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> from wingopt.imaging.smoothing import smooth_margin
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> geom = smooth_margin(np.c_[shape.x, shape.y])
    >>> mid = (geom.s > 0.1) & (geom.s < 0.9)
    >>> from wingopt.inverse import OutputFit
    >>> est = OutputFit(nodes=21).estimate(geom, 0.0)
    >>> est.success, est.method, bool(np.max(np.abs(est.kappa[mid] / k(geom.s[mid]) - 1)) < 0.03)
    (True, 'output', True)
    """

    name = "output"
    nodes: int = 41
    regularisation: float | None = None
    profile: str = "free"

    def estimate(
        self, geom: SmoothMargin, pressure: float, *, max_rebuild_error: float = 0.02
    ) -> StiffnessEstimate:
        """The output fit on ``geom`` at pressure p L / F (see :class:`~.base.Estimator`)."""
        k_init, _ = moment_least_squares(geom, pressure, nodes=101, lam=None)
        kc, _ = closed_form(geom, pressure)
        k_init = np.where(kc > 0, kc, k_init)
        k, info, conv = output_least_squares(
            geom, pressure, k_init, nodes=self.nodes, reg=self.regularisation, profile=self.profile
        )
        msg = (
            "output fit converged"
            if conv
            else "IPOPT did not converge (estimate is the last iterate)"
        )
        curve = FittedCurve(theta=np.asarray(info["theta"], float))
        return estimate_from_kappa(
            geom, pressure, self.name, k, info, converged=conv, message=msg, curve=curve
        )


def _discrete_equations(theta, x, y, kj, pressure, h):
    """Residuals of the discrete equilibrium (sparse form): ``r_0 = 0``, the segment
    kinematics, the first integral at interior joints (one home:
    :func:`wingopt.discretisation.midpoint.first_integral_residual`) and ``y_N = 0``."""
    N = theta.shape[0]
    return ca.vertcat(
        x[0],
        y[0],
        x[1:] - x[:-1] - h * ca.cos(theta),
        y[1:] - y[:-1] - h * ca.sin(theta),
        first_integral_residual(theta, x, y, kj, pressure=pressure),
        y[N],
    )


def _resample_angle(geom, N):
    """Segment angles (N,) and joint positions (N+1, 2) from the smoothed data."""
    sm = (np.arange(N) + 0.5) / N
    return np.interp(sm, geom.s, geom.phi)


def _ipopt_options(verbose=False, max_iter=300):
    return SolverOptions(
        optimality_tolerance=1e-10, max_iterations=max_iter, verbose=3 if verbose else 0
    ).ipopt(acceptable_tol=1e-7)


def output_least_squares(
    geom, pressure, kappa_init, nodes=41, segments=200, reg=None, profile="free", verbose=False
):
    """Output least squares with CasADi/IPOPT: kappa on ``geom.s`` (n,), details, converged?"""
    N = int(segments)
    h = 1.0 / N
    sj = np.arange(N + 1) / N
    data = np.column_stack([np.interp(sj, geom.s, geom.x), np.interp(sj, geom.s, geom.y)])
    th0 = _resample_angle(geom, N)
    k0 = positive_kappa(np.interp(sj[1:-1], geom.s, kappa_init), 1e-2)
    k0 = np.clip(k0, 1e-3 * k0.max(), None)
    opti = ca.Opti()
    th = opti.variable(N)
    if profile == "free":
        tn = np.linspace(0, 1, int(nodes))
        P = interp_matrix(sj[1:-1], tn)
        lk = opti.variable(tn.size)
        kj = ca.exp(ca.mtimes(ca.DM(P), lk))
        lk_init = np.log(np.interp(tn, sj[1:-1], k0))
        hK = tn[1] - tn[0]
        D = ca.DM(second_difference(tn.size, hK) * np.sqrt(hK))
        # stated rule: a fixed alpha = 1e-11 (misfit = mean squared distance in margin
        # lengths; penalty = int (log kappa)''^2 ds), best of 1e-13..1e-9 on sigma 0..1e-3 L
        alpha = 1e-11 if reg is None else float(reg)
        penalty = alpha * ca.sumsqr(ca.mtimes(D, lk))
        opti.set_initial(lk, lk_init)
    elif profile == "domains":
        # three domains joined by tanh steps of width 0.03: log-values v0, v1, v2; boundaries b1 < b2
        lv = opti.variable(3)
        bb = opti.variable(2)
        w = 0.03
        sjj = ca.DM(sj[1:-1])
        st1 = 0.5 * (1 + ca.tanh((sjj - bb[0]) / w))
        st2 = 0.5 * (1 + ca.tanh((sjj - bb[1]) / w))
        lkj = lv[0] + (lv[1] - lv[0]) * st1 + (lv[2] - lv[1]) * st2
        kj = ca.exp(lkj)
        opti.subject_to(opti.bounded(0.05, bb[0], 0.9))
        opti.subject_to(opti.bounded(0.1, bb[1], 0.95))
        opti.subject_to(bb[1] - bb[0] >= 0.05)
        kk = np.log(k0)
        thirds = np.array_split(kk, 3)
        opti.set_initial(lv, [np.mean(q) for q in thirds])
        opti.set_initial(bb, [1 / 3, 2 / 3])
        penalty = 0
        alpha = 0.0
        tn = None
    else:
        raise ValueError(f"profile must be 'free' or 'domains', got {profile!r}")
    x = opti.variable(N + 1)
    y = opti.variable(N + 1)
    g = _discrete_equations(th, x, y, kj, pressure, h)
    opti.subject_to(g == 0)
    opti.set_initial(x, np.r_[0, np.cumsum(np.cos(th0))] * h)
    opti.set_initial(y, np.r_[0, np.cumsum(np.sin(th0))] * h)
    mis = ca.sumsqr(x - ca.DM(data[:, 0])) + ca.sumsqr(y - ca.DM(data[:, 1]))
    opti.minimize(mis / (N + 1) + penalty)
    opti.set_initial(th, th0)
    opti.solver("ipopt", _ipopt_options(verbose, max_iter=500))
    try:
        sol = opti.solve()
        ok = True
        get = sol.value
    except RuntimeError:
        ok = False
        get = opti.debug.value
    kj_val = np.asarray(get(kj)).ravel()
    kfull = np.interp(geom.s, sj[1:-1], kj_val)
    info = {
        "segments": N,
        "reg": alpha,
        "profile": profile,
        "solver_ok": ok,
        "misfit_rms": float(np.sqrt(get(mis) / (N + 1))),
        "theta": np.asarray(get(th)).ravel(),
    }
    if profile == "domains":
        info["domain_values"] = np.exp(np.asarray(get(lv)).ravel())
        info["domain_boundaries"] = np.asarray(get(bb)).ravel()
    return kfull, info, ok
