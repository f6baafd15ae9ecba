"""Closed forms for the pinned-pinned uniform elastica (first mode).

With ``m = sin^2(alpha/2)`` and ``u = 2K(m) s + K(m)`` the solution of
``kappa phi'' = -F sin phi``, ``phi'(0) = phi'(1) = 0``, ``y(1) = 0`` is

    sin(phi/2) = sqrt(m) sn(u|m),   x = (E(am u|m) - E(m))/K - s,
    y = -sqrt(m) cn(u|m)/K,         F = 4 K(m)^2 kappa.

:func:`elliptic_uniform` evaluates it for a given ``alpha = phi(0)``,
:func:`elliptic_alpha_for_force` inverts ``F(alpha)``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy import optimize, special

from .._checks import real
from ..results.status import Status
from ._common import count, finished

__all__ = ["EllipticSolution", "elliptic_alpha_for_force", "elliptic_fields", "elliptic_uniform"]


@dataclass(frozen=True)
class EllipticSolution:
    """Closed-form pinned-pinned uniform elastica (first mode).

    Attributes
    ----------
    alpha : float
        ``phi(0)`` in radians; ``phi(1) = -alpha``.
    kappa : float
        Uniform stiffness.
    m : float
        Elliptic parameter ``sin^2(alpha / 2)``.
    force : float
        Pinching force ``F = 4 K(m)^2 kappa = (2K/pi)^2 pi^2 kappa``.
    force_ratio : float
        ``F / F_cr`` with ``F_cr = pi^2 kappa``.
    chord : float
        ``x(1) = 2 E(m)/K(m) - 1``.
    y_max : float
        Height of the arch, ``sqrt(m)/K(m)`` (at ``s = 1/2``).
    area : float
        Blade area ``1/2 int (cos phi y - sin phi x) ds``.
    energy : float
        Bending energy ``1/2 int kappa phi'^2 ds``.
    s, x, y, phi, kappa_phi_prime : ndarray, shape (n,)
        Arc length, position, tangent angle and moment on ``n`` equal nodes.
    success : bool
        Always True (a closed form).
    status : Status
        ``Status.SUCCESS``.
    message : str
        Which closed form.
    nfev : int
        0 (nothing is iterated).
    wall_time : float
        Seconds spent in :func:`~wingopt.references.elliptic_uniform`.

    Examples
    --------
    At ``phi(0) = pi/2``, ``m = sin^2(pi/4) = 1/2``; the force ratio and the chord are
    the closed forms ``(2K/pi)^2`` and ``2E/K - 1`` of scipy's complete integrals:

    >>> import numpy as np
    >>> from scipy import special
    >>> from wingopt.references import elliptic_uniform
    >>> sol = elliptic_uniform(np.pi / 2, kappa=0.1)
    >>> K, E = special.ellipk(0.5), special.ellipe(0.5)
    >>> round(sol.m, 12), round(sol.force_ratio, 4), round(float(2 * K / np.pi) ** 2, 4)
    (0.5, 1.3932, 1.3932)
    >>> round(sol.force / (np.pi ** 2 * 0.1), 4)            # F / F_cr, F_cr = pi^2 kappa / L^2
    1.3932
    >>> round(sol.chord, 4), round(float(2 * E / K - 1), 4), round(sol.y_max, 4)
    (0.4569, 0.4569, 0.3814)
    >>> x, y, phi = sol.sample(np.array([0.5, 1.0]))          # the top of the arch, the far end
    >>> np.round(y, 4).tolist(), np.round(phi, 4).tolist()
    ([0.3814, 0.0], [0.0, -1.5708])
    >>> sol.success, sol.status.name, sol.nfev
    (True, 'SUCCESS', 0)
    """

    alpha: float
    kappa: float
    m: float
    force: float
    force_ratio: float
    chord: float
    y_max: float
    area: float
    energy: float
    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    phi: np.ndarray
    kappa_phi_prime: np.ndarray
    success: bool = True
    status: Status = Status.SUCCESS
    message: str = "closed-form pinned-pinned uniform elastica (first mode)"
    nfev: int = 0
    wall_time: float = float("nan")

    @property
    def reaction(self) -> float:
        """Vertical end reaction: 0 for pinned-pinned."""
        return 0.0

    @property
    def phi0(self) -> float:
        """``phi(0)``, the same as ``alpha``."""
        return self.alpha

    def sample(self, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Closed-form ``(x, y, phi)`` at arc lengths ``s`` (any shape, in [0, 1])."""
        s = np.asarray(s, dtype=float)
        x, y, phi, _ = elliptic_fields(self.m, s)
        return x, y, phi

    @property
    def parameters(self) -> dict:
        """Shooting parameters usable as ``guess`` for :func:`shoot`."""
        return {
            "phi0": self.alpha,
            "moment": 0.0,
            "force": self.force,
            "reaction": 0.0,
            "chord": self.chord,
        }


