"""Maximum inscribed circle against an independent branch and bound (written here in numpy), and
its two native methods against each other: the branch and bound with exact cell solves ('bnb',
the default) and CGAL's segment Voronoi diagram ('sdg')."""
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


METHODS = ["auto", "sdg"]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("seed", range(6))
def test_mic_matches_branch_and_bound_on_random_polygons(seed, method):
    rng = np.random.default_rng(seed)
    poly = random_star_polygon(rng, int(rng.integers(5, 40)))
    x, y, r = _core.max_inscribed_circle(poly, method)
    rb, cb = brute_force_mic(poly)
    assert r == pytest.approx(rb, rel=1e-9)
    # the reported clearance is the true distance of the reported centre
    assert _seg_dist(poly, np.array([x, y])) == pytest.approx(r, rel=1e-12)


@pytest.mark.parametrize("shape,dpx", [(synthetic.disc(), 40), (synthetic.rounded_rectangle(1, 0.4, 0.2, 0.3), 50),
                                       (synthetic.rounded_polygon(3, 1, 0.1, 0.2), 60)])
@pytest.mark.parametrize("method", METHODS)
def test_mic_matches_branch_and_bound_on_pixel_outlines(shape, dpx, method):
    poly = _core.trace_outline(synthetic.rasterize(shape, dpx))
    r = _core.max_inscribed_circle(poly, method).r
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


def _regular(n, r=50.0, phase=0.0):
    a = phase + 2 * np.pi * np.arange(n) / n
    return np.stack([r * np.cos(a), r * np.sin(a)], 1)


def _hard_polygons():
    """Inputs that stress the branch and bound: exact symmetry (many equidistant sites), flat
    ridges between parallel edges, reflex vertices, needles, and many vertices."""
    out = {"square": np.array([[0, 0], [10, 0], [10, 10], [0, 10.0]]),
           "needle 1000:1": np.array([[0, 0], [1000, 0], [1000, 1], [0, 1.0]]),
           "regular 7-gon": _regular(7), "regular 400-gon": _regular(400, phase=0.1),
           "star 12": np.concatenate([_regular(12, 50)[:, None], _regular(12, 15, np.pi / 12)[:, None]], 1).reshape(-1, 2),
           "L shape": np.array([[0, 0], [30, 0], [30, 10], [10, 10], [10, 40], [0, 40.0]]),
           "comb": np.array([[0, 0], [50, 0], [50, 20], [40, 20], [40, 5], [30, 5], [30, 20], [20, 20], [20, 5],
                             [10, 5], [10, 20], [0, 20.0]])}
    t = np.linspace(0, 2 * np.pi, 5000, endpoint=False)
    out["5000 vertices"] = np.stack([60 * np.cos(t), 25 * np.sin(t) * (1 + 0.2 * np.cos(5 * t))], 1)
    for name, shape, dpx in [("pixel rounded rectangle", synthetic.rounded_rectangle(1, 0.5, 0.25, 0.4), 256),
                             ("pixel rectangle 0 deg", synthetic.rounded_rectangle(1, 0.3, 0.05, 0.0), 200),
                             ("pixel disc", synthetic.disc(), 256), ("pixel 6-gon", synthetic.rounded_polygon(6, 1, 0.15, 0.1), 256)]:
        out[name] = _core.trace_outline(synthetic.rasterize(shape, dpx)).astype(float)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", list(_hard_polygons()))
def test_bnb_and_segment_voronoi_agree(name):
    poly = _hard_polygons()[name]
    a = _core.max_inscribed_circle(poly)
    b = _core.max_inscribed_circle(poly, "sdg")
    assert a.r == pytest.approx(b.r, rel=1e-12)
    # each reported radius is the clearance of its own reported centre
    for m in (a, b):
        assert _inside(poly, np.array([m.x, m.y]))
        assert _seg_dist(poly, np.array([m.x, m.y])) == pytest.approx(m.r, rel=1e-12)


def test_mic_method_is_checked():
    with pytest.raises(ValueError, match="method"):
        _core.max_inscribed_circle(np.array([[0, 0], [1, 0], [0, 1.0]]), "fast")


@pytest.mark.parametrize("name", ["pixel rounded rectangle", "pixel disc", "pixel 6-gon", "L shape", "comb",
                                  "5000 vertices", "star 12"])
@pytest.mark.slow
def test_sampled_medial_axis_follows_the_exact_one(name):
    """The clump generator's medial axis (Voronoi diagram of boundary samples): vertices inside
    with their exact clearance, and the best of them within a sample spacing of the exact
    inscribed circle."""
    poly = _hard_polygons()[name]
    ext = (poly.max(0) - poly.min(0)).max()
    spacing = ext / 128
    v, r, e, mic = _core.medial_axis(poly, "sampled")
    vx, rx, ex, micx = _core.medial_axis(poly, "sdg")
    assert len(v) > 3 and len(e) > 0 and e.max() < len(v)
    assert mic[2] == pytest.approx(micx[2], rel=1e-12)          # the exact circle is attached
    for q, rq in zip(v[::5], r[::5]):
        assert _inside(poly, q)
        assert _seg_dist(poly, q) == pytest.approx(rq, rel=1e-12)
    # its best vertex is within a sample spacing of the maximum inscribed circle
    assert micx[2] - r.max() <= spacing
    # ... and converges on it as the samples get denser
    _, rf, _, _ = _core.medial_axis(poly, "sampled", spacing / 8)
    assert micx[2] - rf.max() <= spacing / 8


def test_medial_axis_method_is_checked():
    with pytest.raises(ValueError, match="method"):
        _core.medial_axis(np.array([[0, 0], [1, 0], [0, 1.0]]), "exact")


def test_mic_on_a_scaled_pixel_outline_where_the_segment_diagram_falls_short():
    """Found by fuzzing: on this pixel outline scaled by 0.0915, CGAL's segment Voronoi diagram
    (method 'sdg') reports an inscribed circle 2 % too small. The default method must match the
    independent numpy branch and bound."""
    shape = synthetic.rounded_polygon(3, 1, 0.8564820455586261, 3.3981729743951794)
    poly = _core.trace_outline(synthetic.rasterize(shape, 237)).astype(float) * 0.09152182748016659
    r = _core.max_inscribed_circle(poly).r
    rb, _ = brute_force_mic(poly)
    assert r == pytest.approx(rb, rel=1e-9)
    assert r >= _core.max_inscribed_circle(poly, "sdg").r


@pytest.mark.parametrize("seed", range(4))
def test_small_outline_far_from_the_origin(seed):
    """An outline 1e-4 across placed 1e4 away: orientation and the inscribed circle must come out
    as for the same outline at the origin (the signed area used to lose its sign to cancellation)."""
    rng = np.random.default_rng(seed)
    poly = random_star_polygon(rng, int(rng.integers(6, 60)))
    poly = (poly - poly.mean(0)) * 2e-6
    far = poly + rng.uniform(1e4, 7e4, 2)
    r0 = _core.max_inscribed_circle(poly).r
    assert _core.max_inscribed_circle(far).r == pytest.approx(r0, rel=1e-6)
    for p in (far, far[::-1]):                       # either input orientation
        v = _core.validate_polygon(p) - far[0]          # positive orientation, judged exactly here
        x, y = v[:, 0], v[:, 1]
        assert np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)) > 0
