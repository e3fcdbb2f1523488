"""The paper's parametric study: presets, the library's supply of each soil and its targeted
extension, the trend verdicts, and the resumable study command on a small disc box."""
import json
import os

import numpy as np
import pytest

import clumpcore as cc
from clumpcore import study
from clumpcore.sampling import ShapeDistribution, supply
from clumpcore.specimen import PRESETS, preset
from clumpcore.synthetic import GrainSpec, aimed_specs


def test_every_table1_soil_is_a_preset_with_the_papers_means():
    for soil, row in study.SOIL_TABLE.items():
        assert soil in PRESETS
        psd, shape, _ = preset(soil)
        # Rosin-Rammler D50 = D (ln 2)^(1/lambda) against Table 1's D50: the paper's own D and
        # lambda give 0.62 for 30A's 0.58 and 1.06 for GB's 1.00, the worst two (6-7 %)
        assert psd.D50 == pytest.approx(row["D50"], rel=0.075), soil
        if shape is None:
            assert row["Rm"] == row["Sm"] == 1.0
            continue
        assert tuple(shape.mean) == (row["Rm"], row["Sm"])
        # the assumed covariance keeps the truncated mean R at the paper's value (IB's absolute
        # spread would put 30A's at 0.185)
        w = shape.grid_weights()
        g = np.arange(101) / 100
        assert (w.sum(1) * g).sum() == pytest.approx(row["Rm"], abs=0.002), soil


def test_the_iia_variants_run_from_the_cli_parser():
    from clumpcore.cli import build_parser

    a = build_parser().parse_args(["shear", "--preset", "IIA_0.32", "--out", "x"])
    assert a.preset == "IIA_0.32"
    with pytest.raises(SystemExit):
        build_parser().parse_args(["shear", "--preset", "IIA_0.42", "--out", "x"])


def test_supply_against_a_brute_force_nearest_move():
    dist = ShapeDistribution((0.5, 0.6), ((0.01, 0.0), (0.0, 0.02)))
    full = np.ones((101, 101), int)
    s = supply(full, dist)
    assert s["empty_mass"] == 0 and s["mean_shift"] == 0
    assert s["drawn_mean"] == pytest.approx(s["target_mean"], abs=1e-12)
    # two occupied cells: every cell's mass goes to the nearer one
    counts = np.zeros((101, 101), int)
    counts[40, 50] = counts[70, 80] = 2
    s = supply(counts, dist)
    w = dist.grid_weights()
    ii, jj = np.meshgrid(np.arange(101), np.arange(101), indexing="ij")
    d1 = np.hypot(ii - 40, jj - 50)
    d2 = np.hypot(ii - 70, jj - 80)
    near1 = d1 <= d2
    assert s["mean_shift"] == pytest.approx((w * np.minimum(d1, d2)).sum() / 100, rel=1e-5)
    p1 = w[near1].sum()
    assert s["drawn_mean"][0] == pytest.approx(p1 * 0.40 + (1 - p1) * 0.70, abs=1e-4)
    assert s["empty_mass"] == pytest.approx(1 - w[40, 50] - w[70, 80], rel=1e-12)


def _measured(specs):
    out = []
    for sp in specs:
        g = cc.grains_from_mask(sp.mask() > 0).grains[0]
        m = cc.measure(g.outline)
        out.append((m.R, m.S))
    return np.array(out)


def test_aimed_grains_land_at_low_sphericity():
    # rounded needles: R 0.62, S 0.32. The knobs of random_specs (elongation = S) land them near
    # S 0.5 (rounding adds to the width); the inverted recipe must land the mean within 0.05
    targets = [(0.62, 0.32)] * 10
    m = _measured(aimed_specs(targets, seed=3, diameter_px=112))
    assert abs(np.median(m[:, 1]) - 0.32) < 0.05
    assert abs(np.median(m[:, 0]) - 0.62) < 0.1
    naive = _measured([GrainSpec(seed=s.seed, n=s.n, elongation=0.32, rounding=s.rounding, roughness=s.roughness,
                                 diameter_px=112) for s in aimed_specs(targets, seed=3, diameter_px=112)])
    assert np.median(naive[:, 1]) > np.median(m[:, 1]) + 0.08
    assert aimed_specs(targets, seed=3) == aimed_specs(targets, seed=3)


