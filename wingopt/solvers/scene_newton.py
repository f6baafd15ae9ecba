"""Newton's method on the first-integral form of the discrete equations, for any scene.

The KKT conditions of the midpoint-segment model of :mod:`wingopt.model` --
bending, clamped or pinned ends, the pinching work and the pressure term -p A,
constraints y_N = 0 and, under displacement control, x_N = d -- telescope
into the exact discrete first integral (see
:func:`wingopt.discretisation.midpoint.first_integral_residual`): with the
joint moments m_j = kappa_j (theta_j - theta_{j-1}) / h (j = 1..N-1), the
end moments m_0 = 2 kappa_0 (theta_0 - a) / h (clamped start, else 0) and
m_N = 2 kappa_N (b - theta_{N-1}) / h (clamped end, else 0),

    m_j = m_0 - F y_j + lam x_j + p G_j,   G_j = (|r_j - c|^2 - |c|^2) / 2,  c = r_N / 2,

for j = 1..N.  With y_N = 0, ``lam x_j + p G_j = mu x_j + (p/2)(x_j^2 + y_j^2)``
with mu = lam - p x_N / 2, so the pressure centre drops out.  Read from j = 1
upwards, the first integral is an explicit recursion (discrete shooting):
theta_j = theta_{j-1} + (m_0 - F y_j + mu x_j + (p/2)(x_j^2 + y_j^2)) / (kappa_j / h),
x_{j+1} = x_j + h cos theta_j, y_{j+1} = y_j + h sin theta_j, from three
constants per level q = (theta_0, mu, F) (m_0 follows from theta_0), closed by
three end conditions: y_N = 0, the end moment (m_N = 0 pinned, the clamp
moment clamped) and F given (load control) or x_N = d (displacement control).

This module solves that system -- the same discrete equations as the IPOPT
model, not an approximation of them -- by Newton's method on all its
unknowns at once (multiple shooting at every node): per block j the unknowns
are ``(theta_j, x_{j+1}, y_{j+1})``, and with the constants held fixed the
Jacobian is *lower triangular* with bandwidth 3 (the recursion is explicit).
One Newton step is therefore one LAPACK forward substitution (``dtbtrs``)
with four right-hand sides (the residual and the three constants' columns)
and a 3 x 3 Schur complement per level from the end conditions: O(N), for
several resolutions at once (the Richardson levels, or the chords of a
branch scan, stacked as one block-diagonal band).

Veins (:class:`_VeinStack`) add their moment to the first integral and their
junctions to the constants of each level (two more end-type conditions per vein),
so the band stays triangular; the Schur complement grows to (3 + 2V) x (3 + 2V).

It is a *local* method: it polishes a start close to an equilibrium (a
previous sweep step, a coarser level, a plain arc of a given chord).
Stability is the inertia of the reduced Hessian of the Lagrangian in the
angles (:func:`stability`; dense: the area term couples every pair of
segments), like :meth:`wingopt.solvers.ipopt.MarginNLP.stability`.  The sign
of the Newton Jacobian's determinant gives its parity for free
(:data:`STABLE_SIGN`): the transformations from the KKT matrix to this system
have a fixed sign, so sign(det) = STABLE_SIGN[control] * (-1)^(unstable
directions) (checked against the dense count in the tests).
"""
from __future__ import annotations

import logging
import time

import numpy as np
import scipy.linalg as sla
from scipy.linalg.lapack import dtbtrs as _tbtrs

from wingopt.caches import cached
from wingopt.discretisation.kinematics import ModelSpec
from wingopt.solvers.raw import RawSolution
from wingopt.solvers.stability import _reduce_by_householder, tridiagonal_lowrank_inertia

__all__ = ["STATUS", "STABLE_SIGN", "solve_levels", "stability", "lagrangian_hessian", "kkt_residual"]

log = logging.getLogger(__name__)

STATUS = "Scene_Newton_Converged"
KD = 3                   # lower bandwidth of the node-by-node ordering (see module docstring)


def _unpack(spec: ModelSpec, params: np.ndarray):
    n = spec.segments
    kappa = np.asarray(params[:n + 1], dtype=float)
    force, pressure, chord, a0, a1 = (float(v) for v in params[n + 1:n + 6])
    return kappa, force, pressure, chord, a0, a1


def _solve3(M: np.ndarray, b: np.ndarray):
    """Batched 3 x 3 solves by Cramer's rule: (x (k, 3), det (k,)) for M (k, 3, 3), b (k, 3)."""
    a, bb, c, d, e, f, g, h, i = M.reshape(-1, 9).T.copy()
    r0, r1, r2 = b.T.copy()
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g          # cofactors of the first row
    det = a * A + bb * B + c * C
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        x = np.empty((3, det.size))
        x[0] = (A * r0 + (c * h - bb * i) * r1 + (bb * f - c * e) * r2) * inv
        x[1] = (B * r0 + (a * i - c * g) * r1 + (c * d - a * f) * r2) * inv
        x[2] = (C * r0 + (bb * g - a * h) * r1 + (a * e - bb * d) * r2) * inv
    return x.T, det


class _Structure:
    """What a stack of levels shares for any parameters: sizes, index arrays, fixed band entries."""

    def __init__(self, specs: tuple):
        ns = np.array([sp.segments for sp in specs])
        nl = ns.size
        self.ns, self.nl = ns, nl
        self.offsets = np.concatenate([[0], np.cumsum(ns)])
        nb = int(self.offsets[-1])
        self.nb = nb
        self.starts = self.offsets[:-1]
        self.ends = self.offsets[1:] - 1
        self.level = np.repeat(np.arange(nl), ns)
        self.h = np.repeat(1.0 / ns, ns)
        self.nrep = np.repeat(ns.astype(float), ns)
        notfirst = np.ones(nb)
        notfirst[self.starts] = 0.0
        self.notfirst = notfirst
        self.with_p = np.array([sp.pressure for sp in specs])
        self.clamped_start = np.array([sp.start == "clamped" for sp in specs])
        self.clamped_end = np.array([sp.end == "clamped" for sp in specs])
        self.displacement = np.array([sp.control == "displacement" for sp in specs])
        self.blk3 = np.repeat(np.arange(nl), 3 * ns)
        self.ns3 = 3 * ns
        e = self.ends
        self.ie = np.stack([3 * e, 3 * e + 1, 3 * e + 2], axis=1)           # (levels, 3)
        ab = np.zeros((KD + 1, 3 * nb))     # LAPACK 'L' band storage: ab[i - j, j] = A[i, j]
        ab[0, 1::3] = 1.0
        ab[0, 2::3] = 1.0
        ab[3, 1::3][:-1] = -notfirst[1:]    # -x_j in the x_{j+1} row
        ab[3, 2::3][:-1] = -notfirst[1:]    # -y_j in the y_{j+1} row
        self.ab = ab
        Eu = np.zeros((nl, 3, 3))
        Eq = np.zeros((nl, 3, 3))
        Eu[:, 0, 2] = 1.0
        Eu[self.displacement, 2, 1] = 1.0
        Eq[~self.displacement, 2, 2] = 1.0
        self.Eu, self.Eq = Eu, Eq


