"""Veins: do kappa(s) features sit at the vein junctions, and do veins as force generators explain them?

The paper (Discussion) says that "the complex profile of inferred kappa(s) was often associated
with the position of veins" and that "some characteristic points in the profiles correspond to
such positions", and conjectures that veins as additional force generators would relax the
tension bound from kappa >= 0.  This script tests both on the 14 shared *Drosophila* photographs
with the ml-morph landmarks (1-4: the ends of veins L5, L4, L3, L2 on the margin).

1. **Junction test** (:mod:`wingopt.studies.alignment`).  Each wing: hinge cut from landmarks 6
   and 12, kappa(s) by the default shape fit, the junctions projected onto the smoothed margin.
   Statistic: the distance from each junction to the nearest extremum of log kappa (prominence
   >= 0.1) on the identified stretch (``est.identified`` of the envelope band: where the outline
   determines kappa at the envelope's 0.1 L resolution);
   second statistic: mean |d log kappa / ds| within 0.03 of the junction.  Null: a rigid shift of
   each wing's junctions inside its identified stretch.  Per landmark and pooled p-values;
   calibration on the real profiles with the junctions placed at random and on synthetic wings
   without veins.  A *tip control* runs the same test with one pseudo-junction at the wing tip
   (the margin point farthest from the chord midpoint), because L3 ends close to the tip, where
   the margin's curvature and hence kappa = moment / curvature change fastest; the tip control
   runs on the synthetic wings too (no veins there: a tip signal there is not a vein effect).
2. **Kappa with veins** (:mod:`wingopt.inverse.veins`), every vein anchored at landmark 12:
   (a) the shape-space fit refitted with the four tensions (0 <= t <= F) against the same NLP
   with t = 0, chosen by AIC on the misfit (N = 120 observations); (b) the moment least squares
   on the fitted curve with and without tensions, chosen by cross-validation over margin
   stretches.  Each vein fit is forward-solved with its veins (``Scene(veins=...)``) and must
   rebuild within 2 % L.
   The tension bound: total pressures admitting kappa >= 0, with and without veins (0 <= t <= F).
3. **Forward example**: one wing's inferred kappa solved as it is and with vein L3 pulling.

Outputs (``--out``): ``veins_junction_test.csv`` (per landmark and pooled, both statistics, and
the tip control), ``veins_calibration.csv``, ``veins_models.csv`` (one row per wing: misfit,
roughness, extrema, tensions, CV choice, pressure intervals), ``veins.json`` and ``veins.png``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps

from problems import _problem_tools as pt
from wingopt.forward import solve
from wingopt.imaging.margin import load_margin
from wingopt.imaging.smoothing import IMAGE_MIN_WIDTH
from wingopt.inverse.infer import infer_stiffness
from wingopt.inverse.junctions import junction_table
from wingopt.inverse.veins import (
    anchors_from_landmarks,
    fit_shape_with_veins,
    fitted_geometry,
    infer_with_veins,
    roughness,
    vein_pressure_interval,
)
from wingopt.io.tps import LandmarkHinge, find_record, read_tps, to_pixels
from wingopt.model import Scene, Vein
from wingopt.studies import alignment as al
from wingopt.studies.alignment import STAND_IN_RULE, WingProfile

NAME = "veins"
SEGMENTS = 240
IDS = (
    "63001",
    "63006",
    "63007",
    "63012",
    "63014",
    "63020",
    "63025",
    "63031",
    "63036",
    "63043",
    "63050",
    "63057",
    "63064",
    "63071",
)
TPS_NAME = "drosophila_mlmorph_tps-example.tps"
JUNCTIONS = (1, 2, 3, 4)
ANCHOR = 12
VEIN_NAMES = {1: "L5", 2: "L4", 3: "L3", 4: "L2", 0: "tip"}


def tip_s(geom) -> float:
    """Arc length of the margin point farthest from the chord midpoint."""
    d = geom.x[-1]
    return float(geom.s[int(np.argmax(np.hypot(geom.x - d / 2, geom.y)))])


def load_wing(path, records):
    """One wing: margin, estimate, junction rows, landmarks (pixels) and its WingProfile."""
    rec = find_record(records, str(path))
    pts, info = load_margin(str(path), LandmarkHinge(records, (6, 12)))
    est = infer_stiffness(pts, min_width=IMAGE_MIN_WIDTH, band="envelope")  # identified
    lm = to_pixels(rec.landmarks, np.shape(info["image"])[0])
    rows = junction_table(pts, est, lm, JUNCTIONS)
    prof = al.WingProfile.from_estimate(
        est,
        [r[3] for r in rows],
        [r[0] for r in rows],
        name=Path(path).stem.removeprefix("drosophila_mlmorph_"),
    )
    return {
        "name": prof.name,
        "points": pts,
        "estimate": est,
        "junctions": rows,
        "landmarks": lm,
        "profile": prof,
        "tip": tip_s(est.geometry),
    }


def vein_fit(wing):
    """kappa with and without veins for one wing (anchors at landmark 12)."""
    est = wing["estimate"]
    geom = fitted_geometry(est)
    pos = [r[3] for r in wing["junctions"]]
    anc = anchors_from_landmarks(est.geometry, wing["landmarks"], ANCHOR, len(pos))
    ve = infer_with_veins(geom, pos, anc, landmarks=JUNCTIONS, nodes=geom.s.size)
    sv = fit_shape_with_veins(est, pos, anc, landmarks=JUNCTIONS)
    bound = vein_pressure_interval(est.geometry, pos, anc)
    return ve, sv, bound


def _profile_of(wing, s_k, kappa):
    """A WingProfile of another kappa of the wing (log-interpolated onto the profile's s)."""
    s = wing["profile"].s
    k = np.asarray(kappa, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        y = np.interp(s, s_k, np.where(k > 0, np.log(np.where(k > 0, k, 1.0)), np.nan))
    ident = wing["profile"].identified & np.isfinite(y)
    return WingProfile(
        wing["name"],
        s,
        y,
        ident,
        wing["profile"].landmarks,
        wing["profile"].positions,
        STAND_IN_RULE,
    )


def forward_example(wing, tension=0.3):
    """The wing's inferred kappa solved without and with vein L3 pulling towards landmark 12."""
    est = wing["estimate"]
    st = est.stiffness()
    s3 = [r[3] for r in wing["junctions"] if r[0] == 3][0]
    b = anchors_from_landmarks(est.geometry, wing["landmarks"], ANCHOR, 1)[0]
    plain = solve(Scene(stiffness=st), SEGMENTS)
    pulled = solve(
        Scene(stiffness=st, veins=(Vein(s=s3, anchor=tuple(b), tension=tension),)),
        SEGMENTS,
        initial=plain,
    )
    return {
        "plain": plain,
        "pulled": pulled,
        "s": s3,
        "anchor": b,
        "tension": tension,
        "junction_shift": float(
            np.hypot(
                *(
                    np.array([np.interp(s3, pulled.s, pulled.x), np.interp(s3, pulled.s, pulled.y)])
                    - [np.interp(s3, plain.s, plain.x), np.interp(s3, plain.s, plain.y)]
                )
            )
        ),
    }


def run(
    folder=None,
    ids=IDS,
    nulls: int = 9999,
    trials: int = 400,
    synthetic: int = 8,
    veins: bool = True,
    seed: int = 0,
) -> dict:
    """The whole study (see the module docstring); ``ids`` picks the wings."""
    folder = pt.wings_dir() if folder is None else Path(folder)
    tps = folder / TPS_NAME
    if not tps.is_file():
        return {"skipped": f"{tps} not found (set WINGOPT_WINGS)"}
    records = read_tps(tps)
    wings = []
    for i in ids:
        p = folder / f"drosophila_mlmorph_{i}.jpg"
        if p.is_file():
            w = load_wing(p, records)
            if w["estimate"].success:
                wings.append(w)
            else:
                pt.log.warning("veins: %s skipped: %s", p.name, w["estimate"].message)
    if not wings:
        return {"skipped": f"no usable Drosophila image in {folder}"}
    profs = [w["profile"] for w in wings]
    tests = {
        st: al.junction_test(profs, statistic=st, nulls=nulls, seed=seed)
        for st in ("extremum", "slope")
    }
    tip = [
        al.WingProfile(
            w["name"],
            w["profile"].s,
            w["profile"].log_kappa,
            w["profile"].identified,
            (0,),
            [w["tip"]],
            w["profile"].rule,
        )
        for w in wings
    ]
    tip_tests = {
        st: al.junction_test(tip, statistic=st, nulls=nulls, seed=seed + 1)
        for st in ("extremum", "slope")
    }
    made = al.synthetic_profiles(synthetic, seed=seed + 2) if synthetic else []
    syn = [w for w, _, _ in made]
    if made:  # the same tip control on synthetic wings: is a kappa extremum at the tip generic?
        syn_tip = [
            al.WingProfile(
                w.name, w.s, w.log_kappa, w.identified, (0,), [tip_s(e.geometry)], w.rule
            )
            for w, e, _ in made
        ]
        tip_tests.update(
            {
                f"{st} (synthetic)": al.junction_test(
                    syn_tip, statistic=st, nulls=nulls, seed=seed + 6
                )
                for st in ("extremum", "slope")
            }
        )
    calib = {}
    for st in ("extremum", "slope"):
        calib[("real", st)] = al.calibrate(profs, trials=trials, statistic=st, seed=seed + 3)
        if syn:
            calib[("synthetic", st)] = al.calibrate(syn, trials=trials, statistic=st, seed=seed + 4)
    trig = al.triggered_average(profs, seed=seed + 5)
    res = {
        "skipped": None,
        "wings": wings,
        "tests": tests,
        "tip_tests": tip_tests,
        "calibration": calib,
        "triggered": trig,
        "synthetic": len(syn),
        "l3_to_tip": [
            float(w["profile"].positions[w["profile"].landmarks.index(3)] - w["tip"]) for w in wings
        ],
    }
    if veins:
        rows, vprofs, aprofs, sprofs = [], [], [], []
        for w in wings:
            ve, sv, bound = vein_fit(w)
            w["veins"], w["shape_veins"], w["bound"] = ve, sv, bound
            pv, pa = _profile_of(w, ve.s, ve.kappa), _profile_of(w, ve.s, ve.kappa_alone)
            vprofs.append(pv)
            aprofs.append(pa)
            sprofs.append(_profile_of(w, sv.s, sv.kappa) if sv.success else None)
            est = w["estimate"]
            rows.append(
                {
                    "wing": w["name"],
                    "shape_veins_success": sv.success,
                    "shape_veins_status": sv.status.name,
                    "misfit_shape_alone": sv.misfit_alone,
                    "misfit_shape_veins": sv.misfit,
                    "delta_aic": sv.delta_aic,
                    "preferred_aic": sv.preferred,
                    "rebuild_shape_fit": est.rebuild_error,
                    "rebuild_shape_veins": sv.rebuild_error,
                    **{
                        f"t_shape_{VEIN_NAMES[n]}": float(t)
                        for n, t in zip(sv.landmarks, sv.tensions)
                    },
                    "roughness_shape_veins": roughness(sv.s, sv.kappa),
                    "extrema_shape_veins": (
                        int(sprofs[-1].extrema().size) if sprofs[-1] is not None else -1
                    ),
                    "success": ve.success,
                    "status": ve.status.name,
                    "rebuild_lsq_alone": ve.rebuild_error_alone,
                    "rebuild_lsq_veins": ve.rebuild_error,
                    "roughness_shape_fit": roughness(est.s, est.kappa),
                    "roughness_lsq_alone": roughness(ve.s, ve.kappa_alone),
                    "roughness_lsq_veins": roughness(ve.s, ve.kappa),
                    "extrema_shape_fit": int(w["profile"].extrema().size),
                    "lam": ve.lam,
                    "extrema_lsq_alone": int(pa.extrema().size),
                    "extrema_lsq_veins": int(pv.extrema().size),
                    **{f"t_{VEIN_NAMES[n]}": float(t) for n, t in zip(ve.landmarks, ve.tensions)},
                    "cv_alone": ve.cv_error_alone,
                    "cv_veins": ve.cv_error,
                    "preferred": ve.preferred,
                    "P_lo_alone": bound["alone"][0],
                    "P_hi_alone": bound["alone"][1],
                    "P_lo_veins": bound["veins"][0],
                    "P_hi_veins": bound["veins"][1],
                }
            )
        res["models"] = rows
        res["vein_tests"] = {
            "alone": al.junction_test(aprofs, nulls=nulls, seed=seed),
            "veins": al.junction_test(vprofs, nulls=nulls, seed=seed),
        }
        ok = [p for p in sprofs if p is not None]
        if ok:
            res["vein_tests"]["shape veins"] = al.junction_test(ok, nulls=nulls, seed=seed)
        res["forward"] = forward_example(wings[0])
    return res


def _test_rows(res):
    rows = []
    for label, group in (("junctions", res["tests"]), ("tip control", res["tip_tests"])):
        for st, t in group.items():
            for r in t.table():
                lm = r["landmark"]
                rows.append(
                    {
                        "set": label,
                        "statistic": st,
                        "landmark": lm if lm == "pooled" else f"{lm} ({VEIN_NAMES.get(lm, lm)})",
                        "observed": r["observed"],
                        "null_mean": r["null_mean"],
                        "p_value": r["p_value"],
                        "wings": r["wings"],
                    }
                )
    for label, t in res.get("vein_tests", {}).items():
        for r in t.table():
            lm = r["landmark"]
            rows.append(
                {
                    "set": label if label.startswith("shape") else f"lsq {label}",
                    "statistic": "extremum",
                    "landmark": lm if lm == "pooled" else f"{lm} ({VEIN_NAMES.get(lm, lm)})",
                    "observed": r["observed"],
                    "null_mean": r["null_mean"],
                    "p_value": r["p_value"],
                    "wings": r["wings"],
                }
            )
    return rows


def save(res, out):
    out = pt.out_dir(out)
    if res["skipped"]:
        return [pt.write_json(out / f"{NAME}.json", {"skipped": res["skipped"]})]
    paths = [pt.write_table_csv(out / f"{NAME}_junction_test.csv", _test_rows(res))]
    cal = [
        {
            "profiles": k[0],
            "statistic": k[1],
            "rate": c.rate,
            "alpha": c.alpha,
            "trials": c.p_values.size,
            "inside_band": c.success,
            **{f"rate_landmark_{lm}": v for lm, v in sorted(c.landmark_rates.items())},
        }
        for k, c in res["calibration"].items()
    ]
    paths.append(pt.write_table_csv(out / f"{NAME}_calibration.csv", cal))
    if res.get("models"):
        paths.append(pt.write_table_csv(out / f"{NAME}_models.csv", res["models"]))
    summary = {
        "wings": [w["name"] for w in res["wings"]],
        "rule": res["wings"][0]["profile"].rule,
        "tests": {
            k: {
                "p_value": t.p_value,
                "observed": t.observed,
                "null_mean": t.null_mean,
                "per_landmark": {str(a): b for a, b in t.per_landmark.items()},
            }
            for k, t in res["tests"].items()
        },
        "tip_tests": {k: {"p_value": t.p_value} for k, t in res["tip_tests"].items()},
        "l3_to_tip": res["l3_to_tip"],
        "calibration": cal,
        "junctions": {w["name"]: [list(r) for r in w["junctions"]] for w in res["wings"]},
    }
    paths.append(pt.write_json(out / f"{NAME}.json", summary))
    return paths


def plot(res, out):
    out = pt.out_dir(out)
    if res["skipped"]:
        fig, ax = pt.subplots(figsize=(5, 2))
        ax.text(0.5, 0.5, f"skipped: {res['skipped']}", ha="center", wrap=True)
        ax.axis("off")
        return pt.save_figure(fig, out, NAME)
    trig = res["triggered"]
    fig = pt.figure(figsize=(13, 8.2))
    gs = fig.add_gridspec(2, 4, height_ratios=[1, 1.1])
    tst = res["tests"]["extremum"]
    for c, lm in enumerate((4, 3, 2, 1)):
        ax = fig.add_subplot(gs[0, c])
        o = trig.offsets
        ax.fill_between(o, trig.null_lo[lm], trig.null_hi[lm], color="0.85", label="null 5-95 %")
        ax.fill_between(
            o, trig.lo[lm], trig.hi[lm], color="tab:blue", alpha=0.25, label="mean +- 2 SE"
        )
        ax.plot(o, trig.mean[lm], color="tab:blue", lw=1.5, label="mean over wings")
        ax.axvline(0, color="k", lw=0.6, ls=":")
        pl = tst.per_landmark[lm]
        ax.set_title(
            f"landmark {lm} ({VEIN_NAMES[lm]}): {trig.wings[lm]} wings\n"
            f"extremum at {pl['observed']:.3f} vs null {pl['null_mean']:.3f} (p = {pl['p_value']:.2g})",
            fontsize=8,
        )
        ax.set_xlabel("s - s_junction (s/L)", fontsize=8)
        if c == 0:
            ax.set_ylabel("log kappa - wing mean", fontsize=8)
            ax.legend(fontsize=6, loc="lower left")
        ax.tick_params(labelsize=7)
    ax = fig.add_subplot(gs[1, 0:2])
    colors = colormaps["viridis"](np.linspace(0, 0.9, len(res["wings"])))
    for w, col in zip(res["wings"], colors):
        p = w["profile"]
        ax.plot(p.s, p.log_kappa, color=col, lw=0.8)
        for q in p.positions:
            ax.plot(
                [q],
                [np.interp(q, p.s, np.nan_to_num(p.log_kappa, nan=np.nanmin(p.log_kappa)))],
                "|",
                color="k",
                ms=6,
            )
    sl = res["tests"]["slope"]
    tip = res["tip_tests"]["extremum"]
    ax.set_title(
        f"log kappa (shape fit, identified stretch) of {len(res['wings'])} Drosophila; | = junctions\n"
        f"pooled: extremum p = {tst.p_value:.3g}, slope p = {sl.p_value:.3g}; tip control p = "
        f"{tip.p_value:.3g}; L3 - tip = {np.median(res['l3_to_tip']):+.3f} (median)",
        fontsize=8,
    )
    ax.set_xlabel("s / L", fontsize=8)
    ax.set_ylabel("log kappa", fontsize=8)
    ax.tick_params(labelsize=7)
    if res.get("models"):
        w = res["wings"][0]
        ve = w["veins"]
        ax = fig.add_subplot(gs[1, 2])
        ax.semilogy(w["estimate"].s, w["estimate"].kappa, color="0.5", lw=1, label="shape fit")
        ax.semilogy(
            ve.s,
            np.maximum(ve.kappa_alone, 1e-6),
            color="tab:blue",
            lw=1.2,
            label="lsq, kappa alone",
        )
        ax.semilogy(
            ve.s,
            np.maximum(ve.kappa, 1e-6),
            color="tab:red",
            lw=1.2,
            ls="--",
            label="lsq with veins",
        )
        sv = w["shape_veins"]
        if sv.success:
            ax.semilogy(
                sv.s, sv.kappa, color="tab:green", lw=1.2, ls="-.", label="shape fit with veins"
            )
        for q in ve.positions:
            ax.axvline(q, color="k", lw=0.5, ls=":")
        ts = ", ".join(f"{VEIN_NAMES[n]} {t:.2g}" for n, t in zip(sv.landmarks, sv.tensions))
        ax.set_title(
            f"{w['name']}, shape fit t/F: {ts}\n"
            f"misfit {sv.misfit:.3g} vs {sv.misfit_alone:.3g} L, dAIC {sv.delta_aic:+.2g}: {sv.preferred}",
            fontsize=8,
        )
        ax.set_xlim(0.05, 0.95)
        ax.legend(fontsize=6)
        ax.set_xlabel("s / L", fontsize=8)
        ax.set_ylabel("kappa / (F L^2)", fontsize=8)
        ax.tick_params(labelsize=7)
        fw = res["forward"]
        ax = fig.add_subplot(gs[1, 3])
        ax.plot(fw["plain"].x, fw["plain"].y, color="tab:blue", label="kappa alone")
        ax.plot(
            fw["pulled"].x,
            fw["pulled"].y,
            color="tab:red",
            ls="--",
            label=f"+ L3 pulling, t = {fw['tension']:g} F",
        )
        ax.plot([fw["anchor"][0]], [fw["anchor"][1]], "k^", label="anchor (landmark 12)")
        xj = np.interp(fw["s"], fw["plain"].s, fw["plain"].x)
        yj = np.interp(fw["s"], fw["plain"].s, fw["plain"].y)
        ax.plot([xj, fw["anchor"][0]], [yj, fw["anchor"][1]], color="k", lw=0.5, ls=":")
        ax.set_aspect("equal")
        top = max(float(np.max(fw["plain"].y)), float(np.max(fw["pulled"].y)))
        ax.set_ylim(-0.42 * top, 1.05 * top)  # a band under the hinge line for the legend
        ax.legend(fontsize=6.5, loc="lower center", frameon=False)
        ax.set_xlabel("x / L", fontsize=8)
        ax.set_ylabel("y / L", fontsize=8)
        ax.set_title(
            f"forward: {w['name']}'s kappa, one vein pulling\njunction moves "
            f"{fw['junction_shift']:.3f} L",
            fontsize=8,
        )
        ax.tick_params(labelsize=7)
    return pt.save_figure(fig, out, NAME)


def _run(args):
    return run()


def _report(res):
    if res["skipped"]:
        return [f"  skipped: {res['skipped']}"]
    lines = []
    for st, t in res["tests"].items():
        per = "; ".join(
            f"{VEIN_NAMES[k]} p = {v['p_value']:.3g}" for k, v in sorted(t.per_landmark.items())
        )
        lines.append(f"  {st}: pooled p = {t.p_value:.3g} ({t.message}); {per}")
    for st, t in res["tip_tests"].items():
        lines.append(f"  tip control ({st}): p = {t.p_value:.3g}")
    for k, c in res["calibration"].items():
        lines.append(f"  calibration {k[0]} {k[1]}: {c.message}")
    for r in res.get("models", []):
        lines.append(
            f"  {r['wing']}: shape fit with veins {r['shape_veins_status']}, misfit "
            f"{r['misfit_shape_veins']:.3g} vs {r['misfit_shape_alone']:.3g} L, rebuild "
            f"{r['rebuild_shape_veins']:.2%}, AIC prefers {r['preferred_aic']}; lsq {r['status']}, "
            f"CV prefers {r['preferred']}"
        )
    return lines


def main(argv=None) -> int:
    """Command line: run, write the CSVs and the figure, print a summary."""
    return pt.run_main(NAME, __doc__, SEGMENTS, argv, _run, save, plot, _report)


if __name__ == "__main__":
    raise SystemExit(main())
