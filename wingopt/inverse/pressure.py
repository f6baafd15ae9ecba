"""Which pressures a margin allows: the kappa >= 0 pressure interval and the tension study.

At fixed shape the moment ``N = -y + (P / d) Q`` (:mod:`wingopt.inverse.moment`) is affine
in the total pressure P = p d / F, and kappa = N / phi' >= 0 at a point iff ``N phi' >= 0``:
:func:`pressure_interval` finds the P for which a kappa >= 0 fit exists, and
:func:`tension_study` sweeps P and checks that interval against the kappa >= 0 least squares.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wingopt.imaging.polyline import validate_points
from wingopt.imaging.smoothing import SmoothMargin, smooth_margin
from wingopt.inverse.estimators.closed import closed_form
from wingopt.inverse.estimators.lsq import moment_least_squares_sweep
from wingopt.inverse.moment import moment_balance, pressure_moment

__all__ = ["TensionStudy", "pressure_interval", "tension_study", "tension_threshold_range"]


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

    Examples
    --------
    A margin made without pressure admits kappa >= 0 from any tension up to a blade
    pressure P of about 1.34; every point of a sweep inside that range has no violation:

    >>> import numpy as np, wingopt
    >>> from wingopt.inverse import tension_study
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> study = tension_study(np.c_[shape.x, shape.y], np.linspace(-0.2, 0.2, 9), lsq=False)
    >>> study.totals.size, bool(np.all(study.violation == 0)), bool(study.min_kappa.min() > 0)
    (9, True, True)
    >>> study.interval[0], round(study.interval[1], 2)
    (-inf, 1.34)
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
    Q = pressure_moment(geom)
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
    Q = pressure_moment(geom)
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
                px, py = x[i : j + 1], y[i : j + 1]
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
        a, b = grid[i], grid[i + direction]  # a ok, b not ok: bisect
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
    return smooth_margin(
        validate_points(points, "points"), smoothing=smoothing, samples=samples, min_width=min_width
    )


def _noise_tolerance(geom):
    return max(3.0 * geom.noise, 1e-6)


def pressure_interval(
    points,
    *,
    window=(0.05, 0.95),
    violation_tolerance="auto",
    smoothing="gcv",
    samples: int = 401,
    min_width: float = 0.0,
):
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
        Passed to :func:`wingopt.imaging.smoothing.smooth_margin`.

    Returns
    -------
    lo, hi : float
        Interval ends (``-inf``/``inf`` when unbounded; ``nan, nan`` when empty).
        p > 0 pushes the margin outward; P < 0 is tension.

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> lo, hi = wingopt.pressure_interval(np.c_[shape.x, shape.y])
    >>> bool(lo <= 0 <= hi)                  # the shape was made without pressure
    True
    """
    geom = _geom_for(points, smoothing, samples, min_width)
    w = _check_window(window)
    ntol = _noise_tolerance(geom)
    if isinstance(violation_tolerance, str):
        if violation_tolerance == "strict":
            return _interval_from_constraints(geom, w, ntol)
        if violation_tolerance != "auto":
            raise ValueError(
                f"violation_tolerance must be 'auto', 'strict' or a float, got {violation_tolerance!r}"
            )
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


def tension_study(
    points,
    totals=None,
    *,
    window=(0.05, 0.95),
    smoothing="gcv",
    samples: int = 401,
    lsq: bool = True,
) -> TensionStudy:
    """Sweep total pressure and check the kappa >= 0 interval two ways.

    Parameters
    ----------
    points : array_like, shape (M, 2), or SmoothMargin
    totals : array_like, optional
        Total pressures P = p d / F; default ``linspace(-0.4, 0.4, 81)``.

    Returns
    -------
    TensionStudy

    Examples
    --------
    The violation-depth interval, the closed form's exact one and the least squares' check
    agree on a clean synthetic margin (the sweep's ends are the least squares' limits):

    >>> import numpy as np, wingopt
    >>> from wingopt.inverse import tension_study
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> study = tension_study(np.c_[shape.x, shape.y], np.linspace(-0.2, 0.2, 9))
    >>> [round(v, 2) for v in (*study.interval, *study.strict_interval, *study.lsq_interval)]
    [-inf, 1.34, -inf, 1.34, -0.2, 0.2]
    """
    geom = _geom_for(points, smoothing, samples)
    w = _check_window(window)
    totals = np.linspace(-0.4, 0.4, 81) if totals is None else np.asarray(totals, dtype=float)
    ntol = _noise_tolerance(geom)
    floor = _violation(geom, 0.0, w)
    tol = _auto_depth_tolerance(geom, w)
    sel = (geom.s >= w[0]) & (geom.s <= w[1])
    viol = _violations(geom, totals, w)
    mink = np.array([float(np.nanmin(closed_form(geom, P / geom.chord)[0][sel])) for P in totals])
    if lsq:
        ks = moment_least_squares_sweep(geom, totals / geom.chord, nodes=101)
        mis = np.array(
            [
                float(np.max(np.abs(k * geom.dphi - moment_balance(geom, P / geom.chord)[0])[sel]))
                for k, P in zip(ks, totals)
            ]
        )
    else:
        mis = np.full(totals.shape, np.nan)
    if lsq:
        mis0 = float(np.interp(0.0, totals, mis)) if totals.min() <= 0 <= totals.max() else 0.0
        ok = mis <= max(tol, mis0) * 1.5
        lsq_int = (
            (float(totals[ok].min()), float(totals[ok].max()))
            if ok.any()
            else (float("nan"), float("nan"))
        )
    else:
        lsq_int = (float("nan"), float("nan"))
    return TensionStudy(
        totals,
        viol,
        mink,
        mis,
        _depth_interval(geom, w, tol),
        _interval_from_constraints(geom, w, ntol),
        lsq_int,
        tol,
        ntol,
        floor,
        w,
        geom.chord,
    )


