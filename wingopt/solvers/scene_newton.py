"""Newton's method on the first-integral form of the discrete equations, for any scene.

The KKT conditions of the midpoint-segment model of :mod:`wingopt.model` --
bending, clamped or pinned ends, the pinching work and the pressure term -p A,
constraints y_N = 0 and, under displacement control, x_N = d -- telescope
into the exact discrete first integral (see
:func:`wingopt.discretisation.midpoint.first_integral_residual`): with the
joint moments m_j = kappa_j (theta_j - theta_{j-1}) / h (j = 1..N-1), the
end moments m_0 = 2 kappa_0 (theta_0 - a) / h (clamped start, else 0) and
m_N = 2 kappa_N (b - theta_{N-1}) / h (clamped end, else 0),

    m_j = m_0 - F y_j + lam x_j + p G_j,   G_j = (|r_j - c|^2 - |c|^2) / 2,  c = r_N / 2,

for j = 1..N.  With y_N = 0, ``lam x_j + p G_j = mu x_j + (p/2)(x_j^2 + y_j^2)``
with mu = lam - p x_N / 2, so the pressure centre drops out.  Read from j = 1
upwards, the first integral is an explicit recursion (discrete shooting):
theta_j = theta_{j-1} + (m_0 - F y_j + mu x_j + (p/2)(x_j^2 + y_j^2)) / (kappa_j / h),
x_{j+1} = x_j + h cos theta_j, y_{j+1} = y_j + h sin theta_j, from three
constants per level q = (theta_0, mu, F) (m_0 follows from theta_0), closed by
three end conditions: y_N = 0, the end moment (m_N = 0 pinned, the clamp
moment clamped) and F given (load control) or x_N = d (displacement control).

This module solves that system -- the same discrete equations as the IPOPT
model, not an approximation of them -- by Newton's method on all its
unknowns at once (multiple shooting at every node): per block j the unknowns
are ``(theta_j, x_{j+1}, y_{j+1})``, and with the constants held fixed the
Jacobian is *lower triangular* with bandwidth 3 (the recursion is explicit).
One Newton step is therefore one LAPACK forward substitution (``dtbtrs``)
with four right-hand sides (the residual and the three constants' columns)
and a 3 x 3 Schur complement per level from the end conditions: O(N), for
several resolutions at once (the Richardson levels, or the chords of a
branch scan, stacked as one block-diagonal band).

Veins (:class:`~wingopt.solvers.vein_stack.VeinLevelStack`) add their moment to the first integral and their
junctions to the constants of each level (two more end-type conditions per vein),
so the band stays triangular; the Schur complement grows to (3 + 2V) x (3 + 2V).

It is a *local* method: it polishes a start close to an equilibrium (a
previous sweep step, a coarser level, a plain arc of a given chord).
Stability is the inertia of the reduced Hessian of the Lagrangian in the
angles (:func:`stability`; dense: the area term couples every pair of
segments), like :meth:`wingopt.solvers.ipopt.MarginNLP.stability`.  The sign
of the Newton Jacobian's determinant gives its parity for free
(:data:`STABLE_SIGN`): the transformations from the KKT matrix to this system
have a fixed sign, so sign(det) = STABLE_SIGN[control] * (-1)^(unstable
directions) (checked against the dense count in the tests).
"""

from __future__ import annotations

import logging
import time

import numpy as np

from wingopt.discretisation.kinematics import ModelSpec
from wingopt.results.status import SolverStatus
from wingopt.solvers.raw import RawSolution
from wingopt.solvers.scene_stability import (
    kkt_residual,
    lagrangian_hessian,
    stability,
    unstable_directions,
)
from wingopt.solvers.vein_stack import level_stack

__all__ = [
    "polish",
    "Polished",
    "STATUS",
    "STABLE_SIGN",
    "solve_levels",
    "stability",
    "unstable_directions",
    "lagrangian_hessian",
    "kkt_residual",
]

log = logging.getLogger(__name__)

#: The status of a converged level.
STATUS = SolverStatus.SCENE_NEWTON_CONVERGED


#: sign(det) of the Newton Jacobian at a stable equilibrium (an even number of unstable directions)
STABLE_SIGN = {"load": -1.0, "displacement": 1.0}


