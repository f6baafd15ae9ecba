"""The paper's method: explicit Euler shooting on Eq. (3), ``kappa phi'' + kappa' phi' = -F sin phi``.

First-order accurate: the largest position error falls as c/N for N steps, c
about 0.8 for a low uniform arch (phi(0) = pi/2), 4 for ``asymmetric_bump`` at F = 1
and 6 for a tall uniform arch (phi(0) = 2.5).  A peer in the benchmarks, not an
oracle.  Pinned-pinned, p = 0, load control only.
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np
from scipy import integrate, optimize

from .._checks import real
from ._common import Kappa, brackets, count, scan_grid
from .solution import ReferenceSolution

__all__ = ["euler_shooting"]

logger = logging.getLogger(__name__)


def _euler_y1_batch(phi0, h, F, k, kp):
    """Explicit Euler ``y(1)`` for every start angle in ``phi0`` (shape ``phi0.shape``)."""
    phi = np.array(phi0, dtype=float)
    w = np.zeros_like(phi)
    y = np.zeros_like(phi)
    for i in range(len(k) - 1):
        sn = np.sin(phi)
        phi, w, y = (phi + h * w, w + h * (-F * sn - kp[i] * w) / k[i], y + h * sn)
    return y


def _euler_path(phi0, h, F, k, kp):
    """Scalar explicit Euler returning node arrays (phi, w, x, y), each of shape (N + 1,)."""
    n = len(k)
    phi = np.empty(n)
    w = np.empty(n)
    x = np.empty(n)
    y = np.empty(n)
    p, q, xx, yy = float(phi0), 0.0, 0.0, 0.0
    sin, cos = math.sin, math.cos
    for i in range(n - 1):
        phi[i], w[i], x[i], y[i] = p, q, xx, yy
        sn = sin(p)
        p, q, xx, yy = p + h * q, q + h * (-F * sn - kp[i] * q) / k[i], xx + h * cos(p), yy + h * sn
    phi[-1], w[-1], x[-1], y[-1] = p, q, xx, yy
    return phi, w, x, y


def _euler_y1(phi0, h, F, k, kp):
    """Explicit Euler ``y(1)`` for one start angle (a float)."""
    p, q, yy = float(phi0), 0.0, 0.0
    sin = math.sin
    for i in range(len(k) - 1):
        sn = sin(p)
        p, q, yy = p + h * q, q + h * (-F * sn - kp[i] * q) / k[i], yy + h * sn
    return yy


def _kappa_derivative(K: Kappa, s: np.ndarray, dkappa) -> np.ndarray:
    """``kappa'`` on the nodes ``s`` (shape of ``s``): ``dkappa(s)`` or a finite difference."""
    if dkappa is None:
        return K.derivative(s)
    if not callable(dkappa):
        raise TypeError(f"dkappa must be callable, got {type(dkappa).__name__}")
    kp = np.broadcast_to(np.asarray(dkappa(s), dtype=float), s.shape).astype(float)
    if not np.all(np.isfinite(kp)):
        raise ValueError("dkappa returned non-finite values")
    return kp


def _choose_root(grid, vals, hint, h, F, klist, kplist):
    """Polish the scan's brackets; ``(root, path, converged, message, nfev)`` of the chosen one.

    Brackets are tried nearest to ``hint`` first; the first root with the margin
    above the chord wins, else the first root; without a sign change the scan
    point with least ``|y(1)|`` is returned with ``converged`` False.
    """
    found = brackets(grid, vals)
    nfev = 1
    if hint is not None:
        found.sort(key=lambda ab: abs(0.5 * (ab[0] + ab[1]) - hint))
    chosen, first = None, None
    for a, b in found:
        if a == b:
            root = a
        else:
            root, rr = optimize.brentq(
                _euler_y1,
                a,
                b,
                args=(h, F, klist, kplist),
                xtol=1e-14,
                rtol=4 * np.finfo(float).eps,
                full_output=True,
            )
            nfev += rr.function_calls
        path = _euler_path(root, h, F, klist, kplist)
        first = first or (root, path)
        if np.all(path[3][1:-1] > -1e-12):
            chosen = (root, path)
            break
    if chosen is not None:
        return chosen[0], chosen[1], True, "Euler shooting: scan + brentq on phi(0)", nfev
    if first is not None:
        return (
            first[0],
            first[1],
            True,
            "Euler shooting: no wing root; returning the first root",
            nfev,
        )
    root = float(grid[np.argmin(np.abs(vals))])
    msg = f"Euler shooting: no sign change of y(1) over (0, pi) at force={F:g}"
    logger.warning(msg)
    return root, _euler_path(root, h, F, klist, kplist), False, msg, nfev


