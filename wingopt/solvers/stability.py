"""Stability: inertia of the Hessian of the Lagrangian on the constraint tangent space."""

from __future__ import annotations

import logging
import math
import operator

import casadi as ca
import numpy as np
import scipy.linalg as sla
import scipy.sparse
from scipy.linalg.lapack import dpttrf as _pttrf

from ..discretisation.kinematics import ModelSpec

__all__ = [
    "reduced_inertia",
    "tridiagonal_inertia",
    "row_inertia",
    "tridiagonal_lowrank_inertia",
    "ldlt_pivots",
    "reduce_to_tangent_space",
    "negative_count",
    "classify_kkt",
    "symmetric_sparse",
    "upper_csc",
]

log = logging.getLogger(__name__)


def classify_kkt(spec: ModelSpec, n_lifting: int, H, J, theta: np.ndarray) -> tuple[int, float]:
    """Reduced-Hessian inertia from the sparse Lagrangian Hessian ``H`` and Jacobian ``J`` of one level."""
    n = spec.segments
    h = 1.0 / n
    if spec.formulation == "lifted":
        H_theta = _eliminate_lifting(H.tocsr(), theta, h)
        J_full = J.tocsr()[n_lifting:].toarray()
        a, b = -h * np.sin(theta), h * np.cos(theta)
        J_theta = (
            J_full[:, :n]
            + _rev_cumsum(J_full[:, n : 2 * n], axis=1) * a
            + _rev_cumsum(J_full[:, 2 * n :], axis=1) * b
        )
        return reduced_inertia(H_theta, J_theta, h)
    return reduced_inertia(H, J.toarray(), h)


def _rev_cumsum(M: np.ndarray, axis: int) -> np.ndarray:
    """Suffix sums along ``axis``: out[i] = sum_{k >= i} M[k]."""
    return np.flip(np.cumsum(np.flip(M, axis=axis), axis=axis), axis=axis)


def _eliminate_lifting(H, theta: np.ndarray, h: float) -> np.ndarray:
    """Hessian in the angles, Z^T H Z, for the lifted unknowns w = (theta, x_1..x_N, y_1..y_N).

    The node coordinates depend on the angles through x_{k+1} = x_k + h cos theta_k, so
    dw/dtheta = Z = [I; T diag(a); T diag(b)] with T lower-triangular ones,
    a = -h sin theta, b = h cos theta.  Products with T are suffix sums, so the
    elimination costs O(N^2) rather than the O(N^3) of dense matrix products.

    Parameters
    ----------
    H : scipy sparse matrix, shape (3N, 3N)
    theta : ndarray, shape (N,)

    Returns
    -------
    ndarray, shape (N, N)
    """
    n = theta.size
    a, b = -h * np.sin(theta), h * np.cos(theta)
    blocks = [slice(0, n), slice(n, 2 * n), slice(2 * n, 3 * n)]
    scale = [None, a, b]

    def right(M, j):  # M @ Z_j
        if j == 0:
            return M
        return _rev_cumsum(M, axis=1) * scale[j][None, :]

    out = np.zeros((n, n))
    for i, bi in enumerate(blocks):
        for j, bj in enumerate(blocks):
            block = H[bi, bj]
            if block.nnz == 0:
                continue
            M = right(block.toarray(), j)  # H_ij Z_j
            out += M if i == 0 else scale[i][:, None] * _rev_cumsum(M, axis=0)
    return 0.5 * (out + out.T)


def upper_csc(H_upper):
    """scipy CSC matrix from a CasADi DM (any sparse DM), read straight from its sparsity pattern."""
    H_upper = ca.DM(H_upper)
    sp = H_upper.sparsity()
    colind, row = sp.get_ccs()
    return scipy.sparse.csc_matrix(
        (np.asarray(H_upper.nonzeros(), dtype=float), row, colind), shape=(sp.size1(), sp.size2())
    )


def symmetric_sparse(H_upper):
    """The full symmetric matrix from its upper triangle (scipy sparse)."""
    U = upper_csc(H_upper)
    return (U + scipy.sparse.triu(U, k=1).T).tocsc()


