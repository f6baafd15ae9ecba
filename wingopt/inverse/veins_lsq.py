"""The moment least squares with veins: kappa(s) and the tensions t_i >= 0 from one linear
problem on the smoothed margin (or the shape fit's curve), and the pressure interval with veins.

The model, the roughness weight, the model choice and the self-check are described in
:mod:`wingopt.inverse.veins`, which re-exports every public name of this module.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
from scipy.optimize import linprog, nnls

from wingopt.forward import solve
from wingopt.imaging.smoothing import SmoothMargin, smooth_margin
from wingopt.inverse.estimate import positive_kappa
from wingopt.inverse.estimators.lsq import LAMBDAS, gcv_lambda, moment_system, residual_weights
from wingopt.inverse.junctions import project_onto_polyline
from wingopt.inverse.moment import moment_balance, pressure_moment
from wingopt.model import Scene, Stiffness, Vein
from wingopt.results import Status, hausdorff

__all__ = [
    "VeinEstimate",
    "infer_with_veins",
    "fitted_geometry",
    "vein_moments",
    "anchors_from_landmarks",
    "vein_pressure_interval",
    "roughness",
]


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
    >>> from wingopt.imaging.smoothing import smooth_margin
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
    >>> from wingopt.imaging.smoothing import smooth_margin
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
    >>> from wingopt.imaging.smoothing import smooth_margin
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
    curve = getattr(estimate, "curve", None)
    xy = None if curve is None else curve.nodes
    theta = None if curve is None else curve.theta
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
    >>> from wingopt.imaging.smoothing import smooth_margin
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
    """Fit kappa(s) and tensions t_i >= 0 together (see :mod:`wingopt.inverse.veins`).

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
        Roughness weight (default: the discrepancy principle of :mod:`wingopt.inverse.veins`).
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
    >>> from wingopt.imaging.smoothing import smooth_margin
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
    >>> from wingopt.imaging.smoothing import smooth_margin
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
