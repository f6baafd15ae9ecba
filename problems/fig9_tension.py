"""Fig. 9: the tension threshold T of the inferred kappa(s) on a real Drosophila image.

The paper's procedure (Sec. 3.2): infer kappa(s) with its difference scheme,
Eq. (8) with the pressure term of Eq. (5), from kappa(0) = 1 px^2 and
dkappa/ds(0) = 0, for total pressures p|r(L)| from 0 to -0.2 F, and find the
threshold T at which kappa first turns negative (the paper: T ~ 0.01).
Here kappa >= 0 is checked pointwise over the whole margin, ends included.

Image: ``drosophila_mlmorph_63014.jpg`` from ``../shared/wings``
(``$WINGOPT_WINGS`` overrides; skipped cleanly when absent), hinge from the
ml-morph TPS landmarks 6 and 12 (a line cut), the image-outline smoothing
floor ``IMAGE_MIN_WIDTH``.  Two curves from it:

- **outline**: the smoothed image outline itself, as the paper used it;
- **fit**: the project's shape-space fit of that outline (default method,
  within about 1 % of L of the outline), smoothed at 0.02 L: the nearest curve
  the pinned p = 0 model with kappa > 0 can produce.

Eq. (8) is affine in p, so kappa(s; P) = kappa_A(s) + P kappa_B(s) exactly, and
the first P at which a point with kappa >= 0 at P = 0 turns negative is
max over s of -kappa_A / kappa_B (where kappa_A >= 0, kappa_B > 0); the script
also checks it by running the scheme just before and after that P.

The first integral explains the sign.  kappa phi' = C - y + p G with
G = (|r - c|^2 - |c|^2) / 2, c = r(L)/2, so pressure changes kappa by p G / phi'.
The margin runs clockwise (phi' < 0).  Where G > 0 (outside the circle that has
the chord as diameter: most of a wing) tension raises kappa; where G < 0 (inside
that circle, next to a hinge the margin leaves at a small angle phi0 to the chord)
tension lowers it, and kappa = 0 is reached at P = d y / G, which tends to
-2 tan(phi0) at the hinge.  So T ~ 2 tan(phi0): T = 0.01 needs a margin that
leaves the hinge within 0.3 deg of the chord.

What we find (numbers in ``fig9_tension_table.csv``):

- On the **outline** the paper's scheme gives kappa < 0 on 56 % of the margin
  already at P = 0: the outline has concave stretches, and Eq. (8) passes
  singular points (phi' + (Delta s / 2) phi'' = 0) where kappa jumps and changes
  sign.  The first *new* negative kappa appears at T = -0.004 F, at s = 0.09 L,
  inside the G < 0 region of the anterior hinge, at a point whose kappa at P = 0
  is already nearly 0: a threshold of the paper's order (0.01) that measures a
  near-zero of the P = 0 profile, not a property of the wing.
- On the **fit** kappa >= 0 holds at P = 0 over the margin except, in some
  runs, the last ~1 % at the posterior hinge, where Eq. (8) drifts (the smoothed
  phi' is forced to 0 there).  The first integral (Eq. (8) follows it,
  panel e) puts the tension threshold inside the G < 0 region at the anterior
  hinge: T = d y / G = -4.7 to -4.9 (2 tan(phi0) = 4.6-4.8, phi0 = 66-67 deg),
  some 500 times the paper's 0.01; one run gave the Eq. (8) crossing there
  at -5.08.  When the posterior end drift is present, the first Eq. (8)
  crossing is instead at T ~ -0.015 at s ~ 0.99, where G > 0: an artefact of
  the scheme's end, not of tension (the first integral has no sign change there).
- The project's exact interval (``pressure_interval``) on the fit, strict
  tolerance: [-10.4, 1.02] on the default window [0.05, 0.95] and [-4.94, 1.02]
  over the whole margin (the window hides most of the G < 0 region); the depth
  rule ("auto") leaves tension unbounded.  On the outline the strict interval is
  empty (concave stretches) and the depth rule gives (-inf, 1.05].  Pixel y
  down and y up give the same intervals (the margin is normalised to run
  clockwise before p is applied); the other sign convention (p > 0 in Eq. (5)
  as typed in a counter-clockwise frame, where it is tension) mirrors them,
  P -> -P, so the same data then bound "tension" at -1.02 to -1.05 where our
  convention bounds outward pressure.  No reading of this image gives a
  threshold of 0.01 that is a property of the wing.
- **Over the envelope** (``band="envelope"``, l = 0.1 L;
  :func:`wingopt.inverse.pressure.tension_threshold_range`).  Rule: the members at the
  envelope's bounds are the estimate rescaled on each stretch so that its harmonic mean is
  the stretch's lower (or upper) bound; on the fit's Q and phi', kappa(s; P) = kappa(s; 0) +
  P Q / (d phi'), so each member's threshold is max over s of -kappa(s; 0) d phi' / Q, and
  every member between them has its threshold between theirs.  The threshold sits at the
  anterior hinge (s < 0.01 L), on a stretch the envelope does not identify (the estimate is at
  its cap there, the lower bound decades below): T ranges over [-1.08, -0.003] F, from
  tension-proof to the paper's order.  On the identified stretches tension turns no kappa
  negative.  So the data do not fix the threshold: it is a property of the hinge stretch,
  which the outline leaves undetermined.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
from matplotlib import colormaps

from problems import _problem_tools as pt
from wingopt.imaging.margin import load_margin
from wingopt.imaging.smoothing import IMAGE_MIN_WIDTH, smooth_margin
from wingopt.inverse import infer_stiffness, pressure_interval
from wingopt.inverse.estimators.paper import paper_scheme
from wingopt.inverse.pressure import tension_threshold_range
from wingopt.io.tps import LandmarkHinge

NAME = "fig9_tension"
SEGMENTS = 200
IMAGE = "drosophila_mlmorph_63014.jpg"
TPS = "drosophila_mlmorph_tps-example.tps"
TOTALS = tuple(np.round(np.linspace(0.0, -0.2, 9), 4))  # the paper's range, units of F
FIT_SMOOTHING = 0.02


wings_dir = pt.wings_dir


def G_of(geom) -> np.ndarray:
    """G = (|r - c|^2 - |c|^2) / 2 with c = r(L)/2 on the geometry's grid."""
    d = geom.x[-1]
    return 0.5 * ((geom.x - d / 2) ** 2 + geom.y**2 - (d / 2) ** 2)


