"""Do features of kappa(s) sit at the vein junctions more than chance?  A calibrated test.

Data: for each wing, log kappa on the estimate's s grid, the *identified* stretch (where the
data determine kappa) and the junctions' positions on the same arc (``s_kappa`` of
:func:`wingopt.inverse.junctions.junction_table`).

Identified stretch
------------------
``est.identified`` when the estimate carries it (a boolean mask over ``est.s``); else the
stand-in :data:`STAND_IN_RULE`: s in [0.1, 0.9] (away from the hinges, where the shape fit
pins kappa to its cap or floor) and kappa below 0.95 times the fit's cap.

Statistics
----------
One value per junction; a wing's junctions outside its identified stretch are left out, in the
data and in every null draw alike.

- ``"extremum"`` (the primary one): the distance in s/L from the junction to the nearest local
  extremum of log kappa inside the identified stretch, an extremum being a peak or trough of
  prominence at least ``prominence`` (in log kappa, default 0.1: a 10 % bump).  Small values
  mean features at junctions; the p-value is the lower tail.
- ``"slope"``: the mean of abs(d log kappa / ds) over the identified points within ``delta`` of
  the junction.  Large values mean features; the upper tail.

The pooled statistic is the mean over all wings' junctions; the per-landmark one the mean over
wings of one landmark's value.  A wing whose identified hull is shorter than its junctions' span
has no admissible shift: it is left out (and named in the message).

Null
----
``null="shift"`` (the default): each wing's junctions are shifted together by one uniform random
amount among those that keep them all inside its identified hull [a, b] (the first to the last
identified s): the spacing is kept exactly, their position against the kappa profile is random.
``null="cyclic"``: the shift is uniform in [0, b - a) and wraps round within [a, b] (a junction
pushed past b re-enters at a, which breaks the spacing of the set).  ``nulls`` draws
(independent across wings) give the null distribution; p = (1 + #{null at least as extreme}) /
(1 + nulls).

Calibration (:func:`calibrate`): the junctions of every wing are *placed* at random (the same
spacing, uniformly among the positions that keep them inside [a, b], not the cyclic rule of the
null), the test is run, and the fraction of p <= alpha over many placements is reported; a
calibrated test gives about alpha.

Modules
-------
The test and its calibration live here; the wing data (:class:`WingProfile`,
:func:`identified_mask`, :data:`STAND_IN_RULE`) in :mod:`wingopt.studies.wing_profile`, and
the synthetic wings without veins (:func:`random_stiffness`, :func:`synthetic_profiles`,
:data:`DROSOPHILA_TEMPLATE`) in :mod:`wingopt.studies.synthetic`; all are importable from here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from wingopt.results import Status
from wingopt.studies.synthetic import DROSOPHILA_TEMPLATE, random_stiffness, synthetic_profiles
from wingopt.studies.wing_profile import STAND_IN_RULE, WingProfile, identified_mask

__all__ = [
    "STAND_IN_RULE",
    "DROSOPHILA_TEMPLATE",
    "random_stiffness",
    "synthetic_profiles",
    "WingProfile",
    "JunctionTest",
    "Calibration",
    "TriggeredAverage",
    "identified_mask",
    "junction_test",
    "calibrate",
    "triggered_average",
    "random_placement",
]

_GRID = 2001  # points of the s grid the per-junction feature functions are tabulated on


def _feature(w: WingProfile, statistic: str, delta: float, prominence: float, grid: np.ndarray):
    """The per-junction value as a function of s, tabulated on ``grid`` (NaN off the identified
    stretch or where undefined)."""
    inside = np.interp(grid, w.s, w.identified.astype(float)) > 0.5
    inside &= (grid >= w.s[0]) & (grid <= w.s[-1])
    if statistic == "extremum":
        e = w.extrema(prominence)
        if e.size == 0:
            return np.full(grid.shape, np.nan)
        f = np.min(np.abs(grid[:, None] - e[None, :]), axis=1)
    elif statistic == "slope":
        y = w.log_kappa
        dy = np.full_like(y, np.nan)
        for i, j in w.runs():
            if j - i >= 3:
                dy[i:j] = np.abs(np.gradient(y[i:j], w.s[i:j]))
        ok = np.isfinite(dy)
        c = np.r_[0.0, np.cumsum(np.where(ok, dy, 0.0))]
        n = np.r_[0, np.cumsum(ok)]
        lo = np.searchsorted(w.s, grid - delta, side="left")
        hi = np.searchsorted(w.s, grid + delta, side="right")
        cnt = n[hi] - n[lo]
        with np.errstate(invalid="ignore", divide="ignore"):
            f = np.where(cnt > 0, (c[hi] - c[lo]) / np.maximum(cnt, 1), np.nan)
    else:
        raise ValueError(f"statistic must be 'extremum' or 'slope', got {statistic!r}")
    return np.where(inside, f, np.nan)


def _nanmean(a, axis=None):
    """Mean over the finite entries (NaN where there are none), without numpy's warning."""
    a = np.asarray(a, float)
    ok = np.isfinite(a)
    n = ok.sum(axis=axis)
    tot = np.where(ok, a, 0.0).sum(axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, tot / np.maximum(n, 1), np.nan)


