"""The first-integral equations of several levels as one lower-triangular band system.

:class:`LevelStack` holds a stack of independent levels (the Richardson levels of a
solve, or the chords of a branch scan) of the midpoint-segment model as concatenated
arrays.  Per block j the unknowns are ``(theta_j, x_{j+1}, y_{j+1})`` and per level the
constants ``q = (theta_0, mu, F)``; with the constants held fixed the Jacobian of the
discrete shooting recursion of :mod:`wingopt.solvers.scene_newton` is lower triangular
with bandwidth :data:`KD`, so one Newton step (:meth:`LevelStack.newton_step`) is one
LAPACK forward substitution with four right-hand sides and a 3 x 3 Schur complement
per level.  The vein terms extend it in :mod:`wingopt.solvers.vein_stack`.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dtbtrs as _tbtrs

from wingopt.caches import cached

__all__ = ["LevelStack", "KD"]

KD = 3  # lower bandwidth of the node-by-node ordering (see module docstring)


def _solve3(M: np.ndarray, b: np.ndarray):
    """Batched 3 x 3 solves by Cramer's rule: (x (k, 3), det (k,)) for M (k, 3, 3), b (k, 3)."""
    a, bb, c, d, e, f, g, h, i = M.reshape(-1, 9).T.copy()
    r0, r1, r2 = b.T.copy()
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g  # cofactors of the first row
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
        self.ie = np.stack([3 * e, 3 * e + 1, 3 * e + 2], axis=1)  # (levels, 3)
        ab = np.zeros((KD + 1, 3 * nb))  # LAPACK 'L' band storage: ab[i - j, j] = A[i, j]
        ab[0, 1::3] = 1.0
        ab[0, 2::3] = 1.0
        ab[3, 1::3][:-1] = -notfirst[1:]  # -x_j in the x_{j+1} row
        ab[3, 2::3][:-1] = -notfirst[1:]  # -y_j in the y_{j+1} row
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


class LevelStack:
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
        vals = np.array(
            [
                [float(v) for v in pr[sp.segments + 1 : sp.segments + 6]]
                + [float(pr[0]), float(pr[sp.segments])]
                for sp, pr in zip(specs, params)
            ]
        )
        self.force, p, self.chord, a0, a1, kap0, kapN = vals.T
        self.pressure = np.where(s.with_p, p, 0.0)
        self.k0 = np.where(
            s.clamped_start, 2 * kap0 * s.ns, 0.0
        )  # 2 kappa_0 / h at a clamped start, else 0
        self.kN = np.where(s.clamped_end, 2 * kapN * s.ns, 0.0)
        self.a0, self.a1 = np.where(s.clamped_start, a0, 0.0), np.where(s.clamped_end, a1, 0.0)
        kj = np.concatenate(
            [np.asarray(pr[: sp.segments], dtype=float) for sp, pr in zip(specs, params)]
        )
        kj *= s.nrep
        kj[s.starts] = 1.0  # the theta_0 row is theta_0 - t0
        self.kj = kj
        self.ph = np.repeat(0.5 * self.pressure, s.ns)
        self.p_blk = 2 * self.ph
        ab = s.ab.copy()
        ab[0, 0::3] = kj
        ab[3, 0::3][:-1] = -(kj[1:] * s.notfirst[1:])  # -kappa_j theta_{j-1} / h
        self._ab0 = ab
        self._rhs = np.zeros((3 * s.nb, 4), order="F")
        self._rhs[0::3, 1] = np.where(
            s.notfirst > 0, np.repeat(self.k0, s.ns), 1.0
        )  # -(d theta rows / d t0)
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
        end[:, 1] = self.kN * (self.a1 - th[e]) - (
            m0 - F * yN + mu * xN + 0.5 * p * (xN * xN + yN * yN)
        )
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
        P = np.empty((nb, 3))  # (theta_{j-1}, x_j, y_j) per block, zero at level starts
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
        R = rhs[:, 0].reshape(nb, 3)  # -residuals, written in place
        R[:, 0] = (
            QB[:, 0] - Fb * yp + mub * xp + self.ph * (xp * xp + yp * yp) - self.kj * (th - P[:, 0])
        )
        R[self.starts, 0] = t0 - th[self.starts]
        R[:, 1] = xp + hc - U[:, 1]
        R[:, 2] = yp + hs - U[:, 2]
        rhs[0::3, 2] = xp  # -(d theta rows / d mu)
        np.negative(yp, out=rhs[0::3, 3])  # -(d theta rows / d F)
        ab = self._ab0.copy()
        ab[1, 0::3] = hs  # d x_{j+1} row / d theta_j
        np.negative(hc, out=ab[2, 0::3])  # d y_{j+1} row / d theta_j
        g = (mub + self.p_blk * xp) * nf
        np.negative(g[1:], out=ab[2, 1::3][:-1])  # d theta_j row / d x_j
        ab[1, 2::3][:-1] = ((Fb - self.p_blk * yp) * nf)[1:]  # d theta_j row / d y_j
        sol, info = _tbtrs(ab, rhs, uplo="L")
        if info != 0:
            return None
        u_end = u[self.s.ie]  # (theta_{N-1}, x_N, y_N) per level
        thN, xN, yN, pl = u_end[:, 0], u_end[:, 1], u_end[:, 2], self.pressure
        end = np.empty((self.nl, 3))
        end[:, 0] = yN
        end[:, 1] = self.kN * (self.a1 - thN) - (
            m0 - F * yN + mu * xN + 0.5 * pl * (xN * xN + yN * yN)
        )
        end[:, 2] = np.where(self.displacement, xN - self.chord, F - self.force)
        Eu, Eq = self._Eu, self._Eq
        Eu[:, 1, 1] = -(mu + pl * xN)
        Eu[:, 1, 2] = F - pl * yN
        Eq[:, 1, 1] = -xN
        Eq[:, 1, 2] = yN
        S = sol[self.s.ie]  # (levels, 3, 4): [a | B] at the last block
        M = Eu @ S[:, :, 1:] + Eq
        b = -end - (Eu @ S[:, :, :1])[:, :, 0]
        try:
            dq = np.linalg.solve(M, b[..., None])[..., 0]
        except np.linalg.LinAlgError:  # a singular level: Cramer's rule gives it non-finite updates
            dq = _solve3(M, b)[0]
        rep = np.repeat(dq, self.s.ns3, axis=0)
        du = sol[:, 0] + sol[:, 1] * rep[:, 0] + sol[:, 2] * rep[:, 1] + sol[:, 3] * rep[:, 2]
        return du, dq, M

    def initial(self, thetas, lams=None, forces=None):
        """Starting (u, q) from segment angles; mu (and F) by least squares unless given."""
        th = (
            np.concatenate([np.asarray(t, dtype=float) for t in thetas])
            if len(thetas) > 1
            else np.array(thetas[0], dtype=float)
        )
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
        rhs = (
            self.kj * (th - np.concatenate(([0.0], th[:-1])))
            - np.repeat(m0, self.ns)
            - self.ph * (xp * xp + yp * yp)
        ) * nf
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
        geom = np.maximum(
            np.maximum.reduceat(np.maximum(rr[:, 1], rr[:, 2]), self.starts), np.abs(end[:, 0])
        )
        geom = np.maximum(geom, np.where(self.displacement, np.abs(end[:, 2]), 0.0))
        scale = 1.0 + np.maximum.reduceat(self.kj, self.starts)
        mom = np.maximum(np.maximum.reduceat(rr[:, 0], self.starts), np.abs(end[:, 1])) / scale
        return (geom < max(1e-12, accuracy)) & (mom < max(1e-10, accuracy))
