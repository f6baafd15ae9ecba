"""The forward solver against independent code paths.

- elliptic closed form for uniform kappa (``wingopt.references.elliptic_uniform``);
- high-accuracy solve_ivp shooting on the first-integral form (``wingopt.references.shoot``);
- the discrete first integral (holds to round-off for the midpoint-segment scheme);
- the closed-form inverse kappa = -F y / phi' (pinned-pinned, p = 0).
"""

import dataclasses
import math
import pickle

import numpy as np
import pytest
from _helpers import max_error  # noqa: E402
from _helpers import reference_for as shared_reference_for
from scipy.special import ellipe, ellipk

import wingopt
from wingopt import profiles
from wingopt import references as ref
from wingopt.discretisation.energy import model_terms
from wingopt.discretisation.midpoint import joint_stiffness
from wingopt.forward.accuracy import NEWTON_STATUSES, general_tolerance_solve, shooting_scan_level
from wingopt.forward.assemble import model_spec
from wingopt.forward.branches import discrete_shoot, find_wing, scan_stable_wing
from wingopt.results import CONVERGED, FAILURES, SUCCEEDS, Status, succeeded
from wingopt.results.shape import (
    MOVED_TO_INTERNALS,
    SCALAR_PAIRS,
    ShapeInternals,
    segments_cross,
    self_intersects,
)
from wingopt.results.status import SolverStatus
from wingopt.solvers.ipopt import nlp_cache_info


def reference_for(shape, scene, **kw):
    sol = shared_reference_for(shape, scene, **kw)
    assert sol.success, sol.message
    return sol


# ---------------------------------------------------------------- analytic cases
@pytest.mark.parametrize("ratio", [1.035121, 1.393204, 1.884801])
def test_uniform_elastica_matches_elliptic_closed_form(ratio):
    kappa = 1.0 / (math.pi**2 * ratio)  # F / F_cr = ratio with F = 1
    shape = wingopt.solve(wingopt.Scene(stiffness=wingopt.Stiffness.constant(kappa)), segments=800)
    assert shape.success and shape.stable and shape.branch == "wing"
    alpha = ref.elliptic_alpha_for_force(1.0, kappa)
    m = math.sin(alpha / 2) ** 2
    assert shape.chord == pytest.approx(2 * ellipe(m) / ellipk(m) - 1, abs=2e-5)
    assert shape.max_height == pytest.approx(math.sqrt(m) / ellipk(m), abs=2e-5)
    assert shape.phi[0] == pytest.approx(alpha, abs=2e-5)


def test_ends_meet_at_130_7099_degrees():
    # F/F_cr = 2.183379 is where the chord vanishes
    kappa = 1.0 / (math.pi**2 * 2.183379)
    shape = wingopt.solve(wingopt.Scene(stiffness=wingopt.Stiffness.constant(kappa)), segments=1600)
    assert abs(shape.chord) < 2e-5
    assert math.degrees(shape.phi[0]) == pytest.approx(130.7099, abs=2e-3)


def test_below_buckling_there_is_no_wing_and_the_solve_says_so():
    kappa = 1.05 / math.pi**2  # F = 0.95 F_cr
    shape = wingopt.solve(wingopt.Scene(stiffness=wingopt.Stiffness.constant(kappa)), segments=200)
    assert shape.branch == "straight" and shape.stable
    assert shape.status is wingopt.Status.NO_WING
    with pytest.raises(wingopt.SolveError, match="no wing"):
        wingopt.solve(
            wingopt.Scene(stiffness=wingopt.Stiffness.constant(kappa)), segments=200, strict=True
        )


# ---------------------------------------------------------------- convergence rate
def test_second_order_convergence_on_asymmetric_kappa():
    k = profiles.asymmetric_bump()
    scene = wingopt.Scene(stiffness=k)
    sol = reference_for(wingopt.solve(scene, segments=400), scene)
    Ns = np.array([50, 100, 200, 400, 800])
    errs = np.array([max_error(wingopt.solve(scene, segments=int(n)), sol) for n in Ns])
    order = -np.polyfit(np.log(Ns), np.log(errs), 1)[0]
    assert order >= 1.95, (order, errs)
    assert errs[-1] < 3e-6


