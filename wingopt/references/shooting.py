"""High-accuracy shooting on the first-integral form: :func:`shoot` and :func:`shoot_all_pinned`.

:func:`shoot` is a dispatcher: it checks its arguments (or reads them off a
:class:`wingopt.Scene`), then either runs the one-dimensional pinned-pinned
scan (:func:`~wingopt.references._pinned.pinned_first_root`) or sets up the
unknowns, solves the root problem (directly or by continuation in the
pressure) and builds the result.  The ODE itself is in
:mod:`wingopt.references._first_integral`.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np
from scipy import optimize

from .._checks import real
from ..model.scene import NondimensionalScene, Scene
from ._common import (
    CONVERGED_TOL,
    Kappa,
    brackets,
    chord_value,
    count,
    end_name,
    finished,
    uniform_estimate_for_chord,
)
from ._first_integral import Case, Params, build_result, integrate_state
from ._pinned import PinnedRoots, pinned_first_root, rk4_pinned_y1
from .elliptic import EllipticSolution
from .solution import ReferenceSolution

__all__ = ["shoot", "shoot_all_pinned"]

logger = logging.getLogger(__name__)

_GUESS_KEYS = ("phi0", "moment", "force", "reaction", "chord")
_IVP_METHODS = ("DOP853", "Radau", "RK45", "LSODA")
#: shoot's scene arguments and their defaults (with a Scene given, they must stay at these).
_SCENE_DEFAULTS = {
    "force": 1.0,
    "pressure": 0.0,
    "chord": None,
    "start": "pinned",
    "end": "pinned",
    "start_angle": None,
    "end_angle": None,
}


# ============================================================================ problem set-up
@dataclass(frozen=True)
class _ShootProblem:
    """A checked shooting problem: stiffness, case, starting values and integrator settings."""

    K: Kappa
    case: Case
    guess: dict
    hint: float | None
    method: str
    rtol: float
    atol: float
    n_out: int

    @property
    def unknowns(self) -> list[str]:
        """The unknown shooting parameters, in root-vector order."""
        return self.case.unknowns

    def result(
        self, P: Params, *, converged_hint: bool, message: str, nfev: int
    ) -> ReferenceSolution:
        """The dense result for parameters ``P``."""
        return build_result(
            self.K,
            self.case,
            P,
            method=self.method,
            rtol=self.rtol,
            atol=self.atol,
            n_out=self.n_out,
            converged_hint=converged_hint,
            message=message,
            nfev=nfev,
        )


def _ivp_method(method) -> str:
    """A ``solve_ivp`` method name, or a ValueError naming ``method``."""
    if method not in _IVP_METHODS:
        raise ValueError(f"method must be one of {', '.join(_IVP_METHODS)}; got {method!r}")
    return method


def _end_angle(which: str, condition: str, angle) -> float | None:
    """The ``{which}_angle`` of a clamped end (required), None for a pinned one (must be None)."""
    name = f"{which}_angle"
    if condition == "clamped":
        if angle is None:
            raise ValueError(f"{name} is required when {which}='clamped'")
        return real(name, angle)
    if angle is not None:
        extra = (
            " (a pinned start has phi(0) free; pass guess={'phi0': ...} or phi0_hint to "
            "choose a root)"
            if which == "start"
            else ""
        )
        raise ValueError(f"{name} is only used with {which}='clamped'{extra}")
    return None


def _parse_guess(guess) -> dict:
    """Starting values as a dict with keys from ``_GUESS_KEYS``."""
    if guess is None:
        return {}
    if isinstance(guess, (ReferenceSolution, EllipticSolution)):
        return dict(guess.parameters)
    if not isinstance(guess, dict):
        raise TypeError(
            f"guess must be a dict of shooting parameters {_GUESS_KEYS} or a "
            f"ReferenceSolution, got {type(guess).__name__}"
        )
    unknown = set(guess) - set(_GUESS_KEYS)
    if unknown:
        raise ValueError(f"guess has unknown keys {sorted(unknown)}; allowed: {list(_GUESS_KEYS)}")
    return {k: real(f"guess[{k!r}]", v) for k, v in guess.items()}


def _scene_arguments(scene: Scene, given: dict) -> tuple:
    """``(stiffness, force, pressure, chord, start, end, start_angle, end_angle)`` of a scene.

    The scene is taken in its nondimensional form; any scene argument also given
    to :func:`shoot` (not at its default) is a conflict.
    """
    for name, default in _SCENE_DEFAULTS.items():
        value = given[name]
        if (value is not None) if default is None else (value != default):
            raise ValueError(
                f"{name}: the Scene sets the loads and ends, so shoot(scene, "
                f"{name}={value!r}) is a conflict; use scene.replace({name}=...)"
            )
    if scene.veins:
        raise ValueError(
            "scene: shoot has no vein forces; use wingopt.references.shoot_veins for a scene with veins"
        )
    nd = scene.nondimensional()
    return (
        nd.stiffness,
        nd.force,
        nd.pressure,
        nd.chord,
        nd.start,
        nd.end,
        nd.start_angle,
        nd.end_angle,
    )


def _prepare_problem(
    kappa,
    force,
    pressure,
    chord,
    start,
    end,
    start_angle,
    end_angle,
    guess,
    rtol,
    atol,
    phi0_hint,
    method,
    n_out,
) -> _ShootProblem:
    """Check every argument of :func:`shoot` and collect them."""
    K = Kappa(kappa)
    start = end_name("start", start)
    end = end_name("end", end)
    pressure = real("pressure", pressure)
    rtol = real("rtol", rtol, positive=True)
    atol = real("atol", atol, positive=True)
    n_out = count("n_out", n_out, 2)
    method = _ivp_method(method)
    if chord is not None:
        chord, force_given = chord_value(chord), None
    else:
        force_given = real("force", force)
    start_angle = _end_angle("start", start, start_angle)
    end_angle = _end_angle("end", end, end_angle)
    g = _parse_guess(guess)
    hint = g.get("phi0", None if phi0_hint is None else real("phi0_hint", phi0_hint))
    case = Case(start, end, start_angle, end_angle, force_given, chord, pressure)
    return _ShootProblem(K, case, g, hint, method, rtol, atol, n_out)


# ============================================================================ unknowns
def _default_unknowns(problem: _ShootProblem) -> dict:
    """Default starting values: the p = 0 pinned-pinned root, or a uniform elastica at the chord."""
    out = {"moment": 0.0, "reaction": 0.0}
    case = problem.case
    if case.force is not None:
        base = pinned_first_root(
            problem.K, case.force, problem.hint, problem.method, problem.rtol, problem.atol, 11
        )
        out.update(phi0=base.phi0, chord=base.chord)
        if not base.success:
            logger.warning("default guess: %s", base.message)
    else:
        a0, f0 = uniform_estimate_for_chord(case.chord, problem.K.effective)
        out.update(phi0=a0, force=f0)
    return out


def _starting_unknowns(problem: _ShootProblem) -> tuple[np.ndarray, bool]:
    """The start vector, shape ``(len(unknowns),)``, and whether the guess gave every entry."""
    g = problem.guess
    user_complete = all(u in g for u in problem.unknowns)
    defaults = {} if user_complete else _default_unknowns(problem)
    x0 = np.array([g.get(u, defaults.get(u)) for u in problem.unknowns], dtype=float)
    return x0, user_complete


class _Residuals:
    """End-condition residuals as functions of the unknowns, counting the integrations."""

    def __init__(self, problem: _ShootProblem):
        self.problem = problem
        self.nfev = 0

    def at(self, pressure: float) -> Callable[[np.ndarray], np.ndarray]:
        """The residual function ``v -> r``, both shape ``(len(unknowns),)``, at ``pressure``."""
        pb = self.problem
        unknowns = pb.unknowns
        case = replace(pb.case, pressure=pressure, free_chord="chord" in unknowns)

        def fun(v):
            self.nfev += 1
            P = case.params(dict(zip(unknowns, v)))
            try:
                z, _ = integrate_state(
                    pb.K, P, dense=False, method=pb.method, rtol=pb.rtol, atol=pb.atol
                )
            except RuntimeError:
                return np.full(len(unknowns), 1e3)
            return case.residuals(P, z)

        return fun


# ============================================================================ root problem
class _Root(NamedTuple):
    """A root-finder outcome: the unknowns, the max residual there, the method and its message."""

    x: np.ndarray
    error: float
    method: str
    message: str


def _converged(root: _Root | None) -> bool:
    """True when ``root`` exists and its residual is below the convergence tolerance."""
    return root is not None and root.error < CONVERGED_TOL


def _root_solve(fun, start_vec: np.ndarray) -> _Root | None:
    """``scipy.optimize.root`` with hybr, then lm from the better start; the best of them."""
    best = None
    for meth in ("hybr", "lm"):
        try:
            r = optimize.root(fun, start_vec, method=meth, options={"xtol": 1e-13})
        except (ValueError, RuntimeError) as exc:
            logger.debug("root %s failed: %s", meth, exc)
            continue
        err = float(np.max(np.abs(fun(r.x))))
        if best is None or err < best.error:
            best = _Root(r.x, err, meth, r.message)
        if err < 0.1 * CONVERGED_TOL:
            break
        start_vec = r.x if err < 1e-3 else start_vec
    return best


def _continuation(problem: _ShootProblem, residuals: _Residuals, vec0: np.ndarray) -> _Root | None:
    """Track the branch from p = 0 to the problem's pressure with adaptive secant steps."""
    pressure = problem.case.pressure
    base = _root_solve(residuals.at(0.0), vec0)
    if not _converged(base):
        return base
    p_cur, v_cur, p_prev, v_prev = 0.0, base.x, None, None
    dp = math.copysign(min(0.5, abs(pressure)), pressure)
    last = base
    while p_cur != pressure:
        p_next = pressure if abs(pressure - p_cur) <= abs(dp) * 1.000001 else p_cur + dp
        pred = (
            v_cur
            if v_prev is None
            else v_cur + (v_cur - v_prev) * ((p_next - p_cur) / (p_cur - p_prev))
        )
        step = _root_solve(residuals.at(p_next), pred)
        jump = np.inf if step is None else float(np.max(np.abs(step.x - pred)))
        if _converged(step) and jump < 0.05 + 0.1 * abs(p_next - p_cur):
            p_prev, v_prev, p_cur, v_cur, last = p_cur, v_cur, p_next, step.x, step
            dp *= 1.5
        else:
            dp *= 0.5
            if abs(dp) < 1e-4:
                logger.debug("pressure continuation stalled at p=%g", p_cur)
                return None
    return last


