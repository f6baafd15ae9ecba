"""One wing's log kappa profile and its identified stretch: the data of the junction test.

A :class:`WingProfile` holds log kappa on the estimate's s grid, the *identified* stretch (where
the data determine kappa) and the junctions' positions on the same arc (``s_kappa`` of
:func:`wingopt.inverse.junctions.junction_table`).  :func:`identified_mask` decides the stretch:
``est.identified`` when the estimate carries it, else the stand-in :data:`STAND_IN_RULE`.
The test itself is :func:`wingopt.studies.alignment.junction_test`; everything here is
re-exported there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import find_peaks

__all__ = ["STAND_IN_RULE", "WingProfile", "identified_mask"]

#: The identified-stretch rule used until estimates carry ``identified``.
STAND_IN_RULE = "stand-in: s in [0.1, 0.9] and kappa < 0.95 x the fit's cap"


def identified_mask(estimate) -> tuple[np.ndarray, str]:
    """``(mask over estimate.s, rule)``: ``estimate.identified`` if present, else the stand-in.

    Examples
    --------
    Without ``identified`` the stand-in keeps s in [0.1, 0.9] where kappa is below 0.95 times
    the fit's cap (here the hinges' points sit at the cap):

    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> from wingopt.studies.alignment import identified_mask
    >>> est = SimpleNamespace(s=np.linspace(0, 1, 11), kappa=np.r_[1.0, np.full(9, 0.05), 1.0],
    ...                       info={"kappa_max": 1.0})
    >>> mask, rule = identified_mask(est)
    >>> mask.astype(int).tolist(), rule.startswith("stand-in")
    ([0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0], True)
    >>> est.identified = np.arange(11) % 2 == 0                  # an estimate's own mask wins
    >>> mask, rule = identified_mask(est)
    >>> mask.astype(int).tolist(), rule
    ([1, 0, 1, 0, 1, 0, 1, 0, 1, 0, 1], 'est.identified')
    """
    ident = getattr(estimate, "identified", None)
    s = np.asarray(estimate.s, float)
    if ident is not None:
        m = np.asarray(ident, bool)
        if m.shape != s.shape:
            raise ValueError(f"estimate.identified has shape {m.shape}, expected {s.shape}")
        return m & np.isfinite(estimate.kappa) & (np.asarray(estimate.kappa) > 0), "est.identified"
    k = np.asarray(estimate.kappa, float)
    sfit = getattr(estimate, "shape_fit", None)
    cap = None if sfit is None else sfit.kappa_max
    m = (s >= 0.1) & (s <= 0.9) & np.isfinite(k) & (k > 0)
    if cap is not None and np.isfinite(cap):
        m &= k < 0.95 * float(cap)
    return m, STAND_IN_RULE


@dataclass(frozen=True)
class WingProfile:
    """One wing for the junction test.

    Attributes
    ----------
    name : str
    s : ndarray, shape (n,)
        Arc positions s/L (increasing, in [0, 1]).
    log_kappa : ndarray, shape (n,)
    identified : ndarray of bool, shape (n,)
    landmarks : tuple of int
        The junctions' landmark numbers.
    positions : ndarray, shape (k,)
        The junctions' s/L on the same arc as ``s``.
    rule : str
        How ``identified`` was decided.

    Examples
    --------
    A made-up profile: log kappa with a bump at each of four junctions, identified on
    [0.1, 0.9]:

    >>> import numpy as np
    >>> from wingopt.studies.alignment import WingProfile
    >>> s = np.linspace(0, 1, 201)
    >>> at = np.array([0.41, 0.56, 0.62, 0.83])                # the junctions, s/L
    >>> bumps = sum(0.5 * np.exp(-0.5 * ((s - p) / 0.015) ** 2) for p in at)
    >>> wing = WingProfile("bumpy", s, np.log(0.05) + bumps, (s >= 0.1) & (s <= 0.9), (4, 3, 2, 1), at)
    >>> wing.hull, wing.landmarks
    ((0.1, 0.9), (4, 3, 2, 1))
    >>> wing.extrema(prominence=0.1).round(3).tolist()     # the bumps and the troughs between
    [0.41, 0.485, 0.56, 0.59, 0.62, 0.725, 0.83]
    >>> bool(np.isnan(wing.log_kappa[0]))                   # off the identified stretch
    True
    """

    name: str
    s: np.ndarray
    log_kappa: np.ndarray
    identified: np.ndarray
    landmarks: tuple
    positions: np.ndarray
    rule: str = STAND_IN_RULE

    def __post_init__(self):
        s = np.asarray(self.s, float)
        y = np.asarray(self.log_kappa, float)
        m = np.asarray(self.identified, bool)
        if s.ndim != 1 or s.shape != y.shape or s.shape != m.shape:
            raise ValueError(
                f"s, log_kappa and identified must be 1-D of one length, got "
                f"{s.shape}, {y.shape}, {m.shape}"
            )
        if np.any(np.diff(s) <= 0):
            raise ValueError("s must increase")
        p = np.asarray(self.positions, float).reshape(-1)
        if len(tuple(self.landmarks)) != p.size:
            raise ValueError(
                f"landmarks ({len(tuple(self.landmarks))}) and positions ({p.size}) differ in length"
            )
        object.__setattr__(self, "s", s)
        object.__setattr__(self, "log_kappa", np.where(m, y, np.nan))
        object.__setattr__(self, "identified", m)
        object.__setattr__(self, "positions", p)
        object.__setattr__(self, "landmarks", tuple(int(v) for v in self.landmarks))

    @classmethod
    def from_estimate(cls, estimate, positions, landmarks, name="wing") -> WingProfile:
        """From a :class:`~wingopt.inverse.estimate.StiffnessEstimate` and the junctions' ``s_kappa``."""
        mask, rule = identified_mask(estimate)
        k = np.asarray(estimate.kappa, float)
        with np.errstate(divide="ignore", invalid="ignore"):
            y = np.log(k)
        return cls(name, np.asarray(estimate.s, float), y, mask, tuple(landmarks), positions, rule)

    @property
    def hull(self) -> tuple[float, float]:
        """First and last identified s."""
        if not self.identified.any():
            return (np.nan, np.nan)
        idx = np.flatnonzero(self.identified)
        return float(self.s[idx[0]]), float(self.s[idx[-1]])

    def runs(self):
        """Index ranges ``(i, j)`` (j exclusive) of the identified stretches."""
        m = np.r_[False, self.identified, False].astype(int)
        d = np.diff(m)
        return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))

    def extrema(self, prominence: float = 0.1) -> np.ndarray:
        """s of the peaks and troughs of log kappa of at least ``prominence``, inside the
        identified stretches (a stretch's ends are not extrema)."""
        out = []
        for i, j in self.runs():
            y = self.log_kappa[i:j]
            if y.size < 3:
                continue
            for sign in (1.0, -1.0):
                pk, _ = find_peaks(sign * y, prominence=prominence)
                out.extend(self.s[i + pk])
        return np.sort(np.asarray(out, float))
