"""Relaxation of the hybrid model to mechanical equilibrium.

Two solvers, both alternating with T1 checks and both stopping when the largest
vertex force ``max_v |F_v|`` (units K A0^(3/2)) falls below ``tol``:

- :func:`relax_dynamics`: overdamped dynamics ``eta dr/dt = -grad E`` with
  explicit Euler steps.  The time step is adaptive: it is bounded so that no
  vertex moves more than ``max_step_fraction * t1_length`` per step, and by a
  stability cap that halves when a step would raise the energy (the step is
  then rejected) and grows slowly after accepted steps.
- :func:`relax_ipopt`: quasi-static minimisation with CasADi/IPOPT and the
  exact sparse Hessian, rebuilt after each round of T1 transitions.

Constraints: vertices flagged ``tissue.proximal`` keep y = 0 and slide freely
in x (their y-force is the reaction of the line and is excluded from the
force norm).  The hinges are proximal vertices; no bending term acts on them,
so the margin is pinned there.  T1s act only on interior edges away from the
boundary (see :func:`wingopt.vertex.tissue.find_short_edges`); the cell count
is fixed (no T2, no division, no removal).
"""

from __future__ import annotations

import logging
import time
import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from tqdm.std import tqdm

from ..results.status import RelaxStop, Status, succeeded
from ..solvers.ipopt import IPOPT_LOCK, ipopt_status
from ..solvers.options import SolverOptions
from .energy import Energy, VertexParameters
from .mesh import Tissue
from .topology import find_short_edges, t1_eligible_edges, t1_transition

