"""The envelope's cost and agreement: a wing with its envelope against a plain wing, in one run.

    python benchmarks/inference_envelope.py [--photos 20] [--synthetic 8] [--write]

On every shared image (``/work/shared/wings``: 14 *Drosophila* photographs, 3 mosquitoes, 3
masks of other orders; skipped when absent) and on
synthetic margins (:func:`wingopt.studies.synthetic.random_wing_margin`, observed with noise
1e-4 .. 1e-3 L, seeds as in ``inference_synthetic.py``), each wing is inferred

- *plain*: ``infer_stiffness(points, band="none")``;
- *default*: ``infer_stiffness(points)`` -- the envelope by default (``band="auto"``,
  linearised bounds with IPOPT where the model cannot stand);

alternately, in this one process after a warm-up wing of each kind (the CasADi builds are
paid once per process, as in a batch worker).  The *ratio* is default over plain, per wing;
its median is the envelope's cost.  On the plain run's fit the envelope is also computed by
both methods (``stiffness_envelope(fit)`` and ``method="ipopt"``, the extremisations on every
stretch, which is the envelope before the linearised model), and the bounds are compared
(largest difference in decades on the stretches inside [0.1, 0.9], and the identified masks).
For the synthetic margins the truth's K_l is checked against both envelopes (coverage).
``--write`` writes ``benchmarks/inference_envelope_results.md``.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _report import md_table, publish  # noqa: E402

import wingopt  # noqa: E402
from wingopt.inverse.envelope import harmonic_mean, stiffness_envelope  # noqa: E402
from wingopt.studies.synthetic import observed, random_wing_margin  # noqa: E402
from wingopt.threads import limited  # noqa: E402

WINGS = Path(os.environ.get("WINGOPT_WINGS", "/work/shared/wings"))
S_TRUTH = np.linspace(0.0, 1.0, 2001)


def synthetic(seed: int):
    rng = np.random.default_rng([20261218, seed])
    kf, xy = random_wing_margin(rng)
    ob = observed(xy, rng)
    return ob.points, kf(S_TRUTH), bool(ob.reversed)


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def measure(name, points, truth=None, repeats: int = 1):
    tp, tf = [], []
    for _ in range(repeats):  # alternately, so that a change of load hits both
        plain, t = timed(lambda: wingopt.infer_stiffness(points, band="none"))
        tp.append(t)
        full, t = timed(lambda: wingopt.infer_stiffness(points))
        tf.append(t)
    t_plain, t_full = float(np.median(tp)), float(np.median(tf))
    row = {"wing": name, "plain": t_plain, "default": t_full, "ratio": t_full / t_plain}
    fit = plain.shape_fit
    if fit is None or not fit.success:
        return row
    lin, row["t_lin"] = timed(lambda: stiffness_envelope(fit))
    ipo, row["t_ipopt"] = timed(lambda: stiffness_envelope(fit, method="ipopt"))
    inner = (lin.s > 0.1) & (lin.s < 0.9)
    d = np.log10(np.r_[lin.lower[inner] / ipo.lower[inner], lin.upper[inner] / ipo.upper[inner]])
    inside = np.r_[
        np.log10(lin.lower[inner] / ipo.lower[inner]), np.log10(ipo.upper[inner] / lin.upper[inner])
    ]
    row.update(
        refined=int(lin.refined.sum()),
        tubed=int(lin.tubed.sum()),
        narrower=float(max(inside.max(), 0.0)),
        stretches=lin.s.size,
        max_diff=float(np.max(np.abs(d))),
        wider=float(np.mean(d[: inner.sum()] <= 1e-12) + np.mean(d[inner.sum() :] >= -1e-12)) / 2,
        ident_same=bool(np.array_equal(lin.identified[inner], ipo.identified[inner])),
        identified_lin=float(lin.identified[inner].mean()),
        identified_ipopt=float(ipo.identified[inner].mean()),
        status=full.status.name,
    )
    if truth is not None:
        kt, flip = truth
        kt = kt[::-1] if flip != plain.reversed_fit else kt  # the fit's own frame
        Kt = harmonic_mean(S_TRUTH, kt, lin.s, lin.length)
        for key, env in (("cover_lin", lin), ("cover_ipopt", ipo)):
            inside = (Kt >= env.lower * (1 - 1e-6)) & (Kt <= env.upper * (1 + 1e-6))
            row[key] = inside[inner]
    return row


def _q(v, q) -> str:
    return f"{np.percentile(v, q):.2f}x" if v else "nan"


@limited
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--photos", type=int, default=20, help="shared images (all: 20)")
    ap.add_argument("--synthetic", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=3, help="alternate plain/default runs per wing")
    ap.add_argument("--write", action="store_true")
    args = ap.parse_args(argv)
    photos = (
        sorted(p for p in WINGS.iterdir() if p.suffix.lower() in (".jpg", ".png"))[: args.photos]
        if WINGS.is_dir()
        else []
    )
    rows = []
    t0 = time.perf_counter()
    if True:  # one BLAS thread: main runs under wingopt.threads.limited
        if photos:
            measure("warm-up", str(photos[0]))
        pts, kt, flip = synthetic(1000)
        measure("warm-up", pts)
        items = [(p.stem, str(p), None) for p in photos]
        for k in range(args.synthetic):
            pts, kt, flip = synthetic(k)
            items.append((f"synthetic {k}", pts, (kt, flip)))
        for name, points, truth in items:
            rows.append(measure(name, points, truth, args.repeats))
            print(rows[-1]["wing"], f"{rows[-1]['ratio']:.2f}", flush=True)
    wall = time.perf_counter() - t0
    load = os.getloadavg()
    table = md_table(
        [
            "wing",
            "plain s",
            "default s",
            "ratio",
            "lin. env s",
            "IPOPT env s",
            "tube model / IPOPT stretches",
            "max diff (dec)",
            "inside IPOPT's (dec)",
            "ident. same (inner)",
            "ident. lin / IPOPT",
            "status",
        ],
        [
            [
                r["wing"],
                f"{r['plain']:.2f}",
                f"{r['default']:.2f}",
                f"{r['ratio']:.2f}",
                f"{r.get('t_lin', float('nan')):.2f}",
                f"{r.get('t_ipopt', float('nan')):.2f}",
                f"{r.get('tubed', '-')} / {r.get('refined', '-')} of {r.get('stretches', '-')}",
                f"{r.get('max_diff', float('nan')):.3f}",
                f"{r.get('narrower', float('nan')):.3f}",
                r.get("ident_same", "-"),
                f"{r.get('identified_lin', float('nan')):.2f} / {r.get('identified_ipopt', float('nan')):.2f}",
                r.get("status", "-"),
            ]
            for r in rows
        ],
    )
    ph = [r["ratio"] for r in rows if not r["wing"].startswith("synthetic")]
    sy = [r["ratio"] for r in rows if r["wing"].startswith("synthetic")]
    dr = [r["ratio"] for r in rows if r["wing"].startswith("drosophila")]
    cov = {
        k: np.concatenate([r[k] for r in rows if k in r])
        for k in ("cover_lin", "cover_ipopt")
        if any(k in r for r in rows)
    }
    lines = [
        "# The envelope's cost (`python benchmarks/inference_envelope.py --write`)",
        "",
        f"Machine: {platform.node()}, {os.cpu_count()} cores, shared with other work; load average "
        f"(1, 5, 15 min) at the end {load[0]:.1f}, {load[1]:.1f}, {load[2]:.1f}; one process, "
        f"one BLAS thread, {wall:.0f} s.",
        "",
        "*plain*: `infer_stiffness(points, band='none')`; *default*: `infer_stiffness(points)`, "
        f"the envelope by default; ratio = default / plain, the same wing, the medians of "
        f"{args.repeats} alternate runs of each. "
        "On the plain fit: the envelope by its default method (linearised, IPOPT on the "
        "stretches that need it) and by `method='ipopt'` (IPOPT on every stretch: the envelope "
        "as it was, bit for bit), their largest difference on the stretches inside [0.1, 0.9], "
        "and by how much the default's bounds lie inside IPOPT's there (0: nowhere). "
        "*tube model / IPOPT stretches*: how many stretches took the model with the tube "
        "(`Envelope.tubed`) and how many IPOPT.",
        "",
        *table,
        "",
        f"**Median ratio**: shared images {np.median(ph) if ph else float('nan'):.2f}x "
        f"({len(ph)} wings; quartiles {_q(ph, 25)} .. {_q(ph, 75)}, largest {_q(ph, 100)}; "
        f"the *Drosophila* photographs {np.median(dr) if dr else float('nan'):.2f}x), "
        f"synthetic margins {np.median(sy) if sy else float('nan'):.2f}x "
        f"({len(sy)} wings), all {np.median(ph + sy):.2f}x.",
        "",
    ]
    for k, v in cov.items():
        lines.append(
            f"Coverage of the truth's K_l (stretches inside [0.1, 0.9], synthetic margins), "
            f"{'linearised' if k == 'cover_lin' else 'IPOPT everywhere'}: {v.mean():.1%} of {v.size}."
        )
    lines.append("")
    if args.write:
        publish(lines, HERE / "inference_envelope_results.md")
    else:
        print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
