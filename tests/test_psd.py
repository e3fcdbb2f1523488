import numpy as np
import pytest

import clumpcore as cc
from clumpcore.psd import RosinRammler, TabulatedPSD, fractions


def test_indiana_beach_worked_example():
    """Paper: D = 1.2 mm, lambda = 2.3, vessel 100 x 48 x 1 mm, porosity 0.2: the 0.94 mm fraction
    needs 27 particles and the vessel N = 12,518 (our rule: upper bound, floor; within 2 %)."""
    f = fractions(RosinRammler(1.2, 2.3), 4800, 0.2)
    i = int(np.argmin(np.abs(f.size_mm - 0.94)))
    assert abs(f.size_mm[i] - 0.94) < 0.005
    assert f.count[i] == 27
    assert abs(f.N - 12518) / 12518 <= 0.02
    assert len(f.count) == 200 and f.dV == pytest.approx(0.005)


@pytest.mark.parametrize("D,lam", [(1.2, 2.3), (0.67, 5.0), (1.4, 1.0)])
def test_fit_recovers_known_parameters(D, lam):
    sieves = np.array([0.075, 0.106, 0.15, 0.25, 0.425, 0.6, 0.85, 1.18, 2.0, 2.36, 4.75])
    passing = 100 * RosinRammler(D, lam).cdf(sieves)
    fit = RosinRammler.fit(sieves, passing)
    assert fit.D == pytest.approx(D, rel=1e-8) and fit.lam == pytest.approx(lam, rel=1e-8)
    assert fit.r2 == pytest.approx(1.0)
    # with sieve noise (0.5 % passing) the fit is still close
    rng = np.random.default_rng(0)
    noisy = np.clip(passing + rng.normal(0, 0.5, passing.size), 0, 100)
    fit2 = RosinRammler.fit(sieves, np.maximum.accumulate(noisy))
    assert fit2.D == pytest.approx(D, rel=0.05) and fit2.lam == pytest.approx(lam, rel=0.1)


def test_d50_and_cu_closed_forms():
    p = RosinRammler(1.2, 2.3)
    assert p.D50 == pytest.approx(1.2 * np.log(2) ** (1 / 2.3))
    assert p.Cu == pytest.approx((np.log(1 / 0.4) / np.log(1 / 0.9)) ** (1 / 2.3))


def test_fines_cut_reports_dropped_volume():
    p = RosinRammler(1.4, 1.0)
    f = fractions(p, 4800, 0.2, d_cut_mm=0.15)
    assert f.dropped_fraction == pytest.approx(1 - np.exp(-0.15 / 1.4))
    assert f.size_mm.min() >= 0.15
    assert f.N < fractions(p, 4800, 0.2).N


def test_tabulated_gap_graded_curve():
    t = TabulatedPSD.from_sieves([0.1, 0.2, 0.5, 1.0, 2.0], [5, 40, 40, 60, 100])   # a gap
    f = fractions(t, 4800, 0.2)
    assert not ((f.size_mm > 0.2 + 1e-9) & (f.size_mm < 0.5 - 1e-9)).any()            # nothing in the gap
    assert np.all(np.diff(f.size_mm) >= 0)


@pytest.mark.parametrize("args,msg", [
    (([], []), "empty"), (([-1, 1], [10, 100]), "> 0"), (([1, 2], [50, 30]), "decrease"),
    (([1, 2], [10, 120]), r"\[0, 100\]"),
])
def test_bad_sieve_data(args, msg):
    with pytest.raises(ValueError, match=msg):
        RosinRammler.fit(*args)


@pytest.mark.parametrize("n_p", [0.0, 1.0, -0.1, 1.5])
def test_bad_porosity(n_p):
    with pytest.raises(ValueError, match="porosity"):
        fractions(RosinRammler(1, 2), 4800, n_p)


def test_bad_parameters():
    with pytest.raises(ValueError, match="D must be"):
        RosinRammler(-1, 2)
    assert cc.RosinRammler is RosinRammler


def test_leftover_volume_is_reported():
    """The volume the counting cannot place (less than one particle of the coarsest fraction) is
    reported, and with it the counted solid adds up to the solid volume asked for."""
    import math

    from clumpcore.soils import preset

    psd, _, ex = preset("WGLB")
    f = fractions(psd, 30 * 14.4, 0.2, 200, 1.0, ex.get("d_cut_mm"))
    placed = float((math.pi / 4 * f.size_mm ** 2 * f.count).sum())
    assert placed / f.solid_volume_mm3 + f.leftover_fraction == pytest.approx(1.0, rel=1e-9)
    assert 0.03 < f.leftover_fraction < 0.1           # WGLB at scale 0.3: its coarsest tail
    assert f.leftover_fraction * f.solid_volume_mm3 < math.pi / 4 * f.size_mm[-1] ** 2
