"""The analytic KKT Newton backend: the same discrete equations as IPOPT, and honest failures."""

import dataclasses

import numpy as np
import pytest
from _helpers import max_error, reference_for
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import wingopt
from wingopt import profiles
from wingopt.discretisation.midpoint import joint_stiffness, pack
from wingopt.forward.accuracy import NEWTON_STATUSES
from wingopt.forward.assemble import initial_angles, model_spec
from wingopt.forward.branches import scan_stable_wing
from wingopt.results.status import SolverStatus
from wingopt.solvers import newton
from wingopt.solvers.ipopt import get_nlp
from wingopt.solvers.stability import ldlt_pivots, tridiagonal_inertia

K = profiles.asymmetric_bump()
SCENES = {
    "pinned, load": wingopt.Scene(stiffness=K),
    "pinned, chord": wingopt.Scene(stiffness=K, chord=0.5),
    "clamped-pinned, chord": wingopt.Scene(
        stiffness=K, start="clamped", start_angle=1.0, chord=0.6
    ),
    "clamped-clamped, load": wingopt.Scene(
        stiffness=K, start="clamped", end="clamped", start_angle=1.0, end_angle=-1.2
    ),
    "dimensional, chord": wingopt.Scene(
        stiffness=K.with_length(2.0).scaled(3.0), length=2.0, force=5.0, chord=1.1
    ),
}
IPOPT = wingopt.SolverOptions(backend="ipopt")


def _levels(scene, ms=(16, 32, 64), kick=0.02):
    nd = scene.nondimensional()
    base = wingopt.solve(scene, 64)
    specs = [model_spec(nd, m) for m in ms]
    thetas = [initial_angles(base, m) + kick * np.sin(np.arange(m)) for m in ms]
    params = [pack(nd, joint_stiffness(nd, m)) for m in ms]
    return specs, thetas, params


@pytest.mark.parametrize("name", SCENES)
def test_newton_levels_match_ipopt_to_round_off(name):
    specs, thetas, params = _levels(SCENES[name])
    raws = newton.solve_levels(specs, thetas, params)
    for spec, th, prm, raw in zip(specs, thetas, params, raws):
        assert raw.success and raw.status == newton.STATUS and raw.nit <= 8
        nlp = get_nlp(spec)
        ip = nlp.solve(th, prm)
        assert ip.success
        np.testing.assert_allclose(raw.theta, ip.theta, atol=1e-11)
        np.testing.assert_allclose(raw.x, ip.x, atol=1e-12)
        np.testing.assert_allclose(raw.y, ip.y, atol=1e-12)
        assert raw.force == pytest.approx(
            ip.force, abs=1e-10
        )  # multiplier under displacement control
        assert raw.reaction == pytest.approx(ip.reaction, abs=1e-10)
        assert newton.stability(raw)[0] == nlp.stability(ip)[0]


def test_analytic_stability_matches_ipopt_hessian_on_every_equilibrium():
    """Stable wings, saddles, the straight and the inverted rod: the same inertia both ways."""
    counts = []
    for scene in (
        wingopt.Scene(stiffness=profiles.two_bump(1.0)),
        wingopt.Scene(
            stiffness=wingopt.Stiffness.gaussian_bumps(0.02, [(0.1, 0.2, 0.1), (0.1, 0.8, 0.1)])
        ),
    ):
        for e in wingopt.equilibria(scene, segments=60):
            n_neg, _ = newton.stability(e._internals.raw)
            assert n_neg == e.unstable_directions, e
            counts.append(n_neg)
    assert 0 in counts and max(counts) >= 1


def test_newton_reports_failure_instead_of_a_wrong_shape():
    specs, thetas, params = _levels(SCENES["pinned, load"], kick=0.3)
    raws = newton.solve_levels(specs, thetas, params, max_iterations=1)
    assert (
        all(not r.success for r in raws)
        and raws[0].status is SolverStatus.NEWTON_MAXIMUM_ITERATIONS
    )
    bad = [t.copy() for t in thetas]
    bad[0][3] = np.nan
    with pytest.raises(ValueError, match="thetas"):
        newton.solve_levels(specs, bad, params)
    pressure = model_spec(wingopt.Scene(stiffness=K, pressure=0.1).nondimensional(), 16)
    with pytest.raises(ValueError, match="specs"):
        newton.solve_levels([pressure], thetas[:1], params[:1])


