"""wingopt: mechanics of insect wing margins (Ishimoto & Sugimura).

The margin is a planar elastic rod of length L with bending stiffness kappa(s),
pinched at its ends by a force F along the chord, optionally loaded by a blade
pressure p.  Equilibria solve

    (kappa phi')' = -F sin(phi) + p u.(r - r(L)/2).

Nondimensional units: L = 1, F = 1 (kappa means kappa/(F L^2), p means p L/F).
"""
import logging

from .stiffness import Stiffness
from . import profiles

logging.getLogger(__name__).addHandler(logging.NullHandler())

__all__ = ["Stiffness", "profiles"]
__version__ = "0.1.0"

from .scene import Scene
from .solver import SolverOptions
from .result import Shape
from .forward import solve, SolveError
from .branches import equilibria

__all__ += ["Scene", "SolverOptions", "Shape", "solve", "SolveError", "equilibria"]
from .continuation import Series, series
from .area import fixed_area

__all__ += ["Series", "series", "fixed_area"]
from .accuracy import solve_richardson, solve_to_tolerance

__all__ += ["solve_richardson", "solve_to_tolerance"]
from .inference import infer_stiffness, pressure_interval, StiffnessEstimate

__all__ += ["infer_stiffness", "pressure_interval", "StiffnessEstimate"]
