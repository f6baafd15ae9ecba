"""The shape fit's NLP: its variables, data term, bounds and start (:mod:`wingopt.inverse.fit`).

Variables ``w = [theta (N), x, y (N+1), q, m, u (N-1)]``: the segment angles, the nodes, the
lifted curvature and moment magnitudes ``q_j = -dtheta_j / h > 0`` and ``m_j = -M_j > 0`` and
``u_j = log kappa_j = log m_j - log q_j``.  Lifting makes every sign condition and the kappa
range a *bound*, which IPOPT never violates (:func:`reachable_bounds`).

The data term is the mean squared distance of the data points to the model positions at their
arc lengths s_k (linear interpolation between nodes), a quadratic form in the nodes with a
tridiagonal matrix (:func:`normal_equations`): the NLP is sparse and built once per N
(:func:`shape_nlp`, the solvers of :class:`FitProblem`).  The arc lengths come from the
smoothed data curve (:func:`data_correspondence`) and are refreshed on a fitted polygon
(:func:`project_on_polygon`).
"""

from __future__ import annotations

import functools
import logging

import casadi as ca
import numpy as np
from scipy.optimize import brentq
from scipy.spatial import cKDTree
from scipy.special import ellipe, ellipk

from wingopt.discretisation.midpoint import joint_moment
from wingopt.solvers.ipopt import IPOPT_LOCK, ipopt_accepted
from wingopt.solvers.options import SolverOptions

try:
    from scipy.optimize import isotonic_regression
except ImportError:  # scipy < 1.12: a running minimum instead
    isotonic_regression = None

log = logging.getLogger(__name__)

__all__ = [
    "shape_nlp",
    "FitProblem",
    "reachable_bounds",
    "initial_point",
    "data_correspondence",
    "project_on_polygon",
    "normal_equations",
    "uniform_kappa_for_chord",
]


# ----------------------------------------------------------------------------- the NLP (built once per N)
def shape_nlp(N: int, sym=ca.MX) -> dict:
    """The shape fit's NLP pieces in ``sym`` (``casadi.MX`` or ``casadi.SX``) symbols, for N segments.

    Variables ``w = [theta (N), x, y (N+1), q, m, u (N-1)]`` (module docstring); the data
    parameters ``data = [Ad, Ao, bx, by]`` and ``c0`` of the misfit (the normal equations of
    :func:`normal_equations`), the pressure ``p``; the expressions ``misfit`` (mean square
    distance to the data), ``roughness`` (int (log kappa)''^2 ds), ``bending``
    (int theta''^2 ds), ``moment`` (M_j), ``kinematics`` (the nodes from the angles) and ``g``,
    the equalities that keep the curve in the reachable set (the kinematics, lifted curvature,
    moment and log kappa).  The fit (:class:`FitProblem`), the envelope's extremisations
    (:mod:`wingopt.inverse.envelope`) and the fit with veins (:mod:`wingopt.inverse.veins`)
    build on the same pieces.

    Examples
    --------
    >>> import casadi as ca
    >>> from wingopt.inverse.fit_problem import shape_nlp
    >>> v = shape_nlp(10, ca.SX)
    >>> v["w"].numel(), v["g"].numel(), v["data"].numel()        # 3N + 2 + 3 (N - 1), 2N + 3 (N - 1)
    (59, 47, 43)
    """
    h = 1.0 / N
    th, x, y = sym.sym("theta", N), sym.sym("x", N + 1), sym.sym("y", N + 1)
    q, m, u = sym.sym("q", N - 1), sym.sym("m", N - 1), sym.sym("u", N - 1)
    Ad, Ao, bx, by = (
        sym.sym("Ad", N + 1),
        sym.sym("Ao", N),
        sym.sym("bx", N + 1),
        sym.sym("by", N + 1),
    )
    c0, p = sym.sym("c0"), sym.sym("p")

    def quad(v):
        return ca.dot(Ad * v, v) + 2 * ca.dot(Ao * v[:-1], v[1:])

    M = joint_moment(x, y, pressure=p)
    kx, ky = x[1:] - x[:-1] - h * ca.cos(th), y[1:] - y[:-1] - h * ca.sin(th)
    return {
        "w": ca.vertcat(th, x, y, q, m, u),
        "theta": th,
        "x": x,
        "y": y,
        "q": q,
        "m": m,
        "u": u,
        "data": ca.vertcat(Ad, Ao, bx, by),
        "c0": c0,
        "p": p,
        "moment": M,
        "misfit": quad(x) + quad(y) - 2 * ca.dot(bx, x) - 2 * ca.dot(by, y) + c0,
        "roughness": h * ca.sumsqr((u[2:] - 2 * u[1:-1] + u[:-2]) / h**2),
        "bending": h * ca.sumsqr((th[2:] - 2 * th[1:-1] + th[:-2]) / h**2),
        "kinematics": ca.vertcat(kx, ky),
        "g": ca.vertcat(kx, ky, (th[1:] - th[:-1]) / h + q, m + M, u - (ca.log(m) - ca.log(q))),
    }


