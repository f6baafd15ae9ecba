"""Result layer: what every solve returns.

:class:`Shape` is the equilibrium margin (node arrays in the scene's units,
loads, stability, branch, residual checks); :class:`Status` is the enumerated
outcome shared by every result in wingopt (see :mod:`.status` for the
contract: ``success``, ``status``, ``message``, ``nit``, ``wall_time``;
:class:`SolverStatus` and :class:`RelaxStop` are the finer outcomes of a discrete
solve and of a vertex relaxation).
:func:`self_intersects` and :func:`hausdorff` are the geometric checks results
use.
"""

from .shape import Shape, SweepStart, hausdorff, self_intersects
from .status import CONVERGED, FAILURES, SUCCEEDS, RelaxStop, SolverStatus, Status, succeeded

__all__ = [
    "Shape",
    "SweepStart",
    "Status",
    "FAILURES",
    "SUCCEEDS",
    "CONVERGED",
    "succeeded",
    "SolverStatus",
    "RelaxStop",
    "self_intersects",
    "hausdorff",
]
