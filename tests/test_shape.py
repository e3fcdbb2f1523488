"""Measurement accuracy on analytic shapes with exact answers, robustness and fuzzing.

Tolerances: the issue's targets (R within 0.03 of exact at >= 200 px, 0.06 at 60 px; S within
0.01 of b/a for ellipses). Corner radii below ~4 px cannot be resolved by any smoothing method
(pixel noise is +-0.5 px), so the 60 px cases use the shapes whose corner radius is >= 4 px.
"""
import math

import numpy as np
import pytest
from hypothesis import example, given, settings, strategies as st

import clumpcore as cc
from clumpcore import synthetic as sy


def rotated(shape, ang):
    c, s = math.cos(ang), math.sin(ang)
    f = shape.sdf
    return sy.AnalyticShape(shape.name, lambda x, y: f(c * x + s * y, -s * x + c * y), shape.extent,
                            shape.R, shape.S, shape.r_ins, shape.area)


def measure_raster(shape, dpx, ang=0.0, offset=(0.0, 0.0), **kw):
    img = sy.rasterize(rotated(shape, ang), dpx, offset=offset)
    return cc.measure(cc.grains_from_mask(img > 0).grains[0], **kw)


@pytest.mark.parametrize("dpx", [50, 100, 200, 500, 1000])
def test_circle_is_round_and_spherical(dpx):
    m = measure_raster(sy.disc(), dpx, offset=(0.21, 0.37))
    assert m.R >= 0.97
    assert m.S >= 0.98
    assert m.d == pytest.approx(dpx, rel=0.01)


# twelve rotations: near-round ellipses are where Krumbein-Sloss is ill-conditioned (at b/a = 0.9
# the box area changes by 0.14 % over 15 degrees, less than the pixel noise of a 240-px hull);
# there the minimum-area rectangle of the pixel outline alone (S_box) is off by up to 0.016
@pytest.mark.parametrize("ratio", [0.3, 0.5, 0.7, 0.8, 0.9])
def test_ellipse_sphericity_is_axis_ratio(ratio):
    for ang in np.linspace(0, np.pi, 12, endpoint=False):
        m = measure_raster(sy.ellipse(1.0, ratio), 240, ang)
        assert m.S == pytest.approx(ratio, abs=0.01), ang
        assert m.S_ellipse == pytest.approx(ratio, abs=0.01), ang


ROUNDED = [
    sy.rounded_polygon(3, 1.0, 0.25), sy.rounded_polygon(4, 1.0, 0.3), sy.rounded_polygon(5, 1.0, 0.6),
    sy.rounded_polygon(6, 1.0, 0.15), sy.rounded_polygon(4, 1.0, 1.0), sy.rounded_polygon(4, 1.0, 3.0),
    sy.rounded_rectangle(1.0, 0.5, 0.25), sy.rounded_rectangle(1.0, 0.3, 0.08),
]


@pytest.mark.parametrize("shape", ROUNDED, ids=lambda s: f"{s.name}-R{s.R:.2f}")
@pytest.mark.parametrize("dpx", [200, 400])
@pytest.mark.parametrize("ang", [0.0, 0.37, 1.1])
def test_rounded_polygons_R_exact_at_200px(shape, dpx, ang):
    m = measure_raster(shape, dpx, ang, offset=(0.3 * ang, 0.1))
    assert m.R == pytest.approx(shape.R, abs=0.03)


def corner_radius_px(shape, dpx):
    return shape.R * shape.r_ins * dpx / (2 * math.sqrt(shape.area / math.pi))


@pytest.mark.parametrize("shape", [s for s in ROUNDED if corner_radius_px(s, 60) >= 4],
                         ids=lambda s: f"{s.name}-R{s.R:.2f}")
@pytest.mark.parametrize("ang", [0.0, 0.37, 1.1])
def test_rounded_polygons_R_at_60px(shape, ang):
    m = measure_raster(shape, 60, ang, offset=(0.3 * ang, 0.1))
    assert m.R == pytest.approx(shape.R, abs=0.06)


