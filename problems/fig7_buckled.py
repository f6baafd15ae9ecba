"""Fig. 7: buckled margins of the pressure model, pinned-pinned, with interior inflection points.

Displacement control (chord d fixed; F is the multiplier of x(L) = d), warm-
started sweeps in p from the p = 0 wing.

Sign convention.  wingopt minimises S = E_bend + F x(L) - p A with
A = 1/2 int u x r ds = 1/2 int (cos phi y - sin phi x) ds.  The paper's App. C
uses exactly this action, and its Eq. (5), (kappa phi')' = -F sin phi +
p u.(r - r(L)/2), is its Euler-Lagrange equation with the same sign; A > 0 for a
margin running clockwise above the chord (App. A takes phi(0) > 0, phi
decreasing).  So in the paper's stated convention, as in ours, p > 0 is outward
pressure on a clockwise margin.  Eq. (5) is invariant under the mirror
(y, phi, p) -> (-y, -phi, -p): on a counter-clockwise margin (A < 0) the same
p > 0 acts as tension.

(a) tension p < 0 on the clockwise margin: the margin buckles, with an
inflection near each hinge once the chord-parallel end force F turns tensile.
(b) p > 0 in Eq. (5) on the counter-clockwise margin (below the chord, A < 0):
buckled as well; physically this is blade tension.  This is how a "positive
pressure" buckled shape (the paper's Fig. 7 b1) arises from Eq. (5).
(c) p > 0 on the clockwise margin (true outward pressure): the margin only
inflates, F grows and no inflection appears.

Whether the paper's "positive pressure" buckled shape (its Fig. 7 b1) is this
mirror-side case (b) is a hypothesis: it is one way Eq. (5) yields such a
shape, and the paper does not state its orientation or control mode.

Load control in the paper's regime (``fig7_load_control.png``): F = +1 (the
paper's normalisation), uniform kappa = 0.09, p = -8.  Independent shooting
(``wingopt.references.shoot``) finds the margin above the chord (A > 0) with
two inflections next to the hinges (phi' changes sign at s ~ 0.02 and 0.98,
weakly: below 1e-3 of max |phi'|).  ``wingopt.equilibria`` lists the upright
equilibria (a symmetric one and an asymmetric pair, found by its two-constant discrete
shooting), and under load control every one of them is a saddle: ``wingopt.solve``
reports ``NO_STABLE_WING`` and returns the upright saddle with the fewest unstable
directions.  The stable equilibria there are the inverted rod and the margin traced below
the chord (A < 0, label ``below``), where p = -8 acts as outward pressure -- the mirror
side, which is never returned as the wing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps

import wingopt
from problems import _problem_tools as pt
from wingopt.references import shoot

NAME = "fig7_buckled"
SEGMENTS = 150
CHORD = 0.2
CASES = {
    "a": dict(
        label="tension, p < 0 (A > 0)",
        profile="two_bump",
        side=+1,
        pressures=(0.0, -0.75, -1.5, -2.5),
    ),
    "b": dict(
        label="p > 0 in Eq. (5), margin below (A < 0)",
        profile="two_bump_shifted",
        side=-1,
        pressures=(0.0, 0.75, 1.5, 2.5),
    ),
    "c": dict(
        label="outward pressure, p > 0 (A > 0)",
        profile="two_bump",
        side=+1,
        pressures=(0.0, 2.0, 4.0, 8.0),
    ),
}


def _profile(name):
    if name == "two_bump_shifted":
        return wingopt.profiles.two_bump(1.0, shift=0.7)
    return wingopt.profiles.named(name)


def run(segments: int = SEGMENTS, chord: float = CHORD, progress: bool = False) -> dict:
    """Run the three pressure sweeps.

    Returns
    -------
    dict
        ``cases``: {key: {"label", "stiffness", "pressures", "shapes",
        "inflections" (per shape), "forces", "areas"}}.
    """
    cases = {}
    for key, spec in CASES.items():
        kappa = _profile(spec["profile"])
        scene = wingopt.Scene(stiffness=kappa, chord=chord)
        base = wingopt.solve(scene, segments=segments)
        start = base if spec["side"] > 0 else -base.segment_angle
        ps = np.asarray(spec["pressures"], float)
        ser = wingopt.series(
            scene, "pressure", ps, segments=segments, initial=start, progress=progress
        )
        cases[key] = {
            "label": spec["label"],
            "stiffness": kappa,
            "pressures": ps,
            "shapes": ser.shapes,
            "events": ser.events,
            "inflections": [pt.inflections(s) for s in ser.shapes],
            "forces": [s.force for s in ser.shapes],
            "areas": [s.area for s in ser.shapes],
        }
    return {
        "cases": cases,
        "chord": chord,
        "segments": segments,
        "load_control": load_control(segments),
    }


LOAD_CONTROL = dict(kappa=0.09, force=1.0, pressures=(-8.0, -10.0))


def sign_changes(s, phi, rel_tol: float = 1e-6) -> list[float]:
    """Arc lengths where phi' changes sign (|phi'| below rel_tol * max ignored)."""
    c = np.diff(phi) / np.diff(s)
    sm = 0.5 * (s[1:] + s[:-1])
    keep = np.abs(c) > rel_tol * np.max(np.abs(c))
    c, sm = c[keep], sm[keep]
    idx = np.nonzero(np.diff(np.sign(c)))[0]
    return [float(0.5 * (sm[i] + sm[i + 1])) for i in idx]


def load_control(
    segments: int = SEGMENTS,
    kappa: float = LOAD_CONTROL["kappa"],
    pressures=LOAD_CONTROL["pressures"],
) -> list[dict]:
    """Load control at F = +1, uniform kappa, tension: shooting and ``wingopt.solve`` side by side."""

    out = []
    for p in pressures:
        scene = wingopt.Scene(
            stiffness=wingopt.Stiffness.constant(kappa), force=1.0, pressure=float(p)
        )
        ref = shoot(scene)
        sh = wingopt.solve(scene, segments=segments)
        match, gap = same_equilibrium(ref, wingopt.equilibria(scene, segments=segments))
        out.append(
            {
                "pressure": float(p),
                "kappa": kappa,
                "shoot": ref,
                "solve": sh,
                "match": match,
                "match_gap": gap,
                "shoot_inflections": sign_changes(np.asarray(ref.s), np.asarray(ref.phi)),
                "solve_inflections": sign_changes(sh.s, sh.phi),
                "shoot_area": float(ref.area),
                "solve_area": float(sh.area),
                "shoot_chord": float(ref.chord),
                "solve_chord": float(sh.chord),
            }
        )
    return out


def same_equilibrium(ref, members):
    """The member of ``members`` nearest the shooting solution ``ref`` (largest node distance at
    the same arc lengths) and that distance; (None, inf) when there is none."""
    best, gap = None, float("inf")
    s_ref = np.asarray(ref.s)
    for m in members:
        xr = np.interp(m.s, s_ref, np.asarray(ref.x))
        yr = np.interp(m.s, s_ref, np.asarray(ref.y))
        d = float(np.max(np.hypot(m.x - xr, m.y - yr)))
        if d < gap:
            best, gap = m, d
    return best, gap


def rows(result):
    out = []
    for key, c in result["cases"].items():
        for p, sh, n in zip(c["pressures"], c["shapes"], c["inflections"]):
            out.append(
                {
                    "case": key,
                    "pressure": float(p),
                    "inflections": n,
                    "force": sh.force,
                    "area": sh.area,
                    "y_min": float(np.min(sh.y)),
                    "y_max": float(np.max(sh.y)),
                    "first_integral_residual": pt.first_integral_residual(sh),
                    "stable": sh.stable,
                    "converged": sh.success,
                }
            )
    return out


def save(result, out):
    out = pt.out_dir(out)
    shapes, case, pres = [], [], []
    for key, c in result["cases"].items():
        shapes += list(c["shapes"])
        case += [key] * len(c["shapes"])
        pres += [float(p) for p in c["pressures"]]
    lc = [
        {
            "pressure": r["pressure"],
            "kappa": r["kappa"],
            "shoot_inflections": len(r["shoot_inflections"]),
            "shoot_inflection_s": " ".join(f"{v:.3f}" for v in r["shoot_inflections"]),
            "shoot_area": r["shoot_area"],
            "shoot_chord": r["shoot_chord"],
            "solve_inflections": len(r["solve_inflections"]),
            "solve_area": r["solve_area"],
            "solve_chord": r["solve_chord"],
            "solve_stable": r["solve"].stable,
        }
        for r in result.get("load_control", [])
    ]
    paths = [
        pt.write_shapes_csv(out / f"{NAME}_shapes.csv", shapes, {"case": case, "pressure": pres}),
        pt.write_table_csv(out / f"{NAME}_table.csv", rows(result)),
    ]
    if lc:
        paths.append(pt.write_table_csv(out / f"{NAME}_load_control.csv", lc))
    return paths


def plot_load_control(result, out):
    """``fig7_load_control.png``: F = +1, uniform kappa, tension; shooting, the same equilibrium in
    ``wingopt.equilibria``, and what ``wingopt.solve`` returns."""
    lc = result.get("load_control", [])
    n = max(len(lc), 1)
    fig, axes = pt.subplots(1, n, figsize=(3.9 * n, 3.6), squeeze=False)
    for ax, r in zip(axes[0], lc):
        ref, sh, m = r["shoot"], r["solve"], r.get("match")
        ax.plot(ref.x, ref.y, "k-", lw=2.4, label="shooting (wingopt.references.shoot)")
        for j, s0 in enumerate(r["shoot_inflections"]):
            i = int(np.argmin(np.abs(np.asarray(ref.s) - s0)))
            ax.plot(
                ref.x[i], ref.y[i], "o", color="C3", ms=6, label="inflection" if j == 0 else None
            )
        if m is not None:
            kind = (
                "stable" if m.stable else f"a saddle, {m.unstable_directions} unstable directions"
            )
            ax.plot(
                m.x, m.y, ":", color="C1", lw=2.2, label=f"wingopt.equilibria: the same ({kind})"
            )
        ax.plot(
            sh.x,
            sh.y,
            "C0--",
            lw=1.3,
            label=f"wingopt.solve: {sh.status.name}, the saddle it returns",
        )
        ax.plot([0, r["shoot_chord"]], [0, 0], "k^", ms=7)
        ax.axhline(0, color="0.8", lw=0.6)
        ax.set_aspect("equal")
        ax.set_xlabel("x / L")
        ax.set_ylabel("y / L")
        ax.set_title(
            f"p = {r['pressure']:g}: shooting A = {r['shoot_area']:+.3f}, "
            f"{len(r['shoot_inflections'])} inflections\n"
            f"(s = {', '.join(f'{v:.3f}' for v in r['shoot_inflections'])}); "
            f"solve A = {r['solve_area']:+.3f}",
            fontsize=8.5,
        )
        ax.set_ylim(-0.05, 0.42)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    # one legend for the row: the labels do not depend on the panel (the solve's status aside)
    fig.legend(handles, labels, loc="lower center", ncol=2, fontsize=7.5, frameon=False)
    kappa = lc[0]["kappa"] if lc else float("nan")
    fig.suptitle(
        f"Load control, F = +1, uniform $\\kappa$ = {kappa:g}: no stable upright wing", fontsize=9.5
    )
    fig.subplots_adjust(left=0.08, right=0.98, top=0.8, bottom=0.3, wspace=0.25)
    path = Path(out) / f"{NAME}_load_control.png"
    fig.savefig(path, dpi=110)
    return path


def plot(result, out):
    out = pt.out_dir(out)
    fig, axes = pt.subplots(2, 3, figsize=(10.5, 5.8), gridspec_kw={"height_ratios": [1.7, 1]})
    s = np.linspace(0, 1, 400)
    for j, (key, c) in enumerate(result["cases"].items()):
        ax, kx = axes[0, j], axes[1, j]
        n = len(c["shapes"])
        for i, (p, sh, k) in enumerate(zip(c["pressures"], c["shapes"], c["inflections"])):
            last = i == n - 1
            ax.plot(
                sh.x,
                sh.y,
                color="k" if last else colormaps["Greys"](0.3 + 0.4 * i / n),
                lw=2 if last else 1,
                label=f"p = {p:+.2g}, F = {sh.force:+.2f}, {k} infl.",
            )
        sh = c["shapes"][-1]
        cu = pt.curvature(sh)
        idx = np.nonzero(np.diff(np.sign(cu[np.abs(cu) > 1e-3 * np.abs(cu).max()])))[0]
        big = np.nonzero(np.abs(cu) > 1e-3 * np.abs(cu).max())[0]
        for i in big[idx]:
            ax.plot(sh.x[i + 1], sh.y[i + 1], "o", color="C3", ms=6)
        ax.plot([], [], "o", color="C3", label="inflection ($\\varphi'$ changes sign)")
        ax.plot([0, result["chord"]], [0, 0], "k^", ms=7)
        ax.axhline(0, color="0.8", lw=0.6)
        ax.set_aspect("equal")
        ax.set_ylim(-0.55, 0.55)
        ax.set_xlim(-0.25, 0.45)
        ax.set_title(f"({key}1) {c['label']}", fontsize=9)
        ax.set_xlabel("x / L", fontsize=8, labelpad=1)
        if j == 0:
            ax.set_ylabel("y / L")
            kx.set_ylabel("$\\kappa(s)/(F_0 L^2)$")
        ax.legend(fontsize=6, loc="lower left" if key != "b" else "upper left", frameon=False)
        kx.plot(s, c["stiffness"](s), "k-")
        kx.set_ylim(0, None)
        kx.set_xlabel("s / L")
        kx.set_title(f"({key}2) $\\kappa(s)/(F_0 L^2)$", fontsize=9)
    fig.suptitle(
        f"pinned-pinned, chord d = {result['chord']:g} L (displacement control); "
        "p > 0 increases A = $\\frac{1}{2}\\int (\\cos\\varphi\\, y - \\sin\\varphi\\, x)\\,ds$",
        fontsize=9,
    )
    path = pt.save_figure(fig, out, NAME)
    if result.get("load_control"):
        plot_load_control(result, out)
    return path


def _run(args):
    """run() with the command-line arguments."""
    return run(segments=args.segments, progress=args.progress)


def _report(result):
    """The summary lines main() prints."""
    lines = [
        f"  ({k}) inflections {list(c['inflections'])} at p = "
        f"{', '.join(f'{float(p):g}' for p in c['pressures'])}"
        for k, c in result["cases"].items()
    ]
    for r in result.get("load_control", []):
        lines.append(
            f"  load control F = 1, kappa = {r['kappa']}, p = {r['pressure']}: shooting "
            f"{len(r['shoot_inflections'])} inflections at s = {r['shoot_inflections']} (A = "
            f"{r['shoot_area']:.3f}); wingopt.solve A = {r['solve_area']:.3f}, "
            f"{len(r['solve_inflections'])} inflections ({r['solve'].status.name})"
            + (
                f"; the shooting equilibrium is in wingopt.equilibria (within "
                f"{r['match_gap']:.1e} L), "
                + (
                    "stable"
                    if r["match"].stable
                    else f"a saddle ({r['match'].unstable_directions} unstable directions)"
                )
                if r.get("match") is not None
                else ""
            )
        )
    return lines


def main(argv=None) -> int:
    """Command line: run, write the CSVs and the figure, print a summary."""
    return pt.run_main(NAME, __doc__, SEGMENTS, argv, _run, save, plot, _report)


if __name__ == "__main__":
    raise SystemExit(main())
