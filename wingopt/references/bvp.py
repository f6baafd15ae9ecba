"""Equilibria with ``scipy.integrate.solve_bvp``: :func:`bvp_peer` and :func:`bvp_scene_peer`.

:func:`bvp_peer` is the pinned-pinned ``p = 0`` peer; :func:`bvp_scene_peer` takes a
:class:`wingopt.Scene` with pressure and pinned or clamped ends (state
``(x, y, phi, m)``, the pressure centre ``c = r(1)/2`` as unknown parameters).

State ``(phi, m, x, y)`` with ``m = kappa phi'``; the first integral is not used,
so this is an independent check of the shooting solvers.  Each stiffness
segment ``[a_i, b_i]`` is mapped onto ``t in [0, 1]`` and the segments' states
are stacked (shape ``(4 nseg, n)``), joined by continuity of ``(phi, m, x, y)``,
so that kappa is evaluated one-sidedly and jumps do not drive endless mesh
refinement.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np
from scipy import integrate

from .._checks import real
from ..model.scene import NondimensionalScene, Scene, as_scene, checked_nd
from ._common import Kappa, chord_value, count, finished, uniform_estimate_for_chord
from .elliptic import elliptic_alpha_for_force
from .solution import ReferenceSolution

__all__ = ["bvp_peer", "bvp_scene_peer"]

logger = logging.getLogger(__name__)

#: Relative inset of the collocation points from the segment ends (one-sided kappa).
_EDGE_INSET = 1e-12


# ============================================================================ set-up
@dataclass(frozen=True)
class _Segments:
    """The stiffness segments in ``s`` and the shared initial mesh in ``t``.

    Attributes
    ----------
    start, length : ndarray, shape (nseg,)
        Segment starts ``a_i`` and lengths ``b_i - a_i``.
    t_mesh : ndarray, shape (n_t,)
        Initial mesh on ``t in [0, 1]``, the same in every segment.
    """

    start: np.ndarray
    length: np.ndarray
    t_mesh: np.ndarray

    @property
    def count(self) -> int:
        """Number of segments."""
        return self.start.size

    @classmethod
    def of(cls, K: Kappa, nodes: int) -> _Segments:
        """The segments of ``K``, sharing out ``nodes`` initial mesh points (>= 3 each)."""
        segs = K.segments()
        start = np.array([sa for sa, _ in segs])
        length = np.array([sb - sa for sa, sb in segs])
        return cls(start, length, np.linspace(0.0, 1.0, max(3, math.ceil(nodes / len(segs)))))

    def s_of(self, i: int, t) -> np.ndarray:
        """Arc length in segment ``i`` at ``t`` (shape of ``t``), inset from the ends."""
        a, L = self.start[i], self.length[i]
        return np.clip(a + L * t, a + _EDGE_INSET * L, a + (1.0 - _EDGE_INSET) * L)


def _guess_shape(guess, F_default):
    """(s, phi, force, reaction) from a guess: dict, result object or (s, phi) tuple."""
    force = reaction = None
    if isinstance(guess, dict):
        unknown = set(guess) - {"s", "phi", "force", "reaction"}
        if unknown:
            raise ValueError(
                f"guess has unknown keys {sorted(unknown)}; allowed: s, phi, force, reaction"
            )
        if "s" not in guess or "phi" not in guess:
            raise ValueError("guess must contain 's' and 'phi' arrays")
        s, phi = guess["s"], guess["phi"]
        force, reaction = guess.get("force"), guess.get("reaction")
    elif isinstance(guess, tuple) and len(guess) == 2:
        s, phi = guess
    elif hasattr(guess, "s") and hasattr(guess, "phi"):
        s, phi = guess.s, guess.phi
        force, reaction = getattr(guess, "force", None), getattr(guess, "reaction", None)
    else:
        raise TypeError(
            f"guess must be a dict with 's' and 'phi', an (s, phi) tuple or a "
            f"solution object, got {type(guess).__name__}"
        )
    s = np.asarray(s, dtype=float)
    phi = np.asarray(phi, dtype=float)
    if s.ndim != 1 or phi.shape != s.shape or s.size < 2:
        raise ValueError(
            f"guess s and phi must be 1-D arrays of equal length >= 2, got shapes "
            f"{s.shape} and {phi.shape}"
        )
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(phi))) or np.any(np.diff(s) <= 0):
        raise ValueError("guess s must be strictly increasing and s, phi finite")
    if abs(s[0]) > 1e-9 or abs(s[-1] - 1.0) > 1e-9:
        raise ValueError(f"guess s must cover [0, 1], got [{s[0]}, {s[-1]}]")
    force = F_default if force is None else real("guess['force']", force)
    reaction = 0.0 if reaction is None else real("guess['reaction']", reaction)
    return s, phi, force, reaction


def _starting_shape(K: Kappa, guess, chord: float | None, F0: float):
    """``(s, phi, force, reaction)`` to start from; ``s, phi`` of shape ``(n,)``.

    Default: a circular arc ``phi = a (1 - 2 s)`` with ``a`` from the uniform
    elastica with the Rayleigh-averaged stiffness.
    """
    if guess is not None:
        gs, gphi, F_guess, lam_guess = _guess_shape(guess, F0)
        if chord is None:
            F_guess = F0  # load control: F is given, not a parameter
        return gs, gphi, F_guess, lam_guess
    if chord is not None:
        a, F_guess = uniform_estimate_for_chord(chord, K.effective)
    else:
        F_guess = F0
        try:
            a = elliptic_alpha_for_force(F0, K.effective)
        except ValueError:
            a = 1.5
        a = min(max(a, 0.3), 2.6)
    gs = np.linspace(0.0, 1.0, 401)
    return gs, a * (1.0 - 2.0 * gs), F_guess, 0.0


class _PinnedBvp:
    """The stacked collocation problem: right-hand side, boundary conditions, evaluation.

    Parameters ``p`` of ``solve_bvp``: ``(lam,)`` under load control,
    ``(lam, F)`` under displacement control.  ``nfev`` counts right-hand-side calls.
    """

    def __init__(self, K: Kappa, segs: _Segments, force: float, chord: float | None):
        self.K, self.segs, self.force, self.chord = K, segs, force, chord
        self.disp = chord is not None
        self.nfev = 0

    def initial(self, gs, gphi, F_guess: float, lam_guess: float):
        """Mesh values ``Y0``, shape ``(4 nseg, n_t)``, and parameters ``p0`` from a shape."""
        gx = integrate.cumulative_trapezoid(np.cos(gphi), gs, initial=0.0)
        gy = integrate.cumulative_trapezoid(np.sin(gphi), gs, initial=0.0)
        blocks = []
        for i in range(self.segs.count):
            sm = self.segs.start[i] + self.segs.length[i] * self.segs.t_mesh
            ym = np.interp(sm, gs, gy)
            xm = np.interp(sm, gs, gx)
            blocks.append(
                np.vstack([np.interp(sm, gs, gphi), -F_guess * ym + lam_guess * xm, xm, ym])
            )
        p0 = np.array([lam_guess, F_guess]) if self.disp else np.array([lam_guess])
        return np.vstack(blocks), p0

    def rhs(self, t, Y, p):
        """``dY/dt`` on the mesh ``t`` (shape (n,)), ``Y`` of shape ``(4 nseg, n)``."""
        self.nfev += 1
        lam = p[0]
        F = p[1] if self.disp else self.force
        out = np.empty_like(Y)
        for i in range(self.segs.count):
            phi, m = Y[4 * i], Y[4 * i + 1]
            c, sn = np.cos(phi), np.sin(phi)
            L = self.segs.length[i]
            out[4 * i] = L * m / self.K.f(self.segs.s_of(i, t))
            out[4 * i + 1] = L * (-F * sn + lam * c)
            out[4 * i + 2] = L * c
            out[4 * i + 3] = L * sn
        return out

    def bc(self, ya, yb, p):
        """Boundary and continuity residuals, shape ``(4 nseg + len(p),)``."""
        res = [ya[1], ya[2], ya[3]]
        for i in range(self.segs.count - 1):
            res.extend(yb[4 * i : 4 * i + 4] - ya[4 * i + 4 : 4 * i + 8])
        last = 4 * (self.segs.count - 1)
        res.extend([yb[last + 1], yb[last + 3]])
        if self.disp:
            res.append(yb[last + 2] - self.chord)
        return np.array(res)

    def evaluate(self, sol, q) -> np.ndarray:
        """``(phi, m, x, y)`` at ``s = q`` (1-D, shape (n,)) from the interpolant: shape (4, n)."""
        return _evaluate_pieces(self.segs, sol, q)


# ============================================================================ result
def _bvp_message(sol, nseg: int, y: np.ndarray) -> str:
    """The outcome for people (logged): solve_bvp's message, the mesh, a straight-rod warning."""
    msg = f"solve_bvp: {sol.message} ({sol.x.size} nodes x {nseg} segments)"
    if not sol.success:
        logger.warning(msg)
    elif np.max(np.abs(y)) < 1e-8:
        msg += "; converged to a straight rod (pass a guess shape for a buckled branch)"
        logger.info(msg)
    return msg