def mirrored(geom):
    """The same margin traced on the other side of the chord (y, phi, phi', phi'' -> minus)."""
    return replace(geom, y=-geom.y, phi=-geom.phi, dphi=-geom.dphi, ddphi=-geom.ddphi)


def paper_parts(geom, kappa0):
    """Eq. (8) as kappa(P) = kA + P kB (P total pressure p d / F)."""
    d = geom.x[-1]
    kA, _ = paper_scheme(geom, 0.0, kappa0, 0.0)
    k1, _ = paper_scheme(geom, 1.0 / d, kappa0, 0.0)
    return kA, k1 - kA


def threshold(geom, kappa0, sign: float = -1.0) -> dict:
    """First total pressure (of the given sign) at which a point with kappa >= 0 at P = 0 turns
    negative under Eq. (8), with its s, G, y and the closed-form prediction."""
    kA, kB = paper_parts(geom, kappa0)
    with np.errstate(divide="ignore", invalid="ignore"):
        cross = -kA / kB
        ok = np.isfinite(kA) & (kA >= 0) & np.isfinite(cross) & (np.sign(cross) == sign)
    nan = float("nan")
    if not np.any(ok):
        return {
            "T": nan,
            "s": nan,
            "G": nan,
            "phi_deg": nan,
            "kappa_min_P0": float(np.nanmin(kA)),
            "negative_fraction_P0": float(np.mean(kA < 0)),
        }
    idx = np.nonzero(ok)[0]
    i = int(idx[np.argmin(np.abs(cross[idx]))])
    T = float(cross[i])
    d = geom.x[-1]
    # check by running the scheme just before and after T
    before = paper_scheme(geom, 0.999 * T / d, kappa0, 0.0)[0][i]
    after = paper_scheme(geom, 1.001 * T / d, kappa0, 0.0)[0][i]
    return {
        "T": T,
        "s": float(geom.s[i]),
        "G": float(G_of(geom)[i]),
        "y": float(geom.y[i]),
        "phi_deg": float(np.degrees(geom.phi[i])),
        "kappa_before": float(before),
        "kappa_after": float(after),
        "kappa_min_P0": float(np.nanmin(kA)),
        "negative_fraction_P0": float(np.mean(kA < 0)),
    }


