"""Finding every equilibrium, and the stable wing among them (load control).

Under load control the wing is *not* the global minimum of the action: the
inverted rod (phi = pi) is lower, and naive minimisation from an arc lands on
it, on wound shapes or on straight states.  So the default solve does not
minimise from one start.  It enumerates equilibria, polishes each with IPOPT,
classifies each by the reduced-Hessian inertia, and returns the stable wing.

Enumeration
-----------
- **Pinned-pinned, p = 0** (the paper's main model): the first integral
  kappa phi' = -F y makes shooting one-dimensional in phi(0), and for the
  midpoint-segment scheme it is an explicit recursion (:func:`discrete_shoot`).
  A vectorised scan over many starting angles brackets every root of
  y_N(theta_0) = 0; Newton refines each to an exact discrete equilibrium,
  minima are confirmed by IPOPT, saddles are reported as saddles.
- **Other scenes** (clamped ends, pressure, veins): displacement control is robust for
  positive chords, so a continuation in the chord d from 0.97 L to 0.03 L traces
  the first-mode branch, F(d) comes out as the multiplier, and every crossing
  F(d) = F seeds a load-control polish.  The trivial straight and inverted
  states are added where they are equilibria.  Here IPOPT (a minimiser) does
  the polishing, so a saddle seed slides to a neighbouring minimum.  Without
  veins the two-constant discrete shooting of :mod:`.shooting` adds every root it
  brackets in (phi(0), mu), saddles included (every time in :func:`equilibria`;
  in :func:`find_wing` when the chord sweep finds no stable wing): under strong
  tension the upright equilibria are not on the sweep's branch.  A scene with
  veins continues the vein-free wing in the tensions instead (same rule): the
  wing the veins grew out of.

Every result is labelled by :mod:`.classify`: only a margin above its chord that
does not cross itself is a ``"wing"``, so a search that finds only loops or the
margin below the chord reports ``NO_WING`` and says what it found.
"""

from __future__ import annotations

import logging
import math
from dataclasses import replace
from itertools import accumulate

import numpy as np

from wingopt.discretisation.midpoint import joint_stiffness, pack
from wingopt.forward.assemble import (
    DEFAULT_SEGMENTS,
    arc_guess,
    check_segments,
    make_shape,
    model_spec,
)
from wingopt.forward.classify import (
    FLAT_HEIGHT,
    described,
    one_sided,
    search_status,
    upright,
)
from wingopt.forward.shooting import shooting_roots
from wingopt.model.scene import NondimensionalScene, Scene, as_scene, nondimensional_of
from wingopt.results.shape import Shape, segments_cross, self_intersects
from wingopt.results.status import SolverStatus, Status, succeeded
from wingopt.solvers import newton
from wingopt.solvers.ipopt import get_nlp
from wingopt.solvers.options import SolverOptions
from wingopt.solvers.scene_newton import polish as newton_polish
from wingopt.solvers.scene_newton import stability as dense_stability
from wingopt.solvers.stability import tridiagonal_inertia

__all__ = [
    "equilibria",
    "find_wing",
    "discrete_shoot",
    "search_status",
    "scan_stable_wing",
    "scan_single_wing",
    "tension_seed",
    "chord_crossings",
    "SWEEP_CHORDS",
]

log = logging.getLogger(__name__)