@functools.lru_cache(maxsize=8)
def _fit_solvers(N: int):
    """IPOPT problem in w = [theta (N), x, y (N+1), q, m, u (N-1)], built once per N: ((cold, warm), aux).

    q_j = -dtheta_j / h > 0 (curvature magnitude) and m_j = -M_j > 0 (moment
    magnitude) are lifted so that their positivity is a BOUND (which IPOPT never
    violates), and u_j = log kappa_j = log m_j - log q_j is always defined.  u is
    lifted too (one equality per joint), so that its range [log kappa_min, log
    kappa_max] is a bound and the smoothing penalty's Hessian couples u alone:
    the KKT factorisations are about a third cheaper than with u as an
    expression in (m, q), for the same optimum.
    """
    v = shape_nlp(N, ca.MX)
    inv2s2, alpha_u, alpha_t = (ca.MX.sym(n) for n in ("inv2s2", "alpha_u", "alpha_t"))
    w = v["w"]
    P = ca.vertcat(
        v["data"], v["c0"], inv2s2, alpha_u, alpha_t, v["p"]
    )  # ne (4 arrays), c0, ..., p
    mis, pen_u, M, g = v["misfit"], v["roughness"], v["moment"], v["g"]
    f = mis * inv2s2 + alpha_u * pen_u + alpha_t * v["bending"]
    m, q = v["m"], v["q"]
    opts = SolverOptions(optimality_tolerance=1e-9, max_iterations=1000).ipopt(
        acceptable_tol=1e-6, constr_viol_tol=1e-4, mu_strategy="adaptive", bound_relax_factor=0.0
    )
    prob = {"x": w, "p": P, "f": f, "g": g}
    solver = ca.nlpsol("shapefit", "ipopt", prob, opts)
    # warm starts (continuation in alpha): primal-dual start, small barrier parameter
    wopts = dict(
        opts,
        **{
            "ipopt.warm_start_init_point": "yes",
            "ipopt.mu_init": 1e-6,
            "ipopt.warm_start_bound_push": 1e-9,
            "ipopt.warm_start_mult_bound_push": 1e-9,
            "ipopt.warm_start_slack_bound_push": 1e-9,
            "ipopt.mu_strategy": "monotone",
        },
    )
    warm = ca.nlpsol("shapefit_warm", "ipopt", prob, wopts)
    aux = ca.Function("aux", [w, P], [mis, pen_u, M, ca.log(m) - ca.log(q)])
    return (solver, warm), aux


