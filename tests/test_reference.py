"""Tests of the independent reference solvers (wingopt.references).

Oracle values are from /work/shared/notes/physics.md (uniform elastica table).
"""

import dataclasses
import math

import numpy as np
import pytest

import wingopt
from wingopt import Scene, Status, Stiffness, profiles
from wingopt import references as ref

# alpha (deg), F/F_cr, x(1), y_max  -- physics.md oracle table
ORACLE = [
    (30.0, 1.035121, 0.932432, 0.161950),
    (60.0, 1.151720, 0.741020, 0.296604),
    (90.0, 1.393204, 0.456947, 0.381380),
    (120.0, 1.884801, 0.123160, 0.401585),
]


def fd_moment(sol, kappa_fun, h=1e-3):
    """kappa(s) phi'(s) from 4th-order central differences of the solution's sample()."""
    s = np.linspace(2 * h, 1 - 2 * h, 301)
    p = [sol.sample(s + j * h)[2] for j in (-2, -1, 1, 2)]
    dphi = (p[0] - 8 * p[1] + 8 * p[2] - p[3]) / (12 * h)
    return s, kappa_fun(s) * dphi


def generalized_first_integral(sol, s):
    """M0 - F y + lam x + (p/2)(|r - c|^2 - |c|^2) with c = (x(1)/2, 0), at s."""
    x, y, _ = sol.sample(s)
    d = sol.chord
    return (
        sol.moment0
        - sol.force * y
        + sol.reaction * x
        + 0.5 * sol.pressure * (x * x + y * y - d * x)
    )


# --------------------------------------------------------------------------- elliptic oracle
@pytest.mark.parametrize("alpha_deg, ratio, chord, y_max", ORACLE)
def test_elliptic_matches_oracle_table(alpha_deg, ratio, chord, y_max):
    kappa = 0.3
    e = ref.elliptic_uniform(math.radians(alpha_deg), kappa=kappa, n=401)
    assert e.force_ratio == pytest.approx(ratio, abs=6e-7)
    assert e.force == pytest.approx(ratio * math.pi**2 * kappa, rel=1e-6)
    assert e.chord == pytest.approx(chord, abs=6e-7)
    assert e.y_max == pytest.approx(y_max, abs=6e-7)
    # Arrays: shape, end conditions, arch height at s = 1/2, symmetry phi(1) = -alpha.
    for arr in (e.s, e.x, e.y, e.phi, e.kappa_phi_prime):
        assert arr.shape == (401,)
    assert e.x[-1] == pytest.approx(e.chord, abs=1e-14)
    assert e.y[200] == pytest.approx(e.y_max, abs=1e-14)
    assert e.phi[0] == pytest.approx(math.radians(alpha_deg), abs=1e-14)
    assert e.phi[-1] == pytest.approx(-math.radians(alpha_deg), abs=1e-12)
    assert np.all(np.diff(e.phi) < 0)  # a wing turns clockwise
    assert abs(e.kappa_phi_prime[0]) < 1e-12 and abs(e.kappa_phi_prime[-1]) < 1e-12
    # The closed-form x, y are the integrals of (cos phi, sin phi): check with Simpson.
    from scipy.integrate import cumulative_simpson

    x_int = cumulative_simpson(np.cos(e.phi), x=e.s, initial=0.0)
    y_int = cumulative_simpson(np.sin(e.phi), x=e.s, initial=0.0)
    assert np.max(np.abs(x_int - e.x)) < 1e-7 and np.max(np.abs(y_int - e.y)) < 1e-7


def test_elliptic_ends_meet_and_tallest_arch():
    e = ref.elliptic_uniform(math.radians(130.7099))
    assert abs(e.chord) < 1e-6
    assert e.m == pytest.approx(0.826115, abs=1e-6)
    assert e.force_ratio == pytest.approx(2.183379, abs=1e-6)
    tall = ref.elliptic_uniform(math.radians(113.744))
    assert tall.y_max == pytest.approx(0.403140, abs=1e-6)
    # It is the maximum: neighbours are lower.
    for d in (-1.0, 1.0):
        assert ref.elliptic_uniform(math.radians(113.744 + d)).y_max < tall.y_max