def discrete_shoot(kappa_j: np.ndarray, force: float, theta0, *, sensitivity: bool = True):
    """Shoot the pinned-pinned, p = 0 *discrete* equations from many starts at once.

    The midpoint-segment scheme's Euler-Lagrange equations with a pinned start
    are the explicit recursion (the discrete first integral with lam = 0)

        theta_j = theta_{j-1} - h F y_j / kappa_j,   y_{j+1} = y_j + h sin theta_j,

    so a root of y_N(theta_0) = 0 is an exact equilibrium of the discrete
    action -- stable or not.  The heights are carried as Y = y / h
    (theta_j = theta_{j-1} - h^2 F / kappa_j Y_j, Y_{j+1} = Y_j + sin theta_j),
    so a joint costs four numpy calls into preallocated buffers (and three more
    with ``sensitivity``).

    Parameters
    ----------
    kappa_j : ndarray, shape (N+1,)
        Joint stiffness (nondimensional).
    force : float
        Nondimensional force.
    theta0 : ndarray, shape (m,)
        Angles of the first segment.
    sensitivity : bool
        Also return x_N and d y_N / d theta_0 (else those two are None).

    Returns
    -------
    theta : ndarray, shape (N, m)
        Segment angles.
    x_end, y_end : ndarray, shape (m,)
    dy_end : ndarray, shape (m,)
        d y_N / d theta_0 (forward sensitivity, for Newton steps).

    Examples
    --------
    >>> import numpy as np
    >>> theta, x_end, y_end, dy_end = discrete_shoot(np.full(9, 0.1), 1.0, np.array([0.0, 0.5]))
    >>> theta.shape, float(y_end[0]), float(x_end[0])
    ((8, 2), 0.0, 1.0)
    """
    n = kappa_j.size - 1
    h = 1.0 / n
    ah = ((h * h * force) / kappa_j).tolist()
    th0 = np.array(theta0, dtype=float)
    out = np.empty((n, th0.size))
    out[0] = th0
    # (the scans' own angles: their sines are a table built at import, the same values)
    Y = _SCAN_SIN.copy() if theta0 is _SCAN_GRID else np.sin(th0)
    tmp = np.empty(Y.shape)
    multiply, subtract, sin, add = np.multiply, np.subtract, np.sin, np.add
    if sensitivity:
        c = np.cos(th0)
        X, dth, dY = c.copy(), np.ones_like(th0), c.copy()
    prev = out[0]
    for j in range(1, n):
        row = out[j]
        multiply(Y, ah[j], tmp)  # (the outputs passed by position: a little less parsing per call)
        subtract(prev, tmp, row)
        if sensitivity:
            dth = dth - ah[j] * dY
            c = np.cos(row)
            X += c
            dY += c * dth
        sin(row, tmp)
        add(Y, tmp, Y)
        prev = row
    Y *= h
    if not sensitivity:
        return out, None, Y, None
    return out, h * X, Y, h * dY


SCAN_ANGLES = 360
#: the scan's starting angles theta_0 in (0, pi) (a constant table, built at import)
_SCAN_GRID = np.linspace(0.0, math.pi, SCAN_ANGLES + 1)[1:-1]
_SCAN_SIN = np.sin(_SCAN_GRID)  # the first heights of every scan from _SCAN_GRID
_SCAN_SIN.flags.writeable = False


