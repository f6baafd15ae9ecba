r"""The estimators behind :func:`wingopt.infer_stiffness`, one module per method.

Each method is a small frozen options object that owns its behaviour (the protocol
:class:`~.base.Estimator`: a class attribute ``name`` and
``estimate(geom, pressure, *, max_rebuild_error) -> StiffnessEstimate``):

- ``"shape"`` (default, :class:`ShapeSpace`, :mod:`.shape` on :mod:`wingopt.inverse.fit`):
  fit the discrete shape within the margins the model can reach; kappa follows
  algebraically from the first integral, and the fitted curve is an exact discrete
  equilibrium of it.
- ``"paper"`` (a, :class:`PaperScheme`, :mod:`.paper`): the paper's difference scheme
  (its Eq. 8 for the inference ODE, Eq. 7, with the pressure term) integrated from
  ``kappa(0)``, ``kappa'(0)``.
- ``"closed"`` (b, :class:`ClosedForm`, :mod:`.closed`): ``kappa = N / phi'`` with the
  0/0 at the hinges resolved.
- ``"lsq"`` (c, :class:`MomentLeastSquares`, :mod:`.lsq`): constrained least squares on
  the moment balance, kappa >= 0, GCV regularisation.
- ``"output"`` (d, :class:`OutputFit`, :mod:`.output`): output least squares with
  CasADi/IPOPT, started from (b) and (c).

The moment balance they share is :func:`wingopt.inverse.moment.moment_balance`.

Round-trip tolerances (tests/test_inference.py; shapes from an independent
shooting integrator, 1000 points, Gaussian noise sigma on both coordinates,
kappa compared on s in [0.1, 0.9] relative to max kappa there):

=========  ======  =========  ==========  ==========
sigma / L  paper   closed     lsq         output
=========  ======  =========  ==========  ==========
0          3 %     1 %        2 %         2 %
1e-4       --      8 %        8 %         8 %
1e-3 (*)   --      --         20 %        20 %
=========  ======  =========  ==========  ==========

(The table is the contract the tests enforce; see ``ROUND_TRIP_TOLERANCE``.  The
paper's scheme and the closed form have no stated tolerance where marked --: the
closed form divides by a noisy phi' and failed by factors of 10 for some noise
seeds at sigma = 1e-3.  (*) At sigma = 1e-3 the GCV score is flat and its window
varies 2x between noise seeds; the tolerance holds with ``smoothing="noise"``
(discrepancy principle), which the test uses.)
"""

from __future__ import annotations

from wingopt.inverse.estimators.base import Estimator, estimate_from_kappa
from wingopt.inverse.estimators.closed import ClosedForm
from wingopt.inverse.estimators.lsq import MomentLeastSquares
from wingopt.inverse.estimators.output import OutputFit
from wingopt.inverse.estimators.paper import PaperScheme
from wingopt.inverse.estimators.shape import ShapeSpace

__all__ = [
    "Estimator",
    "ShapeSpace",
    "OutputFit",
    "MomentLeastSquares",
    "PaperScheme",
    "ClosedForm",
    "METHODS",
    "METHOD_OPTIONS",
    "DEFAULT_METHOD",
    "ROUND_TRIP_TOLERANCE",
    "method_options",
    "estimate_from_kappa",
]

#: Relative max error of kappa on s in [0.1, 0.9] (relative to max kappa there), by noise level
#: sigma/L and method: the contract checked by tests/test_inference.py.
ROUND_TRIP_TOLERANCE = {
    0.0: {"paper": 0.03, "closed": 0.01, "lsq": 0.02, "output": 0.02, "shape": 0.02},
    1e-4: {"closed": 0.08, "lsq": 0.08, "output": 0.08, "shape": 0.08},
    1e-3: {"lsq": 0.20, "output": 0.20},  # with smoothing="noise" (*)
}


METHOD_OPTIONS = {
    m.name: m for m in (ShapeSpace, OutputFit, MomentLeastSquares, PaperScheme, ClosedForm)
}
METHODS = tuple(METHOD_OPTIONS)
DEFAULT_METHOD = "shape"


def method_options(method):
    """The options object for ``method``: a name from ``METHODS``, or an options object (one
    of ``METHOD_OPTIONS``, or any object that follows :class:`Estimator`) returned as is.

    Examples
    --------
    >>> from wingopt.inverse.estimators import method_options
    >>> method_options("shape")
    ShapeSpace(...)
    >>> method_options("lsq").name
    'lsq'
    """
    if isinstance(method, tuple(METHOD_OPTIONS.values())):
        return method
    if not isinstance(method, (str, type)) and isinstance(method, Estimator):
        return method
    if isinstance(method, str) and method in METHOD_OPTIONS:
        return METHOD_OPTIONS[method]()
    raise ValueError(
        f"method must be one of {METHODS} or an options object "
        f"({', '.join(c.__name__ for c in METHOD_OPTIONS.values())}), got {method!r}"
    )
