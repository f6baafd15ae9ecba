#!/usr/bin/env python
"""Forward-solver benchmark: wingopt against solve_bvp, solve_ivp shooting and the paper's Euler shooting.

Run ``python benchmarks/forward.py`` (about 2 minutes) or ``--quick``.  It prints one markdown
table set, writes it to ``benchmarks/forward_results.md`` and plots the error-time fronts to
``benchmarks/forward_front.png``.

Problems (pinned-pinned, F = 1, load control): the asymmetric smooth kappa, the step profile
(jumps, smoothness 0) and the uniform elastica kappa = 0.06.  Every method is scored by its max
node position error against ``reference.shoot(rtol=1e-13, atol=1e-14)``.

wingopt families: ``midpoint`` (IPOPT, N segments), ``richardson`` (``scheme="richardson"``),
``tolerance`` (``solve(scene, tolerance=e)`` with the default backend: exact discrete branch search
and Newton on the analytic KKT system, no solver build) and ``tolerance (IPOPT)`` (the same
accuracy-driven solve with ``SolverOptions(backend="ipopt")``: every level by IPOPT).

Timings
-------
- *first solve*: a cold call.  ``wingopt.clear_caches()`` runs first (built NLPs, multi-level NLPs,
  stiffness samples), so any NLP build and the branch search are included.  Peers start from what they would
  get without help (solve_bvp: its generic
  uniform-elastica arc; shooting: its own scan on phi(0)).  Best of ``repeats`` calls (the machine
  is shared; the minimum is the least disturbed measurement).
- *warm step*: the mean time per step of a load sweep F -> F + 0.003, each step started from the
  previous solution (wingopt: ``initial=previous``; solve_bvp: ``guess=previous`` on the previous
  final mesh size; the shooting peers restart their own scan with the previous phi(0) as hint).
  The warm error is measured at the last F of the sweep.
- *matched accuracy*: each method's (error, time) points form a front; it is interpolated in
  log-log at 1e-4, 1e-7 and 1e-10.  A method whose cheapest point is already more accurate than the
  target is charged that point's time; a target beyond a method's most accurate point is "n/r".
"""

from __future__ import annotations

import argparse
import gc
import logging
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

import wingopt  # noqa: E402
import wingopt.solvers.ipopt  # noqa: E402
from benchmarks._report import machine_reference, md_table  # noqa: E402
from wingopt import profiles  # noqa: E402
from wingopt import references as ref  # noqa: E402
from wingopt.threads import limited  # noqa: E402

log = logging.getLogger("benchmarks.forward")
HERE = Path(__file__).resolve().parent
TARGETS = (1e-4, 1e-7, 1e-10)
FRESH_TARGETS = (
    1e-3,
    1e-4,
    1e-5,
    1e-6,
    1e-7,
    1e-8,
    1e-9,
    1e-10,
)  # every decade from 1e-3 to 1e-10
#: the held-out kappa of the fresh-process first solves (never used to calibrate the N rule)
HELD_OUT = "wingopt.Stiffness.gaussian_bumps(0.035, [(0.07, 0.3, 0.12), (0.05, 0.72, 0.09)])"
DF = 0.003  # load step of the sweeps (100 steps: F = 1 .. 1.3)
#: fresh-process first and repeat solves: solve_bvp time / wingopt time at least this
GOAL_RATIO = 5.0
#: fresh processes per method and setting (the fastest counts: on a shared machine the least
#: disturbed; 7 left the ratio moving by 1.5x between runs of solve_bvp's time alone)
FRESH_REPEATS = 15


# ----------------------------------------------------------------------------- helpers
def clear_cache():
    wingopt.clear_caches()  # built NLPs, multi-level NLPs and stiffness samples


def best_time(fn, repeats, cold=False, budget=0.4):
    """(result of the last call, min wall time); stop repeating once a call takes > budget s."""
    best, out = math.inf, None
    for _ in range(max(1, repeats)):
        if cold:
            clear_cache()
        gc.collect()  # like timeit: no collector pauses inside the timed call
        gc.disable()
        try:
            t0 = time.perf_counter()
            out = fn()
            dt = time.perf_counter() - t0
        finally:
            gc.enable()
        best = min(best, dt)
        if dt > budget:
            break
    return out, best


def shape_error(sh, R) -> float:
    """Max node position error of a wingopt Shape or a peer ReferenceSolution."""
    x, y, _ = R.sample(np.asarray(sh.s, float))
    return float(np.max(np.hypot(np.asarray(sh.x) - x, np.asarray(sh.y) - y)))


def bvp_mesh(sol) -> int:
    """solve_bvp's final mesh of a previous bvp_peer result (50 for any other start)."""
    return getattr(sol, "mesh_size", None) or 50


def reference(stiffness, force):
    """Tight shooting on the equilibrium wingopt reports as the stable wing (phi(0) seeded from it).

    Unseeded, the shooting picks the first wing root of its scan, which for the step profile is a
    saddle (phi(0) = 1.74 against the stable, self-crossing wing at 2.57).
    """
    seed = wingopt.solve(wingopt.Scene(stiffness=stiffness, force=force), segments=800)
    sol = ref.shoot(
        stiffness, force=force, rtol=1e-13, atol=1e-14, guess={"phi0": float(seed.phi[0])}
    )
    if not sol.success:
        raise RuntimeError(f"reference did not converge: {sol.message}")
    return sol


def front_time(points, target):
    """Time to reach max error <= target on the lower front of (error, time) points (log-log)."""
    pts = sorted((e, t) for e, t in points if np.isfinite(e) and e > 0)
    if not pts:
        return math.nan
    front = []  # errors decreasing, times increasing
    for e, t in sorted(pts, key=lambda p: p[1]):
        if not front or e < front[-1][0]:
            front.append((e, t))
    if target >= front[0][0]:
        return front[0][1]
    if target < front[-1][0]:
        return math.nan
    for (e0, t0), (e1, t1) in zip(front[:-1], front[1:]):
        if e1 <= target <= e0:
            w = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp((1 - w) * math.log(t0) + w * math.log(t1))
    return math.nan


