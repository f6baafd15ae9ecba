"""Synthetic margins from the independent shooting reference, for round trips and studies."""
from __future__ import annotations

import numpy as np

from wingopt.references import shoot, shoot_all_pinned

__all__ = ["synthetic_margin"]


def synthetic_margin(kappa, *, pressure: float = 0.0, points: int = 1000, phi0_guess=None,
                     rtol: float = 1e-10):
    """A margin shape from the independent shooting reference (F = 1, pinned-pinned).

    Uses :func:`wingopt.references.shoot` (solve_ivp on the first-integral form,
    shooting on ``phi(0)``, and on the chord when p != 0).  Without
    ``phi0_guess`` the wing root (above the chord) with the smallest ``phi(0)``
    in (0, pi) is taken.

    Parameters
    ----------
    kappa : callable
        Vectorised ``s -> kappa(s)`` on [0, 1] (e.g. a :class:`wingopt.Stiffness`).
    pressure : float
        p L / F.
    points : int
        Number of output points M.

    Returns
    -------
    xy : ndarray, shape (M, 2)
        Points at uniform arc length, from (0, 0) to (d, 0).
    phi0 : float
        The shooting angle.
    """
    if phi0_guess is None:
        wings = [r for r in shoot_all_pinned(kappa, 1.0, rtol=rtol, atol=rtol * 1e-2)
                 if r.success and 0 < r.phi0 < np.pi and r.is_wing]
        if not wings:
            raise ValueError("kappa: no wing-shaped equilibrium found by the phi(0) scan")
        phi0_guess = min(r.phi0 for r in wings)
    ref = shoot(kappa, force=1.0, pressure=pressure, guess={"phi0": phi0_guess}, rtol=rtol,
                atol=rtol * 1e-2, phi0_hint=phi0_guess)
    if not ref.success:
        raise ValueError(f"pressure: shooting with p = {pressure} did not converge ({ref.message})")
    ss = np.linspace(0, 1, int(points))
    x, y, _ = ref.sample(ss)
    xy = np.column_stack([x, y])
    xy[0] = 0.0
    return xy, float(ref.phi0)
