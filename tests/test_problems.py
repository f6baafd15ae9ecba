"""Problem scripts at reduced resolution: the facts the paper states, and a reference check per series."""

import importlib
import json
from pathlib import Path

import numpy as np
import pytest

from wingopt import cli
from wingopt.references import elliptic_alpha_for_force, elliptic_uniform, shoot


def load(name):
    return importlib.import_module(f"problems.{name}")


def shooting_distance(shape, kappa, force=1.0) -> float:
    """max |r - r_ref| over the nodes against an independent shooting of the same wing (L = 1)."""
    ref = shoot(kappa, force=force, phi0_hint=float(shape.phi[0]))
    assert ref.success, ref.message
    x, y, _ = ref.sample(np.asarray(shape.s) / shape.s[-1])
    return float(np.max(np.hypot(shape.x - x, shape.y - y)))


def test_fig2b_matches_elliptic_closed_form(tmp_path):
    mod = load("fig2b_elastica")
    res = mod.run(segments=120, force_ratios=(1.05, 1.5, 2.0))
    for r in res["rows"]:
        assert r["branch"] == "wing" and r["stable"]
        assert abs(r["chord"] - r["chord_exact"]) < 2e-4
        assert abs(r["y_max"] - r["y_max_exact"]) < 2e-4
        assert r["shape_error"] < 5e-4
    # notes table: alpha = 90 deg -> F/F_cr = 1.393204, x(1) = 0.456947, y_max = 0.381380
    phi0 = elliptic_alpha_for_force(1.393204, 1.0 / np.pi**2)
    ex = elliptic_uniform(phi0, kappa=1.0 / np.pi**2)
    assert abs(np.degrees(phi0) - 90) < 1e-3
    assert abs(ex.chord - 0.456947) < 1e-5 and abs(ex.y_max - 0.381380) < 1e-5
    png = mod.plot(res, tmp_path)
    assert png.stat().st_size > 1000


def test_fig2c_series_and_shooting_reference():
    mod = load("fig2c_nonuniform")
    res = mod.run(segments=120, forces=(0.6, 0.8, 1.0), check=True)
    assert all(r["branch"] == "wing" and r["stable"] for r in res["rows"])
    chords = [r["chord"] for r in res["rows"]]
    assert np.all(np.diff(chords) < 0)  # higher F pinches the ends closer
    assert res["reference_error"] < 1e-3  # N = 120, O(N^-2)
    assert max(r["first_integral_residual"] for r in res["rows"]) < 1e-8


def test_fig4b_pressure_area_monotone():
    mod = load("fig4b_pressure")
    res = mod.run(segments=80, pressures=(-0.4, 0.0, 1.0, 2.0))
    area = [r["area"] for r in res["rows"]]
    assert np.all(np.diff(area) > 0)  # p > 0 increases A
    assert all(r["converged"] for r in res["rows"])
    assert max(r["first_integral_residual"] for r in res["rows"]) < 1e-8
    # the p = 0 member is the pinned-pinned wing clamped at its own end angle
    i0 = list(res["pressures"]).index(0.0)
    assert abs(res["shapes"][i0].chord - res["base"].chord) < 1e-3  # end-angle node extrapolation


@pytest.fixture(scope="module")
def fig5():
    return load("fig5_case_study").run(segments=200, check=True)


def test_fig5a_mirror_symmetric(fig5):
    a = fig5["cases"]["a"]
    assert a["shape"].stable and not a["shape"].self_intersecting and a["shape"].chord > 0
    assert a["mirror_error"] < 1e-6
    assert abs(a["tip"]["s"] - 0.5) < 0.01


def test_fig5b_tip_follows_shift_and_bulge_at_soft_region(fig5):
    a, b = fig5["cases"]["a"], fig5["cases"]["b"]
    assert b["tip"]["s"] < a["tip"]["s"] - 0.05  # peaks shifted anteriorly -> tip moves anteriorly
    assert b["mirror_error"] > 0.05
    bulge = b["bulge"]
    assert bulge["prominence"] > 1.0
    k = b["stiffness"]
    assert bulge["s"] > b["soft_start"] - 0.01  # behind the second peak ...
    assert k(np.array([bulge["s"]]))[0] < 0.5 * k(np.array([0.65]))[0]  # ... in the soft region
    assert a["bulge"]["prominence"] == 0.0  # the symmetric wing has none


def test_fig5c_longer_tail_smaller_bulge(fig5):
    b, c = fig5["cases"]["b"], fig5["cases"]["c"]
    assert c["bulge"]["prominence"] < 0.5 * b["bulge"]["prominence"]
    assert abs(c["tip"]["s"] - b["tip"]["s"]) < 0.05


def test_fig5_shooting_reference(fig5):
    for c in fig5["cases"].values():
        assert c["reference_error"] < 1e-3


