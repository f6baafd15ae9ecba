"""Image and contour handling: masks on the real wings, hinge selection, CSV input, bad input."""
from pathlib import Path

import numpy as np
import pytest

from wingopt.inverse import contour
from wingopt.cli.infer import infer_main
from wingopt.inverse.methods import synthetic_margin
from wingopt import profiles

WINGS = Path(__file__).resolve().parents[2] / "shared" / "wings"
needs_wings = pytest.mark.skipif(not WINGS.is_dir(), reason="../shared/wings absent")


def test_smoothing_ends_pinned():
    xy, _ = synthetic_margin(profiles.asymmetric_bump(), points=500)
    g = contour.smooth_margin(xy + 1e-4 * np.random.default_rng(0).standard_normal(xy.shape))
    assert g.y[0] == 0 and g.y[-1] == 0 and g.dphi[0] == 0 and g.dphi[-1] == 0
    assert abs(g.s[-1] - 1) < 1e-12 and g.width > 0 and g.rule == "gcv"
    assert 5e-5 < g.noise < 2e-4


@needs_wings
@pytest.mark.parametrize("name, method", [("drosophila_mlmorph_63006.jpg", "texture"),
                                          ("mosquito_balrog_cx_pipiens_01.png", "mask")])
def test_real_masks(name, method):
    im = contour.read_image(WINGS / name)
    mask, used = contour.wing_mask(im)
    assert used == method and 0.2 < mask.mean() < 0.7
    pts, info = contour.load_margin(WINGS / name)
    assert pts.shape[0] > 300 and pts[0, 1] < pts[-1, 1]      # anterior = upper hinge point


def test_no_wing_image(tmp_path):
    from skimage import io
    p = tmp_path / "blank.png"
    io.imsave(p, np.full((60, 80), 200, dtype=np.uint8), check_contrast=False)
    with pytest.raises(ValueError, match="no wing"):
        contour.load_margin(p)
    assert infer_main([str(p), "--out", str(tmp_path / "o")]) != 0


def test_hinge_off_contour():
    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    ell = np.column_stack([100 + 80 * np.cos(t), 50 + 30 * np.sin(t)])
    sel = contour.select_margin(ell, [(20, 50), (100, 80)])
    assert sel.points.shape[0] > 200
    with pytest.raises(ValueError, match="off the contour"):
        contour.select_margin(ell, [(20, 50), (100, 50)])


def test_cli_csv(tmp_path, capsys):
    xy, _ = synthetic_margin(profiles.asymmetric_bump(), points=400)
    p = tmp_path / "m.csv"
    np.savetxt(p, 300 * xy, delimiter=",", header="x,y", comments="")
    out = tmp_path / "out"
    assert infer_main([str(p), "--out", str(out), "--band", "4", "--method", "lsq"]) == 0
    for f in ["kappa.csv", "contour.png", "kappa.png", "rebuilt.png", "tension.csv", "summary.json"]:
        assert (out / f).exists(), f
    assert "rebuild error" in capsys.readouterr().out


def test_cli_help_and_errors(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        infer_main(["--help"])
    assert e.value.code == 0
    assert infer_main([str(tmp_path / "missing.png")]) == 2
    assert "error" in capsys.readouterr().err
