"""The raw, nondimensional output of one discrete solve (IPOPT, Newton or exact shooting)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..discretisation.kinematics import ModelSpec
from ..results.status import SolverStatus

__all__ = ["RawSolution"]


@dataclass
class RawSolution:
    """Nondimensional output of one discrete solve (IPOPT, Newton or exact shooting).

    Attributes
    ----------
    theta : ndarray, shape (N,)
        Segment angles.
    x, y : ndarray, shape (N + 1,)
        Node positions (L = 1).
    force, reaction : float
        End force F and vertical end reaction lam (force units of the scene's F).
    objective : float
        The action at the solution (NaN where the solver does not evaluate it).
    status : SolverStatus
        What the solver reported (IPOPT's return status, or wingopt's Newton or shooting
        outcome); a str given here is read with :meth:`SolverStatus.parse`.
    success : bool
        Whether it converged (IPOPT's own flag; Newton: converged and its residual is small).
    nit, wall_time : int, float
        Iterations and seconds.
    multipliers : ndarray
        The end-constraint multipliers: (lam,), or (lam, F) under displacement control.
    parameters : ndarray
        The packed parameters it was solved with.
    spec : ModelSpec
        The model it solves.
    solver_message : str
        The solver's own text of its status (informational; defaults to ``str(status)``).

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.discretisation import ModelSpec, Parameters
    >>> from wingopt.solvers import polish
    >>> n = 30
    >>> params = Parameters.pack(np.full(n + 1, 0.05), 1.0, 0.0, None, None, None)
    >>> raw = polish([ModelSpec(segments=n)], [2 * np.cos(np.pi * (np.arange(n) + 0.5) / n)], [params]).raws[0]
    >>> raw.success, raw.status.name, raw.theta.shape, raw.x.shape, raw.multipliers.shape
    (True, 'SCENE_NEWTON_CONVERGED', (30,), (31,), (1,))
    >>> bool(abs(raw.y[-1]) < 1e-12 and abs(raw.x[-1] - raw.x[1:].max()) < 1)
    True
    """

    theta: np.ndarray  # (N,) segment angles
    x: np.ndarray  # (N+1,)
    y: np.ndarray  # (N+1,)
    force: float
    reaction: float
    objective: float
    status: SolverStatus
    success: bool
    nit: int
    wall_time: float
    multipliers: np.ndarray = field(repr=False, default=None)
    parameters: np.ndarray = field(repr=False, default=None)
    spec: ModelSpec = None
    solver_message: str = field(repr=False, default=None)

    def __post_init__(self):
        text = self.status
        self.status = SolverStatus.parse(text)
        said = None if self.solver_message is None else SolverStatus.parse(self.solver_message)
        if said is None or said not in (SolverStatus.UNKNOWN, self.status):
            self.solver_message = str(text)  # none given, or one of another status (a replace)