class _Result:
    """What :func:`_newton` found: the stack, the iterate (u, q) and per level ok, sign, status."""

    __slots__ = (
        "stack",
        "u",
        "q",
        "ok",
        "sign",
        "status",
        "nit",
        "elapsed",
        "done",
        "failed",
        "last_step",
    )

    def __init__(self, **kw):
        for k, v in kw.items():
            setattr(self, k, v)

    def theta(self, k: int) -> np.ndarray:
        """Segment angles of level k, shape (N_k,)."""
        o = self.stack.offsets
        return self.u[0::3][o[k] : o[k + 1]].copy()


COMPACT_LEVELS = 8  # stacks of at least this many levels drop their converged levels half way


def _newton(
    specs,
    thetas,
    params,
    lams=None,
    forces=None,
    max_iterations: int = 40,
    max_step: float = 0.5,
    accuracy: float = 1e-16,
    resume=None,
):
    """The Newton iteration of :func:`solve_levels` on arrays (no argument checks, no RawSolutions).

    ``resume = (u, q, u_start, q_start, previous, it0)`` continues an iteration (on a subset of
    levels: once half of a large stack has converged, the rest go on in a smaller stack).
    """
    t0 = time.perf_counter()
    st = level_stack(specs, params)
    if resume is None:
        u, q = st.initial(thetas, lams, forces)
        u_start, q_start = u.copy(), q.copy()
        previous, it0 = np.full(st.nl, np.inf), 0
    else:
        u, q, u_start, q_start, previous, it0 = resume
    nl = st.nl
    done = np.zeros(nl, dtype=bool)  # converged (or given up) levels: no more updates
    failed = np.zeros(nl, dtype=bool)
    status = [SolverStatus.NEWTON_MAXIMUM_ITERATIONS] * nl
    it, M, sub = it0, None, None
    last = np.full(nl, np.inf)
    for it in range(it0 + 1, max_iterations + 1):
        got = st.newton_step(u, q)
        if got is None:
            for k in np.nonzero(~done)[0]:
                status[k] = SolverStatus.NEWTON_SINGULAR_JACOBIAN
            failed |= ~done
            done[:] = True
            break
        du, dq, M = got
        size = np.maximum.reduceat(np.abs(du[0::3]), st.starts)
        bad = (
            ~(np.isfinite(size) & np.isfinite(dq).all(axis=1) & (np.abs(q).max(axis=1) < 1e12))
            & ~done
        )
        if (
            bad.any()
        ):  # a diverging level: frozen at its (finite) start, so it cannot spoil the rest
            for k in np.nonzero(bad)[0]:
                status[k] = SolverStatus.NEWTON_DIVERGED
            failed |= bad
            done |= bad
            mask = np.repeat(bad, st.s.ns3)
            u = np.where(mask, u_start, u)
            q = np.where(bad[:, None], q_start, q)
            du = np.where(mask, 0.0, du)
            dq = np.where(bad[:, None], 0.0, dq)
            size = np.where(bad, 0.0, size)
        scale = np.where(done, 0.0, np.minimum(1.0, max_step / np.maximum(size, 1e-300)))
        if scale.min() == 1.0:
            u = u + du
            q = q + dq
        else:
            u = u + du * np.repeat(scale, st.s.ns3)
            q = q + dq * scale[:, None]
        size = np.minimum(size, max_step)
        last = np.where(done, last, size)
        # quadratic convergence: the next step would be ~ size^3 / previous^2; stop when that is below accuracy
        newly = ~done & (
            ((it > 1) & (size < 1e-4) & (size**3 <= accuracy * previous**2)) | (size <= 1e-14)
        )
        previous = size
        done |= newly
        if done.all():
            break
        if nl >= COMPACT_LEVELS and 2 * int(done.sum()) >= nl and it < max_iterations:
            act = np.nonzero(~done)[0]
            sel = np.repeat(~done, st.s.ns3)
            sub = _newton(
                [specs[k] for k in act],
                None,
                [params[k] for k in act],
                max_iterations=max_iterations,
                max_step=max_step,
                accuracy=accuracy,
                resume=(u[sel], q[act], u_start[sel], q_start[act], previous[act], it),
            )
            u[sel], q[act] = sub.u, sub.q
            done[act], failed[act], last[act] = sub.done, sub.failed, sub.last_step
            for j, k in enumerate(act):
                status[k] = sub.status[j]
            it = sub.nit
            break
    r, end = st.residuals(u, q)
    ok = st.converged(r, end, accuracy) & done & ~failed
    for k in range(nl):
        if ok[k]:
            status[k] = STATUS
        elif done[k] and not failed[k]:
            status[k] = SolverStatus.NEWTON_RESIDUAL_TOO_LARGE
    # the determinant's sign from the last Newton matrix (an iterate within ~1e-10 of the solution)
    sign = np.sign(np.linalg.det(M)) if M is not None else np.full(nl, np.nan)
    if sub is not None:
        sign[act] = sub.sign
    elapsed = time.perf_counter() - t0
    log.debug(
        "scene Newton on %s levels: %d converged after %d iterations (%.2f ms)",
        list(st.ns),
        int(ok.sum()),
        it,
        1e3 * elapsed,
    )
    return _Result(
        stack=st,
        u=u,
        q=q,
        ok=ok,
        sign=sign,
        status=status,
        nit=it,
        elapsed=elapsed,
        done=done,
        failed=failed,
        last_step=np.where(failed, np.inf, last),
    )