# ---------------------------------------------------------------- agreement across scenes
CASES = {
    "uniform-load": dict(stiffness=wingopt.Stiffness.constant(0.06)),
    "bump-load": dict(stiffness=profiles.asymmetric_bump()),
    "step-load": dict(stiffness=profiles.step_profile(smoothness=0.0)),
    "bump-displacement": dict(stiffness=profiles.asymmetric_bump(), chord=0.4),
    "step-displacement": dict(stiffness=profiles.step_profile(smoothness=0.0), chord=0.3),
    "bump-clamped": dict(stiffness=profiles.asymmetric_bump(), end="clamped", end_angle=-1.2),
    "bump-clamped-displacement": dict(
        stiffness=profiles.asymmetric_bump(), end="clamped", end_angle=-1.2, chord=0.4
    ),
    "bump-pressure": dict(stiffness=profiles.asymmetric_bump(), pressure=0.5),
    "bump-tension-displacement": dict(
        stiffness=profiles.asymmetric_bump(), pressure=-0.5, chord=0.4
    ),
    "step-pressure-clamped": dict(
        stiffness=profiles.step_profile(smoothness=0.0), pressure=0.3, end="clamped", end_angle=-1.0
    ),
}


@pytest.mark.parametrize("name", list(CASES))
def test_agrees_with_shooting_reference(name):
    scene = wingopt.Scene(**CASES[name])
    shape = wingopt.solve(scene, segments=800)
    # converged; step-pressure-clamped's equilibrium is buckled (NO_WING, success False)
    assert shape.converged and (shape.success or shape.status is wingopt.Status.NO_WING), (
        shape.message
    )
    sol = reference_for(shape, scene)
    tol = 3e-5 if "step" in name else 1e-5
    assert max_error(shape, sol) < tol
    assert shape.force == pytest.approx(sol.force, rel=1e-4)
    assert shape.area == pytest.approx(sol.area, abs=1e-4)
    assert shape.residuals["first_integral"] < 1e-8
    assert shape.residuals["end_position"] < 1e-10


def test_load_and_displacement_control_agree():
    scene = wingopt.Scene(stiffness=profiles.asymmetric_bump(), force=1.3)
    load = wingopt.solve(scene, segments=400)
    disp = wingopt.solve(scene.replace(chord=load.chord), segments=400)
    assert disp.force == pytest.approx(1.3, rel=1e-8)
    assert np.max(np.abs(disp.y - load.y)) < 1e-8


def test_pinned_pinned_reaction_vanishes_and_first_integral_is_exact():
    shape = wingopt.solve(wingopt.Scene(stiffness=profiles.two_bump(2.5, 0.6)), segments=300)
    assert abs(shape.reaction) < 1e-9
    assert shape.residuals["first_integral"] < 1e-11
    assert shape.residuals["torque"] < 1e-11


def test_closed_form_inverse_recovers_the_input_stiffness():
    """kappa = -F y / phi' with the discrete phi' reproduces the joint stiffness exactly."""
    shape = wingopt.solve(wingopt.Scene(stiffness=profiles.asymmetric_bump()), segments=400)
    h = 1.0 / shape.segments
    dphi = np.diff(shape.segment_angle) / h
    kappa = -shape.force * shape.y[1:-1] / dphi
    np.testing.assert_allclose(kappa, shape.kappa[1:-1], rtol=1e-9)


