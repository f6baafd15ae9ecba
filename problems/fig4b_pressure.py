"""Fig. 4(b): the homogeneous pressure model, pinned at s = 0 and clamped at s = L, series in p.

kappa is the Fig. 2(c) profile (:func:`wingopt.profiles.fig2c_nonuniform`) at
F = 0.8.  The clamp angle at s = L is phi(L) of the pinned-pinned p = 0 wing, so
the p = 0 member is the Fig. 2(c) shape at that force.  Convention: p > 0 pushes
the margin outward and increases A = 1/2 int (cos phi y - sin phi x) ds; p < 0
is blade tension.  Two warm-started sweeps leave p = 0, one towards tension
and one towards pressure.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps

import wingopt
from problems import _problem_tools as pt

NAME = "fig4b_pressure"
SEGMENTS = 150
FORCE = 0.8
PRESSURES = (-0.6, -0.4, -0.2, 0.0, 0.5, 1.0, 1.5, 2.0)


def run(
    segments: int = SEGMENTS, pressures=PRESSURES, force: float = FORCE, progress: bool = False
) -> dict:
    """Solve the pressure series.

    Parameters
    ----------
    segments : int
        Segments per solve.
    pressures : sequence of float
        Values of p (nondimensional p L / F0); must contain 0.
    force : float
        Pinching force F.
    progress : bool
        tqdm bars.

    Returns
    -------
    dict
        ``shapes`` and ``pressures`` sorted by p, ``rows``, ``events``,
        ``stiffness``, ``end_angle`` and ``base`` (the pinned-pinned p = 0 wing).
    """
    p = np.sort(np.asarray(pressures, dtype=float))
    if not np.any(p == 0.0):
        raise ValueError("pressures must contain 0 (both sweeps start from the p = 0 wing)")
    kappa = wingopt.profiles.fig2c_nonuniform()
    base = wingopt.solve(wingopt.Scene(stiffness=kappa, force=force), segments=segments)
    end_angle = float(base.phi[-1])
    scene = wingopt.Scene(stiffness=kappa, force=force, end="clamped", end_angle=end_angle)
    down = wingopt.series(
        scene, "pressure", p[p <= 0][::-1], segments=segments, initial=base, progress=progress
    )
    up = wingopt.series(
        scene, "pressure", p[p >= 0], segments=segments, initial=base, progress=progress
    )
    shapes = list(down.shapes[::-1]) + list(up.shapes[1:])
    events = [dict(e, sweep="tension") for e in down.events] + [
        dict(e, sweep="pressure") for e in up.events
    ]
    rows = [
        {
            "pressure": float(v),
            "area": sh.area,
            "chord": sh.chord,
            "height": sh.max_height,
            "inflections": pt.inflections(sh),
            "first_integral_residual": pt.first_integral_residual(sh),
            "branch": sh.branch,
            "stable": sh.stable,
            "converged": sh.success,
        }
        for v, sh in zip(p, shapes)
    ]
    return {
        "shapes": shapes,
        "pressures": p,
        "rows": rows,
        "events": events,
        "stiffness": kappa,
        "end_angle": end_angle,
        "base": base,
        "force": force,
        "segments": segments,
    }


def save(result: dict, out) -> list[Path]:
    out = pt.out_dir(out)
    return [
        pt.write_shapes_csv(
            out / f"{NAME}_shapes.csv",
            result["shapes"],
            {"pressure": [float(v) for v in result["pressures"]]},
        ),
        pt.write_table_csv(out / f"{NAME}_table.csv", result["rows"]),
    ]


def plot(result: dict, out) -> Path:
    out = pt.out_dir(out)
    fig, (ax, bx) = pt.subplots(1, 2, figsize=(8.4, 3.9), gridspec_kw={"width_ratios": [1, 1.2]})
    pmax = float(np.max(np.abs(result["pressures"])))
    cmap = colormaps["coolwarm"]
    for v, sh in zip(result["pressures"], result["shapes"]):
        ax.plot(
            sh.x,
            sh.y,
            color=cmap(0.5 + 0.5 * v / pmax),
            lw=2 if v == 0 else 1.4,
            label=f"p = {v:+.1f}",
        )
    ax.plot([0], [0], "k^", ms=8)
    for sh in result["shapes"]:
        ax.plot([sh.x[-1]], [sh.y[-1]], "ks", ms=5)
    ax.set_aspect("equal")
    ax.set_xlabel("x / L")
    ax.set_ylabel("y / L")
    ax.set_title("(b) pressure model: pinned at s = 0,\nclamped at s = L", fontsize=10)
    ax.legend(fontsize=7, loc="upper right", frameon=False, ncol=2)
    ax.set_ylim(-0.02, 0.62)
    rows = result["rows"]
    bx.plot([r["pressure"] for r in rows], [r["area"] for r in rows], "o-k")
    bx.set_xlabel("p  (p > 0 outward, p < 0 tension)")
    bx.set_ylabel("blade area A / L$^2$")
    bx.set_title(
        f"F = {result['force']:g}, $\\varphi(L)$ = {np.degrees(result['end_angle']):.1f}$^\\circ$",
        fontsize=9,
    )
    return pt.save_figure(fig, out, NAME)


def _run(args):
    """run() with the command-line arguments."""
    return run(segments=args.segments, progress=args.progress)


def _report(result):
    """The summary lines main() prints."""
    return [f"{len(result['shapes'])} shapes, {len(result['events'])} events"]


def main(argv=None) -> int:
    """Command line: run, write the CSVs and the figure, print a summary."""
    return pt.run_main(NAME, __doc__, SEGMENTS, argv, _run, save, plot, _report)


if __name__ == "__main__":
    raise SystemExit(main())
