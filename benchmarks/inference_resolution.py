#!/usr/bin/env python
"""The resolution trade of the default inference method: segments N against time and accuracy.

Run ``python benchmarks/inference_resolution.py`` (a few minutes).  For each N of
``ShapeSpace(segments=N)`` it measures, in one run:

- *synthetic recovery* (no images needed): the independent shooting integrator's margins
  of three known profiles, kappa compared on s in [0.1, 0.9] --
  the asymmetric bump without noise and at noise 1e-4 L (largest error relative to
  max kappa, the ``ROUND_TRIP_TOLERANCE`` metric: 2 % and 8 %), and two wing-like
  two-bump profiles of contrast kappa max/min = 3 and 10 at noise 1e-4 L, rotated, scaled
  and reversed (relative L2, the issue's 8 % contract);
- *real wings*, when ``../shared/wings`` (or ``$WINGOPT_WINGS``) is there: the fit and
  rebuild of every shared image after segmentation and smoothing (the CLI's calls),
  with the number within the 2 % rebuild distance, the largest rebuild distance and the
  median fit time (the NLP built once per N, as in a batch worker).

It prints one markdown table and writes it to ``benchmarks/inference_resolution_results.md``.
"""
from __future__ import annotations

import os
import statistics
import sys
import time
import warnings
from dataclasses import replace
from pathlib import Path

import wingopt  # noqa: F401
from wingopt.threads import limited

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from benchmarks._report import md_table, publish  # noqa: E402

HERE = Path(__file__).resolve().parent
SEGMENTS = (80, 100, 120, 160, 200)
IMAGE_EXT = (".jpg", ".jpeg", ".png", ".tif", ".tiff", ".bmp")


def synthetic_cases():
    """(name, points, truth kappa callable, flip, metric) of the synthetic checks."""
    from wingopt import profiles
    from wingopt.inverse import synthetic_margin
    cases = []
    kf = profiles.asymmetric_bump()
    xy, _ = synthetic_margin(kf, points=1000)
    cases.append(("bump, noise 0", xy, kf, False, "max"))
    cases.append(("bump, noise 1e-4", xy + 1e-4 * np.random.default_rng(3).standard_normal(xy.shape),
                  kf, False, "max"))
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


def wing_geometries():
    from problems._problem_tools import wings_dir
    from wingopt.inverse.image import validate_points
    from wingopt.inverse.margin import load_margin
    from wingopt.inverse.smoothing import IMAGE_MIN_WIDTH, smooth_margin
    folder = wings_dir()
    if not folder.is_dir():
        return []
    out = []
    for p in sorted(q for q in folder.iterdir() if q.suffix.lower() in IMAGE_EXT):
        pts, info = load_margin(p, None, mask_method="auto")
        floor = IMAGE_MIN_WIDTH if info["kind"] == "image" else 0.0
        out.append((p.name, smooth_margin(validate_points(pts, "points"), smoothing="gcv", samples=401,
                                          min_width=floor)))
    return out


def run_segments(N, cases, geoms) -> dict:
    from wingopt.inverse import ShapeSpace, fit, infer_stiffness
    from wingopt.inverse.estimate import with_rebuild
    opts = ShapeSpace(segments=N)
    rec = []
    for _name, pts, kf, flip, metric in cases:
        est = infer_stiffness(pts, method=opts)
        rec.append((recovery_error(est, kf, flip, metric), bool(est.success)))
    fit._nlp(N)                                      # built once, as in a batch worker
    times, errs, ok = [], [], 0
    for _name, g in geoms:
        c = time.perf_counter()
        est = opts.estimate(g, 0.0)
        times.append(time.perf_counter() - c)
        if est.success:
            est = with_rebuild(replace(est, max_rebuild_error=0.02))
        errs.append(float(est.rebuild_error))
        ok += bool(est.success)
    return {"N": N, "recovery": rec, "wings": len(geoms), "ok": ok,
            "max_rebuild": max(errs) if errs else float("nan"),
            "median_fit": statistics.median(times) if times else float("nan"),
            "sum_fit": sum(times)}


@limited
def main(argv=None) -> int:
    warnings.filterwarnings("ignore")
    cases = synthetic_cases()
    geoms = wing_geometries()
    load0 = os.getloadavg()[0]
    results = []
    for N in SEGMENTS:
        r = run_segments(N, cases, geoms)
        results.append(r)
        print(f"N = {N}: wings {r['ok']}/{r['wings']}, median fit {r['median_fit']:.2f} s, recovery "
              + ", ".join(f"{100 * e:.1f}%" for e, _ in r["recovery"]), file=sys.stderr, flush=True)
    heads = (["segments N"] + [f"{c[0]} ({'max' if c[4] == 'max' else 'L2'} error %)" for c in cases]
             + ["real wings within 2 % of L", "largest rebuild distance % L", "median fit s", "fit s, all wings"])
    rows = []
    for r in results:
        rows.append([r["N"]] + [f"{100 * e:.2f}" + ("" if s else " (failed)") for e, s in r["recovery"]]
                    + [f"{r['ok']}/{r['wings']}", f"{100 * r['max_rebuild']:.2f}", f"{r['median_fit']:.2f}",
                       f"{r['sum_fit']:.1f}"])
    md = ["# Resolution trade of the default inference method (`ShapeSpace(segments=N)`)", "",
          f"One run; 1-minute load {load0:.2f} at the start and {os.getloadavg()[0]:.2f} at the end. "
          "Contracts: 2 % (noise 0) and 8 % (noise 1e-4) largest error, 8 % relative L2 for the "
          "contrast profiles; real wings within 2 % of L.", ""] + md_table(heads, rows)
    publish(md, HERE / "inference_resolution_results.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
