#!/usr/bin/env python
"""Inference pipeline benchmark: ``wingopt infer`` on every shared wing photograph, stage by stage.

Run ``python benchmarks/inference.py`` (about a minute).  The images are read from
``/work/shared/wings`` (or the folder next to a parent of this file, or ``$WINGOPT_WINGS``);
without them the script says so and exits 0.  It prints one markdown table and writes it to
``benchmarks/inference_results.md``.

Stages (in-process, after imports; the same calls and arguments as ``wingopt infer IMAGE``):

- *segmentation*: ``load_margin`` (read, mask, outline, hinge cut);
- *smoothing*: ``smooth_margin`` with the CLI's image floor ``IMAGE_MIN_WIDTH``;
- *fit*: the method's fit (``ShapeSpace().estimate``, i.e. ``fit_shape``; refitted at 2N when
  the rebuild finds it not resolved, as ``infer_stiffness`` does),
  including the CasADi NLP build, which every fresh ``wingopt infer`` process pays;
- *rebuild*: the forward-solve check (``wingopt.inverse.estimate.with_rebuild``);
- *envelope*: ``stiffness_envelope`` of the fit at the CLI's resolution length (the default
  band of ``wingopt infer``);
- *tension*: ``tension_study`` over the CLI's 41 total pressures;
- *plots*: the CLI's three PNGs (``cli.infer._plots``).

``total`` is the sum of the stages; ``CLI`` is a second, end-to-end ``run_inference`` call (the
command without its argument parsing, CSV/JSON writing included) with every cache cleared first.
Timings are wall-clock seconds of one run each on a shared machine: expect +-20 %.

The command itself: ``wingopt infer IMAGE --out DIR`` (``python -m wingopt``, the default
band, the figures) as separate processes, ``CONCURRENCY`` (2) at a time over all the images,
``CLI_PASSES`` passes; wall seconds per run (interpreter start, imports and shutdown
included) and the CPU seconds of each process, medians over the runs; beside them the wall
seconds of a fresh interpreter importing what the command imports before its work
(``import wingopt.cli, wingopt.cli.infer``: a plain interpreter, not the command's process,
so its collector runs as usual and its shutdown traces the imported heap) and of
``python -c pass``, alone, medians of 5.
Whether wingopt's own modules are read from bytecode (``__pycache__``) or compiled at each
start (a source checkout with ``PYTHONDONTWRITEBYTECODE`` set) is stated with them.

Threads: ``main`` caps the BLAS/OpenMP pools at one thread (:func:`wingopt.threads.limited`);
on a 2-core machine two concurrent runs otherwise oversubscribe the cores.
"""

from __future__ import annotations

import importlib.util
import json  # noqa: E402
import os
import statistics  # noqa: E402
import subprocess
import sys
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # this checkout's wingopt, here and in the command's processes
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

import wingopt  # noqa: E402
from benchmarks._report import machine_reference, md_table  # noqa: E402
from wingopt.threads import limited  # noqa: E402

HERE = Path(__file__).resolve().parent
STAGES = ("segmentation", "smoothing", "fit", "rebuild", "envelope", "tension", "plots")
#: ``wingopt infer`` processes run at a time, and passes over the images
CONCURRENCY, CLI_PASSES = 2, 2
IMAGE_EXT = (".jpg", ".jpeg", ".png", ".tif", ".tiff", ".bmp")


def find_wings() -> Path:
    from problems import wings_dir

    return wings_dir()


def _imports():
    """Import everything the pipeline loads lazily, so that no stage is charged an import."""
    import matplotlib

    matplotlib.use("Agg")
    import casadi  # noqa: F401
    import matplotlib.pyplot  # noqa: F401
    import scipy.interpolate  # noqa: F401
    import scipy.optimize  # noqa: F401
    import scipy.signal  # noqa: F401
    import scipy.spatial  # noqa: F401
    import scipy.special  # noqa: F401
    import skimage.color  # noqa: F401
    import skimage.filters  # noqa: F401
    import skimage.io  # noqa: F401
    import skimage.measure  # noqa: F401
    import skimage.morphology  # noqa: F401

    import wingopt.cli.infer  # noqa: F401
    import wingopt.inverse  # noqa: F401


