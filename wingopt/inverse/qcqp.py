r"""A convex QCQP of the linearised envelope: a linear objective over two ellipsoids and a tube.

The problem, for each of several objective directions c at once (the rows of ``C``)::

    maximise  c' x
    subject to  x' Q_i x + 2 q_i' x <= 1          (i = 0, 1: dense, positive semidefinite)
                |G_k x + d_k|^2 <= h_k             (k = 0 .. n-1: G_k of shape (2, d))

with x = 0 strictly feasible.  It is solved by an infeasible primal-dual interior point with
slacks and Mehrotra's predictor-corrector: each iteration forms the condensed Newton matrix
``sum_i lam_i hess f_i + J' diag(lam / s) J`` (d x d; the tube's part is ``G' B G`` with B
block-diagonal 2 x 2), factors it once (Cholesky) and solves it twice (predictor and
corrector).  All directions advance together as one stack of matrices, and each leaves the
stack when it converges (complementarity below 1e-10, the constraints and the dual residual
satisfied in the scaled problem: the objective to about 1e-6 of its scale).

Examples
--------
The disc |x| <= 2 and a disc of radius 1.2 about (1, 0): the largest x_0 is 2 (the first disc
binds), the largest x_1 is 1.2 at x_0 = 1 (the second binds).

>>> import numpy as np
>>> from wingopt.inverse.qcqp import TubeQCQP
>>> Q = np.zeros((2, 2, 2)); q = np.zeros((2, 2))
>>> Q[0] = np.eye(2) / 4                      # |x|^2 <= 4
>>> Q[1] = np.diag([1e-9, 1e-9])              # (almost) no second ellipsoid
>>> G = np.eye(2)[None]                       # |x - (1, 0)|^2 <= 1.2^2
>>> prob = TubeQCQP(Q, q, G, np.array([[-1.0, 0.0]]), np.array([1.44]))
>>> x, ok, it = prob.solve(np.array([[1.0, 0.0], [0.0, 1.0]]))
>>> ok.tolist(), np.round(x, 4).tolist()
([True, True], [[2.0, 0.0], [1.0, 1.2]])
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dpotrf, dpotrs

__all__ = ["TubeQCQP"]

#: Convergence: complementarity, primal and dual residuals of the scaled problem.
_MU_TOL, _PRIMAL_TOL, _DUAL_TOL = 1e-10, 1e-9, 1e-5


class TubeQCQP:
    """The problem of the module docstring, its data checked and scaled once for many objectives.

    Parameters
    ----------
    Q : array (2, d, d), q : array (2, d)
        The two ellipsoids (right-hand side 1).
    G : array (n, 2, d), dk : array (n, 2), h : array (n,)
        The tube: |G_k x + d_k|^2 <= h_k, with |d_k|^2 < h_k (x = 0 strictly inside).

    Examples
    --------
    A box-like set in the plane: the ellipse x_0^2 + 4 x_1^2 <= 1 and the disc |x|^2 <= 0.5 (as a
    one-node tube); the largest x_1 is 0.5 (the ellipse), the largest x_0 is sqrt(0.5) (the disc).

    >>> import numpy as np
    >>> from wingopt.inverse.qcqp import TubeQCQP
    >>> Q = np.stack([np.diag([1.0, 4.0]), 1e-9 * np.eye(2)]); q = np.zeros((2, 2))
    >>> prob = TubeQCQP(Q, q, np.eye(2)[None], np.zeros((1, 2)), np.array([0.5]))
    >>> x, ok, _ = prob.solve(np.eye(2))
    >>> ok.tolist(), np.round(x, 4).tolist()
    ([True, True], [[0.7071, 0.0], [0.0, 0.5]])
    """

    def __init__(self, Q, q, G, dk, h):
        Q, q = np.asarray(Q, float), np.asarray(q, float)
        G, dk, h = np.asarray(G, float), np.asarray(dk, float), np.asarray(h, float)
        n, _, d = G.shape
        if Q.shape != (2, d, d) or q.shape != (2, d) or dk.shape != (n, 2) or h.shape != (n,):
            raise ValueError(
                f"Q, q, G, dk, h must have shapes (2, d, d), (2, d), (n, 2, d), (n, 2), (n,); "
                f"got {Q.shape}, {q.shape}, {G.shape}, {dk.shape}, {h.shape}"
            )
        tau = h - np.sum(dk**2, axis=1)
        if not np.all(tau > 0):
            raise ValueError(
                "dk must lie strictly inside the tube (|dk|^2 < h): x = 0 must be feasible"
            )
        sc = 1.0 / np.sqrt(tau)  # each tube constraint scaled to f_k(0) = -1
        self.Q, self.q = Q, q
        self.G = G * sc[:, None, None]
        self.Gf = self.G.reshape(2 * n, d)
        self.dk = dk * sc[:, None]
        self.h = h * sc**2
        self.n, self.d = n, d
        self._gnorm2 = np.sum(self.G**2, axis=(1, 2))

    def _state(self, X):
        """Constraint values, ellipsoid gradients and tube gradient vectors at the rows of X."""
        Q, q = self.Q, self.q
        QX = np.stack([X @ Q[0].T, X @ Q[1].T], axis=1)  # (b, 2, d)
        R = (X @ self.Gf.T).reshape(X.shape[0], self.n, 2) + self.dk
        f = np.concatenate(
            [
                np.sum(X[:, None, :] * QX, axis=2) + 2.0 * X @ q.T - 1.0,
                np.sum(R**2, axis=2) - self.h,
            ],
            axis=1,
        )
        return f, 2.0 * (QX + q), 2.0 * R

    def _JT(self, Jq, V, w):
        """J' w for each row: the ellipsoid rows and the tube's G_k' v_k w_k."""
        tube = (V * w[:, 2:, None]).reshape(w.shape[0], 2 * self.n) @ self.Gf
        return np.sum(w[:, :2, None] * Jq, axis=1) + tube

    def _J(self, Jq, V, Y):
        GY = (Y @ self.Gf.T).reshape(Y.shape[0], self.n, 2)
        return np.concatenate([np.sum(Jq * Y[:, None, :], axis=2), np.sum(V * GY, axis=2)], axis=1)

    def _tube_hessian(self, lam, w, V):
        """sum_k G_k' B_k G_k for each row, B_k = 2 lam_k I + w_k v_k v_k' (the tube's part of the
        condensed Newton matrix), as M' M with M_k = B_k^(1/2) G_k over the nodes whose term is
        not negligible (below 1e-13 of the largest: the inactive nodes late in the solve)."""
        nb, d = lam.shape[0], self.d
        vv = np.sum(V**2, axis=2)
        top = 2.0 * lam + w * vv  # B_k's larger eigenvalue (along v_k)
        a = np.sqrt(2.0 * lam)
        with np.errstate(invalid="ignore", divide="ignore"):
            beta = np.where(vv > 0, (np.sqrt(top) - a) / vv, 0.0)
        size = top * self._gnorm2
        H = np.empty((nb, d, d))
        # M and its two terms in buffers made once: fresh arrays of this size each cost a
        # memory mapping of their own (and its page faults), more than the arithmetic
        buf = np.empty((3,) + self.G.shape)
        vG = np.empty((self.n, d))
        for b in range(nb):
            k = np.flatnonzero(size[b] > 1e-13 * size[b].max())
            nk = k.size
            Gk = np.take(self.G, k, axis=0, out=buf[2, :nk])  # (nk, 2, d)
            vk = V[b, k]
            np.einsum("kc,kcd->kd", vk, Gk, out=vG[:nk])
            M, T = buf[0, :nk], buf[1, :nk]
            np.multiply(a[b, k, None, None], Gk, out=M)
            np.multiply((beta[b, k, None] * vk)[:, :, None], vG[:nk, None, :], out=T)
            M += T
            M = M.reshape(-1, d)
            H[b] = M.T @ M
        return H

    def solve(self, C, maxiter: int = 60):
        """Maximise each row of ``C`` (b, d) over the set.

        Returns (X (b, d), converged (b,) bool, iterations (b,) int).  A row that did not
        converge within ``maxiter`` iterations keeps its last iterate (not necessarily feasible).
        """
        C = np.atleast_2d(np.asarray(C, float))
        nb, d = C.shape
        if d != self.d:
            raise ValueError(f"C must have {self.d} columns, got {d}")
        m = 2 + self.n
        Cs = C / np.maximum(np.linalg.norm(C, axis=1, keepdims=True), 1e-300)
        X = np.zeros((nb, d))
        S = np.ones((nb, m))
        Lam = np.ones((nb, m))
        done = np.zeros(nb, bool)
        ok = np.zeros(nb, bool)
        iters = np.zeros(nb, int)
        eye = np.eye(d)
        for it in range(maxiter):
            act = np.flatnonzero(~done)
            if act.size == 0:
                break
            x, s, lam, c = X[act], S[act], Lam[act], Cs[act]
            f, Jq, V = self._state(x)
            rd = -c + self._JT(Jq, V, lam)
            rp = f + s
            mu = np.einsum("bi,bi->b", lam, s) / m
            conv = (
                (mu < _MU_TOL)
                & (np.max(np.abs(rp), axis=1) < _PRIMAL_TOL)
                & (np.max(np.abs(rd), axis=1) < _DUAL_TOL)
            )
            # complementarity gone without the strict residuals: accept small ones, else give up
            stalled = ~conv & (mu < 1e-14)
            accept = conv | (
                stalled & (np.max(np.abs(rd), axis=1) < 1e-3) & (np.max(np.abs(rp), axis=1) < 1e-7)
            )
            conv = conv | stalled
            iters[act] = it
            if conv.any():
                ok[act[accept]] = True
                done[act[conv]] = True
                keep = ~conv
                act, x, s, lam, c = act[keep], x[keep], s[keep], lam[keep], c[keep]
                f, Jq, V, rd, rp, mu = f[keep], Jq[keep], V[keep], rd[keep], rp[keep], mu[keep]
                if act.size == 0:
                    break
            H = self._tube_hessian(lam[:, 2:], lam[:, 2:] / s[:, 2:], V)
            H += (2.0 * lam[:, 0, None, None]) * self.Q[0] + (2.0 * lam[:, 1, None, None]) * self.Q[
                1
            ]
            H += (Jq * (lam[:, :2] / s[:, :2])[:, :, None]).transpose(0, 2, 1) @ Jq
            H = _regularised(H, eye)
            solve = _factored(H)

            def direction(rc):
                rhs = -rd + self._JT(Jq, V, (rc - lam * rp) / s)
                dx = solve(rhs)
                ds = -rp - self._J(Jq, V, dx)
                return dx, ds, (-rc - lam * ds) / s

            dxa, dsa, dla = direction(lam * s)
            ap, ad = _step(s, dsa), _step(lam, dla)
            mu_aff = np.einsum("bi,bi->b", s + ap[:, None] * dsa, lam + ad[:, None] * dla) / m
            sigma = (mu_aff / mu) ** 3
            dx, ds, dl = direction(lam * s - (sigma * mu)[:, None] + dsa * dla)
            ap, ad = _step(s, ds), _step(lam, dl)
            X[act] = x + ap[:, None] * dx
            S[act] = s + ap[:, None] * ds
            Lam[act] = lam + ad[:, None] * dl
        return X, ok, iters


