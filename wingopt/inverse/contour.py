"""From a wing image or contour file to a smooth, normalised margin with curvature.

Pipeline
--------
1. :func:`read_image` / :func:`read_contour_csv` -- load a PNG/JPEG/TIFF image
   (grey, floats in [0, 1]) or a CSV of ``x, y`` points.
2. :func:`wing_mask` -- segment the wing:

   - ``"mask"``: images that already are masks (flat background, e.g. the
     processed mosquito wings): threshold above the background level;
   - ``"texture"``: brightfield images whose membrane is as pale as the
     background (Drosophila): high-pass, local RMS energy, hysteresis
     threshold, closing, hole filling, opening, largest component;
   - ``"dark"``: a wing darker than a slowly varying light background (raw
     photographs): background by a large median, hysteresis threshold on the
     darkness, then the same clean-up;
   - ``"bright"``: the same for a wing brighter than its background (dark-field
     or inverted photographs): ``"dark"`` of the inverted grey levels.

   ``"auto"`` picks ``"mask"`` when >= 20 % of pixels sit at the border's grey
   level (unless the texture route finds, inside that mask, a wing covering
   under 70 % of it: a photograph pasted on a flat canvas), else ``"texture"`` when its mask has solidity >= 0.9, else whichever of
   ``"texture"``/``"dark"``/``"bright"`` has the largest solidity (on a photograph of
   one polarity the other's mask is empty: its Otsu threshold is not positive).
3. :func:`outline_from_mask` -- the longest iso-contour of the 1-px padded mask,
   in pixel coordinates ``(x, y) = (column, row)``.
4. :func:`select_margin` -- the open margin between two hinge points, either
   given by the user (first point = anterior) or found by :func:`auto_hinge`.
5. :func:`normalise_margin` -- translate, rotate, reflect and scale so that the
   margin runs from ``(0, 0)`` to ``(d, 0)`` above the chord, clockwise.
6. :func:`smooth_margin` -- smoothing in arc length with an automatically
   chosen level, giving ``phi``, ``phi'`` and ``phi''`` with ``y = phi' = 0`` at
   the hinges.

Coordinates: the normalised margin has length 1 (the length of the smoothed
curve), the force line (chord) along +x, and the blade between margin and chord
at ``y > 0``.  In these coordinates a margin that turns towards the chord has
``phi' y <= 0``, and the pinned-pinned first integral reads
``kappa phi' = -y + (p/2)(|r - c|^2 - |c|^2)``.
"""
from __future__ import annotations

import logging
import os
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage as ndi

__all__ = [
    "read_image", "read_contour_csv", "wing_mask", "outline_from_mask", "auto_hinge",
    "select_margin", "normalise_margin", "smooth_margin", "validate_points",
    "NormalisedMargin", "SmoothMargin", "MarginSelection", "load_margin", "IMAGE_MIN_WIDTH",
    "binary_levels", "width_profile", "hinge_from_line", "curvature_content", "CurvatureContent",
    "MASK_METHODS",
]

log = logging.getLogger(__name__)

MASK_METHODS = ("auto", "binary", "mask", "texture", "dark", "bright")

IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp")

#: Default floor (margin lengths) on the smoothing window for margins traced from images:
#: a local quintic over 8 % of L, about a Gaussian of 1 % of L.
IMAGE_MIN_WIDTH = 0.08


# ----------------------------------------------------------------------------- input
def validate_points(points, name: str = "points", *, min_points: int = 10,
                    check_self_intersection: bool = True) -> np.ndarray:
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
    """
    try:
        pts = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a numeric array of shape (M, 2), "
                        f"got {type(points).__name__}") from None
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"{name} must have shape (M, 2), got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError(f"{name} contains NaN or inf values "
                         f"({int(np.sum(~np.isfinite(pts)))} entries)")
    if pts.shape[0] >= 2:
        keep = np.r_[True, np.any(np.diff(pts, axis=0) != 0, axis=1)]
        pts = pts[keep]
    if pts.shape[0] < min_points:
        raise ValueError(f"{name} needs at least {min_points} distinct points, got {pts.shape[0]}")
    seg = np.hypot(*np.diff(pts, axis=0).T)
    if seg.sum() <= 0:
        raise ValueError(f"{name} has zero length")
    if check_self_intersection:
        hit = _first_self_intersection(pts)
        if hit is not None:
            i, j = hit
            raise ValueError(f"{name} is self-intersecting: segment {i} crosses segment {j} "
                             f"near ({pts[i, 0]:.4g}, {pts[i, 1]:.4g})")
    if np.linalg.norm(pts[-1] - pts[0]) < 1e-9 * seg.sum():
        raise ValueError(f"{name} must be the open margin from hinge to hinge, but its ends "
                         "coincide (a closed outline?); cut it at the hinge points first")
    return pts


def _first_self_intersection(pts: np.ndarray, max_points: int = 300):
    """Return indices (i, j) of two crossing non-adjacent segments, or None.

    Crossings at the scale of the point spacing (noise) are not reported: the
    polyline is first averaged over ``k = ceil(M / max_points)`` points and
    decimated by k, and segments fewer than 3 apart are not compared.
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
        m = ((lo[j, 0] <= hi[i, 0]) & (hi[j, 0] >= lo[i, 0]) &
             (lo[j, 1] <= hi[i, 1]) & (hi[j, 1] >= lo[i, 1]))
        j = j[m]
        if j.size == 0:
            continue
        c1 = _cross(d[i], a[j] - a[i])
        c2 = _cross(d[i], b[j] - a[i])
        c3 = _cross(d[j], a[i] - a[j])
        c4 = _cross(d[j], b[i] - a[j])
        hit = (c1 * c2 < 0) & (c3 * c4 < 0)
        if np.any(hit):
            return int(idx[i]), int(idx[j[np.argmax(hit)]])
    return None


def _cross(u, v):
    u = np.asarray(u)
    v = np.asarray(v)
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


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
            parts = [q.strip() for q in line.replace(";", ",").replace("\t", ",").split(",")
                     if q.strip()]
            if len(parts) == 1:
                parts = line.split()
            if len(parts) < 2:
                try:
                    float(parts[0])
                    one_column += 1
                    continue
                except ValueError:
                    if rows:
                        raise ValueError(f"path: cannot parse line {k + 1} of {path!r}: "
                                         f"{line!r}") from None
                    continue      # one-word header
            try:
                xy = [float(parts[0]), float(parts[1])]
            except ValueError:
                if rows:
                    raise ValueError(f"path: cannot parse line {k + 1} of {path!r}: {line!r}") from None
                continue          # header
            if not np.all(np.isfinite(xy)):
                raise ValueError(f"path: line {k + 1} of {path!r} has a non-finite coordinate "
                                 f"({line!r}); expected finite x, y")
            rows.append(xy)
    if one_column and not rows:
        raise ValueError(f"path: {path!r} has a single column ({one_column} numeric rows); "
                         "expected two columns x, y")
    if one_column:
        raise ValueError(f"path: {one_column} rows of {path!r} have a single column; "
                         "expected two columns x, y on every row")
    if not rows:
        if os.path.getsize(path) == 0:
            raise ValueError(f"path: {path!r} is empty; expected rows of x, y")
        raise ValueError(f"path: no x, y rows found in {path!r}")
    return np.asarray(rows, dtype=float)


