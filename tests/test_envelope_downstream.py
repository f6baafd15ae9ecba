"""The envelope downstream: CLI and batch columns, the certified-feature rule."""

import glob
import json
import os
from types import SimpleNamespace

import numpy as np
import pytest

from wingopt.inverse.features import band_columns, certified_peaks, certified_valleys

MOSQUITO = sorted(glob.glob(os.path.join(os.path.dirname(__file__), "data", "wings", "*.png")))


def _env(lower, upper):
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    n = lower.size
    return SimpleNamespace(
        lower=lower,
        upper=upper,
        s=(np.arange(n) + 0.5) / n,
        length=1.0 / n,
        identified=np.ones(n, bool),
    )


# ------------------------------------------------------------------------------ the peak rule
def test_one_certified_peak_needs_lower_uppers_on_both_sides():
    #                 0    1    2    3    4
    env = _env([1, 1, 5, 1, 1], [2, 2, 9, 2, 2])
    assert certified_peaks(env) == [2]
    # the upper bound on one side reaches the peak's lower bound: a monotone member fits
    assert certified_peaks(_env([1, 1, 5, 1, 1], [2, 2, 9, 6, 6])) == []
    # a peak at an end stretch is never certified (nothing beyond it)
    assert certified_peaks(_env([5, 1, 1], [9, 2, 2])) == []


def test_two_peaks_count_twice_only_with_a_certified_valley():
    lo = [1, 5, 1, 6, 1]
    assert certified_peaks(_env(lo, [2, 9, 2, 9, 2])) == [1, 3]
    assert certified_valleys(_env(lo, [2, 9, 2, 9, 2])) == [2]
    # the valley's upper bound above the lower peak's lower bound: one plateau may span both
    one = _env(lo, [2, 9, 5.5, 9, 2])
    assert certified_peaks(one) == [3]  # the stretch of the higher lower bound stands for it
    assert certified_valleys(one) == []
    # a wide envelope everywhere certifies nothing
    assert certified_peaks(_env([1] * 6, [100] * 6)) == []


def test_the_count_is_what_every_member_shows():
    """Random members inside a two-peak envelope (piecewise constant K_l) all have >= 2 maxima."""
    lo = np.array([1, 1, 6, 7, 1, 0.5, 5, 1, 1.0])
    hi = np.array([3, 3, 9, 9, 4, 2.0, 8, 3, 2.0])
    env = _env(lo, hi)
    assert len(certified_peaks(env)) == 2
    rng = np.random.default_rng(0)
    for _ in range(200):
        k = np.exp(rng.uniform(np.log(lo), np.log(hi)))
        maxima = sum(1 for i in range(1, k.size - 1) if k[i] > k[i - 1] and k[i] >= k[i + 1])
        assert maxima >= 2


def test_a_separation_thinner_than_the_margin_is_not_counted():
    env = _env(
        [1, 1, 1.2, 1, 1], [1.1, 1.1, 9, 1.1, 1.1]
    )  # 0.04 decade between upper[j] and lower[i]
    assert certified_peaks(env, margin=0) == [2]
    assert certified_peaks(env) == []  # the default 0.1 decade
    with pytest.raises(ValueError, match="margin"):
        certified_peaks(env, margin=-1)


def test_bad_envelopes_are_refused():
    with pytest.raises(TypeError, match="env"):
        certified_peaks(np.ones(3))
    with pytest.raises(ValueError, match="lower <= upper"):
        certified_peaks(_env([2, 2, 2], [1, 3, 3]))


def test_band_columns_without_and_with_a_bootstrap_band():
    s = np.linspace(0, 1, 5)
    est = SimpleNamespace(s=s, band=None, band_kind=None, info={})
    assert all(np.isnan(c).all() for c in band_columns(est, s))
    est = SimpleNamespace(s=s, band=np.vstack([s, s + 1]), band_kind="bootstrap", info={})
    lo, hi, ident = band_columns(est, [0.5])
    assert lo[0] == 0.5 and hi[0] == 1.5 and np.isnan(ident[0])


