"""Synthetic populations of wings with envelopes, computed once and cached (for benchmarks/populations.py).

    python benchmarks/populations_wings.py [--null 40] [--treated 24] [--workers 2] [--cache DIR]
    python benchmarks/populations_wings.py --spread 0.4 --null 24 --treated 12   # wider shapes

``--spread`` sets the between-wing deviation amplitude (ln, default ``SPREAD``; the pointwise
sd of log10 kappa is about 0.52 x amplitude decade); a spread other than the default is cached
in its own subfolder ``spread_<amplitude>`` of the cache.

A population is one mean profile kappa_0(s) (``random_stiffness`` with a fixed seed, base 0.05,
amplitude 0.5) and, per wing, a smooth between-wing deviation of log kappa (``random_stiffness``
with amplitude ``SPREAD``, 4 modes: about 0.05 decade per s) and a level factor (log-normal,
``LEVEL`` in ln: the unknown pinch force F).  ``treated`` wings have kappa raised by a factor
(1.5 or 2) on the stretch [0.4, 0.6] L (edges smoothed over 0.01 L).  Each wing is
forward-solved (stable wing under load control), its margin shot by the independent
integrator, observed with Gaussian contour noise ``NOISE`` L per coordinate, and inferred with
``infer_stiffness(band="envelope")`` (l = 0.1 L).  ``one`` and ``one_x2`` wings (for the
common-profile check) have no between-wing deviation: the mean profile (raised 2x on
[0.4, 0.6] for ``one_x2``) times the level factor.  One JSON per wing in the cache folder
(resumable): the envelope, the wing's true K_l on the stretches and its group.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

SPREAD = 0.1
LEVEL = 0.1
NOISE = 3e-4
MEAN_SEED = 7
WINDOW = (0.4, 0.6)
EDGE = 0.01
CACHE = Path(os.environ.get("WINGOPT_POPULATIONS_CACHE", "/tmp/wingopt_populations"))


def mean_profile():
    from wingopt.studies.synthetic import random_stiffness

    return random_stiffness(np.random.default_rng(MEAN_SEED), base=0.05, amplitude=0.5)


def window(s):
    s = np.asarray(s, float)
    return 0.5 * (np.tanh((s - WINDOW[0]) / EDGE) - np.tanh((s - WINDOW[1]) / EDGE))


def wing_kappa(index: int, factor: float = 1.0, spread: float = SPREAD):
    """The kappa of wing ``index`` (its deviation and level from its own seed) raised by ``factor``."""
    from wingopt.model import Stiffness
    from wingopt.studies.synthetic import random_stiffness

    k0 = mean_profile()
    rng = np.random.default_rng([20261225, index])
    dev = random_stiffness(rng, base=1.0, amplitude=spread, modes=4)
    level = float(np.exp(rng.normal(0.0, LEVEL)))
    lf = np.log(float(factor))

    def f(s):
        return level * k0(s) * dev(s) * np.exp(lf * window(s))

    return Stiffness.from_function(f, name=f"population wing {index} x{factor:g}"), rng


def make(task):
    """One wing: (group, index, factor) -> a JSON-ready dict (or the reason it failed)."""
    group, index, factor = task[:3]
    spread = task[3] if len(task) > 3 else SPREAD
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    import wingopt
    from wingopt.inverse.envelope import harmonic_mean
    from wingopt.studies.synthetic import synthetic_margin

    t0 = time.perf_counter()
    kf, rng = wing_kappa(index, factor, 0.0 if group.startswith("one") else spread)
    shape = wingopt.solve(wingopt.Scene(stiffness=kf))
    if not shape.success or shape.branch != "wing":
        return {
            "group": group,
            "index": index,
            "factor": factor,
            "ok": False,
            "why": "no stable wing",
        }
    phi0 = float(np.arctan2(shape.y[1] - shape.y[0], shape.x[1] - shape.x[0]))
    xy, _ = synthetic_margin(kf, points=800, phi0_guess=phi0)
    noise_rng = np.random.default_rng([777, index, int(round(factor * 100))])
    pts = xy + noise_rng.normal(0.0, NOISE, xy.shape)
    est = wingopt.infer_stiffness(pts, band="envelope")
    env = est.envelope
    out = {
        "group": group,
        "index": index,
        "factor": factor,
        "spread": spread,
        "ok": bool(est.success and env is not None),
    }
    out["status"], out["message"] = est.status.name, est.message
    if env is not None:
        st = np.linspace(0, 1, 4001)
        out.update(
            env.record(),
            env_success=bool(env.success),
            truth=harmonic_mean(st, kf(st), env.s, env.length).tolist(),
        )
    out["seconds"] = time.perf_counter() - t0
    return out


def tasks(null: int, treated: int, one: int = 0, one_x2: int = 0, spread: float = SPREAD):
    out = [("null", i, 1.0) for i in range(null)]
    out += [("one", 3000 + i, 1.0) for i in range(one)]
    out += [("one_x2", 4000 + i, 2.0) for i in range(one_x2)]
    for j in range(treated):
        out.append(("x1.5", 1000 + j, 1.5))
        out.append(("x2", 2000 + j, 2.0))
    # interleave so that a run cut short has some of each
    out = sorted(out, key=lambda t: (t[1] % 1000, t[0]))
    return out if spread == SPREAD else [t + (spread,) for t in out]


def spread_cache(cache, spread: float) -> Path:
    """The cache folder of the wings with between-wing amplitude ``spread``."""
    cache = Path(cache)
    return cache if spread == SPREAD else cache / f"spread_{spread:g}"


def _run_one(task, cache):
    path = cache / f"{task[0]}_{task[1]}.json"
    if path.is_file():
        return task, "cached"
    try:
        res = make(task)
    except Exception as exc:  # a failed wing is reported, not fatal
        res = {
            "group": task[0],
            "index": task[1],
            "factor": task[2],
            "ok": False,
            "why": f"{type(exc).__name__}: {exc}",
        }
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(res))
    os.replace(tmp, path)
    return task, f"{res.get('seconds', float('nan')):.1f} s ok={res['ok']}"


def load(cache=CACHE):
    """The cached wings: a list of dicts (those with an envelope)."""
    cache = Path(cache)
    out = []
    for p in sorted(cache.glob("*.json")):
        d = json.loads(p.read_text())
        if d.get("ok"):
            out.append(d)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--null", type=int, default=40)
    ap.add_argument("--treated", type=int, default=24)
    ap.add_argument("--one", type=int, default=0, help="wings of the mean profile, factors only")
    ap.add_argument("--one-x2", type=int, default=0, help="the same, kappa x2 on [0.4, 0.6]")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--spread", type=float, default=SPREAD, help="between-wing amplitude (ln)")
    ap.add_argument("--cache", default=str(CACHE))
    a = ap.parse_args(argv)
    cache = spread_cache(a.cache, a.spread)
    cache.mkdir(parents=True, exist_ok=True)
    todo = tasks(a.null, a.treated, a.one, a.one_x2, a.spread)
    with ProcessPoolExecutor(a.workers) as pool:
        for task, what in pool.map(_run_one, todo, [cache] * len(todo)):
            print(task, what, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