@pytest.mark.slow
def test_R_converges_with_resolution():
    # Zheng & Hryciw's chord method converges on sharp corners (R = 0.091) as resolution grows
    shp = sy.rounded_polygon(8, 1.0, 0.1)
    err = [np.mean([abs(measure_raster(shp, d, a, corner_method="chords").R - shp.R) for a in (0.0, 0.4)])
           for d in (300, 1000)]
    assert err[0] > err[1]
    assert err[1] < 0.02


@pytest.mark.slow
def test_curvature_method_bias_on_sharp_corners_is_bounded():
    # corners that turn 45 degrees over an arc shorter than the curvature window were fitted
    # over part of their flats, too wide: +0.030..+0.041 at 300 and 1000 px without the rounded
    # wedge refit (corner_wedge_flank=0), -0.000..+0.021 with it (0.9.2)
    shp = sy.rounded_polygon(8, 1.0, 0.1)
    for d in (300, 1000):
        for a in (0.0, 0.4):
            assert abs(measure_raster(shp, d, a).R - shp.R) < 0.028
            assert measure_raster(shp, d, a, corner_wedge_flank=0).R - shp.R > 0.028


def test_both_corner_methods_agree_on_exact_outlines():
    for shp in (sy.rounded_polygon(5, 1.0, 0.4), sy.rounded_rectangle(1.0, 0.5, 0.25), sy.rounded_polygon(3, 1.0, 0.6)):
        o = shp.outline(3000) * 120
        a, b = cc.measure(o), cc.measure(o, corner_method="chords")
        assert a.R == pytest.approx(shp.R, abs=0.01) and b.R == pytest.approx(shp.R, abs=0.01)
        assert np.all((a.corner_weights >= 0) & (a.corner_weights <= 1)) and np.all(b.corner_weights == 1)


def test_hard_corner_acceptance_gives_unit_weights():
    img = sy.rasterize(rotated(sy.rounded_polygon(5, 1.0, 0.5), 0.3), 240)
    g = cc.grains_from_mask(img > 0).grains[0]
    # one curvature window, so that R comes from the corners shown
    hard = cc.measure(g, corner_softness=0, window_phases=1, smoothing_phases=1)
    assert np.all(hard.corner_weights == 1)
    r = hard.corners[:, 2] / hard.r_ins
    assert hard.R == pytest.approx(r.mean(), rel=1e-12)       # Wadell's plain mean
    soft = cc.measure(g, window_phases=1, smoothing_phases=1)
    assert soft.R == pytest.approx(np.average(soft.corners[:, 2], weights=soft.corner_weights) / soft.r_ins,
                                   rel=1e-12)


@pytest.mark.parametrize("bad,msg", [(dict(corner_method="wadell"), "corner_method"),
                                     (dict(corner_method=3), "corner_method"),
                                     (dict(corner_softness=-1), "corner_softness"),
                                     (dict(corner_level=1.0), "corner_level"),
                                     (dict(curvature_window=0), "curvature_window"),
                                     (dict(sphericity_tie_px=-0.1), "sphericity_tie_px"),
                                     (dict(window_phases=0), "window_phases"),
                                     (dict(window_spread=0.5), "window_spread"),
                                     (dict(sphericity_tie_px=float("nan")), "sphericity_tie_px"),
                                     (dict(smoothing_phases=0), "smoothing_phases"),
                                     (dict(smoothing_phases=1.5), "smoothing_phases"),
                                     (dict(smoothing_spread=0.9), "smoothing_spread"),
                                     (dict(run_hysteresis=1.0), "run_hysteresis"),
                                     (dict(resolved_radius_px=-1), "resolved_radius_px"),
                                     (dict(resolved_radius_px=float("inf")), "resolved_radius_px")])
def test_bad_corner_parameters_are_named(bad, msg):
    with pytest.raises(ValueError, match=msg):
        cc.measure(sy.disc().outline(200) * 50, **bad)