@pytest.mark.parametrize("alpha_deg", [5.0, 45.0, 90.0, 130.0, 170.0, 179.0])
def test_elliptic_alpha_for_force_inverts(alpha_deg):
    kappa = 0.05
    e = ref.elliptic_uniform(math.radians(alpha_deg), kappa=kappa)
    assert ref.elliptic_alpha_for_force(e.force, kappa) == pytest.approx(
        math.radians(alpha_deg), abs=1e-9
    )


def test_elliptic_alpha_for_force_below_buckling_raises():
    with pytest.raises(ValueError, match="force"):
        ref.elliptic_alpha_for_force(0.9 * math.pi**2, 1.0)
    with pytest.raises(ValueError, match="alpha"):
        ref.elliptic_uniform(math.pi)


# --------------------------------------------------------------------------- shooting, uniform
@pytest.mark.parametrize("alpha_deg", [60.0, 90.0, 120.0])
def test_shoot_uniform_matches_elliptic(alpha_deg):
    kappa = 0.1
    e = ref.elliptic_uniform(math.radians(alpha_deg), kappa=kappa)
    sol = ref.shoot(Stiffness.constant(kappa), force=e.force)
    assert sol.success and sol.status is Status.SUCCESS
    assert sol.phi0 == pytest.approx(e.alpha, abs=1e-9)
    assert sol.chord == pytest.approx(e.chord, abs=1e-9)
    assert ref.max_shape_error(sol.s, sol.x, sol.y, e) < 1e-9
    assert np.max(np.abs(sol.phi - e.sample(sol.s)[2])) < 1e-9
    assert sol.area == pytest.approx(e.area, abs=1e-9)
    assert sol.energy == pytest.approx(e.energy, abs=1e-9)
    assert sol.reaction == 0.0 and sol.is_wing
    # Second first integral (pendulum energy), not built into the scheme:
    phi_prime = sol.kappa_phi_prime / kappa
    energy = 0.5 * kappa * phi_prime**2 - e.force * np.cos(sol.phi)
    assert np.max(np.abs(energy + e.force * math.cos(e.alpha))) < 1e-9


def test_shoot_accepts_plain_callable_and_samples_dense_output():
    kappa = 0.1
    e = ref.elliptic_uniform(math.radians(75.0), kappa=kappa)
    sol = ref.shoot(lambda s: np.full_like(s, kappa), force=e.force)
    s = np.array([0.0, 0.123456, 0.5, 0.987654, 1.0])
    x, y, phi = sol.sample(s)
    xe, ye, phie = e.sample(s)
    assert x.shape == (5,) and np.max(np.abs(x - xe)) < 1e-9 and np.max(np.abs(y - ye)) < 1e-9
    assert np.max(np.abs(phi - phie)) < 1e-9


def test_shoot_all_pinned_uniform_roots():
    kappa = 1.0 / (1.5 * math.pi**2)  # F / F_cr = 1.5 at F = 1: only the first mode
    alpha = ref.elliptic_alpha_for_force(1.0, kappa)
    roots = ref.shoot_all_pinned(kappa, 1.0)
    phi0 = [r.phi0 for r in roots]
    assert len(roots) == 3
    assert phi0[0] == pytest.approx(alpha, abs=1e-9)
    assert phi0[1] == pytest.approx(math.pi, abs=1e-9)  # inverted straight rod
    assert phi0[2] == pytest.approx(2 * math.pi - alpha, abs=1e-9)  # mirror image
    assert roots[0].is_wing and not roots[1].is_wing and not roots[2].is_wing
    assert roots[1].chord == pytest.approx(-1.0, abs=1e-9)
    assert all(r.success for r in roots)


