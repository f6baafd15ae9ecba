r"""The interval-valued two-group statistic and its max-T permutation null (:func:`interval_test`).

Data: per wing i and stretch k an interval [lo_ik, hi_ik] of log10 K_l (the envelope), or
missing.  For labels (group A, group B) and stretch k, with n_A, n_B the wings identifying it:

- the set of differences of the group means of log10 K_l over every choice of the wings'
  values inside their intervals is [D_lo, D_hi], D_lo = mean_B(lo) - mean_A(hi),
  D_hi = mean_B(hi) - mean_A(lo);
- the scale is the pooled standard error of the interval midpoints,
  se = s_mid sqrt(1/n_A + 1/n_B) (it does not depend on the choice);
- the statistic is the distance of [D_lo, D_hi] from 0 in units of se:
  U = max(D_lo, -D_hi, 0) / se.  U > 0 only when every choice gives a difference of one sign,
  and U is then the smallest |difference| / se over the choices (the least favourable one).

``rule="interval"`` (default): the null distribution is that of max_k U over random
relabellings of the wings (whole wings, so the stretches' correlation is kept), each computed
the same conservative way.  The intervals are the data; under exchangeable wings the test is
exact, and the point mass of U at 0 only makes it conservative: a stretch is flagged only when
U_k > 0, so the family-wise rate is at most min(alpha, P(max_k U > 0)) under the null, and the
second term is small when the envelopes are wide against the between-wing spread (a random
split then rarely makes every choice one-signed).  No tie-break among the relabellings with
max U = 0 (a secondary statistic such as the midpoint t, or a randomized / mid-p value) can
change the p-value of a stretch with U_k > 0 (those relabellings all rank below it); it could
raise the rate only by flagging stretches with U_k = 0, where some choice inside the envelopes
gives no difference, which would give up the least favourable property.  So none is used.

``rule="strict"``: the null takes the *largest* |difference| / se over the choices in each
relabelling, V = max(|D_lo|, |D_hi|) / se.  For every fixed choice c of values, its own
max-T p-value is at most this one (its observed |T(c)| >= U and its relabelled |T(c)| <= V),
so a stretch significant here is significant for every choice: the literal least-favourable
rule, bounded from above.

Adjusted p-values: p_k = #{relabellings (the observed one included) with max U >= U_k} / (P+1).
The simultaneous interval uses the null's critical value q (the r-th smallest of the P + 1
maxima, r = ceil((1 - alpha)(P + 1))): [D_lo - q se, D_hi + q se]; it excludes 0 exactly when
p_k <= alpha.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

__all__ = ["interval_test", "relabellings", "profile_intervals", "RULES", "CENTRES"]

RULES = ("interval", "strict")


def relabellings(n: int, n_b: int, count: int, rng) -> tuple[np.ndarray, bool]:
    """(G, exact): a (P, n) 0/1 matrix of group-B memberships with n_b ones per row; all
    C(n, n_b) splits when there are at most ``count`` of them (``exact``), else ``count``
    random ones.  The observed labelling is not among them (the caller adds it).

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.studies.permutation import relabellings
    >>> G, exact = relabellings(4, 2, 100, np.random.default_rng(0))
    >>> exact, G.shape, G.sum(axis=1).tolist()
    (True, (6, 4), [2.0, 2.0, 2.0, 2.0, 2.0, 2.0])
    >>> relabellings(20, 10, 50, np.random.default_rng(0))[0].shape
    (50, 20)
    """
    total = math.comb(n, n_b)
    if total - 1 <= count:
        rows = np.zeros((total, n))
        for r, idx in enumerate(itertools.combinations(range(n), n_b)):
            rows[r, list(idx)] = 1.0
        return rows, True
    base = np.r_[np.ones(n_b), np.zeros(n - n_b)]
    return rng.permuted(np.tile(base, (count, 1)), axis=1), False


def _moments(G, lo, hi, present):
    """Group sums over the rows of G (P, n) for interval data (n, K) with missing as 0."""
    m = present.astype(float)
    L = np.where(present, lo, 0.0)
    H = np.where(present, hi, 0.0)
    mid = 0.5 * (L + H)
    return G @ m, G @ L, G @ H, G @ mid, G @ mid**2


def _statistics(G, lo, hi, present, min_count: int = 2):
    """D_lo, D_hi, se, U, V for every row of G (P, n): shape (P, K) each."""
    tot = _moments(np.ones((1, G.shape[1])), lo, hi, present)
    nb, lb, hb, mb, qb = _moments(G, lo, hi, present)
    na, la, ha, ma, qa = (t - b for t, b in zip(tot, (nb, lb, hb, mb, qb)))
    with np.errstate(divide="ignore", invalid="ignore"):
        dlo = lb / nb - ha / na
        dhi = hb / nb - la / na
        ssa = qa - ma**2 / na
        ssb = qb - mb**2 / nb
        var = (ssa + ssb) / (na + nb - 2)
        se = np.sqrt(np.maximum(var, 0.0) * (1.0 / na + 1.0 / nb))
        ok = (na >= min_count) & (nb >= min_count) & (se > 0)
        U = np.where(ok, np.maximum(np.maximum(dlo, -dhi), 0.0) / se, 0.0)
        V = np.where(ok, np.maximum(np.abs(dlo), np.abs(dhi)) / se, 0.0)
    return dlo, dhi, se, U, V, ok


CENTRES = ("weighted", "mean", "median", "midpoint")


def profile_intervals(lo, hi, present, use, centre="weighted"):
    """Each wing's log K_l minus its centre over its present stretches among ``use`` (K,) bool,
    as exact intervals.  Wings with fewer than 2 such stretches become missing.

    - weighted: the mean with weights a_j proportional to 1 / (hi_j - lo_j) (the mean its
      envelope determines best): x_k - sum_j a_j x_j lies in
      [(1 - a_k) lo_k - sum_{j != k} a_j hi_j, (1 - a_k) hi_k - sum_{j != k} a_j lo_j];
    - mean: equal weights, x_k - mean_j x_j lies in [(1 - 1/m) lo_k - (S_hi - hi_k)/m,
      (1 - 1/m) hi_k - (S_lo - lo_k)/m] (m the count, S the sums);
    - midpoint: a fixed per-wing constant, the width-weighted mean of the envelope's midpoints
      (lo + hi) / 2 (not of the chosen values): the interval keeps its width.  Any per-wing
      constant removes the wing's unknown F, but this one is not the mean of the profile
      chosen inside the envelope, so it answers a slightly different question (log K_l
      relative to the envelope's own level);
    - median: x_k - median(x) is nondecreasing in x_k (the median moves by at most as much)
      and nonincreasing in the others, so it lies in [lo_k - median(x: x_k = lo_k, others hi),
      hi_k - median(x: x_k = hi_k, others lo)].  A change confined to a few stretches moves
      the median little, so it stays where it is instead of spreading over the profile.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.studies.permutation import profile_intervals
    >>> lo, hi = np.array([[0.0, 1.0]]), np.array([[0.2, 1.0]])
    >>> plo, phi, pres = profile_intervals(lo, hi, np.ones((1, 2), bool), np.ones(2, bool), "mean")
    >>> plo.round(3).tolist(), phi.round(3).tolist()
    ([[-0.5, 0.4]], [[-0.4, 0.5]])
    >>> x = np.array([[0.0, 0.0, 0.0, 0.0, 1.0]])              # one stretch raised by 1 decade
    >>> plo, _, _ = profile_intervals(x, x, np.ones((1, 5), bool), np.ones(5, bool), "median")
    >>> plo.tolist()
    [[0.0, 0.0, 0.0, 0.0, 1.0]]
    """
    if centre not in CENTRES:
        raise ValueError(f"centre must be one of {CENTRES}, got {centre!r}")
    pres = present & use[None, :]
    m = pres.sum(axis=1, keepdims=True).astype(float)
    L = np.where(pres, lo, 0.0)
    H = np.where(pres, hi, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        if centre == "midpoint":
            a = np.where(pres, 1.0 / np.maximum(H - L, 1e-3), 0.0)
            a = a / np.maximum(a.sum(axis=1, keepdims=True), 1e-300)
            c = (a * 0.5 * (L + H)).sum(axis=1, keepdims=True)
            plo, phi = L - c, H - c
        elif centre in ("mean", "weighted"):
            if centre == "mean":
                a = np.where(pres, 1.0, 0.0)
            else:
                a = np.where(pres, 1.0 / np.maximum(H - L, 1e-3), 0.0)
            a = a / np.maximum(a.sum(axis=1, keepdims=True), 1e-300)
            sl, sh = (a * L).sum(axis=1, keepdims=True), (a * H).sum(axis=1, keepdims=True)
            plo = (1 - a) * L - (sh - a * H)
            phi = (1 - a) * H - (sl - a * L)
        else:
            K = lo.shape[1]
            eye = np.eye(K, dtype=bool)[None, :, :]  # [i, k, j]: j == k
            Hn, Ln = np.where(pres, hi, np.nan), np.where(pres, lo, np.nan)
            up = np.where(eye, Ln[:, :, None], Hn[:, None, :])  # x_k = lo_k, others hi
            dn = np.where(eye, Hn[:, :, None], Ln[:, None, :])
            ok = pres[:, :, None] & pres[:, None, :] | eye
            med_up = _nanmedian(np.where(ok, up, np.nan))
            med_dn = _nanmedian(np.where(ok, dn, np.nan))
            plo, phi = L - med_up, H - med_dn
    keep = pres & (m >= 2)
    return np.where(keep, plo, np.nan), np.where(keep, phi, np.nan), keep


def _nanmedian(a):
    """Median over the last axis ignoring NaN (NaN where all are NaN), without warnings."""
    cnt = np.sum(np.isfinite(a), axis=-1)
    s = np.sort(np.where(np.isfinite(a), a, np.inf), axis=-1)
    lo_i = np.clip((cnt - 1) // 2, 0, a.shape[-1] - 1)
    hi_i = np.clip(cnt // 2, 0, a.shape[-1] - 1)
    v = 0.5 * (
        np.take_along_axis(s, lo_i[..., None], -1)[..., 0]
        + np.take_along_axis(s, hi_i[..., None], -1)[..., 0]
    )
    return np.where(cnt > 0, v, np.nan)


def interval_test(
    lo,
    hi,
    present,
    in_b,
    *,
    alpha=0.05,
    permutations=4999,
    rule="interval",
    seed=0,
    min_count=3,
    profile=False,
    centre="midpoint",
    use=None,
):
    """The interval max-T permutation test of group B against group A (module docstring).

    Parameters
    ----------
    lo, hi : ndarray (n, K)
        log10 bounds; ``present`` (n, K) bool marks the identified ones.
    in_b : ndarray (n,) bool
        Group B membership (the others are group A).
    profile : bool
        Centre each wing on its mean over the tested stretches first (:func:`profile_intervals`).
    min_count : int
        A stretch is tested only where both groups have at least this many identified wings.

    Returns
    -------
    dict
        ``tested``, ``counts`` (2, K), ``d_lo``, ``d_hi``, ``se``, ``statistic``, ``p``,
        ``lower``, ``upper``, ``critical``, ``permutations``, ``exact``, ``values``
        (the intervals used: lo, hi, present).

    Examples
    --------
    Two groups of 4 wings, B higher by 1 decade on stretch 0 and alike on stretch 1; the 70
    splits are enumerated (exact):

    >>> import numpy as np
    >>> from wingopt.studies.permutation import interval_test
    >>> rng = np.random.default_rng(0)
    >>> mid = rng.normal(0, 0.1, (8, 2)); mid[4:, 0] += 1
    >>> b = np.r_[np.zeros(4, bool), np.ones(4, bool)]
    >>> r = interval_test(mid - 0.05, mid + 0.05, np.ones((8, 2), bool), b, min_count=2)
    >>> r["exact"], r["permutations"], r["p"].round(3).tolist()
    (True, 69, [0.029, 1.0])
    """
    if rule not in RULES:
        raise ValueError(f"rule must be one of {RULES}, got {rule!r}")
    in_b = np.asarray(in_b, bool)
    present = np.asarray(present, bool) & np.isfinite(lo) & np.isfinite(hi)
    counts = np.array([present[~in_b].sum(axis=0), present[in_b].sum(axis=0)])
    tested = (counts >= int(min_count)).all(axis=0)
    if use is not None:
        tested &= np.asarray(use, bool)
    if profile:
        lo, hi, present = profile_intervals(lo, hi, present, tested, centre)
        used = np.array([present[~in_b].sum(axis=0), present[in_b].sum(axis=0)])
        tested &= (used >= 2).all(axis=0)
    K = tested.size
    g_obs = in_b.astype(float)[None, :]
    dlo, dhi, se, U, V, _ = _statistics(g_obs, lo, hi, present)
    dlo, dhi, se, U = dlo[0], dhi[0], se[0], np.where(tested, U[0], 0.0)
    rng = np.random.default_rng(seed)
    G, exact = relabellings(in_b.size, int(in_b.sum()), int(permutations), rng)
    if exact:  # drop the observed split from the enumeration (it is added back below)
        G = G[~np.all(G == g_obs, axis=1)]
    null = np.zeros(G.shape[0])
    if tested.any():
        chunk = max(1, int(2e6 // max(in_b.size * K, 1)))
        for a in range(0, G.shape[0], chunk):
            _, _, _, Up, Vp, _ = _statistics(G[a : a + chunk], lo, hi, present)
            T = (Vp if rule == "strict" else Up)[:, tested]
            null[a : a + chunk] = T.max(axis=1)
    obs_max = float(U[tested].max()) if tested.any() else 0.0
    if rule == "strict":
        obs_max = float(V[0][tested].max()) if tested.any() else 0.0
    allmax = np.sort(np.r_[null, obs_max])
    P1 = allmax.size
    p = np.array([(np.sum(allmax >= u - 1e-12 * max(u, 1.0))) / P1 for u in U])
    r = int(math.ceil((1 - alpha) * P1))
    q = float(allmax[min(r, P1) - 1])
    p = np.where(tested, np.minimum(p, 1.0), np.nan)
    with np.errstate(invalid="ignore"):
        lower = np.where(tested, dlo - q * se, np.nan)
        upper = np.where(tested, dhi + q * se, np.nan)
    return {
        "tested": tested,
        "counts": counts,
        "d_lo": np.where(np.isfinite(dlo) & (tested | ~profile), dlo, np.nan),
        "d_hi": np.where(np.isfinite(dhi) & (tested | ~profile), dhi, np.nan),
        "se": se,
        "statistic": np.where(tested, U, np.nan),
        "p": p,
        "lower": lower,
        "upper": upper,
        "critical": q,
        "permutations": int(G.shape[0]),
        "exact": bool(exact),
        "values": (lo, hi, present),
    }
