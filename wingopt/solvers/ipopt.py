"""Solver layer: build the NLP once per model, solve it many times.

A built :class:`MarginNLP` holds the CasADi ``nlpsol`` (IPOPT) for one
:class:`~wingopt.model.ModelSpec`; the stiffness samples, F, p, d and clamp
angles are NLP *parameters*, so sweeps pay only the solve.  Built solvers are
cached by spec (:func:`get_nlp`).

The stability of a solution is the inertia of the Hessian of the Lagrangian
restricted to the tangent space of the constraints (:func:`reduced_inertia`).
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import replace

import casadi as ca
import numpy as np

from wingopt.caches import cached
from wingopt.discretisation.energy import model_terms
from wingopt.discretisation.kinematics import Kinematics, ModelSpec, Parameters

from ..results.status import SolverStatus
from .options import SolverOptions
from .raw import RawSolution
from .stability import classify_kkt, symmetric_sparse, upper_csc

__all__ = [
    "MarginNLP",
    "BundleNLP",
    "get_nlp",
    "get_bundle",
    "clear_nlp_cache",
    "nlp_cache_info",
    "IPOPT_LOCK",
    "ipopt_status",
    "ipopt_accepted",
]

log = logging.getLogger(__name__)

#: IPOPT (with MUMPS) is not reentrant: concurrent solves from two threads crash the process, and a
#: solver's ``stats()`` belong to its last call.  Every IPOPT call and its stats hold this lock.
IPOPT_LOCK = threading.RLock()


def ipopt_status(stats: dict) -> SolverStatus:
    """The :class:`~wingopt.results.status.SolverStatus` of an IPOPT solver's ``stats()``.

    Examples
    --------
    >>> from wingopt.solvers.ipopt import ipopt_status
    >>> ipopt_status({"return_status": "Restoration_Failed"}).name, ipopt_status({}).name
    ('RESTORATION_FAILED', 'UNKNOWN')
    """
    return SolverStatus.parse(str(stats.get("return_status", "unknown")))


def ipopt_accepted(stats: dict) -> bool:
    """IPOPT's ``success``, or its acceptable level reached (what a fit may use).

    Examples
    --------
    >>> from wingopt.solvers.ipopt import ipopt_accepted
    >>> ipopt_accepted({"success": False, "return_status": "Solved_To_Acceptable_Level"})
    True
    >>> ipopt_accepted({"success": False, "return_status": "Maximum_Iterations_Exceeded"})
    False
    """
    return bool(stats.get("success", False)) or (
        ipopt_status(stats) is SolverStatus.SOLVED_TO_ACCEPTABLE_LEVEL
    )


class MarginNLP:
    """The IPOPT problem for one model spec, built once."""

    def __init__(self, spec: ModelSpec, options: SolverOptions = SolverOptions()):
        t0 = time.perf_counter()
        self.spec, self.options = spec, options
        kin, par = Kinematics(spec), Parameters(spec.segments, len(spec.veins))
        self.terms = model_terms(spec)
        f = sum(term.expression(kin, par) for term in self.terms)
        g = [kin.lifting, kin.y[spec.segments]]
        if spec.control == "displacement":
            g.append(kin.x[spec.segments] - par.chord)
        g = ca.vertcat(*g)
        self.n_lifting = kin.lifting.numel()
        self.n_w = kin.w.numel()
        self._kin, self._par, self._f, self._g = kin, par, f, g
        nlp = {"x": kin.w, "p": par.vector, "f": f, "g": g}
        self.solver = ca.nlpsol("margin", "ipopt", nlp, dict(options.ipopt(), expand=True))
        self.nodes = ca.Function("nodes", [kin.w], [kin.x, kin.y])
        self._hess = None
        self.build_time = time.perf_counter() - t0
        log.debug("built %s in %.3f s", spec, self.build_time)

    # ------------------------------------------------------------------ helpers
    def lift(self, theta: np.ndarray) -> np.ndarray:
        """Unknown vector w for segment angles ``theta`` (N,)."""
        theta = np.asarray(theta, dtype=float)
        if self.spec.formulation == "angles":
            return theta
        h = 1.0 / self.spec.segments
        return np.concatenate([theta, np.cumsum(h * np.cos(theta)), np.cumsum(h * np.sin(theta))])

    def solve(self, theta0: np.ndarray, params: np.ndarray) -> RawSolution:
        """Solve from initial segment angles ``theta0`` (N,) with packed ``params``."""
        spec = self.spec
        n_g = self.n_lifting + (2 if spec.control == "displacement" else 1)
        with IPOPT_LOCK:
            t0 = time.perf_counter()
            sol = self.solver(x0=self.lift(theta0), p=params, lbg=np.zeros(n_g), ubg=np.zeros(n_g))
            elapsed = time.perf_counter() - t0
            stats = self.solver.stats()
        w = np.asarray(sol["x"]).ravel()
        lam_g = np.asarray(sol["lam_g"]).ravel()
        x, y = (np.asarray(v).ravel() for v in self.nodes(w))
        iy = self.n_lifting
        reaction = float(lam_g[iy])
        force = (
            float(lam_g[iy + 1])
            if spec.control == "displacement"
            else float(params[spec.segments + 1])
        )
        text = str(stats.get("return_status", "unknown"))
        return RawSolution(
            theta=w[: spec.segments].copy(),
            x=x,
            y=y,
            force=force,
            reaction=reaction,
            objective=float(sol["f"]),
            status=SolverStatus.parse(text),
            success=bool(stats.get("success", False)),
            nit=int(stats.get("iter_count", -1)),
            wall_time=elapsed,
            multipliers=lam_g,
            parameters=np.asarray(params, float).copy(),
            spec=spec,
            solver_message=text,
        )

    # ------------------------------------------------------------------ stability
    def _hessian_functions(self):
        """(w, params, lam_g) -> (upper-triangular Hessian of the Lagrangian, constraint Jacobian).

        These are the functions IPOPT already uses (``nlp_hess_l`` with objective
        weight 1, ``nlp_jac_g``), so no second symbolic Hessian is built.
        """
        if self._hess is None:
            hess_l = self.solver.get_function("nlp_hess_l")
            jac_g = self.solver.get_function("nlp_jac_g")

            def evaluate(w, params, lam):
                return hess_l(w, params, 1.0, lam), jac_g(w, params)[1]

            self._hess = evaluate
        return self._hess

    def stability(self, raw: RawSolution) -> tuple[int, float]:
        """(number of unstable directions, smallest reduced eigenvalue / h or NaN)."""
        H_upper, J = self._hessian_functions()(
            self.lift(raw.theta), raw.parameters, raw.multipliers
        )
        return classify_kkt(
            self.spec, self.n_lifting, symmetric_sparse(H_upper), upper_csc(J), raw.theta
        )


class BundleNLP:
    """Several resolutions of one model in a single IPOPT problem (Richardson levels).

    The levels share no unknowns, so the NLP is block-separable: one build and
    one IPOPT call solve all of them, instead of one of each per level.
    """

    def __init__(self, specs: tuple, options: SolverOptions = SolverOptions()):
        t0 = time.perf_counter()
        self.specs, self.options = tuple(specs), options
        ws, ps, fs, gs, self._nodes, self._sizes = [], [], [], [], [], []
        for spec in self.specs:
            kin, par = Kinematics(spec), Parameters(spec.segments, len(spec.veins))
            fs.append(sum(term.expression(kin, par) for term in model_terms(spec)))
            g = [kin.lifting, kin.y[spec.segments]]
            if spec.control == "displacement":
                g.append(kin.x[spec.segments] - par.chord)
            g = ca.vertcat(*g)
            ws.append(kin.w)
            ps.append(par.vector)
            gs.append(g)
            self._nodes.append(ca.Function("nodes", [kin.w], [kin.x, kin.y]))
            self._sizes.append((kin.w.numel(), g.numel(), par.vector.numel(), kin.lifting.numel()))
        nlp = {"x": ca.vertcat(*ws), "p": ca.vertcat(*ps), "f": sum(fs), "g": ca.vertcat(*gs)}
        self.solver = ca.nlpsol("margin_levels", "ipopt", nlp, dict(options.ipopt(), expand=True))
        self.build_time = time.perf_counter() - t0

    def solve(self, thetas, params) -> list:
        """Solve every level from its start; ``thetas`` and ``params`` are lists, one per level."""
        lifts = []
        for spec, th in zip(self.specs, thetas):
            th = np.asarray(th, dtype=float)
            if spec.formulation == "lifted":
                h = 1.0 / spec.segments
                th = np.concatenate([th, np.cumsum(h * np.cos(th)), np.cumsum(h * np.sin(th))])
            lifts.append(th)
        n_g = sum(s[1] for s in self._sizes)
        with IPOPT_LOCK:
            t0 = time.perf_counter()
            sol = self.solver(
                x0=np.concatenate(lifts),
                p=np.concatenate(params),
                lbg=np.zeros(n_g),
                ubg=np.zeros(n_g),
            )
            elapsed = time.perf_counter() - t0
            stats = self.solver.stats()
        text = str(stats.get("return_status", "unknown"))
        w_all = np.asarray(sol["x"]).ravel()
        lam_all = np.asarray(sol["lam_g"]).ravel()
        out, ow, og = [], 0, 0
        for spec, nodes, (nw, ng, _, nl), prm in zip(self.specs, self._nodes, self._sizes, params):
            w, lam = w_all[ow : ow + nw], lam_all[og : og + ng]
            x, y = (np.asarray(v).ravel() for v in nodes(w))
            force = (
                float(lam[nl + 1])
                if spec.control == "displacement"
                else float(prm[spec.segments + 1])
            )
            out.append(
                RawSolution(
                    theta=w[: spec.segments].copy(),
                    x=x,
                    y=y,
                    force=force,
                    reaction=float(lam[nl]),
                    objective=float("nan"),
                    status=SolverStatus.parse(text),
                    success=bool(stats.get("success", False)),
                    nit=int(stats.get("iter_count", -1)),
                    wall_time=elapsed,
                    multipliers=lam,
                    parameters=np.asarray(prm, float).copy(),
                    spec=spec,
                    solver_message=text,
                )
            )
            ow, og = ow + nw, og + ng
        return out


@cached(maxsize=64)
def _cached(spec: ModelSpec, options: SolverOptions) -> MarginNLP:
    return MarginNLP(spec, options)


def get_nlp(spec: ModelSpec, options: SolverOptions = SolverOptions()) -> MarginNLP:
    """The built NLP for ``spec`` (cached: built at most once per spec and IPOPT settings)."""
    return _cached(spec, _ipopt_key(options))


def _ipopt_key(options: SolverOptions) -> SolverOptions:
    """The options with ``backend`` normalised: it does not change the IPOPT problem."""
    return options if options.backend == "auto" else replace(options, backend="auto")


def get_bundle(specs: tuple, options: SolverOptions = SolverOptions()) -> BundleNLP:
    """The built multi-level NLP for a tuple of specs (cached like :func:`get_nlp`)."""
    return _cached_bundle(specs, _ipopt_key(options))


@cached(maxsize=32)
def _cached_bundle(specs: tuple, options: SolverOptions) -> BundleNLP:
    return BundleNLP(specs, options)


def nlp_cache_info():
    """``functools`` statistics (hits, misses, currsize) of the cache of built single-level NLPs."""
    return _cached.cache_info()


def clear_nlp_cache() -> None:
    """Forget every built IPOPT problem (the next solve builds again)."""
    _cached.cache_clear()
    _cached_bundle.cache_clear()
