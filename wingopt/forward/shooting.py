"""Every equilibrium of a load-control scene without veins, by discrete shooting in two constants.

With y_N = 0 the exact discrete first integral of the midpoint scheme (see
:mod:`wingopt.solvers.scene_newton`) is an explicit recursion from two constants,
the first segment angle theta_0 and mu = lam - p x_N / 2 (the force F is given):

    theta_j = theta_{j-1} + (h / kappa_j) M_j,
    M_j = m_0 - F y_j + mu x_j + (p/2) (x_j^2 + y_j^2),

with m_0 = 2 kappa_0 (theta_0 - a) / h at a clamped start (else 0), closed by two end
conditions: y_N = 0 and the end moment (m_N = 0 at a pinned end, the clamp's moment
2 kappa_N (b - theta_{N-1}) / h at a clamped one).  A root of these two equations is an
exact equilibrium of the discrete action, stable or not -- for any ends and pressure.

:func:`shooting_roots` brackets the roots by Newton's method from a grid of starts in
(theta_0, mu), all at once (vectorised over the starts, with forward sensitivities), on a
coarse level, and refines each distinct root on the solve's own level.  It is the branch
search of pressure and clamped scenes beside the chord sweep of :mod:`.branches`, which
follows the first-mode branch only: under strong tension the upright equilibrium is not on
it, and a minimiser started from the sweep slides to the margin below the chord.
"""

from __future__ import annotations

import math

import numpy as np

from ..discretisation.midpoint import joint_stiffness
from ..model.scene import NondimensionalScene, checked_nd

__all__ = ["shoot_two", "shooting_roots", "SCAN_LEVEL", "SCAN_GRID"]

#: resolution of the coarse scan (the solve's own N when it is smaller)
SCAN_LEVEL = 64
#: starts of the coarse scan: theta_0 values x mu values
SCAN_GRID = (60, 25)
NEWTON_ITERATIONS = 60
#: after this many Newton steps, starts whose residual is still above DROP_RESIDUAL are dropped
DROP_AFTER = 10
DROP_RESIDUAL = 0.5


def shoot_two(kappa_j: np.ndarray, nd: NondimensionalScene, theta0, mu, *, angles: bool = False):
    """Shoot the discrete first integral from many (theta_0, mu) at once.

    Parameters
    ----------
    kappa_j : ndarray, shape (N+1,)
        Joint stiffness (nondimensional).
    nd : NondimensionalScene
        The nondimensional load-control scene (no veins).
    theta0, mu : ndarray, shape (K,)
        The two constants of each start.
    angles : bool
        Also return the segment angles (N, K).

    Returns
    -------
    residual : ndarray, shape (2, K)
        y_N and the end-moment residual.
    jacobian : ndarray, shape (2, 2, K)
        d residual / d (theta_0, mu).
    theta : ndarray, shape (N, K), or None

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> nd = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.1)).nondimensional()
    >>> res, jac, _ = shoot_two(np.full(9, 0.1), nd, np.array([0.0]), np.array([0.0]))
    >>> res[:, 0].tolist()                   # the straight rod is a root
    [0.0, 0.0]
    """
    n = kappa_j.size - 1
    h = 1.0 / n
    F, p = checked_nd("nd", nd).force, nd.pressure
    th = np.array(theta0, dtype=float)
    mu = np.array(mu, dtype=float)
    k = th.size
    one, zero = np.ones(k), np.zeros(k)
    if nd.start == "clamped":
        c0 = 2 * kappa_j[0] / h
        m0, dm0 = c0 * (th - nd.start_angle), np.array([c0 * one, zero])
    else:
        m0, dm0 = zero, np.zeros((2, k))
    dth = np.array([one, zero])  # d theta / d (theta_0, mu)
    x, y = h * np.cos(th), h * np.sin(th)
    dx, dy = -h * np.sin(th) * dth, h * np.cos(th) * dth
    out = np.empty((n, k)) if angles else None
    if angles:
        out[0] = th
    dmu = np.array([zero, one])
    cs = (h / kappa_j).tolist()
    for j in range(1, n):
        c = cs[j]
        m = m0 - F * y + mu * x + 0.5 * p * (x * x + y * y)
        dm = dm0 - F * dy + dmu * x + mu * dx + p * (x * dx + y * dy)
        th = th + c * m
        dth = dth + c * dm
        if angles:
            out[j] = th
        s, co = np.sin(th), np.cos(th)
        x, y = x + h * co, y + h * s
        dx, dy = dx - h * s * dth, dy + h * co * dth
    m_end = m0 - F * y + mu * x + 0.5 * p * (x * x + y * y)
    dm_end = dm0 - F * dy + dmu * x + mu * dx + p * (x * dx + y * dy)
    if nd.end == "clamped":
        c1 = 2 * kappa_j[-1] / h
        g, dg = c1 * (nd.end_angle - th) - m_end, -c1 * dth - dm_end
    else:
        g, dg = -m_end, -dm_end
    res = np.array([y, g])
    jac = np.array([dy, dg])
    return res, jac, out


