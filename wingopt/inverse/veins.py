"""Inference with veins: kappa(s) and the vein tensions t_i >= 0 together, from a margin and its
junctions.

The model (:mod:`wingopt.model.veins`): vein i meets the margin at s_i and pulls it towards its
anchor b_i with tension t_i, a point force f_i = t_i u_i, u_i = (b_i - r_i) / |b_i - r_i|.  With
pinned ends and no pressure the moment balance of [s, L] about r(s) is linear in the tensions,

    kappa phi' = N(s; t) = -y + sum_i t_i G_i(s),
    G_i(s) = lam_i (d - x) + H(s_i - s) [(x_i - x) u_iy - (y_i - y) u_ix],
    lam_i = -(x_i u_iy - y_i u_ix) / d,

so on the smoothed margin (x, y, phi') the unknowns (kappa at the nodes, t) enter one linear
least-squares problem: min |W (phi' P k - N(t))|^2 + lam |D k|^2, k >= 0, t >= 0 (NNLS on the
stacked system), the moment least squares of :mod:`wingopt.inverse.estimators.lsq` (``method="lsq"``)
with the tensions as extra columns.  The roughness weight lam follows the discrepancy
principle: the largest lam whose kappa-alone fit leaves a mean-square moment residual at most
the contour noise variance above the least one (the moment -y carries the noise of y); both
models use it.  Without the penalty
every t would fit exactly (kappa = N(t) / phi'); the penalty on kappa's roughness is what lets the
data choose t: a vein explains a kink of kappa phi' at its junction that kappa alone must bend for.

Anchors: the caller gives them.  :func:`anchors_from_landmarks` puts every vein's anchor at one
landmark (for the ml-morph *Drosophila* set, landmark 12: the basal-most vein landmark, on the
hinge cut, where the longitudinal veins converge; veins L2-L5 are nearly straight, so the line
from the junction to it follows the vein's direction, and the inner vein landmarks 7-11 sit on
crossveins and junctions that do not map one-to-one onto L2-L5).

Model choice: K-fold cross-validation over contiguous margin stretches (``folds`` blocks of s):
both models are fitted without a block and predict its moment balance; the lower summed squared
error wins (``VeinEstimate.preferred``).

Every estimate checks itself: kappa and the tensions are forward-solved together
(``Scene(veins=...)``, :func:`wingopt.solve`) and the rebuilt margin must lie within
``max_rebuild_error`` of the data (``REBUILD_MISS`` otherwise; ``NOT_CONVERGED`` when the solve
fails).  The kappa-alone fit of the same least squares is rebuilt the same way.

Tension bound (:func:`vein_pressure_interval`): the total pressures P with a kappa >= 0 fit, with
and without veins, by one rule: P is admitted when the least violation of sgn(phi') N >= 0 on
the window (minimised over 0 <= t_i <= ``tension_cap`` by a linear programme) does not exceed
the tolerance.
"""

from __future__ import annotations

import functools
import logging
import time
from dataclasses import dataclass, field
from types import SimpleNamespace

import casadi as ca
import numpy as np
from scipy.optimize import linprog, nnls

from wingopt.forward import solve
from wingopt.inverse.estimate import positive_kappa
from wingopt.inverse.estimators.lsq import LAMBDAS, gcv_lambda, moment_system, residual_weights
from wingopt.inverse.fit_problem import normal_equations, project_on_polygon, shape_nlp
from wingopt.inverse.junctions import project_onto_polyline
from wingopt.inverse.moment import moment_balance, pressure_moment
from wingopt.inverse.resolution import full_profile
from wingopt.inverse.smoothing import SmoothMargin, smooth_margin
from wingopt.model import Scene, Stiffness, Vein
from wingopt.results import Status, hausdorff
from wingopt.solvers.options import SolverOptions

__all__ = [
    "VeinEstimate",
    "infer_with_veins",
    "fitted_geometry",
    "ShapeVeinFit",
    "fit_shape_with_veins",
    "vein_moments",
    "anchors_from_landmarks",
    "vein_pressure_interval",
    "roughness",
]

log = logging.getLogger(__name__)