@pytest.mark.parametrize("tolerance", [1e-4, 1e-8])
def test_tolerance_solve_is_the_same_with_either_backend(tolerance):
    scene = SCENES["pinned, load"]
    fast = wingopt.solve(scene, tolerance=tolerance)
    slow = wingopt.solve(scene, tolerance=tolerance, options=IPOPT)
    assert fast.success and slow.success and fast.stable and slow.stable
    assert fast.solver_status in NEWTON_STATUSES and slow.solver_status not in NEWTON_STATUSES
    assert fast.segments == slow.segments
    np.testing.assert_allclose(fast.x, slow.x, atol=1e-11)
    np.testing.assert_allclose(fast.y, slow.y, atol=1e-11)
    assert fast.error_estimate == pytest.approx(slow.error_estimate, rel=1e-3, abs=1e-12)
    assert fast.status is wingopt.Status.SUCCESS


def test_newton_sweep_stays_on_the_stable_wing_and_within_tolerance():
    scene = SCENES["pinned, load"]
    shape = wingopt.solve(scene, tolerance=1e-7)
    for k in range(12):
        shape = wingopt.solve(
            scene.replace(force=1.0 + 0.02 * (k + 1)), tolerance=1e-7, initial=shape
        )
        assert shape.success and shape.stable and shape.branch == "wing"
        assert shape.solver_status in NEWTON_STATUSES
    end = scene.replace(force=1.0 + 0.02 * 12)
    err = max_error(shape, reference_for(shape, end, rtol=1e-13, atol=1e-14))
    assert err <= shape.error_estimate + 1e-12 and err <= 1e-7


def test_failed_newton_falls_back_to_ipopt(monkeypatch):
    scene = SCENES["pinned, chord"]
    good = wingopt.solve(scene, tolerance=1e-6)

    def failing(specs, thetas, params, **kw):
        return [
            dataclasses.replace(r, success=False, status=SolverStatus.NEWTON_MAXIMUM_ITERATIONS)
            for r in real(specs, thetas, params, **kw)
        ]

    real = newton.solve_levels
    monkeypatch.setattr(newton, "solve_levels", failing)
    again = wingopt.solve(scene.replace(chord=0.49), tolerance=1e-6, initial=good)
    assert again.success and again.solver_status not in NEWTON_STATUSES
    monkeypatch.undo()
    ref = wingopt.solve(scene.replace(chord=0.49), tolerance=1e-6, initial=good)
    assert ref.solver_status in NEWTON_STATUSES
    np.testing.assert_allclose(again.y, ref.y, atol=1e-10)


def test_backend_is_validated():
    with pytest.raises(ValueError, match="backend"):
        wingopt.SolverOptions(backend="newton-raphson")


@settings(deadline=None, max_examples=8, suppress_health_check=[HealthCheck.too_slow])
@given(
    base=st.floats(0.02, 0.08),
    height=st.floats(0.0, 0.15),
    centre=st.floats(0.15, 0.85),
    width=st.floats(0.06, 0.3),
    chord=st.one_of(st.none(), st.floats(0.2, 0.9)),
)
def test_backends_agree_on_random_profiles(base, height, centre, width, chord):
    """Property: for any smooth one-bump profile the Newton and IPOPT tolerance solves are the same
    shape (or both say why not)."""
    scene = wingopt.Scene(
        stiffness=wingopt.Stiffness.gaussian_bumps(base, [(height, centre, width)]), chord=chord
    )
    fast = wingopt.solve(scene, tolerance=1e-6)
    slow = wingopt.solve(scene, tolerance=1e-6, options=IPOPT)
    assert (
        fast.success == slow.success and fast.branch == slow.branch and fast.stable == slow.stable
    )
    if fast.success and fast.segments == slow.segments:
        np.testing.assert_allclose(fast.y, slow.y, atol=1e-9)
    elif fast.success:  # different resolutions: both within the tolerance of each other
        x, y, _ = slow.sample(fast.s)
        assert np.max(np.hypot(fast.x - x, fast.y - y)) < 3e-6


