"""wingopt batch: one row per input, isolation, resume, TPS in and out, dask, morphospace."""

import os

import numpy as np
import pytest

pd = pytest.importorskip("pandas")

import wingopt  # noqa: E402
from wingopt import batch  # noqa: E402
from wingopt.io import morphometrics as mm  # noqa: E402
from wingopt.io.tps import TpsRecord, read_tps, write_tps  # noqa: E402
from wingopt.results import Status  # noqa: E402

VOLATILE = ["time", "fit_time", "worker", "qc"]


@pytest.fixture(scope="module")
def margin():
    from wingopt.studies import synthetic_margin

    xy, _ = synthetic_margin(wingopt.profiles.asymmetric_bump(), points=400)
    return xy


def _folder(path, margin):
    path.mkdir()
    np.savetxt(path / "syn_a.csv", margin, delimiter=",", header="x,y", comments="")
    rot = np.array([[0.6, -0.8], [0.8, 0.6]])
    np.savetxt(path / "syn_b.csv", 250 * margin @ rot.T + [40, 70], delimiter=",")
    (path / "corrupt.jpg").write_bytes(b"\xff\xd8\xff\xe0 not really a jpeg" * 20)
    (path / "empty.csv").write_text("")
    line = np.column_stack([np.linspace(0, 1, 60), np.zeros(60)])
    np.savetxt(path / "line.csv", line, delimiter=",")
    return path


@pytest.fixture(scope="module")
def run(tmp_path_factory, margin):
    base = tmp_path_factory.mktemp("batch")
    inp = _folder(base / "in", margin)
    out = base / "out"
    result = batch.infer_many([inp], out=out, progress=False)
    return inp, out, result.wings


def test_one_row_per_input_failures_with_reasons(run):
    inp, out, wings = run
    assert sorted(wings["file"]) == sorted(os.listdir(inp))
    by = wings.set_index("file")
    assert by.loc["syn_a.csv", "id"] == "syn_a"
    assert by.loc["syn_a.csv", "success"] and by.loc["syn_b.csv", "success"]
    assert by.loc["syn_a.csv", "rebuild_error"] < 0.005
    # the rotated, scaled copy: the same kappa; length in its own units
    assert by.loc["syn_b.csv", "length"] == pytest.approx(
        250 * by.loc["syn_a.csv", "length"], rel=1e-3
    )
    assert (
        by.loc["corrupt.jpg", "status"] == "INVALID_INPUT"
        and "image" in by.loc["corrupt.jpg", "message"]
    )
    assert (
        by.loc["empty.csv", "status"] == "INVALID_INPUT"
        and "empty" in by.loc["empty.csv", "message"]
    )
    assert (
        by.loc["line.csv", "status"] == "UNDETERMINED"
        and "straight" in by.loc["line.csv", "message"]
    )
    assert not wings.loc[~wings["success"], "message"].isna().any()
    for c in (
        "file",
        "id",
        "success",
        "status",
        "message",
        "rebuild_error",
        "length",
        "chord",
        "hinge_rule",
        "pressure_lo",
        "pressure_hi",
        "time",
    ):
        assert c in wings.columns
    assert by.loc["syn_a.csv", "pressure_hi"] > 0 and by.loc["syn_a.csv", "pressure_lo"] < 0
    # files: tables, a QC figure per wing (FAILED titles are drawn; the file exists), overview
    disk = pd.read_csv(out / "wings.csv")
    assert len(disk) == 5 and list(disk.columns) == batch.WING_COLUMNS
    for q in disk["qc"]:
        assert (out / q).stat().st_size > 2000
    assert (out / "overview.png").stat().st_size > 5000
    kappa = pd.read_csv(out / "kappa.csv")
    assert set(kappa["file"]) == {"syn_a.csv", "syn_b.csv"}
    assert (kappa.groupby("file").size() == 101).all()
    ka = kappa[kappa["file"] == "syn_a.csv"]["kappa"].to_numpy()
    kb = kappa[kappa["file"] == "syn_b.csv"]["kappa"].to_numpy()
    assert np.max(np.abs(ka - kb)[5:-5]) < 0.05 * ka.max()
    assert (out / "rebuilt.tps").exists()


