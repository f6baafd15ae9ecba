"""Checks and measures on polylines: :func:`validate_points` (an open margin checked once, before
it is used), self-intersection, cross products and polygon areas.  NumPy only, so that
everything downstream of a margin imports without the image stack."""

from __future__ import annotations

import numpy as np

__all__ = ["validate_points", "first_self_intersection", "cross", "signed_area"]


def validate_points(
    points, name: str = "points", *, min_points: int = 10, check_self_intersection: bool = True
) -> np.ndarray:
    """Check an open polyline and return it as a float array.

    Parameters
    ----------
    points : array_like, shape (M, 2)
        Ordered points.
    name : str
        Argument name used in error messages.
    min_points : int
        Minimum number of points.
    check_self_intersection : bool
        Reject polylines whose segments cross.

    Returns
    -------
    ndarray, shape (M', 2)
        The points with exact consecutive duplicates removed.

    Raises
    ------
    TypeError
        If ``points`` is not numeric.
    ValueError
        Wrong shape, too few points, NaN/inf, zero length or self-intersection.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.imaging.polyline import validate_points
    >>> t = np.linspace(0.0, np.pi, 12)
    >>> pts = np.column_stack([np.cos(t), np.sin(t)])
    >>> validate_points(np.vstack([pts[:1], pts])).shape       # the duplicate dropped
    (12, 2)
    >>> validate_points([[0, 0], [1, 1]], "margin")
    Traceback (most recent call last):
    ...
    ValueError: margin needs at least 10 distinct points, got 2
    """
    try:
        pts = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(
            f"{name} must be a numeric array of shape (M, 2), got {type(points).__name__}"
        ) from None
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"{name} must have shape (M, 2), got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError(
            f"{name} contains NaN or inf values ({int(np.sum(~np.isfinite(pts)))} entries)"
        )
    if pts.shape[0] >= 2:
        keep = np.r_[True, np.any(np.diff(pts, axis=0) != 0, axis=1)]
        pts = pts[keep]
    if pts.shape[0] < min_points:
        raise ValueError(f"{name} needs at least {min_points} distinct points, got {pts.shape[0]}")
    seg = np.hypot(*np.diff(pts, axis=0).T)
    if seg.sum() <= 0:
        raise ValueError(f"{name} has zero length")
    if check_self_intersection:
        hit = first_self_intersection(pts)
        if hit is not None:
            i, j = hit
            raise ValueError(
                f"{name} is self-intersecting: segment {i} crosses segment {j} "
                f"near ({pts[i, 0]:.4g}, {pts[i, 1]:.4g})"
            )
    if np.linalg.norm(pts[-1] - pts[0]) < 1e-9 * seg.sum():
        raise ValueError(
            f"{name} must be the open margin from hinge to hinge, but its ends "
            "coincide (a closed outline?); cut it at the hinge points first"
        )
    return pts


def first_self_intersection(pts: np.ndarray, max_points: int = 300):
    """Return indices (i, j) of two crossing non-adjacent segments, or None.

    Crossings at the scale of the point spacing (noise) are not reported: the
    polyline is first averaged over ``k = ceil(M / max_points)`` points and
    decimated by k, and segments fewer than 3 apart are not compared.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.imaging.polyline import first_self_intersection
    >>> t = np.linspace(0, 2 * np.pi, 40)
    >>> first_self_intersection(np.c_[t, np.sin(t)]) is None
    True
    >>> figure8 = np.c_[np.sin(2 * t), np.sin(t)]          # crosses itself at the origin
    >>> first_self_intersection(figure8) is not None
    True
    """
    k = max(1, int(np.ceil(pts.shape[0] / max_points)))
    if k > 1:
        ker = np.ones(k) / k
        sm = np.column_stack([np.convolve(pts[:, i], ker, mode="valid") for i in (0, 1)])
        p = np.vstack([pts[:1], sm[::k], pts[-1:]])
        idx = np.r_[0, np.arange(0, sm.shape[0], k) + k // 2, pts.shape[0] - 1]
    else:
        p, idx = pts, np.arange(pts.shape[0])
    a, b = p[:-1], p[1:]
    n = a.shape[0]
    # bounding-box prefilter, then exact orientation test
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    d = b - a
    for i in range(n - 3):
        j = np.arange(i + 3, n)
        m = (
            (lo[j, 0] <= hi[i, 0])
            & (hi[j, 0] >= lo[i, 0])
            & (lo[j, 1] <= hi[i, 1])
            & (hi[j, 1] >= lo[i, 1])
        )
        j = j[m]
        if j.size == 0:
            continue
        c1 = cross(d[i], a[j] - a[i])
        c2 = cross(d[i], b[j] - a[i])
        c3 = cross(d[j], a[i] - a[j])
        c4 = cross(d[j], b[i] - a[j])
        hit = (c1 * c2 < 0) & (c3 * c4 < 0)
        if np.any(hit):
            return int(idx[i]), int(idx[j[np.argmax(hit)]])
    return None


def cross(u, v):
    """The z component of u x v over the last axis (2-vectors).

    Examples
    --------
    >>> from wingopt.imaging.polyline import cross
    >>> float(cross([1.0, 0.0], [0.0, 2.0]))
    2.0
    """
    u = np.asarray(u)
    v = np.asarray(v)
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def signed_area(xy):
    """The shoelace area of a closed polygon (positive counter-clockwise in x-right, y-up axes).

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.imaging.polyline import signed_area
    >>> signed_area(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]))
    2.0
    """
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
