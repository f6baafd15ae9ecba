"""Forward layer: kappa(s) in, equilibrium margin out.

:func:`solve` (:mod:`.solve`) is the dispatcher: one midpoint level
(:mod:`.single`), Richardson levels (:mod:`.richardson`) or a target shape error
(:mod:`.accuracy`, with the resolution rules of :mod:`.tolerance_plan`; for pressure
and clamped scenes first by the lean Newton path of :mod:`.lean`).
Under load control without a start, :mod:`.branches` enumerates the equilibria
and returns the stable wing, saying which branch it is on.  :mod:`.continuation`
sweeps a parameter with warm starts; :mod:`.area` rescales to a fixed blade
area; :mod:`.assemble` turns a raw discrete solution into a
:class:`~wingopt.results.Shape`.
"""

from .area import fixed_area
from .assemble import DEFAULT_SEGMENTS, SolveError
from .branches import equilibria
from .continuation import Series, series
from .diagram import Diagram, diagram
from .solve import clear_caches, solve

__all__ = [
    "solve",
    "equilibria",
    "series",
    "Series",
    "fixed_area",
    "clear_caches",
    "SolveError",
    "DEFAULT_SEGMENTS",
    "diagram",
    "Diagram",
]