def _clear_caches():
    wingopt.clear_caches()  # every cache, the fit's built NLPs included


def run_one(path: Path, out: Path) -> dict:
    """The CLI's pipeline for one image, stage by stage; returns timings and the outcome."""
    from wingopt.cli.infer import _plots, run_inference
    from wingopt.imaging.image import validate_points
    from wingopt.imaging.margin import load_margin
    from wingopt.imaging.smoothing import IMAGE_MIN_WIDTH, curvature_content, smooth_margin
    from wingopt.inverse.envelope import RESOLUTION_LENGTH, stiffness_envelope
    from wingopt.inverse.estimate import with_rebuild
    from wingopt.inverse.estimators import ShapeSpace
    from wingopt.inverse.pressure import tension_study
    from wingopt.results.status import Status

    _clear_caches()
    t = {}
    c = time.perf_counter()
    pts, info = load_margin(path, None, mask_method="auto")
    t["segmentation"] = time.perf_counter() - c

    c = time.perf_counter()
    floor = IMAGE_MIN_WIDTH if info["kind"] == "image" else 0.0
    geom = smooth_margin(
        validate_points(pts, "points"), smoothing="gcv", samples=401, min_width=floor
    )
    t["smoothing"] = time.perf_counter() - c
    if curvature_content(geom.data).straight:
        raise ValueError("straight margin")

    opts = ShapeSpace()
    t["fit"] = t["rebuild"] = 0.0
    while True:  # as infer_stiffness: a fit not resolved at N is refitted at 2N
        c = time.perf_counter()
        est = replace(opts.estimate(geom, 0.0), max_rebuild_error=0.02)
        t["fit"] += time.perf_counter() - c
        c = time.perf_counter()
        if est.success:
            est = with_rebuild(est)
        t["rebuild"] += time.perf_counter() - c
        if est.status is not Status.NOT_AN_EQUILIBRIUM or opts.finer() is None:
            break
        opts = opts.finer()

    c = time.perf_counter()
    if est.success:  # the CLI's default band (infer_stiffness's _with_envelope)
        stiffness_envelope(est.shape_fit, length=RESOLUTION_LENGTH)
    t["envelope"] = time.perf_counter() - c

    c = time.perf_counter()
    study = tension_study(est.geometry, np.linspace(-0.4, 0.4, 41))
    t["tension"] = time.perf_counter() - c

    c = time.perf_counter()
    stage_out = out / "stages"
    stage_out.mkdir(parents=True, exist_ok=True)
    _plots(str(stage_out), pts, info, est, study)
    t["plots"] = time.perf_counter() - c

    _clear_caches()
    c = time.perf_counter()
    summary = run_inference(str(path), out=str(out / "cli"))
    t_cli = time.perf_counter() - c
    landmark = _landmark_run(path)
    return {
        "image": path.name,
        "success": bool(est.success),
        "status": est.status.name,
        "landmark": landmark,
        "rebuild_error": float(est.rebuild_error),
        "times": t,
        "total": sum(t.values()),
        "cli": t_cli,
        "cli_success": summary["success"],
        "cli_rebuild_error": summary["rebuild_error"],
        "solves": est.info.get("solves"),
        "width": geom.width,
        "interval": list(study.interval),
    }


