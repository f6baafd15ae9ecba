#!/usr/bin/env python
"""The resolution trade of the default inference method: segments N against time and accuracy.

Run ``python benchmarks/inference_resolution.py`` (a few minutes).  For each N of
``ShapeSpace(segments=N)`` it measures, in one run:

- *synthetic recovery* (no images needed): the independent shooting integrator's margins
  of three known profiles, kappa compared on s in [0.1, 0.9] --
  the asymmetric bump without noise and at noise 1e-4 L (largest error relative to
  max kappa, the ``ROUND_TRIP_TOLERANCE`` metric: 2 % and 8 %), and two wing-like
  two-bump profiles of contrast kappa max/min = 3 and 10 at noise 1e-4 L, rotated, scaled
  and reversed (relative L2, the 8 % contract);
- *real wings*, when ``../shared/wings`` (or ``$WINGOPT_WINGS``) is there: the estimate and
  rebuild of every shared image (the CLI's calls), with the number within the 2 % rebuild
  distance, the largest rebuild distance and the median time;
- *convergence in N* on the real wings: the change of log10 kappa from each N to the
  finest, and, with the envelopes at N = 120 and 240 (``band="envelope"``), whether each
  estimate lies inside the other's envelope, the envelope's width and the share of s
  identified.

It prints one markdown table and writes it to ``benchmarks/inference_resolution_results.md``.
"""

from __future__ import annotations

import os
import statistics
import sys
import time
import warnings
from pathlib import Path

import wingopt  # noqa: F401
from wingopt.threads import limited

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

from benchmarks._report import md_table, publish  # noqa: E402

HERE = Path(__file__).resolve().parent
SEGMENTS = (80, 120, 240)
#: The envelope's resolution N and the one it is compared with (N and 2N).
ENVELOPE_SEGMENTS = (120, 240)
IMAGE_EXT = (".jpg", ".jpeg", ".png", ".tif", ".tiff", ".bmp")


def synthetic_cases():
    """(name, points, truth kappa callable, flip, metric) of the synthetic checks."""
    from wingopt import profiles
    from wingopt.studies import synthetic_margin

    cases = []
    kf = profiles.asymmetric_bump()
    xy, _ = synthetic_margin(kf, points=1000)
    cases.append(("bump, noise 0", xy, kf, False, "max"))
    cases.append(
        (
            "bump, noise 1e-4",
            xy + 1e-4 * np.random.default_rng(3).standard_normal(xy.shape),
            kf,
            False,
            "max",
        )
    )
    for contrast in (3.0, 10.0):
        k2 = profiles.contrast_profile(contrast)
        xy, _ = synthetic_margin(k2, points=1000)
        rng = np.random.default_rng(int(contrast))
        a = rng.uniform(0, 2 * np.pi)
        R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        pts = rng.uniform(10, 500) * (xy + 1e-4 * rng.standard_normal(xy.shape)) @ R.T
        cases.append((f"contrast {contrast:g}, noise 1e-4, reversed", pts[::-1], k2, True, "l2"))
    return cases


def recovery_error(est, kf, flip, metric) -> float:
    sel = (est.s >= 0.1) & (est.s <= 0.9)
    kt = kf(1 - est.s if flip else est.s)
    d = (est.kappa - kt)[sel]
    if metric == "max":
        return float(np.max(np.abs(d)) / kt[sel].max())
    return float(np.linalg.norm(d) / np.linalg.norm(kt[sel]))


def wing_inputs():
    """(name, points, min_width) of every shared image, segmented as the CLI does."""
    from problems import wings_dir
    from wingopt.imaging.margin import load_margin
    from wingopt.imaging.smoothing import IMAGE_MIN_WIDTH

    folder = wings_dir()
    if not folder.is_dir():
        return []
    out = []
    for p in sorted(q for q in folder.iterdir() if q.suffix.lower() in IMAGE_EXT):
        pts, info = load_margin(p, None, mask_method="auto")
        out.append((p.name, pts, IMAGE_MIN_WIDTH if info["kind"] == "image" else 0.0))
    return out


def run_segments(N, cases, wings, band=0) -> dict:
    from wingopt.inverse import ShapeSpace, infer_stiffness

    opts = ShapeSpace(segments=N)
    rec = []
    for _name, pts, kf, flip, metric in cases:
        est = infer_stiffness(pts, method=opts)
        rec.append((recovery_error(est, kf, flip, metric), bool(est.success)))
    times, errs, ok, ests = [], [], 0, {}
    for name, pts, floor in tqdm(wings, desc=f"N = {N}", leave=False):
        c = time.perf_counter()
        est = infer_stiffness(pts, method=opts, min_width=floor, band=band)
        times.append(time.perf_counter() - c)
        errs.append(float(est.rebuild_error))
        ok += bool(est.success)
        ests[name] = est
    return {
        "N": N,
        "recovery": rec,
        "wings": len(wings),
        "ok": ok,
        "max_rebuild": max(errs) if errs else float("nan"),
        "median_time": statistics.median(times) if times else float("nan"),
        "sum_time": sum(times),
        "estimates": ests,
    }


