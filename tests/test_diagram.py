"""Bifurcation diagrams (wingopt.diagram): branch points, stability, agreement with the exact scan and shooting."""

import dataclasses
import importlib
import json
import math

import matplotlib
import numpy as np
import pytest

import wingopt
from wingopt.cli.commands import main
from wingopt.forward.diagram import MEASURES, Branch
from wingopt.references import shoot

pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")


@pytest.fixture(scope="module")
def elastica():
    """Uniform kappa = 1, L = 1, F from 1 to 100 (three critical loads inside), N = 60."""
    sc = wingopt.Scene(stiffness=wingopt.Stiffness.constant(1.0), force=1.0)
    return wingopt.diagram(sc, "force", (1.0, 100.0), 60, ends=("start",))


def test_elastica_bifurcations_on_the_straight_branch(elastica):
    assert elastica.success, elastica.message
    straight = [k for k, b in enumerate(elastica.branches) if b.label == "straight"]
    assert len(straight) == 1
    bps = sorted(
        p.value for p in elastica.points if p.kind == "bifurcation" and p.branch == straight[0]
    )
    expected = [(n * math.pi) ** 2 for n in (1, 2, 3)]
    assert len(bps) == 3
    for got, want in zip(bps, expected):
        assert abs(got / want - 1) < 5e-3
    # the discrete critical loads of the midpoint scheme: 4 N^2 sin^2(n pi / 2N) kappa, to the bisection accuracy
    for n, got in zip((1, 2, 3), bps):
        assert abs(got - 4 * 60**2 * math.sin(n * math.pi / 120) ** 2) < 1e-6 * got
    # each switch leaves onto a buckled branch; the straight rod gains one unstable direction at each
    pts = sorted((p for p in elastica.points if p.branch == straight[0]), key=lambda p: p.value)
    assert [p.unstable_directions for p in pts] == [(0, 1), (1, 2), (2, 3)]


def test_elastica_first_mode_is_stable_and_matches_the_elliptic_oracle(elastica):
    # F / F_cr = 1.393204 at alpha = 90 deg (physics notes, elliptic closed form)
    F = 1.393204 * math.pi**2
    wings = [sh for _, sh in elastica.solutions_at(F) if sh.branch == "wing"]
    assert len(wings) == 1 and wings[0].stable
    assert abs(abs(np.degrees(wings[0].phi[0])) - 90.0) < 0.5  # O(1/N^2) at N = 60
    assert abs(wings[0].chord - 0.456947) < 2e-3


def test_defcon_elastica_count():
    """defcon's elastica (theta'' + lambda^2 sin theta = 0, theta = 0 at both ends) at lambda = 1.1 pi has three
    solutions, two stable.  Mapping: its Dirichlet problem in the angle has the same lambda-amplitude relation
    as the pinned-pinned rod (Neumann in phi, y(1) = 0 automatic), with lambda^2 = F / kappa.  The inverted
    rod phi = pi has no counterpart there (theta = pi violates its boundary condition) and is left out;
    mirror images are counted (mirrors=True), as defcon counts +theta and -theta."""
    sc = wingopt.Scene(stiffness=wingopt.Stiffness.constant(1.0), force=1.0)
    d = wingopt.diagram(sc, "force", (1.0, 15.0), 40, mirrors=True, ends=("start",))
    F = (1.1 * math.pi) ** 2
    sols = [sh for _, sh in d.solutions_at(F) if sh.branch != "inverted"]
    assert len(sols) == 3
    assert sum(bool(sh.stable) for sh in sols) == 2
    # the mirror image of the wing (y -> -y) lies below the chord: labelled "below"
    assert sorted(sh.branch for sh in sols) == ["below", "straight", "wing"]


@pytest.fixture(scope="module")
def two_bump():
    """two_bump(c=3): at F = 1 three first-mode margins (phi(0) ~ 103, 121, 132 deg), one stable;
    their ends have crossed, so they are loops (label "looped"), not wings."""
    sc = wingopt.Scene(stiffness=wingopt.profiles.two_bump(3.0), force=1.0)
    return sc, wingopt.diagram(sc, "force", (0.6, 1.4), 50)


