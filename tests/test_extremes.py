"""The forward solver at the edges of its range.

Every case either converges to an independent reference (elliptic closed form or seeded
``reference.shoot``) or says clearly that it did not (``success=False``, or a branch and
message saying there is no wing) -- never a silently wrong shape.
"""

import math

import numpy as np
import pytest
from _helpers import max_error, reference_for  # noqa: E402
from _shooting_scan import upright_equilibria  # noqa: E402

import wingopt
from wingopt import profiles
from wingopt import references as ref
from wingopt.results.shape import self_intersects


def assert_right_or_reported(shape, scene, tol):
    """A converged wing must match the seeded shooting reference; anything else must say so.

    Returns the reference (or None when the solve reported a failure).
    """
    # the label is what the geometry says (independent pair test and area sign)
    if shape.converged and shape.branch == "looped":  # crosses itself, or its ends meet
        assert self_intersects(shape.x, shape.y) or abs(shape.chord) < 1e-9, shape.message
    if shape.converged and shape.branch == "below":
        assert shape.area <= 0, shape.message
    if shape.branch == "wing":
        assert shape.area > 0 and not self_intersects(shape.x, shape.y), shape.message
    if not shape.success or shape.branch != "wing":
        assert not shape.success, shape.message  # never a SUCCESS that is not a wing
        assert shape.status in (wingopt.Status.NO_WING, wingopt.Status.NO_STABLE_WING) or (
            not shape.converged
        ), shape.message
        return None
    sol = reference_for(shape, scene)
    assert sol.success, f"reference failed for a shape wingopt calls converged: {sol.message}"
    err = max_error(shape, sol)
    assert err < tol * scene.length, (err, shape.message)
    assert shape.residuals["end_position"] < 1e-9
    return sol


# ---------------------------------------------------------------- around the buckling load
def test_just_above_buckling_matches_the_elliptic_closed_form():
    kappa = 1.0 / (math.pi**2 * 1.001)  # F = 1.001 F_cr
    # the amplitude is ill-conditioned here: d alpha / alpha = d(F/F_cr) / (2 * 0.001), so the
    # O(h^2) shift of the discrete buckling load is amplified 500x; N = 1600 keeps it at 2e-4
    shape = wingopt.solve(wingopt.Scene(stiffness=wingopt.Stiffness.constant(kappa)), segments=1600)
    assert shape.success and shape.branch == "wing" and shape.stable, shape.message
    alpha = ref.elliptic_alpha_for_force(1.0, kappa)  # about 5.1 degrees
    ell = ref.elliptic_uniform(alpha, kappa)
    assert shape.phi[0] == pytest.approx(alpha, rel=1e-3)
    assert max_error(shape, ell) < 2e-5
    assert shape.max_height == pytest.approx(ell.y_max, rel=1e-3)


def test_just_below_buckling_reports_no_wing():
    kappa = 1.0 / (math.pi**2 * 0.999)  # F = 0.999 F_cr
    scene = wingopt.Scene(stiffness=wingopt.Stiffness.constant(kappa))
    shape = wingopt.solve(scene, segments=400)
    assert shape.branch == "straight" and shape.stable
    assert shape.status is wingopt.Status.NO_WING
    with pytest.raises(wingopt.SolveError, match="no wing"):
        wingopt.solve(scene, segments=400, strict=True)


