"""Shape-space inference of the bending stiffness of a pinned-pinned wing margin.

Idea
----
Instead of parametrising by kappa and solving the forward problem inside an
optimiser (output least squares), parametrise by the discrete shape: N segment
angles theta_i of length h = 1/N, nodes r_j = h cumsum(cos, sin).  The exact
discrete first integral of the pinned-pinned midpoint scheme,

    kappa_j (theta_j - theta_{j-1}) / h = M_j := -y_j + p G_j,
    G_j = (|r_j - c|^2 - |c|^2) / 2,  c = r_N / 2,  y_N = 0,

makes ANY discrete curve with y_N = 0 and sign(dtheta_j) = sign(M_j) an exact
discrete equilibrium of kappa_j = h M_j / dtheta_j > 0.  So the fit is::

    min_theta  misfit(theta) / (2 sigma^2) + alpha * h * sum (D2 theta / h^2)^2
    s.t.       y_N = 0,
               M_j <= 0                                  (one-signed moment: no inflection)
               dtheta_j / h <= M_j / kappa_max - eps0    (=> 0 < kappa_j <= kappa_max)

and kappa follows in closed form.  With p = 0 the second constraint alone makes
theta strictly decreasing, hence (with theta in [-pi, pi] and y_N = 0) the
margin lies strictly above the chord: M_j < 0 at every interior joint.

Data term
---------
The raw points (normalised: hinge at 0, chord on +x, margin above, length unit
the length of the lightly smoothed curve from :func:`wingopt.inverse.smoothing.smooth_margin`)
are given arc-length positions s_k by projecting them on that smoothed curve;
the model position at s_k is the linear interpolation between nodes.  The
misfit is the mean squared point-to-model distance (a quadratic form in the
nodes with a tridiagonal matrix, so the NLP is sparse and built once per N).

Regularisation rule (a property of the continuum problem)
---------------------------------------------------------
The penalty alpha int (log kappa)''^2 ds has alpha in units of L^3, and alpha is
chosen from the data alone, never from N:

- the *misfit floor* is the RMS misfit of the nearly unregularised fit (the lower
  end of ``alpha_range``) with the noise it absorbed added back,
  ms_floor = ms(alpha_min) + sigma^2 min(N / M, 1) (:func:`misfit_floor`): for pure
  noise it is sigma^2 at every N; on real outlines it is the model misfit (about
  0.2-0.7 % of L), which many kappa share;
- alpha is the largest value whose RMS misfit is ``(1 + fit_tolerance)`` times the
  floor (default :data:`FIT_TOLERANCE`, 15 %): the smoothest profile that fits
  nearly as well as any.  It is bracketed by decade steps and polished by an
  Illinois secant to 0.1 % in RMS (:func:`_tolerance_alpha`).

sigma is the contour noise per coordinate estimated from third differences
(robust MAD) by ``smooth_margin``.  N is then chosen for discretisation error
alone: ``benchmarks/inference_resolution.py`` shows kappa converging from N to
2N and 4N, by much less than the envelope of every profile that fits
(:mod:`wingopt.inverse.envelope`).  The data correspondences are refreshed once
by projecting the data on a first fit's polygon (``refine``) before alpha is
chosen, so that the floor, the fit and the envelope see the same misfit.

kappa_max = ``contrast`` x the kappa of the uniform elastica with the data's
chord (default contrast 100): a stated modelling cap that replaces the infinite
stiffness a straight or concave stretch would need; kappa_max / contrast^2 is
the matching floor (without it the joints next to a hinge, where M -> 0, take
kappa ~ 1e-8, and the forward solvers lose the equilibrium to round-off).

Largest distance (Lawson's minimax refits)
------------------------------------------
The rebuild is judged by its *largest* distance to the data.  Least squares
leaves the model error of a stretch the model cannot follow (a notch, the lobes
by the posterior hinge) as one tall peak.  When the largest distance of the
fit's rebuild at 2N (``_rebuild_score``: the project's Newton polish, stable
equilibria only) exceeds ``max_distance``, Lawson's iteration multiplies each
point's weight by its distance and refits warm at the same alpha, at most
``minimax_rounds`` times; the refit whose rebuild lies closest is kept.  On a
synthetic notch 4.4 % of L deep this takes the rebuild from 2.7 % to 1.8 % of L.
"""
from __future__ import annotations

import functools
import logging
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from wingopt.discretisation.midpoint import joint_moment
from wingopt.inverse.smoothing import SmoothMargin, smooth_margin
from wingopt.results.status import Status
from wingopt.solvers.ipopt import IPOPT_LOCK
from wingopt.solvers.options import SolverOptions

log = logging.getLogger(__name__)

__all__ = ["fit_shape", "ShapeFit", "data_correspondence", "shape_nlp"]


# ----------------------------------------------------------------------------- result
@dataclass(frozen=True)
class FitState:
    """What a further constrained solve on a fit's NLP needs (:mod:`wingopt.inverse.envelope`).

    ``w`` is the fit's full NLP vector (angles, nodes, curvature and moment magnitudes,
    log kappa), ``bounds`` its (lbx, ubx, lbg, ubg), ``normal`` the normal equations of
    the misfit (the data correspondences of the final solve), ``target`` its mean square,
    ``reference`` the smoothed data curve at the nodes' arc lengths j/N.
    """

    w: np.ndarray
    bounds: tuple
    normal: tuple
    segments: int
    target: float
    reference: np.ndarray          # (N+1, 2) the smoothed data curve at the nodes' arc lengths


