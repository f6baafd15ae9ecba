"""Distances between shapes: :func:`max_shape_error`."""

from __future__ import annotations

import numpy as np

__all__ = ["max_shape_error"]


def max_shape_error(s, x, y, ref) -> float:
    """Max over the given nodes of ``|r(s) - r_ref(s)|``.

    Parameters
    ----------
    s, x, y : array_like, shape (n,)
        Nodes in arc length (in [0, 1]) and the positions there.
    ref : object with ``sample(s) -> (x, y, ...)``, or callable ``s -> (x, y, ...)``
        The reference shape (e.g. a :class:`ReferenceSolution` or
        :class:`EllipticSolution`).

    Returns
    -------
    float
        ``max_i sqrt((x_i - x_ref(s_i))^2 + (y_i - y_ref(s_i))^2)``.

    Raises
    ------
    ValueError
        ``s``, ``x``, ``y`` not 1-D of one length.
    TypeError
        ``ref`` neither has ``sample`` nor is callable.

    Examples
    --------
    The paper's explicit Euler shooting against the closed form: first order, so the
    error halves when the steps double:

    >>> import numpy as np
    >>> from wingopt.references import elliptic_uniform, euler_shooting, max_shape_error
    >>> exact = elliptic_uniform(np.pi / 2, kappa=0.1)
    >>> errors = [max_shape_error(e.s, e.x, e.y, exact)
    ...           for e in (euler_shooting(0.1, exact.force, steps=n) for n in (200, 400))]
    >>> round(errors[0], 4), round(errors[0] / errors[1], 1)
    (0.0039, 2.0)

    A callable reference: the distance of the arch from the straight rod is its height:

    >>> straight = lambda s: (s, np.zeros_like(s))
    >>> round(max_shape_error(exact.s, exact.s, exact.y, straight), 4), round(exact.y_max, 4)
    (0.3814, 0.3814)
    """
    s = np.asarray(s, dtype=float)
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if s.ndim != 1 or x.shape != s.shape or y.shape != s.shape:
        raise ValueError(
            f"s, x and y must be 1-D arrays of equal length, got shapes "
            f"{s.shape}, {x.shape} and {y.shape}"
        )
    if hasattr(ref, "sample"):
        out = ref.sample(s)
    elif callable(ref):
        out = ref(s)
    else:
        raise TypeError(
            f"ref must have a sample(s) method or be callable, got {type(ref).__name__}"
        )
    xr, yr = np.asarray(out[0], dtype=float), np.asarray(out[1], dtype=float)
    return float(np.max(np.hypot(x - xr, y - yr)))
