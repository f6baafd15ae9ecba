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
the length of the lightly smoothed curve from :func:`wingopt.imaging.smoothing.smooth_margin`)
are given arc-length positions s_k by projecting them on that smoothed curve;
the model position at s_k is the linear interpolation between nodes.  The
misfit is the mean squared point-to-model distance (a quadratic form in the
nodes with a tridiagonal matrix, so the NLP is sparse and built once per N).

Regularisation rule (a property of the continuum problem)
---------------------------------------------------------
The penalty alpha int (log kappa)''^2 ds has alpha in units of L^3 and is chosen from
the data alone, never from N: the largest alpha whose RMS misfit is ``(1 +
fit_tolerance)`` times the *misfit floor*, the continuum best fit
(:mod:`wingopt.inverse.regularisation`).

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
fit's rebuild at 2N (:func:`~wingopt.inverse.resolution.rebuild_distance`: the project's Newton polish,
stable equilibria only) exceeds ``max_distance``, Lawson's iteration multiplies each
point's weight by its distance and refits warm at the same alpha, at most
``minimax_rounds`` times; the refit whose rebuild lies closest is kept.  On a
synthetic notch 4.4 % of L deep this takes the rebuild from 2.7 % to 1.8 % of L.

Modules
-------
This module holds the fit's result (:class:`ShapeFit`) and its steps (:func:`fit_shape`);
the NLP, its bounds, data term and start are :mod:`wingopt.inverse.fit_problem`, the choice
of alpha :mod:`wingopt.inverse.regularisation`, and the fitted kappa's equilibrium at
other resolutions :mod:`wingopt.inverse.resolution`.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from wingopt.discretisation.midpoint import joint_moment
from wingopt.imaging.smoothing import SmoothMargin, smooth_margin
from wingopt.inverse.fit_problem import (
    FitProblem,
    data_correspondence,
    initial_point,
    normal_equations,
    project_on_polygon,
    reachable_bounds,
    shape_nlp,
    uniform_kappa_for_chord,
)
from wingopt.inverse.regularisation import FIT_TOLERANCE, misfit_floor, tolerance_alpha
from wingopt.inverse.resolution import (
    equilibrium,
    full_profile,
    rebuild_distance,
    resample_kappa,
    resolution_check,
)
from wingopt.results.status import Status

log = logging.getLogger(__name__)

__all__ = [
    "fit_shape",
    "ShapeFit",
    "FitState",
    "FIT_TOLERANCE",
    "shape_nlp",
    "data_correspondence",
    "misfit_floor",
    "equilibrium",
    "resample_kappa",
    "resolution_check",
    "full_profile",
]


# ----------------------------------------------------------------------------- result
@dataclass(frozen=True)
class FitState:
    """What a further constrained solve on a fit's NLP needs (:mod:`wingopt.inverse.envelope`).

    ``w`` is the fit's full NLP vector (angles, nodes, curvature and moment magnitudes,
    log kappa), ``bounds`` its (lbx, ubx, lbg, ubg), ``normal`` the normal equations of
    the misfit (the data correspondences of the final solve), ``target`` its mean square,
    ``reference`` the smoothed data curve at the nodes' arc lengths j/N.

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> from wingopt.inverse.fit import fit_shape
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> fit = fit_shape(np.c_[shape.x, shape.y], segments=40)
    >>> st = fit.problem
    >>> st.segments, st.w.size, st.reference.shape          # 3N + 2 + 3 (N - 1) NLP variables
    (40, 239, (41, 2))
    >>> bool(np.isclose(np.sqrt(st.target), fit.misfit))    # the final solve's mean square is the fit's
    True
    """

    w: np.ndarray
    bounds: tuple
    normal: tuple
    segments: int
    target: float
    reference: np.ndarray  # (N+1, 2) the smoothed data curve at the nodes' arc lengths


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

    Examples
    --------
    The fitted curve is an exact discrete equilibrium of its kappa, kappa_j = h M_j / dtheta_j,
    close to the true kappa at the joints:

    >>> import numpy as np, wingopt
    >>> from wingopt.inverse.fit import fit_shape
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> fit = fit_shape(np.c_[shape.x, shape.y], segments=40)
    >>> fit.s.shape, fit.kappa.shape, fit.theta.shape, fit.xy.shape
    ((39,), (39,), (40,), (41, 2))
    >>> bool(np.allclose(fit.kappa, fit.moment / np.diff(fit.theta) / 40))
    True
    >>> mid = (fit.s > 0.1) & (fit.s < 0.9)
    >>> bool(np.max(np.abs(fit.kappa[mid] / k(fit.s[mid]) - 1)) < 0.05)
    True
    >>> s, kappa = fit.kappa_full()                          # extended to s = 0 and 1
    >>> float(s[0]), float(s[-1]), bool(kappa[0] == fit.kappa[0])
    (0.0, 1.0, True)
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