@dataclass(frozen=True)
class ShapeFit:
    """Result of :func:`fit_shape` (normalised units: L = 1, F = 1).

    Attributes
    ----------
    s : ndarray (N-1,)      joint arc lengths j/N, j = 1..N-1
    kappa : ndarray (N-1,)  joint stiffness (finite, > 0)
    theta : ndarray (N,)    fitted segment angles
    xy : ndarray (N+1, 2)   fitted nodes
    moment : ndarray (N-1,) M_j = -y_j + p G_j
    misfit : float          RMS point-to-model distance (L units) of the fit
    misfit_free : float     RMS of the nearly unregularised fit (lower end of the alpha range)
    misfit_floor : float    the continuum best RMS: ``misfit_free`` with the absorbed noise added back
    largest : float         largest distance of the 2N rebuild to the data (``max_distance`` given; else NaN)
    minimax_refits : int    Lawson refits made towards the minimax fit (0: least squares only)
    noise : float           sigma, per coordinate
    alpha : float           smoothing weight (L^3), chosen from ``misfit_floor`` and the fit tolerance
    kappa_max : float       the cap
    active : int            joints where the curvature cap (kappa = kappa_max) is active
    success : bool          the NLP converged and kappa is finite and positive
    status : Status         SUCCESS or FIT_NOT_CONVERGED
    message : str
    nit : int               IPOPT iterations over all solves
    solves : int
    time : float            seconds (fit only, after the data preparation)
    time_total : float      including smoothing and correspondences
    pressure : float
    data : ndarray (M, 2)   normalised data points
    data_s : ndarray (M,)   their arc-length positions
    normalised : object     the NormalisedMargin map of the data
    weights : ndarray (M,)  the data weights of the final solve (1 without minimax refits)
    """

    s: np.ndarray
    kappa: np.ndarray
    theta: np.ndarray
    xy: np.ndarray
    moment: np.ndarray
    misfit: float
    misfit_free: float
    misfit_floor: float
    noise: float
    alpha: float
    kappa_max: float
    active: int
    success: bool
    status: Status
    nit: int
    solves: int
    time: float
    time_total: float
    pressure: float
    data: np.ndarray = field(repr=False)
    data_s: np.ndarray = field(repr=False)
    normalised: object = field(default=None, repr=False)
    message: str = ""
    largest: float = float("nan")
    minimax_refits: int = 0
    weights: np.ndarray | None = field(default=None, repr=False)
    problem: FitState | None = field(default=None, repr=False)

    def kappa_full(self):
        """(s, kappa) on [0, 1] with the end values extrapolated (constant): for Stiffness.from_samples."""
        return full_profile(self.s, self.kappa)


def full_profile(s, kappa):
    """Joint samples (s_j, kappa_j), j = 1..N-1, extended to s = 0 and 1 by their end values: (s, kappa)."""
    return np.r_[0.0, s, 1.0], np.r_[kappa[0], kappa, kappa[-1]]


# ----------------------------------------------------------------------------- NLP (built once per N)
NPAR = 5          # c, inv2s2, alpha_u (log-kappa), alpha_t (theta), p
ALPHA_GUESS = 3e-5        # where the alpha search starts (about where real outlines end up)
#: The default fit tolerance: the reported fit's RMS misfit is (1 + FIT_TOLERANCE) x the floor.
FIT_TOLERANCE = 0.15


def shape_nlp(N: int, sym=ca.MX) -> dict:
    """The shape fit's NLP pieces in ``sym`` (``casadi.MX`` or ``casadi.SX``) symbols, for N segments.

    Variables ``w = [theta (N), x, y (N+1), q, m, u (N-1)]`` (see :func:`_nlp`); the data
    parameters ``data = [Ad, Ao, bx, by]`` and ``c0`` of the misfit (the normal equations of
    :func:`_normal_equations`), the pressure ``p``; the expressions ``misfit`` (mean square
    distance to the data), ``roughness`` (int (log kappa)''^2 ds), ``moment`` (M_j) and ``g``,
    the equalities that keep the curve in the reachable set (nodes from angles, lifted
    curvature, moment and log kappa).  The fit (:func:`_nlp`) and the envelope's extremisations
    (:mod:`wingopt.inverse.envelope`) build on the same pieces.
    """
    h = 1.0 / N
    th, x, y = sym.sym("theta", N), sym.sym("x", N + 1), sym.sym("y", N + 1)
    q, m, u = sym.sym("q", N - 1), sym.sym("m", N - 1), sym.sym("u", N - 1)
    Ad, Ao, bx, by = sym.sym("Ad", N + 1), sym.sym("Ao", N), sym.sym("bx", N + 1), sym.sym("by", N + 1)
    c0, p = sym.sym("c0"), sym.sym("p")

    def quad(v):
        return ca.dot(Ad * v, v) + 2 * ca.dot(Ao * v[:-1], v[1:])

    M = joint_moment(x, y, pressure=p)
    return {"w": ca.vertcat(th, x, y, q, m, u), "theta": th, "x": x, "y": y, "q": q, "m": m, "u": u,
            "data": ca.vertcat(Ad, Ao, bx, by), "c0": c0, "p": p, "moment": M,
            "misfit": quad(x) + quad(y) - 2 * ca.dot(bx, x) - 2 * ca.dot(by, y) + c0,
            "roughness": h * ca.sumsqr((u[2:] - 2 * u[1:-1] + u[:-2]) / h ** 2),
            "g": ca.vertcat(x[1:] - x[:-1] - h * ca.cos(th), y[1:] - y[:-1] - h * ca.sin(th),
                            (th[1:] - th[:-1]) / h + q, m + M, u - (ca.log(m) - ca.log(q)))}


