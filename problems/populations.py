"""Populations: do the shared wings share one stiffness profile, and where do the orders differ?

Every wing image of ``../shared/wings`` (``$WINGOPT_WINGS``; skipped cleanly when absent) is cut
to its margin (``load_margin``, automatic hinge) and inferred with its envelope
(``infer_stiffness(band="envelope")``, l = 0.1 L).  The envelopes are cached in
``OUT/envelopes.json`` (one entry per image, keyed by name, size and modification time), so a
rerun only infers new or changed images.  Groups: the 14 *Drosophila* photographs, the 3
mosquitoes, and the 3 masks of other orders (mayfly, bee, scorpionfly) -- ``group_of`` of
Fig. 8.  ``WINGOPT_SMALL=1`` takes 4 *Drosophila* and the mosquitoes only.

1. **Common profile** (:func:`wingopt.common_profile`): the 14 *Drosophila*, with per-wing
   factors (``profile=True``) and without; then all wings (across orders).
2. **Group comparison** (:func:`wingopt.compare_groups`, ``profile=True``, reference
   *Drosophila*): mosquitoes and the other orders against the *Drosophila*, per stretch in
   [0.1, 0.9], family-wise over the stretches of each comparison; a stretch is tested where at
   least 2 wings of each group identify it (the orders have 3 wings each).  The same with
   ``profile=False`` (levels of kappa / (F L^2)) in the summary.
3. **Domain structure** (:func:`wingopt.studies.domain_structure`): per wing, whether its
   envelope certifies stiffer anterior (0.1-0.4 L) and posterior (0.6-0.9 L) stretches than a
   distal one (0.4-0.6 L).
4. **False positives on real wings**: random 7 vs 7 splits of the 14 *Drosophila*.

Files: ``populations_common.csv``, ``populations_compare.csv``, ``populations_domains.csv``,
``populations_summary.json``, figures ``populations.png`` (the comparisons),
``populations_common.png`` (the *Drosophila* common profile) and ``populations_all.png``.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from problems import _problem_tools as pt
from problems.fig8_inference import group_of, short_name, wing_files
from wingopt.imaging.margin import load_margin
from wingopt.imaging.smoothing import IMAGE_MIN_WIDTH
from wingopt.inverse import infer_stiffness
from wingopt.inverse.envelope import Envelope
from wingopt.studies import (
    EnvelopeSet,
    common_profile,
    compare_groups,
    domain_structure,
    envelope_set,
)

NAME = "populations"
SEGMENTS = 0  # unused (the inference's own resolution); CLI symmetry
CACHE = "envelopes.json"
SPLITS = 200
MIN_COUNT = 2


def _key(path: Path) -> str:
    st = path.stat()
    return f"{path.name}:{st.st_size}:{int(st.st_mtime)}"


def infer_envelope(path) -> dict:
    """One image: its envelope as plain data (or the reason it has none)."""
    path = Path(path)
    t0 = time.perf_counter()
    out = {"name": path.name, "group": group_of(path.name), "key": _key(path)}
    try:
        pts, info = load_margin(path)
        mw = IMAGE_MIN_WIDTH if info["kind"] == "image" else 0.0
        est = infer_stiffness(pts, min_width=mw, band="envelope")
    except ValueError as exc:
        out.update(ok=False, message=str(exc))
        return out
    env = est.envelope
    out.update(
        ok=bool(est.success and env is not None), status=est.status.name, message=est.message
    )
    if env is not None:
        out.update(env.record())
    out["seconds"] = time.perf_counter() - t0
    return out


def envelopes(files, cache_path, workers=2) -> list[dict]:
    """The envelopes of ``files``, from the cache where the image is unchanged."""
    cache = {}
    if cache_path is not None and Path(cache_path).is_file():
        cache = {d["key"]: d for d in json.loads(Path(cache_path).read_text())}
    todo = [f for f in files if _key(f) not in cache]
    if todo:
        workers = max(1, min(int(workers), len(todo), os.cpu_count() or 1))
        if workers > 1:
            ctx = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(workers, mp_context=ctx) as pool:
                new = list(pool.map(infer_envelope, todo))
        else:
            new = [infer_envelope(f) for f in todo]
        cache.update({d["key"]: d for d in new})
        if cache_path is not None:
            Path(cache_path).parent.mkdir(parents=True, exist_ok=True)
            Path(cache_path).write_text(json.dumps(list(cache.values())))
    return [cache[_key(f)] for f in files]


def real_false_positives(es: EnvelopeSet, splits=SPLITS, seed=0) -> dict:
    """Rate of "any stretch significant" over random half splits of one group."""
    rng = np.random.default_rng(seed)
    out = {}
    half = es.n // 2
    for profile in (True, False):
        hits = 0
        for r in range(splits):
            idx = rng.permutation(es.n)[: 2 * half]
            c = compare_groups(
                es.subset(idx),
                ["A"] * half + ["B"] * half,
                profile=profile,
                permutations=999,
                seed=r,
            )
            hits += bool(c.significant.any())
        out[f"profile={profile}"] = hits / splits
    return out


def run(folder=None, out=None, workers: int = 2, splits: int = SPLITS) -> dict:
    """Infer (or read from the cache) every wing's envelope and answer the population questions."""
    folder = pt.wings_dir() if folder is None else Path(folder)
    files = wing_files(folder)
    if os.environ.get("WINGOPT_SMALL"):
        dros = [f for f in files if group_of(f.name) == "drosophila"][:4]
        files = dros + [f for f in files if group_of(f.name) == "mosquito"]
        splits = min(splits, 20)
    if not files:
        return {"skipped": f"no wing images at {folder} (set WINGOPT_WINGS)"}
    cache = None if out is None else Path(out) / CACHE
    found = [d for d in envelopes(files, cache, workers) if d.get("ok")]
    if not found:
        return {"skipped": f"no wing of {folder} has an envelope", "skip_reason": "no envelopes"}
    names = [d["name"] for d in found]
    groups = [d["group"] for d in found]
    es = envelope_set([Envelope.from_record(d) for d in found], names=names)
    dros = es.subset([i for i, g in enumerate(groups) if g == "drosophila"])
    res = {"skipped": None, "envelopes": es, "groups": groups, "raw": found, "common": {}}
    if dros.n >= 2:
        res["common"]["drosophila, profile"] = common_profile(dros, profile=True)
        res["common"]["drosophila, level"] = common_profile(dros, profile=False)
    res["common"]["all wings, profile"] = common_profile(es, profile=True)
    res["common"]["all wings, level"] = common_profile(es, profile=False)
    for g in ("mosquito", "other"):
        sub = es.subset([i for i, x in enumerate(groups) if x == g])
        if sub.n >= 2:
            res["common"][f"{g}, profile"] = common_profile(sub, profile=True)
    labels = [
        {"drosophila": "Drosophila", "mosquito": "mosquito", "other": "other orders"}[g]
        for g in groups
    ]
    res["compare"] = res["compare_level"] = None
    if "Drosophila" in labels and len(set(labels)) >= 2:
        # the orders have 3 wings each: a stretch is tested where 2 of them identify it
        kw = dict(reference="Drosophila", min_count=MIN_COUNT)
        res["compare"] = compare_groups(es, labels, profile=True, **kw)
        res["compare_level"] = compare_groups(es, labels, profile=False, **kw)
    res["domains"] = domain_structure(es)
    res["false_positives"] = real_false_positives(dros, splits) if dros.n >= 6 else {}
    return res