def scan_stable_wing(
    kappa_j: np.ndarray, force: float, n_angles: int = SCAN_ANGLES, *, checked: bool = True
):
    """Segment angles (N,) near the stable wing of the pinned-pinned p = 0 load-control scheme, or None.

    The fast branch search of accuracy-driven first solves: one vectorised
    discrete-shooting scan over theta_0 in (0, pi) brackets every root of
    y_N(theta_0) = 0; each bracket gives a start by linear interpolation of the
    two scanned angle profiles (accurate to the square of the scan spacing,
    close enough for Newton).  Each candidate is labelled (wing or not) and
    classified by the analytic reduced-Hessian inertia at that start; the
    stable wing of lowest action is returned (ties on self-crossing broken as
    :func:`find_wing` does, the crossing test only run on candidates turning by
    more than pi).  None when no candidate is a stable wing: the caller then
    runs the full search, which reports saddles and missing wings.

    With ``checked=False`` a single candidate on one side of its chord is returned without
    its area, crossing and stability tests (there is no other to choose from): for a caller
    that solves from it and labels and classifies what it solved, and declines as this
    function would when that is not a stable wing.
    """
    n = kappa_j.size - 1
    h = 1.0 / n
    grid = _SCAN_GRID if n_angles == SCAN_ANGLES else np.linspace(0.0, math.pi, n_angles + 1)[1:-1]
    out, _, y_end, _ = discrete_shoot(kappa_j, force, grid, sensitivity=False)
    sign = np.sign(y_end)
    idx = (sign[:-1] * sign[1:] < 0.0).nonzero()[0]
    if idx.size == 0:
        return None
    ya, yb = y_end[idx], y_end[idx + 1]
    w = ya / (ya - yb)
    starts = out[:, idx] * (1 - w) + out[:, idx + 1] * w  # (N, k)
    sin_s = np.sin(starts)
    ys = (h * sin_s).cumsum(axis=0)
    top, bottom = ys.max(axis=0), ys.min(axis=0)
    wing = one_sided(top, bottom) & (np.maximum(np.abs(top), np.abs(bottom)) > FLAT_HEIGHT)
    if not wing.any():
        return None
    if not checked and wing.sum() == 1:
        return starts[:, wing.nonzero()[0][0]].copy()
    cos_s = np.cos(starts)
    xs_all = (h * cos_s).cumsum(axis=0)
    # the area's sign and the crossing test of classify (a wing is above its chord, not looped)
    area = 0.5 * h * ((cos_s[1:] * ys[:-1]).sum(axis=0) - (sin_s[1:] * xs_all[:-1]).sum(axis=0))
    for j in wing.nonzero()[0].tolist():
        th = starts[:, j]
        if area[j] <= 0 or (
            th.max() - th.min() >= math.pi - 1e-12
            and segments_cross(
                np.concatenate(([0.0], xs_all[:, j])), np.concatenate(([0.0], ys[:, j]))
            )
        ):
            wing[j] = False
    if not wing.any():
        return None
    kin = kappa_j[1:n] * n
    const = np.zeros(n)
    const[1:] += kin
    const[:-1] += kin
    cand = wing.nonzero()[0]
    c = cos_s[:, cand]  # (N, candidates)
    off = -kin
    stable = [
        i
        for i in range(cand.size)
        if tridiagonal_inertia(const - force * h * c[:, i], off, (h * c[:, i])[None, :]) == 0
    ]
    if not stable:
        return None
    if len(stable) == 1:
        return starts[:, cand[stable[0]]].copy()
    actions = 0.5 * (kin @ np.diff(starts[:, cand[stable]], axis=0) ** 2) + force * h * c[
        :, stable
    ].sum(axis=0)
    best = sorted(zip(actions.tolist(), cand[stable].tolist()))
    if len(best) > 1:  # several stable wings: a margin that crosses itself ranks last

        def crossing(j):
            th = starts[:, j]
            if np.max(th) - np.min(th) < math.pi:
                return False
            xs = np.concatenate([[0.0], np.cumsum(h * np.cos(th))])
            return self_intersects(xs, np.concatenate([[0.0], ys[:, j]]))

        best.sort(key=lambda aj: (crossing(aj[1]), aj[0]))
    return starts[:, best[0][1]].copy()


def scan_single_wing(kappa_j: np.ndarray, force: float, n_angles: int = SCAN_ANGLES):
    """Segment angles (N,) near the one root of the scan of :func:`scan_stable_wing`, or None.

    The same scan, for a coarse level: when it brackets exactly one root of y_N(theta_0) = 0
    and that start lies on one side of its chord, the start (unchecked otherwise, like a single
    candidate of ``scan_stable_wing(..., checked=False)``); else None, and the caller scans
    finer, where several roots are told apart.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.discretisation import joint_stiffness
    >>> import wingopt
    >>> nd = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.06)).nondimensional()
    >>> start = scan_single_wing(joint_stiffness(nd, 16), 1.0)
    >>> start.shape, round(float(np.degrees(start[0])))
    ((16,), 110)
    """
    n = kappa_j.size - 1
    grid = _SCAN_GRID if n_angles == SCAN_ANGLES else np.linspace(0.0, math.pi, n_angles + 1)[1:-1]
    out, _, y_end, _ = discrete_shoot(kappa_j, force, grid, sensitivity=False)
    sign = np.sign(y_end)
    prod = sign[:-1] * sign[1:]  # -1 at a sign change, else 0 or 1 (NaN next to a NaN height)
    two = np.abs(prod) - prod  # 2 at a sign change, else 0 (or NaN)
    # twice the number of sign changes, exactly (a sum of small integers), unless a height is NaN
    twice = float(np.add.reduce(two))
    if twice == twice:
        if twice != 2.0:
            return None
        # the one sign change: 2 i is the (exact) sum of 2 j over it
        i = int(np.add.reduce(two * np.arange(two.size, dtype=float))) // 2
    else:
        idx = (prod < 0.0).nonzero()[0]
        if idx.size != 1:
            return None
        i = int(idx[0])
    ya, yb = float(y_end[i]), float(y_end[i + 1])
    w = ya / (ya - yb)
    start = out[:, i] * (1 - w) + out[:, i + 1] * w
    # the heights as ndarray.cumsum has them (a running sum) and their extremes, in plain floats
    # (NaN once one is NaN: its last height, as max and min of the array would give it)
    ys = list(accumulate(((1.0 / n) * np.sin(start)).tolist()))
    top, bottom = (max(ys), min(ys)) if ys[-1] == ys[-1] else (math.nan, math.nan)
    if not (one_sided(top, bottom) and max(abs(top), abs(bottom)) > FLAT_HEIGHT):
        return None
    return start


