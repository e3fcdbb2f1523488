"""Reading the images users have: framed segmentation masks, label images, folders of photos
and masks (the issue on real segmented images)."""
import cv2
import numpy as np
import pytest

import clumpcore as cc
from clumpcore.image import frame_widths, grains_from_labels


def disc(shape, cx, cy, r):
    yy, xx = np.mgrid[:shape[0], :shape[1]]
    return (xx - cx) ** 2 + (yy - cy) ** 2 <= r * r


def framed_mask(frame=2):
    """A 0/1/2 mask of 200 x 300 px with a frame of 2 (the boundary class) ``frame`` px wide:
    one disc cut by the frame, one 1 px clear of it, one well inside, one 3 px clear."""
    h, w = 200, 300
    m = np.zeros((h, w), np.uint8)
    cut = disc((h, w), 60, frame + 10, 25)            # reaches past the frame: cut by it
    near = disc((h, w), 150, frame + 1 + 20, 20)      # top pixel row at frame + 1
    inside = disc((h, w), 150, 110, 30)
    clear3 = disc((h, w), 250, frame + 3 + 20, 20)    # exactly 3 px of clearance
    for g in (cut, near, inside, clear3):
        m[g] = 1
    m[:frame], m[-frame:], m[:, :frame], m[:, -frame:] = 2, 2, 2, 2
    return m


def test_frame_of_a_segmentation_mask_is_found():
    m = framed_mask(2)
    # the top: grains against the frame; the other sides: more than 4 px of background (a
    # margin, where no grain can be cut)
    assert frame_widths(m == 1) == (2, 0, 0, 0)
    m[-3:-2, 100:140] = 1                                  # a grain pixel 2 px in from the bottom
    assert frame_widths(m == 1)[1] == 2
    # a band of background wider than 4 px is a margin, not a frame
    pad = np.pad(m[2:-2, 2:-2] == 1, 10)
    assert frame_widths(pad) == (0, 0, 0, 0)


def test_grains_cut_by_the_frame_are_refused_with_the_reason(tmp_path):
    p = tmp_path / "framed.png"
    assert cv2.imwrite(str(p), framed_mask(2))
    gs = cc.read_grains(p)                               # auto: a 0/1/2 mask
    centres = sorted((round(float(g.outline[:, 0].mean())), round(float(g.outline[:, 1].mean()))) for g in gs)
    assert [c[0] for c in centres] == [150, 250]         # the inside one and the 3 px one
    reasons = [r for _, _, r in gs.skipped]
    assert sum("frame" in r for r in reasons) == 2
    assert any(r.startswith("0 px from the mask's frame") for r in reasons)
    assert any(r.startswith("1 px from the mask's frame") for r in reasons)
    # a smaller margin keeps the grain 1 px clear; the one cut by the frame stays refused
    assert len(cc.read_grains(p, edge_margin=1)) == 3
    with pytest.raises(ValueError, match="edge_margin"):
        cc.read_grains(p, edge_margin=0)


def test_plain_binary_images_count_clearance_from_the_image_edge(tmp_path):
    img = np.zeros((120, 200), np.uint8)
    img[disc(img.shape, 40, 60, 30)] = 255                # 10 px clear
    img[disc(img.shape, 150, 2 + 25, 25)] = 255          # 2 px from the top edge
    gs = cc.read_grains(cv2.imwrite(str(tmp_path / "b.png"), img) and tmp_path / "b.png")
    assert len(gs) == 1
    assert any("2 px from the image edge" in r for _, _, r in gs.skipped)
    assert len(cc.read_grains(tmp_path / "b.png", edge_margin=2)) == 2


def label_image(n_side=8, r=14, seed=0):
    """uint16 labels: touching discs on a jittered lattice, ids shuffled, a 20 px margin."""
    rng = np.random.default_rng(seed)
    pitch = 2 * r
    h = w = n_side * pitch + 40
    lab = np.zeros((h, w), np.uint16)
    ids = rng.permutation(np.arange(1, n_side * n_side + 1)) + 1000
    k = 0
    for i in range(n_side):
        for j in range(n_side):
            cx, cy = 20 + r + j * pitch, 20 + r + i * pitch
            lab[disc(lab.shape, cx, cy, r + 1.5) & (lab == 0)] = ids[k]
            k += 1
    return lab