@cached(maxsize=64)
def _structure(specs: tuple) -> _Structure:
    return _Structure(specs)


class _Stack:
    """Several levels as one set of concatenated arrays: one triangular band system per Newton step.

    Band unknowns per level: u = (theta_0, x_1, y_1, theta_1, x_2, y_2, ...), shape (3N,);
    per level three constants q = (t0, mu, F) (t0 = theta_0, the start angle).
    """

    def __init__(self, specs, params):
        s = _structure(tuple(specs))
        self.s = s
        self.nb, self.nl, self.ns, self.starts, self.ends = s.nb, s.nl, s.ns, s.starts, s.ends
        self.offsets, self.level, self.h, self.notfirst = s.offsets, s.level, s.h, s.notfirst
        self.displacement = s.displacement
        vals = np.array([[float(v) for v in pr[sp.segments + 1:sp.segments + 6]] + [float(pr[0]), float(pr[sp.segments])]
                         for sp, pr in zip(specs, params)])
        self.force, p, self.chord, a0, a1, kap0, kapN = vals.T
        self.pressure = np.where(s.with_p, p, 0.0)
        self.k0 = np.where(s.clamped_start, 2 * kap0 * s.ns, 0.0)     # 2 kappa_0 / h at a clamped start, else 0
        self.kN = np.where(s.clamped_end, 2 * kapN * s.ns, 0.0)
        self.a0, self.a1 = np.where(s.clamped_start, a0, 0.0), np.where(s.clamped_end, a1, 0.0)
        kj = np.concatenate([np.asarray(pr[:sp.segments], dtype=float) for sp, pr in zip(specs, params)])
        kj *= s.nrep
        kj[s.starts] = 1.0                                  # the theta_0 row is theta_0 - t0
        self.kj = kj
        self.ph = np.repeat(0.5 * self.pressure, s.ns)
        self.p_blk = 2 * self.ph
        ab = s.ab.copy()
        ab[0, 0::3] = kj
        ab[3, 0::3][:-1] = -(kj[1:] * s.notfirst[1:])       # -kappa_j theta_{j-1} / h
        self._ab0 = ab
        self._rhs = np.zeros((3 * s.nb, 4), order="F")
        self._rhs[0::3, 1] = np.where(s.notfirst > 0, np.repeat(self.k0, s.ns), 1.0)    # -(d theta rows / d t0)
        self._Eu, self._Eq = s.Eu.copy(), s.Eq.copy()
        self._nf3 = s.notfirst[:, None]
        self._Eu[:, 1, 0] = -self.kN
        self._Eq[:, 1, 0] = -self.k0

    def residuals(self, u, q):
        """Band residuals (3 nb,) and end residuals (levels, 3) at (u (3 nb,), q (levels, 3))."""
        th, xs, ys = u[0::3], u[1::3], u[2::3]
        nf = self.notfirst
        c, s = np.cos(th), np.sin(th)
        xp = np.concatenate(([0.0], xs[:-1])) * nf
        yp = np.concatenate(([0.0], ys[:-1])) * nf
        t0, mu, F = q[:, 0], q[:, 1], q[:, 2]
        m0 = self.k0 * (t0 - self.a0)
        qm = q.copy()
        qm[:, 0] = m0
        qb = np.repeat(qm, self.ns, axis=0)
        mub, Fb = qb[:, 1], qb[:, 2]
        r = np.empty((self.nb, 3))
        r0 = r[:, 0]
        np.multiply(self.kj, th - np.concatenate(([0.0], th[:-1])), out=r0)
        r0 -= qb[:, 0] - Fb * yp + mub * xp + self.ph * (xp * xp + yp * yp)
        r0[self.starts] = th[self.starts] - t0
        r[:, 1] = xs - xp - self.h * c
        r[:, 2] = ys - yp - self.h * s
        e = self.ends
        xN, yN, p = xs[e], ys[e], self.pressure
        end = np.empty((self.nl, 3))
        end[:, 0] = yN
        end[:, 1] = self.kN * (self.a1 - th[e]) - (m0 - F * yN + mu * xN + 0.5 * p * (xN * xN + yN * yN))
        end[:, 2] = np.where(self.displacement, xN - self.chord, F - self.force)
        return r.ravel(), end

    def newton_step(self, u, q):
        """The Newton step at (u, q): (du (3 nb,), dq (levels, 3), M (levels, 3, 3)), or None.

        The residuals (as :meth:`residuals`, negated) and the Jacobian in one pass; M is the
        per-level 3 x 3 Schur complement of the end conditions (its determinant has the sign of
        the whole Jacobian's)."""
        nb, nf = self.nb, self.notfirst
        U = u.reshape(nb, 3)
        th = U[:, 0]
        c, s = np.cos(th), np.sin(th)
        P = np.empty((nb, 3))                   # (theta_{j-1}, x_j, y_j) per block, zero at level starts
        P[0] = 0.0
        P[1:] = U[:-1]
        P *= self._nf3
        xp, yp = P[:, 1], P[:, 2]
        hc, hs = self.h * c, self.h * s
        t0, mu, F = q[:, 0], q[:, 1], q[:, 2]
        m0 = self.k0 * (t0 - self.a0)
        Q = q.copy()
        Q[:, 0] = m0
        QB = np.repeat(Q, self.ns, axis=0)
        mub, Fb = QB[:, 1], QB[:, 2]
        rhs = self._rhs
        R = rhs[:, 0].reshape(nb, 3)            # -residuals, written in place
        R[:, 0] = QB[:, 0] - Fb * yp + mub * xp + self.ph * (xp * xp + yp * yp) - self.kj * (th - P[:, 0])
        R[self.starts, 0] = t0 - th[self.starts]
        R[:, 1] = xp + hc - U[:, 1]
        R[:, 2] = yp + hs - U[:, 2]
        rhs[0::3, 2] = xp                       # -(d theta rows / d mu)
        np.negative(yp, out=rhs[0::3, 3])       # -(d theta rows / d F)
        ab = self._ab0.copy()
        ab[1, 0::3] = hs                        # d x_{j+1} row / d theta_j
        np.negative(hc, out=ab[2, 0::3])        # d y_{j+1} row / d theta_j
        g = (mub + self.p_blk * xp) * nf
        np.negative(g[1:], out=ab[2, 1::3][:-1])                   # d theta_j row / d x_j
        ab[1, 2::3][:-1] = ((Fb - self.p_blk * yp) * nf)[1:]       # d theta_j row / d y_j
        sol, info = _tbtrs(ab, rhs, uplo="L")
        if info != 0:
            return None
        u_end = u[self.s.ie]                    # (theta_{N-1}, x_N, y_N) per level
        thN, xN, yN, pl = u_end[:, 0], u_end[:, 1], u_end[:, 2], self.pressure
        end = np.empty((self.nl, 3))
        end[:, 0] = yN
        end[:, 1] = self.kN * (self.a1 - thN) - (m0 - F * yN + mu * xN + 0.5 * pl * (xN * xN + yN * yN))
        end[:, 2] = np.where(self.displacement, xN - self.chord, F - self.force)
        Eu, Eq = self._Eu, self._Eq
        Eu[:, 1, 1] = -(mu + pl * xN)
        Eu[:, 1, 2] = F - pl * yN
        Eq[:, 1, 1] = -xN
        Eq[:, 1, 2] = yN
        S = sol[self.s.ie]                      # (levels, 3, 4): [a | B] at the last block
        M = Eu @ S[:, :, 1:] + Eq
        b = -end - (Eu @ S[:, :, :1])[:, :, 0]
        try:
            dq = np.linalg.solve(M, b[..., None])[..., 0]
        except np.linalg.LinAlgError:      # a singular level: Cramer's rule gives it non-finite updates
            dq = _solve3(M, b)[0]
        rep = np.repeat(dq, self.s.ns3, axis=0)
        du = sol[:, 0] + sol[:, 1] * rep[:, 0] + sol[:, 2] * rep[:, 1] + sol[:, 3] * rep[:, 2]
        return du, dq, M

    def initial(self, thetas, lams=None, forces=None):
        """Starting (u, q) from segment angles; mu (and F) by least squares unless given."""
        th = np.concatenate([np.asarray(t, dtype=float) for t in thetas]) if len(thetas) > 1 else \
            np.array(thetas[0], dtype=float)
        h, starts, nf = self.h, self.starts, self.notfirst
        cx = np.cumsum(h * np.cos(th))
        cy = np.cumsum(h * np.sin(th))
        if self.nl > 1:
            cx -= np.repeat(np.concatenate([[0.0], cx])[starts], self.ns)
            cy -= np.repeat(np.concatenate([[0.0], cy])[starts], self.ns)
        xs, ys = cx, cy
        xp = np.concatenate(([0.0], xs[:-1])) * nf
        yp = np.concatenate(([0.0], ys[:-1])) * nf
        t0 = th[starts]
        m0 = self.k0 * (t0 - self.a0)
        rhs = (self.kj * (th - np.concatenate(([0.0], th[:-1]))) - np.repeat(m0, self.ns) - self.ph * (xp * xp + yp * yp)) * nf
        F = self.force.copy() if forces is None else np.asarray(forces, dtype=float).copy()
        if lams is not None:
            mu = np.asarray(lams, dtype=float) - 0.5 * self.pressure * xs[self.ends]
        else:
            sxx = np.add.reduceat(xp * xp, starts)
            sxr = np.add.reduceat(xp * rhs, starts)
            sxy = np.add.reduceat(xp * yp, starts)
            mu = (sxr + F * sxy) / np.where(sxx > 0, sxx, 1.0)
            disp = self.displacement
            if forces is None and disp.any():
                syy = np.add.reduceat(yp * yp, starts)
                syr = np.add.reduceat(yp * rhs, starts)
                # min |rhs - mu x + F y|^2 over (mu, F)
                det = sxx * syy - sxy * sxy
                det = np.where(np.abs(det) > 0, det, 1.0)
                mu = np.where(disp, (syy * sxr - sxy * syr) / det, mu)
                F = np.where(disp, (sxy * sxr - sxx * syr) / det, F)
        u = np.empty((self.nb, 3))
        u[:, 0], u[:, 1], u[:, 2] = th, xs, ys
        q = np.empty((self.nl, 3))
        q[:, 0], q[:, 1], q[:, 2] = t0, mu, F
        return u.ravel(), q

    def converged(self, r, end, accuracy: float = 1e-16):
        """Per level: the equations at round-off (geometry 1e-12, moments 1e-10 relative to max kappa/h),
        or at ``accuracy`` when that is larger."""
        rr = np.abs(r).reshape(self.nb, 3)
        geom = np.maximum(np.maximum.reduceat(np.maximum(rr[:, 1], rr[:, 2]), self.starts), np.abs(end[:, 0]))
        geom = np.maximum(geom, np.where(self.displacement, np.abs(end[:, 2]), 0.0))
        scale = 1.0 + np.maximum.reduceat(self.kj, self.starts)
        mom = np.maximum(np.maximum.reduceat(rr[:, 0], self.starts), np.abs(end[:, 1])) / scale
        return (geom < max(1e-12, accuracy)) & (mom < max(1e-10, accuracy))


