"""Newton's method on the analytic KKT system of the angle formulation (p = 0).

For the p = 0 model with the segment angles as the only unknowns
(:class:`~wingopt.model.ModelSpec` ``formulation="angles"``) the discretised
action of :mod:`wingopt.model`,

    f(theta) = sum_{j=1}^{N-1} kappa_j (theta_j - theta_{j-1})^2 / (2h)
               [+ kappa_0 (theta_0 - a)^2 / h]  [+ kappa_N (b - theta_{N-1})^2 / h]
               [+ F h sum_i cos theta_i]                          (load control)

with the constraints g_1 = h sum sin theta_i = 0 (y_N = 0) and, under
displacement control, g_2 = h sum cos theta_i - d = 0, has a tridiagonal
Hessian of the Lagrangian L = f + lam . g and a dense constraint Jacobian of
one or two rows.  A Newton step on the KKT conditions is then one banded solve
with 1 + m right-hand sides and an m x m Schur complement: O(N) work and no
solver build, where an IPOPT call costs a CasADi ``nlpsol`` build per
resolution and about a millisecond of start-up per call.

This module is a *local* method: it polishes a start that is already close to
an equilibrium (a previous sweep step, a coarser level, an exact root of the
discrete shooting).  It solves the same discrete equations as the IPOPT
problem -- the tests check agreement to round-off -- and the caller falls
back to IPOPT whenever it reports failure.  Stability comes from the same
reduced-Hessian inertia (:func:`wingopt.solver.tridiagonal_inertia`), here
with the analytic Hessian.

Several resolutions (the Richardson levels) share one factorisation: their
Hessians are stacked into one block-tridiagonal matrix.
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np
from scipy.linalg.lapack import dgtsv as _gtsv

from wingopt.caches import cached
from wingopt.discretisation.kinematics import ModelSpec
from wingopt.results.status import SolverStatus
from wingopt.solvers.raw import RawSolution
from wingopt.solvers.stability import row_inertia, tridiagonal_inertia

__all__ = [
    "supports",
    "solve_levels",
    "stability",
    "raw_from_angles",
    "lagrangian_derivatives",
    "PinnedLevels",
]

log = logging.getLogger(__name__)

#: The status of a converged level.
STATUS = SolverStatus.NEWTON_KKT_CONVERGED


def supports(spec: ModelSpec) -> bool:
    """True when the analytic KKT system applies (angle formulation, no pressure term, no veins)."""
    return spec.formulation == "angles" and not spec.pressure and not spec.veins


def _unpack(spec: ModelSpec, params: np.ndarray):
    n = spec.segments
    kappa = params[: n + 1]
    force, _, chord, a0, a1 = params[n + 1 : n + 6]
    return kappa, float(force), float(chord), float(a0), float(a1)


def _n_constraints(spec: ModelSpec) -> int:
    return 1 if spec.control == "load" else 2


def _single(spec: ModelSpec, params: np.ndarray, theta: np.ndarray, lam=None):
    """One level: (stack, theta, multipliers (1, 2), gradient, Hessian diagonal, J (m, N), g (m,))."""
    st = _Stack([spec], [np.asarray(params, float)])
    theta = np.asarray(theta, dtype=float)
    m = _n_constraints(spec)
    lam2 = (
        st.multipliers(theta)
        if lam is None
        else np.pad(np.asarray(lam, float), (0, 2 - m))[None, :]
    )
    grad, diag, jy, jx, g = st.evaluate(theta, lam2)
    J = np.vstack([jy] if m == 1 else [jy, jx])
    return st, lam2, grad, diag, J, g[0, :m]


def lagrangian_derivatives(
    spec: ModelSpec, params: np.ndarray, theta: np.ndarray, lam=None
) -> dict:
    """The analytic derivatives Newton uses, for one level at segment angles ``theta`` (N,).

    Parameters
    ----------
    spec : ModelSpec
        A model :func:`supports` accepts.
    params : ndarray, shape (N + 6,)
        Packed parameters.
    theta : ndarray, shape (N,)
    lam : array_like, shape (m,), optional
        Multipliers (m = 1 under load control, 2 under displacement control); default the
        least-squares ones at ``theta``.

    Returns
    -------
    dict
        ``multipliers`` (m,), ``gradient`` (N,) and ``hessian_diagonal`` (N,) of the Lagrangian,
        ``hessian_offdiagonal`` (N - 1,) (its constant bending part), ``constraint_jacobian`` (m, N)
        and ``constraints`` (m,).
    """
    st, lam2, grad, diag, J, g = _single(spec, params, theta, lam)
    return {
        "multipliers": lam2[0, : _n_constraints(spec)].copy(),
        "gradient": grad,
        "hessian_diagonal": diag,
        "hessian_offdiagonal": -st.kin,
        "constraint_jacobian": J,
        "constraints": g,
    }


def raw_from_angles(
    spec: ModelSpec,
    theta: np.ndarray,
    params: np.ndarray,
    lam=None,
    *,
    status: SolverStatus = STATUS,
    nit: int = 0,
    wall_time: float = 0.0,
    success: bool | None = None,
) -> RawSolution:
    """A :class:`~wingopt.solver.RawSolution` for given angles (nodes by cumulative sums)."""
    theta = np.asarray(theta, dtype=float)
    h = 1.0 / spec.segments
    x = np.concatenate([[0.0], np.cumsum(h * np.cos(theta))])
    y = np.concatenate([[0.0], np.cumsum(h * np.sin(theta))])
    if lam is None or success is None:
        _, lam2, grad, _, _, g = _single(spec, params, theta, lam)
        lam = lam2[0, : _n_constraints(spec)]
        if success is None:
            # round-off of the gradient grows like max(kappa) N eps: allow for it at large N
            floor = 1e-9 + 1e-12 * float(np.max(params[: spec.segments + 1])) * spec.segments
            success = bool(np.max(np.abs(g)) < 1e-10 and np.max(np.abs(grad)) < floor)
    lam = np.asarray(lam, dtype=float)
    force = float(lam[1]) if spec.control == "displacement" else float(params[spec.segments + 1])
    return RawSolution(
        theta=theta.copy(),
        x=x,
        y=y,
        force=force,
        reaction=float(lam[0]),
        objective=float("nan"),
        status=status,
        success=bool(success),
        nit=nit,
        wall_time=wall_time,
        multipliers=lam.copy(),
        parameters=np.asarray(params, float).copy(),
        spec=spec,
    )


class _Stack:
    """Several levels as one set of concatenated arrays, so each Newton iteration is O(1) numpy calls."""

    def __init__(self, specs, params):
        ns = np.array([sp.segments for sp in specs])
        self.offsets = np.concatenate([[0], np.cumsum(ns)])
        self.ntot = int(self.offsets[-1])
        self.level = np.repeat(np.arange(len(specs)), ns)
        self.h = np.repeat(1.0 / ns, ns)
        kin = np.zeros(max(self.ntot - 1, 0))
        self.const_diag = np.zeros(self.ntot)
        self.force = np.zeros(self.ntot)
        self.chord = np.zeros(len(specs))
        self.displacement = np.array([sp.control == "displacement" for sp in specs])
        self.any_displacement = bool(np.any(self.displacement))
        clamp_idx, clamp_k, clamp_a = [], [], []
        for k, (sp, pr) in enumerate(zip(specs, params)):
            n, a = sp.segments, self.offsets[k]
            kappa, force, chord, a0, a1 = _unpack(sp, np.asarray(pr, float))
            kin[a : a + n - 1] = kappa[1:n] * n
            if sp.control == "load":
                self.force[a : a + n] = force
            else:
                self.chord[k] = chord
            if sp.start == "clamped":
                clamp_idx.append(a), clamp_k.append(2 * kappa[0] * n), clamp_a.append(a0)
            if sp.end == "clamped":
                clamp_idx.append(a + n - 1), clamp_k.append(2 * kappa[n] * n), clamp_a.append(a1)
        self.kin = kin
        self.const_diag[1:] += kin
        self.const_diag[:-1] += kin
        self.clamp_idx = np.array(clamp_idx, dtype=int)
        self.clamp_k = np.array(clamp_k, dtype=float)
        self.clamp_a = np.array(clamp_a, dtype=float)
        np.add.at(self.const_diag, self.clamp_idx, self.clamp_k)
        self.starts = self.offsets[:-1]

    def sums(self, v):
        return np.add.reduceat(v, self.starts)

    def evaluate(self, theta, lam):
        """grad of the Lagrangian, Hessian diagonal, constraint rows jy, jx (None without a chord
        constraint) and constraint values (K, 2)."""
        hc, hs = self.h * np.cos(theta), self.h * np.sin(theta)
        ly = lam[:, 0][self.level]
        grad = ly * hc - self.force * hs
        t = self.kin * np.diff(theta)
        grad[1:] += t
        grad[:-1] -= t
        if self.clamp_idx.size:
            np.add.at(grad, self.clamp_idx, self.clamp_k * (theta[self.clamp_idx] - self.clamp_a))
        diag = self.const_diag - self.force * hc - ly * hs
        g = np.zeros((self.starts.size, 2))
        g[:, 0] = self.sums(hs)
        jx = None
        if self.any_displacement:
            mask = self.displacement[self.level]
            jx = np.where(mask, -hs, 0.0)
            lx = lam[:, 1][self.level]
            grad += lx * jx
            diag -= lx * np.where(mask, hc, 0.0)
            g[:, 1] = np.where(self.displacement, self.sums(hc) - self.chord, 0.0)
        return grad, diag, hc, jx, g

    def gram(self, a1, a2, b1, b2):
        """Per-level 2 x 2 matrices [[a1.b1, a1.b2], [a2.b1, a2.b2]] with identity for absent rows."""
        if a2 is None:
            a2 = b2 = np.zeros_like(a1)
        S = np.empty((self.starts.size, 2, 2))
        S[:, 0, 0] = self.sums(a1 * b1)
        S[:, 0, 1] = self.sums(a1 * b2)
        S[:, 1, 0] = self.sums(a2 * b1)
        S[:, 1, 1] = np.where(self.displacement, self.sums(a2 * b2), 1.0)
        return S

    def multipliers(self, theta):
        """Least-squares multipliers for ``theta`` (K, 2); column 1 is zero under load control."""
        grad, _, jy, jx, _ = self.evaluate(theta, np.zeros((self.starts.size, 2)))
        S = self.gram(jy, jx, jy, jx)
        r = np.column_stack(
            [self.sums(jy * grad), self.sums(jx * grad) if jx is not None else 0 * self.chord]
        )
        try:
            return -np.linalg.solve(S, r[..., None])[..., 0]
        except np.linalg.LinAlgError:  # e.g. a straight start: the chord row vanishes
            return np.zeros(
                (self.starts.size, 2)
            )  # the multipliers enter linearly; Newton finds them


def _limited_step(dtheta, dlam, max_step):
    """``(dtheta, dlam, size)`` with the step shortened to ``max_step`` (max norm), or None if not finite."""
    size = float(np.maximum.reduce(np.abs(dtheta))) if dtheta.size else 0.0
    if not math.isfinite(size):
        return None
    if size > max_step:
        scale = max_step / size
        return dtheta * scale, dlam * scale, max_step
    return dtheta, dlam, size


def _stop(it, size, previous, step_tolerance, residual):
    """None to go on, else ``(converged, status)`` after a step of ``size`` (the previous one ``previous``).

    Quadratic convergence: the next step would be ~ size^3 / previous^2, so stop once that
    is round-off.  A round-off sized step without seen quadratic contraction counts only if
    the residual (``residual()``, evaluated just then) is tiny.
    """
    if it > 1 and size < 1e-6 and size**3 <= 1e-16 * previous**2:
        return True, STATUS
    if size <= step_tolerance:
        ok = residual() < 1e-9
        return ok, (STATUS if ok else SolverStatus.NEWTON_RESIDUAL_TOO_LARGE)
    return None


def solve_levels(
    specs,
    thetas,
    params,
    *,
    max_iterations: int = 30,
    step_tolerance: float = 1e-13,
    max_step: float = 0.5,
):
    """Newton-polish several independent levels from their starts.

    Parameters
    ----------
    specs : sequence of ModelSpec
        Each must satisfy :func:`supports`.
    thetas : sequence of ndarray, shapes (N_k,)
        Starting segment angles, one per level.
    params : sequence of ndarray, shapes (N_k + 6,)
        Packed parameters (see :class:`wingopt.model.Parameters`).
    max_iterations : int
        Newton iterations before giving up.
    step_tolerance : float
        Converged once the largest angle update is below this (the next
        error is then of its square, i.e. at round-off).
    max_step : float
        Steps longer than this (radians, max norm) are shortened to it.

    Returns
    -------
    list of RawSolution
        One per level; all with ``success=False`` and the reason in ``status``
        when Newton did not converge (the caller then falls back to IPOPT).
    """
    specs = list(specs)
    for spec in specs:
        if not supports(spec):
            raise ValueError(
                f"specs: the analytic KKT system needs formulation='angles' without pressure, got {spec}"
            )
    t0 = time.perf_counter()
    st = _Stack(specs, params)
    theta = np.concatenate([np.asarray(t, float) for t in thetas])
    if theta.size != st.ntot or not np.all(np.isfinite(theta)):
        raise ValueError(
            "thetas: expected finite starting angles, one array of N_k angles per level"
        )
    # load control, pinned ends: lam = 0 exactly; otherwise least squares (they enter linearly)
    lam = (
        st.multipliers(theta)
        if st.any_displacement or st.clamp_idx.size
        else np.zeros((st.starts.size, 2))
    )
    off = -st.kin
    converged, status, it, residual, previous = (
        False,
        SolverStatus.NEWTON_MAXIMUM_ITERATIONS,
        0,
        np.inf,
        np.inf,
    )
    for it in range(1, max_iterations + 1):
        grad, diag, jy, jx, g = st.evaluate(theta, lam)
        residual = max(float(np.max(np.abs(grad))), float(np.max(np.abs(g))))
        # tridiagonal solve with partial pivoting (H may be indefinite on a stable wing)
        rhs = (
            np.column_stack([grad, jy, jx]) if st.any_displacement else np.column_stack([grad, jy])
        )
        _, _, _, sol, info = _gtsv(off, diag, off, rhs)
        if info != 0:
            status = SolverStatus.NEWTON_SINGULAR_HESSIAN
            break
        u, xy = sol[:, 0], sol[:, 1]
        if st.any_displacement:
            xx = sol[:, 2]
            S = st.gram(jy, jx, xy, xx)
            Ju = np.column_stack([st.sums(jy * u), st.sums(jx * u)])
            try:
                dlam = np.linalg.solve(S, (g - Ju)[..., None])[..., 0]
            except np.linalg.LinAlgError:
                status = SolverStatus.NEWTON_SINGULAR_KKT
                break
            de = dlam[st.level]
            dtheta = -u - xy * de[:, 0] - xx * de[:, 1]
        else:  # one constraint per level: the Schur complements are scalars
            dlam = np.zeros((st.starts.size, 2))
            dlam[:, 0] = (g[:, 0] - st.sums(jy * u)) / st.sums(jy * xy)
            dtheta = -u - xy * dlam[st.level, 0]
        step = _limited_step(dtheta, dlam, max_step)
        if step is None:
            status = SolverStatus.NEWTON_DIVERGED
            break
        dtheta, dlam, size = step
        theta = theta + dtheta
        lam = lam + dlam
        stop = _stop(it, size, previous, step_tolerance, lambda: residual)
        previous = size
        if stop is not None:
            converged, status = stop
            break
    elapsed = time.perf_counter() - t0
    out = []
    for k, (sp, pr) in enumerate(zip(specs, params)):
        a, b = st.offsets[k], st.offsets[k + 1]
        lam_k = lam[k, : _n_constraints(sp)]
        out.append(
            raw_from_angles(
                sp,
                theta[a:b],
                pr,
                lam_k,
                status=status,
                nit=it,
                wall_time=elapsed,
                success=converged,
            )
        )
    log.debug(
        "Newton on %s levels: %s after %d iterations (%.2f ms)",
        [sp.segments for sp in specs],
        status,
        it,
        1e3 * elapsed,
    )
    return out


class _Layout:
    """The index arrays of stacked levels N_k that do not depend on the scene (read-only)."""

    def __init__(self, segments: tuple):
        offsets = [0]
        for m in segments:
            offsets.append(offsets[-1] + m)
        self.offsets = tuple(offsets)
        ns = np.array(segments)
        self.ns = ns
        # N_k as doubles, for the float arithmetic (the values numpy would cast the ints to)
        self.ns_float = np.array(segments, dtype=float)
        self.starts = np.array(offsets[:-1])
        self.starts_float = np.array(offsets[:-1], dtype=float)  # (exact: small integers)
        self.level = np.arange(ns.size).repeat(ns)
        self.h = (1.0 / self.ns_float).repeat(ns)
        # the node layout of the levels' positions (N_k + 1 nodes each, stacked): the first node
        # of each level (and the end)
        self.node0 = tuple(a + k for k, a in enumerate(offsets))
        # the node at the start of each segment (segment i of level k: node i + k), as ranges
        self.seg_node = np.concatenate(
            [np.arange(a, b - 1) for a, b in zip(self.node0[:-1], self.node0[1:])]
        )
        self.ends = np.array([v - 1 for v in self.node0[1:]])  # last node of each level
        self.nodes = np.array(self.node0[:-1])  # first node of each level
        for a in (
            ns,
            self.ns_float,
            self.starts,
            self.starts_float,
            self.level,
            self.h,
            self.seg_node,
            self.ends,
            self.nodes,
        ):
            a.setflags(write=False)


@cached(maxsize=16)
def _level_layout(segments: tuple) -> _Layout:
    """The :class:`_Layout` of the levels ``segments`` (cached: a sweep or a repeat solve reuses it)."""
    return _Layout(segments)


class PinnedLevels:
    """The levels of a pinned-pinned, load-control, p = 0 solve, stacked for Newton with no general set-up.

    The same KKT system, steps and stopping rule as :func:`solve_levels` on
    these levels (the angles agree to the last bit; the tests check it), for
    the one case the lean tolerance solve needs: one constraint per level
    (y_N = 0), no clamps, a scalar force.  The arrays shared by the Newton
    steps, the stability count of the finest level and the level values
    (offsets, segment lengths, joint stiffness times N) are built once.

    Parameters
    ----------
    segments : sequence of int
        N_k of each level.
    kappas : sequence of ndarray, shapes (N_k + 1,)
        Nondimensional joint stiffness of each level.
    force : float
        Nondimensional force.
    """

    def __init__(self, segments, kappas, force: float):
        self.segments = tuple(int(m) for m in segments)
        layout = _level_layout(self.segments)
        offsets = list(layout.offsets)
        self.offsets = offsets
        self.ntot = offsets[-1]
        self.layout = layout
        self.ns, self.starts, self.level, self.h = layout.ns, layout.starts, layout.level, layout.h
        self.ns_float, self.starts_float = layout.ns_float, layout.starts_float
        kin = np.zeros(max(self.ntot - 1, 0))
        for a, m, kappa in zip(offsets, self.segments, kappas):
            np.multiply(kappa[1:m], float(m), out=kin[a : a + m - 1])
        const = np.zeros(self.ntot)
        above, below = const[1:], const[:-1]
        above += kin
        below += kin
        self.kin, self.const_diag = kin, const
        self.off = -kin
        self.force = float(force)

    @property
    def local(self) -> np.ndarray:
        """The index j of every stacked unknown within its level (N_total,)."""
        return np.arange(self.ntot) - self.starts[self.level]

    def solve(
        self,
        theta,
        *,
        max_iterations: int = 30,
        step_tolerance: float = 1e-13,
        max_step: float = 0.5,
    ):
        """Newton from the stacked start ``theta`` (N_total,): (theta, lam (K,), iterations, status, converged)."""
        h, level, starts, kin, off, const, F = (
            self.h,
            self.level,
            self.starts,
            self.kin,
            self.off,
            self.const_diag,
            self.force,
        )
        theta = np.array(theta, dtype=float)
        # (a finite sum has only finite terms: the exact test only where the sum is not)
        if theta.size != self.ntot or (
            not math.isfinite(np.add.reduce(theta)) and not np.isfinite(theta).all()
        ):
            raise ValueError("theta: expected N_total finite starting angles")
        lam = np.zeros(starts.size)
        rhs = np.empty((self.ntot, 2), order="F")
        add_at = np.add.reduceat
        converged, status, it, previous = False, SolverStatus.NEWTON_MAXIMUM_ITERATIONS, 0, np.inf
        for it in range(1, max_iterations + 1):
            hc = h * np.cos(theta)
            hs = h * np.sin(theta)
            ly = lam[level]
            grad = ly * hc - F * hs
            t = kin * (theta[1:] - theta[:-1])
            # in place through the views (``grad[1:] += t`` would also copy the view onto itself)
            above, below = grad[1:], grad[:-1]
            above += t
            below -= t
            diag = const - F * hc - ly * hs
            g = add_at(hs, starts)
            rhs[:, 0] = grad
            rhs[:, 1] = hc
            # (overwrite_dl, overwrite_d, overwrite_du, overwrite_b by position: less parsing)
            _, _, _, sol, info = _gtsv(off, diag, off, rhs, 0, 1, 0, 1)
            if info != 0:
                status = SolverStatus.NEWTON_SINGULAR_HESSIAN
                break
            u, xy = sol[:, 0], sol[:, 1]
            dlam = (g - add_at(hc * u, starts)) / add_at(hc * xy, starts)
            dtheta = -u - xy * dlam[level]
            step = _limited_step(dtheta, dlam, max_step)
            if step is None:
                status = SolverStatus.NEWTON_DIVERGED
                break
            dtheta, dlam, size = step
            theta = theta + dtheta
            lam = lam + dlam
            stop = _stop(
                it,
                size,
                previous,
                step_tolerance,
                lambda: max(float(np.abs(grad).max()), float(np.abs(g).max())),
            )
            previous = size
            if stop is not None:
                converged, status = stop
                break
        return theta, lam, it, status, converged

    def finest_inertia(self, theta, lam) -> int:
        """Unstable directions of the finest level at the stacked ``theta`` and multipliers ``lam``
        (as :func:`stability` counts them)."""
        a, n = self.offsets[-2], self.segments[-1]
        th = theta[a:]
        hc = self.h[a:] * np.cos(th)
        hs = self.h[a:] * np.sin(th)
        ly = float(lam[-1])
        diag = self.const_diag[a:] - self.force * hc - ly * hs
        return row_inertia(diag, self.off[a : a + n - 1], hc)


def stability(raw: RawSolution) -> tuple[int, float]:
    """Reduced-Hessian inertia of a solution of a supported model, from the analytic Hessian.

    Returns ``(number of unstable directions, NaN)`` like
    :meth:`wingopt.solver.MarginNLP.stability` does for the tridiagonal case.
    """
    spec = raw.spec
    if spec is None or not supports(spec):
        raise ValueError(
            "raw: stability needs a solution of the angle formulation without pressure"
        )
    st, _, _, diag, J, _ = _single(spec, raw.parameters, raw.theta, raw.multipliers)
    return tridiagonal_inertia(diag, -st.kin, J), float("nan")