def _newton(kappa_j, nd, theta0, mu, iterations, mu_step):
    """Damped Newton on the two shooting equations from each start; (theta_0, mu, converged)."""
    t, m = np.array(theta0, float), np.array(mu, float)
    ok = np.zeros(t.size, bool)
    scale = 1e-13 * max(1.0, float(np.max(kappa_j)) * (kappa_j.size - 1))
    for it in range(iterations):
        if it == DROP_AFTER:  # starts still far off after a few steps are going nowhere
            with np.errstate(all="ignore"):
                res, _, _ = shoot_two(kappa_j, nd, t, m)
            far = ~(np.isfinite(res).all(axis=0) & (np.abs(res).max(axis=0) < DROP_RESIDUAL))
            keep = ~far | ok
            t, m, ok = t[keep], m[keep], ok[keep]
        with np.errstate(all="ignore"):
            res, jac, _ = shoot_two(kappa_j, nd, t, m)
            a, b, c, d = jac[0, 0], jac[0, 1], jac[1, 0], jac[1, 1]
            det = a * d - b * c
            st = (d * res[0] - b * res[1]) / det
            sm = (a * res[1] - c * res[0]) / det
        ok = np.isfinite(res).all(axis=0) & (np.abs(res[0]) < 1e-13) & (np.abs(res[1]) < scale)
        bad = ~(np.isfinite(st) & np.isfinite(sm))
        st, sm = np.where(bad, 0.0, st), np.where(bad, 0.0, sm)
        # shorten long steps (per start, both constants by one factor)
        f = np.minimum(
            1.0,
            np.minimum(
                0.3 / np.maximum(np.abs(st), 1e-300), mu_step / np.maximum(np.abs(sm), 1e-300)
            ),
        )
        t = np.where(ok, t, t - f * st)
        m = np.where(ok, m, m - f * sm)
        if ok.all():
            break
    return t, m, ok


def _distinct(t, m, tol=1e-6):
    keep = []
    for i in np.argsort(t):
        if not any(
            abs(t[i] - t[j]) < tol and abs(m[i] - m[j]) < tol * max(1.0, abs(m[j])) for j in keep
        ):
            keep.append(int(i))
    return keep


def shooting_roots(
    nd: NondimensionalScene, segments: int, *, grid=SCAN_GRID, level: int = SCAN_LEVEL
):
    """Segment angles of every equilibrium the two-constant shooting finds, shape (N, k).

    Newton from ``grid`` starts in theta_0 in (-pi, pi) and mu in a range set by the
    pressure and the clamps, on ``min(segments, level)`` segments; each distinct root is
    then refined on ``segments`` (from its constants) and kept when it converges there.

    Parameters
    ----------
    nd : NondimensionalScene
        A nondimensional load-control scene without veins.
    segments : int
        Resolution N of the returned equilibria.
    grid : (int, int)
        Number of theta_0 and mu values of the starts.
    level : int
        Resolution of the scan.

    Returns
    -------
    ndarray, shape (N, k)

    Examples
    --------
    >>> import wingopt
    >>> nd = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.09), pressure=-8.0).nondimensional()
    >>> roots = shooting_roots(nd, 100)
    >>> roots.shape[0], roots.shape[1] >= 2
    (100, True)
    """
    if checked_nd("nd", nd).control != "load" or nd.veins:
        raise ValueError("shooting_roots needs a load-control scene without veins")
    nt, nm = grid
    span = 0.5 * abs(nd.pressure) + 1e-3
    if not nd.pinned_pinned:
        span += 2.0 * max(1.0, abs(nd.force))
    coarse = min(int(segments), int(level))
    t0 = np.linspace(-math.pi, math.pi, nt, endpoint=False) + math.pi / nt
    m0 = np.linspace(-span, span, nm)
    T, M = np.meshgrid(t0, m0)
    kc = joint_stiffness(nd, coarse)
    t, m, ok = _newton(kc, nd, T.ravel(), M.ravel(), NEWTON_ITERATIONS, span / 4)
    t, m = t[ok], m[ok]
    if t.size == 0:
        return np.zeros((segments, 0))
    keep = _distinct(np.angle(np.exp(1j * t)), m)
    t, m = t[keep], m[keep]
    if coarse != segments:
        kf = joint_stiffness(nd, segments)
        t, m, ok = _newton(kf, nd, t, m, NEWTON_ITERATIONS, span / 4)
        t, m = t[ok], m[ok]
        if t.size == 0:
            return np.zeros((segments, 0))
        keep = _distinct(np.angle(np.exp(1j * t)), m)
        t, m = t[keep], m[keep]
    else:
        kf = kc
    _, _, theta = shoot_two(kf, nd, t, m, angles=True)
    return theta