class Polished:
    """The equilibria Newton found near the starts of a stack of levels (:func:`polish`).

    Each level converges or fails on its own.  The per-level arrays are read-only views of
    the iteration's result; ``raws`` builds the :class:`~wingopt.solvers.RawSolution`
    of every level on first use.

    Attributes
    ----------
    success : bool
        Every level converged to its equations at round-off (or at the ``accuracy`` asked).
    status : SolverStatus
        ``SCENE_NEWTON_CONVERGED`` when every level converged, else the first failing level's status.
    message : str
        What happened, in words.
    nit : int
        Newton iterations (the same for every level of the stack).
    level_success : ndarray of bool, shape (levels,)
    level_status : tuple of SolverStatus
        Per level: ``SCENE_NEWTON_CONVERGED``, ``NEWTON_MAXIMUM_ITERATIONS``,
        ``NEWTON_SINGULAR_JACOBIAN``, ``NEWTON_DIVERGED`` or ``NEWTON_RESIDUAL_TOO_LARGE``.
    signs : ndarray, shape (levels,)
        sign(det) of the Newton Jacobian at the last iterate:
        ``STABLE_SIGN[control] * (-1)^(unstable directions)`` at an equilibrium.
    last_step : ndarray, shape (levels,)
        Length (radians, max norm) of each level's last Newton step (inf for a failed level).
    forces : ndarray, shape (levels,)
        The end force F of each level (given under load control, solved for under displacement control).

    Examples
    --------
    A uniform margin pinched under load control (F = 1, L = 1).  Newton is a root
    finder: from a deep arc it finds the stable wing, from a shallow one the straight
    rod, an equilibrium with one unstable direction:

    >>> import numpy as np
    >>> from wingopt.discretisation import ModelSpec, Parameters
    >>> from wingopt.solvers import polish
    >>> n = 40
    >>> spec = ModelSpec(segments=n)
    >>> params = Parameters.pack(np.full(n + 1, 0.05), 1.0, 0.0, None, None, None)
    >>> arc = np.cos(np.pi * (np.arange(n) + 0.5) / n)
    >>> wing = polish([spec], [2.0 * arc], [params])
    >>> wing.success, wing.status.name, bool(wing.stable_parity[0]), wing.unstable_directions(0)
    (True, 'SCENE_NEWTON_CONVERGED', True, 0)
    >>> round(float(wing.raws[0].x[-1]), 4), bool(abs(wing.raws[0].y[-1]) < 1e-12)
    (0.0592, True)
    >>> rod = polish([spec], [1.0 * arc], [params])
    >>> rod.success, bool(rod.stable_parity[0]), rod.unstable_directions(0), round(float(rod.raws[0].x[-1]), 6)
    (True, False, 1, 1.0)
    """

    __slots__ = ("_res", "_specs", "_params", "_raws")

    def __init__(self, result: _Result, specs, params):
        self._res, self._specs, self._params, self._raws = result, specs, params, None

    @property
    def success(self) -> bool:
        return bool(self._res.ok.all())

    @property
    def level_success(self) -> np.ndarray:
        return _readonly(self._res.ok)

    @property
    def level_status(self) -> tuple:
        return tuple(self._res.status)

    @property
    def status(self) -> SolverStatus:
        return next((s for s in self._res.status if s is not STATUS), STATUS)

    @property
    def message(self) -> str:
        res = self._res
        done = int(res.ok.sum())
        text = f"{done} of {res.ok.size} level(s) converged after {res.nit} Newton iteration(s)"
        return text if self.success else f"{text}; {self.status}"

    @property
    def nit(self) -> int:
        return int(self._res.nit)

    @property
    def signs(self) -> np.ndarray:
        return _readonly(self._res.sign)

    @property
    def stable_parity(self) -> np.ndarray:
        """Per level: the Jacobian's sign is that of a stable solution (an even number of unstable directions)."""
        return np.array(
            [sg == STABLE_SIGN[sp.control] for sp, sg in zip(self._specs, self._res.sign)]
        )

    @property
    def last_step(self) -> np.ndarray:
        return _readonly(self._res.last_step)

    @property
    def forces(self) -> np.ndarray:
        return _readonly(self._res.q[:, 2])

    def theta(self, k: int) -> np.ndarray:
        """Segment angles of level ``k``, shape (N_k,) (a copy)."""
        return self._res.theta(k)

    @property
    def raws(self) -> tuple:
        """One :class:`~wingopt.solvers.RawSolution` per level, ``multipliers`` = (lam,) or (lam, F)."""
        if self._raws is None:
            self._raws = tuple(_raw_solutions(self._res, self._specs, self._params))
        return self._raws

    def unstable_directions(self, k: int = 0) -> int:
        """Unstable directions of level ``k`` (:func:`~wingopt.solvers.scene_stability.unstable_directions`)."""
        return unstable_directions(self.raws[k])

    def __repr__(self) -> str:
        return (
            f"Polished({self.status}, levels={[sp.segments for sp in self._specs]}, nit={self.nit})"
        )


