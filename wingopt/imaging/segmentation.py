"""Segmenting the wing in a grey image, and its closed outline.

:func:`wing_mask` segments the wing by one of these routes:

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
level (unless the photograph routes find, inside that mask, a wing covering
under 70 % of it: a photograph pasted on a flat canvas).  Otherwise, of the
``"texture"``/``"dark"``/``"bright"`` masks with solidity >= 0.9 (:data:`SOLID`),
the one whose outline lies on the sharpest grey-level step (the blade's edge; the
texture route's outline lies a few energy widths outside it), and with none solid the
most solid (on a photograph of one polarity the other's mask is empty: its Otsu
threshold is not positive).  When the dark (bright) mask wins and the texture mask is
solid and holds it, the two are combined, ``"texture+dark"`` (``"texture+bright"``):
the dark mask's edge, and the texture mask, pulled in by its halo, where the blade is
too pale for the dark route (the rule: :func:`_choose_route`).  The choice uses no
width in pixels: it is the same for the same wing at any size.  A (near-)binary image (:func:`binary_levels`) is
read as a binary mask.  A photograph turned or padded on a flat canvas (the non-canvas
pixels fill >= 95 % of their smallest rectangle) is segmented inside that rectangle, which
is then the wing's frame (``details["frame"]``).

Scale: the photograph routes' widths are set for a wing of :data:`REFERENCE_SIZE` px (the
square root of its area).  A first pass measures the wing, the routes run on the image
block-averaged by ``round(size / REFERENCE_SIZE)`` (widths scaled by the remainder when it
is off by more than :data:`SIZE_TOLERANCE`), and the outline is traced on that working mask
in full-size coordinates: the same wing at any pixel size gives the same outline, scaled.

:func:`outline_from_mask` gives the longest iso-contour of the 1-px padded mask, in
pixel coordinates ``(x, y) = (column, row)``.
"""

from __future__ import annotations

import logging

import numpy as np
from scipy import ndimage as ndi
from scipy.spatial import ConvexHull, QhullError
from skimage import filters, measure

from .hinge import width_profile
from .image import frame_edges, frame_runs, image_frame, on_frame
from .polyline import signed_area
from .raster import block_mean, clean_mask, disk_morphology, fill_holes, interior, upsample_mask

__all__ = [
    "MASK_METHODS",
    "REFERENCE_SIZE",
    "NoWingFound",
    "binary_levels",
    "outline_from_mask",
    "wing_mask",
]

log = logging.getLogger(__name__)

MASK_METHODS = ("auto", "binary", "mask", "texture", "dark", "bright")

#: A segmented region must differ from its surroundings by at least this much, in grey
#: level (mean difference over the image's standard deviation) or in texture (|log| of the
#: ratio of high-pass RMS inside to outside).  Real wings: 0.7 and above (photographs),
#: 2.0 (masks); random noise: below 0.05.
MIN_CONTRAST = 0.3


class NoWingFound(ValueError):
    """The image holds no wing-like object (a ``ValueError``; batch status ``NO_WING_FOUND``).

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.imaging.segmentation import NoWingFound, wing_mask
    >>> try:
    ...     wing_mask(np.full((50, 80), 0.5))
    ... except NoWingFound as exc:
    ...     print(isinstance(exc, ValueError), exc)
    True image: no wing-like object found (the image is uniform)
    """


