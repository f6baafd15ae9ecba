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

import casadi as ca

from .kinematics import Kinematics, ModelSpec, Parameters

__all__ = ["BendingEnergy", "PinchingWork", "PressureWork", "VeinWork", "model_terms"]


class BendingEnergy:
    """E_bend = 1/2 int kappa phi'^2, joint-based (see module docstring).

    Parameters
    ----------
    start, end : {"pinned", "clamped"}
        The end conditions; a clamped end adds the half-segment joint between the
        clamp angle and the first (last) segment.

    Examples
    --------
    A circular arc from phi(0) = a to phi(1) = -a with uniform kappa has
    E = 1/2 kappa (2a)^2 = 2 kappa a^2 = 0.05 here.  Pinned ends leave out the two end
    half-joints, (N - 1)/N of it; clamped at +-a, the sum is exact:

    >>> import casadi as ca, numpy as np
    >>> from wingopt.discretisation import Kinematics, ModelSpec, Parameters
    >>> from wingopt.discretisation import BendingEnergy
    >>> n, a = 8, 0.5
    >>> theta = a * (1 - 2 * (np.arange(n) + 0.5) / n)        # segment angles on the arc
    >>> for end in ("pinned", "clamped"):
    ...     kin, par = Kinematics(ModelSpec(segments=n, start=end, end=end)), Parameters(n)
    ...     e = ca.Function("e", [kin.w, par.vector], [BendingEnergy(end, end).expression(kin, par)])
    ...     angles = (a, -a) if end == "clamped" else (None, None)
    ...     values = Parameters.pack(np.full(n + 1, 0.1), 1.0, 0.0, None, *angles)
    ...     print(end, round(float(e(theta, values)), 6))
    pinned 0.04375
    clamped 0.05
    """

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
    """+F x(L): minus the work of the pinching force (load control).

    Examples
    --------
    Segments on a semicircle (phi from pi/2 to -pi/2): the chord is its diameter, about
    2/pi = 0.637, so the term is F x(L) = 2 x 0.637:

    >>> import casadi as ca, numpy as np
    >>> from wingopt.discretisation import Kinematics, ModelSpec, Parameters
    >>> from wingopt.discretisation import PinchingWork
    >>> n = 64
    >>> kin, par = Kinematics(ModelSpec(segments=n)), Parameters(n)
    >>> work = ca.Function("w", [kin.w, par.vector], [PinchingWork().expression(kin, par)])
    >>> theta = np.pi / 2 * (1 - 2 * (np.arange(n) + 0.5) / n)
    >>> values = Parameters.pack(np.full(n + 1, 0.1), 2.0, 0.0, None, None, None)   # F = 2
    >>> round(float(work(theta, values)) / 2.0, 3)
    0.637
    """

    name = "pinching"

    def expression(self, kin: Kinematics, par: Parameters):
        return par.force * kin.x[kin.n]


class PressureWork:
    """-p A: minus the work of the blade pressure; A is the signed polygon area.

    Examples
    --------
    The n segments on a semicircle of perimeter 1 (radius 1/pi) enclose with the
    chord the inscribed polygon, of area n/2 R^2 sin(pi/n) with R = h / (2 sin(pi/2n)),
    just under the half disc's 1/(2 pi):

    >>> import casadi as ca, numpy as np
    >>> from wingopt.discretisation import Kinematics, ModelSpec, Parameters
    >>> from wingopt.discretisation import PressureWork
    >>> n, p = 64, 2.0
    >>> kin, par = Kinematics(ModelSpec(segments=n, pressure=True)), Parameters(n)
    >>> work = ca.Function("w", [kin.w, par.vector], [PressureWork().expression(kin, par)])
    >>> theta = np.pi / 2 * (1 - 2 * (np.arange(n) + 0.5) / n)
    >>> area = -float(work(theta, Parameters.pack(np.full(n + 1, 0.1), 1.0, p, None, None, None))) / p
    >>> R = (1 / n) / (2 * np.sin(np.pi / (2 * n)))
    >>> bool(abs(area - n / 2 * R ** 2 * np.sin(np.pi / n)) < 1e-12), round(area, 4), round(1 / (2 * np.pi), 4)
    (True, 0.1591, 0.1592)
    """

    name = "pressure"

    def expression(self, kin: Kinematics, par: Parameters):
        return -par.pressure * area_expression(kin)


class VeinWork:
    """``+sum_v t_v |r(s_v) - b_v|``: minus the work of the veins' cable tensions (a point force at each junction).

    ``segments`` holds, per vein, the segment k of its junction; the parameters give
    its position w on that segment, its anchor b and its tension t.

    Examples
    --------
    A straight margin with a vein at s = 0.5 (segment 2 of 4, w = 0) pulled by t = 0.3
    towards an anchor 0.2 below it:

    >>> import casadi as ca, numpy as np
    >>> from wingopt.discretisation import Kinematics, ModelSpec, Parameters
    >>> from wingopt.discretisation.energy import VeinWork
    >>> n = 4
    >>> kin, par = Kinematics(ModelSpec(segments=n, veins=(2,))), Parameters(n, veins=1)
    >>> work = ca.Function("w", [kin.w, par.vector], [VeinWork((2,)).expression(kin, par)])
    >>> values = Parameters.pack(np.full(n + 1, 0.1), 1.0, 0.0, None, None, None,
    ...                          veins=[(0.0, 0.5, -0.2, 0.3)])
    >>> round(float(work(np.zeros(n), values)), 6)        # t |r_v - b| = 0.3 x 0.2
    0.06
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
    """Blade area h/2 sum_k (cos theta_k y_k - sin theta_k x_k), positive above the chord.

    The sum is the polygon's area by the shoelace formula: a margin running
    clockwise above the chord has A > 0.
    """
    xk, yk = kin.x[:-1], kin.y[:-1]
    return kin.h / 2 * ca.sum1(ca.cos(kin.theta) * yk - ca.sin(kin.theta) * xk)


def model_terms(spec: ModelSpec) -> list:
    """The energy terms of the NLP that ``spec`` describes -- and no others.

    Bending always; the pinching work under load control (under displacement control
    the chord is a constraint); the pressure work only when ``spec.pressure``; the
    vein work only when ``spec.veins``.

    Parameters
    ----------
    spec : ModelSpec
        What the NLP contains (:class:`wingopt.discretisation.ModelSpec`).

    Returns
    -------
    list
        The terms, each with a ``name`` and ``expression(kin, par)``.

    Examples
    --------
    >>> from wingopt.discretisation import ModelSpec
    >>> from wingopt.discretisation import model_terms
    >>> [t.name for t in model_terms(ModelSpec(segments=100))]
    ['bending', 'pinching']
    >>> [t.name for t in model_terms(ModelSpec(segments=100, control="displacement", pressure=True,
    ...                                        veins=(40,)))]
    ['bending', 'pressure', 'veins']
    """
    terms = [BendingEnergy(spec.start, spec.end)]
    if spec.control == "load":
        terms.append(PinchingWork())
    if spec.pressure:
        terms.append(PressureWork())
    if spec.veins:
        terms.append(VeinWork(spec.veins))
    return terms