# --------------------------------------------------------------------------- shooting, non-uniform
@pytest.mark.parametrize(
    "kappa", [profiles.two_bump(2), profiles.asymmetric_bump()], ids=["two_bump2", "asymmetric"]
)
def test_shoot_nonuniform_first_integral_and_bc(kappa):
    sol = ref.shoot(kappa, force=1.0)
    assert sol.success and sol.is_wing
    assert abs(sol.y[-1]) < 1e-9
    assert abs(sol.kappa_phi_prime[0]) < 1e-12 and abs(sol.kappa_phi_prime[-1]) < 1e-9
    # Moment integrated from (kappa phi')' = -F sin phi agrees with the first integral.
    assert sol.first_integral_residual < 1e-9
    # kappa phi' from differentiating the dense-output phi (independent of the scheme).
    s, m_fd = fd_moment(sol, kappa.on_unit_interval())
    assert np.max(np.abs(m_fd - generalized_first_integral(sol, s))) < 1e-8
    # phi' < 0 wherever y > 0 (turns towards the chord).
    assert np.all(sol.kappa_phi_prime[1:-1] < 0)


def test_step_profile_breakpoints_are_restarts():
    kappa = profiles.step_profile(0.0)  # sharp jumps at 0.3 and 0.7
    sol = ref.shoot(kappa, force=1.0)
    assert sol.success and abs(sol.y[-1]) < 1e-9
    bvp = ref.bvp_peer(kappa, force=1.0, tol=1e-8, guess=sol)
    assert bvp.success
    assert ref.max_shape_error(sol.s, sol.x, sol.y, bvp) < 1e-7


def test_displacement_control_round_trip():
    kappa = profiles.asymmetric_bump()
    load = ref.shoot(kappa, force=1.0)
    disp = ref.shoot(kappa, chord=load.chord)
    assert disp.success
    assert disp.force == pytest.approx(1.0, abs=1e-9)
    assert disp.phi0 == pytest.approx(load.phi0, abs=1e-9)
    # And the other way: a given chord -> F -> load control gives the chord back.
    disp2 = ref.shoot(kappa, chord=0.3)
    assert disp2.success and disp2.is_wing
    assert disp2.chord == pytest.approx(0.3, abs=1e-10)
    back = ref.shoot(kappa, force=disp2.force, guess={"phi0": disp2.phi0})
    assert back.chord == pytest.approx(0.3, abs=1e-9)
    assert ref.max_shape_error(back.s, back.x, back.y, disp2) < 1e-9


# --------------------------------------------------------------------------- Euler peer
def test_euler_shooting_first_order():
    kappa = profiles.asymmetric_bump()
    exact = ref.shoot(kappa, force=1.0, rtol=1e-13, atol=1e-14)
    steps = np.array([500, 1000, 2000, 4000])
    errors = []
    for n in steps:
        e = ref.euler_shooting(kappa, force=1.0, steps=int(n))
        assert e.success and e.s.shape == (n + 1,)
        assert abs(e.y[-1]) < 1e-12
        errors.append(ref.max_shape_error(e.s, e.x, e.y, exact))
    slope = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert 0.8 < -slope < 1.2
    assert errors[-1] < 5.0 / steps[-1]


# --------------------------------------------------------------------------- solve_bvp peer
def test_bvp_peer_agrees_with_shoot():
    kappa = profiles.asymmetric_bump()
    sol = ref.shoot(kappa, force=1.0)
    bvp = ref.bvp_peer(kappa, force=1.0, tol=1e-6)  # default plain-arc guess
    assert bvp.success and bvp.is_wing
    assert ref.max_shape_error(sol.s, sol.x, sol.y, bvp) < 1e-6
    assert bvp.phi0 == pytest.approx(sol.phi0, abs=1e-6)
    assert abs(bvp.reaction) < 1e-8
    assert bvp.first_integral_residual < 1e-6  # not built into the BVP formulation
    for arr in (bvp.s, bvp.x, bvp.y, bvp.phi, bvp.kappa_phi_prime):
        assert arr.shape == (2001,)