def closed_form_threshold(geom) -> dict:
    """max over G < 0, phi' < 0, y > 0 of d y / G: where tension first makes -y + p G positive."""
    G = G_of(geom)
    d = geom.x[-1]
    sel = (G < 0) & (geom.dphi < 0) & (geom.y > 0)
    if not np.any(sel):
        return {"T": float("nan"), "s": float("nan")}
    v = np.where(sel, d * geom.y / np.where(G < 0, G, -1.0), -np.inf)
    i = int(np.argmax(v))
    return {"T": float(v[i]), "s": float(geom.s[i])}


def g_negative_region(geom) -> dict:
    """The stretches with G < 0 at each hinge (s extent) and the hinge angles to the chord."""
    G = G_of(geom)
    neg = G[1:-1] < 0
    s = geom.s[1:-1]
    near0 = s[neg & (s < 0.5)]
    near1 = s[neg & (s >= 0.5)]
    phi0 = float(geom.phi[1])
    phiL = float(geom.phi[-2])
    return {
        "s_end_anterior": float(near0.max()) if near0.size else 0.0,
        "s_start_posterior": float(near1.min()) if near1.size else 1.0,
        "phi0_deg": float(np.degrees(phi0)),
        "phiL_deg": float(np.degrees(phiL)),
        "two_tan_phi0": float(2 * np.tan(phi0)),
        "two_tan_phiL": float(-2 * np.tan(phiL)),
    }


def intervals(points_px, fit_geom, outline_geom) -> list[dict]:
    """pressure_interval on the outline (pixel y down and y up) and on the fit, both windows, in
    both sign conventions ("outward": p > 0 increases the blade area, wingopt's; "mirrored":
    p > 0 in Eq. (5) as typed in the counter-clockwise frame, P -> -P)."""
    out = []
    flip = points_px * np.array([1.0, -1.0])
    cases = [
        ("outline, pixel y down", points_px, dict(min_width=IMAGE_MIN_WIDTH)),
        ("outline, y up", flip, dict(min_width=IMAGE_MIN_WIDTH)),
        ("fit", fit_geom, {}),
    ]
    for label, pts, kw in cases:
        for window in ((0.05, 0.95), (0.0, 1.0)):
            for tol in ("strict", "auto"):
                lo, hi = pressure_interval(pts, window=window, violation_tolerance=tol, **kw)
                for conv, (a, b) in (("outward", (lo, hi)), ("mirrored", (-hi, -lo))):
                    out.append(
                        {
                            "curve": label,
                            "window": f"[{window[0]:g}, {window[1]:g}]",
                            "tolerance": tol,
                            "convention": conv,
                            "lo": float(a),
                            "hi": float(b),
                        }
                    )
    del outline_geom
    return out