# ---------------------------------------------------------------- loops: phi(0) close to pi
@pytest.mark.parametrize("alpha", [2.2, 2.8, 3.0, 3.1])
def test_loops_match_the_elliptic_closed_form(alpha):
    """Up to the ends meeting (alpha = 130.71 deg) the wing is stable; past it (ends crossed, a loop
    that crosses itself) wingopt still returns the right equilibrium, labelled ``looped`` and reported
    as NO_WING, a saddle under load control (the reduced eigenvalue passes through 0 at chord 0,
    where a rigid rotation about the hinges costs nothing)."""
    kappa = 1.0 / (math.pi**2 * ref.elliptic_uniform(alpha).force_ratio)
    assert ref.elliptic_alpha_for_force(1.0, kappa) == pytest.approx(alpha, abs=1e-9)
    shape = wingopt.solve(wingopt.Scene(stiffness=wingopt.Stiffness.constant(kappa)), segments=1600)
    # a loop is a converged saddle that crosses itself: no wing, success False, status NO_WING
    assert shape.converged and shape.branch == ("wing" if shape.chord > 0 else "looped"), (
        shape.message
    )
    assert shape.residuals["first_integral"] < 1e-8
    ell = ref.elliptic_uniform(alpha, kappa)
    assert shape.phi[0] == pytest.approx(alpha, abs=1e-4)
    assert shape.chord == pytest.approx(ell.chord, abs=1e-4)
    assert max_error(shape, ell) < 1e-4
    if ell.chord > 0:
        assert shape.stable and not shape.self_intersecting and shape.success
    else:
        assert shape.self_intersecting  # the ends have crossed: a loop
        assert shape.stable is False and shape.unstable_directions == 1
        assert shape.status is wingopt.Status.NO_WING and "crosses itself" in shape.message


# ---------------------------------------------------------------- stiffness contrast 10^4
def test_stiffness_ratio_ten_thousand():
    k = wingopt.Stiffness.from_function(
        lambda s: 0.01 + 100.0 * np.exp(-(((s - 0.4) / 0.12) ** 2)), name="contrast 1e4"
    )
    vals = k(np.linspace(0, 1, 2001))
    assert vals.max() / vals.min() > 9e3
    scene = wingopt.Scene(stiffness=k)
    shape = wingopt.solve(scene, segments=1600)
    assert shape.success and shape.branch == "wing", shape.message
    assert assert_right_or_reported(shape, scene, 2e-4) is not None


# ---------------------------------------------------------------- discontinuous steps
@pytest.mark.parametrize("values", [[0.1, 0.01, 0.05], [0.02, 0.2, 0.04]])
def test_discontinuous_steps(values):
    k = wingopt.Stiffness.domains(values, [0.25, 0.6], smoothness=0)
    scene = wingopt.Scene(stiffness=k)
    shape = wingopt.solve(scene, segments=800)
    assert shape.converged, shape.message  # [0.1, 0.01, 0.05] at F = 1: loops only (NO_WING)
    sol = assert_right_or_reported(shape, scene, 5e-5)
    assert sol is not None or shape.status is wingopt.Status.NO_WING


# ---------------------------------------------------------------- resolution range
@pytest.mark.parametrize("segments, tol", [(8, 3e-2), (20, 4e-3), (20000, 1e-8)])
def test_resolution_range(segments, tol):
    scene = wingopt.Scene(stiffness=profiles.asymmetric_bump())
    shape = wingopt.solve(scene, segments=segments)
    assert shape.success and shape.branch == "wing" and shape.stable is not False, shape.message
    assert shape.x.size == segments + 1
    assert assert_right_or_reported(shape, scene, tol) is not None


# ---------------------------------------------------------------- pressure up to and past buckling
@pytest.mark.parametrize(
    "force_ratio, pressure", [(0.9, 0.5), (0.9, 3.0), (1.5, 2.0), (1.5, 8.0), (1.5, -2.0)]
)
def test_pressure_below_and_past_buckling(force_ratio, pressure):
    kappa = 1.0 / (math.pi**2 * force_ratio)
    scene = wingopt.Scene(stiffness=wingopt.Stiffness.constant(kappa), pressure=pressure)
    shape = wingopt.solve(scene, segments=800)
    assert_right_or_reported(shape, scene, 2e-5)


