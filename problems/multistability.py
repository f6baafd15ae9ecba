"""Multistability map and a pressure bifurcation diagram (wingopt.diagram).

(a) The number of stable wing equilibria of the two-bump profile
:func:`wingopt.profiles.two_bump` against the force F and an overall stiffness
factor c: the distinct stable wings where the branches of the bifurcation diagram in F
of each c cross the cell's F, each solved there (a margin that crosses itself or lies
below the chord is no wing, so loops and mirror images do not count).  A cell with fewer
wings than both its neighbours in F is re-solved from their wings (the tracer's misses).
Only kappa/F enters the model, so the map depends on F/c alone: its bands are rays
through the origin, a check of that scaling.
(b) The bifurcation diagram in F of c = 3.
(c) The pressure model at F = +1 with uniform kappa = 0.09, p from 0 to -10: the p = 0
wing is destroyed by tension at a fold; the branches that survive carry the buckled
margins of the physics notes, and the margin below the chord (label ``below``), where
the tension acts as outward pressure.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.colors import BoundaryNorm, ListedColormap

import wingopt
from problems import _problem_tools as pt
from wingopt.plotting.diagram import draw_inset

NAME = "multistability"
SEGMENTS = 40
FACTORS = (1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0)
FORCE_RANGE = (0.4, 2.0)


def _distinct(shapes) -> list:
    """The shapes that differ (max node distance above 1e-6 L)."""
    kept = []
    for sh in shapes:
        if all(np.max(np.hypot(sh.x - k.x, sh.y - k.y)) > 1e-6 * sh.length for k in kept):
            kept.append(sh)
    return kept


def _stable_wings(d, value: float) -> list:
    """The distinct stable wings on the diagram's branches at F = ``value``, each solved there."""
    return _distinct(
        [sh for _, sh in d.solutions_at(value) if sh.branch == "wing" and sh.stable is True]
    )


def _fill_holes(scene_at, wings: list, segments: int) -> int:
    """Re-solve each cell that has fewer stable wings than both its neighbours in F, warm-started
    from their wings (a miss of the tracer, not physics); returns the number of cells changed."""
    changed = 0
    for j in range(1, len(wings) - 1):
        if len(wings[j]) >= min(len(wings[j - 1]), len(wings[j + 1])):
            continue
        found = list(wings[j])
        for start in wings[j - 1] + wings[j + 1]:
            sh = wingopt.solve(scene_at(j), segments, initial=start)
            if sh.success and sh.branch == "wing" and sh.stable is True:
                found.append(sh)
        found = _distinct(found)
        if len(found) > len(wings[j]):
            wings[j] = found
            changed += 1
    return changed


def run(segments: int = SEGMENTS, factors=FACTORS, forces=None, pressure: bool = True) -> dict:
    """Diagrams in F for each stiffness factor, the map on a force grid, and the pressure diagram."""
    forces = (
        np.linspace(FORCE_RANGE[0] + 0.01, FORCE_RANGE[1] - 0.01, 60)
        if forces is None
        else np.asarray(forces)
    )
    diagrams, counts = [], np.zeros((len(factors), len(forces)), dtype=int)
    refilled = 0
    for i, c in enumerate(factors):
        scene = wingopt.Scene(stiffness=wingopt.profiles.two_bump(c), force=1.0)
        d = wingopt.diagram(scene, "force", FORCE_RANGE, segments)
        diagrams.append(d)
        wings = [_stable_wings(d, f) for f in forces]
        refilled += _fill_holes(
            lambda j, scene=scene: scene.replace(force=float(forces[j])), wings, segments
        )
        counts[i] = [len(w) for w in wings]
    pdiag = None
    if pressure:
        sc = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.09), force=1.0)
        pdiag = wingopt.diagram(sc, "pressure", (0.0, -10.0), segments)
    return {
        "factors": np.asarray(factors, float),
        "forces": forces,
        "counts": counts,
        "diagrams": diagrams,
        "pressure": pdiag,
        "segments": segments,
        "refilled": refilled,
    }


