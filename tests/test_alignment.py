"""The junction test (wingopt.studies.alignment): calibrated on synthetic wings without veins and
on real wings with their landmarks moved at random; able to find features that are at the
junctions; its bookkeeping checked by hand on a small case."""

import numpy as np
import pytest

from problems import wings_dir
from problems.veins import IDS  # the 14 Drosophila with TPS landmarks
from wingopt.results import Status
from wingopt.studies import alignment as al

WINGS = wings_dir()
TPS = WINGS / "drosophila_mlmorph_tps-example.tps"


def _profile(y, positions=(0.3, 0.5), landmarks=(1, 2), name="w"):
    s = np.linspace(0, 1, y.size)
    ident = (s >= 0.1) & (s <= 0.9)
    return al.WingProfile(name, s, y, ident, landmarks, np.asarray(positions))


def test_extrema_and_statistic_by_hand():
    s = np.linspace(0, 1, 401)
    y = 0.5 * np.cos(2 * np.pi * 4 * s)  # extrema every 1/8
    w = _profile(y, positions=(0.26, 0.51))
    e = w.extrema(0.1)
    # the ones at 1/8 and 7/8 lie 0.025 from the stretch's ends: prominence 0.095 < 0.1
    assert np.allclose(e, np.arange(2, 7) / 8.0, atol=3e-3)
    assert np.allclose(w.extrema(0.05), np.arange(1, 8) / 8.0, atol=3e-3)
    r = al.junction_test([w], nulls=999, seed=0)
    assert r.success and r.status is Status.SUCCESS
    # 0.26 -> 0.25 (0.01), 0.51 -> 0.5 (0.01)
    assert r.per_landmark[1]["observed"] == pytest.approx(0.01, abs=3e-3)
    assert r.observed == pytest.approx(0.01, abs=3e-3)
    # null: positions uniform against extrema 1/8 apart (beyond the outer ones near the
    # stretch's ends the distance grows): the mean lies between 1/32 and twice that
    assert 1 / 32 < r.null_mean < 1 / 16
    # a junction outside the identified stretch is left out
    w2 = _profile(y, positions=(0.05, 0.51))
    r2 = al.junction_test([w2], nulls=99)
    assert r2.n_junctions == 1 and np.isnan(r2.per_landmark[1]["observed"])
    # nothing identified -> UNDETERMINED, not a p-value
    flat = al.WingProfile("f", s, y, np.zeros_like(s, bool), (1,), np.array([0.5]))
    r3 = al.junction_test([flat], nulls=9)
    assert not r3.success and r3.status is Status.UNDETERMINED and np.isnan(r3.p_value)


def test_bad_input():
    s = np.linspace(0, 1, 11)
    with pytest.raises(ValueError, match="s must increase"):
        al.WingProfile("x", s[::-1], s, s > 0.2, (1,), [0.5])
    with pytest.raises(ValueError, match="differ in length"):
        al.WingProfile("x", s, s, s > 0.2, (1, 2), [0.5])
    w = al.WingProfile("x", s, s, s > 0.2, (1,), [0.5])
    with pytest.raises(ValueError, match="statistic must be"):
        al.junction_test([w], statistic="peaks")
    with pytest.raises(ValueError, match="null must be"):
        al.junction_test([w], null="perm")
    with pytest.raises(TypeError, match="WingProfile"):
        al.junction_test([s])


@pytest.fixture(scope="module")
def synthetic():
    # the stand-in identified rule here (no envelope: 5 s less per wing); the calibration does not
    # depend on which rule cuts the stretches, and the problem script runs them with the envelope
    wings = al.synthetic_profiles(7, seed=0, envelope=False)
    assert len(wings) == 7
    return [w for w, _, _ in wings]


@pytest.mark.parametrize("statistic", ["extremum", "slope"])
def test_calibrated_on_synthetic_wings_without_veins(synthetic, statistic):
    # the inferred profiles have features to test against
    # (a wing without any enters no statistic: the test must rest on the others)
    assert sum(w.extrema().size >= 1 for w in synthetic) >= 4
    assert sum(w.extrema().size for w in synthetic) >= 8
    c = al.calibrate(synthetic, trials=400, nulls=199, statistic=statistic, seed=11)
    assert c.success, c.message
    assert 0.02 <= c.rate <= 0.08
    assert all(0.01 <= v <= 0.10 for v in c.landmark_rates.values()), c.landmark_rates