# ------------------------------------------------------------------------------ CLI and batch
def test_band_request_takes_envelope():
    import argparse

    from wingopt.cli.args import band_request

    assert band_request("envelope") == "envelope" and band_request("7") == 7
    with pytest.raises(argparse.ArgumentTypeError, match="envelope"):
        band_request("envelop")


@pytest.fixture(scope="module")
def infer_env(tmp_path_factory):
    if not MOSQUITO:
        pytest.skip("no shipped mosquito image")
    from wingopt.cli.infer import infer_main

    out = tmp_path_factory.mktemp("infer_env")
    code = infer_main([MOSQUITO[0], "--out", str(out)])  # the envelope is the default
    return code, out


def test_infer_writes_the_envelope(infer_env):
    pd = pytest.importorskip("pandas")
    code, out = infer_env
    assert code == 0
    k = pd.read_csv(out / "kappa.csv")
    assert list(k.columns) == [
        "s",
        "kappa",
        "band_lo",
        "band_hi",
        "identified",
        "kappa_input",
    ]
    text = (out / "summary.json").read_text()
    assert "NaN" not in text
    summ = json.loads(text)
    env = summ["envelope"]
    assert summ["band_kind"] == "envelope" and env["length"] == pytest.approx(0.1)
    # each s carries its stretch's bounds and mask (independently: the stretch of s is the one
    # whose [c - l/2, c + l/2] holds it)
    c = np.asarray(env["s"])
    i = np.clip(np.floor(k["s"].to_numpy() / env["length"]).astype(int), 0, c.size - 1)
    inside = np.abs(k["s"].to_numpy() - c[i]) < 0.5 * env["length"] - 1e-9  # away from the edges
    assert np.allclose(k["band_lo"].to_numpy()[inside], np.asarray(env["lower"])[i][inside])
    assert np.allclose(k["band_hi"].to_numpy()[inside], np.asarray(env["upper"])[i][inside])
    assert np.array_equal(
        k["identified"].to_numpy()[inside], np.asarray(env["identified"], float)[i][inside]
    )
    assert (k["band_lo"] <= k["band_hi"]).all()
    assert 0 < env["identified_fraction"] <= 1
    assert (out / "kappa.png").stat().st_size > 10000


def test_infer_with_band_none_has_empty_band_columns(tmp_path):
    pd = pytest.importorskip("pandas")
    import wingopt
    from wingopt.cli.infer import infer_main
    from wingopt.studies import synthetic_margin

    xy, _ = synthetic_margin(wingopt.profiles.asymmetric_bump(), points=300)
    np.savetxt(tmp_path / "m.csv", xy, delimiter=",", header="x,y", comments="")
    assert (
        infer_main([str(tmp_path / "m.csv"), "--band", "none", "--out", str(tmp_path / "o")]) == 0
    )
    k = pd.read_csv(tmp_path / "o" / "kappa.csv")
    assert list(k.columns)[:5] == ["s", "kappa", "band_lo", "band_hi", "identified"]
    assert k[["band_lo", "band_hi", "identified"]].isna().all().all()
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["envelope"] is None
    # an envelope for a method without one: exit 2 and the reason, before any fit
    assert (
        infer_main(
            [
                str(tmp_path / "m.csv"),
                "--band",
                "envelope",
                "--method",
                "lsq",
                "--out",
                str(tmp_path / "o2"),
            ]
        )
        == 2
    )
    # absurd band requests are refused before any work
    for bad in ("1", "-3", "100000", "envelop"):
        with pytest.raises(SystemExit):
            infer_main([str(tmp_path / "m.csv"), "--band", bad, "--out", str(tmp_path / "o3")])
    assert not (tmp_path / "o3").exists()