def test_the_batch_result_holds_both_tables_and_judges_itself(run):
    """infer_many's BatchResult (here read back by read_batch): the wings and kappa tables, and
    success only when every wing succeeded, with the failures counted by status."""
    inp, out, wings = run
    res = batch.read_batch(out)
    assert isinstance(res, batch.BatchResult) and res.out == str(out) and res.skipped == 5
    pd.testing.assert_frame_equal(res.kappa, pd.read_csv(out / "kappa.csv"))
    assert list(res.wings["file"]) == list(wings["file"]) and res.junctions is None
    assert not res.success and res.status is Status.ITEMS_FAILED and res.failed == 3
    assert res.message.startswith("3 of 5 wings failed (") and "INVALID_INPUT 2" in res.message
    assert "UNDETERMINED 1" in res.message
    ok = batch.BatchResult.of(res.wings[res.wings["success"]], res.kappa)
    assert ok.success and ok.status is Status.SUCCESS and ok.message == "all 2 wings succeeded"
    ms = wingopt.morphospace(res)  # the kappa of the two wings that succeeded
    assert sorted(ms.files) == ["syn_a.csv", "syn_b.csv"]
    with pytest.raises(ValueError, match="wings table has no kappa"):
        wingopt.morphospace(res.wings)


def test_resume_skips_done_rows_and_checks_parameters(run):
    inp, out, wings = run
    records = sorted((out / "records").glob("*.json"))
    stamps = [p.stat().st_mtime_ns for p in records]
    again = batch.infer_many([inp], out=out, progress=False)
    assert again.skipped == 5
    # a wing that ran again would have rewritten its record
    assert sorted((out / "records").glob("*.json")) == records
    assert [p.stat().st_mtime_ns for p in records] == stamps
    pd.testing.assert_frame_equal(again.wings.drop(columns=VOLATILE), wings.drop(columns=VOLATILE))
    with pytest.raises(ValueError, match="other parameters.*pressure"):
        batch.infer_many([inp], out=out, pressure=0.1, progress=False)


def test_resume_reruns_changed_inputs(tmp_path, margin):
    """A replaced file is rerun on resume, an INVALID_INPUT row included; unchanged rows are not."""
    from pathlib import Path

    real = Path(__file__).resolve().parent / "data" / "wings" / "mosquito_balrog_ae_aegypti_01.png"
    inp, out = tmp_path / "in", tmp_path / "out"
    inp.mkdir()
    (inp / "fake.png").write_bytes(b"not a png at all" * 10)
    np.savetxt(inp / "syn.csv", margin, delimiter=",", header="x,y", comments="")
    first = batch.infer_many([inp], out=out, progress=False, qc=False).wings.set_index("file")
    assert first.loc["fake.png", "status"] == "INVALID_INPUT"
    assert first.loc["syn.csv", "success"]
    (inp / "fake.png").write_bytes(real.read_bytes())  # the user puts a real wing there
    again = batch.infer_many([inp], out=out, progress=False, qc=False)
    assert again.skipped == 1  # syn.csv only
    again = again.wings.set_index("file")
    assert again.loc["fake.png", "status"] != "INVALID_INPUT"
    assert again.loc["fake.png", "success"], again.loc["fake.png", "message"]
    assert again.loc["syn.csv", "rebuild_error"] == first.loc["syn.csv", "rebuild_error"]
    # a changed CSV (the same bytes scaled) is rerun too; an unchanged folder is all skipped
    np.savetxt(inp / "syn.csv", 3 * margin, delimiter=",", header="x,y", comments="")
    third = batch.infer_many([inp], out=out, progress=False, qc=False)
    assert third.skipped == 1
    assert third.wings.set_index("file").loc["syn.csv", "length"] == pytest.approx(
        3 * first.loc["syn.csv", "length"], rel=1e-6
    )
    assert batch.infer_many([inp], out=out, progress=False, qc=False).skipped == 2


