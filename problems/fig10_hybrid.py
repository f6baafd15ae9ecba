"""Fig. 10 of the paper: the hybrid model (vertex-model blade + bending-stiff margin).

Three runs on the same initial tissue (Lloyd-relaxed Voronoi cells filling the
uniform pinned elastica with end angle 90 deg, rescaled to ``cells`` cells of
area A0):

(a) uniform kappa, equal to the mean of the symmetric profile;
(b) the symmetric profile :func:`wingopt.profiles.fig5_symmetric`;
(c) the asymmetric profile :func:`wingopt.profiles.fig5_shifted`.

Each is relaxed to mechanical equilibrium (IPOPT with exact Hessians,
alternating with T1s).  Margin stiffness: ``kappa_i = profile(s_i) *
margin_force * L_ref * (n_margin - 1)`` (see :mod:`wingopt.vertex.energy`),
s_i by margin-vertex numbering as in the paper.

Shapes are compared after normalising to unit margin length, with the s = 0
hinge at the origin (chord on y = 0, no rotation), point by point at equal normalised
arc length u.  Facts checked:

- (b) differs from (a) distally: ``distal_change`` = max distance between (a)
  and (b) over u in [0.35, 0.65];
- (c) has a posterior bulge: ``bulge_index`` = peak margin curvature (turning
  per unit normalised length, smoothed over 5 vertices) over u in
  [0.76, 0.97] (the soft region behind the second stiff peak) divided by the
  mean curvature over u in [0.56, 0.74] (that stiff peak).  A value above 1
  is a bulge: the margin bends more behind the stiff peak than on it.

The pure-margin shape for the same kappa is overlaid and its distance
reported, with the same normalisation.  Because the tissue sets its own force
scale, the pure margin is solved under displacement control at the hybrid's
chord (``wingopt.solve(Scene(stiffness=k, chord=d), segments=400)``), and its
force comes out of the solve.

Run: ``python -m problems.fig10_hybrid --out out/fig10 [--cells 2107]``.
"""

from __future__ import annotations

import argparse
import csv
import logging
import os
import sys
import time

import numpy as np
from matplotlib.collections import LineCollection, PolyCollection

from problems import _problem_tools as pt
from problems._problem_tools import say
from wingopt import Scene, profiles, solve
from wingopt.model.stiffness import Stiffness
from wingopt.vertex import (
    VertexParameters,
    build_tissue,
    elastica_outline,
    margin_stiffness,
    relax_ipopt,
)

log = logging.getLogger("fig10_hybrid")

DISTAL = (0.35, 0.65)
BULGE = (0.76, 0.97)
PEAK2 = (0.56, 0.74)


def cases() -> list[tuple[str, str, Stiffness]]:
    """The three stiffness profiles of Fig. 10: ``(key, label, Stiffness)``."""
    sym = profiles.fig5_symmetric()
    kbar = float(np.mean(sym(np.linspace(0.0, 1.0, 2001))))
    return [
        ("a", "uniform", Stiffness.constant(kbar)),
        ("b", "symmetric (Fig. 5a2)", sym),
        ("c", "shifted (Fig. 5b2)", profiles.fig5_shifted()),
    ]


def normalise(points: np.ndarray, n: int = 201) -> np.ndarray:
    """Resample a margin to unit length at ``n`` equal arc-length steps, shape (n, 2).

    ``points`` (m, 2) run from the s = 0 hinge to the s = 1 hinge; the result
    has the s = 0 hinge at the origin; the chord stays on y = 0 (a pure-margin
    solution with crossed ends keeps x(1) < 0).
    """
    p = np.asarray(points, dtype=float)
    p = p - p[0]  # both hinges lie on y = 0 in both models: translate only, never rotate
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    u = np.concatenate([[0.0], np.cumsum(seg)]) / seg.sum()
    p = p / seg.sum()
    uu = np.linspace(0.0, 1.0, n)
    return np.stack([np.interp(uu, u, p[:, 0]), np.interp(uu, u, p[:, 1])], axis=1)


def shape_distance(a: np.ndarray, b: np.ndarray, window=(0.0, 1.0)) -> tuple[float, float]:
    """(max, rms) pointwise distance between two normalised shapes of equal size within ``window`` of u."""
    u = np.linspace(0.0, 1.0, a.shape[0])
    sel = (u >= window[0]) & (u <= window[1])
    d = np.linalg.norm(a[sel] - b[sel], axis=1)
    return float(d.max()), float(np.sqrt(np.mean(d**2)))