def test_window_phases_average_R_over_the_windows():
    img = sy.rasterize(rotated(sy.rounded_polygon(5, 1.0, 0.4), 0.3), 220)
    g = cc.grains_from_mask(img > 0).grains[0]
    spread = 0.2
    one = [cc.measure(g, curvature_window=50 * f, curvature_window_px=36 * f, window_phases=1,
                      smoothing_phases=1) for f in (1 - spread, 1.0, 1 + spread)]
    three = cc.measure(g, window_phases=3, window_spread=spread, smoothing_phases=1)
    assert three.R == pytest.approx(np.mean([m.R for m in one]), rel=1e-12)
    # the corners shown are those of the window whose R is nearest the mean
    near = min(one, key=lambda m: abs(m.R - three.R))
    assert np.array_equal(three.corners, near.corners)



def test_smoothing_phases_of_zero_spread_are_the_nominal_smoothing():
    g = cc.grains_from_mask(sy.rasterize(rotated(sy.rounded_polygon(5, 1.0, 0.4), 0.3), 220) > 0).grains[0]
    one, two = cc.measure(g, smoothing_phases=1), cc.measure(g, smoothing_phases=2, smoothing_spread=0)
    assert two.R == pytest.approx(one.R, rel=1e-12) and np.array_equal(two.corners, one.corners)
    # a real spread changes the fits, not the answer on an exact shape
    assert cc.measure(g).R == pytest.approx(0.4 / 1.4, abs=0.03)


@pytest.mark.parametrize("hy", [0.5, 0.7])
def test_corners_of_different_radii(hy):
    # Wadell's mean gives every corner the same weight. On the grown polygons every corner is
    # alike, so a weighting that favours sharp corners cancels; here the corners differ (0 to
    # 0.75 r_ins, drawn with a seed), so it would show. Measured: largest error 0.021 over these
    # 16 cases (with corner_softness 1.0, the default before, 0.061).
    rng = np.random.default_rng(2026 if hy == 0.5 else 2027)
    errors = []
    for k in range(4):
        shp = sy.rectangle_with_corners(1.0, hy, rng.uniform(0, 0.75 * hy, 4), angle=0.2 + 0.7 * k)
        for dpx in (200, 400):
            g = cc.grains_from_mask(sy.rasterize(shp, dpx, offset=(0.17, 0.29)) > 0).grains[0]
            errors.append(cc.measure(g).R - shp.R)
    assert np.max(np.abs(errors)) <= 0.03, np.round(errors, 3)


def test_rectangle_with_corners_is_exact():
    shp = sy.rectangle_with_corners(1.0, 0.5, (0.0, 0.1, 0.3, 0.45), angle=0.4)
    o = shp.outline(20000)
    area = 0.5 * np.sum(o[:, 0] * np.roll(o[:, 1], -1) - np.roll(o[:, 0], -1) * o[:, 1])
    assert area == pytest.approx(shp.area, rel=1e-6)
    assert shp.R == pytest.approx(0.85 / 4 / 0.5) and shp.S == 0.5 and shp.r_ins == 0.5
    with pytest.raises(ValueError, match="radii"):
        sy.rectangle_with_corners(1.0, 0.5, (0.1, 0.2, 0.6, 0.1))


def test_a_spike_below_the_pixel_scale_barely_counts():
    # a sliver one pixel wide and five long on a side of a rounded square (a segmentation
    # artefact): its fitted circle is 1-2 px, which the pixels cannot resolve. Counted fully it
    # pulls R down by 0.05 (one corner of radius ~0 among four); faded by smoothstep(r / 4 px)
    # it moves R by about 0.015.
    shp = sy.rounded_polygon(4, 1.0, 0.3)
    img = sy.rasterize(shp, 240)
    ys, xs = np.nonzero(img)
    for frac in (0.4, 0.5, 0.6):
        im = img.copy()
        row = int(ys.min() + frac * (ys.max() - ys.min()))
        right = xs[ys == row].max()
        im[row, right + 1:right + 6] = 1
        g = cc.grains_from_mask(im > 0).grains[0]
        assert cc.measure(g).R == pytest.approx(shp.R, abs=0.03)
        assert cc.measure(g, resolved_radius_px=0).R < shp.R - 0.03