# ---------------------------------------------------------------- dimensional input
def test_dimensional_scene_reports_in_user_units():
    k_nd = profiles.asymmetric_bump()
    L, F = 2.5e-3, 4e-6  # metres, newtons
    k_dim = wingopt.Stiffness.from_function(lambda s: k_nd(s / L) * F * L * L, length=L)
    dim = wingopt.solve(wingopt.Scene(stiffness=k_dim, force=F, pressure=0.3 * F / L), segments=300)
    nd = wingopt.solve(wingopt.Scene(stiffness=k_nd, pressure=0.3), segments=300)
    np.testing.assert_allclose(dim.x, nd.x * L, atol=1e-12 * L)
    assert dim.area == pytest.approx(nd.area * L * L, rel=1e-9)
    assert dim.force == pytest.approx(F)
    assert dim.bending_energy == pytest.approx(nd.bending_energy * F * L, rel=1e-9)
    assert dim.s[-1] == pytest.approx(L)


# ---------------------------------------------------------------- model only what the scene requires
def test_pressure_term_is_only_built_when_needed():
    base = wingopt.Scene(stiffness=profiles.asymmetric_bump())
    names = lambda sc: [t.name for t in model_terms(model_spec(sc.nondimensional(), 50))]
    assert names(base) == ["bending", "pinching"]
    assert names(base.replace(pressure=0.2)) == ["bending", "pinching", "pressure"]
    assert names(base.replace(chord=0.3)) == ["bending"]


def test_nlp_is_built_once_per_model():
    scene = wingopt.Scene(stiffness=profiles.asymmetric_bump(), chord=0.5)
    wingopt.solve(scene, segments=123)
    before = nlp_cache_info()
    for d in (0.45, 0.4, 0.35):
        wingopt.solve(scene.replace(chord=d), segments=123)
    after = nlp_cache_info()
    assert after.misses == before.misses


# ---------------------------------------------------------------- result object
def test_sample_save_and_load(tmp_path):
    shape = wingopt.solve(wingopt.Scene(stiffness=profiles.asymmetric_bump()), segments=200)
    x, y, phi = shape.sample([0.0, 0.5, 1.0])
    assert x[0] == pytest.approx(0) and y[-1] == pytest.approx(0, abs=1e-12)
    sol = reference_for(shape, wingopt.Scene(stiffness=profiles.asymmetric_bump()))
    xr, yr, _ = sol.sample(np.array([0.37]))
    xs, ys, _ = shape.sample(0.37)
    assert math.hypot(xs - xr[0], ys - yr[0]) < 1e-4
    for suffix in (".csv", ".npz"):
        back = wingopt.Shape.load(shape.save(tmp_path / f"shape{suffix}"))
        np.testing.assert_allclose(back.y, shape.y, rtol=1e-15, atol=1e-15)
        assert (
            back.force == shape.force
            and back.branch == shape.branch
            and back.stable == shape.stable
        )


def test_the_solver_internals_are_one_private_attribute():
    """A Shape's fields are its result; what later solves read is in its ShapeInternals (not compared,
    not printed), scene is a property, and the old public names read with a DeprecationWarning."""
    scene = wingopt.Scene(stiffness=profiles.asymmetric_bump())
    shape = wingopt.solve(scene, 40, scheme="richardson")
    names = {f.name for f in dataclasses.fields(shape)}
    assert not names & {"scene", "raw", "level_angles", "sweep_start"} and "_internals" in names
    it = shape._internals
    assert isinstance(it, ShapeInternals) and shape.scene is it.scene is scene
    assert sorted(it.level_angles) == [40, 80, 160] and it.raw.success and it.sweep_start is None
    for name in MOVED_TO_INTERNALS:
        with pytest.warns(DeprecationWarning, match=f"Shape.{name} is internal"):
            assert getattr(shape, name) is getattr(it, name)
    bare = dataclasses.replace(shape, _internals=ShapeInternals())
    assert bare == shape and repr(bare) == repr(shape) and bare.scene is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        shape.scene = None
    # without its scene (whose stiffness may be a local function) a Shape pickles, internals and all
    back = pickle.loads(
        pickle.dumps(
            dataclasses.replace(
                shape, _internals=ShapeInternals(raw=it.raw, level_angles=it.level_angles)
            )
        )
    )
    assert repr(back) == repr(shape) and np.array_equal(back.x, shape.x)
    assert all(
        np.array_equal(back._internals.level_angles[m], a) for m, a in it.level_angles.items()
    )
    assert np.array_equal(back._internals.raw.theta, it.raw.theta)