def _pinned_roots(nd: NondimensionalScene, segments: int, phi_max: float, n_angles: int):
    """Segment angles (N, k) of every root of y_N(theta_0) = 0 for theta_0 in (0, phi_max)."""
    kappa_j = joint_stiffness(nd, segments)
    grid = (
        np.linspace(0.0, phi_max, n_angles + 1)[1:-1]
        if phi_max >= math.pi
        else np.linspace(0.0, phi_max, n_angles + 1)[1:]
    )
    _, _, y_end, _ = discrete_shoot(kappa_j, nd.force, grid)
    sign = np.sign(y_end)
    idx = np.nonzero(sign[:-1] * sign[1:] < 0.0)[0]
    if idx.size == 0:
        return np.zeros((segments, 0))
    a, b = grid[idx], grid[idx + 1]
    ya, yb = y_end[idx], y_end[idx + 1]
    r = a - ya * (b - a) / (yb - ya)
    for _ in range(60):  # safeguarded Newton, vectorised over the brackets
        theta, _, yr, dyr = discrete_shoot(kappa_j, nd.force, r)
        if np.all(np.abs(yr) < 1e-15):
            break
        left = np.sign(yr) == np.sign(ya)
        a, ya = np.where(left, r, a), np.where(left, yr, ya)
        b, yb = np.where(left, b, r), np.where(left, yb, yr)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = r - yr / dyr
        bisect = 0.5 * (a + b)
        ok = np.isfinite(newton) & (newton > np.minimum(a, b)) & (newton < np.maximum(a, b))
        r = np.where(ok, newton, bisect)
    theta, _, _, _ = discrete_shoot(kappa_j, nd.force, r)
    return theta


def _pinned_equilibria(
    scene: Scene,
    nd: NondimensionalScene,
    segments: int,
    options: SolverOptions,
    phi_max,
    n_angles,
    polish: str = "ipopt",
):
    """Every pinned-pinned p = 0 equilibrium in the scan range.

    ``polish="ipopt"``: minima are confirmed by IPOPT and classified with its
    Hessian.  ``polish="newton"``: the exact roots are checked against the
    analytic KKT residual and classified with the analytic Hessian
    (:mod:`wingopt.newton`), with no solver build.
    """
    kappa_j = joint_stiffness(nd, segments)
    params = pack(nd, kappa_j)
    shapes = []
    roots = _pinned_roots(nd, segments, phi_max, n_angles)
    spec = model_spec(nd, segments)
    nlp = get_nlp(spec, options) if polish == "ipopt" else None
    for j in range(roots.shape[1]):
        # an exact root: pinned-pinned, so lam = 0; nodes by cumulative sums
        raw = newton.raw_from_angles(
            spec, roots[:, j], params, np.zeros(1), status=SolverStatus.DISCRETE_SHOOTING_ROOT
        )
        if nlp is None:
            sh = make_shape(raw, nd, scene, kappa_j, stability=False)
            if raw.success:
                n_neg, ev = newton.stability(raw)
                sh = replace(
                    sh,
                    stable=None if n_neg < 0 else n_neg == 0,
                    unstable_directions=n_neg,
                    stability_eigenvalue=ev,
                )
            sh = replace(
                sh,
                message="equilibrium from the exact discrete shooting, classified by the "
                "analytic reduced Hessian",
            )
            shapes.append(sh)
            continue
        sh = make_shape(raw, nd, scene, kappa_j, nlp=nlp)
        if sh.stable:
            polished = nlp.solve(roots[:, j], params)  # a minimum: IPOPT must stay and confirm it
            if polished.success and np.max(np.abs(polished.theta - roots[:, j])) < 1e-6:
                sh = make_shape(polished, nd, scene, kappa_j, nlp=nlp)
            else:
                sh = replace(
                    sh,
                    message=f"equilibrium from the exact discrete shooting; IPOPT's "
                    f"confirmation ended with {polished.status}",
                )
        else:
            sh = replace(
                sh,
                message="equilibrium from the exact discrete shooting (a saddle of the "
                "action, so IPOPT, a minimiser, would leave it)",
            )
        shapes.append(sh)
    return shapes


