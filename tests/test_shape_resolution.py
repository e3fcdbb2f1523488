"""Resolution limits of roundness: R_reliable, the warning on small grains, the library's
refusal of real grains too small for their R (the time of tiny grains is a bench:
bench/bench_measure.py --only tiny)."""
import warnings

import cv2
import numpy as np
import pytest

import clumpcore as cc
from clumpcore import synthetic as sy


def _grain(d, shape=None):
    img = sy.rasterize(shape or sy.rounded_polygon(4, 1.0, 0.3, angle=0.3), d)
    return cc.grains_from_mask(img > 0, min_area=4).grains[0]


def test_R_reliable_follows_the_size_limit():
    assert cc.R_MIN_D_PX == 150
    big, small = cc.measure(_grain(200)), cc.measure(_grain(60))
    assert big.R_reliable and not small.R_reliable
    assert big.row()["R_reliable"] is True and small.row()["R_reliable"] is False


def test_measure_many_warns_when_most_grains_are_too_small():
    small = [_grain(60)] * 6
    with pytest.warns(UserWarning, match=r"6 of 6 grains are smaller than 150 px"):
        cc.measure_many(small, progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cc.measure_many(small, progress=False, warn_resolution=False)
        cc.measure_many([_grain(200)] * 3 + small[:2], progress=False)    # most are large


def _mask_with_discs(path, diameters):
    """one image with a disc of each diameter, side by side"""
    w = int(sum(diameters) + 30 * (len(diameters) + 1))
    h = int(max(diameters) + 60)
    img = np.zeros((h, w), np.uint8)
    x = 30
    for d in diameters:
        cv2.circle(img, (int(x + d / 2), h // 2), int(d / 2), 255, -1)
        x += d + 30
    cv2.imwrite(str(path), img)
    return path


def test_library_refuses_real_grains_too_small_for_their_roundness(tmp_path):
    src = _mask_with_discs(tmp_path / "discs.png", [70, 120, 170, 200])
    lib = cc.ClumpLibrary.build(tmp_path / "lib.h5", sources=[src], progress=False)
    with lib:
        assert len(lib) == 2
        why = [r[2] for r in lib.rejected()]
    assert sum("roundness unreliable: d = " in w for w in why) == 2, why
    with cc.ClumpLibrary.build(tmp_path / "all.h5", sources=[src], progress=False, min_d_px=0) as lib:
        assert len(lib) == 4
    with pytest.raises(ValueError, match="min_d_px"):
        cc.ClumpLibrary.build(tmp_path / "bad.h5", sources=[src], progress=False, min_d_px=-1)


def test_cli_measure_warns_about_small_grains(tmp_path, capsys):
    from clumpcore import cli

    src = _mask_with_discs(tmp_path / "small.png", [40, 45, 50, 55, 60, 65])
    assert cli.main(["measure", str(src)]) == 0
    assert "warning: 6 of 6 grains are smaller than 150 px" in capsys.readouterr().err

