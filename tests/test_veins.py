"""Veins as force generators: the forward model against an independent shooting reference.

A vein pulls the margin point r(s_v) towards its anchor b with tension t (the
action term t |r(s_v) - b|).  The discrete solve (IPOPT on the midpoint
action) is compared with :func:`wingopt.references.shoot_veins` (solve_ivp on
the shear form of the equilibrium equations, the junctions as unknowns),
which shares no code with it.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import wingopt
from wingopt import Scene, Stiffness, Vein
from wingopt.cli import commands as cli
from wingopt.discretisation.energy import model_terms
from wingopt.discretisation.midpoint import joint_stiffness, pack
from wingopt.forward.assemble import model_spec
from wingopt.forward.branches import tension_seed
from wingopt.io.scenes import parse_scene
from wingopt.references import bvp_scene_peer, max_shape_error, shoot, shoot_veins
from wingopt.solvers import polish
from wingopt.solvers.scene_newton import STABLE_SIGN, kkt_residual, stability
from wingopt.solvers.stability import reduce_to_tangent_space, tridiagonal_lowrank_inertia

# three veins, at junctions on the joints of every N divisible by 20 (so Richardson applies)
VEINS_UNIT = ((0.30, (0.20, 0.05), 0.15), (0.55, (0.45, 0.00), 0.10), (0.80, (0.90, 0.10), 0.20))


def _scene(profile: str) -> Scene:
    """Load control with three veins: a uniform profile in unit scale, an asymmetric two-bump one in
    dimensional units (L = 2, F = 2.5; junctions, anchors and tensions scaled alike)."""
    if profile == "uniform":
        return Scene(
            Stiffness.constant(0.08),
            force=1.0,
            veins=tuple(Vein(s=s, anchor=b, tension=t) for s, b, t in VEINS_UNIT),
        )
    L, F = 2.0, 2.5
    k = (
        Stiffness.gaussian_bumps(0.06, [(0.05, 0.25, 0.1), (0.03, 0.7, 0.15)])
        .with_length(L)
        .scaled(F * L * L)
    )
    return Scene(
        k,
        force=F,
        veins=tuple(
            Vein(s=s * L, anchor=(b[0] * L, b[1] * L), tension=t * F) for s, b, t in VEINS_UNIT
        ),
    )


@pytest.fixture(scope="module", params=["uniform", "two-bump"])
def case(request):
    scene = _scene(request.param)
    ref = shoot_veins(scene, steps=4)
    assert ref.success, ref.message
    return scene, ref


def _error(shape, ref) -> float:
    """Max node distance to the reference, relative to L."""
    L = shape.length
    return max_shape_error(shape.s / L, shape.x / L, shape.y / L, ref)


# ----------------------------------------------------------------------------- against shooting
def test_reference_is_self_consistent(case):
    _, ref = case
    # the shear form integrated against the first integral with the vein terms: the two agree
    assert ref.first_integral_residual < 1e-9
    assert ref.residual < 1e-10


def test_default_solve_matches_shooting(case):
    scene, ref = case
    sh = wingopt.solve(scene)
    assert sh.success and sh.status is wingopt.Status.SUCCESS, sh.message
    assert sh.branch == "wing" and sh.stable
    assert _error(sh, ref) < 1e-4
    # the veins do change the shape: the vein-free wing is far from the reference
    free = wingopt.solve(scene.replace(veins=()))
    assert _error(free, ref) > 1e-2


def test_tolerance_solve_matches_shooting(case):
    scene, ref = case
    sh = wingopt.solve(scene, tolerance=1e-8)
    assert sh.success, sh.message
    assert sh.scheme == "richardson" and sh.error_estimate <= 1e-8
    assert "levels by Newton on the first-integral equations" in sh.message
    err = _error(sh, ref)
    assert err < 1e-7
    assert err < 3 * sh.error_estimate + 1e-12  # the estimate is honest


def test_second_order_convergence(case):
    scene, ref = case
    ns = np.array([40, 80, 160, 320])
    errs = np.array([_error(wingopt.solve(scene, int(n)), ref) for n in ns])
    order = -np.polyfit(np.log(ns), np.log(errs), 1)[0]
    assert 1.95 < order < 2.05, (errs, order)
    ratios = errs[:-1] / errs[1:]
    assert np.all((ratios > 3.8) & (ratios < 4.2)), ratios


def test_junction_off_the_grid_converges_at_second_order():
    """A junction on no joint: still second order (the constant varies with its place on its segment),
    and a tolerance solve falls back to the second-order estimate, which it says (levels by Newton, the
    inertia counted in O(N), so N ~ 2e4 for 1e-8 costs about a second)."""
    scene = _scene("uniform")
    scene = scene.replace(
        veins=(Vein(s=0.3137, anchor=(0.2, 0.05), tension=0.15),) + scene.veins[1:]
    )
    ref = shoot_veins(scene, steps=4)
    assert ref.success
    ns = np.array([50, 100, 200, 400])
    errs = np.array([_error(wingopt.solve(scene, int(n)), ref) for n in ns])
    order = -np.polyfit(np.log(ns), np.log(errs), 1)[0]
    assert 1.8 < order < 2.2, (errs, order)
    for tol in (1e-4, 1e-8):
        sh = wingopt.solve(scene, tolerance=tol)
        assert sh.success and sh.stable and sh.scheme == "midpoint", sh.message
        assert "vein junctions off the joints" in sh.message and "levels by Newton" in sh.message
        assert _error(sh, ref) <= sh.error_estimate <= tol


# ----------------------------------------------------------------------------- exact discrete checks
def test_first_integral_with_veins_holds_exactly(case):
    """kappa phi' from the solution against the vein first integral, lam from the pinned start."""
    scene, _ = case
    sh = wingopt.solve(scene, 200)
    nd = scene.nondimensional()
    L, F0 = scene.length, scene.force
    n = sh.segments
    h = 1.0 / n
    x, y, th = sh.x / L, sh.y / L, sh.segment_angle
    kappa = sh.kappa / (F0 * L * L)
    m = kappa[1:n] * np.diff(th) / h  # kappa phi' at the interior joints
    s = np.arange(n + 1) * h
    d = x[-1]
    rhs = -nd.force * y
    torque = 0.0
    for v in nd.veins:
        k = int(math.floor(v.s * n + 1e-9))
        w = v.s * n - k
        xv, yv = (1 - w) * x[k] + w * x[k + 1], (1 - w) * y[k] + w * y[k + 1]
        e = np.array([xv - v.anchor[0], yv - v.anchor[1]])
        fx, fy = -v.tension * e / np.hypot(*e)
        rhs = rhs + np.where(s <= v.s + 1e-12, (xv - x) * fy - (yv - y) * fx, 0.0)
        torque += xv * fy - yv * fx
    lam = -torque / d
    rhs = rhs + lam * (d - x)
    assert np.max(np.abs(m - rhs[1:n])) < 1e-11
    assert abs(rhs[0]) < 1e-12  # pinned start: no moment
    assert sh.residuals["first_integral"] < 1e-11 and sh.residuals["torque"] < 1e-11
    # the solver's reaction (the multiplier of y_N = 0) is -lam in this convention
    assert abs(sh.reaction / F0 + lam) < 1e-9