class _VeinStack(_Stack):
    """A stack of levels with veins: the first integral gains the vein moment, the constants the junctions.

    Per level and vein v (junction on segment k_v at r_v = (1 - w) r_k + w r_{k+1}, anchor b,
    tension t, force f = -t (r_v - b) / |r_v - b|) the joint moments gain

        V_j = f_x Y_j - f_y X_j,   (X_j, Y_j) = r_j for j <= k_v, r_v for j > k_v,

    (the discrete first integral of t |r_v - b|; V_N joins the end moment).  The junction
    r_v is a constant of the level, as F and mu are, so the band stays lower triangular:
    q = (t0, mu, F, x_v1, y_v1, ...), closed by two more conditions per vein,
    r_v = (1 - w) r_k + w r_{k+1}.  The Schur complement is then (3 + 2V) x (3 + 2V); its
    determinant keeps the sign rule of :data:`STABLE_SIGN` (eliminating the junction
    unknowns by their own identity rows does not change it).  Every level of a stack has
    the same number of veins.
    """

    def __init__(self, specs, params):
        super().__init__(specs, params)
        nv = {len(sp.veins) for sp in specs}
        if len(nv) != 1:
            raise ValueError("specs: every level of a Newton stack must have the same number of veins")
        V = nv.pop()
        self.nv = V
        s = self.s
        vp = np.array([np.asarray(pr[sp.segments + 6:sp.segments + 6 + 4 * V], dtype=float).reshape(V, 4)
                       for sp, pr in zip(specs, params)])                   # (levels, V, 4)
        if vp.shape != (self.nl, V, 4):
            raise ValueError("params: expected 4 vein parameters (w, b_x, b_y, t) per vein after the N + 6 entries")
        self.w, self.bx, self.by, self.t = (vp[:, :, i] for i in range(4))
        k = np.array([sp.veins for sp in specs], dtype=int).reshape(self.nl, V)   # segment of each junction
        self.k = k
        # band indices of the nodes r_k (block k - 1; none for k = 0) and r_{k+1} (block k)
        base = self.starts[:, None]
        self.ik = 3 * (base + k - 1)                    # x_k at ik + 1, y_k at ik + 2 (unused where k = 0)
        self.ik1 = 3 * (base + k)
        self.k0mask = k > 0
        # rows j (1 <= j <= k) before the junction, per block and vein: (nb, V)
        jloc = np.arange(self.nb) - np.repeat(self.starts, s.ns)
        self.near = (jloc[:, None] >= 1) & (jloc[:, None] <= np.repeat(k, s.ns, axis=0))
        self.far = (jloc[:, None] >= 1) & ~self.near
        self._rhs = np.zeros((3 * s.nb, 4 + 2 * V), order="F")
        self._rhs[0::3, 1] = np.where(s.notfirst > 0, np.repeat(self.k0, s.ns), 1.0)
        G = 3 + 4 * V
        idx = [s.ie]
        for v in range(V):
            idx.append(np.where(self.k0mask[:, v:v + 1], self.ik[:, v:v + 1] + np.array([1, 2]), s.ie[:, :1]))
            idx.append(self.ik1[:, v:v + 1] + np.array([1, 2]))
        self.gather = np.concatenate(idx, axis=1)       # (levels, 3 + 4V): u_end, then per vein x_k, y_k, x_k1, y_k1
        Eu = np.zeros((self.nl, 3 + 2 * V, G))
        Eq = np.zeros((self.nl, 3 + 2 * V, 3 + 2 * V))
        Eu[:, :3, :3] = self._Eu
        Eq[:, :3, :3] = self._Eq
        for v in range(V):
            r = 3 + 2 * v
            c = 3 + 4 * v
            Eu[:, r, c] = -(1 - self.w[:, v]) * self.k0mask[:, v]
            Eu[:, r + 1, c + 1] = -(1 - self.w[:, v]) * self.k0mask[:, v]
            Eu[:, r, c + 2] = -self.w[:, v]
            Eu[:, r + 1, c + 3] = -self.w[:, v]
            Eq[:, r, r] = 1.0
            Eq[:, r + 1, r + 1] = 1.0
        self._Eu, self._Eq = Eu, Eq

    # ------------------------------------------------------------------ vein quantities
    def _forces(self, q):
        """f (levels, V) x 2 and df/dr_v entries at the junctions of q."""
        xv, yv = q[:, 3::2], q[:, 4::2]
        dx, dy = xv - self.bx, yv - self.by
        rho = np.hypot(dx, dy)
        ex, ey = dx / rho, dy / rho
        fx, fy = -self.t * ex, -self.t * ey
        g = -self.t / rho
        dfx_dx, dfx_dy, dfy_dy = g * (1 - ex * ex), -g * ex * ey, g * (1 - ey * ey)
        return xv, yv, fx, fy, dfx_dx, dfx_dy, dfy_dy

    def _vein_rows(self, xp, yp, q):
        """Per block: V_j (nb,), dV_j/dx_j, dV_j/dy_j (nb,) and dV_j/d(x_v, y_v) (nb, 2V); and V_N per level."""
        xv, yv, fx, fy, axx, axy, ayy = self._forces(q)
        ns = self.s.ns
        FX, FY = np.repeat(fx, ns, axis=0), np.repeat(fy, ns, axis=0)
        XV, YV = np.repeat(xv, ns, axis=0), np.repeat(yv, ns, axis=0)
        AXX, AXY, AYY = (np.repeat(a, ns, axis=0) for a in (axx, axy, ayy))
        near, far = self.near, self.far
        X = np.where(near, xp[:, None], XV)
        Y = np.where(near, yp[:, None], YV)
        act = near | far
        Vj = np.sum(np.where(act, FX * Y - FY * X, 0.0), axis=1)
        dVx = np.sum(np.where(near, -FY, 0.0), axis=1)
        dVy = np.sum(np.where(near, FX, 0.0), axis=1)
        # d(f_x Y - f_y X)/dx_v = (df_x/dx_v) Y - (df_y/dx_v) X  (- f_y where X = x_v), likewise for y_v
        dxv = np.where(act, AXX * Y - AXY * X - np.where(far, FY, 0.0), 0.0)
        dyv = np.where(act, AXY * Y - AYY * X + np.where(far, FX, 0.0), 0.0)
        dq = np.empty((self.nb, 2 * self.nv))
        dq[:, 0::2], dq[:, 1::2] = dxv, dyv
        VN = np.sum(fx * yv - fy * xv, axis=1)
        dVN = np.empty((self.nl, 2 * self.nv))
        dVN[:, 0::2] = axx * yv - axy * xv - fy
        dVN[:, 1::2] = axy * yv - ayy * xv + fx
        return Vj, dVx, dVy, dq, VN, dVN

    def _junction_residuals(self, u, q):
        x = u[1::3]
        y = u[2::3]
        bk = self.ik // 3                      # block of node k (k >= 1)
        bk1 = self.ik1 // 3
        xk = np.where(self.k0mask, x[np.maximum(bk, 0)], 0.0)
        yk = np.where(self.k0mask, y[np.maximum(bk, 0)], 0.0)
        w = self.w
        rx = q[:, 3::2] - ((1 - w) * xk + w * x[bk1])
        ry = q[:, 4::2] - ((1 - w) * yk + w * y[bk1])
        out = np.empty((self.nl, 2 * self.nv))
        out[:, 0::2], out[:, 1::2] = rx, ry
        return out

    # ------------------------------------------------------------------ the stack's interface
    def residuals(self, u, q):
        r, end = super().residuals(u, q[:, :3])
        nf = self.notfirst
        xs, ys = u[1::3], u[2::3]
        xp = np.concatenate(([0.0], xs[:-1])) * nf
        yp = np.concatenate(([0.0], ys[:-1])) * nf
        Vj, _, _, _, VN, _ = self._vein_rows(xp, yp, q)
        r = r.reshape(self.nb, 3)
        r[:, 0] -= np.where(nf > 0, Vj, 0.0)
        out = np.empty((self.nl, 3 + 2 * self.nv))
        out[:, :3] = end
        out[:, 1] -= VN
        out[:, 3:] = self._junction_residuals(u, q)
        return r.ravel(), out

    def newton_step(self, u, q):
        nb, nf, V = self.nb, self.notfirst, self.nv
        U = u.reshape(nb, 3)
        th = U[:, 0]
        c, s = np.cos(th), np.sin(th)
        P = np.empty((nb, 3))
        P[0] = 0.0
        P[1:] = U[:-1]
        P *= self._nf3
        xp, yp = P[:, 1], P[:, 2]
        hc, hs = self.h * c, self.h * s
        t0, mu, F = q[:, 0], q[:, 1], q[:, 2]
        m0 = self.k0 * (t0 - self.a0)
        Q = q[:, :3].copy()
        Q[:, 0] = m0
        QB = np.repeat(Q, self.ns, axis=0)
        mub, Fb = QB[:, 1], QB[:, 2]
        Vj, dVx, dVy, dVq, VN, dVN = self._vein_rows(xp, yp, q)
        rhs = self._rhs
        R = rhs[:, 0].reshape(nb, 3)
        R[:, 0] = (QB[:, 0] - Fb * yp + mub * xp + self.ph * (xp * xp + yp * yp) + Vj
                   - self.kj * (th - P[:, 0]))
        R[self.starts, 0] = t0 - th[self.starts]
        R[:, 1] = xp + hc - U[:, 1]
        R[:, 2] = yp + hs - U[:, 2]
        rhs[0::3, 2] = xp
        np.negative(yp, out=rhs[0::3, 3])
        rhs[0::3, 4:] = dVq * nf[:, None]
        ab = self._ab0.copy()
        ab[1, 0::3] = hs
        np.negative(hc, out=ab[2, 0::3])
        g = (mub + self.p_blk * xp + dVx) * nf
        np.negative(g[1:], out=ab[2, 1::3][:-1])
        ab[1, 2::3][:-1] = ((Fb - self.p_blk * yp - dVy) * nf)[1:]
        sol, info = _tbtrs(ab, rhs, uplo="L")
        if info != 0:
            return None
        thN, xN, yN = u[self.s.ie[:, 0]], u[self.s.ie[:, 1]], u[self.s.ie[:, 2]]
        pl = self.pressure
        end = np.empty((self.nl, 3 + 2 * V))
        end[:, 0] = yN
        end[:, 1] = self.kN * (self.a1 - thN) - (m0 - F * yN + mu * xN + 0.5 * pl * (xN * xN + yN * yN) + VN)
        end[:, 2] = np.where(self.displacement, xN - self.chord, F - self.force)
        end[:, 3:] = self._junction_residuals(u, q)
        Eu, Eq = self._Eu, self._Eq
        Eu[:, 1, 1] = -(mu + pl * xN)
        Eu[:, 1, 2] = F - pl * yN
        Eq[:, 1, 1] = -xN
        Eq[:, 1, 2] = yN
        Eq[:, 1, 3:] = -dVN
        S = sol[self.gather]                    # (levels, 3 + 4V, 4 + 2V)
        M = Eu @ S[:, :, 1:] + Eq
        b = -end - (Eu @ S[:, :, :1])[:, :, 0]
        dq = np.full((self.nl, 3 + 2 * V), np.nan)
        for lv in range(self.nl):
            try:
                dq[lv] = np.linalg.solve(M[lv], b[lv])
            except np.linalg.LinAlgError:      # a singular level: non-finite update, it is frozen
                pass
        rep = np.repeat(dq, self.s.ns3, axis=0)
        du = sol[:, 0] + np.einsum("ij,ij->i", sol[:, 1:], rep)
        return du, dq, M

    def initial(self, thetas, lams=None, forces=None):
        u, q3 = super().initial(thetas, lams, forces)
        q = np.zeros((self.nl, 3 + 2 * self.nv))
        q[:, :3] = q3
        q[:, 3:] = 0.0
        q[:, 3:] = -self._junction_residuals(u, q)            # r_v interpolated on the start's nodes
        if lams is None:                                      # least-squares mu (and F) with the vein moment
            nf, starts = self.notfirst, self.starts
            xs, ys = u[1::3], u[2::3]
            xp = np.concatenate(([0.0], xs[:-1])) * nf
            yp = np.concatenate(([0.0], ys[:-1])) * nf
            rhs = -self._vein_rows(xp, yp, q)[0] * nf
            sxx = np.add.reduceat(xp * xp, starts)
            sxr = np.add.reduceat(xp * rhs, starts)
            dmu = sxr / np.where(sxx > 0, sxx, 1.0)
            dF = np.zeros(self.nl)
            if forces is None and self.displacement.any():
                sxy = np.add.reduceat(xp * yp, starts)
                syy = np.add.reduceat(yp * yp, starts)
                syr = np.add.reduceat(yp * rhs, starts)
                det = sxx * syy - sxy * sxy
                det = np.where(np.abs(det) > 0, det, 1.0)
                dmu = np.where(self.displacement, (syy * sxr - sxy * syr) / det, dmu)
                dF = np.where(self.displacement, (sxy * sxr - sxx * syr) / det, 0.0)
            q[:, 1] += dmu
            q[:, 2] += dF
        return u, q

    def converged(self, r, end, accuracy: float = 1e-16):
        ok = super().converged(r, end[:, :3], accuracy)
        return ok & (np.max(np.abs(end[:, 3:]), axis=1) < max(1e-12, accuracy))