def _contrast(g: np.ndarray, m: np.ndarray) -> float:
    """How much the region ``m`` differs from the rest of ``g`` (grey level or texture)."""
    k = max(1, max(g.shape) // 1000)  # statistics on at most ~1000 px a side
    g, m = g[::k, ::k], m[::k, ::k]
    if m.all() or not m.any():
        return 0.0
    level = abs(float(g[m].mean()) - float(g[~m].mean())) / (float(g.std()) + 1e-12)
    hp = g - ndi.gaussian_filter(g, 2.0)
    e_in, e_out = np.sqrt(np.mean(hp[m] ** 2)), np.sqrt(np.mean(hp[~m] ** 2))
    texture = abs(float(np.log((e_in + 1e-12) / (e_out + 1e-12))))
    return max(level, texture)


def _texture_mask(g, highpass, energy, r_close, r_open, region=None, within=None):
    """Textured (wing) pixels; ``region`` (bool, like g), if given, is where the levels are
    learnt, and ``within`` (default ``region``) where the wing may be (a photograph on a
    canvas)."""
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
    within = region if within is None else within
    if within is not None:
        m &= within
    return clean_mask(m, r_close, r_open)


#: The background's median runs on the working image subsampled to about
#: ``400 / BACKGROUND_STRIDE`` px a side, over a window of ``15 / BACKGROUND_STRIDE`` of its
#: pixels: the same 15-px window of the 400-px copy, one sample in ``BACKGROUND_STRIDE**2``.
BACKGROUND_STRIDE = 3


def _background(g):
    """The slowly varying background of a photograph: a large median, then a wide Gaussian
    (on a copy subsampled to about 400 px a side, the median on every third of its pixels
    each way: :data:`BACKGROUND_STRIDE`), brought back to full size.

    The Gaussian (a twentieth of the image) is what sets the background; the median only keeps
    the wing's own dark veins out of it, and on the sparser grid it does so for a ninth of the
    samples and 1/81 of the work (on the shared photographs the masks move by 1-2 px and the
    routes stay the same)."""
    step = max(1, int(round(max(g.shape) / 400))) * BACKGROUND_STRIDE
    small = g[::step, ::step]
    size = (15 + BACKGROUND_STRIDE - 1) // BACKGROUND_STRIDE
    bg = ndi.gaussian_filter(ndi.median_filter(small, size=size), max(g.shape) / 20 / step)
    return ndi.zoom(bg, (g.shape[0] / bg.shape[0], g.shape[1] / bg.shape[1]), order=1)


def _darkness(g, smooth):
    """How much darker than its background :func:`_background` each pixel is, smoothed by a
    Gaussian of ``smooth`` pixels.  Its negative is the brightness, to the last bit (the
    Gaussian of g - bg), so one serves both polarities of :func:`_dark_mask`."""
    return ndi.gaussian_filter(_background(g) - g, smooth)


def _dark_mask(g, r_close, r_open, bright=False, smooth=1.0, within=None, darkness=None):
    """A wing darker (``bright``: brighter) than the background :func:`_background`, its
    darkness (:func:`_darkness`; ``darkness``, if given, is that of g) smoothed by a Gaussian
    of ``smooth`` pixels.  The median and the Gaussian commute with g -> 1 - g, so the bright
    mask of g is the dark mask of 1 - g.  ``within`` (bool, like g): where the wing may be."""
    darkness = _darkness(g, smooth) if darkness is None else darkness
    d = -darkness if bright else darkness
    if np.ptp(d) < 1e-9:
        return np.zeros_like(g, dtype=bool)
    t = filters.threshold_otsu(d)
    if t <= 0:
        return np.zeros_like(g, dtype=bool)
    m = filters.apply_hysteresis_threshold(d, 0.5 * t, t)
    if within is not None:
        m &= within
    return clean_mask(m, r_close, r_open)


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

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.imaging.segmentation import binary_levels
    >>> img = np.zeros((40, 60))
    >>> img[10:30, 15:45] = 255.0
    >>> binary_levels(img)
    (0.0, 255.0)
    >>> print(binary_levels(np.random.default_rng(0).random((40, 60))))
    None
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
    hi = g > 0.5 * (levels[0] + levels[1])
    border = np.r_[hi[0], hi[-1], hi[1:-1, 0], hi[1:-1, -1]]
    wing = ~hi if border.mean() > 0.5 else hi
    lab = measure.label(wing, connectivity=2)
    if lab.max() == 0:
        return np.zeros_like(wing)
    big = int(np.argmax(np.bincount(lab.ravel())[1:])) + 1
    return fill_holes(lab == big)


def _plain_mask(g, r_open):
    """Wing on a flat background of either polarity: pixels away from the border level."""
    bgv = _border_level(g)
    m = np.abs(g - bgv) > 0.02 * max(float(np.ptp(g)), 1e-12)
    return clean_mask(m, 0, r_open)


#: The wing's size (square root of its area, pixels) for which the default filter widths and
#: disk radii of the photograph routes were chosen: the shared Drosophila photographs
#: (310-390 px, median 345).
REFERENCE_SIZE = 350.0

#: Within this factor of :data:`REFERENCE_SIZE` the widths are used as they are (they serve
#: the shared photographs from 310 px to the 430 px of the raw mosquito photograph).
SIZE_TOLERANCE = 1.5

#: The first, size-finding pass runs on the image block-averaged to about this many pixels a side.
FIRST_PASS_SIDE = 640


def _outline_at(ms, f, shape):
    """The outline of a working-size mask in full-size pixel coordinates: working pixel i
    covers full pixels i f .. (i + 1) f - 1, centred at (i + 1/2) f - 1/2 (clipped to the frame
    lines -1/2 and W - 1/2, H - 1/2, where a partial last block ends)."""
    xy = outline_from_mask(ms)
    if f <= 1:
        return xy
    H, W = shape
    xy = (xy + 0.5) * f - 0.5
    xy[:, 0] = np.clip(xy[:, 0], -0.5, W - 0.5)
    xy[:, 1] = np.clip(xy[:, 1], -0.5, H - 0.5)
    return xy


def _scale_plan(size, scale):
    """(block factor f, width factor r) for a wing of ``size`` px (sqrt of area) at full size,
    or for a given ``scale`` (the wing's size over :data:`REFERENCE_SIZE`)."""
    s = size / REFERENCE_SIZE if scale is None else float(scale)
    f = max(1, int(round(s)))
    r = s / f
    if 1.0 / SIZE_TOLERANCE <= r <= SIZE_TOLERANCE:
        r = 1.0
    return f, r


def _photo_region(g, level):
    """The photograph in an image of a photograph on a flat canvas at ``level``: the pixels
    off that level (flat pixels inside the photograph, isolated or thin, are its own), the
    largest component, holes filled."""
    canvas = np.abs(g - level) <= 1e-6
    canvas = disk_morphology(disk_morphology(canvas, 2, True), 2, False)
    lab = measure.label(~canvas, connectivity=1)
    if lab.max() == 0:
        return np.zeros_like(canvas)
    big = int(np.argmax(np.bincount(lab.ravel())[1:])) + 1
    return fill_holes(lab == big)


def _rectangle(mask):
    """The smallest-area rectangle round a mask's outline: (its corners, shape (4, 2), in
    ``(x, y)``; the mask's area over the rectangle's)."""
    xy = outline_from_mask(mask)
    hull = xy[ConvexHull(xy).vertices]
    best = None
    for k in range(hull.shape[0]):
        d = hull[(k + 1) % hull.shape[0]] - hull[k]
        n = float(np.hypot(*d))
        if n == 0:
            continue
        u = d / n
        v = np.array([-u[1], u[0]])
        a, b = hull @ u, hull @ v
        area = float(np.ptp(a) * np.ptp(b))
        if best is None or area < best[0]:
            best = (area, u, v, a.min(), a.max(), b.min(), b.max())
    area, u, v, a0, a1, b0, b1 = best
    corners = np.array([a0 * u + b0 * v, a1 * u + b0 * v, a1 * u + b1 * v, a0 * u + b1 * v])
    return corners, abs(signed_area(xy)) / max(area, 1e-300)


#: Pixels dropped along the edge of a photograph on a canvas (resampled, mixed with the canvas).
CANVAS_EDGE = 2


def _canvas_photo(g, region, w, min_fraction):
    """The wing in a photograph (``region``) turned or padded on a flat canvas: (mask, route), or None.

    The canvas and the photograph's outer :data:`CANVAS_EDGE` pixels are filled with the
    nearest photograph pixel (no step at the photograph's edge for the filters to see), the
    levels are learnt away from the edge (three filter widths in), and the wing may reach
    the edge.  The texture route, or (solidity under 0.9) the most solid of the texture, dark
    and bright routes; None unless the wing covers under 70 % of the photograph with
    solidity >= 0.9.
    """
    inner = ndi.binary_erosion(
        region, iterations=CANVAS_EDGE, border_value=1
    )  # not at the image's edge
    learn = ndi.binary_erosion(region, iterations=int(np.ceil(3 * (w["highpass"] + w["energy"]))))
    if learn.mean() < min_fraction:
        return None
    idx = ndi.distance_transform_edt(~inner, return_distances=False, return_indices=True)
    h = g[idx[0], idx[1]]
    masks = {
        "texture": _texture_mask(
            h, w["highpass"], w["energy"], w["closing"], w["opening"], learn, inner
        )
    }
    dark = _darkness(h, w["smooth"])  # one for both polarities
    for name in ("dark", "bright"):
        masks[name] = _dark_mask(
            h, w["closing"], w["opening"], name == "bright", within=inner, darkness=dark
        )
    m, chosen = _choose_route(h, masks, w, min_fraction, inner)  # as on a plain photograph
    if (
        m.mean() >= min_fraction
        and float(m.sum()) < 0.7 * float(region.sum())
        and _solidity(m) >= 0.9
    ):
        return m, chosen
    return None


def _solidity(mask):
    """The mask's area over its convex hull's (0 for an empty mask).

    The hull is that of the corners of the mask's boundary pixels (every pixel of the mask
    lies in it), its area the polygon's: no hull image is rasterised.  It is larger than
    the pixel count of scikit-image's hull image by about half a pixel per unit of hull
    perimeter, so on the shared photographs the solidity is 0.001-0.002 lower."""
    if not mask.any():
        return 0.0
    edge = mask & ~interior(mask, False)
    r, c = np.nonzero(edge)
    corners = np.concatenate([np.c_[c + dx, r + dy] for dx in (-0.5, 0.5) for dy in (-0.5, 0.5)])
    try:
        area = ConvexHull(corners).volume
    except QhullError:  # all on one line: a one-pixel-wide mask is its own hull
        return 1.0
    return float(mask.sum()) / max(float(area), 1e-300)


#: A route's mask is *solid* (a whole blade, not its veins or a ragged fringe) at this solidity.
SOLID = 0.9


def _edge_strength(g, mask, smooth, within=None, gm=None):
    """How sharply the grey level steps across a mask's outline: the mean gradient magnitude
    (Gaussian derivative of width ``smooth``; ``gm``, if given, is that gradient magnitude of
    ``g``) on the mask's boundary pixels, over the standard deviation of ``g`` (inside
    ``within``, default all of it): scale-free at the working size."""
    b = mask & ~interior(mask, True)
    if within is not None:
        b &= within
    if not b.any():
        return 0.0
    if gm is None:
        gm = ndi.gaussian_gradient_magnitude(g, max(float(smooth), 0.5))
    sd = float(g[within].std()) if within is not None else float(g.std())
    return float(gm[b].mean()) / (sd + 1e-12)


#: The texture route's halo round a dark (bright) mask of the same blade is at most this many
#: energy widths (the shared photographs: 1.2-2.5); farther, the dark mask is another region.
HALO_LIMIT = 4.0


def _median_distance(m, pixels):
    """The median distance of the ``pixels`` (bool) from the nearest pixel of ``m`` (non-empty):
    ``np.median(ndi.distance_transform_edt(~m)[pixels])``, the transform on the smallest
    rectangle that holds both (every pixel of ``m`` is in it, so the distances are the same)."""
    rows = np.flatnonzero((m | pixels).any(axis=1))
    cols = np.flatnonzero((m | pixels).any(axis=0))
    box = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
    return float(np.median(ndi.distance_transform_edt(~m[box])[pixels[box]]))


def _choose_route(g, masks, w, min_fraction, within=None):
    """The auto route among the photograph routes' masks (dict route -> mask), found with the
    widths ``w``: (mask, route).

    Of the solid masks (solidity >= :data:`SOLID`, covering >= ``min_fraction``), the one whose
    outline lies on the sharpest grey-level step (:func:`_edge_strength`): the blade's edge.
    The texture route's outline lies a few energy widths outside the blade, on the flank of
    that step, wherever the blade is darker (or brighter) than its background; it wins only
    where the grey level alone finds no solid blade (a membrane as pale as the background).
    With no solid mask, the most solid one.

    When the sharpest is the dark (bright) mask and the texture mask is solid too, holds
    it (>= 95 % of its pixels) and lies round it by a halo (the median distance of its
    outline from the dark mask) of at most :data:`HALO_LIMIT` energy widths, the two are
    combined (route ``"texture+dark"``): the dark mask, where the blade has a grey-level
    edge, united with the texture mask pulled in by its halo (eroded by it, the image's
    edge not eroding, and opened like the routes' masks, so that a speck the halo joined to
    the blade stays off), which keeps the pale parts of the blade (a pale alula or hind lobe)
    that the grey level alone loses.  A solid texture mask with a wider halo round the dark
    one holds more than that blade (the dark route found a darker part): the texture route."""
    solidity = {k: _solidity(v) for k, v in masks.items()}
    log.info("wing_mask auto: solidity %s", ", ".join(f"{k} {v:.3f}" for k, v in solidity.items()))
    solid = {k: v for k, v in masks.items() if solidity[k] >= SOLID and v.mean() >= min_fraction}
    if not solid:
        k = max(masks, key=solidity.get)
        return masks[k], k
    gm = ndi.gaussian_gradient_magnitude(g, max(float(w["smooth"]), 0.5))  # one for every mask
    scores = {k: _edge_strength(g, v, w["smooth"], within, gm) for k, v in solid.items()}
    log.info(
        "wing_mask auto: solid routes, edge strength %s",
        ", ".join(f"{k} {v:.3f}" for k, v in scores.items()),
    )
    k = max(scores, key=scores.get)
    m, mt = solid[k], solid.get("texture")
    if k == "texture" or mt is None or np.mean(mt[m]) < 0.95:
        return m, k
    edge = mt & ~interior(mt, True)
    if within is not None:
        edge &= within
    halo = _median_distance(m, edge) if edge.any() else 0.0
    if halo > HALO_LIMIT * w["energy"]:
        log.info("wing_mask auto: texture halo %.1f px round the %s mask: texture", halo, k)
        return mt, "texture"
    r, ro = int(round(halo)), int(w["opening"])
    core = mt
    if r > 0:  # outside the image counts as wing: no erosion there
        core = disk_morphology(np.pad(mt, r, mode="edge"), r, True)[r:-r, r:-r]
    if ro > 0:  # opened like the routes' masks: no thin links
        core = disk_morphology(disk_morphology(np.pad(core, ro, mode="edge"), ro, True), ro, False)[
            ro:-ro, ro:-ro
        ]
    log.info("wing_mask auto: %s edge, texture halo %.1f px -> texture+%s", k, halo, k)
    return clean_mask(m | core, 0, 0), f"texture+{k}"


def _along_frame(m):
    """The longest run of a mask's outline along the image frame, over the mask's largest
    width, and the frame edge it runs along: (ratio, edge) or (0, None)."""
    if m.mean() < 0.001:
        return 0.0, None
    xy = outline_from_mask(m)
    seg = np.hypot(*(np.roll(xy, -1, axis=0) - xy).T)
    corners = image_frame(m.shape)
    runs = frame_runs(on_frame(xy, corners, 0.25), seg, np.zeros(xy.shape[0], dtype=bool))
    if not runs:
        return 0.0, None
    e, length, _ = max(runs, key=lambda r: r[1])
    return length / max(float(np.max(width_profile(xy)[1])), 1e-300), frame_edges(corners)[e]


def _photo_mask(g, method, w, min_fraction):
    """The photograph routes (everything but a binary mask) on ``g`` with widths ``w``:
    (mask, route, frame).  ``g`` is already at its working size; ``frame`` is None, or the
    corners of a photograph turned or padded on a flat canvas (its smallest rectangle)."""
    if method == "mask":
        return _plain_mask(g, w["plain_opening"]), "mask", None
    if method == "texture":
        return (
            _texture_mask(g, w["highpass"], w["energy"], w["closing"], w["opening"]),
            "texture",
            None,
        )
    if method in ("dark", "bright"):
        return (
            _dark_mask(g, w["closing"], w["opening"], method == "bright", smooth=w["smooth"]),
            method,
            None,
        )
    level = _border_level(g)
    flat = np.mean(np.abs(g - level) <= 1e-6)
    if flat >= 0.2:
        region = _photo_region(g, level)
        corners, fill = _rectangle(region) if region.any() else (image_frame(g.shape), 0.0)
        if abs(signed_area(corners)) < 0.98 * g.size:  # else: the flat pixels are clipped ones
            if fill >= 0.95 and region.mean() >= min_fraction:
                inner = _canvas_photo(g, region, w, min_fraction)
                if inner is not None:
                    log.info(
                        "wing_mask auto: a photograph on a flat canvas -> %s inside it", inner[1]
                    )
                    return inner[0], inner[1], corners
            return _plain_mask(g, w["plain_opening"]), "mask", None
    mt = _texture_mask(g, w["highpass"], w["energy"], w["closing"], w["opening"])
    dark = _darkness(g, w["smooth"])  # one for both polarities
    masks = {"texture": mt}
    for name in ("dark", "bright"):
        masks[name] = _dark_mask(g, w["closing"], w["opening"], name == "bright", darkness=dark)
    m, chosen = _choose_route(g, masks, w, min_fraction)
    log.info("wing_mask auto: -> %s", chosen)
    if chosen in ("dark", "bright"):
        w["texture_along_frame"] = _along_frame(mt)  # see wing_mask's details
    return m, chosen, None


def wing_mask(
    image,
    *,
    method: str = "auto",
    highpass: float = 1.5,
    energy: float = 4.0,
    closing: int = 6,
    opening: int | None = None,
    min_fraction: float = 0.01,
    scale: float | None = None,
    details: bool = False,
):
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
        (texture method), for a wing of :data:`REFERENCE_SIZE` (see ``scale``).
    closing, opening : int
        Disk radii in pixels of the closing and opening, for a wing of
        :data:`REFERENCE_SIZE`; ``opening`` defaults to 8 for texture/dark and 1 for
        plain masks.
    min_fraction : float
        The wing must cover at least this fraction of the image.
    scale : float or None
        The wing's size (square root of its area) over :data:`REFERENCE_SIZE`.  The
        photograph routes run on the image block-averaged by ``f = round(scale)`` (at
        least 1), with every width and radius multiplied by ``scale / f`` (unless that
        is within :data:`SIZE_TOLERANCE` of 1), and the mask is brought back to full
        size: the same wing at any pixel size is segmented alike, and a large
        photograph costs what the reference one does.  None (default): measured by a
        first pass on the image block-averaged to about :data:`FIRST_PASS_SIDE` px a
        side (the second pass is skipped when it would repeat the first; measured again
        on the second, a third pass when that changes the plan).  Binary
        masks are always read at full size.
    details : bool
        Also return a dict: ``scale`` (the one used), ``factor`` (f), ``widths``, and
        ``outline``: the wing's outline traced on the working-size mask, in full-size
        pixel coordinates (:func:`outline_from_mask` of the mask at full size when f = 1).
        The same wing at k times the pixels then gives k times the same outline.
        ``frame``: None, or the corners (4, 2) of a photograph turned or padded on a flat
        canvas (the photograph's smallest rectangle), and ``frame_tolerance``: how far
        from that frame (pixels) the wing's outline may stop where the photograph cuts it.
        ``texture_along_frame``: when the auto route chose the dark or bright mask, the
        texture route's (its longest run along the image frame over its largest width, the
        edge), else ``(0, None)``: a pale blade cut along its length by the frame shows
        there even when the darker veins alone were segmented.

    Returns
    -------
    mask : ndarray of bool, shape (H, W)
    method : str
        The method used: one of :data:`MASK_METHODS` but ``"auto"``, or ``"texture+dark"``
        / ``"texture+bright"`` (auto only: see the module docstring).
    details : dict, optional
        Only with ``details=True``.

    Raises
    ------
    NoWingFound
        A ``ValueError``: no wing-sized component, or a region that differs from its
        surroundings neither in grey level nor in texture (noise), "no wing-like object".

    Examples
    --------
    A half-ellipse blade, dark on a light background: as a binary mask, and blurred and
    noisy as a photograph (the dark route finds it to within a fraction of a percent of
    the image's pixels).

    >>> from scipy import ndimage as ndi
    >>> from wingopt.imaging.segmentation import wing_mask
    >>> import numpy as np
    >>> yy, xx = np.mgrid[:120, :200]
    >>> wing = (((xx - 90) / 80) ** 2 + ((yy - 25) / 70) ** 2 <= 1) & (yy >= 25)
    >>> image = np.where(wing, 0.2, 0.9)
    >>> mask, route = wing_mask(image)
    >>> route, bool((mask == wing).all())
    ('binary', True)
    >>> photo = ndi.gaussian_filter(image, 1.5) + 0.02 * np.random.default_rng(1).standard_normal(image.shape)
    >>> mask, route = wing_mask(photo, scale=0.3)
    >>> route, round(float((mask != wing).mean()), 3)
    ('dark', 0.002)
    """
    g = np.asarray(image)
    if g.ndim != 2:
        raise ValueError(f"image must be 2-D (grey), got shape {g.shape}")
    if not np.issubdtype(g.dtype, np.number) or np.issubdtype(g.dtype, np.complexfloating):
        raise TypeError(f"image must be real numbers, got dtype {g.dtype}")
    if not np.all(np.isfinite(g)):
        raise ValueError("image contains NaN or inf")
    if method not in MASK_METHODS:
        raise ValueError(
            f"method must be one of {', '.join(map(repr, MASK_METHODS))}, got {method!r}"
        )
    if scale is not None and not (np.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be a positive number or None, got {scale!r}")
    lo, span = float(g.min()), float(np.ptp(g))
    if span < 1e-6:
        raise NoWingFound("image: no wing-like object found (the image is uniform)")
    g = (g.astype(np.float32 if g.size > 4e6 else np.float64) - lo) / span
    k = int(np.ceil(np.sqrt(g.size / 4e6)))  # large images: every k-th pixel tells
    levels = binary_levels(g[::k, ::k]) if method in ("auto", "mask", "binary") else None
    if method == "binary" and levels is None:
        raise ValueError(
            "image is not a binary mask (fewer than 98 % of its pixels sit at "
            "two grey levels); use method='auto', 'mask', 'texture' or 'dark'"
        )
    info = {
        "scale": 1.0,
        "factor": 1,
        "widths": None,
        "frame": None,
        "frame_tolerance": None,
        "texture_along_frame": (0.0, None),
    }
    if levels is not None:
        m, chosen = _binary_mask(g, levels), "binary"
    else:

        def widths(r):
            return {
                "highpass": highpass * r,
                "energy": energy * r,
                "smooth": r,
                "closing": max(1, int(round(closing * r))),
                "opening": max(1, int(round((8 if opening is None else opening) * r))),
                "plain_opening": max(1, int(round((1 if opening is None else opening) * r))),
            }

        def run(f, r):
            small = block_mean(g, f)
            ws = widths(r)
            out = _photo_mask(small, method, ws, min_fraction)
            info["texture_along_frame"] = ws.get("texture_along_frame", (0.0, None))
            return out

        if scale is None:
            f1 = max(1, int(round(max(g.shape) / FIRST_PASS_SIDE)))
            out = run(f1, 1.0)
            size = float(np.sqrt(out[0].sum())) * f1
            f, r = _scale_plan(size, None) if out[0].any() else (f1, 1.0)
            if (f, r) != (f1, 1.0):
                out = run(f, r)
                # measured again at the planned size (a route's halo at the wrong scale biases
                # the first pass): one more pass if that changes the plan
                size2 = float(np.sqrt(out[0].sum())) * f
                plan = _scale_plan(size2, None) if out[0].any() else (f, r)
                if plan != (f, r):
                    (f, r), size = plan, size2
                    out = run(f, r)
            m, chosen, frame = out
            log.info(
                "wing_mask: wing %.0f px (sqrt of area) -> block factor %d, widths x %.3g",
                size,
                f,
                r,
            )
        else:
            f, r = _scale_plan(None, scale)
            m, chosen, frame = run(f, r)
        info = {
            **info,
            "scale": f * r,
            "factor": f,
            "widths": widths(r),
            "working_mask": m,
            "frame": None if frame is None else (frame + 0.5) * f - 0.5,
            "frame_tolerance": None if frame is None else (CANVAS_EDGE + 4.0) * f,
        }
        m = upsample_mask(m, f, g.shape)
    frac = float(m.mean())
    if frac < min_fraction or frac > 0.98:
        raise NoWingFound(
            f"image: no wing-like object found (largest component covers "
            f"{100 * frac:.2f}% of the image with method {chosen!r})"
        )
    if chosen != "binary":
        c = _contrast(g, m)
        if c < MIN_CONTRAST:
            raise NoWingFound(
                f"image: no wing-like object found (the segmented region, {100 * frac:.0f}% of the "
                f"image with method {chosen!r}, differs from its surroundings neither in grey level "
                f"nor in texture: contrast {c:.2f}, a wing has >= {MIN_CONTRAST})"
            )
    if not details:
        return m, chosen
    info["outline"] = _outline_at(info.pop("working_mask", m), info["factor"], g.shape)
    return m, chosen, info


def outline_from_mask(mask) -> np.ndarray:
    """Closed outline of a binary mask (1-px padding first, so edge-touching wings close).

    Returns
    -------
    ndarray, shape (M, 2)
        ``(x, y) = (column, row)`` pixel coordinates, first point not repeated at the end,
        traversed so that the signed area in (x, y) is positive.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.imaging.segmentation import outline_from_mask
    >>> mask = np.zeros((10, 12), dtype=bool)
    >>> mask[2:6, 3:9] = True                         # 4 rows by 6 columns
    >>> xy = outline_from_mask(mask)
    >>> xy.min(axis=0).tolist(), xy.max(axis=0).tolist()
    ([2.5, 1.5], [8.5, 5.5])
    """
    mask = np.asarray(mask, dtype=bool)
    rows, cols = np.nonzero(mask.any(axis=1))[0], np.nonzero(mask.any(axis=0))[0]
    if rows.size == 0:
        raise ValueError("mask: no outline found (empty mask)")
    r0, c0 = int(rows[0]), int(cols[0])  # trace the bounding box only
    m = np.pad(mask[r0 : rows[-1] + 1, c0 : cols[-1] + 1].astype(np.float32), 1)
    cs = measure.find_contours(m, 0.5)
    if not cs:
        raise ValueError("mask: no outline found (empty mask)")
    c = max(cs, key=len).astype(float) - 1.0 + np.array([r0, c0], dtype=float)
    xy = np.column_stack([c[:, 1], c[:, 0]])
    if np.allclose(xy[0], xy[-1]):
        xy = xy[:-1]
    if signed_area(xy) < 0:
        xy = xy[::-1]
    return xy