def run(image: str | None = None, totals=TOTALS, folder=None) -> dict:
    """The paper's tension sweep and thresholds on one Drosophila image.

    Returns
    -------
    dict
        ``skipped`` (a reason or None), ``curves`` {"outline", "fit"}: geometry, kappa per
        total pressure (units of F, kappa in px^2), ``threshold``, ``closed_form``, ``G``
        region; ``orientation_check`` (Eq. (8) on the mirrored trace with -P against the
        original with P), ``intervals`` (rows), ``estimate`` (the shape fit).
    """
    folder = wings_dir() if folder is None else Path(folder)
    path = folder / (image or IMAGE)
    if not path.exists():
        return {"skipped": f"{path} not found (set WINGOPT_WINGS)", "curves": {}, "intervals": []}
    tps = folder / TPS
    hinge = LandmarkHinge(str(tps)) if tps.exists() else None
    pts, info = load_margin(path, hinge)
    est = infer_stiffness(pts, min_width=IMAGE_MIN_WIDTH, band="envelope")
    L = est.length
    kappa0 = 1.0 / L**2  # kappa(0) = 1 px^2
    outline = est.geometry
    fit = smooth_margin(est.info["fitted"], smoothing=FIT_SMOOTHING)
    totals = np.asarray(totals, float)
    curves = {}
    for key, geom in (("outline", outline), ("fit", fit)):
        d = geom.x[-1]
        ks = np.array([paper_scheme(geom, P / d, kappa0, 0.0)[0] for P in totals]) * L**2
        curves[key] = {
            "geometry": geom,
            "kappa_px2": ks,
            "threshold": threshold(geom, kappa0),
            "threshold_positive": threshold(geom, kappa0, +1.0),
            "closed_form": closed_form_threshold(geom),
            "G_region": g_negative_region(geom),
            "min_kappa_px2": ks.min(axis=1),
        }
    d = fit.x[-1]
    k_m = paper_scheme(mirrored(fit), 0.1 / d, kappa0, 0.0)[0]
    k_o = paper_scheme(fit, -0.1 / d, kappa0, 0.0)[0]
    check = float(np.nanmax(np.abs(k_m - k_o)) / np.nanmax(np.abs(k_o)))
    env = est.envelope
    envelope_range = None
    if env is not None:
        envelope_range = {
            "all": tension_threshold_range(fit, env, est.s, est.kappa),
            "identified": tension_threshold_range(fit, env, est.s, est.kappa, identified_only=True),
            "length": env.length,
            "identified_fraction": float(np.mean(env.identified)),
            "envelope_success": bool(env.success),
        }
    return {
        "skipped": None,
        "image": path.name,
        "hinge_rule": info.get("rule"),
        "length_px": L,
        "totals": totals,
        "curves": curves,
        "estimate": est,
        "orientation_check": check,
        "intervals": intervals(pts, fit, outline),
        "envelope": env,
        "envelope_range": envelope_range,
    }


def rows(result) -> list[dict]:
    out = []
    for key, c in result["curves"].items():
        t, tp, cf, g = c["threshold"], c["threshold_positive"], c["closed_form"], c["G_region"]
        out.append(
            {
                "curve": key,
                "image": result["image"],
                "chord": float(c["geometry"].x[-1]),
                "kappa_negative_fraction_P0": t["negative_fraction_P0"],
                "kappa_min_P0_px2": t["kappa_min_P0"] * result["length_px"] ** 2,
                "T_tension": t["T"],
                "s_at_T": t["s"],
                "G_at_T": t["G"],
                "T_closed_form": cf["T"],
                "s_closed_form": cf["s"],
                "T_pressure": tp["T"],
                "s_at_T_pressure": tp["s"],
                "phi0_deg": g["phi0_deg"],
                "two_tan_phi0": g["two_tan_phi0"],
                "G_negative_anterior_to_s": g["s_end_anterior"],
                "G_negative_posterior_from_s": g["s_start_posterior"],
                "T_paper": -0.01,
            }
        )
        er = result.get("envelope_range") if key == "fit" else None
        for part in ("all", "identified"):
            for k in ("T_lower", "T_upper", "T_estimate", "s_lower", "s_upper"):
                out[-1][f"envelope_{part}_{k}"] = "" if er is None else er[part][k]
        out[-1]["envelope_length"] = "" if er is None else er["length"]
    return out


def save(result, out):
    out = pt.out_dir(out)
    if result["skipped"]:
        return []
    paths = [
        pt.write_table_csv(out / f"{NAME}_table.csv", rows(result)),
        pt.write_table_csv(out / f"{NAME}_intervals.csv", result["intervals"]),
    ]
    kap = []
    for key, c in result["curves"].items():
        for P, k in zip(result["totals"], c["kappa_px2"]):
            for s, v in zip(c["geometry"].s, k):
                kap.append(
                    {"curve": key, "total_pressure": float(P), "s": float(s), "kappa_px2": float(v)}
                )
    paths.append(pt.write_table_csv(out / f"{NAME}_kappa.csv", kap))
    return paths