def test_bvp_peer_from_guess_and_displacement_control():
    kappa = profiles.two_bump(2)
    sol = ref.shoot(kappa, force=1.0)
    bvp = ref.bvp_peer(kappa, force=1.0, tol=1e-8, guess={"s": sol.s, "phi": sol.phi})
    assert bvp.success
    assert ref.max_shape_error(sol.s, sol.x, sol.y, bvp) < 1e-8
    disp = ref.bvp_peer(kappa, chord=sol.chord, tol=1e-8, guess=sol)
    assert disp.success
    assert disp.force == pytest.approx(1.0, abs=1e-7)
    assert disp.chord == pytest.approx(sol.chord, abs=1e-9)


# --------------------------------------------------------------------------- other end conditions
def test_pinned_clamped_boundary_conditions_and_first_integral():
    kappa = profiles.asymmetric_bump()
    kfun = kappa.on_unit_interval()
    pp = ref.shoot(kappa, force=1.0)
    # Clamped at the pinned-pinned end angle: the same solution, lam = 0.
    same = ref.shoot(kappa, force=1.0, end="clamped", end_angle=pp.phi[-1], guess=pp)
    assert same.success
    assert abs(same.reaction) < 1e-9 and same.phi0 == pytest.approx(pp.phi0, abs=1e-9)
    target = pp.phi[-1] + 0.1
    pc = ref.shoot(kappa, force=1.0, end="clamped", end_angle=target)  # default guess
    assert pc.success and pc.end == "clamped"
    assert abs(pc.y[-1]) < 1e-9 and abs(pc.phi[-1] - target) < 1e-9
    assert abs(pc.kappa_phi_prime[0]) < 1e-12  # pinned start
    assert abs(pc.reaction) > 1e-3  # a clamped end carries a vertical reaction
    assert pc.first_integral_residual < 1e-9
    s, m_fd = fd_moment(pc, kfun)
    assert np.max(np.abs(m_fd - generalized_first_integral(pc, s))) < 1e-8
    # Clamped start, pinned end.
    cp = ref.shoot(
        kappa,
        force=1.0,
        start="clamped",
        start_angle=pp.phi0 + 0.1,
        guess={"moment": 0.0, "reaction": 0.0},
    )
    assert cp.success and cp.phi0 == pytest.approx(pp.phi0 + 0.1, abs=1e-15)
    assert abs(cp.y[-1]) < 1e-9 and abs(cp.kappa_phi_prime[-1]) < 1e-9
    s, m_fd = fd_moment(cp, kfun)
    assert np.max(np.abs(m_fd - generalized_first_integral(cp, s))) < 1e-8