def test_self_intersection_is_flagged():
    shape = wingopt.solve(wingopt.Scene(stiffness=profiles.two_bump(1.0)), segments=300)
    assert shape.branch == "looped" and shape.chord < 0  # a loop is never a wing
    assert shape.self_intersecting and shape.status is wingopt.Status.NO_WING
    assert not wingopt.solve(
        wingopt.Scene(stiffness=profiles.asymmetric_bump()), segments=300
    ).self_intersecting


# ---------------------------------------------------------------- fixed area
def test_fixed_area_rescaling_keeps_the_nondimensional_solution():
    ser = wingopt.series(
        wingopt.Scene(stiffness=profiles.asymmetric_bump()),
        "stiffness_factor",
        [0.8, 1.0, 1.2],
        segments=200,
    )
    scaled = wingopt.fixed_area(ser, area=2.0)
    for sh, sc in zip(ser, scaled):
        assert sc.area == pytest.approx(2.0)
        lam = sc.length / sh.length
        assert sc.y.max() == pytest.approx(lam * sh.y.max())
        # kappa/(F L^2) is unchanged, so the rescaled shape solves its own scene
        k = wingopt.Stiffness.from_samples(sc.s, sc.kappa)
        direct = wingopt.solve(wingopt.Scene(stiffness=k, force=sc.force), segments=200)
        assert direct.area == pytest.approx(2.0, rel=1e-3)
    with pytest.raises(ValueError, match="area"):
        wingopt.fixed_area(ser[0], area=-1)


def test_self_intersection_check_on_simple_cases():
    t = np.linspace(0, np.pi, 50)
    assert not self_intersects(np.cos(t), np.sin(t))  # convex arc (fast path)
    t = np.linspace(0, 1.8 * np.pi, 80)
    assert not self_intersects(np.cos(t), np.sin(t))  # convex, turning > pi, open
    t = np.linspace(-0.3, 2 * np.pi + 0.3, 90)
    assert self_intersects(np.cos(t), np.sin(t))  # overlapping circle
    s = np.linspace(-1.2, 1.2, 101)
    assert self_intersects(s**2, s**3 - s)  # a loop (alpha curve)
    assert not self_intersects(s, np.sin(3 * s))  # wavy but a graph


@pytest.mark.parametrize("profile", ["asymmetric", "step", "irrational-step"])
@pytest.mark.parametrize("tolerance", [1e-4, 1e-7])
def test_tolerance_solve_meets_its_estimate_and_target(profile, tolerance):
    k = {
        "asymmetric": profiles.asymmetric_bump(),
        "step": profiles.step_profile(0.0),  # at F = 0.6: at F = 1 it is a loop
        "irrational-step": wingopt.Stiffness.domains(
            [0.128, 0.048, 0.096], [1 / 3, 2**-0.5], smoothness=0.0
        ),
    }[profile]
    scene = wingopt.Scene(stiffness=k, force=0.6 if profile == "step" else 1.0)
    if profile == "irrational-step" and tolerance < 1e-6:
        pytest.skip("second-order fallback: 1e-7 needs ~10^4 segments")
    shape = wingopt.solve(scene, tolerance=tolerance)
    assert shape.success and shape.stable
    sol = reference_for(wingopt.solve(scene, segments=800), scene, rtol=1e-13, atol=1e-14)
    err = max_error(shape, sol)
    assert err <= shape.error_estimate + 1e-12  # the estimate is honest
    assert shape.error_estimate <= tolerance and err <= tolerance