def fmt_t(t):
    if not np.isfinite(t):
        return "n/r"
    return f"{t * 1e3:.3g} ms" if t < 1 else f"{t:.3g} s"


def fmt_r(r):
    return "n/r" if not np.isfinite(r) else f"{r:.2g}x"


# ----------------------------------------------------------------------------- methods
class Method:
    """One method at one setting: a cold solve, and a warm solve from the previous solution."""

    def __init__(self, family, label, cold, warm, key):
        self.family, self.label, self.cold, self.warm, self.key = family, label, cold, warm, key


def methods_for(scene, quick):
    K = scene.stiffness
    out = []
    Ns = [50, 100, 200, 400, 800] if quick else [50, 100, 200, 400, 800, 1600]
    for n in Ns:
        out.append(
            Method(
                "wingopt midpoint",
                f"N={n}",
                lambda F, n=n: wingopt.solve(scene.replace(force=F), segments=n),
                lambda F, prev, n=n: wingopt.solve(
                    scene.replace(force=F), segments=n, initial=prev
                ),
                n,
            )
        )
    for n in [16, 32, 64] if quick else [16, 32, 64, 128, 256]:
        out.append(
            Method(
                "wingopt richardson",
                f"N={n}",
                lambda F, n=n: wingopt.solve(
                    scene.replace(force=F), segments=n, scheme="richardson"
                ),
                lambda F, prev, n=n: wingopt.solve(
                    scene.replace(force=F), segments=n, scheme="richardson", initial=prev
                ),
                n,
            )
        )
    tols = (
        [1e-3, 1e-4, 1e-7, 1e-10]
        if quick
        else [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11]
    )
    if K.breakpoints:  # Richardson degrades to second order at jumps: 1e-9 takes ~3 s already
        tols = [t for t in tols if t >= 1e-8]
    for tol in tols:
        out.append(
            Method(
                "wingopt tolerance",
                f"tol={tol:g}",
                lambda F, tol=tol: wingopt.solve(scene.replace(force=F), tolerance=tol),
                lambda F, prev, tol=tol: wingopt.solve(
                    scene.replace(force=F), tolerance=tol, initial=prev
                ),
                tol,
            )
        )
    ipopt = wingopt.SolverOptions(backend="ipopt")
    for tol in [1e-4, 1e-7] if quick else [1e-3, 1e-4, 1e-7, 1e-10]:
        if K.breakpoints and tol < 1e-8:
            continue
        out.append(
            Method(
                "wingopt tolerance (IPOPT)",
                f"tol={tol:g}",
                lambda F, tol=tol: wingopt.solve(
                    scene.replace(force=F), tolerance=tol, options=ipopt
                ),
                lambda F, prev, tol=tol: wingopt.solve(
                    scene.replace(force=F), tolerance=tol, initial=prev, options=ipopt
                ),
                tol,
            )
        )
    for tol in (
        [1e-3, 1e-5, 1e-7, 1e-9] if quick else [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10]
    ):
        out.append(
            Method(
                "solve_bvp",
                f"tol={tol:g}",
                lambda F, tol=tol: ref.bvp_peer(K, F, tol=tol),
                lambda F, prev, tol=tol: ref.bvp_peer(
                    K, F, tol=tol, guess=prev, nodes=bvp_mesh(prev)
                ),
                tol,
            )
        )
    for rtol in [1e-5, 1e-8, 1e-11] if quick else [1e-4, 1e-6, 1e-8, 1e-10, 1e-12]:
        out.append(
            Method(
                "solve_ivp shooting",
                f"rtol={rtol:g}",
                lambda F, rtol=rtol: ref.shoot(K, force=F, rtol=rtol, atol=rtol / 10),
                lambda F, prev, rtol=rtol: ref.shoot(
                    K, force=F, rtol=rtol, atol=rtol / 10, guess={"phi0": prev.phi0}
                ),
                rtol,
            )
        )
    for steps in [250, 1000] if quick else [250, 1000, 4000]:
        out.append(
            Method(
                "Euler shooting (paper)",
                f"steps={steps}",
                lambda F, steps=steps: ref.euler_shooting(K, F, steps=steps),
                lambda F, prev, steps=steps: ref.euler_shooting(
                    K, F, steps=steps, phi0_hint=prev.phi0
                ),
                steps,
            )
        )
    return out


def converged(sol):
    return bool(getattr(sol, "success", False))


def run_problem(name, scene, quick, warm_steps, repeats):
    log.info("problem %s: references", name)
    R0 = reference(scene.stiffness, scene.force)
    F_end = scene.force + warm_steps * DF
    R1 = reference(scene.stiffness, F_end)
    R1_short = reference(scene.stiffness, scene.force + DF)
    rows = []
    for m in methods_for(scene, quick):
        t_start = time.perf_counter()
        sol, t_cold = best_time(lambda: m.cold(scene.force), repeats, cold=True)
        err = shape_error(sol, R0)
        ok = converged(sol)
        # warm: re-solve and a short load sweep from the cold solution (warm NLP cache)
        prev, t_sum, w_ok = sol, 0.0, ok
        F = scene.force
        for _ in range(
            1 if "shooting" in m.family else warm_steps
        ):  # the shooting peers re-scan anyway
            F += DF
            t0 = time.perf_counter()
            prev = m.warm(F, prev)
            t_sum += time.perf_counter() - t0
            w_ok = w_ok and converged(prev)
        werr = shape_error(prev, R1_short if "shooting" in m.family else R1)
        n_w = 1 if "shooting" in m.family else warm_steps
        rows.append(
            dict(
                family=m.family,
                label=m.label,
                key=m.key,
                err=err,
                t_cold=t_cold,
                ok=ok,
                werr=werr,
                t_warm=t_sum / n_w,
                w_ok=w_ok,
            )
        )
        log.info(
            "%-10s %-24s %-11s err %.2e cold %8.2f ms | warm err %.2e %7.2f ms/step  (%.1f s)",
            name,
            m.family,
            m.label,
            err,
            1e3 * t_cold,
            werr,
            1e3 * t_sum / n_w,
            time.perf_counter() - t_start,
        )
    return rows


