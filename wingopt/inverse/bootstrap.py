"""A bootstrap band on kappa(s): the reported estimator re-run on resampled contour noise.

The smoothed margin plus resampled residuals (moving blocks of length ``max(1, 2 w / h)``
samples, w the smoothing width) makes each replicate; each is smoothed with the same window
(``geom.window``) and re-fitted by the *same* estimator, with the same options, as the
estimate it belongs to (the fit only, without the rebuild check).  Replicates whose fit does
not converge are left out.

What the band is: the spread of the estimator under contour noise.  It cannot see the
ambiguity of a real outline that the model does not fit exactly (many kappa share a misfit
of about 1 % of L); it is labelled ``band_kind="bootstrap"`` on the estimate.
"""

from __future__ import annotations

import logging

import numpy as np

from wingopt.imaging.polyline import validate_points
from wingopt.imaging.smoothing import SmoothMargin, smooth_margin
from wingopt.inverse.estimators import DEFAULT_METHOD, method_options

__all__ = ["DEFAULT_REPLICATES", "bootstrap_kappa", "stiffness_band"]

log = logging.getLogger(__name__)

#: Replicates of ``infer_stiffness(band="bootstrap")``.  With the default method a replicate
#: is one shape fit (0.4-1.1 s on an idle core for a *Drosophila* photograph): measured
#: 0.63-1.83 s a replicate on three shared photographs on a loaded 2-core machine, so the
#: band adds 6-18 s to a wing's 1.0-1.6 s.  Its 5 % and 95 % quantiles lie between the two
#: smallest and the two largest replicates: a coarse band.  Ask for more with ``band=<count>``.
DEFAULT_REPLICATES = 10


def bootstrap_kappa(
    points,
    *,
    pressure: float = 0.0,
    method=DEFAULT_METHOD,
    replicates: int = DEFAULT_REPLICATES,
    seed: int = 0,
    geom: SmoothMargin | None = None,
    max_rebuild_error: float = 0.02,
) -> np.ndarray:
    """kappa of each bootstrap replicate whose fit converged, on ``geom.s``.

    Parameters
    ----------
    points : array_like, shape (M, 2)
        The margin (as given to :func:`wingopt.infer_stiffness`).
    pressure : float
        p L / F.
    method : str or options object
        The estimator re-run on each replicate (:func:`wingopt.inverse.estimators.method_options`).
    replicates : int
        Number of replicates drawn (>= 1).
    seed : int
        Seed of the block resampling.
    geom : SmoothMargin, optional
        The smoothing of ``points`` the estimate used (default: ``smooth_margin(points)``).
    max_rebuild_error : float
        Passed to the estimator (the shape fit aims within a fraction of it).

    Returns
    -------
    ndarray, shape (R, n)
        R <= ``replicates`` rows, n = ``geom.s.size``.

    Raises
    ------
    ValueError
        When every replicate failed.
    """
    opts = method_options(method)
    replicates = int(replicates)
    if replicates < 1:
        raise ValueError(f"replicates must be >= 1, got {replicates}")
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
    ks = []
    for _ in range(replicates):
        starts = rng.integers(0, max(1, m - block), size=m // block + 1)
        idx = np.concatenate([np.arange(a, a + block) for a in starts])[:m]
        idx = np.clip(idx, 0, m - 1)
        rep = fit + res[idx]
        rep[0], rep[-1] = fit[0], fit[-1]
        try:
            g = smooth_margin(rep, smoothing=geom.window, samples=geom.s.size)
            e = opts.estimate(g, pressure, max_rebuild_error=max_rebuild_error)
        except ValueError as exc:
            log.debug("bootstrap replicate failed: %s", exc)
            continue
        if not e.success:
            log.debug("bootstrap replicate left out: %s", e.message)
            continue
        ks.append(np.interp(geom.s, g.s, e.kappa))
    if not ks:
        raise ValueError(f"points: every bootstrap replicate of method {opts.name!r} failed")
    log.info("bootstrap (%s): %d of %d replicates converged", opts.name, len(ks), replicates)
    return np.asarray(ks)


def stiffness_band(
    points,
    *,
    pressure: float = 0.0,
    method=DEFAULT_METHOD,
    replicates: int = DEFAULT_REPLICATES,
    level: float = 0.9,
    seed: int = 0,
    geom: SmoothMargin | None = None,
    max_rebuild_error: float = 0.02,
):
    """Bootstrap band on kappa(s) from contour noise (module docstring).

    Parameters are those of :func:`bootstrap_kappa`, and ``level`` in (0, 1).

    Returns
    -------
    lo, hi : ndarray, shape (n,)
        Pointwise ``(1 - level)/2`` and ``(1 + level)/2`` quantiles of the replicates.

    Examples
    --------
    Five replicates of the moment least squares on a margin with noise 1e-4 L: a band a
    few per cent wide in the middle of the margin:

    >>> import numpy as np, wingopt
    >>> from wingopt.inverse import stiffness_band
    >>> from wingopt.imaging.smoothing import smooth_margin
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 1000)
    >>> points = np.c_[shape.x, shape.y] + 1e-4 * np.random.default_rng(0).standard_normal((1001, 2))
    >>> geom = smooth_margin(points)
    >>> lo, hi = stiffness_band(points, method="lsq", replicates=5, geom=geom)
    >>> mid = (geom.s > 0.2) & (geom.s < 0.8)
    >>> lo.shape, bool(np.all(lo <= hi)), bool(1.0 < np.median(hi[mid] / lo[mid]) < 1.1)
    ((401,), True, True)
    """
    level = float(level)
    if not 0 < level < 1:
        raise ValueError(f"level must lie in (0, 1), got {level}")
    ks = bootstrap_kappa(
        points,
        pressure=pressure,
        method=method,
        replicates=replicates,
        seed=seed,
        geom=geom,
        max_rebuild_error=max_rebuild_error,
    )
    q = (1 - level) / 2
    return np.nanquantile(ks, q, axis=0), np.nanquantile(ks, 1 - q, axis=0)
