"""Where a batch's wings run: this process, or a dask cluster (started here, or joined).

:func:`start_cluster` starts a ``LocalCluster`` of process workers with one thread each and
BLAS pinned to one thread (:data:`~wingopt.batch.THREAD_ENV`); :func:`run_jobs` hands the
jobs to it, largest files first, and turns a worker that died into an ``ERROR`` row.
"""

from __future__ import annotations

import logging
import os

from tqdm.std import tqdm

from .job import base_row, run_job
from .params import THREAD_ENV

__all__ = ["start_cluster", "run_jobs"]


def start_cluster(workers: int):
    """A LocalCluster of ``workers`` process workers, one thread each, BLAS pinned to one
    thread before numpy is imported there; returns ``(client, cluster)`` (close both).

    Needs the optional ``dask.distributed`` (the ``batch`` extra).

    Examples
    --------
    >>> from wingopt.batch import start_cluster
    >>> client, cluster = start_cluster(1)          # doctest: +SKIP
    >>> len(client.scheduler_info()["workers"])     # doctest: +SKIP
    1
    >>> client.close(); cluster.close()             # doctest: +SKIP
    >>> start_cluster(0)
    Traceback (most recent call last):
    ...
    ValueError: workers must be a positive integer, got 0
    """
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    import dask
    from dask.distributed import Client, LocalCluster

    with dask.config.set(
        {
            "distributed.nanny.pre-spawn-environ": dict(THREAD_ENV),
            "distributed.worker.daemon": False,
        }
    ):
        cluster = LocalCluster(
            n_workers=int(workers),
            threads_per_worker=1,
            processes=True,
            env=dict(THREAD_ENV),
            dashboard_address=None,
            silence_logs=logging.ERROR,
        )
        client = Client(cluster)
    return client, cluster


def _cost(job) -> float:
    try:
        return float(os.path.getsize(job["image"] or job["path"]))
    except (OSError, TypeError):
        return 0.0


def _progress(total, progress):
    return tqdm(
        total=total,
        desc="wingopt batch",
        unit="wing",
        disable=(None if progress is None else not progress),
        dynamic_ncols=True,
    )


def run_jobs(todo, pdict, client, progress, on_result):
    """Run every job of ``todo`` (in this process without ``client``) and call
    ``on_result(res)`` as each finishes; a tqdm bar shows progress (``progress``: bool, or
    None for a terminal only)."""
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
            except Exception as exc:  # a worker died: the wing becomes an ERROR row
                job = index[fut.key]
                row = base_row(job)
                row.update(status="ERROR", message=f"{type(exc).__name__}: {exc}", worker=None)
                res = {"row": row, "kappa": None, "fingerprint": job.get("fingerprint")}
            on_result(res)
            bar.update(1)
            fut.release()
    finally:
        bar.close()
