"""The forward problem: kappa(s) in, equilibrium margin out.

:func:`solve` is the entry point.  It nondimensionalises the scene, builds (or
reuses) the IPOPT problem for the requested resolution and boundary
conditions, chooses a start on the stable wing branch when the user gives none
(see :mod:`wingopt.branches`), and returns a :class:`~wingopt.result.Shape` in
the scene's units.
"""
from __future__ import annotations

import logging
import math

import numpy as np

from .model import ModelSpec, Parameters
from .result import Shape, self_intersects
from .scene import Scene
from .solver import RawSolution, SolverOptions, get_nlp

__all__ = ["solve", "DEFAULT_SEGMENTS", "SolveError", "clear_caches"]

log = logging.getLogger(__name__)

DEFAULT_SEGMENTS = 400


class SolveError(RuntimeError):
    """Raised by ``solve(..., strict=True)`` when IPOPT fails or no wing exists."""


def check_segments(segments) -> int:
    if isinstance(segments, bool) or not isinstance(segments, (int, np.integer)):
        raise TypeError(f"segments must be an integer, got {type(segments).__name__}")
    if segments < 4:
        raise ValueError(f"segments must be >= 4, got {segments}")
    return int(segments)


def model_spec(nd: Scene, segments: int, pressure_term: bool | None = None) -> ModelSpec:
    """The smallest model the nondimensional scene needs."""
    with_p = (nd.pressure != 0.0) if pressure_term is None else bool(pressure_term)
    return ModelSpec(segments=segments, start=nd.start, end=nd.end, control=nd.control,
                     pressure=with_p, formulation="lifted" if with_p else "angles")


def joint_stiffness(nd: Scene, segments: int) -> np.ndarray:
    """kappa at the joints s_j = j/N, shape (N+1,), validated (finite, > 0).

    For a smooth profile this is kappa(s_j).  When the profile declares
    breakpoints (jumps or kinks), each joint gets the harmonic mean of kappa over
    its dual cell [s_j - h/2, s_j + h/2]: the moment kappa phi' is continuous
    across a jump, so this keeps the scheme second order wherever the jumps fall.
    """
    s = np.linspace(0.0, 1.0, segments + 1)
    k = nd.stiffness.validated(s)
    # also check between the joints, so a negative dip is not hidden by the grid
    nd.stiffness.validated(np.linspace(0.0, 1.0, 4 * segments + 1))
    bps = np.asarray(nd.stiffness.breakpoints, dtype=float)
    if bps.size == 0:
        return k
    h = 1.0 / segments
    cells = np.clip(np.concatenate([[0.0], (np.arange(segments) + 0.5) * h, [1.0]]), 0.0, 1.0)
    edges = np.unique(np.concatenate([cells, bps]))
    owner = np.searchsorted(cells, edges[:-1], side="right") - 1          # dual cell of each piece
    gx, gw = np.polynomial.legendre.leggauss(4)
    a, b = edges[:-1, None], edges[1:, None]
    pts = 0.5 * (a + b) + 0.5 * (b - a) * gx
    inv = np.sum(0.5 * (b - a) * gw / nd.stiffness.validated(pts.ravel()).reshape(pts.shape), axis=1)
    integral = np.bincount(owner, weights=inv, minlength=segments + 1)
    return np.diff(cells) / integral

_JOINT_CACHE: dict = {}
_PROBE = np.array([0.0, 0.1234, 0.2718, 0.5, 0.6180, 0.8413, 1.0])


