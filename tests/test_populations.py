"""Population studies: the interval permutation test, the common-profile LPs, their inputs."""

import itertools
import json
import os
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linprog

import wingopt
from wingopt.inverse.envelope import Envelope
from wingopt.results import Status
from wingopt.studies import EnvelopeSet, common_profile, compare_groups, envelope_set
from wingopt.studies.permutation import interval_test, profile_intervals

DATA = Path(__file__).resolve().parent / "data" / "populations_wings.json"


def _set(mid, half, ident=None, s=None):
    n, K = mid.shape
    s = (np.arange(K) + 0.5) / K if s is None else s
    ident = np.ones((n, K), bool) if ident is None else ident
    return EnvelopeSet(
        [f"w{i}" for i in range(n)], s, 1.0 / K, 10 ** (mid - half), 10 ** (mid + half), ident
    )


def _cached():
    wings = json.loads(DATA.read_text())["wings"]
    return wings, EnvelopeSet(
        [f"{w['group']}{w['index']}" for w in wings],
        wings[0]["s"],
        wings[0]["length"],
        np.array([w["lower"] for w in wings]),
        np.array([w["upper"] for w in wings]),
        np.array([w["identified"] for w in wings], bool),
    )


def test_cached_synthetic_wings_find_the_doubled_stretch_and_only_near_it():
    wings, es = _cached()
    truth = np.array([w["truth"] for w in wings])
    lo, hi = es.log_bounds()
    inside = (np.log10(truth) >= lo - 1e-9) & (np.log10(truth) <= hi + 1e-9)
    assert inside[es.identified].mean() > 0.9  # the envelopes hold the truth
    labels = [w["group"] for w in wings]
    c = compare_groups(es, labels, reference="null", profile=False)
    assert c.labels == ("null", "x2") and c.success and c.exact  # C(12, 6) splits enumerated
    hit = np.isin(np.round(c.s, 2), [0.45, 0.55])
    assert c.significant[hit].any()
    far = (c.s < 0.3) | (c.s > 0.7)
    assert not c.significant[far].any()
    k = int(np.argmax(np.where(hit, c.difference, -np.inf)))
    assert c.lower[k] < np.log10(2) + 0.05 and c.upper[k] > np.log10(2) - 0.2
    assert not c.tested[[0, -1]].any()  # the hinge stretches are outside the default window


def test_strict_rule_bounds_every_choice_inside_the_envelopes():
    rng = np.random.default_rng(4)
    mid = rng.normal(0, 0.1, (10, 5))
    mid[5:, 2] += 0.25
    half = rng.uniform(0.01, 0.06, mid.shape)
    b = np.r_[np.zeros(5, bool), np.ones(5, bool)]
    pres = np.ones(mid.shape, bool)
    kw = dict(min_count=3, permutations=300, seed=1)
    strict = interval_test(mid - half, mid + half, pres, b, rule="strict", **kw)
    for _ in range(20):  # any choice of values inside the intervals: a point-valued test
        x = mid + half * rng.uniform(-1, 1, mid.shape)
        point = interval_test(x, x, pres, b, **kw)
        assert np.all(strict["p"] >= point["p"] - 1e-12)
    for rule in ("interval", "strict"):
        r = interval_test(mid - half, mid + half, pres, b, rule=rule, **kw)
        sig = r["p"] <= 0.05
        assert np.all((r["d_lo"][sig] > 0) | (r["d_hi"][sig] < 0))  # one sign for every choice
        assert np.array_equal(sig, (r["lower"] > 0) | (r["upper"] < 0))  # interval <-> p


