#!/usr/bin/env python
"""Pressure and clamped scenes: wingopt against the ``solve_bvp`` peer.

Run ``python benchmarks/forward_pressure.py`` (about a minute; ``--quick`` uses fewer repeats).
It prints one markdown table and writes it to ``benchmarks/forward_pressure_results.md``.

Scenes (load control): the Fig. 4(b) scene (``problems.fig4b_pressure``: the Fig. 2(c)
kappa, F = 0.8, pinned at s = 0, clamped at s = L at phi(L) of the pinned-pinned p = 0 wing,
p = 1) and a clamped-clamped scene (asymmetric kappa, F = 1.2, phi(0) = 1.3, phi(L) = -1.6,
p = 0.5).  Errors are max node position errors against tight shooting
(``wingopt.references.shoot(scene, rtol=1e-12, atol=1e-13)``).

- *first solve*: ``wingopt.clear_caches()`` then ``wingopt.solve(scene, tolerance=e)`` (best of a
  few calls), against the fastest cold ``bvp_scene_peer(scene, tol=t)`` (from its plain arc) whose
  error is <= e, over ``t`` in 1e-2 .. 1e-10.
- *sweep step*: the mean step of a 20-step load sweep F -> F + 0.005, each step started from the
  previous solution (wingopt: ``solve(..., tolerance=e, initial=prev)``; solve_bvp at the same
  ``t`` or, if its error at the last F exceeds e, the next tighter ``t`` that meets e:
  ``guess=prev, nodes=prev.mesh_size``); the error is measured at the last F.

Ratio = solve_bvp time / wingopt time; the goal is first ratio >= 1 and sweep ratio >= 3.
"""

from __future__ import annotations

import argparse
import gc
import math
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

import wingopt  # noqa: E402
from wingopt import profiles  # noqa: E402
from wingopt import references as ref  # noqa: E402

HERE = Path(__file__).resolve().parent
TARGETS = (1e-4, 1e-7, 1e-10)
BVP_TOLS = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
STEPS, DF = 20, 0.005


def scenes() -> dict:
    """The benchmark scenes (the same as the tests of ``bvp_scene_peer``)."""
    kappa = profiles.fig2c_nonuniform()
    base = wingopt.solve(
        wingopt.Scene(stiffness=kappa, force=0.8), segments=150
    )  # as fig4b_pressure.run
    return {
        "Fig 4b (pinned-clamped, p = 1)": wingopt.Scene(
            stiffness=kappa, force=0.8, end="clamped", end_angle=float(base.phi[-1]), pressure=1.0
        ),
        "clamped-clamped (p = 0.5)": wingopt.Scene(
            stiffness=profiles.asymmetric_bump(),
            force=1.2,
            start="clamped",
            start_angle=1.3,
            end="clamped",
            end_angle=-1.6,
            pressure=0.5,
        ),
    }


def timed(fn, repeats=1, cold=False):
    """(last result, min wall time over ``repeats`` calls); garbage collection off while timing."""
    best, out = math.inf, None
    for _ in range(repeats):
        if cold:
            wingopt.clear_caches()
        gc.collect()
        gc.disable()
        try:
            t0 = time.perf_counter()
            out = fn()
            best = min(best, time.perf_counter() - t0)
        finally:
            gc.enable()
    return out, best


def error(sol, R) -> float:
    """Max node position error (nondimensional) of a Shape or a ReferenceSolution against ``R``."""
    if isinstance(sol, wingopt.Shape):
        L = sol.length
        return ref.max_shape_error(
            np.asarray(sol.s) / L, np.asarray(sol.x) / L, np.asarray(sol.y) / L, R
        )
    return ref.max_shape_error(sol.s, sol.x, sol.y, R)


def sweep(first, step, steps=STEPS):
    """Mean time per warm step of ``steps`` steps ``prev -> step(i, prev)``; (last, mean, all ok)."""
    prev, total, ok = first, 0.0, True
    for i in range(1, steps + 1):
        gc.disable()
        try:
            t0 = time.perf_counter()
            prev = step(i, prev)
            total += time.perf_counter() - t0
        finally:
            gc.enable()
        ok = ok and bool(prev.success)
    return prev, total / steps, ok


