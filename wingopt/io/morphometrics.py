"""Morphometrics helpers for batches of wings: side, mirroring, physical units, TPS curves out.

Conventions
-----------
A margin is an ordered curve from the **anterior** hinge r(0) to the **posterior**
hinge r(L).  Close it with the chord (posterior back to anterior) and take the
signed area in **y-up** coordinates (TPS coordinates, or image pixels with the
rows flipped):

- clockwise (negative area): a **right** wing in dorsal view with the anterior
  margin up (base left, tip right -- the ml-morph *Drosophila* photographs);
- counterclockwise (positive area): a **left** wing in the same view (base right).

A margin alone cannot tell a left wing in dorsal view from a right wing in
ventral view; the rule names the side a dorsal photograph shows.  ``mirror="auto"``
reflects left wings to right ones (x -> 2 c - x about a vertical line c: the
image's centre column for images, the anterior hinge's x otherwise), so every
wing of a batch comes out base left, tip right, anterior up.

Physical units: a TPS ``SCALE=`` (units per pixel) multiplies lengths by
``scale`` and kappa / F (an area) by ``scale**2``.

This module imports nothing from the rest of wingopt.
"""

from __future__ import annotations

import numpy as np

from .tps import TpsRecord

__all__ = [
    "signed_area",
    "wing_side",
    "mirror_x",
    "resample_curve",
    "margin_record",
    "MIRROR_MODES",
]

MIRROR_MODES = ("auto", "none", "x")


def signed_area(points) -> float:
    """Shoelace area of the margin closed by its chord (positive: counterclockwise).

    Examples
    --------
    >>> from wingopt.io.morphometrics import signed_area
    >>> signed_area([[0, 0], [1, 1], [2, 0]]), signed_area([[2, 0], [1, 1], [0, 0]])
    (-1.0, 1.0)
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def wing_side(points, *, y_up: bool = True) -> str:
    """``"right"`` or ``"left"`` (dorsal view, anterior up) of an anterior-to-posterior margin.

    Parameters
    ----------
    points : array_like, shape (M, 2)
        The margin, anterior hinge first.
    y_up : bool
        False for image pixel coordinates (rows grow down): the area's sign flips.

    Examples
    --------
    An arch from the anterior hinge on the left to the posterior one on the right, wing above
    the chord (y up), runs clockwise: a right wing.

    >>> from wingopt.io.morphometrics import wing_side
    >>> arch = [[0, 0], [1, 1], [2, 0]]
    >>> wing_side(arch), wing_side(arch[::-1]), wing_side(arch, y_up=False)
    ('right', 'left', 'left')
    """
    a = signed_area(points)
    if not y_up:
        a = -a
    return "right" if a < 0 else "left"


def mirror_x(points, centre: float) -> np.ndarray:
    """Reflect x about the vertical line x = centre (y unchanged; the order is kept).

    Examples
    --------
    >>> from wingopt.io.morphometrics import mirror_x, wing_side
    >>> left = [[2, 0], [1, 1], [0, 0]]
    >>> mirror_x(left, centre=1.0).tolist(), wing_side(mirror_x(left, 1.0))
    ([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]], 'right')
    """
    p = np.array(points, dtype=float).reshape(-1, 2)
    p[:, 0] = 2.0 * float(centre) - p[:, 0]
    return p


def resample_curve(points, n: int) -> np.ndarray:
    """``n`` points at equal arc length along a polyline (ends kept).

    Examples
    --------
    >>> from wingopt.io.morphometrics import resample_curve
    >>> resample_curve([[0, 0], [1, 0], [1, 2]], 4).tolist()
    [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [1.0, 2.0]]
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    seg = np.hypot(*np.diff(p, axis=0).T)
    s = np.r_[0.0, np.cumsum(seg)]
    if s[-1] <= 0:
        raise ValueError("points: the curve has zero length")
    t = np.linspace(0.0, s[-1], int(n))
    return np.column_stack([np.interp(t, s, p[:, 0]), np.interp(t, s, p[:, 1])])


def margin_record(
    index: int, curve, *, id=None, image=None, scale=None, points: int = 50, extra=None
) -> TpsRecord:
    """A TPS record for geomorph / MorphoJ: the two hinges as landmarks and the curve.

    ``LM=2`` holds the anterior and posterior ends of ``curve``; ``CURVES=1`` the curve
    resampled to ``points`` equally spaced points (geomorph's ``readland.tps(...,
    readcurves=TRUE)`` wants the same count on every specimen).  Coordinates as given
    (TPS: pixels with y up).

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.io.morphometrics import margin_record
    >>> t = np.linspace(0.0, np.pi, 200)
    >>> rec = margin_record(0, np.c_[1 - np.cos(t), np.sin(t)], id="wing.png", points=5, scale=0.01)
    >>> rec.landmarks.round(6).tolist(), rec.curves[0].shape, rec.id, rec.scale
    ([[0.0, 0.0], [2.0, 0.0]], (5, 2), 'wing.png', 0.01)
    """
    c = resample_curve(curve, points)
    return TpsRecord(
        index,
        None if id is None else str(id),
        image,
        c[[0, -1]].copy(),
        (c,),
        None if scale is None else float(scale),
        dict(extra or {}),
    )