def _stack(specs, params) -> _Stack:
    """The Newton stack of these levels: with the vein terms when they have veins."""
    return _VeinStack(specs, params) if specs[0].veins else _Stack(specs, params)


def solve_levels(specs, thetas, params, *, lams=None, forces=None, max_iterations: int = 40,
                 max_step: float = 0.5, accuracy: float = 1e-16, check: bool = True, with_signs: bool = False):
    """Newton-solve several independent levels of any scene from their starts.

    Parameters
    ----------
    specs : sequence of ModelSpec
        One per level (any ends, control and pressure; the formulation is ignored:
        the equations are the same).
    thetas : sequence of ndarray, shapes (N_k,)
        Starting segment angles, one per level.
    params : sequence of ndarray, shapes (N_k + 6,)
        Packed parameters (:meth:`wingopt.discretisation.kinematics.Parameters.pack`).
    lams, forces : sequence of float, optional
        Starting reaction lam (and force under displacement control) per level;
        by least squares on the first integral when not given.
    max_iterations : int
        Newton iterations before giving up.
    max_step : float
        Angle updates longer than this (radians, max norm) are shortened to it, per level.
    accuracy : float
        A level has converged once the next update is predicted (from the
        quadratic contraction of the last two) below this, in radians; the
        default, 1e-16, is round-off.  Callers that need the angles only to a
        looser accuracy (a tolerance solve aiming at 1e-4, say) save an
        iteration with a larger value.
    check : bool
        Validate the arguments (internal callers that built them pass False).
    with_signs : bool
        Also return the sign of the Newton Jacobian's determinant per level.

    Returns
    -------
    list of RawSolution
        One per level, ``multipliers`` = (lam,) or (lam, F).  Each level converges
        or fails on its own (``success``; ``status`` says why).
    signs : ndarray, shape (levels,)
        Only with ``with_signs``: sign(det) of the Newton Jacobian at the last
        iterate; ``STABLE_SIGN[control] * (-1)^(unstable directions)`` at an
        equilibrium (the parity of the reduced-Hessian inertia).
    """
    specs = list(specs)
    if check:
        if len(specs) == 0 or len(thetas) != len(specs) or len(params) != len(specs):
            raise ValueError("specs, thetas and params: one of each per level, at least one level")
        for sp, th, pr in zip(specs, thetas, params):
            if not isinstance(sp, ModelSpec):
                raise TypeError(f"specs: expected ModelSpec, got {type(sp).__name__}")
            if np.shape(th) != (sp.segments,) or not np.all(np.isfinite(th)):
                raise ValueError(f"thetas: expected {sp.segments} finite angles for N = {sp.segments}")
            size = sp.segments + 6 + 4 * len(sp.veins)
            if np.shape(pr) != (size,):
                raise ValueError(f"params: expected shape ({size},) for N = {sp.segments}"
                                 + (f" with {len(sp.veins)} vein(s)" if sp.veins else ""))
    if check and not (1e-16 <= accuracy <= 1e-6):
        raise ValueError(f"accuracy must lie in [1e-16, 1e-6], got {accuracy}")
    res = _newton(specs, thetas, params, lams, forces, max_iterations, max_step, accuracy)
    st, u, q = res.stack, res.u, res.q
    th, xs, ys = u[0::3], u[1::3], u[2::3]
    lam = q[:, 1] + 0.5 * st.pressure * xs[st.ends]
    out = []
    for k, (sp, pr) in enumerate(zip(specs, params)):
        a, b = st.offsets[k], st.offsets[k + 1]
        x = np.concatenate([[0.0], xs[a:b]])
        y = np.concatenate([[0.0], ys[a:b]])
        force = float(q[k, 2])
        mult = np.array([lam[k], force]) if sp.control == "displacement" else np.array([lam[k]])
        out.append(RawSolution(theta=th[a:b].copy(), x=x, y=y, force=force, reaction=float(lam[k]),
                               objective=float("nan"), status=res.status[k], success=bool(res.ok[k]), nit=res.nit,
                               wall_time=res.elapsed, multipliers=mult, parameters=np.asarray(pr, dtype=float),
                               spec=sp))
    return (out, res.sign) if with_signs else out