def read_image(path) -> np.ndarray:
    """Read an image as grey levels in [0, 1].

    Returns
    -------
    ndarray, shape (H, W), float
    """
    from skimage import color, io
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ValueError(f"path: no such file {path!r}")
    if os.path.getsize(path) == 0:
        raise ValueError(f"path: {path!r} is empty, not a readable image")
    try:
        im = io.imread(path)
    except Exception as exc:  # noqa: BLE001 - any decoder failure
        raise ValueError(f"path: {path!r} is not a readable image (the decoder failed: "
                         f"{type(exc).__name__}); is the file truncated or mislabelled?") from None
    im = np.asarray(im)
    if im.ndim == 3 and im.shape[-1] in (3, 4):
        im = color.rgb2gray(im[..., :3])
    elif im.ndim == 3:
        im = im[..., 0]
    if im.ndim != 2:
        raise ValueError(f"path: expected a 2-D grey or RGB image, got shape {im.shape}")
    im = im.astype(float)
    if im.max() > 1.0:
        im = im / (65535.0 if im.max() > 255 else 255.0)
    return im


# ----------------------------------------------------------------------------- masks
def _disk_morphology(mask: np.ndarray, r: int, erode: bool) -> np.ndarray:
    """Binary erosion (or dilation) by ``skimage.morphology.disk(r)``, outside the image 0.

    Exactly ``ndi.binary_erosion``/``binary_dilation`` with that footprint, about twice as
    fast: the disk is the union of its rows, a row is a 1-D running min (max) filter, and
    the erosion (dilation) by a union is the intersection (union) of the row results,
    each shifted by its row offset.

    Parameters
    ----------
    mask : ndarray of bool, shape (H, W)
    r : int
        Disk radius in pixels.
    erode : bool
        Erosion if True, else dilation.
    """
    from skimage import morphology
    rows = morphology.disk(r).sum(axis=1)               # (2r+1,) row lengths, odd
    m8 = np.ascontiguousarray(mask, dtype=bool).view(np.uint8)
    filt = ndi.minimum_filter1d if erode else ndi.maximum_filter1d
    out = np.full(mask.shape, erode, dtype=bool)
    H = mask.shape[0]
    done = {}
    for dy, n in zip(range(-r, r + 1), rows):
        if n not in done:
            done[n] = filt(m8, int(n), axis=1, mode="constant", cval=0).view(bool)
        e = done[n]
        if dy == 0:
            if erode:
                out &= e
            else:
                out |= e
        elif erode:
            if dy > 0:
                out[:H - dy] &= e[dy:]
                out[H - dy:] = False
            else:
                out[-dy:] &= e[:H + dy]
                out[:-dy] = False
        elif dy > 0:
            out[:H - dy] |= e[dy:]
        else:
            out[-dy:] |= e[:H + dy]
    return out


def _clean(mask: np.ndarray, r_close: int, r_open: int) -> np.ndarray:
    from skimage import measure
    pad = 2 * r_close + 1
    m = np.pad(mask, pad)
    if r_close > 0:
        m = _disk_morphology(_disk_morphology(m, r_close, False), r_close, True)
    m = ndi.binary_fill_holes(m[pad:-pad, pad:-pad])
    if r_open > 0:
        m = _disk_morphology(_disk_morphology(m, r_open, True), r_open, False)
    lab = measure.label(m)
    if lab.max() == 0:
        return np.zeros_like(mask, dtype=bool)
    big = int(np.argmax(np.bincount(lab.ravel())[1:])) + 1
    return lab == big


def _texture_mask(g, highpass, energy, r_close, r_open, region=None):
    """Textured (wing) pixels; ``region`` (bool, like g), if given, is where the levels are
    learnt and outside which nothing is wing (a photograph on a canvas)."""
    from skimage import filters
    hp = g - ndi.gaussian_filter(g, highpass)
    rms = np.sqrt(ndi.gaussian_filter(hp * hp, energy))
    inside = rms if region is None else rms[region]
    e = np.log(rms + np.median(inside) + 1e-12)
    ei = e if region is None else e[region]
    if np.ptp(ei) < 1e-9:
        return np.zeros_like(g, dtype=bool)
    t = filters.threshold_otsu(ei)
    hi = np.median(ei[ei >= t])
    m = filters.apply_hysteresis_threshold(e, t, t + 0.5 * (hi - t))
    if region is not None:
        m &= region
    return _clean(m, r_close, r_open)


def _background(g):
    """The slowly varying background of a photograph: a large median, then a wide Gaussian
    (on a copy subsampled to about 400 px a side), brought back to full size."""
    step = max(1, int(round(max(g.shape) / 400)))
    small = g[::step, ::step]
    bg = ndi.gaussian_filter(ndi.median_filter(small, size=15), max(g.shape) / 20 / step)
    return ndi.zoom(bg, (g.shape[0] / bg.shape[0], g.shape[1] / bg.shape[1]), order=1)


def _dark_mask(g, r_close, r_open, bright=False, bg=None):
    """A wing darker (``bright``: brighter) than the background :func:`_background`.

    The median and the Gaussian commute with g -> 1 - g, so the bright mask of g is the dark
    mask of 1 - g, and one background ``bg`` serves both."""
    from skimage import filters
    bg = _background(g) if bg is None else bg
    d = ndi.gaussian_filter(g - bg if bright else bg - g, 1.0)
    if np.ptp(d) < 1e-9:
        return np.zeros_like(g, dtype=bool)
    t = filters.threshold_otsu(d)
    if t <= 0:
        return np.zeros_like(g, dtype=bool)
    return _clean(filters.apply_hysteresis_threshold(d, 0.5 * t, t), r_close, r_open)


def _border_level(g):
    """Median grey level of the image border (the background level)."""
    return float(np.median(np.r_[g[0], g[-1], g[1:-1, 0], g[1:-1, -1]]))


def binary_levels(image, *, tolerance: float = 0.05, fraction: float = 0.98):
    """The two grey levels of a (near-)binary image, or None.

    An image is a (near-)binary mask when at least ``fraction`` of its pixels lie
    within ``tolerance`` (of the grey range) of two levels at least 0.25 apart:
    the two most populated levels of a 64-bin histogram.  JPEG ringing and
    anti-aliased edges stay below the tolerance; photographs and processed
    images with a textured wing do not pass.

    Parameters
    ----------
    image : ndarray, shape (H, W)
        Grey levels (any range).

    Returns
    -------
    (low, high) : tuple of float, or None
        The two levels in the units of ``image``, or None if the image is not binary.
    """
    g = np.asarray(image, dtype=float)
    lo, span = float(g.min()), float(np.ptp(g))
    if span <= 0:
        return None
    q = (g - lo) / span
    h, edges = np.histogram(q, bins=64, range=(0.0, 1.0))
    centres = 0.5 * (edges[1:] + edges[:-1])
    order = np.argsort(h)[::-1]
    a = centres[order[0]]
    far = [k for k in order[1:] if abs(centres[k] - a) >= 0.25]
    if not far:
        return None
    b = centres[far[0]]
    a = float(np.median(q[np.abs(q - a) <= tolerance]))
    b = float(np.median(q[np.abs(q - b) <= tolerance]))
    near = (np.abs(q - a) <= tolerance) | (np.abs(q - b) <= tolerance)
    if near.mean() < fraction:
        return None
    a, b = sorted((a, b))
    return lo + a * span, lo + b * span