def test_profile_intervals_are_the_exact_ranges():
    rng = np.random.default_rng(5)
    lo = rng.normal(0, 1, (3, 6))
    hi = lo + rng.uniform(0.0, 0.5, lo.shape)
    pres = rng.uniform(size=lo.shape) > 0.2
    use = np.ones(6, bool)
    for centre in ("weighted", "mean", "median", "midpoint"):
        plo, phi, keep = profile_intervals(lo, hi, pres, use, centre)
        w = np.where(pres, 1.0 / np.maximum(hi - lo, 1e-3), 0.0)
        for _ in range(300):
            x = lo + (hi - lo) * rng.choice([0.0, 1.0, rng.uniform()], lo.shape)
            for i in range(3):
                p = pres[i]
                if p.sum() < 2:
                    continue
                mids = 0.5 * (lo[i, p] + hi[i, p])
                c = {
                    "mean": x[i, p].mean(),
                    "median": np.median(x[i, p]),
                    "weighted": np.sum(w[i, p] * x[i, p]) / w[i, p].sum(),
                    "midpoint": np.sum(w[i, p] * mids) / w[i, p].sum(),
                }[centre]
                v = x[i, p] - c
                assert np.all(v >= plo[i, p] - 1e-9) and np.all(v <= phi[i, p] + 1e-9)
        if centre == "mean":  # the bound is attained: x_k at lo, the others at hi
            i, k = 0, int(np.nonzero(pres[0])[0][0])
            x = np.where(np.arange(6) == k, lo[i], hi[i])[pres[i]]
            assert np.isclose(x[0] - x.mean(), plo[i, k])


@pytest.mark.parametrize("profile", [False, True])
def test_false_positive_rate_of_random_splits_is_at_most_alpha(profile):
    rng = np.random.default_rng(6)
    hits = positive = 0
    for r in range(60):
        mid = rng.normal(0, 0.1, (16, 6))  # shape spread 0.1 decade, envelopes +-0.01
        es = _set(mid, 0.01)
        c = compare_groups(
            es, ["a"] * 8 + ["b"] * 8, profile=profile, permutations=199, seed=r, window=(0, 1)
        )
        hits += bool(c.significant.any())
        positive += bool(np.nanmax(c.statistic) > 0)
    assert hits / 60 <= 0.12  # alpha = 0.05; binomial sd of the rate at 60 repeats ~0.03
    assert positive / 60 > 0.5  # the widths do not swamp the spread: the rate can reach alpha


def test_envelopes_wider_than_the_spread_make_the_interval_rule_conservative_not_wrong():
    # every split leaves some choice inside the envelopes with no difference (U = 0): the
    # interval rule flags nothing, and a flagged stretch always has every choice one-signed
    rng = np.random.default_rng(8)
    for r in range(20):
        mid = rng.normal(0, 0.03, (16, 6))
        wide = compare_groups(_set(mid, 0.1), ["a"] * 8 + ["b"] * 8, permutations=199, seed=r)
        assert not wide.significant.any() and np.nanmax(wide.statistic) == 0.0
        mid[8:, 2] += 0.5
        c = compare_groups(_set(mid, 0.1), ["a"] * 8 + ["b"] * 8, permutations=199, seed=r)
        assert c.significant[2] and np.all(c.statistic[c.significant] > 0)
        assert np.all(c.difference_range[:, c.significant].prod(axis=0) > 0)


def test_missing_is_missing_and_too_few_wings_are_untested():
    mid = np.zeros((8, 4))
    mid[4:, 1] += 1.0
    ident = np.ones((8, 4), bool)
    ident[4:, 1] = [True, True, False, False]  # two of B identify the changed stretch
    c = compare_groups(_set(mid, 0.02, ident), ["a"] * 4 + ["b"] * 4, profile=False, window=(0, 1))
    assert c.counts[1].tolist() == [4, 2, 4, 4] and not c.tested[1] and np.isnan(c.p[1])
    ident[:, :] = False
    c = compare_groups(_set(mid, 0.02, ident), ["a"] * 4 + ["b"] * 4)
    assert not c.success and c.status is Status.UNDETERMINED