def run_scene(name, scene, repeats):
    R = ref.shoot(scene, rtol=1e-12, atol=1e-13)
    if not R.success:
        raise RuntimeError(f"{name}: reference did not converge: {R.message}")
    last = scene.replace(force=scene.force + STEPS * DF)
    R_last = ref.shoot(last, rtol=1e-12, atol=1e-13, guess=R)
    if not R_last.success:
        raise RuntimeError(f"{name}: end-of-sweep reference did not converge: {R_last.message}")
    bvp = {}
    for t in BVP_TOLS:
        sol, dt = timed(lambda t=t: ref.bvp_scene_peer(scene, tol=t), repeats)
        bvp[t] = dict(sol=sol, t=dt, err=error(sol, R) if sol.success else math.inf)
    rows = []
    for e in TARGETS:
        sh, tw = timed(lambda e=e: wingopt.solve(scene, tolerance=e), repeats, cold=True)
        ew = error(sh, R)
        fit = [(b["t"], t) for t, b in bvp.items() if b["err"] <= e]
        tb, tol_b = min(fit) if fit else (math.nan, None)
        w_last, w_step, w_ok = sweep(
            sh,
            lambda i, prev, e=e: wingopt.solve(
                scene.replace(force=scene.force + i * DF), tolerance=e, initial=prev
            ),
        )
        row = dict(
            scene=name,
            target=e,
            t_w=tw,
            err_w=ew,
            N=sh.segments,
            ok_w=bool(sh.success),
            status_w=sh.solver_status,
            status_w_last=w_last.solver_status,
            est_w=sh.error_estimate,
            t_b=tb,
            tol_b=tol_b,
            err_b=bvp[tol_b]["err"] if tol_b else math.nan,
            step_w=w_step,
            err_w_last=error(w_last, R_last),
            ok_w_sweep=w_ok,
        )
        row.update(step_b=math.nan, err_b_last=math.nan, ok_b_sweep=False, tol_b_sweep=None)
        # the sweep's solve_bvp: the loosest tol (from the first solve's down) whose end-of-sweep error is <= e
        for t in (t for t in BVP_TOLS if tol_b is not None and t <= tol_b):
            b_last, b_step, b_ok = sweep(
                bvp[t]["sol"],
                lambda i, prev, t=t: ref.bvp_scene_peer(
                    scene.replace(force=scene.force + i * DF),
                    tol=t,
                    guess=prev,
                    nodes=prev.mesh_size,
                ),
            )
            row.update(
                step_b=b_step, err_b_last=error(b_last, R_last), ok_b_sweep=b_ok, tol_b_sweep=t
            )
            if b_ok and row["err_b_last"] <= e:
                break
        rows.append(row)
        print(
            f"{name} {e:.0e}: wingopt {1e3 * tw:.1f} ms ({ew:.1e}, N={sh.segments}) step {1e3 * w_step:.2f} ms; "
            f"solve_bvp {1e3 * tb:.1f} ms (tol {tol_b}) step {1e3 * row['step_b']:.2f} ms",
            file=sys.stderr,
        )
    return rows, bvp


def fmt_t(t):
    return "n/r" if not np.isfinite(t) else (f"{t * 1e3:.3g} ms" if t < 1 else f"{t:.3g} s")


def fmt_r(r):
    return "n/r" if not np.isfinite(r) else f"{r:.2g}x"