def scene_joint_stiffness(scene: Scene, segments, probe=None):
    """``joint_stiffness(scene.nondimensional(), segments)``, cached per profile, length and N.

    The nondimensional stiffness is kappa(s L) / (F L^2) and the harmonic
    dual-cell means are linear in kappa, so the samples for F = 1 serve every
    force: a load sweep evaluates the user's profile once per resolution.  The
    key holds kappa at a few fixed points too, so a profile whose callable is
    changed in place is sampled again.

    ``segments`` may be an int (returns an array of shape (N+1,)) or a tuple
    of ints (returns a list, one array per resolution, with one probe).
    """
    k = scene.stiffness
    if probe is None:
        probe = np.asarray(k.function(_PROBE * k.length), dtype=float).tobytes()
    if not isinstance(segments, (int, np.integer)):
        return [scene_joint_stiffness(scene, m, probe) for m in segments]
    key = (k, scene.length, segments, probe)
    try:
        base = _JOINT_CACHE.get(key)
    except TypeError:                         # an unhashable profile: no caching
        return joint_stiffness(scene.nondimensional(), segments)
    if base is None:
        base = joint_stiffness(scene.replace(force=1.0).nondimensional(), segments)
        if len(_JOINT_CACHE) > 256:
            _JOINT_CACHE.clear()
        _JOINT_CACHE[key] = base
    return base / scene.force_unit


def clear_caches() -> None:
    """Forget every built IPOPT problem and cached stiffness sample (the next solve is a first solve)."""
    from .solver import _cached, _cached_bundle
    _cached.cache_clear()
    _cached_bundle.cache_clear()
    _JOINT_CACHE.clear()


def pack(nd: Scene, kappa_j: np.ndarray, force: float | None = None) -> np.ndarray:
    return Parameters.pack(kappa_j, nd.force if force is None else force, nd.pressure, nd.chord,
                           nd.start_angle, nd.end_angle)


def node_angles(theta: np.ndarray, nd: Scene) -> np.ndarray:
    """Tangent angle at the N+1 nodes from segment angles (N,)."""
    phi = np.empty(theta.size + 1)
    phi[1:-1] = 0.5 * (theta[1:] + theta[:-1])
    # pinned: phi' = 0 at the end, so phi(0) = theta_0 - (theta_1 - theta_0)/8 + O(h^3)
    phi[0] = nd.start_angle if nd.start == "clamped" else theta[0] - (theta[1] - theta[0]) / 8
    phi[-1] = nd.end_angle if nd.end == "clamped" else theta[-1] + (theta[-1] - theta[-2]) / 8
    return phi


def classify(x: np.ndarray, y: np.ndarray, phi: np.ndarray) -> str:
    """Branch label of a nondimensional shape (see :class:`~wingopt.result.Shape`)."""
    ymax, ymin = float(np.max(y)), float(np.min(y))
    height = max(abs(ymax), abs(ymin))
    turning = float(np.max(phi) - np.min(phi))
    if turning > 2 * math.pi + 1e-6:
        return "wound"
    if height < 1e-6:
        return "straight" if x[-1] > 0 else "inverted"
    tol = 1e-9 + 1e-6 * height
    if ymin >= -tol or ymax <= tol:
        return "wing"
    return "buckled"


def moments(theta: np.ndarray, kappa_j: np.ndarray, nd: Scene) -> np.ndarray:
    """Discrete bending moment kappa phi' at the joints 0..N, shape (N+1,)."""
    n = theta.size
    h = 1.0 / n
    m = np.zeros(n + 1)
    m[1:-1] = kappa_j[1:-1] * np.diff(theta) / h
    if nd.start == "clamped":
        m[0] = 2 * kappa_j[0] * (theta[0] - nd.start_angle) / h
    if nd.end == "clamped":
        m[-1] = 2 * kappa_j[-1] * (nd.end_angle - theta[-1]) / h
    return m


