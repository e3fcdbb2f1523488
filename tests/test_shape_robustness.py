"""Random outlines of every kind through measure and make_clump: a valid result or a clear
ValueError/RuntimeError, never a crash (CGAL's exact constructions once aborted the process on
shifted pixel outlines; see medial_axis.cpp)."""
import cv2
import numpy as np
import pytest

import clumpcore as cc
from clumpcore import _core, synthetic as sy


def outline_of(kind, rng, s):
    if kind == "star":
        m = int(rng.integers(4, 300))
        ang = (np.arange(m) + rng.uniform(0, 0.9, m)) * 2 * np.pi / m
        r = rng.uniform(0.1, 1.0, m) * 10 ** rng.uniform(-3, 4)
        return np.stack([r * np.cos(ang), r * np.sin(ang)], 1) + rng.uniform(-1e4, 1e4, 2)
    if kind == "shifted pixels":
        spec = sy.random_specs(1, seed=s, diameter_px=int(rng.integers(20, 160)))[0]
        return cc.grains_from_mask(spec.mask() > 0).grains[0].outline + rng.uniform(-500, 500, 2)
    if kind == "blob":
        img = cv2.GaussianBlur(rng.random((60, 60)), (0, 0), 3) > 0.5
        gs = cc.grains_from_mask(img, min_area=50).grains
        return gs[0].outline * rng.uniform(0.1, 10) if gs else None
    m = int(rng.integers(3, 50))
    ang = np.arange(m) * 2 * np.pi / m
    return np.stack([np.cos(ang), np.sin(ang)], 1) * 100 + rng.normal(0, 1e-9, (m, 2))


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["star", "shifted pixels", "blob", "near-regular"])
def test_random_outlines_never_crash(kind):
    cp, rp = cc.clump_params(), cc.params()
    done = 0
    for s in range(25):
        poly = outline_of(kind, np.random.default_rng(1000 * len(kind) + s), s)
        if poly is None:
            continue
        try:
            m = _core.measure(poly, rp)
            c = _core.make_clump(poly, cp, rp)
        except (ValueError, RuntimeError):
            continue
        assert m["area"] > 0 and 0 < m["S"] <= 1
        assert len(c["circles"]) >= 1 and np.isfinite(c["circles"]).all()
        done += 1
    assert done >= 10
