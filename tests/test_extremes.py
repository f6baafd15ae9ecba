"""The forward solver at the edges of its range.

Every case either converges to an independent reference (elliptic closed form or seeded
``reference.shoot``) or says clearly that it did not (``success=False``, or a branch and
message saying there is no wing) -- never a silently wrong shape.
"""

import math

import numpy as np
import pytest
from _helpers import max_error, reference_for  # noqa: E402

import wingopt
from wingopt import profiles
from wingopt import references as ref


def assert_right_or_reported(shape, scene, tol):
    """A converged wing must match the seeded shooting reference; anything else must say so.

    Returns the reference (or None when the solve reported a failure).
    """
    if not shape.success or shape.branch != "wing":
        assert (not shape.success) or shape.status in (
            wingopt.Status.NO_WING,
            wingopt.Status.NO_STABLE_WING,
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
    """Up to the ends meeting (alpha = 130.71 deg) the wing is stable; past it (ends crossed, a loop)
    wingopt still returns the right equilibrium but reports it as a saddle under load control (the
    reduced eigenvalue passes through 0 at chord 0, where a rigid rotation about the hinges costs
    nothing)."""
    kappa = 1.0 / (math.pi**2 * ref.elliptic_uniform(alpha).force_ratio)
    assert ref.elliptic_alpha_for_force(1.0, kappa) == pytest.approx(alpha, abs=1e-9)
    shape = wingopt.solve(wingopt.Scene(stiffness=wingopt.Stiffness.constant(kappa)), segments=1600)
    # a loop is a converged saddle: success False (not a stable wing), status NO_STABLE_WING
    assert shape.branch == "wing" and (
        shape.success or shape.status is wingopt.Status.NO_STABLE_WING
    ), shape.message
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
        assert shape.stable is False and shape.status is wingopt.Status.NO_STABLE_WING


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
    assert shape.success, shape.message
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
@pytest.mark.parametrize("end_angle", [-3.0, -2.5, -0.05, 0.0, 0.5, 1.5])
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
    if case == "loop, phi(0) = 3.1 (crossed ends)":
        assert shape.stable is False and shape.status is wingopt.Status.NO_STABLE_WING
    if case in ("F = 1.001 F_cr", "ends nearly meeting, phi(0) = 2.2", "contrast 1e4", "steps"):
        assert shape.success and shape.branch == "wing" and shape.stable, shape.message