def _quantile(D, q):
    """Column-wise percentile ``q`` over the finite entries (NaN for an all-NaN column)."""
    out = np.full(D.shape[1], np.nan)
    for j in range(D.shape[1]):
        col = D[:, j][np.isfinite(D[:, j])]
        if col.size:
            out[j] = np.percentile(col, q)
    return out


def _shifted(pos, a, b, u):
    """Positions shifted by ``u`` cyclically within [a, b] (u broadcasts against pos)."""
    return a + np.mod(pos - a + u, b - a)


def random_placement(w: WingProfile, rng) -> np.ndarray | None:
    """The junctions placed at random with their spacing kept: the whole set uniformly among
    the offsets that keep it inside the identified hull (None if it does not fit).

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.studies.alignment import WingProfile, random_placement
    >>> s = np.linspace(0, 1, 201)
    >>> at = np.array([0.41, 0.56, 0.62, 0.83])                # the junctions, s/L
    >>> bumps = sum(0.5 * np.exp(-0.5 * ((s - p) / 0.015) ** 2) for p in at)
    >>> wing = WingProfile("bumpy", s, np.log(0.05) + bumps, (s >= 0.1) & (s <= 0.9), (4, 3, 2, 1), at)
    >>> placed = random_placement(wing, np.random.default_rng(0))
    >>> bool(np.allclose(np.diff(placed), np.diff(at))), bool(0.1 <= placed.min() <= placed.max() <= 0.9)
    (True, True)
    >>> narrow = WingProfile("narrow", s, wing.log_kappa, (s >= 0.4) & (s <= 0.6), (4, 3, 2, 1), at)
    >>> random_placement(narrow, np.random.default_rng(0)) is None       # the span 0.42 does not fit
    True
    """
    a, b = w.hull
    span = float(np.ptp(w.positions))
    if not np.isfinite(a) or span >= b - a:
        return None
    start = rng.uniform(a, b - span)
    return w.positions - w.positions.min() + start


@dataclass(frozen=True)
class JunctionTest:
    """Result of :func:`junction_test`.

    Attributes
    ----------
    success : bool
        True when at least one junction lies in an identified stretch with a defined value.
    status : Status
        ``SUCCESS`` or ``UNDETERMINED``.
    message : str
    statistic : str
    tail : str
        ``"less"`` (extremum distance) or ``"greater"`` (slope).
    observed : float
        The pooled statistic (mean over all junctions used).
    p_value : float
    null_mean : float
        The pooled statistic's mean under the null.
    per_landmark : dict
        ``landmark -> {"observed", "p_value", "null_mean", "wings"}``.
    n_wings, n_junctions : int
        Wings and junctions that entered the pooled statistic.
    nulls : int
    rule : str
        The identified-stretch rule of the wings.
    null : ndarray, shape (nulls,)
        The pooled null draws.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.studies.alignment import WingProfile, junction_test
    >>> s = np.linspace(0, 1, 201)
    >>> at = np.array([0.41, 0.56, 0.62, 0.83])                # the junctions, s/L
    >>> bumps = sum(0.5 * np.exp(-0.5 * ((s - p) / 0.015) ** 2) for p in at)
    >>> wing = WingProfile("bumpy", s, np.log(0.05) + bumps, (s >= 0.1) & (s <= 0.9), (4, 3, 2, 1), at)
    >>> result = junction_test([wing], nulls=199)
    >>> result.success, result.status.name, result.tail, result.n_junctions
    (True, 'SUCCESS', 'less', 4)
    >>> row = result.table()[-1]
    >>> row["landmark"], row["observed"], row["p_value"]
    ('pooled', 0.0, 0.01)
    """

    success: bool
    status: Status
    message: str
    statistic: str
    tail: str
    observed: float
    p_value: float
    null_mean: float
    per_landmark: dict
    n_wings: int
    n_junctions: int
    nulls: int
    rule: str
    null: np.ndarray = field(repr=False, default=None)

    def table(self) -> list[dict]:
        """Rows for a report: one per landmark, then ``"pooled"``."""
        rows = [{"landmark": k, **v} for k, v in sorted(self.per_landmark.items())]
        rows.append(
            {
                "landmark": "pooled",
                "observed": self.observed,
                "p_value": self.p_value,
                "null_mean": self.null_mean,
                "wings": self.n_wings,
            }
        )
        return rows


