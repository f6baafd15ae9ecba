"""Image and contour handling: masks on the real wings, hinge selection, CSV input, bad input."""

from pathlib import Path

import numpy as np
import pytest

from wingopt import profiles
from wingopt.cli.infer import infer_main
from wingopt.imaging.hinge import auto_hinge, select_margin
from wingopt.imaging.image import read_image, validate_points
from wingopt.imaging.margin import load_margin
from wingopt.imaging.segmentation import binary_levels, outline_from_mask, wing_mask
from wingopt.imaging.smoothing import curvature_content, smooth_margin
from wingopt.studies import synthetic_margin


def _find_wings():
    from problems._problem_tools import wings_dir

    return wings_dir()


WINGS = _find_wings()
needs_wings = pytest.mark.skipif(not WINGS.is_dir(), reason=f"{WINGS} absent")


@pytest.fixture
def wings():
    """The shared wing images; skips (with the reason) when the folder is absent."""
    if not WINGS.is_dir():
        pytest.skip(f"shared wing images not found at {WINGS} (set WINGOPT_WINGS)")
    return WINGS


def test_smoothing_ends_pinned():
    xy, _ = synthetic_margin(profiles.asymmetric_bump(), points=500)
    g = smooth_margin(xy + 1e-4 * np.random.default_rng(0).standard_normal(xy.shape))
    assert g.y[0] == 0 and g.y[-1] == 0 and g.dphi[0] == 0 and g.dphi[-1] == 0
    assert abs(g.s[-1] - 1) < 1e-12 and g.width > 0 and g.rule == "gcv"
    assert 5e-5 < g.noise < 2e-4


@needs_wings
@pytest.mark.parametrize(
    "name, method",
    [("drosophila_mlmorph_63006.jpg", "texture"), ("mosquito_balrog_cx_pipiens_01.png", "mask")],
)
def test_real_masks(name, method):
    im = read_image(WINGS / name)
    mask, used = wing_mask(im)
    assert used.startswith(method) and 0.2 < mask.mean() < 0.7
    pts, info = load_margin(WINGS / name)
    assert pts.shape[0] > 300 and pts[0, 1] < pts[-1, 1]  # anterior = upper hinge point


def test_no_wing_image(tmp_path):
    from skimage import io

    p = tmp_path / "blank.png"
    io.imsave(p, np.full((60, 80), 200, dtype=np.uint8), check_contrast=False)
    with pytest.raises(ValueError, match="no wing"):
        load_margin(p)
    assert infer_main([str(p), "--out", str(tmp_path / "o")]) != 0


def test_hinge_off_contour():
    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    ell = np.column_stack([100 + 80 * np.cos(t), 50 + 30 * np.sin(t)])
    sel = select_margin(ell, [(20, 50), (100, 80)])
    assert sel.points.shape[0] > 200
    with pytest.raises(ValueError, match="off the contour"):
        select_margin(ell, [(20, 50), (100, 50)])


def test_cli_csv(tmp_path, capsys):
    xy, _ = synthetic_margin(profiles.asymmetric_bump(), points=400)
    p = tmp_path / "m.csv"
    np.savetxt(p, 300 * xy, delimiter=",", header="x,y", comments="")
    out = tmp_path / "out"
    assert infer_main([str(p), "--out", str(out), "--band", "4", "--method", "lsq"]) == 0
    for f in [
        "kappa.csv",
        "contour.png",
        "kappa.png",
        "rebuilt.png",
        "tension.csv",
        "summary.json",
    ]:
        assert (out / f).exists(), f
    assert "rebuild error" in capsys.readouterr().out