def _tridiagonal_parts(H):
    H = H.tocsr() if hasattr(H, "tocsr") else None
    if H is None:
        return None
    coo = H.tocoo()
    if coo.nnz and np.max(np.abs(coo.row - coo.col)) > 1:
        return None
    return H.diagonal(0).copy(), H.diagonal(1).copy()


def reduce_to_tangent_space(H: np.ndarray, J: np.ndarray) -> np.ndarray:
    """Q^T H Q restricted to the null space of J, with Q the Householder QR factor of J^T.

    Applies the m reflectors from both sides in O(m n^2).  ``H`` is overwritten (pass a
    copy to keep it); ``J`` is not.

    Parameters
    ----------
    H : ndarray, shape (n, n)
        A symmetric matrix (the Hessian of the Lagrangian).
    J : ndarray, shape (m, n)
        The constraint Jacobian (full row rank).

    Returns
    -------
    ndarray, shape (n - m, n - m)
        The symmetric reduced matrix; its inertia is that of ``H`` on the tangent space
        ``J v = 0``.

    Examples
    --------
    On the plane x + y + z = 0 the quadratic form diag(1, 2, -3) is indefinite:

    >>> import numpy as np
    >>> R = reduce_to_tangent_space(np.diag([1.0, 2.0, -3.0]), np.ones((1, 3)))
    >>> R.shape, negative_count(np.linalg.eigvalsh(R))
    ((2, 2), 1)
    """
    A = J.T.copy()
    n, m = A.shape
    for k in range(m):
        x = A[k:, k]
        v = x.copy()
        v[0] += (np.sign(x[0]) or 1.0) * np.linalg.norm(x)
        nv = np.linalg.norm(v)
        if nv == 0:
            continue
        v /= nv
        A[k:, k:] -= 2.0 * np.outer(v, v @ A[k:, k:])
        Hv = H[:, k:] @ v
        H[:, k:] -= 2.0 * np.outer(Hv, v)
        vH = v @ H[k:, :]
        H[k:, :] -= 2.0 * np.outer(v, vH)
    R = H[m:, m:]
    return 0.5 * (R + R.T)


def negative_count(ev: np.ndarray) -> int:
    """The number of eigenvalues ``ev`` below -1e-11 times the largest magnitude (at least 1).

    The unstable directions of a reduced Hessian with these eigenvalues: round-off
    around a zero eigenvalue does not count.

    Examples
    --------
    >>> negative_count(np.array([-2.0, -1e-14, 0.5, 3.0]))
    1
    """
    return int(np.sum(ev < -1e-11 * max(1.0, float(np.max(np.abs(ev))))))


def _dense_count(H: np.ndarray, J: np.ndarray) -> int:
    """Unstable directions of H on the null space of J, from all eigenvalues of the reduced matrix."""
    return negative_count(sla.eigvalsh(reduce_to_tangent_space(H, J.copy()), check_finite=False))


def _sturm(a: np.ndarray, b: np.ndarray, scale: float) -> tuple[int, bool]:
    """Negative eigenvalues of the symmetric tridiagonal (a, b), and whether one is within 1e-11 scale of 0.

    The LDL^T (Sturm) pivots up to 4000 unknowns, LAPACK's bisection beyond.
    """
    if (
        a.size <= 4000
    ):  # the Sturm / LDL^T pivots (LAPACK's dpttrf, restarted at each negative pivot)
        pivots = ldlt_pivots(a, b)
        return int(np.count_nonzero(pivots < 0)), bool(np.abs(pivots).min() < 1e-11 * scale)
    neg = sla.eigvalsh_tridiagonal(
        a, b, select="v", select_range=(-np.inf, 0.0), check_finite=False
    )
    return int(np.sum(neg < 0)), bool(neg.size and np.max(np.abs(neg)) < 1e-11 * scale)


