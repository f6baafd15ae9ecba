"""Shooting with veins: an independent reference for scenes with vein forces (:func:`shoot_veins`).

A vein pulls the margin point r_v = r(s_v) towards its anchor b with the
point force f = -t (r_v - b) / |r_v - b|.  The shooting integrates the
equilibrium equations of the rod in their shear form, with no first integral:

    x' = cos phi,   y' = sin phi,   phi' = m / kappa,
    m' = -F sin phi + lam cos phi + sum_v H(s_v - s) (f_x sin phi - f_y cos phi),

(the moment balance m' + r' x n = 0 with the internal force n(s) = (-F, -lam)
+ sum_{s_v > s} f_v; the shear jumps at each junction).  It starts from the
pinned hinge (x, y, phi, m)(0) = (0, 0, phi0, 0) and is restarted at every
junction and stiffness breakpoint (``solve_ivp``, DOP853, tight tolerances).
The unknowns are phi0, lam and each junction r_v; the conditions are

    y(1) = 0,   m(1) = 0 (pinned end),   r(s_v) = r_v for each vein,

solved by ``scipy.optimize.root`` from the vein-free wing (:func:`~wingopt.references.shoot`)
by continuation in the tensions.  Nothing here is shared with the discretisation.
The result's ``first_integral_residual`` compares the integrated m with the
first integral kappa phi' = -F y + lam x + sum_v [(f_x y_v - f_y x_v) + H(s_v - s) ((x_v - x) f_y - (y_v - y) f_x)],
a check of the two forms against each other.
"""

from __future__ import annotations

import logging
import time
from dataclasses import replace

import numpy as np
from scipy import integrate, optimize

from ..model.scene import NondimensionalScene, Scene, as_scene, checked_nd
from ._common import Kappa
from .shooting import shoot
from .solution import ReferenceSolution

__all__ = ["shoot_veins"]

log = logging.getLogger(__name__)


class _VeinShooting:
    """The shooting problem of one nondimensional, pinned-pinned, load-control scene with veins."""

    def __init__(self, nd: NondimensionalScene, rtol: float, atol: float):
        self.K = Kappa(checked_nd("nd", nd).stiffness)
        self.F = nd.force
        self.sv = np.array([v.s for v in nd.veins])
        self.b = np.array([v.anchor for v in nd.veins], dtype=float).reshape(-1, 2)
        self.t = np.array([v.tension for v in nd.veins])
        self.rtol, self.atol = rtol, atol
        knots = sorted(set([0.0, 1.0, *self.K.breakpoints, *self.sv.tolist()]))
        self.pieces = list(zip(knots[:-1], knots[1:]))

    def forces(self, rv: np.ndarray, scale: float = 1.0) -> np.ndarray:
        """f_v = -t (r_v - b) / |r_v - b|, shape (V, 2), with the tensions times ``scale``."""
        d = rv - self.b
        return -(scale * self.t)[:, None] * d / np.linalg.norm(d, axis=1)[:, None]

    def integrate(self, z: np.ndarray, scale: float = 1.0, dense: bool = False):
        """The trajectory for unknowns z = (phi0, lam, x_v1, y_v1, ...): list of solve_ivp results."""
        phi0, lam = z[0], z[1]
        rv = z[2:].reshape(-1, 2)
        f = self.forces(rv, scale)
        K, F, sv = self.K, self.F, self.sv
        state = np.array([0.0, 0.0, phi0, 0.0])
        out = []
        for a, b in self.pieces:
            active = sv >= b - 1e-15  # the junctions beyond this piece pull on it
            gx, gy = float(f[active, 0].sum()), float(f[active, 1].sum())

            def rhs(s, u, gx=gx, gy=gy):
                c, sn = np.cos(u[2]), np.sin(u[2])
                return np.array([c, sn, u[3] / K.scalar(s), -F * sn + lam * c + gx * sn - gy * c])

            sol = integrate.solve_ivp(
                rhs,
                (a, b),
                state,
                method="DOP853",
                rtol=self.rtol,
                atol=self.atol,
                dense_output=dense,
            )
            if not sol.success:
                raise RuntimeError(sol.message)
            out.append(sol)
            state = sol.y[:, -1]
        return out

    def residuals(self, z: np.ndarray, scale: float = 1.0) -> np.ndarray:
        try:
            pieces = self.integrate(z, scale)
        except (RuntimeError, ValueError, ZeroDivisionError):
            return np.full(z.size, 1e3)
        end = pieces[-1].y[:, -1]
        rv = z[2:].reshape(-1, 2)
        at = {b: p.y[:2, -1] for (_, b), p in zip(self.pieces, pieces)}
        mism = np.array([at[min(at, key=lambda q: abs(q - s))] for s in self.sv]) - rv
        return np.concatenate([[end[1], end[3]], mism.ravel()])