def _tables(wings, statistic, delta, prominence):
    grid = np.linspace(0.0, 1.0, _GRID)
    return grid, [_feature(w, statistic, delta, prominence, grid) for w in wings]


def _values(grid, feats, positions):
    """Per-wing arrays of per-junction values at ``positions`` (a list of arrays, each
    (..., k)); NaN where undefined."""
    out = []
    for f, p in zip(feats, positions):
        idx = np.clip(np.rint(np.asarray(p) * (_GRID - 1)).astype(int), 0, _GRID - 1)
        out.append(f[idx])
    return out


def _pvalue(obs, null, tail):
    null = null[np.isfinite(null)]
    if not np.isfinite(obs) or null.size == 0:
        return np.nan
    hits = np.sum(null <= obs) if tail == "less" else np.sum(null >= obs)
    return float((1 + hits) / (1 + null.size))


def _null_positions(w: WingProfile, rng, nulls: int, null: str) -> np.ndarray:
    """(nulls, k) shifted junction positions of one wing (NaN rows when nothing fits)."""
    a, b = w.hull
    k = w.positions.size
    if not np.isfinite(a) or b <= a:
        return np.full((nulls, k), np.nan)
    if null == "cyclic":
        return _shifted(w.positions[None, :], a, b, rng.uniform(0.0, b - a, size=(nulls, 1)))
    lo, hi = a - w.positions.min(), b - w.positions.max()
    if hi < lo:
        return np.full((nulls, k), np.nan)
    return w.positions[None, :] + rng.uniform(lo, hi, size=(nulls, 1))