def make_shape(raw: RawSolution, nd: Scene, scene: Scene, kappa_j: np.ndarray, *, stability: bool = True,
               nlp=None, scheme: str = "midpoint", check_crossing: bool = True) -> Shape:
    """Turn a nondimensional raw solution into a dimensional :class:`Shape`.

    ``check_crossing=False`` skips the self-intersection test (for intermediate
    Richardson levels, whose extrapolated shape is tested instead).
    """
    n = raw.theta.size
    h = 1.0 / n
    # the same geometry: remove whole turns IPOPT may have added to every angle
    # (pinned-pinned only: against a clamp a whole turn is a different state)
    mean = float(raw.theta.sum()) / n
    turns = round(mean / (2 * math.pi)) if nd.pinned_pinned and math.isfinite(mean) else 0
    th = raw.theta - 2 * math.pi * turns if turns else raw.theta
    x, y = raw.x, raw.y
    F, lam, p = raw.force, raw.reaction, nd.pressure
    phi = node_angles(th, nd)
    m = moments(th, kappa_j, nd)
    c0, c1 = x[-1] / 2, y[-1] / 2
    rhs = m[0] - F * y + lam * x
    if p:
        rhs += 0.5 * p * ((x - c0) ** 2 + (y - c1) ** 2 - (c0 * c0 + c1 * c1))
    first_integral = float(np.max(np.abs(m[1:-1] - rhs[1:-1]))) if n > 2 else 0.0
    torque = float(abs(m[-1] - rhs[-1]))
    end_err = abs(y[-1]) + (abs(x[-1] - nd.chord) if nd.chord is not None else 0.0)
    bend = 0.5 * h * float(np.dot(m[1:-1], m[1:-1] / kappa_j[1:-1])) if n > 1 else 0.0
    if nd.start == "clamped":
        bend += float(kappa_j[0] * (th[0] - nd.start_angle) ** 2 / h)
    if nd.end == "clamped":
        bend += float(kappa_j[-1] * (nd.end_angle - th[-1]) ** 2 / h)
    area = float(h / 2 * (np.dot(np.cos(th), y[:-1]) - np.dot(np.sin(th), x[:-1])))
    action = bend - p * area + (F * x[-1] if nd.control == "load" else 0.0)
    if stability and nlp is not None and raw.success:
        n_neg, ev = nlp.stability(raw)
        stable = None if n_neg < 0 else n_neg == 0
    else:
        n_neg, ev, stable = -1, float("nan"), None
    L, F0 = scene.length, scene.force_unit
    branch = classify(x, y, phi)
    message = raw.status
    return Shape(
        s=np.linspace(0.0, L, n + 1), x=x * L, y=y * L, phi=phi, kappa=kappa_j * F0 * L * L,
        segment_angle=th.copy(), force=F * F0, pressure=p * F0 / L, chord=float(x[-1] * L),
        reaction=lam * F0, area=area * L * L, bending_energy=bend * F0 * L, action=action * F0 * L,
        converged=bool(raw.success), status=raw.status, message=message, iterations=raw.iterations,
        solve_time=raw.solve_time, stable=stable, unstable_directions=int(n_neg), stability_eigenvalue=ev,
        branch=branch, self_intersecting=self_intersects(x, y) if check_crossing else False,
        residuals={"first_integral": first_integral, "end_position": float(end_err), "torque": torque},
        segments=n, scheme=scheme, length=L, control=nd.control, scene=scene, raw=raw)


def initial_angles(initial, segments: int, length: float = 1.0) -> np.ndarray:
    """Segment angles (N,) from a user's initial guess.

    ``initial`` may be a :class:`Shape` (any resolution), an array of N segment
    angles, an array of node angles (N+1), or a callable phi(s) on [0, L].
    """
    mid = (np.arange(segments) + 0.5) / segments
    if isinstance(initial, Shape):
        if initial.segments == segments:
            return np.asarray(initial.segment_angle, float).copy()
        sm = (np.arange(initial.segments) + 0.5) / initial.segments
        return np.interp(mid, sm, initial.segment_angle)
    if callable(initial):
        th = np.asarray(initial(mid * length), dtype=float)
    else:
        th = np.asarray(initial, dtype=float)
        if th.ndim != 1 or th.size < 2:
            raise ValueError(f"initial must be a Shape, a callable phi(s) or a 1-D array of angles, got shape {th.shape}")
        if th.size != segments:
            src = (np.arange(th.size) + 0.5) / th.size if th.size != segments + 1 else np.linspace(0, 1, th.size)
            th = np.interp(mid, src, th)
    if th.shape != (segments,) or not np.all(np.isfinite(th)):
        raise ValueError("initial must give finite angles at the segment midpoints")
    return th


