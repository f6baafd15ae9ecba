r"""Method ``"lsq"``: constrained least squares on the moment balance, and its linear algebra.

``min_k  int (k phi' - N)^2 ds + lam int (k'')^2 ds  s.t. k >= 0``; k is piecewise linear
on ``nodes`` points, the residual is a moment in units of F L, and ``lam`` minimises GCV
of the unconstrained problem.  Solved as a bounded least-squares QP (NNLS, with BVLS as
the fallback).  The tension sweep (:func:`moment_least_squares_sweep`) shares the GCV
factorisations over pressures and warm-starts an active-set method
(:func:`active_set_nnls`).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import scipy.linalg as sla
from scipy.optimize import lsq_linear, nnls

from wingopt.imaging.smoothing import SmoothMargin
from wingopt.inverse.estimate import StiffnessEstimate
from wingopt.inverse.estimators.base import estimate_from_kappa
from wingopt.inverse.moment import moment_balance

__all__ = [
    "MomentLeastSquares",
    "moment_least_squares",
    "moment_least_squares_sweep",
    "active_set_nnls",
    "interp_matrix",
    "second_difference",
    "moment_system",
    "residual_weights",
    "gcv_lambda",
    "LAMBDAS",
]


@dataclass(frozen=True)
class MomentLeastSquares:
    """Constrained least squares on the moment balance, kappa >= 0
    (``regularisation=None``: GCV).  Nodes can reach kappa = 0 (a hinge), whose
    rebuild is a straight rod: the quality check then reports the miss.

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> from wingopt.imaging.smoothing import smooth_margin
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> geom = smooth_margin(np.c_[shape.x, shape.y])
    >>> mid = (geom.s > 0.1) & (geom.s < 0.9)
    >>> from wingopt.inverse import MomentLeastSquares
    >>> est = MomentLeastSquares(nodes=51).estimate(geom, 0.0)
    >>> est.success, est.info["lam_rule"], bool(np.max(np.abs(est.kappa[mid] / k(geom.s[mid]) - 1)) < 0.01)
    (True, 'gcv', True)
    """

    name = "lsq"
    nodes: int = 101
    regularisation: float | None = None

    def estimate(
        self, geom: SmoothMargin, pressure: float, *, max_rebuild_error: float = 0.02
    ) -> StiffnessEstimate:
        """The least squares on ``geom`` at pressure p L / F (see :class:`~.base.Estimator`)."""
        k, info = moment_least_squares(geom, pressure, nodes=self.nodes, lam=self.regularisation)
        return estimate_from_kappa(geom, pressure, self.name, k, info)


def interp_matrix(s, nodes):
    """Piecewise-linear interpolation matrix, shape (len(s), len(nodes))."""
    K = nodes.size
    j = np.clip(np.searchsorted(nodes, s, side="right") - 1, 0, K - 2)
    t = (s - nodes[j]) / (nodes[j + 1] - nodes[j])
    P = np.zeros((s.size, K))
    P[np.arange(s.size), j] = 1 - t
    P[np.arange(s.size), j + 1] = t
    return P


def second_difference(K, hK):
    """Second-difference matrix on K uniform nodes of spacing hK, shape (K - 2, K)."""
    D = np.zeros((K - 2, K))
    i = np.arange(K - 2)
    D[i, i], D[i, i + 1], D[i, i + 2] = 1.0, -2.0, 1.0
    return D / hK**2


def residual_weights(geom):
    """Square roots of the trapezoid weights on ``geom``'s uniform grid, shape (n,): the row
    weights of the moment least squares (:func:`moment_system`), so that a sum of squares
    of weighted rows is the integral over s.

    Examples
    --------
    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> from wingopt.inverse.estimators.lsq import residual_weights
    >>> w = residual_weights(SimpleNamespace(s=np.linspace(0, 1, 5)))
    >>> print(np.round(w ** 2, 4), float(np.sum(w ** 2)))
    [0.125 0.25  0.25  0.25  0.125] 1.0
    """
    s = geom.s
    h = s[1] - s[0]
    w = np.full(s.size, h)
    w[0] = w[-1] = h / 2
    return np.sqrt(w)


def moment_system(geom, pressure, nodes):
    """The moment least squares' linear system on ``geom`` at pressure p L / F: (A, b, D, tn, P).

    ``|A k - b|^2`` is int (k phi' - N)^2 ds for the kappa nodes k (``nodes`` uniform nodes
    ``tn`` on [0, 1], piecewise linear: ``P`` the (n, nodes) interpolation matrix), and
    ``|D k|^2`` is int (k'')^2 ds.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.inverse.estimators.lsq import moment_system
    >>> from wingopt.imaging.smoothing import smooth_margin
    >>> t = np.linspace(np.pi, 0, 300)
    >>> A, b, D, tn, P = moment_system(smooth_margin(np.c_[np.cos(t), np.sin(t)]), 0.0, 11)
    >>> A.shape[1], D.shape, tn.size, P.shape[1]
    (11, (9, 11), 11, 11)
    """
    N, _ = moment_balance(geom, pressure)
    sw = residual_weights(geom)
    tn = np.linspace(0.0, 1.0, int(nodes))
    P = interp_matrix(geom.s, tn)
    A = sw[:, None] * (geom.dphi[:, None] * P)
    b = sw * N
    hK = tn[1] - tn[0]
    D = second_difference(tn.size, hK) * np.sqrt(hK)
    return A, b, D, tn, P


#: Candidate regularisation weights of the moment least squares (GCV picks one).
LAMBDAS = np.geomspace(1e-14, 1e-2, 37)


def _gcv_scores(A, B, D, lams):
    """GCV scores ``n RSS / (n - tr H)^2`` of the unconstrained problem, shape (len(lams), K),
    for every right-hand side (column) of ``B`` (n, K): the hat matrix does not depend on the
    right-hand side, so one factorisation serves all columns and all lambdas.

    With A^T A = R^T R and R^-T D^T D R^-1 = U diag(sigma) U^T, Q = A R^-1 U has orthonormal
    columns, and for z = Q^T b: RSS = |b|^2 - |z|^2 + sum (lam sigma / (1 + lam sigma))^2 z^2,
    tr H = sum 1 / (1 + lam sigma): O(n K) per lambda.  When A^T A is too ill-conditioned for
    that, each lambda is solved directly.
    """
    AtA, DtD = A.T @ A, D.T @ D
    n = A.shape[0]
    B = np.asarray(B, dtype=float).reshape(n, -1)
    lams = np.asarray(lams, dtype=float)
    try:
        R = sla.cholesky(AtA, lower=False, check_finite=False)
        d = np.abs(np.diag(R))
        if not d.min() > 1e-6 * d.max():
            raise np.linalg.LinAlgError("ill-conditioned")
        Ri = sla.solve_triangular(R, np.eye(R.shape[0]), check_finite=False)
        sig, U = np.linalg.eigh(Ri.T @ DtD @ Ri)
        sig = np.clip(sig, 0.0, None)
        Z = (A @ (Ri @ U)).T @ B
        base = np.maximum(np.einsum("ij,ij->j", B, B) - np.einsum("ij,ij->j", Z, Z), 0.0)
        ls = lams[:, None] * sig[None, :]
        g = (ls / (1.0 + ls)) ** 2  # (L, m)
        rss = base[None, :] + g @ (Z * Z)
        tr = np.sum(1.0 / (1.0 + ls), axis=1)
        return n * rss / np.maximum(n - tr, 1e-12)[:, None] ** 2
    except np.linalg.LinAlgError:
        pass
    scores = np.full((len(lams), B.shape[1]), np.inf)
    for i, lam in enumerate(lams):
        M = AtA + lam * DtD
        try:
            Minv_At = np.linalg.solve(M, A.T)
        except np.linalg.LinAlgError:
            continue
        kap = Minv_At @ B
        tr = np.einsum("ij,ji->", A, Minv_At)
        r = A @ kap - B
        scores[i] = n * np.einsum("ij,ij->j", r, r) / max(n - tr, 1e-12) ** 2
    return scores


def gcv_lambda(A, b, D, lams):
    """The weight of ``lams`` with the least GCV score of min |A k - b|^2 + lam |D k|^2, and the scores.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.inverse.estimators.lsq import LAMBDAS, gcv_lambda, second_difference
    >>> s = np.linspace(0, 1, 200)
    >>> A, D = np.eye(200), second_difference(200, s[1] - s[0]) * np.sqrt(s[1] - s[0])
    >>> b = np.sin(3 * s) + 0.01 * np.random.default_rng(0).standard_normal(200)
    >>> lam, scores = gcv_lambda(A, b, D, LAMBDAS)
    >>> bool(LAMBDAS[0] < lam < LAMBDAS[-1]), scores.shape
    (True, (37,))
    """
    scores = _gcv_scores(A, b, D, lams)[:, 0]
    return float(lams[int(np.argmin(scores))]), scores


def _lsq_solve(A, b, D, lam, nonnegative=True):
    """min |A k - b|^2 + lam |D k|^2 (s.t. k >= 0) on the stacked system: an object with ``x``, ``status``.

    k >= 0: Lawson-Hanson NNLS (``scipy.optimize.nnls``; the same minimiser as BVLS to
    round-off, 4-100x faster here), with BVLS as the fallback if NNLS hits its iteration
    limit; unbounded: plain least squares.
    """
    Aa = np.vstack([A, np.sqrt(lam) * D])
    ba = np.r_[b, np.zeros(D.shape[0])]
    if not nonnegative:
        return SimpleNamespace(x=np.linalg.lstsq(Aa, ba, rcond=None)[0], status=1)
    try:
        return SimpleNamespace(x=nnls(Aa, ba, maxiter=50 * Aa.shape[1])[0], status=1)
    except RuntimeError:
        return lsq_linear(Aa, ba, bounds=(0.0, np.inf), method="bvls", lsmr_tol="auto")


def moment_least_squares(
    geom: SmoothMargin,
    pressure: float,
    nodes: int = 101,
    lam: float | None = None,
    nonnegative: bool = True,
):
    """kappa on ``geom.s`` (shape (n,)) by the moment least squares, and its details
    (``lam``, ``lam_rule``, ``nodes``, ``kappa_nodes``, ``active``, ``status``, ``gcv_scores``).

    ``lam=None``: the GCV choice among 37 weights in [1e-14, 1e-2]; ``nonnegative=False``: no
    kappa >= 0 bound.
    """
    A, b, D, tn, P = moment_system(geom, pressure, nodes)
    lams = LAMBDAS
    if lam is None:
        lam, scores = gcv_lambda(A, b, D, lams)
        rule = "gcv"
    else:
        lam, scores, rule = float(lam), None, "user"
    res = _lsq_solve(A, b, D, lam, nonnegative)
    kn = res.x
    k = P @ kn
    return k, {
        "lam": lam,
        "lam_rule": rule,
        "nodes": tn,
        "kappa_nodes": kn,
        "active": int(np.sum(kn <= 1e-14)) if nonnegative else 0,
        "status": int(res.status),
        "gcv_scores": scores,
    }


def active_set_nnls(H, c, free, max_iterations: int = 25, tol: float = 1e-10):
    """min 1/2 x^T H x - c^T x subject to x >= 0, by the primal-dual active-set method from
    the guess ``free`` (bool: the variables expected to be positive), or None.

    Each iteration solves the free block (Cholesky) and moves to the free set
    {x_i > 0 on the free set} | {mu_i < 0 on the bound set}, mu = H x - c; it stops when the
    set repeats.  The answer is returned only when it satisfies the KKT conditions
    (x >= 0, mu >= 0, x_i mu_i = 0, to ``tol`` relative): then it is *the* minimiser (H is
    positive definite), the one NNLS finds; otherwise None, and the caller uses NNLS.  From
    a neighbouring problem's set (the next pressure of a sweep) it takes one or two solves.
    """
    n = c.size
    scale = max(float(np.max(np.abs(c))), 1e-300)
    free = np.asarray(free, bool).copy()
    for _ in range(max_iterations):
        x = np.zeros(n)
        if free.any():
            try:
                x[free] = sla.cho_solve(
                    sla.cho_factor(H[np.ix_(free, free)], check_finite=False),
                    c[free],
                    check_finite=False,
                )
            except np.linalg.LinAlgError:
                return None
        mu = H @ x - c
        new = (free & (x > 0)) | (~free & (mu < 0))
        if np.array_equal(new, free):
            ok = (
                x.min() >= -tol * scale
                and mu[~free].min(initial=0.0) >= -tol * scale
                and np.max(np.abs(mu[free]), initial=0.0) <= 1e-8 * scale
            )
            return np.maximum(x, 0.0) if ok else None
        free = new
    return None


def moment_least_squares_sweep(geom: SmoothMargin, pressures, nodes: int = 101) -> np.ndarray:
    """``moment_least_squares(geom, p, nodes, lam=None)[0]`` for every p of ``pressures``, shape (len, n).

    The matrix of the moment balance does not depend on p (only N does, affinely), so the
    GCV factorisations are shared by the whole sweep: each p still gets its own GCV lambda.
    The kappa >= 0 problems are solved on the normal equations by the active-set method,
    warm from the previous pressure's active set (:func:`active_set_nnls`, KKT-checked),
    with NNLS (:func:`_lsq_solve`) wherever that does not certify its answer.
    """
    A, _, D, tn, P = moment_system(geom, 0.0, nodes)
    sw = residual_weights(geom)
    pressures = np.asarray(pressures, dtype=float)
    B = np.column_stack([sw * moment_balance(geom, float(p))[0] for p in pressures])
    scores = _gcv_scores(A, B, D, LAMBDAS)
    lam = LAMBDAS[np.argmin(scores, axis=0)]
    AtA, DtD, AtB = A.T @ A, D.T @ D, A.T @ B
    free = np.ones(A.shape[1], bool)
    out = []
    for j in range(pressures.size):
        x = active_set_nnls(AtA + float(lam[j]) * DtD, AtB[:, j], free)
        if x is None:
            x = _lsq_solve(A, B[:, j], D, float(lam[j])).x
        free = x > 0
        out.append(P @ x)
    return np.array(out)