def junction_test(
    wings,
    *,
    statistic: str = "extremum",
    nulls: int = 999,
    seed=0,
    delta: float = 0.03,
    prominence: float = 0.1,
    null: str = "shift",
    _tabulated=None,
) -> JunctionTest:
    """Test whether kappa(s) features sit at the junctions more than a random shift gives.

    Parameters
    ----------
    wings : sequence of WingProfile
    statistic : {"extremum", "slope"}
        See the module docstring.
    nulls : int
        Null draws (each: one cyclic shift per wing).
    seed : int or numpy Generator
    delta : float
        Half-width (s/L) of the ``"slope"`` window.
    prominence : float
        Smallest log-kappa prominence of an ``"extremum"``.
    null : {"shift", "cyclic"}
        Rigid shift inside the identified hull, or cyclic shift within it (module docstring).

    Returns
    -------
    JunctionTest

    Examples
    --------
    log kappa has a bump at each junction: every junction sits on an extremum, which few
    rigid shifts of the set reproduce.  Moved 0.07 off the bumps, the same junctions are
    unremarkable:

    >>> import numpy as np
    >>> from wingopt.studies.alignment import WingProfile, junction_test
    >>> s = np.linspace(0, 1, 201)
    >>> at = np.array([0.41, 0.56, 0.62, 0.83])                # the junctions, s/L
    >>> bumps = sum(0.5 * np.exp(-0.5 * ((s - p) / 0.015) ** 2) for p in at)
    >>> wing = WingProfile("bumpy", s, np.log(0.05) + bumps, (s >= 0.1) & (s <= 0.9), (4, 3, 2, 1), at)
    >>> on = junction_test([wing], nulls=199)
    >>> on.observed, on.p_value, round(on.null_mean, 3)
    (0.0, 0.01, 0.054)
    >>> moved = WingProfile("moved", s, wing.log_kappa, wing.identified, wing.landmarks, at - 0.07)
    >>> off = junction_test([moved], nulls=199)
    >>> round(off.observed, 3), bool(off.p_value > 0.2)
    (0.03, True)
    """
    wings = list(wings)
    if not wings or not all(isinstance(w, WingProfile) for w in wings):
        raise TypeError("wings must be a non-empty sequence of WingProfile")
    if int(nulls) < 1:
        raise ValueError(f"nulls must be >= 1, got {nulls!r}")
    if null not in ("shift", "cyclic"):
        raise ValueError(f"null must be 'shift' or 'cyclic', got {null!r}")
    tail = "less" if statistic == "extremum" else "greater"
    rng = np.random.default_rng(seed)
    grid, feats = (
        _tabulated if _tabulated is not None else _tables(wings, statistic, delta, prominence)
    )
    obs = _values(grid, feats, [w.positions for w in wings])
    shifted = [_null_positions(w, rng, int(nulls), null) for w in wings]
    # a wing whose junctions cannot be shifted (its identified hull is shorter than their span)
    # has no null: it is left out of the observed statistic too
    unshiftable = [w.name for w, q in zip(wings, shifted) if not np.isfinite(q).any()]
    obs = [
        np.full(o.shape, np.nan) if not np.isfinite(q).any() else o for o, q in zip(obs, shifted)
    ]
    nul = []
    for f, p in zip(feats, shifted):
        idx = np.clip(np.rint(np.nan_to_num(p, nan=0.0) * (_GRID - 1)).astype(int), 0, _GRID - 1)
        v = f[idx]
        nul.append(np.where(np.isfinite(p), v, np.nan))
    all_obs = np.concatenate(obs)
    used = np.isfinite(all_obs)
    rule = wings[0].rule
    if not used.any():
        return JunctionTest(
            False,
            Status.UNDETERMINED,
            f"no junction lies in an identified stretch with a defined {statistic} value",
            statistic,
            tail,
            np.nan,
            np.nan,
            np.nan,
            {},
            0,
            0,
            int(nulls),
            rule,
            np.full(int(nulls), np.nan),
        )
    pooled_obs = float(_nanmean(all_obs))
    pooled_null = _nanmean(np.concatenate(nul, axis=1), axis=1)
    per = {}
    for lm in sorted({q for w in wings for q in w.landmarks}):
        o, nn = [], []
        for w, ov, nv in zip(wings, obs, nul):
            if lm in w.landmarks:
                c = w.landmarks.index(lm)
                o.append(ov[c])
                nn.append(nv[:, c])
        o = np.asarray(o)
        nn = np.column_stack(nn)
        ob = float(_nanmean(o))
        nm = _nanmean(nn, axis=1)
        per[lm] = {
            "observed": ob,
            "p_value": _pvalue(ob, nm, tail),
            "null_mean": float(_nanmean(nm)),
            "wings": int(np.isfinite(o).sum()),
        }
    p = _pvalue(pooled_obs, pooled_null, tail)
    n_w = sum(bool(np.isfinite(v).any()) for v in obs)
    msg = (
        f"{statistic}: observed {pooled_obs:.4g} against the null's {float(_nanmean(pooled_null)):.4g} "
        f"(p = {p:.3g}, {int(used.sum())} junctions on {n_w} wings, {int(nulls)} shifts)"
        + (
            f"; left out (identified stretch shorter than the junctions' span): {', '.join(unshiftable)}"
            if unshiftable
            else ""
        )
    )
    return JunctionTest(
        True,
        Status.SUCCESS,
        msg,
        statistic,
        tail,
        pooled_obs,
        p,
        float(_nanmean(pooled_null)),
        per,
        n_w,
        int(used.sum()),
        int(nulls),
        rule,
        pooled_null,
    )


@dataclass(frozen=True)
class Calibration:
    """Result of :func:`calibrate`: the test's p-values on random placements.

    Attributes
    ----------
    p_values : ndarray, shape (trials,)
        Pooled p-values.
    landmark_p_values : dict
        ``landmark -> ndarray (trials,)``.
    alpha : float
    rate : float
        Fraction of pooled p <= alpha.
    landmark_rates : dict
    success : bool
        True when ``rate`` lies in ``band``.
    status : Status
        ``SUCCESS`` or ``TOLERANCE_NOT_MET``.
    message : str
    band : (float, float)

    Examples
    --------
    Three wings of random smooth kappa; ``success`` says whether the false-positive rate lies
    in ``band``, and each landmark has its own rate:

    >>> import numpy as np
    >>> from wingopt.studies.alignment import WingProfile, calibrate, random_stiffness
    >>> rng = np.random.default_rng(3)
    >>> s = np.linspace(0, 1, 201)
    >>> wings = [WingProfile(f"wing {i}", s, np.log(random_stiffness(rng)(s)), (s >= 0.1) & (s <= 0.9),
    ...                      (4, 3, 2, 1), [0.41, 0.56, 0.62, 0.83]) for i in range(3)]
    >>> cal = calibrate(wings, trials=40, nulls=39, band=(0.0, 0.2))
    >>> sorted(cal.landmark_rates), cal.success == (cal.band[0] <= cal.rate <= cal.band[1])
    ([1, 2, 3, 4], True)
    >>> bool(np.all((cal.p_values > 0) & (cal.p_values <= 1)))
    True
    """

    p_values: np.ndarray
    landmark_p_values: dict
    alpha: float
    rate: float
    landmark_rates: dict
    success: bool
    status: Status
    message: str
    band: tuple