def test_zero_tension_reproduces_the_vein_free_solve():
    k = Stiffness.gaussian_bumps(0.06, [(0.05, 0.25, 0.1), (0.03, 0.7, 0.15)])
    free = wingopt.solve(Scene(k, force=1.0), 200)
    slack = wingopt.solve(
        Scene(
            k,
            force=1.0,
            veins=(
                Vein(s=0.4, anchor=(0.3, 0.1), tension=0.0),
                Vein(s=0.77, anchor=(0.8, 0.0), tension=0.0),
            ),
        ),
        200,
    )
    assert slack.success and slack.stable and slack.branch == "wing"
    assert np.max(np.hypot(free.x - slack.x, free.y - slack.y)) < 1e-9
    assert abs(free.action - slack.action) < 1e-10


def test_vein_free_scene_builds_the_model_as_before():
    """No veins: the same spec (angle formulation), parameter vector and terms as a scene never given any."""
    k = Stiffness.constant(0.08)
    plain, empty = Scene(k, force=1.0), Scene(k, force=1.0, veins=())
    for sc in (plain, empty, plain.replace(pressure=0.2)):
        nd = sc.nondimensional()
        spec = model_spec(nd, 50)
        assert spec.veins == ()
        assert [t.name for t in model_terms(spec)] == ["bending", "pinching"] + (
            ["pressure"] if nd.pressure else []
        )
        assert pack(nd, np.ones(51)).shape == (56,)
    assert (
        model_spec(plain.nondimensional(), 50) == model_spec(empty.nondimensional(), 50)
        and model_spec(plain.nondimensional(), 50).formulation == "angles"
    )
    with_vein = Scene(k, force=1.0, veins=(Vein(s=0.5, anchor=(0.5, 0.0), tension=0.1),))
    spec = model_spec(with_vein.nondimensional(), 50)
    assert spec.formulation == "lifted" and spec.veins == (25,)
    assert [t.name for t in model_terms(spec)] == ["bending", "pinching", "veins"]
    assert pack(with_vein.nondimensional(), np.ones(51)).shape == (60,)