def test_pressure_boundary_conditions_and_first_integral():
    kappa = profiles.asymmetric_bump()
    kfun = kappa.on_unit_interval()
    base = ref.shoot(kappa, force=1.0)
    inflated = ref.shoot(kappa, force=1.0, pressure=0.5)  # default: continuation from p = 0
    assert inflated.success and inflated.pressure == 0.5
    assert inflated.residual < 1e-9  # y(1) = 0, kappa phi'(1) = 0 and x(1) = d
    assert abs(inflated.y[-1]) < 1e-9 and abs(inflated.kappa_phi_prime[-1]) < 1e-9
    assert inflated.area > base.area  # p > 0 pushes outward
    # The p-term of the first integral is quadratic: a real check of the integration.
    assert inflated.first_integral_residual < 1e-9
    s, m_fd = fd_moment(inflated, kfun)
    assert np.max(np.abs(m_fd - generalized_first_integral(inflated, s))) < 1e-8
    tense = ref.shoot(kappa, force=1.0, pressure=-0.5, guess=base)
    assert tense.success and tense.area < base.area
    # Displacement control with pressure: F is solved for at the given chord.
    disp0 = ref.shoot(profiles.two_bump(2), chord=0.3)
    disp = ref.shoot(profiles.two_bump(2), chord=0.3, pressure=2.0, guess=disp0)
    assert disp.force != pytest.approx(disp0.force, abs=1e-3)
    assert disp.success and abs(disp.chord - 0.3) < 1e-9 and abs(disp.y[-1]) < 1e-9
    assert disp.first_integral_residual < 1e-9
    # Round trip: load control at that F and p gives the chord back.
    back = ref.shoot(profiles.two_bump(2), force=disp.force, pressure=2.0, guess=disp)
    assert back.success and back.chord == pytest.approx(0.3, abs=1e-9)


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: ref.shoot(0.1, force=float("nan")), "force"),
        (lambda: ref.shoot(0.1, force=1.0, end="free"), "end"),
        (
            lambda: ref.shoot(0.1, force=1.0, end="fixed", end_angle=0.1),
            "end",
        ),  # Scene's term: clamped
        (lambda: ref.shoot(0.1, force=1.0, start="hinged"), "start"),
        (lambda: ref.shoot(0.1, force=1.0, end="clamped"), "end_angle"),
        (lambda: ref.shoot(0.1, force=1.0, start="clamped"), "start_angle"),
        (lambda: ref.shoot(0.1, force=1.0, pressure=float("inf")), "pressure"),
        (lambda: ref.shoot(0.1, chord=1.5), "chord"),
        (lambda: ref.shoot(0.1, force=1.0, guess={"phi_0": 1.0}), "guess"),
        (lambda: ref.shoot(lambda s: 0.1 - s, force=1.0), "kappa"),
        (lambda: ref.shoot(lambda s: np.full_like(s, np.nan), force=1.0), "kappa"),
        (lambda: ref.shoot_all_pinned(0.1, force=float("nan")), "force"),
        (lambda: ref.euler_shooting(0.1, force=float("nan")), "force"),
        (lambda: ref.bvp_peer(0.1, force=float("nan")), "force"),
        (lambda: ref.bvp_peer(0.1, tol=-1.0), "tol"),
        (lambda: ref.elliptic_uniform(0.5, kappa=0.0), "kappa"),
        (lambda: ref.max_shape_error(np.zeros(3), np.zeros(2), np.zeros(3), lambda s: (s, s)), "x"),
    ],
)
def test_bad_input_raises_value_error_naming_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call()


def test_bad_types_raise_type_error():
    with pytest.raises(TypeError, match="kappa"):
        ref.shoot("stiff", force=1.0)
    with pytest.raises(TypeError, match="force"):
        ref.shoot(0.1, force="one")
    with pytest.raises(TypeError, match="steps"):
        ref.euler_shooting(0.1, steps=10.5)


def test_below_buckling_is_reported_not_raised():
    sol = ref.shoot(1.0, force=1.0)  # F = 1 < pi^2: only the straight rod
    assert not sol.success and sol.status is Status.NOT_CONVERGED
    assert sol.message  # the reason (no sign change of y(1)) is for people, not for code
    euler = ref.euler_shooting(1.0, force=1.0, steps=200)
    assert not euler.success and euler.status is Status.NOT_CONVERGED


# --------------------------------------------------------------------------- result contract
def test_results_share_one_frozen_contract():
    kappa = profiles.asymmetric_bump()
    results = [
        ref.shoot(kappa, force=1.0),
        ref.shoot(kappa, chord=0.3),
        ref.euler_shooting(kappa, force=1.0, steps=500),
        ref.bvp_peer(kappa, force=1.0, tol=1e-6),
        *ref.shoot_all_pinned(kappa, 1.0),
        ref.elliptic_uniform(1.0, kappa=0.1),
    ]
    for sol in results:
        assert dataclasses.is_dataclass(sol)
        assert isinstance(sol.success, bool) and sol.success
        assert isinstance(sol.status, Status) and sol.status is Status.SUCCESS
        assert isinstance(sol.message, str) and sol.message
        assert isinstance(sol.nfev, int) and isinstance(sol.wall_time, float)
        assert sol.wall_time > 0.0
        with pytest.raises(dataclasses.FrozenInstanceError):
            sol.success = False
    for sol in results[:4]:
        assert sol.nfev > 0
    assert ref.bvp_peer(kappa, force=1.0, tol=1e-6).mesh_size >= 50
    changed = dataclasses.replace(results[0], message="edited")
    assert changed.message == "edited" and results[0].message != "edited"


