r"""Do these wings share one profile?  :func:`common_profile` and :class:`CommonProfile`.

In log10 K_l every wing's envelope is a box on its identified stretches: lo_ik <= x_ik <= hi_ik.
The wings share a profile g(s) when one g lies inside every box, up to a per-wing offset c_i
when ``profile=True`` (the unknown pinching force F and any overall stiffness factor):

    lo_ik - delta <= g_k + c_i <= hi_ik + delta      for every identified (i, k).

All are linear programs (scipy.optimize.linprog / milp, HiGHS):

- ``spread``: the smallest widening delta >= 0 (decades, on both sides of every envelope) for
  which all wings share one profile (min delta: a min-max problem);
- ``members``: the largest subset of wings sharing a profile with no widening (a maximum
  feasible subsystem, solved exactly as a mixed-integer program with big-M switches, one binary
  per wing), checked by a second LP on the subset;
- ``band``: per stretch the least and greatest g_k over the profiles the members share (with
  ``profile=True`` g is fixed by mean_k g_k = 0 over the members' stretches);
- ``departures``: for every other wing, the smallest widening of that wing alone that lets it
  join the members, and the stretch where its envelope leaves the shared profiles (the largest
  violation at that LP's solution).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
import threading
import time
from dataclasses import dataclass, field

import numpy as np
from scipy import sparse
from scipy.optimize import Bounds, LinearConstraint, linprog, milp

from wingopt.results.status import Status
from wingopt.studies.envelopes import envelope_set
from wingopt.studies.plot import plot_common

__all__ = ["common_profile", "CommonProfile"]

#: Feasibility slack of "no widening" (decades): far below any envelope's width.
EPS = 1e-7
#: Time limit of the members' mixed-integer program (seconds).
MILP_TIME = 30.0


@dataclass(frozen=True)
class CommonProfile:
    """Whether the wings share one profile (see :func:`common_profile`).

    Attributes
    ----------
    s, length, names, profile
    spread : float
        Smallest widening (decades) of every envelope for which all wings share one profile.
    shared : ndarray (K,)
        That profile (log10 K_l; with ``profile`` its mean over the identified stretches is 0),
        NaN on stretches no wing identifies; ``offsets`` (n,) the wings' offsets c_i.
    members : tuple of str
        A largest subset sharing one profile with no widening (there may be several of that
        size); ``fraction`` its share.
    band : ndarray (2, K)
        Least and greatest log10 K_l over the profiles the members share (NaN where no member
        identifies the stretch).
    departures : tuple of dict
        Per other wing: ``name``, ``s`` (the stretch where it leaves the shared profiles),
        ``widening`` (decades it alone needs), ``side`` ("below": its envelope lies below the
        shared profiles there; "above").
    counts : ndarray (K,)
        Wings identifying each stretch.
    success, status, message
        ``success`` when every program solved to optimality and the checks held
        (``TRUNCATED``: the member search hit its time limit; its subset is feasible but maybe
        not the largest).

    Examples
    --------
    Two wings whose envelopes overlap share a profile; the band is their intersection:

    >>> import numpy as np, wingopt
    >>> from wingopt.studies import EnvelopeSet
    >>> lo = 10 ** np.array([[-1.0, -1.2], [-0.9, -1.3]])
    >>> es = EnvelopeSet(["a", "b"], [0.25, 0.75], 0.5, lo, lo * 10**0.2, np.ones((2, 2), bool))
    >>> cp = wingopt.common_profile(es, profile=False)
    >>> cp.fraction, cp.spread, cp.band.round(3).tolist()
    (1.0, 0.0, [[-0.9, -1.2], [-0.8, -1.1]])
    """

    s: np.ndarray
    length: float
    names: tuple
    profile: bool
    spread: float
    shared: np.ndarray
    offsets: np.ndarray
    members: tuple
    fraction: float
    band: np.ndarray
    departures: tuple
    counts: np.ndarray
    success: bool
    status: Status
    message: str
    time: float = float("nan")
    data: dict = field(default_factory=dict, compare=False, repr=False)

    def plot(self, path=None, *, title=None):
        """The envelopes, the band of shared profiles and the min-max profile (PNG at ``path``)."""
        return plot_common(self, path=path, title=title)


class _System:
    """The rows lo - delta <= g_k + c_i <= hi + delta of identified (i, k), as sparse matrices."""

    def __init__(self, lo, hi, present, profile):
        self.n, self.K = lo.shape
        self.profile = profile
        self.i, self.k = np.nonzero(present)
        self.lo, self.hi = lo[self.i, self.k], hi[self.i, self.k]
        self.nv = self.K + (self.n if profile else 0)  # g, c
        m = self.i.size
        rows = np.arange(m)
        cols = [self.k] + ([self.K + self.i] if profile else [])
        data = np.ones(m)
        self.B = sparse.csr_matrix(
            (np.tile(data, len(cols)), (np.tile(rows, len(cols)), np.concatenate(cols))),
            shape=(m, self.nv),
        )

    def value(self, x):
        return self.B @ x[: self.nv]

    def rows_of(self, wings):
        return np.isin(self.i, wings)


try:  # C's fflush, to empty stdio's buffer before fd 1 is swapped (None where unavailable)
    _FFLUSH = ctypes.CDLL(None).fflush
except (OSError, TypeError, AttributeError):  # the guard below still silences fd 1
    _FFLUSH = None


@contextlib.contextmanager
def _quiet_stdout():
    """Silence file descriptor 1 (C-level writes included) for the duration of the block.

    HiGHS's MIP solver prints some lines (``HighsMipSolverData::...``) with C stdio whatever
    its ``log_to_console`` option says.  In the main thread fd 1 is pointed at ``os.devnull``
    and restored in a ``finally`` (C's stdout buffer flushed before and after, so nothing of
    the block leaks out later); in any other thread, or when fd 1 cannot be duplicated, the
    block runs untouched (fd 1 is shared by the whole process).

    Examples
    --------
    >>> import os
    >>> from wingopt.studies.common import _quiet_stdout
    >>> with _quiet_stdout():
    ...     _ = os.write(1, b"not shown")
    >>> print("shown")
    shown
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    try:
        sys.stdout.flush()
    except (AttributeError, OSError, ValueError):
        pass
    if _FFLUSH is not None:
        _FFLUSH(None)
    try:
        saved = os.dup(1)
    except OSError:
        yield
        return
    try:
        null = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(null, 1)
        finally:
            os.close(null)
        yield
    finally:
        if _FFLUSH is not None:
            _FFLUSH(None)
        os.dup2(saved, 1)
        os.close(saved)