def calibrate(
    wings,
    *,
    trials: int = 200,
    nulls: int = 199,
    alpha: float = 0.05,
    seed=1,
    band=(0.02, 0.08),
    statistic: str = "extremum",
    delta: float = 0.03,
    prominence: float = 0.1,
    null: str = "shift",
) -> Calibration:
    """False-positive rate of :func:`junction_test` on randomly placed junctions.

    Each trial replaces every wing's junctions by :func:`random_placement` (spacing kept,
    uniform offset inside the identified hull, independent of kappa) and runs the test with
    ``nulls`` shifts.  The kappa profiles are the wings' own (synthetic or real).

    Examples
    --------
    Six wings of random smooth kappa (:func:`random_stiffness`, no junction effect): with
    junctions placed at random the test rejects at about the rate alpha:

    >>> import numpy as np
    >>> from wingopt.studies.alignment import WingProfile, calibrate, random_stiffness
    >>> rng = np.random.default_rng(1)
    >>> s = np.linspace(0, 1, 201)
    >>> wings = [WingProfile(f"wing {i}", s, np.log(random_stiffness(rng)(s)), (s >= 0.1) & (s <= 0.9),
    ...                      (4, 3, 2, 1), [0.41, 0.56, 0.62, 0.83]) for i in range(6)]
    >>> cal = calibrate(wings, trials=100, nulls=99)
    >>> cal.p_values.shape, cal.rate, cal.success, cal.status.name
    ((100,), 0.06, True, 'SUCCESS')
    """
    wings = list(wings)
    rng = np.random.default_rng(seed)
    tab = _tables(wings, statistic, delta, prominence)
    ps, lp = [], {}
    for _ in range(int(trials)):
        placed = []
        for w in wings:
            q = random_placement(w, rng)
            if q is not None:
                placed.append(
                    WingProfile(w.name, w.s, w.log_kappa, w.identified, w.landmarks, q, w.rule)
                )
            else:
                placed.append(w)
        r = junction_test(
            placed,
            statistic=statistic,
            nulls=nulls,
            seed=rng,
            delta=delta,
            prominence=prominence,
            null=null,
            _tabulated=tab,
        )
        ps.append(r.p_value)
        for k, v in r.per_landmark.items():
            lp.setdefault(k, []).append(v["p_value"])
    ps = np.asarray(ps, float)
    ok = np.isfinite(ps)
    rate = float(np.mean(ps[ok] <= alpha)) if ok.any() else np.nan
    lrates = {k: float(np.mean(np.asarray(v)[np.isfinite(v)] <= alpha)) for k, v in lp.items()}
    inside = bool(np.isfinite(rate) and band[0] <= rate <= band[1])
    msg = (
        f"false-positive rate {rate:.3f} at alpha = {alpha} over {int(ok.sum())} random placements "
        f"({'inside' if inside else 'OUTSIDE'} [{band[0]}, {band[1]}])"
    )
    return Calibration(
        ps,
        {k: np.asarray(v) for k, v in lp.items()},
        float(alpha),
        rate,
        lrates,
        inside,
        Status.SUCCESS if inside else Status.TOLERANCE_NOT_MET,
        msg,
        tuple(band),
    )