#: sign(det) of the Newton Jacobian at a stable equilibrium (an even number of unstable directions)
STABLE_SIGN = {"load": -1.0, "displacement": 1.0}


class _Result:
    """What :func:`_newton` found: the stack, the iterate (u, q) and per level ok, sign, status."""

    __slots__ = ("stack", "u", "q", "ok", "sign", "status", "nit", "elapsed", "done", "failed", "last_step")

    def __init__(self, **kw):
        for k, v in kw.items():
            setattr(self, k, v)

    def theta(self, k: int) -> np.ndarray:
        """Segment angles of level k, shape (N_k,)."""
        o = self.stack.offsets
        return self.u[0::3][o[k]:o[k + 1]].copy()


COMPACT_LEVELS = 8      # stacks of at least this many levels drop their converged levels half way


def _newton(specs, thetas, params, lams=None, forces=None, max_iterations: int = 40, max_step: float = 0.5,
            accuracy: float = 1e-16, resume=None):
    """The Newton iteration of :func:`solve_levels` on arrays (no argument checks, no RawSolutions).

    ``resume = (u, q, u_start, q_start, previous, it0)`` continues an iteration (on a subset of
    levels: once half of a large stack has converged, the rest go on in a smaller stack).
    """
    t0 = time.perf_counter()
    st = _stack(specs, params)
    if resume is None:
        u, q = st.initial(thetas, lams, forces)
        u_start, q_start = u.copy(), q.copy()
        previous, it0 = np.full(st.nl, np.inf), 0
    else:
        u, q, u_start, q_start, previous, it0 = resume
    nl = st.nl
    done = np.zeros(nl, dtype=bool)          # converged (or given up) levels: no more updates
    failed = np.zeros(nl, dtype=bool)
    status = ["Newton_Maximum_Iterations"] * nl
    it, M, sub = it0, None, None
    last = np.full(nl, np.inf)
    for it in range(it0 + 1, max_iterations + 1):
        got = st.newton_step(u, q)
        if got is None:
            for k in np.nonzero(~done)[0]:
                status[k] = "Newton_Singular_Jacobian"
            failed |= ~done
            done[:] = True
            break
        du, dq, M = got
        size = np.maximum.reduceat(np.abs(du[0::3]), st.starts)
        bad = ~(np.isfinite(size) & np.isfinite(dq).all(axis=1) & (np.abs(q).max(axis=1) < 1e12)) & ~done
        if bad.any():                 # a diverging level: frozen at its (finite) start, so it cannot spoil the rest
            for k in np.nonzero(bad)[0]:
                status[k] = "Newton_Diverged"
            failed |= bad
            done |= bad
            mask = np.repeat(bad, st.s.ns3)
            u = np.where(mask, u_start, u)
            q = np.where(bad[:, None], q_start, q)
            du = np.where(mask, 0.0, du)
            dq = np.where(bad[:, None], 0.0, dq)
            size = np.where(bad, 0.0, size)
        scale = np.where(done, 0.0, np.minimum(1.0, max_step / np.maximum(size, 1e-300)))
        if scale.min() == 1.0:
            u = u + du
            q = q + dq
        else:
            u = u + du * np.repeat(scale, st.s.ns3)
            q = q + dq * scale[:, None]
        size = np.minimum(size, max_step)
        last = np.where(done, last, size)
        # quadratic convergence: the next step would be ~ size^3 / previous^2; stop when that is below accuracy
        newly = ~done & (((it > 1) & (size < 1e-4) & (size ** 3 <= accuracy * previous ** 2)) | (size <= 1e-14))
        previous = size
        done |= newly
        if done.all():
            break
        if nl >= COMPACT_LEVELS and 2 * int(done.sum()) >= nl and it < max_iterations:
            act = np.nonzero(~done)[0]
            sel = np.repeat(~done, st.s.ns3)
            sub = _newton([specs[k] for k in act], None, [params[k] for k in act], max_iterations=max_iterations,
                          max_step=max_step, accuracy=accuracy,
                          resume=(u[sel], q[act], u_start[sel], q_start[act], previous[act], it))
            u[sel], q[act] = sub.u, sub.q
            done[act], failed[act], last[act] = sub.done, sub.failed, sub.last_step
            for j, k in enumerate(act):
                status[k] = sub.status[j]
            it = sub.nit
            break
    r, end = st.residuals(u, q)
    ok = st.converged(r, end, accuracy) & done & ~failed
    for k in range(nl):
        if ok[k]:
            status[k] = STATUS
        elif done[k] and not failed[k]:
            status[k] = "Newton_Residual_Too_Large"
    # the determinant's sign from the last Newton matrix (an iterate within ~1e-10 of the solution)
    sign = np.sign(np.linalg.det(M)) if M is not None else np.full(nl, np.nan)
    if sub is not None:
        sign[act] = sub.sign
    elapsed = time.perf_counter() - t0
    log.debug("scene Newton on %s levels: %d converged after %d iterations (%.2f ms)", list(st.ns), int(ok.sum()),
              it, 1e3 * elapsed)
    return _Result(stack=st, u=u, q=q, ok=ok, sign=sign, status=status, nit=it, elapsed=elapsed, done=done,
                   failed=failed, last_step=np.where(failed, np.inf, last))


