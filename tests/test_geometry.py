import numpy as np
import pytest

from clumpcore import _core, synthetic


@pytest.mark.slow
def test_polygon_moments_match_fine_raster():
    shp = synthetic.rounded_polygon(3, 1.0, 0.2, angle=0.4)
    poly = shp.outline(4000)
    area, cx, cy, ixx, iyy, ixy = _core.polygon_moments(poly)
    h = 2e-3
    g = np.arange(-2.3, 2.3, h) + h / 2
    x, y = np.meshgrid(g, g)
    m = shp.sdf(x, y) < 0
    a = m.sum() * h * h
    assert area == pytest.approx(a, rel=2e-3)
    assert area == pytest.approx(shp.area, rel=1e-4)     # vs the closed form
    xm, ym = x[m].mean(), y[m].mean()
    assert cx == pytest.approx(xm, abs=2e-3) and cy == pytest.approx(ym, abs=2e-3)
    assert ixx == pytest.approx(((y[m] - ym) ** 2).sum() * h * h, rel=3e-3)
    assert iyy == pytest.approx(((x[m] - xm) ** 2).sum() * h * h, rel=3e-3)


def test_min_area_rect_and_enclosing_circle_of_random_points_are_minimal():
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(200, 2)) * [3, 1]
    cx, cy, length, width, ang = _core.min_area_rect(pts)
    # no rotation does better (dense scan of directions)
    best = np.inf
    for t in np.linspace(0, np.pi, 20000, endpoint=False):
        d = np.array([np.cos(t), np.sin(t)])
        p1 = pts @ d
        p2 = pts @ np.array([-d[1], d[0]])
        best = min(best, np.ptp(p1) * np.ptp(p2))
    assert length * width <= best * (1 + 1e-9)
    x, y, r = _core.min_enclosing_circle(pts)
    assert np.hypot(pts[:, 0] - x, pts[:, 1] - y).max() <= r * (1 + 1e-12)
    # minimality: on its boundary lie at least two points
    on = np.isclose(np.hypot(pts[:, 0] - x, pts[:, 1] - y), r, rtol=1e-9)
    assert on.sum() >= 2


def _tie_average_dense(pts, sigma, step_deg=0.001):
    """Independent reference: the weighted mean of width/length over a dense, uniform scan of
    box orientations (midpoint rule; the weight changes by e over >= 0.03 degrees here)."""
    hull = _core.convex_hull(pts)
    _, _, length, width, _ = _core.min_area_rect(pts)
    t = np.radians(np.arange(0, 90, step_deg) + step_deg / 2)
    a = np.ptp(hull @ np.stack([np.cos(t), np.sin(t)]), 0)
    b = np.ptp(hull @ np.stack([-np.sin(t), np.cos(t)]), 0)
    w = np.exp(-(a * b - length * width) / (sigma * 2 * (length + width)))
    return float(np.sum(w * np.minimum(a, b) / np.maximum(a, b)) / np.sum(w))


@pytest.mark.parametrize("seed", range(4))
def test_tie_averaged_sphericity_matches_a_dense_scan(seed):
    rng = np.random.default_rng(seed)
    if seed % 2:   # a pixel-like outline: a rounded ellipse on a grid, many short hull edges
        t = rng.uniform(0, 2 * np.pi, 3000)
        pts = np.round(np.c_[120 * np.cos(t), (90 + 20 * seed) * np.sin(t)] @ np.array(
            [[np.cos(seed), np.sin(seed)], [-np.sin(seed), np.cos(seed)]]))
    else:          # random points
        pts = rng.normal(size=(300, 2)) * [80, 50]
    for sigma in (0.02, 0.05, 0.3):
        got = _core.tie_averaged_sphericity(pts, sigma)
        assert got == pytest.approx(_tie_average_dense(pts, sigma), abs=2e-6)
    _, _, length, width, _ = _core.min_area_rect(pts)
    assert _core.tie_averaged_sphericity(pts, 0.0) == pytest.approx(width / length, rel=1e-12)
    with pytest.raises(ValueError, match="sigma"):
        _core.tie_averaged_sphericity(pts, -1.0)


def test_tie_averaged_sphericity_of_a_rectangle_matches_its_closed_form():
    from scipy.integrate import quad

    L, W, sigma = 200.0, 50.0, 0.05
    rect = np.array([[0, 0], [L, 0], [L, W], [0, W]])
    # orientation t of the box: sides L cos t + W sin t and L sin t + W cos t, area excess
    # (L² + W²)/2 · sin 2t; symmetric about t = pi/4
    delta = sigma * 2 * (L + W)
    w = lambda t: np.exp(-(L * L + W * W) / 2 * np.sin(2 * t) / delta)
    s = lambda t: (L * np.sin(t) + W * np.cos(t)) / (L * np.cos(t) + W * np.sin(t))
    num = quad(lambda t: w(t) * s(t), 0, np.pi / 4, points=[1e-3, 1e-2], epsabs=1e-14, limit=200)[0]
    den = quad(w, 0, np.pi / 4, points=[1e-3, 1e-2], epsabs=1e-14, limit=200)[0]
    exact = num / den
    assert _core.tie_averaged_sphericity(rect, sigma) == pytest.approx(exact, rel=1e-9)
    # and the small-angle estimate of the bias, (1 - S²) · delta / (A · (L/W + W/L))
    assert exact - 0.25 == pytest.approx((1 - 0.25 ** 2) * delta / (L * W * (L / W + W / L)), rel=0.02)


@pytest.mark.parametrize("seed", range(4))
def test_candidate_sphericity_limits(seed):
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(300, 2)) * [80, 50]
    _, _, length, width, _ = _core.min_area_rect(pts)
    assert _core.candidate_sphericity(pts, 0.0) == pytest.approx(width / length, rel=1e-12)
    # a strip far narrower than any area difference: the minimum rectangle's basin alone, and
    # within it the angle average, which tends to the minimum rectangle
    assert _core.candidate_sphericity(pts, 1e-6) == pytest.approx(width / length, abs=1e-5)
    with pytest.raises(ValueError, match="sigma"):
        _core.candidate_sphericity(pts, -1.0)


def test_candidate_sphericity_of_a_rectangle_is_its_one_basin_average():
    # a rectangle has one local minimum per quarter turn: the candidate average is the angle
    # average over that basin, whose closed form the test above checks
    rect = np.array([[0, 0], [200.0, 0], [200, 50], [0, 50]])
    assert _core.candidate_sphericity(rect, 0.05) == pytest.approx(_core.tie_averaged_sphericity(rect, 0.05), rel=1e-9)
