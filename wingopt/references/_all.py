"""Independent reference solvers for the planar elastic wing margin.

These solvers share nothing with the CasADi/IPOPT forward solver (no CasADi, no
segment discretisation).  They exist to check it in tests and to act as peers
in benchmarks.

Model (nondimensional, L = 1).  The tangent angle ``phi(s)`` gives
``r(s) = int_0^s (cos phi, sin phi)``, ``r(0) = 0`` and the chord runs along +x to
``r(1) = (d, 0)``.  With pinching force ``F``, blade pressure ``p`` and the
vertical end reaction ``lam`` (multiplier of ``y(1) = 0``), equilibria solve

    (kappa phi')' = -F sin phi + lam cos phi + p u.(r - c),   c = r(1)/2,

which integrates once (the "first integral", ``M0 = kappa(0) phi'(0)``)

    kappa phi' = M0 - F y + lam x + (p/2) (|r - c|^2 - |c|^2).

The shooting solvers integrate this first-integral form, so pinned-pinned
shooting with ``p = 0`` is one-dimensional in ``phi(0)``.

Contents
--------
- :func:`elliptic_uniform`, :func:`elliptic_alpha_for_force` -- closed-form uniform
  elastica (pinned-pinned, first mode).
- :func:`shoot` -- high-accuracy shooting (``solve_ivp`` + ``brentq``/``root``) for
  pinned/clamped ends, load or displacement control, with or without pressure.
- :func:`shoot_all_pinned` -- every pinned-pinned equilibrium with ``phi(0)`` in
  ``(0, 2 pi)``.
- :func:`euler_shooting` -- the paper's method: explicit Euler on
  ``kappa phi'' + kappa' phi' = -F sin phi`` with a search on ``phi(0)``.
- :func:`bvp_peer` -- ``scipy.integrate.solve_bvp`` on the pinned-pinned problem.
- :func:`max_shape_error` -- max distance between a shape and a reference.

All return :class:`ReferenceSolution` (``elliptic_uniform`` returns
:class:`EllipticSolution`); both have ``sample(s) -> (x, y, phi)``.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy import integrate, optimize, special

from wingopt._checks import real

__all__ = [
    "EllipticSolution",
    "ReferenceSolution",
    "elliptic_uniform",
    "elliptic_alpha_for_force",
    "shoot",
    "shoot_all_pinned",
    "euler_shooting",
    "bvp_peer",
    "max_shape_error",
]

logger = logging.getLogger(__name__)

_END_NAMES = {"pinned": "pinned", "clamped": "clamped", "fixed": "clamped"}
_GUESS_KEYS = ("phi0", "moment", "force", "reaction", "chord")
_CONVERGED_TOL = 1e-9


# ============================================================================ input checks
def _count(name: str, value, minimum: int) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}")
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def _end_name(name: str, value) -> str:
    if not isinstance(value, str) or value.lower() not in _END_NAMES:
        raise ValueError(f"{name} must be 'pinned' or 'clamped' (alias 'fixed'), got {value!r}")
    return _END_NAMES[value.lower()]


class _Kappa:
    """Stiffness on the unit interval: vectorised ``f``, fast ``scalar`` and breakpoints."""

    def __init__(self, kappa, name: str = "kappa"):
        # Local import keeps this module importable on its own.
        from wingopt.model.stiffness import Stiffness

        self.constant = None
        if isinstance(kappa, Stiffness):
            fun = kappa.on_unit_interval()
            bps = tuple(float(b) for b in kappa.unit_breakpoints)
            self.label = kappa.name
        elif (isinstance(kappa, (int, float, np.integer, np.floating))
              and not isinstance(kappa, bool)):
            value = real(name, kappa, positive=True)
            self.constant = value
            fun = lambda s: np.full(np.shape(s), value)  # noqa: E731
            bps = ()
            self.label = f"uniform {value:g}"
        elif callable(kappa):
            fun = kappa
            bps = tuple(float(b) for b in getattr(kappa, "unit_breakpoints", ()))
            self.label = getattr(kappa, "__name__", "kappa")
        else:
            raise TypeError(
                f"{name} must be a Stiffness, a callable on [0, 1] or a positive number, "
                f"got {type(kappa).__name__}")
        self._fun = fun
        self.breakpoints = tuple(b for b in sorted(set(bps)) if 0.0 < b < 1.0)
        grid = np.unique(np.concatenate([np.linspace(0.0, 1.0, 401), self.breakpoints]))
        try:
            vals = self.f(grid)
        except Exception as exc:  # a user callable that cannot take arrays
            raise TypeError(f"{name} must accept an ndarray of s in [0, 1]: {exc}") from exc
        if not np.all(np.isfinite(vals)):
            raise ValueError(f"{name} returned non-finite values (NaN or inf) on [0, 1]")
        if np.any(vals <= 0):
            raise ValueError(f"{name} must be > 0 on [0, 1]; got min {vals.min():.3g} "
                             f"at s={grid[np.argmin(vals)]:.4g}")
        self.min = float(vals.min())
        self.max = float(vals.max())
        # Rayleigh estimate of the buckling stiffness with the mode phi = cos(pi s):
        # F_cr ~ pi^2 kappa_eff, kappa_eff = 2 int kappa sin^2(pi s) ds.
        w = 2.0 * np.sin(np.pi * grid) ** 2
        self.effective = float(integrate.trapezoid(vals * w, grid))

    def f(self, s) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        return np.broadcast_to(np.asarray(self._fun(s), dtype=float), s.shape).astype(float)

    def scalar(self, s: float) -> float:
        if self.constant is not None:
            return self.constant
        return float(self.f(np.array([s]))[0])

    def segments(self) -> list[tuple[float, float]]:
        knots = (0.0, *self.breakpoints, 1.0)
        return list(zip(knots[:-1], knots[1:]))

    def derivative(self, s, h: float = 1e-5) -> np.ndarray:
        """Central finite difference of kappa (one-sided at the ends), shape of ``s``."""
        s = np.asarray(s, dtype=float)
        lo = np.clip(s - h, 0.0, 1.0)
        hi = np.clip(s + h, 0.0, 1.0)
        return (self.f(hi) - self.f(lo)) / (hi - lo)


# ============================================================================ results
@dataclass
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

    @property
    def reaction(self) -> float:
        return 0.0

    @property
    def phi0(self) -> float:
        return self.alpha

    def sample(self, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Closed-form ``(x, y, phi)`` at arc lengths ``s`` (any shape, in [0, 1])."""
        s = np.asarray(s, dtype=float)
        x, y, phi, _ = _elliptic_fields(self.m, s)
        return x, y, phi

    @property
    def parameters(self) -> dict:
        """Shooting parameters usable as ``guess`` for :func:`shoot`."""
        return {"phi0": self.alpha, "moment": 0.0, "force": self.force, "reaction": 0.0,
                "chord": self.chord}