def _binary_mask(g, levels):
    """Wing of a binary mask of either polarity: the class that is not the background.

    The image is split at the mid-level; the background is the class holding
    most of the border pixels.  The wing is the largest component of the other
    class with its holes filled; no morphology, so its edge is the mask's edge.
    """
    from skimage import measure
    hi = g > 0.5 * (levels[0] + levels[1])
    border = np.r_[hi[0], hi[-1], hi[1:-1, 0], hi[1:-1, -1]]
    wing = ~hi if border.mean() > 0.5 else hi
    lab = measure.label(wing, connectivity=2)
    if lab.max() == 0:
        return np.zeros_like(wing)
    big = int(np.argmax(np.bincount(lab.ravel())[1:])) + 1
    return ndi.binary_fill_holes(lab == big)


def _plain_mask(g, r_open):
    """Wing on a flat background of either polarity: pixels away from the border level."""
    bgv = _border_level(g)
    m = np.abs(g - bgv) > 0.02 * max(float(np.ptp(g)), 1e-12)
    return _clean(m, 0, r_open)


def _at_working_size(fn, g, max_side, *args):
    """Run a photograph segmentation ``fn(g, *args)`` on ``g`` block-averaged to at most
    ``max_side`` pixels a side, and bring the mask back to full size (bilinear, 0.5 level).

    The filter widths and disk radii are in working pixels, so photographs of any
    size are treated alike, and the morphology costs the same for all of them.
    """
    f = int(np.ceil(max(g.shape) / max_side)) if max_side else 1
    if f <= 1:
        return fn(g, *args)
    H, W = g.shape
    h, w = H // f, W // f
    small = g[:h * f, :w * f].reshape(h, f, w, f).mean(axis=(1, 3))
    ms = fn(small, *args).astype(float)
    big = ndi.zoom(ms, (H / h, W / w), order=1, grid_mode=True, mode="nearest") >= 0.5
    return _clean(big, 0, 0)


def _photo_inside(g, plain, max_side, highpass, energy, closing, op, min_fraction):
    """The texture mask of a photograph pasted on a flat canvas (rotated or padded), or None.

    A wing cut out onto a flat background fills its plain mask; a photograph on a
    canvas does not: inside it, the texture route finds a wing covering well under
    the plain mask (< 70 %) with solidity >= 0.9.  Its levels are learnt away from
    the canvas (the plain mask eroded by three filter widths), and it runs at full size.
    """
    if not plain.any():
        return None
    h = g.copy()
    h[~plain] = float(np.median(g[plain]))
    region = ndi.binary_erosion(plain, iterations=int(np.ceil(3 * (highpass + energy))))
    if region.mean() < min_fraction:
        return None
    mt = _texture_mask(h, highpass, energy, closing, op, region)
    area = float(mt.sum())
    if mt.mean() >= min_fraction and area < 0.7 * float(plain.sum()) and _solidity(mt) >= 0.9:
        return mt
    return None


def _solidity(mask):
    from skimage import measure
    if not mask.any():
        return 0.0
    return float(measure.regionprops(mask.astype(np.uint8))[0].solidity)


def wing_mask(image, *, method: str = "auto", highpass: float = 1.5, energy: float = 4.0,
              closing: int = 6, opening: int | None = None, min_fraction: float = 0.01,
              max_side: int | None = None):
    """Segment the wing in a grey image.

    Parameters
    ----------
    image : ndarray, shape (H, W)
        Grey levels (any range).
    method : {"auto", "binary", "mask", "texture", "dark", "bright"}
        See the module docstring for the rules.  A (near-)binary image
        (:func:`binary_levels`) is always read as a binary mask, whatever its
        polarity, unless "texture", "dark" or "bright" is asked for.
    highpass, energy : float
        Gaussian widths in pixels of the high-pass and of the local RMS energy
        (texture method).
    closing, opening : int
        Disk radii in pixels of the closing and opening; ``opening`` defaults to
        8 for texture/dark and 1 for plain masks.
    min_fraction : float
        The wing must cover at least this fraction of the image.
    max_side : int or None
        The texture and dark methods run on the image block-averaged to at most
        this many pixels a side (the mask is brought back to full size); None
        (default): always at full size.  Faster on large photographs, but the
        filter widths then act at the coarser scale (on the 1505-px mosquito
        photograph, 800 halves the time but lets debris into the texture mask).
        Binary masks are always read at full size.

    Returns
    -------
    mask : ndarray of bool, shape (H, W)
    method : str
        The method used.

    Raises
    ------
    ValueError
        If no wing-sized component is found ("an image with no wing").
    """
    g = np.asarray(image, dtype=float)
    if g.ndim != 2:
        raise ValueError(f"image must be 2-D (grey), got shape {g.shape}")
    if not np.all(np.isfinite(g)):
        raise ValueError("image contains NaN or inf")
    if method not in MASK_METHODS:
        raise ValueError(f"method must be one of {', '.join(map(repr, MASK_METHODS))}, "
                         f"got {method!r}")
    if np.ptp(g) < 1e-6:
        raise ValueError("image: no wing found (the image is uniform)")
    g = (g - g.min()) / np.ptp(g)
    op = 8 if opening is None else int(opening)
    chosen = method
    levels = binary_levels(g) if method in ("auto", "mask", "binary") else None
    if method == "binary" and levels is None:
        raise ValueError("image is not a binary mask (fewer than 98 % of its pixels sit at "
                         "two grey levels); use method='auto', 'mask', 'texture' or 'dark'")
    if levels is not None:
        chosen = "binary"
        m = _binary_mask(g, levels)
    elif method == "auto":
        flat = np.mean(np.abs(g - _border_level(g)) <= 1e-6)
        if flat >= 0.2:
            chosen = "mask"
            m = _plain_mask(g, 1 if opening is None else op)
            inner = _photo_inside(g, m, max_side, highpass, energy, closing, op, min_fraction)
            if inner is not None:
                m, chosen = inner, "texture"
                log.info("wing_mask auto: a photograph on a flat canvas -> texture inside it")
        else:
            mt = _at_working_size(_texture_mask, g, max_side, highpass, energy, closing, op)
            st = _solidity(mt)
            if st >= 0.9 and mt.mean() >= min_fraction:
                m, chosen = mt, "texture"
            else:
                m, chosen, best = mt, "texture", st
                shared = {}                       # one background for both polarities

                def polar(gg, r_close, r_open, bright):
                    if "bg" not in shared:
                        shared["bg"] = _background(gg)
                    return _dark_mask(gg, r_close, r_open, bright, shared["bg"])
                for name in ("dark", "bright"):
                    mc = _at_working_size(polar, g, max_side, closing, op, name == "bright")
                    sc = _solidity(mc)
                    if sc > best:
                        m, chosen, best = mc, name, sc
            log.info("wing_mask auto: texture solidity %.3f -> %s", st, chosen)
    if chosen == "mask" and method != "auto":
        m = _plain_mask(g, 1 if opening is None else op)
    elif chosen == "texture" and method != "auto":
        m = _at_working_size(_texture_mask, g, max_side, highpass, energy, closing, op)
    elif chosen in ("dark", "bright") and method != "auto":
        m = _at_working_size(_dark_mask, g, max_side, closing, op, chosen == "bright")
    frac = float(m.mean())
    if frac < min_fraction or frac > 0.98:
        raise ValueError(f"image: no wing found (largest component covers {100 * frac:.2f}% of "
                         f"the image with method {chosen!r})")
    return m, chosen


