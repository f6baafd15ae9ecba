"""Bad input raises ValueError/TypeError naming the argument; failed solves are reported."""

import numpy as np
import pytest

import wingopt
from wingopt import profiles

K = profiles.asymmetric_bump()


@pytest.mark.parametrize(
    "make, match",
    [
        (
            lambda: wingopt.Stiffness.from_function(lambda s: np.full_like(s, np.nan)).validated(
                [0.5]
            ),
            "non-finite",
        ),
        (
            lambda: wingopt.solve(
                wingopt.Scene(stiffness=wingopt.Stiffness.from_function(lambda s: s - 0.5))
            ),
            "> 0",
        ),
        (
            lambda: wingopt.solve(
                wingopt.Scene(stiffness=wingopt.Stiffness.from_function(lambda s: np.nan * s))
            ),
            "non-finite",
        ),
        (lambda: wingopt.Stiffness.constant(-1.0), "value"),
        (lambda: wingopt.Scene(stiffness=K, length=-1.0), "length"),
        (lambda: wingopt.Scene(stiffness=K, length=0.0), "length"),
        (lambda: wingopt.solve(wingopt.Scene(stiffness=K), segments=3), "segments"),
        (lambda: wingopt.Scene(stiffness=K, start="hinged"), "start"),
        (lambda: wingopt.Scene(stiffness=K, end="fixed"), "did you mean 'clamped'"),
        (lambda: wingopt.Scene(stiffness=K, end="clamped"), "end_angle"),
        (lambda: wingopt.Scene(stiffness=K, start_angle=0.3), "start_angle"),
        (lambda: wingopt.Scene(stiffness=K, chord=1.0), "chord"),
        (lambda: wingopt.Scene(stiffness=K, chord=-1.5), "chord"),
        (lambda: wingopt.Scene(stiffness=K, force=0.0), "force"),
        (lambda: wingopt.Scene(stiffness=K, force=float("nan")), "force"),
        (lambda: wingopt.Stiffness.from_samples([0.1, 0.5, 1.0], [1, 2, 3]), "cover"),
        (lambda: wingopt.Stiffness.from_samples([0.0, 0.5, 0.9], [1, 2, 3], length=1.0), "cover"),
        (lambda: wingopt.Stiffness.from_samples([0.0, 0.5, 0.4, 1.0], [1, 2, 3, 4]), "increasing"),
        (lambda: wingopt.Stiffness.from_samples([0.0, 1.0], [1.0, -2.0]), "values"),
        (lambda: wingopt.Stiffness.from_samples([0.0, 1.0], [1.0, 2.0], kind="cubic"), "kind"),
        (lambda: wingopt.solve(wingopt.Scene(stiffness=K), scheme="rk4"), "scheme"),
        (lambda: wingopt.solve(wingopt.Scene(stiffness=K), tolerance=0.0), "tolerance"),
        (lambda: wingopt.series(wingopt.Scene(stiffness=K), "temperature", [1.0]), "parameter"),
        (lambda: wingopt.equilibria(wingopt.Scene(stiffness=K, chord=0.5)), "load-control"),
    ],
)
def test_value_errors_name_the_argument(make, match):
    with pytest.raises(ValueError, match=match):
        make()


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: wingopt.Scene(stiffness=lambda s: s), "Stiffness.from_function"),
        (lambda: wingopt.Scene(stiffness=K, force="1"), "force"),
        (lambda: wingopt.solve(wingopt.Scene(stiffness=K), segments=10.5), "segments"),
        (lambda: wingopt.solve("scene"), "scene"),
    ],
)
def test_type_errors_name_the_argument(make, match):
    with pytest.raises(TypeError, match=match):
        make()


def test_failed_solve_returns_success_false_with_ipopt_status():
    opts = wingopt.SolverOptions(max_iterations=2)
    shape = wingopt.solve(wingopt.Scene(stiffness=K, chord=0.2), segments=100, options=opts)
    assert not shape.success
    assert (
        shape.solver_status is wingopt.results.SolverStatus.MAXIMUM_ITERATIONS_EXCEEDED
        and shape.status is wingopt.Status.NOT_CONVERGED
    )
    assert shape.stable is None
    with pytest.raises(wingopt.SolveError, match="Maximum_Iterations"):
        wingopt.solve(
            wingopt.Scene(stiffness=K, chord=0.2), segments=100, options=opts, strict=True
        )


