"""The same wing at any pixel size and orientation: segmentation at the wing's size, the hinge
and the frame independent of the image's axes (timings and 8x memory: benchmarks/inference_scales.py)."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from problems._problem_tools import wings_dir
from wingopt.imaging.frame import bridge_gaps, frame_contact, with_frame_check
from wingopt.imaging.hinge import anterior_first, auto_hinge, select_margin
from wingopt.imaging.image import frame_edges, image_frame, on_frame
from wingopt.imaging.margin import load_margin
from wingopt.imaging.raster import block_mean
from wingopt.imaging.segmentation import outline_from_mask, wing_mask
from wingopt.imaging.smoothing import IMAGE_MIN_WIDTH
from wingopt.inverse import infer_stiffness

WINGS = wings_dir()


@pytest.fixture
def wings():
    if not WINGS.is_dir():
        pytest.skip(f"shared wing images not found at {WINGS} (set WINGOPT_WINGS)")
    return WINGS


def _resized(a, factor):
    from skimage import transform

    b = transform.rescale(
        a.astype(float),
        factor,
        order=1,
        anti_aliasing=factor < 1,
        channel_axis=-1 if a.ndim == 3 else None,
        preserve_range=True,
    )
    return np.clip(np.round(b), 0, 255).astype(a.dtype)


def _turned(a, degrees):
    """Turned anticlockwise on a canvas of the image's own background (its border median)."""
    from skimage import transform

    if degrees % 90 == 0:
        return np.ascontiguousarray(np.rot90(a, degrees // 90))
    g = a.astype(float)
    bg = np.median(np.concatenate([g[0], g[-1], g[:, 0], g[:, -1]]))
    r = transform.rotate(
        g, degrees, resize=True, order=1, mode="constant", cval=np.nan, preserve_range=True
    )
    r[np.isnan(r)] = bg
    return np.clip(np.round(r), 0, 255).astype(a.dtype)


def _infer(path):
    pts, info = load_margin(path)
    return with_frame_check(infer_stiffness(pts, min_width=IMAGE_MIN_WIDTH), info), info


def _textured_wing(shape=(240, 420), seed=0):
    """A pale textured blade on a stalk running off the right edge, on a smooth background."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[: shape[0], : shape[1]]
    m = ((xx - 190) / 160.0) ** 2 + ((yy - 120) / 75.0) ** 2 <= 1
    m |= (np.abs(yy - 120) <= 14) & (xx >= 300)
    from scipy import ndimage as ndi

    tex = ndi.gaussian_filter(rng.standard_normal(shape), 0.7)
    g = 0.8 + 0.05 * xx / shape[1] + 0.004 * rng.standard_normal(shape)
    g[m] += 0.08 * tex[m] / tex.std()
    return np.clip(g, 0, 1), m


def test_block_mean_partial_blocks():
    rng = np.random.default_rng(1)
    g = rng.random((23, 31))
    b = block_mean(g, 4)
    assert b.shape == (6, 8)
    assert np.isclose(b[0, 0], g[:4, :4].mean()) and np.isclose(b[-1, -1], g[20:, 28:].mean())
    assert np.isclose(b[2, -1], g[8:12, 28:].mean())


def test_synthetic_wing_at_four_pixel_sizes():
    """The same drawn photograph at 1x and 4x (bilinear): the 4x outline is 4 times the 1x one
    within a pixel of the 1x image, and the mask is segmented at the wing's size."""
    from skimage import transform

    g, truth = _textured_wing()
    m1, route1, d1 = wing_mask(g, details=True)
    g4 = transform.rescale(g, 4, order=1)
    m4, route4, d4 = wing_mask(g4, details=True)
    assert (
        route1 == route4
        and route1.startswith("texture")
        and d1["factor"] == 1
        and d4["factor"] >= 2
    )
    o1 = d1["outline"]
    o4 = (d4["outline"] + 0.5) / 4 - 0.5
    dist = np.r_[cKDTree(o1).query(o4)[0], cKDTree(o4).query(o1)[0]]
    assert np.mean(dist) < 0.6 and np.max(dist) < 3, (np.mean(dist), np.max(dist))
    iou = np.sum(m1 & truth) / np.sum(m1 | truth)
    assert iou > 0.9, iou
    assert m4.shape == g4.shape and abs(m4.mean() - m1.mean()) < 0.01


def test_frame_geometry_of_a_turned_rectangle():
    a = np.radians(30)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    corners = image_frame((100, 200)) @ R.T + 300
    assert frame_edges(image_frame((100, 200))) == ["top", "right", "bottom", "left"]
    names = frame_edges(corners)
    assert sorted(names) == ["bottom", "left", "right", "top"]
    mid = 0.5 * (corners[1] + corners[2])  # on side 1
    pts = np.array([mid, mid + [0.0, 5.0], corners.mean(axis=0)])
    assert list(on_frame(pts, corners, 1.0)) == [1, -1, -1]


@pytest.mark.parametrize("name", ["drosophila_mlmorph_63014.jpg", "drosophila_mlmorph_63050.jpg"])
def test_photographs_at_other_pixel_sizes(wings, tmp_path, name):
    """0.5x, 2x and 4x rebuild as the original does; at 2x and 4x the segmentation runs at the
    original's size (block factor 2, 4) and the outline is the original's, scaled."""
    from skimage import io

    a = io.imread(wings / name)
    est0, info0 = _infer(wings / name)
    assert est0.success
    for k in (0.5, 2, 4):
        p = tmp_path / f"x{k}.png"
        io.imsave(p, _resized(a, k), check_contrast=False)
        est, info = _infer(p)
        assert est.success, (name, k, est.status.name, est.message)
        assert est.rebuild_error < est0.rebuild_error + 0.006, (
            k,
            est.rebuild_error,
            est0.rebuild_error,
        )
        assert not info["truncated"]
        if k > 1:
            assert info["mask_factor"] == k
            o = (info["outline"] + 0.5) / k - 0.5
            d = cKDTree(info0["outline"]).query(o)[0]
            assert np.median(d) < 1.0, (k, np.median(d))


@pytest.mark.parametrize("degrees", [30, 90, 180, 60, 15])
def test_turned_photographs(wings, tmp_path, degrees):
    """Turned by any angle (on a canvas of its own background) the wing succeeds, and the
    hinge is cut where it is cut unturned: the same hinge width within 10 %."""
    from skimage import io

    name = "drosophila_mlmorph_63001.jpg" if degrees in (30, 90) else "drosophila_mlmorph_63031.jpg"
    est0, info0 = _infer(wings / name)
    p = tmp_path / f"turned_{degrees}.png"
    io.imsave(p, _turned(io.imread(wings / name), degrees), check_contrast=False)
    est, info = _infer(p)
    assert est.success, (degrees, est.status.name, est.message)
    assert not info["truncated"]
    w0 = np.hypot(*np.diff(info0["hinge"], axis=0)[0])
    w = np.hypot(*np.diff(info["hinge"], axis=0)[0])
    assert abs(w / w0 - 1) < 0.1, (w, w0)
    if degrees % 90 and name.endswith("63001.jpg"):
        assert (
            info["frame"].runs and info["frame"].runs[0].in_margin == 0
        )  # the base on the photo's edge


def test_mask_outline_in_full_coordinates():
    """outline_from_mask traces the bounding box only: the same outline as on the whole image."""
    m = np.zeros((60, 80), dtype=bool)
    m[10:30, 20:70] = True
    m[30:50, 40:45] = True
    xy = outline_from_mask(m)
    assert xy[:, 0].min() == 19.5 and xy[:, 0].max() == 69.5 and xy[:, 1].min() == 9.5


def _costal_wing():
    """A blade with a straight costa along the top and a bowed hind margin, its stalk (the base)
    running off the right edge: (outline, image shape)."""
    yy, xx = np.mgrid[:120, :200]
    m = (((xx - 90) / 80) ** 2 + ((yy - 25) / 70) ** 2 <= 1) & (yy >= 25)
    m |= (xx >= 150) & (yy >= 25) & (yy <= 45)
    return outline_from_mask(m), m.shape


@pytest.mark.parametrize("mirror", [False, True])
@pytest.mark.parametrize("degrees", [0, 37, 90, 135, 180, 250, 315])
def test_anterior_hinge_point_does_not_depend_on_the_frame(degrees, mirror):
    """The outline turned by any angle, and mirrored: the automatic hinge cuts the stalk, costal
    point first (the straighter half of the margin), not the one with the smaller y."""
    xy, shape = _costal_wing()
    h0 = auto_hinge(xy, image_shape=shape)
    assert h0[0, 1] < h0[1, 1]  # the costa is at the top of the drawing
    a = np.radians(degrees)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    if mirror:
        R = R @ np.diag([-1.0, 1.0])
    c = np.array([100.0, 60.0])
    frame = (image_frame(shape) - c) @ R.T + c
    xy2 = (xy - c) @ R.T + c
    h = auto_hinge(xy2, frame=frame, frame_tolerance=1.0)
    back = (h - c) @ R + c  # in the drawing's coordinates
    # the stalk is as wide all along, so the cut may move along it; its ends may not swap
    assert np.allclose(back[:, 1], h0[:, 1], atol=1.5) and np.all(back[:, 0] > 150), (back, h0)


def test_anterior_first_of_a_margin_either_way():
    t = np.linspace(0.0, 1.0, 60)
    costa = np.column_stack([5 * t, 1 + 0.1 * np.sin(np.pi * t)])
    hind = np.column_stack([5 * t[::-1], -2 * np.sin(np.pi * t[::-1])])
    margin = np.vstack([costa, hind[1:]])
    assert anterior_first(margin) and not anterior_first(margin[::-1])
    assert anterior_first(margin * [-1, 1]) and anterior_first(3 * margin @ [[0, 1], [-1, 0]])
    with pytest.raises(ValueError, match="margin"):
        anterior_first(np.zeros((2, 2)))


def test_a_notch_at_the_cut_does_not_hide_a_truncation():
    """A blade cut by the left edge, the mask notched where the frame cuts it: the two runs
    either side of the notch are one cut (bridge_gaps), longer than a hinge cut explains."""
    yy, xx = np.mgrid[:200, :300]
    m = ((xx + 10) / 200.0) ** 2 + ((yy - 100) / 60.0) ** 2 <= 1
    m[95:108, :8] = False
    xy = outline_from_mask(m)
    sel = select_margin(xy, image_shape=m.shape)
    split = frame_contact(xy, sel.points, sel.hinge, m.shape, bridge=0.0)
    fc = frame_contact(xy, sel.points, sel.hinge, m.shape)
    assert not split.truncated and len(split.runs) == 2
    assert fc.truncated and fc.runs[0].edge == "left" and fc.runs[0].length > 120, fc.runs
    assert bridge_gaps([1, 1, -1, 1, -1, 2], [1, 1, 1, 1, 1, 2]).tolist() == [1, 1, 1, 1, -1, 2]


def test_auto_route_takes_the_edge_and_keeps_the_pale_lobe():
    """A blade darker than its background with a pale textured lobe: the dark route loses the
    lobe, the texture route's outline lies outside the blade's edge; the auto route combines
    them ("texture+dark") and matches the drawing better than either."""
    from scipy import ndimage as ndi

    rng = np.random.default_rng(3)
    shape = (240, 420)
    yy, xx = np.mgrid[: shape[0], : shape[1]]
    blade = ((xx - 190) / 160.0) ** 2 + ((yy - 110) / 70.0) ** 2 <= 1
    lobe = ((xx - 300) / 45.0) ** 2 + ((yy - 185) / 30.0) ** 2 <= 1
    truth = blade | lobe
    tex = ndi.gaussian_filter(rng.standard_normal(shape), 0.7)
    g = 0.8 + 0.05 * xx / shape[1] + 0.004 * rng.standard_normal(shape)
    g[truth] += 0.06 * tex[truth] / tex.std()
    g[blade] -= 0.25
    g = ndi.gaussian_filter(g, 0.7)

    def iou(m):
        return np.sum(m & truth) / np.sum(m | truth)

    auto, route = wing_mask(g)
    texture, _ = wing_mask(g, method="texture")
    dark, _ = wing_mask(g, method="dark")
    assert route == "texture+dark"
    assert np.mean(dark[lobe]) < 0.3 and np.mean(auto[lobe]) > 0.8
    assert iou(auto) > 0.97 and iou(auto) > iou(texture) + 0.05 and iou(auto) > iou(dark) + 0.05
    inverted, route_b = wing_mask(1.0 - g)
    assert route_b == "texture+bright" and np.mean(inverted != auto) < 1e-3


def _mirrored(a):
    return np.ascontiguousarray(a[:, ::-1])


@pytest.mark.slow
@pytest.mark.parametrize(
    "name, variant",
    [
        ("mosquito_balrog_wing-example-1_raw.png", "0.5x"),
        ("mosquito_balrog_wing-example-1_raw.png", "2x"),
        ("drosophila_mlmorph_63036.jpg", "0.5x"),
        ("drosophila_mlmorph_63036.jpg", "4x"),
        ("drosophila_mlmorph_63036.jpg", "turned 30"),
        ("drosophila_mlmorph_63036.jpg", "mirrored"),
        ("drosophila_mlmorph_63071.jpg", "2x"),
        ("drosophila_mlmorph_63025.jpg", "0.5x"),
        ("drosophila_mlmorph_63064.jpg", "turned 135"),
        ("mosquito_balrog_wing-example-1_raw.png", "turned 250"),
    ],
)
def test_hard_photographs_at_other_sizes_and_orientations(wings, tmp_path, name, variant):
    """The variants that missed 2 % when the texture route's halo was the outline (or the fit
    sat near 2 %): each rebuilds, and the anterior hinge point is the original's, moved."""
    from skimage import io

    a = io.imread(wings / name)
    if variant.endswith("x"):
        b = _resized(a, float(variant[:-1]))
    elif variant == "mirrored":
        b = _mirrored(a)
    else:
        b = _turned(a, int(variant.split()[1]))
    p = tmp_path / "variant.png"
    io.imsave(p, b, check_contrast=False)
    est, info = _infer(p)
    assert est.success, (name, variant, est.status.name, est.message)
    assert est.rebuild_error <= 0.02 and not info["truncated"]
    if variant == "mirrored":
        _, info0 = _infer(wings / name)
        W = a.shape[1]
        h0 = info0["hinge"] * [-1, 1] + [W - 1, 0]
        assert np.allclose(info["hinge"], h0, atol=3.0), (info["hinge"], h0)


@pytest.mark.slow
@pytest.mark.parametrize("half", ["right", "left", "top", "bottom"])
def test_raw_mosquito_halves_are_truncated(wings, tmp_path, half):
    """The raw mosquito photograph cut through the blade (its right half is cut where the
    mask has a notch at the frame): TRUNCATED, never SUCCESS."""
    from skimage import io

    a = io.imread(wings / "mosquito_balrog_wing-example-1_raw.png")
    H, W = a.shape[:2]
    b = {
        "left": a[:, : W // 2],
        "right": a[:, W // 2 :],
        "top": a[: H // 2],
        "bottom": a[H // 2 :],
    }[half]
    p = tmp_path / f"{half}.png"
    io.imsave(p, np.ascontiguousarray(b), check_contrast=False)
    est, info = _infer(p)
    assert not est.success and est.status.name == "TRUNCATED", (half, est.status.name, est.message)
