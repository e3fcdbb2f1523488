"""Clumps: exact union properties, the corner-preserving generator, extremes."""
import math

import numpy as np
import pytest

import clumpcore as cc
from clumpcore import _core, synthetic as sy


def raster_union(circles, h=1e-3):
    lo = (circles[:, :2] - circles[:, 2:3]).min(0)
    hi = (circles[:, :2] + circles[:, 2:3]).max(0)
    xs = np.arange(lo[0], hi[0], h) + h / 2
    ys = np.arange(lo[1], hi[1], h) + h / 2
    x, y = np.meshgrid(xs, ys)
    m = np.zeros(x.shape, bool)
    for cx, cy, r in circles:
        m |= (x - cx) ** 2 + (y - cy) ** 2 <= r * r
    a = m.sum() * h * h
    cx, cy = x[m].mean(), y[m].mean()
    j = (((x[m] - cx) ** 2 + (y[m] - cy) ** 2).sum()) * h * h
    return a, cx, cy, j


@pytest.mark.parametrize("seed", range(4))
def test_union_properties_match_fine_raster(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 12))
    circles = np.column_stack([rng.uniform(-0.3, 0.3, (n, 2)), rng.uniform(0.05, 0.3, n)])
    a, cx, cy, j = _core.union_properties(circles)
    ra, rcx, rcy, rj = raster_union(circles)
    assert a == pytest.approx(ra, rel=1e-3)
    assert cx == pytest.approx(rcx, abs=1e-3) and cy == pytest.approx(rcy, abs=1e-3)
    assert j == pytest.approx(rj, rel=1e-3)


def _reference_union_raster(circles, px):
    """the raster union_outline documents, built here in numpy"""
    lo = (circles[:, :2] - circles[:, 2:3]).min(0)
    hi = (circles[:, :2] + circles[:, 2:3]).max(0)
    n = np.ceil((hi - lo) * px).astype(int) + 5
    yy, xx = np.mgrid[0:n[1], 0:n[0]]
    img = np.zeros((n[1], n[0]), np.uint8)
    for x, y, r in circles:
        cx, cy, rr = (x - lo[0]) * px + 2, (y - lo[1]) * px + 2, r * px
        img |= ((xx - cx) ** 2 + (yy - cy) ** 2 <= rr * rr).astype(np.uint8)
    return img, lo


@pytest.mark.parametrize("seed", range(3))
def test_union_outline_is_the_documented_raster_traced(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 15))
    circles = np.column_stack([rng.uniform(-0.3, 0.3, (n, 2)), rng.uniform(0.1, 0.35, n)])
    px = float(rng.choice([40, 128, 333]))
    img, lo = _reference_union_raster(circles, px)
    ref = (_core.trace_outline(img) - 2) / px + lo
    out = _core.union_outline(circles, px)
    assert out.shape == ref.shape and np.abs(out - ref).max() < 1e-12
    # and its area converges on the exact union area as the raster gets finer
    fine = _core.union_outline(circles, 2000.0)
    x, y = fine[:, 0], fine[:, 1]
    a = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    assert a == pytest.approx(_core.union_properties(circles)[0], rel=2e-3)
    with pytest.raises(ValueError, match="px"):
        _core.union_outline(circles, 0.0)


def test_union_rejects_bad_circles():
    with pytest.raises(ValueError, match="radius"):
        _core.union_properties(np.array([[0, 0, -1.0]]))


def grain(shape, dpx=240, ang=0.0):
    c, s = math.cos(ang), math.sin(ang)
    f = shape.sdf
    rs = sy.AnalyticShape(shape.name, lambda x, y: f(c * x + s * y, -s * x + c * y), shape.extent,
                          shape.R, shape.S, shape.r_ins, shape.area)
    return cc.grains_from_mask(sy.rasterize(rs, dpx, offset=(0.2, 0.3)) > 0).grains[0]


def test_disc_is_one_circle():
    c = cc.make_clump(grain(sy.disc(), 200))
    assert c.n_c == 1 and c.ar > 0.98


@pytest.mark.parametrize("shape", [sy.ellipse(1, 0.6), sy.rounded_rectangle(1, 0.5, 0.25, 0.3),
                                   sy.rounded_rectangle(1, 0.3, 0.08, -0.5)], ids=lambda s: s.name)