@functools.lru_cache(maxsize=8)
def _nlp(N: int):
    """IPOPT problem in w = [theta (N), x, y (N+1), q, m, u (N-1)], built once per N.

    q_j = -dtheta_j / h > 0 (curvature magnitude) and m_j = -M_j > 0 (moment
    magnitude) are lifted so that their positivity is a BOUND (which IPOPT never
    violates), and u_j = log kappa_j = log m_j - log q_j is always defined.  u is
    lifted too (one equality per joint), so that its range [log kappa_min, log
    kappa_max] is a bound and the smoothing penalty's Hessian couples u alone:
    the KKT factorisations are about a third cheaper than with u as an
    expression in (m, q), for the same optimum.
    """
    h = 1.0 / N
    v = shape_nlp(N, ca.MX)
    th = v["theta"]
    inv2s2, alpha_u, alpha_t = (ca.MX.sym(n) for n in ("inv2s2", "alpha_u", "alpha_t"))
    w = v["w"]
    P = ca.vertcat(v["data"], v["c0"], inv2s2, alpha_u, alpha_t, v["p"])   # ne (4 arrays), c0, ..., p
    mis, pen_u, M, g = v["misfit"], v["roughness"], v["moment"], v["g"]
    pen_t = h * ca.sumsqr((th[2:] - 2 * th[1:-1] + th[:-2]) / h ** 2)
    f = mis * inv2s2 + alpha_u * pen_u + alpha_t * pen_t
    m, q = v["m"], v["q"]
    opts = SolverOptions(optimality_tolerance=1e-9, max_iterations=1000).ipopt(
        acceptable_tol=1e-6, constr_viol_tol=1e-4, mu_strategy="adaptive", bound_relax_factor=0.0)
    prob = {"x": w, "p": P, "f": f, "g": g}
    solver = ca.nlpsol("shapefit", "ipopt", prob, opts)
    # warm starts (continuation in alpha): primal-dual start, small barrier parameter
    wopts = dict(opts, **{"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-6,
                          "ipopt.warm_start_bound_push": 1e-9, "ipopt.warm_start_mult_bound_push": 1e-9,
                          "ipopt.warm_start_slack_bound_push": 1e-9, "ipopt.mu_strategy": "monotone"})
    warm = ca.nlpsol("shapefit_warm", "ipopt", prob, wopts)
    aux = ca.Function("aux", [w, P], [mis, pen_u, M, ca.log(m) - ca.log(q)])
    return (solver, warm), aux


def _bounds(N, fix_chord, chord, log_kmax, eps0, m_floor, log_kmin=-np.inf):
    inf = np.inf
    n = 3 * N + 2 + 3 * (N - 1)
    lbx, ubx = -inf * np.ones(n), inf * np.ones(n)
    lbx[:N], ubx[:N] = -np.pi, np.pi
    ix0, iy0, iq, im = N, 2 * N + 1, 3 * N + 2, 4 * N + 1
    lbx[ix0] = ubx[ix0] = 0.0
    lbx[iy0] = ubx[iy0] = 0.0
    lbx[iq - 1] = ubx[iq - 1] = 0.0                      # y_N = 0
    if fix_chord is True:
        lbx[2 * N] = ubx[2 * N] = chord
    elif fix_chord:                                      # a slack: |x_N - chord| <= fix_chord
        lbx[2 * N], ubx[2 * N] = chord - float(fix_chord), chord + float(fix_chord)
    else:
        lbx[2 * N] = -1.0
    lbx[iq:im] = eps0
    iu = im + N - 1
    lbx[im:iu] = m_floor
    lbx[iu:], ubx[iu:] = log_kmin, log_kmax
    lbg = ubg = np.zeros(2 * N + 3 * (N - 1))
    return lbx, ubx, lbg, ubg


# ----------------------------------------------------------------------------- data
def data_correspondence(geom, dense: int = 8000):
    """Arc-length position of each normalised data point: nearest point of the smoothed curve."""
    from scipy.spatial import cKDTree
    sd = np.linspace(0.0, 1.0, dense)
    cx = np.interp(sd, geom.s, geom.x)
    cy = np.interp(sd, geom.s, geom.y)
    d = np.asarray(geom.data, float)
    _, idx = cKDTree(np.column_stack([cx, cy])).query(d)
    s = sd[idx]
    s[0], s[-1] = 0.0, 1.0
    return d, s