def test_cli_help_and_errors(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        infer_main(["--help"])
    assert e.value.code == 0
    assert infer_main([str(tmp_path / "missing.png")]) == 2
    assert "error" in capsys.readouterr().err


# ----------------------------------------------------------------------------- masks
def _stalked_ellipse(shape=(160, 300)):
    """An ellipse (blade) with a narrow stalk and a knob on its right (the base)."""
    yy, xx = np.mgrid[: shape[0], : shape[1]]
    m = ((xx - 120) / 95.0) ** 2 + ((yy - 80) / 50.0) ** 2 <= 1
    m |= (xx >= 200) & (xx <= 250) & (np.abs(yy - 80) <= 8)  # stalk
    m |= ((xx - 255) / 12.0) ** 2 + ((yy - 80) / 18.0) ** 2 <= 1  # knob
    return m


def _edge_distance(outline, mask):
    from scipy.spatial import cKDTree

    din = cKDTree(np.argwhere(mask)[:, ::-1]).query(outline)[0]
    dout = cKDTree(np.argwhere(~mask)[:, ::-1]).query(outline)[0]
    return np.maximum(din, dout)


@pytest.mark.parametrize("wing, background", [(255, 0), (90, 255), (0, 200)])
def test_binary_mask_any_polarity(tmp_path, wing, background):
    from skimage import io

    m = _stalked_ellipse()
    im = np.where(m, wing, background).astype(np.uint8)
    p = tmp_path / "mask.png"
    io.imsave(p, im, check_contrast=False)
    pts, info = load_margin(p)
    assert info["mask_method"] == "binary"
    assert np.array_equal(info["mask"], m)
    ed = _edge_distance(info["outline"], m)
    assert ed.max() <= 0.75  # on the edge between wing and background pixels
    # the hinge cut is at the stalk, distal of the knob, not through the knob
    h = info["hinge"]
    assert 200 <= h[:, 0].min() and h[:, 0].max() <= 246, h
    assert np.ptp(h[:, 1]) <= 18
    assert np.array_equal(pts[0], h[0]) and np.array_equal(pts[-1], h[1])  # anterior hinge first


def test_binary_levels_jpeg_like_noise():
    m = _stalked_ellipse()
    rng = np.random.default_rng(1)
    g = np.where(m, 0.3, 0.95) + 0.01 * rng.standard_normal(m.shape)
    assert binary_levels(g) is not None
    photo = np.where(m, 0.5 + 0.2 * rng.random(m.shape), 0.9)
    assert binary_levels(photo) is None
    mask, used = wing_mask(g)
    assert used == "binary" and np.array_equal(mask, m)


def test_base_end_by_concavity():
    """Widths alone cannot tell the ends of an ellipse; a bite (notch) near one end marks the base."""
    yy, xx = np.mgrid[:200, :400]
    m = ((xx - 200) / 150.0) ** 2 + ((yy - 100) / 60.0) ** 2 <= 1
    m &= (xx - 80) ** 2 + (yy - 48) ** 2 > 20**2
    outline = outline_from_mask(m)
    hinge, det = auto_hinge(outline, details=True)
    assert det["base_sign"] * det["axis"][0] < 0  # base at small x
    assert hinge[:, 0].max() < 120


# ----------------------------------------------------------------------------- TPS
def test_tps_round_trip(tmp_path):
    from wingopt.io import tps

    p = tmp_path / "a.tps"
    p.write_text(
        "LM=3\n1 2\n3.5 4\n5 6\nCURVES=2\nPOINTS=2\n0 0\n1 1\nPOINTS=3\n2 2\n3 3\n4 5\n"
        "IMAGE=w1.jpg\nID=7\nSCALE=0.01\nLM=2\n10 20\n30 40\nIMAGE=w2.jpg\nID=8\n"
    )
    recs = tps.read_tps(p)
    assert len(recs) == 2 and recs[0].id == "7" and recs[0].image == "w1.jpg"
    assert recs[0].scale == 0.01 and recs[1].scale is None
    assert recs[0].landmarks.shape == (3, 2) and len(recs[0].curves) == 2
    assert recs[0].curves[1].shape == (3, 2)
    q = tmp_path / "b.tps"
    tps.write_tps(q, recs)
    back = tps.read_tps(q)
    for a, b in zip(recs, back):
        assert a.id == b.id and a.image == b.image and a.scale == b.scale and a.index == b.index
        assert np.array_equal(a.landmarks, b.landmarks)
        assert len(a.curves) == len(b.curves)
        assert all(np.array_equal(c, d) for c, d in zip(a.curves, b.curves))
    px = tps.to_pixels(recs[1].landmarks, 100)
    assert np.array_equal(px, [[10, 80], [30, 60]])
    assert np.array_equal(tps.from_pixels(px, 100), recs[1].landmarks)
    h = tps.hinge_from_landmarks(recs[0], (1, 3), 50)
    assert np.array_equal(h, [[1, 48], [5, 44]])
    with pytest.raises(ValueError, match="out of range"):
        tps.hinge_from_landmarks(recs[0], (1, 4), 50)
    assert tps.find_record(recs, "/x/y/w2.png").id == "8"


def test_tps_bad_files(tmp_path):
    from wingopt.io import tps

    p = tmp_path / "bad.tps"
    p.write_text("LM=3\n1 2\n3 4\n")
    with pytest.raises(ValueError, match="ends inside"):
        tps.read_tps(p)
    p.write_text("")
    with pytest.raises(ValueError, match="no LM= records"):
        tps.read_tps(p)
    p.write_text("LM=1\n1 x\n")
    with pytest.raises(ValueError, match="line 2"):
        tps.read_tps(p)


def test_mlmorph_landmarks_on_image(wings):
    """The ml-morph TPS y runs up from the image bottom: landmarks land inside the wing."""
    from wingopt.io import tps

    recs = tps.read_tps(wings / "drosophila_mlmorph_tps-example.tps")
    f = wings / "drosophila_mlmorph_63001.jpg"
    im = read_image(f)
    mask, _ = wing_mask(im)
    rec = tps.find_record(recs, f)
    inside = lambda p: mask[
        np.clip(p[:, 1].round().astype(int), 0, im.shape[0] - 1),
        np.clip(p[:, 0].round().astype(int), 0, im.shape[1] - 1),
    ]
    assert inside(tps.to_pixels(rec.landmarks, im.shape[0])).all()
    assert not inside(tps.to_pixels(rec.landmarks, im.shape[0], y_up=False)).all()
    pts, info = load_margin(f, tps.LandmarkHinge(wings / "drosophila_mlmorph_tps-example.tps"))
    assert "landmarks" in info["rule"] and 0.15 < info["curvature"].chord < 0.3


def test_binary_masks_on_edge(wings):
    for f in sorted(wings.glob("mask_salcedo_*.png")):
        pts, info = load_margin(f)
        assert info["mask_method"] == "binary"
        assert _edge_distance(info["outline"], info["mask"]).max() <= 0.75, f.name
    # the bee's base is on the right
    pts, info = load_margin(wings / "mask_salcedo_Hymenoptera_b1.png")
    assert info["hinge"][:, 0].min() > 0.85 * info["image"].shape[1]


# ----------------------------------------------------------------------------- bad input
def _write_csv(path, xy):
    np.savetxt(path, xy, delimiter=",", header="x,y", comments="")


def test_bad_csvs(tmp_path):
    xy, _ = synthetic_margin(profiles.asymmetric_bump(), points=100)
    p = tmp_path / "inf.csv"
    xy2 = xy.copy()
    xy2[5, 1] = np.inf
    _write_csv(p, xy2)
    with pytest.raises(ValueError, match="non-finite"):
        load_margin(p)
    p = tmp_path / "empty.csv"
    p.write_text("")
    with pytest.raises(ValueError, match="empty"):
        load_margin(p)
    p = tmp_path / "one.csv"
    p.write_text("x\n" + "\n".join(str(v) for v in xy[:, 0]))
    with pytest.raises(ValueError, match="single column"):
        load_margin(p)
    p = tmp_path / "few.csv"
    _write_csv(p, xy[::30])
    with pytest.raises(ValueError, match="at least 10"):
        load_margin(p)


def test_self_intersecting_curves(tmp_path):
    # open curve that crosses itself at the origin: x = sin 2t, y = sin t, t slightly beyond [0, pi]
    t = np.linspace(-0.2, np.pi + 0.2, 300)
    fig8 = np.column_stack([np.sin(2 * t), np.sin(t)])
    with pytest.raises(ValueError, match="self-intersecting"):
        validate_points(fig8)
    p = tmp_path / "fig8_open.csv"
    _write_csv(p, fig8)
    with pytest.raises(ValueError, match="self-intersecting"):
        load_margin(p)
    # the closed figure-eight (t in [0, 2 pi]) read as an outline
    t = np.linspace(0, 2 * np.pi, 400)
    p = tmp_path / "fig8_closed.csv"
    _write_csv(p, np.column_stack([np.sin(2 * t), np.sin(t)]))
    with pytest.raises(ValueError, match="self-intersecting"):
        load_margin(p)


def test_corrupt_image(tmp_path):
    p = tmp_path / "broken.jpg"
    p.write_bytes(b"\xff\xd8\xff\xe0 this is not really a jpeg" * 3)
    with pytest.raises(ValueError, match="not a readable image"):
        load_margin(p)
    p = tmp_path / "empty.png"
    p.write_bytes(b"")
    with pytest.raises(ValueError, match="not a readable image"):
        load_margin(p)


def test_curvature_content():
    x = np.linspace(0, 1, 200)
    straight = np.column_stack([x, 1e-3 * np.sin(7 * x)])
    cc = curvature_content(straight)
    assert cc.straight and cc.height < 0.01 and cc.chord > 0.99
    xy, _ = synthetic_margin(profiles.asymmetric_bump(), points=300)
    cc = curvature_content(xy)
    assert not cc.straight and cc.height > 0.1 and cc.turning > 1.0


def test_photograph_on_a_flat_canvas_is_segmented_inside_it():
    """A textured wing in a photograph (smooth, noisy background) pasted, rotated, on a flat
    canvas: auto must not take the photograph's rectangle for the wing (the plain-mask route)."""
    from scipy import ndimage as ndi

    rng = np.random.default_rng(3)
    m = _stalked_ellipse((200, 340))
    photo = 0.75 + 0.01 * rng.standard_normal(m.shape)  # background: smooth + sensor noise
    photo[m] = 0.6 + 0.12 * rng.standard_normal(int(m.sum()))  # wing: textured
    canvas = np.full((420, 520), 0.9)
    yy, xx = np.mgrid[:420, :520]
    a = np.radians(30)
    u = np.cos(a) * (xx - 260) + np.sin(a) * (yy - 210) + 170  # rotated photograph coordinates
    v = -np.sin(a) * (xx - 260) + np.cos(a) * (yy - 210) + 100
    inside = (u >= 0) & (u <= 339) & (v >= 0) & (v <= 199)
    canvas[inside] = ndi.map_coordinates(photo, [v[inside], u[inside]], order=0)
    truth = np.zeros_like(inside)
    truth[inside] = ndi.map_coordinates(m.astype(float), [v[inside], u[inside]], order=0) > 0.5
    mask, method = wing_mask(canvas)
    assert method.startswith("texture")
    iou = np.sum(mask & truth) / np.sum(mask | truth)
    assert iou > 0.8, iou


@pytest.mark.parametrize("r", [1, 2, 6, 8])
@pytest.mark.parametrize("seed", [0, 1])
def test_disk_morphology_is_exactly_scipys(r, seed):
    """The row-decomposed disk erosion and dilation equal scipy's with skimage's disk, borders included."""
    from scipy import ndimage as ndi
    from skimage import morphology

    from wingopt.imaging.raster import disk_morphology

    rng = np.random.default_rng(seed)
    m = ndi.gaussian_filter(rng.random((67, 91)), 2.5) > 0.5
    m[:3] = True  # the wing touching the border
    m[:, -2:] = True
    fp = morphology.disk(r)
    assert np.array_equal(disk_morphology(m, r, True), ndi.binary_erosion(m, fp))
    assert np.array_equal(disk_morphology(m, r, False), ndi.binary_dilation(m, fp))
    # narrow images: rows shorter than the disk, one and two columns
    for w in (1, 2, 3, 2 * r + 3):
        n = rng.random((23, w)) > 0.3
        assert np.array_equal(disk_morphology(n, r, True), ndi.binary_erosion(n, fp)), w
        assert np.array_equal(disk_morphology(n, r, False), ndi.binary_dilation(n, fp)), w


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fill_holes_and_interior_are_exactly_scipys(seed):
    """Hole filling by labelling and the 4-neighbour erosion by slices equal scipy's, borders included."""
    from scipy import ndimage as ndi

    from wingopt.imaging.raster import fill_holes, interior

    rng = np.random.default_rng(seed)
    for shape in ((67, 91), (1, 9), (9, 1), (2, 2)):
        m = ndi.gaussian_filter(rng.random(shape), 1.5) > 0.5
        m[0, : shape[1] // 2] = True
        assert np.array_equal(fill_holes(m), ndi.binary_fill_holes(m)), shape
        for border in (False, True):
            assert np.array_equal(interior(m, border), ndi.binary_erosion(m, border_value=border))
    assert fill_holes(np.ones((4, 5), bool)).all()
    ring = np.zeros((7, 7), bool)
    ring[1:6, 1:6] = True
    ring[3, 3] = False
    assert fill_holes(ring)[3, 3] and not fill_holes(ring)[0, 0]


def test_photograph_polarity_does_not_matter():
    """A wing darker than its background and the same photograph inverted give the same mask:
    the dark route of one is the bright route of the other."""
    m = _stalked_ellipse((170, 320))
    rng = np.random.default_rng(4)
    yy, xx = np.mgrid[: m.shape[0], : m.shape[1]]
    g = 0.8 + 0.1 * xx / m.shape[1] - 0.35 * m + 0.03 * rng.standard_normal(m.shape)
    g = np.clip(g, 0, 1)
    a, used_a = wing_mask(g)
    b, used_b = wing_mask(1.0 - g)
    assert (
        used_b
        == {
            "dark": "bright",
            "bright": "dark",
            "texture": "texture",
            "texture+dark": "texture+bright",
            "texture+bright": "texture+dark",
        }[used_a]
    )
    assert np.mean(a != b) < 1e-3
    dark, _ = wing_mask(g, method="dark")
    bright, _ = wing_mask(1.0 - g, method="bright")
    assert np.array_equal(dark, bright)
    assert (dark & m).sum() / (dark | m).sum() > 0.95


def test_noise_image_has_no_wing_like_object(tmp_path, capsys):
    """Random noise (grey or colour) is 'no wing-like object', not a rebuild miss; the shipped
    real wing passes the same check."""
    from skimage import io

    from wingopt.imaging.segmentation import NoWingFound

    rng = np.random.default_rng(0)
    grey, rgb = tmp_path / "noise.png", tmp_path / "noise_rgb.png"
    io.imsave(grey, (rng.random((300, 400)) * 255).astype(np.uint8), check_contrast=False)
    io.imsave(rgb, (rng.random((480, 632, 3)) * 255).astype(np.uint8), check_contrast=False)
    for p in (grey, rgb):
        with pytest.raises(NoWingFound, match="no wing-like object"):
            load_margin(p)
        assert infer_main([str(p), "--out", str(tmp_path / "o")]) == 2
        assert "no wing-like object" in capsys.readouterr().err
    real = Path(__file__).resolve().parent / "data" / "wings" / "mosquito_balrog_ae_aegypti_01.png"
    pts, info = load_margin(real)
    assert pts.shape[0] > 300
    pytest.importorskip("pandas")
    from wingopt.batch import infer_many

    rows = infer_many([rgb], progress=False, qc=False).wings
    assert rows.loc[0, "status"] == "NO_WING_FOUND" and "no wing-like" in rows.loc[0, "message"]
