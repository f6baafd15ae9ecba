"""The tracer of bifurcation diagrams: pseudo-arclength continuation on the discrete KKT system.

:class:`ContinuationProblem` is the KKT system of the midpoint discretisation
(:mod:`wingopt.solvers.kkt`) along one parameter, with the state u = (w, lam,
mu); :class:`Tracer` follows its branches, locating folds and branch points and
switching branches.  :func:`wingopt.forward.diagram.diagram` seeds the tracer
and assembles the result; :mod:`wingopt.plotting.diagram` draws it.
"""

from __future__ import annotations

import logging
import math
from dataclasses import replace

import numpy as np
import scipy.sparse
import scipy.sparse.linalg

from wingopt.discretisation.midpoint import joint_stiffness, pack
from wingopt.forward.assemble import make_shape, model_spec
from wingopt.model.scene import NondimensionalScene, Scene, checked_scene
from wingopt.results.shape import Shape
from wingopt.results.status import SolverStatus
from wingopt.solvers.kkt import get_kkt
from wingopt.solvers.raw import RawSolution

__all__ = ["ContinuationProblem", "Tracer"]

log = logging.getLogger(__name__)


class ContinuationProblem:
    """The KKT system along the parameter: u = (w, lam, mu), P(mu) linear in mu."""

    def __init__(self, scene: Scene, parameter: str, lo: float, segments: int):
        checked_scene("scene", scene)
        self.scene, self.parameter, self.segments = scene, parameter, segments
        nd = scene.nondimensional()
        self.nd = nd
        self.L, self.F0 = scene.length, scene.force_unit
        first = self.nd_at(lo)
        pressure_term = parameter == "pressure" or nd.pressure != 0
        self.spec = model_spec(first, segments, pressure_term)
        self.kkt = get_kkt(self.spec)
        self.kappa_j = joint_stiffness(nd, segments)
        n = segments
        self.P0 = pack(first, self.kappa_j)
        self.dP = np.zeros_like(self.P0)
        if parameter == "force":
            self.P0[n + 1], self.dP[n + 1] = 0.0, 1.0 / self.F0
        elif parameter == "pressure":
            self.P0[n + 2], self.dP[n + 2] = 0.0, self.L / self.F0
        elif parameter == "chord":
            self.P0[n + 3], self.dP[n + 3] = 0.0, 1.0 / self.L
        else:
            self.P0[: n + 1], self.dP[: n + 1] = 0.0, self.kappa_j
        # reflection y -> -y maps equilibria to equilibria (then mirror images are not traced twice)
        self.symmetric = (
            parameter != "pressure"
            and nd.pressure == 0
            and not nd.veins
            and all(
                getattr(nd, e) == "pinned" or getattr(nd, e + "_angle") == 0
                for e in ("start", "end")
            )
        )
        self.n_z = self.kkt.n_z
        self.solves = 0

    # ---------------------------------------------------------------- parameter maps
    def params(self, mu: float) -> np.ndarray:
        return self.P0 + mu * self.dP

    def nd_at(self, mu: float) -> NondimensionalScene:
        if self.parameter == "force":
            return self.nd.replace(force=mu / self.F0)
        if self.parameter == "pressure":
            return self.nd.replace(pressure=mu * self.L / self.F0)
        if self.parameter == "chord":
            return self.nd.replace(chord=mu / self.L)
        return self.nd

    def scene_at(self, mu: float) -> Scene:
        sc = self.scene
        try:
            if self.parameter == "force":
                return sc.replace(force=mu)
            if self.parameter == "pressure":
                return sc.replace(pressure=mu)
            if self.parameter == "chord":
                return sc.replace(chord=mu)
            return sc.replace(stiffness=sc.stiffness.scaled(mu))
        except ValueError:
            return sc

    # ---------------------------------------------------------------- evaluation
    def evaluate(self, u):
        z, mu = u[:-1], float(u[-1])
        R, Jz, Jp = self.kkt.evaluate(z, self.params(mu))
        return R, Jz, np.asarray(Jp @ self.dP).ravel()

    def state(self, theta, mu) -> np.ndarray:
        """u from segment angles (least-squares multipliers), polished at fixed mu."""
        w = self.kkt.lift(theta)
        lam = self.kkt.multipliers(w, self.params(mu))
        return np.concatenate([w, lam, [mu]])

    def newton_fixed(self, u, max_iterations=30, deflate=None, max_step=0.5):
        """Newton at fixed mu (optionally deflated); returns (u, converged, iterations)."""
        u = u.copy()
        n = self.segments
        for it in range(1, max_iterations + 1):
            R, Jz, _ = self.evaluate(u)
            res = float(np.max(np.abs(R)))
            try:
                lu = scipy.sparse.linalg.splu(Jz.tocsc())
                d = -lu.solve(R)
            except RuntimeError:
                return u, False, it
            self.solves += 1
            if not np.all(np.isfinite(d)):
                return u, False, it
            if deflate:
                th = u[:n]
                g = np.zeros(n)
                for known in deflate:
                    diff = th - known
                    r2 = float(np.dot(diff, diff)) / n
                    if r2 == 0:
                        return u, False, it
                    # m = 1/r2 + 1 (shift 1, power 2): grad log m = (-2 diff / (n r2^2)) / m
                    g += (-2.0 * diff / (n * r2 * r2)) / (1.0 / r2 + 1.0)
                denom = 1.0 - float(np.dot(g, d[:n]))
                if abs(denom) > 1e-12:
                    d = d / denom
            size = float(np.max(np.abs(d[:n])))
            if size > max_step:
                d *= max_step / size
            u[:-1] += d
            if size < 1e-11 and res < 1e-7:
                return u, True, it
        R = self.kkt.residual(u[:-1], self.params(float(u[-1])))
        return u, bool(np.max(np.abs(R)) < 1e-9), max_iterations

    def state_of(self, shape: Shape, values=None) -> np.ndarray:
        """The continuation state u of a Shape this problem made."""
        raw = shape._internals.raw
        mu = float(self.value_of(raw.parameters))
        return np.concatenate([self.kkt.lift(raw.theta), raw.multipliers, [mu]])

    def value_of(self, params: np.ndarray) -> float:
        i = int(np.argmax(np.abs(self.dP)))
        return float((params[i] - self.P0[i]) / self.dP[i])

    def raw(self, u) -> RawSolution:
        n, kkt = self.segments, self.kkt
        w, lam, mu = u[: kkt.n_w], u[kkt.n_w : -1], float(u[-1])
        theta = w[:n]
        h = 1.0 / n
        x = np.concatenate([[0.0], np.cumsum(h * np.cos(theta))])
        y = np.concatenate([[0.0], np.cumsum(h * np.sin(theta))])
        P = self.params(mu)
        iy = kkt.n_lifting
        force = float(lam[iy + 1]) if self.spec.control == "displacement" else float(P[n + 1])
        return RawSolution(
            theta=theta.copy(),
            x=x,
            y=y,
            force=force,
            reaction=float(lam[iy]),
            objective=float("nan"),
            status=SolverStatus.ARCLENGTH_CONTINUATION,
            success=True,
            nit=0,
            wall_time=0.0,
            multipliers=lam.copy(),
            parameters=P,
            spec=self.spec,
        )

    def shape(self, u, neg: int) -> Shape:
        mu = float(u[-1])
        kappa_j = self.kappa_j * (mu if self.parameter == "stiffness_factor" else 1.0)
        sh = make_shape(self.raw(u), self.nd_at(mu), self.scene, kappa_j, stability=False)
        return replace(
            sh,
            stable=None if neg < 0 else neg == 0,
            unstable_directions=int(neg),
            _internals=replace(sh._internals, scene=self.scene_at(mu)),
            message=f"pseudo-arclength continuation: {sh.branch} equilibrium, "
            f"{neg} unstable direction(s)",
        )

    def inertia(self, u, Jz=None) -> int:
        z, mu = u[:-1], float(u[-1])
        return int(self.kkt.inertia(z, self.params(mu), Jz)[0])


