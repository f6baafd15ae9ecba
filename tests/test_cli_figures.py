"""The gallery shows what the code makes: the committed figures of the quick problem scripts
match a fresh ``wingopt reproduce`` (same size in pixels, close pixels).  CI checks every
figure the same way (``bash tools/docs.sh --check-figures``); these run in the test suite."""

import importlib.util
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.image import imread

from wingopt import cli

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
QUICK = [
    "fig2b_elastica",
    "fig2c_nonuniform",
    "fig4b_pressure",
    "fig5_case_study",
    "fig6_species",
    "sec23_fixed_area",
]  # a few seconds together


def _check_module():
    spec = importlib.util.spec_from_file_location(
        "figures_check", ROOT / "tools" / "figures_check.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    assert cli.main(["reproduce", *QUICK, "--out", str(out), "-q"]) == 0
    return out


@pytest.mark.parametrize("name", QUICK)
def test_committed_figure_is_what_the_script_makes(fresh, name):
    check = _check_module()
    committed = sorted((FIGURES / name).glob("*.png"))
    assert committed, f"docs/figures/{name} has no figure"
    for fig in committed:
        new = fresh / name / fig.name
        assert new.is_file(), f"{name} no longer writes {fig.name}"
        assert check.differs(fig, new) is None, (
            f"docs/figures/{name}/{fig.name}: {check.differs(fig, new)}; "
            "refresh with bash tools/docs.sh --reproduce"
        )


def test_the_comparison_sees_a_changed_figure(fresh, tmp_path):
    """A changed curve or a changed size fails the check (the check itself can fail)."""
    check = _check_module()
    src = fresh / "fig2b_elastica" / "fig2b_elastica.png"
    img = imread(src)[..., :3].copy()
    img[100:160, 200:400] = 0.0  # a blacked-out block: 12,000 pixels of 400,000
    plt.imsave(tmp_path / "changed.png", img)
    assert "pixels differ" in check.differs(src, tmp_path / "changed.png")
    plt.imsave(tmp_path / "smaller.png", img[:-2])
    assert check.differs(src, tmp_path / "smaller.png").startswith("size")
    assert check.differs(src, src) is None
    assert np.isclose(check.MAX_CHANGED_FRACTION, 0.002)