def curvature(points: np.ndarray, smooth: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """Unsigned turning per unit normalised length at interior margin vertices.

    Returns ``(u, k)``, each of shape (m - 2,), from margin points (m, 2).
    """
    p = np.asarray(points, dtype=float)
    d = np.diff(p, axis=0)
    l = np.linalg.norm(d, axis=1)
    L = l.sum()
    phi = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    theta = -np.diff(phi)  # clockwise margin: turning is negative in phi
    ds = 0.5 * (l[:-1] + l[1:]) / L
    u = np.cumsum(l)[:-1] / L
    k = theta / ds
    if smooth > 1:
        w = np.ones(smooth) / smooth
        k = np.convolve(np.pad(k, smooth // 2, mode="edge"), w, mode="valid")
    return u, k


def bulge_index(points: np.ndarray) -> float:
    """Peak curvature over u in BULGE divided by the mean over u in PEAK2 (see module docstring)."""
    u, k = curvature(points)
    a = k[(u >= BULGE[0]) & (u <= BULGE[1])]
    b = k[(u >= PEAK2[0]) & (u <= PEAK2[1])]
    return float(a.max() / max(b.mean(), 1e-12))


def pure_margin(stiffness: Stiffness, chord: float):
    """The pure-margin solution for ``stiffness`` at the hybrid's chord, or ``(None, reason)``.

    The vertex model sets its own force scale, so the pure-margin margin is solved
    under displacement control at the same chord (in units of the margin length);
    the force then comes out of the solve.
    """
    try:
        sol = solve(Scene(stiffness=stiffness, chord=chord), segments=400)
    except Exception as exc:  # the other solver's failure must not kill the figure
        return None, f"pure-margin solve failed: {exc}"
    msg = str(getattr(sol, "message", ""))
    return sol, ("converged" if sol.success else "not converged") + (f": {msg}" if msg else "")


def run(
    cells: int = 2107,
    *,
    margin_force: float = 1.0,
    seed: int = 0,
    tol: float = 1e-6,
    t1_length: float = 0.05,
    lloyd_iterations: int = 40,
    params: VertexParameters | None = None,
    compare_pure: bool = True,
    progress: bool = True,
) -> dict:
    """Relax the three Fig. 10 cases and measure their shapes.

    Parameters
    ----------
    cells : int
        Number of cells (2107 in the paper).
    margin_force : float
        Reference force (units K A0^(3/2)) converting the nondimensional
        profile into per-vertex stiffness; see :mod:`wingopt.vertex.energy`.
    seed : int
        Seed of the initial Voronoi tissue (shared by the three runs).
    tol : float
        Force tolerance of the relaxation.
    t1_length : float
        T1 threshold in sqrt(A0).
    lloyd_iterations : int
    params : VertexParameters, optional
        Default Farhadifar case I.
    compare_pure : bool
        Also solve the pure-margin model for each kappa.
    progress : bool

    Returns
    -------
    dict
        ``"cases"``: list of dicts (key, label, stiffness, tissue, kappa,
        margin (m, 2), shape (201, 2), status, converged, max_force, n_t1,
        wall_time, pure_shape or None, pure_status, pure_distance (max, rms));
        ``"initial"``: the initial tissue; ``"distal_change"`` (max, rms);
        ``"bulge_index"``: dict key -> float; parameters.
    """
    params = VertexParameters() if params is None else params
    t0 = time.perf_counter()
    tissue0 = build_tissue(
        elastica_outline(90.0), cells=cells, seed=seed, lloyd_iterations=lloyd_iterations
    )
    build_time = time.perf_counter() - t0
    m0 = tissue0.positions[tissue0.margin]
    L_ref = float(np.sum(np.linalg.norm(np.diff(m0, axis=0), axis=1)))
    scale = margin_force * L_ref * (tissue0.margin.size - 1)
    out = []
    for key, label, stiff in cases():
        kappa = margin_stiffness(tissue0, stiff, scale=scale)
        res = relax_ipopt(tissue0, params, kappa, tol=tol, t1_length=t1_length, progress=progress)
        margin = res.tissue.positions[res.tissue.margin]
        rec = dict(
            key=key,
            label=label,
            stiffness=stiff,
            tissue=res.tissue,
            kappa=kappa,
            margin=margin,
            shape=normalise(margin),
            status=res.stop.value,
            success=res.success,
            max_force=res.max_force,
            n_t1=res.n_t1,
            wall_time=res.wall_time,
            energy=res.energy,
            message=res.message,
            pure_shape=None,
            pure_status="not computed",
            pure_distance=(np.nan, np.nan),
        )
        if compare_pure:
            chord = float(rec["shape"][-1, 0] - rec["shape"][0, 0])
            sol, why = pure_margin(stiff, chord)
            rec["pure_status"] = why
            if sol is not None:
                ps = normalise(np.stack([np.asarray(sol.x), np.asarray(sol.y)], axis=1))
                rec["pure_shape"] = ps
                rec["pure_distance"] = shape_distance(rec["shape"], ps)
        log.info(
            "case %s: %s, max|F| = %.2e, %d T1s, %.1f s",
            key,
            res.stop.value,
            res.max_force,
            res.n_t1,
            res.wall_time,
        )
        out.append(rec)
    by = {r["key"]: r for r in out}
    return {
        "cases": out,
        "initial": tissue0,
        "cells": cells,
        "margin_force": margin_force,
        "stiffness_scale": scale,
        "params": params,
        "build_time": build_time,
        "distal_change": shape_distance(by["a"]["shape"], by["b"]["shape"], DISTAL),
        "bulge_index": {r["key"]: bulge_index(r["margin"]) for r in out},
    }


def plot(result: dict, path: str) -> str:
    """Draw the three tissues and the normalised margins (with pure-margin overlays) to ``path`` (PNG)."""
    cs = result["cases"]
    fig = pt.figure(figsize=(15, 7.4), layout="constrained")
    gs = fig.add_gridspec(2, 3, height_ratios=[0.62, 1.0])
    colors = {"a": "tab:blue", "b": "tab:orange", "c": "tab:green"}
    kmax = max(float(np.max(r["kappa"])) for r in cs)
    for j, r in enumerate(cs):
        ax = fig.add_subplot(gs[0, j])
        t = r["tissue"]
        polys = [t.positions[l] for l in t.face_loops()]
        ax.add_collection(PolyCollection(polys, facecolor="0.93", edgecolor="0.45", linewidth=0.25))
        m = r["margin"]
        seg = np.stack([m[:-1], m[1:]], axis=1)
        lc = LineCollection(seg, cmap="viridis", linewidth=3)
        lc.set_array(0.5 * (r["kappa"][:-1] + r["kappa"][1:]))
        lc.set_clim(0, kmax)
        ax.add_collection(lc)
        ax.autoscale()
        ax.set_aspect("equal")
        ax.set_title(
            # no wall time and no last digits of the residual in the picture: they change from
            # run to run and machine to machine (the CSV and the console have both)
            f"({r['key']}) {r['label']}\n{r['status']}, max|F| < {_order(r['max_force'])}, "
            f"{r['n_t1']} T1s",
            fontsize=9,
        )
        ax.set_xlabel(r"x / $\sqrt{A_0}$", fontsize=8)
        if j == 0:
            ax.set_ylabel(r"y / $\sqrt{A_0}$", fontsize=8)
        ax.tick_params(labelsize=7)
    fig.colorbar(lc, ax=fig.axes[:3], shrink=0.8, label=r"margin $\kappa_i$ / $K A_0^2$", pad=0.01)
    bottom = gs[1, :].subgridspec(1, 3, width_ratios=[1.5, 0.62, 1.0])
    ax = fig.add_subplot(bottom[0])
    for r in cs:
        s = r["shape"]
        ax.plot(
            s[:, 0],
            s[:, 1],
            color=colors[r["key"]],
            lw=2,
            label=f"({r['key']}) hybrid, {r['label']}",
        )
        if r["pure_shape"] is not None:
            p = r["pure_shape"]
            ax.plot(
                p[:, 0],
                p[:, 1],
                color=colors[r["key"]],
                lw=1,
                ls="--",
                label=f"({r['key']}) pure margin, same chord: max dist {r['pure_distance'][0]:.2f}",
            )
    s0 = normalise(result["initial"].positions[result["initial"].margin])
    ax.plot(s0[:, 0], s0[:, 1], "k:", lw=1, label="initial outline")
    ax.set_aspect("equal")
    ax.axhline(0, color="0.6", lw=0.5)
    ax.set_xlabel("x / margin length", fontsize=8)
    ax.set_ylabel("y / margin length", fontsize=8)
    ax.set_title(
        "margins normalised to unit length (s = 0 hinge at origin, chord on y = 0); "
        f"distal change (a)-(b) = {result['distal_change'][0]:.3f}",
        fontsize=9,
    )
    # in its own cell beside the axes (inside it would cover the margins)
    lax = fig.add_subplot(bottom[1])
    lax.axis("off")
    lax.legend(
        *ax.get_legend_handles_labels(),
        fontsize=7.5,
        loc="center left",
        frameon=False,
        borderaxespad=0,
    )
    ax = fig.add_subplot(bottom[2])
    for r in cs:
        u, k = curvature(r["margin"])
        ax.plot(
            u,
            k,
            color=colors[r["key"]],
            label=f"({r['key']}) bulge index {result['bulge_index'][r['key']]:.2f}",
        )
    ax.axvspan(*BULGE, color="tab:green", alpha=0.1)
    ax.axvspan(*PEAK2, color="0.5", alpha=0.1)
    ax.set_xlabel("normalised arc length u (anterior s = 0 to posterior s = 1)", fontsize=8)
    ax.set_ylabel("curvature (turning per unit length)", fontsize=8)
    ax.legend(fontsize=7)
    ax.set_title("margin curvature; grey: second stiff peak, green: bulge window", fontsize=9)
    fig.suptitle(
        f"Fig. 10 hybrid model: {result['cells']} cells, Farhadifar case I, "
        f"margin_force = {result['margin_force']:g}",
        fontsize=11,
    )
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def write_csv(result: dict, folder: str) -> list[str]:
    """Write ``fig10_margins.csv`` and ``fig10_summary.csv`` under ``folder``; return the paths."""
    os.makedirs(folder, exist_ok=True)
    p1 = os.path.join(folder, "fig10_margins.csv")
    with open(p1, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["case", "vertex", "s_numbering", "x", "y", "kappa"])
        for r in result["cases"]:
            m, k = r["margin"], r["kappa"]
            s = np.linspace(0, 1, m.shape[0])
            for i in range(m.shape[0]):
                w.writerow(
                    [r["key"], i, f"{s[i]:.6f}", f"{m[i, 0]:.8g}", f"{m[i, 1]:.8g}", f"{k[i]:.8g}"]
                )
    p2 = os.path.join(folder, "fig10_summary.csv")
    with open(p2, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            [
                "case",
                "label",
                "status",
                "max_force",
                "n_t1",
                "wall_time_s",
                "energy",
                "bulge_index",
                "distal_change_vs_a_max",
                "pure_distance_max",
                "pure_distance_rms",
                "pure_status",
            ]
        )
        for r in result["cases"]:
            dc = result["distal_change"][0] if r["key"] == "b" else ""
            w.writerow(
                [
                    r["key"],
                    r["label"],
                    r["status"],
                    f"{r['max_force']:.3e}",
                    r["n_t1"],
                    f"{r['wall_time']:.2f}",
                    f"{r['energy']:.10g}",
                    f"{result['bulge_index'][r['key']]:.4f}",
                    dc,
                    f"{r['pure_distance'][0]:.4f}",
                    f"{r['pure_distance'][1]:.4f}",
                    r["pure_status"],
                ]
            )
    return [p1, p2]


def _order(value: float) -> str:
    """The power of ten just above ``value`` (``9.8e-11`` -> ``'1e-10'``)."""
    if not np.isfinite(value) or value <= 0:
        return f"{value:.1e}"
    return f"1e{int(np.floor(np.log10(value))) + 1}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join("out", "fig10"), help="output folder")
    ap.add_argument("--cells", type=int, default=2107)
    ap.add_argument("--margin-force", type=float, default=1.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-pure", action="store_true", help="skip the pure-margin overlay")
    ap.add_argument("--quiet", action="store_true", help="no progress bars (none off a terminal)")
    a = ap.parse_args(argv)
    # warnings only: `wingopt reproduce` runs every script in one process, and a root logger
    # at INFO here would print the next scripts' progress logs too
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    res = run(
        a.cells,
        margin_force=a.margin_force,
        seed=a.seed,
        compare_pure=not a.no_pure,
        progress=not a.quiet and sys.stderr.isatty(),  # bars on a terminal, not in a log file
    )
    png = plot(res, os.path.join(a.out, "fig10_hybrid.png"))
    paths = write_csv(res, a.out)
    say(
        f"{'case':5} {'status':10} {'max|F|':>9} {'T1':>4} {'time/s':>7} {'bulge':>6} {'pure dist':>9}"
    )
    for r in res["cases"]:
        say(
            f"{r['key']:5} {r['status']:10} {r['max_force']:9.2e} {r['n_t1']:4d} {r['wall_time']:7.1f} "
            f"{res['bulge_index'][r['key']]:6.2f} {r['pure_distance'][0]:9.3f}  {r['pure_status'][:60]}"
        )
    say(
        f"distal change (a) vs (b): max {res['distal_change'][0]:.4f}, rms {res['distal_change'][1]:.4f}"
        " (unit margin length)"
    )
    say(" ".join(["wrote", str(png), *map(str, paths)]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