HELD_OUT = wingopt.Stiffness.gaussian_bumps(0.035, [(0.07, 0.3, 0.12), (0.05, 0.72, 0.09)])


@pytest.mark.parametrize("tolerance", [1e-3, 1e-4, 1e-7, 1e-10])
def test_tolerance_solve_meets_the_target_without_overshooting_it(tolerance):
    """The sharp estimate bounds the error, meets the target, and the error is within 10x
    of the target (no wasted resolution) on a kappa the N rule was not fitted to."""
    scene = wingopt.Scene(stiffness=HELD_OUT)
    wingopt.clear_caches()
    shape = wingopt.solve(scene, tolerance=tolerance)
    assert shape.success and shape.stable and shape.status is wingopt.Status.SUCCESS
    sol = reference_for(wingopt.solve(scene, segments=800), scene, rtol=1e-13, atol=1e-14)
    err = max_error(shape, sol)
    assert err <= shape.error_estimate + 1e-12 <= tolerance + 1e-12
    assert err >= tolerance / 10, (err, shape.segments)


def test_lean_branch_scan_starts_on_the_stable_wing_of_the_full_search():
    """The lean scan either starts on the full search's stable wing or declines (None), and
    the tolerance solve lands on that wing either way.  two_bump(2) is the declining case:
    its equilibria are loops that cross themselves (chord < 0), none a wing: the scan declines
    and the full search reports NO_WING."""
    declined = 0
    for k in (HELD_OUT, profiles.two_bump(2.0), profiles.asymmetric_bump()):
        scene = wingopt.Scene(stiffness=k)
        full = find_wing(scene, 64, polish="newton")
        start = scan_stable_wing(joint_stiffness(scene.nondimensional(), 64), 1.0)
        if full.status is wingopt.Status.NO_WING:
            assert start is None and full.branch == "looped"
            fast = wingopt.solve(scene, tolerance=1e-6)
            assert fast.status is wingopt.Status.NO_WING and fast.branch == "looped"
            declined += 1
            continue
        assert full.stable
        if start is None:
            declined += 1
        else:
            assert np.max(np.abs(start - full.segment_angle)) < 1e-2
        fast = wingopt.solve(scene, tolerance=1e-6)
        assert fast.stable and fast.branch == full.branch
        x, y, _ = fast.sample(full.s)
        assert np.max(np.hypot(x - full.x, y - full.y)) < 5e-3  # N = 64 against the converged shape
    assert declined <= 1
    # no stable wing (a loop with crossed ends, only a saddle): the scan declines, the full search reports
    loop = wingopt.Stiffness.constant(1.0 / (math.pi**2 * ref.elliptic_uniform(3.1).force_ratio))
    assert (
        scan_stable_wing(joint_stiffness(wingopt.Scene(stiffness=loop).nondimensional(), 64), 1.0)
        is None
    )


def _general_path(scene, tolerance, initial=None):
    """``solve(scene, tolerance=...)`` by the general path (the lean path skipped)."""
    return general_tolerance_solve(scene, tolerance, initial=initial)