def test_fixed_end_is_rejected_with_the_scene_term():
    with pytest.raises(ValueError, match=r"end must be one of .*did you mean 'clamped'"):
        ref.shoot(0.1, force=1.0, end="fixed", end_angle=0.1)
    sol = ref.shoot(profiles.asymmetric_bump(), force=1.0, end="CLAMPED", end_angle=-1.0)
    assert sol.success and sol.end == "clamped"


# --------------------------------------------------------------------------- Scene input
@pytest.mark.parametrize(
    "changes",
    [{}, {"pressure": 0.6, "end": "clamped", "end_angle": -1.0}, {"chord": 0.8}],
    ids=["load", "pressure_clamped", "chord"],
)
def test_shoot_accepts_the_scene_given_to_solve(changes):
    # Dimensional units: L = 2, F = 3; shoot works on scene.nondimensional().
    stiffness = profiles.asymmetric_bump().with_length(2.0).scaled(12.0)
    scene = Scene(stiffness=stiffness, force=3.0, **changes)
    shape = wingopt.solve(scene, segments=400)
    sol = ref.shoot(scene)
    assert shape.success and sol.success and sol.status is Status.SUCCESS
    assert sol.start == scene.start and sol.end == scene.end
    x, y, _ = sol.sample(np.asarray(shape.s) / scene.length)
    err = np.max(np.hypot(shape.x - x * scene.length, shape.y - y * scene.length))
    assert err < 1e-4 * scene.length  # the midpoint scheme's O(N^-2) error at N = 400
    nd = scene.nondimensional()
    same = ref.shoot(
        nd.stiffness,
        force=nd.force,
        pressure=nd.pressure,
        chord=nd.chord,
        start=nd.start,
        end=nd.end,
        start_angle=nd.start_angle,
        end_angle=nd.end_angle,
    )
    np.testing.assert_array_equal(sol.y, same.y)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"force": 2.0}, "force"),
        ({"pressure": 0.1}, "pressure"),
        ({"chord": 0.5}, "chord"),
        ({"end": "clamped"}, "end"),
    ],
)
def test_shoot_scene_conflicting_arguments_raise(kwargs, name):
    scene = Scene(stiffness=profiles.asymmetric_bump(), force=1.0)
    with pytest.raises(ValueError, match=name):
        ref.shoot(scene, **kwargs)


# --------------------------------------------------------------------------- solve_bvp peer: pressure, clamped
def _fig4b_scene(pressure=1.0, end="clamped"):
    """problems.fig4b_pressure: Fig 2(c) kappa, F = 0.8, clamped at phi(L) of the p = 0 wing."""
    kappa = profiles.fig2c_nonuniform()
    if end == "pinned":
        return Scene(stiffness=kappa, force=0.8, pressure=pressure)
    base = wingopt.solve(Scene(stiffness=kappa, force=0.8), segments=150)
    return Scene(
        stiffness=kappa, force=0.8, pressure=pressure, end="clamped", end_angle=float(base.phi[-1])
    )


def _clamped_scene():
    """Clamped-clamped with p != 0 in dimensional units (L = 2, F = 3.6): the benchmark's second scene."""
    stiffness = profiles.asymmetric_bump().with_length(2.0).scaled(12.0)
    return Scene(
        stiffness=stiffness,
        force=3.6,
        pressure=0.9,
        start="clamped",
        start_angle=1.3,
        end="clamped",
        end_angle=-1.6,
    )


