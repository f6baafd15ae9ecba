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

Files: ``morphospace.png`` (the figure), ``morphospace_scores.csv`` (PC scores per
wing), ``morphospace_axes.csv`` (mean log kappa and the first axes on s).
"""
from __future__ import annotations

import csv
from pathlib import Path

from problems import _problem_tools as pt

NAME = "morphospace"
SEGMENTS = 200
GROUPS = ("drosophila", "mosquito")
COLOURS = {"drosophila": "tab:blue", "mosquito": "tab:red"}


wings_dir = pt.wings_dir


def group_of(file: str) -> str:
    n = Path(file).name.lower()
    return next((g for g in GROUPS if n.startswith(g)), "other")


def run(folder=None, out=None, workers: int | None = None, segments: int = SEGMENTS,
        steps=(-1.0, 0.0, 1.0)) -> dict:
    """Batch inference on the Drosophila and mosquito images, then the morphospace."""
    folder = wings_dir() if folder is None else Path(folder)
    files = sorted(str(p) for p in folder.glob("*")
                   if p.suffix.lower() in (".jpg", ".jpeg", ".png", ".tif", ".tiff")
                   and group_of(p.name) in GROUPS) if folder.is_dir() else []
    if not files:
        return {"skipped": f"no Drosophila or mosquito images at {folder} (set WINGOPT_WINGS)"}
    import wingopt
    from wingopt.batch import infer_many
    out = Path("out") / NAME if out is None else Path(out)
    batch = infer_many(files, out=out / "batch", workers=workers, progress=False)
    ms = wingopt.morphospace(batch, groups=group_of)
    wings = batch.wings
    series = {pc: ms.pc_series(pc, steps, segments=segments) for pc in (0, 1)}
    return {"skipped": None, "wings": wings, "ms": ms, "series": series, "folder": str(folder)}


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
            w.writerow([f"{s:.4f}", f"{ms.log_mean[j]:.6g}"] + [f"{ms.components[i, j]:.6g}" for i in range(k)])
    return [p1, p2]


def plot(result, out):
    plt = pt.matplotlib_agg()
    out = pt.out_dir(out)
    if result["skipped"]:
        fig = plt.figure(figsize=(9, 1.2))
        fig.text(0.02, 0.5, result["skipped"], fontsize=8, va="center", wrap=True)
        path = Path(out) / f"{NAME}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        return path
    ms, series = result["ms"], result["series"]
    fig, axes = plt.subplots(2, 3, figsize=(14, 8.2))
    ax = axes[0, 0]
    for g, d in ms.group_summary().items():
        c = COLOURS.get(g, "k")
        ax.fill_between(ms.s, d["lo"], d["hi"], color=c, alpha=0.18)
        ax.plot(ms.s, d["mean"], color=c, lw=2, label=f"{g} (n = {d['n']}): geometric mean, 10-90% band")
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
                am.plot(shape.x, shape.y, color=c, lw=1.6,
                        label=f"{lab}: chord {shape.chord:.2f} L" + ("" if shape.stable else " (saddle)"))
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
        am.set_title(f"({'ef'[row]}) PC {pc + 1}: the margin of that kappa (wingopt.solve, F = 1)",
                     loc="left", fontsize=10)
        am.legend(fontsize=6.5, loc="lower left", handlelength=1.4, framealpha=0.85, borderaxespad=0.3)
    n_fail = int((~result["wings"]["success"]).sum())
    fig.suptitle(f"Stiffness morphospace: {ms.n} rebuilt wings ({n_fail} failed the rebuild check and "
                 f"are left out); PCA over both groups", fontsize=11)
    return pt.save_figure(fig, out, NAME, rect=(0, 0, 1, 0.96))


def _run(args):
    return run(out=args.out, segments=args.segments)


def _report(result):
    if result["skipped"]:
        return [f"  skipped: {result['skipped']}"]
    ms, wings = result["ms"], result["wings"]
    lines = [f"  {len(wings)} wings, {ms.n} in the morphospace; explained: "
             + ", ".join(f"PC{i + 1} {100 * v:.0f}%" for i, v in enumerate(ms.explained[:3]))]
    for f in wings.loc[~wings["success"], "file"]:
        lines.append(f"  left out (failed): {f}")
    return lines


def main(argv=None) -> int:
    """Command line: run, write the CSVs and the figure, print a summary."""
    return pt.run_main(NAME, __doc__, SEGMENTS, argv, _run, save, plot, _report)


if __name__ == "__main__":
    raise SystemExit(main())