# ----------------------------------------------------------------------------- checks and stability
def kkt_residual(raw: RawSolution) -> float:
    """Max |gradient of the Lagrangian in the angles| of a solution (the IPOPT model's KKT residual).

    Parameters
    ----------
    raw : RawSolution
        With ``spec``, ``parameters``, ``theta`` (N,), ``reaction`` and ``force``.
    """
    spec = raw.spec
    kappa, force, pressure, _, a0, a1 = _unpack(spec, raw.parameters)
    th = np.asarray(raw.theta, dtype=float)
    n = th.size
    h = 1.0 / n
    c, s = np.cos(th), np.sin(th)
    x = np.concatenate([[0.0], np.cumsum(h * c)])
    y = np.concatenate([[0.0], np.cumsum(h * s)])
    m = np.zeros(n + 1)
    m[1:n] = kappa[1:n] * np.diff(th) / h
    if spec.start == "clamped":
        m[0] = 2 * kappa[0] * (th[0] - a0) / h
    if spec.end == "clamped":
        m[n] = 2 * kappa[n] * (a1 - th[-1]) / h
    F = raw.force
    lam = raw.reaction
    p = pressure if spec.pressure else 0.0
    cx, cy = x[-1] / 2, y[-1] / 2
    G = 0.5 * ((x - cx) ** 2 + (y - cy) ** 2 - (cx * cx + cy * cy))
    grad = m[:-1] - m[1:] - F * np.diff(y) + lam * np.diff(x) + p * np.diff(G)
    for jac, _, e, t, _ in _vein_geometry(spec, raw.parameters, th, x, y):
        grad += t * (e @ jac)                      # d(t |r_v - b|)/d theta
    return float(np.max(np.abs(grad)))