@dataclass(frozen=True)
class TriggeredAverage:
    """log kappa aligned on each junction (:func:`triggered_average`).

    Attributes
    ----------
    offsets : ndarray, shape (m,)
        s - s_junction.
    mean, lo, hi : dict
        ``landmark -> ndarray (m,)``: mean over wings of log kappa minus the wing's identified
        mean, and mean -/+ 2 standard errors.
    null_lo, null_hi : dict
        ``landmark -> ndarray (m,)``: the 5 % and 95 % quantiles of the same average with the
        junctions shifted at random (the test's default null).
    wings : dict
        ``landmark -> number of wings`` entering the average at offset 0.

    Examples
    --------
    Three identical wings: the standard error vanishes, so the +/- 2 SE band closes on the
    mean; the null band stays open:

    >>> import numpy as np
    >>> from wingopt.studies.alignment import WingProfile, triggered_average
    >>> s = np.linspace(0, 1, 201)
    >>> wing = WingProfile("wavy", s, 0.3 * np.sin(8 * s), (s >= 0.1) & (s <= 0.9), (1,), [0.5])
    >>> avg = triggered_average([wing] * 3, window=0.1, points=21, nulls=20)
    >>> avg.offsets.shape, avg.wings
    ((21,), {1: 3})
    >>> bool(np.allclose(avg.lo[1], avg.mean[1]) and np.allclose(avg.hi[1], avg.mean[1]))
    True
    >>> bool(np.all(avg.null_lo[1] <= avg.null_hi[1]))
    True
    """

    offsets: np.ndarray
    mean: dict
    lo: dict
    hi: dict
    null_lo: dict
    null_hi: dict
    wings: dict


def _aligned(w, centre, offsets):
    y = w.log_kappa - _nanmean(w.log_kappa)
    x = centre + offsets
    v = np.interp(x, w.s, y, left=np.nan, right=np.nan)
    ok = np.interp(x, w.s, w.identified.astype(float), left=0, right=0) > 0.99
    return np.where(ok, v, np.nan)


def triggered_average(
    wings, *, window: float = 0.12, points: int = 49, nulls: int = 200, seed=2
) -> TriggeredAverage:
    """Junction-triggered average of log kappa, per landmark, with its null envelope.

    Examples
    --------
    At the junction (offset 0) the bumpy profile stands above the 95 % quantile of the same
    average with the junctions shifted at random:

    >>> import numpy as np
    >>> from wingopt.studies.alignment import WingProfile, triggered_average
    >>> s = np.linspace(0, 1, 201)
    >>> at = np.array([0.41, 0.56, 0.62, 0.83])                # the junctions, s/L
    >>> bumps = sum(0.5 * np.exp(-0.5 * ((s - p) / 0.015) ** 2) for p in at)
    >>> wing = WingProfile("bumpy", s, np.log(0.05) + bumps, (s >= 0.1) & (s <= 0.9), (4, 3, 2, 1), at)
    >>> avg = triggered_average([wing, wing], nulls=50)
    >>> centre = len(avg.offsets) // 2
    >>> float(avg.offsets[centre]), avg.wings[3]
    (0.0, 2)
    >>> bool(avg.mean[3][centre] > avg.null_hi[3][centre])
    True
    """
    wings = list(wings)
    rng = np.random.default_rng(seed)
    off = np.linspace(-window, window, int(points))
    lms = sorted({q for w in wings for q in w.landmarks})
    mean, lo, hi, nlo, nhi, nw = {}, {}, {}, {}, {}, {}
    for lm in lms:
        rows = [
            _aligned(w, w.positions[w.landmarks.index(lm)], off) for w in wings if lm in w.landmarks
        ]
        A = np.vstack(rows)
        n = np.sum(np.isfinite(A), axis=0)
        m = _nanmean(A, axis=0)
        var = _nanmean((A - m[None]) ** 2, axis=0) * n / np.maximum(n - 1, 1)
        se = np.where(n > 1, np.sqrt(var / np.maximum(n, 1)), np.nan)
        mean[lm], lo[lm], hi[lm] = m, m - 2 * se, m + 2 * se
        nw[lm] = int(n[len(off) // 2])
        draws = []
        for _ in range(int(nulls)):
            rr = []
            for w in wings:
                if lm not in w.landmarks:
                    continue
                c = _null_positions(w, rng, 1, "shift")[0, w.landmarks.index(lm)]
                rr.append(_aligned(w, c, off) if np.isfinite(c) else np.full(off.shape, np.nan))
            draws.append(_nanmean(np.vstack(rr), axis=0))
        D = np.vstack(draws)
        nlo[lm], nhi[lm] = _quantile(D, 5), _quantile(D, 95)
    return TriggeredAverage(off, mean, lo, hi, nlo, nhi, nw)
