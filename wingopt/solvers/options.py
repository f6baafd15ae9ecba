"""One home for solver settings: IPOPT options and tolerances used by forward, inverse and vertex solves."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["SolverOptions"]


@dataclass(frozen=True)
class SolverOptions:
    """IPOPT settings (one home for solver defaults).

    ``verbose`` 0..3 maps to IPOPT's ``print_level`` 0, 3, 5, 8.

    ``backend`` chooses how accuracy-driven solves (``solve(scene,
    tolerance=...)`` and ``scheme="richardson"``) solve their levels:

    - ``"auto"`` (default): where the model is the p = 0 angle formulation,
      Newton's method on the analytic KKT system (:mod:`wingopt.solvers.newton`)
      from the branch search's exact roots or the previous solution -- the same
      discrete equations without an IPOPT build or call -- falling back to
      IPOPT whenever Newton fails; for tolerance solves of every other scene
      (pressure, clamped ends) Newton on the first-integral form of the same
      equations (:mod:`wingopt.solvers.scene_newton`, driven by
      :mod:`wingopt.forward.lean`), again with IPOPT as the fallback; IPOPT
      otherwise;
    - ``"ipopt"``: IPOPT for every level.

    Plain midpoint solves (``solve(scene, segments=N)``) always use IPOPT.

    Examples
    --------
    >>> import wingopt
    >>> opts = wingopt.SolverOptions(max_iterations=500)
    >>> opts.max_iterations, opts.backend
    (500, 'auto')
    """

    optimality_tolerance: float = 1e-12
    max_iterations: int = 200
    verbose: int = 0
    linear_solver: str = "mumps"
    backend: str = "auto"

    def __post_init__(self):
        if self.backend not in ("auto", "ipopt"):
            raise ValueError(f"backend must be 'auto' or 'ipopt', got {self.backend!r}")

    def ipopt(self, **settings) -> dict:
        """CasADi ``nlpsol`` options for IPOPT; ``settings`` add or override IPOPT options by name
        (``ipopt(nlp_scaling_method="none")``)."""
        opts = {
            "ipopt.print_level": [0, 3, 5, 8][max(0, min(3, int(self.verbose)))],
            "ipopt.sb": "yes",
            "print_time": False,
            "ipopt.tol": self.optimality_tolerance,
            "ipopt.constr_viol_tol": max(self.optimality_tolerance, 1e-14),
            "ipopt.max_iter": int(self.max_iterations),
            "ipopt.linear_solver": self.linear_solver,
            "ipopt.hessian_approximation": "exact",
        }
        opts.update({f"ipopt.{k}": v for k, v in settings.items()})
        return opts
