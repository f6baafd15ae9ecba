"""Model layer: the discretised action as a sum of small energy terms.

The margin is cut into N straight segments of length h = 1/N (nondimensional);
segment i has tangent angle theta_i (the midpoint value of phi), nodes are
r_0 = 0, r_{k+1} = r_k + h (cos theta_k, sin theta_k), and the stiffness is
sampled at the joints s_j = j h.  The terms are

- :class:`BendingEnergy`:  sum_{j=1}^{N-1} kappa_j (theta_j - theta_{j-1})^2 / (2h)
  plus, for a clamped end at angle a, the half-segment joint kappa_0 (theta_0 - a)^2 / h;
- :class:`PinchingWork`:   + F x_N (load control only; -W of the pinching force);
- :class:`PressureWork`:   - p A with the polygon area A = h/2 sum_k u_k x r_k
  (only when the scene has p != 0);
- :class:`VeinWork`:       + sum_v t_v |r_v - b_v| with the junction r_v = (1 - w) r_k + w r_{k+1}
  on the polygon (s_v = (k + w) h; only when the scene has veins).

Constraints: y_N = 0, and x_N = d under displacement control.  The discrete
Euler-Lagrange equations reproduce the first integral
``M_j = M_0 - F y_j + lam x_j + p/2 (|r_j - c|^2 - |c|^2)`` exactly at the nodes,
which the result uses as a residual check.

Two kinematic formulations are offered.  ``"angles"`` keeps only theta as
unknowns (positions are cumulative sums): for p = 0 the Hessian is tridiagonal.
``"lifted"`` adds node coordinates as unknowns tied by equality constraints, so
that the area and vein terms stay sparse; it is used when either is present.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca

if TYPE_CHECKING:   # the terms read the kinematics they are given; no import at run time
    from ..discretisation.kinematics import Kinematics, ModelSpec, Parameters

__all__ = ["BendingEnergy", "PinchingWork", "PressureWork", "VeinWork", "model_terms"]


class BendingEnergy:
    """E_bend = 1/2 int kappa phi'^2, joint-based (see module docstring)."""

    name = "bending"

    def __init__(self, start: str, end: str):
        self.start, self.end = start, end

    def expression(self, kin: Kinematics, par: Parameters):
        th, k, h, n = kin.theta, par.kappa, kin.h, kin.n
        e = ca.sum1(k[1:n] * (th[1:] - th[:-1]) ** 2) / (2 * h)
        if self.start == "clamped":
            e += k[0] * (th[0] - par.start_angle) ** 2 / h
        if self.end == "clamped":
            e += k[n] * (par.end_angle - th[n - 1]) ** 2 / h
        return e


class PinchingWork:
    """+F x(L): minus the work of the pinching force (load control)."""

    name = "pinching"

    def expression(self, kin: Kinematics, par: Parameters):
        return par.force * kin.x[kin.n]


class PressureWork:
    """-p A: minus the work of the blade pressure; A is the signed polygon area."""

    name = "pressure"

    def expression(self, kin: Kinematics, par: Parameters):
        return -par.pressure * area_expression(kin)


class VeinWork:
    """+sum_v t_v |r(s_v) - b_v|: minus the work of the veins' cable tensions (a point force at each junction).

    ``segments`` holds, per vein, the segment k of its junction; the parameters give
    its position w on that segment, its anchor b and its tension t.
    """

    name = "veins"

    def __init__(self, segments: tuple):
        self.segments = tuple(int(k) for k in segments)

    def expression(self, kin: Kinematics, par: Parameters):
        e = 0
        for i, k in enumerate(self.segments):
            w, bx, by, t = (par.veins[j, i] for j in range(4))
            xv = (1 - w) * kin.x[k] + w * kin.x[k + 1]
            yv = (1 - w) * kin.y[k] + w * kin.y[k + 1]
            e += t * ca.sqrt((xv - bx) ** 2 + (yv - by) ** 2)
        return e


def area_expression(kin: Kinematics):
    """Blade area h/2 sum_k (cos theta_k y_k - sin theta_k x_k), positive above the chord."""
    xk, yk = kin.x[:-1], kin.y[:-1]
    return kin.h / 2 * ca.sum1(ca.cos(kin.theta) * yk - ca.sin(kin.theta) * xk)


def model_terms(spec: ModelSpec):
    """The energy terms a scene needs -- and no others."""
    terms = [BendingEnergy(spec.start, spec.end)]
    if spec.control == "load":
        terms.append(PinchingWork())
    if spec.pressure:
        terms.append(PressureWork())
    if spec.veins:
        terms.append(VeinWork(spec.veins))
    return terms