def _bvp_result(system: _PinnedBvp, sol, n_out: int) -> ReferenceSolution:
    """Sample the collocation solution on ``n_out`` nodes and package it."""
    nseg = system.segs.count
    lam = float(sol.p[0])
    F = float(sol.p[1]) if system.disp else system.force
    s = np.linspace(0.0, 1.0, n_out)
    phi, m, x, y = system.evaluate(sol, s)
    # Area and energy on the interpolant (Simpson on the output grid).
    area = 0.5 * float(integrate.simpson(np.cos(phi) * y - np.sin(phi) * x, x=s))
    energy = 0.5 * float(integrate.simpson(m * m / system.K.f(s), x=s))
    res = system.bc(sol.y[:, 0], sol.y[:, -1], sol.p)
    fi = float(np.max(np.abs(m - (-F * y + lam * x))))
    end_state = sol.sol(1.0)[4 * (nseg - 1) :]
    start_state = sol.sol(0.0)[:4]

    def sampler(q):
        q = np.asarray(q, dtype=float)
        Yq = system.evaluate(sol, q.ravel())
        return Yq[2].reshape(q.shape), Yq[3].reshape(q.shape), Yq[0].reshape(q.shape)

    return ReferenceSolution.from_solution(
        success=bool(sol.success),
        message=_bvp_message(sol, nseg, y),
        method="bvp",
        start="pinned",
        end="pinned",
        s=s,
        x=x,
        y=y,
        phi=phi,
        kappa_phi_prime=m,
        force=F,
        reaction=lam,
        chord=float(end_state[2]),
        phi0=float(start_state[0]),
        moment0=float(start_state[1]),
        area=area,
        energy=energy,
        residual=float(np.max(np.abs(res))),
        first_integral_residual=fi,
        nfev=system.nfev,
        mesh_size=int(sol.x.size * nseg),
        sampler=sampler,
    )


