"""Speed of the hybrid vertex model at 2107 cells.

Prints a table: energy+gradient evaluations per second (numpy kernel), and the
time to mechanical equilibrium for the three Fig. 10 cases with IPOPT (exact
sparse Hessians, with T1s), plus how far the overdamped dynamics gets in a
fixed wall-clock budget.

Run: ``python -m benchmarks.vertex [--cells 2107] [--dynamics-seconds 60]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

if __name__ == "__main__" and __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from wingopt.vertex import (  # noqa: E402
    Energy,
    VertexParameters,
    build_tissue,
    elastica_outline,
    margin_stiffness,
    relax_dynamics,
    relax_ipopt,
)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="hybrid vertex model benchmark")
    ap.add_argument("--cells", type=int, default=2107)
    ap.add_argument("--dynamics-seconds", type=float, default=60.0)
    ap.add_argument("--evals", type=int, default=300)
    a = ap.parse_args(argv)
    from problems.fig10_hybrid import cases

    rows = []
    t0 = time.perf_counter()
    tissue = build_tissue(elastica_outline(90.0), cells=a.cells)
    rows.append(("build tissue (Lloyd 40)", f"{time.perf_counter() - t0:.2f} s", ""))
    m = tissue.positions[tissue.margin]
    scale = np.sum(np.linalg.norm(np.diff(m, axis=0), axis=1)) * (tissue.margin.size - 1)
    k = margin_stiffness(tissue, cases()[2][2], scale=scale)
    e = Energy(tissue, VertexParameters(), k)
    p = tissue.positions
    e(p)
    t0 = time.perf_counter()
    for _ in range(a.evals):
        e(p)
    dt = (time.perf_counter() - t0) / a.evals
    rows.append(("energy+gradient (numpy)", f"{dt * 1e3:.3f} ms/eval", f"{1 / dt:.0f} eval/s"))
    for key, label, stiff in cases():
        kk = margin_stiffness(tissue, stiff, scale=scale)
        r = relax_ipopt(tissue, None, kk, tol=1e-6, progress=False)
        rows.append(
            (
                f"IPOPT+T1 to equilibrium ({key}) {label}",
                f"{r.wall_time:.1f} s",
                f"{r.stop.value}, max|F| {r.max_force:.1e}, {r.n_t1} T1, {r.nit} it",
            )
        )
    kk = margin_stiffness(tissue, cases()[0][2], scale=scale)
    r = relax_dynamics(
        tissue, None, kk, tol=1e-6, time_limit=a.dynamics_seconds, max_steps=10**9, progress=False
    )
    rows.append(
        (
            f"dynamics (a), {a.dynamics_seconds:g} s budget",
            f"{r.wall_time:.1f} s",
            f"{r.stop.value}, {r.nit} steps, max|F| {r.history['max_force'][0]:.1e} -> "
            f"{r.max_force:.1e}, {r.n_t1} T1",
        )
    )
    w = max(len(x[0]) for x in rows)
    print(
        f"hybrid vertex model, {a.cells} cells, {tissue.n_vertices} vertices, "
        f"{tissue.margin.size} margin vertices, {os.cpu_count()} CPUs"
    )
    for name, val, note in rows:
        print(f"{name:<{w}}  {val:>16}  {note}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
