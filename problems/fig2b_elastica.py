"""Fig. 2(b): the uniform elastica, pinned-pinned, as a series in the force F.

kappa = 1/pi^2 (so F_cr = pi^2 kappa = 1 and F is F/F_cr).  Every solution is
overlaid with the elliptic closed form: x(L) = 2E(m)/K(m) - 1,
y_max = sqrt(m)/K(m), F/F_cr = (2K(m)/pi)^2, m = sin^2(phi0/2).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps

import wingopt
from problems import _problem_tools as pt

NAME = "fig2b_elastica"
SEGMENTS = 200
FORCE_RATIOS = (1.02, 1.1, 1.25, 1.45, 1.7, 1.95, 2.15)


def run(segments: int = SEGMENTS, force_ratios=FORCE_RATIOS, progress: bool = False) -> dict:
    """Solve the series and evaluate the closed form at every F.

    Parameters
    ----------
    segments : int
        Segments per solve.
    force_ratios : sequence of float
        F / F_cr, each > 1 (the ends meet at 2.1834).
    progress : bool
        tqdm bar over the series.

    Returns
    -------
    dict
        ``series`` (wingopt.Series), ``exact`` (list of closed-form dicts) and
        ``rows`` (table of F, chord and height, numerical against exact).
    """
    kappa = wingopt.Stiffness.constant(1.0 / np.pi**2)
    scene = wingopt.Scene(stiffness=kappa, force=float(force_ratios[0]))
    ser = wingopt.series(
        scene, "force", np.asarray(force_ratios, float), segments=segments, progress=progress
    )
    exact = [pt.elliptic(f) for f in force_ratios]
    rows = []
    for f, sh, ex in zip(force_ratios, ser.shapes, exact):
        rows.append(
            {
                "force_ratio": float(f),
                "chord": sh.chord,
                "chord_exact": ex["chord"],
                "y_max": sh.max_height,
                "y_max_exact": ex["y_max"],
                "phi0_deg": float(np.degrees(sh.phi[0])),
                "phi0_exact_deg": float(np.degrees(ex["phi0"])),
                "shape_error": float(np.max(np.hypot(*_difference(sh, ex)))),
                "branch": sh.branch,
                "stable": sh.stable,
            }
        )
    return {"series": ser, "exact": exact, "rows": rows, "segments": segments}


def _difference(sh, ex):
    """Node-wise difference between a shape and the closed-form curve."""
    xr = np.interp(sh.s, ex["s"], ex["x"])
    yr = np.interp(sh.s, ex["s"], ex["y"])
    return sh.x - xr, sh.y - yr


def save(result: dict, out) -> list[Path]:
    out = pt.out_dir(out)
    ser = result["series"]
    return [
        pt.write_shapes_csv(
            out / f"{NAME}_shapes.csv", ser.shapes, {"force_ratio": [float(v) for v in ser.values]}
        ),
        pt.write_table_csv(out / f"{NAME}_table.csv", result["rows"]),
    ]


def plot(result: dict, out) -> Path:
    out = pt.out_dir(out)
    ser = result["series"]
    fig, (ax, bx) = pt.subplots(1, 2, figsize=(9, 3.8), gridspec_kw={"width_ratios": [1.5, 1]})
    cmap = colormaps["viridis"]
    for i, (sh, ex, f) in enumerate(zip(ser.shapes, result["exact"], ser.values)):
        col = cmap(i / max(1, len(ser) - 1))
        ax.plot(sh.x, sh.y, color=col, lw=2, label=f"F/F$_{{cr}}$ = {f:.2f}")
        ax.plot(ex["x"], ex["y"], "k--", lw=0.8)
    ax.plot([], [], "k--", lw=0.8, label="elliptic closed form")
    ax.plot([0], [0], "k^", ms=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x / L")
    ax.set_ylabel("y / L")
    ax.set_title("(b) uniform elastica, pinned-pinned")
    ax.set_ylim(-0.02, 0.62)
    ax.legend(fontsize=7, loc="upper center", ncol=3, frameon=False)
    fr = np.linspace(1.0005, 2.25, 300)
    curves = [pt.elliptic(f, n=3) for f in fr]
    bx.plot(fr, [c["chord"] for c in curves], "k-", lw=1, label="x(L) exact")
    bx.plot(fr, [c["y_max"] for c in curves], "k--", lw=1, label="y$_{max}$ exact")
    rows = result["rows"]
    bx.plot(
        [r["force_ratio"] for r in rows],
        [r["chord"] for r in rows],
        "o",
        color="C0",
        label="x(L) solver",
    )
    bx.plot(
        [r["force_ratio"] for r in rows],
        [r["y_max"] for r in rows],
        "s",
        color="C1",
        label="y$_{max}$ solver",
    )
    bx.axhline(0, color="0.7", lw=0.5)
    bx.set_xlabel("F / F$_{cr}$")
    bx.set_title(f"closed form vs solver (N = {result['segments']})", fontsize=9)
    bx.legend(fontsize=7, frameon=False)
    return pt.save_figure(fig, out, NAME)


def _run(args):
    """run() with the command-line arguments."""
    return run(segments=args.segments, progress=args.progress)


def _report(result):
    """The summary lines main() prints."""
    return [f"max shape error vs closed form {max(x['shape_error'] for x in result['rows']):.2e}"]


def main(argv=None) -> int:
    """Command line: run, write the CSVs and the figure, print a summary."""
    return pt.run_main(NAME, __doc__, SEGMENTS, argv, _run, save, plot, _report)


if __name__ == "__main__":
    raise SystemExit(main())
