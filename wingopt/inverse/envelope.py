r"""Strict bounds on what an outline determines about kappa(s): the envelope of every profile that fits.

What is bounded
---------------
A margin that fits the data within the model misfit can carry many stiffness
profiles, and *pointwise* bounds are vacuous: straightening one segment costs a
misfit of order h^2 and sends kappa there to the cap.  What the outline does
determine is how much the margin turns over a stretch, against the moment it
carries there.  So the envelope bounds the **local harmonic mean**

    K_l(s) = l / int_{s - l/2}^{s + l/2} ds' / kappa(s'),

the stiffness of the stretch of length ``l`` centred on s (its compliance
``int phi' / M ds`` is a turning angle over a moment): a profile cannot lower
the compliance of a stretch without straightening it, or raise it without
bending it, and both move the margin.  ``l`` is the envelope's stated
resolution length; the band widens as l shrinks (at l -> 0 it reaches the cap
and the floor).

The admissible set
------------------
Every profile of the shape fit's reachable set (:mod:`wingopt.inverse.fit`:
kappa in [floor, cap], one-signed moment, pinned ends, the fitted chord slack) that

1. fits the outline as a whole: RMS distance to the data at most
   ``misfit_adm = (1 + 2 tau) misfit_floor``, with ``misfit_floor`` the continuum best
   fit (the unregularised fit's misfit with the noise it absorbed added back: it holds
   the contour noise) and ``tau`` the fit tolerance
   (:data:`wingopt.inverse.fit.FIT_TOLERANCE`);
2. follows it everywhere: every node lies within the reported estimate's own
   distance from the smoothed outline plus ``delta = max(2 sigma, tau misfit_floor)``
   (sigma the contour noise), so that a stretch the model cannot follow (a notch)
   widens the tube there and the envelope with it;
3. is no rougher than ``ROUGHNESS_BUDGET`` times the estimate:
   ``int (log kappa)''^2 ds <= ROUGHNESS_BUDGET R_est`` (the stated roughness budget;
   without one, kappa can oscillate joint by joint at no misfit cost).

The reported estimate spends half of the misfit excess (it is the smoothest profile
with misfit ``(1 + tau) misfit_floor``), so it is a member.

How it is computed
------------------
By default (``method="linearised"``) each stretch's bounds come first from a second-order
model of the admissible set at the fit (:mod:`wingopt.inverse.envelope_linear`): one sparse
LU of the fit's equalities gives the equilibrium manifold in u = log kappa to second order,
and the extremes of the stretch's compliance over the misfit and roughness ellipsoids of
that model are exact by a two-multiplier dual (a few milliseconds for all the stretches).
Where that model's extremisers leave the tube by more than three times its squared
half-width (the tube binds: photographs, whose model misfit is not noise), the tube is added
to the model, node by node in the linear map, and the bounds are those of a convex QCQP
(:mod:`wingopt.inverse.qcqp`: all bounds of a wing at once, about 0.1 s).  The model drops
the bounds of the reachable set (which widens it) and the equilibrium map's nonlinearity
beyond second order (which can move an extreme either way, by a few per cent of the width at
0.1 decade).  So it is kept only where it is safe: a stretch is re-solved by IPOPT, as below,
when its model width lies between 0.5 and 2 decades (near the identified threshold) or a
model bound lies within a factor 3 of the cap or the floor (both tested only inside [0.1,
0.9]: the hinge stretches, where no claim is made, keep the model's wider bounds), or when
its QCQP does not converge.  What it may miss: on a stretch kept from the model, an extreme
the model does not see.  Against ``method="ipopt"`` on the stretches inside [0.1, 0.9]: on
synthetic margins (the tube rarely binds) the model's bounds lie within 0.03 decade (most
within 0.01) with the same identified stretches; on the 20 shared images (the tube binds on
nearly every stretch) they lie inside IPOPT's by at most 0.02 decade and elsewhere outside
them, with the same identified stretches (160 of 160), and 0 to 6 of the 10 stretches (0 to 3
on the *Drosophila*) are re-solved instead of 8 to 10 (benchmarks/inference_envelope.py, envelope_reimaged.py;
tests/test_envelope.py).  The model with the tube is much wider than IPOPT at the two hinge
stretches (3 to 4 decades against 1 to 3): a hinge stretch is identified on 2 of the 20
images, where IPOPT identifies one on 10.  On a stretch wider than 2
decades the identification is not attempted by IPOPT (it is reported unidentified, and its
model bounds may be a decade wider than IPOPT's).

With ``method="ipopt"``, and on the re-solved stretches: at each centre s_i the lower and
upper bound are constrained extremisations ("strict bounds", Stark 1992): maximise and minimise the stretch's compliance
``sum_j w_ij / kappa_j`` over the NLP of the fit with the misfit as an inequality
constraint, started from the fit.  IPOPT finds local extremes of a nonconvex problem;
each bound is widened to include the estimate, every other stretch's extremes (each
is an admissible member) and any member supplied, and the tests check the envelope
against admissible members built independently (:func:`admissible_members`: random
directions; fits at other resolutions and with other caps).  The two stretches at
the hinges carry no such guarantee: there the moment vanishes, kappa = M / phi' is
0/0, and random members were seen to pass the bounds found by a few hundredths of a
decade (their envelopes are wide and never identified); claims are made on the
stretches inside [0.1, 0.9].
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace

import numpy as np

from wingopt.inverse._extremiser import extremiser as _extremiser
from wingopt.inverse._extremiser import extremiser_problem as _extremiser_problem
from wingopt.inverse.envelope_linear import TUBE_EXCESS, LinearEnvelope, needs_ipopt
from wingopt.inverse.fit import ShapeFit
from wingopt.inverse.regularisation import FIT_TOLERANCE
from wingopt.inverse.resolution import equilibrium
from wingopt.results.status import Status
from wingopt.solvers.ipopt import IPOPT_LOCK
from wingopt.solvers.options import SolverOptions

log = logging.getLogger(__name__)

__all__ = [
    "Envelope",
    "AdmissibleSet",
    "stiffness_envelope",
    "admissible_members",
    "window_weights",
    "harmonic_mean",
    "RESOLUTION_LENGTH",
    "IDENTIFIED_DECADES",
    "ENVELOPE_METHODS",
    "ENVELOPE_SOLVER",
]

#: How the bounds are computed (:func:`stiffness_envelope`'s ``method``).
ENVELOPE_METHODS = ("linearised", "ipopt")
#: Default resolution length l of the envelope (margin lengths).
RESOLUTION_LENGTH = 0.1
#: An s is identified where the envelope is narrower than this many decades (and off the cap and floor).
IDENTIFIED_DECADES = 1.0


@dataclass(frozen=True)
class Envelope:
    """Lower and upper bounds on the local harmonic mean of kappa over every admissible profile.

    Attributes
    ----------
    s : ndarray (n,)         centres of the stretches (margin lengths from the anterior hinge)
    lower, upper : ndarray   bounds on K_l(s) (kappa / (F L^2))
    estimate : ndarray       K_l(s) of the reported estimate
    length : float           the resolution length l
    misfit_admissible : float  the RMS misfit (L) below which a profile is admissible
    misfit_floor : float     the continuum best RMS misfit
    kappa_max, kappa_min : float   the reachable set's cap and floor
    identified : ndarray (n,) bool  narrower than ``IDENTIFIED_DECADES`` and off the cap and floor
    success : bool           every extremisation converged to a local extreme (a bound whose solve
                             stopped early is its most extreme admissible iterate: ``converged``)
    status, message, nit, solves, time
    refined : ndarray (n,) bool   the stretches whose bounds IPOPT computed (all with
                             ``method="ipopt"``; the others are the linearised model's)
    tubed : ndarray (n,) bool     the stretches whose model bounds are those of the model with
                             the tube (where the tube binds; none with ``method="ipopt"``)

    Examples
    --------
    One stretch of length 0.2 L in the middle of a synthetic margin:

    >>> import numpy as np, wingopt
    >>> from wingopt.inverse.fit import fit_shape
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> fit = fit_shape(np.c_[shape.x, shape.y], segments=40)
    >>> from wingopt.inverse.envelope import stiffness_envelope
    >>> env = stiffness_envelope(fit, centres=[0.5], length=0.2)
    >>> env.success, env.s.tolist(), bool(env.width[0] < 0.1), env.identified.tolist()
    (True, [0.5], True, [True])
    >>> lower, upper, identified = env.on([0.45, 0.55])      # each s takes its stretch's bounds
    >>> bool(lower[0] == env.lower[0] and upper[1] == env.upper[0])
    True
    >>> env.contains(fit.s, fit.kappa).tolist(), env.reversed().s.tolist()
    ([True], [0.5])
    """

    s: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    estimate: np.ndarray
    length: float
    misfit_admissible: float
    misfit_floor: float
    kappa_max: float
    kappa_min: float
    identified: np.ndarray
    success: bool
    status: object
    message: str
    nit: int = 0
    solves: int = 0
    time: float = 0.0
    converged: np.ndarray = field(default=None, repr=False)
    refined: np.ndarray = field(default=None, repr=False)
    tubed: np.ndarray = field(default=None, repr=False)

    @property
    def width(self) -> np.ndarray:
        """Width of the envelope in decades."""
        return np.log10(self.upper / self.lower)

    def stretch_of(self, s) -> np.ndarray:
        """Index of the stretch whose centre is nearest to each arc position ``s``."""
        s = np.asarray(s, float)
        if self.s.size == 1:
            return np.zeros(s.shape, int)
        i = np.clip(np.searchsorted(self.s, s), 1, self.s.size - 1)
        return np.where(np.abs(s - self.s[i - 1]) <= np.abs(self.s[i] - s), i - 1, i)

    def on(self, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(lower, upper, identified) at arc positions ``s``: each s takes its stretch's values."""
        i = self.stretch_of(s)
        return self.lower[i], self.upper[i], self.identified[i]

    def reversed(self) -> Envelope:
        """The same envelope with s -> 1 - s (a fit of the margin traversed the other way)."""
        r = slice(None, None, -1)
        return replace(
            self,
            s=(1.0 - self.s)[r],
            lower=self.lower[r],
            upper=self.upper[r],
            estimate=self.estimate[r],
            identified=self.identified[r],
            converged=None if self.converged is None else self.converged[r],
            refined=None if self.refined is None else self.refined[r],
            tubed=None if self.tubed is None else self.tubed[r],
        )

    def record(self) -> dict:
        """The bounds as a strict-JSON dict (arrays as lists, ``identified`` as 0/1, a non-finite
        misfit as null), for caches of many wings; :meth:`from_record` reads it back.  The
        outcome (``success``, ``status``, ``message``) and the per-stretch solver diagnostics
        are left out: a caller keeps a record only of an envelope it accepted.

        Examples
        --------
        >>> import numpy as np
        >>> from wingopt.inverse.envelope import Envelope
        >>> from wingopt.results.status import Status
        >>> env = Envelope(np.array([0.25, 0.75]), np.array([1.0, 2.0]), np.array([2.0, 3.0]),
        ...                np.array([1.5, 2.5]), 0.5, 1e-3, float("nan"), 100.0, 1e-3,
        ...                np.array([True, False]), True, Status.SUCCESS, "")
        >>> d = env.record()
        >>> d["identified"], d["misfit_floor"]
        ([1, 0], None)
        >>> back = Envelope.from_record(d)
        >>> bool(np.array_equal(back.upper, env.upper)), back.identified.tolist(), back.status.name
        (True, [True, False], 'SUCCESS')
        """

        def number(v):
            v = float(v)
            return v if np.isfinite(v) else None

        return {
            "s": self.s.tolist(),
            "lower": self.lower.tolist(),
            "upper": self.upper.tolist(),
            "estimate": self.estimate.tolist(),
            "identified": self.identified.astype(int).tolist(),
            "length": float(self.length),
            "kappa_max": float(self.kappa_max),
            "kappa_min": float(self.kappa_min),
            "misfit_admissible": number(self.misfit_admissible),
            "misfit_floor": number(self.misfit_floor),
        }

    @classmethod
    def from_record(cls, d: dict) -> Envelope:
        """An accepted envelope back from :meth:`record` (``success`` True, status SUCCESS); a
        record without the misfit fields (older caches) reads them as NaN."""

        def number(key):
            v = d.get(key)
            return float("nan") if v is None else float(v)

        return cls(
            np.asarray(d["s"], float),
            np.asarray(d["lower"], float),
            np.asarray(d["upper"], float),
            np.asarray(d["estimate"], float),
            float(d["length"]),
            number("misfit_admissible"),
            number("misfit_floor"),
            float(d["kappa_max"]),
            float(d["kappa_min"]),
            np.asarray(d["identified"], bool),
            True,
            Status.SUCCESS,
            "",
        )

    def contains(self, s_joints, kappa_joints, rtol: float = 1e-6) -> np.ndarray:
        """Whether a profile (joint samples) has K_l inside the envelope at each centre."""
        k = harmonic_mean(s_joints, kappa_joints, self.s, self.length)
        return (k >= self.lower * (1 - rtol)) & (k <= self.upper * (1 + rtol))


def window_weights(N: int, centres, length: float) -> np.ndarray:
    """(n, N-1) weights of the joints j/N in the stretches [c - l/2, c + l/2] (clipped to [0, 1]).

    Joint j stands for the cell [(j - 1/2)/N, (j + 1/2)/N]; its weight is the fraction
    of the stretch it covers, so each row sums to 1 and ``W @ (1 / kappa)`` is the
    stretch's mean compliance.

    Examples
    --------
    >>> from wingopt.inverse.envelope import window_weights
    >>> W = window_weights(10, [0.5, 0.05], 0.2)        # joints at 0.1, ..., 0.9
    >>> W.round(3).tolist()[0]
    [0.0, 0.0, 0.0, 0.25, 0.5, 0.25, 0.0, 0.0, 0.0]
    >>> W.sum(axis=1).tolist()                           # the stretch by the hinge is clipped to [0, 0.15]
    [1.0, 1.0]
    """
    c = np.atleast_1d(np.asarray(centres, float))
    sj = np.arange(1, N) / N
    lo = np.clip(c - length / 2, 0.0, 1.0)[:, None]
    hi = np.clip(c + length / 2, 0.0, 1.0)[:, None]
    a = np.maximum(sj - 0.5 / N, lo)
    b = np.minimum(sj + 0.5 / N, hi)
    W = np.maximum(b - a, 0.0)
    return W / np.maximum(W.sum(axis=1, keepdims=True), 1e-300)


def harmonic_mean(s, kappa, centres, length: float, samples: int = 2001) -> np.ndarray:
    """K_l at ``centres`` of a profile given by samples (s, kappa), log-linear between them.

    Independent of any fit's grid: the compliance is integrated on ``samples`` points.

    Examples
    --------
    Half a stretch at kappa = 1 and half at kappa = 3: the harmonic mean 1.5, not 2:

    >>> import numpy as np
    >>> from wingopt.inverse.envelope import harmonic_mean
    >>> s = np.linspace(0, 1, 1001)
    >>> K = harmonic_mean(s, np.where(s < 0.5, 1.0, 3.0), [0.5, 0.2], 0.2, samples=4001)
    >>> K.round(2).tolist()
    [1.5, 1.0]
    """
    s = np.asarray(s, float)
    lk = np.log(np.asarray(kappa, float))
    t = np.linspace(0.0, 1.0, samples)
    comp = np.exp(-np.interp(t, s, lk))
    out = []
    for c in np.atleast_1d(np.asarray(centres, float)):
        lo, hi = max(c - length / 2, 0.0), min(c + length / 2, 1.0)
        tt = np.linspace(lo, hi, 201)
        out.append(1.0 / np.mean(np.interp(tt, t, comp)))
    return np.array(out)


MAX_ITERATIONS = 150
#: The envelope's solver settings (tolerance, iterations, linear solver, verbosity): the default
#: of :func:`stiffness_envelope`'s ``solver``; the start settings above are the method's own.
ENVELOPE_SOLVER = SolverOptions(optimality_tolerance=1e-7, max_iterations=MAX_ITERATIONS)


#: The members' roughness int (log kappa)''^2 ds is at most this multiple of the estimate's.
ROUGHNESS_BUDGET = 10.0
#: Largest constraint violation of an admissible member (tube and misfit constraints are O(1) there).
FEASIBILITY = 1e-6


def _violation(w, g, bounds) -> float:
    """Largest violation of an NLP point's bounds and constraints."""
    lbx, ubx, lbg, ubg = bounds
    return float(max(np.max(lbx - w), np.max(w - ubx), np.max(lbg - g), np.max(g - ubg), 0.0))


class AdmissibleSet:
    """The profiles that fit a shape fit's data (module docstring), and extremisation over them.

    Parameters
    ----------
    fit : ShapeFit
        A converged fit of :func:`wingopt.inverse.fit.fit_shape`.
    misfit_admissible, tube, roughness : float, optional
        See :func:`stiffness_envelope`.
    solver : SolverOptions, optional
        IPOPT settings of the extremisations (default :data:`ENVELOPE_SOLVER`).

    Examples
    --------
    The fit is a member of its own admissible set; the stiffest stretch found around s = 0.5
    is a member too, and no softer there than the fit:

    >>> import numpy as np, wingopt
    >>> from wingopt.inverse.fit import fit_shape
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> fit = fit_shape(np.c_[shape.x, shape.y], segments=40)
    >>> from wingopt.inverse.envelope import AdmissibleSet, window_weights
    >>> adm = AdmissibleSet(fit)
    >>> adm.contains(fit.kappa), adm.N
    (True, 40)
    >>> W = window_weights(40, [0.5], 0.2)[0]
    >>> kj, converged = adm.extremise(W / (W @ (1 / fit.kappa)))    # minimise the compliance
    >>> converged, adm.contains(kj), bool(W @ (1 / kj) <= W @ (1 / fit.kappa))
    (True, True, True)
    """

    def __init__(
        self,
        fit: ShapeFit,
        *,
        misfit_admissible: float | None = None,
        tube: float | None = None,
        roughness: float | None = None,
        solver: SolverOptions | None = None,
    ):
        if not isinstance(fit, ShapeFit) or fit.problem is None:
            raise TypeError(f"fit must be a ShapeFit from fit_shape, got {type(fit).__name__}")
        if not fit.success:
            raise ValueError(f"fit must have converged ({fit.status.name}: {fit.message})")
        st = fit.problem
        self.fit, N = fit, st.segments
        self.N = N
        if misfit_admissible is None:
            floor = fit.misfit_floor if np.isfinite(fit.misfit_floor) else fit.misfit
            misfit_admissible = (1.0 + 2.0 * FIT_TOLERANCE) * floor
        self.ms_adm = max(float(misfit_admissible) ** 2, st.target * 1.0001)
        lbx, ubx, lbg, ubg = st.bounds
        self.bounds = (
            lbx,
            ubx,
            np.r_[lbg, -np.inf, -np.inf * np.ones(N - 1), -np.inf],
            np.r_[ubg, 1.0, np.ones(N - 1), 1.0],
        )
        u_est = np.log(fit.kappa)
        self.roughness_estimate = float(
            np.sum((u_est[2:] - 2 * u_est[1:-1] + u_est[:-2]) ** 2) * N**3
        )
        self.roughness = (
            ROUGHNESS_BUDGET * max(self.roughness_estimate, 1e-12)
            if roughness is None
            else float(roughness)
        )
        ref = st.reference[1:-1]
        dev = np.hypot(*(fit.xy[1:-1] - ref).T)
        self.tube = (
            max(2.0 * fit.noise, FIT_TOLERANCE * fit.misfit_floor) if tube is None else float(tube)
        )
        ne = st.normal
        self._par = (
            np.r_[ne[0], ne[1], ne[2], ne[3]],
            np.r_[
                ref[:, 0],
                ref[:, 1],
                dev + self.tube,
                ne[4],
                1.0 / self.ms_adm,
                fit.pressure,
                1.0 / self.roughness,
            ],
        )
        self.kappa_min = float(np.exp(lbx[-1]))
        self.kappa_max = float(fit.kappa_max)
        self.start = np.clip(st.w, lbx, ubx)
        self.solves = self.nit = 0
        if solver is not None and not isinstance(solver, SolverOptions):
            raise TypeError(f"solver must be a SolverOptions, got {type(solver).__name__}")
        self.solver = ENVELOPE_SOLVER if solver is None else solver

    @property
    def solvers(self):
        """The IPOPT extremisers (first, retries), built on first use once per N (all built
        here; :meth:`extremise` builds a retry only when the solves before it fail)."""
        return tuple(_extremiser(self.N, self.solver, attempt) for attempt in range(3))

    @property
    def _aux(self):
        return _extremiser_problem(self.N)[1]

    def extremise(self, weights):
        """Minimise ``weights @ (1 / kappa_j)`` over the set, from the fit (retried from other starts if that fails).

        Returns (kappa_j or None, converged): the most extreme admissible member found
        (None when no iterate was admissible) and whether the solver reached a local
        extreme.
        """
        par = np.r_[self._par[0], np.asarray(weights, float), self._par[1]]
        lbx, ubx, lbg, ubg = self.bounds
        N = self.N
        best, best_val, good = None, np.inf, False
        for attempt in range(3):
            slv = _extremiser(self.N, self.solver, attempt)
            with IPOPT_LOCK:  # IPOPT is not reentrant; its stats belong to this call
                sol = slv(x0=self.start, p=par, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
                stats = dict(slv.stats())
            self.solves += 1
            self.nit += int(stats.get("iter_count", 0))
            wv = np.asarray(sol["x"]).ravel()
            good = bool(stats.get("success", False))
            mis, gv = (np.asarray(v).ravel() for v in self._aux(wv, par))
            viol = _violation(wv, gv, self.bounds)
            val = float(np.dot(weights, np.exp(-wv[5 * N :])))
            log.debug(
                "  extremise (%s): %s, %d it, value %.4g, rms %.4g, violation %.2g",
                ("first", "warm retry", "cold retry")[attempt],
                stats.get("return_status"),
                stats.get("iter_count", 0),
                val,
                np.sqrt(float(mis[0])),
                viol,
            )
            if viol <= FEASIBILITY and val < best_val:  # an admissible member
                best, best_val = np.exp(wv[5 * N :]), val
            if good and viol <= FEASIBILITY:
                break
        return best, bool(good and best is not None)

    def contains(self, kappa_j) -> bool:
        """Whether joint stiffnesses kappa_j (N-1,) of this resolution are of the set (its curve solved
        from the fit by the project's Newton, then every constraint checked)."""
        raw = equilibrium(np.asarray(kappa_j, float), self.fit.theta, self.fit.pressure)
        if not raw.success:
            return False
        N = self.N
        theta = np.asarray(raw.theta, float)
        x, y = np.asarray(raw.x, float), np.asarray(raw.y, float)
        q = -np.diff(theta) * N
        kj = np.asarray(kappa_j, float)
        w = np.r_[theta, x, y, q, kj * q, np.log(kj)]
        par = np.r_[self._par[0], np.zeros(N - 1), self._par[1]]
        _, gv = (np.asarray(v).ravel() for v in self._aux(w, par))
        return _violation(w, gv, self.bounds) <= 1e-5


def admissible_members(fit: ShapeFit, count: int = 10, *, seed: int = 0, **admissible):
    """Random admissible profiles of a shape fit: extremes of random compliance functionals.

    Each member minimises ``c @ (1 / kappa)`` over the admissible set for a random
    ``c`` (independent normal weights per joint, smoothed over about 0.05 L), so the
    members spread over the set in many directions; they are what an envelope must
    contain.  ``admissible`` passes ``misfit_admissible``, ``tube`` and ``roughness``.

    Returns
    -------
    list of (s_joints, kappa_joints)

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> from wingopt.inverse.fit import fit_shape
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> fit = fit_shape(np.c_[shape.x, shape.y], segments=40)
    >>> from wingopt.inverse.envelope import AdmissibleSet, admissible_members
    >>> members = admissible_members(fit, 2, seed=1)
    >>> adm = AdmissibleSet(fit)
    >>> len(members), [adm.contains(kj) for _, kj in members]
    (2, [True, True])
    """
    count = int(count)
    if count < 1:
        raise ValueError(f"count must be a positive integer, got {count!r}")
    adm = AdmissibleSet(fit, **admissible)
    rng = np.random.default_rng(seed)
    N = adm.N
    k = max(int(0.05 * N), 1)
    out = []
    scale = 1.0 / np.mean(1.0 / fit.kappa)
    for _ in range(count):
        c = np.convolve(
            rng.standard_normal(N - 1 + 2 * k), np.ones(2 * k + 1) / (2 * k + 1), "same"
        )[k:-k]
        kj, _ = adm.extremise(c * scale / (N - 1))
        if kj is not None:
            out.append((fit.s, kj))
    return out


def stiffness_envelope(
    fit: ShapeFit,
    *,
    length: float = RESOLUTION_LENGTH,
    centres=None,
    misfit_admissible: float | None = None,
    tube: float | None = None,
    roughness: float | None = None,
    members=(),
    method: str = "linearised",
    solver: SolverOptions | None = None,
) -> Envelope:
    """The envelope of K_l(s) over every admissible profile of a shape fit (module docstring).

    Parameters
    ----------
    fit : ShapeFit
        A converged fit of :func:`wingopt.inverse.fit.fit_shape` (its own frame: s from
        the first data point).
    length : float
        Resolution length l (margin lengths), in (0, 1].
    centres : array_like, optional
        Centres of the stretches; default the centres of the n = round(1 / l) stretches of
        length 1 / n that tile the margin (``length`` is then taken as 1 / n).
    misfit_admissible : float, optional
        RMS misfit (L) below which a profile is admissible; default
        ``(1 + 2 FIT_TOLERANCE) fit.misfit_floor``.
    tube : float, optional
        The tube's slack delta (L) beyond the estimate's own distance; default
        ``max(2 sigma, FIT_TOLERANCE misfit_floor)``.
    roughness : float, optional
        The roughness budget int (log kappa)''^2 ds; default ``ROUGHNESS_BUDGET`` times
        the estimate's.
    members : sequence of (s_joints, kappa_joints)
        Admissible profiles known beforehand (for example the fit at 2N); the bounds are
        widened to contain them.
    method : {"linearised", "ipopt"}
        ``"linearised"`` (default): the second-order model of the admissible set
        (:mod:`wingopt.inverse.envelope_linear`) on every stretch, and IPOPT only on the
        stretches where the model cannot stand (:func:`~wingopt.inverse.envelope_linear.needs_ipopt`);
        ``"ipopt"``: IPOPT on every stretch (module docstring).
    solver : SolverOptions, optional
        IPOPT settings of the extremisations (tolerance, iterations, linear solver,
        verbosity; default :data:`ENVELOPE_SOLVER`).

    Returns
    -------
    Envelope

    Examples
    --------
    One stretch of length 0.2 L in the middle of a synthetic margin:

    >>> import numpy as np, wingopt
    >>> from wingopt.inverse.fit import fit_shape
    >>> from wingopt.inverse.envelope import stiffness_envelope
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> fit = fit_shape(np.c_[shape.x, shape.y], segments=40)
    >>> env = stiffness_envelope(fit, centres=[0.5], length=0.2)
    >>> env.success, bool(env.lower[0] <= env.estimate[0] <= env.upper[0])
    (True, True)

    The true stiffness's harmonic mean over the stretch lies inside the bounds:

    >>> s = np.linspace(0.4, 0.6, 2001)
    >>> true = 1 / np.mean(1 / k(s))
    >>> bool(env.lower[0] <= true <= env.upper[0])
    True
    """
    t0 = time.perf_counter()
    length = float(length)
    if not (np.isfinite(length) and 0.0 < length <= 1.0):
        raise ValueError(f"length must be in (0, 1] (margin lengths), got {length!r}")
    if method not in ENVELOPE_METHODS:
        raise ValueError(f"method must be one of {ENVELOPE_METHODS}, got {method!r}")
    adm = AdmissibleSet(
        fit, misfit_admissible=misfit_admissible, tube=tube, roughness=roughness, solver=solver
    )
    if centres is None:
        n = max(int(round(1.0 / length)), 1)
        length = 1.0 / n
        centres = (np.arange(n) + 0.5) / n
    centres = np.atleast_1d(np.asarray(centres, float))
    W = window_weights(adm.N, centres, length)
    est_comp = W @ (1.0 / fit.kappa)
    lower, upper = 1.0 / est_comp, 1.0 / est_comp
    ok = np.ones((centres.size, 2), bool)
    extremes = []
    refine = np.ones(centres.size, bool)
    tubed = np.zeros(centres.size, bool)
    if method == "linearised":
        lin = LinearEnvelope(adm)
        model = np.array([lin.bounds(Wi) for Wi in W])
        # where the model's extremisers leave the tube, the model with the tube (a convex QCQP);
        # a stretch whose QCQP did not converge keeps its excess and goes to IPOPT
        tubed = model[:, 2] > TUBE_EXCESS
        if tubed.any():
            tl, tu, tok = lin.tube_bounds(W[tubed])
            rows = np.flatnonzero(tubed)[tok]
            model[rows, 0], model[rows, 1], model[rows, 2] = tl[tok], tu[tok], 0.0
            tubed[np.flatnonzero(tubed)[~tok]] = False
        hinge = (centres < 0.1) | (centres > 0.9)
        refine = needs_ipopt(
            model[:, 0], model[:, 1], adm.kappa_min, adm.kappa_max, model[:, 2], hinge
        )
        lower = np.where(refine, lower, np.minimum(lower, model[:, 0]))
        upper = np.where(refine, upper, np.maximum(upper, model[:, 1]))
    for i in np.flatnonzero(refine):
        for k, sign in enumerate((-1.0, 1.0)):  # max compliance (lower K), min compliance (upper K)
            kj, ok[i, k] = adm.extremise(sign * W[i] / est_comp[i])
            if kj is None:  # no admissible extreme: the bound says nothing
                K = adm.kappa_min if sign < 0 else adm.kappa_max
            else:
                extremes.append(kj)
                K = 1.0 / float(W[i] @ (1.0 / kj))
            log.debug(
                "  s %.3f %s: K %.4g (estimate %.4g)%s",
                centres[i],
                "lower" if sign < 0 else "upper",
                K,
                1.0 / est_comp[i],
                "" if ok[i, k] else " (not a local extreme)",
            )
            if sign < 0:
                lower[i] = min(lower[i], K)
            else:
                upper[i] = max(upper[i], K)
    for kj in extremes:  # every extreme is a member: the others' stretches too
        Km = 1.0 / (W @ (1.0 / kj))
        lower, upper = np.minimum(lower, Km), np.maximum(upper, Km)
    for sj, kj in members:
        Km = harmonic_mean(sj, kj, centres, length)
        lower, upper = np.minimum(lower, Km), np.maximum(upper, Km)
    kmin, kmax = adm.kappa_min, adm.kappa_max
    width = np.log10(upper / lower)
    identified = (width < IDENTIFIED_DECADES) & (upper < 0.9 * kmax) & (lower > 1.1 * kmin)
    success = bool(ok.all())
    msg = (
        f"envelope of K_l at l = {length:g} L over {centres.size} stretches: profiles with RMS misfit "
        f"<= {np.sqrt(adm.ms_adm):.3g} L (floor {fit.misfit_floor:.3g}), within {adm.tube:.3g} L of the "
        f"estimate's tube and roughness <= {ROUGHNESS_BUDGET:g}x the estimate's; median width "
        f"{np.median(width):.2f} decades, identified on {identified.mean():.0%} of the stretches"
    )
    if not success:
        msg += (
            f"; {int((~ok).sum())} of {ok.size} extremisations stopped before a local extreme "
            "(those bounds are the most extreme admissible profile found)"
        )
    if method == "linearised":
        msg += (
            f"; linearised bounds on {int((~refine).sum())} stretches"
            f" ({int((tubed & ~refine).sum())} with the tube), IPOPT on {int(refine.sum())}"
        )
    log.info("stiffness_envelope: %s; %d solves, %.2f s", msg, adm.solves, time.perf_counter() - t0)
    return Envelope(
        s=centres,
        lower=lower,
        upper=upper,
        estimate=1.0 / est_comp,
        length=length,
        misfit_admissible=float(np.sqrt(adm.ms_adm)),
        misfit_floor=float(fit.misfit_floor),
        kappa_max=kmax,
        kappa_min=kmin,
        identified=identified,
        success=success,
        status=Status.SUCCESS if success else Status.FIT_NOT_CONVERGED,
        message=msg,
        nit=adm.nit,
        solves=adm.solves,
        time=time.perf_counter() - t0,
        converged=ok,
        refined=refine,
        tubed=tubed & ~refine,
    )
