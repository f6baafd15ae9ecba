"""The first-integral band system with veins: the vein moment and the junctions as level constants."""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dtbtrs as _tbtrs

from wingopt.solvers.band_stack import LevelStack

__all__ = ["VeinLevelStack", "level_stack"]


class VeinLevelStack(LevelStack):
    """A stack of levels with veins: the first integral gains the vein moment, the constants the junctions.

    Per level and vein v (junction on segment k_v at r_v = (1 - w) r_k + w r_{k+1}, anchor b,
    tension t, force f = -t (r_v - b) / |r_v - b|) the joint moments gain

        V_j = f_x Y_j - f_y X_j,   (X_j, Y_j) = r_j for j <= k_v, r_v for j > k_v,

    (the discrete first integral of t |r_v - b|; V_N joins the end moment).  The junction
    r_v is a constant of the level, as F and mu are, so the band stays lower triangular:
    q = (t0, mu, F, x_v1, y_v1, ...), closed by two more conditions per vein,
    r_v = (1 - w) r_k + w r_{k+1}.  The Schur complement is then (3 + 2V) x (3 + 2V); its
    determinant keeps the sign rule of :data:`~wingopt.solvers.scene_newton.STABLE_SIGN` (eliminating the junction
    unknowns by their own identity rows does not change it).  Every level of a stack has
    the same number of veins.
    """

    def __init__(self, specs, params):
        super().__init__(specs, params)
        nv = {len(sp.veins) for sp in specs}
        if len(nv) != 1:
            raise ValueError(
                "specs: every level of a Newton stack must have the same number of veins"
            )
        V = nv.pop()
        self.nv = V
        s = self.s
        vp = np.array(
            [
                np.asarray(pr[sp.segments + 6 : sp.segments + 6 + 4 * V], dtype=float).reshape(V, 4)
                for sp, pr in zip(specs, params)
            ]
        )  # (levels, V, 4)
        if vp.shape != (self.nl, V, 4):
            raise ValueError(
                "params: expected 4 vein parameters (w, b_x, b_y, t) per vein after the N + 6 entries"
            )
        self.w, self.bx, self.by, self.t = (vp[:, :, i] for i in range(4))
        k = np.array([sp.veins for sp in specs], dtype=int).reshape(
            self.nl, V
        )  # segment of each junction
        self.k = k
        # band indices of the nodes r_k (block k - 1; none for k = 0) and r_{k+1} (block k)
        base = self.starts[:, None]
        self.ik = 3 * (base + k - 1)  # x_k at ik + 1, y_k at ik + 2 (unused where k = 0)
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
            idx.append(
                np.where(
                    self.k0mask[:, v : v + 1], self.ik[:, v : v + 1] + np.array([1, 2]), s.ie[:, :1]
                )
            )
            idx.append(self.ik1[:, v : v + 1] + np.array([1, 2]))
        self.gather = np.concatenate(
            idx, axis=1
        )  # (levels, 3 + 4V): u_end, then per vein x_k, y_k, x_k1, y_k1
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
        bk = self.ik // 3  # block of node k (k >= 1)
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
        R[:, 0] = (
            QB[:, 0]
            - Fb * yp
            + mub * xp
            + self.ph * (xp * xp + yp * yp)
            + Vj
            - self.kj * (th - P[:, 0])
        )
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
        end[:, 1] = self.kN * (self.a1 - thN) - (
            m0 - F * yN + mu * xN + 0.5 * pl * (xN * xN + yN * yN) + VN
        )
        end[:, 2] = np.where(self.displacement, xN - self.chord, F - self.force)
        end[:, 3:] = self._junction_residuals(u, q)
        Eu, Eq = self._Eu, self._Eq
        Eu[:, 1, 1] = -(mu + pl * xN)
        Eu[:, 1, 2] = F - pl * yN
        Eq[:, 1, 1] = -xN
        Eq[:, 1, 2] = yN
        Eq[:, 1, 3:] = -dVN
        S = sol[self.gather]  # (levels, 3 + 4V, 4 + 2V)
        M = Eu @ S[:, :, 1:] + Eq
        b = -end - (Eu @ S[:, :, :1])[:, :, 0]
        dq = np.full((self.nl, 3 + 2 * V), np.nan)
        for lv in range(self.nl):
            try:
                dq[lv] = np.linalg.solve(M[lv], b[lv])
            except np.linalg.LinAlgError:  # a singular level: non-finite update, it is frozen
                pass
        rep = np.repeat(dq, self.s.ns3, axis=0)
        du = sol[:, 0] + np.einsum("ij,ij->i", sol[:, 1:], rep)
        return du, dq, M

    def initial(self, thetas, lams=None, forces=None):
        u, q3 = super().initial(thetas, lams, forces)
        q = np.zeros((self.nl, 3 + 2 * self.nv))
        q[:, :3] = q3
        q[:, 3:] = 0.0
        q[:, 3:] = -self._junction_residuals(u, q)  # r_v interpolated on the start's nodes
        if lams is None:  # least-squares mu (and F) with the vein moment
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


def level_stack(specs, params) -> LevelStack:
    """The Newton stack of these levels: with the vein terms when they have veins."""
    return VeinLevelStack(specs, params) if specs[0].veins else LevelStack(specs, params)
