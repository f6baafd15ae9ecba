r"""Stiffness inference from a margin shape.

Model (nondimensional, L = F = 1, pinned at both hinges).  With the chord along
+x from r(0) = 0 to r(1) = (d, 0) and c = r(1)/2, the equilibrium
``(kappa phi')' = -sin phi + p u.(r - c)`` integrates once to the moment balance

    kappa(s) phi'(s) = N(s) := C - y(s) + (p/2) (|r(s) - c|^2 - |c|^2),   C = kappa(0) phi'(0) = 0.

Sign convention: the margin runs clockwise (up, over, down) above the chord;
p > 0 pushes it outward and increases the blade area, p < 0 is blade tension.
The *total pressure* is ``P = p d`` (the paper's ``p |r(L)|`` in units of F).

Methods behind :func:`infer_stiffness` (all return a :class:`StiffnessEstimate`;
each has a small options object, :class:`ShapeSpace` and friends):

- ``"shape"`` (default, :mod:`wingopt.inverse.fit`): fit the discrete shape within
  the margins the model can reach; kappa follows algebraically from the first
  integral, and the fitted curve is an exact discrete equilibrium of it.
- ``"paper"`` (a): the paper's difference scheme (its Eq. 8 for the inference
  ODE, Eq. 7, with the pressure term) integrated from ``kappa(0)``, ``kappa'(0)``.  A faithful baseline; it
  integrates a first-order ODE whose homogeneous solution ``C/phi'`` lets
  errors drift.
- ``"closed"`` (b): ``kappa = N / phi'``; the 0/0 at the hinges is resolved by
  blending in the differentiated balance ``kappa phi'' = N'`` (exact where
  phi' = 0): ``kappa = (N phi' + e N' phi'') / (phi'^2 + e phi''^2)`` with
  ``e(s) = l^2 exp(-(min(s, 1-s)/l)^2)``, ``l = max(0.02, w / 6)`` (w the smoothing window).
- ``"lsq"`` (c): constrained least squares on the moment balance,
  ``min_k  int (k phi' - N)^2 ds + lam int (k'')^2 ds  s.t. k >= 0``; k is
  piecewise linear on ``nodes`` points, the residual is a moment in units of
  F L, and ``lam`` minimises GCV of the unconstrained problem.  Solved as a
  bounded least-squares QP (``scipy.optimize.lsq_linear``, BVLS).
- ``"output"`` (d): output least squares: ``log kappa`` (piecewise linear on
  ``nodes`` points, or the three-domain profile with ``profile="domains"``) is
  fitted so that the discrete equilibrium (midpoint-segment scheme, first-integral
  form) matches the contour, with CasADi/IPOPT; started from (c).

Every estimate checks itself (:class:`StiffnessEstimate`): ``rebuilt`` is the
project's forward solve of the returned kappa, warm-started on the fitted branch
at twice the fit's resolution; ``rebuild_error`` is the symmetric Hausdorff
distance between rebuilt and input margins in margin lengths; ``success``,
``status`` and ``message`` say whether the estimate passed.

Round-trip tolerances (tests/test_inference.py; shapes from an independent
shooting integrator, 1000 points, Gaussian noise sigma on both coordinates,
kappa compared on s in [0.1, 0.9] relative to max kappa there):

=========  ======  =========  ==========  ==========
sigma / L  paper   closed     lsq         output
=========  ======  =========  ==========  ==========
0          3 %     1 %        2 %         2 %
1e-4       --      8 %        8 %         8 %
1e-3 (*)   --      --         20 %        20 %
=========  ======  =========  ==========  ==========

(The table is the contract the tests enforce; see ``ROUND_TRIP_TOLERANCE``.  The
paper's scheme and the closed form have no stated tolerance where marked --: the
closed form divides by a noisy phi' and failed by factors of 10 for some noise
seeds at sigma = 1e-3.  (*) At sigma = 1e-3 the GCV score is flat and its window
varies 2x between noise seeds; the tolerance holds with ``smoothing="noise"``
(discrepancy principle), which the test uses.)
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace

import numpy as np

from wingopt._checks import real
from wingopt.discretisation.midpoint import first_integral_residual
from wingopt.forward.branches import equilibria
from wingopt.forward.solve import solve
from wingopt.inverse.fit import fit_shape
from wingopt.inverse.image import validate_points
from wingopt.inverse.smoothing import SmoothMargin, curvature_content, smooth_margin
from wingopt.model.scene import Scene
from wingopt.model.stiffness import Stiffness
from wingopt.results.shape import hausdorff
from wingopt.results.status import Status
from wingopt.solvers.options import SolverOptions

__all__ = [
    "StiffnessEstimate", "infer_stiffness", "pressure_interval", "tension_study",
    "TensionStudy", "moment_balance", "synthetic_margin", "stiffness_band",
    "hausdorff", "METHODS", "ROUND_TRIP_TOLERANCE",
]

log = logging.getLogger(__name__)


#: Relative max error of kappa on s in [0.1, 0.9] (relative to max kappa there), by noise level
#: sigma/L and method: the contract checked by tests/test_inference.py.
ROUND_TRIP_TOLERANCE = {
    0.0: {"paper": 0.03, "closed": 0.01, "lsq": 0.02, "output": 0.02, "shape": 0.02},
    1e-4: {"closed": 0.08, "lsq": 0.08, "output": 0.08, "shape": 0.08},
    1e-3: {"lsq": 0.20, "output": 0.20},   # with smoothing="noise" (*)
}


# ----------------------------------------------------------------------------- result
@dataclass(frozen=True)
class StiffnessEstimate:
    """An inferred stiffness profile, with its own quality check.

    ``success`` is True only when the estimate passes its checks: the fit
    converged, the data determine kappa (the margin is curved), the forward
    solve of the returned kappa at another resolution is the fitted equilibrium
    (``equilibrium_error``), and that rebuilt margin lies within
    ``max_rebuild_error`` of the input (``rebuild_error``).  Otherwise
    ``status`` names the first check that failed and ``message`` says why.

    Attributes
    ----------
    s : ndarray, shape (n,)
        Arc length in [0, 1] from the first input point.
    kappa : ndarray, shape (n,)
        kappa / (F L^2); all NaN when the data cannot determine it.
    method : str
    pressure : float
        p L / F used.
    total_pressure : float
        p d (the paper's p |r(L)| / F).
    chord : float
        d / L of the smoothed data.
    geometry : SmoothMargin
        The smoothed data used.
    success : bool
    status : Status
        ``SUCCESS``, ``UNSTABLE_FIT`` (a good rebuild on a saddle of its own
        kappa; success stays True and the branch is reported), or the failure:
        ``UNDETERMINED``, ``FIT_NOT_CONVERGED``, ``NOT_AN_EQUILIBRIUM``, ``REBUILD_MISS``.
    message : str
    rebuilt : ndarray, shape (K, 2) or None
        Forward solution of ``kappa`` (the project's solver, on the fitted branch) in the
        input's coordinates.
    rebuilt_normalised : ndarray, shape (K, 2) or None
        The same in normalised coordinates.
    rebuild_error : float
        Symmetric Hausdorff distance between rebuilt and input margins, in margin lengths.
    equilibrium_error : float
        Largest distance between the fitted curve and the forward solution of the
        returned kappa at another resolution, in margin lengths (nan where the method
        fits no curve).
    max_rebuild_error : float
        The allowed rebuild distance used for ``success``.
    branch : str or None
        Branch label of the rebuilt equilibrium (``"wing"`` for a margin on one side).
    stable : bool or None
        Stability of the rebuilt equilibrium under load control (reduced Hessian).
    band : ndarray, shape (2, n) or None
        Lower and upper uncertainty band on kappa (bootstrap), if computed.
    residual : float
        RMS moment residual ``kappa phi' - N`` over s (units of F L).
    nit : int
        Solver iterations of the fit.
    wall_time : float
        Seconds for the whole estimate.
    info : dict
        Method-specific details.
    """

    s: np.ndarray
    kappa: np.ndarray
    method: str
    pressure: float
    total_pressure: float
    chord: float
    geometry: SmoothMargin
    success: bool = False
    status: Status = Status.FIT_NOT_CONVERGED
    message: str = ""
    rebuilt: np.ndarray | None = None
    rebuilt_normalised: np.ndarray | None = None
    rebuild_error: float = float("nan")
    equilibrium_error: float = float("nan")
    max_rebuild_error: float = 0.02
    branch: str | None = None
    stable: bool | None = None
    band: np.ndarray | None = None
    residual: float = float("nan")
    nit: int = 0
    wall_time: float = float("nan")
    info: dict = field(default_factory=dict, compare=False)

    @property
    def length(self) -> float:
        """Margin length in the input's units."""
        return self.geometry.normalised.scale

    def kappa_in_input_units(self) -> np.ndarray:
        """kappa / F in the input's length units squared (e.g. px^2), shape (n,)."""
        return self.kappa * self.length**2

    def stiffness(self, floor: float = 1e-4):
        """The estimate as a :class:`wingopt.Stiffness` on [0, 1] (positive part, floored)."""
        if not np.any(np.isfinite(self.kappa)):
            raise ValueError(f"this estimate has no kappa ({self.status.name}: {self.message})")
        k = _positive(self.kappa, floor)
        return Stiffness.from_samples(self.s, k, kind="pchip", name=f"inferred ({self.method})")


#: The shape fit aims for a largest data-to-fit distance of this fraction of ``max_rebuild_error``
#: (Lawson refits when least squares does not reach it), leaving the rest for the rebuild's own
#: distance from the fit (at most ``EQUILIBRIUM_FRACTION``, typically a few tenths of a percent of L).
MINIMAX_FRACTION = 0.75

# ----------------------------------------------------------------------------- method options
@dataclass(frozen=True)
class ShapeSpace:
    """The default method: fit the discrete *shape*, get kappa algebraically.

    The unknowns are the segment angles of an N-segment curve kept in the set
    of shapes the model can reach (moment and curvature of one sign, kappa
    capped at ``contrast`` times the uniform rod's for the data's chord); each
    such curve is an exact discrete equilibrium of
    kappa_j = h (-y_j + p G_j) / (theta_j - theta_{j-1}).  The fit minimises the
    distance to the data plus a penalty on (log kappa)'' whose weight follows the
    discrepancy principle (the noise estimate), raised until kappa is resolved
    at 2N.  See :mod:`wingopt.inverse.fit`.

    The chord of the fitted curve may differ from the data's by at most
    ``chord_slack`` (margin lengths; default half the allowed rebuild distance):
    the posterior hinge is a data point like any other, and the rebuild is judged
    by its largest distance, which a free end would otherwise take.

    For the same reason, when the least-squares fit lies farther than
    ``MINIMAX_FRACTION`` of the allowed rebuild distance from some data point, up
    to ``minimax_rounds`` Lawson refits move it towards the minimax fit (0: least
    squares only); the rest of the allowance is left for the rebuild's distance
    from the fit.

    ``reverse_start``: when the fit's own rebuild still misses, the margin is fitted
    once more traversed the other way round (a second start of the nonconvex fit;
    the model is symmetric under s -> 1 - s), and the closer fit is kept
    (``info["reversed_fit"]`` says which).
    """

    name = "shape"
    segments: int = 120         # the resolution trade: benchmarks/inference_resolution.py
    contrast: float = 100.0
    chord_slack: float | None = None
    minimax_rounds: int = 6
    reverse_start: bool = True


@dataclass(frozen=True)
class OutputFit:
    """Output least squares: log kappa on ``nodes`` points fitted so that its equilibrium
    matches the contour (``profile="domains"``: a three-domain profile)."""

    name = "output"
    nodes: int = 41
    regularisation: float | None = None
    profile: str = "free"


@dataclass(frozen=True)
class MomentLeastSquares:
    """The card's constrained least squares on the moment balance, kappa >= 0
    (``regularisation=None``: GCV).  Nodes can reach kappa = 0 (a hinge), whose
    rebuild is a straight rod: the quality check then reports the miss."""

    name = "lsq"
    nodes: int = 101
    regularisation: float | None = None


@dataclass(frozen=True)
class PaperScheme:
    """The paper's Eq. (8) difference scheme from kappa(0) and kappa'(0)
    (``kappa0=None``: the moment balance at the hinge)."""

    name = "paper"
    kappa0: float | None = None
    dkappa0: float = 0.0


@dataclass(frozen=True)
class ClosedForm:
    """kappa = N / phi' with the 0/0 at the hinges resolved (module docstring)."""

    name = "closed"


METHOD_OPTIONS = {m.name: m for m in (ShapeSpace, OutputFit, MomentLeastSquares, PaperScheme, ClosedForm)}
METHODS = tuple(METHOD_OPTIONS)
DEFAULT_METHOD = "shape"


def method_options(method):
    """The options object for ``method`` (a name from ``METHODS`` or an options object)."""
    if isinstance(method, tuple(METHOD_OPTIONS.values())):
        return method
    if isinstance(method, str) and method in METHOD_OPTIONS:
        return METHOD_OPTIONS[method]()
    raise ValueError(f"method must be one of {METHODS} or an options object "
                     f"({', '.join(c.__name__ for c in METHOD_OPTIONS.values())}), got {method!r}")


def _positive(k, floor=1e-4):
    """Positive part of kappa for a forward solve: non-finite values -> the largest finite
    value, values below ``floor * median(positive values)`` -> that floor."""
    k = np.asarray(k, dtype=float)
    fin = k[np.isfinite(k)]
    pos = fin[fin > 0]
    scale = float(np.median(pos)) if pos.size else 1.0
    top = float(fin.max()) if fin.size and fin.max() > 0 else scale
    out = np.where(np.isfinite(k), k, top)
    return np.maximum(out, floor * scale)


# ----------------------------------------------------------------------------- moment balance
def moment_balance(geom: SmoothMargin, pressure: float = 0.0):
    """The moment ``N(s)`` and its derivative ``N'(s)`` for pinned ends.

    Parameters
    ----------
    geom : SmoothMargin
    pressure : float
        p L / F.

    Returns
    -------
    N, dN : ndarray, shape (n,)
    """
    x, y, phi = geom.x, geom.y, geom.phi
    d = geom.x[-1]
    Q = 0.5 * (x * x - d * x + y * y)
    N = -y + pressure * Q
    dN = -np.sin(phi) + pressure * (np.cos(phi) * (x - 0.5 * d) + np.sin(phi) * y)
    return N, dN


def _pressure_Q(geom):
    x, y = geom.x, geom.y
    d = geom.x[-1]
    return 0.5 * (x * x - d * x + y * y)


# ----------------------------------------------------------------------------- methods
def _closed(geom, pressure, end_scale=None):
    N, dN = moment_balance(geom, pressure)
    d1, d2 = geom.dphi, geom.ddphi
    ell = max(0.02, geom.width / 6.0) if end_scale is None else float(end_scale)
    dist = np.minimum(geom.s, 1.0 - geom.s)
    eps = ell**2 * np.exp(-((dist / ell) ** 2))
    den = d1 * d1 + eps * d2 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        k = (N * d1 + eps * dN * d2) / den
    return k, {"end_scale": ell}


def _paper(geom, pressure, kappa0=None, dkappa0=0.0):
    """The paper's Eq. (7) with the pressure term, on the uniform grid."""
    N, dN = moment_balance(geom, pressure)
    d1, d2 = geom.dphi, geom.ddphi
    rhs = dN                       # -sin phi + p u.(r - c)
    h = geom.s[1] - geom.s[0]
    n = geom.s.size
    if kappa0 is None:
        kappa0 = dN[0] / d2[0] if d2[0] != 0 else np.nan
    k = np.empty(n)
    kd = np.empty(n)
    k[0], kd[0] = float(kappa0), float(dkappa0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for i in range(1, n):
            kd[i] = ((k[i - 1] + 0.5 * h * kd[i - 1]) * d2[i] - rhs[i]) / (d1[i] + 0.5 * h * d2[i])
            kd[i] = -kd[i]
            k[i] = k[i - 1] + (kd[i - 1] + kd[i]) * 0.5 * h
    return k, {"kappa0": float(kappa0), "dkappa0": float(dkappa0)}


def _interp_matrix(s, nodes):
    """Piecewise-linear interpolation matrix, shape (len(s), len(nodes))."""
    K = nodes.size
    j = np.clip(np.searchsorted(nodes, s, side="right") - 1, 0, K - 2)
    t = (s - nodes[j]) / (nodes[j + 1] - nodes[j])
    P = np.zeros((s.size, K))
    P[np.arange(s.size), j] = 1 - t
    P[np.arange(s.size), j + 1] = t
    return P


def _second_diff(K, hK):
    D = np.zeros((K - 2, K))
    i = np.arange(K - 2)
    D[i, i], D[i, i + 1], D[i, i + 2] = 1.0, -2.0, 1.0
    return D / hK**2


def _lsq_weights(geom):
    """Square roots of the trapezoid weights on the uniform grid."""
    s = geom.s
    h = s[1] - s[0]
    w = np.full(s.size, h)
    w[0] = w[-1] = h / 2
    return np.sqrt(w)


def _lsq_system(geom, pressure, nodes):
    N, _ = moment_balance(geom, pressure)
    sw = _lsq_weights(geom)
    tn = np.linspace(0.0, 1.0, int(nodes))
    P = _interp_matrix(geom.s, tn)
    A = sw[:, None] * (geom.dphi[:, None] * P)
    b = sw * N
    hK = tn[1] - tn[0]
    D = _second_diff(tn.size, hK) * np.sqrt(hK)
    return A, b, D, tn, P


#: Candidate regularisation weights of the moment least squares (GCV picks one).
_LAMS = np.geomspace(1e-14, 1e-2, 37)


def _gcv_scores(A, B, D, lams):
    """GCV scores ``n RSS / (n - tr H)^2`` of the unconstrained problem, shape (len(lams), K),
    for every right-hand side (column) of ``B`` (n, K): the hat matrix does not depend on the
    right-hand side, so one factorisation serves all columns and all lambdas.

    With A^T A = R^T R and R^-T D^T D R^-1 = U diag(sigma) U^T, Q = A R^-1 U has orthonormal
    columns, and for z = Q^T b: RSS = |b|^2 - |z|^2 + sum (lam sigma / (1 + lam sigma))^2 z^2,
    tr H = sum 1 / (1 + lam sigma): O(n K) per lambda.  When A^T A is too ill-conditioned for
    that, each lambda is solved directly.
    """
    import scipy.linalg as sla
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
        g = (ls / (1.0 + ls)) ** 2                                   # (L, m)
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


def _gcv_lambda(A, b, D, lams):
    scores = _gcv_scores(A, b, D, lams)[:, 0]
    return float(lams[int(np.argmin(scores))]), scores


def _lsq_solve(A, b, D, lam, nonnegative=True):
    """min |A k - b|^2 + lam |D k|^2 (s.t. k >= 0) on the stacked system: an object with ``x``, ``status``.

    k >= 0: Lawson-Hanson NNLS (``scipy.optimize.nnls``; the same minimiser as BVLS to
    round-off, 4-100x faster here), with BVLS as the fallback if NNLS hits its iteration
    limit; unbounded: plain least squares.
    """
    from types import SimpleNamespace

    from scipy.optimize import lsq_linear, nnls
    Aa = np.vstack([A, np.sqrt(lam) * D])
    ba = np.r_[b, np.zeros(D.shape[0])]
    if not nonnegative:
        return SimpleNamespace(x=np.linalg.lstsq(Aa, ba, rcond=None)[0], status=1)
    try:
        return SimpleNamespace(x=nnls(Aa, ba, maxiter=50 * Aa.shape[1])[0], status=1)
    except RuntimeError:
        return lsq_linear(Aa, ba, bounds=(0.0, np.inf), method="bvls", lsmr_tol="auto")


def _lsq(geom, pressure, nodes=101, lam=None, nonnegative=True):
    A, b, D, tn, P = _lsq_system(geom, pressure, nodes)
    lams = _LAMS
    if lam is None:
        lam, scores = _gcv_lambda(A, b, D, lams)
        rule = "gcv"
    else:
        lam, scores, rule = float(lam), None, "user"
    res = _lsq_solve(A, b, D, lam, nonnegative)
    kn = res.x
    k = P @ kn
    return k, {"lam": lam, "lam_rule": rule, "nodes": tn, "kappa_nodes": kn,
               "active": int(np.sum(kn <= 1e-14)) if nonnegative else 0,
               "status": int(res.status), "gcv_scores": scores}


def _active_set_nnls(H, c, free, max_iterations: int = 25, tol: float = 1e-10):
    """min 1/2 x^T H x - c^T x subject to x >= 0, by the primal-dual active-set method from
    the guess ``free`` (bool: the variables expected to be positive), or None.

    Each iteration solves the free block (Cholesky) and moves to the free set
    {x_i > 0 on the free set} | {mu_i < 0 on the bound set}, mu = H x - c; it stops when the
    set repeats.  The answer is returned only when it satisfies the KKT conditions
    (x >= 0, mu >= 0, x_i mu_i = 0, to ``tol`` relative): then it is *the* minimiser (H is
    positive definite), the one NNLS finds; otherwise None, and the caller uses NNLS.  From
    a neighbouring problem's set (the next pressure of a sweep) it takes one or two solves.
    """
    import scipy.linalg as sla
    n = c.size
    scale = max(float(np.max(np.abs(c))), 1e-300)
    free = np.asarray(free, bool).copy()
    for _ in range(max_iterations):
        x = np.zeros(n)
        if free.any():
            try:
                x[free] = sla.cho_solve(sla.cho_factor(H[np.ix_(free, free)], check_finite=False),
                                        c[free], check_finite=False)
            except np.linalg.LinAlgError:
                return None
        mu = H @ x - c
        new = (free & (x > 0)) | (~free & (mu < 0))
        if np.array_equal(new, free):
            ok = (x.min() >= -tol * scale and mu[~free].min(initial=0.0) >= -tol * scale
                  and np.max(np.abs(mu[free]), initial=0.0) <= 1e-8 * scale)
            return np.maximum(x, 0.0) if ok else None
        free = new
    return None


def _lsq_sweep(geom, pressures, nodes=101):
    """``_lsq(geom, p, nodes, lam=None)[0]`` for every p of ``pressures``, shape (len, n).

    The matrix of the moment balance does not depend on p (only N does, affinely), so the
    GCV factorisations are shared by the whole sweep: each p still gets its own GCV lambda.
    The kappa >= 0 problems are solved on the normal equations by the active-set method,
    warm from the previous pressure's active set (:func:`_active_set_nnls`, KKT-checked),
    with NNLS (:func:`_lsq_solve`) wherever that does not certify its answer.
    """
    A, _, D, tn, P = _lsq_system(geom, 0.0, nodes)
    sw = _lsq_weights(geom)
    pressures = np.asarray(pressures, dtype=float)
    B = np.column_stack([sw * moment_balance(geom, float(p))[0] for p in pressures])
    scores = _gcv_scores(A, B, D, _LAMS)
    lam = _LAMS[np.argmin(scores, axis=0)]
    AtA, DtD, AtB = A.T @ A, D.T @ D, A.T @ B
    free = np.ones(A.shape[1], bool)
    out = []
    for j in range(pressures.size):
        x = _active_set_nnls(AtA + float(lam[j]) * DtD, AtB[:, j], free)
        if x is None:
            x = _lsq_solve(A, B[:, j], D, float(lam[j])).x
        free = x > 0
        out.append(P @ x)
    return np.array(out)


# ----------------------------------------------------------------------------- discrete model
def _discrete_equations(ca, theta, x, y, kj, pressure, h):
    """Residuals of the discrete equilibrium (sparse form): ``r_0 = 0``, the segment
    kinematics, the first integral at interior joints (one home:
    :func:`wingopt.discretisation.midpoint.first_integral_residual`) and ``y_N = 0``."""
    N = theta.shape[0]
    return ca.vertcat(x[0], y[0], x[1:] - x[:-1] - h * ca.cos(theta),
                      y[1:] - y[:-1] - h * ca.sin(theta),
                      first_integral_residual(theta, x, y, kj, pressure=pressure), y[N])


def _resample_angle(geom, N):
    """Segment angles (N,) and joint positions (N+1, 2) from the smoothed data."""
    sm = (np.arange(N) + 0.5) / N
    return np.interp(sm, geom.s, geom.phi)


def _ipopt_options(verbose=False, max_iter=300):
    return SolverOptions(optimality_tolerance=1e-10, max_iterations=max_iter, verbose=3 if verbose else 0).ipopt(
        acceptable_tol=1e-7)


def _output_ls(geom, pressure, kappa_init, nodes=41, segments=200, reg=None, profile="free",
               verbose=False):
    """Output least squares with CasADi/IPOPT."""
    import casadi as ca
    N = int(segments)
    h = 1.0 / N
    sj = np.arange(N + 1) / N
    data = np.column_stack([np.interp(sj, geom.s, geom.x), np.interp(sj, geom.s, geom.y)])
    th0 = _resample_angle(geom, N)
    k0 = _positive(np.interp(sj[1:-1], geom.s, kappa_init), 1e-2)
    k0 = np.clip(k0, 1e-3 * k0.max(), None)
    opti = ca.Opti()
    th = opti.variable(N)
    if profile == "free":
        tn = np.linspace(0, 1, int(nodes))
        P = _interp_matrix(sj[1:-1], tn)
        lk = opti.variable(tn.size)
        kj = ca.exp(ca.mtimes(ca.DM(P), lk))
        lk_init = np.log(np.interp(tn, sj[1:-1], k0))
        hK = tn[1] - tn[0]
        D = ca.DM(_second_diff(tn.size, hK) * np.sqrt(hK))
        # stated rule: a fixed alpha = 1e-11 (misfit = mean squared distance in margin
        # lengths; penalty = int (log kappa)''^2 ds), best of 1e-13..1e-9 on sigma 0..1e-3 L
        alpha = 1e-11 if reg is None else float(reg)
        penalty = alpha * ca.sumsqr(ca.mtimes(D, lk))
        opti.set_initial(lk, lk_init)
    elif profile == "domains":
        # three domains joined by tanh steps of width 0.03: log-values v0, v1, v2; boundaries b1 < b2
        lv = opti.variable(3)
        bb = opti.variable(2)
        w = 0.03
        sjj = ca.DM(sj[1:-1])
        st1 = 0.5 * (1 + ca.tanh((sjj - bb[0]) / w))
        st2 = 0.5 * (1 + ca.tanh((sjj - bb[1]) / w))
        lkj = lv[0] + (lv[1] - lv[0]) * st1 + (lv[2] - lv[1]) * st2
        kj = ca.exp(lkj)
        opti.subject_to(opti.bounded(0.05, bb[0], 0.9))
        opti.subject_to(opti.bounded(0.1, bb[1], 0.95))
        opti.subject_to(bb[1] - bb[0] >= 0.05)
        kk = np.log(k0)
        thirds = np.array_split(kk, 3)
        opti.set_initial(lv, [np.mean(q) for q in thirds])
        opti.set_initial(bb, [1 / 3, 2 / 3])
        penalty = 0
        alpha = 0.0
        tn = None
    else:
        raise ValueError(f"profile must be 'free' or 'domains', got {profile!r}")
    x = opti.variable(N + 1)
    y = opti.variable(N + 1)
    g = _discrete_equations(ca, th, x, y, kj, pressure, h)
    opti.subject_to(g == 0)
    opti.set_initial(x, np.r_[0, np.cumsum(np.cos(th0))] * h)
    opti.set_initial(y, np.r_[0, np.cumsum(np.sin(th0))] * h)
    mis = ca.sumsqr(x - ca.DM(data[:, 0])) + ca.sumsqr(y - ca.DM(data[:, 1]))
    opti.minimize(mis / (N + 1) + penalty)
    opti.set_initial(th, th0)
    opti.solver("ipopt", _ipopt_options(verbose, max_iter=500))
    try:
        sol = opti.solve()
        ok = True
        get = sol.value
    except RuntimeError:
        ok = False
        get = opti.debug.value
    kj_val = np.asarray(get(kj)).ravel()
    kfull = np.interp(geom.s, sj[1:-1], kj_val)
    info = {"segments": N, "reg": alpha, "profile": profile, "solver_ok": ok,
            "misfit_rms": float(np.sqrt(get(mis) / (N + 1))), "theta": np.asarray(get(th)).ravel()}
    if profile == "domains":
        info["domain_values"] = np.exp(np.asarray(get(lv)).ravel())
        info["domain_boundaries"] = np.asarray(get(bb)).ravel()
    return kfull, info, ok


# ----------------------------------------------------------------------------- main entry
def _check_pressure(pressure, total_pressure, chord):
    if total_pressure is not None:
        if pressure not in (None, 0.0, 0):
            raise ValueError("give either pressure (p L / F) or total_pressure (p d / F), not both")
        try:
            total_pressure = float(total_pressure)
        except (TypeError, ValueError):
            raise TypeError("total_pressure must be a real number") from None
        if not np.isfinite(total_pressure):
            raise ValueError(f"total_pressure must be finite, got {total_pressure}")
        return total_pressure / chord
    try:
        p = float(0.0 if pressure is None else pressure)
    except (TypeError, ValueError):
        raise TypeError(f"pressure must be a real number, got {type(pressure).__name__}") from None
    if not np.isfinite(p):
        raise ValueError(f"pressure must be finite, got {p}")
    return p


def infer_stiffness(points, pressure: float = 0.0, *, method=DEFAULT_METHOD,
                    total_pressure: float | None = None, smoothing="gcv", samples: int = 401,
                    rebuild: bool = True, max_rebuild_error: float = 0.02, band: int = 0,
                    seed: int = 0, min_width: float = 0.0) -> StiffnessEstimate:
    """Infer kappa(s) / (F L^2) from an ordered open margin, and check the answer.

    Parameters
    ----------
    points : array_like, shape (M, 2)
        The open margin, hinge to hinge, in any units and orientation.  s = 0 is
        the first point.  At least 10 points, finite, not self-intersecting.
    pressure : float
        Blade pressure p L / F (p > 0 pushes outward; p < 0 is tension).
    method : str or options object
        ``"shape"`` (default, :class:`ShapeSpace`), ``"output"`` (:class:`OutputFit`),
        ``"lsq"`` (:class:`MomentLeastSquares`, the card's kappa >= 0 least squares),
        ``"paper"`` (:class:`PaperScheme`) or ``"closed"`` (:class:`ClosedForm`); an
        options object carries that method's own settings.
    total_pressure : float, optional
        Alternatively the total pressure p d / F (the paper's p |r(L)|).
    smoothing : {"gcv", "noise"} or float
        Smoothing rule or width (margin lengths); see :func:`smooth_margin`.
    samples : int
        Output grid size n.
    rebuild : bool
        Forward-solve the estimate and check it (``rebuilt``, ``rebuild_error``,
        ``equilibrium_error``, ``success``).  Without it ``success`` only says the
        fit converged.
    max_rebuild_error : float
        The rebuild distance (margin lengths) above which the estimate fails.
    band : int
        If > 0, the number of bootstrap replicates for ``band``.
    seed : int
        Bootstrap seed.
    min_width : float
        Floor on the automatic smoothing window (margin lengths); the CLI uses
        ``wingopt.inverse.contour.IMAGE_MIN_WIDTH`` for image outlines.

    Returns
    -------
    StiffnessEstimate
    """
    t0 = time.perf_counter()
    opts = method_options(method)
    max_rebuild_error = real("max_rebuild_error", max_rebuild_error, positive=True)
    pts = validate_points(points, "points")
    geom = smooth_margin(pts, smoothing=smoothing, samples=samples, min_width=min_width)
    d = geom.chord
    if d <= 1e-6:
        raise ValueError("points: the hinge points coincide after smoothing (zero chord)")
    p = _check_pressure(pressure, total_pressure, d)
    curved = curvature_content(geom.data)
    if curved.straight:
        nan = np.full_like(geom.s, np.nan)
        return StiffnessEstimate(
            geom.s, nan, opts.name, p, p * d, d, geom, success=False, status=Status.UNDETERMINED,
            message=(f"the margin is (nearly) straight: max height {curved.height:.2%} of L, turning "
                     f"{np.degrees(curved.turning):.1f} deg; a straight margin says nothing about kappa"),
            max_rebuild_error=max_rebuild_error, wall_time=time.perf_counter() - t0)
    est = _estimate(geom, p, opts, max_rebuild_error)
    est = replace(est, max_rebuild_error=max_rebuild_error)
    if rebuild and est.success:
        est = _with_rebuild(est)
    if band:
        lo, hi = stiffness_band(pts, pressure=p, method=opts if opts.name not in ("output", "shape")
                                else "lsq", replicates=int(band), seed=seed, geom=geom)
        est = replace(est, band=np.vstack([lo, hi]))
    return replace(est, wall_time=time.perf_counter() - t0)


def _shape_fits(geom, p, opts, max_rebuild_error):
    """The shape fit, and a second start traversed the other way when the first would miss.

    The model is symmetric under reversing the margin (s -> 1 - s), but the fit is a
    nonconvex problem solved locally, and on hard margins its two traversals end in
    different local optima (on a turned *Drosophila* photograph whose hinges swap,
    1.61 % against 2.02 % of L).  When the fit's own rebuild at 2N lies farther than
    ``max_rebuild_error`` from the data, the margin is fitted again hinge to hinge the
    other way round (the same smoothing window: ``geom.window``) and the fit whose rebuild lies closer
    is kept.  Returns (fit, reversed?).
    """
    from wingopt.inverse.smoothing import smooth_margin
    slack = opts.chord_slack if opts.chord_slack is not None else 0.5 * max_rebuild_error
    kw = dict(segments=opts.segments, contrast=opts.contrast, fix_chord=slack,
              max_distance=MINIMAX_FRACTION * max_rebuild_error, minimax_rounds=opts.minimax_rounds)
    fit = fit_shape(geom, p, **kw)
    if not (opts.reverse_start and fit.largest > max_rebuild_error):
        return fit, False
    back = smooth_margin(geom.normalised.to_input(geom.data)[::-1], smoothing=geom.window,
                         samples=geom.s.size)
    other = fit_shape(back, p, **kw)
    log.info("shape fit: rebuild distance %.4g this way, %.4g the other way round", fit.largest, other.largest)
    flip = bool(other.converged and other.largest < fit.largest)
    kept = other if flip else fit
    return replace(kept, solves=fit.solves + other.solves, iterations=fit.iterations + other.iterations), flip


def _fit_in_frame(fit, geom, reversed_fit):
    """(theta (N,), nodes (N+1, 2), joint s, joint kappa) of a fit in ``geom``'s frame.

    A fit of the reversed margin lives in its own normalised frame (``fit.normalised``
    maps it to the input's, ``geom.normalised`` from there to ``geom``'s): its nodes are
    mapped back and traversed the other way, its angles follow from the mapped nodes, and
    kappa(s) becomes kappa(1 - s) (the same smoothing window gives the same smoothed length,
    so the length unit is the same).  Its first node is then the posterior end of that fit,
    within the chord slack of the anterior hinge: the rebuild is placed there
    (``info["anchor"]``).
    """
    sf, kf = fit.kappa_full()
    if not reversed_fit:
        return fit.theta, fit.xy, sf, kf
    xy = geom.normalised.from_input(fit.normalised.to_input(fit.xy))[::-1]
    d = np.diff(xy, axis=0)
    theta = np.arctan2(d[:, 1], d[:, 0])
    return theta, xy, (1.0 - sf)[::-1], kf[::-1]


def _estimate(geom, p, opts, max_rebuild_error: float = 0.02) -> StiffnessEstimate:
    """Run one method; ``success`` here only says the fit itself converged."""
    d = geom.chord
    conv, msg, nit = True, "fit converged", 0
    if opts.name == "shape":
        fit, reversed_fit = _shape_fits(geom, p, opts, max_rebuild_error)
        theta, xy, sf, kf = _fit_in_frame(fit, geom, reversed_fit)
        k = np.exp(np.interp(geom.s, sf, np.log(kf)))
        info = {"theta": theta, "fitted": xy, "alpha": fit.alpha, "misfit": fit.misfit,
                "noise": fit.noise, "kappa_max": fit.kappa_max, "cap_active": fit.active,
                "segments": opts.segments, "kappa_joints": (sf, kf), "solves": fit.solves,
                "fit_largest_distance": fit.largest, "minimax_refits": fit.minimax_refits,
                "reversed_fit": reversed_fit, "anchor": xy[0].copy()}
        conv, nit = fit.converged, fit.iterations
        msg = (("shape fit converged" if conv else "shape fit did not converge") + f" ({fit.message}"
               + ("; fitted hinge to hinge the other way round, whose rebuild lies closer" if reversed_fit else "")
               + ")")
    elif opts.name == "paper":
        k, info = _paper(geom, p, opts.kappa0, opts.dkappa0)
    elif opts.name == "closed":
        k, info = _closed(geom, p)
    elif opts.name == "lsq":
        k, info = _lsq(geom, p, nodes=opts.nodes, lam=opts.regularisation)
    else:
        k_init, _ = _lsq(geom, p, nodes=101, lam=None)
        kc, _ = _closed(geom, p)
        k_init = np.where(kc > 0, kc, k_init)
        k, info, conv = _output_ls(geom, p, k_init, nodes=opts.nodes, reg=opts.regularisation,
                                   profile=opts.profile)
        msg = "output fit converged" if conv else "IPOPT did not converge (estimate is the last iterate)"
    N, _ = moment_balance(geom, p)
    with np.errstate(invalid="ignore"):
        r = k * geom.dphi - N
    resid = float(np.sqrt(np.nanmean(r * r)))
    if not np.all(np.isfinite(k)):
        conv, msg = False, "kappa has non-finite values (division by phi' ~ 0)"
    return StiffnessEstimate(geom.s, k, opts.name, p, p * d, d, geom, residual=resid,
                             success=bool(conv), status=Status.SUCCESS if conv else Status.FIT_NOT_CONVERGED,
                             message=msg, nit=int(nit), info=info)


#: The forward solution of the returned kappa at twice the resolution must lie within this
#: fraction of ``max_rebuild_error`` of the fitted curve: closer to the fit than half the
#: allowed distance to the data, so that a passing rebuild is not an accident of resolution.
EQUILIBRIUM_FRACTION = 0.5


def _rebuild_scene(est: StiffnessEstimate):
    """The scene of the estimate: its kappa (pchip through the joint values), F = 1, p."""
    joints = est.info.get("kappa_joints")
    s, k = joints if joints is not None else (est.s, _positive(est.kappa))
    stiffness = Stiffness.from_samples(s, k, kind="pchip", name=f"inferred ({est.method})")
    return Scene(stiffness=stiffness, force=1.0, pressure=est.pressure)


def _with_rebuild(est: StiffnessEstimate) -> StiffnessEstimate:
    """Forward-solve the estimate on its fitted branch at another resolution and judge it."""
    geom = est.geometry
    fitted = est.info.get("fitted")
    theta = est.info.get("theta")
    if theta is not None:          # the fitted equilibrium selects the branch
        sf = (np.arange(theta.size) + 0.5) / theta.size
        segments = 2 * theta.size
    else:
        sf, theta, segments = geom.s, geom.phi, 400
    guess = lambda q: np.interp(q, sf, theta)  # noqa: E731
    scene = _rebuild_scene(est)
    shape = solve(scene, segments, initial=guess)
    if not shape.success:
        log.info("rebuild: warm start failed (%s); using the default branch search", shape.solver_status)
        shape = solve(scene, segments)
    # placed like the fit: at its first node (the anterior hinge, or where a fit of the
    # reversed margin put it; the model is translation invariant)
    xy = shape.points + np.asarray(est.info.get("anchor", (0.0, 0.0)), float)
    err = hausdorff(xy, geom.data)
    eq_err = float("nan")
    if fitted is not None:
        eq_err = hausdorff(xy, fitted)
    out = replace(est, rebuilt=geom.normalised.to_input(xy), rebuilt_normalised=xy, rebuild_error=err,
                  equilibrium_error=eq_err, branch=shape.branch, stable=shape.stable)
    where = f"rebuild {err:.2%} of L from the data (allowed {est.max_rebuild_error:.2%})"
    if not shape.success:
        return replace(out, success=False, status=Status.NOT_AN_EQUILIBRIUM,
                       message=f"the forward solve of the returned kappa failed ({shape.message}); {where}")
    eq_tol = EQUILIBRIUM_FRACTION * est.max_rebuild_error
    if np.isfinite(eq_err) and eq_err > eq_tol:
        return replace(out, success=False, status=Status.NOT_AN_EQUILIBRIUM,
                       message=(f"the fitted margin is not an equilibrium of the returned kappa at "
                                f"{segments} segments: the forward solve lies {eq_err:.2%} of L away "
                                f"(allowed {eq_tol:.2%}), on the {shape.branch} branch; {where}"))
    if not err <= est.max_rebuild_error:
        return replace(out, success=False, status=Status.REBUILD_MISS,
                       message=f"{where}: a miss ({shape.branch} branch, {_stability(shape.stable)})")
    others = _other_stable_wings(scene, shape, segments, eq_tol)
    out = replace(out, info={**out.info, "other_stable_wings": others})
    if shape.stable is False:
        return replace(out, success=True, status=Status.UNSTABLE_FIT,
                       message=(f"{where}; the fitted equilibrium is a saddle of its own kappa "
                                f"({shape.unstable_directions} unstable direction(s)) on the {shape.branch} branch"
                                + (f"; its kappa has {len(others)} stable wing(s) elsewhere, the nearest "
                                   f"{min(others):.1%} of L away" if others else "")))
    which = ("the only stable wing of the returned kappa" if not others else
             f"one of {len(others) + 1} stable wings of the returned kappa (the others "
             f"{', '.join(f'{d:.1%}' for d in others)} of L away)")
    return replace(out, success=True, status=Status.SUCCESS,
                   message=f"{where}; {which}" if shape.stable else
                   f"{where}; {_stability(shape.stable)} {shape.branch} equilibrium of the returned kappa")


def _other_stable_wings(scene, shape, segments, tol):
    """Distances (margin lengths) from ``shape`` to the other stable wings of its scene.

    For the pinned p = 0 model :func:`wingopt.equilibria` enumerates every equilibrium
    exactly (about 0.07 s at 400 segments), so the result can say whether the rebuild is
    *the* stable wing of its kappa; for pressure scenes the enumeration is a chord sweep
    that can miss branches, and the list is only what it found.
    """
    try:
        found = equilibria(scene, segments=segments)
    except (ValueError, RuntimeError) as exc:     # report, do not fail the estimate
        log.info("equilibria of the rebuilt kappa failed: %s", exc)
        return []
    dists = [hausdorff(sh.points, shape.points) for sh in found
             if sh.branch == "wing" and sh.stable and sh.success]
    return sorted(d for d in dists if d > tol)


def _stability(stable) -> str:
    return {True: "stable", False: "unstable", None: "stability not assessed"}[stable]


# ----------------------------------------------------------------------------- uncertainty
def stiffness_band(points, *, pressure: float = 0.0, method: str = "lsq", replicates: int = 30,
                   level: float = 0.9, seed: int = 0, geom: SmoothMargin | None = None,
                   **kwargs):
    """Bootstrap band on kappa(s) from contour noise.

    The smoothed margin plus resampled residuals (moving blocks of length
    ``max(1, 2 w / h)`` samples, w the smoothing width) makes each replicate;
    each is smoothed with the same width and re-inferred.

    Returns
    -------
    lo, hi : ndarray, shape (n,)
        Pointwise ``(1 - level)/2`` and ``(1 + level)/2`` quantiles.
    """
    pts = validate_points(points, "points")
    if geom is None:
        geom = smooth_margin(pts)
    norm = geom.normalised
    data = norm.points if geom.data is None else geom.data
    # smoothed curve at the data's own arc-length positions
    t = np.r_[0, np.cumsum(np.hypot(*np.diff(data, axis=0).T))]
    t /= t[-1]
    fit = np.column_stack([np.interp(t, geom.s, geom.x), np.interp(t, geom.s, geom.y)])
    res = data - fit
    res[0] = res[-1] = 0.0
    m = data.shape[0]
    block = max(1, int(round(2 * geom.width * m)))
    rng = np.random.default_rng(seed)
    kw = {k: v for k, v in kwargs.items() if k in ("nodes", "lam", "kappa0", "dkappa0") and v is not None}
    ks = []
    for _ in range(int(replicates)):
        starts = rng.integers(0, max(1, m - block), size=m // block + 1)
        idx = np.concatenate([np.arange(a, a + block) for a in starts])[:m]
        idx = np.clip(idx, 0, m - 1)
        rep = fit + res[idx]
        rep[0], rep[-1] = fit[0], fit[-1]
        try:
            g = smooth_margin(rep, smoothing=geom.window, samples=geom.s.size)
            e = _estimate(g, pressure, method_options(method), **kw)
            ks.append(np.interp(geom.s, g.s, e.kappa))
        except ValueError as exc:
            log.debug("bootstrap replicate failed: %s", exc)
    if not ks:
        raise ValueError("points: every bootstrap replicate failed")
    ks = np.asarray(ks)
    q = (1 - level) / 2
    return np.nanquantile(ks, q, axis=0), np.nanquantile(ks, 1 - q, axis=0)


# ----------------------------------------------------------------------------- tension
@dataclass(frozen=True)
class TensionStudy:
    """kappa >= 0 feasibility against total pressure.

    Attributes
    ----------
    totals : ndarray, shape (m,)
        Total pressures P = p d / F swept.
    violation : ndarray, shape (m,)
        Depth of the kappa >= 0 violation on the window (margin lengths): the
        largest sagitta of the stretches where ``N phi' < 0``.
    min_kappa : ndarray, shape (m,)
        Minimum of the closed-form kappa on the window.
    lsq_misfit : ndarray, shape (m,)
        Max moment residual ``|kappa phi' - N|`` of the constrained (kappa >= 0) fit.
    interval : tuple of float
        Total pressures where the violation depth stays within ``tolerance``
        (``pressure_interval(..., violation_tolerance="auto")``).
    strict_interval : tuple of float
        The closed form's exact interval (``violation_tolerance="strict"``; may be empty: (nan, nan)).
    lsq_interval : tuple of float
        The grid points where the constrained fit's misfit stays within ``tolerance``
        (the check of ``interval`` against method "lsq").
    tolerance, noise_tolerance, floor : float
        ``tolerance = max(noise_tolerance, floor)``; ``floor`` is the violation at P = 0.
    window : tuple of float
    """

    totals: np.ndarray
    violation: np.ndarray
    min_kappa: np.ndarray
    lsq_misfit: np.ndarray
    interval: tuple
    strict_interval: tuple
    lsq_interval: tuple
    tolerance: float
    noise_tolerance: float
    floor: float
    window: tuple
    chord: float


def _interval_from_constraints(geom, window, tol):
    """Exact interval of P with sgn(phi') N(P) >= -tol on the window."""
    N0, _ = moment_balance(geom, 0.0)
    Q = _pressure_Q(geom)
    d = geom.chord
    sel = (geom.s >= window[0]) & (geom.s <= window[1]) & (geom.dphi != 0)
    sg = np.sign(geom.dphi[sel])
    a = sg * Q[sel] / d
    b = -tol - sg * N0[sel]
    lo, hi = -np.inf, np.inf
    pos, neg, zer = a > 0, a < 0, a == 0
    if np.any(pos):
        lo = float(np.max(b[pos] / a[pos]))
    if np.any(neg):
        hi = float(np.min(b[neg] / a[neg]))
    if np.any(zer & (b > 0)) or lo > hi:
        return (float("nan"), float("nan"))
    return (lo, hi)


def _violation(geom, total, window):
    """Depth of the kappa >= 0 violation at total pressure ``total``.

    Points of the window where ``N phi' < 0`` (kappa would be negative) form
    stretches; a kappa >= 0 equilibrium can at best run straight across such a
    stretch, so its depth -- the largest distance of the stretch from the line
    joining its ends -- measures how far the shape is from being rebuildable.
    Returns the largest depth (margin lengths).
    """
    return float(_violations(geom, [total], window)[0])


def _violations(geom, totals, window):
    """:func:`_violation` for every total pressure of ``totals`` (array, same shape)."""
    totals = np.asarray(totals, dtype=float)
    N0, _ = moment_balance(geom, 0.0)
    Q = _pressure_Q(geom)
    N = N0[None, :] + (totals.ravel() / geom.chord)[:, None] * Q[None, :]
    sel = (geom.s >= window[0]) & (geom.s <= window[1])
    bad = sel[None, :] & (N * geom.dphi[None, :] < 0)
    out = np.zeros(bad.shape[0])
    n = geom.s.size
    x, y = geom.x, geom.y
    cache = {}
    for k in np.nonzero(bad.any(axis=1))[0]:
        edges = np.diff(np.r_[0, bad[k].astype(np.int8), 0])
        starts, stops = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
        depth = 0.0
        for a, b in zip(starts, stops):
            i, j = max(a - 1, 0), min(b, n - 1)
            dist = cache.get((i, j))
            if dist is None:
                px, py = x[i:j + 1], y[i:j + 1]
                ex, ey = px[-1] - px[0], py[-1] - py[0]
                ln = np.hypot(ex, ey)
                if ln <= 0:
                    dist = float(np.hypot(px - px[0], py - py[0]).max())
                else:
                    dist = float((np.abs(ex * (py - py[0]) - ey * (px - px[0])) / ln).max())
                cache[(i, j)] = dist
            depth = max(depth, dist)
        out[k] = depth
    return out.reshape(totals.shape)


def _depth_interval(geom, window, tol, grid=None):
    """Interval of total pressure around 0 where the violation depth stays <= tol."""
    grid = np.linspace(-2.0, 2.0, 401) if grid is None else np.asarray(grid, dtype=float)
    ok = _violations(geom, grid, window) <= tol
    i0 = int(np.argmin(np.abs(grid)))
    if not ok[i0]:
        return (float("nan"), float("nan"))

    def edge(direction):
        i = i0
        while 0 <= i + direction < grid.size and ok[i + direction]:
            i += direction
        if i + direction < 0 or i + direction >= grid.size:
            return -np.inf if direction < 0 else np.inf
        a, b = grid[i], grid[i + direction]        # a ok, b not ok: bisect
        for _ in range(30):
            m = 0.5 * (a + b)
            if _violation(geom, m, window) <= tol:
                a = m
            else:
                b = m
        return float(a)

    return (edge(-1), edge(1))


def _geom_for(points, smoothing, samples, min_width=0.0):
    if isinstance(points, SmoothMargin):
        return points
    return smooth_margin(validate_points(points, "points"), smoothing=smoothing, samples=samples,
                         min_width=min_width)


def _noise_tolerance(geom):
    return max(3.0 * geom.noise, 1e-6)


def pressure_interval(points, *, window=(0.05, 0.95), violation_tolerance="auto", smoothing="gcv",
                      samples: int = 401, min_width: float = 0.0):
    """Total pressures P = p |r(L)| / F for which a kappa >= 0 fit exists.

    At fixed shape the moment ``N = -y + (P / (2 d)) (|r - c|^2 - |c|^2)`` is
    affine in P, and kappa = N / phi' >= 0 at a point iff ``N phi' >= 0``.

    - ``violation_tolerance="strict"`` -- the closed form, exactly: every point of the
      window must satisfy ``sgn(phi') N >= -3 sigma`` (sigma the estimated contour
      noise, floor 1e-6).  Each point gives one linear inequality in P; the
      interval is their intersection.  Real outlines, which have small concave
      stretches (phi' y > 0) even at P = 0, give an empty interval.
    - ``violation_tolerance="auto"`` (default) -- by violation depth: the stretches where
      ``N phi' < 0`` can at best be rebuilt straight, so a kappa >= 0 fit exists
      to within the depth of those stretches (largest distance from the line
      joining their ends).  The interval is the connected range of P around 0
      whose depth does not exceed ``max(3 sigma, depth at P = 0) + 1e-3 max(d, 0.01)``,
      found on a grid over [-2, 2] and refined by bisection; +-inf where it
      reaches the grid ends.  On clean synthetic shapes it equals "strict".
    - a float: the depth tolerance in margin lengths.

    Parameters
    ----------
    points : array_like, shape (M, 2), or SmoothMargin
    window : (float, float)
        Arc-length window checked (the hinge ends are 0/0).
    violation_tolerance : "auto", "strict" or float
    smoothing, samples, min_width :
        Passed to :func:`wingopt.contour.smooth_margin`.

    Returns
    -------
    lo, hi : float
        Interval ends (``-inf``/``inf`` when unbounded; ``nan, nan`` when empty).
        p > 0 pushes the margin outward; P < 0 is tension.
    """
    geom = _geom_for(points, smoothing, samples, min_width)
    w = _check_window(window)
    ntol = _noise_tolerance(geom)
    if isinstance(violation_tolerance, str):
        if violation_tolerance == "strict":
            return _interval_from_constraints(geom, w, ntol)
        if violation_tolerance != "auto":
            raise ValueError(f"violation_tolerance must be 'auto', 'strict' or a float, got {violation_tolerance!r}")
        tol = _auto_depth_tolerance(geom, w)
    else:
        tol = float(violation_tolerance)
        if not np.isfinite(tol) or tol < 0:
            raise ValueError(f"violation_tolerance must be >= 0, got {violation_tolerance!r}")
    return _depth_interval(geom, w, tol)


def _auto_depth_tolerance(geom, w):
    return max(_noise_tolerance(geom), _violation(geom, 0.0, w)) + 1e-3 * max(geom.chord, 0.01)


def _check_window(window):
    try:
        a, b = (float(v) for v in window)
    except (TypeError, ValueError):
        raise TypeError("window must be a pair of floats (s0, s1)") from None
    if not (0 <= a < b <= 1):
        raise ValueError(f"window must satisfy 0 <= s0 < s1 <= 1, got {window!r}")
    return (a, b)


def tension_study(points, totals=None, *, window=(0.05, 0.95), smoothing="gcv",
                  samples: int = 401, lsq: bool = True) -> TensionStudy:
    """Sweep total pressure and check the kappa >= 0 interval two ways.

    Parameters
    ----------
    points : array_like, shape (M, 2), or SmoothMargin
    totals : array_like, optional
        Total pressures P = p d / F; default ``linspace(-0.4, 0.4, 81)``.

    Returns
    -------
    TensionStudy
    """
    geom = _geom_for(points, smoothing, samples)
    w = _check_window(window)
    totals = np.linspace(-0.4, 0.4, 81) if totals is None else np.asarray(totals, dtype=float)
    ntol = _noise_tolerance(geom)
    floor = _violation(geom, 0.0, w)
    tol = _auto_depth_tolerance(geom, w)
    sel = (geom.s >= w[0]) & (geom.s <= w[1])
    viol = _violations(geom, totals, w)
    mink = np.array([float(np.nanmin(_closed(geom, P / geom.chord)[0][sel])) for P in totals])
    if lsq:
        ks = _lsq_sweep(geom, totals / geom.chord, nodes=101)
        mis = np.array([float(np.max(np.abs(k * geom.dphi - moment_balance(geom, P / geom.chord)[0])[sel]))
                        for k, P in zip(ks, totals)])
    else:
        mis = np.full(totals.shape, np.nan)
    if lsq:
        mis0 = float(np.interp(0.0, totals, mis)) if totals.min() <= 0 <= totals.max() else 0.0
        ok = mis <= max(tol, mis0) * 1.5
        lsq_int = ((float(totals[ok].min()), float(totals[ok].max())) if ok.any()
                   else (float("nan"), float("nan")))
    else:
        lsq_int = (float("nan"), float("nan"))
    return TensionStudy(totals, viol, mink, mis,
                        _depth_interval(geom, w, tol), _interval_from_constraints(geom, w, ntol),
                        lsq_int, tol, ntol, floor, w, geom.chord)


# ----------------------------------------------------------------------------- synthetic shapes
def synthetic_margin(kappa, *, pressure: float = 0.0, points: int = 1000, phi0_guess=None,
                     rtol: float = 1e-10):
    """A margin shape from the independent shooting reference (F = 1, pinned-pinned).

    Uses :func:`wingopt.reference.shoot` (solve_ivp on the first-integral form,
    shooting on ``phi(0)``, and on the chord when p != 0).  Without
    ``phi0_guess`` the wing root (above the chord) with the smallest ``phi(0)``
    in (0, pi) is taken.

    Parameters
    ----------
    kappa : callable
        Vectorised ``s -> kappa(s)`` on [0, 1] (e.g. a :class:`wingopt.Stiffness`).
    pressure : float
        p L / F.
    points : int
        Number of output points M.

    Returns
    -------
    xy : ndarray, shape (M, 2)
        Points at uniform arc length, from (0, 0) to (d, 0).
    phi0 : float
        The shooting angle.
    """
    from wingopt.references import shoot, shoot_all_pinned

    if phi0_guess is None:
        wings = [r for r in shoot_all_pinned(kappa, 1.0, rtol=rtol, atol=rtol * 1e-2)
                 if r.success and 0 < r.phi0 < np.pi and r.is_wing]
        if not wings:
            raise ValueError("kappa: no wing-shaped equilibrium found by the phi(0) scan")
        phi0_guess = min(r.phi0 for r in wings)
    ref = shoot(kappa, force=1.0, pressure=pressure, guess={"phi0": phi0_guess}, rtol=rtol,
                atol=rtol * 1e-2, phi0_hint=phi0_guess)
    if not ref.success:
        raise ValueError(f"pressure: shooting with p = {pressure} did not converge ({ref.message})")
    ss = np.linspace(0, 1, int(points))
    x, y, _ = ref.sample(ss)
    xy = np.column_stack([x, y])
    xy[0] = 0.0
    return xy, float(ref.phi0)