def _comparisons(c):
    if c is None:
        return []
    return list(c.comparisons.values()) if hasattr(c, "comparisons") else [c]


def save(res, out):
    out = pt.out_dir(out)
    rows = []
    for key, cp in res["common"].items():
        rows.append(
            {
                "wings": key,
                "n": len(cp.names),
                "spread": cp.spread,
                "fraction": cp.fraction,
                "members": " ".join(short_name(m) for m in cp.members),
                "status": cp.status.name,
                "departures": " ".join(
                    f"{short_name(d['name'])}@{d['s']:.2f}" for d in cp.departures
                ),
            }
        )
    paths = [pt.write_table_csv(out / f"{NAME}_common.csv", rows)]
    crow = [r for c in _comparisons(res["compare"]) for r in c.rows()]
    if crow:
        paths.append(pt.write_table_csv(out / f"{NAME}_compare.csv", crow))
    drow = res["domains"].rows()
    for r, g in zip(drow, res["groups"]):
        r["group"] = g
    paths.append(pt.write_table_csv(out / f"{NAME}_domains.csv", drow))
    summary = {
        "common": {
            k: {
                "spread": v.spread,
                "fraction": v.fraction,
                "members": len(v.members),
                "n": len(v.names),
            }
            for k, v in res["common"].items()
        },
        "compare": [c.message for c in _comparisons(res["compare"])],
        "compare_level": [c.message for c in _comparisons(res["compare_level"])],
        "domains_per_wing": res["domains"].rows(),
        "domains": res["domains"].message,
        "false_positives": res["false_positives"],
    }
    paths.append(pt.write_json(out / f"{NAME}_summary.json", summary))
    return paths


def plot(res, out):
    """The figures; returns the main one (the comparisons, else the common profile of all)."""
    out = pt.out_dir(out)
    path = out / f"{NAME}_all.png"
    res["common"]["all wings, profile"].plot(path)
    cp = res["common"].get("drosophila, profile")
    if cp is not None:
        cp.plot(
            out / f"{NAME}_common.png",
            title=f"{len(cp.names)} Drosophila: {len(cp.members)} share one profile (per-wing "
            f"factors) with no widening;\nall {len(cp.names)} share one within {cp.spread:.3f} "
            "decade",
        )
    if res["compare"] is not None:
        path = out / f"{NAME}.png"
        res["compare"].plot(
            path,
            title="Mosquitoes and other orders against Drosophila: profile=True (each wing's own "
            "level removed)",
        )
    return path


def _report(res):
    lines = []
    for k, cp in res["common"].items():
        lines.append(f"  common profile, {k}: {cp.message}")
    for c in _comparisons(res["compare"]):
        lines.append(f"  {c.message}")
    lines.append(f"  {res['domains'].message}")
    if res["false_positives"]:
        lines.append(
            "  random half splits of the Drosophila, rate of any stretch significant: "
            + ", ".join(f"{k} {float(v):.3f}" for k, v in res["false_positives"].items())
        )
    return lines


def _run(args):
    return run(out=args.out)


def main(argv=None) -> int:
    """Command line: run, write the CSVs and the figures, print a summary."""
    return pt.run_main(NAME, __doc__, SEGMENTS, argv, _run, save, plot, _report)


if __name__ == "__main__":
    raise SystemExit(main())
