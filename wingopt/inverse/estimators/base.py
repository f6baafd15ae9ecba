"""The one protocol every estimator follows, and the result it hands back.

An estimator is a small frozen options object that owns its method: ``name`` (a class
attribute, the string the CLI and :func:`wingopt.infer_stiffness` accept) and
``estimate(geom, pressure, *, max_rebuild_error)``, which fits the smoothed margin and
returns a :class:`~wingopt.inverse.estimate.StiffnessEstimate` whose ``success`` says only
that the fit itself converged; the rebuild check comes after
(:func:`wingopt.inverse.estimate.with_rebuild`).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from wingopt.imaging.smoothing import SmoothMargin
from wingopt.inverse.estimate import StiffnessEstimate
from wingopt.inverse.moment import moment_balance
from wingopt.results.status import Status

__all__ = ["Estimator", "estimate_from_kappa"]


@runtime_checkable
class Estimator(Protocol):
    """What :func:`wingopt.infer_stiffness` needs of a method's options object.

    Examples
    --------
    Every shipped method follows it, and so does any object with a ``name`` and an
    ``estimate``; :func:`wingopt.infer_stiffness` accepts it as ``method`` and checks its
    answer by the rebuild:

    >>> import numpy as np, wingopt
    >>> from wingopt.inverse.estimators import ClosedForm, Estimator, estimate_from_kappa
    >>> isinstance(ClosedForm(), Estimator)
    True
    >>> class Halved:                      # a deliberately wrong method: half the closed form
    ...     name = "halved"
    ...     def estimate(self, geom, pressure, *, max_rebuild_error=0.02):
    ...         kappa = 0.5 * ClosedForm().estimate(geom, pressure).kappa
    ...         return estimate_from_kappa(geom, pressure, self.name, kappa, {})
    >>> isinstance(Halved(), Estimator)
    True
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> est = wingopt.infer_stiffness(np.c_[shape.x, shape.y], method=Halved())
    >>> est.method, est.success
    ('halved', False)
    """

    name: str

    def estimate(
        self, geom: SmoothMargin, pressure: float, *, max_rebuild_error: float = 0.02
    ) -> StiffnessEstimate:
        """Fit ``geom`` at pressure p L / F; ``success`` says the fit converged."""
        ...


def estimate_from_kappa(
    geom: SmoothMargin,
    pressure: float,
    method: str,
    kappa,
    info: dict,
    *,
    converged: bool = True,
    message: str = "fit converged",
    nit: int = 0,
    **fields,
) -> StiffnessEstimate:
    """The :class:`~wingopt.inverse.estimate.StiffnessEstimate` of a kappa on ``geom.s``: its RMS moment residual
    ``kappa phi' - N``, and a failed fit where kappa is not finite everywhere.  ``fields`` are
    further :class:`~wingopt.inverse.estimate.StiffnessEstimate` fields (``curve``, ``shape_fit``).

    Examples
    --------
    The true kappa of a synthetic margin balances its moment (a small residual, from the
    smoothing); twice that kappa does not:

    >>> import numpy as np, wingopt
    >>> from wingopt.imaging.smoothing import smooth_margin
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> geom = smooth_margin(np.c_[shape.x, shape.y])
    >>> mid = (geom.s > 0.1) & (geom.s < 0.9)
    >>> from wingopt.inverse.estimators import estimate_from_kappa
    >>> est = estimate_from_kappa(geom, 0.0, "truth", k(geom.s), {})
    >>> est.method, est.success, bool(est.residual < 1e-3)
    ('truth', True, True)
    >>> bool(estimate_from_kappa(geom, 0.0, "twice", 2 * k(geom.s), {}).residual > 0.1)
    True
    """
    d = geom.chord
    N, _ = moment_balance(geom, pressure)
    with np.errstate(invalid="ignore"):
        r = kappa * geom.dphi - N
    resid = float(np.sqrt(np.nanmean(r * r)))
    if not np.all(np.isfinite(kappa)):
        converged, message = False, "kappa has non-finite values (division by phi' ~ 0)"
    return StiffnessEstimate(
        geom.s,
        kappa,
        method,
        pressure,
        pressure * d,
        d,
        geom,
        residual=resid,
        success=bool(converged),
        status=Status.SUCCESS if converged else Status.FIT_NOT_CONVERGED,
        message=message,
        nit=int(nit),
        info=info,
        **fields,
    )