def vein_moments(geom, positions, anchors) -> np.ndarray:
    """Moment per unit tension of each vein, ``G`` of shape (n, k), on ``geom.s``.

    Parameters
    ----------
    geom : SmoothMargin
        Normalised coordinates (first point at the origin, chord along +x).
    positions : array_like, shape (k,)
        Junctions s/L on ``geom``'s arc.
    anchors : array_like, shape (k, 2)
        Anchors in the same normalised coordinates.

    Examples
    --------
    The true kappa and tension of a margin made by the forward model balance its moment,
    ``kappa phi' = -y + t G``, where kappa alone does not:

    >>> import numpy as np, wingopt
    >>> from wingopt.inverse.smoothing import smooth_margin
    >>> k = wingopt.Stiffness.gaussian_bumps(0.03, [(0.06, 0.3, 0.2), (0.04, 0.75, 0.2)])
    >>> plain = wingopt.solve(wingopt.Scene(stiffness=k))
    >>> b = (0.5 * plain.chord, 0.0)                       # one vein pulling at 2 F from mid-margin
    >>> vein = wingopt.Vein(s=0.5, anchor=b, tension=2.0)
    >>> pulled = wingopt.solve(wingopt.Scene(stiffness=k, veins=(vein,)), segments=200, initial=plain)
    >>> points = np.c_[pulled.x, pulled.y]
    >>> geom = smooth_margin(points)
    >>> anchors = geom.normalised.from_input(np.array([b]))
    >>> from wingopt.inverse.veins import vein_moments
    >>> G = vein_moments(geom, [0.5], anchors)
    >>> G.shape, float(G[0, 0]), float(G[-1, 0])
    ((401, 1), 0.0, 0.0)
    >>> balance = k(geom.s) * geom.dphi + geom.y
    >>> bool(np.max(np.abs(balance - 2.0 * G[:, 0])) < 0.01), bool(np.max(np.abs(balance)) > 0.1)
    (True, True)
    """
    s, x, y = geom.s, geom.x, geom.y
    d = float(x[-1])
    pos = np.asarray(positions, float).reshape(-1)
    b = np.asarray(anchors, float).reshape(-1, 2)
    if b.shape[0] != pos.size:
        raise ValueError(f"anchors ({b.shape[0]}) and positions ({pos.size}) differ in length")
    if np.any((pos <= 0) | (pos >= 1)):
        raise ValueError(f"positions must lie in (0, 1), got {pos}")
    G = np.empty((s.size, pos.size))
    for i, (si, bi) in enumerate(zip(pos, b)):
        xi, yi = np.interp(si, s, x), np.interp(si, s, y)
        u = bi - (xi, yi)
        nu = np.hypot(*u)
        if not nu > 0:
            raise ValueError(f"anchors: anchor {i} lies on its junction")
        u = u / nu
        lam = -(xi * u[1] - yi * u[0]) / d
        G[:, i] = lam * (d - x) + np.where(s < si, (xi - x) * u[1] - (yi - y) * u[0], 0.0)
    return G


def anchors_from_landmarks(geom, landmarks_input, number: int = 12, count: int = 4) -> np.ndarray:
    """``count`` copies of landmark ``number`` (1-based; input coordinates, the margin's) in
    ``geom``'s normalised coordinates: every vein anchored at that landmark.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.inverse.smoothing import smooth_margin
    >>> from wingopt.inverse.veins import anchors_from_landmarks
    >>> t = np.linspace(np.pi, 0, 200)
    >>> geom = smooth_margin(10 * np.c_[np.cos(t), np.sin(t)])      # radius 10: L = 10 pi
    >>> anchors = anchors_from_landmarks(geom, [[3.0, 4.0], [0.0, 0.0]], number=2, count=3)
    >>> anchors.shape, (anchors * np.pi * 10).round(3).tolist()[0]  # the centre, (10, 0) from the hinge
    ((3, 2), [10.0, 0.0])
    """
    lm = np.asarray(landmarks_input, float).reshape(-1, 2)
    if not 1 <= number <= lm.shape[0]:
        raise ValueError(f"number: landmark {number} out of range 1..{lm.shape[0]}")
    b = geom.normalised.from_input(lm[number - 1 : number])[0]
    return np.tile(b, (int(count), 1))


def fitted_geometry(estimate):
    """The shape fit's own curve as the geometry of the vein least squares.

    The default estimate (``method="shape"``) fits a 120-segment curve that is an exact discrete
    equilibrium of its kappa; its joints carry kappa_j = moment_j / curvature_j.  On real outlines
    the smoothed data have concave stretches where no kappa >= 0 balances the moment (the plain
    moment least squares then clips kappa to 0 and its rebuild collapses); the fitted curve has
    none, so the least squares with veins is posed on it: s = j / N, the nodes, the joint
    curvatures (theta_j - theta_{j-1}) N.  ``data`` is the estimate's; ``noise`` the larger of
    the estimate's contour noise and the RMS distance of the data from the fitted curve (the
    moment error the fit already accepts, which the roughness weight may spend).

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> from wingopt.inverse.smoothing import smooth_margin
    >>> k = wingopt.Stiffness.gaussian_bumps(0.03, [(0.06, 0.3, 0.2), (0.04, 0.75, 0.2)])
    >>> plain = wingopt.solve(wingopt.Scene(stiffness=k))
    >>> b = (0.5 * plain.chord, 0.0)                       # one vein pulling at 2 F from mid-margin
    >>> vein = wingopt.Vein(s=0.5, anchor=b, tension=2.0)
    >>> pulled = wingopt.solve(wingopt.Scene(stiffness=k, veins=(vein,)), segments=200, initial=plain)
    >>> points = np.c_[pulled.x, pulled.y]
    >>> geom = smooth_margin(points)
    >>> anchors = geom.normalised.from_input(np.array([b]))
    >>> est = wingopt.infer_stiffness(points, method=wingopt.inverse.ShapeSpace(segments=60), rebuild=False)
    >>> from wingopt.inverse.veins import fitted_geometry, infer_with_veins
    >>> fitted = fitted_geometry(est)
    >>> fitted.s.size, fitted.rule, bool(fitted.noise >= est.geometry.noise)
    (61, 'fitted curve', True)
    >>> ve = infer_with_veins(fitted, [0.5], anchors, rebuild=False)       # the vein fit posed on it
    >>> ve.preferred, bool(ve.tensions[0] > 0)
    ('veins', True)
    """
    xy = (estimate.info or {}).get("fitted")
    theta = (estimate.info or {}).get("theta")
    if xy is None or theta is None:
        raise ValueError("estimate: no fitted curve (use the default shape method)")
    xy = np.asarray(xy, float)
    theta = np.asarray(theta, float)
    n = theta.size
    s = np.linspace(0.0, 1.0, n + 1)
    dphi = np.r_[0.0, np.diff(theta) * n, 0.0]
    phi = np.r_[theta[0], 0.5 * (theta[1:] + theta[:-1]), theta[-1]]
    g = estimate.geometry
    dist = project_onto_polyline(xy, g.data)[1]
    noise = max(float(g.noise), float(np.sqrt(np.mean(dist**2))))
    return SimpleNamespace(
        s=s,
        x=xy[:, 0],
        y=xy[:, 1],
        phi=phi,
        dphi=dphi,
        ddphi=np.gradient(dphi, s),
        chord=float(xy[-1, 0]),
        noise=noise,
        data=g.data,
        normalised=g.normalised,
        width=g.width,
        rule="fitted curve",
    )


