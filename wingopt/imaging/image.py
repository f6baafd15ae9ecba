"""Reading wing inputs: images as grey levels, contour CSVs as points, and checks on polylines.

- :func:`read_image` -- a PNG/JPEG/TIFF/BMP image as grey levels, floats in [0, 1];
- :func:`read_contour_csv` -- a CSV of ``x, y`` points;
- :func:`validate_points` -- an open polyline checked (shape, finiteness, length,
  self-intersection) before it is used as a margin.
"""

from __future__ import annotations

import os

import numpy as np
from skimage import color

from .._lazy import LazyModule
from .polyline import cross, validate_points

#: scikit-image's readers (with imageio and tifffile), loaded for the files Pillow's fast path
#: (:func:`_decode`) leaves to them
io = LazyModule("skimage.io")
#: Pillow's image module, for the PNG and JPEG files decoded directly (:func:`_decode`).
pil_image = LazyModule("PIL.Image")

__all__ = ["IMAGE_EXTENSIONS", "read_contour_csv", "read_image", "validate_points"]

IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp")


def read_contour_csv(path) -> np.ndarray:
    """Read a CSV of points ``x, y`` (one per row; a header row is skipped).

    Separators may be commas, semicolons, tabs or spaces; ``#`` starts a comment
    line.  Extra columns after the first two are ignored.

    Returns
    -------
    ndarray, shape (M, 2)

    Raises
    ------
    ValueError
        No such file, an empty file, rows with fewer than two columns, an
        unparsable row, or a NaN/inf entry (the message names the line).

    Examples
    --------
    >>> import os, tempfile
    >>> from wingopt.imaging.image import read_contour_csv
    >>> path = os.path.join(tempfile.mkdtemp(), "margin.csv")
    >>> with open(path, "w") as f:
    ...     _ = f.write("x,y\\n0,0\\n1;2\\n# a comment\\n3\\t4\\n")
    >>> read_contour_csv(path).tolist()
    [[0.0, 0.0], [1.0, 2.0], [3.0, 4.0]]
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ValueError(f"path: no such file {path!r}")
    rows = []
    one_column = 0
    with open(path, encoding="utf-8", errors="replace") as fh:
        for k, line in enumerate(fh):
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            parts = [
                q.strip() for q in line.replace(";", ",").replace("\t", ",").split(",") if q.strip()
            ]
            if len(parts) == 1:
                parts = line.split()
            if len(parts) < 2:
                try:
                    float(parts[0])
                    one_column += 1
                    continue
                except ValueError:
                    if rows:
                        raise ValueError(
                            f"path: cannot parse line {k + 1} of {path!r}: {line!r}"
                        ) from None
                    continue  # one-word header
            try:
                xy = [float(parts[0]), float(parts[1])]
            except ValueError:
                if rows:
                    raise ValueError(
                        f"path: cannot parse line {k + 1} of {path!r}: {line!r}"
                    ) from None
                continue  # header
            if not np.all(np.isfinite(xy)):
                raise ValueError(
                    f"path: line {k + 1} of {path!r} has a non-finite coordinate "
                    f"({line!r}); expected finite x, y"
                )
            rows.append(xy)
    if one_column and not rows:
        raise ValueError(
            f"path: {path!r} has a single column ({one_column} numeric rows); "
            "expected two columns x, y"
        )
    if one_column:
        raise ValueError(
            f"path: {one_column} rows of {path!r} have a single column; "
            "expected two columns x, y on every row"
        )
    if not rows:
        if os.path.getsize(path) == 0:
            raise ValueError(f"path: {path!r} is empty; expected rows of x, y")
        raise ValueError(f"path: no x, y rows found in {path!r}")
    return np.asarray(rows, dtype=float)


#: Images with more pixels than this are read in float32 (half the memory; grey levels to 1e-7).
LARGE_IMAGE = 4_000_000


def read_image(path) -> np.ndarray:
    """Read an image as grey levels in [0, 1].

    Colour is weighted as :func:`skimage.color.rgb2gray` weights it (alpha dropped).

    Returns
    -------
    ndarray, shape (H, W), float64 (float32 above :data:`LARGE_IMAGE` pixels)

    Examples
    --------
    The shipped *Culex* wing (a processed mask-like image):

    >>> from pathlib import Path
    >>> import wingopt
    >>> from wingopt.imaging.image import read_image
    >>> root = Path(wingopt.__file__).resolve().parents[1]
    >>> g = read_image(root / "tests" / "data" / "wings" / "mosquito_balrog_cx_pipiens_01.png")
    >>> g.shape, g.dtype.name, bool(0.0 <= g.min() < g.max() <= 1.0)
    ((192, 384), 'float64', True)
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ValueError(f"path: no such file {path!r}")
    if os.path.getsize(path) == 0:
        raise ValueError(f"path: {path!r} is empty, not a readable image")
    try:
        im = _decode(path)
    except Exception as exc:  # noqa: BLE001 - any decoder failure
        raise ValueError(
            f"path: {path!r} is not a readable image (the decoder failed: "
            f"{type(exc).__name__}); is the file truncated or mislabelled?"
        ) from None
    im = np.asarray(im)
    large = im.shape[0] * (im.shape[1] if im.ndim > 1 else 1) > LARGE_IMAGE
    if im.ndim == 3 and im.shape[-1] in (3, 4) and large:
        scale = _full_scale(im)
        w = np.array([0.2125, 0.7154, 0.0721], dtype=np.float32) / np.float32(scale)
        out = np.zeros(im.shape[:2], dtype=np.float32)
        for k in range(3):  # channel by channel: no float copy of all three
            out += w[k] * im[..., k]
        return out
    if im.ndim == 3 and im.shape[-1] in (3, 4):
        im = color.rgb2gray(im[..., :3])
    elif im.ndim == 3:
        im = im[..., 0]
    if im.ndim != 2:
        raise ValueError(f"path: expected a 2-D grey or RGB image, got shape {im.shape}")
    if large:
        scale = _full_scale(im)
        out = im.astype(np.float32)
        if scale != 1.0:
            out *= np.float32(1.0 / scale)
        return out
    im = im.astype(float)
    if im.max() > 1.0:
        im = im / (65535.0 if im.max() > 255 else 255.0)
    return im


