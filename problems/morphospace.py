"""Stiffness morphospace of the shared Drosophila and mosquito wings: group means, PCA, PC margins.

Every *Drosophila* and mosquito image in ``../shared/wings`` (``$WINGOPT_WINGS``
overrides; the script skips cleanly, with a message, when the folder is absent; no
image is copied into the repository) goes through ``wingopt.batch.infer_many``
(default shape method, automatic hinge; the batch folder ``<out>/batch`` is resumed
on a rerun).  The successful wings' kappa(s) on the common 101-point grid make the
morphospace (:func:`wingopt.morphospace`): per group the geometric mean kappa with
the 10-90 % band, the PCA of log kappa over both groups, and for PC 1 and PC 2 the
kappa at -1, 0, +1 SD along the axis and the margin the forward solver
(``wingopt.solve``, F = 1, pinned-pinned, the stable wing) makes of it: what each
axis does to the wing's shape.

On what the outlines determine (row 3): the batch runs with ``band="envelope"``, and
:func:`wingopt.studies.morphospace.envelope_morphospace` runs the PCA on log K_l, kappa's
harmonic mean over the envelope's stretches of 0.1 L, on the stretches the envelope
identifies (narrower than a decade, off the cap and the floor) on at least 75 % of the
wings (on every wing only one stretch is; a wing not identified on a kept stretch enters
with its estimate there, and the resampling draws it over its own, wider bounds).
:func:`~wingopt.studies.morphospace.resample_pcs` redraws every wing's K_l uniformly in log
between its bounds on each stretch (500 draws), recomputes the PCA and counts the draws
whose PC k has |cos| > 0.9 with the original's: a PC **survives** when at least 90 % do.
A PC that does not survive is a direction the envelopes leave free, not a measured axis.

Files: ``morphospace.png`` (the figure), ``morphospace_scores.csv`` (PC scores per
wing), ``morphospace_axes.csv`` (mean log kappa and the first axes on s),
``morphospace_envelope.csv`` (per PC of the envelope morphospace: explained fraction, the
fraction of resamples that match it, whether it survives; the loadings on the kept stretches).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

import wingopt
from problems import _problem_tools as pt
from wingopt.batch import BatchParams, infer_many
from wingopt.studies.morphospace import SURVIVAL as SURVIVAL_SHOWN
from wingopt.studies.morphospace import envelope_morphospace, resample_pcs

NAME = "morphospace"
SEGMENTS = 200
GROUPS = ("drosophila", "mosquito")
COLOURS = {"drosophila": "tab:blue", "mosquito": "tab:red"}
RESAMPLES = 500
MIN_IDENTIFIED = 0.75  # a stretch is kept when identified on at least this fraction of the wings


wings_dir = pt.wings_dir


def group_of(file: str) -> str:
    n = Path(file).name.lower()
    return next((g for g in GROUPS if n.startswith(g)), "other")


def run(
    folder=None,
    out=None,
    workers: int | None = None,
    segments: int = SEGMENTS,
    steps=(-1.0, 0.0, 1.0),
) -> dict:
    """Batch inference on the Drosophila and mosquito images, then the morphospace."""
    folder = wings_dir() if folder is None else Path(folder)
    files = (
        sorted(
            str(p)
            for p in folder.glob("*")
            if p.suffix.lower() in (".jpg", ".jpeg", ".png", ".tif", ".tiff")
            and group_of(p.name) in GROUPS
        )
        if folder.is_dir()
        else []
    )
    if not files:
        return {"skipped": f"no Drosophila or mosquito images at {folder} (set WINGOPT_WINGS)"}
    out = Path("out") / NAME if out is None else Path(out)
    batch = infer_many(
        files,
        out=out / "batch_envelope",
        workers=workers,
        progress=False,
        params=BatchParams(band="envelope"),
    )
    ms = wingopt.morphospace(batch, groups=group_of)
    try:
        ems = envelope_morphospace(batch, groups=group_of, min_identified=MIN_IDENTIFIED)
        resampled, why = resample_pcs(ems, draws=RESAMPLES, seed=0), None
    except ValueError as exc:  # too few wings or identified stretches: said, not drawn
        ems = resampled = None
        why = f"no envelope morphospace: {exc}"
    wings = batch.wings
    series = {pc: ms.pc_series(pc, steps, segments=segments) for pc in (0, 1)}
    return {
        "skipped": None,
        "wings": wings,
        "ms": ms,
        "series": series,
        "folder": str(folder),
        "envelope_ms": ems,
        "resampled": resampled,
        "envelope_skipped": why,
    }


def save(result, out):
    if result["skipped"]:
        return []
    out = pt.out_dir(out)
    ms = result["ms"]
    k = min(4, ms.components.shape[0])
    p1 = out / f"{NAME}_scores.csv"
    with open(p1, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["file", "group"] + [f"pc{i + 1}" for i in range(k)])
        for f, g, sc in zip(ms.files, ms.groups, ms.scores):
            w.writerow([f, g] + [f"{v:.6g}" for v in sc[:k]])
    p2 = out / f"{NAME}_axes.csv"
    with open(p2, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["s", "log_kappa_mean"] + [f"pc{i + 1}" for i in range(k)])
        for j, s in enumerate(ms.s):
            w.writerow(
                [f"{s:.4f}", f"{ms.log_mean[j]:.6g}"]
                + [f"{ms.components[i, j]:.6g}" for i in range(k)]
            )
    ems, rs = result["envelope_ms"], result["resampled"]
    if ems is None:
        return [p1, p2]
    p3 = out / f"{NAME}_envelope.csv"
    with open(p3, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            [
                "pc",
                "explained",
                "explained_resampled_5",
                "explained_resampled_95",
                "match_fraction",
                "cosine_median",
                "survives",
            ]
            + [f"s={s:.2f}" for s in ems.s]
        )
        for i in range(ems.components.shape[0]):
            w.writerow(
                [
                    i + 1,
                    f"{ems.explained[i]:.4f}",
                    f"{rs.explained_lo[i]:.4f}",
                    f"{rs.explained_hi[i]:.4f}",
                    f"{rs.match[i]:.3f}",
                    f"{rs.cosine_median[i]:.3f}",
                    bool(rs.survives[i]),
                ]
                + [f"{v:.5f}" for v in ems.components[i]]
            )
    return [p1, p2, p3]


def plot(result, out):
    out = pt.out_dir(out)
    if result["skipped"]:
        fig = pt.figure(figsize=(9, 1.2))
        fig.text(0.02, 0.5, result["skipped"], fontsize=8, va="center", wrap=True)
        path = Path(out) / f"{NAME}.png"
        fig.savefig(path, dpi=100)
        return path
    ms, series = result["ms"], result["series"]
    fig, axes = pt.subplots(3, 3, figsize=(14, 12.3))
    ax = axes[0, 0]
    for g, d in ms.group_summary().items():
        c = COLOURS.get(g, "k")
        ax.fill_between(ms.s, d["lo"], d["hi"], color=c, alpha=0.18)
        ax.plot(
            ms.s, d["mean"], color=c, lw=2, label=f"{g} (n = {d['n']}): geometric mean, 10-90% band"
        )
    ax.set_yscale("log")
    ax.set_xlabel("s / L (anterior -> posterior hinge)")
    ax.set_ylabel("kappa / (F L^2)")
    ax.set_title("(a) kappa(s) by group", loc="left", fontsize=10)
    ax.legend(fontsize=7, loc="lower center")
    ax = axes[1, 0]
    for g in dict.fromkeys(ms.groups):
        idx = [i for i, q in enumerate(ms.groups) if q == g]
        ax.scatter(ms.scores[idx, 0], ms.scores[idx, 1], color=COLOURS.get(g, "k"), label=g, s=28)
    ax.axhline(0, color="0.7", lw=0.6)
    ax.axvline(0, color="0.7", lw=0.6)
    ax.set_xlabel(f"PC 1 ({100 * ms.explained[0]:.0f}% of log-kappa variance)")
    ax.set_ylabel(f"PC 2 ({100 * ms.explained[1]:.0f}%)")
    ax.set_title("(b) PCA of log kappa: the wings' scores", loc="left", fontsize=10)
    ax.legend(fontsize=8)
    cmap = {-1.0: "tab:purple", 0.0: "k", 1.0: "tab:green"}
    for row, pc in enumerate((0, 1)):
        ak, am = axes[row, 1], axes[row, 2]
        for t, kap, shape in series[pc]:
            c = cmap.get(t, None)
            lab = f"{t:+.0f} SD" if t else "mean"
            ak.plot(ms.s, kap, color=c, lw=1.6, label=lab)
            if shape.success or shape.status.name == "NO_STABLE_WING":
                am.plot(
                    shape.x,
                    shape.y,
                    color=c,
                    lw=1.6,
                    label=f"{lab}: chord {shape.chord:.2f} L"
                    + ("" if shape.stable else " (saddle)"),
                )
            else:
                am.plot([], [], color=c, label=f"{lab}: no wing ({shape.status.name})")
        ak.set_yscale("log")
        ak.set_xlabel("s / L")
        ak.set_ylabel("kappa / (F L^2)")
        ak.set_title(f"({'cd'[row]}) PC {pc + 1}: kappa at -1, 0, +1 SD", loc="left", fontsize=10)
        ak.legend(fontsize=7)
        am.plot([0], [0], "o", color="lime", ms=5)
        am.set_aspect("equal", adjustable="datalim")
        am.axhline(0, color="0.7", lw=0.6)
        am.set_xlabel("x / L (anterior hinge at 0, chord along +x)")
        am.set_ylabel("y / L")
        am.set_title(
            f"({'ef'[row]}) PC {pc + 1}: the margins of those kappa (wingopt.solve, F = 1)",
            loc="left",
            fontsize=9,
        )
        am.legend(
            fontsize=7, loc="upper right", handlelength=1.4, framealpha=0.85, borderaxespad=0.3
        )
    _plot_envelope_row(axes[2], result)
    n_fail = int((~result["wings"]["success"]).sum())
    fig.suptitle(
        f"Stiffness morphospace: {ms.n} rebuilt wings ({n_fail} failed the rebuild check and "
        f"are left out); PCA over both groups",
        fontsize=11,
        y=0.995,
    )
    return pt.save_figure(fig, out, NAME, rect=(0, 0, 1, 0.985))


def _plot_envelope_row(axes, result):
    """Row 3: the envelopes on the kept stretches, the envelope PCA's axes, and their survival."""
    ems, rs = result["envelope_ms"], result["resampled"]
    if ems is None:
        for ax in axes:
            ax.axis("off")
        axes[0].text(0, 0.5, result["envelope_skipped"], fontsize=8, wrap=True)
        return
    ax = axes[0]
    half = ems.length / 2
    for i in range(ems.n):
        c = COLOURS.get(ems.groups[i], "k")
        for j, s in enumerate(ems.s):
            ax.fill_between(
                [s - half * 0.8, s + half * 0.8],
                ems.lower[i, j],
                ems.upper[i, j],
                color=c,
                alpha=0.08,
                lw=0,
            )
        ax.plot(ems.s, ems.K[i], "o-", color=c, lw=0.5, ms=2, alpha=0.6)
    for s, keep in zip(ems.centres, ems.kept):
        if not keep:
            ax.axvspan(s - half, s + half, color="0.85", zorder=0)
    ax.set_yscale("log")
    ax.set_xlim(0, 1)
    ax.set_xlabel("s / L")
    ax.set_ylabel("K_l / (F L^2)")
    ax.set_title(
        f"(g) K_l and its envelope per wing, l = {ems.length:.2g} L\n(grey: identified on fewer than "
        f"{MIN_IDENTIFIED:.0%} of the wings, left out; {int(ems.kept.sum())} of {ems.kept.size} kept)",
        loc="left",
        fontsize=9,
    )
    ax = axes[1]
    for i in range(min(3, ems.components.shape[0])):
        ax.plot(
            ems.s,
            ems.components[i],
            "o-",
            lw=1.4,
            ms=3,
            label=f"PC {i + 1}: {100 * ems.explained[i]:.0f}% ({'survives' if rs.survives[i] else 'does not survive'})",
        )
    ax.axhline(0, color="0.7", lw=0.6)
    ax.set_xlim(0, 1)
    ax.set_xlabel("s / L")
    ax.set_ylabel("loading on log K_l")
    ax.set_title(
        f"(h) PCA of log K_l on the identified stretches ({ems.n} wings)", loc="left", fontsize=9
    )
    ax.legend(fontsize=7)
    ax = axes[2]
    k = min(6, rs.match.size)
    x = np.arange(1, k + 1)
    ax.bar(x, rs.match[:k], color=["tab:green" if v else "0.6" for v in rs.survives[:k]])
    ax.axhline(
        SURVIVAL_SHOWN,
        color="k",
        ls="--",
        lw=0.8,
        label=f"survives: >= {SURVIVAL_SHOWN:.0%} of draws",
    )
    ax.set_xticks(x)
    ax.set_xlabel("PC")
    ax.set_ylim(0, 1.05)
    ax.set_ylabel(f"fraction of draws with |cos| > {rs.cosine:g}")
    ax.set_title(
        f"(i) PCs under resampling inside the envelopes\n({rs.draws} draws, uniform in log between "
        "the bounds per stretch)",
        loc="left",
        fontsize=9,
    )
    ax.legend(fontsize=7, loc="upper right")