@pytest.mark.parametrize(
    "stiffness",
    [
        HELD_OUT,
        profiles.asymmetric_bump(),
        wingopt.Stiffness.constant(0.06),
        profiles.fig6_crambidae(),
    ],
    ids=["held-out", "asymmetric", "uniform", "fig6d"],
)
@pytest.mark.parametrize("tolerance", [1e-3, 1e-7, 1e-10])
def test_lean_tolerance_solve_is_the_general_path_to_round_off(stiffness, tolerance):
    """The lean path (one scan, stacked Newton, level values on stacked arrays, one Shape) returns what
    the general path returns: the same N, positions to round-off, the same estimate, labels, stability
    and message -- for first solves and for repeat solves from the result."""
    for length, force in ((1.0, 1.0), (2.0, 1.5)):
        k = stiffness if length == 1.0 else stiffness.with_length(length).scaled(force * length**2)
        scene = wingopt.Scene(stiffness=k, force=force, length=length)
        wingopt.clear_caches()
        lean = wingopt.solve(scene, tolerance=tolerance)
        assert lean.solver_status is SolverStatus.NEWTON_KKT_CONVERGED  # the lean path answered
        for start in (None, lean):
            got = (
                lean if start is None else wingopt.solve(scene, tolerance=tolerance, initial=start)
            )
            ref = _general_path(
                scene, tolerance, initial=None if start is None else _general_path(scene, tolerance)
            )
            assert got.segments == ref.segments and got.scheme == ref.scheme == "richardson"
            assert got.status is ref.status is wingopt.Status.SUCCESS
            assert (
                got.stable
                and ref.stable
                and got.unstable_directions == ref.unstable_directions == 0
            )
            assert got.branch == ref.branch and got.self_intersecting == ref.self_intersecting
            assert got.solver_status in NEWTON_STATUSES and ref.solver_status in NEWTON_STATUSES
            for name in ("s", "x", "y", "kappa"):
                np.testing.assert_allclose(
                    getattr(got, name), getattr(ref, name), rtol=0, atol=1e-13 * length
                )
            np.testing.assert_allclose(got.phi, ref.phi, rtol=0, atol=1e-13)
            np.testing.assert_allclose(got.segment_angle, ref.segment_angle, rtol=0, atol=1e-13)
            for name in ("force", "chord", "area", "bending_energy", "action"):
                assert getattr(got, name) == pytest.approx(getattr(ref, name), rel=1e-12, abs=1e-13)
            assert abs(got.reaction - ref.reaction) < 1e-12
            assert got.error_estimate == pytest.approx(ref.error_estimate, rel=1e-4, abs=1e-14)
            assert sorted(got._internals.level_angles) == sorted(ref._internals.level_angles)
            for m, th in got._internals.level_angles.items():
                np.testing.assert_allclose(th, ref._internals.level_angles[m], rtol=0, atol=1e-13)

            def richardson(msg):
                return msg[msg.index("; Richardson") : msg.rindex("):")]

            assert richardson(got.message) == richardson(ref.message)
            assert got.message.endswith("; result: stable wing") and ref.message.endswith(
                "; result: stable wing"
            )
            for name, value in got.residuals.items():
                assert value < 1e-12 and ref.residuals[name] < 1e-12
            assert (
                got._internals.raw.spec.segments == 8 * got.segments and got._internals.raw.success
            )


def test_lean_scan_level_and_segment_crossing():
    assert shooting_scan_level((8, 16, 32, 64)) == 32
    assert shooting_scan_level((11, 22, 44, 88)) == 44
    assert shooting_scan_level((26, 52, 104, 208)) == 52
    assert shooting_scan_level((65, 130, 260, 520)) == 32
    # the shooting recursion (y carried as y / h) is the plain one, theta_j = theta_{j-1} - h F y_j / kappa_j,
    # to round-off; without sensitivities it gives the same angles and heights; dy_N is y_N's derivative
    kj = wingopt.Scene(stiffness=HELD_OUT).nondimensional().stiffness(np.linspace(0, 1, 45))
    grid = np.linspace(0.01, 3.1, 50)
    theta, x_end, y_end, dy_end = discrete_shoot(kj, 1.0, grid)
    h = 1.0 / 44
    th, x, y = grid.copy(), h * np.cos(grid), h * np.sin(grid)
    plain = [th]
    for j in range(1, 44):
        th = th - h * 1.0 * y / kj[j]
        x, y = x + h * np.cos(th), y + h * np.sin(th)
        plain.append(th)
    np.testing.assert_allclose(theta, np.array(plain), rtol=0, atol=1e-13)
    np.testing.assert_allclose(x_end, x, rtol=0, atol=1e-14)
    np.testing.assert_allclose(y_end, y, rtol=0, atol=1e-14)
    fast, none_x, fast_y, none_dy = discrete_shoot(kj, 1.0, grid, sensitivity=False)
    assert none_x is None and none_dy is None
    assert np.array_equal(fast, theta) and np.array_equal(fast_y, y_end)
    step = 1e-6
    fd = (discrete_shoot(kj, 1.0, grid + step)[2] - discrete_shoot(kj, 1.0, grid - step)[2]) / (
        2 * step
    )
    np.testing.assert_allclose(dy_end, fd, rtol=1e-6, atol=1e-8)
    # the pair test without the convex shortcut agrees with self_intersects
    for t in (np.linspace(0, 1.8 * np.pi, 40), np.linspace(-0.3, 2 * np.pi + 0.3, 90)):
        assert segments_cross(np.cos(t), np.sin(t)) == self_intersects(np.cos(t), np.sin(t))
    s = np.linspace(-1.2, 1.2, 101)
    assert segments_cross(s**2, s**3 - s) and not segments_cross(s, np.sin(3 * s))


