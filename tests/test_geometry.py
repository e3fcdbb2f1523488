import numpy as np
import pytest

from clumpcore import _core, synthetic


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