# ---------------------------------------------------------------- pinned-clamped, extreme clamp angles
@pytest.mark.parametrize("end_angle", [-3.1, -3.0, -2.5, -0.05, 0.0, 0.5, 1.5, 3.0])
def test_pinned_clamped_extreme_angles(end_angle):
    scene = wingopt.Scene(stiffness=profiles.asymmetric_bump(), end="clamped", end_angle=end_angle)
    shape = wingopt.solve(scene, segments=800)
    assert_right_or_reported(shape, scene, 2e-5)
    if shape.success and shape.branch == "wing":
        assert shape.segment_angle[-1] == pytest.approx(end_angle, abs=0.05)


# ---------------------------------------------------------------- the accuracy-driven solve at the extremes
def _uniform(force_ratio=None, alpha=None):
    if alpha is not None:
        force_ratio = ref.elliptic_uniform(alpha).force_ratio
    return wingopt.Stiffness.constant(1.0 / (math.pi**2 * force_ratio))


TOLERANCE_CASES = {
    "F = 1.001 F_cr": lambda: wingopt.Scene(stiffness=_uniform(1.001)),
    "F = 0.999 F_cr": lambda: wingopt.Scene(stiffness=_uniform(0.999)),
    "ends nearly meeting, phi(0) = 2.2": lambda: wingopt.Scene(stiffness=_uniform(alpha=2.2)),
    "loop, phi(0) = 3.1 (crossed ends)": lambda: wingopt.Scene(stiffness=_uniform(alpha=3.1)),
    "contrast 1e4": lambda: wingopt.Scene(
        stiffness=wingopt.Stiffness.from_function(
            lambda s: 0.01 + 100.0 * np.exp(-(((s - 0.4) / 0.12) ** 2))
        )
    ),
    "steps": lambda: wingopt.Scene(
        stiffness=wingopt.Stiffness.domains([0.1, 0.01, 0.05], [0.25, 0.6], smoothness=0)
    ),
    "clamp -2.5": lambda: wingopt.Scene(
        stiffness=profiles.asymmetric_bump(), end="clamped", end_angle=-2.5
    ),
    "clamp 1.5": lambda: wingopt.Scene(
        stiffness=profiles.asymmetric_bump(), end="clamped", end_angle=1.5
    ),
    "pressure past buckling": lambda: wingopt.Scene(stiffness=_uniform(1.5), pressure=2.0),
}


@pytest.mark.parametrize("case", TOLERANCE_CASES)
def test_tolerance_solve_at_the_extremes_is_right_or_reported(case):
    """``solve(scene, tolerance=1e-6)`` (Newton levels where they apply): the reference within the
    tolerance and within the reported estimate, or a clear report."""
    scene = TOLERANCE_CASES[case]()
    shape = wingopt.solve(scene, tolerance=1e-6)
    sol = assert_right_or_reported(shape, scene, 1e-6)
    if sol is not None:
        assert max_error(shape, sol) <= shape.error_estimate + 1e-12, shape.message
    if case == "F = 0.999 F_cr":
        assert shape.branch == "straight" and shape.status is wingopt.Status.NO_WING
    if case in ("loop, phi(0) = 3.1 (crossed ends)", "steps"):  # loops that cross themselves
        assert shape.branch == "looped" and shape.status is wingopt.Status.NO_WING
    if case == "loop, phi(0) = 3.1 (crossed ends)":
        assert shape.stable is False
    if case in ("F = 1.001 F_cr", "ends nearly meeting, phi(0) = 2.2", "contrast 1e4"):
        assert shape.success and shape.branch == "wing" and shape.stable, shape.message


# ---------------------------------------------------------------- strong tension and pressure
TENSION_PROFILES = {
    "uniform 0.09": lambda: wingopt.Stiffness.constant(0.09),
    "uniform 0.2": lambda: wingopt.Stiffness.constant(0.2),
    "bumpy": lambda: wingopt.Stiffness.gaussian_bumps(0.06, [(0.08, 0.3, 0.12), (0.05, 0.72, 0.1)]),
}


