"""A wing cut by the image frame: detected on crops of the shared photographs and on drawn
masks, not on the full photographs whose hinge runs off the frame; given hinges override it."""

import json

import numpy as np
import pytest

from problems._problem_tools import wings_dir
from wingopt.cli.infer import infer_main
from wingopt.imaging.frame import frame_contact, with_frame_check
from wingopt.imaging.margin import load_margin
from wingopt.imaging.smoothing import IMAGE_MIN_WIDTH
from wingopt.inverse import infer_stiffness
from wingopt.results import Status

WINGS = wings_dir()
CROPPED = (
    "drosophila_mlmorph_63014.jpg",
    "drosophila_mlmorph_63001.jpg",
    "drosophila_mlmorph_63064.jpg",
    "mosquito_balrog_ae_aegypti_01.png",
    "mask_salcedo_Hymenoptera_b1.png",
)


@pytest.fixture
def wings():
    if not WINGS.is_dir():
        pytest.skip(f"shared wing images not found at {WINGS} (set WINGOPT_WINGS)")
    return WINGS


def _halves(a):
    """The four halves of an image: the wing's tip or base half (left/right: the shared
    photographs have the long axis along x) and its anterior or posterior half (top/bottom)."""
    H, W = a.shape[:2]
    return {
        "left": a[:, : W // 2],
        "right": a[:, W // 2 :],
        "top": a[: H // 2],
        "bottom": a[H // 2 :],
    }


def _save(path, a):
    from skimage import io

    io.imsave(path, np.ascontiguousarray(a), check_contrast=False)
    return path


def test_full_photographs_are_not_truncated(wings):
    names = sorted(p for p in wings.iterdir() if p.suffix.lower() in (".png", ".jpg"))
    assert len(names) >= 20
    for p in names:
        pts, info = load_margin(p)
        assert not info["truncated"], (p.name, info["frame"].message)
        fc = info["frame"]
        assert fc.margin_contact <= 0.05 * fc.margin_length


@pytest.mark.parametrize("name", CROPPED)
def test_halves_are_truncated(wings, tmp_path, name):
    from skimage import io

    a = io.imread(wings / name)
    for side, crop in _halves(a).items():
        p = _save(tmp_path / f"{side}.png", crop)
        try:
            pts, info = load_margin(p)
        except ValueError as exc:  # no wing found is an honest answer too
            assert "no wing" in str(exc), (name, side, exc)
            continue
        assert info["truncated"], (name, side, info["frame"])
        msg = info["frame"].message
        assert msg.startswith("the wing is cut by the image frame along the ") and "edge" in msg
        # a given hinge overrides the rule: the user says where the wing is cut
        pts2, info2 = load_margin(p, info["hinge"])
        assert not info2["truncated"] and info2["frame"].truncated


@pytest.mark.parametrize("name", ["drosophila_mlmorph_63050.jpg", "drosophila_mlmorph_63031.jpg"])
def test_anterior_half_of_a_dark_photograph(wings, tmp_path, name):
    """On these the auto mask of the anterior half is the darker cell between costa and a vein,
    off the frame; the texture route's pale blade runs along the cut and tells."""
    from skimage import io

    p = _save(tmp_path / "top.png", _halves(io.imread(wings / name))["top"])
    pts, info = load_margin(p)
    assert info["truncated"] and "texture route" in info["frame"].message


def test_truncated_estimate_is_a_failure(wings, tmp_path):
    from skimage import io

    a = io.imread(wings / "drosophila_mlmorph_63014.jpg")
    p = _save(tmp_path / "tip_half.png", _halves(a)["left"])
    pts, info = load_margin(p)
    est = with_frame_check(infer_stiffness(pts, min_width=IMAGE_MIN_WIDTH), info)
    assert not est.success and est.status == Status.TRUNCATED
    assert "the fit: " in est.message and "right edge" in est.message
    # the CLI: a non-zero exit, and the summary says why
    out = tmp_path / "out"
    assert infer_main([str(p), "--out", str(out)]) == 1
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "TRUNCATED" and s["success"] is False and s["truncated"] is True


def _ellipse(shape, centre, axes):
    yy, xx = np.mgrid[: shape[0], : shape[1]]
    return ((xx - centre[0]) / axes[0]) ** 2 + ((yy - centre[1]) / axes[1]) ** 2 <= 1


def test_drawn_masks(tmp_path):
    """An elliptic blade on a stalk that runs off the right edge is whole; the same blade
    cut through its middle by the left edge, or along its length by the top edge, is not."""
    H, W = 200, 400
    blade = _ellipse((H, W), (180, 100), (150, 60))
    stalk = (np.abs(np.mgrid[:H, :W][0] - 100) <= 12) & (np.mgrid[:H, :W][1] >= 300)
    whole = blade | stalk
    cases = {
        "whole": (whole, False),
        "tip cut": (whole[:, 180:], True),
        "side cut": (whole[100:], True),
    }
    for label, (m, expected) in cases.items():
        p = _save(tmp_path / f"{label.replace(' ', '_')}.png", np.where(m, 255, 0).astype(np.uint8))
        pts, info = load_margin(p)
        assert info["truncated"] == expected, (label, info["frame"])
    pts, info = load_margin(tmp_path / "whole.png")
    fc = info["frame"]
    assert [r.edge for r in fc.runs] == ["right"] and fc.runs[0].in_margin == 0
    assert abs(fc.runs[0].length - 24) <= 2  # the stalk's 25 rows, edge to edge


def test_frame_contact_bad_input():
    t = np.linspace(0, 2 * np.pi, 100, endpoint=False)
    ell = np.column_stack([50 + 40 * np.cos(t), 50 + 20 * np.sin(t)])
    with pytest.raises(ValueError, match="image_shape"):
        frame_contact(ell, ell[:50], ell[[0, 49]], (0,))
    with pytest.raises(ValueError, match="hinge"):
        frame_contact(ell, ell[:50], ell[:3], (100, 100))
    fc = frame_contact(ell, ell[:50], ell[[0, 49]], (100, 100))
    assert fc.runs == () and not fc.truncated