def _feasible(lo, hi, pres, profile):
    """Brute-force check (an independent LP per subset): one g (and offsets) inside every box."""
    n, K = lo.shape
    nv = K + (n if profile else 0)
    A, b = [], []
    for i, k in zip(*np.nonzero(pres)):
        row = np.zeros(nv)
        row[k] = 1
        if profile:
            row[K + i] = 1
        A += [row, -row]
        b += [hi[i, k] + 1e-9, -lo[i, k] + 1e-9]
    r = linprog(np.zeros(nv), A_ub=np.array(A), b_ub=b, bounds=[(None, None)] * nv)
    return r.status == 0


@pytest.mark.parametrize("profile", [False, True])
def test_common_profile_against_brute_force(profile):
    rng = np.random.default_rng(7 + profile)
    mid = rng.normal(0, 0.08, (7, 4)) + rng.normal(0, 0.3, (7, 1)) * profile
    es = _set(mid, 0.05)
    cp = common_profile(es, profile=profile)
    lo, hi = es.log_bounds()
    best = max(
        len(sub)
        for r in range(1, 8)
        for sub in itertools.combinations(range(7), r)
        if _feasible(lo[list(sub)], hi[list(sub)], es.identified[list(sub)], profile)
    )
    assert cp.success and len(cp.members) == best
    idx = [es.names.index(m) for m in cp.members]
    assert _feasible(lo[idx], hi[idx], es.identified[idx], profile)
    if not profile:  # closed forms: the widening and the members' band
        assert np.isclose(cp.spread, max(0.0, np.max((lo.max(0) - hi.min(0)) / 2)), atol=1e-7)
        assert np.allclose(cp.band[0], lo[idx].max(0), atol=1e-6)
        assert np.allclose(cp.band[1], hi[idx].min(0), atol=1e-6)
    assert len(cp.departures) == 7 - best and all(d["widening"] > 0 for d in cp.departures)


def test_common_profile_of_one_profile_with_factors_and_of_two():
    g = np.array([-1.2, -1.0, -1.4, -1.5, -1.1])
    rng = np.random.default_rng(8)
    one = g + rng.normal(0, 0.2, (8, 1))
    cp = common_profile(_set(one, 0.03))
    assert cp.fraction == 1.0 and cp.spread == pytest.approx(0.0, abs=1e-7)
    two = one.copy()
    two[4:, 2] += 0.3
    cp = common_profile(_set(two, 0.03))
    assert cp.fraction == 0.5 and {d["s"] for d in cp.departures} == {0.5}
    assert cp.spread > 0.3 / 2 - 0.03 * 2 - 0.3 / 5


def _estimate_with(env, success=True):
    class E:
        band_kind = "envelope"
        envelope = env

    e = E()
    e.success = success
    return e


def test_inputs_are_checked_and_failed_wings_are_missing():
    s = np.array([0.25, 0.75])
    env = Envelope(
        s,
        np.array([1.0, 2.0]),
        np.array([2.0, 3.0]),
        np.array([1.5, 2.5]),
        0.5,
        1e-3,
        1e-3,
        100.0,
        1e-3,
        np.array([True, True]),
        True,
        Status.SUCCESS,
        "",
    )
    es = envelope_set([_estimate_with(env), _estimate_with(env, False)], names=["ok", "bad"])
    assert es.excluded == ("bad",) and es.identified.tolist() == [[True, True], [False, False]]

    class NoBand:
        band_kind = None
        info = {}

    with pytest.raises(ValueError, match="band='envelope'"):
        envelope_set([NoBand()])
    short = Envelope(
        s[:1],
        *(np.array([1.0]),) * 3,
        0.25,
        1e-3,
        1e-3,
        100.0,
        1e-3,
        np.array([True]),
        True,
        Status.SUCCESS,
        "",
    )
    with pytest.raises(ValueError, match="length"):
        envelope_set([env, short])
    with pytest.raises(ValueError, match="one label per wing"):
        compare_groups([env, env], ["a"])
    with pytest.raises(ValueError, match="reference"):
        compare_groups(_set(np.zeros((6, 2)), 0.01), list("aabbcc"))