# ============================================================================ public
def bvp_peer(
    kappa, force=1.0, chord=None, tol=1e-6, guess=None, nodes=50, *, max_nodes=100000, n_out=2001
) -> ReferenceSolution:
    """Pinned-pinned equilibrium with ``scipy.integrate.solve_bvp``.

    State ``(phi, m, x, y)`` with ``m = kappa phi'``: ``phi' = m/kappa``,
    ``m' = -F sin phi + lam cos phi``, ``x' = cos phi``, ``y' = sin phi``; unknown
    parameter ``lam`` (and ``F`` under displacement control); boundary conditions
    ``m(0) = x(0) = y(0) = 0``, ``m(1) = y(1) = 0`` (and ``x(1) = chord``).  The
    first integral is not used, so it is an independent check.

    Parameters
    ----------
    kappa : Stiffness, callable or float
        Stiffness on [0, 1]; at breakpoints the BVP is split into segments joined
        by continuity of ``(phi, m, x, y)``.
    force : float
        Pinching force (load control; also the starting F under displacement
        control unless the guess gives one).
    chord : float or None
        Given chord in (-1, 1) for displacement control.
    tol : float
        ``solve_bvp`` tolerance on the relative collocation residual.
    guess : dict, tuple, solution object or None
        Starting shape: ``{"s": (n,), "phi": (n,)[, "force", "reaction"]}``, an
        ``(s, phi)`` tuple or any object with ``s`` and ``phi`` arrays (e.g. another
        solver's result).  Default: a circular arc ``phi = a (1 - 2 s)`` with ``a``
        from the uniform elastica with the Rayleigh-averaged stiffness.
    nodes : int
        Initial mesh size (shared out between the segments), >= 3.
    max_nodes : int
        ``solve_bvp`` mesh limit (>= ``nodes``).
    n_out : int
        Number of output nodes.

    Returns
    -------
    ReferenceSolution
        Same attributes as :func:`shoot`, arrays of shape ``(n_out,)``; ``sample``
        uses the collocation interpolant; ``nfev`` counts right-hand-side calls;
        ``mesh_size`` is the final mesh (use it as ``nodes`` for a warm restart).

    Examples
    --------
    The uniform rod at the closed form's force (load control), then at its chord
    (displacement control, the force solved for):

    >>> import numpy as np
    >>> from wingopt.references import bvp_peer, elliptic_uniform
    >>> exact = elliptic_uniform(np.pi / 2, kappa=0.1)
    >>> ref = bvp_peer(0.1, force=exact.force, n_out=101)
    >>> ref.success, bool(abs(ref.chord - exact.chord) < 1e-6), round(ref.phi0, 5)
    (True, True, 1.5708)
    >>> held = bvp_peer(0.1, chord=exact.chord, n_out=101)
    >>> held.success, bool(abs(held.force - exact.force) < 1e-6)
    (True, True)
    """
    started = time.perf_counter()
    K = Kappa(kappa)
    F0 = real("force", force)
    tol = real("tol", tol, positive=True)
    nodes = count("nodes", nodes, 3)
    max_nodes = count("max_nodes", max_nodes, nodes)
    n_out = count("n_out", n_out, 2)
    chord = None if chord is None else chord_value(chord)
    segs = _Segments.of(K, nodes)
    system = _PinnedBvp(K, segs, F0, chord)
    Y0, p0 = system.initial(*_starting_shape(K, guess, chord, F0))
    sol = integrate.solve_bvp(
        system.rhs, system.bc, segs.t_mesh, Y0, p=p0, tol=tol, max_nodes=max_nodes
    )
    return finished(_bvp_result(system, sol, n_out), started)


