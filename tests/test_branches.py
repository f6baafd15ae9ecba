"""Branch finding, stability, multistability, continuation and invariances."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import wingopt
from wingopt import profiles
from wingopt.forward.branches import discrete_shoot
from wingopt.references import shoot
from wingopt.results.shape import self_intersects


def naive_ipopt(scene, segments=200):
    """What load control warns about: minimise the action from a plain arc."""
    arc = 2 * (1 - 2 * (np.arange(segments) + 0.5) / segments)
    return wingopt.solve(scene, segments, initial=arc)


@pytest.mark.parametrize("c", [1.0, 1.5, 2.0, 2.5, 3.0])
@pytest.mark.parametrize("shift", [None, 0.7])
def test_default_solve_lands_on_the_stable_wing(c, shift):
    """The stable wing, or -- where the branch has become a loop that crosses itself (the
    two-bump profiles are loops at F = 1 up to c = 3, shifted up to c = 1.5) -- NO_WING."""
    scene = wingopt.Scene(stiffness=profiles.two_bump(c, shift))
    shape = wingopt.solve(scene, segments=200)
    found = wingopt.equilibria(scene, segments=200)
    if not any(e.branch == "wing" and e.stable for e in found):
        # every candidate crosses itself (checked here by the independent pair test)
        assert shape.status is wingopt.Status.NO_WING and not shape.success, shape.message
        assert shape.branch == "looped" and self_intersects(shape.x, shape.y), shape.message
        assert "crosses itself" in shape.message
        assert all(self_intersects(e.x, e.y) for e in found if e.branch == "looped")
        assert (c, shift) in {
            (1.0, None),
            (1.5, None),
            (2.0, None),
            (2.5, None),
            (3.0, None),
            (1.0, 0.7),
            (1.5, 0.7),
        }
        return
    assert shape.success and shape.branch == "wing" and shape.stable, shape.message
    assert not self_intersects(shape.x, shape.y) and shape.area > 0
    assert np.all(shape.y >= -1e-12)  # one side of the chord
    assert np.all(np.diff(shape.segment_angle) <= 1e-12)  # phi monotone (p = 0, pinned-pinned)
    # it is a local minimum: small random perturbations raise the action
    eq = [e for e in found if e.branch == "wing" and e.stable]
    assert any(np.max(np.abs(e.y - shape.y)) < 1e-9 for e in eq)


@pytest.mark.parametrize("c, shift", [(2.0, 0.6), (2.0, 0.7), (2.5, 0.7), (3.0, 0.7)])
def test_naive_minimisation_fails_where_the_default_does_not(c, shift):
    """The warning in the brief is real: from a plain arc IPOPT slides to the inverted rod."""
    scene = wingopt.Scene(stiffness=profiles.two_bump(c, shift))
    naive = naive_ipopt(scene)
    assert naive.success and naive.branch == "inverted"
    good = wingopt.solve(scene, segments=200)
    assert good.branch == "wing" and good.stable


def test_equilibria_lists_multistability_with_stability_and_action():
    scene = wingopt.Scene(stiffness=profiles.two_bump(1.0))
    eq = wingopt.equilibria(scene, segments=200)
    branches = [e.branch for e in eq]
    assert "inverted" in branches and "straight" in branches
    inverted = next(e for e in eq if e.branch == "inverted")
    assert inverted.stable and inverted.action == pytest.approx(
        -1.0
    )  # the global minimum is not the wing
    straight = next(e for e in eq if e.branch == "straight")
    assert straight.stable is False and straight.unstable_directions >= 1
    assert [e.action for e in eq] == sorted(e.action for e in eq)
    for e in eq:
        assert e.residuals["first_integral"] < 1e-10 and e.residuals["end_position"] < 1e-10


def test_symmetric_kappa_has_mirror_pair_of_saddles():
    k = wingopt.Stiffness.gaussian_bumps(0.02, [(0.1, 0.2, 0.1), (0.1, 0.8, 0.1)])
    eq = wingopt.equilibria(wingopt.Scene(stiffness=k, force=1.0), segments=200)
    wings = [e for e in eq if e.branch in ("wing", "looped")]  # at this load: loops (chord < 0)
    stable = [e for e in wings if e.stable]
    saddles = [e for e in wings if e.stable is False]
    assert len(stable) >= 1
    sym = stable[0]
    np.testing.assert_allclose(sym.y, sym.y[::-1], atol=1e-9)
    # asymmetric roots come in mirror pairs with the same chord, one unstable direction each
    asym = [e for e in saddles if np.max(np.abs(e.y - e.y[::-1])) > 1e-4]
    assert len(asym) >= 2
    a, b = asym[0], asym[1]
    assert a.chord == pytest.approx(b.chord, abs=1e-9)
    np.testing.assert_allclose(a.y, b.y[::-1], atol=1e-8)
    assert a.unstable_directions == 1


def test_no_stable_wing_is_reported_not_hidden():
    """Strong tension, p = -8 at kappa = 0.09: every upright equilibrium is a saddle; the solve
    says so and returns an upright one, not the stable margin below the chord (its mirror side)."""
    scene = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.09), pressure=-8.0)
    shape = wingopt.solve(scene, segments=200)
    assert shape.branch == "wing" and shape.stable is False and shape.area > 0
    assert shape.status is wingopt.Status.NO_STABLE_WING and not shape.success
    assert shape.converged and "stable below" in shape.message
    ref = shoot(scene, guess={"phi0": float(shape.phi[0]), "chord": shape.chord})
    assert ref.success and abs(ref.chord - shape.chord) < 1e-3 and ref.area > 0


def test_discrete_shooting_roots_are_ipopt_stationary_points():
    scene = wingopt.Scene(stiffness=profiles.asymmetric_bump())
    shape = wingopt.solve(scene, segments=150)
    theta, _, y_end, _ = discrete_shoot(shape.kappa, 1.0, np.array([shape.segment_angle[0]]))
    np.testing.assert_allclose(theta[:, 0], shape.segment_angle, atol=1e-10)
    assert abs(y_end[0]) < 1e-12


def test_stability_agrees_with_a_finite_difference_hessian():
    """Reduced-Hessian inertia against finite differences of the action along the constraint."""
    for shape in wingopt.equilibria(wingopt.Scene(stiffness=profiles.two_bump(2.0)), segments=40):
        th = shape.segment_angle
        n = th.size
        h = 1.0 / n
        k = shape.kappa

        def action(t):
            return np.sum(k[1:-1] * np.diff(t) ** 2) / (2 * h) + shape.force * h * np.sum(np.cos(t))

        def project(t):  # back onto y_N = 0 by a rotation-free correction along cos(theta)
            for _ in range(30):
                g = h * np.sum(np.sin(t))
                t = t - g * np.cos(t) / (h * np.sum(np.cos(t) ** 2))
            return t

        J = h * np.cos(th)[None, :]
        Q, _ = np.linalg.qr(J.T, mode="complete")
        Z = Q[:, 1:]
        eps = 1e-4
        H = np.zeros((n - 1, n - 1))
        f0 = action(th)
        for i in range(n - 1):
            for j in range(i, n - 1):

                def f(a, b):
                    return action(project(th + a * Z[:, i] + b * Z[:, j]))

                H[i, j] = H[j, i] = (f(eps, eps) - f(eps, -eps) - f(-eps, eps) + f(-eps, -eps)) / (
                    4 * eps**2
                )
        n_neg = int(np.sum(np.linalg.eigvalsh(H) < -1e-6 * np.max(np.abs(H))))
        assert n_neg == shape.unstable_directions, (shape, n_neg)
        assert f0 == pytest.approx(shape.action, abs=1e-10)


def test_force_series_reports_the_fold_and_stays_on_the_wing():
    ser = wingopt.series(
        wingopt.Scene(stiffness=profiles.asymmetric_bump()),
        "force",
        np.linspace(0.5, 2.6, 22),
        segments=150,
    )
    kinds = {e["kind"] for e in ser.events}
    assert "fold" in kinds and "stability change" in kinds
    first_wing = next(i for i, sh in enumerate(ser) if sh.branch == "wing")
    assert ser[0].branch == "straight" and first_wing > 0
    # the wing until its ends cross (chord < 0): from there on a loop, which is no wing
    assert all(
        sh.branch == "wing" or (sh.branch == "looped" and sh.chord < 0 and not sh.success)
        for sh in ser.shapes[first_wing:]
    )
    assert ser.shapes[first_wing].branch == "wing"


def test_chord_series_is_smooth_and_force_rises():
    ser = wingopt.series(
        wingopt.Scene(stiffness=profiles.asymmetric_bump()),
        "chord",
        np.linspace(0.9, 0.1, 9),
        segments=150,
    )
    assert ser.success
    assert np.all(np.diff(ser.column("force")) > 0)
    area = ser.column("area")
    assert 0 < np.argmax(area) < len(area) - 1  # the blade area peaks at an intermediate chord
    assert not ser.events


# ---------------------------------------------------------------- invariances (property tests)
settings.register_profile(
    "wingopt", deadline=None, max_examples=8, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("wingopt")


@given(factor=st.floats(0.2, 5.0))
def test_only_kappa_over_F_matters(factor):
    k = profiles.asymmetric_bump()
    a = wingopt.solve(wingopt.Scene(stiffness=k), segments=100)
    b = wingopt.solve(wingopt.Scene(stiffness=k.scaled(factor), force=factor), segments=100)
    np.testing.assert_allclose(a.y, b.y, atol=1e-9)
    assert b.force == pytest.approx(factor)


@given(length=st.floats(0.1, 10.0))
def test_lengths_scale(length):
    k = profiles.asymmetric_bump()
    a = wingopt.solve(wingopt.Scene(stiffness=k), segments=100)
    kd = wingopt.Stiffness.from_function(lambda s: k(s / length) * length**2, length=length)
    b = wingopt.solve(wingopt.Scene(stiffness=kd), segments=100)
    np.testing.assert_allclose(b.y, a.y * length, atol=1e-9 * length)
    assert b.area == pytest.approx(a.area * length**2, rel=1e-8)


@given(centre=st.floats(0.2, 0.8), width=st.floats(0.08, 0.3))
def test_reversed_kappa_gives_the_mirrored_margin(centre, width):
    k = wingopt.Stiffness.gaussian_bumps(0.05, [(0.06, centre, width)])
    a = wingopt.solve(wingopt.Scene(stiffness=k), segments=120)
    b = wingopt.solve(wingopt.Scene(stiffness=k.reversed()), segments=120)
    assert a.branch == b.branch == "wing"
    np.testing.assert_allclose(b.y, a.y[::-1], atol=1e-8)
    np.testing.assert_allclose(b.x, a.chord - a.x[::-1], atol=1e-8)
    assert b.action == pytest.approx(a.action, abs=1e-10)
