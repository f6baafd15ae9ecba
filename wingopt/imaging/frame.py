"""Where a wing's outline runs along the image frame, and whether a hinge cut explains it.

A photograph often cuts the wing at its base: the outline then runs along the frame
there, and the automatic hinge (:func:`~wingopt.imaging.hinge.auto_hinge`) cuts the
margin off distal of it.  A photograph that cuts the blade itself (its tip or base
half, its anterior or posterior half) gives an outline with a straight stretch along
the frame that no hinge cut explains, and a "margin" that is partly the frame.

Rule (:func:`frame_contact`)
----
The outline's points on the frame (on the image's outermost pixel boundary, or on the
edge of a photograph turned or padded on a flat canvas) form *runs*: maximal stretches
along one edge.  The wing is **truncated** when

1. a run is longer than a cut at the hinge can be: ``hinge_factor`` (1.5) times the
   hinge's width, or ``width_factor`` (0.7) times the wing's largest width
   (:func:`~wingopt.imaging.hinge.width_profile`), whichever is smaller -- the frame
   cuts the wing where it is wider than its base; or
2. the margin itself lies on the frame over more than ``margin_fraction`` (5 %) of its
   length -- a tip that grazes the frame is tolerated, a cut along the blade is not.

Given hinge points (``--hinge``) or landmarks override the rule: the user then says
where the wing is cut (:func:`~wingopt.imaging.margin.load_margin` flags only
automatic hinges).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial import cKDTree

from wingopt.results.status import Status

from .hinge import width_profile
from .image import frame_edges, frame_runs, image_frame, on_frame

__all__ = ["FrameContact", "FrameRun", "bridge_gaps", "frame_contact", "with_frame_check"]


@dataclass(frozen=True)
class FrameRun:
    """One stretch of the outline along one edge of the image frame.

    Attributes
    ----------
    edge : str
        ``"left"``, ``"right"``, ``"top"`` or ``"bottom"``.
    length : float
        Its length along the outline, pixels.
    in_margin : float
        The part of ``length`` that belongs to the margin (the rest is basal of the hinge).
    """

    edge: str
    length: float
    in_margin: float


@dataclass(frozen=True)
class FrameContact:
    """The outline's contact with the image frame, and the verdict of the truncation rule.

    Attributes
    ----------
    runs : tuple of FrameRun
        Longest first.
    outline_length, margin_length, hinge_width, width : float
        Pixels: the closed outline's perimeter, the margin's length, the distance between
        the hinge points, and the wing's largest cross-section.
    allowed : float
        The longest run a hinge cut explains (rule 1), pixels.
    margin_contact : float
        Total length of the margin on the frame, pixels.
    truncated : bool
        The rule's verdict.
    message : str
        Why (empty when not truncated).
    """

    runs: tuple
    outline_length: float
    margin_length: float
    hinge_width: float
    width: float
    allowed: float
    margin_contact: float
    truncated: bool
    message: str


def frame_contact(
    outline,
    margin,
    hinge,
    image_shape,
    *,
    frame=None,
    tolerance: float = 0.25,
    hinge_factor: float = 1.5,
    width_factor: float = 0.7,
    margin_fraction: float = 0.05,
    bridge: float = 0.1,
) -> FrameContact:
    """The outline's runs along the image frame and the truncation rule (module docstring).

    Parameters
    ----------
    outline : array_like, shape (N, 2)
        The closed outline in pixel coordinates ``(x, y) = (column, row)``, as
        :func:`~wingopt.imaging.segmentation.outline_from_mask` gives it.
    margin : array_like, shape (M, 2)
        The open margin cut out of it (its points are points of ``outline``).
    hinge : array_like, shape (2, 2)
        The hinge points.
    image_shape : tuple of int
        ``(H, W)`` of the image.
    frame : array_like, shape (4, 2), optional
        The corners of the photograph's frame, when it is not the image's (a photograph
        turned or padded on a flat canvas: :func:`~wingopt.imaging.segmentation.wing_mask`
        gives it); default :func:`~wingopt.imaging.image.image_frame`.
    tolerance : float
        Largest distance (pixels) of an outline point from the frame's line for it to lie
        on the frame (the outline of a mask that touches the image's edge runs on it).
    hinge_factor, width_factor, margin_fraction : float
        The rule's limits.
    bridge : float
        A stretch of the outline that leaves an edge and comes back to it, never farther
        from that edge's line than ``bridge`` times the wing's largest width (a notch of the
        mask where the frame cuts the blade), is part of the run along it
        (:func:`bridge_gaps`).

    Returns
    -------
    FrameContact
    """
    xy = np.asarray(outline, dtype=float)
    mg = np.asarray(margin, dtype=float)
    hp = np.asarray(hinge, dtype=float)
    if xy.ndim != 2 or xy.shape[1] != 2 or xy.shape[0] < 10:
        raise ValueError(f"outline must have shape (N >= 10, 2), got {xy.shape}")
    if mg.ndim != 2 or mg.shape[1] != 2 or mg.shape[0] < 2:
        raise ValueError(f"margin must have shape (M >= 2, 2), got {mg.shape}")
    if hp.shape != (2, 2):
        raise ValueError(f"hinge must have shape (2, 2), got {hp.shape}")
    if len(image_shape) < 2 or min(image_shape[:2]) < 1:
        raise ValueError(f"image_shape must be (H, W) with H, W >= 1, got {image_shape!r}")
    nxt = np.roll(xy, -1, axis=0)
    seg = np.hypot(*(nxt - xy).T)
    # a segment is in the margin when both its ends are margin points
    d, _ = cKDTree(mg).query(xy)
    in_m = d <= 1e-9
    in_margin = in_m & np.roll(in_m, -1)
    corners = image_frame(image_shape) if frame is None else np.asarray(frame, dtype=float)
    names = frame_edges(corners)
    edge = on_frame(xy, corners, float(tolerance))
    width = float(np.max(width_profile(xy)[1]))
    edge = bridge_gaps(edge, on_frame(xy, corners, max(float(tolerance), bridge * width)))
    runs = sorted(
        (FrameRun(names[e], length, inm) for e, length, inm in frame_runs(edge, seg, in_margin)),
        key=lambda r: -r.length,
    )
    per = float(seg.sum())
    mlen = float(np.hypot(*np.diff(mg, axis=0).T).sum())
    hw = float(np.hypot(*(hp[1] - hp[0])))
    allowed = min(hinge_factor * hw, width_factor * width)
    contact = float(sum(r.in_margin for r in runs))
    msg = ""
    if runs and runs[0].length > allowed:
        r = runs[0]
        msg = (
            f"the wing is cut by the image frame along the {r.edge} edge ({r.length:.0f} px, "
            f"{r.length / per:.2f} of the outline's length; a cut at the hinge would be at most "
            f"{allowed:.0f} px: {hinge_factor:g} x the hinge's {hw:.0f} px or {width_factor:g} x the "
            f"wing's width {width:.0f} px); give the hinge points (--hinge or landmarks) if the "
            "wing is whole"
        )
    elif contact > margin_fraction * mlen:
        r = max(runs, key=lambda q: q.in_margin)
        msg = (
            f"the wing is cut by the image frame along the {r.edge} edge: {contact:.0f} px of the "
            f"margin ({contact / mlen:.2f} of its length, {contact / per:.2f} of the outline's) "
            f"lie on the frame (at most {margin_fraction:g} of the margin may); give the hinge "
            "points (--hinge or landmarks) if the wing is whole"
        )
    return FrameContact(tuple(runs), per, mlen, hw, width, float(allowed), contact, bool(msg), msg)


def bridge_gaps(edge, near):
    """Frame-edge labels with the gaps between two contacts with the same edge filled where
    the outline stays near that edge.

    Parameters
    ----------
    edge : array_like of int, shape (N,)
        Per point of a closed outline, the frame side it lies on, or -1
        (:func:`~wingopt.imaging.image.on_frame` with a tight tolerance).
    near : array_like of int, shape (N,)
        The same with a loose tolerance.

    Returns
    -------
    ndarray of int, shape (N,)
        ``edge`` with every maximal stretch of points off side ``e``, between two points on
        ``e``, set to ``e`` when all its points are near ``e`` (``near == e``).

    Examples
    --------
    >>> from wingopt.imaging.frame import bridge_gaps
    >>> bridge_gaps([0, 0, -1, -1, 0, 0, -1, 2], [0, 0, 0, 0, 0, 0, -1, 2]).tolist()
    [0, 0, 0, 0, 0, 0, -1, 2]
    """
    e = np.asarray(edge, dtype=int).copy()
    nr = np.asarray(near, dtype=int)
    n = e.size
    on = np.nonzero(e >= 0)[0]
    if on.size < 2 or on.size == n:
        return e
    for a, b in zip(on, np.roll(on, -1)):
        gap = (a + 1 + np.arange((b - a - 1) % n)) % n
        if gap.size and e[a] == e[b] and np.all(nr[gap] == e[a]):
            e[gap] = e[a]
    return e


def with_frame_check(est, info):
    """``est`` as a TRUNCATED failure when ``info`` (from :func:`~wingopt.imaging.margin.load_margin`)
    says the automatic hinge cut a wing that the image frame truncates; else ``est`` itself.

    The fit's own outcome stays in the message (``"...; the fit: REBUILD_MISS: ..."``)."""
    if not isinstance(info, dict) or not info.get("truncated") or info.get("frame") is None:
        return est
    fc = info["frame"]
    fit = f"{est.status.name}: {est.message}" if est.message else est.status.name
    return replace(
        est, success=False, status=Status.TRUNCATED, message=f"{fc.message}; the fit: {fit}"
    )
