"""A many-wing envelope batch through ``wingopt batch`` on a local dask cluster: throughput,
core-seconds and memory per wing, and coverage of the truth.

    python benchmarks/batch_envelope.py [--wings 1000] [--round 200] [--workers 2]
        [--out out/batch_envelope] [--until HH:MM] [--write]

Synthetic margins (:func:`benchmarks.inference_synthetic.make_wing`: random wing-like kappa,
the margin from the independent shooting integrator, noise 1e-4 .. 1e-3 L, random rotation,
scale and traversal) are made in rounds of ``--round`` on a dask LocalCluster of ``--workers``
process workers, and after each round ``wingopt batch OUT/margins --out OUT/batch --workers N
--no-qc --quiet`` runs on them -- the default band, the envelope -- resuming the earlier
rounds' wings.  While it runs, the batch process's workers are sampled every second (resident
memory, CPU time).  The report: wings per minute (wings over the batch calls' wall time,
cluster start included), core-seconds per wing (the workers' CPU time over the wings, and the
mean of each wing's own time from ``wings.csv``), peak resident memory per worker, coverage of
the truth's K_l on the stretches inside [0.1, 0.9] and the 50,000-wing projection.  Every
stage resumes, so a run cut short (``--until``, a wall-clock time UTC) is continued by the
same command; the report says how many wings were done.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import psutil

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _report import publish  # noqa: E402
from inference_synthetic import evaluate, generate, load_truth  # noqa: E402

PROJECTED, CORES = 50_000, (2, 8, 32, 128)


class Sampler(threading.Thread):
    """Peak RSS and last CPU time of every descendant process of ``pid``, sampled each second."""

    def __init__(self, pid: int):
        super().__init__(daemon=True)
        self.root, self.peak, self.cpu, self.stop = psutil.Process(pid), {}, {}, False

    def run(self):
        while not self.stop:
            try:
                kids = self.root.children(recursive=True)
            except psutil.Error:
                break
            for p in kids:
                try:
                    rss = p.memory_info().rss
                    t = p.cpu_times()
                    self.peak[p.pid] = max(self.peak.get(p.pid, 0), rss)
                    self.cpu[p.pid] = t.user + t.system
                except psutil.Error:
                    pass
            time.sleep(1.0)


def run_batch(out: Path, workers: int) -> dict:
    cmd = [
        sys.executable,
        "-m",
        "wingopt",
        "batch",
        str(out / "margins"),
        "--out",
        str(out / "batch"),
        "--workers",
        str(workers),
        "--no-qc",
        "--quiet",
    ]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    s = Sampler(proc.pid)
    s.start()
    text = proc.communicate()[0]
    s.stop = True
    wall = time.perf_counter() - t0
    big = {p: v for p, v in s.peak.items() if v > 150e6}  # the dask workers, not helpers
    return {
        "wall": wall,
        "rc": proc.returncode,
        "tail": text.strip().splitlines()[-1:] or [""],
        "peak_worker_mb": max(big.values()) / 1e6 if big else float("nan"),
        "worker_cpu": sum(s.cpu.get(p, 0.0) for p in big),
        "load": os.getloadavg()[0],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--wings", type=int, default=1000)
    ap.add_argument("--round", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="out/batch_envelope")
    ap.add_argument("--until", default=None, help="stop starting rounds after HH:MM UTC")
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--report-only", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log = out / "rounds.jsonl"
    stop = None
    if args.until:
        h, m = (int(v) for v in args.until.split(":"))
        now = dt.datetime.now(dt.timezone.utc)
        stop = now.replace(hour=h, minute=m, second=0, microsecond=0)
    if not args.report_only:
        from dask.distributed import Client, LocalCluster

        with (
            LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True) as cl,
            Client(cl) as client,
        ):
            for start in range(0, args.wings, args.round):
                if stop and dt.datetime.now(dt.timezone.utc) >= stop:
                    break
                made = generate(client, range(start, min(start + args.round, args.wings)), out)
                client.cancel(list(client.futures))
                cl.scale(0)  # the cores go to the batch while it runs
                rec = run_batch(out, args.workers)
                rec.update(round=start, generate_wall=made, time=time.time())
                with open(log, "a") as fh:
                    fh.write(json.dumps(rec) + "\n")
                print(json.dumps(rec), flush=True)
                cl.scale(args.workers)
                client.wait_for_workers(args.workers)
    report(out, args)
    return 0


def report(out: Path, args):
    rounds = (
        [json.loads(x) for x in open(out / "rounds.jsonl")]
        if (out / "rounds.jsonl").exists()
        else []
    )
    truth = load_truth(out)
    ev = evaluate(truth, out / "batch", envelope=True)
    if ev is None or not rounds:
        print("nothing to report yet")
        return
    rows, n = ev["rows"], ev["wings"]
    ok = [r for r in rows if r["success"]]
    wall = sum(r["wall"] for r in rounds)
    cpu = sum(r["worker_cpu"] for r in rounds)
    own = float(np.mean([r["time"] for r in rows])) if rows else float("nan")
    inside = np.concatenate([r["inside"] for r in ok if "inside" in r]) if ok else np.zeros(0)
    ident = (
        np.concatenate([r["identified"] for r in ok if "identified" in r]) if ok else np.zeros(0)
    )
    per_core = cpu / n
    loads = ", ".join(f"{r['load']:.1f}" for r in rounds)
    lines = [
        "# A many-wing envelope batch (`python benchmarks/batch_envelope.py --write`)",
        "",
        f"Machine: {platform.node()}, {os.cpu_count()} cores shared with other work (1-minute "
        f"load average after each batch call: {loads}). "
        f"`wingopt batch OUT/margins --out OUT/batch --workers {args.workers} --no-qc --quiet` "
        f"(the default band: the envelope at l = 0.1) on synthetic margins made in rounds "
        f"(`inference_synthetic.make_wing`).",
        "",
        ("**This run is partial:** " if n < args.wings else "")
        + f"{n} of {args.wings} planned wings done ({len(ok)} succeed; "
        f"failed: {', '.join(f'{a} {b}' for a, b in ev['failed'].values.tolist()) or 'none'}).",
        "",
        f"- wings per minute: {60 * n / wall:.1f} ({n} wings over {wall:.0f} s of batch wall "
        f"time in {len(rounds)} calls, each starting its cluster);",
        f"- core-s per wing: {per_core:.2f} (the workers' CPU time over the wings; each wing's "
        f"own time in wings.csv: mean {own:.2f} s);",
        f"- peak resident memory per worker: {max(r['peak_worker_mb'] for r in rounds):.0f} MB;",
        f"- coverage: the truth's K_l lies inside the envelope on {inside.mean():.1%} of "
        f"{inside.size} stretches with centres in [0.1, 0.9]; identified on {ident.mean():.1%}.",
        "",
        f"Projection for {PROJECTED:,} wings at {per_core:.2f} core-s per wing (one worker per "
        "core; the load on this machine inflated the times, so on free cores this is an upper "
        "bound): "
        + ", ".join(f"{c} cores {PROJECTED * per_core / c / 3600:.1f} h" for c in CORES)
        + ".",
        "",
    ]
    if args.write:
        publish(lines, HERE / "batch_envelope_results.md")
    else:
        print("\n".join(lines))


if __name__ == "__main__":
    raise SystemExit(main())