def test_cli_exit_code_and_resume(run, tmp_path, capsys):
    inp, _, _ = run
    from wingopt.cli import main

    out = tmp_path / "cli"
    files = [str(inp / "syn_a.csv"), str(inp / "empty.csv")]
    assert main(["batch", *files, "--out", str(out), "--quiet", "--no-qc"]) == 1
    said = capsys.readouterr().out
    assert "1 of 2 wings FAILED" in said and str(out / "wings.csv") in said
    assert main(["batch", files[0], "--out", str(out / "ok"), "--quiet", "--no-qc"]) == 0
    assert main(["batch", *files, "--out", str(out), "--quiet", "--pressure", "0.2"]) == 2
    assert "--restart" in capsys.readouterr().err


def test_side_rule_and_mirror(margin):
    assert mm.wing_side(margin) == "right"  # chord +x, wing above, y up
    flipped = mm.mirror_x(margin, 0.0)
    assert mm.wing_side(flipped) == "left"
    img = margin * [1, -1]  # the same wing in row-down pixels
    assert mm.wing_side(img, y_up=False) == "right"


def test_tps_curves_round_trip(tmp_path, margin):
    px = 300 * margin + [50, 40]  # pixels, y up
    recs = [
        TpsRecord(0, "w1", None, px[[0, -1]], (px[::4],), 0.01),
        TpsRecord(1, "w2", None, px[[0, -1]], (mm.mirror_x(px, 50)[::4],), None),
        TpsRecord(2, "w3", "nowhere.jpg", px[[0, -1]]),
    ]
    tps = tmp_path / "wings.tps"
    write_tps(tps, recs)
    out = tmp_path / "out"
    result = batch.infer_many([tps], out=out, progress=False, qc=False, mirror="auto")
    wings = result.wings
    assert list(wings["file"]) == ["wings.tps#1", "wings.tps#2", "wings.tps#3"]
    w1, w2, w3 = (wings.iloc[i] for i in range(3))
    assert w1.success and w2.success
    assert w3.status == "INVALID_INPUT" and "image not found" in w3.message
    assert w3.id == "w3" and w1.id == "w1" and w1.side == "right" and not w1.mirrored
    assert w2.side == "left" and w2.mirrored
    assert w1.length_physical == pytest.approx(0.01 * w1.length)
    kappa = result.kappa
    k1 = kappa[kappa["file"] == "wings.tps#1"]
    assert np.allclose(k1["kappa_physical"], k1["kappa"] * w1.length_physical**2)
    back = read_tps(out / "rebuilt.tps")
    assert [r.id for r in back] == ["wings.tps#1", "wings.tps#2"]
    assert back[0].scale == 0.01 and back[0].curves[0].shape == (50, 2)
    L = w1.length
    for r in back:  # both come out as the input's right wing (w2 mirrored back)
        c = r.curves[0]
        d = np.min(np.hypot(*(c[:, None, :] - px[None, :, :]).transpose(2, 0, 1)), axis=1)
        assert d.max() < 0.01 * L
        assert np.allclose(r.landmarks, c[[0, -1]])


def test_in_process_and_local_cluster_agree(tmp_path, margin):
    inp = tmp_path / "in"
    inp.mkdir()
    np.savetxt(inp / "a.csv", margin, delimiter=",")
    np.savetxt(inp / "b.csv", 3 * margin[::-1], delimiter=",")  # traced from the other hinge
    (inp / "empty.csv").write_text("")
    local = batch.infer_many([inp], out=tmp_path / "one", progress=False, qc=False)
    client, cluster = batch.start_cluster(2)
    try:
        assert len(client.scheduler_info()["workers"]) == 2
        dist = batch.infer_many([inp], client, out=tmp_path / "two", progress=False, qc=False)
        pids = set(dist.wings["worker"])
        joined = batch.infer_many([inp], scheduler=cluster.scheduler_address, progress=False)
    finally:
        client.close()
        cluster.close()
    assert os.getpid() not in {int(w.split(":")[1]) for w in pids}
    pd.testing.assert_frame_equal(
        local.wings.drop(columns=VOLATILE), dist.wings.drop(columns=VOLATILE)
    )
    pd.testing.assert_frame_equal(local.kappa, dist.kappa)
    pd.testing.assert_frame_equal(
        local.wings.drop(columns=VOLATILE), joined.wings.drop(columns=VOLATILE)
    )


