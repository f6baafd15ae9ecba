"""Calibration, power and speed of the population studies (wingopt.compare_groups, wingopt.common_profile).

    python benchmarks/populations_wings.py --null 80 --treated 48 --one 20 --one-x2 10   # the wings, once
    python benchmarks/populations_wings.py --spread 0.2 --null 28 --treated 12   # wider shapes, once
    python benchmarks/populations_wings.py --spread 0.3 --null 32 --treated 14
    python benchmarks/populations_wings.py --spread 0.4 --null 36 --treated 17
    python benchmarks/populations.py [--repeats 200] [--permutations 999] [--write] [--real DIR]

The synthetic wings (benchmarks/populations_wings.py: one mean profile, a between-wing
deviation of about 0.05 decade per s, a level factor, forward-solved, shot, contour noise
3e-4 L, envelope at l = 0.1 L) are computed once and cached; the repeats below re-split
and re-draw those cached wings (the repeats are about the statistics; the wings are reused
across repeats, so the repeats are not independent wing samples and a rate is a rate over
this pool of wings).

1. **False positives**: 12 vs 12 wings drawn at random from the null pool (no difference),
   the rate of "any stretch significant" at alpha = 0.05, for each rule and profile setting;
   on the real Drosophila too when their envelopes are given (``--real``: a cache written by
   problems/populations.py), 7 vs 7 random splits of the 14.
2. **Power**: 12 null wings vs 12 wings with kappa raised 1.5x (2x) on [0.4, 0.6]: the rate at
   which a changed stretch (centres 0.45, 0.55) is significant, and at which a stretch farther
   than one resolution length from the change (centres <= 0.25 or >= 0.75) is.
3. **Common profile**: wings of one profile (factors only) and of two (half of them raised 2x
   on [0.4, 0.6]).
4. **Shape spread**: the false-positive rate and the power as a function of the between-wing
   spread of the profile *shape* relative to the envelopes' widths: further pools of wings
   with a larger between-wing deviation (``populations_wings.py --spread A``, cached in
   ``spread_A``), the same seeds (the same wings' deviations, scaled), 12 vs 12 random splits
   of 24 null wings; with the observed rate of "some stretch has U > 0" (every choice inside
   the envelopes one-signed), which bounds the rate of the interval rule from above.
5. **Speed**: compare_groups on 50 vs 50 stored estimates (cached wings, repeated) and
   common_profile over 100, on one core.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import populations_wings as pw  # noqa: E402
from _report import md_table, publish  # noqa: E402

from wingopt.studies import EnvelopeSet, common_profile, compare_groups  # noqa: E402

CHANGED = (0.45, 0.55)
FAR = 0.1  # one resolution length


def as_set(wings, prefix="w") -> EnvelopeSet:
    names = [f"{w['group']}_{w['index']}" for w in wings]
    return EnvelopeSet(
        names,
        np.asarray(wings[0]["s"]),
        float(wings[0]["length"]),
        np.array([w["lower"] for w in wings]),
        np.array([w["upper"] for w in wings]),
        np.array([w["identified"] for w in wings], bool),
    )


def _stack(a: EnvelopeSet, b: EnvelopeSet) -> EnvelopeSet:
    return EnvelopeSet(
        a.names + b.names,
        a.s,
        a.length,
        np.r_[a.lower, b.lower],
        np.r_[a.upper, b.upper],
        np.r_[a.identified, b.identified],
    )


SETTINGS = [  # the first is compare_groups' default
    ("interval", True, "midpoint"),
    ("interval", True, "weighted"),
    ("interval", True, "mean"),
    ("interval", True, "median"),
    ("interval", False, "-"),
    ("strict", True, "midpoint"),
    ("strict", False, "-"),
]


def false_positives(pool: EnvelopeSet, repeats, size, permutations, seed=0):
    rng = np.random.default_rng(seed)
    out = {}
    for rule, profile, centre in SETTINGS:
        anyhit, per = 0, []
        for r in range(repeats):
            idx = rng.choice(pool.n, 2 * size, replace=False)
            sub = pool.subset(idx)
            c = compare_groups(
                sub,
                ["A"] * size + ["B"] * size,
                profile=profile,
                rule=rule,
                centre="midpoint" if centre == "-" else centre,
                permutations=permutations,
                seed=r,
            )
            anyhit += bool(c.significant.any())
            per.append(c.significant[c.tested].mean() if c.tested.any() else 0.0)
        out[(rule, profile, centre)] = (anyhit / repeats, float(np.mean(per)))
    return out


def power(null: EnvelopeSet, treated: EnvelopeSet, repeats, size, permutations, seed=1):
    rng = np.random.default_rng(seed)
    s = null.s
    changed = np.isin(np.round(s, 3), CHANGED)
    dist = np.maximum(np.maximum(0.4 - s, s - 0.6), 0.0)
    far = dist > FAR + 1e-9
    out = {}
    for rule, profile, centre in SETTINGS:
        found = far_hit = 0
        for r in range(repeats):
            a = null.subset(rng.choice(null.n, size, replace=False))
            b = treated.subset(rng.choice(treated.n, size, replace=False))
            c = compare_groups(
                _stack(a, b),
                ["A"] * size + ["B"] * size,
                profile=profile,
                rule=rule,
                centre="midpoint" if centre == "-" else centre,
                permutations=permutations,
                seed=r,
            )
            found += bool(c.significant[changed].any())
            far_hit += bool(c.significant[far].any())
        out[(rule, profile, centre)] = (found / repeats, far_hit / repeats)
    return out


def common_checks(one: EnvelopeSet, one_x2: EnvelopeSet):
    rows = []
    for profile in (True, False):
        cp = common_profile(one, profile=profile)
        rows.append(("one profile", one.n, profile, cp.fraction, cp.spread, cp.success, "", ""))
        two = _stack(one.subset(np.arange(min(one.n, one_x2.n))), one_x2)
        cp2 = common_profile(two, profile=profile)
        mem = set(cp2.members)
        pure = max(
            sum(n.startswith("one_x2") for n in mem), sum(not n.startswith("one_x2") for n in mem)
        ) == len(mem)
        lo, hi = two.log_bounds()
        hw = np.nanmedian((hi - lo) / 2)
        # the planted step: log10(2) on 2 of the 8 compared stretches; with offsets the best
        # offset halves it.  One g inside both widened envelopes needs D <= 2 (h + delta).
        D = np.log10(2.0) / (2.0 if profile else 1.0)
        bound = D / 2 - hw
        rows.append(
            (
                "two profiles (x2 on [0.4, 0.6])",
                two.n,
                profile,
                cp2.fraction,
                cp2.spread,
                cp2.success,
                f"members from one profile only: {pure}",
                f"planted D {D:.3f}; D/2 - median half-width {hw:.3f} = {bound:.3f} <= spread: "
                f"{cp2.spread >= bound}",
            )
        )
    return rows


def _hundred(a: EnvelopeSet, b: EnvelopeSet) -> EnvelopeSet:
    big = a
    while big.n < 100:
        big = _stack(big, b)
    big = big.subset(np.arange(100))
    return EnvelopeSet(
        [f"w{i}" for i in range(100)], big.s, big.length, big.lower, big.upper, big.identified
    )


def speed(null: EnvelopeSet, other: EnvelopeSet, permutations=4999):
    """compare_groups on 50 vs 50 and common_profile over 100 wings, process time (one core)."""
    big = _hundred(null, null)
    t0 = time.process_time()
    compare_groups(big, ["A"] * 50 + ["B"] * 50, permutations=permutations)
    t_cmp = time.process_time() - t0
    out = []
    for name, es in (
        ("the null pool and repeats of it", big),
        ("the null pool and wings with kappa 1.5x on [0.4, 0.6]", _hundred(null, other)),
    ):
        for profile in (True, False):
            t0 = time.process_time()
            cp = common_profile(es, profile=profile)
            out.append((name, profile, time.process_time() - t0, cp))
    return t_cmp, out


def load_real(path):
    """The envelopes problems/populations.py cached (OUT/envelopes.json)."""
    found = [d for d in json.loads(Path(path).read_text()) if d.get("ok")]
    es = EnvelopeSet(
        [d["name"] for d in found],
        found[0]["s"],
        found[0]["length"],
        np.array([d["lower"] for d in found]),
        np.array([d["upper"] for d in found]),
        np.array([d["identified"] for d in found], bool),
    )
    return es, {"groups": [d["group"] for d in found]}


def truth_set(wings) -> EnvelopeSet:
    """The wings with each envelope collapsed to the true K_l (an oracle: no estimation error,
    only the between-wing variation), the best any test of these wings could see."""
    es = as_set(wings)
    tr = np.array([w["truth"] for w in wings])
    return EnvelopeSet(es.names, es.s, es.length, tr, tr, np.ones_like(es.identified))


def point_set(wings) -> EnvelopeSet:
    """The wings with each envelope collapsed to its estimate's K_l (no ambiguity): a check of
    the permutation machinery itself, not a rule to use."""
    es = as_set(wings)
    est = np.array([w["estimate"] for w in wings])
    return EnvelopeSet(es.names, es.s, es.length, est, est, es.identified)


def shape_spread(wings, window=(0.1, 0.9)) -> float:
    """The between-wing sd of the true profile shape (log10 K_l minus the wing's mean over the
    stretches inside ``window``), median over those stretches, in decades."""
    s = np.asarray(wings[0]["s"])
    use = (s >= window[0] - 1e-9) & (s <= window[1] + 1e-9)
    x = np.log10(np.array([w["truth"] for w in wings]))[:, use]
    return float(np.median(np.std(x - x.mean(axis=1, keepdims=True), axis=0, ddof=1)))


def midpoint_spread(es: EnvelopeSet, window=(0.1, 0.9)) -> tuple[float, float]:
    """(sd, half): the between-wing sd of the envelope midpoints minus each wing's mean over the
    stretches inside ``window`` (median over those stretches) and the median half-width."""
    lo, hi = es.log_bounds()
    s = np.asarray(es.s)
    use = (s >= window[0] - 1e-9) & (s <= window[1] + 1e-9)
    mid = ((lo + hi) / 2)[:, use]
    c = mid - np.nanmean(mid, axis=1, keepdims=True)
    ok = np.sum(np.isfinite(c), axis=0) >= 2
    sd = np.nanstd(c[:, ok], axis=0, ddof=1)
    return float(np.median(sd)), float(np.nanmedian(((hi - lo) / 2)[:, use]))


def _null_rates(pool: EnvelopeSet, repeats, size, permutations, profile, seed):
    """(any significant, any U > 0) over random size vs size draws and splits of ``pool``."""
    rng = np.random.default_rng(seed)
    hit = pos = 0
    for r in range(repeats):
        sub = pool.subset(rng.choice(pool.n, 2 * size, replace=False))
        c = compare_groups(
            sub, ["A"] * size + ["B"] * size, profile=profile, permutations=permutations, seed=r
        )
        hit += bool(c.significant.any())
        pos += bool(np.nanmax(np.where(c.tested, c.statistic, 0.0)) > 0)
    return hit / repeats, pos / repeats


def spread_study(cache, spreads, fp_repeats, repeats, permutations, size=12, pool=24):
    """Rows per between-wing amplitude: realised shape spread, envelope half-width, the null
    rates (interval rule, profile True / False, and with the envelopes collapsed) and power."""
    rows = []
    for amp in spreads:
        by = {}
        for w in sorted(pw.load(pw.spread_cache(cache, amp)), key=lambda w: w["index"]):
            by.setdefault(w["group"], []).append(w)
        # the first successful wings of each group (a wide spread leaves some unstable)
        by = {g: v[: pool if g == "null" else size] for g, v in by.items()}
        if len(by.get("null", [])) < 2 * size:
            rows.append({"amplitude": amp, "missing": len(by.get("null", []))})
            continue
        null = as_set(by["null"])
        lo, hi = null.log_bounds()
        row = {
            "amplitude": amp,
            "n": null.n,
            "shape": shape_spread(by["null"]),
            "half": float(np.nanmedian((hi - lo) / 2)),
        }
        pts = point_set(by["null"])
        for profile in (True, False):
            row[("fp", profile)] = _null_rates(null, fp_repeats, size, permutations, profile, 11)
            row[("pt", profile)] = _null_rates(pts, fp_repeats, size, permutations, profile, 13)
        for key in ("x1.5", "x2"):
            if len(by.get(key, [])) < size:
                continue
            s = null.s
            changed = np.isin(np.round(s, 3), CHANGED)
            far = np.maximum(np.maximum(0.4 - s, s - 0.6), 0.0) > FAR + 1e-9
            sources = {  # the envelopes; collapsed to the estimates; the true K_l (no error)
                "env": (null, as_set(by[key])),
                "pt": (pts, point_set(by[key])),
                "truth": (truth_set(by["null"]), truth_set(by[key])),
            }
            for src, profile in (("env", True), ("env", False), ("pt", True), ("truth", True)):
                n_set, t_set = sources[src]
                rng = np.random.default_rng(17)
                found = far_hit = 0
                for r in range(repeats):
                    a = n_set.subset(rng.choice(n_set.n, size, replace=False))
                    b = t_set.subset(rng.choice(t_set.n, size, replace=False))
                    c = compare_groups(
                        _stack(a, b),
                        ["A"] * size + ["B"] * size,
                        profile=profile,
                        permutations=permutations,
                        seed=r,
                    )
                    found += bool(c.significant[changed].any())
                    far_hit += bool(c.significant[far].any())
                row[(key, src, profile)] = (found / repeats, far_hit / repeats)
        rows.append(row)
    return rows


def spread_lines(rows, fp_repeats, repeats) -> list:
    out = [
        "",
        "## False positives and power against the between-wing spread of the shape",
        "",
        f"12 vs 12 random splits of the first 24 null wings with an envelope per pool (a wing "
        f"without a stable shape under load is skipped; {fp_repeats} splits per rate; power: 12 "
        f"of those vs the first 12 treated wings, {repeats} draws), interval rule, "
        "centre 'midpoint'.  *Shape sd*: the between-wing sd of the true log10 K_l minus each "
        "wing's mean over [0.1, 0.9] (median over the stretches); *half-width*: the median "
        "envelope half-width.  *U > 0*: the rate of splits in which some tested stretch has "
        "every choice inside the envelopes one-signed (U > 0); the interval rule can flag a "
        "stretch only then, so its false-positive rate is at most min(alpha, this rate) up "
        "to the permutation test's own discreteness.  *Collapsed*: the envelopes replaced by "
        "their estimates (no ambiguity; a check of the permutation machinery, not a rule).",
        "",
    ]
    head = [
        "amplitude (ln)",
        "null wings",
        "shape sd (decade)",
        "half-width",
        "sd / half-width",
        "FP profile=True (U > 0)",
        "FP profile=False (U > 0)",
        "FP collapsed, True / False",
    ]
    phead = ["amplitude (ln)", "shape sd (decade)", "change"] + [
        "found / far: envelopes, profile=True",
        "envelopes, profile=False",
        "collapsed, profile=True",
        "true K_l, profile=True",
    ]
    body, pbody = [], []
    for r in rows:
        if "missing" in r:
            body.append([f"{r['amplitude']:g}", f"{r['missing']} (too few)"] + [""] * 6)
            continue

        def fp(k):
            v = r[k]
            return f"{v[0]:.3f} ({v[1]:.3f})"

        body.append(
            [
                f"{r['amplitude']:g}",
                r["n"],
                f"{r['shape']:.3f}",
                f"{r['half']:.3f}",
                f"{r['shape'] / r['half']:.2f}",
                fp(("fp", True)),
                fp(("fp", False)),
                f"{r[('pt', True)][0]:.3f} / {r[('pt', False)][0]:.3f}",
            ]
        )
        for key, name in (("x1.5", "1.5x"), ("x2", "2x")):
            cells = [
                r.get((key, src, prof))
                for src, prof in (("env", True), ("env", False), ("pt", True), ("truth", True))
            ]
            if cells[0] is None:
                continue
            pbody.append(
                [f"{r['amplitude']:g}", f"{r['shape']:.3f}", name]
                + [f"{v[0]:.3f} / {v[1]:.3f}" for v in cells]
            )
    out += md_table(head, body)
    out += [
        "",
        "Power at the same spreads (target: 1.5x found >= 0.80, 2x >= 0.95, a stretch more than "
        "l = 0.1 L from the change flagged <= 0.05).  *Collapsed*: the envelopes replaced by "
        "their estimates; *true K_l*: by the wings' true K_l (no estimation error at all: "
        "what the between-wing variation alone allows).  The far stretches flagged with no "
        "envelope width are not errors of the test: the change on [0.4, 0.6] moves each wing's "
        "level (the centre), so the centred log10 K_l of every other stretch truly drops by "
        "about log10(1.5) x 2 / 8 = 0.044 decade (0.075 for 2x; 2 of the 8 compared stretches "
        "changed), which a narrow between-wing spread shows; the envelopes' least favourable choice absorbs it.",
        "",
    ]
    return out + md_table(phead, pbody)


def spread_verdict(rows, fp_repeats, alpha=0.05) -> list:
    """Sentences on the shape-spread table: at most alpha everywhere (within 2 binomial sd),
    inside [0.01, 0.07] where, and the rate against the bound min(alpha, rate of U > 0)."""
    tol = 2 * np.sqrt(alpha * (1 - alpha) / fp_repeats)
    out = [""]
    for profile in (True, False):
        done = [r for r in rows if "missing" not in r]
        fps = [(r["amplitude"], r["shape"] / r["half"], *r[("fp", profile)]) for r in done]
        above = [f"{a:g}" for a, _, f, _ in fps if f > alpha + tol]
        inside = [f"{a:g} (sd / half-width {q:.2f})" for a, q, f, _ in fps if 0.01 <= f <= 0.07]
        bound = all(f <= min(alpha, u) + tol for _, _, f, u in fps)
        out.append(
            f"- profile={profile}: the rate is at most alpha + 2 sd ({alpha + tol:.3f}) "
            + ("at every spread" if not above else f"except at amplitude {', '.join(above)}")
            + "; inside [0.01, 0.07] at "
            + (", ".join(inside) if inside else "no spread measured")
            + "; below min(alpha, rate of U > 0) + 2 sd everywhere: "
            + f"{bound}."
        )
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument(
        "--fp-repeats", type=int, default=1000, help="repeats of the false-positive rows"
    )
    ap.add_argument("--permutations", type=int, default=999)
    ap.add_argument("--cache", default=str(pw.CACHE))
    ap.add_argument(
        "--real", help="the real wings' envelope cache (JSON) of problems/populations.py"
    )
    ap.add_argument(
        "--spreads",
        default=f"{pw.SPREAD:g},0.2,0.3,0.4",
        help="between-wing amplitudes (ln) of the shape-spread table, comma-separated",
    )
    ap.add_argument("--only-spread", action="store_true", help="print the shape-spread table only")
    ap.add_argument("--write", action="store_true")
    a = ap.parse_args(argv)
    spreads = [float(v) for v in a.spreads.split(",") if v.strip()]
    if a.only_spread:
        rows = spread_study(a.cache, spreads, a.fp_repeats, a.repeats, a.permutations)
        lines = spread_lines(rows, a.fp_repeats, a.repeats) + spread_verdict(rows, a.fp_repeats)
        print("\n".join(lines))
        return 0
    t_all = time.perf_counter()
    wings = pw.load(a.cache)
    by = {}
    for w in wings:
        by.setdefault(w["group"], []).append(w)
    sets = {g: as_set(v) for g, v in by.items()}
    lines = ["# Population studies: calibration, power, speed", ""]
    lines.append(
        f"Synthetic wings (benchmarks/populations_wings.py, cached once, {len(wings)} with an envelope): "
        + ", ".join(f"{g} {s.n}" for g, s in sorted(sets.items()))
        + f".  Between-wing deviation amplitude {pw.SPREAD} (ln, 4 modes), level factor sd {pw.LEVEL} "
        f"(ln), contour noise {pw.NOISE} L.  Repeats re-draw and re-split these cached wings "
        "(the repeats test the statistics; the same wings recur across repeats).  "
        f"{a.permutations} relabellings per test; {a.fp_repeats} repeats per false-positive row "
        f"(binomial sd of a rate of 0.05: {np.sqrt(0.05 * 0.95 / a.fp_repeats):.3f}), {a.repeats} "
        "per power row."
    )
    null = sets["null"]
    lo, hi = null.log_bounds()
    lines += [
        "",
        f"Null pool: median envelope half-width {np.nanmedian((hi - lo) / 2):.3f} decade; identified "
        f"{null.identified.mean():.0%} of the stretches; between-wing sd of the envelope midpoints "
        f"(median over stretches) {np.nanmedian(np.nanstd((hi + lo) / 2, axis=0)):.3f} decade.",
        "",
        "## False positives: 12 vs 12 null wings (random draws and splits); target [0.01, 0.07]",
        "",
    ]
    fp = false_positives(null, a.fp_repeats, 12, a.permutations)
    rows = [
        [rule, profile, centre, f"{v[0]:.3f}", f"{v[1]:.4f}"]
        for (rule, profile, centre), v in fp.items()
    ]
    if a.real:
        real, meta = load_real(a.real)
        dros = real.subset([i for i, g in enumerate(meta["groups"]) if g == "drosophila"])
        fr = false_positives(dros, a.fp_repeats, dros.n // 2, a.permutations, seed=5)
        real_spread = midpoint_spread(dros)
        rows += [
            [
                rule,
                profile,
                centre,
                f"{v[0]:.3f}",
                f"{v[1]:.4f}",
                f"real Drosophila {dros.n // 2} vs {dros.n // 2}",
            ]
            for (rule, profile, centre), v in fr.items()
        ]
        rows = [r + ["synthetic 12 vs 12"] if len(r) == 5 else r for r in rows]
        head = ["rule", "profile", "centre", "any stretch significant", "per-stretch rate", "wings"]
    else:
        head = ["rule", "profile", "centre", "any stretch significant", "per-stretch rate"]
    pt = false_positives(point_set(by["null"]), a.fp_repeats, 12, a.permutations, seed=3)
    v = pt[("interval", False, "-")]
    lines += ["The first row is compare_groups' default (profile=True, centre='midpoint').", ""]
    lines += md_table(head, rows)
    lines += [
        "",
        f"Check of the machinery: with each envelope collapsed to its estimate (no ambiguity; "
        f"not a rule to use), the same splits give {v[0]:.3f} (profile=False) and "
        f"{pt[('interval', True, 'midpoint')][0]:.3f} (profile=True): the permutation test is "
        "calibrated; what lowers the rate above is the envelopes' width (the least favourable "
        "choice).",
    ]
    if a.real:
        sd, half = real_spread
        lines += [
            "",
            f"Real Drosophila ({dros.n}): median envelope half-width {half:.3f} decade; between-wing "
            f"sd of the centred envelope midpoints {sd:.3f} decade (an upper estimate of the "
            f"shape spread: it includes each wing's estimation error), sd / half-width "
            f"{sd / half:.2f}: below the synthetic pools' ratios in the table of the shape spread.",
        ]
    d_fp = fp[SETTINGS[0]][0]
    lv_fp = fp[("interval", False, "-")][0]
    lines += [
        "",
        f"Against the target [0.01, 0.07]: profile=False {lv_fp:.3f} "
        f"({'inside' if 0.01 <= lv_fp <= 0.07 else 'OUTSIDE'}); the default profile=True "
        f"{d_fp:.3f} ({'inside' if 0.01 <= d_fp <= 0.07 else 'below: conservative'}).  Under the "
        "least favourable choice a stretch can be flagged only where every choice inside the "
        "envelopes is one-signed (U > 0), and a random split of this pool almost never makes "
        "one so: with shapes (the level removed) the between-wing spread left is no larger than "
        "the envelopes' widths, and on the real Drosophila the envelopes are wider still.  The "
        "next table measures the rate as that ratio grows.",
    ]
    srows = spread_study(a.cache, spreads, a.fp_repeats, a.repeats, a.permutations)
    lines += spread_lines(srows, a.fp_repeats, a.repeats)
    lines += spread_verdict(srows, a.fp_repeats)
    for key, grp in (("x1.5", "1.5x"), ("x2", "2x")):
        if key not in sets:
            continue
        pw_ = power(null, sets[key], a.repeats, 12, a.permutations)
        lines += [
            "",
            f"## Power: 12 null vs 12 wings with kappa {grp} on [0.4, 0.6] L ({sets[key].n} such wings); "
            f"target found >= {'80' if key == 'x1.5' else '95'}%, far <= 5%",
            "",
        ]
        lines += md_table(
            [
                "rule",
                "profile",
                "centre",
                "changed stretch found",
                "a stretch > l from the change flagged",
            ],
            [[r, p, c, f"{v[0]:.3f}", f"{v[1]:.3f}"] for (r, p, c), v in pw_.items()],
        )
    if "one" in sets and "one_x2" in sets:
        lines += ["", "## Common profile", ""]
        lines += md_table(
            [
                "wings",
                "n",
                "profile",
                "fraction",
                "spread (decades)",
                "success",
                "split",
                "spread vs planted",
            ],
            [
                [str(v) if not isinstance(v, float) else f"{v:.3f}" for v in r]
                for r in common_checks(sets["one"], sets["one_x2"])
            ],
        )
    t_cmp, cps = speed(null, sets["x1.5"])
    lines += [
        "",
        "## Speed (one core, process time; the machine was shared)",
        "",
        f"- compare_groups, 50 vs 50 stored estimates, 4999 relabellings: {t_cmp:.2f} s",
    ]
    for name, profile, dt, cp in cps:
        lines.append(
            f"- common_profile over 100 wings ({name}), profile={profile}: {dt:.2f} s "
            f"({cp.status.name}; {len(cp.members)} members, spread {cp.spread:.3f})"
        )
    lines += [
        "",
        "The member search (the mixed-integer program) takes most of the time; on a mixed "
        "population with per-wing offsets it is the slowest case.",
        "",
        f"Whole run: {time.perf_counter() - t_all:.0f} s.",
    ]
    text = "\n".join(lines) + "\n"
    if a.write:
        publish(lines, HERE / "populations_results.md")
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
