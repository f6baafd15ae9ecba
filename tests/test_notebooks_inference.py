"""Run the inference notebooks (jupytext py:percent) at small size."""
import runpy
from pathlib import Path

import pytest

from problems._problem_tools import wings_dir

NB = Path(__file__).resolve().parents[1] / "notebooks"
WINGS = wings_dir()


@pytest.mark.parametrize("name", ["inference_recovery.py", "inference_tension.py",
                                  "inference_real_wings.py"])
def test_notebook(name, monkeypatch):
    if name == "inference_real_wings.py":
        if not WINGS.is_dir():
            pytest.skip(f"shared wing images not found at {WINGS} (set WINGOPT_WINGS)")
        monkeypatch.setenv("WINGOPT_WINGS", str(WINGS))
        monkeypatch.setenv("WINGOPT_REQUIRE_WINGS", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("WINGOPT_SMALL", "1")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    runpy.run_path(str(NB / name), run_name="__main__")
    plt.close("all")


def test_notebooks_are_jupytext():
    jupytext = pytest.importorskip("jupytext")
    for name in ["inference_recovery.py", "inference_tension.py", "inference_real_wings.py"]:
        nb = jupytext.read(NB / name)
        assert len(nb.cells) >= 3
