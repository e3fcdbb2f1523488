"""Roundness on noisy outlines: the synthetic noise model, the per-outline noise estimate, the
accuracy it buys, and the merging of a corner that a curvature dip cut in two.

The noisy set is bench/bench_noise.py's (13 shapes with exact R, boundary displaced by a smooth
Gaussian field of 1 px standard deviation and 4 px correlation); the figures quoted were
measured with 0.7.0's defaults and the tolerances leave room for platform rounding only where
the numbers are far from them."""
import sys
from pathlib import Path

import numpy as np
import pytest

import clumpcore as cc
from clumpcore import synthetic as sy

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from bench_noise import EXACT, errors, noisy_grains  # noqa: E402


def test_smooth_noise_has_unit_spread_and_the_stated_correlation():
    g = sy.smooth_noise((400, 400), 4.0, seed=3)
    assert g.std() == pytest.approx(1.0, abs=1e-9)
    # covariance exp(-r^2 / 2 corr^2): 0.607 at one correlation length, 0.0003 at four. The
    # field has about 400^2 / (2 pi 4^2) = 1,600 independent patches: sampling error ~0.03
    assert np.mean(g[:, :-4] * g[:, 4:]) == pytest.approx(np.exp(-0.5), abs=0.05)
    assert abs(np.mean(g[:, :-16] * g[:, 16:])) <= 0.1
    assert np.array_equal(g, sy.smooth_noise((400, 400), 4.0, seed=3))
    assert not np.array_equal(g, sy.smooth_noise((400, 400), 4.0, seed=4))
    with pytest.raises(ValueError, match="correlation"):
        sy.smooth_noise((10, 10), 0.0)
    with pytest.raises(ValueError, match="amplitude"):
        sy.rasterize(sy.disc(), 50, noise_px=-1)


def test_noise_level_is_zero_on_clean_rasters_and_grows_with_the_noise():
    clean = errors(noisy_grains(0.0, 4.0, 200, [0]))[1]
    assert np.all(clean == 0), clean            # the staircase alone is under the floor
    levels = [np.median(errors(noisy_grains(a, 4.0, 200, [0]))[1]) for a in (0.5, 1.0, 2.0)]
    assert 0 < levels[0] < levels[1] < levels[2]
    # 1 px at 4 px correlation reads 0.29-0.33 on every shape (measured); at least 0.15
    assert errors(noisy_grains(1.0, 4.0, 200, [0]))[1].min() >= 0.15


def test_given_noise_level_is_used_and_bad_levels_are_refused():
    g = cc.grains_from_mask(sy.rasterize(sy.rounded_polygon(4, 1, 0.3), 200) > 0).grains[0]
    assert cc.measure(g, noise_px=0.7).noise_px == 0.7
    assert cc.measure(g, noise_px=0).noise_px == 0
    with pytest.raises(ValueError, match="noise_px"):
        cc.measure(g, noise_px=float("nan"))
    with pytest.raises(ValueError, match="noise_window"):
        cc.measure(g, noise_window=-1)


def test_noisy_outlines_measure_close_to_the_exact_roundness():
    gs = noisy_grains(1.0, 4.0, 200, [0])
    e, _ = errors(gs)
    e_clean_model, _ = errors(gs, noise_px=0)
    # measured: mean 0.027, max 0.063 (taken as clean: mean 0.145, max 0.76, the disc read as 0.24)
    assert np.abs(e).mean() <= 0.035
    assert np.abs(e).max() <= 0.08
    assert np.abs(e_clean_model).mean() > 2 * np.abs(e).mean()
    # the noisy disc is a disc
    disc = [i for i, s in enumerate(EXACT) if s.name == "disc"]
    assert abs(e[disc[0]]) < 1e-9


@pytest.fixture(scope="module")
def noisy_six_seeds():
    """bench_noise_floor.py's setting: 1 px noise at 4 px correlation, 6 seeds, 200 and 300 px"""
    return {d: noisy_grains(1.0, 4.0, d, range(6)) for d in (200, 300)}


