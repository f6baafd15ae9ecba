"""The same wing at any pixel size and orientation: segmentation at the wing's size, the hinge
and the frame independent of the image's axes (timings and 8x memory: benchmarks/inference_scales.py)."""
import numpy as np
import pytest
from scipy.spatial import cKDTree

from problems._problem_tools import wings_dir
from wingopt.inverse import infer_stiffness
from wingopt.inverse.frame import with_frame_check
from wingopt.inverse.image import frame_edges, image_frame, on_frame
from wingopt.inverse.margin import load_margin
from wingopt.inverse.raster import block_mean
from wingopt.inverse.segmentation import outline_from_mask, wing_mask
from wingopt.inverse.smoothing import IMAGE_MIN_WIDTH

WINGS = wings_dir()


@pytest.fixture
def wings():
    if not WINGS.is_dir():
        pytest.skip(f"shared wing images not found at {WINGS} (set WINGOPT_WINGS)")
    return WINGS


def _resized(a, factor):
    from skimage import transform
    b = transform.rescale(a.astype(float), factor, order=1, anti_aliasing=factor < 1,
                          channel_axis=-1 if a.ndim == 3 else None, preserve_range=True)
    return np.clip(np.round(b), 0, 255).astype(a.dtype)


def _turned(a, degrees):
    """Turned anticlockwise on a canvas of the image's own background (its border median)."""
    from skimage import transform
    if degrees % 90 == 0:
        return np.ascontiguousarray(np.rot90(a, degrees // 90))
    g = a.astype(float)
    bg = np.median(np.concatenate([g[0], g[-1], g[:, 0], g[:, -1]]))
    r = transform.rotate(g, degrees, resize=True, order=1, mode="constant", cval=np.nan,
                         preserve_range=True)
    r[np.isnan(r)] = bg
    return np.clip(np.round(r), 0, 255).astype(a.dtype)


def _infer(path):
    pts, info = load_margin(path)
    return with_frame_check(infer_stiffness(pts, min_width=IMAGE_MIN_WIDTH), info), info


def _textured_wing(shape=(240, 420), seed=0):
    """A pale textured blade on a stalk running off the right edge, on a smooth background."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:shape[0], :shape[1]]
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
    assert route1 == route4 == "texture" and d1["factor"] == 1 and d4["factor"] >= 2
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
    mid = 0.5 * (corners[1] + corners[2])                 # on side 1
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
        assert est.rebuild_error < est0.rebuild_error + 0.006, (k, est.rebuild_error, est0.rebuild_error)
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
        assert info["frame"].runs and info["frame"].runs[0].in_margin == 0   # the base on the photo's edge


def test_mask_outline_in_full_coordinates():
    """outline_from_mask traces the bounding box only: the same outline as on the whole image."""
    m = np.zeros((60, 80), dtype=bool)
    m[10:30, 20:70] = True
    m[30:50, 40:45] = True
    xy = outline_from_mask(m)
    assert xy[:, 0].min() == 19.5 and xy[:, 0].max() == 69.5 and xy[:, 1].min() == 9.5
