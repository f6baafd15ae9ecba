"""Inference on the real wings of ../shared/wings (skipped, with the reason, where the folder is absent).

The fast tests assert that three hard cases rebuild within 2 % of L: a small-chord
Drosophila photograph, a mosquito mask and a bee mask.  The slow test runs every
shared image and asserts honesty (success exactly when the estimate's own check
holds, and no success with a rebuild worse than 2 % of L) and that every one succeeds.
"""

import pytest

from problems._problem_tools import wings_dir
from wingopt.imaging.margin import load_margin
from wingopt.imaging.smoothing import IMAGE_MIN_WIDTH
from wingopt.inverse import infer_stiffness
from wingopt.results import Status

WINGS = wings_dir()


@pytest.fixture(scope="module")
def wings():
    if not WINGS.is_dir():
        pytest.skip(f"shared wing images not found at {WINGS} (set WINGOPT_WINGS)")
    files = sorted(p for p in WINGS.iterdir() if p.suffix.lower() in (".jpg", ".png"))
    if not files:
        pytest.skip(f"no images in {WINGS}")
    return files


def _infer(path):
    pts, info = load_margin(path)
    return infer_stiffness(pts, min_width=IMAGE_MIN_WIDTH if info["kind"] == "image" else 0.0)


@pytest.mark.parametrize(
    "name",
    [
        "drosophila_mlmorph_63014.jpg",
        "mosquito_balrog_ae_aegypti_01.png",
        "mask_salcedo_Hymenoptera_b1.png",
    ],
)
def test_hard_wings_rebuild_within_two_percent(wings, name):
    path = WINGS / name
    if not path.exists():
        pytest.skip(f"{name} not in {WINGS}")
    est = _infer(path)
    assert est.success and est.status is Status.SUCCESS, est.message
    assert est.rebuild_error <= 0.02 and est.equilibrium_error < 0.01
    assert est.branch == "wing" and est.stable is not False


@pytest.mark.slow
def test_every_shared_wing_is_honest(wings):
    """Success exactly when the estimate's own check holds, and every full shared image succeeds."""
    misses = []
    for path in wings:
        est = _infer(path)
        assert est.success == (
            est.rebuild_error <= est.max_rebuild_error
            and est.status is not Status.NOT_AN_EQUILIBRIUM
        ), (path.name, est.message)
        if not est.success:
            assert est.message and est.status is not Status.SUCCESS
            misses.append(path.name)
    assert not misses, misses


def test_inverted_photograph_is_segmented_like_the_original(wings, tmp_path):
    """A Drosophila photograph the texture route cannot segment (63050: the dark route does),
    inverted: the bright route gives the same margin and the fit the same rebuild."""
    import numpy as np
    from skimage import io, util

    path = WINGS / "drosophila_mlmorph_63050.jpg"
    if not path.exists():
        pytest.skip(f"{path.name} not in {WINGS}")
    inv = tmp_path / "inverted.png"
    io.imsave(inv, util.invert(io.imread(path)), check_contrast=False)
    (_, i0), (_, i1) = load_margin(path), load_margin(inv)
    assert (i0["mask_method"], i1["mask_method"]) == ("dark", "bright")
    assert np.mean(i0["mask"] != i1["mask"]) < 1e-3
    est = _infer(inv)
    assert est.success and est.rebuild_error <= 0.02, est.message