# (an ellipse is left out: its curvature changes continuously, so where its "corners" end is
# ill-defined; its R spreads by 0.06 over rotations at 240 px)
@pytest.mark.parametrize("shape", [sy.rounded_rectangle(1.0, 0.5, 0.25), sy.rounded_polygon(3, 1.0, 0.3),
                                   sy.rounded_polygon(5, 1.0, 0.5)], ids=lambda s: s.name)
def test_rotation_changes_R_and_S_little(shape):
    ms = [measure_raster(shape, 240, a) for a in np.linspace(0, np.pi, 7)]
    R = np.array([m.R for m in ms])
    S = np.array([m.S for m in ms])
    assert np.ptp(R) <= 0.05
    assert np.ptp(S) <= 0.02


def test_exact_outline_gives_exact_R():
    shp = sy.rounded_polygon(5, 1.0, 0.4)
    m = cc.measure(shp.outline(3000) * 120)
    assert m.r_ins == pytest.approx(shp.r_ins * 120, rel=1e-4)
    assert m.R == pytest.approx(shp.R, abs=0.01)
    assert m.n_corners == 5


def test_other_sphericities_of_a_disc_and_a_rectangle():
    m = cc.measure(sy.disc().outline(2000) * 100)
    for s in (m.S, m.S_area, m.S_diameter, m.S_circle_ratio, m.S_perimeter, m.S_ellipse):
        assert s == pytest.approx(1.0, abs=2e-3)
    rect = np.array([[0, 0], [4, 0], [4, 1], [0, 1]], float) * 50
    m = cc.measure(rect)
    assert m.S_box == pytest.approx(0.25, rel=1e-12)
    assert (m.length, m.width) == (pytest.approx(200), pytest.approx(50))
    # S: smoothing rounds the corners (+0.0008) and the tie average adds (1 - S²)·delta /
    # (A·(L/W + W/L)) = 0.0006 (tests/test_geometry.py checks that term against its closed form)
    assert 0.25 < m.S < 0.2525
    assert m.S_circle_ratio == pytest.approx(0.5 / math.hypot(2, 0.5), rel=1e-9)
    assert m.S_area == pytest.approx(4 / (math.pi * (4 + 0.25)), rel=1e-9)
    assert m.RL is not None and m.SL == 25


def test_batch_is_independent_of_threads_and_matches_single():
    shapes = [rotated(s, 0.3 * i) for i, s in enumerate(ROUNDED)]
    grains = [cc.grains_from_mask(sy.rasterize(s, 150) > 0).grains[0] for s in shapes]
    # (most of these grains are under R_MIN_D_PX: said once, beside the point here)
    one, e1 = cc.measure_many(grains, threads=1, chunk=3, warn_resolution=False)
    two, e2 = cc.measure_many(grains, threads=2, warn_resolution=False)
    assert not e1 and not e2
    for a, b, g in zip(one, two, grains):
        assert a.R == b.R and a.S == b.S and a.d == b.d
        assert cc.measure(g).R == a.R


@pytest.mark.parametrize("bad,msg", [
    (np.zeros((2, 2)), "distinct vertices"),
    (np.array([[0, 0], [1, 0], [2, 0]], float), "zero area"),
    (np.array([[0, 0], [2, 2], [2, 0], [0, 1]], float), "self-intersecting"),
    (np.array([[0, 0], [np.nan, 0], [1, 1]], float), "not finite"),
    (np.zeros((5, 3)), "(n, 2)"),
])
def test_bad_outlines_raise_named_errors(bad, msg):
    with pytest.raises(ValueError, match=msg.replace("(", r"\(").replace(")", r"\)")):
        cc.measure(bad)


def test_bad_parameters_are_named():
    with pytest.raises(ValueError, match="loess_span"):
        cc.measure(sy.disc().outline(100), loess_span=0.9)
    with pytest.raises(ValueError, match="unknown roundness parameter"):
        cc.params(nonsense=1)