def roughness(s, kappa, window=(0.1, 0.9)) -> float:
    """Mean squared second derivative of log kappa over ``window`` (a kappa roughness).

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.inverse.veins import roughness
    >>> s = np.linspace(0, 1, 101)
    >>> round(roughness(s, np.exp(s)), 6), round(roughness(s, np.exp(s ** 2)), 6)   # (log kappa)'' = 0, 2
    (0.0, 4.0)
    """
    s = np.asarray(s, float)
    k = np.asarray(kappa, float)
    sel = (s >= window[0]) & (s <= window[1]) & np.isfinite(k) & (k > 0)
    if sel.sum() < 5:
        return float("nan")
    y = np.log(k[sel])
    h = np.diff(s[sel]).mean()
    return float(np.mean((np.diff(y, 2) / h**2) ** 2))


@dataclass(frozen=True)
class VeinEstimate:
    """kappa(s) and vein tensions inferred together, beside kappa alone from the same fit.

    Attributes
    ----------
    s : ndarray, shape (n,)
    kappa : ndarray, shape (n,)
        kappa / (F L^2) with the veins.
    tensions : ndarray, shape (k,)
        t_i / F.
    positions : ndarray, shape (k,)
        Junctions s/L.
    anchors : ndarray, shape (k, 2)
        Normalised coordinates.
    landmarks : tuple
    kappa_alone : ndarray, shape (n,)
        The same least squares with every t_i = 0.
    lam : float
        Roughness weight (discrepancy principle on the kappa-alone problem; used for both).
    cv_error, cv_error_alone : float
        Summed squared held-out moment error over the folds.
    preferred : str
        ``"veins"`` or ``"kappa alone"`` (lower CV error).
    rebuild_error, rebuild_error_alone : float
        Hausdorff distance (margin lengths) of each forward solve from the data.
    rebuilt, rebuilt_alone : ndarray or None
        The forward solutions (normalised coordinates).
    success : bool
        The vein fit's rebuild (with its veins) within ``max_rebuild_error``.
    status : Status
    message : str
    max_rebuild_error : float
    geometry : SmoothMargin
    wall_time : float

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> from wingopt.inverse.smoothing import smooth_margin
    >>> k = wingopt.Stiffness.gaussian_bumps(0.03, [(0.06, 0.3, 0.2), (0.04, 0.75, 0.2)])
    >>> plain = wingopt.solve(wingopt.Scene(stiffness=k))
    >>> b = (0.5 * plain.chord, 0.0)                       # one vein pulling at 2 F from mid-margin
    >>> vein = wingopt.Vein(s=0.5, anchor=b, tension=2.0)
    >>> pulled = wingopt.solve(wingopt.Scene(stiffness=k, veins=(vein,)), segments=200, initial=plain)
    >>> points = np.c_[pulled.x, pulled.y]
    >>> geom = smooth_margin(points)
    >>> anchors = geom.normalised.from_input(np.array([b]))
    >>> from wingopt.inverse.veins import infer_with_veins
    >>> ve = infer_with_veins(geom, [0.5], anchors)
    >>> ve.status.name, ve.preferred, bool(ve.rebuild_error < ve.rebuild_error_alone)
    ('SUCCESS', 'veins', True)
    >>> (fitted,) = ve.veins()                              # as wingopt.Vein objects
    >>> fitted.s, bool(1.0 < fitted.tension < 3.0)
    (0.5, True)
    """

    s: np.ndarray
    kappa: np.ndarray
    tensions: np.ndarray
    positions: np.ndarray
    anchors: np.ndarray
    landmarks: tuple
    kappa_alone: np.ndarray
    lam: float
    cv_error: float
    cv_error_alone: float
    preferred: str
    rebuild_error: float
    rebuild_error_alone: float
    rebuilt: np.ndarray | None
    rebuilt_alone: np.ndarray | None
    success: bool
    status: Status
    message: str
    max_rebuild_error: float
    geometry: object = field(repr=False, default=None)
    wall_time: float = float("nan")

    def veins(self):
        """The fitted veins as :class:`wingopt.Vein` objects (scene units: L = 1, F = 1)."""
        return tuple(
            Vein(s=float(p), anchor=(float(a[0]), float(a[1])), tension=float(t))
            for p, a, t in zip(self.positions, self.anchors, self.tensions)
        )


def _system(geom, positions, anchors, nodes):
    A, b, D, tn, P = moment_system(geom, 0.0, nodes)
    G = residual_weights(geom)[:, None] * vein_moments(geom, positions, anchors)
    return A, b, D, tn, P, G


def _fit(A, b, D, G, lam, rows=None):
    """NNLS of the stacked system; returns (kappa nodes, tensions)."""
    if rows is not None:
        A, b, G = A[rows], b[rows], G[rows]
    M = np.hstack([A, -G])
    Dz = np.hstack([D, np.zeros((D.shape[0], G.shape[1]))])
    Aa = np.vstack([M, np.sqrt(lam) * Dz])
    ba = np.r_[b, np.zeros(D.shape[0])]
    x = nnls(Aa, ba, maxiter=50 * Aa.shape[1])[0]
    return x[: A.shape[1]], x[A.shape[1] :]


