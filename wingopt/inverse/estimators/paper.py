"""Method ``"paper"``: the paper's difference scheme for the inference ODE.

The paper's Eq. (8) scheme for its Eq. (7), with the pressure term, integrated on the
uniform grid from ``kappa(0)`` and ``kappa'(0)``.  A faithful baseline: it integrates a
first-order ODE whose homogeneous solution ``C / phi'`` lets errors drift.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wingopt.imaging.smoothing import SmoothMargin
from wingopt.inverse.estimate import StiffnessEstimate
from wingopt.inverse.estimators.base import estimate_from_kappa
from wingopt.inverse.moment import moment_balance

__all__ = ["PaperScheme", "paper_scheme"]


@dataclass(frozen=True)
class PaperScheme:
    """The paper's Eq. (8) difference scheme from kappa(0) and kappa'(0)
    (``kappa0=None``: the moment balance at the hinge).

    Examples
    --------
    Exact data (no noise): the scheme follows kappa to a fraction of a per cent.

    >>> import numpy as np, wingopt
    >>> from wingopt.imaging.smoothing import smooth_margin
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> geom = smooth_margin(np.c_[shape.x, shape.y])
    >>> mid = (geom.s > 0.1) & (geom.s < 0.9)
    >>> from wingopt.inverse import PaperScheme
    >>> est = PaperScheme().estimate(geom, 0.0)
    >>> est.success, est.method, bool(np.max(np.abs(est.kappa[mid] / k(geom.s[mid]) - 1)) < 0.01)
    (True, 'paper', True)
    """

    name = "paper"
    kappa0: float | None = None
    dkappa0: float = 0.0

    def estimate(
        self, geom: SmoothMargin, pressure: float, *, max_rebuild_error: float = 0.02
    ) -> StiffnessEstimate:
        """The scheme on ``geom`` at pressure p L / F (see :class:`~.base.Estimator`)."""
        k, info = paper_scheme(geom, pressure, self.kappa0, self.dkappa0)
        return estimate_from_kappa(geom, pressure, self.name, k, info)


def paper_scheme(
    geom: SmoothMargin, pressure: float, kappa0: float | None = None, dkappa0: float = 0.0
):
    """The paper's Eq. (7) with the pressure term, on the uniform grid: kappa (n,) and its start."""
    N, dN = moment_balance(geom, pressure)
    d1, d2 = geom.dphi, geom.ddphi
    rhs = dN  # -sin phi + p u.(r - c)
    h = geom.s[1] - geom.s[0]
    n = geom.s.size
    if kappa0 is None:
        kappa0 = dN[0] / d2[0] if d2[0] != 0 else np.nan
    k = np.empty(n)
    kd = np.empty(n)
    k[0], kd[0] = float(kappa0), float(dkappa0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for i in range(1, n):
            kd[i] = ((k[i - 1] + 0.5 * h * kd[i - 1]) * d2[i] - rhs[i]) / (d1[i] + 0.5 * h * d2[i])
            kd[i] = -kd[i]
            k[i] = k[i - 1] + (kd[i - 1] + kd[i]) * 0.5 * h
    return k, {"kappa0": float(kappa0), "dkappa0": float(dkappa0)}