__all__ = ["RelaxResult", "free_mask", "max_force", "relax_dynamics", "relax_ipopt", "apply_t1s"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RelaxResult:
    """Outcome of a relaxation (inspectable whether or not it converged).

    Attributes
    ----------
    tissue : Tissue
        Final tissue (positions and topology after T1s).
    stop : RelaxStop
        Why the relaxation stopped (:class:`~wingopt.results.status.RelaxStop`):
        ``CONVERGED``, ``MAX_STEPS``, ``MAX_ROUNDS``, ``TIME_LIMIT``, ``STALLED`` or
        ``SOLVER_FAILED``.
    message : str
        The same for a person, with numbers.
    max_force : float
        Final largest vertex force norm (constrained components removed).
    energy : float
        Final energy (units K A0^2).
    n_t1 : int
        Number of T1 transitions performed.
    nit : int
        Time steps (dynamics) or IPOPT iterations (summed over rounds).
    wall_time : float
        Seconds.
    history : dict of lists
        ``"energy"``, ``"max_force"`` and ``"time"`` (dynamics: model time;
        IPOPT: per round), plus ``"t1"`` (T1 count at each record); IPOPT also
        ``"ipopt_status"`` (each round's :class:`~wingopt.results.status.SolverStatus`).

    ``status`` and ``success`` are read from ``stop``:

    status : Status
        ``SUCCESS`` for ``RelaxStop.CONVERGED``, else ``NOT_CONVERGED`` (``stop`` says why).
    success : bool
        True if ``max_force < tol`` with no pending T1 (``succeeded(status)``).

    ``reason`` (the stop as a str) is deprecated: read ``stop``.

    Examples
    --------
    >>> from wingopt.vertex import build_tissue, relax_ipopt, semicircle_outline
    >>> tissue = build_tissue(semicircle_outline(), cells=30, lloyd_iterations=5)
    >>> result = relax_ipopt(tissue, progress=False)
    >>> result.success, result.status.name, result.stop.name
    (True, 'SUCCESS', 'CONVERGED')
    >>> bool(result.max_force < 1e-6), result.tissue.n_faces
    (True, 30)
    """

    tissue: Tissue
    stop: RelaxStop
    message: str
    max_force: float
    energy: float
    n_t1: int
    nit: int
    wall_time: float
    history: dict = field(default_factory=dict)

    def __post_init__(self):
        if not isinstance(self.stop, RelaxStop):
            raise TypeError(f"stop must be a RelaxStop, got {type(self.stop).__name__}")

    @property
    def status(self) -> Status:
        """``Status.SUCCESS`` when the relaxation converged, else ``Status.NOT_CONVERGED``."""
        return self.stop.status

    @property
    def success(self) -> bool:
        """True if ``max_force < tol`` with no pending T1 (from ``status``)."""
        return succeeded(self.status)

    @property
    def reason(self) -> str:
        """Deprecated: ``stop.value`` (``"converged"``, ``"max_steps"``, ...); read ``stop``."""
        warnings.warn(
            "RelaxResult.reason is deprecated; read RelaxResult.stop (a RelaxStop)",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.stop.value


def free_mask(tissue: Tissue) -> np.ndarray:
    """Boolean mask of free coordinates, shape (n_vertices, 2): y of proximal vertices is fixed.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.vertex import Tissue, free_mask
    >>> square = Tissue(positions=np.array([[0., 0.], [1., 0.], [1., 1.], [0., 1.]]),
    ...                 face_offsets=np.array([0, 4]), face_vertices=np.array([0, 1, 2, 3]),
    ...                 margin=np.array([0, 3, 2, 1]), proximal=np.array([True, True, False, False]))
    >>> free_mask(square).tolist()              # vertices 0 and 1 slide along y = 0
    [[True, False], [True, False], [True, True], [True, True]]
    """
    m = np.ones((tissue.n_vertices, 2), bool)
    m[tissue.proximal, 1] = False
    return m


def max_force(gradient: np.ndarray, mask: np.ndarray) -> float:
    """``max_v |F_v|`` over vertices with the constrained components removed.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.vertex import max_force
    >>> forces = np.array([[3.0, 4.0], [1.0, 0.0]])
    >>> max_force(forces, np.ones((2, 2), bool))
    5.0
    >>> max_force(forces, np.array([[True, False], [True, True]]))   # vertex 0's y is a reaction
    3.0
    """
    g = np.where(mask, gradient, 0.0)
    return float(np.sqrt(np.max(np.einsum("ij,ij->i", g, g))))


def apply_t1s(
    tissue: Tissue, t1_length: float, new_length: float, positions: np.ndarray | None = None
) -> tuple[Tissue, int]:
    """Perform T1s on every eligible edge shorter than ``t1_length``, shortest first.

    Returns the new tissue and the number of T1s.  Edges adjacent to one that
    was just flipped are re-examined after it.

    Examples
    --------
    >>> from wingopt.vertex import apply_t1s, build_tissue, find_short_edges, semicircle_outline
    >>> tissue = build_tissue(semicircle_outline(), cells=30, lloyd_iterations=5)
    >>> n_short = len(find_short_edges(tissue, 0.3))
    >>> after, count = apply_t1s(tissue, 0.3, 0.45)
    >>> bool(count >= n_short > 0), after.validate()["n_faces"]
    (True, 30)
    >>> apply_t1s(tissue, 0.0, 0.1)[1]           # nothing shorter than 0
    0
    """
    t = tissue if positions is None else tissue.with_positions(positions)
    count = 0
    done = set()
    while True:
        cand = find_short_edges(t, t1_length)
        cand = [e for e in cand if (int(e[0]), int(e[1])) not in done]
        if not cand:
            return t, count
        a, b = int(cand[0][0]), int(cand[0][1])
        t = t1_transition(t, (a, b), new_length)
        done.add((min(a, b), max(a, b)))
        count += 1


def _check_common(tissue, params, kappa, tol, t1_length):
    if not isinstance(tissue, Tissue):
        raise TypeError(f"tissue must be a Tissue, got {type(tissue).__name__}")
    if params is None:
        params = VertexParameters()
    if not isinstance(params, VertexParameters):
        raise TypeError(f"params must be VertexParameters, got {type(params).__name__}")
    if kappa is None:
        kappa = np.zeros(tissue.margin.size)
    kappa = np.asarray(kappa, dtype=float)
    if kappa.shape != (tissue.margin.size,):
        raise ValueError(
            f"kappa must have shape ({tissue.margin.size},), got {kappa.shape}; "
            "build it with wingopt.vertex.margin_stiffness"
        )
    if not (np.isfinite(tol) and tol > 0):
        raise ValueError(f"tol must be finite and > 0, got {tol}")
    if not (np.isfinite(t1_length) and t1_length >= 0):
        raise ValueError(f"t1_length must be finite and >= 0, got {t1_length}")
    return params, kappa


def relax_dynamics(
    tissue: Tissue,
    params: VertexParameters | None = None,
    kappa=None,
    *,
    friction: float = 1.0,
    tol: float = 1e-4,
    t1_length: float = 0.05,
    t1_new_length: float | None = None,
    max_step_fraction: float = 0.1,
    dt_max: float = 1.0,
    max_steps: int = 200_000,
    time_limit: float | None = None,
    record_every: int = 10,
    progress: bool = True,
) -> RelaxResult:
    """Overdamped dynamics ``friction * dr/dt = -grad E`` to mechanical equilibrium.

    Parameters
    ----------
    tissue : Tissue
    params : VertexParameters, optional
    kappa : ndarray, shape (n_margin,), optional
        Margin stiffness per margin vertex (:func:`margin_stiffness`); default 0.
    friction : float
        eta (units K A0 times time).
    tol : float
        Stop when the largest vertex force is below this.
    t1_length : float
        T1 when an eligible edge is shorter than this (sqrt(A0)); 0 disables T1s.
    t1_new_length : float, optional
        Length of the edge created by a T1 (default ``1.5 * t1_length``).
    max_step_fraction : float
        No vertex moves more than ``max_step_fraction * t1_length`` per step
        (``max_step_fraction * 0.05`` if T1s are disabled).
    dt_max : float
        Initial stability cap on the time step (adapted automatically).
    max_steps : int
    time_limit : float, optional
        Wall-clock limit in seconds.
    record_every : int
        Record energy and force every this many steps.
    progress : bool
        Show a tqdm progress bar.

    Returns
    -------
    RelaxResult

    Examples
    --------
    A small tissue relaxed by the dynamics reaches the same energy as :func:`relax_ipopt`,
    an independent route to the same equilibrium:

    >>> from wingopt.vertex import build_tissue, relax_dynamics, relax_ipopt, semicircle_outline
    >>> tissue = build_tissue(semicircle_outline(), cells=30, lloyd_iterations=5)
    >>> dyn = relax_dynamics(tissue, tol=1e-4, progress=False)
    >>> dyn.success, dyn.stop.name, bool(dyn.max_force < 1e-4)
    (True, 'CONVERGED', True)
    >>> bool(dyn.energy < dyn.history["energy"][0])          # energy went down
    True
    >>> quasi = relax_ipopt(tissue, progress=False)
    >>> bool(abs(dyn.energy - quasi.energy) < 1e-4 * quasi.energy)
    True
    """
    params, kappa = _check_common(tissue, params, kappa, tol, t1_length)
    if not (np.isfinite(friction) and friction > 0):
        raise ValueError(f"friction must be finite and > 0, got {friction}")
    if not (0 < max_step_fraction <= 1):
        raise ValueError(f"max_step_fraction must lie in (0, 1], got {max_step_fraction}")
    new_len = 1.5 * t1_length if t1_new_length is None else float(t1_new_length)
    step_len = max_step_fraction * (t1_length if t1_length > 0 else 0.05)
    t0 = time.perf_counter()
    mask = free_mask(tissue)
    energy = Energy(tissue, params, kappa)
    p = tissue.positions.copy()
    E, g = energy(p)
    g = np.where(mask, g, 0.0)
    fmax = max_force(g, mask)
    cap = float(dt_max)
    model_t = 0.0
    n_t1 = 0
    hist = {"energy": [E], "max_force": [fmax], "time": [0.0], "t1": [0]}
    stop, message = RelaxStop.MAX_STEPS, f"reached max_steps = {max_steps}"
    bar = tqdm(total=max_steps, disable=not progress, desc="vertex dynamics", leave=False)
    step = 0
    accepted = 0
    while step < max_steps:
        if fmax < tol:
            stop, message = RelaxStop.CONVERGED, f"max|F| = {fmax:.3g} < tol = {tol:g}"
            break
        if time_limit is not None and time.perf_counter() - t0 > time_limit:
            stop, message = RelaxStop.TIME_LIMIT, f"wall-clock limit {time_limit:g} s reached"
            break
        dt = min(cap, step_len * friction / fmax)
        q = p - (dt / friction) * g
        Eq, gq = energy(q)
        step += 1
        if Eq > E + 1e-12 * abs(E):
            cap = 0.5 * dt
            continue
        p, E, g = q, Eq, np.where(mask, gq, 0.0)
        fmax = max_force(g, mask)
        model_t += dt
        accepted += 1
        if accepted % 20 == 0:
            cap *= 1.1
        if t1_length > 0 and accepted % 10 == 0:
            t_new, k = apply_t1s(tissue.with_positions(p), t1_length, new_len)
            if k:
                n_t1 += k
                tissue = t_new
                p = tissue.positions.copy()
                energy = Energy(tissue, params, kappa)
                E, g = energy(p)
                g = np.where(mask, g, 0.0)
                fmax = max_force(g, mask)
                log.debug("step %d: %d T1s", step, k)
        if accepted % record_every == 0:
            hist["energy"].append(E)
            hist["max_force"].append(fmax)
            hist["time"].append(model_t)
            hist["t1"].append(n_t1)
        if step % 200 == 0:
            bar.update(200)
            bar.set_postfix(maxF=f"{fmax:.2e}", E=f"{E:.6g}", T1=n_t1)
    bar.close()
    hist["energy"].append(E)
    hist["max_force"].append(fmax)
    hist["time"].append(model_t)
    hist["t1"].append(n_t1)
    tissue = tissue.with_positions(p)
    log.info("dynamics: %s after %d steps, max|F| = %.3g, %d T1s", stop.value, step, fmax, n_t1)
    return RelaxResult(
        tissue=tissue,
        stop=stop,
        message=message,
        max_force=fmax,
        energy=float(E),
        n_t1=n_t1,
        nit=step,
        wall_time=time.perf_counter() - t0,
        history=hist,
    )


def _make_t1_callback(positions, mask, edges, t1_length):
    """IPOPT iteration callback that stops as soon as an eligible edge is shorter than t1_length."""
    free = mask.ravel()
    nx = int(free.sum())

    class _StopOnShortEdge(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.flat = positions.ravel().copy()
            self.triggered = False
            self.construct("stop_on_short_edge", {})

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "ret"

        def get_sparsity_in(self, i):
            name = ca.nlpsol_out(i)
            if name == "f":
                return ca.Sparsity.scalar()
            if name in ("x", "lam_x"):
                return ca.Sparsity.dense(nx)
            return ca.Sparsity(0, 0)

        def eval(self, arg):
            if edges.shape[0] == 0 or t1_length <= 0:
                return [0]
            self.flat[free] = np.asarray(arg[0]).ravel()
            p = self.flat.reshape(-1, 2)
            d = p[edges[:, 1]] - p[edges[:, 0]]
            if np.min(np.einsum("ij,ij->i", d, d)) < t1_length**2:
                self.triggered = True
                return [1]
            return [0]

    return _StopOnShortEdge()


def _ipopt_solve(
    energy: Energy,
    positions: np.ndarray,
    mask: np.ndarray,
    tol: float,
    max_iter: int,
    options: dict | None,
    callback=None,
):
    free = mask.ravel()
    x = ca.SX.sym("x", int(free.sum()))
    f = energy.casadi_energy(x, positions, mask)
    opts = SolverOptions(optimality_tolerance=tol, max_iterations=max_iter).ipopt(
        dual_inf_tol=tol, acceptable_iter=0, nlp_scaling_method="none", **(options or {})
    )
    if callback is not None:
        opts["iteration_callback"] = callback
    solver = ca.nlpsol("vertex", "ipopt", {"x": x, "f": f}, opts)
    with IPOPT_LOCK:  # IPOPT is not reentrant (see wingopt.solvers.ipopt)
        sol = solver(x0=positions.ravel()[free])
        st = solver.stats()
    p = positions.copy().ravel()
    p[free] = np.asarray(sol["x"]).ravel()
    return p.reshape(positions.shape), st


def relax_ipopt(
    tissue: Tissue,
    params: VertexParameters | None = None,
    kappa=None,
    *,
    tol: float = 1e-6,
    t1_length: float = 0.05,
    t1_new_length: float | None = None,
    max_rounds: int = 30,
    max_iter: int = 3000,
    ipopt_options: dict | None = None,
    stop_on_short_edge: bool = False,
    progress: bool = True,
) -> RelaxResult:
    """Quasi-static minimisation with IPOPT (exact sparse Hessian), alternating with T1s.

    Each round minimises the energy for the current topology, then performs
    the T1s of eligible edges shorter than ``t1_length``; it stops when a
    round needs no T1 and ``max|F| < tol``.

    Parameters
    ----------
    tissue : Tissue
    params : VertexParameters, optional
    kappa : ndarray, shape (n_margin,), optional
    tol : float
        Force tolerance (also IPOPT's ``tol``/``dual_inf_tol``, with scaling off).
    t1_length, t1_new_length : float
        As in :func:`relax_dynamics`.
    max_rounds : int
        Maximum number of minimise-then-T1 rounds.
    max_iter : int
        IPOPT iteration limit per round.
    ipopt_options : dict, optional
        Extra IPOPT options (e.g. ``{"print_level": 5}``).
    stop_on_short_edge : bool
        Interrupt IPOPT (iteration callback) as soon as an eligible edge is
        shorter than ``t1_length``.  Off by default: IPOPT iterates are not a
        physical path, and its early long steps then trigger spurious T1s.
        Without it, an edge that wants to vanish shrinks to about
        ``length_epsilon`` at the round's minimum and is flipped afterwards.
    progress : bool
        Show a tqdm bar over rounds.

    Returns
    -------
    RelaxResult

    Examples
    --------
    A stiffer margin costs bending energy at equilibrium, and both relax to ``max|F| < tol``:

    >>> import numpy as np
    >>> from wingopt.vertex import Energy, build_tissue, relax_ipopt, semicircle_outline
    >>> tissue = build_tissue(semicircle_outline(), cells=30, lloyd_iterations=5)
    >>> soft = relax_ipopt(tissue, progress=False)
    >>> stiff = relax_ipopt(tissue, kappa=np.full(tissue.margin.size, 5.0), progress=False)
    >>> soft.success, stiff.success, bool(stiff.max_force < 1e-6)
    (True, True, True)
    >>> bool(stiff.energy > soft.energy)
    True
    >>> bending = Energy(stiff.tissue, kappa=np.full(tissue.margin.size, 5.0)).margin_energy
    >>> bool(0 < bending(stiff.tissue.positions, gradient=False) < stiff.energy)
    True
    """
    params, kappa = _check_common(tissue, params, kappa, tol, t1_length)
    new_len = 1.5 * t1_length if t1_new_length is None else float(t1_new_length)
    t0 = time.perf_counter()
    mask = free_mask(tissue)
    # the energy is invariant under x-translation along the proximal line; fix the x of the
    # s = 0 hinge in the NLP to remove that zero mode (the net x-force vanishes identically,
    # so the minimiser is an equilibrium of the unpinned problem; max|F| still counts it)
    solve_mask = mask.copy()
    solve_mask[tissue.margin[0], 0] = False
    n_t1, iters = 0, 0
    hist = {"energy": [], "max_force": [], "time": [], "t1": [], "ipopt_status": []}
    stop, message = RelaxStop.MAX_ROUNDS, f"reached max_rounds = {max_rounds}"
    fmax, E = np.inf, np.nan
    bar = tqdm(range(max_rounds), disable=not progress, desc="IPOPT rounds", leave=False)
    for rnd in bar:
        energy = Energy(tissue, params, kappa)
        cb = None
        if t1_length > 0 and stop_on_short_edge:
            eligible = t1_eligible_edges(tissue)
            cb = _make_t1_callback(tissue.positions, solve_mask, eligible, t1_length)
        p, st = _ipopt_solve(
            energy, tissue.positions, solve_mask, 0.5 * tol, max_iter, ipopt_options, cb
        )
        iters += int(st.get("iter_count", 0))
        E, g = energy(p)
        fmax = max_force(g, mask)
        tissue = tissue.with_positions(p)
        k = 0
        if t1_length > 0:
            tissue, k = apply_t1s(tissue, t1_length, new_len)
            n_t1 += k
        hist["energy"].append(float(E))
        hist["max_force"].append(fmax)
        hist["time"].append(time.perf_counter() - t0)
        hist["t1"].append(n_t1)
        hist["ipopt_status"].append(ipopt_status(st))
        bar.set_postfix(maxF=f"{fmax:.2e}", T1=n_t1, ipopt=st.get("return_status", "?")[:18])
        log.info(
            "round %d: IPOPT %s (%d it), max|F| = %.3g, %d T1s",
            rnd,
            st.get("return_status"),
            st.get("iter_count", 0),
            fmax,
            k,
        )
        if k == 0 and fmax < tol:
            stop, message = (
                RelaxStop.CONVERGED,
                f"max|F| = {fmax:.3g} < tol = {tol:g} after {rnd + 1} rounds",
            )
            break
        if k == 0 and cb is not None and cb.triggered:
            log.warning("round %d stopped on a short edge but no T1 was possible", rnd)
        if (
            k == 0
            and len(hist["energy"]) > 1
            and hist["energy"][-2] - hist["energy"][-1] <= 1e-12 * abs(E)
        ):
            stop, message = RelaxStop.STALLED, f"no progress in round {rnd}: max|F| = {fmax:.3g}"
            break
        if k == 0 and not st.get("success", False):
            stop, message = (
                RelaxStop.SOLVER_FAILED,
                f"IPOPT: {st.get('return_status')}, max|F| = {fmax:.3g}",
            )
            break
    bar.close()
    if np.any(tissue.areas() <= 0):
        log.warning(
            "relaxed tissue has %d cells with non-positive area", int(np.sum(tissue.areas() <= 0))
        )
    if stop is not RelaxStop.CONVERGED or n_t1:
        energy = Energy(tissue, params, kappa)
        E, g = energy(tissue.positions)
        fmax = max_force(g, mask)
        if stop is RelaxStop.CONVERGED and fmax >= tol:
            stop = RelaxStop.MAX_ROUNDS
    return RelaxResult(
        tissue=tissue,
        stop=stop,
        message=message,
        max_force=fmax,
        energy=float(E),
        n_t1=n_t1,
        nit=iters,
        wall_time=time.perf_counter() - t0,
        history=hist,
    )
