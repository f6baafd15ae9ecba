"""Results depend on their arguments only: not on earlier calls, on the caches, or on other threads."""

import dataclasses
import functools
import importlib
import os
import pkgutil
import subprocess
import sys
import threading
import types

import numpy as np

import wingopt
from wingopt import caches, profiles

ARRAYS = ("s", "x", "y", "phi", "kappa", "segment_angle")
SKIP = {"wall_time", "_internals", "residuals", "message"}


def pressure_scene(force=1.2):
    return wingopt.Scene(
        stiffness=profiles.asymmetric_bump(),
        force=force,
        start="clamped",
        start_angle=1.3,
        end="clamped",
        end_angle=-1.3,
        pressure=0.5,
    )


def pinned_scene():
    return wingopt.Scene(stiffness=profiles.fig2c_nonuniform(), force=1.5)


def displacement_scene():
    return wingopt.Scene(stiffness=profiles.asymmetric_bump(), chord=0.5, pressure=0.7)


def fingerprint(sh) -> dict:
    """Every value of a Shape that a solve computes (wall time aside), as exact bytes."""
    out = {}
    for f in dataclasses.fields(sh):
        if f.name in SKIP:
            continue
        v = getattr(sh, f.name)
        out[f.name] = np.asarray(v).tobytes() if f.name in ARRAYS else repr(v)
    out["residuals"] = repr(sorted(sh.residuals.items()))
    out["message"] = sh.message
    out["level_angles"] = repr(
        {m: a.tobytes() for m, a in sorted((sh._internals.level_angles or {}).items())}
    )
    return out


def sweep(scene_of, values):
    """A warm-started tolerance sweep: each step starts from the previous step's Shape."""
    shapes, prev = [], None
    for v in values:
        prev = wingopt.solve(scene_of(v), tolerance=1e-6, initial=prev)
        shapes.append(prev)
    return shapes


def work():
    """A, B, then a sweep of A and an IPOPT solve: the fingerprints of every result."""
    a = wingopt.solve(pressure_scene(), tolerance=1e-6)
    b = wingopt.solve(pinned_scene(), tolerance=1e-6)
    steps = sweep(pressure_scene, [1.2, 1.21, 1.22, 1.23])
    c = wingopt.solve(displacement_scene(), segments=40)
    return [fingerprint(sh) for sh in (a, b, *steps, c)]


def test_solve_a_then_b_then_a_again_is_bit_for_bit_a():
    scene_a, scene_b = pressure_scene(), pinned_scene()
    first = wingopt.solve(scene_a, tolerance=1e-6)
    assert first.success and first.stable
    other = wingopt.solve(scene_b, tolerance=1e-6)
    assert other.converged  # fig2c at F = 1.5 is a loop: NO_WING
    again = wingopt.solve(scene_a, tolerance=1e-6)
    assert fingerprint(again) == fingerprint(first)
    wingopt.clear_caches()
    assert fingerprint(wingopt.solve(scene_a, tolerance=1e-6)) == fingerprint(first)


def test_a_sweep_step_does_not_depend_on_what_ran_in_between():
    s0 = wingopt.solve(pressure_scene(1.2), tolerance=1e-6)
    s1 = wingopt.solve(pressure_scene(1.21), tolerance=1e-6, initial=s0)
    assert s1._internals.sweep_start is not None  # the secant's history travels with the result
    step = wingopt.solve(pressure_scene(1.22), tolerance=1e-6, initial=s1)
    # other solves, a sweep of another scene among them, and a cleared cache
    sweep(lambda f: pressure_scene(f).replace(pressure=0.3), [1.0, 1.05])
    wingopt.solve(pinned_scene(), tolerance=1e-6)
    wingopt.clear_caches()
    repeat = wingopt.solve(pressure_scene(1.22), tolerance=1e-6, initial=s1)
    assert fingerprint(repeat) == fingerprint(step)
    # the same step from the same start twice in a row, too
    assert fingerprint(
        wingopt.solve(pressure_scene(1.22), tolerance=1e-6, initial=s1)
    ) == fingerprint(step)


def test_two_threads_at_once_give_the_fresh_results():
    fresh = work()
    got, errors = [None, None], []

    def run(i):
        try:
            got[i] = work()
        except Exception as exc:  # reported below: a thread's exception is otherwise lost
            errors.append(exc)

    threads = [threading.Thread(target=run, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    assert got[0] == fresh and got[1] == fresh


def test_clear_caches_empties_every_cache():
    wingopt.solve(pressure_scene(), tolerance=1e-6)
    wingopt.solve(displacement_scene(), segments=40)
    wingopt.solve(wingopt.Scene(stiffness=profiles.fig2c_nonuniform(), force=1.5), segments=40)
    found = caches.registered()
    sizes = [len(c) if isinstance(c, dict) else c.cache_info().currsize for c in found]
    assert sum(sizes) > 0
    wingopt.clear_caches()
    assert all(
        (len(c) if isinstance(c, dict) else c.cache_info().currsize) == 0
        for c in caches.registered()
    )


def test_clear_caches_finds_plain_functools_caches_in_wingopt_modules_only():
    """A cache declared with plain functools.lru_cache in any loaded wingopt module is emptied too
    (the layers' own caches are declared through wingopt.caches); other packages' caches are not touched."""

    for info in pkgutil.walk_packages(wingopt.__path__, "wingopt."):
        if info.name.endswith("__main__"):
            continue
        try:
            importlib.import_module(info.name)
        except ImportError:  # an optional dependency is absent
            continue
    mine, theirs = (
        types.ModuleType("wingopt._cache_probe"),
        types.ModuleType("elsewhere_cache_probe"),
    )
    for mod in (mine, theirs):
        mod.square = functools.lru_cache(maxsize=4)(lambda n: n * n)
        mod.square(3)
        sys.modules[mod.__name__] = mod
    try:
        found = {id(c) for c in caches.registered()}
        assert id(mine.square) in found and id(theirs.square) not in found
        for name, mod in list(sys.modules.items()):  # every loaded wingopt cache is found
            if name == "wingopt" or name.startswith("wingopt."):
                for attr, obj in list(vars(mod).items()):
                    if hasattr(obj, "cache_clear") and hasattr(obj, "cache_info"):
                        assert id(obj) in found, f"{name}.{attr}"
        wingopt.clear_caches()
        assert mine.square.cache_info().currsize == 0
        assert theirs.square.cache_info().currsize == 1
    finally:
        del sys.modules[mine.__name__], sys.modules[theirs.__name__]


def test_import_changes_no_environment_and_the_cli_limits_threads():
    code = (
        "import os; before = dict(os.environ); import wingopt; "
        "assert dict(os.environ) == before, 'import wingopt changed os.environ'; "
        "import threadpoolctl; from wingopt.threads import limit_threads\n"
        "with limit_threads(1):\n"
        "    info = threadpoolctl.threadpool_info()\n"
        "    assert info and all(i['num_threads'] == 1 for i in info), info\n"
        "    assert any('casadi' in i['filepath'] for i in info), info\n"
    )
    env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
