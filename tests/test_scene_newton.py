"""Newton on the first-integral equations (pressure and clamped scenes) against IPOPT and shooting.

- the same discrete equations: agreement with the IPOPT model at the same N, to round-off;
- the lean tolerance path (``wingopt.forward.lean``): same N, levels and result as the IPOPT path,
  errors against ``references.shoot`` within the target, warm sweep steps, the fallbacks;
- stability: the dense reduced-Hessian count against IPOPT's, and the Jacobian-sign parity rule.
"""

import dataclasses
import math

import numpy as np
import pytest

import wingopt
from wingopt import profiles
from wingopt import references as ref
from wingopt.discretisation.midpoint import pack, scene_joint_stiffness
from wingopt.forward import assemble, lean
from wingopt.forward.assemble import model_spec
from wingopt.results.status import SolverStatus
from wingopt.solvers import newton, polish
from wingopt.solvers import scene_newton as sn
from wingopt.solvers.ipopt import get_nlp
from wingopt.solvers.options import SolverOptions

IPOPT = SolverOptions(backend="ipopt")


def fig4b():
    kappa = profiles.fig2c_nonuniform()
    return wingopt.Scene(stiffness=kappa, force=0.8, end="clamped", end_angle=-1.1, pressure=1.0)


def clamped_clamped(pressure=0.5):
    return wingopt.Scene(
        stiffness=profiles.asymmetric_bump(),
        force=1.2,
        start="clamped",
        start_angle=1.3,
        end="clamped",
        end_angle=-1.6,
        pressure=pressure,
    )


def level(scene, n):
    nd = scene.nondimensional()
    return model_spec(nd, n), pack(nd, scene_joint_stiffness(scene, n))


SCENES = {
    "pinned-clamped p=1": fig4b,
    "clamped-clamped p=0.5": clamped_clamped,
    "clamped-clamped p=0": lambda: clamped_clamped(0.0),
    "clamped-pinned tension": lambda: wingopt.Scene(
        stiffness=profiles.asymmetric_bump(), start="clamped", start_angle=1.0, pressure=-0.4
    ),
    "pinned-pinned p=0.7, displacement": lambda: wingopt.Scene(
        stiffness=profiles.asymmetric_bump(), chord=0.5, pressure=0.7
    ),
}


# ---------------------------------------------------------------- the same discrete equations
@pytest.mark.parametrize("name", list(SCENES))
def test_newton_agrees_with_ipopt_at_the_same_resolution(name):
    scene = SCENES[name]()
    n = 48
    ip = wingopt.solve(
        scene,
        segments=n,
        initial=(lambda s: 1.2 * np.cos(math.pi * s / scene.length))
        if scene.control == "load"
        else None,
    )
    assert ip.success
    spec, prm = level(scene, n)
    start = ip.segment_angle + 0.03 * np.sin(3 * np.arange(n))
    raw = sn.solve_levels([spec], [start], [prm])[0]
    assert raw.success and raw.status == sn.STATUS
    assert np.max(np.abs(raw.theta - ip.segment_angle)) < 1e-10
    assert np.max(np.abs(raw.x * scene.length - ip.x)) < 1e-10
    assert raw.reaction * scene.force_unit == pytest.approx(ip.reaction, abs=1e-9)
    assert raw.force * scene.force_unit == pytest.approx(ip.force, abs=1e-9)
    # it is an exact equilibrium of the angle model: KKT gradient at round-off
    assert sn.kkt_residual(raw) < 1e-11


def test_several_levels_in_one_solve_match_separate_solves():
    scene = fig4b()
    ms = (12, 24, 48)
    ref_shape = wingopt.solve(scene, segments=96, initial=lambda s: 1.2 * np.cos(math.pi * s))
    specs, prms = zip(*(level(scene, m) for m in ms))
    starts = [
        np.interp((np.arange(m) + 0.5) / m, (np.arange(96) + 0.5) / 96, ref_shape.segment_angle)
        for m in ms
    ]
    together = sn.solve_levels(specs, starts, prms)
    for k in range(len(ms)):
        alone = sn.solve_levels([specs[k]], [starts[k]], [prms[k]])[0]
        assert together[k].success and alone.success
        assert np.max(np.abs(together[k].theta - alone.theta)) < 1e-12