def _discrepancy_lambda(A, b, D, G, geom, lams):
    """The roughness weight: the largest of ``lams`` whose kappa-alone fit leaves a moment
    residual (weighted RSS, i.e. the mean square over s) no more than the contour noise variance
    sigma^2 above the smallest lam's (the moment -y carries the noise of y)."""
    sigma2 = max(float(geom.noise), 1e-5) ** 2
    best, floor = None, None
    for lam in np.sort(np.asarray(lams, float)):
        k, _ = _fit(A, b, D, G[:, :0], lam)
        r = A @ k - b
        floor = float(r @ r) if floor is None else floor
        if float(r @ r) <= floor + sigma2:
            best = float(lam)
        else:
            break
    if best is None:
        return gcv_lambda(A, b, D, lams)[0], "gcv"
    return best, "discrepancy"


def _cv(A, b, D, G, lam, folds):
    n = A.shape[0]
    edges = np.linspace(0, n, int(folds) + 1).round().astype(int)
    err = 0.0
    for f in range(int(folds)):
        held = np.zeros(n, bool)
        held[edges[f] : edges[f + 1]] = True
        k, t = _fit(A, b, D, G, lam, rows=~held)
        r = A[held] @ k - G[held] @ t - b[held]
        err += float(r @ r)
    return err


def _rebuild(geom, tn, kn, veins):
    """Forward solve of (kappa, veins) on the data's branch; (points, hausdorff, shape)."""
    st = Stiffness.from_samples(tn, positive_kappa(kn), kind="pchip", name="inferred (veins lsq)")
    scene = Scene(stiffness=st, veins=tuple(veins)) if veins else Scene(stiffness=st)
    guess = lambda q: np.interp(q, geom.s, geom.phi)  # noqa: E731
    shape = solve(scene, 240, initial=guess)
    if not shape.success:
        shape = solve(scene, 240)
    if not shape.success:
        return None, float("nan"), shape
    xy = np.asarray(shape.points, float)
    return xy, float(hausdorff(xy, geom.data)), shape


def infer_with_veins(
    points,
    positions,
    anchors,
    *,
    landmarks=None,
    smoothing="gcv",
    min_width: float = 0.0,
    nodes: int = 101,
    lam=None,
    folds: int = 5,
    max_rebuild_error: float = 0.02,
    rebuild: bool = True,
) -> VeinEstimate:
    """Fit kappa(s) and tensions t_i >= 0 together (see the module docstring).

    Parameters
    ----------
    points : array_like, shape (M, 2), SmoothMargin, or a :func:`fitted_geometry`
        The margin, anterior hinge first (or its smoothing, or the shape fit's curve).
    positions : array_like, shape (k,)
        Junctions s/L on the smoothed margin (``s_kappa`` of
        :func:`wingopt.inverse.junctions.junction_table`).
    anchors : array_like, shape (k, 2)
        Anchors in the smoothed margin's normalised coordinates
        (:func:`anchors_from_landmarks`).
    landmarks : sequence of int, optional
        Labels of the veins (default 1..k).
    smoothing, min_width :
        As for :func:`wingopt.infer_stiffness` (ignored for a SmoothMargin).
    nodes : int
        kappa nodes (piecewise linear).
    lam : float, optional
        Roughness weight (default: the discrepancy principle, module docstring).
    folds : int
        Cross-validation blocks.
    max_rebuild_error : float
        Allowed rebuild distance (margin lengths).
    rebuild : bool
        Forward-solve both fits (the self-check; False leaves ``success`` False with status
        ``FIT_NOT_CONVERGED`` and says so).

    Returns
    -------
    VeinEstimate

    Examples
    --------
    A margin pulled by one vein at 2 F: the fit finds a tension of the right size, the
    cross-validation prefers the veins, and the fit with its vein rebuilds within 1e-4 L:

    >>> import numpy as np, wingopt
    >>> from wingopt.inverse.smoothing import smooth_margin
    >>> k = wingopt.Stiffness.gaussian_bumps(0.03, [(0.06, 0.3, 0.2), (0.04, 0.75, 0.2)])
    >>> plain = wingopt.solve(wingopt.Scene(stiffness=k))
    >>> b = (0.5 * plain.chord, 0.0)                       # one vein pulling at 2 F from mid-margin
    >>> vein = wingopt.Vein(s=0.5, anchor=b, tension=2.0)
    >>> pulled = wingopt.solve(wingopt.Scene(stiffness=k, veins=(vein,)), segments=200, initial=plain)
    >>> points = np.c_[pulled.x, pulled.y]
    >>> geom = smooth_margin(points)
    >>> anchors = geom.normalised.from_input(np.array([b]))
    >>> from wingopt.inverse.veins import infer_with_veins
    >>> ve = infer_with_veins(geom, [0.5], anchors)
    >>> ve.success, ve.preferred, bool(1.0 < ve.tensions[0] < 3.0), bool(ve.rebuild_error < 1e-4)
    (True, 'veins', True, True)
    """
    t0 = time.perf_counter()
    if isinstance(points, SmoothMargin) or hasattr(points, "dphi"):
        geom = points
    else:
        geom = smooth_margin(np.asarray(points, float), smoothing=smoothing, min_width=min_width)
    pos = np.asarray(positions, float).reshape(-1)
    anc = np.asarray(anchors, float).reshape(-1, 2)
    labels = (
        tuple(range(1, pos.size + 1)) if landmarks is None else tuple(int(v) for v in landmarks)
    )
    if len(labels) != pos.size:
        raise ValueError(f"landmarks ({len(labels)}) and positions ({pos.size}) differ in length")
    A, b, D, tn, P, G = _system(geom, pos, anc, nodes)
    lam_rule = "user"
    if lam is None:
        lam, lam_rule = _discrepancy_lambda(A, b, D, G, geom, LAMBDAS)
    lam = float(lam)
    kv, tv = _fit(A, b, D, G, lam)
    k0, _ = _fit(A, b, D, G[:, :0], lam)
    cv = _cv(A, b, D, G, lam, folds)
    cv0 = _cv(A, b, D, G[:, :0], lam, folds)
    preferred = "veins" if cv < cv0 else "kappa alone"
    veins = [
        Vein(s=float(p), anchor=(float(a[0]), float(a[1])), tension=float(t))
        for p, a, t in zip(pos, anc, tv)
        if t > 0
    ]
    rb = rb0 = None
    err = err0 = float("nan")
    if rebuild:
        rb, err, shape = _rebuild(geom, tn, kv, veins)
        rb0, err0, _ = _rebuild(geom, tn, k0, [])
        if rb is None:
            status, ok = Status.NOT_CONVERGED, False
            msg = f"the forward solve of kappa with its veins failed ({shape.message})"
        elif err <= max_rebuild_error:
            status, ok = Status.SUCCESS, True
            msg = (
                f"rebuild with {len(veins)} pulling vein(s) {err:.2%} of L from the data "
                f"(allowed {max_rebuild_error:.2%}); kappa alone {err0:.2%}"
            )
        else:
            status, ok = Status.REBUILD_MISS, False
            msg = (
                f"rebuild with {len(veins)} pulling vein(s) {err:.2%} of L from the data: a miss "
                f"(allowed {max_rebuild_error:.2%}); kappa alone {err0:.2%}"
            )
    else:
        status, ok, msg = Status.FIT_NOT_CONVERGED, False, "not rebuilt (rebuild=False): unchecked"
    return VeinEstimate(
        geom.s,
        P @ kv,
        tv,
        pos,
        anc,
        labels,
        P @ k0,
        lam,
        cv,
        cv0,
        preferred,
        err,
        err0,
        rb,
        rb0,
        ok,
        status,
        msg,
        float(max_rebuild_error),
        geom,
        time.perf_counter() - t0,
    )