def reduced_inertia(H, J: np.ndarray, h: float = 1.0, dense_limit: int = 1500) -> tuple[int, float]:
    """Inertia of ``H`` restricted to the null space of ``J``.

    Parameters
    ----------
    H : ndarray (n, n) or scipy sparse matrix
        Hessian of the Lagrangian in the segment angles.
    J : ndarray (m, n)
        Jacobian of the remaining constraints (full row rank).
    h : float
        Segment length; the smallest eigenvalue is reported divided by ``h`` so
        it approximates the continuum eigenvalue.

    Returns
    -------
    n_negative : int
        Number of negative eigenvalues of the reduced Hessian (0: a strict local
        minimum, i.e. stable).
    min_eigenvalue : float
        Smallest reduced eigenvalue / h, or NaN when only the inertia was counted.

    Notes
    -----
    Small problems use an orthonormal null-space basis and a dense eigensolve.
    Tridiagonal Hessians (the p = 0 angle formulation) of any size use the
    Haynsworth inertia formula In(KKT) = In(H) + In(-J H^-1 J^T) with a Sturm
    count of H, which is O(n).
    """
    n = J.shape[1]
    tri = _tridiagonal_parts(H) if not isinstance(H, np.ndarray) else None
    if tri is None:
        Hd = H if isinstance(H, np.ndarray) else H.toarray()
        if n > dense_limit and tri is None:
            log.warning("stability: dense reduced Hessian of size %d skipped", n)
            return -1, float("nan")
        R = reduce_to_tangent_space(np.array(Hd, dtype=float), np.array(J, dtype=float))
        try:  # positive definite (the common, stable case): Cholesky is enough for the count
            sla.cholesky(R, lower=True, check_finite=False)
            ev0 = (
                sla.eigvalsh(R, subset_by_index=[0, 0], check_finite=False)[0]
                if n <= 400
                else float("nan")
            )
            return 0, float(ev0 / h)
        except np.linalg.LinAlgError:
            pass
        ev = sla.eigvalsh(R, check_finite=False)
        return negative_count(ev), float(ev[0] / h)
    return tridiagonal_inertia(*tri, J), float("nan")


def ldlt_pivots(diagonal: np.ndarray, off_diagonal: np.ndarray) -> np.ndarray:
    """The pivots d of the unpivoted LDL^T factorisation of a symmetric tridiagonal matrix.

    d_0 = a_0, d_i = a_i - b_{i-1}^2 / d_{i-1}: their signs are the Sturm count (Sylvester's
    law of inertia), so the number of negative pivots is the number of negative eigenvalues.
    LAPACK's ``dpttrf`` runs the recurrence in compiled code and stops at the first pivot
    that is not positive; it is restarted behind that pivot, so the cost is one call per
    negative pivot (plus one).  An exact zero pivot is replaced by 1e-300 to continue (the
    caller treats such a matrix as nearly singular).

    Parameters
    ----------
    diagonal : ndarray, shape (n,)
    off_diagonal : ndarray, shape (n-1,)

    Returns
    -------
    ndarray, shape (n,)
    """
    a = np.array(diagonal, dtype=float)
    b = np.asarray(off_diagonal, dtype=float)
    n = a.size
    out = np.empty(n)
    start = 0
    while start < n:
        if start == n - 1:  # one pivot left (dpttrf's wrapper needs n >= 2)
            out[start] = a[start]
            break
        d, _, info = _pttrf(a[start:], b[start:])
        if info == 0:
            out[start:] = d
            break
        k = start + info - 1  # d[k] is the first pivot that is not positive
        out[start : k + 1] = d[:info]
        if k + 1 < n:
            dk = out[k] if out[k] != 0.0 else 1e-300
            a[k + 1] -= b[k] * b[k] / dk
        start = k + 1
    return out


#: up to this many unknowns a count with one constraint runs in plain floats (no first numpy and
#: LAPACK calls): the same recurrences as dpttrf and dgtsv, so the same count
SCALAR_INERTIA = 128


def _scalar_ldlt_pivots(a: list, b: list) -> list:
    """:func:`ldlt_pivots` in plain floats: dpttrf's recurrence d_i = a_i - (b/d_{i-1}) b, restarted
    behind each pivot that is not positive as :func:`ldlt_pivots` restarts it."""
    n = len(a)
    d = a[0]
    out = [d]
    if d > 0.0:  # no pivot that is not positive (the common case): the plain recurrence
        app = out.append
        for ai, e in zip(a[1:], b):
            d = ai - (e / d) * e
            app(d)
            if not d > 0.0:
                break
        else:
            return out
    a = list(a)
    out = [0.0] * n
    start = 0
    while start < n:
        if start == n - 1:
            out[start] = a[start]
            break
        d, i = a[start], start
        while True:
            out[i] = d
            if d <= 0.0 or i == n - 1:
                break
            e = b[i]
            d = a[i + 1] - (e / d) * e
            i += 1
        if not out[i] <= 0.0:
            break
        k = i  # the first pivot that is not positive
        if k + 1 < n:
            dk = out[k] if out[k] != 0.0 else 1e-300
            a[k + 1] -= b[k] * b[k] / dk
        start = k + 1
    return out