def test_batch_envelope_columns_and_resume(tmp_path):
    pd = pytest.importorskip("pandas")
    if not MOSQUITO:
        pytest.skip("no shipped mosquito image")
    from wingopt import batch
    from wingopt.cli.batch import batch_main

    out = tmp_path / "out"
    assert (
        batch_main([MOSQUITO[0], "--out", str(out), "--quiet", "--no-qc"]) == 0  # the default
    )
    wings, kappa = pd.read_csv(out / "wings.csv"), pd.read_csv(out / "kappa.csv")
    assert wings.loc[0, "band_kind"] == "envelope" and 0 < wings.loc[0, "identified_fraction"] <= 1
    assert {"band_lo", "band_hi", "identified"} <= set(kappa.columns)
    assert set(np.unique(kappa["identified"])) <= {0.0, 1.0}
    assert kappa["identified"].mean() == pytest.approx(
        wings.loc[0, "identified_fraction"], abs=0.06
    )
    assert (kappa["band_lo"] <= kappa["kappa"] * 10).all() and (
        kappa["band_lo"] <= kappa["band_hi"]
    ).all()
    rec = glob.glob(str(out / "records" / "*.json"))
    assert rec and "NaN" not in open(rec[0]).read()
    again = batch.infer_many(
        [MOSQUITO[0]], out=out, progress=False, params=batch.BatchParams(band="envelope", qc=False)
    )
    assert again.skipped == 1
    pd.testing.assert_frame_equal(again.kappa, kappa, check_dtype=False)
    with pytest.raises(
        ValueError, match="envelope"
    ):  # no envelope for another method, before any wing
        batch.BatchParams(band="envelope", method="lsq")
    with pytest.raises(ValueError, match="band"):  # another band: not this folder's run
        batch.infer_many(
            [MOSQUITO[0]], out=out, progress=False, params=batch.BatchParams(band=0, qc=False)
        )