# ----------------------------------------------------------------------------- headline sweeps
def headline_sweeps(scene, quick):
    """100-step load sweeps on the asymmetric kappa: wingopt tolerance solves and solve_bvp."""
    steps = 30 if quick else 100
    K = scene.stiffness
    R_end = {}
    out = []

    def ref_at(k):
        F = scene.force + k * DF
        if k not in R_end:
            R_end[k] = reference(K, F)
        return R_end[k]

    configs = [("wingopt tolerance", f"tol={t:g}", t) for t in TARGETS]
    configs += [("wingopt midpoint", "N=400", 400)]
    configs += [("solve_bvp", f"tol={t:g}", t) for t in TARGETS]
    for family, label, key in configs:
        n_steps = steps
        if family == "solve_bvp" and key <= 1e-10:
            n_steps = min(steps, 10 if quick else 25)  # ~0.4 s per step
        if family == "wingopt tolerance":
            first = wingopt.solve(scene, tolerance=key)
            step = lambda F, prev, key=key: wingopt.solve(
                scene.replace(force=F), tolerance=key, initial=prev
            )
            resolve = lambda prev, key=key: wingopt.solve(scene, tolerance=key, initial=prev)
        elif family == "wingopt midpoint":
            first = wingopt.solve(scene, segments=key)
            step = lambda F, prev, key=key: wingopt.solve(
                scene.replace(force=F), segments=key, initial=prev
            )
            resolve = lambda prev, key=key: wingopt.solve(scene, segments=key, initial=prev)
        else:
            first = ref.bvp_peer(K, scene.force, tol=key)
            step = lambda F, prev, key=key: ref.bvp_peer(
                K, F, tol=key, guess=prev, nodes=bvp_mesh(prev)
            )
            resolve = lambda prev, key=key: ref.bvp_peer(
                K, scene.force, tol=key, guess=prev, nodes=bvp_mesh(prev)
            )
        _, t_resolve = best_time(lambda: resolve(first), 5)
        prev, times, ok, worst = first, [], True, 0.0
        F = scene.force
        for k in range(1, n_steps + 1):
            F += DF
            t0 = time.perf_counter()
            prev = step(F, prev)
            times.append(time.perf_counter() - t0)
            ok = ok and converged(prev)
            if k in (n_steps // 2, n_steps):
                worst = max(worst, shape_error(prev, ref_at(k)))
        out.append(
            dict(
                family=family,
                label=label,
                key=key,
                steps=n_steps,
                t_resolve=t_resolve,
                t_step=float(np.mean(times)),
                t_step_med=float(np.median(times)),
                ok=ok,
                err=worst,
            )
        )
        log.info(
            "sweep %-18s %-10s %3d steps: %.2f ms/step (median %.2f), re-solve %.2f ms, err %.2e, ok=%s",
            family,
            label,
            n_steps,
            1e3 * np.mean(times),
            1e3 * np.median(times),
            1e3 * t_resolve,
            worst,
            ok,
        )
    return out


# ----------------------------------------------------------------------------- pressure term and options
def pressure_cost(scene, quick):
    """The lifted model with the pressure term at p = 0 against the p = 0 angle model."""
    import casadi as ca

    from wingopt.discretisation.midpoint import joint_stiffness, pack
    from wingopt.forward.assemble import make_shape, model_spec
    from wingopt.solvers.ipopt import MarginNLP
    from wingopt.solvers.options import SolverOptions

    nd = scene.nondimensional()
    rows = []
    for n in [200, 800] if quick else [200, 800, 1600]:
        base = wingopt.solve(scene, segments=n)
        kj = joint_stiffness(nd, n)
        p_same, p_step = pack(nd, kj), pack(nd, kj, force=nd.force + DF)
        res = {}
        for tag, with_p in (
            ("angles (no pressure term)", False),
            ("lifted, pressure term at p = 0", True),
        ):
            spec = model_spec(nd, n, pressure_term=with_p)
            t0 = time.perf_counter()
            nlp = MarginNLP(spec, SolverOptions())
            t_build = time.perf_counter() - t0
            raw, t_step = best_time(lambda: nlp.solve(base.segment_angle, p_step), 5)
            _, t_same = best_time(lambda: nlp.solve(base.segment_angle, p_same), 5)
            if n <= 1500:
                _, t_stab = best_time(lambda: nlp.stability(raw), 3)
            else:
                t_stab = math.nan
            sh = make_shape(raw, nd, scene.replace(force=nd.force + DF), kj, stability=False)
            res[tag] = sh
            rows.append(
                dict(
                    n=n,
                    model=tag,
                    n_w=nlp.n_w,
                    build=t_build,
                    step=t_step,
                    same=t_same,
                    stab=t_stab,
                    iters=raw.nit,
                )
            )
        a, b = res.values()
        rows[-1]["diff"] = float(np.max(np.hypot(a.x - b.x, a.y - b.y)))
        rows[-2]["diff"] = 0.0
    # CasADi / IPOPT options on the p = 0 model
    n = 400
    base = wingopt.solve(scene, segments=n)
    spec = model_spec(nd, n)
    kin_nlp = wingopt.solvers.ipopt.get_nlp(spec)
    nlp_def = {"x": kin_nlp._kin.w, "p": kin_nlp._par.vector, "f": kin_nlp._f, "g": kin_nlp._g}
    kj = joint_stiffness(nd, n)
    p_step = pack(nd, kj, force=nd.force + DF)
    opts = SolverOptions().ipopt()
    variants = [
        ("expand=True (default)", dict(expand=True)),
        ("expand=False", dict(expand=False)),
        ("nlp_scaling_method=none", dict(expand=True, **{"ipopt.nlp_scaling_method": "none"})),
        ("calc_lam_p=False", dict(expand=True, calc_lam_p=False)),
        ("ipopt.tol=1e-10", dict(expand=True, **{"ipopt.tol": 1e-10})),
    ]
    if (
        not quick
    ):  # code generation: CasADi writes C for every NLP function and compiles it with gcc
        variants.append(
            (
                "jit=True (C code generation, gcc -O2)",
                dict(
                    expand=True,
                    jit=True,
                    compiler="shell",
                    jit_options={"flags": ["-O2"], "verbose": False},
                ),
            )
        )
    orows = []
    for tag, extra in variants:
        t0 = time.perf_counter()
        try:
            S = ca.nlpsol("bench", "ipopt", nlp_def, dict(opts, **extra))
        except RuntimeError as exc:  # no C compiler on this machine
            log.warning("option %s unavailable: %s", tag, str(exc).splitlines()[0])
            continue
        t_build = time.perf_counter() - t0
        _, t_call = best_time(lambda: S(x0=base.segment_angle, p=p_step, lbg=0, ubg=0), 7)
        orows.append(
            dict(option=tag, build=t_build, call=t_call, iters=int(S.stats()["iter_count"]))
        )
    # the same warm step without IPOPT: Newton on the analytic KKT system (what tolerance solves use)
    from wingopt.solvers import newton

    raws, t_newton = best_time(
        lambda: newton.solve_levels([spec], [base.segment_angle], [p_step]), 7
    )
    diff = float(np.max(np.abs(raws[0].theta - kin_nlp.solve(base.segment_angle, p_step).theta)))
    orows.append(
        dict(
            option=f"no IPOPT: wingopt.solvers.newton (angles differ from IPOPT's by {diff:.0e})",
            build=0.0,
            call=t_newton,
            iters=raws[0].nit,
        )
    )
    return rows, orows


# ----------------------------------------------------------------------------- fresh-process first solves
FRESH_SCRIPT = r"""
import gc, json, sys, time
import numpy as np
import wingopt
from wingopt import references as ref
tol, r = float(sys.argv[1]), int(sys.argv[2])
base = {held}
if sys.argv[3] == "wingopt":
    k = base           # a new process: never solved before
    wingopt.clear_caches()
    gc.collect(); gc.disable()
    t0 = time.perf_counter()
    sh = wingopt.solve(wingopt.Scene(stiffness=k), tolerance=tol)
    t = time.perf_counter() - t0
    gc.enable()
    t1 = time.perf_counter()
    again = wingopt.solve(wingopt.Scene(stiffness=k), tolerance=tol, initial=sh)
    t_re = time.perf_counter() - t1
    out = dict(t=t, t_re=t_re, s=sh.s.tolist(), x=sh.x.tolist(), y=sh.y.tolist(), est=sh.error_estimate,
               N=sh.segments, stable=bool(sh.stable))
else:
    k = base
    # solve_bvp imports scipy.interpolate on its first call; import wingopt no longer loads it, so it is
    # loaded here, before the clock starts, as for the runs before that change (the peer pays no import)
    import scipy.interpolate  # noqa: F401
    gc.collect(); gc.disable()
    t0 = time.perf_counter()
    b = ref.bvp_peer(k, 1.0, tol=tol)
    t = time.perf_counter() - t0
    gc.enable()
    t1 = time.perf_counter()
    again = ref.bvp_peer(k, 1.0, tol=tol, guess=b, nodes=b.mesh_size)
    t_re = time.perf_counter() - t1
    s = np.linspace(0, 1, 401)
    x, y, _ = b.sample(s)
    out = dict(t=t, t_re=t_re, s=s.tolist(), x=x.tolist(), y=y.tolist())
print(json.dumps(out))
"""


def fresh_first_solves(quick):
    """First solves in fresh processes (``import wingopt``, ``clear_caches()``, one solve) on the held-out
    kappa: wingopt ``solve(tolerance=e)`` against the fastest solve_bvp (also a fresh process) at least as
    accurate; min over a few processes each, the runs interleaved round by round.  Repeat solve: the same
    scene again from the result."""
    import json
    import subprocess

    script = FRESH_SCRIPT.replace("{held}", HELD_OUT)
    K = eval(HELD_OUT, {"wingopt": wingopt})
    seed = wingopt.solve(wingopt.Scene(stiffness=K), segments=800)
    R = ref.shoot(K, force=1.0, rtol=1e-13, atol=1e-14, guess={"phi0": float(seed.phi[0])})
    reps = 3 if quick else FRESH_REPEATS

    def one(tol, r, who):
        got = subprocess.run(
            [sys.executable, "-c", script, repr(tol), str(r), who],
            capture_output=True,
            text=True,
            cwd=str(ROOT),
            check=False,
        )
        if got.returncode != 0:
            log.warning("fresh %s at %g failed: %s", who, tol, got.stderr.strip().splitlines()[-1:])
            return None
        return json.loads(got.stdout.strip().splitlines()[-1])

    # every round runs every method and setting once, so a drift of the machine's load hits all alike
    jobs = [("bvp", t) for t in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)] + [
        ("wingopt", e) for e in FRESH_TARGETS
    ]
    runs = {job: [] for job in jobs}
    for r in range(reps):
        for who, tol in jobs:
            d = one(tol, r, who)
            if d is not None:
                runs[(who, tol)].append(d)

    def best(who, tol):
        got = runs[(who, tol)]
        if not got:
            return dict(t=math.nan, t_re=math.nan, err=math.nan, est=math.nan, N=0, stable=False)
        out = dict(min(got, key=lambda d: d["t"]), t_re=min(d["t_re"] for d in got))
        x, y, _ = R.sample(np.asarray(out["s"]))
        out["err"] = float(np.max(np.hypot(np.asarray(out["x"]) - x, np.asarray(out["y"]) - y)))
        return out

    bvp = {tol: best(who, tol) for who, tol in jobs if who == "bvp"}
    rows = []
    for e in FRESH_TARGETS:
        w = best("wingopt", e)
        fast = [(b["t"], b["t_re"], b["err"], t) for t, b in bvp.items() if b["err"] <= e]
        tb, tb_re, eb, tolb = min(fast) if fast else (math.nan, math.nan, math.nan, math.nan)
        rows.append(
            dict(
                target=e,
                t=w["t"],
                t_re=w["t_re"],
                err=w["err"],
                est=w["est"],
                N=w["N"],
                stable=w["stable"],
                t_bvp=tb,
                t_bvp_re=tb_re,
                err_bvp=eb,
                tol_bvp=tolb,
            )
        )
        log.info(
            "fresh %.0e: wingopt %.2f ms (err %.1e, N=%d) solve_bvp %.2f ms (tol %g, err %.1e)",
            e,
            1e3 * w["t"],
            w["err"],
            w["N"],
            1e3 * tb,
            tolb,
            eb,
        )
    return rows


