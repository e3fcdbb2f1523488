"""A specimen from a user's grain images: sizes in mm from the pixel size, the area-weighted
size curve, the fitted (R, S) distribution, and the CLI path to a direct shear."""
import json
import os

import cv2
import numpy as np
import pytest

import clumpcore as cc
from clumpcore import synthetic
from clumpcore.specimen import from_grains, make_specimen

PX = 0.02   # mm per pixel
# the test libraries are small on purpose (the sparse-library warning is tested in test_specimen)
pytestmark = pytest.mark.filterwarnings("ignore:the library is sparse")


def _canvas(path, shapes):
    """Write one binary image holding every (AnalyticShape, diameter_px), apart."""
    from conftest import write_grain_image

    write_grain_image(path, shapes, gap=10)


@pytest.fixture(scope="module")
def two_class_image(tmp_path_factory):
    """10 small (40 px) and 10 large (80 px) grains, ellipses of three aspect ratios."""
    shapes = []
    for i in range(10):
        for d in (40, 80):
            shapes.append((synthetic.ellipse(1.0, (0.5, 0.7, 0.9)[i % 3]), d))
    p = tmp_path_factory.mktemp("grains") / "two_class.png"
    _canvas(p, shapes)
    return str(p)


def test_sizes_come_in_mm_and_the_curve_is_weighted_by_area(two_class_image):
    soil = from_grains(two_class_image, PX, psd="measured", threads=1, progress=False)
    assert soil.report["measured"] == 20
    small, large = np.sort(soil.d_mm)[:10], np.sort(soil.d_mm)[10:]
    # equal-area diameters of the rasters, within the pixelation error of a 40 px grain
    np.testing.assert_allclose(small, 40 * PX, rtol=0.02)
    np.testing.assert_allclose(large, 80 * PX, rtol=0.02)
    # by area the small class holds 10 * 40^2 / (10 * 40^2 + 10 * 80^2) = 20 %; the measured
    # curve passes between the Hazen positions of the last small and the first large grain
    V = float(soil.psd.cdf(60 * PX))
    assert 0.18 < V < 0.25
    # ellipses: S is b/a of each, R is 1 for none of them but defined for all
    assert soil.report["R_undefined"] == 0
    assert soil.shape.mean[1] == pytest.approx(np.mean([0.5, 0.7, 0.9, 0.5, 0.7, 0.9, 0.5, 0.7, 0.9, 0.5]), abs=0.03)


@pytest.fixture(scope="module")
def rosin_rammler_image(tmp_path_factory):
    """60 grains whose area-weighted sizes follow Rosin-Rammler D = 1 mm, lambda = 3 at 0.01 mm
    per pixel: sizes at the quantiles (i + 1/2)/60 of the number density f_V(d) / d^2."""
    D, lam = 1.0, 3.0
    d = np.linspace(0.2, 2.2, 20001)
    fV = lam / D * (d / D) ** (lam - 1) * np.exp(-(d / D) ** lam)
    Fn = np.cumsum(fV / d ** 2)
    Fn /= Fn[-1]
    sizes = np.interp((np.arange(60) + 0.5) / 60, Fn, d)
    shapes = [(synthetic.ellipse(1.0, (0.6, 0.75, 0.9)[i % 3]), s / 0.01) for i, s in enumerate(sizes)]
    p = tmp_path_factory.mktemp("grains") / "rr.png"
    _canvas(p, shapes)
    return str(p), D, lam


def test_fitted_curve_recovers_the_rosin_rammler_of_the_grains(rosin_rammler_image):
    path, D, lam = rosin_rammler_image
    soil = from_grains(path, 0.01, psd="fit", threads=1, progress=False)
    rr = soil.psd
    assert soil.report["measured"] == 60 and soil.report["D"] == rr.D
    # 60 grains at fixed quantiles, each size pixelated (1 px of 27-166 px): D to 1 %, lambda
    # (a slope, more sensitive to the coarse tail's few grains) to 5 %; measured 0.14 % and 2.9 %
    assert rr.D == pytest.approx(D, rel=0.01)
    assert rr.lam == pytest.approx(lam, rel=0.05)
    assert rr.r2 > 0.99
    # the same pixels at twice the pixel size: twice the sizes, the same shapes
    twice = from_grains(path, 0.02, psd="fit", threads=1, progress=False)
    assert twice.psd.D == pytest.approx(2 * rr.D, rel=1e-9)
    assert twice.psd.lam == pytest.approx(rr.lam, rel=1e-9)
    assert twice.shape.mean == soil.shape.mean