def _lp(c, A, b, A_eq=None, b_eq=None, bounds=None):
    res = linprog(c, A_ub=A, b_ub=b, A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs")
    return res


def _spread(sys_, weights=None, fixed=None):
    """min delta s.t. rows of wings with weight 1 widened by delta, rows of ``fixed`` by EPS."""
    w = np.ones(sys_.i.size) if weights is None else weights
    m = sys_.i.size
    B = sys_.B
    dcol = sparse.csr_matrix(-w.reshape(-1, 1))
    A = sparse.vstack([sparse.hstack([B, dcol]), sparse.hstack([-B, dcol])]).tocsr()
    slack = np.where(w > 0, 0.0, EPS) if fixed is not None else np.zeros(m)
    b = np.r_[sys_.hi + slack, -sys_.lo + slack]
    c = np.zeros(sys_.nv + 1)
    c[-1] = 1.0
    bounds = [(None, None)] * sys_.nv + [(0, None)]
    return _lp(c, A, b, bounds=bounds)


def _sub(sys_, keep):
    """The system restricted to the rows ``keep``."""
    sub = _System.__new__(_System)
    sub.__dict__.update(sys_.__dict__)
    sub.i, sub.k, sub.lo, sub.hi, sub.B = (
        sys_.i[keep],
        sys_.k[keep],
        sys_.lo[keep],
        sys_.hi[keep],
        sys_.B[keep],
    )
    return sub


def _elastic(sys_, wings):
    """Per wing of ``wings`` the widening t_i >= 0 of the least total widening sum_i t_i that lets
    them share a profile (an LP); None when it fails."""
    keep = sys_.rows_of(wings)
    sub = _sub(sys_, keep)
    pos = {w: j for j, w in enumerate(wings)}
    m, q = sub.i.size, len(wings)
    T = sparse.csr_matrix((-np.ones(m), (np.arange(m), [pos[i] for i in sub.i])), shape=(m, q))
    A = sparse.vstack([sparse.hstack([sub.B, T]), sparse.hstack([-sub.B, T])]).tocsr()
    r = _lp(
        np.r_[np.zeros(sub.nv), np.ones(q)],
        A,
        np.r_[sub.hi, -sub.lo],
        bounds=[(None, None)] * sub.nv + [(0, None)] * q,
    )
    return None if r.status != 0 else r.x[sub.nv :]


def _greedy(sys_, wings):
    """A maximal subset sharing a profile: drop the wings the least total widening widens,
    until none is widened, then add back every dropped wing that fits (each by an LP)."""
    S = list(wings)
    dropped = []
    for _ in range(len(S)):
        t = _elastic(sys_, S)
        if t is None:
            return []
        bad = [w for w, v in zip(S, t) if v > 10 * EPS]
        if not bad:
            break
        dropped += sorted(bad, key=lambda w: float(t[S.index(w)]))
        S = [w for w in S if w not in bad]
    for w in dropped:
        r = _spread(_sub(sys_, sys_.rows_of(S + [w])))
        if r.status == 0 and r.x[-1] <= EPS:
            S.append(w)
    return sorted(S)


def _conflicts(sys_, uniq):
    """Pairs (positions in ``uniq``) of wings that cannot share a profile even by themselves.

    Without offsets: some stretch both identify has disjoint intervals.  With offsets: the
    offset difference d = c_i - c_j must lie in [lo_ik - hi_jk, hi_ik - lo_jk] on every common
    stretch k, so the pair conflicts when max_k (lo_ik - hi_jk) > min_k (hi_ik - lo_jk).
    """
    nz, K = uniq.size, sys_.K
    lo = np.full((nz, K), np.nan)
    hi = np.full((nz, K), np.nan)
    pos = {int(u): j for j, u in enumerate(uniq)}
    for i, k, a, b in zip(sys_.i, sys_.k, sys_.lo, sys_.hi):
        if int(i) in pos:
            lo[pos[int(i)], k], hi[pos[int(i)], k] = a, b
    with np.errstate(invalid="ignore"):
        dlo = lo[:, None, :] - hi[None, :, :]  # lo_ik - hi_jk
        dhi = hi[:, None, :] - lo[None, :, :]
        both = np.isfinite(dlo) & np.isfinite(dhi)
        if sys_.profile:
            a = np.max(np.where(both, dlo, -np.inf), axis=2)
            b = np.min(np.where(both, dhi, np.inf), axis=2)
            bad = a > b + EPS
        else:
            bad = np.any(both & ((dlo > EPS) | (dhi < -EPS)), axis=2)
    i, j = np.nonzero(np.triu(bad, 1))
    return np.c_[i, j]


def _members(sys_, time_limit, at_least=0):
    """The maximum feasible subsystem by wings: a MILP with one binary per distinct wing.

    Wings with identical boxes join or leave together, so they share one binary weighted by
    their count (without this, duplicates make the search symmetric and slow).  Without
    offsets each g_k lies in the hull of the intervals at k, which gives each row its own
    tight big-M.
    """
    n, nv, K = sys_.n, sys_.nv, sys_.K
    keys = {}
    rep = np.empty(n, int)
    for i in range(n):
        rows = sys_.i == i
        key = (
            tuple(sys_.k[rows]),
            tuple(np.round(sys_.lo[rows], 12)),
            tuple(np.round(sys_.hi[rows], 12)),
        )
        rep[i] = keys.setdefault(key, i)
    uniq = np.unique(rep)
    weight = np.array([np.sum(rep == u) for u in uniq], float)
    col = {u: j for j, u in enumerate(uniq)}
    keep = np.isin(sys_.i, uniq)
    B, ri, rk = sys_.B[keep], sys_.i[keep], sys_.k[keep]
    lo, hi = sys_.lo[keep], sys_.hi[keep]
    m, nz = ri.size, uniq.size
    span = float(np.max(hi) - np.min(lo)) + 1.0
    if sys_.profile:
        # gauge g_k0 = 0 at the stretch most wings identify; a member identifying k0 then has
        # c_i in [lo_ik0, hi_ik0] (a non-member's c_i is free: put it there too), and when every
        # wing identifies k0 each g_k lies in [min_i lo_ik - hi_ik0, max_i hi_ik - lo_ik0]:
        # bounds that give every row its own big-M
        k0 = int(np.bincount(rk, minlength=K).argmax())
        at0 = {int(i): (l0, h0) for i, k, l0, h0 in zip(ri, rk, lo, hi) if k == k0}
        clo = np.array([at0.get(int(u), (-span, span))[0] for u in uniq])
        chi = np.array([at0.get(int(u), (-span, span))[1] for u in uniq])
        gmin = np.full(K, np.min(lo) - span)
        gmax = np.full(K, np.max(hi) + span)
        if len(at0) == nz:
            ci = np.array([col[i] for i in ri])
            for k in range(K):
                sel = rk == k
                if np.any(sel):
                    gmin[k] = np.min(lo[sel] - chi[ci[sel]])
                    gmax[k] = np.max(hi[sel] - clo[ci[sel]])
        gmin[k0] = gmax[k0] = 0.0
        call_lo = np.full(n, -span)
        call_hi = np.full(n, span)
        call_lo[uniq], call_hi[uniq] = clo, chi
        m_up = gmax[rk] + call_hi[ri] - hi + EPS
        m_lo = lo - gmin[rk] - call_lo[ri] + EPS
        lb = np.r_[gmin, call_lo]
        ubx = np.r_[gmax, call_hi]
    else:
        gmin = np.array([lo[rk == k].min() if np.any(rk == k) else 0.0 for k in range(K)])
        gmax = np.array([hi[rk == k].max() if np.any(rk == k) else 0.0 for k in range(K)])
        m_up, m_lo = gmax[rk] - hi + EPS, lo - gmin[rk] + EPS
        lb, ubx = gmin, gmax
    zc = np.array([col[i] for i in ri])
    Zu = sparse.csr_matrix((m_up, (np.arange(m), zc)), shape=(m, nz))
    Zl = sparse.csr_matrix((m_lo, (np.arange(m), zc)), shape=(m, nz))
    A = sparse.vstack([sparse.hstack([B, Zu]), sparse.hstack([-B, Zl])]).tocsr()
    ub = np.r_[hi + EPS + m_up, -lo + EPS + m_lo]
    cons = [LinearConstraint(A, -np.inf, ub)]
    conflicts = _conflicts(sys_, uniq)
    if conflicts.size:  # two wings that cannot share a profile: z_i + z_j <= 1 (valid cuts)
        rows = np.repeat(np.arange(len(conflicts)), 2)
        C = sparse.csr_matrix(
            (np.ones(rows.size), (rows, nv + conflicts.ravel())), shape=(len(conflicts), nv + nz)
        )
        cons.append(LinearConstraint(C, -np.inf, 1.0))
    if at_least:  # a known feasible subset: the optimum has at least as many wings
        cons.append(LinearConstraint(np.r_[np.zeros(nv), weight][None, :], at_least, np.inf))
    with _quiet_stdout():  # HiGHS's MIP solver prints some lines from C despite disp=False
        res = milp(
            np.r_[np.zeros(nv), -weight],
            constraints=cons,
            integrality=np.r_[np.zeros(nv), np.ones(nz)],
            bounds=Bounds(np.r_[lb, np.zeros(nz)], np.r_[ubx, np.ones(nz)]),
            # the objective is a whole number of wings: a gap below one wing proves the optimum
            options={
                "time_limit": float(time_limit),
                "disp": False,
                "mip_rel_gap": 0.9 / max(float(weight.sum()), 1.0),
            },
        )
    if res.x is None:
        return None, res
    zu = np.round(res.x[nv:]).astype(bool)
    return np.array([zu[col[rep[i]]] for i in range(n)]), res


def _where_it_departs(sub, i):
    """(stretch, side) where wing ``i`` leaves the profiles the other rows share: the largest
    excess of the least total (L1) widening of its own rows, so that a per-wing offset cannot
    spread one stretch's departure over all of them (as the min-max widening does)."""
    own = sub.i == i
    q = int(own.sum())
    m = sub.i.size
    T = sparse.csr_matrix((-np.ones(q), (np.nonzero(own)[0], np.arange(q))), shape=(m, q))
    A = sparse.vstack([sparse.hstack([sub.B, T]), sparse.hstack([-sub.B, T])]).tocsr()
    slack = np.where(own, 0.0, EPS)
    b = np.r_[sub.hi + slack, -sub.lo + slack]
    c = np.r_[np.zeros(sub.nv), np.ones(q)]
    r = _lp(c, A, b, bounds=[(None, None)] * sub.nv + [(0, None)] * q)
    if r.status != 0:
        return int(sub.k[own][0]), "unknown"
    excess = r.x[sub.nv :]
    j = int(np.argmax(excess))
    row = np.nonzero(own)[0][j]
    v = float((sub.B[row] @ r.x[: sub.nv])[0])
    return int(sub.k[row]), "below" if v > sub.hi[row] else "above"


def _band(sys_, wings, used):
    """Per stretch min and max of g_k over the profiles the ``wings`` share (EPS slack)."""
    K = sys_.K
    keep = sys_.rows_of(wings)
    B = sys_.B[keep]
    A = sparse.vstack([B, -B]).tocsr()
    b = np.r_[sys_.hi[keep] + EPS, -sys_.lo[keep] + EPS]
    A_eq = b_eq = None
    if sys_.profile and used.any():
        A_eq = np.zeros((1, sys_.nv))
        A_eq[0, :K] = used / used.sum()
        b_eq = [0.0]
    band = np.full((2, K), np.nan)
    ok = True
    for k in np.nonzero(used)[0]:
        for j, sign in enumerate((1.0, -1.0)):
            c = np.zeros(sys_.nv)
            c[k] = sign
            r = _lp(c, A, b, A_eq, b_eq, bounds=[(None, None)] * sys_.nv)
            if r.status != 0:
                ok = False
                continue
            band[j, k] = sign * r.fun
    return band, ok


def common_profile(
    estimates,
    *,
    profile: bool = True,
    names=None,
    window=(0.1, 0.9),
    time_limit: float = MILP_TIME,
):
    """Is there one profile g(s) inside every wing's envelope (module docstring)?

    Parameters
    ----------
    estimates : sequence of StiffnessEstimate or Envelope, BatchResult, batch folder or EnvelopeSet
        Wings with envelopes (:func:`~wingopt.studies.envelope_set`); only identified stretches
        constrain.
    profile : bool
        True (default): up to a per-wing factor (an offset in log10 K_l), because F differs
        between wings and is unknown.  False: one profile of kappa / (F L^2) itself.
    names : sequence of str, optional
        Wing names for a sequence of estimates.
    window : (float, float)
        Only stretches with centres in this range constrain (default (0.1, 0.9): the envelope
        carries no guarantee on the hinge stretches).
    time_limit : float
        Seconds for the member search (the mixed-integer program).

    Returns
    -------
    CommonProfile

    Examples
    --------
    Three wings from one profile (each with its own factor) and one with a different stretch:

    >>> import numpy as np, wingopt
    >>> from wingopt.studies import EnvelopeSet
    >>> g = np.array([-1.0, -1.4, -1.2, -0.9])
    >>> mid = np.array([g + 0.1, g - 0.2, g, g + [0, 0.5, 0, 0]])
    >>> es = EnvelopeSet(["a", "b", "c", "odd"], [0.125, 0.375, 0.625, 0.875], 0.25,
    ...                  10 ** (mid - 0.05), 10 ** (mid + 0.05), np.ones((4, 4), bool))
    >>> cp = wingopt.common_profile(es)
    >>> cp.members, cp.fraction, round(cp.spread, 3)
    (('a', 'b', 'c'), 0.75, 0.075)
    >>> d = cp.departures[0]
    >>> d["name"], d["s"], d["side"], round(d["widening"], 3)
    ('odd', 0.375, 'above', 0.15)
    >>> wingopt.common_profile(es, profile=False).members        # without offsets: levels differ
    ('a', 'c')
    """
    t0 = time.perf_counter()
    es = envelope_set(estimates, names=names)
    lo, hi = es.log_bounds()
    present = es.identified & ((es.s >= window[0]) & (es.s <= window[1]))[None, :]
    if profile:  # a wing on one stretch only constrains nothing (its offset takes it)
        present &= (present.sum(axis=1) >= 2)[:, None]
    sys_ = _System(np.nan_to_num(lo), np.nan_to_num(hi), present, profile)
    counts = present.sum(axis=0)
    used = counts > 0
    n, K = es.n, es.s.size
    nan = np.full(K, np.nan)
    if sys_.i.size == 0:
        return CommonProfile(
            es.s,
            es.length,
            es.names,
            profile,
            float("nan"),
            nan,
            np.zeros(n),
            (),
            0.0,
            np.full((2, K), np.nan),
            (),
            counts,
            False,
            Status.UNDETERMINED,
            "no wing identifies a stretch (profile=True needs two per wing)",
            time.perf_counter() - t0,
            {"lo": lo, "hi": hi, "present": present},
        )
    problems = []
    r = _spread(sys_)
    if r.status != 0:
        problems.append(f"the min-max LP failed ({r.message})")
        x = np.zeros(sys_.nv + 1)
    else:
        x = r.x
    spread = float(x[-1])
    v = sys_.value(x)
    worst = float(np.max(np.maximum(v - sys_.hi, sys_.lo - v)))  # independent check
    if worst > spread + 1e-6:
        problems.append(f"the min-max profile violates an envelope by {worst:.3g} > {spread:.3g}")
    shared = np.where(used, x[:K], np.nan)
    offsets = x[K : K + n] if profile else np.zeros(n)
    if profile:
        shift = float(np.mean(shared[used]))
        shared, offsets = shared - shift, offsets + shift
    wings_present = np.unique(sys_.i)
    greedy = _greedy(sys_, list(wings_present))
    z, mres = _members(sys_, time_limit, at_least=len(greedy))
    truncated = False
    if z is None or mres.status != 0:  # the time limit (or a failure): keep the greedy subset
        truncated = True
        gz = np.isin(np.arange(n), greedy)
        z = gz if z is None or z.sum() < gz.sum() else z
    z &= np.isin(np.arange(n), wings_present)
    members = np.nonzero(z)[0]
    if members.size:  # exact check: the members share a profile with no widening
        sub = _System(
            np.nan_to_num(lo[members]), np.nan_to_num(hi[members]), present[members], profile
        )
        chk = _spread(sub)
        if chk.status != 0 or chk.x[-1] > 10 * EPS:
            problems.append(
                f"the members need a widening of {chk.x[-1] if chk.x is not None else np.nan:.3g}"
            )
    used_m = present[members].any(axis=0) if members.size else np.zeros(K, bool)
    # offsets to draw the envelopes with, in the band's gauge (mean g over used_m = 0): the
    # members' from their own shared profile, the others' from the min-max profile
    plot_off = offsets.copy()
    if profile and members.size and used_m.any():
        plot_off = plot_off + np.nanmean(shared[used_m])
        if chk.status == 0:
            gm, cm = chk.x[:K], chk.x[K : K + members.size]
            plot_off[members] = cm + np.mean(gm[used_m])
    band, band_ok = (
        _band(sys_, members, used_m) if members.size else (np.full((2, K), np.nan), True)
    )
    if not band_ok:
        problems.append("a band LP failed")
    departures = []
    for i in wings_present:
        if z[i]:
            continue
        wgt = (sys_.i == i).astype(float)
        keep = sys_.rows_of(np.r_[members, i])
        sub = _sub(sys_, keep)
        rr = _spread(sub, weights=wgt[keep], fixed=True)
        if rr.status != 0:
            problems.append(f"the departure LP of {es.names[i]} failed")
            continue
        j, side = _where_it_departs(sub, i)
        departures.append(
            {
                "name": es.names[i],
                "s": float(es.s[j]),
                "widening": float(rr.x[-1]),
                "side": side,
            }
        )
    departures.sort(key=lambda d: -d["widening"])
    frac = float(members.size / max(wings_present.size, 1))
    what = "up to a per-wing factor" if profile else "in level and shape"
    msg = (
        f"{members.size} of {wings_present.size} wings share one profile {what} with no widening "
        f"(fraction {frac:.2f}); all share one within a widening of {spread:.3f} decade"
    )
    if departures:
        msg += (
            "; the others depart at "
            + ", ".join(
                f"{d['name']} s = {d['s']:.2f} ({d['widening']:.3f} dec)" for d in departures[:5]
            )
            + (" ..." if len(departures) > 5 else "")
        )
    if n > wings_present.size:
        msg += f"; {n - wings_present.size} wings constrain nothing (no identified stretch)"
    status, success = Status.SUCCESS, True
    if truncated:
        status, success = Status.TRUNCATED, False
        msg += (
            f"; the exact member search stopped at its time limit ({time_limit:g} s): the subset "
            "is the larger of its best and a greedy one (both checked), maybe not the largest"
        )
    if problems:
        status, success = Status.NOT_CONVERGED, False
        msg += "; " + "; ".join(problems)
    return CommonProfile(
        s=es.s.copy(),
        length=es.length,
        names=es.names,
        profile=bool(profile),
        spread=spread,
        shared=shared,
        offsets=offsets,
        members=tuple(es.names[i] for i in members),
        fraction=frac,
        band=band,
        departures=tuple(departures),
        counts=counts,
        success=success,
        status=status,
        message=msg,
        time=time.perf_counter() - t0,
        data={"lo": lo, "hi": hi, "present": present, "plot_offsets": plot_off},
    )
