"""Stiffness inference for many wings: inputs, isolation, resume, dask workers, tables.

``infer_many(inputs, client=None, out=DIR)`` runs the per-wing pipeline
(:func:`wingopt.inverse.margin.load_margin` -> :func:`wingopt.infer_stiffness`
-> :func:`wingopt.pressure_interval`) on every wing of ``inputs`` and returns a
:class:`BatchResult`: the wings table (a pandas DataFrame, one row per input, always),
the long kappa table (and the junctions table), and the batch's own ``success``,
``status`` and ``message``.

Inputs
------
A folder (its images and contour CSVs; TPS files inside are not expanded), a glob,
image files, contour CSVs, or a TPS file (tpsDig).  A TPS record with ``CURVES=``
is that curve as the margin (anterior hinge first, TPS coordinates: pixels, y up);
a record without curves whose ``IMAGE=`` is found next to the TPS file (by name, or
by the trailing digits of an image file name there, as :func:`wingopt.io.tps.find_record`
matches) is that image with the hinge cut from two landmarks (``landmarks``, 1-based);
any other record is a failed row (``INVALID_INPUT``, "image not found").

Isolation
---------
Each wing runs inside its own ``try``: ``ValueError``/``TypeError`` (an unreadable or
empty file, bad points) make a row with status ``INVALID_INPUT`` (``NO_WING_FOUND`` for an
image with no wing-like object),
any other exception a row with ``ERROR`` and the exception text; a failed fit keeps
the fit's own status (``REBUILD_MISS``, ``UNDETERMINED``, ...).  The batch never stops.

Resume
------
With ``out``, every finished wing is stored at once in ``out/records/`` and the
parameters in ``out/batch.json``.  Each record holds the input's fingerprint (the
SHA-256 of its file's bytes, and of the image a TPS record names, with the scale).  A rerun
with the same ``out`` skips the wings already done whose input is unchanged; a changed,
replaced, new or vanished file runs again, and so does a row with status ``ERROR`` (an
unexpected failure).  It refuses (``ValueError``) when the parameters differ, naming them; ``restart=True``
discards the old results.

Workers
-------
``client=None`` runs in this process (or starts a ``LocalCluster`` of ``workers``
process workers with one thread each when ``workers > 1``; or joins ``scheduler``).
Workers get paths, arrays and plain parameters, build and cache their own NLPs, and
return plain arrays and dicts; they write the QC figures themselves.
"""
from __future__ import annotations

import functools
import glob as _glob
import hashlib
import json
import logging
import os
import re
import time
from dataclasses import asdict, dataclass

import numpy as np

from wingopt import _json
from wingopt.batch_qc import safe_name as _safe
from wingopt.inverse.infer import parse_band
from wingopt.results.status import Status
from wingopt.threads import limited

__all__ = ["BatchParams", "BatchResult", "JUNCTION_COLUMNS", "expand_inputs", "run_job", "infer_many", "read_batch",
           "start_cluster", "THREAD_ENV", "WING_COLUMNS", "IMAGE_SUFFIXES", "CONTOUR_SUFFIXES"]

log = logging.getLogger(__name__)

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp")
CONTOUR_SUFFIXES = (".csv", ".txt")
TPS_SUFFIXES = (".tps",)

#: One BLAS/OpenMP thread per worker process: set before numpy is imported there.
THREAD_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "MPLBACKEND": "Agg"}

#: The wings table, in this column order.
WING_COLUMNS = [
    "file", "id", "kind", "image", "record", "success", "status", "message",
    "rebuild_error", "equilibrium_error", "length", "length_units", "scale", "length_physical",
    "chord", "hinge_rule", "pressure_lo", "pressure_hi", "side", "mirrored", "branch", "stable",
    "method", "band_kind", "identified_fraction", "kappa_min", "kappa_max", "fit_time", "time", "qc", "worker",
]

#: The long junctions table (``junctions.csv`` with ``junctions=``), in this column order.
JUNCTION_COLUMNS = ["file", "landmark", "s", "distance", "s_kappa", "success"]