def test_label_images_read_per_label_as_the_slow_reference_does(tmp_path):
    lab = label_image()
    fast = grains_from_labels(lab, "lab", min_area=10)
    assert len(fast) == 64
    # the reference: each label's own mask over the whole image
    for g in fast.grains[:10]:
        ref = cc.grains_from_mask(lab == g.label, "lab", min_area=10).grains
        assert len(ref) == 1
        assert ref[0].area_px == g.area_px and ref[0].bbox == g.bbox
        assert np.array_equal(ref[0].outline, g.outline)
    # a 16-bit label image is recognised as one (touching grains stay apart), not binarised
    p = tmp_path / "labels.png"
    assert cv2.imwrite(str(p), lab)
    auto = cc.read_grains(p, min_area=10)
    assert len(auto) == 64 and sorted(g.label for g in auto) == sorted(g.label for g in fast)


def test_a_label_in_two_pieces_keeps_the_largest_and_says_so():
    lab = np.zeros((80, 120), np.int32)
    lab[disc(lab.shape, 30, 40, 15)] = 7
    lab[disc(lab.shape, 90, 40, 8)] = 7
    gs = grains_from_labels(lab, "two", min_area=10)
    assert len(gs) == 1 and gs[0].area_px == int(disc(lab.shape, 30, 40, 15).sum())
    # a note, not a skip: the grain is measured (the counts of grains and skips add up)
    assert any("split into 2 pieces" in r for _, _, r in gs.notes) and not gs.skipped


def test_colour_photos_are_refused_as_label_images_and_globs_pick_the_masks(tmp_path):
    rng = np.random.default_rng(0)
    photo = rng.integers(0, 255, (60, 80, 3)).astype(np.uint8)
    assert cv2.imwrite(str(tmp_path / "grain_photo.png"), photo)
    with pytest.raises(ValueError, match="colour image, not a label image"):
        cc.read_grains(tmp_path / "grain_photo.png", kind="labels")
    assert cv2.imwrite(str(tmp_path / "grain_mask.png"), label_image(4))
    gs = cc.read_grains(tmp_path, kind="labels", pattern="*_mask.png", min_area=10)
    assert len(gs) == 16 and {g.source.rsplit("/", 1)[-1] for g in gs} == {"grain_mask.png"}
    with pytest.raises(ValueError, match="matching"):
        cc.read_grains(tmp_path, pattern="*.tif")


@pytest.mark.parametrize("name, kept, refused", [("barton_creek_mask.png", 169, 48),
                                                  ("torrey_pines_beach_mask.png", 127, 25)])
def test_real_masks_lose_their_cut_grains(grains_dir, name, kept, refused):
    # of the grains of >= 2000 px, those against the 1-2 px frame of these masks are cut
    # (their flat side is the frame): kept + refused = the count without the rule
    path = grains_dir / name
    gs = cc.read_grains(path, min_area=2000)
    old = cc.grains_from_mask(cv2.imread(str(path), cv2.IMREAD_UNCHANGED) == 1, str(path), 2000,
                              connectivity=4, edge_margin=1)
    assert len(gs) == kept
    assert len(old) - len(gs) == refused
    # every kept grain has the 3 px of clearance from the frame on every side (its own pixels,
    # the 1s; with its half of the band around them it comes up to 2 px nearer)
    mask = cv2.imread(str(path), cv2.IMREAD_UNCHANGED) == 1
    top, bottom, left, right = frame_widths(mask)
    h, w = mask.shape
    for g in gs:
        x0, y0, bw, bh = g.bbox
        assert min(y0 - top, h - y0 - bh - bottom, x0 - left, w - x0 - bw - right) >= 1


def test_single_grain_image_arrays_are_accepted(tmp_path):
    img = np.zeros((90, 120), np.uint8)
    img[disc(img.shape, 60, 45, 30)] = 255
    ref = cc.measure(cc.read_grains(cv2.imwrite(str(tmp_path / "g.png"), img) and tmp_path / "g.png")[0])
    for arr in (img, img > 0, (img > 0).astype(float), 255 - img):
        m = cc.measure(arr)
        assert m.d == pytest.approx(ref.d, rel=1e-9) and m.R == pytest.approx(ref.R, abs=1e-9)
    assert len(cc.read_grains(img)) == 1
    assert cc.make_clump(img, measure_self=False).n_c > 0
    with pytest.raises(ValueError, match="expected one grain, found 0 .touches the image border"):
        cc.measure(img[:, :60])          # half the disc, cut by the array's edge