def _better(best: _Root | None, candidate: _Root | None) -> bool:
    """True when ``candidate`` exists and has a smaller residual than ``best``."""
    return candidate is not None and (best is None or candidate.error < best.error)


def _solve_root_problem(
    problem: _ShootProblem, residuals: _Residuals, x0: np.ndarray, user_complete: bool
) -> tuple[_Root | None, bool]:
    """Solve for the unknowns: ``(best root or None, whether p-continuation produced it)``.

    With p = 0 or a complete guess the direct solve comes first (continuation
    from the default guess if it fails and p != 0); otherwise continuation in p
    first, the direct solve from ``x0`` as the fallback.
    """
    pressure = problem.case.pressure
    if pressure == 0.0 or user_complete:
        best = _root_solve(residuals.at(pressure), x0)
        if pressure != 0.0 and not _converged(best):
            defaults = _default_unknowns(problem)
            x0d = np.array([defaults[u] for u in problem.unknowns], dtype=float)
            cand = _continuation(problem, residuals, x0d)
            if _better(best, cand):
                return cand, True
        return best, False
    best = _continuation(problem, residuals, x0)
    if not _converged(best):
        cand = _root_solve(residuals.at(pressure), x0)
        if _better(best, cand):
            return cand, False
    return best, True


def _root_result(
    problem: _ShootProblem, best: _Root | None, used_continuation: bool, x0: np.ndarray, nfev: int
) -> ReferenceSolution:
    """The result of the root problem (a failed one evaluated at the start vector)."""
    unknowns = problem.unknowns
    if best is None:
        msg = "root finding raised for every method"
        logger.warning(msg)
        return problem.result(
            problem.case.params(dict(zip(unknowns, x0))),
            converged_hint=False,
            message=msg,
            nfev=nfev,
        )
    how = f"{best.method}{', p-continuation' if used_continuation else ''}"
    msg = f"root ({how}) on {unknowns}: {best.message}"
    if best.error >= CONVERGED_TOL:
        logger.warning("shoot did not converge: %s (residual %.2e)", msg, best.error)
    return problem.result(
        problem.case.params(dict(zip(unknowns, best.x))),
        converged_hint=best.error < CONVERGED_TOL,
        message=msg,
        nfev=nfev,
    )