def test_a_sliver_is_refused_quickly():
    # a 1000 x 0.001 sliver: perimeter 1450 d (the limit is 40 d). Resampling it for roundness
    # would take about 20 s, a thinner one minutes and gigabytes (the fuzz test below found
    # one); it is refused instead, and so is a 10,000:1 needle (177 d)
    for w in (1e-3, 1e-7, 0.05):
        with pytest.raises(ValueError, match="sliver"):
            cc.measure(np.array([[0, 0], [1000, 0], [1000, w], [0, 2 * w]], float))
    # a 300:1 needle (perimeter 30.7 d) is still measured (S_box exact)
    m = cc.measure(np.array([[0, 0], [1000, 0], [1000, 1000 / 300], [0, 1000 / 300]], float))
    assert m.S_box == pytest.approx(1 / 300, rel=1e-6) and 0 < m.S < 0.01


@settings(max_examples=150, deadline=None, derandomize=True)  # the same examples in every CI run
@example([(0.0, 2.7305787887122264e-71), (0.0, 1.0), (1.0, 0.0), (0.0, 0.0)])  # once tripped CGAL
@example([(0.0, 0.0), (1000.0, 0.0), (1000.0, 1e-5), (0.0, 2e-5)])  # a sliver: minutes, gigabytes
@given(st.lists(st.tuples(st.one_of(st.floats(-1e3, 1e3), st.sampled_from([math.nan, math.inf])),
                          st.floats(-1e3, 1e3)),
                min_size=0, max_size=40))
def test_fuzz_outline_entry_point(pts):
    """Any list of points either measures to finite, in-range numbers or raises ValueError."""
    a = np.array(pts, float).reshape(-1, 2)
    try:
        m = cc.measure(a)
    except ValueError:
        return
    assert m.area > 0 and np.isfinite(m.d)
    assert 0 < m.S <= 1 + 1e-12
    assert math.isnan(m.R) or 0 < m.R <= 1 + 1e-12
    assert m.r_ins > 0


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.integers(0, 10_000))
def test_fuzz_random_star_polygons_measure(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 200))
    # jittered equal angles: every angular gap < pi, so the polygon is star-shaped and simple
    ang = (np.arange(n) + rng.uniform(0, 0.9, n)) * 2 * np.pi / n
    r = rng.uniform(0.2, 1.0, n) * 100
    xy = np.stack([r * np.cos(ang), r * np.sin(ang)], 1)
    try:
        m = cc.measure(xy)
    except cc.InputError as e:           # a star spikier than any grain: refused, naming why
        assert "more than 40" in str(e)
        per = np.hypot(*np.diff(np.vstack([xy, xy[:1]]), axis=0).T).sum()
        area = 0.5 * abs(np.dot(xy[:, 0], np.roll(xy[:, 1], -1)) - np.dot(xy[:, 1], np.roll(xy[:, 0], -1)))
        assert per > 40 * 2 * math.sqrt(area / math.pi) * 0.999
        return
    assert 0 < m.S <= 1 and (math.isnan(m.R) or 0 < m.R <= 1 + 1e-12)


ANGLES = (0, 17, 45, 90, 133, 200, 301)


def _rotations(img):
    """Measurements of the grain image rotated about the grain's centroid by each of ANGLES."""
    return [cc.measure(cc.grains_from_mask(m).grains[0]) for m in cc.rotated_masks(img, ANGLES)]


def _o1_rotations(grains_dir):
    import cv2

    img = cv2.imread(str(grains_dir / "o1.png"), cv2.IMREAD_GRAYSCALE)
    fg = (img < 128).astype(np.uint8) * 255
    return _rotations(cv2.copyMakeBorder(fg, 200, 200, 200, 200, cv2.BORDER_CONSTANT, value=0))


def test_rotating_a_real_grain_image_changes_R_little(grains_dir):
    Rs = [m.R for m in _o1_rotations(grains_dir)]
    assert np.ptp(Rs) <= 0.05


