"""What an envelope certifies, and an estimate's band as table columns.

:func:`certified_peaks` -- the peaks of kappa every admissible profile has (the rule below);
:func:`band_columns`    -- ``band_lo``, ``band_hi`` and ``identified`` of an estimate on a grid.

The peak rule
-------------
An :class:`wingopt.inverse.envelope.Envelope` bounds the local harmonic mean K_l on the n
stretches that tile the margin.  A **peak is certified at stretch i** when some stretch
j < i and some k > i have ``upper[j] < lower[i]`` and ``upper[k] < lower[i]``: every
admissible profile's K_l is then lower at j and at k than at i, so it has a local maximum
between j and k.  **Distinct certified peaks** must be separated by a **certified valley**,
a stretch v between them with ``upper[v]`` below both peaks' ``lower``: otherwise an
admissible profile may carry one plateau over both and they count once (the stretch with the
highest lower bound of such a group stands for it).

Every "below" holds with a margin of ``MARGIN_DECADES`` (0.1 decade, a factor 1.26):
the bounds are local extremes found by IPOPT on a discretisation, and they themselves
move with N -- between N = 120 and N = 240 on the 17 shared Drosophila and mosquito
photographs by a median 0.003 decade, 0.075 decade at the 90th percentile -- so a
separation thinner than that is not resolved.  (Without the margin one wing of the 17
changed its count between N and 2N, on a 0.014-decade gap; with margins of 0.05 to 0.2
decade no count changes.)
"""

from __future__ import annotations

import numpy as np

__all__ = ["certified_peaks", "certified_valleys", "band_columns", "MARGIN_DECADES"]

#: A bound is "below" another only by at least this many decades (module docstring).
MARGIN_DECADES = 0.1


def _bounds(env):
    try:
        lo = np.asarray(env.lower, float)
        hi = np.asarray(env.upper, float)
    except AttributeError:
        raise TypeError(
            f"env must be an Envelope (lower, upper), got {type(env).__name__}"
        ) from None
    if lo.ndim != 1 or lo.shape != hi.shape:
        raise ValueError(
            f"env: lower and upper must be 1-D of one length, got {lo.shape} and {hi.shape}"
        )
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))) or np.any(hi < lo):
        raise ValueError("env: lower and upper must be finite with lower <= upper")
    return lo, hi


def _candidates(lo, hi):
    """Stretches i with an upper bound below lower[i] on both sides (``hi`` already widened by the margin)."""
    n = lo.size
    out = []
    for i in range(1, n - 1):
        if np.min(hi[:i]) < lo[i] and np.min(hi[i + 1 :]) < lo[i]:
            out.append(i)
    return out


def _margin(margin):
    m = float(MARGIN_DECADES if margin is None else margin)
    if not (np.isfinite(m) and m >= 0):
        raise ValueError(f"margin must be >= 0 decades, got {margin!r}")
    return 10.0**m


def certified_peaks(env, margin: float | None = None) -> list[int]:
    """Indices of the stretches of ``env`` holding the certified peaks (module docstring).

    Each entry is the stretch with the highest lower bound among the candidates of one
    peak; consecutive entries are separated by a certified valley.  ``len(...)`` is the
    number of peaks every admissible profile has.  ``margin``: decades by which a bound must
    be below another (default ``MARGIN_DECADES``; 0 reads the bounds as they are).
    """
    lo, hi = _bounds(env)
    hi = hi * _margin(margin)
    peaks: list[int] = []
    for i in _candidates(lo, hi):
        if not peaks:
            peaks.append(i)
            continue
        j = peaks[-1]
        between = hi[j + 1 : i]
        if between.size and np.min(between) < min(lo[i], lo[j]):
            peaks.append(i)  # a certified valley separates them
        elif lo[i] > lo[j]:
            peaks[-1] = i  # the same peak: keep its best-bounded stretch
    return peaks


def certified_valleys(env, margin: float | None = None) -> list[int]:
    """The stretch of the lowest upper bound between each pair of consecutive certified peaks."""
    _, hi = _bounds(env)
    p = certified_peaks(env, margin)
    return [a + 1 + int(np.argmin(hi[a + 1 : b])) for a, b in zip(p[:-1], p[1:])]


def band_columns(est, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(band_lo, band_hi, identified)`` of a StiffnessEstimate at arc positions ``s``.

    With an envelope (``band_kind == "envelope"``) each s takes its stretch's bounds and
    mask (``identified`` 1.0 or 0.0); a bootstrap band is interpolated and ``identified`` is
    NaN; without a band all three are NaN.
    """
    s = np.asarray(s, float)
    nan = np.full(s.shape, np.nan)
    env = getattr(est, "envelope", None)
    if env is not None:
        lo, hi, ident = env.on(s)
        return np.asarray(lo, float), np.asarray(hi, float), np.asarray(ident, float)
    if getattr(est, "band", None) is not None:
        return np.interp(s, est.s, est.band[0]), np.interp(s, est.s, est.band[1]), nan
    return nan, nan.copy(), nan.copy()