def test_lengths_in_mm_with_a_pixel_size():
    img = np.zeros((90, 120), np.uint8)
    img[disc(img.shape, 60, 45, 30)] = 1
    m = cc.measure(img)
    row = m.row(pixel_size_mm=0.02)
    assert row["d_mm"] == pytest.approx(m.d * 0.02) and row["r_ins_mm"] == pytest.approx(m.r_ins * 0.02)
    assert row["area_mm2"] == pytest.approx(m.area * 0.0004)
    with pytest.raises(ValueError, match="pixel size"):
        m.row(pixel_size_mm=0)


def test_label_bounding_boxes_from_row_runs_match_a_brute_force():
    # random overlapping rectangles and discs with large, sparse label values, some against the
    # left and right edges and some in several pieces: every label's box as np.nonzero sees it
    rng = np.random.default_rng(3)
    h, w = 90, 130
    lab = np.zeros((h, w), np.int32)
    for k in range(40):
        val = int(rng.integers(1, 2 ** 31 - 1))
        x0, y0 = int(rng.integers(-5, w - 5)), int(rng.integers(0, h - 5))
        if k % 2:
            lab[y0:y0 + int(rng.integers(3, 25)), max(0, x0):x0 + int(rng.integers(3, 40))] = val
        else:
            lab[disc(lab.shape, x0, y0, rng.uniform(3, 14))] = val
    gs = grains_from_labels(lab, "rand", min_area=1, edge_margin=2)
    found = {g.label: g for g in gs.grains}
    refused = {lab_: r for _, lab_, r in gs.skipped if "edge" in r or "border" in r}
    for val in np.unique(lab[lab > 0]):
        ys, xs = np.nonzero(lab == val)
        box = (int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1)
        near = box[0] < 2 or box[1] < 2 or box[2] > w - 2 or box[3] > h - 2
        assert (int(val) in refused) == near, (val, box)
        if not near and int(val) in found:
            g = found[int(val)]
            # the grain kept (the largest piece) lies inside the label's box
            bx, by, bw, bh = g.bbox
            assert box[0] <= bx and box[1] <= by and bx + bw <= box[2] and by + bh <= box[3]
    assert len(found) > 5 and len(refused) > 3


def _centroid(o):
    x, y = o[:, 0] - o[0, 0], o[:, 1] - o[0, 1]
    c = x * np.roll(y, -1) - np.roll(x, -1) * y
    a = c.sum() / 2
    return np.array([((x + np.roll(x, -1)) * c).sum(), ((y + np.roll(y, -1)) * c).sum()]) / (6 * a) + o[0]


def _matched(a, b, tol=2.0):
    """Pairs (i, j) of grains of a and b whose area centroids lie within tol px."""
    ca = np.array([_centroid(g.outline) for g in a])
    cb = np.array([_centroid(g.outline) for g in b])
    d = np.linalg.norm(ca[:, None] - cb[None], axis=2)
    j = d.argmin(1)
    ok = d[np.arange(len(ca)), j] < tol
    return np.flatnonzero(ok), j[ok]