def table(rows) -> list:
    head = [
        "scene",
        "target e",
        "wingopt first solve (error, N)",
        "solve_bvp first solve (tol, error)",
        "first ratio",
        ">= 1?",
        "wingopt sweep step (error)",
        "solve_bvp sweep step (tol, error)",
        "sweep ratio",
        ">= 3x?",
    ]
    out = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for r in rows:
        rf, rs = r["t_b"] / r["t_w"], r["step_b"] / r["step_w"]
        flag_w = "" if r["ok_w"] and r["ok_w_sweep"] else " (not converged)"
        flag_b = "" if r["ok_b_sweep"] else " (not converged)"
        out.append(
            f"| {r['scene']} | {r['target']:.0e} | {fmt_t(r['t_w'])} ({r['err_w']:.1e}, N={r['N']}){flag_w} | "
            f"{fmt_t(r['t_b'])} ({r['tol_b'] or math.nan:g}, {r['err_b']:.1e}) | {fmt_r(rf)} | "
            f"{'yes' if rf >= 1 else 'NO'} | "
            f"{fmt_t(r['step_w'])} ({r['err_w_last']:.1e}) | {fmt_t(r['step_b'])} ({r['tol_b_sweep'] or math.nan:g}, "
            f"{r['err_b_last']:.1e}){flag_b} | "
            f"{fmt_r(rs)} | {'yes' if rs >= 3 else 'NO'} |"
        )
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--quick", action="store_true", help="one timed call per setting instead of three"
    )
    ap.add_argument("--out", default=str(HERE / "forward_pressure_results.md"))
    args = ap.parse_args(argv)
    import logging

    logging.getLogger("wingopt").setLevel(logging.ERROR)
    repeats = 1 if args.quick else 3
    load0 = os.getloadavg()
    t_all = time.perf_counter()
    rows, fronts = [], {}
    for name, sc in scenes().items():
        r, b = run_scene(name, sc, repeats)
        rows += r
        fronts[name] = b
    load1 = os.getloadavg()
    first_ok = all(r["t_b"] >= r["t_w"] for r in rows)
    sweep_ok = all(r["step_b"] >= 3 * r["step_w"] for r in rows)
    md = [
        "# Pressure and clamped scenes: wingopt against solve_bvp",
        "",
        f"`python benchmarks/forward_pressure.py{' --quick' if args.quick else ''}`.  Errors: max node position "
        "error (units of L) against `references.shoot(scene, rtol=1e-12, atol=1e-13)`.  First solve: "
        "`wingopt.clear_caches()` then `wingopt.solve(scene, tolerance=e)` (no IPOPT build: the lean Newton "
        "path of `wingopt.forward.lean`, IPOPT only as its fallback), best of "
        f"{repeats}; solve_bvp: the fastest cold `references.bvp_scene_peer(scene, tol=t)` from its plain arc "
        "with error <= e.  Sweep step: mean of a "
        f"{STEPS}-step load sweep F -> F + {DF:g}, each step warm-started from the previous solution "
        "(solve_bvp on its previous mesh, at the first solve's tol or the next tighter one that meets e at the "
        "last F); error at the last F.  Ratio = solve_bvp time / "
        "wingopt time.",
        "",
        *table(rows),
        "",
        "Solver of wingopt's levels (first solve / last sweep step; `Scene_Newton_Converged` is Newton on the "
        "first-integral equations, `wingopt.forward.lean`; anything else is the IPOPT fallback) and the error "
        "estimate of the first solve: "
        + "; ".join(
            f"{r['scene'].split(' (')[0]} {r['target']:.0e}: {r['status_w']} / {r['status_w_last']}, "
            f"estimate {r['est_w']:.1e}"
            for r in rows
        )
        + ".",
        "",
        f"**Goal (first ratio >= 1, sweep ratio >= 3x):** first solves {'hold' if first_ok else 'do NOT hold'}; "
        f"sweep steps {'hold' if sweep_ok else 'do NOT hold'} in this run.",
        "",
        "## solve_bvp cold solves (the front the first-solve column picks from)",
        "",
        "| scene | tol | time | error | final mesh |",
        "|---|---|---|---|---|",
    ]
    for name, b in fronts.items():
        for t, v in b.items():
            md.append(
                f"| {name} | {t:g} | {fmt_t(v['t'])} | {v['err']:.1e} | {v['sol'].mesh_size} |"
            )
    md += [
        "",
        f"Total {time.perf_counter() - t_all:.0f} s; load average (1, 5, 15 min) "
        f"{', '.join(f'{v:.2f}' for v in load0)} at the start and {', '.join(f'{v:.2f}' for v in load1)} "
        f"at the end ({os.cpu_count()} CPUs, machine shared with other jobs).",
        "",
    ]
    text = "\n".join(md)
    print(text)
    Path(args.out).write_text(text)
    return rows


if __name__ == "__main__":
    main()