# ============================================================================ scene peer
class _SceneBvp:
    """The pressure model with pinned or clamped ends, stacked over the stiffness segments.

    State per segment ``(x, y, phi, m)``, shape ``(4 nseg, n)``.  Parameters
    ``(lam, cx, cy)`` and, under displacement control, ``F``: ``p = (lam, cx, cy[, F])``.
    """

    def __init__(self, K: Kappa, segs: _Segments, nd: NondimensionalScene):
        self.K, self.segs, self.scene = K, segs, checked_nd("nd", nd)
        self.disp = nd.chord is not None
        self.force = nd.force
        self.pressure = nd.pressure
        self.nfev = 0

    def initial(self, gs, gphi, F_guess: float, lam_guess: float):
        """Mesh values ``Y0`` (first-integral moment of the guess) and parameters ``p0``."""
        gx = integrate.cumulative_trapezoid(np.cos(gphi), gs, initial=0.0)
        gy = integrate.cumulative_trapezoid(np.sin(gphi), gs, initial=0.0)
        cx, cy = 0.5 * gx[-1], 0.5 * gy[-1]
        gm = (
            -F_guess * gy
            + lam_guess * gx
            + 0.5 * self.pressure * ((gx - cx) ** 2 + (gy - cy) ** 2 - cx * cx - cy * cy)
        )
        if self.scene.start == "clamped" or self.scene.end == "clamped":
            gm = gm - np.interp(0.5, gs, gm)  # an unknown end moment: centre the guess
        blocks = []
        for i in range(self.segs.count):
            sm = self.segs.start[i] + self.segs.length[i] * self.segs.t_mesh
            blocks.append(np.vstack([np.interp(sm, gs, v) for v in (gx, gy, gphi, gm)]))
        p0 = [lam_guess, cx, cy] + ([F_guess] if self.disp else [])
        return np.vstack(blocks), np.array(p0)

    def rhs(self, t, Y, p):
        """``dY/dt`` on the mesh ``t`` (shape (n,)), ``Y`` of shape ``(4 nseg, n)``."""
        self.nfev += 1
        lam, cx, cy = p[0], p[1], p[2]
        F = p[3] if self.disp else self.force
        pr = self.pressure
        out = np.empty_like(Y)
        for i in range(self.segs.count):
            x, y, phi, m = Y[4 * i : 4 * i + 4]
            c, sn = np.cos(phi), np.sin(phi)
            L = self.segs.length[i]
            out[4 * i] = L * c
            out[4 * i + 1] = L * sn
            out[4 * i + 2] = L * m / self.K.f(self.segs.s_of(i, t))
            out[4 * i + 3] = L * (-F * sn + lam * c + pr * (c * (x - cx) + sn * (y - cy)))
        return out

    def bc(self, ya, yb, p):
        """End, continuity and centre residuals, shape ``(4 nseg + len(p),)``."""
        sc = self.scene
        res = [ya[0], ya[1], ya[2] - sc.start_angle if sc.start == "clamped" else ya[3]]
        for i in range(self.segs.count - 1):
            res.extend(yb[4 * i : 4 * i + 4] - ya[4 * i + 4 : 4 * i + 8])
        xb, yb_, phib, mb = yb[4 * (self.segs.count - 1) :]
        res.extend(
            [
                phib - sc.end_angle if sc.end == "clamped" else mb,
                yb_,
                p[1] - 0.5 * xb,
                p[2] - 0.5 * yb_,
            ]
        )
        if self.disp:
            res.append(xb - sc.chord)
        return np.array(res)

    def evaluate(self, sol, q) -> np.ndarray:
        """``(x, y, phi, m)`` at ``s = q`` (1-D, shape (n,)): shape (4, n)."""
        return _evaluate_pieces(self.segs, sol, q)


