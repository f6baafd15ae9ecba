"""The hinge: where the margin is cut out of a wing's closed outline.

- :func:`auto_hinge` -- the narrowest neck of the outline near the wing base;
- :func:`hinge_from_line` -- where a line through two seeds (landmarks) crosses the outline;
- :func:`select_margin` -- the open margin between two hinge points, given or automatic
  (first point = anterior), as a :class:`MarginSelection`;
- :func:`anterior_first` -- which end of a margin is the anterior (costal) one;
- :func:`width_profile` -- the outline's cross-section widths along its long axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from .image import image_frame, on_frame
from .polyline import signed_area

__all__ = [
    "MarginSelection",
    "anterior_first",
    "auto_hinge",
    "hinge_from_line",
    "select_margin",
    "width_profile",
]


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

    Examples
    --------
    A blade with a straight costa along the top and a bowed hind margin, whose stalk
    (the base) runs off the right edge of a 120 x 200 image:

    >>> import numpy as np
    >>> from wingopt.imaging.segmentation import outline_from_mask
    >>> yy, xx = np.mgrid[:120, :200]
    >>> wing = (((xx - 90) / 80) ** 2 + ((yy - 25) / 70) ** 2 <= 1) & (yy >= 25)
    >>> wing |= (xx >= 150) & (yy >= 25) & (yy <= 45)          # a stalk cut by the frame
    >>> outline = outline_from_mask(wing)
    >>> from wingopt.imaging.hinge import select_margin
    >>> sel = select_margin(outline, image_shape=wing.shape)
    >>> sel.hinge.tolist(), sel.rule
    ([[193.0, 24.5], [196.0, 45.5]], 'auto: narrowest section near the base')
    >>> bool((sel.points[0] == sel.hinge[0]).all()), sel.points.shape[0] < sel.outline.shape[0]
    (True, True)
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
    return abs(signed_area(np.column_stack([pt, pw])))


def _hull_deficit(t, w, t0, upper):
    """Area between the convex hull and the outline beyond the cut t0, over the hull's area there."""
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

    Examples
    --------
    A 40 x 10 rectangle: 10 wide all along its long (x) axis.

    >>> import numpy as np
    >>> from wingopt.imaging.hinge import width_profile
    >>> rect = np.array([[0, 0], [20, 0], [40, 0], [40, 10], [20, 10], [0, 10]], dtype=float)
    >>> t, width, centroid, axis = width_profile(rect, samples=5)
    >>> width.round(6).tolist(), centroid.tolist(), np.abs(axis).round(6).tolist()
    ([10.0, 10.0, 10.0, 10.0, 10.0], [20.0, 5.0], [1.0, 0.0])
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


