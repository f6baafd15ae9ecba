"""The midpoint-segment discretisation on a joint grid s_j = j/N (nondimensional).

Joint stiffness, node angles, bending moments and the exact discrete first integral:
the one home of these equations for the IPOPT model, Newton, the branch search and inference.
"""

from __future__ import annotations

import numbers

import numpy as np

from ..caches import cache_dict
from ..model.scene import NondimensionalScene, Scene, checked_nd, checked_scene
from .kinematics import Parameters

__all__ = [
    "joint_stiffness",
    "scene_joint_stiffness",
    "clear_joint_cache",
    "pack",
    "node_angles",
    "moments",
    "first_integral_residual",
    "joint_moment",
    "vein_segments",
    "vein_loads",
    "vein_moment",
    "vein_energy",
]


def joint_stiffness(nd: NondimensionalScene, segments: int) -> np.ndarray:
    """kappa at the joints s_j = j/N, shape (N+1,), validated (finite, > 0).

    For a smooth profile this is kappa(s_j).  When the profile declares
    breakpoints (jumps or kinks), each joint gets the harmonic mean of kappa over
    its dual cell [s_j - h/2, s_j + h/2]: the moment kappa phi' is continuous
    across a jump, so this keeps the scheme second order wherever the jumps fall.

    Examples
    --------
    >>> import wingopt
    >>> from wingopt.discretisation import joint_stiffness
    >>> scene = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.05), force=1.0)
    >>> kj = joint_stiffness(scene.nondimensional(), 10)
    >>> kj.shape, float(kj.min()), float(kj.max())
    ((11,), 0.05, 0.05)
    """
    checked_nd("nd", nd)
    return _unit_joint_stiffness(nd.stiffness, segments)


def grid(stop: float, num: int) -> np.ndarray:
    """``np.linspace(0.0, stop, num)`` to the last bit, without its generic set-up (``num >= 2``).

    linspace computes ``arange(num) * (stop / (num - 1)) + 0.0`` and sets the last point to
    ``stop``; adding 0.0 to these non-negative values changes nothing.  A step that underflows
    to 0 (linspace's special case) is left to linspace.

    Examples
    --------
    >>> import numpy as np
    >>> bool(all((grid(L, n) == np.linspace(0.0, L, n)).all() for L in (1.0, 0.7) for n in (2, 9, 401)))
    True
    """
    stop = float(stop)
    step = stop / (num - 1) if num >= 2 else 0.0
    if not step > 0.0:
        return np.linspace(0.0, stop, num)
    y = np.arange(num, dtype=float)
    y *= step
    y[-1] = stop
    return y


def _unit_joint_stiffness(stiffness, segments: int) -> np.ndarray:
    """:func:`joint_stiffness` of a nondimensional ``stiffness`` (length 1)."""
    # checked between the joints too, so a negative dip is not hidden by the grid: one evaluation on
    # the grid of spacing h / 4 serves both (its every 4th point is s_j = j / N to the last bit)
    k = stiffness.validated(grid(1.0, 4 * segments + 1))[::4].copy()
    if not stiffness.breakpoints:
        return k
    bps = np.asarray(stiffness.breakpoints, dtype=float)
    h = 1.0 / segments
    cells = np.clip(np.concatenate([[0.0], (np.arange(segments) + 0.5) * h, [1.0]]), 0.0, 1.0)
    edges = np.unique(np.concatenate([cells, bps]))
    owner = np.searchsorted(cells, edges[:-1], side="right") - 1  # dual cell of each piece
    gx, gw = np.polynomial.legendre.leggauss(4)
    a, b = edges[:-1, None], edges[1:, None]
    pts = 0.5 * (a + b) + 0.5 * (b - a) * gx
    inv = np.sum(0.5 * (b - a) * gw / stiffness.validated(pts.ravel()).reshape(pts.shape), axis=1)
    integral = np.bincount(owner, weights=inv, minlength=segments + 1)
    return np.diff(cells) / integral


_JOINT_CACHE: dict = cache_dict()


#: where the cache key samples a profile (in units of its length): the 65 points of the tolerance
#: solves' N plan, so that a first solve's plan samples serve as its key (a constant table)
PROBE_POINTS = grid(1.0, 65)
PROBE_POINTS.flags.writeable = False


