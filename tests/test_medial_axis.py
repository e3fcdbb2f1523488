"""Maximum inscribed circle (CGAL segment Voronoi) against an independent branch and bound."""
import heapq

import numpy as np
import pytest

from clumpcore import _core, synthetic


def _seg_dist(poly, q):
    a = poly
    b = np.roll(poly, -1, axis=0)
    ab = b - a
    t = np.clip(((q - a) * ab).sum(1) / (ab * ab).sum(1), 0, 1)
    return np.linalg.norm(a + t[:, None] * ab - q, axis=1).min()


def _inside(poly, q):
    x, y = poly[:, 0], poly[:, 1]
    x2, y2 = np.roll(x, -1), np.roll(y, -1)
    cross = (y > q[1]) != (y2 > q[1])
    xi = x + (q[1] - y) * (x2 - x) / np.where(y2 == y, 1, y2 - y)
    return bool(np.count_nonzero(cross & (q[0] < xi)) % 2)


def brute_force_mic(poly, rel=1e-11):
    """Branch and bound on the 1-Lipschitz signed clearance (a pole-of-inaccessibility search):
    a cell of half-size h centred at c holds no point with clearance above f(c) + h*sqrt(2).
    Independent of the Voronoi diagram; converges to the maximum to relative precision rel."""
    f = lambda q: _seg_dist(poly, q) * (1 if _inside(poly, q) else -1)  # noqa: E731
    lo, hi = poly.min(0), poly.max(0)
    h = (hi - lo).max() / 2
    c0 = (lo + hi) / 2
    best_f, best_c = f(c0), c0
    heap = [(-(best_f + h * np.sqrt(2)), tuple(c0), h)]
    while heap:
        ub, c, h = heapq.heappop(heap)
        if -ub - best_f <= rel * max(best_f, 1e-300):
            break
        h /= 2
        for dx in (-h, h):
            for dy in (-h, h):
                q = np.array(c) + (dx, dy)
                v = f(q)
                if v > best_f:
                    best_f, best_c = v, q
                if v + h * np.sqrt(2) > best_f * (1 + rel):
                    heapq.heappush(heap, (-(v + h * np.sqrt(2)), tuple(q), h))
    return best_f, best_c


def random_star_polygon(rng, n):
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    r = rng.uniform(0.3, 1.0, n)
    return np.stack([r * np.cos(ang), r * np.sin(ang)], 1) * 50 + rng.uniform(-20, 20, 2)


@pytest.mark.parametrize("seed", range(6))
def test_mic_matches_branch_and_bound_on_random_polygons(seed):
    rng = np.random.default_rng(seed)
    poly = random_star_polygon(rng, int(rng.integers(5, 40)))
    x, y, r = _core.max_inscribed_circle(poly)
    rb, cb = brute_force_mic(poly)
    assert r == pytest.approx(rb, rel=1e-9)
    # the reported clearance is the true distance of the reported centre
    assert _seg_dist(poly, np.array([x, y])) == pytest.approx(r, rel=1e-12)


@pytest.mark.parametrize("shape,dpx", [(synthetic.disc(), 40), (synthetic.rounded_rectangle(1, 0.4, 0.2, 0.3), 50),
                                       (synthetic.rounded_polygon(3, 1, 0.1, 0.2), 60)])
def test_mic_matches_branch_and_bound_on_pixel_outlines(shape, dpx):
    poly = _core.trace_outline(synthetic.rasterize(shape, dpx))
    r = _core.max_inscribed_circle(poly).r
    rb, _ = brute_force_mic(poly)
    assert r == pytest.approx(rb, rel=1e-9)


def test_medial_axis_vertices_are_inside_with_true_clearance():
    poly = _core.trace_outline(synthetic.rasterize(synthetic.rounded_polygon(5, 1, 0.2), 80))
    verts, rad, edges, mic = _core.medial_axis(poly)
    assert len(verts) > 10 and len(edges) > 10
    for v, r in zip(verts[::7], rad[::7]):
        assert _inside(poly, v)
        assert _seg_dist(poly, v) == pytest.approx(r, rel=1e-12)
    assert mic[2] == pytest.approx(rad.max())


@pytest.mark.parametrize("seed", range(8))
def test_pixel_outlines_shifted_by_arbitrary_offsets(seed):
    """Regression: a pixel outline shifted by a non-representable offset is nearly (not exactly)
    degenerate; CGAL's exact construction used to divide by zero (process killed by SIGFPE)."""
    rng = np.random.default_rng(seed)
    poly = _core.trace_outline(synthetic.rasterize(synthetic.rounded_polygon(5, 1, 0.3, rng.uniform(0, 1)), 90))
    base = _core.max_inscribed_circle(poly).r
    for off in rng.uniform(-100, 100, (5, 2)):
        assert _core.max_inscribed_circle(poly + off).r == pytest.approx(base, rel=1e-9)