def test_fig6_species_wings():
    mod = load("fig6_species")
    res = mod.run(segments=150, check=False)
    sp = res["species"]
    assert len(sp) == 5
    for key, c in sp.items():
        sh = c["shape"]
        assert sh.branch == "wing" and sh.stable and not sh.self_intersecting and sh.chord > 0, key
        assert max(sh.residuals["first_integral"], 0) < 1e-8
    # Eustheniidae: the most elongated and nearly symmetric outline
    ratio = {k: c["shape"].max_height / c["width"] for k, c in sp.items()}
    assert max(ratio, key=ratio.get) == "eustheniidae"
    assert sp["eustheniidae"]["mirror_error"] < 0.1
    # one reference point for the series
    k = sp["zygaenidae"]
    assert shooting_distance(k["shape"], k["stiffness"]) < 2e-3


def test_fig7_buckled_inflections():
    mod = load("fig7_buckled")
    res = mod.run(segments=100)
    a, b, c = (res["cases"][k] for k in "abc")
    assert a["inflections"][0] == 0 and a["inflections"][-1] >= 1  # tension buckles
    assert a["areas"][-1] > 0
    assert b["inflections"][-1] >= 1 and b["areas"][-1] < 0  # p > 0, counter-clockwise side
    assert all(n == 0 for n in c["inflections"])  # outward pressure only inflates
    assert np.all(np.diff(c["forces"]) > 0)
    for case in (a, b, c):
        assert all(sh.success for sh in case["shapes"])
        assert max(sh.residuals["first_integral"] for sh in case["shapes"]) < 1e-8


def test_sec23_fixed_area():
    mod = load("sec23_fixed_area")
    res = mod.run(segments=120, factors=(1.0, 1.2, 1.4), area=0.1)
    for r, rs in zip(res["rows"], res["rescaled"]):
        assert abs(r["area"] - 0.1) < 1e-12 and abs(rs.area - 0.1) < 1e-12
        lam = np.sqrt(0.1 / r["area_nondim"])
        assert abs(r["length"] - lam) < 1e-9
        assert r["force"] == 1.0
    # the series reference point: the nondimensional c = 1 member against shooting
    sh = res["series"].shapes[0]
    assert shooting_distance(sh, res["stiffness"]) < 1e-3


def _wings_or_skip():
    from problems.fig8_inference import wing_files, wings_dir

    if not wing_files():
        pytest.skip(f"shared wing images not found at {wings_dir()} (set WINGOPT_WINGS)")


def test_fig8_inference_small():
    _wings_or_skip()
    mod = load("fig8_inference")
    res = mod.run(names=["63012", "cx_pipiens", "Mecoptera"], workers=1)
    assert len(res["wings"]) == 3
    for w in res["wings"]:
        assert all(np.all(np.isfinite(w["kappa"][m])) for m in ("shape", "paper"))
        for est in w["estimates"].values():
            if est.success:
                assert est.rebuild_error <= 0.02
    table = mod.rows(res)
    assert {r["image"] for r in table} == {w["name"] for w in res["wings"]}
    assert len(table) == 2 * len(res["wings"])


def test_fig9_tension_threshold():
    _wings_or_skip()
    res = load("fig9_tension").run()
    if res["skipped"]:
        pytest.skip(res["skipped"])
    t = res["curves"]["fit"]["threshold"]
    assert np.isfinite(t["T"]) and t["T"] < 0 and np.isfinite(t["s"])
    assert t["kappa_before"] >= 0 > t["kappa_after"]
    g = res["curves"]["fit"]["G_region"]
    assert g["s_end_anterior"] > 0 or g["s_start_posterior"] < 1  # G < 0 next to a hinge
    assert res["orientation_check"] < 1e-8
    # the threshold over the envelope: the estimate's between the members at the bounds
    er = res["envelope_range"]["all"]
    assert er["T_upper"] <= er["T_estimate"] <= er["T_lower"] < 0
    row = [r for r in load("fig9_tension").rows(res) if r["curve"] == "fit"][0]
    assert row["envelope_all_T_lower"] == er["T_lower"] and row["envelope_length"] == pytest.approx(
        0.1
    )


def test_fig7_load_control_two_inflections():
    r = load("fig7_buckled").load_control(segments=100, pressures=(-8.0,))[0]
    assert len(r["shoot_inflections"]) == 2 and r["shoot_area"] > 0
    assert r["shoot_inflections"][0] < 0.1 and r["shoot_inflections"][1] > 0.9


SCENES = sorted((Path(__file__).resolve().parents[1] / "problems" / "scenes").glob("*.toml"))


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_every_shipped_scene_solves(path, tmp_path):
    """``wingopt solve`` on every shipped scene file exits 0, and each shape it writes is a wing."""
    assert cli.main(["solve", str(path), "--out", str(tmp_path), "--quiet"]) == 0
    meta = json.loads(next(tmp_path.glob("*.json")).read_text())
    entries = meta.get("shapes", [meta])
    assert entries and all(
        m["success"] and m["branch"] == "wing" and m["area"] > 0 for m in entries
    ), [(m["status"], m["branch"]) for m in entries]