# ------------------------------------------------------------------------------ Fig. 9's threshold
def test_tension_threshold_range_against_a_pressure_sweep():
    """The threshold of each member at the envelope's bounds, against a brute-force sweep of the
    first integral kappa(s; P) phi' = -y + P Q / d at fixed shape (moment_balance)."""
    from wingopt.imaging.smoothing import smooth_margin
    from wingopt.inverse.moment import moment_balance
    from wingopt.inverse.pressure import tension_threshold_range

    # a shallow circular arc, clockwise over the chord, leaving the hinges at 30 deg to it: inside
    # the circle on the chord (Q < 0), where tension lowers kappa
    a = np.linspace(np.pi / 2 + np.pi / 6, np.pi / 2 - np.pi / 6, 600)
    xy = np.column_stack([np.cos(a), np.sin(a) - np.sin(np.pi / 3)])
    xy[:, 1] *= 1 + 0.3 * np.sin(a - np.pi / 3) ** 2  # not symmetric: kappa = y R is not
    geom = smooth_margin(xy, smoothing=0.02)
    d = geom.x[-1]
    N0, _ = moment_balance(geom, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = N0 / geom.dphi
    inner = slice(3, -3)
    s, k = geom.s[inner], kappa[inner]
    n = 10
    c = (np.arange(n) + 0.5) / n
    from wingopt.inverse.envelope import harmonic_mean

    est = harmonic_mean(s, k, c, 1.0 / n)
    env = SimpleNamespace(
        s=c,
        lower=est / 3,
        upper=est * 2,
        estimate=est,
        identified=np.ones(n, bool),
        length=1.0 / n,
        stretch_of=lambda q: np.clip(np.floor(np.asarray(q) * n), 0, n - 1).astype(int),
    )
    r = tension_threshold_range(geom, env, s, k)
    assert r["T_upper"] < r["T_estimate"] < r["T_lower"] < 0
    # brute force: the first P < 0 at which a member's kappa(P) = (N(P) / phi') scaled turns negative
    k0 = np.interp(geom.s, s, k)
    for key, scale in (("lower", 1 / 3), ("upper", 2.0), ("estimate", 1.0)):
        member = k0 * scale
        Ps = np.linspace(0, 3 * r[f"T_{key}"], 3001)
        first = None
        for P in Ps[1:]:
            with np.errstate(divide="ignore", invalid="ignore"):
                shift = (moment_balance(geom, P / d)[0] - N0) / geom.dphi
            kp = (member + shift)[3:-3]
            if np.any(kp < 0):
                first = P
                break
        assert first is not None and first == pytest.approx(
            r[f"T_{key}"], rel=2e-3, abs=2e-3 * abs(Ps[-1])
        )
    with pytest.raises(TypeError, match="env"):
        tension_threshold_range(geom, object(), s, k)


# ------------------------------------------------------------------------------ the morphospace
def _long_table(half_width_decades, n_wings=12, seed=1, unidentified=None):
    """A batch kappa table with envelopes: K_l along one axis v1 (strong) and one v2 (weak), piecewise
    constant on the 10 stretches; the envelope +- ``half_width_decades`` around each."""
    pd = pytest.importorskip("pandas")
    rng = np.random.default_rng(seed)
    c = (np.arange(10) + 0.5) / 10
    v1 = np.cos(np.pi * c)
    v1 /= np.linalg.norm(v1)
    v2 = np.sin(2 * np.pi * c)
    v2 /= np.linalg.norm(v2)
    grid = np.linspace(0, 1, 101)
    stretch = np.clip(np.floor(grid * 10), 0, 9).astype(int)
    parts, Ks = [], []
    for w in range(n_wings):
        logK = np.log(0.1) + rng.normal(0, 1.0) * v1 + rng.normal(0, 0.3) * v2
        Ks.append(logK)
        lk = logK[stretch]
        ident = np.ones(101)
        if unidentified is not None and w == 0:
            ident[stretch == unidentified] = 0.0
        hw = half_width_decades * np.log(10)
        parts.append(
            pd.DataFrame(
                {
                    "file": f"w{w}",
                    "s": grid,
                    "kappa": np.exp(lk),
                    "band_lo": np.exp(lk - hw),
                    "band_hi": np.exp(lk + hw),
                    "identified": ident,
                    "success": True,
                }
            )
        )
    return pd.concat(parts, ignore_index=True), v1, np.array(Ks)


def test_envelope_morphospace_keeps_identified_stretches_and_finds_the_axis():
    from wingopt.studies.morphospace import envelope_morphospace

    table, v1, _ = _long_table(0.05, unidentified=3)
    ms = envelope_morphospace(table)
    assert ms.n == 12 and not ms.kept[3] and ms.kept.sum() == 9
    assert np.allclose(ms.s, np.delete((np.arange(10) + 0.5) / 10, 3))
    # PC 1 along v1 on the kept stretches (K_l of a profile constant on each stretch is that constant,
    # up to the log-linear ramps at the stretch edges)
    u = np.delete(v1, 3)
    assert abs(ms.components[0] @ u) / np.linalg.norm(u) > 0.95
    assert np.all(ms.lower <= ms.K) and np.all(ms.K <= ms.upper)
    with pytest.raises(ValueError, match="band='envelope'"):
        envelope_morphospace(table.drop(columns="identified"))


def test_pcs_survive_tight_envelopes_and_not_wide_ones():
    from wingopt.studies.morphospace import envelope_morphospace, resample_pcs

    tight = resample_pcs(envelope_morphospace(_long_table(0.02)[0]), draws=200)
    assert tight.match[0] > 0.95 and 1 in tight.surviving
    wide = resample_pcs(envelope_morphospace(_long_table(1.5)[0]), draws=200)
    assert wide.match[0] < 0.5 and wide.surviving == []
    # the weak axis (sd 0.3 in log) survives tight bounds only
    assert tight.match[1] > wide.match[1]
    with pytest.raises(TypeError, match="EnvelopeMorphospace"):
        resample_pcs(object())


# ------------------------------------------------------------------------------ Fig. 8: N and 2N
def _certified_counts(paths, segments):
    from problems.fig8_inference import infer_wing

    out = {}
    for p in paths:
        w = infer_wing(p, segments)
        assert w["envelope"] is not None, w["estimates"]["shape"].message
        out[os.path.basename(p)] = len(certified_peaks(w["envelope"]))
    return out


def test_fig8_certified_counts_agree_at_n_and_2n_on_a_shipped_mosquito():
    if not MOSQUITO:
        pytest.skip("no shipped mosquito image")
    paths = MOSQUITO[:1]
    assert _certified_counts(paths, 120) == _certified_counts(paths, 240)


@pytest.mark.slow
def test_fig8_certified_counts_agree_at_n_and_2n_on_the_shared_drosophila():
    from problems.fig8_inference import wing_files

    paths = [str(p) for p in wing_files(names=["drosophila"])]
    if not paths:
        pytest.skip("shared wing images not found (set WINGOPT_WINGS)")
    assert _certified_counts(paths, 120) == _certified_counts(paths, 240)