def _scene_start(K: Kappa, nd: NondimensionalScene, guess):
    """``(s, phi, force, reaction)`` to start from: the guess (nondimensional) or a plain arc.

    The arc has constant curvature: ``phi(0) = a`` and ``phi(1) = -a`` at a pinned end
    (``a`` from the uniform elastica with the Rayleigh-averaged stiffness, as for
    :func:`bvp_peer`), the given angle at a clamped end.
    """
    checked_nd("nd", nd)
    if guess is not None:
        if hasattr(guess, "length") and hasattr(guess, "s") and hasattr(guess, "phi"):
            # a wingopt Shape (scene units): s / L, the reaction in units of the force scale
            unit = getattr(getattr(guess, "scene", None), "force_unit", None) or 1.0
            guess = {
                "s": np.asarray(guess.s, float) / guess.length,
                "phi": guess.phi,
                "force": float(guess.force) / unit,
                "reaction": float(guess.reaction) / unit,
            }
        gs, gphi, F_guess, lam_guess = _guess_shape(guess, nd.force)
        if nd.chord is None:
            F_guess = nd.force
        return gs, gphi, F_guess, lam_guess
    if nd.chord is not None:
        a, F_guess = uniform_estimate_for_chord(nd.chord, K.effective)
    else:
        F_guess = nd.force
        try:
            a = elliptic_alpha_for_force(nd.force, K.effective)
        except ValueError:
            a = 1.5
        a = min(max(a, 0.3), 2.6)
    a0 = nd.start_angle if nd.start == "clamped" else a
    a1 = nd.end_angle if nd.end == "clamped" else -a
    gs = np.linspace(0.0, 1.0, 401)
    return gs, a0 + (a1 - a0) * gs, F_guess, 0.0


