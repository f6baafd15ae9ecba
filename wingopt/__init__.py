"""wingopt: mechanics of insect wing margins (Ishimoto & Sugimura).

The margin is a planar elastic rod of length L with bending stiffness kappa(s),
pinched at its ends by a force F along the chord, optionally loaded by a blade
pressure p.  Equilibria solve

    (kappa phi')' = -F sin(phi) + p u.(r - r(L)/2).

Nondimensional units: L = 1, F = 1 (kappa means kappa/(F L^2), p means p L/F).

Layers: model (:mod:`.stiffness`, :mod:`.scene`, :mod:`.model`), solver
(:mod:`.solver` for IPOPT, :mod:`.newton` for Newton on the analytic KKT system
of the p = 0 model, :mod:`.branches`, :mod:`.continuation`, :mod:`.accuracy`),
result (:mod:`.result`); inverse problem (:mod:`.contour`, :mod:`.inference`);
hybrid vertex model (:mod:`.vertex`); independent references (:mod:`.reference`).
"""
import logging

from . import profiles
from .accuracy import solve_richardson, solve_to_tolerance
from .area import fixed_area
from .branches import equilibria
from .continuation import Series, series
from .forward import SolveError, clear_caches, solve
from .inference import StiffnessEstimate, infer_stiffness, pressure_interval
from .result import Shape
from .scene import Scene
from .solver import SolverOptions
from .stiffness import Stiffness

logging.getLogger(__name__).addHandler(logging.NullHandler())

__all__ = [
    "Stiffness", "Scene", "SolverOptions", "Shape", "Series", "SolveError", "StiffnessEstimate",
    "solve", "solve_richardson", "solve_to_tolerance", "equilibria", "series", "fixed_area",
    "infer_stiffness", "pressure_interval", "profiles", "clear_caches",
]
__version__ = "0.1.0"
