"""The wingopt command end to end, and scene-file validation."""

import json
from pathlib import Path

import pytest

from wingopt import cli
from wingopt.io.scenes import load_scene

SCENES = Path(__file__).resolve().parents[1] / "problems" / "scenes"


def test_every_shipped_scene_loads():
    files = sorted(SCENES.glob("*.toml"))
    assert len(files) >= 4
    for f in files:
        scene, settings = load_scene(f)
        assert settings["segments"] >= 4


def test_solve_scene_end_to_end(tmp_path, capsys):
    rc = cli.main(
        ["solve", str(SCENES / "two_bump_wing.toml"), "--out", str(tmp_path), "--segments", "100"]
    )
    assert rc == 0
    csv = tmp_path / "two_bump_wing.csv"
    meta = json.loads((tmp_path / "two_bump_wing.json").read_text())
    assert csv.stat().st_size > 1000 and (tmp_path / "two_bump_wing.png").stat().st_size > 1000
    assert meta["shapes"][0]["success"] and meta["shapes"][0]["branch"] == "wing"


def test_solve_series_scene(tmp_path):
    rc = cli.main(
        [
            "solve",
            str(SCENES / "uniform_force_series.toml"),
            "--out",
            str(tmp_path),
            "--segments",
            "60",
            "--quiet",
        ]
    )
    assert rc == 0
    assert len(list(tmp_path.glob("uniform_force_series_*.csv"))) == 5