@dataclass(frozen=True)
class BatchResult:
    """The tables of a batch, and whether every wing passed its own check.

    Attributes
    ----------
    wings : pandas.DataFrame
        One row per input, in input order (:data:`WING_COLUMNS`), each with the wing's own
        ``success``, ``status`` and ``message``.
    kappa : pandas.DataFrame
        The long kappa table: file, s, kappa, band_lo, band_hi, identified, kappa_input[,
        kappa_physical], success (one block of ``grid`` rows per wing that has a kappa; the band
        columns NaN without a band, ``identified`` 1/0 on an envelope's stretches, else NaN).
    junctions : pandas.DataFrame or None
        With ``junctions=``: the long junctions table (:data:`JUNCTION_COLUMNS`; s on the input
        margin, s_kappa on the smoothed one kappa is given on).
    out : str or None
        The output folder.
    skipped : int
        Wings taken from an earlier run in ``out`` (resume).
    success : bool
        Every wing succeeded.
    status : Status
        ``SUCCESS``, or ``ITEMS_FAILED`` (the failed rows say why, each in its own status).
    message : str
        How many wings succeeded, and the failed ones' statuses with their counts.
    wall_time : float
        Seconds for the whole call (nan for :func:`read_batch`).
    """

    wings: object
    kappa: object
    junctions: object = None
    out: str | None = None
    skipped: int = 0
    success: bool = False
    status: Status = Status.ITEMS_FAILED
    message: str = ""
    wall_time: float = float("nan")

    @property
    def failed(self) -> int:
        """Number of wings that did not succeed."""
        return int((~self.wings["success"].astype(bool)).sum())

    @classmethod
    def of(cls, wings, kappa, junctions=None, *, out=None, skipped: int = 0,
           wall_time: float = float("nan")) -> BatchResult:
        """The result of these tables, judged from the wings table's own ``success`` column."""
        n = len(wings)
        ok = wings["success"].astype(bool)
        failed = int((~ok).sum())
        note = f" ({skipped} from an earlier run)" if skipped else ""
        if failed:
            counts = wings.loc[~ok, "status"].astype(str).value_counts()
            why = ", ".join(f"{name} {count}" for name, count in counts.items())
            message = f"{failed} of {n} wings failed ({why}){note}"
        else:
            message = f"all {n} wings succeeded{note}"
        success = failed == 0 and n > 0
        return cls(wings, kappa, junctions, out, int(skipped), success,
                   Status.SUCCESS if success else Status.ITEMS_FAILED, message, float(wall_time))


_RECORDS = "records"
_PARAMS_FILE = "batch.json"
_MARGIN_KEEP = 400          # points of the input margin kept per wing (overview, resume)


@dataclass(frozen=True)
class BatchParams:
    """Everything a wing's result depends on (recorded in ``out/batch.json``)."""

    pressure: float = 0.0
    method: str = "shape"
    smoothing: object = "gcv"
    max_rebuild_error: float = 0.02
    mask: str = "auto"
    landmarks: tuple = (6, 12)
    tps: str | None = None
    mirror: str = "auto"
    grid: int = 101
    band: int | str = 0
    scale: float | None = None
    curve_points: int = 50
    qc: bool = True
    junctions: tuple | None = None

    def __post_init__(self):
        from wingopt.io.morphometrics import MIRROR_MODES
        if self.mirror not in MIRROR_MODES:
            raise ValueError(f"mirror must be one of {MIRROR_MODES}, got {self.mirror!r}")
        if int(self.grid) < 2:
            raise ValueError(f"grid must be at least 2 points, got {self.grid!r}")
        lm = tuple(int(v) for v in self.landmarks)
        if len(lm) != 2:
            raise ValueError(f"landmarks must be two 1-based numbers, got {self.landmarks!r}")
        object.__setattr__(self, "landmarks", lm)
        if self.tps is not None:
            object.__setattr__(self, "tps", os.path.abspath(os.fspath(self.tps)))
        if self.junctions is not None:
            from wingopt.inverse.junctions import parse_numbers
            object.__setattr__(self, "junctions", parse_numbers(self.junctions, name="junctions"))
        if parse_band(self.band)[0] == "envelope" and self.method != "shape":   # fails here, not in every wing
            raise ValueError(f"band='envelope' bounds the shape fit of method 'shape'; method {self.method!r} "
                             "has no envelope (use band='bootstrap')")
        if self.scale is not None and not float(self.scale) > 0:
            raise ValueError(f"scale must be > 0 (units per pixel), got {self.scale!r}")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["landmarks"] = list(self.landmarks)
        d["junctions"] = None if self.junctions is None else list(self.junctions)
        return d