@pytest.mark.parametrize("target", [0.95, 0.97, 0.99])
def test_ar_reaches_target_and_corners_kept(shape, target):
    g = grain(shape)
    c = cc.make_clump(g, ar=target, max_dev=None)
    m = cc.measure(g)
    assert abs(c.ar - target) <= 0.01
    assert c.n_corner == m.n_corners
    # the corner circles are the measured ones, mapped to the normalised frame
    back = c.in_input_frame()[c.is_corner]
    assert np.allclose(np.sort(back[:, 2]), np.sort(m.corners[:, 2]), rtol=1e-9)


def test_mass_properties_are_those_of_the_union():
    c = cc.make_clump(grain(sy.rounded_polygon(3, 1, 0.25)))
    a, cx, cy, j = raster_union(c.circles, h=2e-3)
    assert c.clump_area == pytest.approx(a, rel=2e-3)
    assert c.polar == pytest.approx(j, rel=3e-3)
    assert abs(c.centroid[0]) < 0.02 and abs(c.centroid[1]) < 0.02   # grain centroid at 0


def test_normalised_frame():
    c = cc.make_clump(grain(sy.rounded_rectangle(1, 0.4, 0.2), ang=0.7))
    assert c.grain_area == pytest.approx(math.pi / 4, rel=1e-9)    # d = 1
    xy = c.circles[:, :2]
    cov = np.cov(xy.T, aweights=c.circles[:, 2] ** 2)
    assert cov[0, 0] > cov[1, 1]                                  # long axis along x


@pytest.mark.parametrize("shape", [sy.rounded_polygon(6, 1, 0.15), sy.rounded_rectangle(1, 0.5, 0.25, 0.3)],
                         ids=lambda s: s.name)
def test_accuracy_improves_monotonically_with_target(shape):
    g = grain(shape)
    cs = [cc.make_clump(g, ar=t, max_dev=None, measure_self=False) for t in (0.9, 0.95, 0.97, 0.99, 0.995)]
    n = [c.n_c for c in cs]
    ar = [c.ar for c in cs]
    mean = [c.mean_dev for c in cs]
    assert n == sorted(n) and ar == sorted(ar)
    assert mean[-1] < mean[0]
    assert all(b <= a * 1.1 for a, b in zip(mean, mean[1:]))   # within sampling noise


def test_no_circle_reaches_outside_by_more_than_2_percent():
    for shape in (sy.rounded_polygon(3, 1, 0.1), sy.rounded_polygon(5, 1, 0.4), sy.ellipse(1, 0.4)):
        c = cc.make_clump(grain(shape), measure_self=False)
        assert c.protrusion <= 0.02      # corner circles pass the 0.98 inside test; others are inscribed


SHAPES_200PX = [sy.ellipse(1, 0.6), sy.rounded_rectangle(1, 0.5, 0.25, 0.4), sy.rounded_polygon(3, 1, 0.25, 0.2),
                sy.rounded_polygon(5, 1, 0.6), sy.rounded_polygon(6, 1, 0.15),
                sy.rounded_rectangle(1, 0.3, 0.08, -0.5), sy.rounded_polygon(4, 1, 1.0, 0.7)]


def _shape_miss(c, r_tol=0.05, s_tol=0.02):
    """how far a clump's own R and S are outside the tolerances (what the guard minimises)"""
    return max(abs(c.R - c.R_grain) - r_tol, abs(c.S - c.S_grain) - s_tol, 0.0)


def test_default_clump_keeps_R_and_S():
    """The issue's tolerances at the default setting (the shape guard makes a clump again with a
    higher target or a finer grid when the first one misses): R within 0.05, S within 0.02 for
    every shape at 240 px, and never a worse shape than without the guard."""
    dR, dS, dR0 = [], [], []
    for shape in SHAPES_200PX:
        for ang in (0.0, 0.7):
            g = grain(shape, 240, ang)
            c = cc.make_clump(g)
            dR.append(abs(c.R - c.R_grain))
            dS.append(abs(c.S - c.S_grain))
            c0 = cc.make_clump(g, r_tol=None, s_tol=None)
            dR0.append(abs(c0.R - c0.R_grain))
            assert _shape_miss(c) <= _shape_miss(c0)
    assert max(dS) <= 0.02
    assert max(dR) <= 0.05, dR
    assert max(dR) <= max(dR0)