def _landmark_run(path: Path):
    """The same inference with the hinge cut along TPS landmarks 6 and 12, where the folder's
    TPS file has a record for this image: (success, status, rebuild error), else None."""
    from wingopt.imaging.margin import load_margin
    from wingopt.imaging.smoothing import IMAGE_MIN_WIDTH
    from wingopt.inverse import infer_stiffness
    from wingopt.io.tps import LandmarkHinge, find_record, read_tps

    for tps in sorted(path.parent.glob("*.tps")):
        try:
            find_record(read_tps(tps), path.name)
        except ValueError:  # no record for this image
            continue
        pts, _ = load_margin(path, LandmarkHinge(str(tps), (6, 12)))
        est = infer_stiffness(pts, min_width=IMAGE_MIN_WIDTH)
        return bool(est.success), est.status.name, float(est.rebuild_error)
    return None


def table(results) -> list:
    headers = (
        ["image", "success", "status", "rebuild error %"]
        + list(STAGES)
        + ["total", "CLI"]
        + ["landmark hinge (6, 12)"]
    )
    rows = []
    for r in results:
        lm = r.get("landmark")
        lm_cell = "--" if lm is None else f"{lm[1]}, {100 * lm[2]:.2f} %"
        rows.append(
            [r["image"], r["success"], r["status"], f"{100 * r['rebuild_error']:.2f}"]
            + [f"{r['times'][s]:.2f}" for s in STAGES]
            + [f"{r['total']:.2f}", f"{r['cli']:.2f}", lm_cell]
        )
    if results:
        med = lambda v: statistics.median(v)  # noqa: E731
        rows.append(
            [
                "**median**",
                f"{sum(r['success'] for r in results)}/{len(results)}",
                "",
                f"{100 * med([r['rebuild_error'] for r in results]):.2f}",
            ]
            + [f"{med([r['times'][s] for r in results]):.2f}" for s in STAGES]
            + [
                f"{med([r['total'] for r in results]):.2f}",
                f"{med([r['cli'] for r in results]):.2f}",
                f"{sum(bool(r['landmark'] and r['landmark'][0]) for r in results)}/"
                f"{sum(r['landmark'] is not None for r in results)} succeed",
            ]
        )
    return md_table(headers, rows)


def run_study(images, workers: int) -> dict:
    """``infer_many`` on all images, as a study runs them: wall seconds per wing, start-up included.

    The same per-wing pipeline as ``wingopt batch`` (image -> kappa -> rebuild check ->
    pressure interval -> one QC figure per wing, no bootstrap band), ``workers`` process
    workers with one BLAS/OpenMP thread each (a LocalCluster started inside the timing), or
    this process for ``workers=1`` (its NLP caches cleared first).
    """
    from wingopt.batch import infer_many

    _clear_caches()
    with tempfile.TemporaryDirectory(prefix="wingopt-study-") as tmp:
        c = time.perf_counter()
        df = infer_many([str(p) for p in images], out=tmp, workers=workers, progress=False).wings
        wall = time.perf_counter() - c
        qc = sum(1 for _ in Path(tmp, "qc").glob("*.png"))
    return {
        "workers": workers,
        "wings": len(df),
        "wall": wall,
        "per_wing": wall / max(len(df), 1),
        "success": int(df["success"].sum()),
        "qc": qc,
        "median_row_time": float(df["time"].median()),
    }


def study_table(studies) -> list:
    rows = [
        [
            s["workers"],
            s["wings"],
            f"{s['success']}/{s['wings']}",
            s["qc"],
            f"{s['wall']:.1f}",
            f"{s['per_wing']:.2f}",
            f"{s['median_row_time']:.2f}",
        ]
        for s in studies
    ]
    return md_table(
        [
            "workers",
            "wings",
            "success",
            "QC figures",
            "wall s (start-up included)",
            "**wall s per wing**",
            "median s per wing inside a worker",
        ],
        rows,
    )


def _cli_env() -> dict:
    """The environment of the ``wingopt infer`` processes: this one's, with this checkout
    first on the path, Agg and one BLAS/OpenMP thread unless set."""
    env = os.environ.copy()
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + [p for p in [env.get("PYTHONPATH")] if p])
    env.setdefault("MPLBACKEND", "Agg")
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