def outline_from_mask(mask) -> np.ndarray:
    """Closed outline of a binary mask (1-px padding first, so edge-touching wings close).

    Returns
    -------
    ndarray, shape (M, 2)
        ``(x, y) = (column, row)`` pixel coordinates, first point not repeated at the end,
        traversed so that the signed area in (x, y) is positive.
    """
    from skimage import measure
    m = np.pad(np.asarray(mask, dtype=float), 1)
    cs = measure.find_contours(m, 0.5)
    if not cs:
        raise ValueError("mask: no outline found (empty mask)")
    c = max(cs, key=len) - 1.0
    xy = np.column_stack([c[:, 1], c[:, 0]])
    if np.allclose(xy[0], xy[-1]):
        xy = xy[:-1]
    if _signed_area(xy) < 0:
        xy = xy[::-1]
    return xy


def _signed_area(xy):
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


# ----------------------------------------------------------------------------- hinge
@dataclass(frozen=True)
class MarginSelection:
    """The margin cut out of a closed outline.

    Attributes
    ----------
    points : ndarray, shape (M, 2)
        The open margin from the anterior to the posterior hinge point.
    hinge : ndarray, shape (2, 2)
        Anterior and posterior hinge points (on the outline).
    outline : ndarray, shape (N, 2)
        The closed outline it was cut from.
    rule : str
        How the hinge points were found.
    """

    points: np.ndarray
    hinge: np.ndarray
    outline: np.ndarray
    rule: str


def _arc(outline, i, j):
    """Indices from i to j going forward round the closed outline."""
    n = outline.shape[0]
    k = (j - i) % n
    return (i + np.arange(k + 1)) % n


def _straightness(pts):
    seg = np.hypot(*np.diff(pts, axis=0).T).sum()
    return np.linalg.norm(pts[-1] - pts[0]) / max(seg, 1e-300)


