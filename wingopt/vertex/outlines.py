"""Margin outlines a tissue is built in: analytic curves and pure-margin solutions.

Every outline is an array of shape (n, 2) running from the hinge at s = 0 to the hinge at
s = 1, both on the proximal line y = 0, the curve in y > 0 between them.
"""

from __future__ import annotations

import numpy as np
from scipy.special import ellipeinc, ellipj, ellipk

__all__ = ["semicircle_outline", "elastica_outline", "outline_from_solution"]


def semicircle_outline(n: int = 200) -> np.ndarray:
    """A half circle of unit radius from (-1, 0) over the top to (1, 0), shape (n, 2).

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.vertex import semicircle_outline
    >>> semicircle_outline(5).round(3).tolist()
    [[-1.0, 0.0], [-0.707, 0.707], [0.0, 1.0], [0.707, 0.707], [1.0, 0.0]]
    >>> c = semicircle_outline(2001)           # its length is pi
    >>> round(float(np.sum(np.linalg.norm(np.diff(c, axis=0), axis=1))), 5)
    3.14159
    """
    t = np.linspace(np.pi, 0.0, int(n))
    return np.stack([np.cos(t), np.sin(t)], axis=1)


def elastica_outline(alpha_deg: float = 90.0, n: int = 401) -> np.ndarray:
    """The uniform pinned-pinned elastica (first mode) with end angle ``alpha_deg``.

    Closed form with Jacobi elliptic functions (unit length); the curve runs
    from (0, 0) up, over and down to (x(1), 0).  Shape (n, 2).

    Examples
    --------
    The chord of the elastica is ``2 E(m) / K(m) - 1`` with ``m = sin^2(alpha / 2)``, 0.457 at
    90 degrees; the curve leaves the hinge at the end angle and has unit length:

    >>> import numpy as np
    >>> from scipy.special import ellipe, ellipk
    >>> from wingopt.vertex import elastica_outline
    >>> c = elastica_outline(90.0, n=2001)
    >>> round(float(c[-1, 0]), 4), round(float(2 * ellipe(0.5) / ellipk(0.5) - 1), 4)
    (0.4569, 0.4569)
    >>> round(float(np.degrees(np.arctan2(c[1, 1] - c[0, 1], c[1, 0] - c[0, 0]))), 2)
    90.0
    >>> round(float(np.sum(np.linalg.norm(np.diff(c, axis=0), axis=1))), 5)
    1.0
    """
    a = np.deg2rad(float(alpha_deg))
    if not (0 < a < np.pi):
        raise ValueError(f"alpha_deg must lie in (0, 180), got {alpha_deg}")
    m = np.sin(a / 2) ** 2
    K = ellipk(m)
    s = np.linspace(0.0, 1.0, int(n))
    u = K * (1 - 2 * s)  # sin(phi/2) = sqrt(m) sn(u): phi(0) = alpha, phi(1) = -alpha
    sn, cn, dn, am = ellipj(u, m)
    x = s + ((u - ellipeinc(am, m)) - (K - ellipeinc(np.pi / 2, m))) / K
    y = np.sqrt(m) / K * cn
    y[0] = y[-1] = 0.0
    return np.stack([x, np.maximum(y, 0.0)], axis=1)


def outline_from_solution(solution) -> np.ndarray:
    """Margin points from a pure-margin solution object with ``.x`` and ``.y``, shape (n, 2).

    Examples
    --------
    The margin of a uniform stiffness, solved by :func:`wingopt.solve`, as the outline a
    tissue is built in:

    >>> import wingopt
    >>> from wingopt.vertex import outline_from_solution
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.05)), 40)
    >>> outline = outline_from_solution(shape)
    >>> outline.shape, outline[0].tolist()
    ((41, 2), [0.0, 0.0])
    >>> bool(abs(outline[-1, 1]) < 1e-9 and outline[1:-1, 1].min() > 0)   # both hinges on y = 0
    True
    >>> outline_from_solution([1.0, 2.0])
    Traceback (most recent call last):
    ...
    TypeError: solution must have attributes .x and .y (a wingopt solution)
    """
    try:
        x = np.asarray(solution.x, dtype=float).ravel()
        y = np.asarray(solution.y, dtype=float).ravel()
    except AttributeError:
        raise TypeError("solution must have attributes .x and .y (a wingopt solution)") from None
    return np.stack([x, y], axis=1)