def tension_threshold_range(
    geom: SmoothMargin, env, s_kappa, kappa, *, identified_only: bool = False
) -> dict:
    """The tension threshold over an envelope of kappa (:mod:`wingopt.inverse.envelope`).

    At fixed shape the first integral gives ``kappa(s; P) = kappa(s; 0) + P Q(s) / (d phi'(s))``
    (:mod:`wingopt.inverse.moment`), so a point turns kappa < 0 under tension (P < 0) at
    ``T(s) = -kappa(s; 0) d phi'(s) / Q(s)``, where ``Q phi' > 0``; the profile's threshold is
    the T(s) nearest 0.  The rule: the **members at the envelope's bounds** are the estimate
    ``kappa`` rescaled on each stretch i so that its local harmonic mean is the stretch's
    lower bound (``kappa * lower_i / estimate_i``: the lower member, the threshold nearest 0)
    or its upper bound (the upper member, the farthest); ``Q`` and ``phi'`` are the curve
    ``geom``'s (the fit's, which every member follows within the misfit).  T is monotone in
    the scale, so every member of that family with K_l inside the envelope -- the estimate
    among them -- has its threshold in ``[T_upper, T_lower]``.

    Parameters
    ----------
    geom : SmoothMargin
        The curve, in the envelope's frame (s = 0 at the same hinge), L = 1.
    env : Envelope
    s_kappa, kappa : array_like
        The estimate's kappa(s) at P = 0 (the profile whose K_l is ``env.estimate``).
    identified_only : bool
        Only the identified stretches (where the envelope is informative).

    Returns
    -------
    dict
        ``T_lower``, ``T_upper``, ``T_estimate`` (total pressure / F, NaN where no point can
        turn negative under tension) and ``s_lower``, ``s_upper``, ``s_estimate`` (where).
    """
    if not isinstance(geom, SmoothMargin):
        raise TypeError(f"geom must be a SmoothMargin, got {type(geom).__name__}")
    for name in ("s", "lower", "upper", "estimate", "identified"):
        if not hasattr(env, name):
            raise TypeError(
                f"env must be an Envelope (s, lower, upper, estimate, identified), "
                f"got {type(env).__name__}"
            )
    s_kappa, kappa = np.asarray(s_kappa, float), np.asarray(kappa, float)
    if s_kappa.ndim != 1 or s_kappa.shape != kappa.shape or s_kappa.size < 2:
        raise ValueError(
            f"s_kappa and kappa must be 1-D of one length >= 2, got {s_kappa.shape} and {kappa.shape}"
        )
    d = float(geom.x[-1])
    Q = pressure_moment(geom)
    i = env.stretch_of(geom.s)
    k0 = np.interp(geom.s, s_kappa, kappa)
    with np.errstate(divide="ignore", invalid="ignore"):
        rate = -d * geom.dphi / Q  # T(s) = kappa(s; 0) * rate(s)
    sel = np.isfinite(rate) & (rate < 0) & (Q * geom.dphi > 0) & np.isfinite(k0) & (k0 > 0)
    sel[[0, -1]] = False  # the pinned ends: Q = 0
    if identified_only:
        sel &= np.asarray(env.identified, bool)[i]
    est = np.asarray(env.estimate, float)[i]
    out = {}
    for key, scale in (
        ("lower", np.asarray(env.lower, float)[i] / est),
        ("upper", np.asarray(env.upper, float)[i] / est),
        ("estimate", np.ones_like(est)),
    ):
        T = k0 * scale * rate
        if np.any(sel):
            j = int(np.nonzero(sel)[0][np.argmax(T[sel])])
            out[f"T_{key}"], out[f"s_{key}"] = float(T[j]), float(geom.s[j])
        else:
            out[f"T_{key}"], out[f"s_{key}"] = float("nan"), float("nan")
    return out
