"""Every file the CLI writes reads in other tools as it is: CSVs with a plain
``pandas.read_csv`` (one header row, unique column names, numbers as numbers) and JSON with a
strict parser (no ``NaN``/``Infinity`` tokens, as ``JSON.parse`` and jq demand)."""

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

pd = pytest.importorskip("pandas")

import wingopt  # noqa: E402
from wingopt import cli  # noqa: E402

DATA = Path(__file__).resolve().parent / "data" / "wings"
AEDES = DATA / "mosquito_balrog_ae_aegypti_01.png"
CULEX = DATA / "mosquito_balrog_cx_pipiens_01.png"


def _strict(text):
    def refuse(token):
        raise ValueError(f"non-standard JSON constant {token}")

    return json.loads(text, parse_constant=refuse)


def check_folder(folder: Path) -> tuple[int, int]:
    """Read every CSV and JSON under ``folder``; returns (CSVs, JSONs) checked."""
    csvs, jsons = sorted(folder.rglob("*.csv")), sorted(folder.rglob("*.json"))
    for path in csvs:
        head = path.read_text().splitlines()[:1]
        assert head and not head[0].startswith("#"), f"{path}: starts with a comment line"
        df = pd.read_csv(path)
        cols = list(df.columns)
        assert not any(str(c).startswith("Unnamed") for c in cols), (
            f"{path}: unnamed columns {cols}"
        )
        header = next(csv.reader([head[0]]))
        assert len(set(header)) == len(header), f"{path}: repeated columns {header}"
        assert [str(c) for c in cols] == header, (
            f"{path}: pandas renamed columns {header} -> {cols}"
        )
        for c in (c for c in df.columns if not pd.api.types.is_numeric_dtype(df[c])):
            text = df[c].dropna().astype(str)
            assert not text.str.contains(r"np\.|array\(").any(), f"{path}: numpy text in {c!r}"
    for path in jsons:
        text = _strict(path.read_text())
        if "records" in path.parts:  # the batch's resume store: read back by the batch alone
            continue
        bad = [v for v in _strings(text) if _numeric_text(v)]
        assert not bad, f"{path}: numbers written as strings {bad[:3]}"
    return len(csvs), len(jsons)