def test_finds_features_that_sit_at_the_junctions(synthetic):
    """Power: the same synthetic profiles with the junctions put on their own extrema."""
    moved = []
    for w in synthetic:
        e = w.extrema()
        if e.size == 0:
            continue
        # the template spacing, shifted so that its first junction sits on an extremum, and
        # every junction moved onto its nearest extremum (what a vein effect would give)
        pos = np.array([e[np.argmin(np.abs(e - p))] for p in w.positions])
        moved.append(
            al.WingProfile(w.name, w.s, w.log_kappa, w.identified, w.landmarks, pos, w.rule)
        )
    r = al.junction_test(moved, nulls=999, seed=3)
    assert r.success and r.p_value < 0.01 and r.observed < 0.2 * r.null_mean


def _real_profiles(ids):
    from wingopt.imaging.margin import load_margin
    from wingopt.imaging.smoothing import IMAGE_MIN_WIDTH
    from wingopt.inverse import infer_stiffness
    from wingopt.inverse.junctions import junction_table
    from wingopt.io.tps import LandmarkHinge, find_record, read_tps, to_pixels

    if not TPS.is_file():
        pytest.skip(f"{TPS} not found (set WINGOPT_WINGS)")
    recs = read_tps(TPS)
    out = []
    for i in ids:
        p = WINGS / f"drosophila_mlmorph_{i}.jpg"
        if not p.is_file():
            pytest.skip(f"{p.name} not in {WINGS}")
        pts, info = load_margin(str(p), LandmarkHinge(str(TPS), (6, 12)))
        est = infer_stiffness(pts, min_width=IMAGE_MIN_WIDTH, band="envelope")  # identified
        assert est.success
        lm = to_pixels(find_record(recs, str(p)).landmarks, info["image"].shape[0])
        rows = junction_table(pts, est, lm, (1, 2, 3, 4))
        out.append(al.WingProfile.from_estimate(est, [r[3] for r in rows], [r[0] for r in rows], i))
    return out


def test_calibrated_on_real_wings_with_landmarks_moved():
    wings = _real_profiles(("63001", "63025", "63050"))
    for statistic in ("extremum", "slope"):
        c = al.calibrate(wings, trials=300, nulls=199, statistic=statistic, seed=7)
        assert c.success, c.message


@pytest.mark.slow
def test_calibrated_on_all_real_wings_and_more_synthetic():
    real = _real_profiles(IDS)
    syn = [w for w, _, _ in al.synthetic_profiles(20, seed=4, envelope=False)]
    for wings in (real, syn):
        for statistic in ("extremum", "slope"):
            c = al.calibrate(wings, trials=1000, nulls=199, statistic=statistic, seed=9)
            assert c.success, c.message


@pytest.mark.slow
def test_calibrated_with_fixed_junctions_on_independent_synthetic_wings():
    """The other null: junctions fixed at the Drosophila template, kappa random: one test per
    synthetic wing (at least 200 with a defined p, each inferred), the fraction of p <= 0.05.
    A wing whose profile has no extremum on its stretch has no p (about 7 % of them)."""
    wings = [w for w, _, _ in al.synthetic_profiles(225, seed=21, envelope=False)]  # stand-in rule
    ps = np.array([al.junction_test([w], nulls=199, seed=k).p_value for k, w in enumerate(wings)])
    ps = ps[np.isfinite(ps)][:200]
    assert ps.size == 200
    assert 0.02 <= np.mean(ps <= 0.05) <= 0.08


def test_a_wing_that_cannot_be_shifted_is_left_out():
    """A wing whose identified stretch is shorter than its junctions' span has no null: it must
    not enter the observed statistic either (it would bias the test), and it is named."""
    s = np.linspace(0, 1, 401)
    y = 0.5 * np.cos(2 * np.pi * 4 * s)
    good = _profile(y, positions=(0.26, 0.51), name="good")
    short = al.WingProfile("short", s, y, (s >= 0.45) & (s <= 0.55), (1, 2), np.array([0.3, 0.5]))
    r = al.junction_test([good, short], nulls=199)
    alone = al.junction_test([good], nulls=199)
    assert r.n_wings == 1 and r.n_junctions == 2 and "short" in r.message
    assert r.observed == alone.observed