FRESH_PHASES_SCRIPT = r"""
import json, sys, time
import wingopt
from wingopt.forward import accuracy as acc
from wingopt.forward import tolerance_plan as plan
from wingopt.solvers import newton
T = {}
def wrap(owner, name, label):
    f = getattr(owner, name)
    def timed(*a, **k):
        t0 = time.perf_counter()
        try:
            return f(*a, **k)
        finally:
            T[label] = T.get(label, 0.0) + time.perf_counter() - t0
    setattr(owner, name, timed)
for owner, name, label in [(plan, "planned_segments", "N plan (kappa_min on 65 points)"),
                           (acc, "scene_joint_stiffness", "kappa at the joints of every level (one evaluation)"),
                           (acc, "scan_single_wing", "coarse branch scan (358 angles, N >= 16)"),
                           (acc, "scan_stable_wing", "branch scan on N >= 32 + classification"),
                           (newton.PinnedLevels, "__init__", "Newton set-up (stacked levels)"),
                           (newton.PinnedLevels, "solve", "Newton iterations (all four levels at once)"),
                           (acc._LeanLevels, "__init__", "level values (nodes, angles, scalars, labels)"),
                           (acc, "_lean_estimate", "Richardson R2 and the sharp estimate"),
                           (newton.PinnedLevels, "finest_inertia", "stability of the finest level"),
                           (acc, "crosses_itself", "self-intersection test"),
                           (acc, "residuals", "residual checks of the finest level")]:
    wrap(owner, name, label)
k = {held}
wingopt.clear_caches()
t0 = time.perf_counter()
sh = wingopt.solve(wingopt.Scene(stiffness=k), tolerance=float(sys.argv[1]))
T["total"] = time.perf_counter() - t0
print(json.dumps(T))
"""