# ---------------------------------------------------------------------------------- inputs
def _kind_of(path: str) -> str:
    ext = os.path.splitext(path)[1].lower()
    if ext in IMAGE_SUFFIXES:
        return "image"
    if ext in CONTOUR_SUFFIXES:
        return "csv"
    if ext in TPS_SUFFIXES:
        return "tps"
    return "unknown"


def _image_for_record(rec, folder: str, images: list[str]):
    """The image of a TPS record next to its file: exact name, else the unique image whose
    name's trailing digits match (``drosophila_63001.jpg`` for ``IMAGE=63001.jpg``)."""
    if rec.image is None:
        return None
    exact = os.path.join(folder, rec.image)
    if os.path.isfile(exact):
        return exact
    stem = os.path.splitext(os.path.basename(rec.image))[0]
    m = re.search(r"(\d+)$", stem)
    if not m:
        return None
    hits = [p for p in images
            if re.search(r"(?<!\d)0*" + str(int(m.group(1))) + r"$", os.path.splitext(os.path.basename(p))[0])]
    return hits[0] if len(hits) == 1 else None


def _tps_jobs(path: str, label: str) -> list[dict]:
    from wingopt.io.tps import read_tps
    try:
        recs = read_tps(path)
    except (ValueError, OSError) as exc:
        return [_job(label, path, "tps", error=str(exc))]
    folder = os.path.dirname(path)
    images = sorted(os.path.join(folder, f) for f in os.listdir(folder or ".")
                    if _kind_of(f) == "image")
    jobs = []
    for rec in recs:
        name = f"{label}#{rec.index + 1}"
        base = dict(record=rec.index + 1, id=rec.id, scale=rec.scale)
        if rec.curves:
            jobs.append(_job(name, path, "tps_curve", curve=np.asarray(rec.curves[0], float),
                             tps_record=rec, **base))
            continue
        img = _image_for_record(rec, folder, images)
        if img is None:
            jobs.append(_job(name, path, "tps_image", image=rec.image, **base,
                             error=(f"image not found: the record has no CURVES and its IMAGE="
                                    f"{rec.image} is not next to {os.path.basename(path)}"
                                    if rec.image else "the record has neither CURVES nor IMAGE=")))
        else:
            jobs.append(_job(name, path, "tps_image", image=img, tps_record=rec, **base))
    return jobs


def _job(file, path, kind, **kw) -> dict:
    job = dict(file=file, path=os.path.abspath(path), kind=kind, record=None, id=None,
               image=None, scale=None, curve=None, tps_record=None, error=None)
    job.update(kw)
    if job["id"] is None:         # a TPS record's ID=, else the file's stem (or the record number)
        job["id"] = (os.path.splitext(os.path.basename(path))[0] if job["record"] is None
                     else str(job["record"]))
    # the resume key: the absolute path (and record), whatever the row's display name
    job["key"] = job["path"] + ("" if job["record"] is None else f"#{job['record']}")
    job["fingerprint"] = _fingerprint(job)
    return job


def _file_hash(path: str) -> str:
    """SHA-256 of a file's bytes (``"missing"`` when it cannot be read), cached on its
    size and modification time so that the records of one TPS file hash it once."""
    try:
        st = os.stat(path)
    except OSError:
        return "missing"
    return _hash_cached(path, st.st_size, st.st_mtime_ns)


@functools.lru_cache(maxsize=4096)
def _hash_cached(path: str, size: int, mtime_ns: int) -> str:
    h = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError:
        return "missing"
    return h.hexdigest()