def _timed_process(args, env) -> tuple:
    """(wall s, CPU s of the process, exit code) of ``python ARGS``."""
    c = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, *args], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - c
    proc.returncode = os.waitstatus_to_exitcode(status)  # reaped here, not by Popen
    return wall, usage.ru_utime + usage.ru_stime, proc.returncode


def bytecode_cached() -> bool:
    """Whether this checkout's wingopt modules have bytecode beside them (``__pycache__``;
    else each start of the command compiles them)."""
    return all(
        os.path.isfile(importlib.util.cache_from_source(str(ROOT / "wingopt" / f)))
        for f in ("__init__.py", os.path.join("cli", "infer.py"))
    )


def run_cli(images, out: Path, concurrency: int = CONCURRENCY, passes: int = CLI_PASSES) -> dict:
    """``wingopt infer IMAGE --out DIR`` on every image, ``concurrency`` processes at a time,
    ``passes`` times: per-run wall and CPU seconds, and the start-up references."""
    env = _cli_env()
    start = [_timed_process(["-c", "pass"], env)[0] for _ in range(5)]
    imports = [
        _timed_process(["-c", "import wingopt.cli, wingopt.cli.infer"], env)[0] for _ in range(5)
    ]
    jobs = [
        (k, p, ["-m", "wingopt", "infer", str(p), "--out", str(out / f"cli{k}" / p.stem), "-q"])
        for k in range(passes)
        for p in images
    ]
    c = time.perf_counter()
    with ThreadPoolExecutor(concurrency) as pool:
        runs = list(pool.map(lambda job: _timed_process(job[2], env), jobs))
    elapsed = time.perf_counter() - c
    return {
        "concurrency": concurrency,
        "passes": passes,
        "runs": len(runs),
        "exit_codes": sorted({r[2] for r in runs}),
        "wall": statistics.median(r[0] for r in runs),
        "wall_max": max(r[0] for r in runs),
        "cpu": statistics.median(r[1] for r in runs),
        "elapsed": elapsed,
        "python_start": statistics.median(start),
        "imports": statistics.median(imports),
        "bytecode": bytecode_cached(),
        "per_image": {
            p.name: statistics.median(r[0] for (k, q, _), r in zip(jobs, runs) if q == p)
            for p in images
        },
    }


def cli_lines(cli: dict, load: tuple) -> list:
    """The results file's section on the command, two at a time."""
    per = sorted(cli["per_image"].items())
    return [
        f"## The command: `wingopt infer IMAGE --out DIR`, {cli['concurrency']} at a time",
        "",
        f"`python -m wingopt infer IMAGE --out DIR -q` (the default: the envelope band, the three "
        f"figures, CSVs and JSON) as separate processes, {cli['concurrency']} at a time over the "
        f"{len(per)} images, {cli['passes']} passes ({cli['runs']} runs, exit codes "
        f"{cli['exit_codes']}, {cli['elapsed']:.0f} s in all); 1-minute load {load[0]:.2f} before "
        f"and {load[1]:.2f} after (other work on the machine included).",
        "",
        "| median wall s per run | max wall s | median CPU s per run | python start s | "
        "imports in a plain interpreter s (alone, its shutdown included) | "
        "wingopt bytecode cached |",
        "|---|---|---|---|---|---|",
        f"| **{cli['wall']:.2f}** | {cli['wall_max']:.2f} | {cli['cpu']:.2f} | "
        f"{cli['python_start']:.3f} | {cli['imports']:.2f} | "
        f"{'yes' if cli['bytecode'] else 'no: compiled at each start'} |",
        "",
        "Median wall s per image: "
        + ", ".join(f"{name.rsplit('.', 1)[0]} {t:.2f}" for name, t in per)
        + ".",
        "",
    ]


def cpu_model() -> str:
    """The processor's name (``/proc/cpuinfo``), or the platform's."""
    import platform

    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


