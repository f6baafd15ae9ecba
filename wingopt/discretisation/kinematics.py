"""Midpoint-segment kinematics: what the NLP contains, its unknowns and parameters."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["ModelSpec", "Kinematics", "Parameters"]


@dataclass(frozen=True)
class ModelSpec:
    """What the NLP contains: the cache key of a built solver."""

    segments: int
    start: str = "pinned"
    end: str = "pinned"
    control: str = "load"          # "load" | "displacement"
    pressure: bool = False         # include the -p A term
    formulation: str = "angles"    # "angles" | "lifted"
    veins: tuple = ()              # per vein, the segment k holding its junction (node k <= s_v N < k + 1)


class Kinematics:
    """Symbolic unknowns and node positions for one :class:`ModelSpec`."""

    def __init__(self, spec: ModelSpec):
        n = spec.segments
        self.n = n
        self.h = 1.0 / n
        self.theta = ca.SX.sym("theta", n)
        c, s = ca.cos(self.theta), ca.sin(self.theta)
        if spec.formulation == "angles":
            self.w = self.theta
            self.x = ca.vertcat(0, ca.cumsum(self.h * c))     # (n+1,)
            self.y = ca.vertcat(0, ca.cumsum(self.h * s))
            self.lifting = ca.SX(0, 1)
        elif spec.formulation == "lifted":
            xs = ca.SX.sym("x", n)   # nodes 1..n
            ys = ca.SX.sym("y", n)
            self.w = ca.vertcat(self.theta, xs, ys)
            self.x = ca.vertcat(0, xs)
            self.y = ca.vertcat(0, ys)
            self.lifting = ca.vertcat(self.x[1:] - self.x[:-1] - self.h * c,
                                      self.y[1:] - self.y[:-1] - self.h * s)
        else:
            raise ValueError(f"formulation must be 'angles' or 'lifted', got {spec.formulation!r}")


class Parameters:
    """Symbolic parameters: joint stiffness (n+1), F, p, d, clamp angles, and per vein (w, b_x, b_y, t).

    A vein's junction lies on segment k (the spec's ``veins``) at r_v = (1 - w) r_k + w r_{k+1};
    b is its anchor and t its tension.  Scenes without veins have exactly the first n + 6 entries.
    """

    def __init__(self, n: int, veins: int = 0):
        self.kappa = ca.SX.sym("kappa", n + 1)
        self.force = ca.SX.sym("force")
        self.pressure = ca.SX.sym("pressure")
        self.chord = ca.SX.sym("chord")
        self.start_angle = ca.SX.sym("start_angle")
        self.end_angle = ca.SX.sym("end_angle")
        parts = [self.kappa, self.force, self.pressure, self.chord, self.start_angle, self.end_angle]
        self.veins = ca.SX.sym("veins", 4, veins) if veins else None    # columns (w, b_x, b_y, t)
        if veins:
            parts.append(ca.vec(self.veins))
        self.vector = ca.vertcat(*parts)

    @staticmethod
    def pack(kappa, force, pressure, chord, start_angle, end_angle, veins=()):
        """The numeric parameter vector; ``veins`` is a sequence of (w, b_x, b_y, t), one per vein."""
        parts = [np.asarray(kappa, float),
                 [force, pressure, 0.0 if chord is None else chord,
                  0.0 if start_angle is None else start_angle,
                  0.0 if end_angle is None else end_angle]]
        if len(veins):
            parts.append(np.asarray(veins, dtype=float).ravel())
        return np.concatenate(parts)