def _scene_result(system: _SceneBvp, sol, n_out: int) -> ReferenceSolution:
    """Sample the collocation solution on ``n_out`` nodes and package it."""
    nseg = system.segs.count
    lam, cx, cy = (float(v) for v in sol.p[:3])
    F = float(sol.p[3]) if system.disp else system.force
    pr = system.pressure
    s = np.linspace(0.0, 1.0, n_out)
    x, y, phi, m = system.evaluate(sol, s)
    area = 0.5 * float(integrate.simpson(np.cos(phi) * y - np.sin(phi) * x, x=s))
    energy = 0.5 * float(integrate.simpson(m * m / system.K.f(s), x=s))
    res = system.bc(sol.y[:, 0], sol.y[:, -1], sol.p)
    m0 = float(m[0])
    fi = m0 - F * y + lam * x + 0.5 * pr * ((x - cx) ** 2 + (y - cy) ** 2 - cx * cx - cy * cy)
    fi_res = float(np.max(np.abs(m - fi)))

    def sampler(q):
        q = np.asarray(q, dtype=float)
        Yq = system.evaluate(sol, q.ravel())
        return Yq[0].reshape(q.shape), Yq[1].reshape(q.shape), Yq[2].reshape(q.shape)

    sc = system.scene
    return ReferenceSolution.from_solution(
        success=bool(sol.success),
        message=_bvp_message(sol, nseg, y),
        method="bvp",
        start=sc.start,
        end=sc.end,
        s=s,
        x=x,
        y=y,
        phi=phi,
        kappa_phi_prime=m,
        force=F,
        reaction=lam,
        pressure=pr,
        moment0=m0,
        area=area,
        energy=energy,
        residual=float(np.max(np.abs(res))),
        first_integral_residual=fi_res,
        nfev=system.nfev,
        mesh_size=int(sol.x.size * nseg),
        sampler=sampler,
    )