def _project_on_polygon(xy, d):
    """Arc length (uniform nodes, s_j = j/N) of the closest point of the polygon to each point."""
    from scipy.spatial import cKDTree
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
        better = np.hypot(*(d - q).T) < np.hypot(*(d - np.column_stack([np.interp(s, t, px),
                                                                         np.interp(s, t, py)])).T)
        s = np.where(better, t[j] + u * (t[j + 1] - t[j]), s)
    s[0], s[-1] = 0.0, 1.0
    return s


def _normal_equations(N, d, s, weights=None):
    """Tridiagonal P^T W P / M and P^T W d / M, d^T W d / M for linear interpolation at s.

    ``weights`` (M,), default 1: the per-point weights of the misfit (mean 1 keeps its scale).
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


def _distances(xy, d, s):
    """Distance of each data point to the polygon ``xy`` (N+1, 2) at arc positions s (uniform nodes)."""
    t = np.linspace(0.0, 1.0, xy.shape[0])
    return np.hypot(d[:, 0] - np.interp(s, t, xy[:, 0]), d[:, 1] - np.interp(s, t, xy[:, 1]))


def _lift(theta, N):
    h = 1.0 / N
    x = np.r_[0.0, np.cumsum(np.cos(theta))] * h
    y = np.r_[0.0, np.cumsum(np.sin(theta))] * h
    return np.r_[theta, x, y]


def _close_y(theta):
    """Rotate-free fix of a start so that y_N = 0: subtract a multiple of a bump."""
    N = theta.size
    sm = (np.arange(N) + 0.5) / N
    for _ in range(20):
        yN = np.mean(np.sin(theta))
        dy = np.mean(np.cos(theta) * np.sin(np.pi * sm))
        if abs(yN) < 1e-14 or abs(dy) < 1e-12:
            break
        theta = theta - yN / dy * np.sin(np.pi * sm)
    return theta


# ----------------------------------------------------------------------------- main
def uniform_kappa_for_chord(chord: float) -> float:
    """kappa of the uniform pinned-pinned elastica (F = 1, first mode) whose chord is ``chord``."""
    from scipy.special import ellipe, ellipk
    a = np.linspace(1e-3, np.radians(179), 2000)
    mm = np.sin(a / 2) ** 2
    K = ellipk(mm)
    chords = 2 * ellipe(mm) / K - 1
    kap = 1.0 / (4 * K ** 2)            # F / F_cr = (2K/pi)^2, F_cr = pi^2 kappa
    return float(np.interp(-np.clip(chord, chords.min(), chords.max()), -chords, kap))


def _start(theta, N, eps0):
    """Strictly decreasing angles (steps <= -eps0 h) close to theta, shifted so that y_N = 0."""
    from scipy.optimize import brentq
    th = np.asarray(theta, float)
    try:
        from scipy.optimize import isotonic_regression
        th = isotonic_regression(th, increasing=False).x
    except Exception:  # noqa: BLE001 - older scipy
        th = np.minimum.accumulate(th)
    step = 2 * eps0 / N / N
    shift = -step * np.arange(N)
    th = np.minimum.accumulate(th - shift) + shift
    f = lambda c: np.mean(np.sin(np.clip(th + c, -np.pi, np.pi)))
    lo, hi = -np.pi - th[-1] + 1e-9, np.pi - th[0] - 1e-9
    try:
        c = brentq(f, lo, hi) if f(lo) * f(hi) < 0 else 0.0
    except ValueError:
        c = 0.0
    th = np.clip(th + c, -np.pi + 1e-6, np.pi - 1e-6)
    return th


def _lift_all(theta, N, p, eps0, m_floor):
    h = 1.0 / N
    x = np.r_[0.0, np.cumsum(np.cos(theta))] * h
    y = np.r_[0.0, np.cumsum(np.sin(theta))] * h
    y = y - np.linspace(0, 1, N + 1) * y[-1]
    q = np.maximum(-np.diff(theta) / h, 1.01 * eps0)
    M = joint_moment(x, y, pressure=p)
    m = np.maximum(-M, 10 * m_floor)
    return np.r_[theta, x, y, q, m, np.log(m) - np.log(q)]


def fit_shape(geom_or_points, pressure: float = 0.0, *, segments: int = 120, contrast: float = 100.0,
              eps0: float = 1e-3, alpha=None, noise=None, fix_chord: bool = False, refine: int = 1,
              min_width: float = 0.0, smoothing="gcv", noise_floor: float = 1e-6,
              alpha_range=(1e-12, 1e0), m_floor: float = 1e-9, fit_tolerance: float = FIT_TOLERANCE,
              warm_starts: bool = True, max_distance: float | None = None,
              minimax_rounds: int = 6) -> ShapeFit:
    """Fit the discrete shape theta and return the kappa of which it is an exact equilibrium.

    Parameters
    ----------
    geom_or_points : SmoothMargin or array_like (M, 2)
        A smoothed margin (:func:`wingopt.inverse.smoothing.smooth_margin`; its ``data``
        are used as the data) or ordered raw points from the anterior to the
        posterior hinge (any rotation, scale and orientation; reversing the
        points maps s -> 1 - s).
    pressure : float
        p L / F.  Sign condition with M = -y + p G; only one-signed moments
        (M < 0 at every interior joint: no inflection) are fitted.
    segments : int
        N (segments of the fitted discrete curve): the discretisation, and nothing
        else.  The smoothing weight does not depend on it.
    contrast : float
        kappa_max = contrast * kappa of the uniform elastica with the data's chord.
    eps0 : float
        Curvature floor |phi'| >= eps0 (1/L), so kappa = |M|/|phi'| stays finite.
    alpha : float, optional
        Weight of int (log kappa)''^2 ds, in L^3 (a continuum quantity); default: the
        largest alpha whose RMS misfit is ``1 + fit_tolerance`` times the floor
        (module docstring).
    noise : float, optional
        sigma per coordinate (L units); default: the estimate of ``smooth_margin``.
    fix_chord : bool or float
        True: fix x_N to the data's chord; a float: allow that much slack; default: free.
    refine : int
        Rounds of re-projecting the data on a fitted polygon before the alpha search
        (correspondence update).
    min_width, smoothing :
        Passed to ``smooth_margin`` when raw points are given (used only for the
        normalisation, the initial correspondences, the start and the noise estimate).
    noise_floor : float
        Lower bound on sigma (noise-free synthetic data).
    fit_tolerance : float
        Relative excess RMS misfit over the floor that the smoothing may spend.
    max_distance : float, optional
        Target largest distance of the fit's rebuild at 2N to the data (L units):
        when the least-squares fit's exceeds it, at most ``minimax_rounds`` Lawson
        refits move it towards the minimax fit (:func:`_minimax`); None (default):
        least squares only.

    Returns
    -------
    ShapeFit

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> from wingopt.inverse.fit import fit_shape
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> fit = fit_shape(np.c_[shape.x, shape.y], segments=60)
    >>> fit.success, fit.status.name, bool(fit.misfit < 1e-3)
    (True, 'SUCCESS', True)
    """
    t_all = time.perf_counter()
    N = int(segments)
    if N < 10:
        raise ValueError(f"segments must be an integer >= 10, got {segments!r}")
    fit_tolerance = float(fit_tolerance)
    if not (np.isfinite(fit_tolerance) and fit_tolerance > 0):
        raise ValueError(f"fit_tolerance must be a positive number, got {fit_tolerance!r}")
    p = float(pressure)
    geom = geom_or_points if isinstance(geom_or_points, SmoothMargin) else \
        smooth_margin(geom_or_points, smoothing=smoothing, min_width=min_width)
    d, sd = data_correspondence(geom)
    sigma = max(float(geom.noise if noise is None else noise), noise_floor)
    chord = float(d[-1, 0])
    kmax = contrast * uniform_kappa_for_chord(chord)
    t0 = time.perf_counter()
    bounds = _bounds(N, fix_chord, chord, np.log(kmax), eps0, m_floor, np.log(kmax / contrast ** 2))
    prob = _FitProblem(N, p, sigma, bounds, _normal_equations(N, d, sd), warm_starts)
    w0 = _lift_all(_start(np.interp((np.arange(N) + 0.5) / N, geom.s, geom.phi), N, eps0), N, p, eps0, m_floor)
    start = w0
    a_start = alpha_range[0] if alpha is None else float(alpha)
    for _ in range(int(refine)):       # correspondences from a first fit's polygon
        r = prob.solve(start, a_start)
        if not r["ok"]:
            break
        sd = _project_on_polygon(_nodes_of(r["w"], N), d)
        prob.ne = _normal_equations(N, d, sd)
        start = r
    if alpha is None:
        res, ms0, floor = _tolerance_alpha(prob, start, alpha_range, d.shape[0], fit_tolerance)
    else:
        res = prob.solve(start, float(alpha))
        ms0 = floor = float("nan")
    if max_distance is not None:
        res, largest, minimax_refits = _minimax(prob, res, d, sd, max_distance, minimax_rounds,
                                                lambda r: _rebuild_score(prob, r, kmax, d))
    else:
        largest, minimax_refits = float("nan"), 0
    res = dict(res, largest=largest, minimax_refits=minimax_refits, floor=floor)
    sn = np.linspace(0.0, 1.0, N + 1)
    ref = np.column_stack([np.interp(sn, geom.s, geom.x), np.interp(sn, geom.s, geom.y)])
    return _shape_fit(prob, res, ms0, kmax, (d, sd, ref), geom.normalised, (t0, t_all))


# ----------------------------------------------------------------------------- fit steps
def _nodes_of(w, N):
    """The (N+1, 2) nodes of an NLP vector w."""
    return np.column_stack([w[N:2 * N + 1], w[2 * N + 1:3 * N + 2]])


class _FitProblem:
    """The NLP of one fit (solvers built once per N, bounds, normal equations, sigma, p) and its solve counts."""

    def __init__(self, N, p, sigma, bounds, ne, warm_starts):
        self.N, self.p, self.sigma, self.bounds, self.ne = N, p, sigma, bounds, ne
        self.warm_starts = warm_starts
        self.solvers, self.aux = _nlp(N)
        self.iterations = 0
        self.solves = 0

    def solve(self, start, alpha, ne=None):
        """One fit at ``alpha`` from a vector w (cold) or a previous result dict (primal-dual warm): a result dict."""
        ne = self.ne if ne is None else ne
        par = np.r_[ne[0], ne[1], ne[2], ne[3], ne[4], 1.0 / (2 * self.sigma ** 2), alpha, 0.0, self.p]
        with IPOPT_LOCK:           # IPOPT is not reentrant; its stats belong to this call
            slv, sol = self._ipopt(start, par)
            st = dict(slv.stats())
        self.iterations += int(st.get("iter_count", 0))
        self.solves += 1
        status = st.get("return_status")
        ok = bool(st.get("success", False)) or status == "Solved_To_Acceptable_Level"
        wv = np.asarray(sol["x"]).ravel()
        mis, pen, M, u = (np.asarray(v).ravel() for v in self.aux(wv, par))
        log.debug("  alpha %.3g: %s, rms %.3g, %d it", alpha, status, np.sqrt(max(mis.item(), 0)),
                  st.get("iter_count", 0))
        return {"w": wv, "ok": ok, "ms": max(mis.item(), 0.0), "M": M, "u": u, "status": status,
                "alpha": alpha, "lam_x": np.asarray(sol["lam_x"]).ravel(), "lam_g": np.asarray(sol["lam_g"]).ravel()}

    def _ipopt(self, start, par):
        """(solver used, solution): warm from a result dict (cold retry on failure), else cold from clipped w."""
        lbx, ubx, lbg, ubg = self.bounds
        if isinstance(start, dict) and self.warm_starts:
            slv = self.solvers[1]
            sol = slv(x0=start["w"], lam_x0=start["lam_x"], lam_g0=start["lam_g"], p=par,
                      lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
            if not slv.stats().get("success", False):
                slv = self.solvers[0]
                sol = slv(x0=start["w"], p=par, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
            return slv, sol
        slv = self.solvers[0]
        w0 = start["w"] if isinstance(start, dict) else start
        return slv, slv(x0=np.clip(w0, lbx, ubx), p=par, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)


def _log_ratio(res, target):
    """The discrepancy function log(ms / target) of a result."""
    return np.log(max(res["ms"], 1e-300) / target)


def misfit_floor(ms_unregularised: float, sigma: float, segments: int, n_data: int) -> float:
    """The continuum best mean-square misfit: the unregularised fit's plus the noise it absorbed.

    An N-segment fit with (almost) no smoothing absorbs about ``sigma^2 N / n_data`` of
    the noise variance; adding it back makes the floor a property of the data (the
    outline's noise and the model's own misfit), not of N.
    """
    return float(ms_unregularised + sigma ** 2 * min(segments / n_data, 1.0))


def _tolerance_alpha(prob, w0, alpha_range, n_data, fit_tolerance, guess=ALPHA_GUESS):
    """The fit at the largest alpha whose RMS misfit is ``(1 + fit_tolerance)`` x the floor.

    The floor is :func:`misfit_floor` of the fit at the lower end of ``alpha_range``
    (nearly unregularised).  The misfit grows with alpha, so the root in log10 alpha
    is bracketed by decade steps from ``guess`` (warm) and polished by the Illinois
    secant to 0.1 % in RMS.  Neither the target nor the search depends on N: the
    regularisation is the continuum problem's.

    Returns (result, unregularised mean square, floor mean square).
    """
    lo, hi = np.log10(alpha_range[0]), np.log10(alpha_range[1])
    r_lo = prob.solve(w0, 10 ** lo)
    floor = misfit_floor(r_lo["ms"], prob.sigma, prob.N, n_data)
    target = floor * (1.0 + fit_tolerance) ** 2
    a = float(np.clip(np.log10(guess), lo, hi))
    cur = prob.solve(r_lo["w"], 10 ** a)        # cold: a warm start from decades away is slower
    fc = _log_ratio(cur, target)
    low, high = [lo, _log_ratio(r_lo, target), r_lo], None
    if fc > 0:
        high = [a, fc, cur]
        while a - 1 > lo:                 # down a decade at a time until below the target
            a -= 1
            nxt = prob.solve(cur, 10 ** a)
            f = _log_ratio(nxt, target)
            if f <= 0:
                low = [a, f, nxt]
                break
            high, cur = [a, f, nxt], nxt
    else:
        low = [a, fc, cur]
        while a + 1 <= hi:                # up a decade at a time until above the target
            a += 1
            nxt = prob.solve(cur, 10 ** a)
            f = _log_ratio(nxt, target)
            if f > 0:
                high = [a, f, nxt]
                break
            low, cur = [a, f, nxt], nxt
    if high is None:                      # the target is met even at the upper end
        return low[2], r_lo["ms"], floor
    if low[1] > 0:                        # even the unregularised fit is above it
        return low[2], r_lo["ms"], floor
    return _secant_alpha(prob, target, low, high), r_lo["ms"], floor


def _secant_alpha(prob, target, low, high, ftol=2e-3, xtol=0.01):
    """Illinois secant in log10 alpha on a bracket [log alpha, F, result] x 2.

    Returns the first result within ``ftol`` of the target, else (the bracket narrower than
    ``xtol`` decades) the bracket's end below the target.
    """
    (lo, fl, r_lo), (hi, fh, r_hi) = low, high
    side = 0
    for _ in range(25):
        if hi - lo < xtol:
            break
        la = (lo * fh - hi * fl) / (fh - fl)
        near = r_lo if abs(la - lo) < abs(la - hi) else r_hi
        r = prob.solve(near, 10 ** la)
        fm = _log_ratio(r, target)
        if fm > 0:
            hi, fh, r_hi = la, fm, r
            if side == -1:
                fl /= 2
            side = -1
        else:
            lo, fl, r_lo = la, fm, r
            if side == 1:
                fh /= 2
            side = 1
        if abs(fm) < ftol:
            return r
    return r_lo




def _rebuild_score(prob, res, kmax, d):
    """Largest distance to the data ``d`` of the kappa's equilibrium at 2N near the fit; inf if none or unstable.

    The same scene as the rebuild (pchip through the joint values, cell
    averages at 2N).  For p = 0 the equilibrium is polished by the project's
    Newton (:func:`wingopt.solvers.newton.solve_levels`) and must be stable (a
    saddle would not be the rebuild); for p != 0 by :func:`equilibrium` (stability not tested).
    """
    from wingopt.results.shape import hausdorff
    fit = _as_fit(res, prob.N, prob.p, kmax)
    M = 2 * prob.N
    if prob.p != 0.0:
        _, ok, xyM = resolution_check(fit, M)
        return hausdorff(xyM, d) if ok else np.inf
    th0 = np.interp((np.arange(M) + 0.5) / M, (np.arange(prob.N) + 0.5) / prob.N, fit.theta)
    from wingopt.discretisation.midpoint import joint_stiffness, pack
    from wingopt.forward.assemble import model_spec
    from wingopt.model import Scene, Stiffness
    from wingopt.solvers import newton
    sf, kf = full_profile(fit.s, fit.kappa)
    nd = Scene(stiffness=Stiffness.from_samples(sf, kf, kind="pchip"), force=1.0).nondimensional()
    raw = newton.solve_levels([model_spec(nd, M)], [th0], [pack(nd, joint_stiffness(nd, M))])[0]
    if not raw.success or newton.stability(raw)[0] != 0:
        return np.inf
    return hausdorff(np.column_stack([raw.x, raw.y]), d)


def _minimax(prob, res, d, sd, target, rounds, score):
    """Lawson's iteration from the least-squares fit towards the smallest *largest* distance.

    The rebuild is judged by its largest distance to the data, and a least-squares
    fit spreads the model error of a stretch the model cannot follow (a notch, a
    lobe by the hinge) as a tall narrow peak.  When ``score(result)`` (the largest
    data distance of the result's rebuild, :func:`_rebuild_score`) exceeds
    ``target``, Lawson's update multiplies each point's weight by its distance
    (correspondences fixed, same alpha) for at most ``rounds`` warm refits, which
    moves the weighted least-squares fit towards the minimax one.  The result
    with the lowest score is kept.

    Returns
    -------
    (result, score, refits) : the kept result (its ``ms`` the unweighted mean
    square), its score and the number of refits made.
    """
    N = prob.N
    best, best_score, used = res, score(res), 0
    if not (target is not None and best_score > target):
        return best, best_score, used
    wt, cur = np.ones(d.shape[0]), res
    for _ in range(int(rounds)):
        dk = _distances(_nodes_of(cur["w"], N), d, sd)
        wt = np.maximum(wt * dk / max(float(dk.mean()), 1e-300), 0.0)
        wt = np.maximum(wt / wt.mean(), 1e-3)
        r2 = prob.solve(cur, cur["alpha"], _normal_equations(N, d, sd, wt))
        used += 1
        if not r2["ok"]:
            break
        cur = r2
        sc = score(cur)
        if sc < best_score:
            xy = _nodes_of(cur["w"], N)
            best, best_score = dict(cur, ms=float(np.mean(_distances(xy, d, sd) ** 2)), weights=wt.copy()), sc
        if best_score <= target:
            break
    log.info("fit_shape: %d minimax refit(s), rebuild distance %.4g (target %.4g)", used, best_score, target)
    return best, best_score, used


def _shape_fit(prob, res, ms0, kmax, data, normalised, times):
    """The ShapeFit of the final result, with kappa in closed form on its curve (the exact discrete equilibrium)."""
    (d, sd, ref), (t0, t_all) = data, times
    N, p, a, sigma = prob.N, prob.p, res["alpha"], prob.sigma
    theta = res["w"][:N]
    xy = _nodes_of(res["w"], N)
    M = joint_moment(xy[:, 0], xy[:, 1], pressure=p)
    kappa = (1.0 / N) * M / np.diff(theta)
    fine = bool(np.all(np.isfinite(kappa)) and np.all(kappa > 0) and abs(xy[-1, 1]) < 1e-8)
    ok = bool(res["ok"] and fine)
    active = int(np.sum(kappa > 0.99 * kmax))
    t_fit = time.perf_counter() - t0
    floor = float(np.sqrt(res["floor"])) if np.isfinite(res.get("floor", np.nan)) else float("nan")
    msg = (f"{res['status']}; alpha {a:.3g} L^3, sigma {sigma:.3g}, misfit {np.sqrt(res['ms']):.3g} "
           f"(floor {floor:.3g}), kappa in [{kappa.min():.3g}, {kappa.max():.3g}], "
           f"cap {kmax:.3g} active at {active} joints, rebuild distance {res.get('largest', np.nan):.3g}"
           + (f" after {res['minimax_refits']} minimax refit(s)" if res.get("minimax_refits") else ""))
    log.info("fit_shape: %s; %.3f s, %d solves", msg, t_fit, prob.solves)
    return ShapeFit(s=np.arange(1, N) / N, kappa=kappa, theta=theta, xy=xy, moment=M,
                    misfit=float(np.sqrt(res["ms"])), misfit_free=float(np.sqrt(ms0)),
                    misfit_floor=floor, noise=sigma, alpha=a, kappa_max=kmax, active=active,
                    success=ok, status=Status.SUCCESS if ok else Status.FIT_NOT_CONVERGED,
                    nit=prob.iterations, solves=prob.solves, time=t_fit,
                    time_total=time.perf_counter() - t_all, pressure=p, data=d, data_s=sd,
                    normalised=normalised, message=msg, largest=float(res.get("largest", np.nan)),
                    minimax_refits=int(res.get("minimax_refits", 0)), weights=res.get("weights"),
                    problem=FitState(w=res["w"], bounds=prob.bounds, normal=prob.ne, segments=N,
                                     target=float(res["ms"]), reference=ref))


# ----------------------------------------------------------------------------- resolution check
@dataclass(frozen=True)
class _Lite:
    s: np.ndarray
    kappa: np.ndarray
    theta: np.ndarray
    xy: np.ndarray
    pressure: float


def _as_fit(res, N, p, kmax):
    w = res["w"]
    theta = w[:N]
    xy = np.column_stack([w[N:2 * N + 1], w[2 * N + 1:3 * N + 2]])
    M = joint_moment(xy[:, 0], xy[:, 1], pressure=p)
    kappa = M / (np.diff(theta) * N)
    kappa = np.where(np.isfinite(kappa) & (kappa > 0), kappa, kmax)
    return _Lite(np.arange(1, N) / N, kappa, theta, xy, p)


def resample_kappa(s, kappa, M):
    """Joint values at j/M (j = 1..M-1) of the profile through the joint samples (pchip in log kappa)."""
    from scipy.interpolate import PchipInterpolator
    sj = np.arange(1, M) / M
    f = PchipInterpolator(s, np.log(kappa), extrapolate=True)
    return np.exp(f(sj))


def equilibrium(kappa_j, theta0, pressure=0.0):
    """The discrete pinned-pinned equilibrium of joint stiffnesses ``kappa_j`` near ``theta0``.

    The project's Newton on the first integral (:func:`wingopt.solvers.scene_newton.solve_levels`,
    O(M) per step, any p): a root-finder, not a minimiser, so it finds the
    equilibrium near the start whether or not it is stable.

    Parameters
    ----------
    kappa_j : ndarray, shape (M-1,)
        kappa at the joints j/M, j = 1..M-1 (F = 1, L = 1).
    theta0 : ndarray, shape (M,)
        Starting segment angles.
    pressure : float
        p L / F.

    Returns
    -------
    raw : RawSolution
        Its ``success`` says whether Newton converged; ``theta``, ``x``, ``y`` the equilibrium.
    """
    from wingopt.discretisation.kinematics import ModelSpec, Parameters
    from wingopt.solvers import scene_newton
    th0 = np.asarray(theta0, float)
    M = th0.size
    kj = np.asarray(kappa_j, float)
    ends = np.r_[kj[0], kj, kj[-1]]               # end values: unused with pinned ends
    spec = ModelSpec(segments=M, pressure=bool(pressure), formulation="lifted" if pressure else "angles")
    return scene_newton.solve_levels([spec], [th0], [Parameters.pack(ends, 1.0, float(pressure), None, None, None)],
                                     check=False)[0]


def resolution_check(fit, M=None):
    """Equilibrium of the fitted kappa at another resolution M (default 2N), by Newton from the fit.

    Returns (max node distance to the fitted curve at equal arc length, converged, nodes (M+1, 2)).
    """
    N = fit.theta.size
    M = 2 * N if M is None else int(M)
    kj = resample_kappa(fit.s, fit.kappa, M)
    th0 = np.interp((np.arange(M) + 0.5) / M, (np.arange(N) + 0.5) / N, fit.theta)
    raw = equilibrium(kj, th0, fit.pressure)
    xyM = np.column_stack([raw.x, raw.y])
    sN = np.linspace(0, 1, N + 1)
    sM = np.linspace(0, 1, M + 1)
    ref = np.column_stack([np.interp(sM, sN, fit.xy[:, 0]), np.interp(sM, sN, fit.xy[:, 1])])
    dist = float(np.max(np.hypot(*(xyM - ref).T)))
    return dist, bool(raw.success), xyM