def euler_shooting(
    kappa, force=1.0, steps=10000, *, dkappa=None, phi0_hint=None, n_scan=64
) -> ReferenceSolution:
    """The paper's method: explicit Euler on Eq. (3) with a search on ``phi(0)``.

    Integrates ``phi' = w``, ``w' = (-F sin phi - kappa' w) / kappa``,
    ``x' = cos phi``, ``y' = sin phi`` from a pinned start (``w(0) = 0``) with
    ``steps`` explicit Euler steps, and searches ``phi(0)`` so that ``y(1) = 0``:
    a vectorised scan over ``(0, pi)`` brackets the roots, ``brentq`` polishes the
    chosen one (nearest to ``phi0_hint``, else the first with the margin above
    the chord).  First-order accurate (position error c/N, c from about 1 to 6 for
    wing-like arches; see the module docstring).  ``kappa`` must be differentiable:
    at a jump the ``kappa'`` term is inconsistent.

    Parameters
    ----------
    kappa : Stiffness, callable or float
        Stiffness on [0, 1].
    force : float
        Pinching force F.
    steps : int
        Number of Euler steps N (h = 1/N), >= 2.
    dkappa : callable or None
        ``kappa'(s)`` on [0, 1], vectorised; default a central finite difference.
    phi0_hint : float or None
        Preferred ``phi(0)``.
    n_scan : int
        Number of scan angles in (0, pi).

    Returns
    -------
    ReferenceSolution
        Arrays of shape ``(steps + 1,)`` on the Euler nodes; ``sample`` interpolates
        linearly; ``nfev`` counts Euler trajectories (the vectorised scan as one).
        No sign change of ``y(1)`` gives ``success=False``, ``Status.NOT_CONVERGED``.

    Examples
    --------
    Against the closed form of the uniform rod: ``phi(0)`` converges at first order
    (error about -4.6/N here), the chord at second order:

    >>> import numpy as np
    >>> from wingopt.references import elliptic_uniform, euler_shooting
    >>> exact = elliptic_uniform(np.pi / 2, kappa=0.1)
    >>> coarse, fine = (euler_shooting(0.1, exact.force, steps=n) for n in (200, 400))
    >>> coarse.success, coarse.x.shape, round(coarse.phi0 - exact.alpha, 3)
    (True, (201,), -0.023)
    >>> round((coarse.phi0 - exact.alpha) / (fine.phi0 - exact.alpha), 1)
    2.0
    >>> round((coarse.chord - exact.chord) / (fine.chord - exact.chord), 1)
    4.0

    Below the buckling load there is no wing, and the result says so:

    >>> low = euler_shooting(0.1, force=0.9, steps=200)
    >>> low.success, low.status.name
    (False, 'NOT_CONVERGED')
    """
    started = time.perf_counter()
    K = Kappa(kappa)
    F = real("force", force)
    steps = count("steps", steps, 2)
    n_scan = count("n_scan", n_scan, 2)
    if K.breakpoints:
        logger.warning(
            "euler_shooting: kappa has breakpoints %s; the kappa' term of Eq. (3) "
            "is not consistent at jumps",
            K.breakpoints,
        )
    s = np.linspace(0.0, 1.0, steps + 1)
    h = 1.0 / steps
    k = K.f(s)
    kp = _kappa_derivative(K, s, dkappa)
    hint = None if phi0_hint is None else real("phi0_hint", phi0_hint)
    grid = scan_grid(0.0, math.pi, n_scan)
    vals = _euler_y1_batch(grid, h, F, k, kp)
    root, (phi, w, x, y), converged, msg, nfev = _choose_root(
        grid, vals, hint, h, F, k.tolist(), kp.tolist()
    )
    area = 0.5 * float(integrate.trapezoid(np.cos(phi) * y - np.sin(phi) * x, s))
    energy = 0.5 * float(integrate.trapezoid(k * w * w, s))
    return ReferenceSolution.from_solution(
        success=converged,
        message=msg,
        method="euler",
        start="pinned",
        end="pinned",
        s=s,
        x=x,
        y=y,
        phi=phi,
        kappa_phi_prime=k * w,
        force=F,
        phi0=float(root),
        moment0=0.0,
        area=area,
        energy=energy,
        residual=abs(float(y[-1])),
        first_integral_residual=float(np.max(np.abs(k * w + F * y))),
        nfev=nfev,
        wall_time=time.perf_counter() - started,
    )
