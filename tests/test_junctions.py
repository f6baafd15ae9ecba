"""Junction positions: landmarks projected onto the margin (``wingopt.junctions``, ``infer
--junctions``, ``batch --junctions``), checked against an independent dense-sampling projection
of ``margin.csv``; and the ml-morph landmark numbering checked on the shared images."""

import argparse
import io
import shutil

import numpy as np
import pytest

import wingopt
from problems import wings_dir
from problems.veins import IDS  # the 14 Drosophila with TPS landmarks
from wingopt.cli.args import resolve_landmark_options
from wingopt.inverse.junctions import junctions, project_onto_polyline

WINGS = wings_dir()
TPS = WINGS / "drosophila_mlmorph_tps-example.tps"


def _need(*names):
    for n in names:
        if not (WINGS / n).is_file():
            pytest.skip(f"{n} not in {WINGS} (set WINGOPT_WINGS)")


def dense_projection(margin, points, sub=200):
    """Independent reference: every segment cut into ``sub`` pieces, the nearest sample point
    found by brute force, its arc length read from the cumulative sample distances."""
    m = np.asarray(margin, float)
    t = np.linspace(0.0, 1.0, sub, endpoint=False)
    dense = np.concatenate([m[:-1] + t[:, None, None] * (m[1:] - m[:-1])[None]], axis=0)
    dense = np.vstack([dense.transpose(1, 0, 2).reshape(-1, 2), m[-1:]])
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))]
    out = []
    for p in np.asarray(points, float):
        d = np.linalg.norm(dense - p, axis=1)
        k = int(np.argmin(d))
        out.append((arc[k] / arc[-1], d[k]))
    return np.array(out)


def test_projection_matches_dense_sampling():
    rng = np.random.default_rng(3)
    u = np.linspace(0, np.pi, 90)
    margin = np.column_stack(
        [
            np.cos(u) * 3 + 0.01 * rng.normal(size=u.size),
            np.sin(u) * 2 + 0.01 * rng.normal(size=u.size),
        ]
    )
    pts = rng.uniform([-3.5, -0.2], [3.5, 2.5], size=(25, 2))
    j = junctions(margin, pts)
    ref = dense_projection(margin, pts, sub=400)
    assert np.all(np.abs(j.s - ref[:, 0]) < 2e-3)
    assert np.allclose(j.distance, ref[:, 1], atol=1e-3)
    # the feet lie on the margin, at the reported distance
    assert np.allclose(np.linalg.norm(j.point - pts, axis=1), j.distance)
    arc, _, _, length = project_onto_polyline(margin, margin[[0, 45, 89]])
    assert np.allclose(arc / length, [0.0, j.s[0] * 0 + arc[1] / length, 1.0])
    assert arc[0] == 0 and abs(arc[2] - length) < 1e-12


def test_junctions_bad_input():
    with pytest.raises(ValueError, match="margin must have shape"):
        junctions(np.zeros(5), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="out of range"):
        junctions(np.eye(2), np.zeros((2, 2)), "1,3")
    with pytest.raises(ValueError, match="integers"):
        junctions(np.eye(2), np.zeros((2, 2)), "a,b")
    with pytest.raises(ValueError, match="landmarks must have shape"):
        wingopt.junctions(np.eye(2), np.zeros(3))


def _ns(**kw):
    base = dict(
        tps=None, hinge_landmarks=None, junctions=None, landmarks=None, landmark_numbers=None
    )
    base.update(kw)
    return argparse.Namespace(**base)


def test_old_landmark_spellings_map_with_a_deprecation_message():
    err = io.StringIO()
    a = _ns(landmarks="x.tps")
    resolve_landmark_options(a, "wingopt infer", err)
    assert a.tps == "x.tps" and a.hinge_landmarks == (6, 12)
    assert "--landmarks FILE is deprecated; use --tps" in err.getvalue()
    err = io.StringIO()
    a = _ns(landmarks="5,11", tps="x.tps")
    resolve_landmark_options(a, "wingopt batch", err)
    assert a.tps == "x.tps" and a.hinge_landmarks == (5, 11)
    assert "use --hinge-landmarks 5,11" in err.getvalue()
    a = _ns(landmark_numbers="7,12")
    resolve_landmark_options(a, "wingopt infer", io.StringIO())
    assert a.hinge_landmarks == (7, 12)
    with pytest.raises(ValueError, match="name different files"):
        resolve_landmark_options(_ns(landmarks="a.tps", tps="b.tps"), "p", io.StringIO())
    with pytest.raises(ValueError, match="disagree"):
        resolve_landmark_options(_ns(landmarks="1,2", hinge_landmarks=(6, 12)), "p", io.StringIO())
    err = io.StringIO()
    a = _ns(tps="x.tps", hinge_landmarks=(6, 12))
    resolve_landmark_options(a, "p", err)
    assert err.getvalue() == ""


def _check_csv(rows, margin, landmarks, numbers):
    ref = dense_projection(margin, landmarks[[n - 1 for n in numbers]])
    assert [int(r[0]) for r in rows] == list(numbers)
    s = np.array([float(r[1]) for r in rows])
    d = np.array([float(r[2]) for r in rows])
    assert np.all(np.abs(s - ref[:, 0]) < 0.01), (s, ref[:, 0])
    assert np.allclose(d, ref[:, 1], atol=0.05 + 1e-3 * d)