def test_rotating_a_real_grain_image_changes_S_little(grains_dir):
    # o1.png has two rectangles within 0.1 % in area (S 0.845 and 0.875): the minimum-area
    # rectangle of the pixel outline alone (S_box) spreads 0.029
    Ss = [m.S for m in _o1_rotations(grains_dir)]
    assert np.ptp(Ss) <= 0.02


def test_rotating_real_grains_changes_R_and_S_little(grains_dir):
    gs = [g for g in cc.read_grains(grains_dir / "barton_creek_mask.png", min_area=2000).grains
          if 2 * math.sqrt(g.area_px / math.pi) >= 200]
    assert len(gs) >= 5
    ms = {g.label: _rotations(cc.mask_of_outline(g.outline)) for g in gs}
    spread = {k: np.ptp([m.R for m in v]) for k, v in ms.items()}
    # measured with the default parameters. Since 0.12.0 the outlines are the segmentation's own
    # (each grain with its half of the boundary band, as in the same segmentation's GeoJSON): the
    # eight grains >= 200 px spread 0.031-0.049, median 0.040, and label 289 0.067 (its outline
    # without the band, 2 px inside, read 0.026: R's rotation stability on real outlines is still
    # short of 0.05 for some grains, open work). Before 0.12.0, on the outlines without the band:
    # at most 0.039, median 0.033.
    assert max(spread.values()) <= 0.07, spread
    assert np.median(list(spread.values())) <= 0.045, spread
    # S: every grain, including 150, 191 and 270 whose S_box spreads 0.023-0.035
    s_spread = {k: np.ptp([m.S for m in v]) for k, v in ms.items()}
    assert max(s_spread.values()) <= 0.02, s_spread


def test_real_grains_all_measure(grains_dir):
    """Every interior grain >= 2000 px in the shared masks measures without error."""
    for name in ("torrey_pines_mask.png", "torrey_pines_beach_mask.png", "barton_creek_mask.png"):
        gs = cc.read_grains(grains_dir / name, min_area=2000)
        ms, errors = cc.measure_many(gs.grains, warn_resolution=False)
        assert not errors, errors[:3]
        R = np.array([m.R for m in ms])
        assert np.isfinite(R).mean() > 0.95     # R undefined: no corner fitted
        assert 0.2 < np.nanmean(R) < 0.9


def test_phase_averaging_keeps_exact_answers():
    shp = sy.rounded_polygon(4, 1.0, 0.5)
    img = sy.rasterize(shp, 240)
    g = cc.grains_from_mask(img > 0).grains[0]
    one, four = cc.measure(g, corner_method="chords"), cc.measure(g, corner_method="chords", phases=4)
    assert four.R == pytest.approx(shp.R, abs=0.03)
    assert abs(four.R - one.R) < 0.02
    with pytest.raises(ValueError, match="phases"):
        cc.measure(g, phases=0)


@pytest.mark.slow
def test_sphericity_of_near_tied_rectangles_favours_the_minimum():
    """Stretched rounded triangles (bench/bench_ties.py): where the second-best rectangle is
    0.8-1.2 % larger the minimum wins (measured error <= 0.001); where the two are within
    0.023 % (a tie no raster decides) the candidate weighting keeps nearer the exact minimum
    than the angle weighting (measured 0.036 / 0.016 against 0.060 / 0.031)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
    from bench_ties import exact_candidates, stretched_triangle

    for deg, tie in ((0.0, False), (15.0, False), (7.5, True), (52.5, True)):
        shp = stretched_triangle(0.25, np.radians(deg))
        S0, gap = exact_candidates(shp)
        assert (gap < 0.002) == tie, gap
        g = cc.grains_from_mask(sy.rasterize(shp, 300, offset=(0.1, 0.1)) > 0).grains[0]
        e_cand = abs(cc.measure(g).S - S0)
        e_angle = abs(cc.measure(g, sphericity_ties="angle").S - S0)
        if tie:
            assert e_cand < 0.75 * e_angle, (deg, e_cand, e_angle)
        else:
            assert e_cand <= 0.005, (deg, e_cand)
    with pytest.raises(ValueError, match="sphericity_ties"):
        cc.measure(g, sphericity_ties="area")
