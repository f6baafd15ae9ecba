"""Batch throughput: wings per minute with 1 and 2 dask workers on the shared wing images.

    python benchmarks/batch.py [--rounds 2] [--out out/bench_batch] [--write]

Each run is ``wingopt.batch.infer_many(folder, client, out=fresh DIR)`` with QC figures,
``wings.csv``, ``kappa.csv``, ``rebuilt.tps`` and the overview included, on a LocalCluster of
N process workers (one thread each) started before the clock; the workers are cold (their
first wing imports wingopt and builds its NLPs, as in a real run).  Runs alternate 1, 2,
1, 2, ... workers so that a change in the machine's load hits both; the 1-minute load
average is recorded before and after each run.  ``--write`` writes
``benchmarks/batch_results.md``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def wings_dir() -> Path:
    from problems import wings_dir as shared

    return shared()


def _burn(n=3_000_000):
    t0 = time.perf_counter()
    x = 0
    for i in range(n):
        x += i * i % 7
    return time.perf_counter() - t0


def machine_ceiling() -> float:
    """What 2 processes of plain CPU work get over 1 on this machine right now (2.0 on
    two free cores): the same pure-Python loop alone, then twice at once (best of 3 each;
    the loop's own time, so start-up is out of it)."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    with ctx.Pool(2) as pool:
        pool.map(_burn, [10_000, 10_000])  # start-up out of the clock
        t1 = min(pool.apply(_burn) for _ in range(3))
        t2 = min(max(pool.map(_burn, [3_000_000, 3_000_000], chunksize=1)) for _ in range(3))
    return 2 * t1 / t2


def one_run(folder, workers, out):
    from wingopt import batch

    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    client, cluster = batch.start_cluster(workers)
    t_start = time.perf_counter() - t0
    load0 = os.getloadavg()[0]
    try:
        t1 = time.perf_counter()
        wings = batch.infer_many([folder], client, out=out, progress=False).wings
        wall = time.perf_counter() - t1
    finally:
        client.close()
        cluster.close()
    load1 = os.getloadavg()[0]
    n = len(wings)
    return {
        "workers": workers,
        "wings": n,
        "ok": int(wings["success"].sum()),
        "wall": wall,
        "per_min": 60.0 * n / wall,
        "start": t_start,
        "load": (load0, load1),
        "cpu_per_wing": float(wings["time"].mean()),
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--out", default="out/bench_batch")
    p.add_argument("--write", action="store_true", help="write benchmarks/batch_results.md")
    args = p.parse_args(argv)
    folder = wings_dir()
    if not folder.is_dir():
        print(
            f"benchmarks/batch.py: no wing folder {folder} (set WINGOPT_WINGS); nothing to measure"
        )
        return 0
    runs = []
    ceiling = machine_ceiling()
    print(f"machine check: 2 CPU-bound processes get {ceiling:.2f}x the work of 1")
    for r in range(args.rounds):
        for w in (1, 2):
            res = one_run(folder, w, Path(args.out) / f"w{w}_r{r}")
            runs.append(res)
            print(
                f"round {r + 1}, {w} worker(s): {res['wings']} wings ({res['ok']} ok) in "
                f"{res['wall']:.1f} s = {res['per_min']:.1f} wings/min; cluster start "
                f"{res['start']:.2f} s; load {res['load'][0]:.2f} -> {res['load'][1]:.2f}"
            )
    best = {
        w: max((r for r in runs if r["workers"] == w), key=lambda r: r["per_min"]) for w in (1, 2)
    }
    pairs = [(runs[i], runs[i + 1]) for i in range(0, len(runs) - 1, 2)]
    ratios = [b["per_min"] / a["per_min"] for a, b in pairs]
    print(
        f"best: 1 worker {best[1]['per_min']:.1f}, 2 workers {best[2]['per_min']:.1f} wings/min; "
        f"2/1 per round: {', '.join(f'{x:.2f}x' for x in ratios)}"
    )
    if args.write:
        lines = [
            "# Batch throughput (`python benchmarks/batch.py --write`)",
            "",
            f"{best[1]['wings']} shared wing images (`{folder.name}/`: 14 *Drosophila*, 3 mosquito, "
            "3 other orders), QC figures and all tables included; dask LocalCluster of N "
            "process workers, one thread each, cold workers; 2-core machine shared with "
            "other work (1-minute load average before -> after each run).",
            "",
            f"Machine check before the runs: two plain CPU-bound processes got {ceiling:.2f}x "
            "the work of one (2.00x on two free cores).",
            "",
            "| round | workers | wings (ok) | wall s | wings/min | cluster start s | load before -> after |",
            "|---|---|---|---|---|---|---|",
        ]
        for i, r in enumerate(runs):
            lines.append(
                f"| {i // 2 + 1} | {r['workers']} | {r['wings']} ({r['ok']}) | {r['wall']:.1f} | "
                f"{r['per_min']:.1f} | {r['start']:.2f} | {r['load'][0]:.2f} -> {r['load'][1]:.2f} |"
            )
        lines += [
            "",
            f"2 workers / 1 worker, same round: {', '.join(f'{x:.2f}x' for x in ratios)}; "
            f"best 1 worker {best[1]['per_min']:.1f} wings/min, best 2 workers "
            f"{best[2]['per_min']:.1f} wings/min.",
            "",
        ]
        (HERE / "batch_results.md").write_text("\n".join(lines))
        print(f"wrote {HERE / 'batch_results.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
