"""A wing image or outline under the designed margin, aligned by its hinge points.

:func:`load_overlay` reads an image or a contour CSV with
:func:`wingopt.imaging.margin.load_margin` (the margin hinge to hinge) and maps
it into the designer's coordinates: anterior hinge at the origin, posterior
hinge on +x, margin length 1 (the length of the smoothed margin, the unit
:func:`wingopt.infer_stiffness` uses), wing above the chord.  A solved margin of the
same length then lies on the traced one when kappa is right.  Images are
resampled onto a grid in those coordinates, so they appear rotated and scaled
with the outline.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from scipy import ndimage as ndi

from wingopt.imaging.margin import load_margin
from wingopt.imaging.smoothing import IMAGE_MIN_WIDTH, smooth_margin

__all__ = ["Overlay", "load_overlay"]


@dataclass(frozen=True)
class Overlay:
    """A traced margin in designer coordinates.

    Attributes
    ----------
    path : str
    kind : {"image", "csv"}
    points : ndarray, shape (M, 2)
        The margin as loaded (input coordinates, anterior hinge first): what the
        fit button hands to :func:`wingopt.infer_stiffness`.
    margin : ndarray, shape (M, 2)
        The same in designer coordinates (length 1, hinges at (0, 0) and (d, 0)).
    outline : ndarray, shape (K, 2) or None
        The whole closed outline, mapped the same way.
    image : ndarray, shape (H, W) or None
        The image resampled onto ``extent`` (rows from y0 upwards), grey in [0, 1].
    extent : (x0, y0, width, height)
    min_width : float
        Smoothing floor for the fit (``IMAGE_MIN_WIDTH`` for images, else 0).

    Examples
    --------
    An outline made on the spot (an image gives ``kind="image"`` and a resampled ``image``):

    >>> import os, tempfile
    >>> import numpy as np
    >>> from wingopt.design import Overlay, load_overlay
    >>> t = np.linspace(0.0, np.pi, 300)
    >>> path = os.path.join(tempfile.mkdtemp(), "arch.csv")
    >>> np.savetxt(path, np.c_[100 - 100 * np.cos(t), 60 * np.sin(t)], delimiter=",")
    >>> ov = load_overlay(path)
    >>> isinstance(ov, Overlay), ov.kind, ov.points.shape, ov.image, ov.min_width
    (True, 'csv', (300, 2), None, 0.0)
    >>> x0, y0, width, height = ov.extent              # the margin inside the extent
    >>> bool(x0 < ov.margin[:, 0].min() and ov.margin[:, 0].max() < x0 + width)
    True
    """

    path: str
    kind: str
    points: np.ndarray
    margin: np.ndarray
    outline: np.ndarray | None
    image: np.ndarray | None
    extent: tuple
    min_width: float


def load_overlay(path, hinge=None, *, pixels: int = 360) -> Overlay:
    """Load an image or contour CSV and align it by its hinges (raises ValueError).

    ``hinge`` (two points, anterior first) overrides the automatic hinge of an image;
    ``pixels`` is the width of the resampled image.

    Examples
    --------
    A model-made outline: in designer coordinates its hinges lie on the chord, the anterior
    one at the origin, and the margin has length 1.

    >>> import os, tempfile
    >>> import numpy as np
    >>> import wingopt
    >>> from wingopt.design import load_overlay
    >>> from wingopt.studies import synthetic_margin
    >>> xy, _ = synthetic_margin(wingopt.profiles.asymmetric_bump(), points=400)
    >>> path = os.path.join(tempfile.mkdtemp(), "outline.csv")
    >>> np.savetxt(path, xy, delimiter=",")
    >>> ov = load_overlay(path)
    >>> ov.kind, ov.image, ov.margin[0].tolist(), round(float(ov.margin[-1, 1]), 9)
    ('csv', None, [0.0, 0.0], 0.0)
    >>> length = np.sum(np.hypot(*np.diff(ov.margin, axis=0).T))
    >>> round(float(length), 3)
    1.0
    """
    path = os.fspath(path)
    points, info = load_margin(path, hinge)
    kind = info.get("kind", "csv")
    min_width = IMAGE_MIN_WIDTH if kind == "image" else 0.0
    # the same smoothing and length unit as wingopt.infer_stiffness: the unit is the length of the
    # smoothed margin (a pixel outline's own polyline is longer by its noise)
    sm = smooth_margin(points, min_width=min_width)
    nm = sm.normalised
    margin = np.asarray(sm.data, dtype=float)

    def to_design(xy):
        return ((np.asarray(xy, float) - nm.origin) @ nm.matrix.T) / nm.scale

    outline = info.get("outline")
    outline = None if outline is None else to_design(outline)
    allpts = margin if outline is None else np.vstack([margin, outline])
    lo, hi = allpts.min(axis=0), allpts.max(axis=0)
    lo = np.minimum(lo, [0.0, 0.0])
    pad = 0.08 * max(hi - lo)
    lo, hi = lo - pad, hi + pad
    extent = (float(lo[0]), float(lo[1]), float(hi[0] - lo[0]), float(hi[1] - lo[1]))
    image = None
    if info.get("kind") == "image" and info.get("image") is not None:
        im = np.asarray(info["image"], dtype=float)
        w = pixels
        h = max(2, int(round(pixels * extent[3] / extent[2])))
        gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], w), np.linspace(lo[1], hi[1], h))
        src = nm.to_input(np.c_[gx.ravel(), gy.ravel()])  # (x, y) = (column, row)
        image = ndi.map_coordinates(
            im, [src[:, 1], src[:, 0]], order=1, mode="constant", cval=1.0
        ).reshape(h, w)
    return Overlay(path, kind, np.asarray(points, float), margin, outline, image, extent, min_width)