def test_shape_guard_is_only_used_when_needed():
    g = grain(sy.ellipse(1, 0.6), 240)
    c = cc.make_clump(g)
    assert c.extra["ar_target"] == cc.DEFAULT_AR and c.extra["grid"] == 0.01   # no retry needed
    # zero tolerances force one retry, at half the area gap; the better of the two is returned
    c = cc.make_clump(g, r_tol=0.0, s_tol=0.0, retries=1)
    first = cc.make_clump(g, r_tol=None, s_tol=None)
    retry = cc.make_clump(g, ar=1 - (1 - cc.DEFAULT_AR) / 2, r_tol=None, s_tol=None)
    miss = lambda x: _shape_miss(x, 0.0, 0.0)  # noqa: E731
    best = retry if (miss(retry), retry.n_c) < (miss(first), first.n_c) else first
    assert c.n_c == best.n_c and np.array_equal(c.circles, best.circles)
    assert c.extra["ar_target"] == best.extra["ar_target"]


def _star(n_pts, spikes, depth):
    t = np.linspace(0, 2 * np.pi, n_pts, endpoint=False)
    r = 1 + depth * np.cos(spikes * t)
    return np.column_stack([r * np.cos(t), r * np.sin(t)])


@pytest.mark.parametrize("name,outline", [
    ("needle", np.array([[0, 0], [100, 0], [100, 5], [0, 5]], float)),
    ("star", _star(2000, 9, 0.6) * 150),
    ("peanut", np.column_stack([np.cos(t := np.linspace(0, 2 * np.pi, 600, endpoint=False)) * 150,
                                np.sin(t) * 60 * (1.2 - 0.9 * np.cos(t) ** 2)])),
    ("crescent", None),
    ("5000 vertices", _star(5000, 5, 0.1) * 200),
    ("20 px", None),
    ("branchy", _star(1500, 23, 0.25) * 150 + np.random.default_rng(0).normal(0, 0.3, (1500, 2))),
])
def test_extremes_give_valid_clumps(name, outline):
    if name == "crescent":
        y, x = np.mgrid[-1.2:1.2:0.008, -1.2:1.2:0.008]
        mask = (x * x + y * y < 1) & ((x - 0.45) ** 2 + y * y > 0.8 ** 2)
        outline = cc.grains_from_mask(mask).grains[0].outline
    if name == "20 px":
        outline = cc.grains_from_mask(sy.rasterize(sy.rounded_polygon(4, 1, 0.3), 20) > 0).grains[0].outline
    c = cc.make_clump(outline, measure_self=False)
    assert c.n_c >= 1 and np.isfinite(c.circles).all() and (c.circles[:, 2] > 0).all()
    assert 0.5 < c.ar <= 1.03
    assert c.protrusion <= 0.05


def test_bad_targets_are_named():
    with pytest.raises(ValueError, match=r"ar \(target clump area.*\(0, 1\]"):
        cc.make_clump(sy.disc().outline(200) * 50, ar=1.5)


def test_real_grains_clump(grains_dir):
    gs = cc.read_grains(grains_dir / "barton_creek_mask.png", min_area=8000)
    cs = [cc.make_clump(g) for g in gs.grains[:12]]
    assert all(c.n_c >= 1 for c in cs)
    dS = np.array([c.S - c.S_grain for c in cs])
    assert np.abs(dS).max() <= 0.03


def test_clumps_are_deterministic_across_runs_and_threads():
    """CGAL lists Voronoi vertices in an address-dependent order; the medial axis is sorted so
    clumps are bit-identical from run to run and thread to thread."""
    from concurrent.futures import ThreadPoolExecutor

    gs = [cc.grains_from_mask(s.mask() > 0).grains[0] for s in sy.random_specs(8, seed=3)]
    cp, rp = cc.clump_params(), cc.params()
    f = lambda g: _core.make_clump(g.outline, cp, rp)["circles"]  # noqa: E731
    a = [f(g) for g in gs]
    with ThreadPoolExecutor(2) as ex:
        b = list(ex.map(f, gs))
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    v1, _, e1, _ = _core.medial_axis(gs[0].outline)
    v2, _, e2, _ = _core.medial_axis(gs[0].outline)
    assert np.array_equal(v1, v2) and np.array_equal(e1, e2)