def _least_violation(sg, N0, Q, d, G, P, cap):
    """min over 0 <= t <= cap of max_j (-(sg_j N_j(P, t)))_+ (a linear programme)."""
    base = sg * (N0 + P * Q / d)
    k = G.shape[1]
    if k == 0:
        return float(max(0.0, np.max(-base)))
    # variables (t_1..t_k, v): minimise v s.t. -(base + sg G t) <= v, 0 <= t <= cap, v >= 0
    A_ub = np.hstack([-(sg[:, None] * G), -np.ones((sg.size, 1))])
    res = linprog(
        np.r_[np.zeros(k), 1.0],
        A_ub=A_ub,
        b_ub=base,
        bounds=[(0.0, cap)] * k + [(0.0, None)],
        method="highs",
    )
    return float(res.x[-1]) if res.status == 0 else float(max(0.0, np.max(-base)))


def vein_pressure_interval(
    geom,
    positions,
    anchors,
    *,
    window=(0.05, 0.95),
    tension_cap: float = 1.0,
    totals=None,
    tolerance=None,
):
    """Total pressures P admitting kappa >= 0, without and with veins, by one rule.

    P is admitted when the least violation ``max_j (-sgn(phi'_j) N_j)_+`` over the window (with
    veins: minimised over 0 <= t_i <= ``tension_cap``) is at most ``tolerance`` (default: the
    violation at P = 0 without veins plus 3 noise sigmas).  Scanned on ``totals`` (default
    -2..2 in steps of 0.02); the admitted connected range around the best P is returned.

    Returns
    -------
    dict
        ``alone``: (lo, hi), ``veins``: (lo, hi), ``tolerance``, ``totals``, and the violation
        curves ``violation_alone`` and ``violation_veins``.  An end at the scan's edge is +-inf.

    Examples
    --------
    With the veins the admitted range contains the one without:

    >>> import numpy as np, wingopt
    >>> from wingopt.inverse.smoothing import smooth_margin
    >>> k = wingopt.Stiffness.gaussian_bumps(0.03, [(0.06, 0.3, 0.2), (0.04, 0.75, 0.2)])
    >>> plain = wingopt.solve(wingopt.Scene(stiffness=k))
    >>> b = (0.5 * plain.chord, 0.0)                       # one vein pulling at 2 F from mid-margin
    >>> vein = wingopt.Vein(s=0.5, anchor=b, tension=2.0)
    >>> pulled = wingopt.solve(wingopt.Scene(stiffness=k, veins=(vein,)), segments=200, initial=plain)
    >>> points = np.c_[pulled.x, pulled.y]
    >>> geom = smooth_margin(points)
    >>> anchors = geom.normalised.from_input(np.array([b]))
    >>> from wingopt.inverse.veins import vein_pressure_interval
    >>> out = vein_pressure_interval(geom, [0.5], anchors, totals=np.round(np.arange(-2, 1.01, 0.1), 10))
    >>> out["alone"], out["veins"]
    ((-1.8, inf), (-1.8, inf))
    >>> bool(np.all(out["violation_veins"] <= out["violation_alone"] + 1e-12))
    True
    """
    s = geom.s
    sel = (s >= window[0]) & (s <= window[1]) & (geom.dphi != 0)
    sg = np.sign(geom.dphi[sel])
    N0, _ = moment_balance(geom, 0.0)
    Q = pressure_moment(geom)
    d = geom.chord
    G = vein_moments(geom, positions, anchors)[sel]
    P = (
        np.round(np.arange(-2.0, 2.0 + 1e-9, 0.02), 10)
        if totals is None
        else np.asarray(totals, float)
    )
    v0 = np.array([_least_violation(sg, N0[sel], Q[sel], d, G[:, :0], p, tension_cap) for p in P])
    v1 = np.array([_least_violation(sg, N0[sel], Q[sel], d, G, p, tension_cap) for p in P])
    tol = (
        _least_violation(sg, N0[sel], Q[sel], d, G[:, :0], 0.0, tension_cap) + 3 * geom.noise
        if tolerance is None
        else float(tolerance)
    )

    def interval(v):
        ok = v <= tol + 1e-12
        if not ok.any():
            return (float("nan"), float("nan"))
        i0 = int(np.argmin(np.where(ok, np.abs(P), np.inf)))
        lo = i0
        while lo > 0 and ok[lo - 1]:
            lo -= 1
        hi = i0
        while hi < P.size - 1 and ok[hi + 1]:
            hi += 1
        return (-np.inf if lo == 0 else float(P[lo]), np.inf if hi == P.size - 1 else float(P[hi]))

    return {
        "alone": interval(v0),
        "veins": interval(v1),
        "tolerance": tol,
        "totals": P,
        "violation_alone": v0,
        "violation_veins": v1,
        "tension_cap": float(tension_cap),
    }


