"""The nondimensional scene has its own type: ``scene`` and ``nd`` cannot be swapped."""

import dataclasses

import numpy as np
import pytest

import wingopt
from wingopt import Scene, Stiffness, Vein, profiles
from wingopt import references as ref
from wingopt.discretisation import midpoint
from wingopt.forward import accuracy, assemble, branches, lean, richardson, shooting, single
from wingopt.forward.tolerance_plan import TolerancePlan, planned_segments
from wingopt.model import NondimensionalScene
from wingopt.model.scene import as_scene, checked_nd, checked_scene, nondimensional_of

L, F = 2.0, 3.0
DIM = Scene(stiffness=profiles.asymmetric_bump().with_length(L).scaled(F * L * L), force=F)
ND = DIM.nondimensional()
N = 16


# ---------------------------------------------------------------------------- the type itself
def test_nondimensional_is_its_own_type_with_the_solver_fields():
    assert type(ND) is NondimensionalScene and not isinstance(ND, Scene)
    assert (ND.length, ND.force, ND.force_unit, ND.control, ND.pinned_pinned) == (
        1.0,
        1.0,
        1.0,
        "load",
        True,
    )
    sd = DIM.replace(chord=0.8, pressure=0.5, end="clamped", end_angle=-1.0)
    nd = sd.nondimensional()
    assert (nd.chord, nd.pressure, nd.end, nd.end_angle) == (0.8 / L, 0.5 * L / F, "clamped", -1.0)
    assert nd.stiffness(0.3) == DIM.stiffness(0.3 * L) / (F * L * L)
    assert nd.nondimensional() is nd


def test_a_unit_scene_keeps_its_stiffness_loads_and_veins():
    veins = (Vein(s=0.4, anchor=(0.3, 0.1), tension=0.2),)
    unit = Scene(stiffness=Stiffness.constant(0.05), pressure=0.2, veins=veins)
    nd = unit.nondimensional()
    assert nd.stiffness is unit.stiffness and nd.veins is unit.veins
    assert nd.unit_scene() == unit and nd.unit_scene().nondimensional() == nd


def test_equal_and_hashable_like_a_scene():
    unit = Scene(stiffness=Stiffness.constant(0.05))
    a, b = unit.nondimensional(), unit.nondimensional()
    assert a == b and hash(a) == hash(b) and len({a, b}) == 1
    assert a != a.replace(force=1.5) and a.replace(force=1.5).force == 1.5
    assert a != unit  # never equal to a Scene, even with the same fields
    assert {unit: 1, a: 2}[a] == 2


def test_fields_are_validated_as_a_unit_scene():
    k = Stiffness.constant(0.05)
    with pytest.raises(ValueError, match="chord must satisfy"):
        NondimensionalScene(stiffness=k, chord=1.2)
    with pytest.raises(ValueError, match="length = 1.0 differs"):
        NondimensionalScene(stiffness=k.with_length(2.0))
    with pytest.raises(ValueError, match="end_angle is required"):
        ND.replace(end="clamped")
    assert NondimensionalScene(stiffness=k, end="CLAMPED", end_angle=1).end_angle == 1.0


# ---------------------------------------------------------------------------- swaps raise
def _raw():
    return wingopt.solve(DIM, N)._internals.raw


def _kj():
    return midpoint.joint_stiffness(ND, N)


#: calls taking the nondimensional scene, given the dimensional one: (name, call)
ND_ONLY = {
    "joint_stiffness": lambda s: midpoint.joint_stiffness(s, N),
    "pack": lambda s: midpoint.pack(s, _kj()),
    "vein_segments": lambda s: midpoint.vein_segments(s, N),
    "vein_loads": lambda s: midpoint.vein_loads(s, N),
    "node_angles": lambda s: midpoint.node_angles(np.zeros(N), s),
    "moments": lambda s: midpoint.moments(np.zeros(N), _kj(), s),
    "model_spec": lambda s: assemble.model_spec(s, N),
    "arc_guess": lambda s: assemble.arc_guess(s, N),
    "residuals": lambda s: assemble.residuals(
        np.zeros(N), np.zeros(N + 1), np.zeros(N + 1), _kj(), s, 1.0, 0.0
    ),
    "shoot_two": lambda s: shooting.shoot_two(_kj(), s, np.zeros(1), np.zeros(1)),
    "shooting_roots": lambda s: shooting.shooting_roots(s, N),
    "planned_segments": lambda s: planned_segments(s, 1e-6),
    "first_segments": lambda s: TolerancePlan.of(DIM, 1e-6, 4000).first_segments(s, None, 8),
    "lean_applies": lambda s: lean.lean_applies(s, None, None),
    "checked_nd": lambda s: checked_nd("nd", s),
}


@pytest.mark.parametrize("name", ND_ONLY)
def test_a_scene_given_as_nd_raises(name):
    with pytest.raises(TypeError, match=r"^nd must be a NondimensionalScene .*swapped with scene"):
        ND_ONLY[name](DIM)


_BUILD = dict(
    s=None,
    x=None,
    y=None,
    phi=None,
    kappa=None,
    segment_angle=None,
    scalars=(),
    status=None,
    message="",
    stability=(),
    branch="",
    self_intersecting=False,
    residuals={},
    segments=N,
    scheme="midpoint",
    nit=0,
    wall_time=0.0,
)