def save(result: dict, out) -> list[Path]:
    out = pt.out_dir(out)
    rows = [
        {"stiffness_factor": float(c), "force": float(f), "stable_wings": int(n)}
        for c, row in zip(result["factors"], result["counts"])
        for f, n in zip(result["forces"], row)
    ]
    paths = [pt.write_table_csv(out / f"{NAME}_map.csv", rows)]
    if result["pressure"] is not None:
        paths.append(result["pressure"].to_csv(out / f"{NAME}_pressure_diagram.csv"))
    k = list(result["factors"]).index(3.0) if 3.0 in list(result["factors"]) else 0
    paths.append(
        result["diagrams"][k].to_csv(out / f"{NAME}_force_diagram_c{result['factors'][k]:g}.csv")
    )
    return paths


def _legend_below(ax, ncol: int) -> None:
    """The diagram's legend under its axes (inside it would cover the branches)."""
    handles, labels = ax.get_legend_handles_labels()
    ax.legend(
        handles,
        labels,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.13),
        ncol=ncol,
        fontsize=7,
        frameon=False,
        columnspacing=1.0,
        handlelength=2.2,
    )


def _insets(ax, items, parameter: str) -> None:
    """Small margins in a band above the data (the y range is raised to make room), each
    linked to its point; the band hides no branch and no marker."""
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + 0.62 * (hi - lo))
    n = max(len(items), 3)
    for j, (sh, v, y) in enumerate(items):
        box = [0.04 + j * 0.96 / n, 0.66, 0.78 / n, 0.25]
        draw_inset(ax, sh, v, y, box, f"{parameter} = {v:.3g}", fontsize=7)


def plot(result: dict, out) -> Path:
    out = pt.out_dir(out)
    fig, axes = pt.subplots(1, 3, figsize=(15, 5.6))
    f, c = result["forces"], result["factors"]
    top = max(1, int(result["counts"].max()))
    cmap = ListedColormap(colormaps["viridis"](np.linspace(0.1, 0.9, top + 1)))
    norm = BoundaryNorm(np.arange(-0.5, top + 1.5), cmap.N)
    im = axes[0].pcolormesh(f, c, result["counts"], shading="nearest", cmap=cmap, norm=norm)
    cb = fig.colorbar(im, ax=axes[0], label="stable wings", ticks=range(top + 1))
    cb.ax.tick_params(labelsize=8)
    axes[0].set_xlabel("F")
    axes[0].set_ylabel("stiffness factor c (two_bump)")
    axes[0].set_title("(a) number of stable wings", fontsize=10)
    k = list(c).index(3.0) if 3.0 in list(c) else 0
    d = result["diagrams"][k]
    d.plot(
        "phi0",
        ax=axes[1],
        exclude=("inverted", "straight"),
        title=f"(b) two_bump(c={c[k]:g}): diagram in F",
    )
    _insets(
        axes[1],
        [
            (
                d.points[i].shape,
                d.points[i].value,
                d.branches[d.points[i].branch].measure("phi0")[d.points[i].index],
            )
            for i in (0, 1)
            if i < len(d.points)
        ],
        "F",
    )
    _legend_below(axes[1], 4)
    if result["pressure"] is not None:
        pdg = result["pressure"]
        ins = [i for i, p in enumerate(pdg.points) if p.kind == "fold"][:2]
        pdg.plot(
            "area",
            ax=axes[2],
            # the inverted rod bends into a stable wing; the loops (most of them closed curves
            # with the ends met, chord 0, a family of the pinned ends under pressure) are no wings
            exclude=("straight", "looped"),
            title="(c) uniform $\\kappa$ = 0.09, F = 1: diagram in p",
        )
        _insets(
            axes[2],
            [(pdg.points[i].shape, pdg.points[i].value, pdg.points[i].shape.area) for i in ins],
            "p",
        )
        _legend_below(axes[2], 5)
    return pt.save_figure(fig, out, NAME)


def _run(args):
    return run(segments=args.segments)


def _report(result):
    lines = [
        f"max stable wings {int(result['counts'].max())}; {result.get('refilled', 0)} cells "
        "re-solved from their neighbours' wings"
    ]
    if result["pressure"] is not None:
        lines.append(result["pressure"].message)
    return lines


def main(argv=None) -> int:
    """Command line: run, write the CSVs and the figure, print a summary."""
    return pt.run_main(NAME, __doc__, SEGMENTS, argv, _run, save, plot, _report)


if __name__ == "__main__":
    raise SystemExit(main())