def test_specimen_from_the_measured_curve_keeps_the_area_share(two_class_image):
    meas = from_grains(two_class_image, PX, psd="measured", threads=1, progress=False)
    spec = make_specimen(None, meas.psd, None, vessel_mm=(40, 20), porosity=0.2, seed=0)
    share = spec.area[spec.d < 60 * PX].sum() / spec.area.sum()
    # 200 equal-volume fractions: the share is resolved to 1/200 plus the count rounding
    assert share == pytest.approx(float(meas.psd.cdf(60 * PX)), abs=0.02)


def test_bad_from_grains_input(two_class_image, tmp_path, capsys):
    for bad in (0, -1, float("nan")):
        with pytest.raises(ValueError, match="pixel size"):
            from_grains(two_class_image, bad)
    with pytest.raises(ValueError, match="psd must be"):
        from_grains(two_class_image, PX, psd="sieve")
    empty = tmp_path / "empty.png"
    cv2.imwrite(str(empty), np.zeros((50, 50), np.uint8))
    with pytest.raises(ValueError, match="no measurable grain|no grain"):
        from_grains(str(empty), PX)
    from clumpcore.cli import main

    assert main(["specimen", "--from-grains", two_class_image]) == 2
    assert "needs --pixel-size-mm" in capsys.readouterr().err
    assert main(["specimen", "--from-grains", two_class_image, "--pixel-size-mm", "0.02", "--preset", "IB"]) == 2
    assert "leave out --preset" in capsys.readouterr().err
    assert main(["specimen", "--preset", "IB", "--shear", str(tmp_path / "s")]) == 2
    assert "--from-grains" in capsys.readouterr().err


@pytest.mark.slow
def test_real_masks_to_a_specimen(grains_dir, tmp_path, capsys):
    """The torrey pines beach mask at a stated 0.01 mm per pixel (grains of 0.16-1.2 mm)."""
    from concurrent.futures import ThreadPoolExecutor

    from clumpcore.cli import main

    mask = str(grains_dir / "torrey_pines_beach_mask.png")
    soil = from_grains(mask, 0.01, threads=1, progress=False)
    assert soil.report["measured"] > 400
    assert 0.3 < soil.psd.D50 < 1.2 and soil.report["r2"] > 0.98
    lib_path = str(tmp_path / "lib.h5")
    with ThreadPoolExecutor(2) as ex:
        cc.ClumpLibrary.build(lib_path, synthetic=300, seed=2, executor=ex, progress=False).close()
    out = str(tmp_path / "spec.h5")
    assert main(["specimen", lib_path, "--from-grains", mask, "--pixel-size-mm", "0.01", "--width-mm", "20",
                 "--height-mm", "10", "--out", out]) == 0
    got = json.loads(capsys.readouterr().out)
    spec = cc.Specimen.load(out)
    assert got["N"] == spec.N > 50
    assert got["ks_size_by_volume"] < 0.1
    # the specimen's shapes follow the measured ones (the library is small: within 0.08)
    assert abs(spec.R.mean() - soil.report["R_mean"]) < 0.08
    assert abs(spec.S.mean() - soil.report["S_mean"]) < 0.08


@pytest.mark.slow
def test_cli_shears_a_specimen_made_from_images(rosin_rammler_image, tmp_path, capsys):
    from concurrent.futures import ThreadPoolExecutor

    from clumpcore.cli import main

    path, D, lam = rosin_rammler_image
    lib_path = str(tmp_path / "lib.h5")
    with ThreadPoolExecutor(2) as ex:
        cc.ClumpLibrary.build(lib_path, synthetic=300, seed=2, executor=ex, progress=False).close()
    out = str(tmp_path / "shear")
    assert main(["specimen", lib_path, "--from-grains", path, "--pixel-size-mm", "0.01", "--shear", out,
                 "--scale", "0.1"]) == 0
    got = json.loads(capsys.readouterr().out)
    with open(os.path.join(out, "results.json")) as f:
        res = json.load(f)
    assert got["phi_p"] == pytest.approx(res["phi_p"], abs=0.01) and 10 < res["phi_p"] < 75
    assert res["config"]["preset"] == "from-grains"
    spec = cc.Specimen.load(os.path.join(out, "specimen.h5"))
    assert spec.N == res["N"] and spec.info["from_grains"]["measured"] == 60