def _step(z, dz):
    """The largest step in (0, 1] keeping each row of z + a dz positive (fraction to the boundary 0.995)."""
    with np.errstate(divide="ignore"):
        r = np.where(dz < 0, -z / dz, np.inf)
    return np.minimum(1.0, 0.995 * r.min(axis=1))


def _factored(H):
    """A solver of the stack of symmetric systems H[b] x_b = r_b: one Cholesky factorisation per
    matrix (of its lower triangle), reused by every right-hand side; LU where Cholesky finds the
    matrix not positive definite."""
    factors = []
    for Hb in H:
        c, info = dpotrf(Hb.T, lower=0, clean=0)  # Hb.T: Fortran order, its upper = Hb's lower
        factors.append((True, c) if info == 0 else (False, Hb))

    def solve(R):
        out = np.empty(R.shape)
        for b, (chol, f) in enumerate(factors):
            if chol:
                out[b] = dpotrs(f, R[b], lower=0)[0]
            else:
                out[b] = np.linalg.solve(f, R[b])
        return out

    return solve


def _regularised(H, eye):
    """Each matrix of the stack plus a diagonal shift of 1e-13 of its largest diagonal entry."""
    reg = 1e-13 * np.max(np.diagonal(H, axis1=1, axis2=2), axis=1)
    return H + reg[:, None, None] * eye
