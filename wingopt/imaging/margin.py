"""From a wing image or contour file to the open margin, hinge to hinge.

:func:`load_margin` composes the steps: read the file (:mod:`.image`), segment the
wing and trace its outline (:mod:`.segmentation`), and cut the margin at the hinge
(:mod:`.hinge`).  The margin is then normalised and smoothed by :mod:`.smoothing`.
"""

from __future__ import annotations

import logging
import os
from dataclasses import replace

import numpy as np

from .frame import frame_contact
from .hinge import hinge_from_line, select_margin
from .image import IMAGE_EXTENSIONS, read_contour_csv, read_image
from .polyline import first_self_intersection, validate_points
from .segmentation import wing_mask
from .smoothing import curvature_content

__all__ = ["load_margin"]

log = logging.getLogger(__name__)


def load_margin(path, hinge=None, *, mask_method: str = "auto"):
    """Load a margin from an image or a CSV file.

    A CSV holds either the open margin (used as is; ``hinge`` must then be None)
    or, if its ends coincide, a closed outline that is cut like an image outline.

    Parameters
    ----------
    path : str or path-like
        Image (``.png``, ``.jpg``, ...) or ``.csv``/``.txt`` file of points.
    hinge : None, "auto", array_like (2, 2), or a landmark hinge
        None/"auto": :func:`~wingopt.imaging.hinge.auto_hinge`; two points: snapped to the outline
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
        ``hinge``, ``rule``, ``mask_scale`` and ``mask_factor`` (the wing's size over the
        reference and the block factor of the segmentation: :func:`wing_mask`), ``frame``
        (:func:`~wingopt.imaging.frame.frame_contact`: the
        outline along the image frame) and ``truncated``: True when the frame cuts the wing
        beyond what the automatic hinge cut explains (never for given hinge points or
        landmarks).  :func:`~wingopt.imaging.frame.with_frame_check` turns an estimate from
        a truncated wing into a TRUNCATED failure; a truncated wing is also logged as a warning.

    Raises
    ------
    ValueError
        Unreadable or empty file, too few points, NaN/inf, a self-intersecting
        curve, no wing in the image, or hinge points off the outline.

    Examples
    --------
    The shipped *Culex* wing (a processed image on a flat background), cut at its hinge:

    >>> from pathlib import Path
    >>> import wingopt
    >>> from wingopt.imaging.margin import load_margin
    >>> root = Path(wingopt.__file__).resolve().parents[1]
    >>> pts, info = load_margin(root / "tests" / "data" / "wings" / "mosquito_balrog_cx_pipiens_01.png")
    >>> info["kind"], info["mask_method"], info["truncated"], pts.shape[1]
    ('image', 'mask', False, 2)
    >>> bool((pts[0] == info["hinge"][0]).all() and (pts[-1] == info["hinge"][1]).all())
    True
    """
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    if ext in (".csv", ".txt"):
        pts = read_contour_csv(path)
        if pts.shape[0] < 10:
            raise ValueError(
                f"path: {path!r} has {pts.shape[0]} points; a margin needs at least 10"
            )
        closed = np.linalg.norm(pts[0] - pts[-1]) <= 1e-9 * np.ptp(pts)
        if closed or hinge is not None:
            outline = pts[:-1] if closed else pts
            hit = first_self_intersection(np.vstack([outline, outline[:1]]))
            if hit is not None:
                raise ValueError(
                    f"path: the closed outline in {path!r} is self-intersecting "
                    f"(segment {hit[0]} crosses segment {hit[1]}); expected a "
                    "simple closed curve"
                )
            sel = select_margin(outline, hinge)
            return sel.points, {
                "kind": "csv",
                "outline": sel.outline,
                "hinge": sel.hinge,
                "rule": sel.rule,
                "curvature": curvature_content(sel.points),
            }
        pts = validate_points(pts, f"the points in {path!r}")
        return pts, {"kind": "csv", "curvature": curvature_content(pts)}
    if ext not in IMAGE_EXTENSIONS:
        raise ValueError(
            f"path: unsupported file type {ext!r}; expected an image "
            f"({', '.join(IMAGE_EXTENSIONS)}) or a .csv contour"
        )
    im = read_image(path)
    mask, used, seg = wing_mask(im, method=mask_method, details=True)
    outline = seg["outline"]
    tol, rule = None, None
    auto = hinge is None or (isinstance(hinge, str) and hinge == "auto")
    if hasattr(hinge, "points") and callable(hinge.points):  # e.g. tps.LandmarkHinge
        seeds = np.asarray(hinge.points(path, im.shape), dtype=float)
        numbers = getattr(hinge, "numbers", "")
        if getattr(hinge, "mode", "points") == "line":
            hinge = hinge_from_line(outline, seeds[0], seeds[1])
            rule = f"landmarks {numbers}: line cut"
        else:
            tol = getattr(hinge, "tolerance", None)
            hinge, rule = seeds, "landmarks: nearest outline points"
    frame, ftol = seg["frame"], seg["frame_tolerance"]
    sel = select_margin(
        outline,
        hinge,
        image_shape=im.shape,
        frame=frame,
        frame_tolerance=1.0 if ftol is None else ftol,
        tolerance=tol,
    )
    pts = validate_points(sel.points, "margin", check_self_intersection=False)
    frame = frame_contact(
        outline,
        sel.points,
        sel.hinge,
        im.shape,
        frame=frame,
        tolerance=0.25 if ftol is None else ftol,
    )
    along, edge = seg["texture_along_frame"]
    if not frame.truncated and along > 1.0:
        # the pale blade (texture route) runs along the frame longer than the wing is wide:
        # cut along its length, though only its darker part was segmented
        frame = replace(
            frame,
            truncated=True,
            message=(
                f"the wing is cut by the image frame along the {edge} edge (the texture route's "
                f"outline runs {along:.2f} x the wing's width along it; only the darker part, "
                f"{used}, was segmented); give the hinge points (--hinge or landmarks) if the "
                "wing is whole"
            ),
        )
    truncated = auto and frame.truncated
    if truncated:
        log.warning("%s: %s", os.path.basename(path), frame.message)
    return pts, {
        "kind": "image",
        "image": im,
        "mask": mask,
        "mask_method": used,
        "outline": outline,
        "hinge": sel.hinge,
        "rule": rule or sel.rule,
        "curvature": curvature_content(pts),
        "frame": frame,
        "truncated": truncated,
        "mask_scale": seg["scale"],
        "mask_factor": seg["factor"],
    }