def test_a_vein_pulls_its_junction_towards_its_anchor():
    """Minimising E + t |r_v - b|: the junction's distance to the anchor falls as the tension rises."""
    k = Stiffness.gaussian_bumps(0.06, [(0.05, 0.25, 0.1), (0.03, 0.7, 0.15)])
    dist = []
    for t in (0.0, 0.05, 0.1, 0.2):
        sh = wingopt.solve(
            Scene(k, force=1.0, veins=(Vein(s=0.5, anchor=(0.4, 0.05), tension=t),)), 100
        )
        assert sh.success and sh.branch == "wing" and sh.stable
        dist.append(math.hypot(sh.x[50] - 0.4, sh.y[50] - 0.05))
    assert np.all(np.diff(dist) < -1e-3), dist


def _lagrangian(theta, nd, kappa, reaction):
    """S + lam y_N of the midpoint scheme with veins, written out here (numpy, no CasADi)."""
    n = theta.size
    h = 1.0 / n
    x = np.concatenate([[0.0], np.cumsum(h * np.cos(theta))])
    y = np.concatenate([[0.0], np.cumsum(h * np.sin(theta))])
    out = np.sum(kappa[1:n] * np.diff(theta) ** 2) / (2 * h) + nd.force * x[-1] + reaction * y[-1]
    for v in nd.veins:
        k = int(math.floor(v.s * n + 1e-9))
        w = v.s * n - k
        out += v.tension * math.hypot(
            (1 - w) * x[k] + w * x[k + 1] - v.anchor[0], (1 - w) * y[k] + w * y[k + 1] - v.anchor[1]
        )
    return out


def test_stability_with_veins_is_the_second_variation():
    """At the stable wing the Lagrangian is stationary and rises along every tangent direction of y_N = 0;
    at an unstable equilibrium some tangent direction lowers it."""
    # veins anchored on the chord line: the straight and inverted rods stay equilibria, the straight one unstable
    scene = Scene(
        Stiffness.constant(0.08),
        force=1.0,
        veins=(
            Vein(s=0.5, anchor=(0.3, 0.0), tension=0.1),
            Vein(s=0.8, anchor=(0.7, 0.0), tension=0.05),
        ),
    )
    n = 60
    eq = wingopt.equilibria(scene, n)
    assert {"wing", "straight", "inverted"} <= {sh.branch for sh in eq}
    rng = np.random.default_rng(0)
    seen = set()
    for sh in eq:
        kappa = sh.kappa
        th = sh.segment_angle
        J = (np.cos(th) / n)[None, :]
        Q = np.linalg.svd(J)[2][1:].T  # tangent basis of y_N = 0, (n, n-1)
        L0 = _lagrangian(th, scene, kappa, sh.reaction)
        eps = 1e-4
        curv = []
        for _ in range(40):
            d = Q @ rng.standard_normal(n - 1)
            d /= np.max(np.abs(d))
            up, down = (
                _lagrangian(th + eps * d, scene, kappa, sh.reaction),
                _lagrangian(th - eps * d, scene, kappa, sh.reaction),
            )
            assert abs(up - down) < 1e-9  # stationary (first order)
            curv.append((up + down - 2 * L0) / eps**2)
        # the reduced Hessian's lowest direction, from its eigenvector, for the unstable ones
        H = np.zeros((n - 1, n - 1))
        for i in range(n - 1):
            for j in range(i, n - 1):
                a, b = Q[:, i] * eps, Q[:, j] * eps
                H[i, j] = H[j, i] = (
                    _lagrangian(th + a + b, scene, kappa, sh.reaction)
                    - _lagrangian(th + a - b, scene, kappa, sh.reaction)
                    - _lagrangian(th - a + b, scene, kappa, sh.reaction)
                    + _lagrangian(th - a - b, scene, kappa, sh.reaction)
                ) / (4 * eps * eps)
        negative = int(np.sum(np.linalg.eigvalsh(H) < -1e-6 * n))
        assert negative == sh.unstable_directions, (sh.branch, negative, sh.unstable_directions)
        if sh.stable:
            assert min(curv) > 0
        seen.add(bool(sh.stable))
    assert seen == {True, False}


