import csv
import pytest

import numpy as np
import cv2

from clumpcore import cli, synthetic as sy


def test_measure_writes_csv_and_plots(tmp_path, capsys):
    img = sy.rasterize(sy.rounded_polygon(4, 1, 0.3), 150, margin=8) * 255
    cv2.imwrite(str(tmp_path / "g.png"), img)
    rc = cli.main(["measure", str(tmp_path / "g.png"), "--csv", str(tmp_path / "o.csv"),
                   "--plot", str(tmp_path / "plots")])
    assert rc == 0
    with open(tmp_path / "o.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1 and abs(float(rows[0]["R"]) - 0.3 / 1.3) < 0.03
    assert (tmp_path / "plots" / "g_0001.png").stat().st_size > 1000


def test_user_error_is_one_line(tmp_path, capsys):
    rc = cli.main(["measure", str(tmp_path / "none.png")])
    err = capsys.readouterr().err
    assert rc == 2 and "error" in err and "Traceback" not in err


@pytest.mark.slow
def test_demo(tmp_path):
    assert cli.main(["demo", "--out", str(tmp_path), "--synthetic", "150", "--shear-scale", "0.15",
                     "--shear-fraction", "0.01"]) == 0
    assert (tmp_path / "specimen.png").exists() and (tmp_path / "demo_library.h5").exists()
    assert (tmp_path / "dem_packed.png").exists()
    assert (tmp_path / "shear" / "shear_curves.png").exists()
    assert (tmp_path / "shear" / "results.json").exists()
    with open(tmp_path / "examples.csv") as f:
        rows = list(csv.DictReader(f))
    errs = [abs(float(r["R"]) - float(r["R_exact"])) for r in rows if r["R_exact"] != "nan"]
    assert len(rows) == 8 and max(errs) < 0.03
    assert np.all([(tmp_path / f"example_{i:02d}.png").exists() for i in range(8)])


def test_any_roundness_parameter_from_the_command_line(tmp_path, capsys):
    img = sy.rasterize(sy.rounded_polygon(4, 1, 0.3), 150, margin=8) * 255
    cv2.imwrite(str(tmp_path / "g.png"), img)
    out = {}
    for name, extra in (("default", []), ("chords", ["--param", "corner_method=chords", "--param", "phases=2"])):
        assert cli.main(["measure", str(tmp_path / "g.png"), "--csv", str(tmp_path / f"{name}.csv")] + extra) == 0
        with open(tmp_path / f"{name}.csv") as f:
            out[name] = float(next(csv.DictReader(f))["R"])
    assert out["default"] != out["chords"] and abs(out["chords"] - 0.3 / 1.3) < 0.03
    # clump: its --max-dev is the clump's, the roundness one goes through --param
    assert cli.main(["clump", str(tmp_path / "g.png"), "--max-dev", "0.05", "--param", "window_phases=1"]) == 0
    capsys.readouterr()
    for bad in (["--param", "nosuch=1"], ["--param", "corner_softness"], ["--param", "window_phases=1.5"]):
        assert cli.main(["measure", str(tmp_path / "g.png")] + bad) == 2
        err = capsys.readouterr().err
        assert "error" in err and "Traceback" not in err


def test_measure_in_mm_and_clump_one_label(tmp_path, capsys):
    img = np.zeros((120, 260), np.uint8)
    yy, xx = np.mgrid[:120, :260]
    img[(xx - 60) ** 2 + (yy - 60) ** 2 <= 40 ** 2] = 255
    img[(xx - 190) ** 2 + (yy - 60) ** 2 <= 30 ** 2] = 255
    cv2.imwrite(str(tmp_path / "two.png"), img)
    assert cli.main(["measure", str(tmp_path / "two.png"), "--csv", str(tmp_path / "o.csv"),
                     "--pixel-size-mm", "0.05"]) == 0
    with open(tmp_path / "o.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2
    for r in rows:
        assert abs(float(r["d_mm"]) - 0.05 * float(r["d"])) < 1e-5 * float(r["d_mm"])   # CSV: 6 digits
    assert sorted(round(float(r["d_mm"]), 1) for r in rows) == [3.0, 4.0]   # d = 60 and 80 px
    capsys.readouterr()
    small = [int(r["label"]) for r in rows if float(r["d"]) < 70][0]
    assert cli.main(["clump", str(tmp_path / "two.png"), "--label", str(small)]) == 0
    out = [line for line in capsys.readouterr().out.splitlines() if line.strip()]
    assert len(out) == 1
    assert cli.main(["clump", str(tmp_path / "two.png"), "--label", "99"]) == 2
    assert "no grain labelled 99" in capsys.readouterr().err
    assert cli.main(["measure", str(tmp_path / "two.png"), "--pixel-size-mm", "-1"]) == 2