def _fake_batch(folder, band_kind="envelope"):
    pd = pytest.importorskip("pandas")
    wings, kappa = [], []
    grid = np.linspace(0, 1, 101)
    rng = np.random.default_rng(9)
    for i in range(8):
        name = f"wing{i}.png"
        wings.append({"file": name, "success": True, "status": "SUCCESS", "band_kind": band_kind})
        centres = np.minimum((grid * 10).astype(int), 9)
        level = rng.normal(-1.3, 0.03, 10) + (0.4 if i >= 4 else 0.0) * (np.arange(10) == 5)
        lo, hi = 10 ** (level - 0.02), 10 ** (level + 0.02)
        kappa.append(
            pd.DataFrame(
                {
                    "file": name,
                    "s": grid,
                    "kappa": 10 ** level[centres],
                    "band_lo": lo[centres],
                    "band_hi": hi[centres],
                    "identified": 1.0,
                    "success": True,
                }
            )
        )
    pd.DataFrame(wings).to_csv(os.path.join(folder, "wings.csv"), index=False)
    pd.concat(kappa).to_csv(os.path.join(folder, "kappa.csv"), index=False)
    groups = os.path.join(folder, "groups.csv")
    Path(groups).write_text(
        "file,genotype\n" + "".join(f"wing{i}.png,{'mut' if i >= 4 else 'wt'}\n" for i in range(8))
    )
    return groups


def test_batch_folder_source_and_its_refusal(tmp_path):
    groups = _fake_batch(tmp_path)
    es = envelope_set(str(tmp_path))
    assert es.n == 8 and es.s.size == 10 and es.identified.all()
    from wingopt.batch import read_batch

    res = read_batch(tmp_path)  # a BatchResult in memory, with no folder behind it
    es2 = envelope_set(type(res)(res.wings, res.kappa))
    assert np.array_equal(es2.lower, es.lower) and es2.names == es.names
    c = compare_groups(str(tmp_path), groups, reference="wt", profile=False)
    assert c.labels == ("wt", "mut") and c.significant.tolist()[5] and c.significant.sum() == 1
    other = tmp_path / "plain"
    other.mkdir()
    _fake_batch(other, band_kind="")
    with pytest.raises(ValueError, match="--band envelope"):
        envelope_set(str(other))


def test_plots_are_drawn(tmp_path):
    wings, es = _cached()
    c = compare_groups(es, [w["group"] for w in wings], profile=False)
    fig = c.plot(tmp_path / "c.png")
    assert (tmp_path / "c.png").stat().st_size > 10_000 and len(fig.axes) == 2
    common_profile(es).plot(tmp_path / "p.png")
    assert (tmp_path / "p.png").stat().st_size > 10_000
    assert callable(wingopt.compare_groups) and callable(wingopt.common_profile)