# ----------------------------------------------------------------------------- shape space with veins
@functools.lru_cache(maxsize=8)
def _vein_nlp(N: int, junction_segments: tuple):
    """The shape fit's data term and log-kappa penalty (:func:`wingopt.inverse.fit_problem.shape_nlp`) on the
    equilibrium itself: w = [theta (N), x, y (N+1), u (N-1), t (k)] with u = log kappa at the joints
    and the discrete first integral with veins as the constraint,

        exp(u_j) (theta_j - theta_{j-1}) / h = M_j(t) = -y_j + sum_i t_i G_ij(r),

    so a curve is admitted exactly when it is an equilibrium of (kappa, t): where the veins turn
    the moment's sign the curvature turns with it (an inflection), which the shape fit's
    one-signed formulation cannot express.  Parameters beyond the fit's: per vein its position on
    its segment and its anchor (3 k values)."""
    k = len(junction_segments)
    v = shape_nlp(N, ca.MX)
    th, x, y, u = v["theta"], v["x"], v["y"], v["u"]
    t = ca.MX.sym("t", k)
    w = ca.vertcat(th, x, y, u, t)
    inv2s2, alpha_u, alpha_t = (ca.MX.sym(n) for n in ("inv2s2", "alpha_u", "alpha_t"))
    vp = ca.MX.sym("vp", 3 * k)  # per vein: weight on its segment, anchor x, y
    P = ca.vertcat(
        v["data"], v["c0"], inv2s2, alpha_u, alpha_t, v["p"], vp
    )  # the fit's, then the veins'
    mis = v["misfit"]
    f = mis * inv2s2 + alpha_u * v["roughness"] + alpha_t * v["bending"]
    h = 1.0 / N
    xj, yj = x[1:N], y[1:N]
    M = -yj
    sj = np.arange(1, N) / N
    for i, seg in enumerate(junction_segments):
        wv, ax, ay = vp[3 * i], vp[3 * i + 1], vp[3 * i + 2]
        xi = (1 - wv) * x[seg] + wv * x[seg + 1]
        yi = (1 - wv) * y[seg] + wv * y[seg + 1]
        nrm = ca.sqrt((ax - xi) ** 2 + (ay - yi) ** 2)
        ux, uy = (ax - xi) / nrm, (ay - yi) / nrm
        lam = -(xi * uy - yi * ux) / x[N]
        before = ca.DM((sj < (seg + 0.5) / N).astype(float))  # joints proximal of the junction
        G = lam * (x[N] - xj) + before * ((xi - xj) * uy - (yi - yj) * ux)
        M = M + t[i] * G
    g = ca.vertcat(v["kinematics"], ca.exp(u) * (th[1:] - th[:-1]) / h - M)
    opts = SolverOptions(optimality_tolerance=1e-9, max_iterations=1000).ipopt(
        acceptable_tol=1e-6, constr_viol_tol=1e-8, mu_strategy="adaptive", bound_relax_factor=0.0
    )
    solver = ca.nlpsol("shapefit_veins", "ipopt", {"x": w, "p": P, "f": f, "g": g}, opts)
    aux = ca.Function("aux_veins", [w, P], [mis, M])
    return solver, aux