@dataclass
class ReferenceSolution:
    """Result of a reference solver (scipy-like: a failed solve stays inspectable).

    Attributes
    ----------
    converged : bool
        True when the boundary conditions hold to about 1e-9 (shooting) or the
        solver reported success (``solve_bvp``, Euler search).
    status : int
        0 success, 1 root finder did not converge, 2 no root bracketed.
    message : str
        Human-readable outcome.
    method : str
        ``"shoot"``, ``"euler"`` or ``"bvp"``.
    start, end : str
        End conditions, ``"pinned"`` or ``"clamped"``.
    s, x, y, phi, kappa_phi_prime : ndarray, shape (n,)
        Nodes in arc length and the solution there; ``kappa_phi_prime`` is the
        bending moment ``kappa phi'``.
    force : float
        Pinching force ``F`` (given, or solved for under displacement control).
    reaction : float
        Vertical end reaction ``lam`` (0 for pinned-pinned).
    chord : float
        ``x(1)``.
    pressure : float
        Blade pressure ``p``.
    phi0 : float
        ``phi(0)``.
    moment0 : float
        ``kappa(0) phi'(0)`` (0 for a pinned start).
    area : float
        Blade area ``1/2 int (cos phi y - sin phi x) ds``.
    energy : float
        Bending energy ``1/2 int kappa phi'^2 ds``.
    residual : float
        Max abs of the boundary-condition residuals at the returned solution.
    first_integral_residual : float
        Max over the nodes of ``|q(s) - m(s)|``, where ``m`` is the first-integral
        moment and ``q`` the moment obtained by integrating the Euler-Lagrange
        equation ``q' = -F sin phi + lam cos phi + p u.(r - c)`` directly (shooting),
        or the solver's own moment (``bvp``, Euler).  NaN when not available.
    nfev : int
        Number of trajectory integrations (shooting) or function evaluations.
    """

    success: bool
    status: int
    message: str
    method: str
    start: str
    end: str
    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    phi: np.ndarray
    kappa_phi_prime: np.ndarray
    force: float
    reaction: float
    chord: float
    pressure: float
    phi0: float
    moment0: float
    area: float
    energy: float
    residual: float
    first_integral_residual: float = float("nan")
    nfev: int = 0
    _sampler: Callable | None = field(default=None, repr=False, compare=False)

    def sample(self, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x, y, phi)`` at arc lengths ``s`` (any shape, in [0, 1]).

        Uses the integrator's dense output (shooting), the collocation
        interpolant (``bvp``) or linear interpolation (Euler).
        """
        s = np.asarray(s, dtype=float)
        if self._sampler is None:
            flat = s.ravel()
            out = [np.interp(flat, self.s, v).reshape(s.shape) for v in (self.x, self.y, self.phi)]
            return out[0], out[1], out[2]
        return self._sampler(s)

    @property
    def parameters(self) -> dict:
        """Shooting parameters of this solution, usable as ``guess`` for :func:`shoot`."""
        return {"phi0": self.phi0, "moment": self.moment0, "force": self.force,
                "reaction": self.reaction, "chord": self.chord}

    @property
    def is_wing(self) -> bool:
        """True for a first-mode wing: ``0 < phi0 < pi`` and the margin above the chord."""
        inner = self.y[1:-1]
        return bool(0.0 < self.phi0 < np.pi and inner.size and np.all(inner > -1e-10)
                    and inner.max() > 1e-8)

    @property
    def crossings(self) -> int:
        """Number of interior sign changes of ``y`` (0 for a wing)."""
        inner = self.y[1:-1]
        sig = np.sign(inner[np.abs(inner) > 1e-10])
        return int(np.count_nonzero(np.diff(sig)))


# ============================================================================ elliptic oracle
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
    return (2.0 * j * special.ellipe(m) + sn * special.elliprf(c2, d, 1.0)
            - (m / 3.0) * sn ** 3 * special.elliprd(c2, d, 1.0))


def _elliptic_fields(m: float, s: np.ndarray):
    """Closed-form pinned-pinned first mode for parameter ``m`` at ``s`` (unit length)."""
    k = math.sqrt(m)
    K = float(special.ellipk(m))
    E = float(special.ellipe(m))
    omega = 2.0 * K
    u = omega * s + K
    sn, cn, dn, am = special.ellipj(u, m)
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
    """
    alpha = real("alpha", alpha)
    if not 0.0 < alpha < math.pi:
        raise ValueError(f"alpha must lie in (0, pi) radians, got {alpha!r}")
    kappa = real("kappa", kappa, positive=True)
    n = _count("n", n, 2)
    m = math.sin(alpha / 2.0) ** 2
    K = float(special.ellipkm1(math.cos(alpha / 2.0) ** 2))  # = K(m), accurate near m = 1
    E = float(special.ellipe(m))
    force = 4.0 * K * K * kappa
    s = np.linspace(0.0, 1.0, n)
    x, y, phi, dphi = _elliptic_fields(m, s)
    # Exact ends (the formulas give them to round-off).
    x[-1] = 2.0 * E / K - 1.0
    y[0] = y[-1] = 0.0
    x[0] = 0.0
    # Area and energy by Gauss-Legendre quadrature on the closed form.
    g, w = np.polynomial.legendre.leggauss(64)
    sg = 0.5 * (g + 1.0)
    xg, yg, pg, dg = _elliptic_fields(m, sg)
    area = 0.25 * float(np.sum(w * (np.cos(pg) * yg - np.sin(pg) * xg)))
    energy = 0.25 * kappa * float(np.sum(w * dg * dg))
    return EllipticSolution(alpha=alpha, kappa=kappa, m=m, force=force,
                            force_ratio=(2.0 * K / math.pi) ** 2, chord=2.0 * E / K - 1.0,
                            y_max=math.sqrt(m) / K, area=area, energy=energy,
                            s=s, x=x, y=y, phi=phi, kappa_phi_prime=kappa * dphi)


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
    """
    force = real("force", force)
    kappa = real("kappa", kappa, positive=True)
    f_cr = math.pi ** 2 * kappa
    if force <= f_cr:
        raise ValueError(f"force must exceed the buckling force pi^2 kappa = {f_cr:.6g} "
                         f"for a buckled first mode, got {force!r}")
    target = 0.5 * math.sqrt(force / kappa)  # K(m)
    # K as a function of the complementary parameter m1 = cos^2(alpha/2) is monotone.
    g = lambda m1: float(special.ellipkm1(m1)) - target  # noqa: E731
    lo = 1e-300
    if g(lo) < 0:
        raise ValueError(f"force {force!r} is too large to invert in double precision")
    m1 = optimize.brentq(g, lo, 1.0, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500)
    return 2.0 * math.acos(math.sqrt(m1))


# ============================================================================ shooting core
@dataclass
class _Params:
    phi0: float
    moment: float
    force: float
    reaction: float
    chord: float
    pressure: float


def _rhs_factory(K: _Kappa, P: _Params):
    M0, F, lam, d, p = P.moment, P.force, P.reaction, P.chord, P.pressure
    half_p = 0.5 * p
    kscalar = K.scalar
    cos, sin = math.cos, math.sin

    def rhs(s, z):
        phi, x, y = z[0], z[1], z[2]
        m = M0 - F * y + lam * x + half_p * (x * x + y * y - d * x)
        k = kscalar(s)
        c, sn = cos(phi), sin(phi)
        return [m / k, c, sn,
                -F * sn + lam * c + p * (c * (x - 0.5 * d) + sn * y),
                0.5 * (c * y - sn * x),
                0.5 * m * m / k]

    return rhs


def _moment(P: _Params, x, y):
    return (P.moment - P.force * y + P.reaction * x
            + 0.5 * P.pressure * (x * x + y * y - P.chord * x))


def _integrate(K: _Kappa, P: _Params, *, dense: bool, method: str, rtol: float, atol: float):
    """Integrate state (phi, x, y, q, area, energy) over [0, 1], restarting at breakpoints.

    Returns the final state (6,) and the list of (a, b, OdeSolution) segments.
    """
    rhs = _rhs_factory(K, P)
    z = np.array([P.phi0, 0.0, 0.0, P.moment, 0.0, 0.0])
    pieces = []
    for a, b in K.segments():
        sol = integrate.solve_ivp(rhs, (a, b), z, method=method, rtol=rtol, atol=atol,
                                  dense_output=dense)
        if sol.status != 0:
            raise RuntimeError(f"solve_ivp failed on [{a:.4g}, {b:.4g}]: {sol.message}")
        z = sol.y[:, -1].copy()
        if dense:
            pieces.append((a, b, sol.sol))
    return z, pieces


def _dense_eval(pieces, s: np.ndarray) -> np.ndarray:
    """Evaluate piecewise dense output at ``s`` (any shape) -> (6,) + s.shape."""
    flat = np.clip(np.asarray(s, dtype=float).ravel(), 0.0, 1.0)
    out = np.empty((6, flat.size))
    edges = np.array([p[1] for p in pieces[:-1]])
    idx = np.searchsorted(edges, flat, side="right")
    for i, (_, _, sol) in enumerate(pieces):
        sel = idx == i
        if np.any(sel):
            out[:, sel] = sol(flat[sel])
    return out.reshape((6,) + np.shape(s))


@dataclass
class _Case:
    """Which shooting parameters are unknown and which end conditions close the problem."""

    start: str
    end: str
    start_angle: float | None
    end_angle: float | None
    force: float | None        # None: displacement control
    chord: float | None        # given chord, or None
    pressure: float
    free_chord: bool | None = None  # None: the chord is unknown iff load control with p != 0

    @property
    def unknowns(self) -> list[str]:
        names = ["phi0" if self.start == "pinned" else "moment"]
        if not (self.start == "pinned" and self.end == "pinned"):
            names.append("reaction")
        if self.force is None:
            names.append("force")
        elif self.pressure != 0.0 if self.free_chord is None else self.free_chord:
            names.append("chord")
        return names

    def params(self, values: dict) -> _Params:
        phi0 = values["phi0"] if self.start == "pinned" else self.start_angle
        moment = 0.0 if self.start == "pinned" else values["moment"]
        force = values["force"] if self.force is None else self.force
        reaction = values.get("reaction", 0.0) if "reaction" in self.unknowns else 0.0
        chord = self.chord if self.chord is not None else values.get("chord", 0.0)
        return _Params(float(phi0), float(moment), float(force), float(reaction), float(chord),
                       self.pressure)

    def residuals(self, P: _Params, zend: np.ndarray) -> np.ndarray:
        phi1, x1, y1 = zend[0], zend[1], zend[2]
        res = [y1]
        if "reaction" in self.unknowns:
            res.append(phi1 - self.end_angle if self.end == "clamped" else _moment(P, x1, y1))
        if "force" in self.unknowns or "chord" in self.unknowns:
            res.append(x1 - P.chord)
        return np.array(res)

    def all_residuals(self, P: _Params, zend: np.ndarray) -> np.ndarray:
        """Every boundary condition (also those satisfied by construction)."""
        phi1, x1, y1 = zend[0], zend[1], zend[2]
        res = [y1]
        res.append(phi1 - self.end_angle if self.end == "clamped" else _moment(P, x1, y1))
        if self.chord is not None or "chord" in self.unknowns:
            res.append(x1 - P.chord)
        return np.array(res)


def _build_result(K: _Kappa, case: _Case, P: _Params, *, method: str, rtol: float, atol: float,
                  n_out: int, converged_hint: bool, message: str, nfev: int,
                  status: int | None = None) -> ReferenceSolution:
    zend, pieces = _integrate(K, P, dense=True, method=method, rtol=rtol, atol=atol)
    s = np.linspace(0.0, 1.0, n_out)
    Z = _dense_eval(pieces, s)
    Z[:, 0] = [P.phi0, 0.0, 0.0, P.moment, 0.0, 0.0]
    Z[:, -1] = zend
    mom = _moment(P, Z[1], Z[2])
    res = case.all_residuals(P, zend)
    residual = float(np.max(np.abs(res)))
    converged = bool(converged_hint and residual < _CONVERGED_TOL)
    if status is None:
        status = 0 if converged else 1
    if not converged and status == 0:
        status = 1
    if not converged and converged_hint:
        message = f"{message}; boundary residual {residual:.2e} above {_CONVERGED_TOL:g}"

    def sampler(q):
        q = np.asarray(q, dtype=float)
        Zq = _dense_eval(pieces, q)
        return Zq[1], Zq[2], Zq[0]

    return ReferenceSolution(
        success=converged, status=status, message=message, method="shoot",
        start=case.start, end=case.end, s=s, x=Z[1].copy(), y=Z[2].copy(), phi=Z[0].copy(),
        kappa_phi_prime=mom, force=P.force, reaction=P.reaction, chord=float(zend[1]),
        pressure=P.pressure, phi0=P.phi0, moment0=P.moment, area=float(zend[4]),
        energy=float(zend[5]), residual=residual,
        first_integral_residual=float(np.max(np.abs(Z[3] - mom))), nfev=nfev, _sampler=sampler)


# ---------------------------------------------------------------------------- pinned scan
def _rk4_pinned_y1(K: _Kappa, force: float, phi0: np.ndarray, steps_per_unit: int | None = None):
    """Fixed-step RK4 of the pinned-pinned (p = 0) first-integral ODE, vectorised in phi0.

    Returns y(1) for every starting angle, shape ``phi0.shape``.
    """
    omega = math.sqrt(abs(force) / K.min) if force != 0 else 1.0
    n_total = steps_per_unit or int(min(20000, max(800, 60.0 * omega)))
    phi = np.array(phi0, dtype=float)
    x = np.zeros_like(phi)
    y = np.zeros_like(phi)
    for a, b in K.segments():
        n = max(8, int(math.ceil(n_total * (b - a))))
        h = (b - a) / n
        nodes = a + h * np.arange(n + 1)
        kn = K.f(nodes)
        km = K.f(nodes[:-1] + 0.5 * h)
        for i in range(n):
            k0, k1, k2 = kn[i], km[i], kn[i + 1]
            # stage 1
            d1p = -force * y / k0
            c1, s1 = np.cos(phi), np.sin(phi)
            # stage 2
            p2 = phi + 0.5 * h * d1p
            y2 = y + 0.5 * h * s1
            d2p = -force * y2 / k1
            c2, s2 = np.cos(p2), np.sin(p2)
            # stage 3
            p3 = phi + 0.5 * h * d2p
            y3 = y + 0.5 * h * s2
            d3p = -force * y3 / k1
            c3, s3 = np.cos(p3), np.sin(p3)
            # stage 4
            p4 = phi + h * d3p
            y4 = y + h * s3
            d4p = -force * y4 / k2
            c4, s4 = np.cos(p4), np.sin(p4)
            phi = phi + h / 6.0 * (d1p + 2 * d2p + 2 * d3p + d4p)
            x = x + h / 6.0 * (c1 + 2 * c2 + 2 * c3 + c4)
            y = y + h / 6.0 * (s1 + 2 * s2 + 2 * s3 + s4)
    return y


def _brackets(grid: np.ndarray, values: np.ndarray) -> list[tuple[float, float]]:
    out = []
    for i in range(grid.size - 1):
        fa, fb = values[i], values[i + 1]
        if fa == 0.0:
            out.append((grid[i], grid[i]))
        elif fa * fb < 0.0:
            out.append((grid[i], grid[i + 1]))
    if values[-1] == 0.0:
        out.append((grid[-1], grid[-1]))
    return out


class _PinnedRoots:
    """Accurate pinned-pinned (p = 0, load control) root polishing of y(1; phi0) = 0."""

    def __init__(self, K, force, method, rtol, atol):
        self.K, self.force, self.method, self.rtol, self.atol = K, force, method, rtol, atol
        self.nfev = 0
        self.case = _Case("pinned", "pinned", None, None, force, None, 0.0)

    def y1(self, phi0: float) -> float:
        self.nfev += 1
        P = _Params(phi0, 0.0, self.force, 0.0, 0.0, 0.0)
        z, _ = _integrate(self.K, P, dense=False, method=self.method, rtol=self.rtol,
                          atol=self.atol)
        return float(z[2])

    def polish(self, a: float, b: float) -> tuple[float | None, str]:
        if a == b:
            return a, "root on the scan grid"
        fa, fb = self.y1(a), self.y1(b)
        scale = 1e-13
        if fa == 0.0 or (abs(fa) < scale and abs(fa) <= abs(fb)):
            return a, "root at bracket end"
        if fb == 0.0 or abs(fb) < scale:
            return b, "root at bracket end"
        if fa * fb > 0.0:
            return None, f"bracket [{a:.6g}, {b:.6g}] lost its sign change at full accuracy"
        root = optimize.brentq(self.y1, a, b, xtol=1e-14, rtol=4 * np.finfo(float).eps,
                               maxiter=200)
        return float(root), "brentq"

    def solution(self, phi0, n_out, message, success=True, status=None):
        P = _Params(phi0, 0.0, self.force, 0.0, 0.0, 0.0)
        return _build_result(self.K, self.case, P, method=self.method, rtol=self.rtol,
                             atol=self.atol, n_out=n_out, converged_hint=success,
                             message=message, nfev=self.nfev, status=status)


def _scan_grid(lo: float, hi: float, n: int) -> np.ndarray:
    return np.linspace(lo, hi, n + 2)[1:-1]


def _pinned_first_root(K, force, hint, method, rtol, atol, n_out, n_scan=181):
    """Scan phi0 in (0, pi), polish brackets and return the chosen wing root as a solution."""
    roots = _PinnedRoots(K, force, method, rtol, atol)
    grid = _scan_grid(0.0, math.pi, n_scan)
    vals = _rk4_pinned_y1(K, force, grid)
    brackets = _brackets(grid, vals)
    if not brackets:
        best = float(grid[np.argmin(np.abs(vals))])
        msg = (f"no sign change of y(1; phi0) for phi0 in (0, pi) at force={force:g} "
               f"(below buckling?); returning the scan point phi0={best:.4g} with least |y(1)|")
        logger.warning(msg)
        return roots.solution(best, n_out, msg, success=False, status=2)
    if hint is not None:
        brackets.sort(key=lambda ab: abs(0.5 * (ab[0] + ab[1]) - hint))
    fallback = None
    for a, b in brackets:
        root, how = roots.polish(a, b)
        if root is None:
            logger.debug(how)
            continue
        sol = roots.solution(root, n_out, f"pinned-pinned root by scan + {how}")
        if sol.is_wing:
            logger.debug("pinned-pinned wing root phi0=%.12g after %d integrations", root,
                         roots.nfev)
            return sol
        fallback = fallback or sol
    if fallback is not None:
        fallback.message += "; no first-mode wing root found, returning a non-wing root"
        logger.warning(fallback.message)
        return fallback
    msg = "every bracket lost its sign change at full accuracy"
    logger.warning(msg)
    return roots.solution(float(brackets[0][0]), n_out, msg, success=False, status=2)


# ---------------------------------------------------------------------------- public shooting
def _uniform_estimate_for_chord(d: float, kappa_eff: float) -> tuple[float, float]:
    """phi0 and F of the uniform elastica (stiffness kappa_eff) with chord d."""
    def g(alpha):
        m = math.sin(alpha / 2.0) ** 2
        return 2.0 * special.ellipe(m) / special.ellipk(m) - 1.0 - d
    lo, hi = 1e-6, math.pi - 1e-9
    if g(lo) * g(hi) > 0:
        alpha = 0.5 * math.pi
    else:
        alpha = optimize.brentq(g, lo, hi, xtol=1e-12)
    K = special.ellipk(math.sin(alpha / 2.0) ** 2)
    return alpha, float(4.0 * K * K * kappa_eff)


def _parse_guess(guess) -> dict:
    if guess is None:
        return {}
    if isinstance(guess, (ReferenceSolution, EllipticSolution)):
        return dict(guess.parameters)
    if not isinstance(guess, dict):
        raise TypeError(f"guess must be a dict of shooting parameters {_GUESS_KEYS} or a "
                        f"ReferenceSolution, got {type(guess).__name__}")
    unknown = set(guess) - set(_GUESS_KEYS)
    if unknown:
        raise ValueError(f"guess has unknown keys {sorted(unknown)}; allowed: {list(_GUESS_KEYS)}")
    return {k: real(f"guess[{k!r}]", v) for k, v in guess.items()}


def shoot(kappa, force=1.0, pressure=0.0, chord=None, start="pinned", end="pinned",
          start_angle=None, end_angle=None, guess=None, rtol=1e-11, atol=1e-12, *,
          phi0_hint=None, method="DOP853", n_out=2001) -> ReferenceSolution:
    """High-accuracy shooting on the first-integral form.

    The state ``(phi, x, y)`` is integrated with ``scipy.integrate.solve_ivp``
    (restarted at the stiffness breakpoints) using
    ``phi' = (M0 - F y + lam x + (p/2)(x^2 + y^2 - d x)) / kappa`` (this is the first
    integral with ``c = (d/2, 0)``).  The unknown shooting parameters are

    ========================  ===============================================
    case                      unknowns -> conditions at s = 1
    ========================  ===============================================
    start pinned              ``phi0`` (``M0 = 0``)
    start clamped             ``moment`` = M0 (``phi0 = start_angle``)
    not pinned-pinned         ``reaction`` lam -> ``phi(1) = end_angle`` (clamped
                              end) or ``kappa phi'(1) = 0`` (pinned end)
    displacement control      ``force`` -> ``x(1) = chord``
    load control, p != 0      ``chord`` d -> ``x(1) = d``
    always                    ``y(1) = 0``
    ========================  ===============================================

    Pinned-pinned has ``lam = 0`` exactly (the pinned condition at s = 1 reduces
    to ``lam d = 0``).  Pinned-pinned load control with ``p = 0`` is therefore 1-D:
    ``phi0`` is bracketed by a vectorised RK4 scan over ``(0, pi)`` and polished by
    ``brentq``; the wing root (margin above the chord) nearest to the hint
    (``guess['phi0']`` or ``phi0_hint``) is returned, else the first one.  Every
    other case uses ``scipy.optimize.root`` (hybr, then lm) from ``guess``; missing
    entries default to the pinned-pinned ``p = 0`` solution (load control) or the
    uniform elastica with the Rayleigh-averaged stiffness (displacement control),
    with continuation in ``p`` if the direct solve fails.

    Parameters
    ----------
    kappa : Stiffness, callable or float
        Stiffness on [0, 1]; a ``Stiffness`` is mapped with ``on_unit_interval()``
        and its ``unit_breakpoints`` become integration restarts.
    force : float or None
        Pinching force F (load control).  Ignored (solved for) when ``chord`` is given.
    pressure : float
        Blade pressure p (p > 0 pushes outward and increases the area).
    chord : float or None
        Given chord ``d = x(1)`` in (-1, 1) for displacement control.
    start, end : {"pinned", "clamped"}
        End conditions at s = 0 and s = 1 (``"fixed"`` is an alias of clamped).
    start_angle, end_angle : float or None
        ``phi`` at a clamped end (radians); required for, and only allowed with, clamped.
    guess : dict or ReferenceSolution or None
        Starting values, keys from ``phi0, moment, force, reaction, chord``; keys not
        used by the case are ignored.
    rtol, atol : float
        ``solve_ivp`` tolerances.
    phi0_hint : float or None
        Preferred ``phi(0)`` for the pinned-pinned 1-D root choice.
    method : {"DOP853", "Radau"}
        ``solve_ivp`` method.
    n_out : int
        Number of equally spaced output nodes.

    Returns
    -------
    ReferenceSolution
        ``converged``, ``s, x, y, phi, kappa_phi_prime`` of shape ``(n_out,)``,
        ``force``, ``reaction``, ``chord``, ``area``, ``energy``, ``phi0``,
        ``moment0``, and ``sample(s)`` through dense output.
    """
    K = _Kappa(kappa)
    start = _end_name("start", start)
    end = _end_name("end", end)
    pressure = real("pressure", pressure)
    rtol = real("rtol", rtol, positive=True)
    atol = real("atol", atol, positive=True)
    n_out = _count("n_out", n_out, 2)
    if method not in ("DOP853", "Radau", "RK45", "LSODA"):
        raise ValueError(f"method must be one of DOP853, Radau, RK45, LSODA; got {method!r}")
    if chord is not None:
        chord = real("chord", chord)
        if not -1.0 < chord < 1.0:
            raise ValueError(f"chord must lie in (-1, 1) (the margin has unit length), "
                             f"got {chord!r}")
        force_given = None
    else:
        force_given = real("force", force)
    if start == "clamped":
        if start_angle is None:
            raise ValueError("start_angle is required when start='clamped'")
        start_angle = real("start_angle", start_angle)
    elif start_angle is not None:
        raise ValueError("start_angle is only used with start='clamped' (a pinned start has "
                         "phi(0) free; pass guess={'phi0': ...} or phi0_hint to choose a root)")
    if end == "clamped":
        if end_angle is None:
            raise ValueError("end_angle is required when end='clamped'")
        end_angle = real("end_angle", end_angle)
    elif end_angle is not None:
        raise ValueError("end_angle is only used with end='clamped'")
    g = _parse_guess(guess)
    hint = g.get("phi0", None if phi0_hint is None else real("phi0_hint", phi0_hint))

    case = _Case(start, end, start_angle, end_angle, force_given, chord, pressure)
    unknowns = case.unknowns

    if unknowns == ["phi0"]:  # pinned-pinned, load control, p = 0
        return _pinned_first_root(K, force_given, hint, method, rtol, atol, n_out)

    # ------------------------------------------------------------ default guess
    def default_values() -> dict:
        out = {"moment": 0.0, "reaction": 0.0}
        if force_given is not None:
            base = _pinned_first_root(K, force_given, hint, method, rtol, atol, 11)
            out.update(phi0=base.phi0, chord=base.chord)
            if not base.success:
                logger.warning("default guess: %s", base.message)
        else:
            a0, f0 = _uniform_estimate_for_chord(chord, K.effective)
            out.update(phi0=a0, force=f0)
        return out

    user_complete = all(u in g for u in unknowns)
    defaults = {} if user_complete else default_values()
    x0 = np.array([g.get(u, defaults.get(u)) for u in unknowns], dtype=float)

    nfev = [0]

    def make_residual(p_value):
        c2 = _Case(start, end, start_angle, end_angle, force_given, chord, p_value,
                   free_chord="chord" in unknowns)

        def fun(v):
            nfev[0] += 1
            P = c2.params(dict(zip(unknowns, v)))
            try:
                z, _ = _integrate(K, P, dense=False, method=method, rtol=rtol, atol=atol)
            except RuntimeError:
                return np.full(len(unknowns), 1e3)
            return c2.residuals(P, z)
        return fun

    def solve(fun, start_vec):
        best = None
        for meth in ("hybr", "lm"):
            try:
                r = optimize.root(fun, start_vec, method=meth, options={"xtol": 1e-13})
            except (ValueError, RuntimeError) as exc:
                logger.debug("root %s failed: %s", meth, exc)
                continue
            err = float(np.max(np.abs(fun(r.x))))
            if best is None or err < best[1]:
                best = (r.x, err, meth, r.message)
            if err < 0.1 * _CONVERGED_TOL:
                break
            start_vec = r.x if err < 1e-3 else start_vec
        return best

    def continuation(vec0):
        """Track the branch from p = 0 to ``pressure`` with adaptive secant steps."""
        base = solve(make_residual(0.0), vec0)
        if base is None or base[1] >= _CONVERGED_TOL:
            return base
        p_cur, v_cur, p_prev, v_prev = 0.0, base[0], None, None
        dp = math.copysign(min(0.5, abs(pressure)), pressure)
        last = base
        while p_cur != pressure:
            p_next = pressure if abs(pressure - p_cur) <= abs(dp) * 1.000001 else p_cur + dp
            pred = v_cur if v_prev is None else v_cur + (v_cur - v_prev) * (
                (p_next - p_cur) / (p_cur - p_prev))
            step = solve(make_residual(p_next), pred)
            jump = np.inf if step is None else float(np.max(np.abs(step[0] - pred)))
            if step is not None and step[1] < _CONVERGED_TOL and jump < 0.05 + 0.1 * abs(
                    p_next - p_cur):
                p_prev, v_prev, p_cur, v_cur, last = p_cur, v_cur, p_next, step[0], step
                dp *= 1.5
            else:
                dp *= 0.5
                if abs(dp) < 1e-4:
                    logger.debug("pressure continuation stalled at p=%g", p_cur)
                    return None
        return last

    used_continuation = False
    if pressure == 0.0 or user_complete:
        best = solve(make_residual(pressure), x0)
        if pressure != 0.0 and (best is None or best[1] >= _CONVERGED_TOL):
            defaults = default_values()
            x0d = np.array([defaults[u] for u in unknowns], dtype=float)
            cand = continuation(x0d)
            if cand is not None and (best is None or cand[1] < best[1]):
                best, used_continuation = cand, True
    else:
        best = continuation(x0)
        used_continuation = True
        if best is None or best[1] >= _CONVERGED_TOL:
            cand = solve(make_residual(pressure), x0)
            if cand is not None and (best is None or cand[1] < best[1]):
                best, used_continuation = cand, False
    if best is None:
        msg = "root finding raised for every method"
        logger.warning(msg)
        P = case.params(dict(zip(unknowns, x0)))
        return _build_result(K, case, P, method=method, rtol=rtol, atol=atol, n_out=n_out,
                             converged_hint=False, message=msg, nfev=nfev[0], status=1)
    vec, err, meth, rmsg = best
    P = case.params(dict(zip(unknowns, vec)))
    msg = f"root ({meth}{', p-continuation' if used_continuation else ''}) on {unknowns}: {rmsg}"
    if err >= _CONVERGED_TOL:
        logger.warning("shoot did not converge: %s (residual %.2e)", msg, err)
    return _build_result(K, case, P, method=method, rtol=rtol, atol=atol, n_out=n_out,
                         converged_hint=err < _CONVERGED_TOL, message=msg, nfev=nfev[0])


def shoot_all_pinned(kappa, force=1.0, n=721, *, rtol=1e-11, atol=1e-12, method="DOP853",
                     n_out=2001) -> list[ReferenceSolution]:
    """Every pinned-pinned (p = 0, load control) equilibrium with ``phi(0)`` in ``(0, 2 pi)``.

    ``y(1; phi0)`` is scanned on ``n`` equally spaced angles in ``[0, 2 pi]`` (the
    trivial ends 0 and 2 pi excluded) with a vectorised RK4, and every sign change
    is polished by ``brentq`` on the ``solve_ivp`` shooting function.  Roots closer
    than the scan spacing can be missed.  ``phi0 = pi`` (the inverted straight
    rod) is always a root.  Roots in ``(pi, 2 pi)`` are mirror images (below the
    chord) of roots in ``(0, pi)``.

    Parameters
    ----------
    kappa : Stiffness, callable or float
        Stiffness on [0, 1].
    force : float
        Pinching force F.
    n : int
        Number of scan angles in ``[0, 2 pi]``.

    Returns
    -------
    list of ReferenceSolution
        Sorted by ``phi0``; each has ``is_wing`` and ``crossings`` to classify it.
    """
    K = _Kappa(kappa)
    force = real("force", force)
    n = _count("n", n, 3)
    roots = _PinnedRoots(K, force, method, real("rtol", rtol, positive=True),
                         real("atol", atol, positive=True))
    grid = np.linspace(0.0, 2.0 * math.pi, n)[1:-1]
    vals = _rk4_pinned_y1(K, force, grid)
    found: list[float] = []
    for a, b in _brackets(grid, vals):
        root, how = roots.polish(a, b)
        if root is None:
            logger.warning(how)
            continue
        if all(abs(root - r) > 1e-9 for r in found):
            found.append(root)
    found.sort()
    logger.debug("shoot_all_pinned: %d roots after %d integrations", len(found), roots.nfev)
    return [roots.solution(r, n_out, "pinned-pinned root by scan + brentq") for r in found]


# ============================================================================ paper's Euler
def _euler_y1_batch(phi0, h, F, k, kp):
    """Explicit Euler of kappa phi'' + kappa' phi' = -F sin phi, vectorised in phi0."""
    phi = np.array(phi0, dtype=float)
    w = np.zeros_like(phi)
    y = np.zeros_like(phi)
    for i in range(len(k) - 1):
        sn = np.sin(phi)
        phi, w, y = (phi + h * w, w + h * (-F * sn - kp[i] * w) / k[i], y + h * sn)
    return y


def _euler_path(phi0, h, F, k, kp):
    """Scalar explicit Euler returning node arrays (phi, w, x, y), shape (N + 1,)."""
    n = len(k)
    phi = np.empty(n)
    w = np.empty(n)
    x = np.empty(n)
    y = np.empty(n)
    p, q, xx, yy = float(phi0), 0.0, 0.0, 0.0
    sin, cos = math.sin, math.cos
    for i in range(n - 1):
        phi[i], w[i], x[i], y[i] = p, q, xx, yy
        sn = sin(p)
        p, q, xx, yy = p + h * q, q + h * (-F * sn - kp[i] * q) / k[i], xx + h * cos(p), yy + h * sn
    phi[-1], w[-1], x[-1], y[-1] = p, q, xx, yy
    return phi, w, x, y


def _euler_y1(phi0, h, F, k, kp):
    p, q, yy = float(phi0), 0.0, 0.0
    sin = math.sin
    for i in range(len(k) - 1):
        sn = sin(p)
        p, q, yy = p + h * q, q + h * (-F * sn - kp[i] * q) / k[i], yy + h * sn
    return yy


def euler_shooting(kappa, force=1.0, steps=10000, *, dkappa=None, phi0_hint=None,
                   n_scan=64) -> ReferenceSolution:
    """The paper's method: explicit Euler on Eq. (3) with a search on ``phi(0)``.

    Integrates ``phi' = w``, ``w' = (-F sin phi - kappa' w) / kappa``,
    ``x' = cos phi``, ``y' = sin phi`` from a pinned start (``w(0) = 0``) with
    ``steps`` explicit Euler steps, and searches ``phi(0)`` so that ``y(1) = 0``:
    a vectorised scan over ``(0, pi)`` brackets the roots, ``brentq`` polishes the
    chosen one (nearest to ``phi0_hint``, else the first with the margin above
    the chord).  First-order accurate (position error about 2/N).  ``kappa`` must
    be differentiable: at a jump the ``kappa'`` term is inconsistent.

    Parameters
    ----------
    kappa : Stiffness, callable or float
        Stiffness on [0, 1].
    force : float
        Pinching force F.
    steps : int
        Number of Euler steps N (h = 1/N).
    dkappa : callable or None
        ``kappa'(s)`` on [0, 1], vectorised; default a central finite difference.
    phi0_hint : float or None
        Preferred ``phi(0)``.
    n_scan : int
        Number of scan angles in (0, pi).

    Returns
    -------
    ReferenceSolution
        Arrays of shape ``(steps + 1,)`` on the Euler nodes; ``sample`` interpolates
        linearly.
    """
    K = _Kappa(kappa)
    F = real("force", force)
    steps = _count("steps", steps, 2)
    n_scan = _count("n_scan", n_scan, 2)
    if K.breakpoints:
        logger.warning("euler_shooting: kappa has breakpoints %s; the kappa' term of Eq. (3) "
                       "is not consistent at jumps", K.breakpoints)
    s = np.linspace(0.0, 1.0, steps + 1)
    h = 1.0 / steps
    k = K.f(s)
    if dkappa is None:
        kp = K.derivative(s)
    else:
        if not callable(dkappa):
            raise TypeError(f"dkappa must be callable, got {type(dkappa).__name__}")
        kp = np.broadcast_to(np.asarray(dkappa(s), dtype=float), s.shape).astype(float)
        if not np.all(np.isfinite(kp)):
            raise ValueError("dkappa returned non-finite values")
    hint = None if phi0_hint is None else real("phi0_hint", phi0_hint)
    klist, kplist = k.tolist(), kp.tolist()
    grid = _scan_grid(0.0, math.pi, n_scan)
    vals = _euler_y1_batch(grid, h, F, k, kp)
    brackets = _brackets(grid, vals)
    nfev = 1
    if hint is not None:
        brackets.sort(key=lambda ab: abs(0.5 * (ab[0] + ab[1]) - hint))
    chosen, first = None, None
    for a, b in brackets:
        if a == b:
            root = a
        else:
            root, rr = optimize.brentq(_euler_y1, a, b, args=(h, F, klist, kplist), xtol=1e-14,
                                       rtol=4 * np.finfo(float).eps, full_output=True)
            nfev += rr.function_calls
        path = _euler_path(root, h, F, klist, kplist)
        first = first or (root, path)
        if np.all(path[3][1:-1] > -1e-12):
            chosen = (root, path)
            break
    converged = True
    if chosen is None and first is not None:
        chosen = first
        msg = "Euler shooting: no wing root; returning the first root"
    elif chosen is None:
        root = float(grid[np.argmin(np.abs(vals))])
        chosen = (root, _euler_path(root, h, F, klist, kplist))
        msg = f"Euler shooting: no sign change of y(1) over (0, pi) at force={F:g}"
        converged = False
        logger.warning(msg)
    else:
        msg = "Euler shooting: scan + brentq on phi(0)"
    root, (phi, w, x, y) = chosen
    area = 0.5 * float(integrate.trapezoid(np.cos(phi) * y - np.sin(phi) * x, s))
    energy = 0.5 * float(integrate.trapezoid(k * w * w, s))
    return ReferenceSolution(
        success=converged, status=0 if converged else 2, message=msg, method="euler",
        start="pinned", end="pinned", s=s, x=x, y=y, phi=phi, kappa_phi_prime=k * w, force=F,
        reaction=0.0, chord=float(x[-1]), pressure=0.0, phi0=float(root), moment0=0.0,
        area=area, energy=energy, residual=abs(float(y[-1])),
        first_integral_residual=float(np.max(np.abs(k * w + F * y))), nfev=nfev)


# ============================================================================ solve_bvp peer
def _guess_shape(guess, F_default):
    """(s, phi, force, reaction) from a guess: dict, result object or (s, phi) tuple."""
    force = reaction = None
    if isinstance(guess, dict):
        unknown = set(guess) - {"s", "phi", "force", "reaction"}
        if unknown:
            raise ValueError(f"guess has unknown keys {sorted(unknown)}; "
                             "allowed: s, phi, force, reaction")
        if "s" not in guess or "phi" not in guess:
            raise ValueError("guess must contain 's' and 'phi' arrays")
        s, phi = guess["s"], guess["phi"]
        force, reaction = guess.get("force"), guess.get("reaction")
    elif isinstance(guess, tuple) and len(guess) == 2:
        s, phi = guess
    elif hasattr(guess, "s") and hasattr(guess, "phi"):
        s, phi = guess.s, guess.phi
        force, reaction = getattr(guess, "force", None), getattr(guess, "reaction", None)
    else:
        raise TypeError(f"guess must be a dict with 's' and 'phi', an (s, phi) tuple or a "
                        f"solution object, got {type(guess).__name__}")
    s = np.asarray(s, dtype=float)
    phi = np.asarray(phi, dtype=float)
    if s.ndim != 1 or phi.shape != s.shape or s.size < 2:
        raise ValueError(f"guess s and phi must be 1-D arrays of equal length >= 2, got shapes "
                         f"{s.shape} and {phi.shape}")
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(phi))) or np.any(np.diff(s) <= 0):
        raise ValueError("guess s must be strictly increasing and s, phi finite")
    if abs(s[0]) > 1e-9 or abs(s[-1] - 1.0) > 1e-9:
        raise ValueError(f"guess s must cover [0, 1], got [{s[0]}, {s[-1]}]")
    force = F_default if force is None else real("guess['force']", force)
    reaction = 0.0 if reaction is None else real("guess['reaction']", reaction)
    return s, phi, force, reaction


def bvp_peer(kappa, force=1.0, chord=None, tol=1e-6, guess=None, nodes=50, *,
             max_nodes=100000, n_out=2001) -> ReferenceSolution:
    """Pinned-pinned equilibrium with ``scipy.integrate.solve_bvp``.

    State ``(phi, m, x, y)`` with ``m = kappa phi'``: ``phi' = m/kappa``,
    ``m' = -F sin phi + lam cos phi``, ``x' = cos phi``, ``y' = sin phi``; unknown
    parameter ``lam`` (and ``F`` under displacement control); boundary conditions
    ``m(0) = x(0) = y(0) = 0``, ``m(1) = y(1) = 0`` (and ``x(1) = chord``).  The
    first integral is not used, so it is an independent check.

    Parameters
    ----------
    kappa : Stiffness, callable or float
        Stiffness on [0, 1]; at breakpoints the BVP is split into segments joined
        by continuity of ``(phi, m, x, y)``.
    force : float
        Pinching force (load control; also the starting F under displacement
        control unless the guess gives one).
    chord : float or None
        Given chord in (-1, 1) for displacement control.
    tol : float
        ``solve_bvp`` tolerance on the relative collocation residual.
    guess : dict, tuple, solution object or None
        Starting shape: ``{"s": (n,), "phi": (n,)[, "force", "reaction"]}``, an
        ``(s, phi)`` tuple or any object with ``s`` and ``phi`` arrays (e.g. another
        solver's result).  Default: a circular arc ``phi = a (1 - 2 s)`` with ``a``
        from the uniform elastica with the Rayleigh-averaged stiffness.
    nodes : int
        Initial mesh size (shared out between the segments).
    max_nodes : int
        ``solve_bvp`` mesh limit.
    n_out : int
        Number of output nodes.

    Returns
    -------
    ReferenceSolution
        Same attributes as :func:`shoot`; ``sample`` uses the collocation interpolant.
    """
    K = _Kappa(kappa)
    F0 = real("force", force)
    tol = real("tol", tol, positive=True)
    nodes = _count("nodes", nodes, 3)
    max_nodes = _count("max_nodes", max_nodes, nodes)
    n_out = _count("n_out", n_out, 2)
    if chord is not None:
        chord = real("chord", chord)
        if not -1.0 < chord < 1.0:
            raise ValueError(f"chord must lie in (-1, 1), got {chord!r}")
    # Each stiffness segment [a_i, b_i] is mapped onto t in [0, 1] and its states
    # stacked, with continuity of (phi, m, x, y) at the breakpoints, so that kappa
    # is evaluated one-sidedly and jumps do not drive endless mesh refinement.
    segs = K.segments()
    nseg = len(segs)
    seg_a = np.array([sa for sa, _ in segs])
    seg_len = np.array([sb - sa for sa, sb in segs])
    t_mesh = np.linspace(0.0, 1.0, max(3, int(math.ceil(nodes / nseg))))

    if guess is None:
        if chord is not None:
            a, F_guess = _uniform_estimate_for_chord(chord, K.effective)
        else:
            F_guess = F0
            try:
                a = elliptic_alpha_for_force(F0, K.effective)
            except ValueError:
                a = 1.5
            a = min(max(a, 0.3), 2.6)
        gs = np.linspace(0.0, 1.0, 401)
        gphi = a * (1.0 - 2.0 * gs)
        lam_guess = 0.0
    else:
        gs, gphi, F_guess, lam_guess = _guess_shape(guess, F0)
        if chord is None:
            F_guess = F0  # load control: F is given, not a parameter
    gx = integrate.cumulative_trapezoid(np.cos(gphi), gs, initial=0.0)
    gy = integrate.cumulative_trapezoid(np.sin(gphi), gs, initial=0.0)
    blocks = []
    for i in range(nseg):
        sm = seg_a[i] + seg_len[i] * t_mesh
        ym = np.interp(sm, gs, gy)
        xm = np.interp(sm, gs, gx)
        blocks.append(np.vstack([np.interp(sm, gs, gphi), -F_guess * ym + lam_guess * xm, xm, ym]))
    Y0 = np.vstack(blocks)
    disp = chord is not None
    p0 = np.array([lam_guess, F_guess]) if disp else np.array([lam_guess])
    eps = 1e-12

    def seg_s(i, t):
        return np.clip(seg_a[i] + seg_len[i] * t, seg_a[i] + eps * seg_len[i],
                       seg_a[i] + (1.0 - eps) * seg_len[i])

    def fun(t, Y, p):
        lam = p[0]
        F = p[1] if disp else F0
        out = np.empty_like(Y)
        for i in range(nseg):
            phi, m = Y[4 * i], Y[4 * i + 1]
            c, sn = np.cos(phi), np.sin(phi)
            L = seg_len[i]
            out[4 * i] = L * m / K.f(seg_s(i, t))
            out[4 * i + 1] = L * (-F * sn + lam * c)
            out[4 * i + 2] = L * c
            out[4 * i + 3] = L * sn
        return out

    def bc(ya, yb, p):
        res = [ya[1], ya[2], ya[3]]
        for i in range(nseg - 1):
            res.extend(yb[4 * i:4 * i + 4] - ya[4 * i + 4:4 * i + 8])
        last = 4 * (nseg - 1)
        res.extend([yb[last + 1], yb[last + 3]])
        if disp:
            res.append(yb[last + 2] - chord)
        return np.array(res)

    sol = integrate.solve_bvp(fun, bc, t_mesh, Y0, p=p0, tol=tol, max_nodes=max_nodes)
    lam = float(sol.p[0])
    F = float(sol.p[1]) if disp else F0

    def evaluate(q):
        """(phi, m, x, y) at s = q (1-D) from the stacked collocation interpolant."""
        q = np.clip(np.asarray(q, dtype=float), 0.0, 1.0)
        idx = np.clip(np.searchsorted(seg_a, q, side="right") - 1, 0, nseg - 1)
        out = np.empty((4, q.size))
        for i in range(nseg):
            sel = idx == i
            if np.any(sel):
                out[:, sel] = sol.sol((q[sel] - seg_a[i]) / seg_len[i])[4 * i:4 * i + 4]
        return out

    s = np.linspace(0.0, 1.0, n_out)
    phi, m, x, y = evaluate(s)
    # Area and energy on the interpolant (Simpson on the output grid).
    area = 0.5 * float(integrate.simpson(np.cos(phi) * y - np.sin(phi) * x, x=s))
    energy = 0.5 * float(integrate.simpson(m * m / K.f(s), x=s))
    res = bc(sol.y[:, 0], sol.y[:, -1], sol.p)
    fi = float(np.max(np.abs(m - (-F * y + lam * x))))
    end_state = sol.sol(1.0)[4 * (nseg - 1):]
    start_state = sol.sol(0.0)[:4]

    def sampler(q):
        q = np.asarray(q, dtype=float)
        Yq = evaluate(q.ravel())
        return Yq[2].reshape(q.shape), Yq[3].reshape(q.shape), Yq[0].reshape(q.shape)

    converged = bool(sol.success)
    msg = f"solve_bvp: {sol.message} ({sol.x.size} nodes x {nseg} segments)"
    if not converged:
        logger.warning(msg)
    elif np.max(np.abs(y)) < 1e-8:
        msg += "; converged to a straight rod (pass a guess shape for a buckled branch)"
        logger.info(msg)
    return ReferenceSolution(
        success=converged, status=0 if converged else 1, message=msg, method="bvp",
        start="pinned", end="pinned", s=s, x=x, y=y, phi=phi, kappa_phi_prime=m, force=F,
        reaction=lam, chord=float(end_state[2]), pressure=0.0, phi0=float(start_state[0]),
        moment0=float(start_state[1]), area=area, energy=energy,
        residual=float(np.max(np.abs(res))), first_integral_residual=fi,
        nfev=int(sol.niter), _sampler=sampler)


# ============================================================================ helpers
def max_shape_error(s, x, y, ref) -> float:
    """Max over the given nodes of ``|r(s) - r_ref(s)|``.

    Parameters
    ----------
    s, x, y : array_like, shape (n,)
        Nodes in arc length (in [0, 1]) and the positions there.
    ref : object with ``sample(s) -> (x, y, ...)``, or callable ``s -> (x, y, ...)``
        The reference shape (e.g. a :class:`ReferenceSolution` or
        :class:`EllipticSolution`).

    Returns
    -------
    float
        ``max_i sqrt((x_i - x_ref(s_i))^2 + (y_i - y_ref(s_i))^2)``.
    """
    s = np.asarray(s, dtype=float)
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if s.ndim != 1 or x.shape != s.shape or y.shape != s.shape:
        raise ValueError(f"s, x and y must be 1-D arrays of equal length, got shapes "
                         f"{s.shape}, {x.shape} and {y.shape}")
    if hasattr(ref, "sample"):
        out = ref.sample(s)
    elif callable(ref):
        out = ref(s)
    else:
        raise TypeError(f"ref must have a sample(s) method or be callable, got "
                        f"{type(ref).__name__}")
    xr, yr = np.asarray(out[0], dtype=float), np.asarray(out[1], dtype=float)
    return float(np.max(np.hypot(x - xr, y - yr)))
