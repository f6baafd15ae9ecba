"""A batch's output folder: one record per finished wing (the resume store), the parameters
(``batch.json``) and the rebuilt margins (``rebuilt.tps``).

Each record (``out/records/<key>.json``, strict JSON) holds the wing's row and arrays and its
job's fingerprint (:func:`~wingopt.batch.inputs.fingerprint`): :func:`load_record` returns it
only while the input is unchanged, so a changed, replaced or new file runs again.
"""

from __future__ import annotations

import json
import os
import shutil

import numpy as np

from wingopt import __version__, _json
from wingopt.io.morphometrics import margin_record
from wingopt.io.tps import write_tps

from .params import BatchParams
from .qc import safe_name

__all__ = [
    "store_record",
    "load_record",
    "check_params",
    "write_rebuilt_tps",
    "RECORDS",
    "PARAMS_FILE",
]

#: The records' folder in ``out``, and the parameters' file.
RECORDS = "records"
PARAMS_FILE = "batch.json"


#: How a record writes a non-finite scalar (strict JSON has no token for it): the strings of the
#: file-format guide, which ``float()`` reads back.  Records of earlier versions wrote
#: "nan"/"inf"/"-inf"; both read back.
NON_FINITE = {"NaN", "Infinity", "-Infinity", "nan", "inf", "-inf"}


def _jsonable(v):
    """Strict JSON: a non-finite scalar as "NaN", "Infinity" or "-Infinity", NaN in arrays as null."""
    if isinstance(v, (float, np.floating)) and not np.isfinite(v):
        return "NaN" if np.isnan(v) else ("Infinity" if v > 0 else "-Infinity")
    return _json.jsonable(v)


def _finite_or(v):
    """A stored non-finite string back as its float; anything else as it is."""
    return float(v) if isinstance(v, str) and v in NON_FINITE else v


def _dejson(key, v):
    """A stored value back: the non-finite strings as floats, lists (except the row's) as arrays."""
    if isinstance(v, str) and v in NON_FINITE:
        return float(v)
    if key not in ("row", "fingerprint") and isinstance(v, list):
        return np.asarray(v, float)
    return v


def store_record(out, res) -> None:
    """Write one wing's result to ``out/records/`` (atomically: a killed run leaves no half record)."""
    d = {k: _jsonable(v) for k, v in res.items() if k != "row"}
    d["row"] = {k: _jsonable(v) for k, v in res["row"].items()}
    folder = os.path.join(out, RECORDS)
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, safe_name(res["row"]["key"]) + ".json")
    tmp = path + f".{os.getpid()}.tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(d, fh, allow_nan=False)
    os.replace(tmp, path)


def load_record(out, job):
    """The stored result of ``job`` in ``out``, or None (none stored, unreadable, or the
    input's fingerprint changed since).

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from wingopt.batch import expand_inputs
    >>> from wingopt.batch.store import load_record, store_record
    >>> out = tempfile.mkdtemp()
    >>> path = os.path.join(out, "wing.csv")
    >>> np.savetxt(path, [[0, 0], [1, 1]], delimiter=",")
    >>> job = expand_inputs([path])[0]
    >>> row = {"key": job["key"], "file": job["file"], "status": "SUCCESS", "length": float("nan")}
    >>> store_record(out, {"row": row, "kappa": np.array([1.0, 2.0]),
    ...                    "fingerprint": job["fingerprint"]})
    >>> rec = load_record(out, job)
    >>> rec["row"]["status"], rec["kappa"].tolist(), rec["row"]["length"]
    ('SUCCESS', [1.0, 2.0], nan)
    >>> np.savetxt(path, [[0, 0], [2, 1]], delimiter=",")        # the input changes
    >>> load_record(out, expand_inputs([path])[0]) is None
    True
    """
    path = os.path.join(out, RECORDS, safe_name(job["key"]) + ".json")
    if not os.path.isfile(path):
        return None
    try:
        with open(path, encoding="utf-8") as fh:
            d = json.load(fh)
    except (OSError, ValueError):
        return None
    if d.get("fingerprint") != job.get("fingerprint"):
        return None  # the input changed (or an older record): rerun
    res = {k: _dejson(k, v) for k, v in d.items()}
    res["row"] = {k: _finite_or(v) for k, v in d["row"].items()}
    res["row"]["file"] = job["file"]  # the display name of this run
    return res


def check_params(out, params: BatchParams, restart: bool) -> None:
    """Record ``params`` in ``out/batch.json``; refuse (ValueError, naming them) parameters
    that differ from an earlier run's there, unless ``restart`` (which discards its records)."""
    path = os.path.join(out, PARAMS_FILE)
    want = params.to_dict()
    if os.path.isfile(path) and not restart:
        with open(path, encoding="utf-8") as fh:
            have = json.load(fh).get("params", {})
        diff = sorted(k for k in set(want) | set(have) if have.get(k) != want.get(k))
        if diff:
            shown = ", ".join(f"{k}: {have.get(k)!r} -> {want.get(k)!r}" for k in diff)
            raise ValueError(
                f"out: {out!r} holds a batch run with other parameters ({shown}); "
                "use another folder, or restart (--restart, restart=True) to discard it"
            )
    if restart and os.path.isdir(os.path.join(out, RECORDS)):
        shutil.rmtree(os.path.join(out, RECORDS))
    os.makedirs(out, exist_ok=True)
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(
            _json.jsonable({"params": want, "wingopt": __version__}), fh, indent=2, allow_nan=False
        )


def write_rebuilt_tps(out, ordered, params: BatchParams) -> None:
    """``out/rebuilt.tps``: the rebuilt margin of every successful wing (y up, mirrored as asked)."""
    recs = []
    for r in ordered:
        row = r["row"]
        if r.get("out_rebuilt") is None or not row.get("success"):
            continue
        extra = {
            "COMMENT": f"wingopt rebuilt margin of {row['file']}; side={row['side']}; "
            f"mirrored={'yes' if row['mirrored'] else 'no'}"
        }
        recs.append(
            margin_record(
                len(recs),
                r["out_rebuilt"],
                id=row["file"],
                image=row.get("image"),
                scale=row.get("scale"),
                points=params.curve_points,
                extra=extra,
            )
        )
    path = os.path.join(out, "rebuilt.tps")
    if recs:
        write_tps(path, recs)
    elif os.path.exists(path):
        os.remove(path)