def scene_joint_stiffness(scene: Scene, segments, probe=None):
    """``joint_stiffness(scene.nondimensional(), segments)``, cached per profile, length and N.

    The nondimensional stiffness is kappa(s L) / (F L^2) and the harmonic
    dual-cell means are linear in kappa, so the samples for F = 1 serve every
    force: a load sweep evaluates the user's profile once per resolution.  The
    key holds kappa at fixed points too (``probe``: the bytes of kappa at
    ``PROBE_POINTS * length``, evaluated here unless the caller has them), so a
    profile whose callable is changed in place is sampled again.

    ``segments`` may be an int (returns an array of shape (N+1,)) or a tuple
    of ints (returns a list, one array per resolution, with one probe).

    Examples
    --------
    >>> import wingopt
    >>> scene = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.05), force=2.0)
    >>> scene_joint_stiffness(scene, 4)                       # kappa / (F L^2)
    array([0.025, 0.025, 0.025, 0.025, 0.025])
    >>> [k.size for k in scene_joint_stiffness(scene, (4, 8))]
    [5, 9]
    """
    k = checked_scene("scene", scene).stiffness
    if probe is None:
        probe = np.asarray(k.function(PROBE_POINTS * k.length), dtype=float).tobytes()
    if not isinstance(segments, (int, np.integer)):
        ms = [int(m) for m in segments]
        top = max(ms)
        if not k.breakpoints and all(top % m == 0 for m in ms):
            # smooth profile, nested grids: one evaluation on the finest grid serves every level
            try:
                missing = (k, scene.length, top, probe) not in _JOINT_CACHE
            except TypeError:
                missing = False
            if missing:
                if scene.force_unit == 1.0:
                    # F = 1: the finest level's samples as the int path caches them (x / 1 * 1 is x),
                    # each level cached and returned as the look-ups below would find it
                    length = scene.length
                    base = _sampled(scene, k, top, (k, length, top, probe))
                    setdefault, out = _JOINT_CACHE.setdefault, []
                    for m in ms:
                        got = (
                            base
                            if m == top
                            else setdefault((k, length, m, probe), base[:: top // m].copy())
                        )
                        out.append(got / 1.0)
                    return out
                else:
                    base = scene_joint_stiffness(scene, top, probe) * scene.force_unit
                for m in ms:
                    if m != top:  # (the int path cached the finest level itself)
                        _JOINT_CACHE.setdefault(
                            (k, scene.length, m, probe), base[:: top // m].copy()
                        )
        # the cached levels looked up here (as the int path does), the others by the int path
        length, unit, get = scene.length, scene.force_unit, _JOINT_CACHE.get
        out = []
        for m in ms:
            try:
                base = get((k, length, m, probe))
            except TypeError:
                base = None
            out.append(scene_joint_stiffness(scene, m, probe) if base is None else base / unit)
        return out
    key = (k, scene.length, segments, probe)
    try:
        base = _JOINT_CACHE.get(key)
    except TypeError:  # an unhashable profile: no caching
        return joint_stiffness(scene.nondimensional(), segments)
    if base is None:
        base = _sampled(scene, k, segments, key)
    return base / scene.force_unit


def _sampled(scene: Scene, k, segments: int, key) -> np.ndarray:
    """The joint stiffness of ``scene`` for F = 1 on N = ``segments``, sampled and cached under ``key``."""
    if scene.length == 1.0:  # in units L = 1, F0 = 1 the profile is the scene's own
        base = _unit_joint_stiffness(k, segments)
    else:
        unit = scene if scene.force == 1.0 else scene.replace(force=1.0)  # F = 1: already so
        base = joint_stiffness(unit.nondimensional(), segments)
    if len(_JOINT_CACHE) > 256:
        _JOINT_CACHE.clear()
    _JOINT_CACHE[key] = base
    return base


def pack(nd: NondimensionalScene, kappa_j: np.ndarray, force: float | None = None) -> np.ndarray:
    """The numeric parameter vector of a nondimensional scene (:meth:`wingopt.discretisation.Parameters.pack`).

    Parameters
    ----------
    nd : NondimensionalScene
        ``scene.nondimensional()``.
    kappa_j : ndarray, shape (N + 1,)
        Joint stiffness (:func:`joint_stiffness`).
    force : float, optional
        Instead of the scene's force.

    Returns
    -------
    ndarray, shape (N + 6 + 4 V,)
        kappa_j, F, p, d, the clamp angles, then (w, b_x, b_y, t) per vein.

    Examples
    --------
    >>> import wingopt
    >>> nd = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.05), force=2.0, pressure=1.0).nondimensional()
    >>> pack(nd, joint_stiffness(nd, 4))
    array([0.025, 0.025, 0.025, 0.025, 0.025, 1.   , 0.5  , 0.   , 0.   , 0.   ])
    """
    tail = vein_loads(nd, kappa_j.shape[0] - 1)[:, 1:] if checked_nd("nd", nd).veins else ()
    return Parameters.pack(
        kappa_j,
        nd.force if force is None else force,
        nd.pressure,
        nd.chord,
        nd.start_angle,
        nd.end_angle,
        tail,
    )


def vein_segments(nd: NondimensionalScene, segments: int) -> list:
    """Per vein of the nondimensional scene, (k, w): its junction s_v = (k + w) h on segment k, 0 <= w < 1.

    A junction within 1e-9 of a node is put on it (w = 0), so a vein at s_v = k h acts at node k.
    """
    out = []
    for v in checked_nd("nd", nd).veins:
        u = v.s * segments
        k = min(int(np.floor(u + 1e-9)), segments - 1)
        out.append((k, max(u - k, 0.0)))
    return out


def vein_loads(nd: NondimensionalScene, segments: int) -> np.ndarray:
    """The veins of a nondimensional scene on N segments, shape (V, 5): columns (k, w, b_x, b_y, t)."""
    rows = [
        (k, w, v.anchor[0], v.anchor[1], v.tension)
        for (k, w), v in zip(vein_segments(nd, segments), nd.veins)
    ]
    return np.array(rows, dtype=float).reshape(len(rows), 5)


def _vein_points(x, y, loads):
    """Junctions r_v (V,), (V,) and forces f = -t (r_v - b) / |r_v - b| (V,), (V,) of ``loads`` (V, 5)."""
    k = loads[:, 0].astype(int)
    w = loads[:, 1]
    xv = (1 - w) * x[k] + w * x[k + 1]
    yv = (1 - w) * y[k] + w * y[k + 1]
    dx, dy = xv - loads[:, 2], yv - loads[:, 3]
    dist = np.hypot(dx, dy)
    with np.errstate(divide="ignore", invalid="ignore"):
        fx = np.where(dist > 0, -loads[:, 4] * dx / dist, 0.0)
        fy = np.where(dist > 0, -loads[:, 4] * dy / dist, 0.0)
    return xv, yv, fx, fy, dist


def vein_moment(x, y, loads) -> np.ndarray:
    """The veins' share of the bending moment at the joints 0..N, shape (N+1,).

    The discrete first integral of the vein term t |r_v - b| (junction on segment k):
    ``V_j = (f_x y_v - f_y x_v) + [j <= k] ((x_v - x_j) f_y - (y_v - y_j) f_x)``, so that
    ``m_j = m_0 - F y_j + lam x_j + p G_j + V_j`` (V_0 = 0; it is continuous where the
    junction passes a joint, its slope jumps).

    Parameters
    ----------
    x, y : ndarray, shape (N+1,)
        Node positions.
    loads : ndarray, shape (V, 5)
        :func:`vein_loads`.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    out = np.zeros(x.shape[0])
    if loads.shape[0] == 0:
        return out
    xv, yv, fx, fy, _ = _vein_points(x, y, loads)
    j = np.arange(x.shape[0])
    for i, k in enumerate(loads[:, 0].astype(int)):
        out += fx[i] * yv[i] - fy[i] * xv[i]
        near = j <= k
        out[near] += (xv[i] - x[near]) * fy[i] - (yv[i] - y[near]) * fx[i]
    return out


def vein_energy(x, y, loads) -> float:
    """sum_v t_v |r_v - b_v| at node positions ``x``, ``y`` (N+1,) for :func:`vein_loads` ``loads``."""
    if loads.shape[0] == 0:
        return 0.0
    return float(
        np.dot(loads[:, 4], _vein_points(np.asarray(x, float), np.asarray(y, float), loads)[4])
    )


def node_angles(theta: np.ndarray, nd: NondimensionalScene) -> np.ndarray:
    """Tangent angle at the N+1 nodes from segment angles (N,).

    Interior nodes take the mean of their two segments; a pinned end extrapolates
    (phi' = 0 there), a clamped end takes its clamp angle.

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> nd = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.05), force=1.0).nondimensional()
    >>> node_angles(np.array([0.3, 0.1, -0.1, -0.3]), nd)
    array([ 0.325,  0.2  ,  0.   , -0.2  , -0.325])
    """
    checked_nd("nd", nd)
    phi = np.empty(theta.size + 1)
    phi[1:-1] = 0.5 * (theta[1:] + theta[:-1])
    # pinned: phi' = 0 at the end, so phi(0) = theta_0 - (theta_1 - theta_0)/8 + O(h^3)
    phi[0] = nd.start_angle if nd.start == "clamped" else theta[0] - (theta[1] - theta[0]) / 8
    phi[-1] = nd.end_angle if nd.end == "clamped" else theta[-1] + (theta[-1] - theta[-2]) / 8
    return phi


def moments(theta: np.ndarray, kappa_j: np.ndarray, nd: NondimensionalScene) -> np.ndarray:
    """Discrete bending moment kappa phi' at the joints 0..N, shape (N+1,).

    kappa_j (theta_j - theta_{j-1}) / h inside; at a clamped end the clamp's moment,
    at a pinned end 0.

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> nd = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.05), force=1.0).nondimensional()
    >>> moments(np.array([0.3, 0.1, -0.1, -0.3]), np.full(5, 0.05), nd)
    array([ 0.  , -0.04, -0.04, -0.04,  0.  ])
    """
    checked_nd("nd", nd)
    n = theta.size
    h = 1.0 / n
    m = np.zeros(n + 1)
    m[1:-1] = kappa_j[1:-1] * (theta[1:] - theta[:-1]) / h
    if nd.start == "clamped":
        m[0] = 2 * kappa_j[0] * (theta[0] - nd.start_angle) / h
    if nd.end == "clamped":
        m[-1] = 2 * kappa_j[-1] * (nd.end_angle - theta[-1]) / h
    return m


def clear_joint_cache() -> None:
    """Forget the cached joint-stiffness samples."""
    _JOINT_CACHE.clear()


def first_integral_residual(
    theta, x, y, kappa_inner, *, force=1.0, pressure=0.0, reaction=0.0, moment0=0.0, veins=None
):
    """The exact discrete first integral at the interior joints, as a residual, shape (N-1,).

    ``kappa_j (theta_j - theta_{j-1}) / h - (M_0 - F y_j + lam x_j + (p/2)(|r_j - c|^2 - |c|^2))``
    with c = r_N / 2 and h = 1/N.  It is zero, to round-off, at every equilibrium
    of the midpoint scheme, so it is both a residual check for a solver and the
    equation an inference fit imposes.  Works on NumPy arrays and on CasADi
    symbols alike (slicing and arithmetic only).

    Parameters
    ----------
    theta : array, shape (N,)
        Segment angles.
    x, y : array, shape (N+1,)
        Node positions, r_0 = 0.
    kappa_inner : array, shape (N-1,)
        kappa at the interior joints s_j = j/N, j = 1..N-1.
    force, pressure, reaction, moment0 : float
        F, p, the vertical reaction lam and the end moment M_0 = kappa(0) phi'(0).
    veins : ndarray, shape (V, 5), optional
        :func:`vein_loads` of a scene with veins (NumPy arrays only); their moment
        :func:`vein_moment` joins the right side.
    """
    n = theta.shape[0]
    moment = kappa_inner * (theta[1:] - theta[:-1]) * n
    return moment - joint_moment(
        x, y, force=force, pressure=pressure, reaction=reaction, moment0=moment0, veins=veins
    )


def joint_moment(x, y, *, force=1.0, pressure=0.0, reaction=0.0, moment0=0.0, veins=None):
    """The bending moment the loads put on the interior joints, shape (N-1,).

    ``M_j = M_0 - F y_j + lam x_j + p G_j`` with ``G_j = (|r_j - c|^2 - |c|^2) / 2`` and
    c = r_N / 2: the right side of the discrete first integral, so that an
    equilibrium has ``kappa_j (theta_j - theta_{j-1}) / h = M_j``.  Inference reads
    kappa off it (``kappa_j = h M_j / (theta_j - theta_{j-1})``).  NumPy arrays or
    CasADi symbols.

    Parameters
    ----------
    x, y : array, shape (N+1,)
        Node positions, r_0 = 0.
    force, pressure, reaction, moment0 : float
    veins : ndarray, shape (V, 5), optional
        :func:`vein_loads`; adds :func:`vein_moment` (NumPy arrays only).
    """
    n = x.shape[0] - 1
    xi, yi = x[1:n], y[1:n]
    out = moment0 - force * yi + reaction * xi
    # (p = 0 would add +-0; a float is a numbers.Real, tested without the ABC's instance check)
    if not ((type(pressure) is float or isinstance(pressure, numbers.Real)) and pressure == 0):
        cx, cy = 0.5 * x[n], 0.5 * y[n]
        g = 0.5 * ((xi - cx) * (xi - cx) + (yi - cy) * (yi - cy) - (cx * cx + cy * cy))
        out = out + pressure * g
    if veins is not None and len(veins):
        out = out + vein_moment(x, y, veins)[1:n]
    return out