def _decode(path) -> np.ndarray:
    """The image's levels as :func:`skimage.io.imread` returns them.

    A single-frame PNG or JPEG in mode L, RGB, RGBA or P is decoded by Pillow directly, with
    the call and the conversion scikit-image's imageio reader makes (a palette image converted
    to its palette's mode; no orientation or gamma applied), without importing that reader's
    stack (imageio, tifffile).  Every other file, and one Pillow does not identify, goes to
    :func:`skimage.io.imread`.
    """
    try:
        img = pil_image.open(path)
    except Exception:  # noqa: BLE001 - scikit-image's readers try it and say why not
        return io.imread(path)
    with img:
        if (
            img.format in ("PNG", "JPEG")
            and img.mode in ("L", "RGB", "RGBA", "P")
            and getattr(img, "n_frames", 1) == 1
        ):
            return np.array(img.convert(img.palette.mode) if img.mode == "P" else img)
    return io.imread(path)


def _full_scale(im):
    """The full-scale value of an image's levels: 1 (floats and levels <= 1), 255 or 65535."""
    top = float(im.max())
    return 1.0 if top <= 1.0 else (65535.0 if top > 255 else 255.0)


# ----------------------------------------------------------------------------- the frame
#: Names of the frame's edges, by their outward normals: -x, +x, -y (up in an image), +y.
EDGE_NAMES = ("left", "right", "top", "bottom")


def image_frame(shape) -> np.ndarray:
    """The frame of an ``(H, W)`` image: its four corners on the outer pixel boundary,
    ``(x, y) = (column, row)``, clockwise on screen from the top left."""
    H, W = shape[:2]
    return np.array([[-0.5, -0.5], [W - 0.5, -0.5], [W - 0.5, H - 0.5], [-0.5, H - 0.5]])


def frame_edges(corners):
    """Edge name (:data:`EDGE_NAMES`) of each side ``corners[k] -> corners[k + 1]`` of a
    convex quadrilateral frame, by the direction of its outward normal."""
    c = np.asarray(corners, dtype=float)
    centre = c.mean(axis=0)
    out = []
    for k in range(c.shape[0]):
        p, q = c[k], c[(k + 1) % c.shape[0]]
        d = q - p
        n = np.array([d[1], -d[0]])
        if n @ (0.5 * (p + q) - centre) < 0:
            n = -n
        out.append(EDGE_NAMES[int(np.argmax([-n[0], n[0], -n[1], n[1]]))])
    return out


def on_frame(xy, corners, tol: float) -> np.ndarray:
    """Index of the frame side (``corners[k] -> corners[k + 1]``) each point lies on, within
    ``tol`` of the side's line and between its ends (give or take ``tol``); -1 if none."""
    xy = np.asarray(xy, dtype=float)
    c = np.asarray(corners, dtype=float)
    out = np.full(xy.shape[0], -1)
    best = np.full(xy.shape[0], np.inf)
    for k in range(c.shape[0]):
        p, q = c[k], c[(k + 1) % c.shape[0]]
        length = float(np.hypot(*(q - p)))
        u = (q - p) / length
        rel = xy - p
        d = np.abs(cross(u, rel))
        t = rel @ u
        hit = (d <= tol) & (t >= -tol) & (t <= length + tol) & (d < best)
        out[hit] = k
        best[hit] = d[hit]
    return out


def frame_runs(edge, seg, in_margin):
    """Runs of equal edge index round the closed outline: [(edge, length, length in margin)].

    A segment belongs to a run when both its ends lie on the same edge."""
    n = edge.size
    on = (edge >= 0) & (edge == np.roll(edge, -1))  # segment k: point k -> k + 1
    if not on.any():
        return []
    if on.all():
        return [(int(edge[0]), float(seg.sum()), float(seg[in_margin].sum()))]
    start = int(np.argmin(on))  # begin just after a gap
    out, cur = [], None
    for j in range(1, n + 1):
        k = (start + j) % n
        if on[k] and cur is not None and cur[0] == edge[k]:
            cur[1] += seg[k]
            cur[2] += seg[k] if in_margin[k] else 0.0
        elif on[k]:
            if cur is not None:
                out.append(tuple(cur))
            cur = [int(edge[k]), float(seg[k]), float(seg[k]) if in_margin[k] else 0.0]
        elif cur is not None:
            out.append(tuple(cur))
            cur = None
    if cur is not None:
        out.append(tuple(cur))
    return out