def fresh_first_solve_phases(tol=1e-4, reps=5):
    """Where the first solve of a fresh process goes: perf_counter around each stage of the lean path
    (the first call after ``import wingopt``), from the process with the median total of ``reps``."""
    import json
    import subprocess

    script = FRESH_PHASES_SCRIPT.replace("{held}", HELD_OUT)
    runs = []
    for _ in range(reps):
        got = subprocess.run(
            [sys.executable, "-c", script, repr(tol)],
            capture_output=True,
            text=True,
            cwd=str(ROOT),
            check=False,
        )
        if got.returncode == 0:
            runs.append(json.loads(got.stdout.strip().splitlines()[-1]))
    if not runs:
        return [], math.nan
    # the process with the median total (a preempted process does not set the table; its stages add up)
    med = sorted(runs, key=lambda r: r["total"])[len(runs) // 2]
    total = med["total"]
    rows = [
        [label, fmt_t(t), f"{100 * t / total:.0f} %"]
        for label, t in med.items()
        if label != "total"
    ]
    rest = total - sum(t for label, t in med.items() if label != "total")
    rows.append(
        [
            "the rest (dispatch, tolerance plan, starts, one Shape)",
            fmt_t(rest),
            f"{100 * rest / total:.0f} %",
        ]
    )
    return rows, total


def first_solve_profile(top=14):
    """cProfile of 20 first solves at 1e-4 on fresh kappas (clear_caches before each): where the time goes."""
    import cProfile
    import io
    import pstats

    pr = cProfile.Profile()
    t_plain = []
    for r in range(20):
        k = wingopt.Stiffness.gaussian_bumps(
            0.035 * (1 + 1e-4 * r), [(0.07, 0.3, 0.12), (0.05, 0.72, 0.09)]
        )
        clear_cache()
        t0 = time.perf_counter()
        wingopt.solve(wingopt.Scene(stiffness=k), tolerance=1e-4)
        t_plain.append(time.perf_counter() - t0)
        clear_cache()
        pr.enable()
        wingopt.solve(wingopt.Scene(stiffness=k), tolerance=1e-4)
        pr.disable()
    buf = io.StringIO()
    st = pstats.Stats(pr, stream=buf)
    st.sort_stats("tottime")
    rows = []
    for (fn, line, name), (_cc, nc, tt, ct, _) in sorted(
        st.stats.items(), key=lambda kv: -kv[1][2]
    )[:top]:
        short = fn.split("site-packages/")[-1].split("/work/main/")[-1]
        rows.append(
            [
                f"`{short}:{line}({name})`",
                f"{nc / 20:.1f}",
                f"{tt / 20 * 1e3:.3f} ms",
                f"{ct / 20 * 1e3:.3f} ms",
            ]
        )
    return rows, float(np.min(t_plain)), float(np.median(t_plain))


def machine() -> str:
    """The CPU model and the number of cores, for the report."""
    import os

    model = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores, shared"


def load_average() -> str:
    try:
        return Path("/proc/loadavg").read_text().split()[0]
    except OSError:
        return "n/a"


# ----------------------------------------------------------------------------- report
def matched_table(all_rows, kind):
    """Rows: problem x target; columns: wingopt tolerance time and the ratio of each peer to it."""
    peers = ["solve_bvp", "solve_ivp shooting", "Euler shooting (paper)"]
    own = [
        "wingopt tolerance",
        "wingopt tolerance (IPOPT)",
        "wingopt richardson",
        "wingopt midpoint",
    ]
    ek, tk = ("err", "t_cold") if kind == "first" else ("werr", "t_warm")
    lines = [
        "| problem | max error | "
        + " | ".join(f"{f}" for f in own)
        + " | "
        + " | ".join(f"{p} (ratio)" for p in peers)
        + " |",
        "|---" * (2 + len(own) + len(peers)) + "|",
    ]
    ratios = {}
    for prob, rows in all_rows.items():
        for target in TARGETS:
            fam_t = {}
            for fam in own + peers:
                pts = [
                    (r[ek], r[tk])
                    for r in rows
                    if r["family"] == fam and (r["ok"] if kind == "first" else r["w_ok"])
                ]
                fam_t[fam] = front_time(pts, target)
            w = fam_t["wingopt tolerance"]
            cells = [fmt_t(fam_t[f]) for f in own]
            for p in peers:
                r = fam_t[p] / w if np.isfinite(w) and np.isfinite(fam_t[p]) else math.nan
                ratios[(prob, target, p)] = r
                cells.append(f"{fmt_t(fam_t[p])} ({fmt_r(r)})")
            lines.append(f"| {prob} | {target:.0e} | " + " | ".join(cells) + " |")
    return lines, ratios


def raw_table(all_rows):
    lines = [
        "| problem | method | setting | max error (first) | first solve | max error (warm) | warm step |",
        "|---|---|---|---|---|---|---|",
    ]
    for prob, rows in all_rows.items():
        for r in rows:
            flag = "" if r["ok"] else " (not converged)"
            flag += (
                " (another equilibrium)" if r["err"] > 1e-2 and "Euler" not in r["family"] else ""
            )
            wflag = "" if r["w_ok"] else " (not converged)"
            lines.append(
                f"| {prob} | {r['family']} | {r['label']} | {r['err']:.2e}{flag} | {fmt_t(r['t_cold'])} | "
                f"{r['werr']:.2e}{wflag} | {fmt_t(r['t_warm'])} |"
            )
    return lines


def targets_table(all_rows, sweeps):
    rows = all_rows["asymmetric"]
    bvp_first = [(r["err"], r["t_cold"]) for r in rows if r["family"] == "solve_bvp" and r["ok"]]
    lines = [
        "| target | wingopt `solve(tolerance=e)` first solve (error) | solve_bvp first solve at error e | "
        "first: faster? | wingopt re-solve / sweep step | solve_bvp re-solve / sweep step (tol=e; its error) | "
        "sweep ratio | warm: >= 3x? |",
        "|---|---|---|---|---|---|---|---|",
    ]
    verdict = {}
    for e in TARGETS:
        w = next(r for r in rows if r["family"] == "wingopt tolerance" and r["key"] == e)
        tb = front_time(bvp_first, e)
        first_ok = np.isfinite(tb) and w["t_cold"] <= tb
        sw = next(s for s in sweeps if s["family"] == "wingopt tolerance" and s["key"] == e)
        sb = next(s for s in sweeps if s["family"] == "solve_bvp" and s["key"] == e)
        ratio = sb["t_step"] / sw["t_step"]
        ratio_re = sb["t_resolve"] / sw["t_resolve"]
        warm_ok = ratio >= 3 and ratio_re >= 3 and sw["err"] <= max(sb["err"], e)
        verdict[e] = (
            first_ok,
            warm_ok,
            tb / w["t_cold"] if np.isfinite(tb) else math.nan,
            ratio_re,
            ratio,
        )
        lines.append(
            f"| {e:.0e} | {fmt_t(w['t_cold'])} ({w['err']:.1e}) | {fmt_t(tb)} | "
            f"{'yes' if first_ok else 'NO'} ({fmt_r(tb / w['t_cold'])}) | "
            f"{fmt_t(sw['t_resolve'])} / {fmt_t(sw['t_step'])} ({sw['err']:.1e}) | "
            f"{fmt_t(sb['t_resolve'])} / {fmt_t(sb['t_step'])} ({sb['err']:.1e}, {sb['steps']} steps) | "
            f"{fmt_r(ratio_re)} / {fmt_r(ratio)} | {'yes' if warm_ok else 'NO'} |"
        )
    return lines, verdict


def plot(all_rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    styles = {
        "wingopt midpoint": ("C0", "o-"),
        "wingopt richardson": ("C1", "s-"),
        "wingopt tolerance": ("C3", "D-"),
        "wingopt tolerance (IPOPT)": ("C5", "d:"),
        "solve_bvp": ("C2", "^--"),
        "solve_ivp shooting": ("C4", "v--"),
        "Euler shooting (paper)": ("C7", "x:"),
    }
    probs = list(all_rows)
    fig, axes = plt.subplots(2, len(probs), figsize=(5.2 * len(probs), 8.5), squeeze=False)
    for j, prob in enumerate(probs):
        for i, (ek, tk, title) in enumerate(
            (
                ("err", "t_cold", "first solve (build incl.)"),
                ("werr", "t_warm", "warm step of a load sweep"),
            )
        ):
            ax = axes[i, j]
            for fam, (c, st) in styles.items():
                pts = sorted((r[tk], r[ek]) for r in all_rows[prob] if r["family"] == fam)
                if pts:
                    t, e = zip(*pts)
                    ax.loglog(np.array(t) * 1e3, np.maximum(e, 1e-16), st, color=c, label=fam, ms=4)
            for e in TARGETS:
                ax.axhline(e, color="0.8", lw=0.8, zorder=0)
            ax.set_title(f"{prob}: {title}", fontsize=10)
            ax.set_xlabel("time [ms]")
            ax.set_ylabel("max node position error")
            ax.grid(True, which="major", alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


@limited
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--quick", action="store_true", help="fewer settings and shorter sweeps (~30 s)"
    )
    ap.add_argument("--out", default=str(HERE / "forward_results.md"))
    ap.add_argument("--plot", default=str(HERE / "forward_front.png"))
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s", stream=sys.stderr)
    logging.getLogger("wingopt").setLevel(logging.ERROR)
    t_all = time.perf_counter()
    ref_start = machine_reference()
    load_start = load_average()
    load_fresh = [load_average()]
    fresh = fresh_first_solves(args.quick)
    load_fresh.append(load_average())
    phase_rows, phase_total = fresh_first_solve_phases()
    prof_rows, prof_min, prof_med = first_solve_profile()
    problems = {
        "asymmetric": wingopt.Scene(stiffness=profiles.asymmetric_bump()),
        "step": wingopt.Scene(stiffness=profiles.step_profile(smoothness=0.0)),
        "uniform 0.06": wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.06)),
    }
    warm_steps = 3 if args.quick else 6
    repeats = 2 if args.quick else 3
    all_rows = {
        name: run_problem(name, sc, args.quick, warm_steps, repeats)
        for name, sc in problems.items()
    }
    sweeps = headline_sweeps(problems["asymmetric"], args.quick)
    p_rows, o_rows = pressure_cost(problems["asymmetric"], args.quick)

    md = [
        "# Forward solver benchmark",
        "",
        f"`python benchmarks/forward.py{' --quick' if args.quick else ''}`; pinned-pinned, F = 1; max node position "
        "error against `reference.shoot(rtol=1e-13, atol=1e-14)`.  First solves include any NLP build and the "
        "branch search (`wingopt.clear_caches()` before each call; best of a few calls).  "
        "Warm steps: load sweep F -> F + "
        f"{DF:g}, each started from the previous solution.  Ratios are peer time / wingopt-tolerance time at "
        "matched accuracy (log-log front interpolation); > 1 means wingopt is faster; n/r: not reached.",
        "",
    ]
    tl, verdict = targets_table(all_rows, sweeps)
    md += [
        "## Targets (asymmetric kappa)",
        "",
        "First solve: `solve(scene, tolerance=e)` against solve_bvp's time to error e.  Warm: re-solve of "
        "the same scene from its own solution / mean step of a "
        f"{sweeps[0]['steps']}-step load sweep; solve_bvp at tol = e warm-started on its previous mesh.  "
        "*first: faster?*: the in-process first solve beats solve_bvp's (the 5x goal is judged on the "
        "fresh-process runs of the summary below); *warm*: both warm ratios >= 3x.",
        "",
    ] + tl
    missed = [
        f"{kind} at {e:.0e}"
        for e, v in verdict.items()
        for ok, kind in ((v[0], "first solve"), (v[1], "warm >= 3x"))
        if not ok
    ]
    md += [
        "",
        "**All targets of this table hold in this run.**"
        if not missed
        else f"**Targets missed in this run:** {', '.join(missed)}.",
    ]
    fresh_lines = md_table(
        [
            "target e",
            "wingopt first solve (fresh process): time, error, N",
            "fastest solve_bvp with error <= e: time (tol, error)",
            "first-solve ratio",
            "repeat solve wingopt / solve_bvp",
            "repeat ratio",
        ],
        [
            [
                f"{r['target']:.0e}",
                f"{fmt_t(r['t'])}, {r['err']:.1e} (estimate {r['est']:.1e}), N={r['N']}",
                f"{fmt_t(r['t_bvp'])} (tol {r['tol_bvp']:g}, {r['err_bvp']:.1e})",
                fmt_r(r["t_bvp"] / r["t"]),
                f"{fmt_t(r['t_re'])} / {fmt_t(r['t_bvp_re'])}",
                fmt_r(r["t_bvp_re"] / r["t_re"]),
            ]
            for r in fresh
        ],
    )
    summary, goal_missed = [], []
    for r in fresh:
        v = verdict.get(r["target"])
        e = r["target"]
        r_first, r_re = r["t_bvp"] / r["t"], r["t_bvp_re"] / r["t_re"]
        err_ok = e / 10 <= r["err"] <= 2 * e and r["stable"]
        ok = r_first >= GOAL_RATIO and r_re >= GOAL_RATIO and err_ok
        if not ok:
            goal_missed.append(f"{e:.0e}")
        summary.append(
            [
                f"{e:.0e}",
                f"{fmt_t(r['t'])} / {fmt_t(r['t_bvp'])}",
                fmt_r(r_first),
                f"{fmt_t(r['t_re'])} / {fmt_t(r['t_bvp_re'])}",
                fmt_r(r_re),
                f"{r['err']:.1e} ({r['est']:.1e})",
                "yes" if err_ok else "NO",
                "yes" if ok else "NO",
                fmt_r(v[4]) if v else "--",
            ]
        )
    md += [
        "",
        "## Summary: the three ratios, one run",
        "",
        "First solve and repeat solve: fresh processes on the held-out kappa (below); sweep step: the "
        "100-step load sweeps on the asymmetric kappa (above).  Ratio = solve_bvp time / wingopt time.  "
        f"The goal at a target e: first and repeat ratio >= {GOAL_RATIO:g}x, and the stable wing with an error "
        "between e/10 (no overshoot beyond 10x) and 2e.  1-minute load average during the fresh-process runs: "
        f"{load_fresh[0]} at the start, {load_fresh[1]} at the end ({machine()}).",
        "",
    ]
    md += md_table(
        [
            "target e",
            "first solve wingopt / solve_bvp",
            "first ratio",
            "repeat solve wingopt / solve_bvp",
            "repeat ratio",
            "wingopt error (estimate)",
            "error in [e/10, 2e]",
            "goal met",
            "sweep-step ratio",
        ],
        summary,
    )
    md += [
        "",
        f"**Goal met at every target e = {FRESH_TARGETS[0]:.0e} .. {FRESH_TARGETS[-1]:.0e} in this run.**"
        if not goal_missed
        else f"**Goal missed in this run at e = {', '.join(goal_missed)}.**",
    ]
    if phase_rows:
        md += [
            "",
            "## Where a fresh-process first solve goes (held-out kappa, 1e-4)",
            "",
            "`perf_counter` around each stage of the lean path in the first `solve` after `import wingopt` "
            f"and `clear_caches()` (the fresh process with the median total of 5: {fmt_t(phase_total)}; the "
            "timers add a little).",
            "",
        ] + md_table(["stage", "time", "share"], phase_rows)
    md += [
        "",
        "## First solves in a fresh process (held-out kappa)",
        "",
        f"`{HELD_OUT}`, F = 1, pinned-pinned: each time is the fastest of "
        f"{3 if args.quick else FRESH_REPEATS} fresh processes (`import "
        "wingopt`, `wingopt.clear_caches()`, one solve of a kappa never solved before; the processes of all "
        "methods and settings run round by round, interleaved); solve_bvp from its "
        "generic arc, also in a fresh process (scipy.interpolate, which solve_bvp imports on its first call, "
        "loaded before its clock starts); errors against tight DOP853 shooting.  Repeat solve: the same "
        "scene again from the result (solve_bvp: from its own solution and mesh).",
        "",
    ] + fresh_lines
    md += [
        "",
        "## Where a later first solve goes in one process (cProfile, 20 new kappas at 1e-4, per solve)",
        "",
        f"Without the profiler: min {fmt_t(prof_min)}, median {fmt_t(prof_med)} per first solve (in-process, "
        "caches cleared before each, so only the process's first-call costs are gone).",
        "",
    ] + md_table(["function", "calls", "own time", "cumulative"], prof_rows)
    md += ["", "## Matched accuracy: first solve", ""] + matched_table(all_rows, "first")[0]
    md += ["", "## Matched accuracy: warm step", ""] + matched_table(all_rows, "warm")[0]
    md += ["", "## Load sweeps (asymmetric kappa)", ""] + md_table(
        [
            "method",
            "setting",
            "steps",
            "re-solve",
            "mean step",
            "median step",
            "max error (middle, end)",
            "all converged",
        ],
        [
            [
                s["family"],
                s["label"],
                s["steps"],
                fmt_t(s["t_resolve"]),
                fmt_t(s["t_step"]),
                fmt_t(s["t_step_med"]),
                f"{s['err']:.2e}",
                s["ok"],
            ]
            for s in sweeps
        ],
    )
    md += ["", "## Pressure term at p = 0 (asymmetric kappa)", ""] + md_table(
        [
            "N",
            "model",
            "unknowns",
            "NLP build",
            "warm step",
            "re-solve",
            "stability",
            "IPOPT iterations",
            "shape difference",
        ],
        [
            [
                r["n"],
                r["model"],
                r["n_w"],
                fmt_t(r["build"]),
                fmt_t(r["step"]),
                fmt_t(r["same"]),
                fmt_t(r["stab"]),
                r["iters"],
                f"{r['diff']:.1e}",
            ]
            for r in p_rows
        ],
    )
    md += ["", "## CasADi/IPOPT options (p = 0 model, N = 400, one warm step)", ""] + md_table(
        ["option", "build", "solve call", "iterations"],
        [[r["option"], fmt_t(r["build"]), fmt_t(r["call"]), r["iters"]] for r in o_rows],
    )
    md += ["", "## All runs", ""] + raw_table(all_rows)
    ref_end = machine_reference()
    md += [
        "",
        f"Total benchmark time {time.perf_counter() - t_all:.0f} s; 1-minute load average "
        f"{load_start} at the start and {load_average()} at the end ({machine()}).  Machine "
        f"reference (`benchmarks/_report.py:machine_reference`, to compare runs of other hours): a "
        f"3e6-step Python loop {ref_start[0]:.3f} s at the start and {ref_end[0]:.3f} s at the end, "
        f"twenty 300 x 300 matrix products {ref_start[1]:.3f} s and {ref_end[1]:.3f} s.",
        "",
    ]
    text = "\n".join(md)
    print(text)
    Path(args.out).write_text(text)
    plot(all_rows, args.plot)
    log.info("wrote %s and %s", args.out, args.plot)
    return verdict


if __name__ == "__main__":
    main()