# ============================================================================ public
def shoot(
    kappa,
    force=1.0,
    pressure=0.0,
    chord=None,
    start="pinned",
    end="pinned",
    start_angle=None,
    end_angle=None,
    guess=None,
    rtol=1e-11,
    atol=1e-12,
    *,
    phi0_hint=None,
    method="DOP853",
    n_out=2001,
) -> ReferenceSolution:
    """High-accuracy shooting on the first-integral form.

    The state ``(phi, x, y)`` is integrated with ``scipy.integrate.solve_ivp``
    (restarted at the stiffness breakpoints) using
    ``phi' = (M0 - F y + lam x + (p/2)(x^2 + y^2 - d x)) / kappa`` (this is the first
    integral with ``c = (d/2, 0)``).  The unknown shooting parameters are

    ========================  ===============================================
    case                      unknowns -> conditions at s = 1
    ========================  ===============================================
    start pinned              ``phi0`` (``M0 = 0``)
    start clamped             ``moment`` = M0 (``phi0 = start_angle``)
    not pinned-pinned         ``reaction`` lam -> ``phi(1) = end_angle`` (clamped
                              end) or ``kappa phi'(1) = 0`` (pinned end)
    displacement control      ``force`` -> ``x(1) = chord``
    load control, p != 0      ``chord`` d -> ``x(1) = d``
    always                    ``y(1) = 0``
    ========================  ===============================================

    Pinned-pinned has ``lam = 0`` exactly (the pinned condition at s = 1 reduces
    to ``lam d = 0``).  Pinned-pinned load control with ``p = 0`` is therefore 1-D:
    ``phi0`` is bracketed by a vectorised RK4 scan over ``(0, pi)`` and polished by
    ``brentq``; the wing root (margin above the chord) nearest to the hint
    (``guess['phi0']`` or ``phi0_hint``) is returned, else the first one.  Every
    other case uses ``scipy.optimize.root`` (hybr, then lm) from ``guess``; missing
    entries default to the pinned-pinned ``p = 0`` solution (load control) or the
    uniform elastica with the Rayleigh-averaged stiffness (displacement control),
    with continuation in ``p`` if the direct solve fails.

    Parameters
    ----------
    kappa : Scene, Stiffness, callable or float
        Stiffness on [0, 1]; a ``Stiffness`` is mapped with ``on_unit_interval()``
        and its ``unit_breakpoints`` become integration restarts.  A
        :class:`wingopt.Scene` is solved in its nondimensional form
        (``scene.nondimensional()``: L = 1, forces in units of ``scene.force``);
        its stiffness, force, chord, pressure, ends and end angles are used, and
        passing any of those arguments as well raises ``ValueError`` (a
        :class:`~wingopt.model.NondimensionalScene` is taken as it is).  So
        ``shoot(scene)`` checks ``wingopt.solve(scene)``: compare at
        ``s / scene.length`` and scale positions by ``scene.length``.
    force : float or None
        Pinching force F (load control).  Ignored (solved for) when ``chord`` is given.
    pressure : float
        Blade pressure p (p > 0 pushes outward and increases the area).
    chord : float or None
        Given chord ``d = x(1)`` in (-1, 1) for displacement control.
    start, end : {"pinned", "clamped"}
        End conditions at s = 0 and s = 1 (the names :class:`wingopt.Scene` uses).
    start_angle, end_angle : float or None
        ``phi`` at a clamped end (radians); required for, and only allowed with, clamped.
    guess : dict or ReferenceSolution or EllipticSolution or None
        Starting values, keys from ``phi0, moment, force, reaction, chord``; keys not
        used by the case are ignored.
    rtol, atol : float
        ``solve_ivp`` tolerances.
    phi0_hint : float or None
        Preferred ``phi(0)`` for the pinned-pinned 1-D root choice.
    method : {"DOP853", "Radau", "RK45", "LSODA"}
        ``solve_ivp`` method.
    n_out : int
        Number of equally spaced output nodes.

    Returns
    -------
    ReferenceSolution
        ``success``, ``status``, ``message``, arrays ``s, x, y, phi,
        kappa_phi_prime`` of shape ``(n_out,)``, ``force``, ``reaction``, ``chord``,
        ``area``, ``energy``, ``phi0``, ``moment0``, ``nfev`` (shooting-function
        evaluations), ``wall_time`` and ``sample(s)`` through dense output.
        A failed solve (e.g. no sign change of ``y(1)`` below buckling) is
        returned with ``success=False`` and ``Status.NOT_CONVERGED``, not raised.

    Raises
    ------
    ValueError, TypeError
        Invalid arguments (the message names the argument).

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> from wingopt.references import shoot
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> scene = wingopt.Scene(stiffness=k, force=1.0)
    >>> ref = shoot(scene, rtol=1e-8, atol=1e-9)     # looser than the default: faster, still ~1e-9
    >>> shape = wingopt.solve(scene, tolerance=1e-7)
    >>> ref.success, bool(abs(ref.chord - shape.chord) < 1e-6)
    (True, True)
    """
    started = time.perf_counter()
    if isinstance(kappa, NondimensionalScene):
        kappa = kappa.unit_scene()  # solved in its own units, L = 1 and F0 = 1
    if isinstance(kappa, Scene):
        given = {
            "force": force,
            "pressure": pressure,
            "chord": chord,
            "start": start,
            "end": end,
            "start_angle": start_angle,
            "end_angle": end_angle,
        }
        (kappa, force, pressure, chord, start, end, start_angle, end_angle) = _scene_arguments(
            kappa, given
        )
    problem = _prepare_problem(
        kappa,
        force,
        pressure,
        chord,
        start,
        end,
        start_angle,
        end_angle,
        guess,
        rtol,
        atol,
        phi0_hint,
        method,
        n_out,
    )
    if problem.unknowns == ["phi0"]:  # pinned-pinned, load control, p = 0
        sol = pinned_first_root(
            problem.K,
            problem.case.force,
            problem.hint,
            problem.method,
            problem.rtol,
            problem.atol,
            problem.n_out,
        )
    else:
        residuals = _Residuals(problem)
        x0, user_complete = _starting_unknowns(problem)
        best, used_continuation = _solve_root_problem(problem, residuals, x0, user_complete)
        sol = _root_result(problem, best, used_continuation, x0, residuals.nfev)
    return finished(sol, started)