def _scalar_gtsv(dl: list, d: list, du: list, rhs: list):
    """LAPACK's dgtsv (one right-hand side, partial pivoting) in plain floats: (solution, info)."""
    n = len(d)
    dl, d, du, x = list(dl), list(d), list(du), list(rhs)
    for i in range(n - 1):
        di, dli = d[i], dl[i]
        if abs(di) >= abs(dli):
            if di == 0.0:
                return x, i + 1
            fact = dli / di
            d[i + 1] -= fact * du[i]
            x[i + 1] -= fact * x[i]
            if i < n - 2:
                dl[i] = 0.0
        else:
            fact = d[i] / dl[i]
            d[i] = dl[i]
            temp = d[i + 1]
            d[i + 1] = du[i] - fact * temp
            if i < n - 2:
                dl[i] = du[i + 1]
                du[i + 1] = -fact * dl[i]
            du[i] = temp
            temp = x[i]
            x[i] = x[i + 1]
            x[i + 1] = temp - fact * x[i + 1]
    if d[n - 1] == 0.0:
        return x, n
    x[n - 1] = x[n - 1] / d[n - 1]
    if n > 1:
        x[n - 2] = (x[n - 2] - du[n - 2] * x[n - 1]) / d[n - 2]
    for i in range(n - 3, -1, -1):
        x[i] = (x[i] - du[i] * x[i + 1] - dl[i] * x[i + 2]) / d[i]
    return x, 0


def _scalar_solve(a: list, b: list, rhs: list, pivots: list):
    """H^-1 rhs as dgtsv computes it (:func:`_scalar_gtsv`), H = (a, b) with these LDL^T pivots.

    When every pivot is positive and dgtsv would interchange no rows (|pivot_i| >= |b_i|), its
    eliminated diagonal is the pivots (the same recurrence), so only the right-hand side is
    eliminated and substituted back, with dgtsv's operations."""
    n = len(a)
    if not (
        n > 1 and all(p > 0.0 for p in pivots) and all(abs(p) >= abs(e) for p, e in zip(pivots, b))
    ):
        return _scalar_gtsv(b, a, b, rhs)
    d, x = pivots, list(rhs)
    for i in range(n - 1):
        x[i + 1] -= (b[i] / d[i]) * x[i]
    x[n - 1] = x[n - 1] / d[n - 1]
    x[n - 2] = (x[n - 2] - b[n - 2] * x[n - 1]) / d[n - 2]
    for i in range(n - 3, -1, -1):
        x[i] = (x[i] - b[i] * x[i + 1] - 0.0 * x[i + 2]) / d[i]
    return x, 0