def test_a_failed_level_does_not_spoil_the_others():
    scene = clamped_clamped()
    spec, prm = level(scene, 20)
    good = wingopt.solve(
        scene, segments=20, initial=lambda s: 1.2 * np.cos(math.pi * s)
    ).segment_angle
    raws = sn.solve_levels([spec, spec], [good, np.full(20, 40.0)], [prm, prm], max_iterations=6)
    assert raws[0].success and not raws[1].success
    assert np.max(np.abs(raws[0].theta - good)) < 1e-10


def test_bad_arguments_are_named():
    spec, prm = level(fig4b(), 10)
    with pytest.raises(ValueError, match="thetas"):
        sn.solve_levels([spec], [np.zeros(9)], [prm])
    with pytest.raises(ValueError, match="params"):
        sn.solve_levels([spec], [np.zeros(10)], [prm[:-1]])
    with pytest.raises(TypeError, match="specs"):
        sn.solve_levels(["spec"], [np.zeros(10)], [prm])
    with pytest.raises(ValueError, match="one of each"):
        sn.solve_levels([spec], [], [prm])


# ---------------------------------------------------------------- the public entry point
def test_polish_reports_each_level_and_counts_its_stability():
    """solvers.polish: the levels of solve_levels bit for bit, the per-level report, the stability
    count against the dense one (and, for p = 0 pinned ends, the analytic KKT Newton's), and a failure."""
    scene = wingopt.Scene(stiffness=profiles.asymmetric_bump(), force=1.2)
    spec, prm = level(scene, 24)
    s = (np.arange(24) + 0.5) / 24
    starts = [a * np.cos(math.pi * s) for a in (0.3, 1.5, 2.5)]
    eq = polish([spec] * 3, starts, [prm] * 3)
    raws, signs = sn.solve_levels([spec] * 3, starts, [prm] * 3, with_signs=True)
    assert eq.success and eq.status == sn.STATUS and eq.level_status == (sn.STATUS,) * 3
    assert eq.nit == raws[0].nit and "3 of 3 level(s) converged" in eq.message
    for k, raw in enumerate(raws):
        assert np.array_equal(eq.raws[k].x, raw.x) and np.array_equal(eq.theta(k), raw.theta)
        unstable = eq.unstable_directions(k)
        assert (
            unstable
            == sn.stability(raw)[0]
            == newton.stability(newton.raw_from_angles(spec, raw.theta, prm))[0]
        )
        assert bool(eq.stable_parity[k]) == (unstable % 2 == 0) and eq.signs[k] == signs[k]
    assert {eq.unstable_directions(k) for k in range(3)} >= {0, 1}  # the wing and the straight rod
    assert np.array_equal(eq.forces, [r.force for r in raws]) and not eq.forces.flags.writeable
    cut = polish([spec], [starts[2]], [prm], max_iterations=1)
    assert (
        not cut.success
        and cut.status is SolverStatus.NEWTON_MAXIMUM_ITERATIONS
        and cut.status in cut.message
    )
    assert np.isfinite(cut.last_step[0]) and not cut.raws[0].success


# ---------------------------------------------------------------- stability
def _saddles_and_minima():
    """Equilibria of a pinned-pinned p = 0.7 scene from several starts (both kinds occur)."""
    scene = wingopt.Scene(stiffness=profiles.asymmetric_bump(), pressure=0.7)
    spec, prm = level(scene, 24)
    s = (np.arange(24) + 0.5) / 24
    starts = [a * np.cos(mode * math.pi * s) for a in (0.5, 1.5, 2.5) for mode in (1, 2, 3)]
    raws, signs = sn.solve_levels(
        [spec] * len(starts), starts, [prm] * len(starts), with_signs=True
    )
    return spec, [(r, sg) for r, sg in zip(raws, signs) if r.success]


def test_stability_matches_ipopt_and_the_jacobian_sign_gives_its_parity():
    spec, raws = _saddles_and_minima()
    nlp = get_nlp(spec)
    counts = set()
    for r, _ in raws:
        n_neg, ev = sn.stability(r, eigenvalue=True)
        # IPOPT's classification of the same point: lifted multipliers from one IPOPT solve there
        ip = nlp.solve(r.theta, r.parameters)
        if not (ip.success and np.max(np.abs(ip.theta - r.theta)) < 1e-8):
            continue  # IPOPT (a minimiser) left a saddle: compare the minima only
        ip_neg, ip_ev = nlp.stability(ip)
        assert n_neg == ip_neg
        assert ev == pytest.approx(ip_ev, rel=1e-6, abs=1e-8)
        counts.add(n_neg)
    assert 0 in counts
    parities = {(sn.stability(r)[0] % 2, sg) for r, sg in raws}
    assert parities <= {(0, sn.STABLE_SIGN["load"]), (1, -sn.STABLE_SIGN["load"])}
    assert len(parities) == 2  # both a minimum and a saddle were found