def arc_guess(nd: Scene, segments: int) -> np.ndarray:
    """A plain first-mode arc theta(s) = a cos(pi s) (plus clamp terms) with chord near the target."""
    mid = (np.arange(segments) + 0.5) / segments
    target = 0.6 if nd.chord is None else nd.chord
    # uniform-elastica chord for amplitude a: x(1) = 2E(m)/K(m) - 1, m = sin^2(a/2)
    from scipy.special import ellipe, ellipk
    grid = np.linspace(1e-3, math.radians(175), 400)
    mm = np.sin(grid / 2) ** 2
    chords = 2 * ellipe(mm) / ellipk(mm) - 1
    a = float(np.interp(-target, -chords, grid))
    th = a * np.cos(math.pi * mid)
    if nd.start == "clamped":
        th += (nd.start_angle - a) * (1 - mid) ** 2
    if nd.end == "clamped":
        th += (nd.end_angle + a) * mid ** 2
    return th


def solve(scene: Scene, segments: int = DEFAULT_SEGMENTS, *, initial=None, strict: bool = False,
          options: SolverOptions | None = None, stability: bool = True, tolerance: float | None = None,
          scheme: str = "midpoint") -> Shape:
    """Equilibrium margin of ``scene``.

    Parameters
    ----------
    scene : Scene
        Stiffness, loads and boundary conditions (any units).
    segments : int
        Number of straight segments N (>= 4); the result has N+1 nodes.  The
        midpoint scheme's shape error is O(N^-2).
    initial : Shape, callable or array, optional
        Start for IPOPT.  Without it, load-control solves search for the stable
        wing branch (:func:`wingopt.equilibria` lists all equilibria found);
        displacement control starts from a plain arc of the right chord.
    strict : bool
        Raise :class:`SolveError` instead of returning ``converged=False``.
    options : SolverOptions, optional
        IPOPT tolerance, iteration limit, verbosity.
    stability : bool
        Classify the solution by the reduced-Hessian inertia.
    tolerance : float, optional
        Target max shape error (relative to L): choose scheme and resolution
        automatically (see :func:`wingopt.accuracy.solve_to_tolerance`).
    scheme : {"midpoint", "richardson"}
        Discretisation: the second-order midpoint rule, or Richardson
        extrapolation of it on N and 2N (fourth order for smooth kappa).

    Returns
    -------
    Shape
    """
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a wingopt.Scene, got {type(scene).__name__}")
    if tolerance is not None:
        from .accuracy import solve_to_tolerance
        return solve_to_tolerance(scene, tolerance, initial=initial, strict=strict, options=options)
    segments = check_segments(segments)
    if scheme == "richardson":
        from .accuracy import solve_richardson
        return solve_richardson(scene, segments, initial=initial, strict=strict, options=options)
    if scheme != "midpoint":
        raise ValueError(f"scheme must be 'midpoint' or 'richardson', got {scheme!r}")
    options = options or SolverOptions()
    nd = scene.nondimensional()
    kappa_j = joint_stiffness(nd, segments)
    if initial is None and nd.control == "load":
        from .branches import find_wing
        shape = find_wing(scene, segments, options=options)
    else:
        spec = model_spec(nd, segments)
        nlp = get_nlp(spec, options)
        theta0 = arc_guess(nd, segments) if initial is None else initial_angles(initial, segments, scene.length)
        raw = nlp.solve(theta0, pack(nd, kappa_j))
        shape = make_shape(raw, nd, scene, kappa_j, stability=stability, nlp=nlp)
    if strict and not shape.converged:
        raise SolveError(f"IPOPT did not converge: {shape.message}")
    if strict and nd.control == "load" and initial is None and shape.branch != "wing":
        raise SolveError(shape.message)
    return shape
