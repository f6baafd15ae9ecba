"""Fig. 6: five species-like margins from hand-constructed kappa(s) (pinned-pinned, p = 0, F = 1).

Each kappa follows the paper's recipe: similar (but not equal) anterior and
posterior peaks and a soft distal region, tuned by hand (profiles in
:data:`wingopt.profiles.SPECIES`).  Beside each shape: a note of the features
it shows, measured on the solution (aspect ratio height/chord, tip position,
mirror asymmetry).
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

import wingopt
from problems import _problem_tools as pt

NAME = "fig6_species"
SEGMENTS = 300
NOTES = {
    "drosophila_veinless": (
        "(a) D. melanogaster, veinless",
        "asymmetric but similar peaks, soft concave distal dip, soft posterior end: "
        "an oval leaning anteriorly over the hinge, broad rounded distal margin, "
        "straight posterior margin",
    ),
    "zygaenidae": (
        "(b) Zygaenidae",
        "long stiff costal domain, narrow soft apex: elongate wing, nearly straight anterior "
        "margin, rounded apex",
    ),
    "tortricidae": (
        "(c) Tortricidae",
        "two soft spots around a stiffer distal stretch: broad wing with a flattened, "
        "truncated distal margin (the slight concavity of the real wing needs pressure)",
    ),
    "crambidae": (
        "(d) Crambidae",
        "long stiff costa ending in a sharp soft notch: a straight oblique anterior margin "
        "rising to the apex, a full posterior-distal lobe",
    ),
    "eustheniidae": (
        "(e) Eustheniidae",
        "very stiff, unequal anterior/posterior domains and a narrow soft tip: an elongated, "
        "nearly symmetric outline",
    ),
}


def run(segments: int = SEGMENTS, check: bool = False, progress: bool = False) -> dict:
    """Solve every species profile and measure its outline.

    Returns
    -------
    dict
        ``species``: {key: {"label", "note", "stiffness", "shape", "aspect",
        "tip", "mirror_error", "reference_error"}}.
    """
    out = {}
    for key, factory in wingopt.profiles.SPECIES.items():
        kappa = factory()
        sh = wingopt.solve(wingopt.Scene(stiffness=kappa), segments=segments)
        label, note = NOTES[key]
        info = {
            "label": label,
            "note": note,
            "stiffness": kappa,
            "shape": sh,
            "aspect": sh.max_height / max(abs(sh.chord), 1e-12),
            "width": float(np.max(sh.x) - np.min(sh.x)),
            "tip": pt.tip(sh),
            "mirror_error": pt.mirror_error(sh),
            "reference_error": float("nan"),
        }
        if check:
            info["reference_error"] = pt.max_distance(
                sh, pt.reference_pinned(kappa, 1.0, sh.phi[0])
            )
        out[key] = info
    return {"species": out, "segments": segments}


def rows(result: dict) -> list[dict]:
    return [
        {
            "species": k,
            "chord": c["shape"].chord,
            "height": c["shape"].max_height,
            "width": c["width"],
            "height_over_width": c["shape"].max_height / c["width"],
            "tip_s": c["tip"]["s"],
            "mirror_error": c["mirror_error"],
            "stable": c["shape"].stable,
            "self_intersecting": c["shape"].self_intersecting,
            "reference_error": c["reference_error"],
            "note": c["note"],
        }
        for k, c in result["species"].items()
    ]


def save(result: dict, out) -> list[Path]:
    out = pt.out_dir(out)
    keys = list(result["species"])
    return [
        pt.write_shapes_csv(
            out / f"{NAME}_shapes.csv",
            [result["species"][k]["shape"] for k in keys],
            {"species": keys},
        ),
        pt.write_table_csv(out / f"{NAME}_table.csv", rows(result)),
    ]


def plot(result: dict, out) -> Path:
    out = pt.out_dir(out)
    sp = result["species"]
    fig, axes = pt.subplots(
        3,
        len(sp),
        figsize=(2.6 * len(sp), 5.3),
        squeeze=False,
        gridspec_kw={"height_ratios": [2.1, 0.55, 1]},
    )
    s = np.linspace(0, 1, 500)
    for j, c in enumerate(sp.values()):
        sh, ax, nx, kx = c["shape"], axes[0, j], axes[1, j], axes[2, j]
        ax.plot(sh.x, sh.y, "k-", lw=2)
        ax.plot([0, sh.chord], [0, 0], "k^", ms=6)
        ax.set_aspect("equal")
        ax.set_xlim(-0.14, 0.36)
        ax.set_ylim(-0.02, 0.5)
        ax.set_title(c["label"], fontsize=9)
        ax.set_xlabel("x / L", fontsize=8, labelpad=1)
        ax.tick_params(labelsize=7)
        if j:
            ax.set_yticklabels([])
        else:
            ax.set_ylabel("y / L", fontsize=8)
        nx.axis("off")  # the note in a row of its own: no empty band, no overlap
        nx.text(
            0.0,
            1.0,
            "\n".join(textwrap.wrap(c["note"], 36)),
            transform=nx.transAxes,
            fontsize=7,
            va="top",
        )
        kx.plot(s, c["stiffness"](s), "k-")
        kx.set_ylim(0, None)
        kx.set_xlabel("s / L", fontsize=8)
        kx.tick_params(labelsize=7)
        if j == 0:
            kx.set_ylabel("$\\kappa(s)/(F L^2)$", fontsize=8)
    return pt.save_figure(fig, out, NAME, h_pad=0.6)


def _run(args):
    """run() with the command-line arguments."""
    return run(segments=args.segments)


def main(argv=None) -> int:
    """Command line: run, write the CSVs and the figure, print a summary."""
    return pt.run_main(NAME, __doc__, SEGMENTS, argv, _run, save, plot)


if __name__ == "__main__":
    raise SystemExit(main())
