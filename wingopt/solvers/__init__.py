"""Solver layer: how discrete equations are solved, and how solutions are classified.

- :mod:`.options`: :class:`SolverOptions`, the one home of solver settings
  (IPOPT tolerances, iteration limits, verbosity), used by forward, inverse and
  vertex solves;
- :mod:`.ipopt`: one cached CasADi/IPOPT NLP per model spec (kappa, F, p, d as
  parameters), and a multi-level NLP for Richardson levels;
- :mod:`.newton`: Newton's method on the analytic KKT system of the p = 0 angle
  model (a tridiagonal solve per step, no solver build);
- :mod:`.scene_newton`: Newton's method on the first-integral form of the
  equations of any scene (pressure, clamped ends; a triangular band solve per
  step for all Richardson levels at once); its band system is in
  :mod:`.band_stack` (with veins :mod:`.vein_stack`), its checks and stability
  in :mod:`.scene_stability`;
- :mod:`.stability`: the inertia of the reduced Hessian (dense, or an O(N)
  Sturm/Haynsworth count for tridiagonal Hessians);
- :mod:`.raw`: the nondimensional :class:`RawSolution` every solver returns.

:func:`polish` is the one entry point for "the equilibrium near this start,
polished" (any scene, several levels at once); it returns :class:`Polished`.
"""

from .options import SolverOptions
from .raw import RawSolution
from .scene_newton import Polished, polish

__all__ = ["SolverOptions", "RawSolution", "polish", "Polished"]