def _scalar_inertia(a: list, b: list, j: list):
    """:func:`tridiagonal_inertia` for one constraint in plain floats, or None where it would count
    densely (H nearly singular).

    One pass: the LDL^T pivots d_i of H (:func:`_scalar_ldlt_pivots`' recurrence, to the last bit)
    and, with the same factors, the forward substitution z = L^-1 J^T, so that
    J H^-1 J^T = sum z_i^2 / d_i (the last pivot of the KKT matrix factored with its constraint
    last) without a solve of H x = J^T.  The count n_neg(H) + [J H^-1 J^T > 0] - 1 is then
    :func:`_scalar_solve_inertia`'s.  Where that sum cancels (its terms far larger than it, so
    that round-off could decide its sign) or is large against J J^T / |H| (H nearly singular), the
    count is left to :func:`_scalar_solve_inertia` (the solve of H x = J^T and its thresholds).
    """
    if len(a) < 2:
        return _scalar_solve_inertia(a, b, j)
    d = a[0]
    z = j[0]
    if d == 0.0:
        return None
    t = z * z / d
    jj = z * z
    if d > 0.0:  # the terms z_i^2 / d_i of positive and of negative pivots, and the smallest |d_i|
        pos, neg_sum, neg, dmin = t, 0.0, 0, d
    else:
        pos, neg_sum, neg, dmin = 0.0, t, 1, -d
    for ai, e, ji in zip(a[1:], b, j[1:]):
        f = e / d
        if d > 0.0:
            d = ai - f * e
        else:  # behind a pivot that is not positive, as _scalar_ldlt_pivots restarts
            d = ai - e * e / d
        z = ji - f * z
        jj += ji * ji
        if d > 0.0:
            pos += z * z / d
            if d < dmin:
                dmin = d
        elif d < 0.0:
            neg_sum += z * z / d
            neg += 1
            if -d < dmin:
                dmin = -d
        else:
            return None
    scale = max(map(abs, a)) + max(map(abs, b))
    if dmin < 1e-11 * scale:
        return None
    s, size = pos + neg_sum, pos - neg_sum
    if not (abs(s) > 1e-6 * size and size * scale < 1e10 * jj):
        return _scalar_solve_inertia(a, b, j)
    return neg + int(s > 0.0) - 1


def _scalar_solve_inertia(a: list, b: list, j: list):
    """:func:`tridiagonal_inertia` for one constraint in plain floats, or None where it would count
    densely (H nearly singular): the same pivots, solve and thresholds."""
    scale = max(map(abs, a)) + (max(map(abs, b)) if b else 0.0)
    pivots = _scalar_ldlt_pivots(a, b)
    if min(map(abs, pivots)) < 1e-11 * scale:
        return None
    n_neg = sum(1 for p in pivots if p < 0)
    x, info = _scalar_solve(a, b, j, pivots)
    if info != 0 or not (max(map(abs, x)) * scale < 1e12 * max(map(abs, j))):
        return None
    s = math.fsum(map(operator.mul, j, x))
    return n_neg + int(s > 0) - 1


def row_inertia(diagonal: np.ndarray, off_diagonal: np.ndarray, row: np.ndarray) -> int:
    """:func:`tridiagonal_inertia` for one constraint ``row`` (n,) and float arrays: the same count.

    Examples
    --------
    >>> import numpy as np
    >>> row_inertia(np.full(4, 2.0), np.full(3, -1.0), np.ones(4))
    0
    """
    if 2 <= diagonal.size <= SCALAR_INERTIA:
        got = _scalar_inertia(diagonal.tolist(), off_diagonal.tolist(), row.tolist())
        if got is not None:
            return got
    return tridiagonal_inertia(diagonal, off_diagonal, row[None, :])


def tridiagonal_inertia(diagonal: np.ndarray, off_diagonal: np.ndarray, J: np.ndarray) -> int:
    """Negative eigenvalues of a symmetric tridiagonal H restricted to the null space of J.

    Haynsworth: In(KKT) = In(H) + In(-J H^-1 J^T), so the count is
    n_neg(H) + n_pos(J H^-1 J^T) - m, with n_neg(H) from the LDL^T (Sturm)
    pivots (LAPACK's bisection above 4000 unknowns) and one tridiagonal solve:
    O(n).  When H itself is nearly singular that formula is unreliable, and the
    reduced Hessian is counted densely instead (up to 1500 unknowns; beyond,
    -1 is returned: not assessed).

    Parameters
    ----------
    diagonal : ndarray, shape (n,)
    off_diagonal : ndarray, shape (n-1,)
    J : ndarray, shape (m, n)
        Constraint Jacobian (full row rank).

    Returns
    -------
    int
        Number of unstable directions, or -1.
    """
    a = np.asarray(diagonal, dtype=float)
    b = np.asarray(off_diagonal, dtype=float)
    J = np.atleast_2d(np.asarray(J, dtype=float))
    m = J.shape[0]
    if m == 1 and 2 <= a.size <= SCALAR_INERTIA:
        got = _scalar_inertia(a.tolist(), b.tolist(), J[0].tolist())
        if got is not None:
            return got
    scale = float(np.abs(a).max()) + (float(np.abs(b).max()) if b.size else 0.0)
    n_neg_h, near_singular = _sturm(a, b, scale)
    if not near_singular:
        _, _, _, X, info = sla.lapack.dgtsv(b, a, b, J.T)  # H^-1 J^T (partial pivoting)
        # |H^-1 J^T| far beyond |J| / |H| means an eigenvalue of H near 0 (a tiny pivot need not show it)
        near_singular = info != 0 or not (np.max(np.abs(X)) * scale < 1e12 * np.max(np.abs(J)))
    if near_singular:
        # H itself is (nearly) singular, so Haynsworth's H^-1 is unreliable although the reduced
        # Hessian may be fine: count on the reduced Hessian directly (dense), or report "unknown"
        if a.size > 1500:
            log.warning("stability: singular tridiagonal Hessian of size %d; not assessed", a.size)
            return -1
        return _dense_count(np.diag(a) + np.diag(b, 1) + np.diag(b, -1), J)
    S = J @ X
    n_pos_s = int(S[0, 0] > 0) if m == 1 else int(np.sum(np.linalg.eigvalsh(0.5 * (S + S.T)) > 0))
    return int(n_neg_h) + n_pos_s - m