def bvp_scene_peer(
    scene: Scene, tol=1e-6, guess=None, nodes=50, *, max_nodes=100000, n_out=2001
) -> ReferenceSolution:
    """Equilibrium of a :class:`wingopt.Scene` (pressure, pinned or clamped ends) with ``solve_bvp``.

    Solved in the scene's nondimensional form (``scene.nondimensional()``: L = 1,
    forces in units of ``scene.force``), like ``shoot(scene)``.  State
    ``(x, y, phi, m)`` with ``m = kappa phi'``:

        x' = cos phi,  y' = sin phi,  phi' = m / kappa,
        m' = -F sin phi + lam cos phi + p u.(r - c),   u = (cos phi, sin phi),

    with unknown parameters ``lam`` (the vertical end reaction), the pressure
    centre ``c = (cx, cy)`` (closed by ``cx = x(1)/2``, ``cy = y(1)/2``) and, under
    displacement control, ``F`` (closed by ``x(1) = chord``).  Boundary
    conditions: ``x(0) = y(0) = 0``, ``y(1) = 0``; a pinned end has ``m = 0``, a
    clamped end ``phi = start_angle`` / ``end_angle`` (its moment free).  The
    first integral is not used, so ``first_integral_residual`` is an independent
    check.  Stiffness breakpoints split the problem into stacked segments, as in
    :func:`bvp_peer`.

    Parameters
    ----------
    scene : Scene
        Stiffness, force (or chord), pressure, ends and clamp angles.
    tol : float
        ``solve_bvp`` tolerance on the relative collocation residual.
    guess : dict, tuple, solution object or None
        Starting shape, nondimensional: ``{"s": (n,), "phi": (n,)[, "force",
        "reaction"]}`` on ``s in [0, 1]``, an ``(s, phi)`` tuple, a
        :class:`ReferenceSolution`, or a :class:`wingopt.Shape` (its ``s`` is divided
        by its length).  Default: a constant-curvature arc, ``phi(0) = a``,
        ``phi(1) = -a`` at pinned ends (``a`` from the uniform elastica with the
        Rayleigh-averaged stiffness) and the clamp angle at a clamped end.
    nodes : int
        Initial mesh size (shared out between the segments), >= 3.
    max_nodes : int
        ``solve_bvp`` mesh limit (>= ``nodes``).
    n_out : int
        Number of output nodes.

    Returns
    -------
    ReferenceSolution
        Frozen; ``success``, ``status`` (:class:`wingopt.Status`), ``message``,
        ``nfev`` (right-hand-side calls), ``wall_time``, arrays of shape
        ``(n_out,)``, ``reaction`` = lam, ``moment0`` = ``m(0)``, ``mesh_size`` (use
        it as ``nodes`` for a warm restart) and ``sample`` on the interpolant.

    Examples
    --------
    A clamped start under pressure, in the user's units (L = 2): the peer's result is
    nondimensional, so its chord is compared with ``wingopt.solve``'s divided by L:

    >>> import wingopt
    >>> from wingopt.references import bvp_scene_peer
    >>> scene = wingopt.Scene(stiffness=wingopt.Stiffness.constant(1.2, length=2.0), force=4.0,
    ...                       pressure=0.5, start="clamped", start_angle=1.2)
    >>> ref = bvp_scene_peer(scene, n_out=101)
    >>> shape = wingopt.solve(scene, tolerance=1e-6)
    >>> ref.success, round(ref.chord, 4), bool(abs(ref.chord - shape.chord / scene.length) < 1e-5)
    (True, 0.6157, True)
    >>> round(ref.phi0, 6), bool(ref.moment0 > 0), bool(ref.first_integral_residual < 1e-6)
    (1.2, True, True)
    """
    started = time.perf_counter()
    scene = as_scene("scene", scene)
    if scene.veins:
        raise ValueError(
            "scene: bvp_scene_peer has no vein forces; use wingopt.references.shoot_veins"
        )
    tol = real("tol", tol, positive=True)
    nodes = count("nodes", nodes, 3)
    max_nodes = count("max_nodes", max_nodes, nodes)
    n_out = count("n_out", n_out, 2)
    nd = scene.nondimensional()
    K = Kappa(nd.stiffness)
    segs = _Segments.of(K, nodes)
    system = _SceneBvp(K, segs, nd)
    Y0, p0 = system.initial(*_scene_start(K, nd, guess))
    sol = integrate.solve_bvp(
        system.rhs, system.bc, segs.t_mesh, Y0, p=p0, tol=tol, max_nodes=max_nodes
    )
    return finished(_scene_result(system, sol, n_out), started)


def _evaluate_pieces(segs, sol, q) -> np.ndarray:
    """The 4 state components at ``s = q`` (1-D, shape (n,)) from a piecewise solve_bvp
    interpolant (4 components per stiffness piece): shape (4, n)."""
    q = np.clip(np.asarray(q, dtype=float), 0.0, 1.0)
    idx = np.clip(np.searchsorted(segs.start, q, side="right") - 1, 0, segs.count - 1)
    out = np.empty((4, q.size))
    for i in range(segs.count):
        sel = idx == i
        if np.any(sel):
            out[:, sel] = sol.sol((q[sel] - segs.start[i]) / segs.length[i])[4 * i : 4 * i + 4]
    return out