@pytest.mark.parametrize("name", ["pinned, load", "clamped-pinned, chord"])
def test_richardson_scheme_is_the_same_with_either_backend(name):
    scene = SCENES[name]
    fast = wingopt.solve(scene, 32, scheme="richardson")
    slow = wingopt.solve(scene, 32, scheme="richardson", options=IPOPT)
    assert fast.success and slow.success and fast.stable and slow.stable
    np.testing.assert_allclose(fast.y, slow.y, atol=1e-11)
    step = wingopt.solve(
        scene.replace(force=scene.force * 1.01), 32, scheme="richardson", initial=fast
    )
    assert step.success and step.stable and step.solver_status in NEWTON_STATUSES
    assert step.status is wingopt.Status.SUCCESS


def test_straight_start_under_displacement_control_is_handled():
    """A straight start makes the chord row of the multiplier estimate vanish: no crash, the wing."""
    straight = wingopt.solve(
        wingopt.Scene(stiffness=profiles.two_bump(3.0, 0.6), force=0.5), tolerance=1e-6
    )
    assert straight.branch == "straight"
    scene = wingopt.Scene(stiffness=profiles.two_bump(3.0, 0.6), chord=0.5)
    for kw in (dict(tolerance=1e-6), dict(segments=16, scheme="richardson")):
        shape = wingopt.solve(scene, initial=straight, **kw)
        slow = wingopt.solve(scene, initial=straight, options=IPOPT, **kw)
        assert shape.success == slow.success and shape.branch == slow.branch
        if slow.success:
            assert shape.stable == slow.stable and shape.chord == pytest.approx(0.5, abs=1e-9)
        else:  # IPOPT from the exactly straight rod: the chord constraint is degenerate; it says so
            assert shape.status in (wingopt.Status.LEVELS_DISAGREE, wingopt.Status.NOT_CONVERGED)
    assert wingopt.solve(scene, initial=straight, tolerance=1e-6).stable


def test_sweep_from_a_saddle_is_the_same_with_either_backend():
    """Newton follows a saddle where IPOPT slides off it; unstable results are therefore IPOPT's."""
    scene = wingopt.Scene(stiffness=profiles.two_bump(1.0, 0.6))
    saddle = wingopt.solve(scene, tolerance=1e-6)
    assert saddle.stable is False
    nxt = scene.replace(force=1.2)
    fast = wingopt.solve(nxt, tolerance=1e-6, initial=saddle)
    slow = wingopt.solve(nxt, tolerance=1e-6, initial=saddle, options=IPOPT)
    assert fast.stable == slow.stable and fast.branch == slow.branch
    np.testing.assert_allclose(fast.y, slow.y, atol=1e-9)


def test_stiffness_samples_follow_a_callable_changed_in_place():
    class Profile:
        scale = 1.0

        def __call__(self, s):
            return self.scale * (0.03 + 0.02 * np.exp(-(((s - 0.3) / 0.15) ** 2)))

    prof = Profile()
    scene = wingopt.Scene(stiffness=wingopt.Stiffness.from_function(prof))
    first = wingopt.solve(scene, tolerance=1e-7)
    prof.scale = 1.3
    again = wingopt.solve(scene, tolerance=1e-7, initial=first)
    np.testing.assert_allclose(again.kappa, prof(again.s), rtol=1e-12)  # sampled again
    assert max_error(again, reference_for(again, scene, rtol=1e-13, atol=1e-14)) <= 1e-7


def test_tridiagonal_inertia_matches_a_dense_count_even_when_H_is_singular():
    """Haynsworth's count needs H^-1; with an eigenvalue of H at 0 the dense path takes over."""
    rng = np.random.default_rng(7)
    checked = 0
    for t in range(400):
        n, m = 12, int(rng.integers(1, 3))
        a, b = rng.normal(size=n), rng.normal(size=n - 1)
        if t % 2:  # shift an eigenvalue of H exactly onto 0
            H = np.diag(a) + np.diag(b, 1) + np.diag(b, -1)
            a = a - np.linalg.eigvalsh(H)[int(rng.integers(n))]
        H = np.diag(a) + np.diag(b, 1) + np.diag(b, -1)
        J = rng.normal(size=(m, n))
        Z = np.linalg.qr(J.T, mode="complete")[0][:, m:]
        ev = np.linalg.eigvalsh(Z.T @ H @ Z)
        if np.min(np.abs(ev)) < 1e-6:
            continue
        assert tridiagonal_inertia(a, b, J) == int(np.sum(ev < 0)), t
        checked += 1
    assert checked > 300