#: calls taking both, in their own order: (name, call(scene, nd))
PAIRS = {
    "make_shape": lambda sc, nd: assemble.make_shape(_raw(), nd, sc, _kj()),
    "level_values": lambda sc, nd: assemble.level_values(_raw(), nd, sc, _kj()),
    "build_shape": lambda sc, nd: assemble.build_shape(sc, nd, _raw(), **_BUILD),
    "LevelPlan.of": lambda sc, nd: assemble.LevelPlan.of(sc, nd, (N,), [np.zeros(N)]),
    "solve_midpoint": lambda sc, nd: single.solve_midpoint(sc, N, nd=nd),
    "solve_richardson": lambda sc, nd: richardson.solve_richardson(sc, N, nd=nd),
    "coarse_wing": lambda sc, nd: richardson.coarse_wing(sc, nd, (N,), None),
    "solve_levels": lambda sc, nd: richardson.solve_levels(sc, nd, (N,), None, None),
    "solve_to_tolerance": lambda sc, nd: accuracy.solve_to_tolerance(sc, 1e-4, nd=nd),
    "general_tolerance_solve": lambda sc, nd: accuracy.general_tolerance_solve(sc, 1e-4, nd=nd),
    "solve_to_tolerance_lean": lambda sc, nd: lean.solve_to_tolerance_lean(sc, 1e-4, nd=nd),
    "scan_wing": lambda sc, nd: lean.scan_wing(sc, nd),
    "find_wing": lambda sc, nd: branches.find_wing(sc, N, nd=nd),
    "tension_seed": lambda sc, nd: branches.tension_seed(sc, N, nd=nd),
    "nondimensional_of": lambda sc, nd: nondimensional_of(sc, nd),
}


@pytest.mark.parametrize("name", PAIRS)
def test_scene_and_nd_swapped_raise(name):
    call = PAIRS[name]
    with pytest.raises(TypeError, match=r"^(scene|nd) must be .*swapped with (nd|scene)"):
        call(ND, DIM)
    with pytest.raises(TypeError, match=r"^scene must be a wingopt.Scene in the user's units"):
        call(ND, ND)  # the nondimensional scene where the user's belongs
    with pytest.raises(TypeError, match=r"^nd must be a NondimensionalScene"):
        call(DIM, DIM)


def test_functions_of_the_users_scene_refuse_the_nondimensional_one():
    with pytest.raises(TypeError, match="^scene must be a wingopt.Scene in the user's units"):
        midpoint.scene_joint_stiffness(ND, N)
    with pytest.raises(TypeError, match="^scene must be a wingopt.Scene in the user's units"):
        checked_scene("scene", ND)
    with pytest.raises(TypeError, match="^scene must be a wingopt.Scene, got float"):
        as_scene("scene", 0.1)


def test_the_pairs_as_the_solve_passes_them_are_accepted():
    shape = wingopt.solve(DIM, N)
    kj = midpoint.scene_joint_stiffness(DIM, N)
    again = assemble.make_shape(shape._internals.raw, ND, DIM, kj)
    np.testing.assert_array_equal(again.x, shape.x)
    assert dataclasses.replace(again, wall_time=shape.wall_time).action == shape.action


# ---------------------------------------------------------------------------- public entry points
def test_public_entry_points_solve_a_nondimensional_scene_in_its_units():
    """solve, equilibria, series and the references take a NondimensionalScene as its unit scene,
    as they took the Scene that nondimensional() returned before."""
    unit = ND.unit_scene()
    a, b = wingopt.solve(ND, 40), wingopt.solve(unit, 40)
    np.testing.assert_array_equal(a.x, b.x)
    assert type(a.scene) is Scene and a.length == 1.0
    np.testing.assert_allclose(a.x, wingopt.solve(DIM, 40).x / L, rtol=0, atol=1e-12)
    assert [sh.action for sh in wingopt.equilibria(ND, 40)] == [
        sh.action for sh in wingopt.equilibria(unit, 40)
    ]
    assert [sh.chord for sh in wingopt.series(ND, "force", [1.0, 1.2], 40)] == [
        sh.chord for sh in wingopt.series(unit, "force", [1.0, 1.2], 40)
    ]
    s = np.linspace(0, 1, 11)
    np.testing.assert_array_equal(ref.shoot(ND).sample(s)[0], ref.shoot(DIM).sample(s)[0])
    with pytest.raises(TypeError, match="^scene must be a wingopt.Scene, got str"):
        wingopt.solve("scene", 40)


def test_the_joint_stiffness_cache_serves_the_nondimensional_samples():
    """Scenes are cache keys: the per-profile joint samples are reused across forces, bit for bit."""
    midpoint.clear_joint_cache()
    first = midpoint.scene_joint_stiffness(DIM, 40)
    size = len(midpoint._JOINT_CACHE)
    second = midpoint.scene_joint_stiffness(DIM.replace(force=2 * F), 40)
    assert len(midpoint._JOINT_CACHE) == size  # a hit
    np.testing.assert_array_equal(first, midpoint.joint_stiffness(ND, 40))
    np.testing.assert_array_equal(second, first / 2)
