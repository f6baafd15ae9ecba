"""An independent census of equilibria: continuous shooting from a grid of starts.

The first-integral ODE of the margin (load control, y(1) = 0, pressure centre eliminated as
in the paper's Eq. (5)),

    phi' = (M0 - F y + mu x + (p/2)(x^2 + y^2)) / kappa(s),   x' = cos phi,   y' = sin phi,

is integrated by classical RK4, vectorised over many starts (phi(0), mu) (a pinned start has
M0 = 0; the tests use pinned starts only).  Newton's method with a finite-difference Jacobian
closes y(1) = 0 and the end condition (kappa phi'(1) = 0 pinned, phi(1) = b clamped) from
every start; distinct roots are refined on a finer RK4 grid.  Nothing here uses wingopt's
discretisation or solvers: it is the check that a branch search misses nothing.
"""

from __future__ import annotations

import math

import numpy as np


def _shoot(kappa, F, p, end_angle, phi0, mu, steps):
    """Residuals (2, K) and the final state of RK4 from (phi0, mu); end_angle None: pinned end."""
    h = 1.0 / steps
    phi, x, y = np.array(phi0, float), np.zeros(len(phi0)), np.zeros(len(phi0))
    s_grid = np.linspace(0.0, 1.0, 2 * steps + 1)
    kap = kappa(s_grid)

    def rhs(k_s, ph, xx, yy):
        return (-F * yy + mu * xx + 0.5 * p * (xx * xx + yy * yy)) / k_s, np.cos(ph), np.sin(ph)

    with np.errstate(all="ignore"):
        for i in range(steps):
            k0, km, k1 = kap[2 * i], kap[2 * i + 1], kap[2 * i + 2]
            a1, b1, c1 = rhs(k0, phi, x, y)
            a2, b2, c2 = rhs(km, phi + 0.5 * h * a1, x + 0.5 * h * b1, y + 0.5 * h * c1)
            a3, b3, c3 = rhs(km, phi + 0.5 * h * a2, x + 0.5 * h * b2, y + 0.5 * h * c2)
            a4, b4, c4 = rhs(k1, phi + h * a3, x + h * b3, y + h * c3)
            phi = phi + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
            x = x + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
            y = y + h / 6 * (c1 + 2 * c2 + 2 * c3 + c4)
        moment = -F * y + mu * x + 0.5 * p * (x * x + y * y)
        end = moment if end_angle is None else phi - end_angle
    return np.array([y, end])


def _newton(kappa, F, p, end_angle, t, m, steps, iterations=30, tol=1e-11):
    t, m = np.array(t, float), np.array(m, float)
    eps = 1e-7
    for it in range(iterations):
        if it == 8:  # drop the starts that are going nowhere
            r = _shoot(kappa, F, p, end_angle, t, m, steps)
            keep = np.isfinite(r).all(axis=0) & (np.abs(r).max(axis=0) < 0.1)
            t, m = t[keep], m[keep]
        r = _shoot(kappa, F, p, end_angle, t, m, steps)
        rt = (_shoot(kappa, F, p, end_angle, t + eps, m, steps) - r) / eps
        rm = (_shoot(kappa, F, p, end_angle, t, m + eps, steps) - r) / eps
        with np.errstate(all="ignore"):
            det = rt[0] * rm[1] - rm[0] * rt[1]
            dt = (rm[1] * r[0] - rm[0] * r[1]) / det
            dm = (rt[0] * r[1] - rt[1] * r[0]) / det
        dt, dm = np.nan_to_num(dt), np.nan_to_num(dm)
        f = np.minimum(1.0, 0.3 / np.maximum(np.abs(dt), 1e-300))
        t, m = t - f * dt, m - f * dm
    r = _shoot(kappa, F, p, end_angle, t, m, steps)
    ok = np.isfinite(r).all(axis=0) & (np.abs(r).max(axis=0) < tol * 1e3)
    return t[ok], m[ok]


def profile(kappa, steps=2000, *, F=1.0, p=0.0, end_angle=None, phi0=0.0, mu=0.0):
    """Nodes (x, y, phi) at s = 0, 1/steps, ..., 1 of one start (RK4)."""
    h = 1.0 / steps
    out = np.zeros((3, steps + 1))
    out[0, 0] = phi0
    ph, x, y = phi0, 0.0, 0.0
    for i in range(steps):
        s = i * h

        def rhs(ss, a, b, c):
            return (
                (-F * c + mu * b + 0.5 * p * (b * b + c * c)) / float(kappa(np.array([ss]))[0]),
                math.cos(a),
                math.sin(a),
            )

        a1, b1, c1 = rhs(s, ph, x, y)
        a2, b2, c2 = rhs(s + h / 2, ph + h / 2 * a1, x + h / 2 * b1, y + h / 2 * c1)
        a3, b3, c3 = rhs(s + h / 2, ph + h / 2 * a2, x + h / 2 * b2, y + h / 2 * c2)
        a4, b4, c4 = rhs(s + h, ph + h * a3, x + h * b3, y + h * c3)
        ph += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        x += h / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
        y += h / 6 * (c1 + 2 * c2 + 2 * c3 + c4)
        out[:, i + 1] = (ph, x, y)
    return out[1], out[2], out[0]


def _crosses(x, y):
    """Exact pair test of a polyline (independent of wingopt's)."""
    px, py = x[:-1], y[:-1]
    qx, qy = x[1:], y[1:]
    n = px.size
    for i in range(n - 2):
        ax, ay, bx, by = px[i], py[i], qx[i], qy[i]
        cx, cy, dx, dy = px[i + 2 :], py[i + 2 :], qx[i + 2 :], qy[i + 2 :]
        if i == 0:  # the last segment shares no node with the first unless closed
            pass
        d1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
        d2 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
        d3 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
        d4 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
        if np.any((d1 * d2 < 0) & (d3 * d4 < 0)):
            return True
    return False


def upright_equilibria(kappa, *, F=1.0, p=0.0, end_angle=None, grid=(48, 17), steps=120):
    """Every upright simple equilibrium the scan finds: list of (x, y, phi) on 401 nodes.

    Upright: blade area A = 1/2 int (y dx - x dy) > 0; simple: not crossing itself, ends
    apart (|x(1)| > 1e-6: with pinned ends that meet, the end-moment condition holds for any
    mu) and turning by less than 2 pi.
    """
    nt, nm = grid
    span = 0.5 * abs(p) + 1e-3 + (0.0 if end_angle is None else 2.0 * max(1.0, abs(F)))
    T, M = np.meshgrid(
        np.linspace(-math.pi, math.pi, nt, endpoint=False) + math.pi / nt,
        np.linspace(-span, span, nm),
    )
    t, m = _newton(kappa, F, p, end_angle, T.ravel(), M.ravel(), steps)
    t, m = _newton(kappa, F, p, end_angle, t, m, 1600, iterations=6)
    roots = []
    for ti, mi in sorted(zip(np.angle(np.exp(1j * t)).tolist(), m.tolist())):
        if any(abs(ti - a) < 1e-6 and abs(mi - b) < 1e-6 for a, b in roots):
            continue
        roots.append((ti, mi))
    out = []
    for ti, mi in roots:
        x, y, phi = profile(kappa, 400, F=F, p=p, end_angle=end_angle, phi0=ti, mu=mi)
        area = 0.5 * float(np.dot(y[:-1], np.diff(x)) - np.dot(x[:-1], np.diff(y)))
        if area <= 1e-9 or abs(x[-1]) < 1e-6 or phi.max() - phi.min() > 2 * math.pi:
            continue
        if _crosses(x, y):
            continue
        out.append((x, y, phi))
    return out