def fit_shape(
    geom_or_points,
    pressure: float = 0.0,
    *,
    segments: int = 120,
    contrast: float = 100.0,
    eps0: float = 1e-3,
    alpha=None,
    noise=None,
    fix_chord: bool = False,
    refine: int = 1,
    min_width: float = 0.0,
    smoothing="gcv",
    noise_floor: float = 1e-6,
    alpha_range=(1e-12, 1e0),
    m_floor: float = 1e-9,
    fit_tolerance: float = FIT_TOLERANCE,
    warm_starts: bool = True,
    max_distance: float | None = None,
    minimax_rounds: int = 6,
) -> ShapeFit:
    """Fit the discrete shape theta and return the kappa of which it is an exact equilibrium.

    Parameters
    ----------
    geom_or_points : SmoothMargin or array_like (M, 2)
        A smoothed margin (:func:`wingopt.imaging.smoothing.smooth_margin`; its ``data``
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
        refits move it towards the minimax fit (module docstring); None (default):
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
    geom = (
        geom_or_points
        if isinstance(geom_or_points, SmoothMargin)
        else smooth_margin(geom_or_points, smoothing=smoothing, min_width=min_width)
    )
    d, sd = data_correspondence(geom)
    sigma = max(float(geom.noise if noise is None else noise), noise_floor)
    chord = float(d[-1, 0])
    kmax = contrast * uniform_kappa_for_chord(chord)
    t0 = time.perf_counter()
    bounds = reachable_bounds(
        N, fix_chord, chord, np.log(kmax), eps0, m_floor, np.log(kmax / contrast**2)
    )
    prob = FitProblem(N, p, sigma, bounds, normal_equations(N, d, sd), warm_starts)
    w0 = initial_point(np.interp((np.arange(N) + 0.5) / N, geom.s, geom.phi), N, p, eps0, m_floor)
    start = w0
    a_start = alpha_range[0] if alpha is None else float(alpha)
    for _ in range(int(refine)):  # correspondences from a first fit's polygon
        r = prob.solve(start, a_start)
        if not r["ok"]:
            break
        sd = project_on_polygon(prob.nodes(r["w"]), d)
        prob.ne = normal_equations(N, d, sd)
        start = r
    if alpha is None:
        res, ms0, floor = tolerance_alpha(prob, start, alpha_range, d.shape[0], fit_tolerance)
    else:
        res = prob.solve(start, float(alpha))
        ms0 = floor = float("nan")
    if max_distance is not None:
        res, largest, minimax_refits = _minimax(
            prob,
            res,
            d,
            sd,
            max_distance,
            minimax_rounds,
            lambda r: rebuild_distance(_as_fit(r, N, p, kmax), d),
        )
    else:
        largest, minimax_refits = float("nan"), 0
    res = dict(res, largest=largest, minimax_refits=minimax_refits, floor=floor)
    sn = np.linspace(0.0, 1.0, N + 1)
    ref = np.column_stack([np.interp(sn, geom.s, geom.x), np.interp(sn, geom.s, geom.y)])
    return _shape_fit(prob, res, ms0, kmax, (d, sd, ref), geom.normalised, (t0, t_all))


# ----------------------------------------------------------------------------- fit steps
def _minimax(prob, res, d, sd, target, rounds, score):
    """Lawson's iteration from the least-squares fit towards the smallest *largest* distance.

    The rebuild is judged by its largest distance to the data, and a least-squares
    fit spreads the model error of a stretch the model cannot follow (a notch, a
    lobe by the hinge) as a tall narrow peak.  When ``score(result)`` (the largest
    data distance of the result's rebuild,
    :func:`~wingopt.inverse.resolution.rebuild_distance`) exceeds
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
        dk = _distances(prob.nodes(cur["w"]), d, sd)
        wt = np.maximum(wt * dk / max(float(dk.mean()), 1e-300), 0.0)
        wt = np.maximum(wt / wt.mean(), 1e-3)
        r2 = prob.solve(cur, cur["alpha"], normal_equations(N, d, sd, wt))
        used += 1
        if not r2["ok"]:
            break
        cur = r2
        sc = score(cur)
        if sc < best_score:
            xy = prob.nodes(cur["w"])
            best, best_score = (
                dict(cur, ms=float(np.mean(_distances(xy, d, sd) ** 2)), weights=wt.copy()),
                sc,
            )
        if best_score <= target:
            break
    log.info(
        "fit_shape: %d minimax refit(s), rebuild distance %.4g (target %.4g)",
        used,
        best_score,
        target,
    )
    return best, best_score, used


