r"""The linearised envelope: each stretch's bounds from the fit's parametric sensitivities.

At the fit the NLP's equalities (kinematics, lifted curvature, moment, log kappa) make every
variable a function of the joint log-stiffnesses u (the nodes are the equilibrium of
kappa = exp(u) under the fit's force and pressure, the chord free).  One sparse LU of the
equalities' Jacobian gives that map to first order, ``dw = Z du``, and the Lagrange
multipliers of the misfit on it; the misfit's second-order model along the equilibrium
manifold is then

    misfit(u* + du) ~ misfit* + g_r . du + du' H_r du / 2,
    g_r = Z' grad misfit,   H_r = Z' hess(misfit + mu' g) Z,

(the manifold's curvature enters through the multipliers mu), and the roughness
``int (log kappa)''^2 ds`` is exactly quadratic in u.  The negative curvature of H_r, if
any, is dropped (which enlarges the model set).  The extremes of a stretch's compliance
``sum_j w_j exp(-u_j)``, linearised at u*, over the intersection of the two ellipsoids
(misfit <= misfit_admissible^2, roughness <= the budget) are found exactly by their
two-multiplier Lagrange dual, in the basis that diagonalises both quadratics at once (one
generalised eigendecomposition per wing; each bound is then an O(N) minimisation over two
multipliers).  Each bound takes the wider of the linear model's value and the exact
compliance at the model's extremiser (the compliance is convex in u), then is clipped to the
cap and the floor.

What this model leaves out, and so what it may miss: the tube and the bounds of the
reachable set (q, m > 0; kappa in [floor, cap]; the chord slack) are dropped, which can only
widen the model's bounds; the nonlinearity of the equilibrium map beyond second order in
the misfit can move the true extremes either way, by an amount that grows with the
width (at 0.1 decade it is a few per cent of the width).
:func:`~wingopt.inverse.envelope.stiffness_envelope` therefore re-solves by IPOPT every
stretch whose linearised bounds sit near the identified threshold or the cap.

Where the tube binds: on outlines whose model misfit is not noise (the shared *Drosophila*
photographs: RMS misfit 2e-3 L to 3.5e-3 L, contour noise about 1.2e-4 L) the extremes
are set by the tube and the roughness budget, not by the misfit.  At IPOPT's extremes of the
inner stretches the roughness budget is spent exactly, 14 to 29 of the 119 nodes lie within
2 % (in squared distance) of the tube's edge, spread along the whole margin, and the misfit
uses 6 % to 70 % of its allowed excess.  The model without the tube lets its extremisers
leave the tube by tens to thousands of times its squared half-width there, and its bounds
are far wider than IPOPT's.  So where they leave it by more than :data:`TUBE_EXCESS` (the
tube excess of :meth:`LinearEnvelope.bounds`) the tube is added in the same linear map,
``|d_k + G_k du|^2 <= hw_k^2`` at every interior node (d_k the fit's offset from the
reference curve, G_k the node's rows of Z), and each bound is the maximum of the linear
objective over the two ellipsoids and the tube: a convex QCQP
(:meth:`LinearEnvelope.tube_bounds`, :class:`~wingopt.inverse.qcqp.TubeQCQP`).  Its bounds
on the stretches narrower than half a decade lie within 0.02 decade of IPOPT's on the shared
images (mostly outside them); on wider stretches the map's nonlinearity matters more (a
bound a fifth of a decade inside IPOPT's was seen at 0.9 decade), which is why those are
re-solved.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np
from scipy.linalg import eigh
from scipy.optimize import minimize
from scipy.sparse import csc_matrix
from scipy.sparse.linalg import splu

from wingopt.inverse.fit_problem import shape_nlp
from wingopt.inverse.qcqp import TubeQCQP

__all__ = ["LinearEnvelope", "needs_ipopt", "NEAR_THRESHOLD", "NEAR_CAP", "TUBE_EXCESS"]

#: The model's bounds are trusted when their extremisers leave the tube by at most this fraction
#: of its squared half-width (linear map): beyond it the tube, which the model drops, binds.
TUBE_EXCESS = 3.0
#: A stretch is re-solved by IPOPT when its linearised width (decades) lies in this range
#: around the identified threshold (the linear model can be off by this factor there).
NEAR_THRESHOLD = (0.5, 2.0)
#: ... or when a linearised bound lies within this factor of the cap or the floor (and the
#: width is below the threshold range's top).
NEAR_CAP = 3.0


@functools.lru_cache(maxsize=8)
def _sensitivities(N: int):
    """CasADi functions of the fit's NLP at a point: (Jacobian of g, gradient of the misfit) and the
    Hessian of misfit + mu' g (built once per N)."""
    v = shape_nlp(N, ca.SX)
    w, g, mis = v["w"], v["g"], v["misfit"]
    P = ca.vertcat(v["data"], v["c0"], v["p"])
    mu = ca.SX.sym("mu", g.numel())
    first = ca.Function("env_first", [w, P], [ca.jacobian(g, w), ca.gradient(mis, w), mis])
    H, _ = ca.hessian(mis + ca.dot(mu, g), w)
    second = ca.Function("env_second", [w, P, mu], [H])
    return first, second


