"""The shape fit's smoothing weight alpha: the misfit floor and the fit tolerance.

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
  Illinois secant to 0.1 % in RMS (:func:`tolerance_alpha`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["FIT_TOLERANCE", "ALPHA_GUESS", "misfit_floor", "tolerance_alpha"]

#: The default fit tolerance: the reported fit's RMS misfit is (1 + FIT_TOLERANCE) x the floor.
FIT_TOLERANCE = 0.15
#: Where the alpha search starts (L^3; about where real outlines end up).
ALPHA_GUESS = 3e-5


def misfit_floor(ms_unregularised: float, sigma: float, segments: int, n_data: int) -> float:
    """The continuum best mean-square misfit: the unregularised fit's plus the noise it absorbed.

    An N-segment fit with (almost) no smoothing absorbs about ``sigma^2 N / n_data`` of
    the noise variance; adding it back makes the floor a property of the data (the
    outline's noise and the model's own misfit), not of N.

    Examples
    --------
    Pure noise sigma = 1e-3 on 1000 points: a 100-segment fit leaves 0.9 sigma^2, and the
    floor is sigma^2 again:

    >>> from wingopt.inverse.regularisation import misfit_floor
    >>> print(f"{misfit_floor(0.9e-6, 1e-3, 100, 1000):.3g}")
    1e-06
    """
    return float(ms_unregularised + sigma**2 * min(segments / n_data, 1.0))


def _log_ratio(res, target):
    """The discrepancy function log(ms / target) of a result."""
    return np.log(max(res["ms"], 1e-300) / target)


def tolerance_alpha(prob, w0, alpha_range, n_data, fit_tolerance, guess=ALPHA_GUESS):
    """The fit at the largest alpha whose RMS misfit is ``(1 + fit_tolerance)`` x the floor.

    The floor is :func:`misfit_floor` of the fit at the lower end of ``alpha_range``
    (nearly unregularised).  The misfit grows with alpha, so the root in log10 alpha
    is bracketed by decade steps from ``guess`` (warm) and polished by the Illinois
    secant to 0.1 % in RMS.  Neither the target nor the search depends on N: the
    regularisation is the continuum problem's.

    Parameters
    ----------
    prob : FitProblem
        The fit's NLP (:class:`wingopt.inverse.fit_problem.FitProblem`).
    w0 : ndarray or dict
        The start of the first (unregularised) solve: an NLP vector or a previous result.
    alpha_range : (float, float)
        The lower and upper end of alpha (L^3).
    n_data : int
        Number of data points.
    fit_tolerance : float
        Relative excess RMS misfit over the floor.

    Returns
    -------
    (result, unregularised mean square, floor mean square)

    Examples
    --------
    Noisy points (sigma = 1e-3) of a circular arc of length 1 at N = 12:

    >>> import numpy as np
    >>> from wingopt.inverse.fit_problem import (FitProblem, initial_point, normal_equations,
    ...                                          reachable_bounds)
    >>> from wingopt.inverse.regularisation import tolerance_alpha
    >>> R = 1 / (np.pi - 2)
    >>> t = np.linspace(np.pi - 1, 1, 400)
    >>> d = R * np.c_[np.cos(t) - np.cos(np.pi - 1), np.sin(t) - np.sin(1)]
    >>> d = d + 1e-3 * np.random.default_rng(0).standard_normal(d.shape)
    >>> sd, N = np.linspace(0, 1, 400), 12
    >>> prob = FitProblem(N, 0.0, 1e-3, reachable_bounds(N, True, d[-1, 0], np.log(10.0), 1e-3, 1e-9),
    ...                   normal_equations(N, d, sd), warm_starts=True)
    >>> w0 = initial_point((np.pi / 2 - 1) * (1 - 2 * (np.arange(N) + 0.5) / N), N, 0.0)
    >>> res, ms0, floor = tolerance_alpha(prob, w0, (1e-12, 1.0), d.shape[0], 0.15)
    >>> print(f"{np.sqrt(res['ms'] / floor):.2f}")                # 1 + the fit tolerance
    1.15
    """
    lo, hi = np.log10(alpha_range[0]), np.log10(alpha_range[1])
    r_lo = prob.solve(w0, 10**lo)
    floor = misfit_floor(r_lo["ms"], prob.sigma, prob.N, n_data)
    target = floor * (1.0 + fit_tolerance) ** 2
    a = float(np.clip(np.log10(guess), lo, hi))
    cur = prob.solve(r_lo["w"], 10**a)  # cold: a warm start from decades away is slower
    fc = _log_ratio(cur, target)
    low, high = [lo, _log_ratio(r_lo, target), r_lo], None
    if fc > 0:
        high = [a, fc, cur]
        while a - 1 > lo:  # down a decade at a time until below the target
            a -= 1
            nxt = prob.solve(cur, 10**a)
            f = _log_ratio(nxt, target)
            if f <= 0:
                low = [a, f, nxt]
                break
            high, cur = [a, f, nxt], nxt
    else:
        low = [a, fc, cur]
        while a + 1 <= hi:  # up a decade at a time until above the target
            a += 1
            nxt = prob.solve(cur, 10**a)
            f = _log_ratio(nxt, target)
            if f > 0:
                high = [a, f, nxt]
                break
            low, cur = [a, f, nxt], nxt
    if high is None:  # the target is met even at the upper end
        return low[2], r_lo["ms"], floor
    if low[1] > 0:  # even the unregularised fit is above it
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
        r = prob.solve(near, 10**la)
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