#: the chord sweep of the branch search for scenes other than pinned-pinned p = 0 (units of L)
SWEEP_CHORDS = np.linspace(0.97, 0.03, 32)


def chord_crossings(chords, forces, thetas, force: float, linked=None) -> list:
    """Seeds where the sweep's force F(d) crosses ``force`` between neighbouring chords.

    Parameters
    ----------
    chords : sequence of float, length n
        The chords d of the sweep, in order.
    forces : sequence of float, length n
        F(d), the multiplier of the chord constraint at each chord.
    thetas : sequence of ndarray, length n
        The segment angles at each chord, shape (N,).
    force : float
        The load-control force (all nondimensional).
    linked : sequence of bool, length n - 1, optional
        Whether chords i and i + 1 may bracket a crossing (both solved, on one branch); default all.

    Returns
    -------
    list of (float, ndarray)
        The chord and the segment angles interpolated linearly to F(d) = ``force``.
    """
    seeds = []
    for i in range(len(chords) - 1):
        if linked is not None and not linked[i]:
            continue
        g0, g1 = forces[i] - force, forces[i + 1] - force
        if g0 == 0 or g0 * g1 < 0:
            w = g0 / (g0 - g1) if g0 != g1 else 0.0
            seeds.append(
                ((1 - w) * chords[i] + w * chords[i + 1], (1 - w) * thetas[i] + w * thetas[i + 1])
            )
    return seeds


def _sweep_seeds(nd: NondimensionalScene, segments: int, options: SolverOptions, chords=None):
    """Seeds from a displacement-control continuation in the chord (any boundary conditions)."""
    chords = SWEEP_CHORDS if chords is None else np.asarray(chords)
    nd_d = nd.replace(chord=float(chords[0]))
    nlp_d = get_nlp(model_spec(nd_d, segments), options)
    kappa_j = joint_stiffness(nd, segments)
    theta = arc_guess(nd_d, segments)
    path = []
    for d in chords:
        raw = nlp_d.solve(theta, pack(nd.replace(chord=float(d)), kappa_j))
        if not raw.success:
            log.debug("chord sweep stopped at d=%.3f: %s", d, raw.status)
            break
        theta = raw.theta
        path.append((float(d), raw.force, raw.theta.copy()))
    seeds = chord_crossings(
        [p[0] for p in path], [p[1] for p in path], [p[2] for p in path], nd.force
    )
    return seeds, path


VEIN_STEPS = 8  # tension continuation of a vein scene: steps from the vein-free wing


