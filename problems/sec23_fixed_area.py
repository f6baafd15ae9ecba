"""Sec. 2.3: the fixed-area series.

One kappa profile (:func:`wingopt.profiles.fig5_symmetric`), a series in the
overall stiffness factor c (kappa -> c kappa at F = 1), and each solution
rescaled with :func:`wingopt.fixed_area` to the same blade area A0
(``keep="force"``: F stays 1, lengths scale by lam = sqrt(A0 / A), kappa by
lam^2).  The nondimensional combinations kappa/(F L^2) are kept, so each
rescaled margin is still an equilibrium; only L, kappa and x(L) change.
"""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps

import wingopt
from problems import _problem_tools as pt

NAME = "sec23_fixed_area"
SEGMENTS = 200
FACTORS = (0.94, 1.0, 1.1, 1.2, 1.32, 1.45)
AREA = 0.1


def run(
    segments: int = SEGMENTS, factors=FACTORS, area: float = AREA, progress: bool = False
) -> dict:
    """Solve the stiffness-factor series and rescale every member to blade area ``area``.

    Returns
    -------
    dict
        ``series`` (nondimensional), ``rescaled`` (list of Shape with area
        ``area``), ``rows`` (factor, nondimensional area, L, kappa scale, chord).
    """
    kappa = wingopt.profiles.fig5_symmetric()
    scene = wingopt.Scene(stiffness=kappa)
    ser = wingopt.series(
        scene, "stiffness_factor", np.asarray(factors, float), segments=segments, progress=progress
    )
    rescaled = wingopt.fixed_area(ser.shapes, area, keep="force")
    rows = []
    for c, sh, rs in zip(ser.values, ser.shapes, rescaled):
        rows.append(
            {
                "stiffness_factor": float(c),
                "area_nondim": sh.area,
                "chord_nondim": sh.chord,
                "length": rs.length,
                "force": rs.force,
                "kappa_max": float(np.max(rs.kappa)),
                "chord": rs.chord,
                "height": rs.max_height,
                "area": rs.area,
                "branch": sh.branch,
                "stable": sh.stable,
            }
        )
    return {
        "series": ser,
        "rescaled": rescaled,
        "rows": rows,
        "stiffness": kappa,
        "area": area,
        "segments": segments,
    }


def save(result, out):
    out = pt.out_dir(out)
    vals = [float(v) for v in result["series"].values]
    return [
        pt.write_shapes_csv(
            out / f"{NAME}_shapes.csv", result["rescaled"], {"stiffness_factor": vals}
        ),
        pt.write_table_csv(out / f"{NAME}_table.csv", result["rows"]),
    ]


def plot(result, out):
    out = pt.out_dir(out)
    fig, (ax, bx, cx) = pt.subplots(
        1, 3, figsize=(11, 3.5), gridspec_kw={"width_ratios": [1, 1, 0.85]}
    )
    cmap = colormaps["viridis"]
    ser = result["series"]
    n = len(ser)
    for i, (c, sh, rs) in enumerate(zip(ser.values, ser.shapes, result["rescaled"])):
        col = cmap(i / max(1, n - 1))
        ax.plot(sh.x, sh.y, color=col, lw=1.5, label=f"c = {c:.2f}")
        bx.plot(rs.x, rs.y, color=col, lw=1.5, label=f"L = {rs.length:.2f}")
        for a, m in ((ax, sh), (bx, rs)):  # the posterior hinge of each margin, at its chord
            a.plot([m.x[-1]], [m.y[-1]], "^", color=col, mec="k", mew=0.5, ms=6)
    ax.set_title("nondimensional (L = 1, F = 1, c $\\kappa$)", fontsize=9)
    bx.set_title(f"rescaled to blade area A = {result['area']:g}", fontsize=9)
    for a in (ax, bx):
        a.set_aspect("equal")
        a.plot([0], [0], "k^", ms=7)  # the anterior hinge, common to all
        a.legend(fontsize=6.5, frameon=False, loc="upper right")
    ax.set_xlabel("x / L")
    ax.set_ylabel("y / L")
    bx.set_xlabel(f"x (length units: area A = {result['area']:g})")
    bx.set_ylabel("y")
    top = 1.08 * max(
        max(float(np.max(sh.y)) for sh in ser.shapes),
        max(float(np.max(rs.y)) for rs in result["rescaled"]),
    )
    for a in (ax, bx):  # one scale for both panels: the rescaled margins compare with the originals
        a.set_xlim(-0.1, 0.95)
        a.set_ylim(-0.03, top)
    rows = result["rows"]
    cx.plot(
        [r["stiffness_factor"] for r in rows],
        [r["length"] for r in rows],
        "o-",
        label="margin length L",
    )
    cx.plot(
        [r["stiffness_factor"] for r in rows], [r["chord"] for r in rows], "s-", label="chord x(L)"
    )
    cx.plot(
        [r["stiffness_factor"] for r in rows],
        [r["area_nondim"] for r in rows],
        "^-",
        label="A before rescaling (L = 1)",
    )
    cx.set_xlabel("stiffness factor c")
    cx.set_ylabel("L, x(L) (length); A (length$^2$)")
    cx.legend(fontsize=7, frameon=False)
    cx.set_title("fixed area: L, x(L) and $\\kappa$ = c $\\lambda^2\\kappa_0$ change", fontsize=9)
    return pt.save_figure(fig, out, NAME)


def _run(args):
    """run() with the command-line arguments."""
    return run(segments=args.segments, progress=args.progress)


def main(argv=None) -> int:
    """Command line: run, write the CSVs and the figure, print a summary."""
    return pt.run_main(NAME, __doc__, SEGMENTS, argv, _run, save, plot)


if __name__ == "__main__":
    raise SystemExit(main())