def _write(tmp_path, text, name="bad.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


GOOD = """
[stiffness]
kind = "constant"
value = 0.05
[loads]
force = 1.0
"""


@pytest.mark.parametrize(
    "text, exc, needle",
    [
        (GOOD + "colour = 'red'\n", ValueError, "colour"),
        (GOOD.replace("[loads]", "[loads]\nfroce = 2.0"), ValueError, "froce"),
        (GOOD.replace("force = 1.0", "force = 'big'"), TypeError, "force"),
        (GOOD.replace("value = 0.05", "value = -0.05"), ValueError, "value"),
        (
            "[stiffness]\nkind='domains'\nvalues=[0.1, -0.2]\nboundaries=[0.5]\n[loads]\nforce=1.0\n",
            ValueError,
            "values",
        ),
        ("[stiffness]\nkind='constant'\nvalue=0.05\n", ValueError, "[loads]"),
        (GOOD.replace("force = 1.0", "pressure = 0.5"), ValueError, "force"),
        (
            GOOD.replace("force = 1.0", "force = 1.0\npressure = 0.5")
            + "[model]\nterms=['bending','pinching']\n",
            ValueError,
            "pressure",
        ),
        (GOOD + "[boundary]\nend = 'clamped'\n", ValueError, "end_angle"),
        ("[stiffness]\nkind='profile'\nname='nope'\n[loads]\nforce=1.0\n", ValueError, "nope"),
    ],
)
def test_bad_scene_names_key_and_file(tmp_path, text, exc, needle):
    p = _write(tmp_path, text)
    with pytest.raises(exc) as info:
        load_scene(p)
    msg = str(info.value)
    assert needle in msg and str(p) in msg


def test_cli_rejects_bad_scene_with_one_line(tmp_path, capsys):
    p = _write(tmp_path, GOOD + "colour = 'red'\n")
    rc = cli.main(["solve", str(p), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "colour" in err and str(p) in err


def test_help_on_every_subcommand(capsys):
    for argv in (["--help"], ["solve", "--help"], ["reproduce", "--help"]):
        assert cli.main(argv) == 0
    assert "reproduce" in capsys.readouterr().out


def test_reproduce_selection(tmp_path, capsys):
    names = [p.stem for p in cli.find_problems(["fig2", "fig5", "sec23"])]
    assert names == ["fig2b_elastica", "fig2c_nonuniform", "fig5_case_study", "sec23_fixed_area"]
    assert cli.main(["reproduce", "fig99", "--out", str(tmp_path)]) == 2
    assert "fig99" in capsys.readouterr().err
    if (cli.problems_dir() / "fig10_hybrid.py").exists():
        assert [p.stem for p in cli.find_problems(["fig10"])] == ["fig10_hybrid"]
        with pytest.raises(cli.CLIError):
            cli.find_problems(["fig1"])  # fig1 is no prefix of fig10


def test_reproduce_runs_a_script(tmp_path):
    rc = cli.main(["reproduce", "fig2b", "--out", str(tmp_path), "--quiet"])
    assert rc == 0
    assert (tmp_path / "fig2b_elastica" / "fig2b_elastica.png").exists()
    assert (tmp_path / "fig2b_elastica" / "fig2b_elastica_table.csv").exists()


def test_reproduce_reports_a_failing_script(tmp_path, monkeypatch, capsys):
    folder = tmp_path / "problems"
    folder.mkdir()
    (folder / "fig1_broken.py").write_text("def main(argv):\n    raise RuntimeError('boom')\n")
    monkeypatch.setenv(cli.PROBLEMS_ENV, str(folder))
    rc = cli.main(["reproduce", "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 1 and "fig1_broken" in err and "boom" in err


def test_reproduce_without_wing_images_reports_skips(tmp_path, monkeypatch, capsys):
    """No wing images: the scripts that need them are skipped with the reason, not [ok]."""
    monkeypatch.setenv("WINGOPT_WINGS", str(tmp_path / "no_wings"))
    rc = cli.main(["reproduce", "fig9", "morphospace", "sec23", "--out", str(tmp_path / "o")])
    out, err = capsys.readouterr()
    assert rc == 0
    assert "[skipped] fig9_tension: need wing images" in out
    assert "[skipped] morphospace: need wing images" in out
    assert "[ok] fig9" not in out and "[ok] sec23_fixed_area" in out
    assert "1 reproduced, 2 skipped: need wing images (fig9_tension, morphospace)" in out
    assert "no_wings" in err  # where it looked
    assert not (tmp_path / "o" / "fig9_tension").exists()  # no placeholder figure
    import importlib

    fig9 = importlib.import_module("problems.fig9_tension")
    with pytest.raises(SystemExit) as exc:  # run alone: exit code 3
        fig9.main(["--out", str(tmp_path / "alone")])
    assert exc.value.code == cli.SKIPPED == 3


def test_infer_delegates_or_explains(capsys):
    rc = cli.main(["infer", "--help"])
    out = capsys.readouterr()
    assert rc == 0 and "wingopt infer" in out.out


# ---------------------------------------------------------------------------- one grammar
NAMES = ("solve", "reproduce", "diagram", "infer", "batch", "design")


def _parser(name):
    from wingopt.cli import batch, commands, design, infer

    return {
        "solve": commands.solve_parser,
        "reproduce": commands.reproduce_parser,
        "diagram": commands.diagram_parser,
        "infer": infer.build_parser,
        "batch": batch.build_parser,
        "design": design.build_parser,
    }[name]()


@pytest.mark.parametrize("name", NAMES)
def test_every_subcommand_has_one_grammar(name):
    p = _parser(name)
    assert p.prog == f"wingopt {name}"
    flags = {s: a for a in p._actions for s in a.option_strings}
    for f in ("-q", "--quiet", "-v", "--verbose"):
        assert f in flags, f"{name} has no {f}"
    if name != "design":  # the designer writes no files (the page exports through the browser)
        out = flags["--out"]
        assert out.default is None and "default:" in out.help and not out.required
    for a in p._actions:  # every option and argument says what it is
        assert a.help, f"{name}: {a.option_strings or a.dest} has no help"


def test_top_level_help_lists_commands_without_module_names(capsys):
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "wingopt.cli" not in out and "(wingopt." not in out
    for name in NAMES:
        assert name in out


def test_reproduce_out_defaults_to_out_figures():
    assert cli.REPRODUCE_OUT == str(Path("out") / "figures")
    assert "default: out/figures" in _parser("reproduce").format_help()


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["infer", "x.png", "--band", "999999"], "at most 1000"),
        (["batch", "x.png", "--workers", "0"], ">= 1"),
        (["batch", "x.png", "--workers", "-3"], ">= 1"),
        (["diagram", "s.toml", "--parameter", "force"], "--range"),
        (["nonsense"], "invalid choice"),
    ],
)
def test_absurd_values_refused_at_once_in_one_line(argv, needle, capsys):
    rc = cli.main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and needle in err[0]
    assert err[0].startswith(f"wingopt{' ' + argv[0] if argv[0] in NAMES else ''}: error: ")


def test_infer_on_a_folder_points_to_batch(tmp_path, capsys):
    assert cli.main(["infer", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("wingopt infer: error: ") and "folder" in err and "wingopt batch" in err


def test_solve_on_an_image_names_the_file(tmp_path, capsys):
    png = tmp_path / "wing.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)))
    assert cli.main(["solve", str(png)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("wingopt solve: error: ") and str(png) in err[0]
    assert "codec" not in err[0]


def test_diagram_segments_default_to_the_scenes(tmp_path, monkeypatch):
    from wingopt.cli import commands

    seen = {}

    def fake(scene, parameter, rng, segments, progress):
        seen["segments"] = segments
        raise ValueError("stop here")

    monkeypatch.setattr(commands, "diagram", fake)
    scene = SCENES / "two_bump_wing.toml"
    assert (
        cli.main(
            [
                "diagram",
                str(scene),
                "--parameter",
                "force",
                "--range",
                "1",
                "2",
                "--out",
                str(tmp_path),
                "-q",
            ]
        )
        == 2
    )
    assert seen["segments"] == load_scene(scene)[1]["segments"] == 300
    cli.main(
        [
            "diagram",
            str(scene),
            "--parameter",
            "force",
            "--range",
            "1",
            "2",
            "--segments",
            "80",
            "--out",
            str(tmp_path),
            "-q",
        ]
    )
    assert seen["segments"] == 80


def test_failed_batch_summary_gives_the_first_reason(tmp_path, capsys):
    pytest.importorskip("dask")
    missing = tmp_path / "missing.png"
    rc = cli.main(["batch", str(missing), "--out", str(tmp_path / "b"), "--no-qc", "-q"])
    out = capsys.readouterr().out.strip().splitlines()
    assert rc == 1 and len(out) == 1
    assert "1 of 1 wings FAILED" in out[0] and "first: missing.png: " in out[0]


def test_quiet_solve_prints_nothing(tmp_path, capsys):
    rc = cli.main(
        [
            "solve",
            str(SCENES / "two_bump_wing.toml"),
            "--out",
            str(tmp_path),
            "-q",
            "--segments",
            "60",
        ]
    )
    out, err = capsys.readouterr()
    assert rc == 0 and out == "" and err == ""


def test_diagram_honours_the_scenes_output_dir(tmp_path, monkeypatch):
    from wingopt.cli import commands

    def fake(scene, parameter, rng, segments, progress):
        raise ValueError(f"stop at N = {segments}")

    monkeypatch.setattr(commands, "diagram", fake)
    where = tmp_path / "from_the_scene"
    scene = _write(
        tmp_path, GOOD + f"[solve]\nsegments = 50\n[output]\ndir = '{where}'\n", "s.toml"
    )
    assert cli.main(["diagram", str(scene), "--parameter", "force", "--range", "1", "2"]) == 2
    assert where.is_dir()


def test_a_numeric_warning_inside_a_command_does_not_leak(tmp_path, monkeypatch, capsys, caplog):
    """A RuntimeWarning on the way (numpy at an absurd pressure) is logged once at INFO, shown
    with -v as one line without its source line, and never printed otherwise."""
    import warnings

    from wingopt.cli import infer

    def noisy(*args, **kwargs):
        for _ in range(3):
            warnings.warn("invalid value encountered in det", RuntimeWarning, stacklevel=2)
        raise ValueError("stop here")

    monkeypatch.setattr(infer, "run_inference", noisy)
    csv = tmp_path / "m.csv"
    csv.write_text("x,y\n0,0\n1,1\n")
    with warnings.catch_warnings(record=True) as escaped:
        warnings.simplefilter("always")
        assert cli.main(["infer", str(csv), "--pressure", "1e9"]) == 2
        assert cli.main(["infer", str(csv), "--pressure", "1e9", "-v"]) == 2
    assert escaped == []  # none reached Python's warning display
    err = capsys.readouterr().err
    assert "RuntimeWarning" not in err.splitlines()[0]
    assert err.splitlines()[0] == "wingopt infer: error: stop here"
    logged = [r for r in caplog.records if "invalid value encountered in det" in r.getMessage()]
    assert len(logged) == 1 and logged[0].levelname == "INFO"  # once, and only with -v


@pytest.mark.parametrize("name", ["infer", "batch"])
def test_the_bootstrap_limit_is_stated_in_the_help(name):
    from wingopt.cli.args import MAX_REPLICATES

    text = " ".join(_parser(name).format_help().split())
    assert f"at most {MAX_REPLICATES} bootstrap replicates" in text