def tridiagonal_lowrank_inertia(
    diagonal: np.ndarray,
    off_diagonal: np.ndarray,
    A: np.ndarray,
    weights: np.ndarray,
    J: np.ndarray,
) -> int:
    """Negative eigenvalues of H = T + A diag(weights) A^T on the null space of J, T symmetric tridiagonal.

    The veins' share of the Hessian in the angles is of rank one per vein (its cable's
    transverse stiffness), so with weights s > 0 the bordered matrix
    K = [[T, A, J^T], [A^T, -diag(1/s), 0], [J, 0, 0]] has In(K) = In(Z^T H Z) + (m, m + r, 0)
    (r columns of A, m rows of J), and Haynsworth with T gives In(K) = In(T) + In(E - B^T T^-1 B),
    B = [A, J^T], E = diag(-1/s, 0): O(n (r + m)^2).  When T is nearly singular the reduced
    Hessian is counted densely instead (up to 1500 unknowns; beyond, -1: not assessed).

    Parameters
    ----------
    diagonal : ndarray, shape (n,)
    off_diagonal : ndarray, shape (n-1,)
    A : ndarray, shape (n, r)
    weights : ndarray, shape (r,)
        Positive.
    J : ndarray, shape (m, n)
        Constraint Jacobian (full row rank).

    Returns
    -------
    int
        Number of unstable directions, or -1.
    """
    a = np.asarray(diagonal, dtype=float)
    b = np.asarray(off_diagonal, dtype=float)
    A = np.asarray(A, dtype=float).reshape(a.size, -1)
    w = np.asarray(weights, dtype=float).reshape(-1)
    J = np.atleast_2d(np.asarray(J, dtype=float))
    if w.size == 0:
        return tridiagonal_inertia(a, b, J)
    if np.any(w <= 0):
        raise ValueError("weights must be > 0")
    m, r = J.shape[0], w.size
    scale = float(np.abs(a).max()) + (float(np.abs(b).max()) if b.size else 0.0)
    B = np.hstack([A, J.T])
    n_neg_t, near_singular = _sturm(a, b, scale)
    if not near_singular:
        _, _, _, X, info = sla.lapack.dgtsv(b, a, b, B)  # T^-1 B (partial pivoting)
        near_singular = info != 0 or not (
            np.max(np.abs(X)) * scale < 1e12 * max(np.max(np.abs(B)), 1e-300)
        )
    if near_singular:
        if a.size > 1500:
            log.warning("stability: singular tridiagonal Hessian of size %d; not assessed", a.size)
            return -1
        return _dense_count(np.diag(a) + np.diag(b, 1) + np.diag(b, -1) + (A * w) @ A.T, J)
    E = np.zeros((r + m, r + m))
    E[np.arange(r), np.arange(r)] = -1.0 / w
    S = E - B.T @ X
    n_neg_s = int(np.sum(np.linalg.eigvalsh(0.5 * (S + S.T)) < 0))
    return n_neg_t + n_neg_s - m - r
