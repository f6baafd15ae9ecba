"""The shape-space fit with veins: the default estimate's shape refitted on the equilibrium with
vein tensions (:func:`fit_shape_with_veins`), beside the same fit with every tension 0.

Re-exported by :mod:`wingopt.inverse.veins`.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from wingopt.forward import solve
from wingopt.inverse.fit_problem import normal_equations, project_on_polygon, shape_nlp
from wingopt.inverse.resolution import full_profile
from wingopt.model import Scene, Stiffness, Vein
from wingopt.results import Status, hausdorff
from wingopt.solvers.ipopt import ipopt_accepted
from wingopt.solvers.options import SolverOptions

__all__ = ["ShapeVeinFit", "fit_shape_with_veins"]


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
    term, noise, alpha, kappa range and resolution as ``estimate`` (its ``shape_fit``); the start is
    its fitted curve with t = 0; the comparison fit is the same NLP with t fixed at 0.  The fit
    with veins is forward-solved with
    them (``Scene(veins=...)``) and must rebuild within ``max_rebuild_error``.

    Parameters
    ----------
    estimate : StiffnessEstimate
        Of the default method (with its ``curve`` and ``shape_fit``).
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
    >>> from wingopt.inverse.veins import fit_shape_with_veins
    >>> fit = fit_shape_with_veins(est, [0.5], anchors, tension_cap=6.0)
    >>> fit.success, fit.preferred, bool(1.0 < fit.tensions[0] < 3.0), bool(fit.rebuild_error < 1e-3)
    (True, 'veins', True, True)
    """
    t0 = time.perf_counter()
    curve, sfit = getattr(estimate, "curve", None), getattr(estimate, "shape_fit", None)
    if curve is None or curve.nodes is None or sfit is None:
        raise ValueError(
            "estimate: needs the shape method's fitted curve and shape fit (estimate.curve, "
            "estimate.shape_fit)"
        )
    theta0 = np.asarray(curve.theta, float)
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
    sd = project_on_polygon(np.asarray(curve.nodes, float), d)
    ne = normal_equations(N, d, sd)
    sigma = float(sfit.noise)
    contrast = 100.0
    kmax = float(sfit.kappa_max)
    solver, aux = _vein_nlp(N, segs)
    par = np.r_[
        ne[0], ne[1], ne[2], ne[3], ne[4], 1.0 / (2 * sigma**2), float(sfit.alpha), 0.0, 0.0, vp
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
    xy0 = np.asarray(curve.nodes, float)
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
        ok = ipopt_accepted(st)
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
