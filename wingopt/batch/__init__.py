"""Stiffness inference for many wings: inputs, isolation, resume, dask workers, tables.

``infer_many(inputs, client=None, out=DIR)`` runs the per-wing pipeline
(:func:`wingopt.imaging.margin.load_margin` -> :func:`wingopt.infer_stiffness`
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

Modules
-------
:mod:`~wingopt.batch.params` (:class:`BatchParams`, the columns), :mod:`~wingopt.batch.inputs`
(the jobs and their fingerprints), :mod:`~wingopt.batch.job` (one wing),
:mod:`~wingopt.batch.store` (records, resume, ``rebuilt.tps``), :mod:`~wingopt.batch.cluster`
(dask), :mod:`~wingopt.batch.result` (:class:`BatchResult`), :mod:`~wingopt.batch.run`
(:func:`infer_many`) and :mod:`~wingopt.batch.qc` (the QC figures).
"""

from __future__ import annotations

from .cluster import start_cluster
from .inputs import expand_inputs
from .job import run_job
from .params import (
    CONTOUR_SUFFIXES,
    IMAGE_SUFFIXES,
    JUNCTION_COLUMNS,
    THREAD_ENV,
    WING_COLUMNS,
    BatchParams,
)
from .result import BatchResult, read_batch
from .run import infer_many

__all__ = [
    "BatchParams",
    "BatchResult",
    "JUNCTION_COLUMNS",
    "expand_inputs",
    "run_job",
    "infer_many",
    "read_batch",
    "start_cluster",
    "THREAD_ENV",
    "WING_COLUMNS",
    "IMAGE_SUFFIXES",
    "CONTOUR_SUFFIXES",
]