@pytest.fixture(scope="module")
def small_library(tmp_path_factory):
    from concurrent.futures import ThreadPoolExecutor

    path = str(tmp_path_factory.mktemp("lib") / "small.h5")
    with ThreadPoolExecutor(2) as ex:
        cc.ClumpLibrary.build(path, synthetic=40, seed=5, executor=ex, progress=False).close()
    return path


def test_extend_fills_what_a_soil_needs_and_keeps_every_key(small_library, tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    shape = ShapeDistribution((0.6, 0.32), ((0.002, 0.0), (0.0, 0.002)))
    out = str(tmp_path / "ext.h5")
    with open(small_library, "rb") as f:
        before_bytes = f.read()
    with ThreadPoolExecutor(2) as ex:
        rep = cc.ClumpLibrary.extend(small_library, shape, out=out, per_cell=1, min_weight=2e-3, rounds=2,
                                     max_grains=60, seed=1, executor=ex, progress=False, name="needles")
    with open(small_library, "rb") as f:
        assert f.read() == before_bytes          # the source is untouched
    assert 0 < rep["clumps_added"] <= rep["grains_made"] <= 60
    assert rep["after"]["empty_mass"] < rep["before"]["empty_mass"] - 0.05
    assert rep["after"]["mean_shift"] < rep["before"]["mean_shift"]
    with cc.ClumpLibrary.open(small_library) as a, cc.ClumpLibrary.open(out) as b:
        assert len(b) == len(a) + rep["clumps_added"]
        # every old clump is still filed under its old key with the same geometry
        for k in a.keys():
            ra, rb = a.get(k), b.get(k)
            assert (ra.R, ra.label, ra.source) == (rb.R, rb.label, rb.source)
            np.testing.assert_array_equal(ra.circles, rb.circles)
        ext = json.loads(b.attrs["parameters"])["extensions"]
        assert ext[-1]["name"] == "needles" and ext[-1]["added"] == rep["clumps_added"]
        assert supply(b.counts(), shape)["empty_mass"] == pytest.approx(rep["after"]["empty_mass"])
    with pytest.raises(ValueError, match=">= 1"):
        cc.ClumpLibrary.extend(small_library, shape, out=out, per_cell=0)


def _rows(values, x_of, noise, seed=0):
    rng = np.random.default_rng(seed)
    rows = []
    for soil, f in values.items():
        for s in range(3):
            rows.append({"soil": soil, "seed": s, "status": "done", **study.SOIL_TABLE[soil],
                         "phi_p": f + rng.normal(0, noise), "psi_p": f / 3 + rng.normal(0, noise),
                         "n": 0.15 + rng.normal(0, 0.001)})
    return rows


def test_trend_verdicts_against_known_slopes():
    rnd = study.STUDIES["roundness"]["soils"]
    Rm = {s: study.SOIL_TABLE[s]["Rm"] for s in rnd}
    # phi falls by 20 deg from R 0 to 1 with 1 deg noise: holds; flat: within the spread
    falling = study.summarize(_rows({s: 45 - 20 * Rm[s] for s in rnd}, Rm, 1.0))
    t = {x["key"]: x for x in study.trends(falling)}
    assert t["phi_p~roundness"]["verdict"] == "holds"
    assert t["phi_p~roundness"]["estimate"] == pytest.approx(-20, abs=3)
    flat = study.summarize(_rows({s: 40.0 for s in rnd}, Rm, 1.0, seed=1))
    t = {x["key"]: x for x in study.trends(flat)}
    assert t["phi_p~roundness"]["verdict"] == "within the spread"
    rising = study.summarize(_rows({s: 30 + 20 * Rm[s] for s in rnd}, Rm, 1.0, seed=2))
    t = {x["key"]: x for x in study.trends(rising)}
    assert t["phi_p~roundness"]["verdict"] == "opposite"
    # gradation: WGLB 5 deg above LB with 1 deg noise: holds; one test each: undetermined
    g = study.summarize(_rows({"LB": 40.0, "WGLB": 45.0}, None, 1.0, seed=3))
    t = {x["key"]: x for x in study.trends(g)}
    assert t["phi_p~gradation"]["verdict"] == "holds"
    one = study.summarize([r for r in _rows({"LB": 40.0, "WGLB": 45.0}, None, 1.0) if r["seed"] == 0])
    t = {x["key"]: x for x in study.trends(one)}
    assert t["phi_p~gradation"]["verdict"].startswith("undetermined")
    # seed-to-seed spread in the summary is the sample standard deviation
    s = study.summarize(_rows({"LB": 40.0}, None, 1.0, seed=4))["soils"]["LB"]["phi_p"]
    vals = [r["phi_p"] for r in _rows({"LB": 40.0}, None, 1.0, seed=4)]
    assert s["sd"] == pytest.approx(np.std(vals, ddof=1)) and s["count"] == 3


FAST = dict(samples=200, checkpoints=4, box_grains=0.0)    # small boxes: the mechanics, not the soil


def _read(path):
    with open(path) as f:
        return f.read()


@pytest.mark.slow
def test_study_runs_resumes_and_refuses_other_settings(tmp_path):
    out = str(tmp_path / "study")
    s = study.run_study(out, scale=0.12, seeds=2, soils=["GB"], overrides=FAST, progress=False)
    assert s["tests_done"] == 2 and s["tests_failed"] == 0
    gb = s["soils"]["GB"]
    assert gb["done"] == 2 and 0.05 < gb["n"]["mean"] < 0.35 and 5 < gb["phi_p"]["mean"] < 70
    for name in ("summary.csv", "summary.json", "report.md", "fig14_distributions.png", "fig15_roundness_curves.png",
                 "fig16_vs_R.png", "consolidated.png"):
        assert os.path.getsize(os.path.join(out, name)) > 100, name
    with open(os.path.join(out, "summary.json")) as f:
        on_disk = json.load(f)
    assert [r["phi_p"] for r in on_disk["rows"]] == [r["phi_p"] for r in s["rows"]]
    # the tests' own results are the rows
    with open(os.path.join(out, "tests", "GB_seed1", "results.json")) as f:
        assert json.load(f)["phi_p"] == s["rows"][1]["phi_p"]
    report = _read(os.path.join(out, "report.md"))
    assert "| GB |" in report and "phi_p rises as R falls" in report
    # a finished study resumes without rerunning anything; other settings are refused
    stamp = os.path.getmtime(os.path.join(out, "tests", "GB_seed0", "results.json"))
    again = study.run_study(out, scale=0.12, seeds=2, soils=["GB"], overrides=FAST, resume=True, progress=False,
                            figures=False)
    assert os.path.getmtime(os.path.join(out, "tests", "GB_seed0", "results.json")) == stamp
    assert [r["phi_p"] for r in again["rows"]] == [r["phi_p"] for r in s["rows"]]
    # a report of the tests done, running nothing: a third seed is planned but not run
    part = study.run_study(out, scale=0.12, seeds=2, soils=["GB"], overrides=FAST, resume=True, progress=False,
                           run_tests=False)
    assert part["tests_done"] == 2 and part["tests_not_run"] == 0
    with pytest.raises(ValueError, match="already holds a study"):
        study.run_study(out, scale=0.12, seeds=2, soils=["GB"], overrides=FAST, progress=False)
    with pytest.raises(ValueError, match="other settings"):
        study.run_study(out, scale=0.15, seeds=2, soils=["GB"], overrides=FAST, resume=True, progress=False)
    # more seeds extend the study (its tests stay valid); fewer are refused
    with pytest.raises(ValueError, match="other settings"):
        study.run_study(out, scale=0.12, seeds=1, soils=["GB"], overrides=FAST, resume=True, progress=False)
    more = study.run_study(out, scale=0.12, seeds=3, soils=["GB"], overrides=FAST, resume=True, progress=False,
                           run_tests=False)
    assert more["tests_done"] == 2 and more["tests_not_run"] == 1


def test_study_records_a_failed_test_and_goes_on(tmp_path):
    out = str(tmp_path / "fail")
    s = study.run_study(out, scale=0.12, seeds=1, soils=["GB"], overrides=dict(FAST, max_prep_steps=2000),
                        progress=False)
    assert s["tests_done"] == 0 and s["tests_failed"] == 1
    assert "no equilibrium" in s["rows"][0]["status"]
    with open(os.path.join(out, "tests", "GB_seed0", "error.json")) as f:
        assert "SimulationError" in json.load(f)["error"]
    assert "Failed tests" in _read(os.path.join(out, "report.md"))


def test_study_refuses_bad_plans(tmp_path):
    with pytest.raises(ValueError, match="unknown soil"):
        study.run_study(str(tmp_path / "a"), soils=["XX"])
    with pytest.raises(ValueError, match="seeds"):
        study.run_study(str(tmp_path / "b"), seeds=0, soils=["GB"])
    with pytest.raises(ValueError, match="not a per-study test setting"):
        study.run_study(str(tmp_path / "c"), soils=["GB"], overrides={"seed": 3})
    with pytest.raises(ValueError, match="normal stress"):
        study.run_study(str(tmp_path / "d"), soils=["GB"], overrides={"sigma_kpa": -1})
    assert not os.path.exists(str(tmp_path / "d"))


def test_cli_reports_supply_and_extends(small_library, tmp_path, capsys):
    from clumpcore.cli import main

    assert main(["library", "info", small_library, "--preset", "IIA_0.32", "--preset", "GB"]) == 0
    rep = json.loads(capsys.readouterr().out)["supply"]
    assert set(rep) == {"IIA_0.32"}                      # discs need no library
    out = str(tmp_path / "ext.h5")
    assert main(["library", "extend", small_library, "--out", out, "--preset", "IIA_0.32",
                 "--max-grains", "16", "--seed", "2"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert 0 < got["IIA_0.32"]["clumps_added"] <= 16
    assert got["IIA_0.32"]["empty_mass"][1] <= got["IIA_0.32"]["empty_mass"][0]
    assert got["IIA_0.32"]["empty_mass"][0] == pytest.approx(rep["IIA_0.32"]["empty_mass"], abs=1e-4)
    with cc.ClumpLibrary.open(out) as b, cc.ClumpLibrary.open(small_library) as a:
        assert len(b) == len(a) + got["IIA_0.32"]["clumps_added"]


@pytest.mark.slow
def test_study_status_reads_done_running_and_planned_tests(tmp_path, capsys):
    # seed 0 finished, seed 1 stopped half-way through its shear, seed 2 not started: --status
    # names each, reads the finished results and the stopped test's checkpoint, and runs nothing
    from conftest import half_sheared, sigterm_when

    from clumpcore.cli import main
    from clumpcore.shear import DirectShear, TestStopped
    out = str(tmp_path / "study")
    with sigterm_when(lambda t: t.out.endswith("GB_seed1") and half_sheared(t)), pytest.raises(TestStopped):
        study.run_study(out, scale=0.12, seeds=3, soils=["GB"], overrides=FAST, progress=False)
    before = sorted(os.listdir(os.path.join(out, "tests")))
    assert main(["study", "paper", "--out", out, "--status"]) == 0
    st = json.loads(capsys.readouterr().out)
    assert st["plan"]["seeds"] == 3 and st["tests_total"] == 3
    assert (st["done"], st["under_way"], st["not_started"], st["failed"]) == (1, 1, 1, 0)
    done, running, planned = st["tests"]
    with open(os.path.join(out, "tests", "GB_seed0", "results.json")) as f:
        res = json.load(f)
    assert done["state"] == "done" and done["phi_p"] == res["phi_p"] and done["n"] == res["n_consolidated"]
    assert st["wall_s_done"] == pytest.approx(sum(res["wall_s"].values()), abs=0.1)
    assert running["state"] == "under way" and running["stage"] == "shearing"
    assert 0.5 * running["ux_target_mm"] <= running["ux_mm"] < running["ux_target_mm"]
    direct = DirectShear.resume(os.path.join(out, "tests", "GB_seed1")).status()
    assert running["provisional_phi_p"] == direct["provisional"]["phi_p"]
    assert planned == {"soil": "GB", "seed": 2, "state": "not started"}
    assert sorted(os.listdir(os.path.join(out, "tests"))) == before
    assert not os.path.exists(os.path.join(out, "tests", "GB_seed1", "results.json"))
    assert main(["study", "paper", "--out", str(tmp_path / "none"), "--status"]) == 2
    assert "no study here" in capsys.readouterr().err


@pytest.mark.slow
def test_study_runs_only_the_soils_asked_for_and_keeps_the_plan(small_library, tmp_path, capsys):
    # `only` starts or continues the named soils' tests; the plan, summary and report keep every soil
    import warnings

    out = str(tmp_path / "only")
    kw = dict(scale=0.12, seeds=1, soils=["GB", "IIA"], library=small_library, overrides=FAST, progress=False,
              figures=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")                  # the small library is sparse for IIA
        s = study.run_study(out, only=["GB"], **kw)
        assert [(r["soil"], r["status"]) for r in s["rows"]] == [("GB", "done"), ("IIA", "not run")]
        assert s["tests_done"] == 1 and s["tests_not_run"] == 1
        assert not os.path.exists(os.path.join(out, "tests", "IIA_seed0"))
        with open(os.path.join(out, "plan.json")) as f:
            assert json.load(f)["soils"] == ["GB", "IIA"]
        assert "| IIA |" in _read(os.path.join(out, "report.md"))
        # a resumed study takes `only` too and leaves the finished test alone
        stamp = os.path.getmtime(os.path.join(out, "tests", "GB_seed0", "results.json"))
        again = study.run_study(out, only=["GB"], resume=True, **kw)
        assert again["tests_done"] == 1
        assert os.path.getmtime(os.path.join(out, "tests", "GB_seed0", "results.json")) == stamp
        with pytest.raises(ValueError, match="only: LB given"):
            study.run_study(out, only=["LB"], resume=True, **kw)
        with pytest.raises(ValueError, match="only: no soil given"):
            study.run_study(out, only=[], resume=True, **kw)
    from clumpcore.cli import main
    assert main(["study", "paper", "--out", out, "--status", "--only", "GB"]) == 2
    assert "--only" in capsys.readouterr().err


def test_study_on_two_local_workers_equals_a_serial_run(tmp_path, capsys):
    # two spawned processes, one thread each: the same rows as one test after another (a test's
    # result does not depend on its thread count), and the command line takes --workers
    kw = dict(scale=0.1, seeds=2, soils=["GB"], overrides=FAST, progress=False, figures=False)
    serial = study.run_study(str(tmp_path / "serial"), **kw)
    pooled = study.run_study(str(tmp_path / "pooled"), workers=2, **kw)
    keys = ("soil", "seed", "status", "N", "n", "phi_p", "psi_p", "phi_mob", "phi_band_mob", "phi_cs")
    assert pooled["tests_done"] == 2
    assert [{k: r.get(k) for k in keys} for r in pooled["rows"]] == [{k: r.get(k) for k in keys} for r in serial["rows"]]
    assert all(r.get("phi_band_mob") is not None for r in pooled["rows"])
    with open(tmp_path / "pooled" / "tests" / "GB_seed1" / "results.json") as f:
        assert json.load(f)["phi_band_mob"] == pooled["rows"][1]["phi_band_mob"]
    with pytest.raises(ValueError, match="workers"):
        study.run_study(str(tmp_path / "bad"), workers=0, **kw)
    from clumpcore import cli
    rc = cli.main(["study", "paper", "--out", str(tmp_path / "c"), "--soils", "GB", "--seeds", "1",
                   "--workers", "2", "--scheduler", "tcp://127.0.0.1:9"])
    assert rc == 2 and "--workers" in capsys.readouterr().err


@pytest.mark.slow
def test_sigterm_to_a_pooled_study_stops_its_workers_and_it_resumes(tmp_path):
    # the study on two worker processes: SIGTERM to it reaches the workers, each stops its test
    # with a checkpoint, the study exits 3 leaving no worker running, and --resume finishes it
    import signal
    import subprocess
    import sys
    import time
    out = tmp_path / "s"
    args = [sys.executable, "-m", "clumpcore.cli", "study", "paper", "--out", str(out), "--soils", "GB", "--seeds", "2",
            "--scale", "0.12", "--samples", "200", "--checkpoints", "4", "--box-grains", "0", "--workers", "2",
            "--prep-checkpoint-steps", "4000"]
    p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    while time.time() - t0 < 120 and not any((out / "tests").glob("*/checkpoints/*.h5")):
        time.sleep(0.2)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 3, err
    assert "stopped by SIGTERM" in err and "Traceback" not in err
    # no worker is left writing: the folder does not change any more
    stamp = sorted((f.name, f.stat().st_mtime) for f in out.rglob("*") if f.is_file())
    time.sleep(3)
    assert sorted((f.name, f.stat().st_mtime) for f in out.rglob("*") if f.is_file()) == stamp
    done = subprocess.run(args + ["--resume"], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["tests_done"] == 2
