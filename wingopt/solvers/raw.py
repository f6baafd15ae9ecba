"""The raw, nondimensional output of one discrete solve (IPOPT, Newton or exact shooting)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..discretisation.kinematics import ModelSpec

__all__ = ["RawSolution"]


@dataclass
class RawSolution:
    """Nondimensional output of one IPOPT solve."""

    theta: np.ndarray          # (N,) segment angles
    x: np.ndarray              # (N+1,)
    y: np.ndarray              # (N+1,)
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