def auto_hinge(
    outline,
    *,
    image_shape=None,
    frame=None,
    frame_tolerance: float = 1.0,
    base_fraction: float = 0.3,
    skip_fraction: float = 0.03,
    end_fraction: float = 0.25,
    knob_fraction: float = 0.1,
    prominence: float = 0.05,
    samples: int = 241,
    details: bool = False,
):
    """Automatic hinge points: the narrowest neck of the outline near the wing base.

    Rule (geometric; the same for every order):

    1. **Axis.**  The long axis is the principal axis of the area enclosed by the
       outline; ``t`` is the position along it and the width ``w(t)`` is the
       distance between the extreme crossings of the outline with the cut
       perpendicular to the axis at ``t`` (:func:`width_profile`).
    2. **Base end.**  If ``image_shape`` (or ``frame``) is given and exactly one end of
       the axis (its outer 15 %) touches the frame, that end is the base: a wing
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
       the outline on the distal side.
    5. **Anterior.**  The margin's apex is its point farthest from the midpoint of
       the hinge points; it splits the margin into two halves.  The anterior
       (costal) half is the straighter one: the one whose area between it and its
       chord (hinge point to apex), over the chord's square, is the smaller
       (:func:`anterior_first`).  The rule uses neither the image's axes nor its
       handedness, so a wing turned by any angle or mirrored gets the same
       anterior point.  (On the 20 shared wings of five orders the costal half's
       ratio is 0.07-0.12, the posterior's 0.09-0.20.)  Give the points
       explicitly (or from landmarks) to override it.

    Parameters
    ----------
    outline : ndarray, shape (N, 2)
        Closed outline.
    image_shape : tuple of int, optional
        ``(H, W)``, used to detect the base by contact with the image's frame.
    frame : array_like, shape (4, 2), optional
        The photograph's frame when it is not the image's (a photograph turned or padded
        on a flat canvas, from :func:`~wingopt.imaging.segmentation.wing_mask`).
    frame_tolerance : float
        Largest distance (pixels) of an outline point from the frame for contact.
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

    Examples
    --------
    A blade with a straight costa along the top and a bowed hind margin, whose stalk
    (the base) runs off the right edge of a 120 x 200 image:

    >>> import numpy as np
    >>> from wingopt.imaging.segmentation import outline_from_mask
    >>> yy, xx = np.mgrid[:120, :200]
    >>> wing = (((xx - 90) / 80) ** 2 + ((yy - 25) / 70) ** 2 <= 1) & (yy >= 25)
    >>> wing |= (xx >= 150) & (yy >= 25) & (yy <= 45)          # a stalk cut by the frame
    >>> outline = outline_from_mask(wing)
    >>> from wingopt.imaging.hinge import auto_hinge
    >>> hinge, info = auto_hinge(outline, image_shape=wing.shape, details=True)
    >>> hinge.tolist()                              # the costal (upper) point first
    [[193.0, 24.5], [196.0, 45.5]]
    >>> info["base_reason"], round(info["cut_fraction"], 2)
    ('base end touches the image border', 0.03)

    Turned by 90 degrees (x, y) -> (y, 199 - x), the same points come back in the same
    order (the rule does not use the image's axes):

    >>> turned = np.column_stack([outline[:, 1], 199 - outline[:, 0]])
    >>> auto_hinge(turned, image_shape=(200, 120)).tolist()
    [[24.5, 6.0], [45.5, 3.0]]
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
    if image_shape is not None or frame is not None:
        corners = image_frame(image_shape) if frame is None else frame
        on_border = on_frame(xy, corners, frame_tolerance) >= 0
        near_lo = bool(np.any(on_border & (t < tmin + 0.15 * length)))
        near_hi = bool(np.any(on_border & (t > tmax - 0.15 * length)))
        if near_lo != near_hi:
            base_sign, reason = (-1 if near_lo else 1), "base end touches the image border"
    conc = (
        _hull_deficit(t, w, tmin + end_fraction * length, False),
        _hull_deficit(t, w, tmax - end_fraction * length, True),
    )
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
    necks = [
        k
        for k in range(1, samples - 1)
        if g[k] <= knob_fraction
        and ws[k] <= ws[k - 1]
        and ws[k] <= ws[k + 1]
        and basal_max[k] - ws[k] >= prominence * wmax
    ]
    k0 = necks[0] if necks else int(np.searchsorted(g, skip_fraction))
    k = k0 + int(np.argmin(ws[k0:]))
    how = (
        f"narrowest section distal of the knob (neck at {g[k0]:.3f} L)"
        if necks
        else f"narrowest section from {skip_fraction:g} L"
    )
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
    hinge = np.array([pts[0], pts[-1]]) if anterior_first(pts) else np.array([pts[-1], pts[0]])
    if not details:
        return hinge
    return hinge, {
        "axis": ax,
        "centroid": c,
        "base_sign": base_sign,
        "base_reason": reason,
        "concavity": conc,
        "cut_fraction": float(g[k]),
        "cut_rule": how,
        "profile": (g, ws / max(wmax, 1e-300)),
    }


def _bow(half):
    """Area between an open curve and its chord, over the chord's square."""
    chord = float(np.hypot(*(half[-1] - half[0])))
    return abs(signed_area(half)) / max(chord * chord, 1e-300)