def _readonly(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.flags.writeable = False
    return v


def _check_levels(specs, thetas, params, accuracy):
    if len(specs) == 0 or len(thetas) != len(specs) or len(params) != len(specs):
        raise ValueError("specs, thetas and params: one of each per level, at least one level")
    for sp, th, pr in zip(specs, thetas, params):
        if not isinstance(sp, ModelSpec):
            raise TypeError(f"specs: expected ModelSpec, got {type(sp).__name__}")
        if np.shape(th) != (sp.segments,) or not np.all(np.isfinite(th)):
            raise ValueError(f"thetas: expected {sp.segments} finite angles for N = {sp.segments}")
        size = sp.segments + 6 + 4 * len(sp.veins)
        if np.shape(pr) != (size,):
            raise ValueError(
                f"params: expected shape ({size},) for N = {sp.segments}"
                + (f" with {len(sp.veins)} vein(s)" if sp.veins else "")
            )
    if not (1e-16 <= accuracy <= 1e-6):
        raise ValueError(f"accuracy must lie in [1e-16, 1e-6], got {accuracy}")


def polish(
    specs,
    thetas,
    params,
    *,
    lams=None,
    forces=None,
    max_iterations: int = 40,
    max_step: float = 0.5,
    accuracy: float = 1e-16,
    check: bool = True,
) -> Polished:
    """The equilibria near these starts, polished by Newton: several independent levels of any scene at once.

    The solvers' one entry point for "the equilibrium near this start": Newton on the
    first-integral form of the discrete equations (the module docstring), a root finder,
    so it finds the equilibrium near the start whether or not it is stable
    (:attr:`Polished.stable_parity <wingopt.solvers.Polished.stable_parity>`,
    :meth:`Polished.unstable_directions <wingopt.solvers.Polished.unstable_directions>`).

    Parameters
    ----------
    specs : sequence of ModelSpec
        One per level (any ends, control, pressure and veins; the formulation is ignored:
        the equations are the same).  Every level of one call has the same number of veins.
    thetas : sequence of ndarray, shapes (N_k,)
        Starting segment angles, one per level.
    params : sequence of ndarray, shapes (N_k + 6 + 4 V,)
        Packed parameters (:meth:`wingopt.discretisation.Parameters.pack`).
    lams, forces : sequence of float, optional
        Starting reaction lam (and force under displacement control) per level;
        by least squares on the first integral when not given.
    max_iterations : int
        Newton iterations before giving up (a few, with ``Polished.last_step``, for a
        scan that only needs to know which starts are near an equilibrium).
    max_step : float
        Angle updates longer than this (radians, max norm) are shortened to it, per level.
    accuracy : float
        A level has converged once the next update is predicted (from the
        quadratic contraction of the last two) below this, in radians; the
        default, 1e-16, is round-off.  Callers that need the angles only to a
        looser accuracy (a tolerance solve aiming at 1e-4, say) save an
        iteration with a larger value.
    check : bool
        Validate the arguments (internal callers that built them pass False).

    Returns
    -------
    Polished
        Per level success, status, the Jacobian's sign, the last step, and the
        :class:`~wingopt.solvers.RawSolution` of each level.

    Examples
    --------
    Two resolutions of a clamped-pinned margin under pressure in one call (F = 1, L = 1):

    >>> import numpy as np
    >>> from wingopt.discretisation import ModelSpec, Parameters
    >>> specs, params, starts = [], [], []
    >>> for n in (20, 40):
    ...     specs.append(ModelSpec(segments=n, start="clamped", pressure=True))
    ...     params.append(Parameters.pack(np.full(n + 1, 0.05), 1.0, 0.5, None, 1.0, None))
    ...     starts.append(np.cos(np.pi * (np.arange(n) + 0.5) / n))
    >>> eq = polish(specs, starts, params)
    >>> eq.success, [st.name for st in eq.level_status], eq.stable_parity.tolist()
    (True, ['SCENE_NEWTON_CONVERGED', 'SCENE_NEWTON_CONVERGED'], [True, True])
    >>> [round(float(r.x[-1]), 3) for r in eq.raws]          # the chord, converging as 1/N^2
    [0.347, 0.357]
    """
    specs = list(specs)
    if check:
        _check_levels(specs, thetas, params, accuracy)
    return Polished(
        _newton(specs, thetas, params, lams, forces, max_iterations, max_step, accuracy),
        specs,
        params,
    )


def _raw_solutions(res: _Result, specs, params) -> list:
    """The :class:`~wingopt.solvers.RawSolution` of every level of a Newton result."""
    st, u, q = res.stack, res.u, res.q
    th, xs, ys = u[0::3], u[1::3], u[2::3]
    lam = q[:, 1] + 0.5 * st.pressure * xs[st.ends]
    out = []
    for k, (sp, pr) in enumerate(zip(specs, params)):
        a, b = st.offsets[k], st.offsets[k + 1]
        x = np.concatenate([[0.0], xs[a:b]])
        y = np.concatenate([[0.0], ys[a:b]])
        force = float(q[k, 2])
        mult = np.array([lam[k], force]) if sp.control == "displacement" else np.array([lam[k]])
        out.append(
            RawSolution(
                theta=th[a:b].copy(),
                x=x,
                y=y,
                force=force,
                reaction=float(lam[k]),
                objective=float("nan"),
                status=res.status[k],
                success=bool(res.ok[k]),
                nit=res.nit,
                wall_time=res.elapsed,
                multipliers=mult,
                parameters=np.asarray(pr, dtype=float),
                spec=sp,
            )
        )
    return out


def solve_levels(
    specs,
    thetas,
    params,
    *,
    lams=None,
    forces=None,
    max_iterations: int = 40,
    max_step: float = 0.5,
    accuracy: float = 1e-16,
    check: bool = True,
    with_signs: bool = False,
):
    """:func:`polish` returning the levels' :class:`~wingopt.solvers.RawSolution` as a list.

    Parameters as for :func:`polish`; with ``with_signs`` also the sign of the Newton
    Jacobian's determinant per level (``Polished.signs``).

    Returns
    -------
    list of RawSolution
        One per level.  Each level converges or fails on its own (``success``;
        ``status`` says why).
    signs : ndarray, shape (levels,)
        Only with ``with_signs``.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.discretisation import ModelSpec, Parameters
    >>> n = 30
    >>> params = Parameters.pack(np.full(n + 1, 0.05), 1.0, 0.0, None, None, None)
    >>> (raw,) = solve_levels([ModelSpec(segments=n)], [np.cos(np.pi * (np.arange(n) + 0.5) / n)], [params])
    >>> raw.success, raw.status.name, raw.solver_message
    (True, 'SCENE_NEWTON_CONVERGED', 'Scene_Newton_Converged')
    """
    got = polish(
        specs,
        thetas,
        params,
        lams=lams,
        forces=forces,
        max_iterations=max_iterations,
        max_step=max_step,
        accuracy=accuracy,
        check=check,
    )
    out = list(got.raws)
    return (out, got._res.sign) if with_signs else out