def tension_seed(
    scene: Scene,
    segments: int,
    options: SolverOptions | None = None,
    *,
    nd: NondimensionalScene | None = None,
):
    """Segment angles from a continuation in the veins' tensions (0 to 1 of them) from the vein-free wing, or None.

    The second seed of a vein scene's branch search, beside the chord sweep: it follows the
    wing the veins grew out of, and stops (None) where that branch folds or leaves the wing.

    Parameters
    ----------
    scene : Scene
        A load-control scene with veins.
    segments : int
        Resolution N.
    options : SolverOptions, optional
    nd : NondimensionalScene, optional
        ``scene.nondimensional()``, when the caller has it.

    Returns
    -------
    ndarray, shape (N,), or None
    """
    options = options or SolverOptions()
    nd = nondimensional_of(scene, nd)
    free = find_wing(scene.replace(veins=()), segments, options)
    if not (free.success and free.stable and free.branch == "wing"):
        return None
    nlp = get_nlp(model_spec(nd, segments), options)
    kappa_j = joint_stiffness(nd, segments)
    theta = free.segment_angle
    for frac in np.linspace(0.0, 1.0, VEIN_STEPS + 1)[1:]:
        step = nd.replace(veins=tuple(replace(v, tension=frac * v.tension) for v in nd.veins))
        raw = nlp.solve(theta, pack(step, kappa_j))
        if (
            not raw.success
            or make_shape(raw, step, scene, kappa_j, stability=False).branch != "wing"
        ):
            log.debug("tension continuation stopped at %.3g of the tensions: %s", frac, raw.status)
            return None
        theta = raw.theta
    return theta


def _polish(
    scene: Scene,
    nd: NondimensionalScene,
    segments: int,
    seeds,
    options: SolverOptions,
    stability=True,
):
    nlp = get_nlp(model_spec(nd, segments), options)
    kappa_j = joint_stiffness(nd, segments)
    params = pack(nd, kappa_j)
    shapes = []
    for theta0 in seeds:
        raw = nlp.solve(theta0, params)
        shapes.append(make_shape(raw, nd, scene, kappa_j, stability=stability, nlp=nlp))
    return shapes


def _dedupe(shapes, tol=1e-6):
    kept = []
    for sh in shapes:
        if not sh.success:
            continue
        if any(
            np.max(np.abs(sh.segment_angle - k.segment_angle))
            < tol * max(1.0, np.max(np.abs(k.segment_angle)))
            or (np.max(np.abs(sh.x - k.x)) + np.max(np.abs(sh.y - k.y)) < 1e-7 * sh.length)
            for k in kept
        ):
            continue
        kept.append(sh)
    return kept


def equilibria(
    scene: Scene,
    segments: int = DEFAULT_SEGMENTS,
    *,
    max_angle: float = math.pi,
    angles: int = 720,
    options: SolverOptions | None = None,
    include_trivial: bool = True,
) -> list:
    """Every equilibrium found for a load-control scene, sorted by action.

    Parameters
    ----------
    scene : Scene
        A load-control scene (``chord=None``).
    segments : int
        Resolution of the polished solutions.
    max_angle : float
        Pinned-pinned p = 0: scan phi(0) in (0, max_angle).  The default pi is
        exhaustive up to the scan resolution: the shooting ODE is invariant
        under phi -> phi + 2 pi and under the mirror image phi -> -phi, y -> -y,
        so every other start repeats a shape found here (mirror images are not
        listed twice).
    angles : int
        Number of scan angles.
    include_trivial : bool
        Add the straight and inverted rods where they are equilibria.

    Notes
    -----
    Scenes other than pinned-pinned p = 0: the chord sweep's crossings polished by IPOPT
    and, without veins, every root of the two-constant discrete shooting
    (:func:`~wingopt.forward.shooting.shooting_roots`, from 60 x 25 starts in phi(0) and mu):
    saddles, loops and the margin below the chord included, each labelled by
    :func:`~wingopt.forward.classify.classify`.

    Returns
    -------
    list of Shape
        Each with ``branch``, ``stable``, ``unstable_directions`` and ``action``.

    Examples
    --------
    >>> import wingopt
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> found = wingopt.equilibria(wingopt.Scene(stiffness=k, force=1.0), 100)
    >>> [(sh.branch, sh.stable) for sh in found]
    [('inverted', True), ('wing', True), ('straight', False)]
    """
    scene = as_scene("scene", scene)
    if scene.control != "load":
        raise ValueError(
            "equilibria needs a load-control scene (chord=None); under displacement "
            "control the chord is prescribed and the solve is unique on the wing branch"
        )
    segments = check_segments(segments)
    options = options or SolverOptions()
    nd = scene.nondimensional()
    if nd.pinned_pinned and nd.pressure == 0 and not nd.veins:
        found = _pinned_equilibria(scene, nd, segments, options, max_angle, angles)
    else:
        found = _found([], scene, nd, segments, options, "ipopt", complete=True)
    seeds = []
    if include_trivial:
        n = segments
        if nd.pressure == 0 and all(
            getattr(nd, e) == "pinned" or getattr(nd, e + "_angle") == 0 for e in ("start", "end")
        ):
            seeds.append(np.zeros(n))
        if nd.pinned_pinned and nd.pressure == 0:
            seeds.append(np.full(n, math.pi))
    shapes = _dedupe(found + _polish(scene, nd, segments, seeds, options))
    shapes.sort(key=lambda sh: sh.action)
    return shapes


