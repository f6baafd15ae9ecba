"""One wing of a batch: :func:`run_job` loads it, infers kappa, bounds the pressure and draws
its QC figure, and returns plain data (arrays, dicts) whatever happens.

Isolation: ``ValueError``/``TypeError`` make a row with status ``INVALID_INPUT``
(``NO_WING_FOUND`` for an image with no wing-like object), any other exception a row with
``ERROR`` and the exception text; a failed fit keeps the fit's own status.
"""

from __future__ import annotations

import os
import time

import numpy as np

from wingopt.imaging.frame import with_frame_check
from wingopt.imaging.margin import load_margin
from wingopt.imaging.segmentation import NoWingFound
from wingopt.imaging.smoothing import IMAGE_MIN_WIDTH, curvature_content
from wingopt.inverse import infer_stiffness, pressure_interval
from wingopt.inverse.features import band_columns
from wingopt.inverse.junctions import junction_table
from wingopt.io.morphometrics import mirror_x, wing_side
from wingopt.io.tps import LandmarkHinge, find_record, read_tps, to_pixels
from wingopt.threads import limited

from .params import WING_COLUMNS, BatchParams
from .qc import qc_figure

__all__ = ["run_job", "base_row", "MARGIN_KEEP"]

#: Points of the input margin kept per wing (the overview, the resume store).
MARGIN_KEEP = 400


def base_row(job) -> dict:
    """The wings-table row of a job before it runs: its names, a failure, this worker."""
    row = {c: None for c in WING_COLUMNS}
    row.update(
        file=job["file"],
        key=job["key"],
        id=job.get("id"),
        kind=job["kind"],
        record=job.get("record"),
        image=None if job.get("image") is None else os.path.basename(str(job["image"])),
        scale=job.get("scale"),
        success=False,
        worker=f"{os.uname().nodename}:{os.getpid()}",
    )
    return row


def _load(job, params: BatchParams):
    """points (M, 2), info, y_up, image_shape for one job."""
    kind = job["kind"]
    if job.get("error"):
        raise ValueError(job["error"])
    if kind == "tps_curve":
        pts = np.asarray(job["curve"], float)
        if pts.ndim != 2 or pts.shape[0] < 10:
            raise ValueError(
                f"curve: the TPS curve has {pts.shape[0]} points; a margin needs at least 10"
            )
        return (
            pts,
            {"kind": "tps_curve", "rule": "TPS curve", "curvature": curvature_content(pts)},
            True,
        )
    if kind == "tps_image":
        hinge = LandmarkHinge([job["tps_record"]], params.landmarks)
        pts, info = load_margin(job["image"], hinge, mask_method=params.mask)
        return pts, info, False
    if kind == "image":
        hinge = None if params.tps is None else LandmarkHinge(params.tps, params.landmarks)
        pts, info = load_margin(job["path"], hinge, mask_method=params.mask)
        return pts, info, False
    if kind == "csv":
        pts, info = load_margin(job["path"], None, mask_method=params.mask)
        return pts, info, True
    raise ValueError(f"cannot read {job['file']!r} as a wing (kind {kind})")


def _smoothing(value):
    try:
        return float(value)
    except (TypeError, ValueError):
        return value


def _thin(a, n=MARGIN_KEEP):
    if a is None:
        return None
    a = np.asarray(a, float)
    if a.shape[0] <= n:
        return a
    idx = np.unique(np.r_[np.linspace(0, a.shape[0] - 1, n).round().astype(int), a.shape[0] - 1])
    return a[idx]


def _to_yup(p, y_up, image_shape):
    """Output coordinates: TPS-like pixels with y up (images: y = H - row)."""
    if p is None:
        return None
    q = np.array(p, float)
    if not y_up:
        q[:, 1] = float(image_shape[0]) - q[:, 1]
    return q


def _junction_landmarks(job, params: BatchParams, info, y_up):
    """The job's TPS landmarks in its margin's coordinates."""
    rec = job.get("tps_record")
    if rec is None:
        if params.tps is None:
            raise ValueError("junctions need a TPS file (tps=) or TPS input records")
        rec = find_record(read_tps(params.tps), job["path"])
    if info.get("image") is not None and not y_up:
        return to_pixels(rec.landmarks, np.shape(info["image"])[0], y_up=True)
    return np.asarray(rec.landmarks, float)