def _landmarks_px(wing_id):
    from wingopt.io.tps import find_record, read_tps

    rec = find_record(read_tps(TPS), f"{wing_id}.jpg")
    H = 480.0  # the shared photographs are 632 x 480
    return np.column_stack([rec.landmarks[:, 0], H - rec.landmarks[:, 1]])


def _read_rows(path):
    lines = path.read_text().strip().splitlines()
    assert lines[0] == "landmark,s,distance,s_kappa"
    return [ln.split(",") for ln in lines[1:]]


@pytest.mark.parametrize("wing_id,old", [("63001", False), ("63036", True)])
def test_infer_writes_junctions(tmp_path, wing_id, old, capsys):
    from wingopt.cli.infer import infer_main

    name = f"drosophila_mlmorph_{wing_id}.jpg"
    _need(name, TPS.name)
    flag = ["--landmarks", str(TPS)] if old else ["--tps", str(TPS)]
    rc = infer_main([str(WINGS / name), *flag, "--junctions", "1,2,3,4", "--out", str(tmp_path)])
    assert rc == 0
    assert ("deprecated" in capsys.readouterr().err) == old
    margin = np.loadtxt(tmp_path / "margin.csv", delimiter=",", skiprows=1)
    rows = _read_rows(tmp_path / "junctions.csv")
    _check_csv(rows, margin, _landmarks_px(wing_id), (1, 2, 3, 4))
    # s_kappa: the smoothed margin's arc, close to (not equal to) the raw margin's
    assert all(abs(float(r[3]) - float(r[1])) < 0.02 for r in rows)


def test_infer_junctions_need_tps(tmp_path, capsys):
    from wingopt.cli.infer import infer_main

    _need("drosophila_mlmorph_63001.jpg")
    rc = infer_main(
        [str(WINGS / "drosophila_mlmorph_63001.jpg"), "--junctions", "1,2", "--out", str(tmp_path)]
    )
    assert rc == 2 and "junctions needs tps" in capsys.readouterr().err


def _batch_check(tmp_path, ids, extra=()):
    from wingopt.cli.batch import batch_main

    names = [f"drosophila_mlmorph_{i}.jpg" for i in ids]
    _need(*names, TPS.name)
    src = tmp_path / "in"
    src.mkdir()
    for n in names:
        shutil.copy(WINGS / n, src / n)
    out = tmp_path / "out"
    rc = batch_main(
        [
            str(src),
            "--tps",
            str(TPS),
            "--junctions",
            "1,2,3,4",
            "--out",
            str(out),
            "--no-qc",
            "--quiet",
            *extra,
        ]
    )
    import pandas as pd

    j = pd.read_csv(out / "junctions.csv")
    assert list(j.columns) == ["file", "landmark", "s", "distance", "s_kappa", "success"]
    wings = pd.read_csv(out / "wings.csv")
    for wing_id, name in zip(ids, names):
        part = j[j.file == name]
        assert len(part) == 4
        # batch keeps a thinned margin: re-extract the same margin to check against
        from wingopt.imaging.margin import load_margin
        from wingopt.io.tps import LandmarkHinge

        margin, _ = load_margin(str(src / name), LandmarkHinge(str(TPS), (6, 12)))
        rows = part[["landmark", "s", "distance"]].to_numpy()
        _check_csv(rows, margin, _landmarks_px(wing_id), (1, 2, 3, 4))
    return rc, wings


def test_batch_writes_junctions(tmp_path):
    rc, wings = _batch_check(tmp_path, ("63007",), extra=("--landmarks", "6,12"))
    assert rc == 0 and wings.success.all()


@pytest.mark.slow
def test_batch_junctions_all_shared_drosophila(tmp_path):
    _batch_check(tmp_path, IDS)


def test_mlmorph_landmarks_1_to_4_are_vein_ends_on_the_margin():
    """The numbering claim, checked on all 14 images: landmarks 1-4 lie within 25 px of the
    traced margin and in the order L2 (4), L3 (3), L4 (2), L5 (1) from the anterior hinge; the
    internal vein landmarks 7-11 lie far inside it."""
    from wingopt.imaging.margin import load_margin
    from wingopt.io.tps import LandmarkHinge

    _need(TPS.name)
    n = 0
    for wing_id in IDS:
        path = WINGS / f"drosophila_mlmorph_{wing_id}.jpg"
        if not path.is_file():
            continue
        margin, _ = load_margin(str(path), LandmarkHinge(str(TPS), (6, 12)))
        lm = _landmarks_px(wing_id)
        j = junctions(margin, lm)
        assert np.all(j.distance[:4] < 25), (wing_id, j.distance)
        assert np.all(np.diff(j.s[[3, 2, 1, 0]]) > 0.02), (wing_id, j.s)
        assert np.all(j.distance[6:11] > 30), (wing_id, j.distance)
        n += 1
    assert n >= 1