def _vein_geometry(spec: ModelSpec, params: np.ndarray, th: np.ndarray, x: np.ndarray, y: np.ndarray):
    """Per vein: (d r_v / d theta (2, N), the weights c_i (N,), e = (r_v - b)/|r_v - b|, t, |r_v - b|).

    r_v = r_k + w h u_k depends on theta_i with weight c_i = 1 (i < k), w (i = k), 0 (i > k):
    d r_v / d theta_i = c_i h (-sin theta_i, cos theta_i).
    """
    n = spec.segments
    h = 1.0 / n
    vp = np.asarray(params[n + 6:n + 6 + 4 * len(spec.veins)], dtype=float).reshape(-1, 4)
    for k, (w, bx, by, t) in zip(spec.veins, vp):
        c = np.zeros(n)
        c[:k] = 1.0
        c[k] = w
        d = np.array([(1 - w) * x[k] + w * x[k + 1] - bx, (1 - w) * y[k] + w * y[k + 1] - by])
        rho = float(np.hypot(*d))
        jac = np.vstack([-c * h * np.sin(th), c * h * np.cos(th)])
        yield jac, c, d / rho, t, rho


def lagrangian_hessian(raw: RawSolution) -> tuple[np.ndarray, np.ndarray]:
    """Hessian of the Lagrangian in the segment angles and the constraint Jacobian.

    Parameters
    ----------
    raw : RawSolution
        A solution (``spec``, ``parameters``, ``theta`` (N,), ``reaction``, ``force``).

    Returns
    -------
    H : ndarray, shape (N, N)
        Bending (tridiagonal) + pinching and reaction terms (diagonal) - p d^2A
        (dense; d^2A/dtheta_m dtheta_n = h^2/2 sin(theta_m - theta_n) for m < n, rows
        summing to zero) + the veins' t |r_v - b| (dense in the angles before each junction).
    J : ndarray, shape (m, N)
        d y_N / d theta (and d x_N / d theta under displacement control).
    """
    spec = raw.spec
    kappa, _, pressure, _, _, _ = _unpack(spec, raw.parameters)
    th = np.asarray(raw.theta, dtype=float)
    n = th.size
    h = 1.0 / n
    c, s = np.cos(th), np.sin(th)
    kin = kappa[1:n] / h
    diag = np.zeros(n)
    diag[1:] += kin
    diag[:-1] += kin
    if spec.start == "clamped":
        diag[0] += 2 * kappa[0] / h
    if spec.end == "clamped":
        diag[-1] += 2 * kappa[n] / h
    diag += -raw.force * h * c - raw.reaction * h * s
    p = pressure if spec.pressure else 0.0
    if p:
        S = np.outer(s, c) - np.outer(c, s)                 # sin(theta_m - theta_n)
        A2 = (0.5 * h * h) * np.where(np.arange(n)[:, None] < np.arange(n)[None, :], S, -S)
        np.fill_diagonal(A2, 0.0)
        np.fill_diagonal(A2, -A2.sum(axis=1))
        H = -p * A2
    else:
        H = np.zeros((n, n))
    H[np.diag_indices(n)] += diag
    idx = np.arange(n - 1)
    H[idx, idx + 1] -= kin
    H[idx + 1, idx] -= kin
    if spec.veins:
        # t |r_v - b|: t [J^T (I - e e^T) J / |r_v - b| - diag(c_i h e . u_i)]
        x = np.concatenate([[0.0], np.cumsum(h * c)])
        y = np.concatenate([[0.0], np.cumsum(h * s)])
        for jac, cw, e, t, rho in _vein_geometry(spec, raw.parameters, th, x, y):
            pj = jac - np.outer(e, e @ jac)
            H += (t / rho) * (jac.T @ pj)
            H[np.diag_indices(n)] -= t * cw * h * (e[0] * c + e[1] * s)
    J = (h * c)[None, :] if spec.control == "load" else np.vstack([h * c, -h * s])
    return H, J


