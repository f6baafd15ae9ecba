"""Solver layer: build the NLP once per model, solve it many times.

A built :class:`MarginNLP` holds the CasADi ``nlpsol`` (IPOPT) for one
:class:`~wingopt.model.ModelSpec`; the stiffness samples, F, p, d and clamp
angles are NLP *parameters*, so sweeps pay only the solve.  Built solvers are
cached by spec (:func:`get_nlp`).

The stability of a solution is the inertia of the Hessian of the Lagrangian
restricted to the tangent space of the constraints (:func:`reduced_inertia`).
"""
from __future__ import annotations

import functools
import logging
import time
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np
import scipy.linalg as sla
import scipy.sparse

from .model import Kinematics, ModelSpec, Parameters, model_terms

__all__ = ["SolverOptions", "MarginNLP", "BundleNLP", "get_nlp", "get_bundle", "RawSolution", "reduced_inertia",
           "tridiagonal_inertia"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SolverOptions:
    """IPOPT settings (one home for solver defaults).

    ``verbose`` 0..3 maps to IPOPT's ``print_level`` 0, 3, 5, 8.

    ``backend`` chooses how accuracy-driven solves (``solve(scene,
    tolerance=...)`` and ``scheme="richardson"``) solve their levels:

    - ``"auto"`` (default): where the model is the p = 0 angle formulation,
      Newton's method on the analytic KKT system (:mod:`wingopt.newton`) from
      the branch search's exact roots or the previous solution -- the same
      discrete equations without an IPOPT build or call -- falling back to
      IPOPT whenever Newton fails; IPOPT for every other model;
    - ``"ipopt"``: IPOPT for every level.

    Plain midpoint solves (``solve(scene, segments=N)``) always use IPOPT.
    """

    tolerance: float = 1e-12
    max_iterations: int = 200
    verbose: int = 0
    linear_solver: str = "mumps"
    backend: str = "auto"

    def __post_init__(self):
        if self.backend not in ("auto", "ipopt"):
            raise ValueError(f"backend must be 'auto' or 'ipopt', got {self.backend!r}")

    def ipopt(self) -> dict:
        return {
            "ipopt.print_level": [0, 3, 5, 8][max(0, min(3, int(self.verbose)))],
            "ipopt.sb": "yes",
            "print_time": False,
            "ipopt.tol": self.tolerance,
            "ipopt.constr_viol_tol": max(self.tolerance, 1e-14),
            "ipopt.max_iter": int(self.max_iterations),
            "ipopt.linear_solver": self.linear_solver,
            "ipopt.hessian_approximation": "exact",
        }


@dataclass
class RawSolution:
    """Nondimensional output of one IPOPT solve."""

    theta: np.ndarray          # (N,) segment angles
    x: np.ndarray              # (N+1,)
    y: np.ndarray              # (N+1,)
    force: float
    reaction: float
    objective: float
    status: str
    success: bool
    iterations: int
    solve_time: float
    multipliers: np.ndarray = field(repr=False, default=None)
    parameters: np.ndarray = field(repr=False, default=None)
    spec: ModelSpec = None


class MarginNLP:
    """The IPOPT problem for one model spec, built once."""

    def __init__(self, spec: ModelSpec, options: SolverOptions = SolverOptions()):
        t0 = time.perf_counter()
        self.spec, self.options = spec, options
        kin, par = Kinematics(spec), Parameters(spec.segments)
        self.terms = model_terms(spec)
        f = sum(term.expression(kin, par) for term in self.terms)
        g = [kin.lifting, kin.y[spec.segments]]
        if spec.control == "displacement":
            g.append(kin.x[spec.segments] - par.chord)
        g = ca.vertcat(*g)
        self.n_lifting = kin.lifting.numel()
        self.n_w = kin.w.numel()
        self._kin, self._par, self._f, self._g = kin, par, f, g
        nlp = {"x": kin.w, "p": par.vector, "f": f, "g": g}
        self.solver = ca.nlpsol("margin", "ipopt", nlp, dict(options.ipopt(), expand=True))
        self.nodes = ca.Function("nodes", [kin.w], [kin.x, kin.y])
        self._hess = None
        self.build_time = time.perf_counter() - t0
        log.debug("built %s in %.3f s", spec, self.build_time)

    # ------------------------------------------------------------------ helpers
    def lift(self, theta: np.ndarray) -> np.ndarray:
        """Unknown vector w for segment angles ``theta`` (N,)."""
        theta = np.asarray(theta, dtype=float)
        if self.spec.formulation == "angles":
            return theta
        h = 1.0 / self.spec.segments
        return np.concatenate([theta, np.cumsum(h * np.cos(theta)), np.cumsum(h * np.sin(theta))])

    def solve(self, theta0: np.ndarray, params: np.ndarray) -> RawSolution:
        """Solve from initial segment angles ``theta0`` (N,) with packed ``params``."""
        spec = self.spec
        n_g = self.n_lifting + (2 if spec.control == "displacement" else 1)
        t0 = time.perf_counter()
        sol = self.solver(x0=self.lift(theta0), p=params, lbg=np.zeros(n_g), ubg=np.zeros(n_g))
        elapsed = time.perf_counter() - t0
        stats = self.solver.stats()
        w = np.asarray(sol["x"]).ravel()
        lam_g = np.asarray(sol["lam_g"]).ravel()
        x, y = (np.asarray(v).ravel() for v in self.nodes(w))
        iy = self.n_lifting
        reaction = float(lam_g[iy])
        force = float(lam_g[iy + 1]) if spec.control == "displacement" else float(params[spec.segments + 1])
        status = str(stats.get("return_status", "unknown"))
        return RawSolution(theta=w[:spec.segments].copy(), x=x, y=y, force=force, reaction=reaction,
                           objective=float(sol["f"]), status=status, success=bool(stats.get("success", False)),
                           iterations=int(stats.get("iter_count", -1)), solve_time=elapsed,
                           multipliers=lam_g, parameters=np.asarray(params, float).copy(), spec=spec)

    # ------------------------------------------------------------------ stability
    def _hessian_functions(self):
        """(w, params, lam_g) -> (upper-triangular Hessian of the Lagrangian, constraint Jacobian).

        These are the functions IPOPT already uses (``nlp_hess_l`` with objective
        weight 1, ``nlp_jac_g``), so no second symbolic Hessian is built.
        """
        if self._hess is None:
            hess_l = self.solver.get_function("nlp_hess_l")
            jac_g = self.solver.get_function("nlp_jac_g")

            def evaluate(w, params, lam):
                return hess_l(w, params, 1.0, lam), jac_g(w, params)[1]
            self._hess = evaluate
        return self._hess

    def stability(self, raw: RawSolution) -> tuple[int, float]:
        """(number of unstable directions, smallest reduced eigenvalue / h or NaN)."""
        H_upper, J = self._hessian_functions()(self.lift(raw.theta), raw.parameters, raw.multipliers)
        return _classify(self.spec, self.n_lifting, _symmetric_sparse(H_upper), _upper_csc(J), raw.theta)


class BundleNLP:
    """Several resolutions of one model in a single IPOPT problem (Richardson levels).

    The levels share no unknowns, so the NLP is block-separable: one build and
    one IPOPT call solve all of them, instead of one of each per level.
    """

    def __init__(self, specs: tuple, options: SolverOptions = SolverOptions()):
        t0 = time.perf_counter()
        self.specs, self.options = tuple(specs), options
        ws, ps, fs, gs, self._nodes, self._sizes = [], [], [], [], [], []
        for spec in self.specs:
            kin, par = Kinematics(spec), Parameters(spec.segments)
            fs.append(sum(term.expression(kin, par) for term in model_terms(spec)))
            g = [kin.lifting, kin.y[spec.segments]]
            if spec.control == "displacement":
                g.append(kin.x[spec.segments] - par.chord)
            g = ca.vertcat(*g)
            ws.append(kin.w)
            ps.append(par.vector)
            gs.append(g)
            self._nodes.append(ca.Function("nodes", [kin.w], [kin.x, kin.y]))
            self._sizes.append((kin.w.numel(), g.numel(), par.vector.numel(), kin.lifting.numel()))
        nlp = {"x": ca.vertcat(*ws), "p": ca.vertcat(*ps), "f": sum(fs), "g": ca.vertcat(*gs)}
        self.solver = ca.nlpsol("margin_levels", "ipopt", nlp, dict(options.ipopt(), expand=True))
        self.build_time = time.perf_counter() - t0

    def solve(self, thetas, params) -> list:
        """Solve every level from its start; ``thetas`` and ``params`` are lists, one per level."""
        lifts = []
        for spec, th in zip(self.specs, thetas):
            th = np.asarray(th, dtype=float)
            if spec.formulation == "lifted":
                h = 1.0 / spec.segments
                th = np.concatenate([th, np.cumsum(h * np.cos(th)), np.cumsum(h * np.sin(th))])
            lifts.append(th)
        n_g = sum(s[1] for s in self._sizes)
        t0 = time.perf_counter()
        sol = self.solver(x0=np.concatenate(lifts), p=np.concatenate(params), lbg=np.zeros(n_g),
                          ubg=np.zeros(n_g))
        elapsed = time.perf_counter() - t0
        stats = self.solver.stats()
        w_all = np.asarray(sol["x"]).ravel()
        lam_all = np.asarray(sol["lam_g"]).ravel()
        out, ow, og = [], 0, 0
        for spec, nodes, (nw, ng, _, nl), prm in zip(self.specs, self._nodes, self._sizes, params):
            w, lam = w_all[ow:ow + nw], lam_all[og:og + ng]
            x, y = (np.asarray(v).ravel() for v in nodes(w))
            force = float(lam[nl + 1]) if spec.control == "displacement" else float(prm[spec.segments + 1])
            out.append(RawSolution(theta=w[:spec.segments].copy(), x=x, y=y, force=force,
                                   reaction=float(lam[nl]), objective=float("nan"),
                                   status=str(stats.get("return_status", "unknown")),
                                   success=bool(stats.get("success", False)),
                                   iterations=int(stats.get("iter_count", -1)), solve_time=elapsed,
                                   multipliers=lam, parameters=np.asarray(prm, float).copy(), spec=spec))
            ow, og = ow + nw, og + ng
        return out


def _classify(spec: ModelSpec, n_lifting: int, H, J, theta: np.ndarray) -> tuple[int, float]:
    """Reduced-Hessian inertia from the sparse Lagrangian Hessian ``H`` and Jacobian ``J`` of one level."""
    n = spec.segments
    h = 1.0 / n
    if spec.formulation == "lifted":
        H_theta = _eliminate_lifting(H.tocsr(), theta, h)
        J_full = J.tocsr()[n_lifting:].toarray()
        a, b = -h * np.sin(theta), h * np.cos(theta)
        J_theta = (J_full[:, :n] + _rev_cumsum(J_full[:, n:2 * n], axis=1) * a
                   + _rev_cumsum(J_full[:, 2 * n:], axis=1) * b)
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

    def right(M, j):            # M @ Z_j
        if j == 0:
            return M
        return _rev_cumsum(M, axis=1) * scale[j][None, :]

    out = np.zeros((n, n))
    for i, bi in enumerate(blocks):
        for j, bj in enumerate(blocks):
            block = H[bi, bj]
            if block.nnz == 0:
                continue
            M = right(block.toarray(), j)            # H_ij Z_j
            out += M if i == 0 else scale[i][:, None] * _rev_cumsum(M, axis=0)
    return 0.5 * (out + out.T)


def _upper_csc(H_upper):
    """scipy CSC matrix from a CasADi DM (any sparse DM), read straight from its sparsity pattern."""
    H_upper = ca.DM(H_upper)
    sp = H_upper.sparsity()
    colind, row = sp.get_ccs()
    return scipy.sparse.csc_matrix((np.asarray(H_upper.nonzeros(), dtype=float), row, colind),
                                   shape=(sp.size1(), sp.size2()))


def _symmetric_sparse(H_upper):
    """The full symmetric matrix from its upper triangle (scipy sparse)."""
    U = _upper_csc(H_upper)
    return (U + scipy.sparse.triu(U, k=1).T).tocsc()


def _tridiagonal_parts(H):
    H = H.tocsr() if hasattr(H, "tocsr") else None
    if H is None:
        return None
    coo = H.tocoo()
    if coo.nnz and np.max(np.abs(coo.row - coo.col)) > 1:
        return None
    return H.diagonal(0).copy(), H.diagonal(1).copy()


def _reduce_by_householder(H: np.ndarray, J: np.ndarray) -> np.ndarray:
    """Q^T H Q restricted to the null space of J, with Q the Householder QR factor of J^T.

    Applies the m reflectors from both sides in O(m n^2), shape (n - m, n - m).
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
    m = J.shape[0]
    tri = _tridiagonal_parts(H) if not isinstance(H, np.ndarray) else None
    if tri is None:
        Hd = H if isinstance(H, np.ndarray) else H.toarray()
        if n > dense_limit and tri is None:
            log.warning("stability: dense reduced Hessian of size %d skipped", n)
            return -1, float("nan")
        R = _reduce_by_householder(np.array(Hd, dtype=float), np.array(J, dtype=float))
        try:   # positive definite (the common, stable case): Cholesky is enough for the count
            sla.cholesky(R, lower=True, check_finite=False)
            ev0 = sla.eigvalsh(R, subset_by_index=[0, 0], check_finite=False)[0] if n <= 400 else float("nan")
            return 0, float(ev0 / h)
        except np.linalg.LinAlgError:
            pass
        ev = sla.eigvalsh(R, check_finite=False)
        scale = max(1.0, float(np.max(np.abs(ev))))
        neg = int(np.sum(ev < -1e-11 * scale))
        return neg, float(ev[0] / h)
    return tridiagonal_inertia(*tri, J), float("nan")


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
    scale = float(np.max(np.abs(a))) + (float(np.max(np.abs(b))) if b.size else 0.0)
    if a.size <= 4000:         # the Sturm / LDL^T pivots, in plain floats (faster than LAPACK calls here)
        d = float(a[0])
        pivots = [d]
        for ai, bi in zip(a[1:].tolist(), (b * b).tolist()):
            d = ai - bi / (d if d != 0.0 else 1e-300)
            pivots.append(d)
        pivots = np.array(pivots)
        n_neg_h = int(np.count_nonzero(pivots < 0))
        near_singular = bool(np.min(np.abs(pivots)) < 1e-11 * scale)
    else:
        neg = sla.eigvalsh_tridiagonal(a, b, select="v", select_range=(-np.inf, 0.0), check_finite=False)
        n_neg_h = int(np.sum(neg < 0))
        near_singular = bool(neg.size and np.max(np.abs(neg)) < 1e-11 * scale)
    if not near_singular:
        _, _, _, X, info = sla.lapack.dgtsv(b, a, b, J.T)        # H^-1 J^T (partial pivoting)
        # |H^-1 J^T| far beyond |J| / |H| means an eigenvalue of H near 0 (a tiny pivot need not show it)
        near_singular = info != 0 or not (np.max(np.abs(X)) * scale < 1e12 * np.max(np.abs(J)))
    if near_singular:
        # H itself is (nearly) singular, so Haynsworth's H^-1 is unreliable although the reduced
        # Hessian may be fine: count on the reduced Hessian directly (dense), or report "unknown"
        if a.size > 1500:
            log.warning("stability: singular tridiagonal Hessian of size %d; not assessed", a.size)
            return -1
        H = np.diag(a) + np.diag(b, 1) + np.diag(b, -1)
        ev = sla.eigvalsh(_reduce_by_householder(H, J.copy()), check_finite=False)
        return int(np.sum(ev < -1e-11 * max(1.0, float(np.max(np.abs(ev))))))
    S = J @ X
    n_pos_s = int(S[0, 0] > 0) if m == 1 else int(np.sum(np.linalg.eigvalsh(0.5 * (S + S.T)) > 0))
    return int(n_neg_h) + n_pos_s - m


@functools.lru_cache(maxsize=64)
def _cached(spec: ModelSpec, options: SolverOptions) -> MarginNLP:
    return MarginNLP(spec, options)


def get_nlp(spec: ModelSpec, options: SolverOptions = SolverOptions()) -> MarginNLP:
    """The built NLP for ``spec`` (cached: built at most once per spec and IPOPT settings)."""
    return _cached(spec, _ipopt_key(options))


def _ipopt_key(options: SolverOptions) -> SolverOptions:
    """The options with ``backend`` normalised: it does not change the IPOPT problem."""
    return options if options.backend == "auto" else replace(options, backend="auto")


def get_bundle(specs: tuple, options: SolverOptions = SolverOptions()) -> BundleNLP:
    """The built multi-level NLP for a tuple of specs (cached like :func:`get_nlp`)."""
    return _cached_bundle(specs, _ipopt_key(options))


@functools.lru_cache(maxsize=32)
def _cached_bundle(specs: tuple, options: SolverOptions) -> BundleNLP:
    return BundleNLP(specs, options)