# ============================================================================ the tracer
class Tracer:
    """Pseudo-arclength continuation of a :class:`ContinuationProblem` over [lo, hi].

    Traces branches from seeds (:meth:`seed`), locates folds (Illinois on the
    tangent's parameter component) and branch points (bisection on the
    inertia), and switches onto the emanating branches (:meth:`run_queue`).
    ``branches`` holds dicts (``us``, ``negs``, ``origin``, ``end``,
    ``success``, ``coords``); ``points`` holds (kind, branch, index).
    """

    def __init__(
        self,
        prob: ContinuationProblem,
        lo: float,
        hi: float,
        *,
        ds: float,
        ds_min: float,
        ds_max: float,
        max_steps: int,
        mirrors: bool,
    ):
        self.p = prob
        self.lo, self.hi = lo, hi
        self.span = max(hi - lo, 1e-12)
        n = prob.segments
        self.W = np.zeros(prob.n_z + 1)
        self.W[:n] = 1.0 / n
        self.W[-1] = 1.0 / self.span**2
        self.ds0, self.ds_min, self.ds_max, self.max_steps = ds, ds_min, ds_max, max_steps
        self.bar = None  # a tqdm bar counting continuation steps (diagram(progress=True))
        self.mirrors = mirrors
        self.branches = []  # dicts: us, negs, origin, end, success, specials [(index, kind, negs)]
        self.points = []  # (kind, branch, index)
        self.queue = []  # (u_bp, direction, origin)
        self.accepted = 0

    # ---------------------------------------------------------------- geometry
    def coords(self, u):
        n = self.p.segments
        return np.concatenate([u[:n] / math.sqrt(n), [u[-1] / self.span]])

    def mirror(self, u):
        c = self.coords(u)
        c[:-1] *= -1
        return c

    def wnorm(self, v):
        return math.sqrt(float(np.dot(self.W * v, v)))

    def _distance_to(self, c, k, skip_last: int = 0):
        P = self.branches[k]["coords"]
        if skip_last:
            P = P[:-skip_last] if len(P) > skip_last else P[:0]
        if len(P) == 0:
            return np.inf
        if len(P) == 1:
            return float(np.linalg.norm(P[0] - c))
        a, b = P[:-1], P[1:]
        ab = b - a
        L2 = np.einsum("ij,ij->i", ab, ab)
        t = np.clip(np.einsum("ij,ij->i", c - a, ab) / np.maximum(L2, 1e-300), 0, 1)
        d = np.linalg.norm(a + t[:, None] * ab - c, axis=1)
        # a chord of the traced curve misses it by about |ab|^2 * curvature / 8: allow 2 % of |ab|
        return float(np.min(d - 0.02 * np.sqrt(L2)))

    def on_branch(self, u, tol, exclude=None):
        """Index of a traced branch (or mirror image) passing within ``tol`` of u, else None."""
        cands = [self.coords(u)]
        if self.p.symmetric and not self.mirrors:
            cands.append(self.mirror(u))
        for k in range(len(self.branches)):
            if k == exclude:
                continue
            for c in cands:
                if self._distance_to(c, k) < tol:
                    return k
        return None

    # ---------------------------------------------------------------- linear algebra
    def _bordered(self, u, row):
        R, Jz, Rmu = self.p.evaluate(u)
        A = scipy.sparse.hstack([Jz, scipy.sparse.csc_matrix(Rmu[:, None])])
        B = scipy.sparse.vstack([A, scipy.sparse.csr_matrix(row[None, :])]).tocsc()
        return R, Jz, B

    def tangent(self, u, t_prev):
        _, Jz, B = self._bordered(u, self.W * t_prev)
        rhs = np.zeros(B.shape[0])
        rhs[-1] = 1.0
        x = scipy.sparse.linalg.splu(B).solve(rhs)
        self.p.solves += 1
        return x / self.wnorm(x), Jz

    def corrector(self, pred, t, max_iterations=8):
        """Newton on [R(u); W t . (u - pred)] = 0 from pred; (u, converged, iterations)."""
        u = pred.copy()
        c = self.W * t
        n = self.p.segments
        for it in range(1, max_iterations + 1):
            R, _, B = self._bordered(u, c)
            rhs = np.concatenate([R, [float(np.dot(c, u - pred))]])
            if it > 2 and float(np.max(np.abs(rhs))) < 1e-13:
                return (
                    u,
                    True,
                    it,
                )  # at round-off (steps near a branch point need not shrink further)
            try:
                d = -scipy.sparse.linalg.splu(B).solve(rhs)
            except RuntimeError:
                return u, False, it
            self.p.solves += 1
            if not np.all(np.isfinite(d)):
                return u, False, it
            u = u + d
            size = max(float(np.max(np.abs(d[:n]))), abs(float(d[-1])) / self.span)
            if size > 0.5:
                return u, False, it
            if size < 1e-11:
                res = float(
                    np.max(np.abs(self.p.kkt.residual(u[:-1], self.p.params(float(u[-1])))))
                )
                return u, res < 1e-7, it
        return u, False, max_iterations

    def initial_tangent(self, u, sign):
        e = np.zeros_like(u)
        e[-1] = 1.0
        _, _, B = self._bordered(u, e)
        rhs = np.zeros(B.shape[0])
        rhs[-1] = 1.0
        try:
            x = scipy.sparse.linalg.splu(B).solve(rhs)
        except RuntimeError:  # a fold exactly at the seed: any kernel direction
            x = self.null_vector(u, None)
        self.p.solves += 1
        return sign * x / self.wnorm(x)

    def null_vector(self, u, t):
        """Kernel direction of the bordered Jacobian [A; (W t)^T] (of A alone when t is None)."""
        row = self.W * t if t is not None else np.zeros_like(u)
        _, _, B = self._bordered(u, row)
        if t is None:
            B = B[:-1, :]
            M = (B.T @ B).tocsc() + scipy.sparse.identity(B.shape[1]) * 1e-13
        else:
            M = B
        lu = scipy.sparse.linalg.splu(M.tocsc())
        x = np.random.default_rng(7).standard_normal(M.shape[0])
        for _ in range(4):
            x = lu.solve(x / np.linalg.norm(x))
            self.p.solves += 1
        if t is not None:
            x -= np.dot(self.W * t, x) * t
        return x / self.wnorm(x)

    # ---------------------------------------------------------------- special points
    def _fold_locate(self, u, t, ds):
        """Illinois on the parameter component of the tangent over arclength in (0, ds)."""
        s0 = t[-1]
        a, fa = 0.0, 1.0
        b, fb = ds, None
        res = {}

        def f(s):
            v, ok, _ = self.corrector(u + s * t, t, max_iterations=30)
            if not ok:
                return None
            tv, Jz = self.tangent(v, t)
            res[s] = (v, tv, Jz)
            return tv[-1] / s0

        fb = f(b)
        if fb is None or fb > 0:
            return None
        fa = 1.0
        side = 0
        for _ in range(60):
            s = (a * fb - b * fa) / (fb - fa)
            if not (a < s < b):
                s = 0.5 * (a + b)
            fs = f(s)
            if fs is None:
                break
            if fs > 0:
                a, fa = s, fs
                if side == -1:
                    fb *= 0.5
                side = -1
            else:
                b, fb = s, fs
                if side == 1:
                    fa *= 0.5
                side = 1
            if abs(fs) < 1e-12 or b - a < 1e-13:
                break
        best = min(res, key=lambda k: abs(res[k][1][-1]))
        v, tv, Jz = res[best]
        return v, tv, Jz

    def _bp_locate(self, u, t, neg, ds, t1):
        """Bisection in arclength on the inertia count over (0, ds)."""
        a, b = 0.0, ds
        vb = None
        for _ in range(50):
            if b - a < 1e-10 * max(1.0, ds):
                break
            s = 0.5 * (a + b)
            v, ok, _ = self.corrector(u + s * t, t, max_iterations=30)
            if not ok:
                break
            if self.p.inertia(v) != neg:
                b, vb = s, v
            else:
                a = s
        if vb is None:
            vb, ok, _ = self.corrector(u + b * t, t)
            if not ok:
                return None
        # the bordered Jacobian is singular at the branch point itself: take the branch's tangent
        # from the two ends of the step instead
        tv = t + t1
        tv /= self.wnorm(tv)
        _, Jz, _ = self.p.evaluate(vb)
        return vb, tv, Jz

    # ---------------------------------------------------------------- tracing
    def _boundary_point(self, u, u1):
        mu0, mu1 = float(u[-1]), float(u1[-1])
        bound = self.hi if mu1 > self.hi else self.lo
        w = (bound - mu0) / (mu1 - mu0)
        guess = u + w * (u1 - u)
        guess[-1] = bound
        v, ok, _ = self.p.newton_fixed(guess, max_iterations=15)
        return v if ok else None

    def trace(self, u0, t0, origin, prefix=None):
        """Trace one branch from u0 along t0; returns its index."""
        k = len(self.branches)
        br = {
            "us": [],
            "negs": [],
            "origin": origin,
            "end": "step limit",
            "success": False,
            "coords": np.zeros((0, 0)),
        }
        self.branches.append(br)
        if prefix is not None:
            self._add(k, prefix, self.p.inertia(prefix))
        u, t = u0, t0
        neg = self.p.inertia(u)
        self._add(k, u, neg)
        ds = self.ds0
        steps = 0
        while steps < self.max_steps:
            steps += 1
            if self.bar is not None:
                self.bar.update(1)
            step = self._step(u, t, ds)
            if step is None:
                ds *= 0.5
                if ds < self.ds_min:
                    br["end"] = "corrector failed"
                    break
                continue
            u1, t1, Jz1, its = step
            neg1 = self.p.inertia(u1, Jz1)
            fold = t[-1] != 0 and np.sign(t1[-1]) != np.sign(t[-1])
            dneg = (neg1 - neg) if neg >= 0 and neg1 >= 0 else 0
            if (abs(dneg) > 1 or (fold and abs(dneg) != 1)) and ds > 4 * self.ds_min:
                ds *= 0.5  # isolate one event per step
                continue
            self._record_special(k, self._locate_special(u, t, t1, neg, ds, fold, dneg))
            end = self._advance(k, u, u1, neg1, ds, steps)
            if end is not None:
                br["end"], br["success"] = end
                break
            u, t, neg = u1, t1, neg1
            ds = self._adapted_step(ds, its)
        log.debug("branch %d (%s): %d points, %s", k, origin, len(br["us"]), br["end"])
        return k

    def _add(self, k, u, neg, kind=None):
        """Append state u (``neg`` unstable directions) to branch k, as a special point of ``kind`` if given."""
        br = self.branches[k]
        br["us"].append(u)
        br["negs"].append(neg)
        c = self.coords(u)[None, :]
        br["coords"] = c if br["coords"].size == 0 else np.vstack([br["coords"], c])
        if kind:
            self.points.append((kind, k, len(br["us"]) - 1))

    def _step(self, u, t, ds):
        """One predictor-corrector step of length ds: (u1, t1, Jz1, corrector iterations), or None if rejected."""
        u1, ok, its = self.corrector(u + ds * t, t)
        if not ok:
            return None
        t1, Jz1 = self.tangent(u1, t)
        ok = float(np.dot(self.W * t1, t)) > 0.9 or ds <= self.ds_min
        if not (ok and self.wnorm(u1 - u) < 2.5 * ds):
            return None
        return u1, t1, Jz1, its

    def _locate_special(self, u, t, t1, neg, ds, fold, dneg):
        """(kind, located point or None) of the event in the step u -> u + ds t, or None if there is none to locate."""
        if fold:
            return "fold", self._fold_locate(u, t, ds)
        if dneg and not (abs(t1[-1]) / self.span < 1e-3 and abs(t[-1]) > abs(t1[-1])):
            # (an inertia change next to a nearly vertical tangent is a fold the next step will find)
            return "bifurcation", self._bp_locate(u, t, neg, ds, t1)
        return None

    def _record_special(self, k, special):
        """Add a located special point inside the range to branch k (queueing the branch switch at a bifurcation)."""
        if special and special[1] is not None and self.lo <= special[1][0][-1] <= self.hi:
            kind, (v, tv, Jzv) = special
            self._add(k, v, self.p.inertia(v, Jzv), kind)
            if kind == "bifurcation":
                self._queue_switch(v, tv, k)

    def _advance(self, k, u, u1, neg1, ds, steps):
        """Accept u1 on branch k: None to go on, else (end, success) when it left the range, joined or closed."""
        mu1 = float(u1[-1])
        if mu1 > self.hi or mu1 < self.lo:
            v = self._boundary_point(u, u1)
            if v is not None:
                self._add(k, v, self.p.inertia(v))
            return "left the range", v is not None
        self._add(k, u1, neg1)
        self.accepted += 1
        joined = self.on_branch(u1, 1e-4, exclude=k)
        if joined is not None:
            return f"joined branch {joined}", True
        if steps > 4 and np.linalg.norm(self.coords(u1) - self.branches[k]["coords"][0]) < 0.5 * ds:
            return "closed loop", True
        return None

    def _adapted_step(self, ds, its):
        """The next arclength step after a corrector that took ``its`` iterations."""
        if its <= 2:
            return min(1.6 * ds, self.ds_max)
        if its >= 5:
            return max(0.6 * ds, self.ds_min)
        return ds

    def _queue_switch(self, v, tv, k):
        # the same branch point reached again (from an emanating branch)?
        for kind, kb, i in self.points[:-1]:
            if (
                kind == "bifurcation"
                and np.linalg.norm(self.coords(self.branches[kb]["us"][i]) - self.coords(v)) < 1e-5
            ):
                return
        try:
            d = self.null_vector(v, tv)
        except RuntimeError:
            log.warning("branch point at %g: no null vector, not switched", v[-1])
            return
        mu = float(v[-1])
        if d[0] < 0:  # the half that starts upwards (a wing above the chord) first
            d = -d
        for sign in (1.0, -1.0):
            self.queue.append(
                (v, sign * d, f"bifurcation at {self.p.parameter}={mu:.6g} on branch {k}")
            )

    def switch(self, v, d, origin):
        """Start the emanating branch at v in direction d (unless it is already traced)."""
        for sigma in (0.02, 0.01, 0.005, 0.0025):
            u1, ok, _ = self.corrector(v + sigma * d, d)
            if ok and self.wnorm(u1 - v) > 0.3 * sigma:
                break
        else:
            log.warning("branch switching at %s failed", origin)
            return None
        if self.on_branch(u1, 0.25 * sigma) is not None:
            return None
        if not (self.lo <= u1[-1] <= self.hi):
            return None
        t1, _ = self.tangent(u1, d)
        return self.trace(u1, t1, origin, prefix=v)

    def seed(self, u, sign, origin):
        t = self.initial_tangent(u, sign)
        if self.on_branch(u, 1e-6) is not None:
            # on a traced branch -- or at a branch point where another branch crosses it: one trial step decides
            trial, ok, _ = self.corrector(u + self.ds0 * t, t)
            if not ok or self.on_branch(trial, 0.1 * self.ds0) is not None:
                return None
        return self.trace(u, t, origin)

    def run_queue(self):
        while self.queue:
            v, d, origin = self.queue.pop(0)
            self.switch(v, d, origin)