@limited
def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--cli-only",
        action="store_true",
        help="only the command two at a time; print its section, write no results file",
    )
    args = ap.parse_args(argv)
    wings = find_wings()
    if not wings.is_dir():
        print(f"benchmarks/inference.py: no wing images at {wings} (set WINGOPT_WINGS); skipped")
        return 0
    images = sorted(p for p in wings.iterdir() if p.suffix.lower() in IMAGE_EXT)
    if not images:
        print(f"benchmarks/inference.py: no images in {wings}; skipped")
        return 0
    warnings.filterwarnings("ignore")
    if args.cli_only:
        load = os.getloadavg()[0]
        with tempfile.TemporaryDirectory(prefix="wingopt-cli-") as tmp:
            cli = run_cli(images, Path(tmp))
        print("\n".join(cli_lines(cli, (load, os.getloadavg()[0]))))
        return 0
    _imports()
    load_start = os.getloadavg()[0]
    ref = machine_reference()
    results = []
    with tempfile.TemporaryDirectory(prefix="wingopt-bench-") as tmp:
        for p in images:
            try:
                r = run_one(p, Path(tmp) / p.stem)
            except (ValueError, RuntimeError) as exc:
                print(f"{p.name}: error: {exc}", file=sys.stderr)
                continue
            results.append(r)
            print(
                f"{p.name}: {r['status']}, rebuild {100 * r['rebuild_error']:.2f}% L, "
                f"total {r['total']:.2f} s, CLI {r['cli']:.2f} s",
                file=sys.stderr,
                flush=True,
            )
    load_cli = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="wingopt-cli-") as tmp:
        cli = run_cli(images, Path(tmp))
    load_cli = (load_cli, os.getloadavg()[0])
    print(
        f"wingopt infer, {cli['concurrency']} at a time: median {cli['wall']:.2f} s wall, "
        f"{cli['cpu']:.2f} s CPU per run",
        file=sys.stderr,
        flush=True,
    )
    studies = [run_study(images, w) for w in (1, 2)]
    for st in studies:
        print(
            f"study, {st['workers']} worker(s): {st['per_wing']:.2f} s per wing, "
            f"{st['success']}/{st['wings']} succeed",
            file=sys.stderr,
            flush=True,
        )
    import platform

    md = (
        [
            "# Inference pipeline timings",
            "",
            f"{len(results)} images from `{wings}`; {cpu_model()}, {os.cpu_count()} cores, "
            f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}, python {platform.python_version()}, "
            f"1-minute load {load_start:.2f} at the start and {os.getloadavg()[0]:.2f} at the end; "
            "wall seconds of one run per stage (see the module docstring).",
            "",
            f"Machine reference, same run (to compare tables from different days): a pure-Python loop of "
            f"3e6 additions {ref[0]:.2f} s, twenty 300 x 300 matrix products {ref[1]:.3f} s.",
            "",
        ]
        + cli_lines(cli, load_cli)
        + [
            "## A study: `wingopt batch` on the same images",
            "",
            "Image -> kappa -> rebuild check -> pressure interval -> one QC figure per wing, no "
            "bootstrap band (`infer_many(images, out=DIR, workers=W)`, what `wingopt batch IMAGES "
            "--out DIR --workers W` runs). Wall seconds per wing include the workers' start-up and imports.",
            "",
        ]
        + study_table(studies)
        + [
            "",
            "## One wing at a time: `wingopt infer IMAGE`, stage by stage",
            "",
            "The full single-wing report: the 41-pressure tension study, three PNGs, CSVs and JSON.",
            "",
        ]
        + table(results)
    )
    text = "\n".join(md) + "\n"
    print(text)
    (HERE / "inference_results.md").write_text(text, encoding="utf-8")
    if os.environ.get("WINGOPT_BENCH_JSON"):
        Path(os.environ["WINGOPT_BENCH_JSON"]).write_text(
            json.dumps(results, indent=1, default=float)
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
