r"""Method ``"closed"``: kappa = N / phi' with the 0/0 at the hinges resolved.

``kappa = N / phi'``; the 0/0 at the hinges is resolved by blending in the differentiated
balance ``kappa phi'' = N'`` (exact where phi' = 0):
``kappa = (N phi' + e N' phi'') / (phi'^2 + e phi''^2)`` with
``e(s) = l^2 exp(-(min(s, 1-s)/l)^2)``, ``l = max(0.02, w / 6)`` (w the smoothing window).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wingopt.imaging.smoothing import SmoothMargin
from wingopt.inverse.estimate import StiffnessEstimate
from wingopt.inverse.estimators.base import estimate_from_kappa
from wingopt.inverse.moment import moment_balance

__all__ = ["ClosedForm", "closed_form"]


@dataclass(frozen=True)
class ClosedForm:
    """kappa = N / phi' with the 0/0 at the hinges resolved (:mod:`wingopt.inverse.estimators.closed`).

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> from wingopt.imaging.smoothing import smooth_margin
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> geom = smooth_margin(np.c_[shape.x, shape.y])
    >>> mid = (geom.s > 0.1) & (geom.s < 0.9)
    >>> from wingopt.inverse import ClosedForm
    >>> est = ClosedForm().estimate(geom, 0.0)
    >>> est.success, est.method, bool(np.max(np.abs(est.kappa[mid] / k(geom.s[mid]) - 1)) < 0.01)
    (True, 'closed', True)
    """

    name = "closed"

    def estimate(
        self, geom: SmoothMargin, pressure: float, *, max_rebuild_error: float = 0.02
    ) -> StiffnessEstimate:
        """The closed form on ``geom`` at pressure p L / F (see :class:`~.base.Estimator`)."""
        k, info = closed_form(geom, pressure)
        return estimate_from_kappa(geom, pressure, self.name, k, info)


def closed_form(geom: SmoothMargin, pressure: float, end_scale: float | None = None):
    """kappa on ``geom.s`` (shape (n,)) and ``{"end_scale": l}`` at pressure p L / F."""
    N, dN = moment_balance(geom, pressure)
    d1, d2 = geom.dphi, geom.ddphi
    ell = max(0.02, geom.width / 6.0) if end_scale is None else float(end_scale)
    dist = np.minimum(geom.s, 1.0 - geom.s)
    eps = ell**2 * np.exp(-((dist / ell) ** 2))
    den = d1 * d1 + eps * d2 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        k = (N * d1 + eps * dN * d2) / den
    return k, {"end_scale": ell}