def _distances(xy, d, s):
    """Distance of each data point to the polygon ``xy`` (N+1, 2) at arc positions s (uniform nodes)."""
    t = np.linspace(0.0, 1.0, xy.shape[0])
    return np.hypot(d[:, 0] - np.interp(s, t, xy[:, 0]), d[:, 1] - np.interp(s, t, xy[:, 1]))


def _shape_fit(prob, res, ms0, kmax, data, normalised, times):
    """The ShapeFit of the final result, with kappa in closed form on its curve (the exact discrete equilibrium)."""
    (d, sd, ref), (t0, t_all) = data, times
    N, p, a, sigma = prob.N, prob.p, res["alpha"], prob.sigma
    theta = res["w"][:N]
    xy = prob.nodes(res["w"])
    M = joint_moment(xy[:, 0], xy[:, 1], pressure=p)
    kappa = (1.0 / N) * M / np.diff(theta)
    fine = bool(np.all(np.isfinite(kappa)) and np.all(kappa > 0) and abs(xy[-1, 1]) < 1e-8)
    ok = bool(res["ok"] and fine)
    active = int(np.sum(kappa > 0.99 * kmax))
    t_fit = time.perf_counter() - t0
    floor = float(np.sqrt(res["floor"])) if np.isfinite(res.get("floor", np.nan)) else float("nan")
    msg = (
        f"{res['status']}; alpha {a:.3g} L^3, sigma {sigma:.3g}, misfit {np.sqrt(res['ms']):.3g} "
        f"(floor {floor:.3g}), kappa in [{kappa.min():.3g}, {kappa.max():.3g}], "
        f"cap {kmax:.3g} active at {active} joints, rebuild distance {res.get('largest', np.nan):.3g}"
        + (f" after {res['minimax_refits']} minimax refit(s)" if res.get("minimax_refits") else "")
    )
    log.info("fit_shape: %s; %.3f s, %d solves", msg, t_fit, prob.solves)
    return ShapeFit(
        s=np.arange(1, N) / N,
        kappa=kappa,
        theta=theta,
        xy=xy,
        moment=M,
        misfit=float(np.sqrt(res["ms"])),
        misfit_free=float(np.sqrt(ms0)),
        misfit_floor=floor,
        noise=sigma,
        alpha=a,
        kappa_max=kmax,
        active=active,
        success=ok,
        status=Status.SUCCESS if ok else Status.FIT_NOT_CONVERGED,
        nit=prob.iterations,
        solves=prob.solves,
        time=t_fit,
        time_total=time.perf_counter() - t_all,
        pressure=p,
        data=d,
        data_s=sd,
        normalised=normalised,
        message=msg,
        largest=float(res.get("largest", np.nan)),
        minimax_refits=int(res.get("minimax_refits", 0)),
        weights=res.get("weights"),
        problem=FitState(
            w=res["w"],
            bounds=prob.bounds,
            normal=prob.ne,
            segments=N,
            target=float(res["ms"]),
            reference=ref,
        ),
    )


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
    xy = np.column_stack([w[N : 2 * N + 1], w[2 * N + 1 : 3 * N + 2]])
    M = joint_moment(xy[:, 0], xy[:, 1], pressure=p)
    kappa = M / (np.diff(theta) * N)
    kappa = np.where(np.isfinite(kappa) & (kappa > 0), kappa, kmax)
    return _Lite(np.arange(1, N) / N, kappa, theta, xy, p)