@pytest.mark.slow
def test_noisy_outlines_meet_the_accuracy_target(noisy_six_seeds):
    # the target of segmentation-like noise (1 px / 4 px) at d >= 200 px: mean |R - exact| <=
    # 0.025 and max <= 0.06 over the 13 shapes x 6 seeds. 0.9.2 measured 0.012 / 0.041 (200 px)
    # and 0.007 / 0.031 (300 px); the Cramer-Rao floor is 0.010 / 0.006 (bench_noise_floor.py)
    for d, gs in noisy_six_seeds.items():
        a = np.abs(errors(gs)[0])
        assert a.mean() <= 0.025 and a.max() <= 0.06, (d, a.mean(), a.max())


def test_the_wedge_refit_removes_the_gentle_corner_bias(noisy_six_seeds):
    # the rounded hexagon's 60 degree corners, found on the noise-widened window, were fitted over
    # part of their flats: 0.9.1 read them +0.071 too round at 200 px (bias over 6 seeds)
    gs = noisy_six_seeds[200]
    hexagon = [i for i in range(len(gs)) if EXACT[i // 6].name == "rounded 6-gon"]
    assert len(hexagon) == 6
    bias_without = errors([gs[i] for i in hexagon], corner_wedge_flank=0)[0].mean()
    bias_with = errors([gs[i] for i in hexagon])[0].mean()
    assert bias_without > 0.05, bias_without
    assert abs(bias_with) < 0.03, bias_with      # 0.9.2: +0.019 (floor sd of one grain 0.022)


def test_an_arc_cut_by_curvature_noise_is_refitted_whole(noisy_six_seeds):
    # the rectangle whose corners are 0.75/0.59/0.47/0.74 r_ins at 300 px: noise cut its large
    # arcs into up to 6 pieces whose short fits read small (R -0.13 on one seed in 0.9.1)
    gs = noisy_six_seeds[300]
    k = [i for i, s in enumerate(EXACT) if s.name.startswith("rectangle with corners 0.75")][0]
    sub = gs[6 * k:6 * k + 6]
    apart, _ = errors(sub, noise_arc_merge=0)
    merged, _ = errors(sub)
    assert np.abs(apart).max() > 0.1, apart
    assert np.abs(merged).max() < 0.045, merged   # 0.9.2: 0.030
    n = [m.n_corners for m in cc.measure_many([g for g, _ in sub], progress=False)[0]]
    assert max(n) <= 5, n


def test_clean_outlines_keep_their_accuracy():
    for d in (200, 300):
        e, _ = errors(noisy_grains(0.0, 4.0, d, [0, 1]))
        assert np.abs(e).max() <= 0.03, (d, e)


def _split_corner():
    """A rounded square (R 0.375, 300 px) with a 3 px dent in the middle of one corner's arc:
    the curvature dips there and cuts the arc into two coincident circles."""
    s = sy.rounded_polygon(4, 1.0, 0.6)
    o = s.outline(3000) * 150
    t = (np.arctan2(o[:, 1], o[:, 0]) - np.pi / 4) / 0.06
    r = np.hypot(o[:, 0], o[:, 1])
    return o * ((r - 3.0 * np.exp(-t * t)) / r)[:, None], s.R


def test_a_corner_cut_in_two_by_a_curvature_dip_counts_once():
    outline, R = _split_corner()
    apart = cc.measure(outline, corner_merge_gap=-1)
    merged = cc.measure(outline)
    assert apart.n_corners == 5                 # the dented corner counted twice
    assert merged.n_corners == 4
    assert abs(merged.R - R) < abs(apart.R - R)
    # no two neighbouring corner circles of the result coincide
    c = merged.corners
    for i in range(len(c)):
        j = (i + 1) % len(c)
        lo, hi = sorted((c[i, 2], c[j, 2]))
        assert not (lo >= 0.8 * hi and np.hypot(*(c[i, :2] - c[j, :2])) <= 0.5 * lo)
