"""Benchmark of wingopt.diagram: Newton solves per branch point and wall time for a few diagrams.

python benchmarks/diagram.py
"""

from __future__ import annotations

import math

import wingopt


def main():
    cases = [
        (
            "uniform elastica, F in [1, 100]",
            wingopt.Scene(stiffness=wingopt.Stiffness.constant(1.0)),
            "force",
            (1.0, 100.0),
            60,
        ),
        (
            "two_bump(c=3), F in [0.6, 1.4]",
            wingopt.Scene(stiffness=wingopt.profiles.two_bump(3.0)),
            "force",
            (0.6, 1.4),
            50,
        ),
        (
            "uniform 0.09, p in [0, -10] (deflation at p = -10)",
            wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.09)),
            "pressure",
            (0.0, -10.0),
            40,
        ),
    ]
    print(
        "| diagram | N | branches | points | folds | bifurcations | Newton solves | solves / point | time |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name, sc, par, rng, n in cases:
        d = wingopt.diagram(sc, par, rng, n)
        pts = d.stats["points"]
        print(
            f"| {name} | {n} | {len(d.branches)} | {pts} | {len(d.special('fold'))} | "
            f"{len(d.special('bifurcation'))} | {d.stats['solves']} | {d.stats['solves'] / pts:.1f} | "
            f"{d.wall_time:.2f} s |"
        )
    assert math.isfinite(d.wall_time)


if __name__ == "__main__":
    main()