@dataclass(frozen=True)
class ShapeVeinFit:
    """The shape fit refitted with vein tensions (:func:`fit_shape_with_veins`).

    Attributes
    ----------
    s, kappa : ndarray, shape (N-1,)
        Joint positions and kappa of the fit with veins (an exact discrete equilibrium with them).
    kappa_alone : ndarray, shape (N-1,)
        The same NLP with every t = 0 (from the same start, same alpha).
    tensions : ndarray, shape (k,)
    positions, anchors, landmarks :
        The veins.
    misfit, misfit_alone : float
        RMS data-to-curve distance (L units) with and without veins.
    delta_aic : float
        N ln(misfit^2 / misfit_alone^2) + 2 k (N the segments: the fit's resolution, as the
        number of independent observations); < 0 prefers the veins.
    preferred : str
    rebuild_error : float
        Hausdorff distance of the forward solve with the veins from the data.
    rebuilt : ndarray or None
    success : bool
        Converged, kappa > 0, and the rebuild within ``max_rebuild_error``.
    status : Status
    message : str

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> from wingopt.inverse.smoothing import smooth_margin
    >>> k = wingopt.Stiffness.gaussian_bumps(0.03, [(0.06, 0.3, 0.2), (0.04, 0.75, 0.2)])
    >>> plain = wingopt.solve(wingopt.Scene(stiffness=k))
    >>> b = (0.5 * plain.chord, 0.0)                       # one vein pulling at 2 F from mid-margin
    >>> vein = wingopt.Vein(s=0.5, anchor=b, tension=2.0)
    >>> pulled = wingopt.solve(wingopt.Scene(stiffness=k, veins=(vein,)), segments=200, initial=plain)
    >>> points = np.c_[pulled.x, pulled.y]
    >>> geom = smooth_margin(points)
    >>> anchors = geom.normalised.from_input(np.array([b]))
    >>> est = wingopt.infer_stiffness(points, method=wingopt.inverse.ShapeSpace(segments=60), rebuild=False)
    >>> from wingopt.inverse.veins import fit_shape_with_veins
    >>> fit = fit_shape_with_veins(est, [0.5], anchors, tension_cap=6.0)
    >>> fit.status.name, fit.kappa.shape, bool(fit.misfit <= fit.misfit_alone), bool(fit.delta_aic < 0)
    ('SUCCESS', (59,), True, True)
    """

    s: np.ndarray
    kappa: np.ndarray
    kappa_alone: np.ndarray
    tensions: np.ndarray
    positions: np.ndarray
    anchors: np.ndarray
    landmarks: tuple
    misfit: float
    misfit_alone: float
    delta_aic: float
    preferred: str
    rebuild_error: float
    rebuilt: np.ndarray | None
    success: bool
    status: Status
    message: str
    max_rebuild_error: float = 0.02
    wall_time: float = float("nan")