def _ellipeinc(phi, m: float) -> np.ndarray:
    """Incomplete elliptic integral E(phi|m) by Carlson's R_F and R_D.

    ``scipy.special.ellipeinc`` (1.17.1) returns wrong values at isolated
    arguments (E(1.9384070927630093 | 0.25) = 1.4213 instead of 1.7881), so the
    argument is reduced to [-pi/2, pi/2] and the symmetric forms are used.
    """
    phi = np.asarray(phi, dtype=float)
    j = np.round(phi / np.pi)
    r = phi - j * np.pi
    sn = np.sin(r)
    c2 = np.cos(r) ** 2
    d = 1.0 - m * sn * sn
    return (
        2.0 * j * special.ellipe(m)
        + sn * special.elliprf(c2, d, 1.0)
        - (m / 3.0) * sn**3 * special.elliprd(c2, d, 1.0)
    )


def elliptic_fields(m: float, s: np.ndarray):
    """Closed-form ``(x, y, phi, phi')`` of the first mode with parameter ``m``, each of the shape of ``s``.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.references.elliptic import elliptic_fields
    >>> x, y, phi, dphi = elliptic_fields(0.5, np.array([0.0, 0.5, 1.0]))
    >>> np.round(phi, 6).tolist(), np.round(dphi, 6).tolist()[::2]     # phi(0) = pi/2, no end moments
    ([1.570796, 0.0, -1.570796], [0.0, 0.0])
    """
    k = math.sqrt(m)
    K = float(special.ellipk(m))
    E = float(special.ellipe(m))
    omega = 2.0 * K
    u = omega * s + K
    sn, cn, _, am = special.ellipj(u, m)
    eps = _ellipeinc(am, m)
    x = (2.0 / omega) * (eps - E) - s
    y = -(2.0 * k / omega) * cn
    phi = 2.0 * np.arcsin(np.clip(k * sn, -1.0, 1.0))
    phi_prime = 2.0 * k * omega * cn
    return x, y, phi, phi_prime