def test_scalar_pair_test_agrees_with_the_chunked_one():
    """Short polylines are tested in plain floats; the answers are the chunked numpy test's."""
    rng = np.random.default_rng(5)
    polylines = []
    for t in range(600):
        n = int(rng.integers(4, SCALAR_PAIRS + 2))
        if t % 3 == 0:
            x, y = np.cumsum(rng.normal(size=n)), np.cumsum(rng.normal(size=n))
        elif t % 3 == 1:
            th = np.cumsum(rng.normal(0.5, 0.3, size=n - 1))
            x, y = (
                np.concatenate([[0], np.cumsum(np.cos(th))]),
                np.concatenate([[0], np.cumsum(np.sin(th))]),
            )
        else:
            x, y = np.arange(n, dtype=float), 1e-17 * rng.normal(size=n)  # nearly collinear
        polylines.append((x, y))
    assert (
        max(x.size - 1 for x, _ in polylines) <= SCALAR_PAIRS
    )  # the default takes the scalar test
    scalar = [segments_cross(x, y) for x, y in polylines]
    chunked = [segments_cross(x, y, scalar_pairs=0) for x, y in polylines]
    assert scalar == chunked and 50 < sum(scalar) < 550


# ---------------------------------------------------------------- one nondimensionalisation per solve
def _nondimensional_counter(monkeypatch):
    """Record the scene of every Scene.nondimensional() call."""
    calls = []
    original = wingopt.Scene.nondimensional

    def counted(self):
        calls.append(self)
        return original(self)

    monkeypatch.setattr(wingopt.Scene, "nondimensional", counted)
    return calls


_BUMP = profiles.asymmetric_bump()
_ONE_SOLVE = {
    "plain": (
        wingopt.Scene(
            stiffness=wingopt.Stiffness.constant(0.05).with_length(1.5).scaled(2.0 * 1.5**2),
            force=2.0,
        ),
        dict(segments=60),
    ),
    "tolerance": (wingopt.Scene(stiffness=_BUMP, force=1.1), dict(tolerance=1e-4)),
    "pressure": (
        wingopt.Scene(
            stiffness=profiles.fig2c_nonuniform(),
            force=0.8,
            end="clamped",
            end_angle=-1.1,
            pressure=1.0,
        ),
        dict(tolerance=1e-4),
    ),
    "displacement": (
        wingopt.Scene(stiffness=_BUMP, chord=0.5, pressure=0.7, force=1.3),
        dict(tolerance=1e-4),
    ),
    "displacement, N": (wingopt.Scene(stiffness=_BUMP, chord=0.5, force=1.3), dict(segments=60)),
    "richardson": (
        wingopt.Scene(stiffness=_BUMP, force=1.2, start="clamped", start_angle=1.3),
        dict(segments=20, scheme="richardson"),
    ),
}