def fit_shape_with_veins(
    estimate,
    positions,
    anchors,
    *,
    landmarks=None,
    tension_cap: float = 1.0,
    max_rebuild_error: float = 0.02,
) -> ShapeVeinFit:
    """Refit the default estimate's shape with vein tensions 0 <= t_i <= ``tension_cap`` (F).

    The shape-space fit of :mod:`wingopt.inverse.fit` posed on the equilibrium with veins
    (``_vein_nlp``): any discrete curve with kappa_j dtheta_j / h = M_j(t), M_j(t) = -y_j +
    sum_i t_i G_ij, is an exact equilibrium of (kappa, t), inflections included where the veins
    turn the moment's sign, so the veins enlarge the set of margins the model reaches.  Same data
    term, noise, alpha, kappa range and resolution as ``estimate`` (its ``info``); the start is
    its fitted curve with t = 0; the comparison fit is the same NLP with t fixed at 0.  The fit
    with veins is forward-solved with
    them (``Scene(veins=...)``) and must rebuild within ``max_rebuild_error``.

    Parameters
    ----------
    estimate : StiffnessEstimate
        Of the default method (``info`` has ``theta``, ``fitted``, ``alpha``, ``noise``,
        ``kappa_max``).
    positions : array_like, shape (k,)
        Junctions s/L on the estimate's arc.
    anchors : array_like, shape (k, 2)
        Normalised coordinates (:func:`anchors_from_landmarks`).

    Returns
    -------
    ShapeVeinFit

    Examples
    --------
    A margin pulled by one vein at 2 F, refitted from the default estimate:

    >>> import numpy as np, wingopt
    >>> from wingopt.inverse.smoothing import smooth_margin
    >>> k = wingopt.Stiffness.gaussian_bumps(0.03, [(0.06, 0.3, 0.2), (0.04, 0.75, 0.2)])
    >>> plain = wingopt.solve(wingopt.Scene(stiffness=k))
    >>> b = (0.5 * plain.chord, 0.0)                       # one vein pulling at 2 F from mid-margin
    >>> vein = wingopt.Vein(s=0.5, anchor=b, tension=2.0)
    >>> pulled = wingopt.solve(wingopt.Scene(stiffness=k, veins=(vein,)), segments=200, initial=plain)
    >>> points = np.c_[pulled.x, pulled.y]
    >>> geom = smooth_margin(points)
    >>> anchors = geom.normalised.from_input(np.array([b]))
    >>> est = wingopt.infer_stiffness(points, method=wingopt.inverse.ShapeSpace(segments=60), rebuild=False)
    >>> from wingopt.inverse.veins import fit_shape_with_veins
    >>> fit = fit_shape_with_veins(est, [0.5], anchors, tension_cap=6.0)
    >>> fit.success, fit.preferred, bool(1.0 < fit.tensions[0] < 3.0), bool(fit.rebuild_error < 1e-3)
    (True, 'veins', True, True)
    """
    t0 = time.perf_counter()
    info = estimate.info or {}
    need = ("theta", "fitted", "alpha", "noise", "kappa_max")
    if any(info.get(key) is None for key in need):
        raise ValueError(f"estimate: needs the shape method's info ({', '.join(need)})")
    theta0 = np.asarray(info["theta"], float)
    N = theta0.size
    pos = np.asarray(positions, float).reshape(-1)
    anc = np.asarray(anchors, float).reshape(-1, 2)
    k = pos.size
    if anc.shape[0] != k or np.any((pos <= 0) | (pos >= 1)):
        raise ValueError("positions must lie in (0, 1) and match anchors in number")
    labels = tuple(range(1, k + 1)) if landmarks is None else tuple(int(v) for v in landmarks)
    segs = tuple(int(min(np.floor(p * N), N - 1)) for p in pos)
    wts = np.array([p * N - sg for p, sg in zip(pos, segs)])
    vp = np.ravel(np.column_stack([wts, anc]))
    d = np.asarray(estimate.geometry.data, float)
    sd = project_on_polygon(np.asarray(info["fitted"], float), d)
    ne = normal_equations(N, d, sd)
    sigma = float(info["noise"])
    contrast = 100.0
    kmax = float(info["kappa_max"])
    solver, aux = _vein_nlp(N, segs)
    par = np.r_[
        ne[0], ne[1], ne[2], ne[3], ne[4], 1.0 / (2 * sigma**2), float(info["alpha"]), 0.0, 0.0, vp
    ]
    inf = np.inf
    nw = 3 * N + 2 + (N - 1)
    lbx, ubx = -inf * np.ones(nw), inf * np.ones(nw)
    lbx[:N], ubx[:N] = -np.pi, np.pi
    lbx[N] = ubx[N] = 0.0  # x_0
    lbx[2 * N + 1] = ubx[2 * N + 1] = 0.0  # y_0
    lbx[3 * N + 1] = ubx[3 * N + 1] = 0.0  # y_N
    lbx[3 * N + 2 :], ubx[3 * N + 2 :] = np.log(kmax / contrast**2), np.log(kmax)
    lbg = ubg = np.zeros(2 * N + (N - 1))
    xy0 = np.asarray(info["fitted"], float)
    with np.errstate(divide="ignore", invalid="ignore"):
        k0 = -xy0[1:N, 1] / (np.diff(theta0) * N)
    k0 = np.clip(np.where(np.isfinite(k0) & (k0 > 0), k0, kmax), kmax / contrast**2, kmax)
    w0 = np.r_[theta0, xy0[:, 0], xy0[:, 1], np.log(k0), np.zeros(k)]

    def run(cap):
        lo, hi = np.r_[lbx, np.zeros(k)], np.r_[ubx, np.full(k, cap)]
        sol = solver(x0=np.clip(w0, lo, hi), p=par, lbx=lo, ubx=hi, lbg=lbg, ubg=ubg)
        st = solver.stats()
        wv = np.asarray(sol["x"]).ravel()
        mis, M = (np.asarray(v).ravel() for v in aux(wv, par))
        kap = np.exp(wv[3 * N + 2 : 3 * N + 2 + N - 1])
        ok = bool(st.get("success")) or st.get("return_status") == "Solved_To_Acceptable_Level"
        return wv, float(np.sqrt(max(mis.item(), 0.0))), kap, ok, st.get("return_status")

    wv, mis_v, kap_v, ok_v, why_v = run(float(tension_cap))
    _, mis_0, kap_0, ok_0, _ = run(0.0)
    tens = np.clip(wv[-k:], 0.0, None)
    tens[tens < 1e-6 * max(float(tension_cap), 1e-12)] = 0.0  # interior-point residue of t = 0
    dAIC = float(N * np.log(max(mis_v, 1e-300) ** 2 / max(mis_0, 1e-300) ** 2) + 2 * k)
    preferred = "veins" if dAIC < 0 else "kappa alone"
    sj = np.arange(1, N) / N
    good = ok_v and bool(np.all(np.isfinite(kap_v)) and np.all(kap_v > 0))
    err, rb = float("nan"), None
    if good:
        s_f, k_f = full_profile(sj, kap_v)
        veins = tuple(
            Vein(s=float(p), anchor=(float(a[0]), float(a[1])), tension=float(t))
            for p, a, t in zip(pos, anc, tens)
            if t > 0
        )
        scene = Scene(
            stiffness=Stiffness.from_samples(s_f, k_f, kind="pchip", name="shape fit with veins"),
            veins=veins,
        )
        th = wv[:N]
        sm = (np.arange(N) + 0.5) / N
        shape = solve(scene, 2 * N, initial=lambda s: np.interp(s, sm, th))
        if shape.success:
            rb = np.asarray(shape.points, float)
            err = float(hausdorff(rb, d))
    if not good:
        status, success = Status.FIT_NOT_CONVERGED, False
        msg = f"the fit with veins did not converge to kappa > 0 ({why_v})"
    elif rb is None:
        status, success = Status.NOT_CONVERGED, False
        msg = "the forward solve of kappa with its veins failed"
    elif err <= max_rebuild_error:
        status, success = Status.SUCCESS, True
        msg = (
            f"misfit {mis_v:.3g} L with veins, {mis_0:.3g} L without (delta AIC {dAIC:+.3g}); "
            f"rebuild with the veins {err:.2%} of L (allowed {max_rebuild_error:.2%})"
        )
    else:
        status, success = Status.REBUILD_MISS, False
        msg = (
            f"rebuild with the veins {err:.2%} of L from the data: a miss (allowed "
            f"{max_rebuild_error:.2%})"
        )
    return ShapeVeinFit(
        sj,
        kap_v,
        kap_0,
        tens,
        pos,
        anc,
        labels,
        mis_v,
        mis_0 if ok_0 else float("nan"),
        dAIC,
        preferred,
        err,
        rb,
        success,
        status,
        msg,
        float(max_rebuild_error),
        time.perf_counter() - t0,
    )