def reachable_bounds(N, fix_chord, chord, log_kmax, eps0, m_floor, log_kmin=-np.inf):
    """(lbx, ubx, lbg, ubg) of the fit's NLP: the reachable set as bounds.

    Pinned ends (x_0 = y_0 = y_N = 0), the chord x_N fixed (``fix_chord=True``), within
    ``fix_chord`` of ``chord`` (a float) or free, curvature magnitudes ``q >= eps0``, moment
    magnitudes ``m >= m_floor``, ``log kappa`` in [``log_kmin``, ``log_kmax``]; every
    equality of :func:`shape_nlp`'s ``g`` at 0.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.inverse.fit_problem import reachable_bounds
    >>> lbx, ubx, lbg, ubg = reachable_bounds(10, 0.01, 0.6, np.log(5.0), 1e-3, 1e-9)
    >>> lbx.size, lbg.size
    (59, 47)
    >>> float(lbx[20]), float(ubx[20])                                # x_N within 0.01 of the chord
    (0.59, 0.61)
    """
    inf = np.inf
    n = 3 * N + 2 + 3 * (N - 1)
    lbx, ubx = -inf * np.ones(n), inf * np.ones(n)
    lbx[:N], ubx[:N] = -np.pi, np.pi
    ix0, iy0, iq, im = N, 2 * N + 1, 3 * N + 2, 4 * N + 1
    lbx[ix0] = ubx[ix0] = 0.0
    lbx[iy0] = ubx[iy0] = 0.0
    lbx[iq - 1] = ubx[iq - 1] = 0.0  # y_N = 0
    if fix_chord is True:
        lbx[2 * N] = ubx[2 * N] = chord
    elif fix_chord:  # a slack: |x_N - chord| <= fix_chord
        lbx[2 * N], ubx[2 * N] = chord - float(fix_chord), chord + float(fix_chord)
    else:
        lbx[2 * N] = -1.0
    lbx[iq:im] = eps0
    iu = im + N - 1
    lbx[im:iu] = m_floor
    lbx[iu:], ubx[iu:] = log_kmin, log_kmax
    lbg = ubg = np.zeros(2 * N + 3 * (N - 1))
    return lbx, ubx, lbg, ubg