def test_morphospace_recovers_a_one_parameter_family():
    s = np.linspace(0, 1, 101)
    base = wingopt.profiles.asymmetric_bump()(s)
    a = np.linspace(-0.6, 0.6, 15)
    bump = np.exp(-(((s - 0.5) / 0.15) ** 2))
    rng = np.random.default_rng(1)
    K = base * np.exp(np.outer(a, bump) + 0.01 * rng.standard_normal((15, 101)))
    ms = wingopt.morphospace(K, groups=lambda f: "low" if int(f[4:]) < 7 else "high")
    assert ms.explained[0] > 0.9
    pc1 = ms.components[0]
    assert abs(pc1 @ bump / np.linalg.norm(bump)) > 0.99  # the axis is the family's direction
    assert abs(np.corrcoef(ms.scores[:, 0], a)[0, 1]) > 0.99
    g = ms.group_summary()
    assert set(g) == {"low", "high"} and g["low"]["n"] == 7
    assert np.all(g["low"]["lo"] <= g["low"]["mean"] + 1e-12)
    assert np.allclose(ms.kappa_at([0.0]), np.exp(ms.log_mean))
    shape = ms.margin([0.5 * ms.sd[0]], segments=100)
    assert shape.success and shape.chord > 0


def test_morphospace_problem_script(tmp_path):
    from problems import morphospace as prob

    empty = tmp_path / "none"
    empty.mkdir()
    res = prob.run(folder=empty, out=tmp_path / "o0")
    assert res["skipped"] and prob.plot(res, tmp_path / "o0").exists()
    shared = prob.wings_dir()
    pick = [
        "mosquito_balrog_ae_aegypti_01.png",
        "mosquito_balrog_cx_pipiens_01.png",
        "drosophila_mlmorph_63012.jpg",
    ]
    if not all((shared / p).is_file() for p in pick):
        pytest.skip(f"shared wing images not found at {shared} (set WINGOPT_WINGS)")
    folder = tmp_path / "wings"
    folder.mkdir()
    for p in pick:  # links in a tmp folder: no image enters the repository
        (folder / p).symlink_to(shared / p)
    res = prob.run(folder=folder, out=tmp_path / "o1", segments=100)
    assert res["ms"].n == 3 and set(res["ms"].groups) == {"drosophila", "mosquito"}
    paths = prob.save(res, tmp_path / "o1") + [prob.plot(res, tmp_path / "o1")]
    assert all(p.stat().st_size > 200 for p in paths)


def test_a_bad_band_fails_before_any_wing():
    assert batch.BatchParams(band="bootstrap").band == "bootstrap"
    with pytest.raises(ValueError, match="band"):
        batch.BatchParams(band="envelopes")
    with pytest.raises(TypeError, match="band"):
        batch.BatchParams(band=True)


def test_qc_figures_are_readable_and_kappa_is_on_a_log_axis(run):
    """QC pages at a size whose legends read (>= 1000 px wide); kappa on a log axis whenever it
    is positive, in the QC pages and the overview alike."""
    from PIL import Image

    from wingopt.batch.qc import log_axis

    _, out, _ = run
    pages = sorted((out / "qc").glob("*.png"))
    assert pages
    for page in pages:
        with Image.open(page) as im:
            assert im.size[0] >= 1000 and im.size[1] >= 450, (page.name, im.size)
    assert log_axis([0.01, 5.0, 0.3]) and not log_axis([0.0, 1.0]) and not log_axis([])