@pytest.mark.parametrize(
    "make",
    [
        _fig4b_scene,
        lambda: _fig4b_scene(end="pinned"),
        lambda: _fig4b_scene(pressure=-0.6),
        _clamped_scene,
    ],
    ids=["fig4b", "fig4b_kappa_pinned_pinned", "fig4b_tension", "clamped_clamped"],
)
def test_bvp_scene_peer_agrees_with_shoot_and_solve(make):
    scene = make()
    nd = scene.nondimensional()
    sol = ref.shoot(scene, rtol=1e-12, atol=1e-13)
    bvp = ref.bvp_scene_peer(scene, tol=1e-8)  # from its plain arc
    assert sol.success and bvp.success and bvp.status is Status.SUCCESS and bvp.is_wing
    assert (bvp.start, bvp.end, bvp.pressure) == (scene.start, scene.end, nd.pressure)
    # two independent code paths (collocation on m' vs shooting on the first integral)
    assert ref.max_shape_error(sol.s, sol.x, sol.y, bvp) < 1e-9
    assert bvp.reaction == pytest.approx(sol.reaction, abs=1e-8)
    assert bvp.chord == pytest.approx(sol.chord, abs=1e-9)
    assert bvp.moment0 == pytest.approx(sol.moment0, abs=1e-7)
    assert bvp.area == pytest.approx(sol.area, abs=1e-8)
    assert bvp.first_integral_residual < 1e-9 and bvp.residual < 1e-9
    assert abs(bvp.y[-1]) < 1e-12
    for which, i, angle in (("start", 0, nd.start_angle), ("end", -1, nd.end_angle)):
        if getattr(nd, which) == "clamped":
            assert bvp.phi[i] == pytest.approx(angle, abs=1e-10)
        else:
            assert abs(bvp.kappa_phi_prime[i]) < 1e-10
    if nd.pinned_pinned:
        assert abs(bvp.reaction) < 1e-8
    # IPOPT lifted model at N = 400 (midpoint, second order), resampled with Shape.sample
    shape = wingopt.solve(scene, segments=400)
    L = scene.length
    assert shape.success
    xs, ys, _ = shape.sample(bvp.s * L)
    assert np.max(np.hypot(xs - bvp.x * L, ys - bvp.y * L)) < 1e-4 * L
    xs, ys, _ = shape.sample(sol.s * L)
    assert np.max(np.hypot(xs - sol.x * L, ys - sol.y * L)) < 1e-4 * L
    # warm starts: from the wingopt Shape (scene units) and from the shooting result
    for guess in (shape, sol):
        warm = ref.bvp_scene_peer(scene, tol=1e-8, guess=guess)
        assert warm.success and ref.max_shape_error(sol.s, sol.x, sol.y, warm) < 1e-9


def test_bvp_scene_peer_contract_and_displacement_control():
    scene = _fig4b_scene(end="pinned")
    bvp = ref.bvp_scene_peer(scene, tol=1e-8, n_out=501)
    assert dataclasses.is_dataclass(bvp) and bvp.method == "bvp" and bvp.s.shape == (501,)
    assert bvp.nfev > 0 and bvp.wall_time > 0 and bvp.mesh_size >= 50
    with pytest.raises(dataclasses.FrozenInstanceError):
        bvp.success = False
    # p = 0 pinned-pinned: the same equilibrium as the p = 0 peer
    p0 = scene.replace(pressure=0.0)
    assert (
        ref.max_shape_error(
            bvp.s,
            *ref.bvp_peer(p0.nondimensional().stiffness, tol=1e-8).sample(bvp.s)[:2],
            ref.bvp_scene_peer(p0, tol=1e-8),
        )
        < 1e-9
    )
    # displacement control at the load-control chord gives back F (unit force scale)
    disp = ref.bvp_scene_peer(scene.replace(chord=bvp.chord), tol=1e-8, guess=bvp)
    assert disp.success and disp.force == pytest.approx(1.0, abs=1e-7)
    assert ref.max_shape_error(bvp.s, bvp.x, bvp.y, disp) < 1e-8
    with pytest.raises(TypeError, match="scene"):
        ref.bvp_scene_peer(profiles.fig2c_nonuniform())
    with pytest.raises(ValueError, match="tol"):
        ref.bvp_scene_peer(scene, tol=-1.0)