def test_the_hessian_is_the_derivative_of_the_kkt_gradient():
    scene = clamped_clamped()
    spec, prm = level(scene, 12)
    th = wingopt.solve(
        scene, segments=12, initial=lambda s: 1.2 * np.cos(math.pi * s)
    ).segment_angle
    raw = sn.solve_levels([spec], [th], [prm])[0]
    H, J = sn.lagrangian_hessian(raw)

    def grad(t):
        r = dataclasses.replace(raw, theta=t)
        n = t.size
        h = 1.0 / n
        kappa = prm[: n + 1]
        m = np.zeros(n + 1)
        m[1:n] = kappa[1:n] * np.diff(t) / h
        m[0] = 2 * kappa[0] * (t[0] - scene.start_angle) / h
        m[n] = 2 * kappa[n] * (scene.end_angle - t[-1]) / h
        x = np.concatenate([[0.0], np.cumsum(h * np.cos(t))])
        y = np.concatenate([[0.0], np.cumsum(h * np.sin(t))])
        cx, cy = x[-1] / 2, y[-1] / 2
        G = 0.5 * ((x - cx) ** 2 + (y - cy) ** 2 - (cx * cx + cy * cy))
        p = scene.nondimensional().pressure
        del r
        # the angle-model gradient including d c / d theta: differentiate the action itself
        return m[:-1] - m[1:] - raw.force * np.diff(y) + raw.reaction * np.diff(x) + p * np.diff(G)

    eps = 1e-6
    fd = np.column_stack(
        [
            (grad(th_p) - grad(th_m)) / (2 * eps)
            for th_p, th_m in ((raw.theta + eps * e, raw.theta - eps * e) for e in np.eye(12))
        ]
    )
    assert np.max(np.abs(fd - H)) < 1e-5 * np.max(np.abs(H))
    assert J.shape == (1, 12)


# ---------------------------------------------------------------- the lean tolerance path
def test_lean_tolerance_solve_is_the_ipopt_result():
    scene = fig4b()
    wingopt.clear_caches()
    sh = wingopt.solve(scene, tolerance=1e-4)
    assert sh.success and sh.status is wingopt.Status.SUCCESS
    assert sh.solver_status is sn.STATUS and "first-integral" in sh.message
    assert sh.stable and sh.unstable_directions == 0 and sh.branch == "wing"
    # the general (IPOPT) path: its own branch search finds the same wing, and from this result at the
    # same resolution it solves the same discrete equations
    cold = wingopt.solve(scene, tolerance=1e-4, options=IPOPT)
    assert cold.solver_status is not sn.STATUS and cold.stable and cold.branch == "wing"
    assert cold.chord == pytest.approx(sh.chord, abs=2e-4) and cold.area == pytest.approx(
        sh.area, abs=2e-4
    )
    assert cold.max_height == pytest.approx(sh.max_height, abs=2e-4)
    ip = wingopt.solve(scene, tolerance=1e-4, initial=sh, options=IPOPT)
    assert ip.solver_status is not sn.STATUS and ip.segments == sh.segments and ip.stable
    assert np.max(np.hypot(ip.x - sh.x, ip.y - sh.y)) < 1e-10
    assert sh.error_estimate == pytest.approx(ip.error_estimate, rel=1e-6, abs=1e-13)


def test_lean_first_solves_do_not_overshoot_the_tolerance_far():
    scene = clamped_clamped()
    sh = wingopt.solve(scene, tolerance=1e-7)
    ip = wingopt.solve(scene, tolerance=1e-7, options=IPOPT)  # the calibrated rule's N
    assert sh.segments < ip.segments
    assert ip.error_estimate < 1e-7 / lean.OVERSHOOT <= sh.error_estimate <= 1e-7


def test_a_first_solve_far_below_its_tolerance_is_redone_on_a_coarser_resolution(monkeypatch):
    monkeypatch.setattr(lean, "LEAN_PLAN", 1.0)  # start on the calibrated rule's N
    scene = fig4b()
    sh = wingopt.solve(scene, tolerance=1e-7)
    ip = wingopt.solve(scene, tolerance=1e-7, options=IPOPT)
    assert ip.error_estimate < 1e-7 / lean.OVERSHOOT  # the rule's N overshoots
    assert sh.segments < ip.segments and 1e-7 / lean.OVERSHOOT <= sh.error_estimate <= 1e-7


