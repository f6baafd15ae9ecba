"""Checks and stability of a scene solution: the KKT residual, the Hessian of the Lagrangian, its inertia.

For any scene of the midpoint-segment model (bending, clamped or pinned ends, pinching,
pressure, veins), from a :class:`~wingopt.solvers.RawSolution` with its ``spec`` and
``parameters``; the IPOPT model's quantities, computed in closed form.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from wingopt.discretisation.kinematics import ModelSpec
from wingopt.solvers.raw import RawSolution
from wingopt.solvers.stability import (
    negative_count,
    reduce_to_tangent_space,
    tridiagonal_lowrank_inertia,
)

__all__ = ["kkt_residual", "lagrangian_hessian", "stability", "unstable_directions"]


def _unpack(spec: ModelSpec, params: np.ndarray):
    n = spec.segments
    kappa = np.asarray(params[: n + 1], dtype=float)
    force, pressure, chord, a0, a1 = (float(v) for v in params[n + 1 : n + 6])
    return kappa, force, pressure, chord, a0, a1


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
        grad += t * (e @ jac)  # d(t |r_v - b|)/d theta
    return float(np.max(np.abs(grad)))


def _vein_geometry(
    spec: ModelSpec, params: np.ndarray, th: np.ndarray, x: np.ndarray, y: np.ndarray
):
    """Per vein: (d r_v / d theta (2, N), the weights c_i (N,), e = (r_v - b)/|r_v - b|, t, |r_v - b|).

    r_v = r_k + w h u_k depends on theta_i with weight c_i = 1 (i < k), w (i = k), 0 (i > k):
    d r_v / d theta_i = c_i h (-sin theta_i, cos theta_i).
    """
    n = spec.segments
    h = 1.0 / n
    vp = np.asarray(params[n + 6 : n + 6 + 4 * len(spec.veins)], dtype=float).reshape(-1, 4)
    for k, (w, bx, by, t) in zip(spec.veins, vp):
        c = np.zeros(n)
        c[:k] = 1.0
        c[k] = w
        d = np.array([(1 - w) * x[k] + w * x[k + 1] - bx, (1 - w) * y[k] + w * y[k + 1] - by])
        rho = float(np.hypot(*d))
        jac = np.vstack([-c * h * np.sin(th), c * h * np.cos(th)])
        yield jac, c, d / rho, t, rho


def _angle_terms(raw: RawSolution):
    """The p = 0 model's Hessian in the angles (tridiagonal) and the constraint Jacobian of a solution.

    Returns (theta, h, cos theta, sin theta, diagonal (N,), kappa_j / h (N - 1,) -- the
    off-diagonal is its negative -- and J (m, N)).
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
    J = (h * c)[None, :] if spec.control == "load" else np.vstack([h * c, -h * s])
    return th, h, c, s, diag, kin, J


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
    _, _, pressure, _, _, _ = _unpack(spec, raw.parameters)
    th, h, c, s, diag, kin, J = _angle_terms(raw)
    n = th.size
    p = pressure if spec.pressure else 0.0
    if p:
        S = np.outer(s, c) - np.outer(c, s)  # sin(theta_m - theta_n)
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
    R = reduce_to_tangent_space(H, J.copy())
    if not eigenvalue:
        try:
            sla.cholesky(R, lower=True, check_finite=False)
            return 0, float("nan")
        except np.linalg.LinAlgError:
            pass
    ev = sla.eigvalsh(R, check_finite=False)
    return negative_count(ev), float(ev[0] * raw.spec.segments)


def unstable_directions(raw: RawSolution) -> int:
    """The number of unstable directions of a solution (the reduced-Hessian inertia of :func:`stability`).

    O(N) for scenes without pressure, with or without veins (a Sturm count of the
    tridiagonal Hessian in the angles, with the veins as low-rank terms); dense
    (:func:`stability`) with pressure, whose area term couples every pair of segments.

    Parameters
    ----------
    raw : RawSolution
        A solution with its ``spec`` and ``parameters``.

    Returns
    -------
    int
        0 for a stable equilibrium; -1 when the count could not be made (a nearly
        singular Hessian beyond 1500 segments).

    Examples
    --------
    The straight rod under an end force above the first buckling load is unstable:

    >>> import numpy as np
    >>> from wingopt.discretisation import ModelSpec, Parameters
    >>> from wingopt.solvers import RawSolution
    >>> n = 20
    >>> spec = ModelSpec(segments=n)
    >>> params = Parameters.pack(np.full(n + 1, 0.05), 1.0, 0.0, None, None, None)
    >>> rod = RawSolution(theta=np.zeros(n), x=np.linspace(0, 1, n + 1), y=np.zeros(n + 1), force=1.0,
    ...                   reaction=0.0, objective=0.0, status="", success=True, nit=0, wall_time=0.0,
    ...                   parameters=params, spec=spec)
    >>> unstable_directions(rod) == stability(rod)[0] > 0
    True
    """
    if raw.spec is None or raw.parameters is None:
        raise ValueError("raw: stability needs a solution with its spec and parameters")
    if not raw.spec.pressure:
        return _vein_inertia(raw)
    return stability(raw)[0]


def _vein_inertia(raw: RawSolution) -> int:
    """The reduced-Hessian inertia of a scene without pressure (with or without veins) in O(N).

    Its Hessian in the angles is the tridiagonal one of the p = 0 model, plus per vein a
    diagonal and a rank-one term t/|r_v - b| (J_v^T e_perp)(J_v^T e_perp)^T (see
    :func:`lagrangian_hessian`): :func:`~wingopt.solvers.stability.tridiagonal_lowrank_inertia`.
    """
    spec = raw.spec
    th, h, c, s, diag, kin, J = _angle_terms(raw)
    n = th.size
    x = np.concatenate([[0.0], np.cumsum(h * c)])
    y = np.concatenate([[0.0], np.cumsum(h * s)])
    cols, weights = [], []
    for jac, cw, e, t, rho in _vein_geometry(spec, raw.parameters, th, x, y):
        diag -= t * cw * h * (e[0] * c + e[1] * s)
        if t > 0:
            cols.append(-e[1] * jac[0] + e[0] * jac[1])
            weights.append(t / rho)
    A = np.column_stack(cols) if cols else np.zeros((n, 0))
    return tridiagonal_lowrank_inertia(diag, -kin, A, np.array(weights), J)