def elliptic_uniform(alpha, kappa=1.0, n: int = 401) -> EllipticSolution:
    """Closed-form pinned-pinned uniform elastica (first mode) with ``phi(0) = alpha``.

    With ``m = sin^2(alpha/2)`` and ``u = 2K(m) s + K(m)``:
    ``sin(phi/2) = sqrt(m) sn(u|m)``, ``x = (E(am u) - E(m))/K - s``,
    ``y = -sqrt(m) cn(u|m)/K``, ``F = 4 K^2 kappa``.

    Parameters
    ----------
    alpha : float
        ``phi(0)`` in radians, ``0 < alpha < pi``.
    kappa : float
        Uniform bending stiffness (> 0).
    n : int
        Number of equally spaced nodes in the returned arrays (>= 2).

    Returns
    -------
    EllipticSolution
        ``force``, ``chord`` (= x(1)), ``y_max`` and arrays ``s, x, y, phi,
        kappa_phi_prime`` of shape ``(n,)``.

    Raises
    ------
    ValueError
        ``alpha`` outside ``(0, pi)``, ``kappa <= 0`` or ``n < 2``.

    Examples
    --------
    The closed form against the solver, at the closed form's own force:

    >>> import numpy as np, wingopt
    >>> from wingopt.references import elliptic_uniform
    >>> exact = elliptic_uniform(np.pi / 2, kappa=0.1)
    >>> scene = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.1), force=exact.force)
    >>> shape = wingopt.solve(scene, tolerance=1e-8)
    >>> bool(abs(shape.chord - exact.chord) < 1e-7), bool(abs(shape.phi[0] - np.pi / 2) < 1e-6)
    (True, True)
    """
    started = time.perf_counter()
    alpha = real("alpha", alpha)
    if not 0.0 < alpha < math.pi:
        raise ValueError(f"alpha must lie in (0, pi) radians, got {alpha!r}")
    kappa = real("kappa", kappa, positive=True)
    n = count("n", n, 2)
    m = math.sin(alpha / 2.0) ** 2
    K = float(special.ellipkm1(math.cos(alpha / 2.0) ** 2))  # = K(m), accurate near m = 1
    E = float(special.ellipe(m))
    force = 4.0 * K * K * kappa
    s = np.linspace(0.0, 1.0, n)
    x, y, phi, dphi = elliptic_fields(m, s)
    # Exact ends (the formulas give them to round-off).
    x[-1] = 2.0 * E / K - 1.0
    y[0] = y[-1] = 0.0
    x[0] = 0.0
    # Area and energy by Gauss-Legendre quadrature on the closed form.
    g, w = np.polynomial.legendre.leggauss(64)
    sg = 0.5 * (g + 1.0)
    xg, yg, pg, dg = elliptic_fields(m, sg)
    area = 0.25 * float(np.sum(w * (np.cos(pg) * yg - np.sin(pg) * xg)))
    energy = 0.25 * kappa * float(np.sum(w * dg * dg))
    sol = EllipticSolution(
        alpha=alpha,
        kappa=kappa,
        m=m,
        force=force,
        force_ratio=(2.0 * K / math.pi) ** 2,
        chord=2.0 * E / K - 1.0,
        y_max=math.sqrt(m) / K,
        area=area,
        energy=energy,
        s=s,
        x=x,
        y=y,
        phi=phi,
        kappa_phi_prime=kappa * dphi,
    )
    return finished(sol, started)


def elliptic_alpha_for_force(force, kappa=1.0) -> float:
    """Invert ``F = 4 K(sin^2(alpha/2))^2 kappa`` for the first-mode ``alpha``.

    Parameters
    ----------
    force : float
        Pinching force (> pi^2 kappa).
    kappa : float
        Uniform stiffness (> 0).

    Returns
    -------
    float
        ``alpha = phi(0)`` in ``(0, pi)`` radians.

    Raises
    ------
    ValueError
        If ``force <= pi^2 kappa`` (below buckling only the straight rod exists).

    Examples
    --------
    The inverse of :func:`elliptic_uniform`'s force:

    >>> from wingopt.references import elliptic_alpha_for_force, elliptic_uniform
    >>> alpha = elliptic_alpha_for_force(2.0, kappa=0.1)
    >>> round(alpha, 4), round(elliptic_uniform(alpha, kappa=0.1).force, 10)
    (2.1907, 2.0)
    >>> elliptic_alpha_for_force(0.9, kappa=0.1)
    Traceback (most recent call last):
    ...
    ValueError: force must exceed the buckling force pi^2 kappa = 0.98696 for a buckled first mode, got 0.9
    """
    force = real("force", force)
    kappa = real("kappa", kappa, positive=True)
    f_cr = math.pi**2 * kappa
    if force <= f_cr:
        raise ValueError(
            f"force must exceed the buckling force pi^2 kappa = {f_cr:.6g} "
            f"for a buckled first mode, got {force!r}"
        )
    target = 0.5 * math.sqrt(force / kappa)  # K(m)
    # K as a function of the complementary parameter m1 = cos^2(alpha/2) is monotone.
    g = lambda m1: float(special.ellipkm1(m1)) - target
    lo = 1e-300
    if g(lo) < 0:
        raise ValueError(f"force {force!r} is too large to invert in double precision")
    m1 = optimize.brentq(g, lo, 1.0, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500)
    return 2.0 * math.acos(math.sqrt(m1))