def shoot_veins(
    scene: Scene,
    *,
    rtol: float = 1e-12,
    atol: float = 1e-13,
    steps: int = 8,
    guess=None,
    n_out: int = 2001,
) -> ReferenceSolution:
    """The equilibrium of a pinned-pinned, load-control scene with veins, by shooting (see module docstring).

    Parameters
    ----------
    scene : Scene
        Pinned-pinned, load control, no pressure, with veins (any units; solved
        in its nondimensional form, as ``shoot(scene)``).
    rtol, atol : float
        ``solve_ivp`` tolerances.
    steps : int
        Continuation steps in the tensions, from the vein-free wing.
    guess : dict, optional
        ``{"phi0", "reaction", "junctions" (V, 2)}`` to start from directly (no continuation).
    n_out : int
        Output nodes.

    Returns
    -------
    ReferenceSolution
        Nondimensional; ``success`` when the end and junction conditions hold to 1e-10.

    Raises
    ------
    TypeError, ValueError
        ``scene`` not a Scene, without veins, or not pinned-pinned load control
        without pressure; ``steps`` not an integer >= 1.

    Examples
    --------
    A vein from mid-margin to an anchor on the chord pulls the margin in: the wing gets
    lower and wider than without it, and ``wingopt.solve`` agrees:

    >>> import wingopt
    >>> from wingopt.references import shoot_veins
    >>> vein = wingopt.Vein(s=0.5, anchor=(0.3, 0.0), tension=0.1)
    >>> scene = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.08), force=1.0, veins=(vein,))
    >>> ref = shoot_veins(scene, rtol=1e-8, atol=1e-9, steps=1, n_out=101)
    >>> ref.success, round(ref.chord, 4), round(float(ref.y.max()), 3)
    (True, 0.6371, 0.337)
    >>> bool(abs(ref.chord - wingopt.solve(scene, tolerance=1e-6).chord) < 1e-6)
    True
    >>> free = wingopt.solve(scene.replace(veins=()), tolerance=1e-6)
    >>> round(free.chord, 4), round(free.max_height, 3)
    (0.5908, 0.351)
    """
    t_start = time.perf_counter()
    scene = as_scene("scene", scene)
    if not scene.veins:
        raise ValueError("scene: shoot_veins needs a scene with veins (use shoot for the others)")
    if not scene.pinned_pinned or scene.control != "load" or scene.pressure != 0:
        raise ValueError(
            "scene: shoot_veins covers pinned-pinned load control without pressure, got "
            f"start={scene.start!r}, end={scene.end!r}, chord={scene.chord!r}, pressure={scene.pressure!r}"
        )
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
    nd = scene.nondimensional()
    prob = _VeinShooting(nd, rtol, atol)
    nfev = 0
    if guess is not None:
        z = np.concatenate(
            [
                [float(guess["phi0"]), float(guess["reaction"])],
                np.asarray(guess["junctions"], dtype=float).ravel(),
            ]
        )
        scales = [1.0]
    else:
        base = shoot(scene.replace(veins=()), rtol=rtol, atol=atol)
        if not base.success:
            return _failed(scene, f"no vein-free wing to continue from: {base.message}", t_start)
        xs, ys, _ = base.sample(prob.sv)
        z = np.concatenate([[base.phi0, base.reaction], np.column_stack([xs, ys]).ravel()])
        scales = np.linspace(0.0, 1.0, steps + 1)[1:].tolist()
    sol = None
    for sc in scales:
        sol = optimize.root(prob.residuals, z, args=(sc,), method="hybr", options={"xtol": 1e-14})
        nfev += int(sol.nfev)
        res = float(np.max(np.abs(prob.residuals(sol.x, sc))))
        if not np.isfinite(res) or res > 1e-8:
            return _failed(
                scene,
                f"continuation in the tensions stopped at {sc:.3g} of them (residual "
                f"{res:.2e}): {sol.message}",
                t_start,
                nfev,
            )
        z = sol.x
    return _result(prob, z, nfev, n_out, t_start)


def _result(
    prob: _VeinShooting, z: np.ndarray, nfev: int, n_out: int, t_start: float
) -> ReferenceSolution:
    pieces = prob.integrate(z, 1.0, dense=True)
    res = float(np.max(np.abs(prob.residuals(z))))
    knots = np.array([a for a, _ in prob.pieces] + [1.0])

    def sampler(s):
        s = np.asarray(s, dtype=float)
        flat = s.ravel()
        out = np.empty((4, flat.size))
        idx = np.clip(np.searchsorted(knots, flat, side="right") - 1, 0, len(pieces) - 1)
        for i, p in enumerate(pieces):
            sel = idx == i
            if sel.any():
                out[:, sel] = p.sol(flat[sel])
        return tuple(v.reshape(s.shape) for v in out)

    s = np.linspace(0.0, 1.0, n_out)
    x, y, phi, m = sampler(s)
    rv = z[2:].reshape(-1, 2)
    f = prob.forces(rv)
    lam = float(z[1])
    fi = -prob.F * y + lam * x
    for (xv, yv), (fx, fy), sv in zip(rv, f, prob.sv):
        fi = fi + (fx * yv - fy * xv) + np.where(s <= sv, (xv - x) * fy - (yv - y) * fx, 0.0)
    kap = prob.K.f(s)
    dphi = m / kap
    energy = float(integrate.trapezoid(0.5 * kap * dphi**2, s))
    area = float(integrate.trapezoid(0.5 * (np.cos(phi) * y - np.sin(phi) * x), s))
    ok = res < 1e-10
    msg = (
        f"shooting with {len(prob.sv)} vein(s): end and junction residual {res:.2e}, "
        f"first-integral residual {float(np.max(np.abs(fi - m))):.2e}"
    )
    out = ReferenceSolution.from_solution(
        success=ok,
        message=msg,
        method="shoot_veins",
        start="pinned",
        end="pinned",
        s=s,
        x=x,
        y=y,
        phi=phi,
        kappa_phi_prime=m,
        force=prob.F,
        reaction=lam,
        phi0=float(z[0]),
        moment0=0.0,
        area=area,
        energy=energy,
        residual=res,
        first_integral_residual=float(np.max(np.abs(fi - m))),
        nfev=nfev,
        sampler=lambda q: sampler(q)[:3],
    )
    return replace(out, wall_time=time.perf_counter() - t_start)


def _failed(scene: Scene, message: str, t_start: float, nfev: int = 0) -> ReferenceSolution:
    log.info("shoot_veins: %s", message)
    return ReferenceSolution.failed(
        method="shoot_veins",
        start=scene.start,
        end=scene.end,
        message=message,
        nfev=nfev,
        wall_time=time.perf_counter() - t_start,
    )