def shoot_all_pinned(
    kappa, force=1.0, n=721, *, rtol=1e-11, atol=1e-12, method="DOP853", n_out=2001
) -> list[ReferenceSolution]:
    """Every pinned-pinned (p = 0, load control) equilibrium with ``phi(0)`` in ``(0, 2 pi)``.

    ``y(1; phi0)`` is scanned on ``n`` equally spaced angles in ``[0, 2 pi]`` (the
    trivial ends 0 and 2 pi excluded) with a vectorised RK4, and every sign change
    is polished by ``brentq`` on the ``solve_ivp`` shooting function.  Roots closer
    than the scan spacing can be missed.  ``phi0 = pi`` (the inverted straight
    rod) is always a root.  Roots in ``(pi, 2 pi)`` are mirror images (below the
    chord) of roots in ``(0, pi)``.

    Parameters
    ----------
    kappa : Stiffness, callable or float
        Stiffness on [0, 1].
    force : float
        Pinching force F.
    n : int
        Number of scan angles in ``[0, 2 pi]`` (>= 3).
    rtol, atol : float
        ``solve_ivp`` tolerances.
    method : {"DOP853", "Radau", "RK45", "LSODA"}
        ``solve_ivp`` method.
    n_out : int
        Number of output nodes of each solution.

    Returns
    -------
    list of ReferenceSolution
        Sorted by ``phi0``; each has ``is_wing`` and ``crossings`` to classify it,
        arrays of shape ``(n_out,)``, and ``nfev``/``wall_time`` of the whole scan.

    Examples
    --------
    Just above buckling (F / F_cr = 1 / (pi^2 0.1) = 1.013) the uniform rod has one wing,
    the closed form's, besides the inverted straight rod (pi) and the wing's mirror
    image below the chord (2 pi - phi0):

    >>> from wingopt.references import elliptic_alpha_for_force, shoot_all_pinned
    >>> roots = shoot_all_pinned(0.1, force=1.0, n=181, n_out=101)
    >>> [(round(float(r.phi0), 3), r.is_wing) for r in roots]
    [(0.324, True), (3.142, False), (5.96, False)]
    >>> round(elliptic_alpha_for_force(1.0, kappa=0.1), 3)
    0.324
    """
    started = time.perf_counter()
    K = Kappa(kappa)
    force = real("force", force)
    n = count("n", n, 3)
    roots = PinnedRoots(
        K,
        force,
        _ivp_method(method),
        real("rtol", rtol, positive=True),
        real("atol", atol, positive=True),
    )
    grid = np.linspace(0.0, 2.0 * math.pi, n)[1:-1]
    vals = rk4_pinned_y1(K, force, grid)
    found: list[float] = []
    for a, b in brackets(grid, vals):
        root, how = roots.polish(a, b)
        if root is None:
            logger.warning(how)
            continue
        if all(abs(root - r) > 1e-9 for r in found):
            found.append(root)
    found.sort()
    logger.debug("shoot_all_pinned: %d roots after %d integrations", len(found), roots.nfev)
    sols = [roots.solution(r, n_out, "pinned-pinned root by scan + brentq") for r in found]
    wall = time.perf_counter() - started
    return [replace(s, nfev=roots.nfev, wall_time=wall) for s in sols]