def plot(result, out):
    out = pt.out_dir(out)
    fig, axes = pt.subplots(2, 3, figsize=(13, 7.6))
    if result["skipped"]:
        for ax in axes.ravel():
            ax.axis("off")
        axes[0, 0].text(0, 0.5, result["skipped"], fontsize=9)
        return pt.save_figure(fig, out, NAME)
    cmap = colormaps["viridis"]
    totals = result["totals"]
    for j, key in enumerate(("outline", "fit")):
        c = result["curves"][key]
        g = c["geometry"]
        ax = axes[0, j]
        for i, (P, k) in enumerate(zip(totals, c["kappa_px2"])):
            ax.plot(
                g.s,
                k,
                color=cmap(i / max(len(totals) - 1, 1)),
                lw=0.9,
                label=f"p|r(L)| = {P:+.3f} F" if i in (0, len(totals) - 1) else None,
            )
        ax.axhline(0, color="k", lw=0.6)
        lin = 1e2 if key == "outline" else 1e3
        ax.set_yscale("symlog", linthresh=lin)
        pt.symlog_ticks(ax, lin)
        t = c["threshold"]
        ax.set_title(
            f"({'ab'[j]}) Eq. (8) on the {key}: kappa < 0 on {t['negative_fraction_P0']:.0%} "
            f"of s at P = 0\nfirst new kappa < 0 at T = {t['T']:.3g} (s = {t['s']:.3f})",
            fontsize=8,
        )
        ax.set_xlabel("s / L")
        ax.set_ylabel("kappa / F [px$^2$]")
        if key == "outline":  # the outline's kappa fills the axes: a band above it for the legend
            lo, hi = ax.get_ylim()
            ax.set_ylim(lo, hi * 1e3)
            pt.symlog_ticks(ax, lin)
            ax.legend(fontsize=7, frameon=False, loc="upper center", ncol=2)
        else:
            ax.legend(fontsize=7, framealpha=0.9, loc="lower left")
    # (c) the fit: min kappa over s against P, extended past T
    c = result["curves"]["fit"]
    g = c["geometry"]
    T = c["threshold"]["T"]
    kappa0 = 1.0 / result["length_px"] ** 2
    kA, kB = paper_parts(g, kappa0)
    Ps = np.linspace(0, 1.3 * T if np.isfinite(T) else -1.0, 200)
    mins = [np.nanmin(kA + P * kB) * result["length_px"] ** 2 for P in Ps]
    cx = axes[0, 2]
    cx.plot(Ps, mins, "k-")
    cx.axhline(0, color="0.5", lw=0.6)
    cx.axvline(T, color="C3", ls="--", label=f"T = {T:.3g} (Eq. 8)")
    cf = c["closed_form"]["T"]
    cx.axvline(cf, color="C0", ls=":", label=f"d y / G = {cf:.3g} (first integral)")
    cx.axvline(-0.01, color="C1", ls="-.", label="paper: T ~ -0.01")
    cx.axvspan(-0.2, 0, color="C1", alpha=0.1, label="paper's sweep 0 .. -0.2 F")
    er = result.get("envelope_range")
    if er is not None:
        for part, col, hatch in (("all", "C2", None), ("identified", "C4", "//")):
            a, b = er[part]["T_upper"], er[part]["T_lower"]
            if np.isfinite(a) and np.isfinite(b):
                cx.axvspan(
                    a,
                    b,
                    color=col,
                    alpha=0.15,
                    hatch=hatch,
                    label=f"T over the envelope ({part} stretches): [{a:.3g}, {b:.3g}]",
                )
    cx.set_yscale("symlog", linthresh=1.0)
    pt.symlog_ticks(cx, 1.0)
    cx.set_xlabel("total pressure p|r(L)| / F")
    cx.set_ylabel("min over s of kappa [px$^2$]")
    cx.set_title(
        "(c) fit: min kappa over s (ends included); shaded: T of\n"
        "the envelope's bounding members (estimate rescaled per stretch)",
        fontsize=8,
    )
    handles, labels = cx.get_legend_handles_labels()  # in (f): inside (c) it would cover the lines
    # (d) the fit with the G < 0 region and the circle on the chord
    dx = axes[1, 0]
    d = g.x[-1]
    G = G_of(g)
    dx.plot(g.x, g.y, "k-", lw=1)
    dx.plot(g.x[G < 0], g.y[G < 0], "o", color="C3", ms=2, label="G < 0 (inside the circle)")
    th = np.linspace(0, np.pi, 100)
    dx.plot(
        d / 2 + d / 2 * np.cos(th),
        d / 2 * np.sin(th),
        color="C0",
        lw=0.8,
        label="circle on the chord",
    )
    dx.plot([0, d], [0, 0], "k^", ms=6)
    i = int(np.argmin(np.abs(g.s - c["threshold"]["s"])))
    dx.plot(g.x[i], g.y[i], "*", color="C1", ms=10, label="first kappa < 0 at T")
    dx.set_aspect("equal")
    dx.set_xlim(-0.1, d + 0.1)
    dx.set_ylim(-0.02, 0.25)
    dx.set_xlabel("x / L")
    dx.set_ylabel("y / L")
    gr = c["G_region"]
    dx.set_title(
        f"(d) fit near the hinges: phi0 = {gr['phi0_deg']:.1f} deg, 2 tan(phi0) = "
        f"{gr['two_tan_phi0']:.2f}",
        fontsize=8,
    )
    dx.legend(fontsize=7, frameon=False, loc="upper right")
    # (e) pressure shift of kappa: kB against G / (d phi')
    ex = axes[1, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        pred = G / (d * g.dphi)
    ex.plot(g.s, kB, "k-", lw=1, label="Eq. (8): dkappa/dP")
    ex.plot(g.s, pred, "C3--", lw=1, label="first integral: G / (d phi')")
    ex.axhline(0, color="0.5", lw=0.6)
    ex.set_yscale("symlog", linthresh=1e-2)
    pt.symlog_ticks(ex, 1e-2)
    ex.set_xlabel("s / L")
    ex.set_ylabel("dkappa / dP")
    ex.set_title("(e) fit: kappa changes by P G / (d phi'); < 0 only where G < 0", fontsize=8)
    ex.legend(fontsize=7, frameon=False)
    # (f) the legend of (c) and the kappa >= 0 intervals as bars
    fx = axes[1, 2]
    fx.axis("off")
    fx.legend(
        handles,
        labels,
        fontsize=7,
        frameon=False,
        loc="upper left",
        bbox_to_anchor=(-0.02, 1.06),
        title="lines in (c)",
        title_fontsize=7,
        alignment="left",
    )
    ix = fx.inset_axes([0.34, 0.0, 0.62, 0.34])
    _interval_bars(ix, result["intervals"])
    if er is not None:
        fx.text(
            0.0,
            0.56,
            "\n".join(_envelope_lines(er)),
            fontsize=7,
            va="top",
            transform=fx.transAxes,
        )
    fig.suptitle(
        f"Fig. 9: tension threshold on {result['image']} ({result['hinge_rule']}); "
        "kappa(0) = 1 px$^2$, $\\kappa'(0)$ = 0",
        fontsize=9,
    )
    return pt.save_figure(fig, out, NAME)


def _run(args):
    """run() with the command-line arguments."""
    return run()


def _report(result):
    """The summary lines main() prints."""
    if result["skipped"]:
        return [f"  skipped: {result['skipped']}"]
    lines = []
    for key, c in result["curves"].items():
        t = c["threshold"]
        lines.append(
            f"  {key}: kappa < 0 on {t['negative_fraction_P0']:.0%} of s at P = 0; T = {t['T']:.4g} "
            f"at s = {t['s']:.4f} (closed form {c['closed_form']['T']:.4g}, 2 tan(phi0) = "
            f"{c['G_region']['two_tan_phi0']:.3g}; paper: T ~ -0.01)"
        )
    er = result.get("envelope_range")
    if er is not None:
        for part in ("all", "identified"):
            r = er[part]
            if _finite(r["T_upper"], r["T_lower"]):
                lines.append(
                    f"  fit, envelope ({part} stretches): T in [{r['T_upper']:.4g}, "
                    f"{r['T_lower']:.4g}] (at s = {r['s_upper']:.3f} and {r['s_lower']:.3f}; "
                    f"estimate {r['T_estimate']:.4g})"
                )
            else:
                lines.append(f"  fit, envelope ({part} stretches): {_no_threshold(part)}")
    return lines


def _finite(*values) -> bool:
    return all(np.isfinite(v) for v in values)


def _no_threshold(part: str) -> str:
    return f"no T: tension turns kappa < 0 on none of the {part} stretches"


def _envelope_lines(er) -> list[str]:
    """The envelope's tension thresholds, one line per set of stretches."""
    out = [f"T over the envelope (stretches of {er['length']:.2g} L):"]
    for part in ("all", "identified"):
        r = er[part]
        if _finite(r["T_upper"], r["T_lower"]):
            out.append(
                f"  {part}: T in [{r['T_upper']:.3g}, {r['T_lower']:.3g}] "
                f"(estimate {r['T_estimate']:.3g})"
            )
        else:
            out.append(f"  {part}: no T (tension turns kappa < 0 on none)")
    return out


#: The rows of the interval bars: (curve, label) at the window [0.05, 0.95]
_BAR_CURVES = (("outline, pixel y down", "outline"), ("fit", "fit"))
_BAR_CLIP = 2.0


def _interval_bars(ax, rows) -> None:
    """kappa >= 0 intervals of total pressure as bars (outline and fit, window [0.05, 0.95],
    strict and auto tolerance, wingopt's convention): an end past the axis (or unbounded) runs
    to its edge with an arrow, an empty interval says so; the full list is in the CSV."""
    picked = []
    for curve, label in _BAR_CURVES:
        for tol in ("strict", "auto"):
            for r in rows:
                if (
                    r["curve"] == curve
                    and r["window"] == "[0.05, 0.95]"
                    and r["tolerance"] == tol
                    and r["convention"] == "outward"
                ):
                    picked.append((f"{label}, {tol}", r["lo"], r["hi"]))
    for i, (_label, lo, hi) in enumerate(picked):
        y = len(picked) - 1 - i
        if not _finite(lo, hi) and (np.isnan(lo) or np.isnan(hi)):
            ax.text(0, y, "empty", ha="center", va="center", fontsize=7, color="0.4")
            continue
        a, b = max(lo, -_BAR_CLIP), min(hi, _BAR_CLIP)
        ax.plot([a, b], [y, y], "-", color="C0", lw=4, solid_capstyle="butt")
        for end, beyond, marker in ((a, lo < -_BAR_CLIP, "<"), (b, hi > _BAR_CLIP, ">")):
            if beyond:  # unbounded, or past the axis: an arrow, the number in the label
                ax.plot([end], [y], marker, color="C0", ms=6)
        text = f"[{lo:.3g}, {hi:.3g}]".replace("inf", "\u221e")
        ax.text(_BAR_CLIP, y + 0.3, text, ha="right", va="bottom", fontsize=6, color="0.3")
    ax.axvline(0, color="0.5", lw=0.6)
    ax.set_yticks(range(len(picked)), [p[0] for p in picked][::-1], fontsize=7)
    ax.set_ylim(-0.6, len(picked) - 0.2)
    ax.set_xlim(-_BAR_CLIP, _BAR_CLIP)
    ax.tick_params(axis="x", labelsize=7)
    ax.set_xlabel("total pressure / F", fontsize=7)
    ax.set_title("kappa >= 0 for total pressure P in", fontsize=7)


def main(argv=None) -> int:
    """Command line: run, write the CSVs and the figure, print a summary."""
    return pt.run_main(NAME, __doc__, SEGMENTS, argv, _run, save, plot, _report)


if __name__ == "__main__":
    raise SystemExit(main())