def test_tension_continuation_finds_the_swept_wing():
    """The second seed of a vein scene's branch search (the vein-free wing continued in the tensions)."""
    scene = _scene("uniform")
    seed = tension_seed(scene, 80)
    sh = wingopt.solve(scene, 80)
    assert seed is not None and np.max(np.abs(seed - sh.segment_angle)) < 1e-7


def test_first_integral_newton_with_veins_solves_the_ipopt_equations():
    """solvers.polish with the vein moment and the junctions as constants: the IPOPT solution to round-off,
    the exact KKT residual, and the Jacobian sign's parity against the dense inertia (stable and unstable)."""
    chord_line = (
        Vein(s=0.5, anchor=(0.3, 0.0), tension=0.1),
        Vein(s=0.8, anchor=(0.7, 0.0), tension=0.05),
    )
    cases = [
        (_scene("uniform"), None),
        (_scene("two-bump").nondimensional(), None),
        (
            Scene(
                Stiffness.constant(0.08),
                force=1.0,
                pressure=0.3,
                end="clamped",
                end_angle=-1.0,
                veins=_scene("uniform").veins,
            ),
            None,
        ),
        (Scene(Stiffness.constant(0.08), chord=0.4, veins=_scene("uniform").veins[:2]), None),
        (Scene(Stiffness.constant(0.08), force=1.0, veins=chord_line), "straight"),
    ]
    for scene, which in cases:
        nd = scene.nondimensional()
        n = 60
        if which is None:
            ip = wingopt.solve(nd, n)
        else:
            ip = [e for e in wingopt.equilibria(nd, n) if e.branch == which][0]
        assert ip.success
        spec, prm = model_spec(nd, n), pack(nd, joint_stiffness(nd, n))
        start = ip.segment_angle + 0.03 * np.sin(np.linspace(0.0, 3.0, n))
        eq = polish([spec], [start], [prm])
        (raw,) = eq.raws
        assert eq.success and raw.success, raw.status
        assert np.max(np.abs(raw.theta - ip.segment_angle)) < 1e-9
        assert kkt_residual(raw) < 1e-12
        unstable = stability(raw)[0]
        assert (
            unstable
            == ip.unstable_directions
            == stability(raw, eigenvalue=True)[0]
            == eq.unstable_directions()
        )
        assert eq.signs[0] == STABLE_SIGN[spec.control] * (-1) ** unstable
        assert bool(eq.stable_parity[0]) == (unstable % 2 == 0)


def test_vein_inertia_in_linear_time_matches_the_dense_count():
    """The tridiagonal-plus-rank-one count (veins without pressure) against the dense reduced Hessian."""
    rng = np.random.default_rng(3)
    for _ in range(30):
        n, r, m = 40, int(rng.integers(1, 4)), int(rng.integers(1, 3))
        a = rng.normal(0.0, 1.0, n) + rng.choice([0.0, 2.0])
        b = rng.normal(0.0, 0.5, n - 1)
        A = rng.normal(0.0, 1.0, (n, r))
        w = rng.uniform(0.1, 3.0, r)
        J = rng.normal(0.0, 1.0, (m, n))
        H = np.diag(a) + np.diag(b, 1) + np.diag(b, -1) + (A * w) @ A.T
        ev = np.linalg.eigvalsh(reduce_to_tangent_space(H, J.copy()))
        assert tridiagonal_lowrank_inertia(a, b, A, w, J) == int(np.sum(ev < 0))
    with pytest.raises(ValueError, match="weights"):
        tridiagonal_lowrank_inertia(a, b, A, -w, J)


def test_tolerance_solve_with_veins_takes_the_newton_path(case):
    scene, ref = case
    sh = wingopt.solve(scene, tolerance=1e-10)
    assert sh.success and "levels by Newton on the first-integral equations" in sh.message
    assert _error(sh, ref) < 1e-9 and sh.error_estimate <= 1e-10
    # a sweep step from it (the tensions changed a little): warm, the same path
    veins = tuple(Vein(s=v.s, anchor=v.anchor, tension=1.05 * v.tension) for v in scene.veins)
    step = wingopt.solve(scene.replace(veins=veins), tolerance=1e-10, initial=sh)
    assert step.success and "levels by Newton" in step.message
    ref2 = shoot_veins(
        scene.replace(veins=veins),
        guess={"phi0": ref.phi0, "reaction": ref.reaction, "junctions": _junctions(scene, ref)},
    )
    assert ref2.success and _error(step, ref2) < 1e-9