def _run(args):
    return run(out=args.out, segments=args.segments)


def _report(result):
    if result["skipped"]:
        return [f"  skipped: {result['skipped']}"]
    ms, wings = result["ms"], result["wings"]
    lines = [
        f"  {len(wings)} wings, {ms.n} in the morphospace; explained: "
        + ", ".join(f"PC{i + 1} {100 * v:.0f}%" for i, v in enumerate(ms.explained[:3]))
    ]
    ems, rs = result["envelope_ms"], result["resampled"]
    if ems is None:
        lines.append(f"  {result['envelope_skipped']}")
    else:
        lines.append(
            f"  envelope morphospace: {ems.n} wings on {int(ems.kept.sum())} of {ems.kept.size} stretches "
            f"(identified on >= {MIN_IDENTIFIED:.0%} of the wings); explained "
            + ", ".join(f"PC{i + 1} {100 * v:.0f}%" for i, v in enumerate(ems.explained[:3]))
            + "; matching resamples "
            + ", ".join(f"PC{i + 1} {v:.0%}" for i, v in enumerate(rs.match[:4]))
            + f"; surviving: {rs.surviving or 'none'}"
        )
    for f in wings.loc[~wings["success"], "file"]:
        lines.append(f"  left out (failed): {f}")
    return lines


def main(argv=None) -> int:
    """Command line: run, write the CSVs and the figure, print a summary."""
    return pt.run_main(NAME, __doc__, SEGMENTS, argv, _run, save, plot, _report)


if __name__ == "__main__":
    raise SystemExit(main())
