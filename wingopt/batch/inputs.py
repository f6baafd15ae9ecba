"""A batch's inputs as jobs: folders, globs, files and TPS records expanded, each fingerprinted.

A job is a plain dict (paths, arrays, a TPS record) that a worker process can receive.  Its
``key`` names it across runs (the absolute path, and the record number of a TPS record); its
``fingerprint`` says whether a stored result still belongs to it: the SHA-256 of the file's
bytes (and of the image a TPS record names), with the scale and a reading error.
"""

from __future__ import annotations

import glob as _glob
import hashlib
import os
import re

import numpy as np

from wingopt.caches import cached
from wingopt.io.tps import find_record, read_tps

from .params import CONTOUR_SUFFIXES, IMAGE_SUFFIXES, TPS_SUFFIXES

__all__ = ["expand_inputs", "fingerprint", "kind_of"]


def kind_of(path: str) -> str:
    """``"image"``, ``"csv"``, ``"tps"`` or ``"unknown"``, from a file name's suffix.

    Examples
    --------
    >>> from wingopt.batch.inputs import kind_of
    >>> kind_of("wing.JPG"), kind_of("margin.csv"), kind_of("wings.tps"), kind_of("notes.md")
    ('image', 'csv', 'tps', 'unknown')
    """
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
    hits = [
        p
        for p in images
        if re.search(
            r"(?<!\d)0*" + str(int(m.group(1))) + r"$", os.path.splitext(os.path.basename(p))[0]
        )
    ]
    return hits[0] if len(hits) == 1 else None


def _tps_jobs(path: str, label: str) -> list[dict]:
    try:
        recs = read_tps(path)
    except (ValueError, OSError) as exc:
        return [_job(label, path, "tps", error=str(exc))]
    folder = os.path.dirname(path)
    images = sorted(
        os.path.join(folder, f) for f in os.listdir(folder or ".") if kind_of(f) == "image"
    )
    jobs = []
    for rec in recs:
        name = f"{label}#{rec.index + 1}"
        base = dict(record=rec.index + 1, id=rec.id, scale=rec.scale)
        if rec.curves:
            jobs.append(
                _job(
                    name,
                    path,
                    "tps_curve",
                    curve=np.asarray(rec.curves[0], float),
                    tps_record=rec,
                    **base,
                )
            )
            continue
        img = _image_for_record(rec, folder, images)
        if img is None:
            jobs.append(
                _job(
                    name,
                    path,
                    "tps_image",
                    image=rec.image,
                    **base,
                    error=(
                        f"image not found: the record has no CURVES and its IMAGE="
                        f"{rec.image} is not next to {os.path.basename(path)}"
                        if rec.image
                        else "the record has neither CURVES nor IMAGE="
                    ),
                )
            )
        else:
            jobs.append(_job(name, path, "tps_image", image=img, tps_record=rec, **base))
    return jobs


def _job(file, path, kind, **kw) -> dict:
    job = dict(
        file=file,
        path=os.path.abspath(path),
        kind=kind,
        record=None,
        id=None,
        image=None,
        scale=None,
        curve=None,
        tps_record=None,
        error=None,
    )
    job.update(kw)
    if job["id"] is None:  # a TPS record's ID=, else the file's stem (or the record number)
        job["id"] = (
            os.path.splitext(os.path.basename(path))[0]
            if job["record"] is None
            else str(job["record"])
        )
    # the resume key: the absolute path (and record), whatever the row's display name
    job["key"] = job["path"] + ("" if job["record"] is None else f"#{job['record']}")
    job["fingerprint"] = fingerprint(job)
    return job


def _file_hash(path: str) -> str:
    """SHA-256 of a file's bytes (``"missing"`` when it cannot be read), cached on its
    size and modification time so that the records of one TPS file hash it once."""
    try:
        st = os.stat(path)
    except OSError:
        return "missing"
    return _hash_cached(path, st.st_size, st.st_mtime_ns)


@cached(maxsize=4096)
def _hash_cached(path: str, size: int, mtime_ns: int) -> str:
    h = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError:
        return "missing"
    return h.hexdigest()


def fingerprint(job) -> str:
    """What a resumed record must match: the bytes of the job's file (and of a TPS
    record's image), its scale and, for a job that failed on reading, the error.

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from wingopt.batch.inputs import fingerprint
    >>> path = os.path.join(tempfile.mkdtemp(), "wing.csv")
    >>> np.savetxt(path, [[0, 0], [1, 1]], delimiter=",")
    >>> a = fingerprint({"path": path, "scale": None})
    >>> np.savetxt(path, [[0, 0], [1, 2]], delimiter=",")
    >>> len(a), a == fingerprint({"path": path, "scale": None})
    (32, False)
    """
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

    Examples
    --------
    >>> import os, tempfile
    >>> from wingopt.batch import expand_inputs
    >>> folder = tempfile.mkdtemp()
    >>> for name in ("b.csv", "a.png", "notes.md"):
    ...     open(os.path.join(folder, name), "w").close()
    >>> jobs = expand_inputs([folder, os.path.join(folder, "nothing-*.csv")])
    >>> [(j["file"], j["kind"]) for j in jobs]
    [('a.png', 'image'), ('b.csv', 'csv'), ('.../nothing-*.csv', 'missing')]
    >>> jobs[-1]["error"]
    "no such file, folder or glob match: '.../nothing-*.csv'"
    """
    if isinstance(inputs, (str, os.PathLike)):
        inputs = [inputs]
    found: list[tuple[str, bool]] = []  # (path, explicit); explicit TPS files expand
    missing: list[str] = []
    for item in inputs:
        item = os.fspath(item)
        if os.path.isdir(item):
            for f in sorted(os.listdir(item)):
                p = os.path.join(item, f)
                if os.path.isfile(p) and kind_of(p) in ("image", "csv"):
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
        records = read_tps(tps)
    jobs = []
    for a, _explicit in paths:
        label = os.path.relpath(a, root)
        kind = kind_of(a)
        if kind == "tps":
            jobs += _tps_jobs(a, label)
        elif kind == "unknown":
            jobs.append(
                _job(
                    label,
                    a,
                    kind,
                    error=f"unsupported file type {os.path.splitext(a)[1]!r} "
                    f"(images {IMAGE_SUFFIXES}, contours {CONTOUR_SUFFIXES}, TPS .tps)",
                )
            )
        else:
            scale = None
            if records is not None and kind == "image":
                try:
                    scale = find_record(records, a).scale
                except ValueError:
                    pass
            jobs.append(_job(label, a, kind, image=a if kind == "image" else None, scale=scale))
    jobs += [
        _job(m, m, "missing", error=f"no such file, folder or glob match: {m!r}") for m in missing
    ]
    return jobs
