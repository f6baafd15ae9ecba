"""Fig. 5: a case study of kappa(s) against the margin shape (pinned-pinned, p = 0, F = 1).

Panels: (a) symmetric two-peak kappa with a soft distal region -> a mirror-symmetric wing;
(b) the peaks shifted towards the anterior end (s = 0) -> the distal tip moves
anteriorly and a posterior bulge appears in the soft region behind the second
peak; (c) a longer, smoother posterior tail -> a smaller bulge.

Measures.  The distal tip is the node farthest from the chord midpoint.  With
pinned ends and p = 0 the first integral gives kappa phi' = -F y, so the margin
turns one way only and curvature |phi'| = F y / kappa is large wherever kappa is
small; the *posterior bulge* is the strongest interior local maximum of |phi'|
behind the distal tip and behind the second kappa peak, and its size is the
prominence of that maximum (peak |phi'| minus the smallest |phi'| between the
tip and the peak).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import wingopt
from problems import _problem_tools as pt

NAME = "fig5_case_study"
SEGMENTS = 300
CASES = {
    "a": ("symmetric", wingopt.profiles.fig5_symmetric),
    "b": ("shifted anteriorly", wingopt.profiles.fig5_shifted),
    "c": ("long posterior tail", wingopt.profiles.fig5_long_tail),
}
SECOND_PEAK_START = {"a": 0.65, "b": 0.52, "c": 0.52}


def run(segments: int = SEGMENTS, check: bool = True, progress: bool = False) -> dict:
    """Solve the three cases and measure tip, mirror error and posterior bulge.

    Returns
    -------
    dict
        ``cases``: {key: {"label", "stiffness", "shape", "tip", "bulge",
        "mirror_error", "soft_start", "reference_error"}}.
    """
    cases = {}
    for key, (label, factory) in CASES.items():
        kappa = factory()
        sh = wingopt.solve(wingopt.Scene(stiffness=kappa), segments=segments)
        soft = pt.soft_after(kappa, SECOND_PEAK_START[key] + 0.05)
        info = {
            "label": label,
            "stiffness": kappa,
            "shape": sh,
            "tip": pt.tip(sh),
            "bulge": pt.posterior_bulge(sh, soft),
            "mirror_error": pt.mirror_error(sh),
            "soft_start": soft,
            "reference_error": float("nan"),
        }
        if check:
            info["reference_error"] = pt.max_distance(
                sh, pt.reference_pinned(kappa, 1.0, sh.phi[0])
            )
        cases[key] = info
    return {"cases": cases, "segments": segments}


def rows(result: dict) -> list[dict]:
    out = []
    for key, c in result["cases"].items():
        sh = c["shape"]
        out.append(
            {
                "case": key,
                "label": c["label"],
                "chord": sh.chord,
                "height": sh.max_height,
                "tip_s": c["tip"]["s"],
                "tip_x": c["tip"]["x"],
                "mirror_error": c["mirror_error"],
                "soft_region_start": c["soft_start"],
                "bulge_s": c["bulge"]["s"],
                "bulge_curvature": c["bulge"]["curvature"],
                "bulge_prominence": c["bulge"]["prominence"],
                "reference_error": c["reference_error"],
                "stable": sh.stable,
                "self_intersecting": sh.self_intersecting,
            }
        )
    return out


def save(result: dict, out) -> list[Path]:
    out = pt.out_dir(out)
    keys = list(result["cases"])
    shapes = [result["cases"][k]["shape"] for k in keys]
    return [
        pt.write_shapes_csv(out / f"{NAME}_shapes.csv", shapes, {"case": keys}),
        pt.write_table_csv(out / f"{NAME}_table.csv", rows(result)),
    ]


def plot(result: dict, out) -> Path:
    out = pt.out_dir(out)
    cases = result["cases"]
    fig, axes = pt.subplots(2, 3, figsize=(10, 5.4), gridspec_kw={"height_ratios": [1.45, 1]})
    s = np.linspace(0, 1, 500)
    for j, (key, c) in enumerate(cases.items()):
        sh, ax, kx = c["shape"], axes[0, j], axes[1, j]
        ax.plot(sh.x, sh.y, "k-", lw=2)
        ax.plot([0, sh.chord], [0, 0], color="0.6", lw=0.8)
        ax.plot([0, sh.chord], [0, 0], "k^", ms=7)
        ax.plot(
            c["tip"]["x"],
            c["tip"]["y"],
            "o",
            color="C0",
            ms=6,
            label=f"tip, s = {c['tip']['s']:.2f}",
        )
        b = c["bulge"]
        if b["prominence"] > 0:
            ax.annotate(
                "",
                xy=(b["x"], b["y"]),
                xytext=(b["x"] + 0.12, b["y"] + 0.06),
                arrowprops=dict(arrowstyle="->", color="C3", lw=1.5),
            )
            ax.plot([], [], color="C3", label=f"bulge, s = {b['s']:.2f}")
        if key == "a":
            ax.plot(sh.chord - sh.x, sh.y, "--", color="C1", lw=1, label="mirror image")
        ax.set_aspect("equal")
        ax.set_xlim(-0.15, 0.6)
        ax.set_ylim(-0.03, 0.5)
        ax.set_title(f"({key}1) {c['label']}", fontsize=10)
        ax.set_xlabel("x / L", labelpad=1)
        if j == 0:
            ax.set_ylabel("y / L")
            kx.set_ylabel("$\\kappa(s)/(F L^2)$")
        ax.legend(fontsize=7, loc="upper right", frameon=False)
        kx.plot(s, c["stiffness"](s), "k-")
        kx.axvline(c["tip"]["s"], color="C0", lw=0.8)
        if b["prominence"] > 0:
            kx.axvline(b["s"], color="C3", lw=0.8)
        kx.set_ylim(0, 0.18)
        kx.set_xlabel("s / L")
        kx.set_title(f"({key}2) $\\kappa(s)/(F L^2)$", fontsize=9)
    return pt.save_figure(fig, out, NAME)


def _report(res) -> list:
    return [
        f"  ({r['case']}) tip s = {r['tip_s']:.3f}, mirror error {r['mirror_error']:.1e}, "
        + (
            f"bulge at s = {r['bulge_s']:.3f} prominence {r['bulge_prominence']:.3f}"
            if np.isfinite(r["bulge_s"]) and r["bulge_prominence"] > 0
            else "no bulge"
        )
        for r in rows(res)
    ]


def _run(args):
    """run() with the command-line arguments."""
    return run(segments=args.segments)


def main(argv=None) -> int:
    """Command line: run, write the CSVs and the figure, print a summary."""
    return pt.run_main(NAME, __doc__, SEGMENTS, argv, _run, save, plot, _report)


if __name__ == "__main__":
    raise SystemExit(main())
