import numpy as np
import pytest

from clumpcore.sampling import ShapeDistribution, draw_locations
from clumpcore.specimen import PRESETS

IB = ShapeDistribution(PRESETS["IB"]["mean"], PRESETS["IB"]["cov"])


def grid_moments(w):
    g = np.arange(101) / 100
    R, S = np.meshgrid(g, g, indexing="ij")
    m = np.array([(w * R).sum(), (w * S).sum()])
    c = np.array([[(w * (R - m[0]) ** 2).sum(), (w * (R - m[0]) * (S - m[1])).sum()],
                  [0, (w * (S - m[1]) ** 2).sum()]])
    c[1, 0] = c[0, 1]
    return m, c


def test_draws_match_the_target_within_sampling_error():
    """N = 12,518 draws over a library that covers the map: sample mean and covariance equal the
    distribution's (the Gaussian on the 0.01 grid, truncated to [0, 1]^2; its moments computed
    exactly) within 4 standard errors."""
    n = 12518
    d = draw_locations(np.ones((101, 101), int), IB, n, np.random.default_rng(1))
    x = np.stack([d.rl / 100, d.sl / 100])
    m, c = grid_moments(IB.grid_weights())
    se_m = np.sqrt(np.diag(c) / n)
    assert np.all(np.abs(x.mean(1) - m) < 4 * se_m)
    sc = np.cov(x)
    for i in range(2):
        for j in range(2):
            se = np.sqrt((c[i, i] * c[j, j] + c[i, j] ** 2) / n)
            assert abs(sc[i, j] - c[i, j]) < 4 * se
    # the discretised, truncated moments: R keeps the paper's mean; S (mean 0.72, sd 0.17) loses
    # its tail above S = 1, which lowers its mean to 0.702
    assert m[0] == pytest.approx(PRESETS["IB"]["mean"][0], abs=0.002)
    assert 0.69 < m[1] < 0.72
    assert d.empty_mass == 0


def test_empty_mass_is_reported_and_handled():
    counts = np.zeros((101, 101), int)
    counts[40:80, 50:90] = 1
    rng = np.random.default_rng(0)
    a = draw_locations(counts, IB, 5000, rng, empty="nearest")
    b = draw_locations(counts, IB, 5000, rng, empty="renormalize")
    w = IB.grid_weights()
    assert a.empty_mass == pytest.approx(w[counts == 0].sum())
    assert counts[a.rl, a.sl].all() and counts[b.rl, b.sl].all()
    assert "nearest" in a.policy and "rescaled" in b.policy


def test_library_that_does_not_cover_the_target_is_an_error():
    counts = np.zeros((101, 101), int)
    counts[5, 5] = 1
    with pytest.raises(ValueError, match="does not cover"):
        draw_locations(counts, IB, 10, np.random.default_rng(0))
    with pytest.raises(ValueError, match="does not cover"):
        draw_locations(counts, IB, 10, np.random.default_rng(0), empty="renormalize")


def test_fit_and_empirical():
    rng = np.random.default_rng(2)
    x = rng.multivariate_normal(PRESETS["IB"]["mean"], PRESETS["IB"]["cov"], 200)
    f = ShapeDistribution.fit(x[:, 0], x[:, 1])
    assert np.allclose(f.mean, x.mean(0)) and np.allclose(f.cov, np.cov(x.T))
    e = ShapeDistribution.empirical(x[:, 0] ** 2, x[:, 1])     # a skewed set stays skewed
    d = draw_locations(np.ones((101, 101), int), e, 20000, rng)
    r = d.rl / 100
    assert np.mean(r) == pytest.approx(np.mean(np.clip(np.rint(100 * x[:, 0] ** 2), 0, 100) / 100), abs=0.01)
    assert np.mean(r) > np.median(r)                            # right-skewed
    with pytest.raises(ValueError, match="positive definite"):
        ShapeDistribution((0.5, 0.5), ((0.01, 0.02), (0.02, 0.01)))