def _fingerprint(job) -> str:
    """What a resumed record must match: the bytes of the job's file (and of a TPS
    record's image), its scale and, for a job that failed on reading, the error."""
    parts = [_file_hash(job["path"])]
    if job.get("image") is not None and os.path.abspath(str(job["image"])) != job["path"]:
        parts.append(_file_hash(os.path.abspath(str(job["image"]))))
    parts.append(repr(job.get("scale")))
    if job.get("error"):
        parts.append(job["error"])
    return hashlib.sha256("|".join(parts).encode()).hexdigest()[:32]


def expand_inputs(inputs, *, tps=None) -> list[dict]:
    """Jobs (plain dicts: paths, arrays, TPS records) from folders, globs and files, in order.

    ``file`` (the row's name) is the path relative to the inputs' common folder, with
    ``#k`` appended for the k-th record (1-based) of a TPS file.  A name that is neither an
    existing path nor a matching glob becomes one failed job.  Duplicates are dropped.
    With ``tps`` (a TPS file), images get their scale from the matching record.
    """
    if isinstance(inputs, (str, os.PathLike)):
        inputs = [inputs]
    found: list[tuple[str, bool]] = []          # (path, explicit); explicit TPS files expand
    missing: list[str] = []
    for item in inputs:
        item = os.fspath(item)
        if os.path.isdir(item):
            for f in sorted(os.listdir(item)):
                p = os.path.join(item, f)
                if os.path.isfile(p) and _kind_of(p) in ("image", "csv"):
                    found.append((p, False))
        elif os.path.isfile(item):
            found.append((item, True))
        else:
            hits = sorted(_glob.glob(item))
            files = [h for h in hits if os.path.isfile(h)]
            if files:
                found += [(h, True) for h in files]
            else:
                missing.append(item)
    seen, paths = set(), []
    for p, explicit in found:
        a = os.path.abspath(p)
        if a not in seen:
            seen.add(a)
            paths.append((a, explicit))
    dirs = [os.path.dirname(a) for a, _ in paths]
    root = os.path.commonpath(dirs) if dirs else os.getcwd()
    records = None
    if tps is not None:
        from wingopt.io.tps import read_tps
        records = read_tps(tps)
    jobs = []
    for a, _explicit in paths:
        label = os.path.relpath(a, root)
        kind = _kind_of(a)
        if kind == "tps":
            jobs += _tps_jobs(a, label)
        elif kind == "unknown":
            jobs.append(_job(label, a, kind, error=f"unsupported file type {os.path.splitext(a)[1]!r} "
                             f"(images {IMAGE_SUFFIXES}, contours {CONTOUR_SUFFIXES}, TPS .tps)"))
        else:
            scale = None
            if records is not None and kind == "image":
                from wingopt.io.tps import find_record
                try:
                    scale = find_record(records, a).scale
                except ValueError:
                    pass
            jobs.append(_job(label, a, kind, image=a if kind == "image" else None, scale=scale))
    jobs += [_job(m, m, "missing", error=f"no such file, folder or glob match: {m!r}")
             for m in missing]
    return jobs


# ---------------------------------------------------------------------------------- one wing
def _base_row(job) -> dict:
    row = {c: None for c in WING_COLUMNS}
    row.update(file=job["file"], key=job["key"], id=job.get("id"), kind=job["kind"],
               record=job.get("record"),
               image=None if job.get("image") is None else os.path.basename(str(job["image"])),
               scale=job.get("scale"), success=False, worker=f"{os.uname().nodename}:{os.getpid()}")
    return row


def _load(job, params: BatchParams):
    """points (M, 2), info, y_up, image_shape for one job."""
    from wingopt.inverse.margin import load_margin
    from wingopt.inverse.smoothing import curvature_content
    from wingopt.io.tps import LandmarkHinge
    kind = job["kind"]
    if job.get("error"):
        raise ValueError(job["error"])
    if kind == "tps_curve":
        pts = np.asarray(job["curve"], float)
        if pts.ndim != 2 or pts.shape[0] < 10:
            raise ValueError(f"curve: the TPS curve has {pts.shape[0]} points; a margin needs at least 10")
        return pts, {"kind": "tps_curve", "rule": "TPS curve", "curvature": curvature_content(pts)}, True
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