def _as_csc(dm) -> csc_matrix:
    return csc_matrix(dm.sparse()) if hasattr(dm, "sparse") else csc_matrix(np.asarray(dm))


class LinearEnvelope:
    """The second-order model of an :class:`~wingopt.inverse.envelope.AdmissibleSet` in u = log kappa.

    Parameters
    ----------
    adm : AdmissibleSet

    Examples
    --------
    On a noise-free synthetic margin the tube is narrow and binds: the model's bounds on the
    middle stretch contain the estimate and IPOPT's extremes, and the tube excess says they
    need IPOPT:

    >>> import numpy as np, wingopt
    >>> from wingopt.inverse.fit import fit_shape
    >>> from wingopt.inverse.envelope import AdmissibleSet, window_weights
    >>> from wingopt.inverse.envelope_linear import LinearEnvelope
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> fit = fit_shape(np.c_[shape.x, shape.y], segments=40)
    >>> adm = AdmissibleSet(fit)
    >>> W = window_weights(40, [0.5], 0.2)[0]
    >>> lin = LinearEnvelope(adm)
    >>> lo, hi, excess = lin.bounds(W)
    >>> K = 1 / (W @ (1 / fit.kappa))
    >>> bool(lo < K < hi)
    True
    >>> k_lo, _ = adm.extremise(-W / (W @ (1 / fit.kappa)))          # IPOPT's lower and upper
    >>> k_hi, _ = adm.extremise(W / (W @ (1 / fit.kappa)))
    >>> bool(lo <= 1 / (W @ (1 / k_lo)) and 1 / (W @ (1 / k_hi)) <= hi)
    True
    >>> from wingopt.inverse.envelope_linear import needs_ipopt
    >>> needs_ipopt([lo], [hi], adm.kappa_min, adm.kappa_max, [excess]).tolist()
    [True]
    """

    def __init__(self, adm):
        fit, st, N = adm.fit, adm.fit.problem, adm.N
        self.N, self.adm = N, adm
        w = np.asarray(st.w, float)
        ne = st.normal
        P = np.r_[ne[0], ne[1], ne[2], ne[3], ne[4], fit.pressure]
        first, second = _sensitivities(N)
        J, gm, mis = first(w, P)
        J, gm, mis = _as_csc(J), np.asarray(gm).ravel(), float(mis)
        n = w.size
        iu = np.arange(5 * N, n)
        fixed = np.array([N, 2 * N + 1, 3 * N + 1])  # x_0, y_0, y_N
        other = np.setdiff1d(np.arange(n), np.r_[fixed, iu])
        lu = splu(csc_matrix(J[:, other]))
        Zo = -lu.solve(J[:, iu].toarray())
        mu = -lu.solve(gm[other], trans="T")
        Z = np.zeros((n, iu.size))
        Z[other] = Zo
        Z[iu] = np.eye(iu.size)
        H = _as_csc(second(w, P, mu))
        Hr = Z.T @ (H @ Z)
        Hr = 0.5 * (Hr + Hr.T)
        ev, V = np.linalg.eigh(Hr)
        A1 = (V * np.maximum(ev, 0.0)) @ V.T / 2.0  # misfit: du' A1 du + 2 a1' du <= b1
        a1 = (Z.T @ gm) / 2.0
        b1 = adm.ms_adm - mis
        u = w[iu]
        D = np.diff(np.eye(iu.size), 2, axis=0)
        A2 = N**3 * D.T @ D  # roughness, exact: du' A2 du + 2 a2' du <= b2
        a2 = A2 @ u
        b2 = adm.roughness - float(u @ A2 @ u)
        B = A1 + A2
        B += 1e-12 * np.trace(B) / B.shape[0] * np.eye(B.shape[0])
        om, Vg = eigh(A1, B)
        self.omega = np.clip(om, 0.0, 1.0)
        self.V = Vg
        self.a = (Vg.T @ a1, Vg.T @ a2)
        self.b = (max(b1, 0.0), max(b2, 0.0))
        self.u = u
        self.lu_min, self.lu_max = np.log(adm.kappa_min), np.log(adm.kappa_max)
        self.misfit = mis
        self._A = (A1, A2)
        self._a = (a1, a2)
        # the tube, node by node: |d_k + G_k du|^2 <= hw_k^2 (G_k: the rows of Z of node k)
        k = np.arange(1, N)
        self._G = np.stack([Z[N + k], Z[2 * N + 1 + k]], axis=1)  # (N-1, 2, d)
        ref = st.reference[1:-1]
        d = np.c_[w[N + k], w[2 * N + 1 + k]] - ref
        hw = np.hypot(*(fit.xy[1:-1] - ref).T) + adm.tube
        self._tube_a = np.einsum("kc,kcd->kd", d, self._G)  # (N-1, d)
        self._tube_b = hw**2 - np.sum(d**2, axis=1)
        self._hw2 = hw**2
        self._tube_d = d
        self._qcqp = None

    def _extreme(self, c):
        """du maximising c' du over the model set (the exact dual, in the joint eigenbasis)."""
        ct = self.V.T @ c
        a1, a2 = self.a
        b1, b2 = self.b
        om = self.omega
        if b1 <= 0.0 or b2 <= 0.0:
            return np.zeros_like(c)

        def dual(t):
            l1, l2 = np.exp(t)
            s = l1 * om + l2 * (1.0 - om)
            r = ct - 2 * l1 * a1 - 2 * l2 * a2
            val = np.sum(r**2 / (4 * s)) + l1 * b1 + l2 * b2
            d1 = np.sum(-r * a1 / s - r**2 * om / (4 * s**2)) + b1
            d2 = np.sum(-r * a2 / s - r**2 * (1.0 - om) / (4 * s**2)) + b2
            return val, np.array([d1 * l1, d2 * l2])

        scale = np.linalg.norm(ct)
        t0 = np.log([scale / np.sqrt(b1) + 1e-300, scale / np.sqrt(b2) + 1e-300])
        res = minimize(dual, t0, jac=True, method="L-BFGS-B", options={"maxiter": 200})
        l1, l2 = np.exp(res.x)
        s = l1 * om + l2 * (1.0 - om)
        z = (ct - 2 * l1 * a1 - 2 * l2 * a2) / (2 * s)
        return self.V @ z

    def _tube_excess(self, du):
        """Each node's tube constraint minus its bound (> 0: outside), in the linear model."""
        Gd = np.einsum("kcd,d->kc", self._G, du)
        return np.sum(Gd**2, axis=1) + 2 * self._tube_a @ du - self._tube_b

    def bounds(self, weights) -> tuple[float, float, float]:
        """(lower, upper, tube excess) of the stretch's harmonic mean ``1 / (weights @ (1 / kappa))``.

        The bounds are the model's (module docstring); the tube excess is the largest
        ``(|r_k - ref_k|^2 - hw_k^2) / hw_k^2`` over the nodes at the two extremisers in the
        linear map (the model drops the tube; > ``TUBE_EXCESS``: the tube would have bounded them).
        """
        W = np.asarray(weights, float)
        e = W * np.exp(-self.u)
        C0 = float(e.sum())
        out, excess = [], -np.inf
        for sign in (1.0, -1.0):  # max compliance (lower K), min compliance (upper K)
            du = self._extreme(sign * -e)
            excess = max(excess, float(np.max(self._tube_excess(du) / self._hw2)))
            lin = C0 - float(e @ du)  # the linear model's compliance
            uu = np.clip(self.u + du, self.lu_min, self.lu_max)
            exact = float(W @ np.exp(-uu))
            C = max(lin, exact) if sign > 0 else min(lin, exact)
            out.append(C)
        c_max, c_min = out
        lower = 1.0 / c_max
        upper = 1.0 / c_min if c_min > 0 else np.inf
        kmin, kmax = np.exp(self.lu_min), np.exp(self.lu_max)
        return float(np.clip(lower, kmin, kmax)), float(np.clip(upper, kmin, kmax)), excess

    def tube_bounds(self, weights) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(lower, upper, converged) of each row's harmonic mean over the model set with the tube.

        The model set of :meth:`bounds` intersected with the tube in the linear map,
        ``|d_k + G_k du|^2 <= hw_k^2`` node by node: a convex QCQP per bound
        (:class:`~wingopt.inverse.qcqp.TubeQCQP`, all bounds of all rows at once).  Each bound
        takes the wider of the linear model's value and the exact compliance at the
        extremiser, as in :meth:`bounds`.  ``converged`` is False for a row whose two solves
        did not both converge (its bounds are then not to be used).
        """
        W = np.atleast_2d(np.asarray(weights, float))
        kmin, kmax = np.exp(self.lu_min), np.exp(self.lu_max)
        if self.b[0] <= 0.0 or self.b[1] <= 0.0:  # the fit spends the whole budget: no room
            K = 1.0 / (W @ np.exp(-self.u))
            return np.clip(K, kmin, kmax), np.clip(K, kmin, kmax), np.ones(W.shape[0], bool)
        if self._qcqp is None:
            Q = np.stack([self._A[0] / self.b[0], self._A[1] / self.b[1]])
            q = np.stack([self._a[0] / self.b[0], self._a[1] / self.b[1]])
            self._qcqp = TubeQCQP(Q, q, self._G, self._tube_d, self._hw2)
        E = W * np.exp(-self.u)  # (rows, d): the compliance's gradient is -E
        # the first r rows maximise -E du (the lower K), the others E du (the upper K)
        X, ok, _ = self._qcqp.solve(np.concatenate([-E, E]))
        r = W.shape[0]
        C0 = E.sum(axis=1)
        lin = C0[None, :] - np.einsum("rd,srd->sr", E, np.stack([X[:r], X[r:]]))
        uu = np.clip(self.u + X, self.lu_min, self.lu_max)
        exact = np.einsum("rd,srd->sr", W, np.exp(-uu).reshape(2, r, -1))
        c_max = np.maximum(lin[0], exact[0])
        c_min = np.minimum(lin[1], exact[1])
        lower = 1.0 / c_max
        with np.errstate(divide="ignore"):
            upper = np.where(c_min > 0, 1.0 / c_min, np.inf)
        return np.clip(lower, kmin, kmax), np.clip(upper, kmin, kmax), ok[:r] & ok[r:]


def needs_ipopt(lower, upper, kappa_min, kappa_max, excess=None, hinge=None) -> np.ndarray:
    """Stretches whose linearised bounds cannot stand: near the identified threshold, near the cap
    or the floor, or with extremisers that leave the tube (``excess`` > :data:`TUBE_EXCESS`).

    On the ``hinge`` stretches (bool mask; centres outside [0.1, 0.9], where the envelope makes
    no claim: the moment vanishes there) only the tube is tested: the model's bounds are wider
    there than IPOPT's.

    Examples
    --------
    >>> from wingopt.inverse.envelope_linear import needs_ipopt
    >>> needs_ipopt([1.0, 1.0, 1.0, 0.5], [1.2, 10.0, 1000.0, 40.0], 1e-3, 100.0).tolist()
    [False, True, False, True]
    >>> needs_ipopt([1.0], [1.2], 1e-3, 100.0, excess=[50.0]).tolist()
    [True]
    >>> needs_ipopt([1.0], [10.0], 1e-3, 100.0, hinge=[True]).tolist()
    [False]
    """
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    tube = np.zeros(lower.shape, bool) if excess is None else np.asarray(excess) > TUBE_EXCESS
    width = np.log10(upper / lower)
    lo, hi = NEAR_THRESHOLD
    near_threshold = (width > lo) & (width < hi)
    near_cap = (width < hi) & (
        (upper > 0.9 * kappa_max / NEAR_CAP) | (lower < 1.1 * kappa_min * NEAR_CAP)
    )
    hinge = np.zeros(lower.shape, bool) if hinge is None else np.asarray(hinge, bool)
    return ((near_threshold | near_cap) & ~hinge) | tube
