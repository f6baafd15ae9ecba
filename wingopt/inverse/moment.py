r"""The moment balance of a pinned margin: the first integral every estimator starts from.

With the chord along +x from r(0) = 0 to r(1) = (d, 0) and c = r(1)/2, the equilibrium
``(kappa phi')' = -sin phi + p u.(r - c)`` integrates once to

    kappa(s) phi'(s) = N(s) := -y(s) + p Q(s),   Q(s) = (|r(s) - c|^2 - |c|^2) / 2

(nondimensional, L = F = 1; the constant kappa(0) phi'(0) is 0 for pinned ends).
"""

from __future__ import annotations

import numpy as np

from wingopt.imaging.smoothing import SmoothMargin

__all__ = ["moment_balance", "pressure_moment"]


def moment_balance(geom: SmoothMargin, pressure: float = 0.0):
    """The moment ``N(s)`` and its derivative ``N'(s)`` for pinned ends.

    Parameters
    ----------
    geom : SmoothMargin
    pressure : float
        p L / F.

    Returns
    -------
    N, dN : ndarray, shape (n,)

    Examples
    --------
    On a half circle of unit length: without pressure N = -y, and a pressure adds p Q
    (:func:`pressure_moment`):

    >>> import numpy as np
    >>> from wingopt.inverse.moment import moment_balance, pressure_moment
    >>> from wingopt.imaging.smoothing import smooth_margin
    >>> t = np.linspace(np.pi, 0, 400)
    >>> geom = smooth_margin(np.c_[np.cos(t), np.sin(t)])
    >>> N, dN = moment_balance(geom)
    >>> bool(np.allclose(N, -geom.y)), round(float(N.min()), 3)          # the top at y = 1 / pi
    (True, -0.318)
    >>> bool(np.allclose(moment_balance(geom, 0.5)[0] - N, 0.5 * pressure_moment(geom)))
    True
    """
    x, y, phi = geom.x, geom.y, geom.phi
    d = geom.x[-1]
    Q = 0.5 * (x * x - d * x + y * y)
    N = -y + pressure * Q
    dN = -np.sin(phi) + pressure * (np.cos(phi) * (x - 0.5 * d) + np.sin(phi) * y)
    return N, dN


def pressure_moment(geom: SmoothMargin) -> np.ndarray:
    """``Q(s)``, the moment of a unit pressure: ``N = -y + p Q``; shape (n,).

    Examples
    --------
    Q vanishes at both pinned ends (their distance from the chord's midpoint is |c|):

    >>> import numpy as np
    >>> from wingopt.inverse.moment import pressure_moment
    >>> from wingopt.imaging.smoothing import smooth_margin
    >>> t = np.linspace(np.pi, 0, 400)
    >>> Q = pressure_moment(smooth_margin(np.c_[np.cos(t), np.sin(t)]))
    >>> abs(float(Q[0])) < 1e-12, abs(float(Q[-1])) < 1e-12
    (True, True)
    """
    x, y = geom.x, geom.y
    d = geom.x[-1]
    return 0.5 * (x * x - d * x + y * y)