@limited
def run_job(job: dict, params) -> dict:
    """Run one wing; never raises.  Returns plain data: ``row`` (the wings-table row),
    ``kappa``/``band_lo``/``band_hi``/``identified`` on the grid (or None; ``identified`` 1/0
    from an envelope, NaN for a bootstrap band), ``margin``/``rebuilt`` (input
    coordinates, thinned), ``out_margin``/``out_rebuilt`` (y-up, mirrored as asked: what
    ``rebuilt.tps`` holds), ``hinge`` and ``image_shape``.

    ``params`` is a :class:`BatchParams` or its dict; ``params["out"]`` (optional) is where
    the QC PNG goes (``out/qc/<name>.png``).

    Examples
    --------
    >>> from wingopt.batch import BatchParams, expand_inputs, run_job
    >>> job = expand_inputs(["no-such-wing.png"])[0]
    >>> res = run_job(job, BatchParams(qc=False))
    >>> res["row"]["success"], res["row"]["status"], res["kappa"] is None
    (False, 'INVALID_INPUT', True)
    >>> res["row"]["message"]
    "no such file, folder or glob match: 'no-such-wing.png'"
    """
    t0 = time.perf_counter()
    out = None
    if isinstance(params, dict):
        p = dict(params)
        out = p.pop("out", None)
        params = BatchParams(**p)
    row = base_row(job)
    res = {
        "row": row,
        "kappa": None,
        "band_lo": None,
        "band_hi": None,
        "identified": None,
        "margin": None,
        "rebuilt": None,
        "out_margin": None,
        "out_rebuilt": None,
        "hinge": None,
        "image_shape": None,
        "outline": None,
        "junctions": None,
        "fingerprint": job.get("fingerprint"),
    }
    info, est = {}, None
    try:
        pts, info, y_up = _load(job, params)
        shape = None if info.get("image") is None else tuple(np.shape(info["image"])[:2])
        res["image_shape"] = shape
        res["margin"] = _thin(pts)
        res["outline"] = _thin(info.get("outline"), 600)
        res["hinge"] = None if info.get("hinge") is None else np.asarray(info["hinge"], float)
        row["hinge_rule"] = info.get("rule", "given points")
        row["length_units"] = "px" if job["kind"] != "csv" else "input"
        floor = IMAGE_MIN_WIDTH if info.get("kind") == "image" else 0.0
        est = infer_stiffness(
            pts,
            pressure=params.pressure,
            method=params.method,
            smoothing=_smoothing(params.smoothing),
            band=params.band,
            min_width=floor,
            max_rebuild_error=params.max_rebuild_error,
        )
        est = with_frame_check(est, info)
        row.update(
            success=bool(est.success),
            status=est.status.name,
            message=est.message,
            rebuild_error=float(est.rebuild_error),
            equilibrium_error=float(est.equilibrium_error),
            length=float(est.length),
            chord=float(est.chord),
            branch=est.branch,
            stable=est.stable,
            method=est.method,
            band_kind=est.band_kind,
            fit_time=float(est.wall_time),
        )
        if est.identified is not None:
            row["identified_fraction"] = float(np.mean(est.identified))
        scale = job.get("scale") if job.get("scale") is not None else params.scale
        row["scale"] = scale
        if scale is not None:
            row["length_physical"] = float(est.length) * float(scale)
        grid = np.linspace(0.0, 1.0, int(params.grid))
        if np.any(np.isfinite(est.kappa)):
            k = np.interp(grid, est.s, est.kappa)
            res["kappa"] = k
            row["kappa_min"], row["kappa_max"] = float(np.nanmin(k)), float(np.nanmax(k))
            if est.band is not None:
                res["band_lo"], res["band_hi"], res["identified"] = band_columns(est, grid)
        try:
            lo, hi = pressure_interval(est.geometry)
            row["pressure_lo"], row["pressure_hi"] = float(lo), float(hi)
        except (ValueError, ArithmeticError) as exc:
            row["message"] = f"{row['message']} (no pressure interval: {exc})"
        if params.junctions is not None:
            try:
                lm = _junction_landmarks(job, params, info, y_up)
                res["junctions"] = [list(r) for r in junction_table(pts, est, lm, params.junctions)]
            except ValueError as exc:
                row["message"] = f"{row['message']} (no junctions: {exc})"
        res["rebuilt"] = None if est.rebuilt is None else _thin(est.rebuilt)
        side = wing_side(pts, y_up=y_up)
        mirrored = params.mirror == "x" or (params.mirror == "auto" and side == "left")
        row["side"], row["mirrored"] = side, bool(mirrored)
        om, orb = _to_yup(pts, y_up, shape), _to_yup(est.rebuilt, y_up, shape)
        if mirrored:
            c = (shape[1] - 1) / 2.0 if shape is not None else float(om[0, 0])
            om = mirror_x(om, c)
            orb = None if orb is None else mirror_x(orb, c)
        res["out_margin"], res["out_rebuilt"] = _thin(om), None if orb is None else _thin(orb)
    except (ValueError, TypeError) as exc:
        status = "NO_WING_FOUND" if isinstance(exc, NoWingFound) else "INVALID_INPUT"
        row.update(success=False, status=status, message=str(exc) or type(exc).__name__)
    except Exception as exc:  # isolation: one bad wing never stops the batch
        row.update(success=False, status="ERROR", message=f"{type(exc).__name__}: {exc}")
    if out is not None and params.qc:
        try:
            path = qc_figure(out, res, info.get("image"), est)
            row["qc"] = os.path.relpath(path, out)
        except Exception as exc:  # a figure must not lose the row
            row["qc"] = None
            row["message"] = f"{row['message']} (QC figure failed: {type(exc).__name__}: {exc})"
    row["time"] = time.perf_counter() - t0
    return res