def _distance(shape, x, y):
    """Largest node distance between a Shape and a reference polyline on [0, 1] (same s grid)."""
    s = np.linspace(0.0, 1.0, x.size)
    xs, ys, _ = shape.sample(s * shape.length)
    return float(np.max(np.hypot(xs - x * shape.length, ys - y * shape.length)))


@pytest.mark.parametrize("end", ["pinned", "clamped"])
@pytest.mark.parametrize("pressure", [-10.0, -8.0, -4.0, 4.0])
@pytest.mark.parametrize("profile", TENSION_PROFILES)
def test_strong_pressure_finds_every_upright_equilibrium(profile, pressure, end):
    """Every upright simple equilibrium an independent continuous shooting scan finds is in
    ``equilibria``; no member below the chord or crossing itself is labelled a wing; and ``solve``
    returns the stable upright wing or says there is none, never the margin below the chord."""
    k = TENSION_PROFILES[profile]()
    clamp = dict(end="clamped", end_angle=-1.2) if end == "clamped" else {}
    scene = wingopt.Scene(stiffness=k, pressure=pressure, **clamp)
    found = wingopt.equilibria(scene, segments=200)
    refs = upright_equilibria(k.on_unit_interval(), p=pressure, end_angle=clamp.get("end_angle"))
    for x, y, phi in refs:
        near = min((_distance(e, x, y) for e in found), default=math.inf)
        assert near < 5e-3, (profile, pressure, end, math.degrees(phi[0]), x[-1], near)
    for e in found:
        if e.branch == "wing":
            assert e.area > 0 and not self_intersects(e.x, e.y), e
    shape = wingopt.solve(scene, segments=200)
    assert shape.converged and shape.branch != "below", shape.message
    if shape.success:
        assert shape.branch == "wing" and shape.stable and shape.area > 0
        assert min(_distance(shape, x, y) for x, y, _ in refs) < 5e-3
    elif shape.status is wingopt.Status.NO_STABLE_WING:
        assert shape.branch == "wing" and shape.area > 0 and shape.stable is False
        assert not any(e.branch == "wing" and e.stable for e in found)
    else:
        assert shape.status is wingopt.Status.NO_WING
        assert not any(e.branch == "wing" for e in found)


# ---------------------------------------------------------------- a stiff profile at low F: loops
@pytest.mark.parametrize("force", [0.5, 0.6, 0.8, 1.0, 1.3])
def test_step_profile_wing_until_it_loops(force):
    """Three stiffness steps: a wing at low F (checked against shooting), and once the ends have
    crossed a loop that crosses itself, reported as NO_WING with the loop returned."""
    scene = wingopt.Scene(stiffness=profiles.step_profile(0.0), force=force)
    shape = wingopt.solve(scene, segments=400)
    sol = assert_right_or_reported(shape, scene, 2e-4)
    if force <= 0.6:
        assert sol is not None and shape.chord > 0
    else:
        assert shape.status is wingopt.Status.NO_WING and shape.branch == "looped"
        assert shape.chord < 0 and "crosses itself" in shape.message


@pytest.mark.parametrize("profile", ["uniform 0.09", "bumpy"])
def test_series_into_strong_tension_never_returns_the_mirror(profile):
    """A pressure series from p = 0 to -10: each step is the stable upright wing, or says there is
    none; no step returns the margin below the chord, and a SUCCESS step is always a wing."""
    scene = wingopt.Scene(stiffness=TENSION_PROFILES[profile]())
    ser = wingopt.series(scene, "pressure", [0.0, -2.0, -4.0, -6.0, -8.0, -10.0], segments=100)
    for sh in ser:
        assert sh.converged and sh.branch != "below", sh.message
        if sh.success:
            assert sh.branch == "wing" and sh.stable and sh.area > 0
            assert not self_intersects(sh.x, sh.y)
    assert ser.shapes[0].success  # the p = 0 wing