def _polygon_axes(xy):
    """Area centroid and unit principal (long) axis of a closed polygon."""
    x, y = xy[:, 0], xy[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cr = x * y1 - x1 * y
    a = 0.5 * cr.sum()
    if abs(a) < 1e-12:
        c = xy.mean(axis=0)
        return c, np.linalg.svd(xy - c, full_matrices=False)[2][0]
    cx = ((x + x1) * cr).sum() / (6 * a)
    cy = ((y + y1) * cr).sum() / (6 * a)
    sxx = ((x * x + x * x1 + x1 * x1) * cr).sum() / (12 * a) - cx * cx
    syy = ((y * y + y * y1 + y1 * y1) * cr).sum() / (12 * a) - cy * cy
    sxy = ((x * y1 + 2 * x * y + 2 * x1 * y1 + x1 * y) * cr).sum() / (24 * a) - cx * cy
    vals, vecs = np.linalg.eigh(np.array([[sxx, sxy], [sxy, syy]]))
    return np.array([cx, cy]), vecs[:, int(np.argmax(vals))]


def _clipped_area(t, w, t0, upper):
    """Area of the polygon (t, w) clipped to t >= t0 (upper) or t <= t0 (Sutherland-Hodgman)."""
    s = (t - t0) if upper else (t0 - t)
    s1, t1, w1 = np.roll(s, -1), np.roll(t, -1), np.roll(w, -1)
    pt, pw = [], []
    for k in range(t.size):
        if s[k] >= 0:
            pt.append(t[k])
            pw.append(w[k])
        if (s[k] >= 0) != (s1[k] >= 0):
            lam = s[k] / (s[k] - s1[k])
            pt.append(t[k] + lam * (t1[k] - t[k]))
            pw.append(w[k] + lam * (w1[k] - w[k]))
    if len(pt) < 3:
        return 0.0
    return abs(_signed_area(np.column_stack([pt, pw])))


def _hull_deficit(t, w, t0, upper):
    """Area between the convex hull and the outline beyond the cut t0, over the hull's area there."""
    from scipy.spatial import ConvexHull
    hv = ConvexHull(np.column_stack([t, w])).vertices
    ah = _clipped_area(t[hv], w[hv], t0, upper)
    return (ah - _clipped_area(t, w, t0, upper)) / max(ah, 1e-300)


def width_profile(outline, *, samples: int = 241):
    """Cross-section widths of a closed outline along its principal axis.

    Parameters
    ----------
    outline : array_like, shape (N, 2)
        Closed outline (first point not repeated).
    samples : int
        Number of cuts, evenly spaced strictly inside the axial extent.

    Returns
    -------
    t : ndarray, shape (samples,)
        Axial positions of the cuts (from the area centroid, along ``axis``).
    width : ndarray, shape (samples,)
        Distance between the extreme crossings of the outline with each cut.
    centroid, axis : ndarray, shape (2,)
        Area centroid and unit long axis (the principal axis of the area).
    """
    xy = np.asarray(outline, dtype=float)
    c, ax = _polygon_axes(xy)
    t = (xy - c) @ ax
    w = (xy - c) @ np.array([-ax[1], ax[0]])
    g = np.linspace(t.min(), t.max(), samples + 2)[1:-1]
    return g, _widths_at(t, w, g), c, ax


def _widths_at(t, w, g):
    t1, w1 = np.roll(t, -1), np.roll(w, -1)
    lo, hi = np.minimum(t, t1), np.maximum(t, t1)
    out = np.zeros(g.size)
    for k, tt in enumerate(g):
        s = (lo < tt) & (hi >= tt) & (t != t1)
        if s.sum() < 2:
            continue
        lam = (tt - t[s]) / (t1[s] - t[s])
        ww = w[s] + lam * (w1[s] - w[s])
        out[k] = ww.max() - ww.min()
    return out


def auto_hinge(outline, *, image_shape=None, base_fraction: float = 0.3,
               skip_fraction: float = 0.03, end_fraction: float = 0.25,
               knob_fraction: float = 0.1, prominence: float = 0.05, samples: int = 241, details: bool = False):
    """Automatic hinge points: the narrowest neck of the outline near the wing base.

    Rule (geometric; the same for every order)
    ----
    1. **Axis.**  The long axis is the principal axis of the area enclosed by the
       outline; ``t`` is the position along it and the width ``w(t)`` is the
       distance between the extreme crossings of the outline with the cut
       perpendicular to the axis at ``t`` (:func:`width_profile`).
    2. **Base end.**  If ``image_shape`` is given and exactly one end of the axis
       (its outer 15 %) touches the image border, that end is the base: a wing
       cut by the frame is cut at the body.  Otherwise the base is the end whose
       outline is the less convex: the wing narrows into the hinge through a
       neck or notch, while the apex is a convex cap.  Concavity is the area
       between the convex hull and the outline within the outer ``end_fraction``
       of the length, as a fraction of the hull's area there.  (Width alone does
       not decide it: a mayfly forewing is as wide near its base as near its
       rounded apex.)
    3. **Cut.**  The hinge section is the narrowest cut in the base region,
       from ``u0`` to ``base_fraction`` of the length from the base tip.  ``u0``
       excludes the terminal cap, where the outline closes and the width falls
       to zero: normally ``u0 = skip_fraction``, but if the profile has a neck
       within ``knob_fraction`` of the base tip -- a local minimum of ``w``
       (3-point averaged) with a section at least ``prominence`` times the
       largest width wider on its basal side, i.e. a knob of hinge sclerites
       beyond a constriction (bees) -- ``u0`` is the most basal such neck, so the
       cut never falls inside the knob.  A wing that tapers monotonically into a
       pointed base (mayflies) is thus cut at ``skip_fraction``; a wing cut by
       the frame (Drosophila) at its narrowest section near the frame.
    4. The hinge points are the extreme crossings of that cut, and the margin is
       the outline on the distal side.  The anterior hinge point is the one with
       the smaller ``y``, i.e. the upper one in an image (rows grow downwards):
       all shared images have the costa at the top.  Give the points explicitly
       (or from landmarks) for other orientations.

    Parameters
    ----------
    outline : ndarray, shape (N, 2)
        Closed outline.
    image_shape : tuple of int, optional
        ``(H, W)``, used to detect the base by border contact.
    base_fraction, skip_fraction, end_fraction, knob_fraction : float
        Fractions of the axial length (see the rule).
    prominence : float
        Minimum depth of a neck, as a fraction of the largest width.
    samples : int
        Number of cuts in the width profile.
    details : bool
        Also return a dict with the profile, base end, cut position and reason.

    Returns
    -------
    ndarray, shape (2, 2)
        Anterior and posterior hinge points (points of the outline).
    dict, optional
        Only with ``details=True``.
    """
    xy = np.asarray(outline, dtype=float)
    if xy.ndim != 2 or xy.shape[1] != 2 or xy.shape[0] < 10:
        raise ValueError(f"outline must have shape (N >= 10, 2), got {xy.shape}")
    c, ax = _polygon_axes(xy)
    t = (xy - c) @ ax
    w = (xy - c) @ np.array([-ax[1], ax[0]])
    tmin, tmax = t.min(), t.max()
    length = tmax - tmin
    base_sign, reason = None, ""
    if image_shape is not None:
        H, W = image_shape[:2]
        on_border = ((xy[:, 0] <= 0.5) | (xy[:, 1] <= 0.5) |
                     (xy[:, 0] >= W - 1.5) | (xy[:, 1] >= H - 1.5))
        near_lo = bool(np.any(on_border & (t < tmin + 0.15 * length)))
        near_hi = bool(np.any(on_border & (t > tmax - 0.15 * length)))
        if near_lo != near_hi:
            base_sign, reason = (-1 if near_lo else 1), "base end touches the image border"
    conc = (_hull_deficit(t, w, tmin + end_fraction * length, False),
            _hull_deficit(t, w, tmax - end_fraction * length, True))
    if base_sign is None:
        base_sign = -1 if conc[0] > conc[1] else 1
        reason = f"base end less convex (hull deficit {max(conc):.3f} vs {min(conc):.3f})"
    # width profile from the base tip (u = 0) towards the apex
    g = np.linspace(0.0, base_fraction, samples)
    tt = (tmin + g * length) if base_sign < 0 else (tmax - g * length)
    wd = _widths_at(t, w, tt)
    ws = np.convolve(np.pad(wd, 1, mode="edge"), np.ones(3) / 3, mode="valid")
    wmax = np.ptp(w)
    basal_max = np.maximum.accumulate(ws)
    necks = [k for k in range(1, samples - 1)
             if g[k] <= knob_fraction and ws[k] <= ws[k - 1] and ws[k] <= ws[k + 1]
             and basal_max[k] - ws[k] >= prominence * wmax]
    k0 = necks[0] if necks else int(np.searchsorted(g, skip_fraction))
    k = k0 + int(np.argmin(ws[k0:]))
    how = (f"narrowest section distal of the knob (neck at {g[k0]:.3f} L)" if necks else
           f"narrowest section from {skip_fraction:g} L")
    tcut = tt[k]
    side = np.sign(t - tcut)
    side[side == 0] = 1
    cross = np.nonzero(side != np.roll(side, -1))[0]
    if cross.size < 2:
        raise ValueError("outline: automatic hinge rule found no section to cut")
    wc = w[cross]
    i0, i1 = cross[np.argmin(wc)], cross[np.argmax(wc)]
    distal = -base_sign
    a01, a10 = _arc(xy, i0, i1), _arc(xy, i1, i0)
    dist01 = np.mean(distal * (t[a01] - tcut) > 0)
    arc = a01 if dist01 >= np.mean(distal * (t[a10] - tcut) > 0) else a10
    pts = xy[arc]
    hinge = np.array([pts[0], pts[-1]]) if pts[0, 1] <= pts[-1, 1] else np.array([pts[-1], pts[0]])
    if not details:
        return hinge
    return hinge, {"axis": ax, "centroid": c, "base_sign": base_sign, "base_reason": reason,
                   "concavity": conc, "cut_fraction": float(g[k]), "cut_rule": how,
                   "profile": (g, ws / max(wmax, 1e-300))}


def hinge_from_line(outline, p, q) -> np.ndarray:
    """Hinge points where the line through ``p`` and ``q`` crosses a closed outline.

    The line is ``p + s (q - p)``; the first hinge point is the crossing nearest
    ``p`` (smallest ``|s|``), the second the first crossing beyond ``q`` (smallest
    ``s > max(1, s_first)``), so two seed points inside the wing base (e.g.
    landmarks on veins) give a cut right across it.

    Parameters
    ----------
    outline : array_like, shape (N, 2)
    p, q : array_like, shape (2,)

    Returns
    -------
    ndarray, shape (2, 2)
        The two crossing points (on the outline's segments).
    """
    xy = np.asarray(outline, dtype=float)
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    d = q - p
    if not np.all(np.isfinite(np.r_[p, q])) or np.hypot(*d) == 0:
        raise ValueError("hinge seeds must be two distinct finite points")
    nrm = np.array([-d[1], d[0]])
    side = (xy - p) @ nrm
    s1 = np.roll(side, -1)
    k = np.nonzero((side <= 0) != (s1 <= 0))[0]
    if k.size < 2:
        raise ValueError("hinge seeds: the line through them does not cross the outline twice")
    lam = side[k] / (side[k] - s1[k])
    x = xy[k] + lam[:, None] * (np.roll(xy, -1, axis=0)[k] - xy[k])
    s = (x - p) @ d / (d @ d)
    a = int(np.argmin(np.abs(s)))
    beyond = np.nonzero(s > max(1.0, s[a]))[0]
    if beyond.size == 0:
        raise ValueError("hinge seeds: the line through them leaves the outline before the "
                         "second seed")
    b = beyond[np.argmin(s[beyond])]
    return np.array([x[a], x[b]])


def select_margin(outline, hinge=None, *, image_shape=None, tolerance: float | None = None):
    """Cut the open margin out of a closed outline.

    Parameters
    ----------
    outline : array_like, shape (N, 2)
        Closed outline (first point not repeated).
    hinge : array_like, shape (2, 2), or None or "auto"
        Anterior and posterior hinge points in the outline's coordinates.  Each
        is snapped to the nearest outline point; the margin is the longer of the
        two arcs between them, ordered from the first point to the second.
        ``None``/``"auto"`` uses :func:`auto_hinge`.
    image_shape : tuple, optional
        Passed to :func:`auto_hinge`.
    tolerance : float, optional
        Largest allowed distance from a given hinge point to the outline;
        default ``max(3, 0.02 * perimeter / (2 pi))`` (3 px or 2 % of the outline radius).

    Returns
    -------
    MarginSelection
    """
    xy = np.asarray(outline, dtype=float)
    if xy.ndim != 2 or xy.shape[1] != 2 or xy.shape[0] < 10:
        raise ValueError(f"outline must have shape (N >= 10, 2), got {xy.shape}")
    rule = "user"
    if hinge is None or (isinstance(hinge, str) and hinge == "auto"):
        hinge = auto_hinge(xy, image_shape=image_shape)
        rule = "auto: narrowest section near the base"
    hp = np.asarray(hinge, dtype=float)
    if hp.shape != (2, 2) or not np.all(np.isfinite(hp)):
        raise ValueError(f"hinge must be two finite points, shape (2, 2), got {hp.shape}")
    perim = np.hypot(*np.diff(np.vstack([xy, xy[:1]]), axis=0).T).sum()
    tol = max(3.0, 0.02 * perim / (2 * np.pi)) if tolerance is None else float(tolerance)
    idx = []
    for k, q in enumerate(hp):
        d = np.hypot(*(xy - q).T)
        j = int(np.argmin(d))
        if d[j] > tol:
            raise ValueError(f"hinge point {k} ({q[0]:.4g}, {q[1]:.4g}) is off the contour: "
                             f"{d[j]:.3g} from the nearest outline point (tolerance {tol:.3g})")
        idx.append(j)
    if idx[0] == idx[1]:
        raise ValueError("hinge points snap to the same outline point; give two distinct points")
    a, b = _arc(xy, idx[0], idx[1]), _arc(xy, idx[1], idx[0])
    la = np.hypot(*np.diff(xy[a], axis=0).T).sum()
    lb = np.hypot(*np.diff(xy[b], axis=0).T).sum()
    pts = xy[a] if la >= lb else xy[b][::-1]
    return MarginSelection(pts, np.array([xy[idx[0]], xy[idx[1]]]), xy, rule)


def load_margin(path, hinge=None, *, mask_method: str = "auto"):
    """Load a margin from an image or a CSV file.

    A CSV holds either the open margin (used as is; ``hinge`` must then be None)
    or, if its ends coincide, a closed outline that is cut like an image outline.

    Parameters
    ----------
    path : str or path-like
        Image (``.png``, ``.jpg``, ...) or ``.csv``/``.txt`` file of points.
    hinge : None, "auto", array_like (2, 2), or a landmark hinge
        None/"auto": :func:`auto_hinge`; two points: snapped to the outline
        (anterior first); an object with ``points(image_path, image_shape)``
        returning two seeds and a ``mode`` ("points" or "line"), e.g.
        ``wingopt.tps.LandmarkHinge("file.tps", (6, 12))``: images only.
    mask_method : str
        Passed to :func:`wing_mask`.

    Returns
    -------
    points : ndarray, shape (M, 2)
        Open margin, anterior to posterior hinge.
    info : dict
        ``kind`` ("image" or "csv"), ``curvature`` (:func:`curvature_content`),
        and for images ``image``, ``mask``, ``mask_method``, ``outline``,
        ``hinge``, ``rule``.

    Raises
    ------
    ValueError
        Unreadable or empty file, too few points, NaN/inf, a self-intersecting
        curve, no wing in the image, or hinge points off the outline.
    """
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    if ext in (".csv", ".txt"):
        pts = read_contour_csv(path)
        if pts.shape[0] < 10:
            raise ValueError(f"path: {path!r} has {pts.shape[0]} points; a margin needs at "
                             "least 10")
        closed = np.linalg.norm(pts[0] - pts[-1]) <= 1e-9 * np.ptp(pts)
        if closed or hinge is not None:
            outline = pts[:-1] if closed else pts
            hit = _first_self_intersection(np.vstack([outline, outline[:1]]))
            if hit is not None:
                raise ValueError(f"path: the closed outline in {path!r} is self-intersecting "
                                 f"(segment {hit[0]} crosses segment {hit[1]}); expected a "
                                 "simple closed curve")
            sel = select_margin(outline, hinge)
            return sel.points, {"kind": "csv", "outline": sel.outline, "hinge": sel.hinge,
                                "rule": sel.rule, "curvature": curvature_content(sel.points)}
        pts = validate_points(pts, f"the points in {path!r}")
        return pts, {"kind": "csv", "curvature": curvature_content(pts)}
    if ext not in IMAGE_EXTENSIONS:
        raise ValueError(f"path: unsupported file type {ext!r}; expected an image "
                         f"({', '.join(IMAGE_EXTENSIONS)}) or a .csv contour")
    im = read_image(path)
    mask, used = wing_mask(im, method=mask_method)
    outline = outline_from_mask(mask)
    tol, rule = None, None
    if hasattr(hinge, "points") and callable(hinge.points):     # e.g. tps.LandmarkHinge
        seeds = np.asarray(hinge.points(path, im.shape), dtype=float)
        numbers = getattr(hinge, "numbers", "")
        if getattr(hinge, "mode", "points") == "line":
            hinge = hinge_from_line(outline, seeds[0], seeds[1])
            rule = f"landmarks {numbers}: line cut"
        else:
            tol = getattr(hinge, "tolerance", None)
            hinge, rule = seeds, "landmarks: nearest outline points"
    sel = select_margin(outline, hinge, image_shape=im.shape, tolerance=tol)
    pts = validate_points(sel.points, "margin", check_self_intersection=False)
    return pts, {"kind": "image", "image": im, "mask": mask, "mask_method": used,
                 "outline": outline, "hinge": sel.hinge, "rule": rule or sel.rule,
                 "curvature": curvature_content(pts)}


@dataclass(frozen=True)
class CurvatureContent:
    """How much a margin bends: lets a caller refuse to infer kappa from a straight line.

    Attributes
    ----------
    height : float
        Largest distance of the margin from its chord, in margin lengths (``max |y| / L``).
    turning : float
        Total absolute turning of the tangent (radians) of the margin resampled at
        ``samples`` equal arc-length steps (coarse enough to ignore pixel noise).
    chord : float
        Chord over length, ``d / L``.
    straight : bool
        ``height < height_tol``: too straight for stiffness inference.
    """

    height: float
    turning: float
    chord: float
    straight: bool


def curvature_content(points, *, height_tol: float = 0.02, samples: int = 64) -> CurvatureContent:
    """Curvature content of an ordered open margin (see :class:`CurvatureContent`).

    Parameters
    ----------
    points : array_like, shape (M, 2)
    height_tol : float
        A margin whose largest distance from the chord is below this fraction of
        its length is reported ``straight`` (a straight margin carries no
        information on kappa: the first integral is 0 = 0).
    samples : int
        Resampling for the turning.
    """
    pts = np.asarray(points, dtype=float)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    L = seg.sum()
    if not L > 0:
        raise ValueError("points: the margin has zero length")
    chord = pts[-1] - pts[0]
    d = float(np.hypot(*chord))
    e = chord / d if d > 0 else np.array([1.0, 0.0])
    height = float(np.max(np.abs(_cross(e, pts - pts[0])))) / L
    s = np.r_[0.0, np.cumsum(seg)]
    u = np.linspace(0.0, L, int(samples) + 1)
    r = np.column_stack([np.interp(u, s, pts[:, 0]), np.interp(u, s, pts[:, 1])])
    ang = np.unwrap(np.arctan2(*np.diff(r, axis=0).T[::-1]))
    turning = float(np.sum(np.abs(np.diff(ang))))
    return CurvatureContent(height, turning, d / L, bool(height < height_tol))


# ----------------------------------------------------------------------------- normalisation
@dataclass(frozen=True)
class NormalisedMargin:
    """A margin in normalised coordinates and the map back to the input's.

    Attributes
    ----------
    points : ndarray, shape (M, 2)
        ``(R (p - origin)) / scale`` with the reflection folded into ``R``:
        the first point at (0, 0), the last at (d, 0), the margin mostly at y > 0.
    origin : ndarray, shape (2,)
    matrix : ndarray, shape (2, 2)
        Orthogonal (rotation, possibly times a reflection).
    scale : float
        Length unit (the polyline length unless reset by :meth:`rescaled`).
    """

    points: np.ndarray
    origin: np.ndarray
    matrix: np.ndarray
    scale: float

    def to_input(self, xy) -> np.ndarray:
        """Map normalised points ``(K, 2)`` back to input coordinates."""
        xy = np.asarray(xy, dtype=float)
        return (xy * self.scale) @ self.matrix + self.origin

    def from_input(self, points) -> np.ndarray:
        """Map input points ``(K, 2)`` to normalised coordinates (the inverse of :meth:`to_input`)."""
        return ((np.asarray(points, dtype=float) - self.origin) @ self.matrix.T) / self.scale

    def rescaled(self, factor: float) -> NormalisedMargin:
        """Same map with the length unit multiplied by ``factor``."""
        return NormalisedMargin(self.points / factor, self.origin, self.matrix, self.scale * factor)


def normalise_margin(points) -> NormalisedMargin:
    """Translate, rotate, reflect and scale an ordered open margin.

    Parameters
    ----------
    points : array_like, shape (M, 2)

    Returns
    -------
    NormalisedMargin
        First point at the origin, last on +x, length 1 (polyline), and the
        margin on the y > 0 side of the chord (by its signed area), so that it
        runs clockwise: up, over, down.
    """
    pts = np.asarray(points, dtype=float)
    origin = pts[0].copy()
    chord = pts[-1] - origin
    dlen = np.hypot(*chord)
    if dlen <= 0:
        raise ValueError("points: the hinge points coincide (zero chord)")
    e1 = chord / dlen
    R = np.array([e1, [-e1[1], e1[0]]])        # rows: new x and y axes
    q = (pts - origin) @ R.T
    x, y = q[:, 0], q[:, 1]
    area = 0.5 * np.sum(x[:-1] * y[1:] - x[1:] * y[:-1])  # closed by the chord (y = 0)
    if area > 0:      # counter-clockwise above -> the margin is below the chord: reflect
        R = np.array([R[0], -R[1]])
    q = (pts - origin) @ R.T
    L = np.hypot(*np.diff(q, axis=0).T).sum()
    q /= L
    q[0] = 0.0
    q[-1, 1] = 0.0
    return NormalisedMargin(q, origin, R, float(L))


# ----------------------------------------------------------------------------- smoothing
@dataclass(frozen=True)
class SmoothMargin:
    """A smoothed margin on a uniform arc-length grid (normalised units).

    Attributes
    ----------
    s : ndarray, shape (n,)
        Arc length in [0, 1] of the smoothed curve.
    x, y, phi, dphi, ddphi : ndarray, shape (n,)
        Position, tangent angle and its first two derivatives in s.
    width : float
        Savitzky-Golay window length in units of the margin length.
    noise : float
        Estimated contour noise (standard deviation per coordinate), margin lengths.
    rule : str
        How ``width`` was chosen ("gcv", "noise" or "user").
    normalised : NormalisedMargin
        The map to the input's coordinates (scale = smoothed length).
    data : ndarray, shape (M, 2)
        The input points in the same normalised coordinates.
    gcv : dict
        The widths tried and their scores, and ``"window"``: the window as the ``smoothing``
        float that reproduces this smoothing on the same points, in any units or orientation
        (``width`` is in the smoothed length, which is shorter where the window cuts
        corners).
    """

    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    phi: np.ndarray
    dphi: np.ndarray
    ddphi: np.ndarray
    width: float
    noise: float
    rule: str
    normalised: NormalisedMargin
    data: np.ndarray
    gcv: dict = field(default_factory=dict, compare=False)

    @property
    def chord(self) -> float:
        """Chord length |r(1) - r(0)| in margin lengths."""
        return float(np.hypot(self.x[-1] - self.x[0], self.y[-1] - self.y[0]))

    @property
    def window(self) -> float:
        """The ``smoothing`` float that reproduces this smoothing (see ``gcv["window"]``)."""
        return float(self.gcv.get("window", self.width))


POLYORDER = 5


def _window_samples(width, h, m):
    """Odd Savitzky-Golay window (samples) for a width in margin lengths."""
    w = int(round(width / h))
    w = max(w, POLYORDER + 2)
    w = min(w, m - 1 if (m - 1) % 2 else m - 2)
    return w if w % 2 else w + 1


def _savgol_coeffs(window, derivs=range(4)):
    """Savitzky-Golay (order 5) convolution kernels for the derivatives ``derivs`` (per sample).

    The least-squares fit of a quintic to ``window`` samples, in the scaled abscissa
    ``x / half`` (well conditioned for any window) via a QR factorisation; row ``d`` of the
    result is the kernel (in convolution order) of the d-th derivative at the centre --
    :func:`scipy.signal.savgol_coeffs` ``(window, 5, deriv=d)``.
    """
    half = window // 2
    x = np.arange(half, -half - 1, -1, dtype=float) / max(half, 1)      # reversed: convolution
    V = x[:, None] ** np.arange(POLYORDER + 1)[None, :]
    Q, R = np.linalg.qr(V)
    out = []
    for d in derivs:
        e = np.zeros(POLYORDER + 1)
        e[d] = float(np.prod(np.arange(1, d + 1))) / max(half, 1) ** d
        out.append(Q @ np.linalg.solve(R.T, e))
    return np.asarray(out)


def _fft_len(n):
    return 1 << max(int(n) - 1, 1).bit_length()


class _Extended:
    """Both coordinates extended by point reflection through each hinge, and their spectra.

    One extension (``pad`` samples each side) and one FFT serve every window up to ``pad``:
    the odd reflection of a shorter pad is the inner part of the longer one.
    """

    def __init__(self, X, Y, pad):
        self.m = X.size
        self.pad = int(pad)
        ext = np.pad(np.vstack([X, Y]), ((0, 0), (self.pad, self.pad)), mode="reflect",
                     reflect_type="odd")
        self.n = _fft_len(ext.shape[1] + self.pad)
        self.spec = np.fft.rfft(ext, self.n, axis=1)

    def filter(self, window, derivs=range(4)):
        """Smoothed values/derivatives (per sample): array (len(derivs), 2, m)."""
        if window > self.pad:
            raise ValueError("window longer than the reflected extension")
        K = np.fft.rfft(_savgol_coeffs(window, derivs), self.n, axis=1)
        full = np.fft.irfft(self.spec[None, :, :] * K[:, None, :], self.n, axis=2)
        a = self.pad + window // 2
        return full[:, :, a:a + self.m]


def _smooth_xy(X, Y, window):
    """Savitzky-Golay (order 5) values and derivatives 0..3 per sample, point-reflected ends."""
    f = _Extended(X, Y, window).filter(window)
    return [[f[k, 0] for k in range(4)], [f[k, 1] for k in range(4)]]


def _centre_weight(window):
    return float(_savgol_coeffs(window, (0,))[0, window // 2])


def _noise_estimate(X, Y):
    """Noise std per coordinate from third differences (robust MAD), sample units."""
    d = np.concatenate([np.diff(X, 3), np.diff(Y, 3)])
    return 1.4826 * np.median(np.abs(d - np.median(d))) / np.sqrt(20.0)


def smooth_margin(points, *, smoothing="gcv", samples: int = 401, density: int | None = None,
                  widths=None, min_width: float = 0.0) -> SmoothMargin:
    """Smooth an ordered open margin and compute phi, phi', phi''.

    Method
    ------
    The points are normalised (:func:`normalise_margin`) and parametrised by the
    arc length ``t`` of a lightly pre-smoothed copy (an 11-point moving average,
    so that noise does not inflate the length), then resampled uniformly in
    ``t`` at ``density`` points (default: the input count, clipped to [400, 4000]).
    The chord line is subtracted from ``x(t)`` (the trend; ``y`` is already 0 at
    both ends), both coordinates are extended by point reflection through each
    hinge -- so the smoothed curve keeps its ends and has zero curvature there,
    ``y = phi' = 0`` at the hinges -- and smoothed by local polynomials of order 5
    (Savitzky-Golay) with derivatives of orders 0-3.  The window ``width`` is

    - ``"gcv"``: the minimiser of generalised cross-validation
      ``n RSS / (n - tr H)^2`` over a log grid of windows (``tr H`` is n times
      the filter's centre weight);
    - ``"noise"``: the largest window whose residual RMS does not exceed the
      noise estimated from third differences (discrepancy principle);
    - a float: the window length in units of the margin length.

    The smoothed curve's own arc length ``s`` is then computed, the unit of
    length is reset to it (so the margin length is 1), and phi and its
    derivatives are interpolated onto ``samples`` uniform points in s.

    Parameters
    ----------
    points : array_like, shape (M, 2)
    smoothing : {"gcv", "noise"} or float
    samples : int
        Output grid size n.
    density : int, optional
        Resampling density before smoothing.
    widths : array_like, optional
        Candidate windows (margin lengths) for "gcv"/"noise".
    min_width : float
        Floor on the automatically chosen window (margin lengths).  Pixel outlines
        need one: GCV sees bristle- and fringe-scale wiggles as signal and picks
        windows below 1 % of L (see :data:`IMAGE_MIN_WIDTH`).

    Returns
    -------
    SmoothMargin
    """
    norm = normalise_margin(points)
    q = norm.points
    t, X, Y, t_raw = _resample(q, density)
    h = t[1] - t[0]
    x0, x1 = X[0], X[-1]
    Xd = X - (x0 + (x1 - x0) * t)              # the chord line is the trend
    noise = _noise_estimate(q[:, 0] - (x0 + (x1 - x0) * t_raw), q[:, 1])
    window, rule, wins, scores = _choose_window(Xd, Y, h, noise, smoothing, widths, min_width)
    width = window * h
    (xs, x1d, x2d, x3d), (ys, y1d, y2d, y3d) = _smooth_xy(Xd, Y, window)
    xs = xs + x0 + (x1 - x0) * t
    x1d = x1d / h + (x1 - x0)
    derivs = (x1d, x2d / h**2, x3d / h**3, y1d / h, y2d / h**2, y3d / h**3)
    sg, xg, yg, phig, d1, d2, Ls = _on_arc_length(xs, ys, derivs, h, int(samples))
    norm2 = norm.rescaled(Ls)
    log.debug("smooth_margin: window %.3g (%s), noise %.3g, length factor %.5f",
              width, rule, noise, Ls)
    return SmoothMargin(sg, xg, yg, phig, d1, d2, float(width / Ls), float(noise / Ls), rule,
                        norm2, norm2.points, {"widths": wins * h, "scores": np.asarray(scores),
                                              "window": float(width)})


def _resample(q, density):
    """Uniform resampling in the arc length of a lightly pre-smoothed copy:
    (t (m,), X (m,), Y (m,), t_raw (M,) the raw points' parameters)."""
    k = 5 if q.shape[0] > 30 else 1
    qs = np.column_stack([ndi.uniform_filter1d(np.pad(q[:, i], 2 * k, mode="reflect",
                                                      reflect_type="odd"), 2 * k + 1)[2 * k:-2 * k]
                          for i in (0, 1)])
    t_raw = np.r_[0.0, np.cumsum(np.hypot(*np.diff(qs, axis=0).T))]
    t_raw /= t_raw[-1]
    m = int(np.clip(q.shape[0] if density is None else density, 400, 4000))
    t = np.linspace(0.0, 1.0, m)
    return t, np.interp(t, t_raw, q[:, 0]), np.interp(t, t_raw, q[:, 1]), t_raw


def _choose_window(Xd, Y, h, noise, smoothing, widths, min_width):
    """The Savitzky-Golay window (samples) by the smoothing rule: (window, rule, candidates, scores)."""
    m = Xd.size
    if widths is None:
        wins = np.unique(np.geomspace(POLYORDER + 4, m // 2, 36).astype(int) | 1)
    else:
        wins = np.unique([_window_samples(float(w), h, m) for w in np.atleast_1d(widths)])
    if not isinstance(smoothing, str):
        if isinstance(smoothing, bool):
            raise TypeError("smoothing must be 'gcv', 'noise' or a float")
        try:
            width = float(smoothing)
        except (TypeError, ValueError):
            raise TypeError(f"smoothing must be 'gcv', 'noise' or a float, "
                            f"got {type(smoothing).__name__}") from None
        if not np.isfinite(width) or width <= 0:
            raise ValueError(f"smoothing width must be > 0, got {width!r}")
        return _window_samples(width, h, m), "user", wins, []
    if smoothing not in ("gcv", "noise"):
        raise ValueError(f"smoothing must be 'gcv', 'noise' or a width > 0, got {smoothing!r}")
    scores, rss_list = [], []
    ext = _Extended(Xd, Y, int(np.max(wins)))      # one extension and FFT for all windows
    for W in wins:
        xs, ys = ext.filter(int(W), (0,))[0]
        rss = float(np.sum((xs - Xd) ** 2 + (ys - Y) ** 2))
        tr = m * _centre_weight(int(W))
        rss_list.append(rss)
        scores.append(2 * m * rss / max(2 * m - 2 * tr, 1e-300) ** 2)
    scores = np.asarray(scores)
    if smoothing == "gcv":
        window = int(wins[int(np.argmin(scores))])
    else:
        rms = np.sqrt(np.asarray(rss_list) / (2 * m))
        ok = np.nonzero(rms <= max(noise, 1e-12))[0]
        window = int(wins[ok[-1]]) if ok.size else int(wins[0])
    rule = smoothing
    if min_width > 0 and window * h < min_width:
        window = _window_samples(float(min_width), h, m)
        rule = f"{smoothing} (raised to the floor {min_width:g})"
    return window, rule, wins, scores


def _on_arc_length(xs, ys, derivs, h, samples):
    """Tangent angle and its derivatives on ``samples`` uniform points of the smoothed
    curve's own arc length, with the unit of length reset to that curve's length."""
    x1d, x2d, x3d, y1d, y2d, y3d = derivs
    v2 = x1d**2 + y1d**2
    v = np.sqrt(v2)
    qc = x1d * y2d - y1d * x2d
    dq = x1d * y3d - y1d * x3d
    dv2 = 2 * (x1d * x2d + y1d * y2d)
    k1 = qc / v**3                                  # phi' per unit length
    dk1_dt = dq / v**3 - 1.5 * qc * dv2 / v**5
    k2 = dk1_dt / v
    phi = np.unwrap(np.arctan2(y1d, x1d))
    sl = np.r_[0.0, np.cumsum(0.5 * (v[1:] + v[:-1]) * h)]
    Ls = sl[-1]
    su = sl / Ls
    sg = np.linspace(0.0, 1.0, samples)
    xg = np.interp(sg, su, xs) / Ls
    yg = np.interp(sg, su, ys) / Ls
    phig = np.interp(sg, su, phi)
    d1 = np.interp(sg, su, k1) * Ls
    d2 = np.interp(sg, su, k2) * Ls**2
    yg[0] = yg[-1] = 0.0
    d1[0] = d1[-1] = 0.0
    return sg, xg, yg, phig, d1, d2, Ls