def test_compare_command_writes_csv_json_png_and_refuses_a_batch_without_envelopes(
    tmp_path, capsys
):
    from wingopt.cli import main

    groups = _fake_batch(tmp_path)
    out = tmp_path / "cmp"
    rc = main(
        [
            "compare",
            str(tmp_path),
            "--groups",
            groups,
            "--column",
            "genotype",
            "--reference",
            "wt",
            "--no-profile",
            "--out",
            str(out),
        ]
    )
    assert rc == 0, capsys.readouterr()
    assert sorted(os.listdir(out)) == ["compare.csv", "compare.json", "compare.png"]
    text = (out / "compare.json").read_text()
    assert "NaN" not in text
    doc = json.loads(text)
    sig = [r["s"] for r in doc["comparisons"][0]["stretches"] if r["significant"]]
    assert sig == [0.55] and doc["settings"]["reference"] == "wt"
    plain = tmp_path / "plain"
    plain.mkdir()
    g2 = _fake_batch(plain, band_kind="")
    rc = main(["compare", str(plain), "--groups", g2, "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert rc == 2 and "--band envelope" in err


def test_batch_tables_get_the_group_column(tmp_path):
    pd = pytest.importorskip("pandas")
    from wingopt.studies import label_batch_tables

    groups = _fake_batch(tmp_path)
    assert label_batch_tables(tmp_path, groups) == 8  # no "group" column: the second is used
    assert label_batch_tables(tmp_path, {"wing1": "a", "wing5.png": "b"}) == 2
    k = pd.read_csv(tmp_path / "kappa.csv")
    assert set(k.loc[k["file"] == "wing5.png", "group"]) == {"b"}


def test_populations_problem_on_the_shipped_mosquitoes_and_without_images(tmp_path, monkeypatch):
    from problems import populations

    wings = Path(__file__).resolve().parent / "data" / "wings"
    res = populations.run(folder=wings, out=tmp_path, workers=1)
    assert res["skipped"] is None and res["compare"] is None  # one group: nothing to compare
    assert res["common"]["all wings, profile"].success
    assert len(res["domains"].verdicts) == res["envelopes"].n >= 2
    paths = populations.save(res, tmp_path) + [populations.plot(res, tmp_path)]
    assert all(Path(p).is_file() for p in paths)
    again = populations.run(folder=wings, out=tmp_path, workers=1)  # from the cache
    assert np.array_equal(again["envelopes"].lower, res["envelopes"].lower)
    monkeypatch.setenv("WINGOPT_WINGS", str(tmp_path / "none"))
    with pytest.raises(SystemExit) as exc:
        populations.main(["--out", str(tmp_path / "o")])
    assert exc.value.code == 3


def test_wingopt_batch_groups_option_labels_the_tables(tmp_path, capsys):
    pd = pytest.importorskip("pandas")
    from wingopt.cli import main

    (tmp_path / "in").mkdir()
    (tmp_path / "in" / "fake.png").write_bytes(b"not an image")
    groups = tmp_path / "groups.csv"
    groups.write_text("file,group\nfake.png,wt\n")
    out = tmp_path / "out"
    rc = main(
        [
            "batch",
            str(tmp_path / "in"),
            "--out",
            str(out),
            "--no-qc",
            "--quiet",
            "--groups",
            str(groups),
        ]
    )
    assert rc == 1  # the fake image fails, and says so
    assert pd.read_csv(out / "wings.csv")["group"].tolist() == ["wt"]
    assert "group labels for 1 wings" in capsys.readouterr().out
    rc = main(
        ["batch", str(tmp_path / "in"), "--out", str(out), "--groups", str(tmp_path / "no.csv")]
    )
    assert rc == 2 and "no such file" in capsys.readouterr().err


def test_the_member_search_and_wingopt_compare_write_nothing_stray_to_stdout(tmp_path, capfd):
    import ctypes
    import threading

    from wingopt.cli import main
    from wingopt.studies.common import _quiet_stdout

    libc = ctypes.CDLL(None)
    with _quiet_stdout():  # a C-level line, as HiGHS prints it, is swallowed
        libc.printf(b"HighsMipSolverData::stray\n")
        os.write(1, b"raw\n")
    libc.printf(b"after\n")
    libc.fflush(None)
    assert capfd.readouterr().out == "after\n"  # and fd 1 is back

    def in_thread():
        with _quiet_stdout():
            os.write(1, b"thread\n")  # outside the main thread fd 1 is left alone

    th = threading.Thread(target=in_thread)
    th.start()
    th.join()
    assert capfd.readouterr().out == "thread\n"
    _, es = _cached()
    cp = common_profile(es, profile=False)
    assert cp.success and capfd.readouterr().out == ""
    groups = _fake_batch(tmp_path)
    out = tmp_path / "cmp"
    rc = main(
        ["compare", str(tmp_path), "--groups", groups, "--column", "genotype"] + ["--out", str(out)]
    )
    text = capfd.readouterr().out
    assert rc == 0 and "Highs" not in text and str(out) in text
