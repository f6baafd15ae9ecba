"""Fig. 2(c): a non-uniform kappa(s), pinned-pinned, as a series in the force F.

kappa is :func:`wingopt.profiles.fig2c_nonuniform` (a stiff anterior peak and a
milder posterior one).  Its buckling load, from the linearised eigenproblem
kappa y'' = -F y, y(0) = y(L) = 0 (and by ``wingopt.solve`` just below and above:
straight at F = 0.505, a wing at F = 0.51), is F_cr = 0.5098; the series starts
at F = 0.57, about 1.12 F_cr.  The wing grows taller and leans as F rises; r(0) stays
at the origin, so the s = L end moves with the chord.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps

import wingopt
from problems import _problem_tools as pt

NAME = "fig2c_nonuniform"
SEGMENTS = 200
FORCES = (0.57, 0.6, 0.65, 0.72, 0.8, 0.9, 1.0)


def run(
    segments: int = SEGMENTS, forces=FORCES, progress: bool = False, check: bool = True
) -> dict:
    """Solve the F series; optionally check one member against independent shooting.

    Parameters
    ----------
    segments : int
        Segments per solve.
    forces : sequence of float
        Pinching forces (kappa is nondimensional, kappa/(F0 L^2) with F0 = 1).
    progress : bool
        tqdm bar.
    check : bool
        Compare the middle member with shooting (``reference_error``).

    Returns
    -------
    dict
        ``series``, ``stiffness``, ``rows`` and ``reference_error`` (max node
        distance to the shooting solution, NaN without ``check``).
    """
    kappa = wingopt.profiles.fig2c_nonuniform()
    scene = wingopt.Scene(stiffness=kappa, force=float(forces[0]))
    ser = wingopt.series(
        scene, "force", np.asarray(forces, float), segments=segments, progress=progress
    )
    rows = [
        {
            "force": float(f),
            "chord": sh.chord,
            "height": sh.max_height,
            "area": sh.area,
            "phi0_deg": float(np.degrees(sh.phi[0])),
            "tip_s": pt.tip(sh)["s"],
            "first_integral_residual": pt.first_integral_residual(sh),
            "branch": sh.branch,
            "stable": sh.stable,
            "self_intersecting": sh.self_intersecting,
        }
        for f, sh in zip(ser.values, ser.shapes)
    ]
    err = float("nan")
    if check:
        k = len(ser) // 2
        sh = ser.shapes[k]
        err = pt.max_distance(
            sh, pt.reference_pinned(kappa, float(ser.values[k]), phi0_hint=sh.phi[0])
        )
    return {
        "series": ser,
        "stiffness": kappa,
        "rows": rows,
        "reference_error": err,
        "segments": segments,
    }


def save(result: dict, out) -> list[Path]:
    out = pt.out_dir(out)
    ser = result["series"]
    return [
        pt.write_shapes_csv(
            out / f"{NAME}_shapes.csv", ser.shapes, {"force": [float(v) for v in ser.values]}
        ),
        pt.write_table_csv(out / f"{NAME}_table.csv", result["rows"]),
    ]


def plot(result: dict, out) -> Path:
    out = pt.out_dir(out)
    ser = result["series"]
    fig, (ax, kx) = pt.subplots(1, 2, figsize=(9, 3.8), gridspec_kw={"width_ratios": [1.5, 1]})
    cmap = colormaps["plasma"]
    for i, (sh, f) in enumerate(zip(ser.shapes, ser.values)):
        ax.plot(sh.x, sh.y, color=cmap(0.85 * i / max(1, len(ser) - 1)), lw=2, label=f"F = {f:.2f}")
    ax.plot([0], [0], "k^", ms=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x / L")
    ax.set_ylabel("y / L")
    ax.set_title("(c) non-uniform $\\kappa(s)$, pinned-pinned, series in F")
    ax.legend(fontsize=7, loc="upper right", frameon=False)
    s = np.linspace(0, 1, 400)
    kx.plot(s, result["stiffness"](s), "k-")
    kx.set_ylim(0, None)
    kx.set_xlabel("s / L")
    kx.set_ylabel("$\\kappa(s) / (F_0 L^2)$")
    kx.set_title("stiffness profile", fontsize=9)
    return pt.save_figure(fig, out, NAME)


def _run(args):
    """run() with the command-line arguments."""
    return run(segments=args.segments, progress=args.progress)


def _report(result):
    """The summary lines main() prints."""
    return [f"reference error {result['reference_error']:.2e}"]


def main(argv=None) -> int:
    """Command line: run, write the CSVs and the figure, print a summary."""
    return pt.run_main(NAME, __doc__, SEGMENTS, argv, _run, save, plot, _report)


if __name__ == "__main__":
    raise SystemExit(main())