def test_crossed_ends_under_displacement_control_are_not_silently_wrong():
    shape = wingopt.solve(wingopt.Scene(stiffness=K, chord=-0.3), segments=100)
    if shape.success:
        # if IPOPT claims success, the shape must satisfy the equations
        assert shape.residuals["first_integral"] < 1e-8 and abs(shape.chord + 0.3) < 1e-9
    else:
        assert shape.message
    if shape.force < 0:
        assert "tensile branch" in shape.message and "F = " in shape.message


def test_tensile_branch_is_reported_as_such(caplog):
    """chord = -0.3 on a wing whose pinched chord is +0.3: the same margin turned by 180
    degrees, held by a pulling end force; the result says so (message and a warning)."""
    import logging

    scene = wingopt.Scene(stiffness=wingopt.profiles.asymmetric_bump())
    pinched = wingopt.solve(scene.replace(chord=0.3), segments=120)
    with caplog.at_level(logging.WARNING, logger="wingopt"):
        pulled = wingopt.solve(scene.replace(chord=-0.3), segments=120)
    assert pinched.force > 0 and "tensile" not in pinched.message
    assert pulled.force == pytest.approx(-pinched.force, rel=1e-6)
    assert "tensile branch" in pulled.message and "crossed" in pulled.message
    assert any("tensile" in r.getMessage() for r in caplog.records)
    # a self-crossing loop held at its own (negative) chord is pinched, not tensile
    loop = wingopt.solve(wingopt.Scene(stiffness=wingopt.profiles.two_bump(1.0)), segments=120)
    assert loop.chord < 0 and loop.converged and loop.branch == "looped"  # NO_WING: no wing
    held = wingopt.solve(
        wingopt.Scene(stiffness=wingopt.profiles.two_bump(1.0), chord=loop.chord), segments=120
    )
    assert held.force > 0 and "tensile" not in held.message


def test_no_wing_and_no_stable_wing_are_not_success():
    """success is True only for a stable wing under load control; NO_WING (below buckling)
    and NO_STABLE_WING are converged equilibria returned with success False."""
    below = wingopt.solve(wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.2)), segments=60)
    assert below.status is wingopt.Status.NO_WING and below.success is False
    assert below.branch == "straight" and below.residuals["first_integral"] < 1e-8
    with pytest.raises(wingopt.SolveError):
        wingopt.solve(
            wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.2)), segments=60, strict=True
        )
    wing = wingopt.solve(wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.06)), segments=60)
    assert wing.status is wingopt.Status.SUCCESS and wing.success is True and wing.stable


def test_results_are_frozen_and_share_the_contract():
    """Shape and StiffnessEstimate: frozen, with success (bool), an enumerated status and a message."""
    import dataclasses

    from wingopt.studies import synthetic_margin

    shape = wingopt.solve(wingopt.Scene(stiffness=profiles.asymmetric_bump()), 64)
    with pytest.raises(dataclasses.FrozenInstanceError):
        shape.x = None
    xy, _ = synthetic_margin(profiles.asymmetric_bump(), points=300)
    est = wingopt.infer_stiffness(xy, rebuild=False)
    with pytest.raises(dataclasses.FrozenInstanceError):
        est.kappa = None
    for result in (shape, est):
        assert isinstance(result.success, bool) and isinstance(result.status, wingopt.Status)
        assert result.message and isinstance(result.nit, int) and result.wall_time >= 0


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"segments": 100}, "segments"),
        ({"scheme": "richardson"}, "scheme"),
        ({"stability": False}, "stability"),
    ],
)
def test_solve_rejects_arguments_that_conflict_with_tolerance(kwargs, name):
    scene = wingopt.Scene(stiffness=profiles.asymmetric_bump())
    with pytest.raises(ValueError, match=name):
        wingopt.solve(scene, tolerance=1e-6, **kwargs)
