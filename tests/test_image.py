import json

import cv2
import numpy as np
import pytest

import clumpcore as cc
from clumpcore import synthetic as sy


def write(path, img):
    assert cv2.imwrite(str(path), img)
    return path


@pytest.fixture
def disc_img():
    return sy.rasterize(sy.disc(), 120, margin=10)


def test_both_polarities_grey_colour_and_16bit_agree(tmp_path, disc_img):
    ref = cc.measure(cc.grains_from_mask(disc_img > 0).grains[0])
    variants = {
        "white.png": disc_img * 255,
        "black.png": (1 - disc_img) * 255,
        "grey.png": (disc_img * 150 + 50).astype(np.uint8) + np.random.default_rng(0).integers(0, 20, disc_img.shape).astype(np.uint8),
        "colour.png": np.dstack([disc_img * 200] * 3).astype(np.uint8),
        "deep.png": disc_img.astype(np.uint16) * 60000,
    }
    for name, img in variants.items():
        gs = cc.read_grains(write(tmp_path / name, img))
        assert len(gs) == 1, name
        m = cc.measure(gs[0])
        assert m.d == pytest.approx(ref.d, rel=1e-3), name
        assert m.R == pytest.approx(ref.R, abs=0.02), name


def test_border_holes_and_small_grains_are_skipped_with_reasons(tmp_path):
    img = np.zeros((200, 300), np.uint8)
    img[50:120, 40:110] = 255            # good grain
    img[0:30, 150:200] = 255             # touches the border
    img[60:140, 180:260] = 255
    img[90:100, 210:220] = 0             # hole
    img[170:175, 20:25] = 255            # tiny
    gs = cc.read_grains(write(tmp_path / "multi.png", img), min_area=100)
    assert len(gs) == 1
    reasons = " | ".join(r for _, _, r in gs.skipped)
    assert "border" in reasons and "hole" in reasons and "too small" in reasons


def test_segmentation_mask_with_boundary_lines(tmp_path):
    img = np.zeros((100, 100), np.uint8)
    img[20:80, 20:80] = 1
    img[20:80, 50] = 2                   # boundary line between two touching grains
    gs = cc.read_grains(write(tmp_path / "m.png", img))
    assert len(gs) == 2
    assert all(g.bbox[2] < 35 for g in gs)


def test_geojson_polygons_and_provenance(tmp_path):
    sq = [[10, 10], [110, 10], [110, 60], [10, 60], [10, 10]]
    holey = {"type": "Polygon", "coordinates": [sq, [[20, 20], [30, 20], [30, 30], [20, 20]]]}
    doc = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [sq]}},
        {"type": "Feature", "geometry": holey},
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": [0, 0]}}]}
    p = tmp_path / "g.geojson"
    p.write_text(json.dumps(doc))
    gs = cc.read_grains(p)
    assert len(gs) == 1 and gs[0].source == str(p) and gs[0].label == 0
    m = cc.measure(gs[0])
    assert m.S_box == pytest.approx(0.5, rel=1e-12)
    assert m.S == pytest.approx(0.5, abs=0.003)   # corner smoothing and the tie average (test_shape)
    assert len(gs.skipped) == 2


def test_folder_reads_sorted_files(tmp_path, disc_img):
    write(tmp_path / "b.png", disc_img * 255)
    write(tmp_path / "a.png", disc_img * 255)
    gs = cc.read_grains(tmp_path)
    assert [g.source.split("/")[-1] for g in gs] == ["a.png", "b.png"]


@pytest.mark.parametrize("img,msg", [
    (np.zeros((50, 50), np.uint8), "uniform"),
    (np.full((50, 50), 255, np.uint8), "uniform"),
])
def test_empty_and_full_images_are_errors(tmp_path, img, msg):
    with pytest.raises(ValueError, match=msg):
        cc.read_grains(write(tmp_path / "x.png", img))


def test_noise_image_gives_no_crash(tmp_path):
    rng = np.random.default_rng(1)
    img = rng.integers(0, 255, (80, 80)).astype(np.uint8)
    gs = cc.read_grains(write(tmp_path / "noise.png", img), min_area=50)
    for g in gs:  # whatever survives must measure or raise a clear error
        try:
            cc.measure(g)
        except ValueError:
            pass


def test_unreadable_and_missing_files(tmp_path):
    p = tmp_path / "bad.png"
    p.write_bytes(b"not an image")
    with pytest.raises(ValueError, match="not a readable image"):
        cc.read_grains(p)
    with pytest.raises(FileNotFoundError):
        cc.read_grains(tmp_path / "missing.png")


def test_real_data_counts(grains_dir):
    # 217 components of >= 2000 px, as the data's NOTICE states; 48 of them lie against the
    # mask's frame (cut) and are refused since 0.6.0 (tests/test_image_real.py)
    mask = cv2.imread(str(grains_dir / "barton_creek_mask.png"), cv2.IMREAD_UNCHANGED) == 1
    assert len(cc.grains_from_mask(mask, min_area=2000, connectivity=4, edge_margin=1)) == 217
    assert len(cc.read_grains(grains_dir / "barton_creek_mask.png", min_area=2000)) == 217 - 48
    gs = cc.read_grains(grains_dir / "torrey_pines_grains.geojson")
    assert len(gs) + len(gs.skipped) == 379
    one = cc.read_grains(grains_dir / "o1.png")
    assert len(one) == 1


def test_rotated_masks_keep_the_grain_whole_at_any_angle():
    img = np.zeros((20, 90), np.uint8)
    img[5:15, 3:87] = 255                        # a 10 x 84 bar filling most of the canvas
    crop = lambda a: a[np.ix_(a.any(1), a.any(0))]
    same, quarter, oblique = cc.rotated_masks(img, (0, 90, 37))
    assert np.array_equal(crop(same), img[5:15, 3:87] > 0)
    assert np.array_equal(crop(quarter), (img[5:15, 3:87] > 0).T)   # exact for a quarter turn
    # no angle pushes it over the border, and the area is kept to within the boundary pixels
    for m in (same, quarter, oblique):
        assert not (m[0].any() or m[-1].any() or m[:, 0].any() or m[:, -1].any())
    assert abs(int(oblique.sum()) - 840) < 2 * (84 + 10)


def test_mask_of_outline_gives_back_the_traced_pixels():
    from clumpcore import synthetic as sy

    img = sy.rasterize(sy.rounded_polygon(5, 1.0, 0.3), 120, offset=(0.3, 0.1)) > 0
    g = cc.grains_from_mask(img).grains[0]
    back = cc.mask_of_outline(g.outline, pad=7) > 0
    assert back.sum() == img.sum()
    # same shape up to a translation: align the bounding boxes
    crop = lambda a: a[np.ix_(a.any(1), a.any(0))]
    assert np.array_equal(crop(back), crop(img))