class FitProblem:
    """The NLP of one fit and its solve counts.

    Parameters
    ----------
    N : int
        Segments.
    p : float
        Pressure p L / F.
    sigma : float
        Contour noise per coordinate (the misfit is weighted by 1 / (2 sigma^2)).
    bounds : tuple
        (lbx, ubx, lbg, ubg), from :func:`reachable_bounds`.
    ne : tuple
        The normal equations of the misfit (:func:`normal_equations`); ``ne`` may be replaced
        between solves (refreshed correspondences).
    warm_starts : bool
        Solve from a previous result primal-dual warm (a cold retry when that fails).

    Examples
    --------
    Fit the points of a circular arc of length 1 (radius R) at N = 12 with a small smoothing
    weight; a circle is the equilibrium of kappa = R y (the moment -y over the curvature 1/R),
    to a few per cent at the joints next to the hinges:

    >>> import numpy as np
    >>> from wingopt.inverse.fit_problem import (FitProblem, initial_point, normal_equations,
    ...                                          reachable_bounds)
    >>> R = 1 / (np.pi - 2)
    >>> t = np.linspace(np.pi - 1, 1, 200)
    >>> d = R * np.c_[np.cos(t) - np.cos(np.pi - 1), np.sin(t) - np.sin(1)]
    >>> sd, N = np.linspace(0, 1, 200), 12
    >>> prob = FitProblem(N, 0.0, 1e-3, reachable_bounds(N, True, d[-1, 0], np.log(10.0), 1e-3, 1e-9),
    ...                   normal_equations(N, d, sd), warm_starts=True)
    >>> res = prob.solve(initial_point((np.pi / 2 - 1) * (1 - 2 * (np.arange(N) + 0.5) / N), N, 0.0), 1e-8)
    >>> res["ok"], bool(np.sqrt(res["ms"]) < 1e-3), prob.solves
    (True, True, 1)
    >>> kappa, y = np.exp(res["u"]), prob.nodes(res["w"])[1:-1, 1]
    >>> bool(np.allclose(kappa[1:-1], R * y[1:-1], rtol=0.02)), bool(np.allclose(kappa, R * y, rtol=0.1))
    (True, True)
    """

    def __init__(self, N, p, sigma, bounds, ne, warm_starts):
        self.N, self.p, self.sigma, self.bounds, self.ne = N, p, sigma, bounds, ne
        self.warm_starts = warm_starts
        self.solvers, self.aux = _fit_solvers(N)
        self.iterations = 0
        self.solves = 0

    def nodes(self, w):
        """The (N+1, 2) nodes of an NLP vector w."""
        N = self.N
        return np.column_stack([w[N : 2 * N + 1], w[2 * N + 1 : 3 * N + 2]])

    def solve(self, start, alpha, ne=None):
        """One fit at ``alpha`` from a vector w (cold) or a previous result dict (primal-dual warm): a result dict.

        The dict has ``w``, ``ok``, ``ms`` (mean square misfit), ``M`` (moments), ``u`` (log
        kappa), ``status``, ``alpha`` and the multipliers ``lam_x``, ``lam_g``.  ``ne`` (default
        the problem's) are the normal equations of this solve's misfit.
        """
        ne = self.ne if ne is None else ne
        par = np.r_[
            ne[0], ne[1], ne[2], ne[3], ne[4], 1.0 / (2 * self.sigma**2), alpha, 0.0, self.p
        ]
        with IPOPT_LOCK:  # IPOPT is not reentrant; its stats belong to this call
            slv, sol = self._ipopt(start, par)
            st = dict(slv.stats())
        self.iterations += int(st.get("iter_count", 0))
        self.solves += 1
        status = st.get("return_status")
        ok = ipopt_accepted(st)
        wv = np.asarray(sol["x"]).ravel()
        mis, pen, M, u = (np.asarray(v).ravel() for v in self.aux(wv, par))
        log.debug(
            "  alpha %.3g: %s, rms %.3g, %d it",
            alpha,
            status,
            np.sqrt(max(mis.item(), 0)),
            st.get("iter_count", 0),
        )
        return {
            "w": wv,
            "ok": ok,
            "ms": max(mis.item(), 0.0),
            "M": M,
            "u": u,
            "status": status,
            "alpha": alpha,
            "lam_x": np.asarray(sol["lam_x"]).ravel(),
            "lam_g": np.asarray(sol["lam_g"]).ravel(),
        }

    def _ipopt(self, start, par):
        """(solver used, solution): warm from a result dict (cold retry on failure), else cold from clipped w."""
        lbx, ubx, lbg, ubg = self.bounds
        if isinstance(start, dict) and self.warm_starts:
            slv = self.solvers[1]
            sol = slv(
                x0=start["w"],
                lam_x0=start["lam_x"],
                lam_g0=start["lam_g"],
                p=par,
                lbx=lbx,
                ubx=ubx,
                lbg=lbg,
                ubg=ubg,
            )
            if not slv.stats().get("success", False):
                slv = self.solvers[0]
                sol = slv(x0=start["w"], p=par, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
            return slv, sol
        slv = self.solvers[0]
        w0 = start["w"] if isinstance(start, dict) else start
        return slv, slv(x0=np.clip(w0, lbx, ubx), p=par, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)


# ----------------------------------------------------------------------------- data
def data_correspondence(geom, dense: int = 8000):
    """Arc-length position of each normalised data point: nearest point of the smoothed curve.

    Returns ``(d, s)``: the data points ``geom.data`` (M, 2) and their arc lengths (M,), the
    first and last pinned at 0 and 1.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.inverse.fit_problem import data_correspondence
    >>> from wingopt.imaging.smoothing import smooth_margin
    >>> t = np.linspace(np.pi, 0, 300)
    >>> geom = smooth_margin(np.c_[np.cos(t), np.sin(t)])          # a half circle
    >>> d, s = data_correspondence(geom)
    >>> d.shape, float(s[0]), float(s[-1]), round(float(s[150]), 2)
    ((300, 2), 0.0, 1.0, 0.5)
    """
    sd = np.linspace(0.0, 1.0, dense)
    cx = np.interp(sd, geom.s, geom.x)
    cy = np.interp(sd, geom.s, geom.y)
    d = np.asarray(geom.data, float)
    _, idx = cKDTree(np.column_stack([cx, cy])).query(d)
    s = sd[idx]
    s[0], s[-1] = 0.0, 1.0
    return d, s


def project_on_polygon(xy, d):
    """Arc length (uniform nodes, s_j = j/N) of the closest point of the polygon ``xy`` (N+1, 2) to
    each point of ``d`` (M, 2); the first and last are pinned at 0 and 1.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.inverse.fit_problem import project_on_polygon
    >>> xy = np.array([[0.0, 0.0], [0.5, 0.0], [0.5, 0.5]])          # two segments of length 0.5
    >>> project_on_polygon(xy, np.array([[0.0, 0.1], [0.2, 0.1], [0.6, 0.4], [0.5, 0.5]]))
    array([0. , 0.2, 0.9, 1. ])
    """
    N = xy.shape[0] - 1
    k = 8
    t = np.linspace(0, 1, N * k + 1)
    px = np.interp(t, np.linspace(0, 1, N + 1), xy[:, 0])
    py = np.interp(t, np.linspace(0, 1, N + 1), xy[:, 1])
    _, idx = cKDTree(np.column_stack([px, py])).query(d)
    # local refinement on the two neighbouring sub-segments
    s = t[idx]
    for off in (-1, 0):
        j = np.clip(idx + off, 0, t.size - 2)
        a = np.column_stack([px[j], py[j]])
        b = np.column_stack([px[j + 1], py[j + 1]])
        ab = b - a
        u = np.clip(np.sum((d - a) * ab, 1) / np.maximum(np.sum(ab * ab, 1), 1e-300), 0, 1)
        q = a + u[:, None] * ab
        better = np.hypot(*(d - q).T) < np.hypot(
            *(d - np.column_stack([np.interp(s, t, px), np.interp(s, t, py)])).T
        )
        s = np.where(better, t[j] + u * (t[j + 1] - t[j]), s)
    s[0], s[-1] = 0.0, 1.0
    return s


def normal_equations(N, d, s, weights=None):
    """Tridiagonal P^T W P / M and P^T W d / M, d^T W d / M for linear interpolation at s.

    The misfit of nodes (x, y) (N+1 each) to the points ``d`` (M, 2) at arc lengths ``s`` is
    ``x.Ad x + 2 x[:-1].Ao x[1:] - 2 bx.x + (the same in y) + c``: returns ``(Ad, Ao, bx, by, c)``.
    ``weights`` (M,), default 1: the per-point weights of the misfit (mean 1 keeps its scale).

    Examples
    --------
    The misfit of a polygon through the data is 0:

    >>> import numpy as np
    >>> from wingopt.inverse.fit_problem import normal_equations
    >>> N, s = 4, np.linspace(0, 1, 9)
    >>> d = np.c_[s, s ** 2]
    >>> Ad, Ao, bx, by, c = normal_equations(N, d, s)
    >>> x, y = np.linspace(0, 1, N + 1), np.linspace(0, 1, N + 1) ** 2
    >>> quad = lambda v: v @ (Ad * v) + 2 * v[:-1] @ (Ao * v[1:])
    >>> print(f"{quad(x) + quad(y) - 2 * bx @ x - 2 * by @ y + c:.4f}")     # off the nodes s^2 is not linear
    0.0002
    """
    M = d.shape[0]
    wt = np.ones(M) if weights is None else np.asarray(weights, float)
    u = np.clip(s, 0, 1) * N
    j = np.minimum(np.floor(u).astype(int), N - 1)
    w = u - j
    a0, a1 = wt * (1 - w), wt * w
    Ad = np.bincount(j, a0 * (1 - w), N + 1) + np.bincount(j + 1, a1 * w, N + 1)
    Ao = np.bincount(j, a0 * w, N)
    bx = np.bincount(j, a0 * d[:, 0], N + 1) + np.bincount(j + 1, a1 * d[:, 0], N + 1)
    by = np.bincount(j, a0 * d[:, 1], N + 1) + np.bincount(j + 1, a1 * d[:, 1], N + 1)
    c = float(np.sum(wt[:, None] * d * d))
    return Ad / M, Ao / M, bx / M, by / M, c / M


# ----------------------------------------------------------------------------- start
def uniform_kappa_for_chord(chord: float) -> float:
    """kappa of the uniform pinned-pinned elastica (F = 1, first mode) whose chord is ``chord``.

    Examples
    --------
    >>> from wingopt.inverse.fit_problem import uniform_kappa_for_chord
    >>> round(uniform_kappa_for_chord(0.5), 4)
    0.0751

    The discrete equilibrium of that kappa (:func:`wingopt.inverse.resolution.equilibrium`)
    has the chord 0.5:

    >>> import numpy as np
    >>> from wingopt.inverse.resolution import equilibrium
    >>> M = 80
    >>> raw = equilibrium(np.full(M - 1, uniform_kappa_for_chord(0.5)), 2 * np.cos(np.pi * (np.arange(M) + 0.5) / M))
    >>> round(float(raw.x[-1]), 3)
    0.5
    """
    a = np.linspace(1e-3, np.radians(179), 2000)
    mm = np.sin(a / 2) ** 2
    K = ellipk(mm)
    chords = 2 * ellipe(mm) / K - 1
    kap = 1.0 / (4 * K**2)  # F / F_cr = (2K/pi)^2, F_cr = pi^2 kappa
    return float(np.interp(-np.clip(chord, chords.min(), chords.max()), -chords, kap))


def _decreasing_start(theta, N, eps0):
    """Strictly decreasing angles (steps <= -eps0 h) close to theta, shifted so that y_N = 0."""
    th = np.asarray(theta, float)
    th = (
        np.minimum.accumulate(th)
        if isotonic_regression is None
        else isotonic_regression(th, increasing=False).x
    )
    step = 2 * eps0 / N / N
    shift = -step * np.arange(N)
    th = np.minimum.accumulate(th - shift) + shift
    f = lambda c: np.mean(np.sin(np.clip(th + c, -np.pi, np.pi)))  # noqa: E731
    lo, hi = -np.pi - th[-1] + 1e-9, np.pi - th[0] - 1e-9
    try:
        c = brentq(f, lo, hi) if f(lo) * f(hi) < 0 else 0.0
    except ValueError:
        c = 0.0
    th = np.clip(th + c, -np.pi + 1e-6, np.pi - 1e-6)
    return th


def initial_point(theta, N, p, eps0=1e-3, m_floor=1e-9):
    """A start of the fit's NLP from segment angles ``theta`` (N,), e.g. the smoothed data's.

    The angles are made strictly decreasing (steps of at least ``eps0 h``) by isotonic
    regression and shifted so that y_N = 0; the nodes, curvature and moment magnitudes
    (at least ``1.01 eps0`` and ``10 m_floor``) and log kappa follow.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.inverse.fit_problem import initial_point
    >>> N = 10
    >>> w = initial_point(np.linspace(1.0, -1.0, N), N, 0.0)
    >>> w.size, bool(np.all(np.diff(w[:N]) < 0)), abs(float(w[3 * N + 1])) < 1e-12    # y_N = 0
    (59, True, True)
    """
    theta = _decreasing_start(theta, N, eps0)
    h = 1.0 / N
    x = np.r_[0.0, np.cumsum(np.cos(theta))] * h
    y = np.r_[0.0, np.cumsum(np.sin(theta))] * h
    y = y - np.linspace(0, 1, N + 1) * y[-1]
    q = np.maximum(-np.diff(theta) / h, 1.01 * eps0)
    M = joint_moment(x, y, pressure=p)
    m = np.maximum(-M, 10 * m_floor)
    return np.r_[theta, x, y, q, m, np.log(m) - np.log(q)]