def _check_error(sh, R, tolerance):
    err = ref.max_shape_error(
        np.asarray(sh.s) / sh.length, np.asarray(sh.x) / sh.length, np.asarray(sh.y) / sh.length, R
    )
    assert err <= 2 * tolerance and err <= 2 * sh.error_estimate  # honest estimate
    assert sh.error_estimate <= tolerance and err >= tolerance / 100  # no large overshoot


def test_lean_tolerance_solve_meets_the_target_against_shooting():
    scene = fig4b()
    sh = wingopt.solve(scene, tolerance=1e-5)
    assert sh.success and sh.solver_status is sn.STATUS and sh.stable
    _check_error(sh, ref.shoot(scene, rtol=1e-9, atol=1e-10), 1e-5)


@pytest.mark.parametrize("tolerance", [1e-4, 1e-8])
def test_lean_tolerance_solve_meets_the_target_against_solve_bvp(tolerance):
    scene = clamped_clamped()
    sh = wingopt.solve(scene, tolerance=tolerance)
    assert sh.success and sh.solver_status is sn.STATUS and sh.stable
    R = ref.bvp_scene_peer(
        scene, tol=1e-8
    )  # error ~1e-11 on this scene (benchmarks/forward_pressure)
    assert R.success
    _check_error(sh, R, tolerance)


def test_lean_sweep_steps_warm_start_and_stay_on_the_stable_wing():
    scene = clamped_clamped()
    prev = wingopt.solve(scene, tolerance=1e-5)
    for i in range(1, 4):
        sc = scene.replace(force=scene.force + 0.01 * i)
        before, sh = prev, wingopt.solve(sc, tolerance=1e-5, initial=prev)
        assert sh.success and sh.solver_status is sn.STATUS and sh.stable
        assert sh.error_estimate <= 1e-5
        prev = sh
    # the IPOPT path from the same start: same resolution, same discrete solution
    ip = wingopt.solve(sc, tolerance=1e-5, initial=before, options=IPOPT)
    assert ip.segments == sh.segments and ip.solver_status is not sn.STATUS
    assert np.max(np.hypot(ip.x - sh.x, ip.y - sh.y)) < 1e-10
    _check_error(sh, ref.bvp_scene_peer(sc, tol=1e-8), 1e-5)


def test_the_coarse_chord_sweep_picks_the_wing_of_the_full_search():
    # the tension scene's F(d) has a maximum near 0.98 F: two crossings, one of them a saddle
    tension = wingopt.Scene(
        stiffness=profiles.asymmetric_bump(),
        start="clamped",
        start_angle=1.0,
        pressure=-0.4,
        force=0.975,
    )
    for scene in (fig4b(), clamped_clamped(), tension):
        theta = lean.scan_wing(scene, scene.nondimensional())
        full = wingopt.solve(scene, segments=lean.CHORD_SCAN_SEGMENTS)  # IPOPT chord sweep + polish
        assert full.stable and full.branch == "wing"
        assert np.max(np.abs(theta - full.segment_angle)) < 1e-9


def test_fallback_to_ipopt_when_newton_fails(monkeypatch):
    scene = fig4b()

    original = lean.polish
    calls = []

    def failing(
        specs, thetas, params, **kw
    ):  # the scan works, the four levels run out of iterations
        calls.append(len(specs))
        return original(
            specs, thetas, params, **({**kw, "max_iterations": 1} if len(specs) == 4 else kw)
        )

    for module in (lean, assemble):  # the chord scan's polish and the levels' (LevelPlan.polish)
        monkeypatch.setattr(module, "polish", failing)
    sh = wingopt.solve(scene, tolerance=1e-4)
    assert 4 in calls
    assert sh.success and sh.stable and sh.solver_status is not sn.STATUS


def test_fallback_when_the_coarse_sweep_finds_no_stable_wing():
    # a stiff margin: no stable wing crossing on the coarse chord sweep, so the general (IPOPT) path answers
    scene = wingopt.Scene(
        stiffness=wingopt.Stiffness.constant(0.3), end="clamped", end_angle=0.0, pressure=0.1
    )
    assert lean.scan_wing(scene, scene.nondimensional()) is None
    sh = wingopt.solve(scene, tolerance=1e-4)
    assert sh.solver_status is not sn.STATUS
    ip = wingopt.solve(scene, tolerance=1e-4, options=IPOPT)
    assert ip.segments == sh.segments and np.max(np.abs(ip.x - sh.x)) < 1e-12