def test_three_wings_at_F1_lie_on_the_diagram(two_bump):
    sc, d = two_bump
    assert d.success, d.message
    eq = wingopt.equilibria(sc, 50)
    wings = [e for e in eq if e.branch == "looped" and np.min(e.y) >= -1e-9]
    assert len(wings) == 3 and sum(bool(e.stable) for e in wings) == 1
    sols = d.solutions_at(1.0)
    for e in eq:  # every equilibrium of the exact scan, trivial rods included
        dist = [
            min(
                np.max(np.abs(e.segment_angle - sh.segment_angle)),
                np.max(np.abs(e.segment_angle + sh.segment_angle)),
            )
            for _, sh in sols
        ]
        j = int(np.argmin(dist))
        assert dist[j] < 1e-8
        assert sols[j][1].stable == e.stable
        assert sols[j][1].unstable_directions == e.unstable_directions
    # the symmetric wing: a subcritical pitchfork pair where the asymmetric saddles leave it
    assert len(d.special("bifurcation")) == 2


@pytest.mark.parametrize("F", [0.75, 1.25])
def test_branches_agree_with_equilibria_at_sampled_values(two_bump, F):
    sc, d = two_bump
    eq = wingopt.equilibria(sc.replace(force=F), 50)
    sols = d.solutions_at(F)
    assert len(sols) >= len(eq)
    for e in eq:
        dist = min(
            min(
                np.max(np.abs(e.segment_angle - sh.segment_angle)),
                np.max(np.abs(e.segment_angle + sh.segment_angle)),
            )
            for _, sh in sols
        )
        assert dist < 1e-8


def test_pressure_branches_agree_with_shooting():
    """Uniform kappa 0.09 at F = 1, p from 0 into tension: every branch point at p = -2 against solve_ivp
    shooting on the first-integral form, started from the branch's own phi(0) and chord.  (The wing above
    the chord is destroyed by tension at a fold near p = -0.15; the stable wings at p = -2 are the one grown
    from the p = 0 mirror wing and the one grown from the inverted rod.)"""
    sc = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.09), force=1.0)
    d = wingopt.diagram(sc, "pressure", (0.0, -3.0), 40, ends=("start",))
    assert d.success, d.message
    p = -2.0
    sols = d.solutions_at(p)
    assert len(sols) >= 2 and all(sh.stable for _, sh in sols)
    for _, sh in sols:
        ref = shoot(sc.replace(pressure=p), guess={"phi0": float(sh.phi[0]), "chord": sh.chord})
        assert ref.success
        s = sh.s / sh.s[-1]
        xr, yr = np.interp(s, ref.s, ref.x), np.interp(s, ref.s, ref.y)
        assert np.max(np.hypot(sh.x - xr, sh.y - yr)) < 2e-3  # second order: about 1/N^2
    assert [p.kind for p in d.points] == ["fold"] and abs(d.points[0].value + 0.149) < 0.01


def test_fold_converges_at_second_order():
    """The fold of the uniform-kappa (0.09) pressure diagram near p = -0.15 (load control, F = 1)."""
    sc = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.09), force=1.0)
    ns = (16, 32, 64)
    folds = []
    for n in ns:
        d = wingopt.diagram(sc, "pressure", (0.0, -0.4), n, ends=("start",))
        f = [p.value for p in d.special("fold")]
        assert len(f) == 1, d
        folds.append(f[0])
    diffs = np.abs(np.diff(folds))
    rate = -np.polyfit(np.log(ns[1:]), np.log(diffs), 1)[0]
    assert rate > 1.8, (folds, rate)


def test_deflation_finds_disconnected_branches_under_pressure():
    """At p = -10 the exact scan does not apply: deflated Newton from the known solutions (the branch search
    of wingopt.equilibria and the trivial rods) finds further equilibria, each continued and each an exact
    discrete equilibrium (first-integral residual at round-off)."""
    sc = wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.09), force=1.0)
    d = wingopt.diagram(sc, "pressure", (-10.0, -9.8), 24, ends=("start",), max_deflated=3)
    assert d.success, d.message
    assert d.stats["deflation_solutions"] >= 3
    assert len(d.branches) >= 4
    for br in d.branches:
        for sh in br.shapes[::4]:
            assert sh.residuals["first_integral"] < 1e-8
    # margins that cross the chord, or loops (crossing themselves, or their pinned ends met)
    assert any(br.label in ("buckled", "looped") for br in d.branches)


def test_outputs(tmp_path, two_bump):
    _, d = two_bump
    path = d.to_csv(tmp_path / "d.csv")
    rows = path.read_text().splitlines()
    assert rows[0].startswith("branch,index,force,stable")
    assert len(rows) == 1 + sum(len(b) for b in d.branches)
    assert sum(",bifurcation," in r for r in rows) == 2
    d.plot("chord", path=tmp_path / "d.png", insets=[0, (1, 1.0)])
    assert (tmp_path / "d.png").stat().st_size > 1000