def _junctions(scene, ref):
    s = np.array([v.s for v in scene.veins]) / scene.length
    x, y, _ = ref.sample(s)
    return np.column_stack([x, y])


# ----------------------------------------------------------------------------- other entry points
def test_equilibria_stability_series_and_diagram_accept_veins():
    scene = _scene("uniform")
    eq = wingopt.equilibria(scene, 60)
    wings = [e for e in eq if e.branch == "wing" and e.stable]
    assert wings and all(e.success for e in eq)
    ref = wingopt.solve(scene, 60)
    assert any(np.max(np.hypot(e.x - ref.x, e.y - ref.y)) < 1e-8 for e in wings)
    ser = wingopt.series(scene, "force", [0.95, 1.0, 1.05], 60)
    assert ser.success and all(sh.stable for sh in ser.shapes)
    assert np.max(np.hypot(ser[1].x - ref.x, ser[1].y - ref.y)) < 1e-8
    dg = wingopt.diagram(scene, "force", (0.95, 1.05), segments=40, deflation=False, trivial=False)
    assert dg.success, dg.message
    on = [br for br in dg.branches if np.any(br.stable)]
    assert on


def test_displacement_control_with_a_vein():
    k = Stiffness.constant(0.08)
    sc = Scene(k, chord=0.5, veins=(Vein(s=0.5, anchor=(0.25, 0.1), tension=0.2),))
    sh = wingopt.solve(sc, 100)
    assert sh.success and abs(sh.chord - 0.5) < 1e-10
    assert sh.residuals["first_integral"] < 1e-11 and sh.residuals["torque"] < 1e-11
    # under load control at the force it found, the same shape
    back = wingopt.solve(sc.replace(chord=None, force=sh.force), 100, initial=sh)
    assert back.success and np.max(np.hypot(back.x - sh.x, back.y - sh.y)) < 1e-7


def test_dimensional_scene_is_the_nondimensional_one_scaled():
    sd = _scene("two-bump")
    nd = sd.nondimensional()
    assert [v.s for v in nd.veins] == pytest.approx([s for s, _, _ in VEINS_UNIT])
    assert [v.tension for v in nd.veins] == pytest.approx([t for _, _, t in VEINS_UNIT])
    a, b = wingopt.solve(sd, 80), wingopt.solve(nd, 80)
    assert (
        np.max(np.abs(a.x / sd.length - b.x)) < 1e-9 and abs(a.force / sd.force - b.force) < 1e-12
    )


def test_references_without_veins_refuse_vein_scenes():
    sc = _scene("uniform")
    with pytest.raises(ValueError, match="shoot_veins"):
        shoot(sc)
    with pytest.raises(ValueError, match="shoot_veins"):
        bvp_scene_peer(sc)
    with pytest.raises(ValueError, match="veins"):
        shoot_veins(sc.replace(veins=()))
    with pytest.raises(ValueError, match="pinned-pinned load control"):
        shoot_veins(sc.replace(chord=0.3))


# ----------------------------------------------------------------------------- input checks
@pytest.mark.parametrize(
    "kw, exc, word",
    [
        ({"s": 0.0, "anchor": (0, 0), "tension": 1.0}, ValueError, "s must be > 0"),
        ({"s": -0.2, "anchor": (0, 0), "tension": 1.0}, ValueError, "s must be > 0"),
        ({"s": "0.2", "anchor": (0, 0), "tension": 1.0}, TypeError, "s must be a real number"),
        ({"s": math.nan, "anchor": (0, 0), "tension": 1.0}, ValueError, "s must be finite"),
        ({"s": 0.2, "anchor": (0, 0), "tension": -0.1}, ValueError, "tension must be >= 0"),
        ({"s": 0.2, "anchor": (0, 0), "tension": math.inf}, ValueError, "tension must be finite"),
        ({"s": 0.2, "anchor": (0, 0), "tension": None}, TypeError, "tension must be a real number"),
        ({"s": 0.2, "anchor": (0, 0, 1), "tension": 1.0}, ValueError, "anchor must be a pair"),
        ({"s": 0.2, "anchor": 0.3, "tension": 1.0}, TypeError, "anchor must be a pair"),
        ({"s": 0.2, "anchor": "xy", "tension": 1.0}, TypeError, "anchor must be a pair"),
        ({"s": 0.2, "anchor": (0, "a"), "tension": 1.0}, TypeError, "anchor"),
        ({"s": 0.2, "anchor": (0, math.inf), "tension": 1.0}, ValueError, "anchor must be finite"),
    ],
)
def test_vein_rejects_bad_input(kw, exc, word):
    with pytest.raises(exc, match=word):
        Vein(**kw)