def stability(raw: RawSolution, eigenvalue: bool = False) -> tuple[int, float]:
    """The reduced-Hessian inertia of a solution: (number of unstable directions, eigenvalue or NaN).

    The Hessian of the Lagrangian (:func:`lagrangian_hessian`) restricted to the
    tangent space of the end constraints (Householder null-space basis); a
    Cholesky factorisation settles the common stable case, otherwise the
    eigenvalues are counted.

    Parameters
    ----------
    raw : RawSolution
        A solution with its ``spec`` and ``parameters``.
    eigenvalue : bool
        Also return the smallest reduced eigenvalue / h (as
        :meth:`wingopt.solvers.ipopt.MarginNLP.stability` does); otherwise it is
        NaN for a stable solution.
    """
    if raw.spec is None or raw.parameters is None:
        raise ValueError("raw: stability needs a solution with its spec and parameters")
    if raw.spec.veins and not raw.spec.pressure and not eigenvalue:
        return _vein_inertia(raw), float("nan")
    H, J = lagrangian_hessian(raw)
    R = _reduce_by_householder(H, J.copy())
    if not eigenvalue:
        try:
            sla.cholesky(R, lower=True, check_finite=False)
            return 0, float("nan")
        except np.linalg.LinAlgError:
            pass
    ev = sla.eigvalsh(R, check_finite=False)
    scale = max(1.0, float(np.max(np.abs(ev))))
    return int(np.sum(ev < -1e-11 * scale)), float(ev[0] * raw.spec.segments)


def _vein_inertia(raw: RawSolution) -> int:
    """The reduced-Hessian inertia of a vein scene without pressure in O(N).

    Its Hessian in the angles is the tridiagonal one of the p = 0 model, plus per vein a
    diagonal and a rank-one term t/|r_v - b| (J_v^T e_perp)(J_v^T e_perp)^T (see
    :func:`lagrangian_hessian`): :func:`~wingopt.solvers.stability.tridiagonal_lowrank_inertia`.
    """
    spec = raw.spec
    kappa, _, _, _, _, _ = _unpack(spec, raw.parameters)
    th = np.asarray(raw.theta, dtype=float)
    n = th.size
    h = 1.0 / n
    c, s = np.cos(th), np.sin(th)
    kin = kappa[1:n] / h
    diag = np.zeros(n)
    diag[1:] += kin
    diag[:-1] += kin
    if spec.start == "clamped":
        diag[0] += 2 * kappa[0] / h
    if spec.end == "clamped":
        diag[-1] += 2 * kappa[n] / h
    diag += -raw.force * h * c - raw.reaction * h * s
    x = np.concatenate([[0.0], np.cumsum(h * c)])
    y = np.concatenate([[0.0], np.cumsum(h * s)])
    cols, weights = [], []
    for jac, cw, e, t, rho in _vein_geometry(spec, raw.parameters, th, x, y):
        diag -= t * cw * h * (e[0] * c + e[1] * s)
        if t > 0:
            cols.append(-e[1] * jac[0] + e[0] * jac[1])
            weights.append(t / rho)
    J = (h * c)[None, :] if spec.control == "load" else np.vstack([h * c, -h * s])
    A = np.column_stack(cols) if cols else np.zeros((n, 0))
    return tridiagonal_lowrank_inertia(diag, -kin, A, np.array(weights), J)