def restated(shape: Shape, status: Status, message: str) -> Shape:
    """``shape`` with this status, its ``success`` (a function of the status) and message."""
    return replace(shape, status=status, success=succeeded(status), message=message)


def _shooting_equilibria(scene: Scene, nd: NondimensionalScene, segments: int) -> list:
    """Every equilibrium of the two-constant discrete shooting (:mod:`.shooting`), polished by
    Newton on the first-integral equations and classified by the dense reduced Hessian."""
    roots = shooting_roots(nd, segments)
    if roots.shape[1] == 0:
        return []
    kappa_j = joint_stiffness(nd, segments)
    spec, params = model_spec(nd, segments), pack(nd, kappa_j)
    k = roots.shape[1]
    done = newton_polish([spec] * k, [roots[:, j] for j in range(k)], [params] * k, check=False)
    shapes = []
    for raw in done.raws:
        if not raw.success:
            continue
        sh = make_shape(raw, nd, scene, kappa_j, stability=False)
        n_neg, ev = dense_stability(raw)
        shapes.append(
            replace(
                sh,
                stable=None if n_neg < 0 else n_neg == 0,
                unstable_directions=int(n_neg),
                stability_eigenvalue=ev,
                message=f"{raw.status}: {sh.branch} equilibrium from the two-constant discrete "
                "shooting, classified by the reduced Hessian",
            )
        )
    return shapes


def _found(
    shapes, scene: Scene, nd: NondimensionalScene, segments: int, options, polish, *, complete: bool
):
    """The equilibria a branch search finds (deduplicated, converged ones only).

    Pinned-pinned p = 0 without veins: the exact discrete shooting in phi(0).  Otherwise the
    chord sweep's crossings polished by IPOPT, with veins the tension continuation, and
    without veins the two-constant discrete shooting -- always when ``complete``
    (:func:`equilibria`), else only where the sweep found no stable wing.
    """
    nondimensional_of(scene, nd)
    if nd.pinned_pinned and nd.pressure == 0 and not nd.veins:
        return _dedupe(
            shapes + _pinned_equilibria(scene, nd, segments, options, math.pi, 360, polish=polish)
        )
    found = _dedupe(
        shapes
        + _polish(
            scene, nd, segments, [th for _, th in _sweep_seeds(nd, segments, options)[0]], options
        )
    )
    if nd.veins and (complete or not any(sh.branch == "wing" and sh.stable for sh in found)):
        seed = tension_seed(scene, segments, options, nd=nd)  # the wing the veins grew out of
        if seed is not None:
            found = _dedupe(found + _polish(scene, nd, segments, [seed], options))
    if not nd.veins and (complete or not any(sh.branch == "wing" and sh.stable for sh in found)):
        found = _dedupe(found + _shooting_equilibria(scene, nd, segments))
    return found