def _strings(obj):
    if isinstance(obj, str):
        yield obj
    elif isinstance(obj, dict):
        for v in obj.values():
            yield from _strings(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _strings(v)


def _numeric_text(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _margin_csv(path: Path) -> Path:
    from wingopt.studies import synthetic_margin

    xy, _ = synthetic_margin(wingopt.profiles.asymmetric_bump(), points=400)
    np.savetxt(path, xy, delimiter=",", header="x,y", comments="")
    return path


def test_solve_files(tmp_path):
    scenes = cli.problems_dir() / "scenes"
    out = tmp_path / "solve"
    assert (
        cli.main(["solve", str(scenes / "two_bump_wing.toml"), "--out", str(out), "--quiet"]) == 0
    )
    assert (
        cli.main(
            [
                "solve",
                str(scenes / "uniform_force_series.toml"),
                "--out",
                str(out / "series"),
                "--quiet",
            ]
        )
        == 0
    )
    n_csv, n_json = check_folder(out)
    assert n_csv >= 3 and n_json == 2
    # the metadata sits in the JSON beside the CSV, and the CSV still loads as a Shape
    meta = _strict((out / "two_bump_wing.json").read_text())
    assert meta["shapes"][0]["file"] == "two_bump_wing.csv"
    sh = wingopt.Shape.load(out / "two_bump_wing.csv")
    df = pd.read_csv(out / "two_bump_wing.csv")
    assert list(df.columns) == ["s", "x", "y", "phi", "kappa"]
    np.testing.assert_allclose(df["y"].to_numpy(), sh.y)
    assert sh.status.name == meta["shapes"][0]["status"] and sh.chord == meta["shapes"][0]["chord"]
    first = sorted((out / "series").glob("*_00.csv"))[0]
    back = wingopt.Shape.load(first)
    assert back.success and back.segments > 0


def test_json_has_no_nonfinite_tokens_and_reads_back(tmp_path):
    """A shape's JSON holds NaN as null and infinities as strings, and reads back as those floats."""
    sh = wingopt.solve(wingopt.Scene(stiffness=wingopt.profiles.asymmetric_bump()), segments=60)
    fields = {f: getattr(sh, f) for f in sh.__dataclass_fields__}
    bad = sh.__class__(
        **{
            **fields,
            "action": float("nan"),
            "residuals": {**sh.residuals, "up": np.inf, "down": -np.inf},
        }
    )
    back = wingopt.Shape.load(bad.save(tmp_path / "nan.csv"))
    meta = _strict((tmp_path / "nan.json").read_text())
    assert meta["action"] is None
    assert meta["residuals"]["up"] == "Infinity" and meta["residuals"]["down"] == "-Infinity"
    assert np.isnan(back.action) and back.chord == sh.chord
    assert back.residuals["up"] == np.inf and back.residuals["down"] == -np.inf


def test_diagram_files(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[stiffness]\nkind = "constant"\nvalue = 1.0\n[loads]\nforce = 1.0\n')
    out = tmp_path / "diagram"
    assert (
        cli.main(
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
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    check_folder(out)
    df = pd.read_csv(out / "s_diagram.csv")
    assert list(df.columns).count("force") == 1
    assert df["action"].dtype == float and df["force"].dtype == float


def test_infer_files(tmp_path):
    out = tmp_path / "infer_csv"
    rc = cli.main(["infer", str(_margin_csv(tmp_path / "syn.csv")), "--out", str(out)])
    assert rc == 0
    check_folder(out)
    summary = _strict((out / "summary.json").read_text())
    assert summary["success"] is True
    lo, hi = summary["tension_interval"]  # a synthetic wing made without pressure: 0 inside
    assert lo is None or isinstance(lo, float) and lo <= 0  # null: unbounded below
    assert isinstance(hi, float) and hi >= 0
    kappa = pd.read_csv(out / "kappa.csv")
    assert list(kappa.columns)[-1] == "kappa_input"  # as wingopt batch calls it
    lines = (out / "kappa.csv").read_text().splitlines()
    assert "nan" not in (out / "kappa.csv").read_text().lower()  # missing: an empty field
    assert kappa["band_lo"].notna().any() and kappa["identified"].notna().any()  # the envelope
    assert summary["band_kind"] == "envelope"  # the default band
    plain = tmp_path / "infer_plain"
    assert (
        cli.main(["infer", str(tmp_path / "syn.csv"), "--band", "none", "--out", str(plain)]) == 0
    )
    lines = (plain / "kappa.csv").read_text().splitlines()
    assert lines[1].split(",")[2] == "" and pd.read_csv(plain / "kappa.csv")["band_lo"].isna().all()
    if AEDES.is_file():
        out = tmp_path / "infer_aedes"
        assert cli.main(["infer", str(AEDES), "--out", str(out)]) == 0
        check_folder(out)


def test_batch_and_reproduce_files(tmp_path):
    pytest.importorskip("dask")
    inp = tmp_path / "in"
    inp.mkdir()
    _margin_csv(inp / "syn.csv")
    if CULEX.is_file():
        shutil.copy(CULEX, inp / CULEX.name)
    else:
        (inp / "fake.png").write_bytes(b"not an image")
    out = tmp_path / "batch"
    cli.main(["batch", str(inp), "--out", str(out), "--workers", "1"])
    assert (out / "wings.csv").is_file()
    n_csv, n_json = check_folder(out)
    assert n_csv >= 2 and n_json >= 3  # batch.json and one record per wing
    rep = tmp_path / "reproduce"
    assert cli.main(["reproduce", "sec23", "--out", str(rep), "--quiet"]) == 0
    n_csv, _ = check_folder(rep)
    assert n_csv >= 1