def test_lean_path_declines_what_it_does_not_cover():
    nd = fig4b().nondimensional()
    assert lean.lean_applies(nd, None, None)
    assert not lean.lean_applies(nd, None, IPOPT)
    assert not lean.lean_applies(nd.replace(end="pinned", end_angle=None, pressure=0.0), None, None)
    assert not lean.lean_applies(nd.replace(chord=0.4), None, None)  # displacement first solve
    assert not lean.lean_applies(nd, np.zeros(10), None)  # a user's array start


def test_lean_displacement_sweep_step_matches_ipopt():
    scene = wingopt.Scene(
        stiffness=profiles.asymmetric_bump(), chord=0.5, pressure=0.7, end="clamped", end_angle=-1.0
    )
    first = wingopt.solve(scene, tolerance=1e-5)  # displacement first solves: the general path
    assert first.success and first.solver_status is not sn.STATUS
    step = scene.replace(chord=0.48)
    sh = wingopt.solve(step, tolerance=1e-5, initial=first)
    assert sh.success and sh.solver_status is sn.STATUS and sh.stable
    ip = wingopt.solve(step, tolerance=1e-5, initial=first, options=IPOPT)
    assert ip.segments == sh.segments
    assert np.max(np.hypot(ip.x - sh.x, ip.y - sh.y)) < 1e-10
    assert sh.force == pytest.approx(ip.force, abs=1e-9)


def test_sweep_steps_continue_the_stability_of_their_start():
    scene = fig4b()
    first = wingopt.solve(scene, tolerance=1e-5)
    assert "inertia on N" in first.message
    step = wingopt.solve(scene.replace(force=0.81), tolerance=1e-5, initial=first)
    assert step.stable and "continued from a stable start" in step.message
    # the dense count agrees
    raw = step._internals.raw
    assert sn.stability(raw)[0] == 0
    # a start that was not classified stable is counted densely again
    unknown = dataclasses.replace(first, stable=None, unstable_directions=-1)
    again = wingopt.solve(scene.replace(force=0.81), tolerance=1e-5, initial=unknown)
    assert again.stable and "inertia on N" in again.message


def test_sweep_steps_start_from_the_secant_of_the_last_two():
    scene = clamped_clamped()
    s0 = wingopt.solve(scene, tolerance=1e-6)
    s1 = wingopt.solve(scene.replace(force=1.21), tolerance=1e-6, initial=s0)
    step = scene.replace(force=1.22)
    assert (
        s1._internals.sweep_start is not None and s1._internals.sweep_start.scene is s0.scene
    )  # s1 records its start, s0
    assert lean.secant_prediction(step, s1) is not None
    assert lean.secant_prediction(step.replace(pressure=0.6), s1) is None  # two fields changed
    with_secant = wingopt.solve(step, tolerance=1e-6, initial=s1)
    plain = wingopt.solve(
        step,
        tolerance=1e-6,
        initial=dataclasses.replace(
            s1, _internals=dataclasses.replace(s1._internals, sweep_start=None)
        ),
    )
    assert with_secant._internals.raw.nit < plain._internals.raw.nit
    assert np.max(np.hypot(with_secant.x - plain.x, with_secant.y - plain.y)) < 1e-12


def test_dimensional_scene_and_a_change_of_boundary_conditions():
    kappa = profiles.fig2c_nonuniform().with_length(2.0)
    base = wingopt.Scene(stiffness=kappa, force=0.2)  # pinned-pinned p = 0: its own path
    wing = wingopt.solve(base, tolerance=1e-5)
    assert wing.success and wing.solver_status is not sn.STATUS
    scene = base.replace(end="clamped", end_angle=float(wing.phi[-1]), pressure=0.1)
    sh = wingopt.solve(scene, tolerance=1e-5, initial=wing)  # a new scene from the old wing
    assert sh.success and sh.solver_status is sn.STATUS and sh.stable
    assert "inertia on N" in sh.message  # counted, not continued
    assert sh.length == 2.0 and sh.error_estimate <= 1e-5  # relative to L, as in the general path
    ip = wingopt.solve(scene, tolerance=1e-5, initial=sh, options=IPOPT)
    assert ip.segments == sh.segments and np.max(np.hypot(ip.x - sh.x, ip.y - sh.y)) < 1e-10
