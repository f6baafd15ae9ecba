"""A batch's tables: :class:`BatchResult` (the wings, kappa and junctions tables, and the
batch's own status), built from the wings' results (:func:`tables`) or read back from a
batch folder (:func:`read_batch`).  The tables need the optional pandas.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from wingopt.results.status import Status

from .params import JUNCTION_COLUMNS, WING_COLUMNS, BatchParams

__all__ = ["BatchResult", "read_batch", "tables", "junction_table"]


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

    Examples
    --------
    >>> import pandas as pd
    >>> from wingopt.batch import BatchResult
    >>> wings = pd.DataFrame({"file": ["a.png", "b.png", "c.csv"], "success": [True, False, False],
    ...                       "status": ["SUCCESS", "REBUILD_MISS", "INVALID_INPUT"]})
    >>> res = BatchResult.of(wings, kappa=pd.DataFrame())
    >>> res.success, res.status.name, res.failed
    (False, 'ITEMS_FAILED', 2)
    >>> res.message
    '2 of 3 wings failed (REBUILD_MISS 1, INVALID_INPUT 1)'
    >>> BatchResult.of(wings[:1], pd.DataFrame(), skipped=1).message
    'all 1 wings succeeded (1 from an earlier run)'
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
    def of(
        cls,
        wings,
        kappa,
        junctions=None,
        *,
        out=None,
        skipped: int = 0,
        wall_time: float = float("nan"),
    ) -> BatchResult:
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
        return cls(
            wings,
            kappa,
            junctions,
            out,
            int(skipped),
            success,
            Status.SUCCESS if success else Status.ITEMS_FAILED,
            message,
            float(wall_time),
        )


def junction_table(ordered):
    """The long junctions table (:data:`~wingopt.batch.JUNCTION_COLUMNS`) of the wings' results."""
    import pandas as pd

    rows = []
    for r in ordered:
        for n, s, d, sk in r.get("junctions") if r.get("junctions") is not None else ():
            rows.append(
                (r["row"]["file"], int(n), float(s), float(d), float(sk), bool(r["row"]["success"]))
            )
    return pd.DataFrame(rows, columns=JUNCTION_COLUMNS)


def tables(ordered, params: BatchParams):
    """The wings table and the long kappa table of the wings' results, in their order."""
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
        for c in ("band_lo", "band_hi", "identified"):  # NaN without a band (and in older records)
            d[c] = nan if r.get(c) is None else np.asarray(r[c], float)
        L = row.get("length")
        d["kappa_input"] = d["kappa"] * (L**2 if L is not None else np.nan)
        if row.get("length_physical") is not None:
            d["kappa_physical"] = d["kappa"] * row["length_physical"] ** 2
        d["success"] = bool(row["success"])
        parts.append(pd.DataFrame(d))
    cols = ["file", "s", "kappa", "band_lo", "band_hi", "identified", "kappa_input", "success"]
    kappa = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=cols)
    front = [
        c
        for c in (
            "file",
            "s",
            "kappa",
            "band_lo",
            "band_hi",
            "identified",
            "kappa_input",
            "kappa_physical",
            "success",
        )
        if c in kappa.columns
    ]
    return wings, kappa[front]


def read_batch(out) -> BatchResult:
    """The :class:`BatchResult` of a batch folder: its ``wings.csv``, ``kappa.csv`` and, when
    present, ``junctions.csv`` (every wing counts as taken from the earlier run).

    Examples
    --------
    >>> import os, tempfile
    >>> from wingopt.batch import infer_many, read_batch
    >>> folder, out = tempfile.mkdtemp(), tempfile.mkdtemp()
    >>> with open(os.path.join(folder, "fake.png"), "wb") as fh:
    ...     _ = fh.write(b"not an image")
    >>> first = infer_many([folder], out=out, qc=False, overview=False, progress=False)
    >>> again = read_batch(out)
    >>> again.wings["status"].tolist(), again.skipped, again.message
    (['INVALID_INPUT'], 1, '1 of 1 wings failed (INVALID_INPUT 1) (1 from an earlier run)')
    """
    import pandas as pd

    out = os.path.abspath(os.fspath(out))
    wings = pd.read_csv(os.path.join(out, "wings.csv"))
    kappa = pd.read_csv(os.path.join(out, "kappa.csv"))
    path = os.path.join(out, "junctions.csv")
    junc = pd.read_csv(path) if os.path.isfile(path) else None
    return BatchResult.of(wings, kappa, junc, out=out, skipped=len(wings))
