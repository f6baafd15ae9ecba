"""End-to-end synthetic study: random wing-like kappa -> margin -> noise -> infer_many on dask -> errors.

    python benchmarks/inference_synthetic.py [--wings 1000] [--envelope-wings 100]
        [--workers 2] [--out out/inference_synthetic] [--seed 0] [--write] [--report-only]

1. **Truth.**  ``--wings`` random smooth wing-like kappa
   (:func:`wingopt.studies.synthetic.random_wing_margin`: ``random_stiffness`` with a stable
   wing under load control, the margin shot by the independent integrator from that wing's
   phi(0)), each observed with Gaussian noise of 1e-4 .. 1e-3 L (log-uniform), a random
   rotation, scale and traversal direction (:func:`~wingopt.studies.synthetic.observed`).
   Made in dask tasks on the same cluster; written as margin CSVs (``OUT/margins/``) with
   the truth (kappa on 2001 points) and the observation in ``OUT/truth.npz``.
2. **Plain study.**  ``wingopt.batch.infer_many`` on every CSV (no band, no QC figures),
   dask LocalCluster of ``--workers`` process workers, one thread each.
3. **Envelope study.**  A random subset of ``--envelope-wings`` CSVs through
   ``infer_many(band="envelope")`` (l = 0.1: the ten stretches tiling the margin).
4. **Report.**  Per wing: relative L2 error of kappa on s in [0.1, 0.9] (the 101-point grid of
   the kappa table), relative L2 error of the estimate's K_l against the truth's on the
   stretches with centres in [0.1, 0.9]; for the envelope: the fraction of those stretches
   whose true K_l lies inside, the widths (decades) on [0.2, 0.8], the identified fraction;
   wall time per wing (batch wall / wings) and each wing's own time; the projection of
   50,000 wings on N cores from the measured core-seconds per wing.

Both batch stages resume (``infer_many(out=...)``), so a run cut short is continued by the
same command; ``--report-only`` reports what is there.  ``--write`` writes
``benchmarks/inference_synthetic_results.md``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _report import md_table, publish  # noqa: E402

S_TRUTH = np.linspace(0.0, 1.0, 2001)
LENGTH = 0.1
CENTRES = (np.arange(10) + 0.5) / 10
CORES = (2, 8, 32, 128)
PROJECTED = 50_000


def make_wing(seed: int):
    """One synthetic wing (runs in a dask worker): the observed points and the truth."""
    from wingopt.studies.synthetic import observed, random_wing_margin

    rng = np.random.default_rng([20261218, seed])
    kf, xy = random_wing_margin(rng)
    ob = observed(xy, rng)
    return {
        "seed": seed,
        "points": ob.points,
        "kappa": kf(S_TRUTH),
        "noise": ob.noise,
        "angle": ob.angle,
        "scale": ob.scale,
        "reversed": ob.reversed,
    }


def generate(client, seeds, out: Path) -> float:
    """Make the wings ``seeds`` that are not made yet (``out/truth/wNNNN.npz``, ``out/margins/wNNNN.csv``);
    returns the wall time (0 when all were there)."""
    from dask.distributed import as_completed
    from tqdm.auto import tqdm

    (out / "margins").mkdir(parents=True, exist_ok=True)
    (out / "truth").mkdir(parents=True, exist_ok=True)
    todo = [k for k in seeds if not (out / "truth" / f"w{k:04d}.npz").exists()]
    if not todo:
        return 0.0
    t0 = time.perf_counter()
    futs = client.map(make_wing, todo, pure=False)
    for f in tqdm(as_completed(futs), total=len(todo), desc="synthetic wings", unit="wing"):
        r = f.result()
        np.savetxt(
            out / "margins" / f"w{r['seed']:04d}.csv",
            r.pop("points"),
            delimiter=",",
            header="x,y",
            comments="",
        )
        np.savez(out / "truth" / f"w{r['seed']:04d}.npz", **r)
    wall = time.perf_counter() - t0
    _log_wall(out / "generate", len(todo), wall)
    return wall


def load_truth(out: Path) -> dict:
    """The truth of every wing made so far, stacked."""
    files = sorted((out / "truth").glob("w*.npz"))
    rows = [dict(np.load(f)) for f in files]
    return {
        q: np.array([r[q] for r in rows])
        for q in ("seed", "kappa", "noise", "angle", "scale", "reversed")
    }


def _log_wall(folder: Path, n: int, wall: float):
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "walls.txt", "a") as fh:
        fh.write(f"{n} {wall:.3f} {os.getloadavg()[0]:.2f}\n")


def run_batch(client, files, out: Path, band) -> float:
    """``infer_many`` on ``files``; returns the wall time of this call (0 when all were done)."""
    from wingopt.batch import infer_many

    t0 = time.perf_counter()
    res = infer_many(
        [str(f) for f in files], client, out=out, band=band, qc=False, progress=True, overview=False
    )
    wall = time.perf_counter() - t0
    done = len(files) - int(res.skipped)
    if done:
        _log_wall(out, done, wall)
    return wall


def _harmonic(s, kappa):
    from wingopt.inverse.envelope import harmonic_mean

    return harmonic_mean(s, kappa, CENTRES, LENGTH)


def evaluate(truth: dict, out: Path, envelope: bool) -> dict | None:
    """Per-wing errors (and envelope scores) of one batch folder against the truth."""
    from wingopt.batch import read_batch

    if not (out / "wings.csv").exists():
        return None
    res = read_batch(out)
    wings, kt = res.wings, res.kappa
    index = {int(k): i for i, k in enumerate(truth["seed"])}
    a = (CENTRES >= 0.1) & (CENTRES <= 0.9)
    b = (CENTRES >= 0.2) & (CENTRES <= 0.8)
    rows = []
    for file, g in kt.groupby("file", sort=False):
        i = index[int(Path(file).stem[1:])]
        row = wings.loc[wings["file"] == file].iloc[0]
        s, k = g["s"].to_numpy(), g["kappa"].to_numpy()
        flip = bool(truth["reversed"][i])
        ktrue = truth["kappa"][i][::-1] if flip else truth["kappa"][i]  # on the estimate's s
        sel = (s >= 0.1 - 1e-9) & (s <= 0.9 + 1e-9)
        kts = np.interp(s, S_TRUTH, ktrue)
        K_true = _harmonic(S_TRUTH, ktrue)
        K_est = _harmonic(s, k)
        r = {
            "seed": int(truth["seed"][i]),
            "success": bool(row["success"]),
            "status": row["status"],
            "noise": float(truth["noise"][i]),
            "time": float(row["time"]),
            "err_kappa": float(np.linalg.norm((k - kts)[sel]) / np.linalg.norm(kts[sel])),
            "err_K": float(np.linalg.norm((K_est - K_true)[a]) / np.linalg.norm(K_true[a])),
        }
        if envelope and "band_lo" in g:
            lo = np.interp(CENTRES, s, g["band_lo"].to_numpy())
            hi = np.interp(CENTRES, s, g["band_hi"].to_numpy())
            inside = (K_true >= lo * (1 - 1e-6)) & (K_true <= hi * (1 + 1e-6))
            w = np.log10(hi / lo)
            r.update(inside=inside[a], width=w[b], width_all=w, identified=w[a] < 1.0)
        rows.append(r)
    failed = wings.loc[~wings["success"].astype(bool), ["file", "status"]]
    return {"rows": rows, "wings": len(wings), "failed": failed}


def _walls(out: Path):
    p = out / "walls.txt"
    if not p.exists():
        return 0, 0.0, []
    v = np.loadtxt(p, ndmin=2)
    return int(v[:, 0].sum()), float(v[:, 1].sum()), list(v[:, 2])


def _q(x, qs=(5, 25, 50, 75, 95)):
    x = np.asarray(x, float)
    return [f"{np.percentile(x, q):.3g}" for q in qs] if x.size else ["-"] * len(qs)


def report(truth, plain, env, out: Path, workers: int, write: bool, args=None):
    lines = [
        "# End-to-end synthetic study (`python benchmarks/inference_synthetic.py --write`)",
        "",
        "Random smooth wing-like kappa (`random_wing_margin`: `random_stiffness` with base 0.05, "
        "amplitude 0.5, 6 modes, kept when `wingopt.solve` finds a stable wing; margin from the "
        "independent shooting integrator, 1000 points), observed with noise 1e-4 .. 1e-3 L "
        "(log-uniform), random rotation, scale 10 .. 500 and traversal direction, written as "
        "margin CSVs and inferred back by `wingopt.batch.infer_many` (default method, no QC "
        f"figures) on a dask LocalCluster of {workers} process workers (one thread each) on this "
        "2-core machine shared with other work.",
        "",
    ]
    n_truth = truth["kappa"].shape[0]
    n_gen, gen_wall, _ = _walls(out / "generate")
    lines += [
        f"Truth: {n_truth} wings made in dask tasks ({gen_wall * workers / max(n_gen, 1):.2f} core-s "
        "per wing: solve + shooting). The wings run in rounds of "
        f"{getattr(args, 'chunk', '?')} (make, infer plain, infer the round's members of the "
        f"envelope subset: a random {getattr(args, 'envelope_wings', '?')} of "
        f"{getattr(args, 'wings', '?')}, seed {getattr(args, 'seed', '?')}); the tables below are "
        "the rounds that finished.",
        "",
    ]
    planned = getattr(args, "wings", n_truth)
    if n_truth < planned:
        lines += [
            f"**This run finished {n_truth} of the {planned} planned wings** (the rest did not fit in "
            "the time given on this loaded machine; the same command resumes it). The envelope "
            "costs several times the plain fit per wing, so only the random subset gets one.",
            "",
        ]
    stages = []
    for name, ev, folder in (
        ("plain (no band)", plain, out / "plain"),
        ("envelope (l = 0.1)", env, out / "envelope"),
    ):
        if ev is None:
            continue
        n_timed, wall, loads = _walls(folder)
        rows = ev["rows"]
        ok = [r for r in rows if r["success"]]
        per = wall / n_timed if n_timed else float("nan")
        own = float(np.mean([r["time"] for r in rows])) if rows else float("nan")
        stages.append((name, ev, own, loads, ok))
        lines += [f"## {name}: {ev['wings']} wings, {len(ok)} succeed", ""]
        if len(ev["failed"]):
            counts = ev["failed"]["status"].value_counts().to_dict()
            lines += [
                f"Failed: {', '.join(f'{k} {v}' for k, v in counts.items())} "
                f"({', '.join(ev['failed']['file'].map(lambda f: Path(f).stem).head(12))}"
                f"{' ...' if len(ev['failed']) > 12 else ''}).",
                "",
            ]
        lines += md_table(
            ["quantity (successful wings)", "5 %", "25 %", "median", "75 %", "95 %", "max"],
            [
                [
                    "relative L2 error of kappa, s in [0.1, 0.9]",
                    *_q([r["err_kappa"] for r in ok]),
                    f"{max(r['err_kappa'] for r in ok):.3g}" if ok else "-",
                ],
                [
                    "relative L2 error of K_l (l = 0.1), centres in [0.1, 0.9]",
                    *_q([r["err_K"] for r in ok]),
                    f"{max(r['err_K'] for r in ok):.3g}" if ok else "-",
                ],
                [
                    "wing's own time, s",
                    *_q([r["time"] for r in rows]),
                    f"{max(r['time'] for r in rows):.3g}",
                ],
            ],
        )
        lines += [
            "",
            f"Wall time per wing: {per:.2f} s with {workers} workers ({n_timed} wings, batch "
            f"wall over wings, rounds summed); a wing's own time (one worker) {own:.2f} s on "
            f"average. 1-minute load average after each batch call: median {np.median(loads):.1f}, "
            f"range {min(loads):.1f} .. {max(loads):.1f} (on 2 cores).",
            "",
        ]
        big = sorted(ok, key=lambda r: -r["err_kappa"])[:5]
        if big:
            lines += [
                "Largest kappa errors (seed: error, noise): "
                + "; ".join(
                    f"w{r['seed']:04d}: {r['err_kappa']:.3g}, {r['noise']:.1e}" for r in big
                ),
                "",
            ]
        wild = [r for r in ok if r["err_kappa"] > 1.0]
        if wild:
            lines += [
                f"{len(wild)} of {len(ok)} successful wings have a kappa error above 100 % "
                f"(success True with a profile far from the truth): "
                + ", ".join(f"w{r['seed']:04d}" for r in wild[:20])
                + ".",
                "",
            ]
        if "inside" in (ok[0] if ok else {}):
            ins = np.concatenate([r["inside"] for r in ok])
            wid = np.concatenate([r["width"] for r in ok])
            idf = np.concatenate([r["identified"] for r in ok])
            per_wing = np.array([r["inside"].mean() for r in ok])
            med_w = np.array([np.median(r["width"]) for r in ok])
            lines += [
                f"**Coverage**: the truth's K_l lies inside the envelope on {ins.mean():.1%} of "
                f"{ins.size} stretches with centres in [0.1, 0.9] (pooled over {len(ok)} wings); "
                f"{(per_wing == 1).mean():.0%} of wings are covered on every such stretch, the "
                f"worst wing on {per_wing.min():.0%}.",
                "",
                f"**Width** on stretches with centres in [0.2, 0.8]: median {np.median(wid):.3f} "
                f"decade (quartiles {np.percentile(wid, 25):.3f} .. {np.percentile(wid, 75):.3f}, "
                f"95 % {np.percentile(wid, 95):.2f}); per wing the median width exceeds 0.3 decade "
                f"on {(med_w > 0.3).sum()} of {len(ok)} wings. Identified (narrower than one decade) "
                f"on {idf.mean():.1%} of the stretches in [0.1, 0.9].",
                "",
            ]
            miss = [r for r in ok if not r["inside"].all()]
            if miss:
                lines += [
                    "Wings with a stretch outside (seed: stretches inside, median width): "
                    + "; ".join(
                        f"w{r['seed']:04d}: {int(r['inside'].sum())}/{r['inside'].size}, "
                        f"{np.median(r['width']):.2f}"
                        for r in miss[:20]
                    ),
                    "",
                ]
    if stages:
        lines += [
            "## Projection: 50,000 wings on N cores",
            "",
            "From the measured core-seconds per wing above (the mean of the wings' own times: "
            "each runs on one single-threaded worker), assuming the rate scales with cores (one "
            "worker per core). The load on this machine inflated these times; on free cores the "
            "projection is an upper bound.",
            "",
        ]
        hdr = ["stage", "core-s per wing"] + [f"{c} cores" for c in CORES]
        body = []
        for name, _ev, cs, _loads, _ok in stages:
            body.append([name, f"{cs:.2f}"] + [_hours(PROJECTED * cs / c) for c in CORES])
        lines += md_table(hdr, body) + [""]
    text = publish(lines, HERE / "inference_synthetic_results.md" if write else out / "results.md")
    return text


def _hours(sec: float) -> str:
    return f"{sec / 3600:.1f} h" if sec >= 3600 else f"{sec / 60:.0f} min"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    p.add_argument("--wings", type=int, default=1000)
    p.add_argument("--envelope-wings", type=int, default=100)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default="out/inference_synthetic")
    p.add_argument("--seed", type=int, default=0, help="seed of the envelope subset")
    p.add_argument(
        "--chunk", type=int, default=40, help="wings per round of generate, plain, envelope"
    )
    p.add_argument(
        "--write", action="store_true", help="write benchmarks/inference_synthetic_results.md"
    )
    p.add_argument("--report-only", action="store_true")
    args = p.parse_args(argv)
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    if not args.report_only:
        from wingopt.batch import start_cluster

        rng = np.random.default_rng(args.seed)
        pick = set(
            rng.choice(args.wings, min(args.envelope_wings, args.wings), replace=False).tolist()
        )
        client, cluster = start_cluster(args.workers)
        try:
            for c0 in range(0, args.wings, args.chunk):
                seeds = list(range(c0, min(c0 + args.chunk, args.wings)))
                generate(client, seeds, out)
                files = [out / "margins" / f"w{k:04d}.csv" for k in seeds]
                run_batch(client, files, out / "plain", 0)
                sub = [f for k, f in zip(seeds, files) if k in pick]
                if sub:
                    run_batch(client, sub, out / "envelope", "envelope")
                print(
                    f"chunk {c0 // args.chunk + 1}: wings {seeds[0]}..{seeds[-1]} done", flush=True
                )
        finally:
            client.close()
            cluster.close()
    truth = load_truth(out)
    made = {int(k) for k in truth["seed"]}
    for name in ("plain", "envelope"):  # the full tables of every wing done so far
        if (out / name / "batch.json").exists():
            recs = {p.name for p in (out / name / "records").glob("*")}
            files = [out / "margins" / f"w{k:04d}.csv" for k in sorted(made)]
            done = [f for f in files if any(f"_{f.name}-" in r for r in recs)]
            if done:
                from wingopt.batch import infer_many

                infer_many(
                    [str(f) for f in done],
                    out=out / name,
                    band="envelope" if name == "envelope" else 0,
                    qc=False,
                    progress=False,
                    overview=False,
                )
    report(
        truth,
        evaluate(truth, out / "plain", False),
        evaluate(truth, out / "envelope", True),
        out,
        args.workers,
        args.write,
        args,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