@pytest.mark.parametrize("name", list(_ONE_SOLVE))
def test_a_solve_nondimensionalises_its_scene_once(name, monkeypatch):
    scene, kw = _ONE_SOLVE[name]
    wingopt.clear_caches()
    calls = _nondimensional_counter(monkeypatch)
    first = wingopt.solve(scene, **kw)
    assert first.success, first.message
    # from cold caches: once for the scene, and at most once for the unit-force scene whose stiffness
    # samples the joint cache keeps for every force (per profile, length and resolution)
    assert sum(c is scene for c in calls) == 1
    assert len(calls) <= 2 and all(c is scene or c.force == 1.0 for c in calls)
    calls.clear()
    again = wingopt.solve(scene, **kw)
    assert len(calls) == 1 and calls[0] is scene
    assert np.array_equal(again.x, first.x)


def test_a_series_step_nondimensionalises_its_scene_once(monkeypatch):
    scene = wingopt.Scene(
        stiffness=profiles.fig2c_nonuniform(),
        force=0.8,
        end="clamped",
        end_angle=-1.1,
        pressure=1.0,
    )
    values = [1.0, 1.05, 1.1]
    wingopt.series(scene, "pressure", values, tolerance=1e-4)  # fills the stiffness caches
    calls = _nondimensional_counter(monkeypatch)
    ser = wingopt.series(scene, "pressure", values, tolerance=1e-4)
    assert ser.success
    assert len(calls) == len(values)
    first = wingopt.solve(scene.replace(pressure=1.0), tolerance=1e-4)
    calls.clear()
    wingopt.solve(scene.replace(pressure=1.05), tolerance=1e-4, initial=first)
    assert len(calls) == 1


def test_success_is_a_function_of_status():
    """One table: SUCCESS and UNSTABLE_FIT succeed, every other status is a failure; a Shape whose
    success disagrees with its status cannot be made, and a saved Shape reads back consistent."""
    assert {s for s, ok in SUCCEEDS.items() if ok} == {Status.SUCCESS, Status.UNSTABLE_FIT}
    assert FAILURES == frozenset(Status) - {Status.SUCCESS, Status.UNSTABLE_FIT}
    assert {Status.NO_WING, Status.NO_STABLE_WING} <= FAILURES & CONVERGED
    shape = wingopt.solve(wingopt.Scene(stiffness=profiles.asymmetric_bump()), 40)
    with pytest.raises(ValueError, match="disagrees with status"):
        dataclasses.replace(shape, status=Status.NO_WING)
    rod = wingopt.solve(wingopt.Scene(stiffness=wingopt.Stiffness.constant(1.0)), 20)
    assert rod.success is succeeded(rod.status) is False and rod.converged


@pytest.mark.parametrize("tol", [1e-3, 1e-6])
def test_lean_levels_label_inputs_are_per_level(tol, monkeypatch):
    """The lean path's branch labels read each level's own N_k + 1 nodes (extremes, turning,
    chord, max cos phi), as the per-level slices give them."""
    from wingopt.forward import accuracy

    seen, built = [], []
    label, init = accuracy.branch_label, accuracy._LeanLevels.__init__

    def spy_label(*v):
        seen.append(v)
        return label(*v)

    def spy_init(self, *a, **k):
        init(self, *a, **k)
        built.append(self)

    monkeypatch.setattr(accuracy, "branch_label", spy_label)
    monkeypatch.setattr(accuracy._LeanLevels, "__init__", spy_init)
    wingopt.clear_caches()
    wingopt.solve(wingopt.Scene(stiffness=profiles.asymmetric_bump()), tolerance=tol)
    assert built
    for lv in built:
        for k in range(len(lv.stack.segments)):
            xy, phi = lv.xy[:, lv.node0[k] : lv.node0[k + 1]], lv.level_phi(k)
            assert xy.shape[1] == lv.stack.segments[k] + 1
            want = (xy[1].max(), xy[1].min(), phi.max() - phi.min(), xy[0, -1], np.cos(phi).max())
            assert seen.pop(0)[:5] == tuple(float(w) for w in want)
