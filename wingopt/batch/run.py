"""The batch's entry point, :func:`infer_many`: expand the inputs, take the unchanged wings
from an earlier run, run the others (here or on dask workers), write the tables and figures.
"""

from __future__ import annotations

import logging
import os
import time

from .cluster import run_jobs, start_cluster
from .inputs import expand_inputs
from .params import BatchParams
from .qc import overview_figure
from .result import BatchResult, junction_table, tables
from .store import check_params, load_record, store_record, write_rebuilt_tps

__all__ = ["infer_many"]

log = logging.getLogger(__name__)


def infer_many(
    inputs,
    client=None,
    *,
    out=None,
    workers: int | None = None,
    scheduler=None,
    params: BatchParams | None = None,
    restart: bool = False,
    progress=None,
    overview: bool = True,
    **kwargs,
):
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
        check_params(out, params, restart)
        for job in jobs:
            rec = load_record(out, job)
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
            store_record(out, res)

    own = None
    try:
        if todo and client is None and scheduler is not None:
            from dask.distributed import Client

            client = own = Client(scheduler)
        elif todo and client is None and workers is not None and int(workers) > 1:
            client, cluster = start_cluster(int(workers))
            own = (client, cluster)
        run_jobs(todo, pdict, client, progress, on_result)
    finally:
        if isinstance(own, tuple):
            own[0].close()
            own[1].close()
        elif own is not None:
            own.close()
    ordered = [results[j["key"]] for j in jobs]
    wings, kappa = tables(ordered, params)
    junc = junction_table(ordered) if params.junctions is not None else None
    if out is not None:
        wings.to_csv(os.path.join(out, "wings.csv"), index=False)
        kappa.to_csv(os.path.join(out, "kappa.csv"), index=False)
        if junc is not None:
            junc.to_csv(os.path.join(out, "junctions.csv"), index=False, float_format="%.6g")
        write_rebuilt_tps(out, ordered, params)
        if overview:
            try:
                overview_figure(os.path.join(out, "overview.png"), ordered, params)
            except Exception as exc:  # pragma: no cover - the tables are written already
                log.warning("overview figure failed: %s: %s", type(exc).__name__, exc)
    return BatchResult.of(
        wings, kappa, junc, out=out, skipped=skipped, wall_time=time.perf_counter() - t0
    )
