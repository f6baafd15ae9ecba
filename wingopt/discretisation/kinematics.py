"""Midpoint-segment kinematics: what the NLP contains, its unknowns and parameters."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["ModelSpec", "Kinematics", "Parameters"]


@dataclass(frozen=True)
class ModelSpec:
    """What the NLP contains: the cache key of a built solver.

    Attributes
    ----------
    segments : int
        N, the number of straight segments.
    start, end : {"pinned", "clamped"}
        The end conditions.
    control : {"load", "displacement"}
        An end force F given, or the chord d.
    pressure : bool
        Include the pressure term -p A.
    formulation : {"angles", "lifted"}
        The unknowns: the segment angles only, or the angles and the node coordinates.
    veins : tuple of int
        Per vein, the segment k holding its junction (node k <= s_v N < k + 1).

    Examples
    --------
    >>> spec = ModelSpec(segments=40, end="clamped", pressure=True)
    >>> spec.control, spec.formulation, spec == ModelSpec(40, end="clamped", pressure=True)
    ('load', 'angles', True)
    """

    segments: int
    start: str = "pinned"
    end: str = "pinned"
    control: str = "load"  # "load" | "displacement"
    pressure: bool = False  # include the -p A term
    formulation: str = "angles"  # "angles" | "lifted"
    veins: tuple = ()  # per vein, the segment k holding its junction (node k <= s_v N < k + 1)


class Kinematics:
    """Symbolic unknowns and node positions for one :class:`ModelSpec`.

    Attributes
    ----------
    n, h : int, float
        N and the segment length 1/N.
    theta : casadi.SX, shape (N, 1)
        The segment angles.
    w : casadi.SX
        All unknowns: ``theta`` (``"angles"``), or theta, x_1..x_N, y_1..y_N (``"lifted"``).
    x, y : casadi.SX, shape (N + 1, 1)
        The node positions, r_0 = (0, 0).
    lifting : casadi.SX
        The lifted formulation's equality constraints r_{k+1} - r_k - h (cos, sin) theta_k
        (empty for ``"angles"``).

    Examples
    --------
    >>> import casadi as ca, numpy as np
    >>> kin = Kinematics(ModelSpec(segments=4))
    >>> kin.w.shape, kin.x.shape
    ((4, 1), (5, 1))
    >>> end = ca.Function("end", [kin.w], [kin.x[-1], kin.y[-1]])
    >>> [round(float(v), 5) for v in end(np.array([0.3, 0.1, -0.1, -0.3]))]   # a symmetric arc ends on y = 0
    [0.97517, 0.0]
    >>> Kinematics(ModelSpec(segments=4, formulation="lifted")).lifting.shape
    (8, 1)
    """

    def __init__(self, spec: ModelSpec):
        n = spec.segments
        self.n = n
        self.h = 1.0 / n
        self.theta = ca.SX.sym("theta", n)
        c, s = ca.cos(self.theta), ca.sin(self.theta)
        if spec.formulation == "angles":
            self.w = self.theta
            self.x = ca.vertcat(0, ca.cumsum(self.h * c))  # (n+1,)
            self.y = ca.vertcat(0, ca.cumsum(self.h * s))
            self.lifting = ca.SX(0, 1)
        elif spec.formulation == "lifted":
            xs = ca.SX.sym("x", n)  # nodes 1..n
            ys = ca.SX.sym("y", n)
            self.w = ca.vertcat(self.theta, xs, ys)
            self.x = ca.vertcat(0, xs)
            self.y = ca.vertcat(0, ys)
            self.lifting = ca.vertcat(
                self.x[1:] - self.x[:-1] - self.h * c, self.y[1:] - self.y[:-1] - self.h * s
            )
        else:
            raise ValueError(f"formulation must be 'angles' or 'lifted', got {spec.formulation!r}")


class Parameters:
    """Symbolic parameters: joint stiffness (n+1), F, p, d, clamp angles, and per vein (w, b_x, b_y, t).

    A vein's junction lies on segment k (the spec's ``veins``) at r_v = (1 - w) r_k + w r_{k+1};
    b is its anchor and t its tension.  Scenes without veins have exactly the first n + 6 entries.

    Examples
    --------
    The symbolic vector and the numeric one (:meth:`pack`) have the same layout:

    >>> import numpy as np
    >>> Parameters(4).vector.shape, Parameters(4, veins=1).vector.shape
    ((10, 1), (14, 1))
    >>> Parameters.pack(np.full(5, 0.05), 1.0, 0.5, None, 1.2, None)    # kappa_j, F, p, d, a, b
    array([0.05, 0.05, 0.05, 0.05, 0.05, 1.  , 0.5 , 0.  , 1.2 , 0.  ])
    """

    def __init__(self, n: int, veins: int = 0):
        self.kappa = ca.SX.sym("kappa", n + 1)
        self.force = ca.SX.sym("force")
        self.pressure = ca.SX.sym("pressure")
        self.chord = ca.SX.sym("chord")
        self.start_angle = ca.SX.sym("start_angle")
        self.end_angle = ca.SX.sym("end_angle")
        parts = [
            self.kappa,
            self.force,
            self.pressure,
            self.chord,
            self.start_angle,
            self.end_angle,
        ]
        self.veins = ca.SX.sym("veins", 4, veins) if veins else None  # columns (w, b_x, b_y, t)
        if veins:
            parts.append(ca.vec(self.veins))
        self.vector = ca.vertcat(*parts)

    @staticmethod
    def pack(kappa, force, pressure, chord, start_angle, end_angle, veins=()):
        """The numeric parameter vector; ``veins`` is a sequence of (w, b_x, b_y, t), one per vein."""
        parts = [
            np.asarray(kappa, float),
            [
                force,
                pressure,
                0.0 if chord is None else chord,
                0.0 if start_angle is None else start_angle,
                0.0 if end_angle is None else end_angle,
            ],
        ]
        if len(veins):
            parts.append(np.asarray(veins, dtype=float).ravel())
        return np.concatenate(parts)
