"""The raw, nondimensional output of one discrete solve (IPOPT, Newton or exact shooting)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..discretisation.kinematics import ModelSpec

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
    status, success : str, bool
        The solver's own report, and whether it converged.
    nit, wall_time : int, float
        Iterations and seconds.
    multipliers : ndarray
        The end-constraint multipliers: (lam,), or (lam, F) under displacement control.
    parameters : ndarray
        The packed parameters it was solved with.
    spec : ModelSpec
        The model it solves.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.discretisation import ModelSpec, Parameters
    >>> from wingopt.solvers import polish
    >>> n = 30
    >>> params = Parameters.pack(np.full(n + 1, 0.05), 1.0, 0.0, None, None, None)
    >>> raw = polish([ModelSpec(segments=n)], [2 * np.cos(np.pi * (np.arange(n) + 0.5) / n)], [params]).raws[0]
    >>> raw.success, raw.theta.shape, raw.x.shape, raw.multipliers.shape
    (True, (30,), (31,), (1,))
    >>> bool(abs(raw.y[-1]) < 1e-12 and abs(raw.x[-1] - raw.x[1:].max()) < 1)
    True
    """

    theta: np.ndarray  # (N,) segment angles
    x: np.ndarray  # (N+1,)
    y: np.ndarray  # (N+1,)
    force: float
    reaction: float
    objective: float
    status: str
    success: bool
    nit: int
    wall_time: float
    multipliers: np.ndarray = field(repr=False, default=None)
    parameters: np.ndarray = field(repr=False, default=None)
    spec: ModelSpec = None