def test_bad_arguments():
    sc = wingopt.Scene(stiffness=wingopt.Stiffness.constant(1.0), force=1.0)
    with pytest.raises(ValueError):
        wingopt.diagram(sc, "length", (1, 2))
    with pytest.raises(ValueError):
        wingopt.diagram(sc, "force", (0.0, 2.0))
    with pytest.raises(ValueError):
        wingopt.diagram(sc, "force", (1.0, 1.0))


def test_cli_diagram(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[stiffness]\nkind = "constant"\nvalue = 1.0\n[loads]\nforce = 1.0\n')
    rc = main(
        [
            "diagram",
            str(path),
            "--parameter",
            "force",
            "--range",
            "5",
            "15",
            "--segments",
            "24",
            "--out",
            str(tmp_path / "o"),
            "--quiet",
        ]
    )
    assert rc == 0
    assert (tmp_path / "o" / "s_diagram.csv").is_file() and (
        tmp_path / "o" / "s_diagram.png"
    ).is_file()
    meta = json.loads((tmp_path / "o" / "s_diagram.json").read_text())
    assert [p["kind"] for p in meta["points"]] == ["bifurcation"]
    assert abs(meta["points"][0]["value"] / math.pi**2 - 1) < 5e-3


def _const_scene(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[stiffness]\nkind = "constant"\nvalue = 1.0\n[loads]\nforce = 1.0\n')
    return path


def test_cli_diagram_validates_the_measure_first(tmp_path, capsys):
    """A wrong --measure fails before any computation (no CSV left), and the help and the
    error list the same measures (one list: wingopt.forward.diagram.MEASURES)."""
    out = tmp_path / "o"
    rc = main(
        [
            "diagram",
            str(_const_scene(tmp_path)),
            "--parameter",
            "force",
            "--range",
            "5",
            "15",
            "--measure",
            "curvature",
            "--out",
            str(out),
        ]
    )
    err = capsys.readouterr().err
    assert rc == 2 and "curvature" in err and not out.exists()
    assert all(m in err for m in MEASURES)
    assert main(["diagram", "--help"]) == 0
    helptext = " ".join(capsys.readouterr().out.split())
    assert ", ".join(MEASURES) in helptext


def test_cli_diagram_reversed_range_is_a_direction_and_big_n_warns(tmp_path, capsys, monkeypatch):
    for module in ("wingopt.forward.diagram", "wingopt.cli.commands"):  # the CLI holds its own copy
        monkeypatch.setattr(importlib.import_module(module), "SEGMENTS_ADVICE", 20)
    out = tmp_path / "o"
    rc = main(
        [
            "diagram",
            str(_const_scene(tmp_path)),
            "--parameter",
            "force",
            "--range",
            "15",
            "5",
            "--segments",
            "24",
            "--out",
            str(out),
        ]
    )
    said = capsys.readouterr()
    assert rc == 0
    assert "range 15 -> 5: traced over [5, 15], plotted from 15 to 5" in said.out
    assert "far above what a diagram needs" in said.err
    assert "diagram in force" not in said.err  # progress bars only on a terminal
    meta = json.loads((out / "s_diagram.json").read_text())
    assert meta["range"] == [15.0, 5.0]
    assert [p["kind"] for p in meta["points"] if p["kind"] == "bifurcation"] == ["bifurcation"]
    matplotlib.use("Agg")
    d = wingopt.diagram(
        wingopt.Scene(stiffness=wingopt.Stiffness.constant(1.0)), "force", (15, 5), 24
    )
    ax = d.plot()
    lo, hi = ax.get_xlim()
    assert lo > hi and lo >= 15 and hi <= 5  # x runs from start to stop
    same = wingopt.diagram(
        wingopt.Scene(stiffness=wingopt.Stiffness.constant(1.0)), "force", (5, 15), 24
    )
    bif = lambda dd: [p.value for p in dd.points if p.kind == "bifurcation"]
    assert bif(d) == pytest.approx(bif(same), rel=1e-6)


def test_phi0_is_unwrapped_along_a_branch():
    """A branch whose phi(0) passes 180 degrees runs on (no jump of 360 in the plot or CSV)."""
    sh = wingopt.solve(wingopt.Scene(stiffness=wingopt.Stiffness.constant(0.09)), segments=24)
    angles = np.radians([170.0, 178.0, -178.0, -170.0])  # 170, 178, 182, 190 degrees
    shapes = [dataclasses.replace(sh, phi=np.r_[a, sh.phi[1:]]) for a in angles]
    br = Branch(
        values=np.arange(4.0), shapes=tuple(shapes), origin="test", end="test", success=True
    )
    np.testing.assert_allclose(br.measure("phi0"), [170.0, 178.0, 182.0, 190.0])
    assert np.max(np.abs(np.diff(br.measure("phi0")))) < 10
