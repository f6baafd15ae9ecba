"""The first-integral ODE that the shooting solvers integrate, and their result builder.

State ``z = (phi, x, y, q, area, energy)``, shape (6,), on ``s in [0, 1]``:

    phi' = m / kappa,   x' = cos phi,   y' = sin phi,
    m    = M0 - F y + lam x + (p/2)(x^2 + y^2 - d x)          (the first integral),
    q'   = -F sin phi + lam cos phi + p u.(r - c)             (the Euler-Lagrange moment),

with ``c = (d/2, 0)``; ``q`` is carried only to check the first integral.
:class:`Case` says which shooting parameters are unknown and which end
conditions close the problem.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import integrate

from ._common import CONVERGED_TOL, Kappa
from .solution import ReferenceSolution

__all__ = ["Case", "Params", "build_result", "dense_eval", "integrate_state", "moment"]


@dataclass
class Params:
    """One set of shooting parameters (all floats)."""

    phi0: float
    moment: float
    force: float
    reaction: float
    chord: float
    pressure: float


def _rhs_factory(K: Kappa, P: Params):
    """The right-hand side ``rhs(s, z) -> list of 6`` for parameters ``P``."""
    M0, F, lam, d, p = P.moment, P.force, P.reaction, P.chord, P.pressure
    half_p = 0.5 * p
    kscalar = K.scalar
    cos, sin = math.cos, math.sin

    def rhs(s, z):
        phi, x, y = z[0], z[1], z[2]
        m = M0 - F * y + lam * x + half_p * (x * x + y * y - d * x)
        k = kscalar(s)
        c, sn = cos(phi), sin(phi)
        return [
            m / k,
            c,
            sn,
            -F * sn + lam * c + p * (c * (x - 0.5 * d) + sn * y),
            0.5 * (c * y - sn * x),
            0.5 * m * m / k,
        ]

    return rhs


def moment(P: Params, x, y):
    """First-integral bending moment ``kappa phi'`` at positions ``x, y`` (arrays or floats)."""
    return (
        P.moment - P.force * y + P.reaction * x + 0.5 * P.pressure * (x * x + y * y - P.chord * x)
    )


def integrate_state(K: Kappa, P: Params, *, dense: bool, method: str, rtol: float, atol: float):
    """Integrate ``z`` over [0, 1], restarting at the breakpoints.

    Returns
    -------
    zend : ndarray, shape (6,)
        The state at ``s = 1``.
    pieces : list of (a, b, OdeSolution)
        Dense output per stiffness segment (empty unless ``dense``).

    Raises
    ------
    RuntimeError
        ``solve_ivp`` failed on a segment.
    """
    rhs = _rhs_factory(K, P)
    z = np.array([P.phi0, 0.0, 0.0, P.moment, 0.0, 0.0])
    pieces = []
    for a, b in K.segments():
        sol = integrate.solve_ivp(
            rhs, (a, b), z, method=method, rtol=rtol, atol=atol, dense_output=dense
        )
        if sol.status != 0:
            raise RuntimeError(f"solve_ivp failed on [{a:.4g}, {b:.4g}]: {sol.message}")
        z = sol.y[:, -1].copy()
        if dense:
            pieces.append((a, b, sol.sol))
    return z, pieces


def dense_eval(pieces, s) -> np.ndarray:
    """Evaluate piecewise dense output at ``s`` (any shape): shape ``(6,) + s.shape``."""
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
class Case:
    """Which shooting parameters are unknown and which end conditions close the problem."""

    start: str
    end: str
    start_angle: float | None
    end_angle: float | None
    force: float | None  # None: displacement control
    chord: float | None  # given chord, or None
    pressure: float
    free_chord: bool | None = None  # None: the chord is unknown iff load control with p != 0

    @property
    def unknowns(self) -> list[str]:
        """Names of the unknown shooting parameters, in the order of the root vector."""
        names = ["phi0" if self.start == "pinned" else "moment"]
        if not (self.start == "pinned" and self.end == "pinned"):
            names.append("reaction")
        if self.force is None:
            names.append("force")
        elif self.pressure != 0.0 if self.free_chord is None else self.free_chord:
            names.append("chord")
        return names

    def params(self, values: dict) -> Params:
        """The full parameter set from the unknowns' ``values`` and the given data."""
        phi0 = values["phi0"] if self.start == "pinned" else self.start_angle
        moment0 = 0.0 if self.start == "pinned" else values["moment"]
        force = values["force"] if self.force is None else self.force
        reaction = values.get("reaction", 0.0) if "reaction" in self.unknowns else 0.0
        chord = self.chord if self.chord is not None else values.get("chord", 0.0)
        return Params(
            float(phi0), float(moment0), float(force), float(reaction), float(chord), self.pressure
        )

    def residuals(self, P: Params, zend: np.ndarray) -> np.ndarray:
        """The conditions at ``s = 1`` that the unknowns must zero, shape ``(len(unknowns),)``."""
        phi1, x1, y1 = zend[0], zend[1], zend[2]
        res = [y1]
        if "reaction" in self.unknowns:
            res.append(phi1 - self.end_angle if self.end == "clamped" else moment(P, x1, y1))
        if "force" in self.unknowns or "chord" in self.unknowns:
            res.append(x1 - P.chord)
        return np.array(res)

    def all_residuals(self, P: Params, zend: np.ndarray) -> np.ndarray:
        """Every boundary condition (also those satisfied by construction), shape (2,) or (3,)."""
        phi1, x1, y1 = zend[0], zend[1], zend[2]
        res = [y1]
        res.append(phi1 - self.end_angle if self.end == "clamped" else moment(P, x1, y1))
        if self.chord is not None or "chord" in self.unknowns:
            res.append(x1 - P.chord)
        return np.array(res)


def build_result(
    K: Kappa,
    case: Case,
    P: Params,
    *,
    method: str,
    rtol: float,
    atol: float,
    n_out: int,
    converged_hint: bool,
    message: str,
    nfev: int,
) -> ReferenceSolution:
    """Integrate ``P`` densely and package it; ``success`` needs the hint and a small residual."""
    zend, pieces = integrate_state(K, P, dense=True, method=method, rtol=rtol, atol=atol)
    s = np.linspace(0.0, 1.0, n_out)
    Z = dense_eval(pieces, s)
    Z[:, 0] = [P.phi0, 0.0, 0.0, P.moment, 0.0, 0.0]
    Z[:, -1] = zend
    mom = moment(P, Z[1], Z[2])
    residual = float(np.max(np.abs(case.all_residuals(P, zend))))
    converged = bool(converged_hint and residual < CONVERGED_TOL)
    if not converged and converged_hint:
        message = f"{message}; boundary residual {residual:.2e} above {CONVERGED_TOL:g}"

    def sampler(q):
        q = np.asarray(q, dtype=float)
        Zq = dense_eval(pieces, q)
        return Zq[1], Zq[2], Zq[0]

    return ReferenceSolution.from_solution(
        success=converged,
        message=message,
        method="shoot",
        start=case.start,
        end=case.end,
        s=s,
        x=Z[1].copy(),
        y=Z[2].copy(),
        phi=Z[0].copy(),
        kappa_phi_prime=mom,
        force=P.force,
        reaction=P.reaction,
        chord=float(zend[1]),
        pressure=P.pressure,
        phi0=P.phi0,
        moment0=P.moment,
        area=float(zend[4]),
        energy=float(zend[5]),
        residual=residual,
        first_integral_residual=float(np.max(np.abs(Z[3] - mom))),
        nfev=nfev,
        sampler=sampler,
    )