def _fallback_rank(sh: Shape):
    """Order of the equilibria a search without a wing returns: an upright margin first (it is
    what the wing became), then the straight and inverted rods, then the other margins, the
    margin below the chord (the mirror side) last; stable before unstable, then by action."""
    if upright(sh) or (sh.branch == "looped" and sh.area > 0):
        kind = 0
    elif sh.branch in ("straight", "inverted"):
        kind = 1
    elif sh.branch != "below":
        kind = 2
    else:  # the mirror side: only when nothing else was found
        kind = 3
    return (kind, not sh.stable, *_tie(sh))


def _tie(sh: Shape) -> tuple:
    """Action to 10 digits, then the larger phi(0): the order of equilibria whose actions tie
    (a mirror pair s -> 1 - s of a symmetric kappa) does not turn on round-off, so every level
    of a Richardson or tolerance solve picks the same one."""
    return (round(sh.action, 10), -float(sh.phi[0]))


def _others(shapes, best) -> str:
    """A summary of the other equilibria found, by branch and stability."""
    counts = {}
    for sh in shapes:
        if sh is best:
            continue
        key = f"{'stable' if sh.stable else 'unstable'} {sh.branch}"
        counts[key] = counts.get(key, 0) + 1
    if not counts:
        return ""
    return (
        "; also found: "
        + ", ".join(f"{n} {k}" for k, n in sorted(counts.items()))
        + " (see wingopt.equilibria())"
    )


def find_wing(
    scene: Scene,
    segments: int,
    options: SolverOptions | None = None,
    polish: str = "ipopt",
    *,
    nd: NondimensionalScene | None = None,
) -> Shape:
    """The stable wing of a load-control scene, with a status and message saying what was found.

    ``SUCCESS``: the stable wing (of lowest action, if several).  ``NO_STABLE_WING``: the
    wings found are all saddles; the one with fewest unstable directions is returned.
    ``NO_WING``: no equilibrium found is a wing (:func:`~.classify.classify`); an upright
    margin is returned before the straight or inverted rod, the margin below the chord
    (the mirror side) only when nothing else was found.  ``polish`` ("ipopt" or "newton")
    only matters for the pinned-pinned p = 0 model; see :func:`_pinned_equilibria`.  ``nd``
    is ``scene.nondimensional()`` when the caller has it.
    """
    options = options or SolverOptions()
    nd = nondimensional_of(scene, nd)
    shapes = _found([], scene, nd, segments, options, polish, complete=False)
    wings = [sh for sh in shapes if sh.branch == "wing"]
    stable = sorted([sh for sh in wings if sh.stable], key=_tie)
    if stable:
        best = stable[0]
        return restated(
            best,
            Status.SUCCESS,
            f"{best.solver_status}: stable wing branch"
            + (f" ({len(stable)} stable wings; lowest action returned)" if len(stable) > 1 else "")
            + _others(shapes, best),
        )
    if wings:
        best = sorted(wings, key=lambda sh: (sh.unstable_directions, *_tie(sh)))[0]
        log.warning("no stable wing for %s at F=%g", scene.stiffness.name, scene.force)
        return restated(
            best,
            Status.NO_STABLE_WING,
            f"{best.solver_status}: no stable wing at this load; returning a wing equilibrium that "
            f"is a saddle ({best.unstable_directions} unstable direction(s)); "
            f"{sum(upright(sh) for sh in shapes)} upright equilibria found, none stable"
            + _others(shapes, best),
        )
    # no wing at all: below buckling, or the load destroyed the branch
    if not any(sh.branch == "straight" for sh in shapes):
        shapes = _dedupe(shapes + _polish(scene, nd, segments, [np.zeros(segments)], options))
    if not shapes:
        failed = _polish(scene, nd, segments, [arc_guess(nd, segments)], options)[0]
        if not failed.converged:
            return restated(
                failed,
                failed.status,
                f"{failed.solver_status}: the branch search found no equilibrium",
            )
        shapes = [failed]
    best = sorted(shapes, key=_fallback_rank)[0]
    return restated(
        best,
        Status.NO_WING,
        f"{best.solver_status}: no wing branch at this load (below the buckling load, or the load "
        f"destroyed the branch); returning the {'stable' if best.stable else 'unstable'} "
        f"{best.branch} equilibrium: {described(best.branch)}" + _others(shapes, best),
    )