def test_vein_is_frozen_and_normalised():
    v = Vein(s=1, anchor=np.array([0.5, 0.25]), tension=2)
    assert v.anchor == (0.5, 0.25) and isinstance(v.s, float) and v.tension == 2.0
    with pytest.raises(AttributeError):
        v.s = 0.3


def test_scene_checks_its_veins():
    k = Stiffness.constant(0.08)
    with pytest.raises(ValueError, match=r"veins\[1\]\.s must satisfy 0 < s < length"):
        Scene(k, veins=(Vein(s=0.5, anchor=(0, 0)), Vein(s=1.0, anchor=(0, 0))))
    with pytest.raises(TypeError, match=r"veins\[0\] must be a wingopt.Vein"):
        Scene(k, veins=((0.5, (0, 0), 1.0),))
    with pytest.raises(TypeError, match="veins must be a sequence"):
        Scene(k, veins=3)
    one = Vein(s=0.5, anchor=(0, 0))
    assert Scene(k, veins=one).veins == (one,) and Scene(k, veins=[one]).veins == (one,)
    assert Scene(k, veins=[one]).describe()["veins"] == [
        {"s": 0.5, "anchor": [0.0, 0.0], "tension": 0.0}
    ]


def test_scene_file_veins_table():
    base = {"stiffness": {"kind": "constant", "value": 0.08}, "loads": {"force": 1.0}}
    sc, _ = parse_scene(
        {
            **base,
            "veins": [
                {"s": 0.3, "anchor": [0.2, 0.05], "tension": 0.15},
                {"s": 0.8, "anchor": [0.9, 0.1], "tension": 0.2},
            ],
        },
        "v.toml",
    )
    assert sc.veins == (
        Vein(s=0.3, anchor=(0.2, 0.05), tension=0.15),
        Vein(s=0.8, anchor=(0.9, 0.1), tension=0.2),
    )
    with pytest.raises(ValueError, match=r"v.toml: unknown key 'pull' in \[veins 1\]"):
        parse_scene(
            {**base, "veins": [{"s": 0.3, "anchor": [0.2, 0.05], "tension": 0.1, "pull": 1}]},
            "v.toml",
        )
    with pytest.raises(ValueError, match=r"missing key 'tension' in \[veins 1\]"):
        parse_scene({**base, "veins": [{"s": 0.3, "anchor": [0.2, 0.05]}]}, "v.toml")
    with pytest.raises(ValueError, match=r"\[veins 2\] anchor must be two numbers"):
        parse_scene(
            {
                **base,
                "veins": [
                    {"s": 0.3, "anchor": [0.2, 0.05], "tension": 0.1},
                    {"s": 0.5, "anchor": [0.2], "tension": 0.1},
                ],
            },
            "v.toml",
        )
    with pytest.raises(ValueError, match=r"\[veins 1\] tension must be >= 0"):
        parse_scene(
            {**base, "veins": [{"s": 0.3, "anchor": [0.2, 0.05], "tension": -1.0}]}, "v.toml"
        )
    with pytest.raises(ValueError, match=r"v.toml: veins\[0\].s must satisfy"):
        parse_scene(
            {**base, "veins": [{"s": 1.3, "anchor": [0.2, 0.05], "tension": 1.0}]}, "v.toml"
        )
    with pytest.raises(TypeError, match=r"\[veins 1\] s must be a number"):
        parse_scene(
            {**base, "veins": [{"s": "a", "anchor": [0.2, 0.05], "tension": 1.0}]}, "v.toml"
        )


def test_shipped_vein_scene_solves_from_the_command_line(tmp_path):
    f = Path(__file__).resolve().parents[1] / "problems" / "scenes" / "two_bump_veins.toml"
    assert cli.main(["solve", str(f), "--out", str(tmp_path), "--segments", "100", "--quiet"]) == 0
    meta = json.loads((tmp_path / "two_bump_veins.json").read_text())
    assert len(meta["scene"]["veins"]) == 3
    assert meta["shapes"][0]["success"] and meta["shapes"][0]["branch"] == "wing"
    assert (tmp_path / "two_bump_veins.png").stat().st_size > 1000