def convergence_rows(results):
    """Per wing: the change of log10 kappa from each N to the finest, and the envelopes at N and 2N."""
    finest = results[-1]
    env_n, env_2n = (next(r for r in results if r["N"] == n) for n in ENVELOPE_SEGMENTS)
    rows, pooled = [], {"inside": [], "identified": [], "drosophila_identified": []}
    for name, ref in finest["estimates"].items():
        m = (ref.s >= 0.1) & (ref.s <= 0.9)
        row = [name]
        for r in results[:-1]:
            e = r["estimates"][name]
            ok = e.success and ref.success
            d = np.abs(np.log10(e.kappa[m] / ref.kappa[m])) if ok else np.array([np.nan])
            row.append(f"{np.median(d):.3f} / {np.max(d):.3f}" if ok else "failed")
        a, b = env_n["estimates"][name], env_2n["estimates"][name]
        ea, eb = a.envelope, b.envelope
        if ea is None or eb is None:
            rows.append(row + ["--"] * 4)
            continue
        c = (ea.s > 0.1) & (ea.s < 0.9)
        ina = ea.contains(*b.info["kappa_joints"])[c]
        inb = eb.contains(*a.info["kappa_joints"])[c]
        change = np.abs(np.log10(ea.estimate / eb.estimate))[c]
        pooled["inside"] += list(ina) + list(inb)
        ident = a.identified[m].mean()
        pooled["identified"].append(ident)
        if name.startswith("drosophila"):
            pooled["drosophila_identified"].append(ident)
        rows.append(
            row
            + [
                f"{np.median(change):.3f}",
                f"{np.median(ea.width[c]):.2f}",
                f"{100 * ina.mean():.0f} / {100 * inb.mean():.0f}",
                f"{100 * ident:.0f}",
                f"{ea.time:.1f}",
            ]
        )
    return rows, pooled


@limited
def main(argv=None) -> int:
    warnings.filterwarnings("ignore")
    cases = synthetic_cases()
    wings = wing_inputs()
    load0 = os.getloadavg()[0]
    results = []
    for N in SEGMENTS:
        r = run_segments(N, cases, wings, band="envelope" if N in ENVELOPE_SEGMENTS else 0)
        results.append(r)
        print(
            f"N = {N}: wings {r['ok']}/{r['wings']}, median {r['median_time']:.2f} s, recovery "
            + ", ".join(f"{100 * e:.1f}%" for e, _ in r["recovery"]),
            file=sys.stderr,
            flush=True,
        )
    heads = (
        ["segments N"]
        + [f"{c[0]} ({'max' if c[4] == 'max' else 'L2'} error %)" for c in cases]
        + [
            "real wings within 2 % of L",
            "largest rebuild distance % L",
            "median s per wing",
            "s, all wings",
        ]
    )
    rows = []
    for r in results:
        band = " (with envelope)" if r["N"] in ENVELOPE_SEGMENTS else ""
        rows.append(
            [f"{r['N']}{band}"]
            + [f"{100 * e:.2f}" + ("" if s else " (failed)") for e, s in r["recovery"]]
            + [
                f"{r['ok']}/{r['wings']}",
                f"{100 * r['max_rebuild']:.2f}",
                f"{r['median_time']:.2f}",
                f"{r['sum_time']:.1f}",
            ]
        )
    n1, n2 = ENVELOPE_SEGMENTS
    conv, pooled = convergence_rows(results)
    cheads = (
        ["wing"]
        + [
            f"N = {r['N']} vs {results[-1]['N']}: median / max abs d log10 kappa"
            for r in results[:-1]
        ]
        + [
            f"K_l change {n1} vs {n2} (median, decades)",
            f"envelope width at {n1} (median, decades)",
            f"% stretches: {n2} in envelope({n1}) / {n1} in envelope({n2})",
            f"% s identified at {n1}",
            f"envelope s at {n1}",
        ]
    )
    inside = 100 * float(np.mean(pooled["inside"])) if pooled["inside"] else float("nan")
    droso = pooled["drosophila_identified"]
    md = [
        "# Resolution trade of the default inference method (`ShapeSpace(segments=N)`)",
        "",
        f"One run; 1-minute load {load0:.2f} at the start and {os.getloadavg()[0]:.2f} at the end. "
        "Contracts: 2 % (noise 0) and 8 % (noise 1e-4) largest error, 8 % relative L2 for the "
        "contrast profiles; real wings within 2 % of L. Times are whole `infer_stiffness` calls "
        "(smoothing, fit, rebuild; the envelope where marked).",
        "",
    ] + md_table(heads, rows)
    md += [
        "",
        "## Convergence in N (kappa on s in [0.1, 0.9]; envelopes at l = 0.1 L, stretches inside [0.1, 0.9])",
        "",
        f"Pooled over the wings, the estimate at one resolution lies inside the other's envelope on "
        f"{inside:.1f} % of the stretches; the median share of s identified is "
        f"{100 * statistics.median(droso) if droso else float('nan'):.0f} % on the Drosophila photographs "
        f"({100 * statistics.median(pooled['identified']) if pooled['identified'] else float('nan'):.0f} % "
        "over all wings).",
        "",
    ] + md_table(cheads, conv)
    publish(md, HERE / "inference_resolution_results.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