def _thin(a, n=_MARGIN_KEEP):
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
    from wingopt.io.tps import find_record, read_tps, to_pixels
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
    """
    t0 = time.perf_counter()
    out = None
    if isinstance(params, dict):
        p = dict(params)
        out = p.pop("out", None)
        params = BatchParams(**p)
    row = _base_row(job)
    res = {"row": row, "kappa": None, "band_lo": None, "band_hi": None, "identified": None, "margin": None,
           "rebuilt": None, "out_margin": None, "out_rebuilt": None, "hinge": None,
           "image_shape": None, "outline": None, "junctions": None,
           "fingerprint": job.get("fingerprint")}
    info, est = {}, None
    try:
        from wingopt.inverse import infer_stiffness, pressure_interval
        from wingopt.inverse.frame import with_frame_check
        from wingopt.inverse.smoothing import IMAGE_MIN_WIDTH
        from wingopt.io.morphometrics import mirror_x, wing_side
        pts, info, y_up = _load(job, params)
        shape = None if info.get("image") is None else tuple(np.shape(info["image"])[:2])
        res["image_shape"] = shape
        res["margin"] = _thin(pts)
        res["outline"] = _thin(info.get("outline"), 600)
        res["hinge"] = None if info.get("hinge") is None else np.asarray(info["hinge"], float)
        row["hinge_rule"] = info.get("rule", "given points")
        row["length_units"] = "px" if job["kind"] != "csv" else "input"
        floor = IMAGE_MIN_WIDTH if info.get("kind") == "image" else 0.0
        est = infer_stiffness(pts, pressure=params.pressure, method=params.method,
                              smoothing=_smoothing(params.smoothing), band=params.band,
                              min_width=floor, max_rebuild_error=params.max_rebuild_error)
        est = with_frame_check(est, info)
        row.update(success=bool(est.success), status=est.status.name, message=est.message,
                   rebuild_error=float(est.rebuild_error), equilibrium_error=float(est.equilibrium_error),
                   length=float(est.length), chord=float(est.chord), branch=est.branch,
                   stable=est.stable, method=est.method, band_kind=est.band_kind,
                   fit_time=float(est.wall_time))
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
                from wingopt.inverse.features import band_columns
                res["band_lo"], res["band_hi"], res["identified"] = band_columns(est, grid)
        try:
            lo, hi = pressure_interval(est.geometry)
            row["pressure_lo"], row["pressure_hi"] = float(lo), float(hi)
        except (ValueError, ArithmeticError) as exc:
            row["message"] = f"{row['message']} (no pressure interval: {exc})"
        if params.junctions is not None:
            from wingopt.inverse.junctions import junction_table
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
        from wingopt.inverse.segmentation import NoWingFound
        status = "NO_WING_FOUND" if isinstance(exc, NoWingFound) else "INVALID_INPUT"
        row.update(success=False, status=status, message=str(exc) or type(exc).__name__)
    except Exception as exc:        # isolation: one bad wing never stops the batch
        row.update(success=False, status="ERROR", message=f"{type(exc).__name__}: {exc}")
    if out is not None and params.qc:
        from wingopt.batch_qc import qc_figure
        try:
            path = qc_figure(out, res, info.get("image"), est)
            row["qc"] = os.path.relpath(path, out)
        except Exception as exc:     # a figure must not lose the row
            row["qc"] = None
            row["message"] = f"{row['message']} (QC figure failed: {type(exc).__name__}: {exc})"
    row["time"] = time.perf_counter() - t0
    return res


# ---------------------------------------------------------------------------------- storage
def _jsonable(v):
    """Strict JSON: a non-finite scalar as its repr ("nan", "inf"), NaN in arrays as null."""
    if isinstance(v, (float, np.floating)) and not np.isfinite(v):
        return repr(float(v))
    return _json.jsonable(v)


def _dejson(key, v):
    if isinstance(v, str) and v in ("nan", "inf", "-inf"):
        return float(v)
    if key not in ("row", "fingerprint") and isinstance(v, list):
        return np.asarray(v, float)
    return v


def _store(out, res) -> None:
    d = {k: _jsonable(v) for k, v in res.items() if k != "row"}
    d["row"] = {k: _jsonable(v) for k, v in res["row"].items()}
    folder = os.path.join(out, _RECORDS)
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, _safe(res["row"]["key"]) + ".json")
    tmp = path + f".{os.getpid()}.tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(d, fh, allow_nan=False)
    os.replace(tmp, path)


def _load_record(out, job):
    path = os.path.join(out, _RECORDS, _safe(job["key"]) + ".json")
    if not os.path.isfile(path):
        return None
    try:
        with open(path, encoding="utf-8") as fh:
            d = json.load(fh)
    except (OSError, ValueError):
        return None
    if d.get("fingerprint") != job.get("fingerprint"):
        return None                               # the input changed (or an older record): rerun
    res = {k: _dejson(k, v) for k, v in d.items()}
    res["row"] = {k: (float(v) if isinstance(v, str) and v in ("nan", "inf", "-inf") else v)
                  for k, v in d["row"].items()}
    res["row"]["file"] = job["file"]          # the display name of this run
    return res


def _check_params(out, params: BatchParams, restart: bool) -> None:
    path = os.path.join(out, _PARAMS_FILE)
    want = params.to_dict()
    if os.path.isfile(path) and not restart:
        with open(path, encoding="utf-8") as fh:
            have = json.load(fh).get("params", {})
        diff = sorted(k for k in set(want) | set(have) if have.get(k) != want.get(k))
        if diff:
            shown = ", ".join(f"{k}: {have.get(k)!r} -> {want.get(k)!r}" for k in diff)
            raise ValueError(f"out: {out!r} holds a batch run with other parameters ({shown}); "
                             "use another folder, or restart (--restart, restart=True) to discard it")
    if restart and os.path.isdir(os.path.join(out, _RECORDS)):
        import shutil
        shutil.rmtree(os.path.join(out, _RECORDS))
    os.makedirs(out, exist_ok=True)
    from wingopt import __version__
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(_json.jsonable({"params": want, "wingopt": __version__}), fh, indent=2,
                  allow_nan=False)


# ---------------------------------------------------------------------------------- cluster
def start_cluster(workers: int):
    """A LocalCluster of ``workers`` process workers, one thread each, BLAS pinned to one
    thread before numpy is imported there; returns ``(client, cluster)``."""
    import dask
    from dask.distributed import Client, LocalCluster
    with dask.config.set({"distributed.nanny.pre-spawn-environ": dict(THREAD_ENV),
                          "distributed.worker.daemon": False}):
        cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True,
                               env=dict(THREAD_ENV), dashboard_address=None,
                               silence_logs=logging.ERROR)
        client = Client(cluster)
    return client, cluster


def _cost(job) -> float:
    try:
        return float(os.path.getsize(job["image"] or job["path"]))
    except (OSError, TypeError):
        return 0.0


def _progress(total, progress):
    from tqdm.auto import tqdm
    return tqdm(total=total, desc="wingopt batch", unit="wing",
                disable=(None if progress is None else not progress), dynamic_ncols=True)


def _run(todo, pdict, client, progress, on_result):
    if not todo:
        return
    bar = _progress(len(todo), progress)
    try:
        if client is None:
            for job in todo:
                on_result(run_job(job, pdict))
                bar.update(1)
            return
        from dask.distributed import as_completed
        # largest files first (longest-processing-time order): a big image left for last
        # would keep one worker busy while the others idle
        todo = sorted(todo, key=_cost, reverse=True)
        futures = client.map(run_job, todo, params=pdict, pure=False)
        index = {f.key: j for f, j in zip(futures, todo)}
        for fut in as_completed(futures):
            try:
                res = fut.result()
            except Exception as exc:          # a worker died: the wing becomes an ERROR row
                job = index[fut.key]
                row = _base_row(job)
                row.update(status="ERROR", message=f"{type(exc).__name__}: {exc}", worker=None)
                res = {"row": row, "kappa": None, "fingerprint": job.get("fingerprint")}
            on_result(res)
            bar.update(1)
            fut.release()
    finally:
        bar.close()


# ---------------------------------------------------------------------------------- API
def infer_many(inputs, client=None, *, out=None, workers: int | None = None, scheduler=None,
               params: BatchParams | None = None, restart: bool = False, progress=None,
               overview: bool = True, **kwargs):
    """Infer kappa(s) for many wings; returns their tables (:class:`BatchResult`).

    Parameters
    ----------
    inputs : str, path or list of them
        Folders, globs, images, contour CSVs, TPS files (see the module docstring).
    client : dask.distributed.Client, optional
        Run the wings on this cluster.  Without it: ``scheduler`` (an address to join),
        else ``workers > 1`` (a LocalCluster started and closed here), else this process.
    out : path, optional
        Output folder: ``wings.csv``, ``kappa.csv``, ``rebuilt.tps``, ``overview.png``,
        ``qc/<wing>.png``, and the resume store.  Without it nothing is written.
    params : BatchParams, optional
        Or its fields as keyword arguments (``pressure``, ``method``, ``smoothing``,
        ``max_rebuild_error``, ``mask``, ``landmarks``, ``tps``, ``mirror``, ``grid``,
        ``band``, ``scale``, ``curve_points``, ``qc``, ``junctions``).  ``landmarks`` are the
        two hinge-cut landmark numbers (``--hinge-landmarks``); ``junctions`` (e.g. ``"1,2,3,4"``)
        projects those landmarks of each wing's TPS record onto its margin.
    restart : bool
        Discard an earlier run in ``out`` instead of resuming it.
    progress : bool or None
        The tqdm bar (None: only on a terminal).

    Returns
    -------
    BatchResult
        ``wings`` (the wings table), ``kappa`` (the long kappa table), ``junctions`` (with
        ``junctions``), ``out``, ``skipped`` (wings taken from an earlier run), and
        ``success`` (every wing succeeded), ``status`` and ``message``.

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np, wingopt
    >>> from wingopt.batch import infer_many
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> folder = tempfile.mkdtemp()
    >>> np.savetxt(os.path.join(folder, "wing.csv"), np.c_[shape.x, shape.y], delimiter=",")
    >>> result = infer_many([folder], qc=False, overview=False, progress=False)
    >>> result.success, len(result.wings), result.wings["status"].tolist()
    (True, 1, ['SUCCESS'])
    """
    t0 = time.perf_counter()
    if params is None:
        params = BatchParams(**kwargs)
    elif kwargs:
        raise TypeError(f"give params or keyword parameters, not both ({sorted(kwargs)})")
    jobs = expand_inputs(inputs, tps=params.tps)
    if not jobs:
        raise ValueError(f"inputs: nothing to run in {inputs!r}")
    results: dict[str, dict] = {}
    if out is not None:
        out = os.path.abspath(os.fspath(out))
        _check_params(out, params, restart)
        for job in jobs:
            rec = _load_record(out, job)
            if rec is not None and rec["row"].get("status") != "ERROR":
                results[job["key"]] = rec
    skipped = len(results)
    todo = [j for j in jobs if j["key"] not in results]
    pdict = params.to_dict()
    pdict["landmarks"] = tuple(pdict["landmarks"])
    if out is not None:
        pdict["out"] = out

    def on_result(res):
        results[res["row"]["key"]] = res
        if out is not None:
            _store(out, res)

    own = None
    try:
        if todo and client is None and scheduler is not None:
            from dask.distributed import Client
            client = own = Client(scheduler)
        elif todo and client is None and workers is not None and int(workers) > 1:
            client, cluster = start_cluster(int(workers))
            own = (client, cluster)
        _run(todo, pdict, client, progress, on_result)
    finally:
        if isinstance(own, tuple):
            own[0].close()
            own[1].close()
        elif own is not None:
            own.close()
    ordered = [results[j["key"]] for j in jobs]
    wings, kappa = _tables(ordered, params)
    junc = _junction_frame(ordered) if params.junctions is not None else None
    if out is not None:
        wings.to_csv(os.path.join(out, "wings.csv"), index=False)
        kappa.to_csv(os.path.join(out, "kappa.csv"), index=False)
        if junc is not None:
            junc.to_csv(os.path.join(out, "junctions.csv"), index=False, float_format="%.6g")
        _write_tps(out, ordered, params)
        if overview:
            from wingopt.batch_qc import overview_figure
            try:
                overview_figure(os.path.join(out, "overview.png"), ordered, params)
            except Exception as exc:      # pragma: no cover - the tables are written already
                log.warning("overview figure failed: %s: %s", type(exc).__name__, exc)
    return BatchResult.of(wings, kappa, junc, out=out, skipped=skipped, wall_time=time.perf_counter() - t0)


def _junction_frame(ordered):
    import pandas as pd
    rows = []
    for r in ordered:
        for n, s, d, sk in (r.get("junctions") if r.get("junctions") is not None else ()):
            rows.append((r["row"]["file"], int(n), float(s), float(d), float(sk),
                         bool(r["row"]["success"])))
    return pd.DataFrame(rows, columns=JUNCTION_COLUMNS)


def _tables(ordered, params: BatchParams):
    import pandas as pd
    rows = [{c: r["row"].get(c) for c in WING_COLUMNS} for r in ordered]
    wings = pd.DataFrame(rows, columns=WING_COLUMNS)
    wings["success"] = wings["success"].astype(bool)
    grid = np.linspace(0.0, 1.0, int(params.grid))
    parts = []
    for r in ordered:
        k = r.get("kappa")
        if k is None:
            continue
        row = r["row"]
        d = {"file": row["file"], "s": grid, "kappa": np.asarray(k, float)}
        nan = np.full(grid.shape, np.nan)
        for c in ("band_lo", "band_hi", "identified"):      # NaN without a band (and in older records)
            d[c] = nan if r.get(c) is None else np.asarray(r[c], float)
        L = row.get("length")
        d["kappa_input"] = d["kappa"] * (L**2 if L is not None else np.nan)
        if row.get("length_physical") is not None:
            d["kappa_physical"] = d["kappa"] * row["length_physical"] ** 2
        d["success"] = bool(row["success"])
        parts.append(pd.DataFrame(d))
    cols = ["file", "s", "kappa", "band_lo", "band_hi", "identified", "kappa_input", "success"]
    kappa = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=cols)
    front = [c for c in ("file", "s", "kappa", "band_lo", "band_hi", "identified", "kappa_input",
                         "kappa_physical", "success") if c in kappa.columns]
    return wings, kappa[front]


def _write_tps(out, ordered, params: BatchParams) -> None:
    from wingopt.io.morphometrics import margin_record
    from wingopt.io.tps import write_tps
    recs = []
    for r in ordered:
        row = r["row"]
        if r.get("out_rebuilt") is None or not row.get("success"):
            continue
        extra = {"COMMENT": f"wingopt rebuilt margin of {row['file']}; side={row['side']}; "
                            f"mirrored={'yes' if row['mirrored'] else 'no'}"}
        recs.append(margin_record(len(recs), r["out_rebuilt"], id=row["file"],
                                  image=row.get("image"), scale=row.get("scale"),
                                  points=params.curve_points, extra=extra))
    path = os.path.join(out, "rebuilt.tps")
    if recs:
        write_tps(path, recs)
    elif os.path.exists(path):
        os.remove(path)


def read_batch(out) -> BatchResult:
    """The :class:`BatchResult` of a batch folder: its ``wings.csv``, ``kappa.csv`` and, when
    present, ``junctions.csv`` (every wing counts as taken from the earlier run)."""
    import pandas as pd
    out = os.path.abspath(os.fspath(out))
    wings = pd.read_csv(os.path.join(out, "wings.csv"))
    kappa = pd.read_csv(os.path.join(out, "kappa.csv"))
    path = os.path.join(out, "junctions.csv")
    junc = pd.read_csv(path) if os.path.isfile(path) else None
    return BatchResult.of(wings, kappa, junc, out=out, skipped=len(wings))