def _area(o):
    x, y = o[:, 0], o[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def test_sizes_from_a_0_1_2_mask_match_the_same_segmentations_polygons(grains_dir):
    # the mask's 2s are the band drawn about every grain's outline: each grain grows into it by
    # half its width, so its outline runs along the band's mid-line, where the GeoJSON of the same
    # segmentation draws it (before 0.12.0 the grains lost the whole band: d 12.8 % small)
    mask = cc.read_grains(grains_dir / "torrey_pines_mask.png")
    poly = cc.read_grains(grains_dir / "torrey_pines_grains.geojson")
    i, j = _matched(mask.grains, poly.grains)
    assert len(i) > 0.95 * len(mask)
    d_m = np.sqrt([_area(mask[k].outline) for k in i])
    d_g = np.sqrt([_area(poly[k].outline) for k in j])
    ratio = d_m / d_g
    # seen: median ratio 0.9986 (10-90 %: 0.990-1.000), the outline 0.03 px inside the polygon
    assert abs(np.median(ratio) - 1) < 0.01
    assert np.percentile(ratio, 10) > 0.98 and np.percentile(ratio, 90) < 1.02
    offset = (np.array([_area(mask[k].outline) for k in i]) - np.array([_area(poly[k].outline) for k in j])) / \
        np.array([np.sum(np.linalg.norm(np.diff(np.vstack([poly[k].outline, poly[k].outline[:1]]), axis=0), axis=1))
                  for k in j])
    assert abs(np.median(offset)) < 0.15
    # the grain's own pixels decide the edge rule: the same grains are kept as without the band
    old = cc.grains_from_mask(cv2.imread(str(grains_dir / "torrey_pines_mask.png"), cv2.IMREAD_UNCHANGED) == 1,
                              "m", 100, connectivity=4, frame=frame_widths(
                                  cv2.imread(str(grains_dir / "torrey_pines_mask.png"), cv2.IMREAD_UNCHANGED) == 1))
    assert [g.label for g in old] == [g.label for g in mask]


@pytest.mark.parametrize("name", ["torrey_pines_beach_mask.png", "barton_creek_mask.png"])
def test_split_merged_runs_on_real_framed_masks(grains_dir, name, capsys):
    path = grains_dir / name
    whole = cc.read_grains(path)
    assert whole.merged, "the mask has flagged grains"
    cut = cc.read_grains(path, split_merged=True)
    pieces = [g for g in cut if g.parent]
    assert pieces and not cut.merged
    assert {g.parent for g in pieces} <= {g.label for g in whole.merged}
    labels = [g.label for g in cut]
    assert len(set(labels)) == len(labels)              # the pieces' labels collide with no grain's
    # the pieces cover what their grain covered (the neck pixels go to one side or the other)
    for m in whole.merged[:5]:
        got = sum(g.area_px for g in cut if g.parent == m.label)
        small = [r for _, lab, r in cut.skipped if f"of grain {m.label} " in r]
        if not small:
            assert got == pytest.approx(m.area_px, rel=0.02)
    from clumpcore import cli
    assert cli.main(["measure", str(path), "--split-merged"]) == 0
    assert "Traceback" not in capsys.readouterr().err


def test_colour_photos_and_overlays_are_not_read_as_grains(tmp_path, grains_dir):
    # a photo beside its mask in a folder: skipped, saying why; alone, refused; a two-colour
    # RGB mask is still a mask
    rng = np.random.default_rng(1)
    photo = cv2.GaussianBlur(rng.integers(0, 255, (300, 400, 3)).astype(np.uint8), (9, 9), 3)
    assert cv2.imwrite(str(tmp_path / "photo.png"), photo)
    m = cv2.imread(str(grains_dir / "torrey_pines_mask.png"), cv2.IMREAD_UNCHANGED)
    assert cv2.imwrite(str(tmp_path / "mask.png"), m)
    gs = cc.read_grains(tmp_path)
    assert {g.source.rsplit("/", 1)[-1] for g in gs} == {"mask.png"}
    assert any(lab == -1 and "colour image" in r for _, lab, r in gs.skipped)
    with pytest.raises(ValueError, match="colour image with .* colours"):
        cc.read_grains(tmp_path / "photo.png")
    two = np.zeros((120, 160, 3), np.uint8)
    two[:] = (40, 200, 10)
    two[disc((120, 160), 80, 60, 30)] = (250, 250, 250)
    assert cv2.imwrite(str(tmp_path / "rgb_mask.png"), two)
    assert len(cc.read_grains(tmp_path / "rgb_mask.png")) == 1


def test_plot_options_choose_the_pictures_and_warnings_are_one_line(tmp_path, grains_dir, capsys):
    from clumpcore import cli
    path = str(grains_dir / "torrey_pines_beach_mask.png")
    assert cli.main(["measure", path, "--plot", str(tmp_path / "a"), "--plot-max", "9"]) == 0
    pics = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert len(pics) == 10 and "distribution.png" in pics
    capsys.readouterr()
    a, b = (g.label for g in cc.read_grains(path)[3:5])
    assert cli.main(["measure", path, "--plot", str(tmp_path / "b"), "--plot-grains", str(a), str(b), "99999"]) == 0
    err = capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / "b").iterdir()) == [
        "distribution.png", f"torrey_pines_beach_mask_{a:04d}.png", f"torrey_pines_beach_mask_{b:04d}.png"]
    assert "no measured grain labelled 99999" in err
    # the resolution warning (a UserWarning of the API) reads as one line of the command's
    warn = [ln for ln in err.splitlines() if "smaller than 150 px" in ln]
    assert warn and all(ln.startswith(("clumpcore measure: warning:", "warning:")) for ln in warn)
    assert "warnings.warn" not in err and ".py:" not in err