def test_series_takes_the_accuracy_driven_solve():
    scene = SCENES["pinned, load"]
    forces = np.linspace(1.0, 1.2, 9)
    run = wingopt.series(scene, "force", forces, tolerance=1e-8)
    assert run.success and not run.events
    assert all(
        sh.stable and sh.solver_status in NEWTON_STATUSES and sh.error_estimate <= 1e-8
        for sh in run
    )
    last = run[-1]
    err = max_error(
        last, reference_for(last, scene.replace(force=forces[-1]), rtol=1e-13, atol=1e-14)
    )
    assert err <= 1e-8


@pytest.mark.parametrize(
    "start, end, chord",
    [
        ("pinned", "pinned", None),
        ("clamped", "pinned", 0.6),
        ("pinned", "clamped", None),
        ("clamped", "clamped", 0.4),
    ],
)
def test_analytic_kkt_derivatives_match_finite_differences(start, end, chord):
    """Gradient and Hessian diagonal of the Lagrangian against central differences of the action,
    written out here from the model's definition (an independent code path)."""
    angles = dict(
        start_angle=0.9 if start == "clamped" else None,
        end_angle=-0.7 if end == "clamped" else None,
    )
    scene = wingopt.Scene(stiffness=K, start=start, end=end, chord=chord, **angles)
    nd, n = scene.nondimensional(), 24
    h = 1.0 / n
    spec = model_spec(nd, n)
    kappa = joint_stiffness(nd, n)
    params = pack(nd, kappa)
    rng = np.random.default_rng(3)
    theta = 1.5 * np.cos(np.pi * (np.arange(n) + 0.5) / n) + 0.1 * rng.normal(size=n)
    lam = rng.normal(size=1 if chord is None else 2)

    def lagrangian(th):
        f = np.sum(kappa[1:n] * np.diff(th) ** 2) / (2 * h)
        f += kappa[0] * (th[0] - 0.9) ** 2 / h if start == "clamped" else 0.0
        f += kappa[n] * (-0.7 - th[-1]) ** 2 / h if end == "clamped" else 0.0
        f += h * np.sum(np.cos(th)) if chord is None else 0.0  # F = 1
        g = [h * np.sum(np.sin(th))] + ([] if chord is None else [h * np.sum(np.cos(th)) - chord])
        return f + float(np.dot(lam, g))

    d = newton.lagrangian_derivatives(spec, params, theta, lam)
    grad, diag, J, g = (
        d["gradient"],
        d["hessian_diagonal"],
        d["constraint_jacobian"],
        d["constraints"],
    )
    eps = 1e-6
    e = np.eye(n)
    fd_grad = np.array(
        [
            (lagrangian(theta + eps * e[i]) - lagrangian(theta - eps * e[i])) / (2 * eps)
            for i in range(n)
        ]
    )
    e2 = 1e-4  # second differences: larger step, round-off ~ 1e-16 |L| / e2^2
    fd_diag = np.array(
        [
            (lagrangian(theta + e2 * e[i]) - 2 * lagrangian(theta) + lagrangian(theta - e2 * e[i]))
            / e2**2
            for i in range(n)
        ]
    )
    np.testing.assert_allclose(grad, fd_grad, atol=1e-7)
    np.testing.assert_allclose(diag, fd_diag, rtol=1e-6, atol=1e-6)
    fd_off = np.array(
        [
            (
                lagrangian(theta + e2 * (e[i] + e[i + 1]))
                - lagrangian(theta + e2 * (e[i] - e[i + 1]))
                - lagrangian(theta - e2 * (e[i] - e[i + 1]))
                + lagrangian(theta - e2 * (e[i] + e[i + 1]))
            )
            / (4 * e2**2)
            for i in range(n - 1)
        ]
    )
    np.testing.assert_allclose(d["hessian_offdiagonal"], fd_off, rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(d["multipliers"], lam)
    assert g[0] == pytest.approx(h * np.sum(np.sin(theta)), abs=1e-15)
    np.testing.assert_allclose(J[0], h * np.cos(theta), atol=1e-15)


@pytest.mark.parametrize("ms", [(8, 16, 32, 64), (11, 22, 44, 88), (65, 130, 260, 520)])
def test_pinned_levels_take_the_same_newton_steps_as_solve_levels(ms):
    """The lean stacked Newton of the tolerance solve (pinned-pinned, load, p = 0) against the general
    solver: the same angles to the last bit, the same iterations and multipliers, the same inertia."""
    scene = wingopt.Scene(
        stiffness=wingopt.Stiffness.gaussian_bumps(0.035, [(0.07, 0.3, 0.12), (0.05, 0.72, 0.09)])
    )
    nd = scene.nondimensional()
    kappas = [joint_stiffness(nd, m) for m in ms]
    src = scan_stable_wing(joint_stiffness(nd, 32), 1.0)
    thetas = [np.interp((np.arange(m) + 0.5) / m, (np.arange(32) + 0.5) / 32, src) for m in ms]
    raws = newton.solve_levels(
        [model_spec(nd, m) for m in ms], thetas, [pack(nd, k) for k in kappas]
    )
    stack = newton.PinnedLevels(ms, kappas, nd.force)
    theta, lam, it, status, ok = stack.solve(np.concatenate(thetas))
    assert ok and status == raws[0].status and it == raws[0].nit
    np.testing.assert_array_equal(theta, np.concatenate([r.theta for r in raws]))
    np.testing.assert_array_equal(lam, [r.multipliers[0] for r in raws])
    assert stack.finest_inertia(theta, lam) == newton.stability(raws[-1])[0] == 0
    with pytest.raises(ValueError, match="theta"):
        stack.solve(np.zeros(3))


def test_ldlt_pivots_are_the_sturm_recurrence():
    """dpttrf restarted behind each negative pivot gives the plain recurrence d_i = a_i - b^2 / d_{i-1}."""
    rng = np.random.default_rng(11)
    for t in range(300):
        n = int(rng.integers(1, 40))
        a, b = rng.normal(size=n) + rng.uniform(-1, 3), rng.normal(size=n - 1)
        if t % 5 == 0:
            a[int(rng.integers(n))] = 0.0
        d, ref = float(a[0]), [float(a[0])]
        for ai, bi in zip(a[1:], b):
            d = ai - bi * bi / (d if d != 0.0 else 1e-300)
            ref.append(d)
        got = ldlt_pivots(a, b)
        ref = np.array(ref)
        if np.min(np.abs(ref)) > 1e-8:
            assert np.sum(got < 0) == np.sum(ref < 0), t
            np.testing.assert_allclose(got, ref, rtol=1e-8, atol=1e-12)


def test_plain_float_inertia_is_lapacks_to_the_last_bit():
    """Up to SCALAR_INERTIA unknowns the count runs in plain floats: the same pivots as dpttrf
    (restarted), the same solution as dgtsv, the same count as the LAPACK path."""
    import scipy.linalg as sla

    from wingopt.solvers import stability as st

    rng = np.random.default_rng(3)
    fast = 0
    for t in range(400):
        n = int(rng.integers(2, st.SCALAR_INERTIA + 1))
        a = rng.normal(size=n) + rng.uniform(-1, 4)
        b = rng.normal(size=n - 1) * rng.uniform(0.1, 2)
        if t % 2:  # diagonally dominant: dgtsv interchanges no rows (the shortcut of _scalar_solve)
            a, b = 2.5 + rng.random(n), rng.normal(size=n - 1) * rng.uniform(0.1, 1.2)
        elif t % 7 == 0:
            a[int(rng.integers(n))] = 0.0
        J = rng.normal(size=(1, n))
        pivots = st._scalar_ldlt_pivots(a.tolist(), b.tolist())
        np.testing.assert_array_equal(pivots, ldlt_pivots(a, b))
        _, _, _, X, info = sla.lapack.dgtsv(b, a, b, J.T)
        for x, got in (
            st._scalar_gtsv(b.tolist(), a.tolist(), b.tolist(), J[0].tolist()),
            st._scalar_solve(a.tolist(), b.tolist(), J[0].tolist(), pivots),
        ):
            assert got == info
            if info == 0:
                np.testing.assert_array_equal(x, X[:, 0])
        fast += all(p > 0 for p in pivots) and all(abs(p) >= abs(e) for p, e in zip(pivots, b))
        plain = tridiagonal_inertia(a, b, J)
        limit, st.SCALAR_INERTIA = st.SCALAR_INERTIA, 0
        try:
            assert plain == tridiagonal_inertia(a, b, J), t
        finally:
            st.SCALAR_INERTIA = limit
    assert fast > 150