def anterior_first(margin) -> bool:
    """Whether an open margin runs from its anterior (costal) hinge point: rule 5 of
    :func:`auto_hinge`.

    The apex is the margin's point farthest from the midpoint of its ends; of the two
    halves it splits the margin into, the costal one is the straighter (the smaller
    area between it and its chord, over the chord's square).  Invariant under turning,
    mirroring and scaling the margin.

    Parameters
    ----------
    margin : array_like, shape (M, 2)
        The open margin from one hinge point to the other.

    Returns
    -------
    bool
        True when the first point is the anterior hinge point.

    Examples
    --------
    A blade with a straight leading edge and a bowed trailing edge, drawn either way:

    >>> import numpy as np
    >>> from wingopt.imaging.hinge import anterior_first
    >>> t = np.linspace(0.0, 1.0, 50)
    >>> costa = np.column_stack([4 * t, 1 + 0.2 * np.sin(np.pi * t)])
    >>> back = np.column_stack([4 * t[::-1], -1.5 * np.sin(np.pi * t[::-1])])
    >>> margin = np.vstack([costa, back[1:]])
    >>> anterior_first(margin), anterior_first(margin[::-1])
    (True, False)
    >>> anterior_first(margin * [1, -1])      # mirrored: still the costa first
    True
    """
    pts = np.asarray(margin, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 3:
        raise ValueError(f"margin must have shape (M >= 3, 2), got {pts.shape}")
    mid = 0.5 * (pts[0] + pts[-1])
    k = int(np.argmax(np.hypot(*(pts - mid).T)))
    k = min(max(k, 1), pts.shape[0] - 2)
    return _bow(pts[: k + 1]) <= _bow(pts[k:])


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

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.imaging.hinge import hinge_from_line
    >>> square = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], dtype=float)
    >>> hinge_from_line(square, [5, 4], [5, 6]).tolist()      # a vertical cut at x = 5
    [[5.0, 0.0], [5.0, 10.0]]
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
        raise ValueError(
            "hinge seeds: the line through them leaves the outline before the second seed"
        )
    b = beyond[np.argmin(s[beyond])]
    return np.array([x[a], x[b]])


def select_margin(
    outline,
    hinge=None,
    *,
    image_shape=None,
    frame=None,
    frame_tolerance: float = 1.0,
    tolerance: float | None = None,
):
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
    image_shape, frame, frame_tolerance : optional
        Passed to :func:`auto_hinge`.
    tolerance : float, optional
        Largest allowed distance from a given hinge point to the outline;
        default ``max(3, 0.02 * perimeter / (2 pi))`` (3 px or 2 % of the outline radius).

    Returns
    -------
    MarginSelection

    Examples
    --------
    A blade with a straight costa along the top and a bowed hind margin, whose stalk
    (the base) runs off the right edge of a 120 x 200 image:

    >>> import numpy as np
    >>> from wingopt.imaging.segmentation import outline_from_mask
    >>> yy, xx = np.mgrid[:120, :200]
    >>> wing = (((xx - 90) / 80) ** 2 + ((yy - 25) / 70) ** 2 <= 1) & (yy >= 25)
    >>> wing |= (xx >= 150) & (yy >= 25) & (yy <= 45)          # a stalk cut by the frame
    >>> outline = outline_from_mask(wing)
    >>> from wingopt.imaging.hinge import select_margin
    >>> auto = select_margin(outline, image_shape=wing.shape)
    >>> given = select_margin(outline, [[196, 45], [193, 25]])      # given: their order kept
    >>> given.rule, given.hinge.tolist(), bool(np.allclose(given.points, auto.points[::-1]))
    ('user', [[196.0, 45.5], [193.0, 24.5]], True)
    """
    xy = np.asarray(outline, dtype=float)
    if xy.ndim != 2 or xy.shape[1] != 2 or xy.shape[0] < 10:
        raise ValueError(f"outline must have shape (N >= 10, 2), got {xy.shape}")
    rule = "user"
    if hinge is None or (isinstance(hinge, str) and hinge == "auto"):
        hinge = auto_hinge(
            xy, image_shape=image_shape, frame=frame, frame_tolerance=frame_tolerance
        )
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
            raise ValueError(
                f"hinge point {k} ({q[0]:.4g}, {q[1]:.4g}) is off the contour: "
                f"{d[j]:.3g} from the nearest outline point (tolerance {tol:.3g})"
            )
        idx.append(j)
    if idx[0] == idx[1]:
        raise ValueError("hinge points snap to the same outline point; give two distinct points")
    a, b = _arc(xy, idx[0], idx[1]), _arc(xy, idx[1], idx[0])
    la = np.hypot(*np.diff(xy[a], axis=0).T).sum()
    lb = np.hypot(*np.diff(xy[b], axis=0).T).sum()
    pts = xy[a] if la >= lb else xy[b][::-1]
    return MarginSelection(pts, np.array([xy[idx[0]], xy[idx[1]]]), xy, rule)
