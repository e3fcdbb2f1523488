"""The direct shear test: apparatus, servo, force balance, porosity, checkpoints, bad input.

Scenes are small disc specimens (the GB preset at a reduced box) so that each test runs in
seconds; bench/bench_shear.py runs the real boxes."""
import json
import math
import os

import numpy as np
import pytest

import clumpcore as cc
from clumpcore import dem
from clumpcore.shear import (DirectShear, ShearConfig, escaped, make_shear_specimen, peak, porosity, strength,
                             run_test, shear_velocity)

G = 9.81


def disc_cfg(**kw):
    # box_grains=0: these small boxes test the mechanics, not the soil (a results box is at least
    # 6 largest grains high)
    base = dict(preset="GB", scale=0.12, seed=1, samples=200, checkpoints=4, box_grains=0.0)
    base.update(kw)
    return ShearConfig(**base)


@pytest.fixture(scope="module")
def consolidated(tmp_path_factory):
    """A GB disc specimen rained and consolidated at 100 kPa (frictionless: dense)."""
    out = tmp_path_factory.mktemp("gb")
    cfg = disc_cfg()
    spec, psd = make_shear_specimen(cfg)
    ds = DirectShear(spec, cfg, out=str(out), progress=False, psd=psd)
    ds.prepare()
    ds.consolidate()
    return out


def load(path, stage="consolidated"):
    return DirectShear.from_checkpoint(os.path.join(path, "checkpoints", f"{stage}.h5"), None, False)


def test_shear_velocity_follows_the_inertial_number():
    # I = (v / (10 d50)) d50 sqrt(rho / sigma): d50 cancels
    v = shear_velocity(1e-3, 100e3, 2650, 10)
    assert v == pytest.approx(1e-3 * 10 * math.sqrt(100e3 / 2650))
    d50 = 0.8e-3
    assert v / (10 * d50) * d50 * math.sqrt(2650 / 100e3) == pytest.approx(1e-3)


def test_porosity_exact_on_a_hand_made_arrangement():
    r = 1e-3
    # a disc, a two-circle clump (centres r apart: union = 2 pi r^2 - lens) and a body outside
    lens = 2 * r * r * math.acos(0.5) - 0.5 * r * math.sqrt(4 * r * r - r * r)
    two = np.array([[-r / 2, 0, r], [r / 2, 0, r]])
    a_two = cc._core.union_properties(two)[0]
    assert a_two == pytest.approx(2 * math.pi * r * r - lens, rel=1e-12)
    areas = np.array([math.pi * r * r, a_two, math.pi * r * r])
    pos = np.array([[2e-3, 2e-3, 0], [6e-3, 2e-3, 0.3], [20e-3, 2e-3, 0]])
    n = porosity(areas, pos, 0, 10e-3, 0, 5e-3)
    assert n == pytest.approx(1 - (math.pi * r * r + a_two) / 50e-6, rel=1e-12)
    # the protocol's body areas are the exact union areas the world weighs
    w = dem.World()
    w.add_clump(two, 0.005, 0.005)
    assert w.masses[0] == pytest.approx(2650 * a_two * 1e-3, rel=1e-12)
    with pytest.raises(cc.InputError, match="empty region"):
        porosity(areas, pos, 0, 0, 0, 1)


def test_consolidation_holds_sigma_and_transfers_the_load(consolidated):
    ds = load(consolidated)
    w, box = ds.world, ds.box
    sigma = ds.cfg.sigma_kpa * 1e3
    assert 0.05 < ds.info["n_consolidated"] < 0.3
    assert os.path.getsize(os.path.join(consolidated, "consolidated.png")) > 10_000
    w.record_every = 500
    w.step(20_000)
    h = w.history()
    cap = h["wall_force_mean"][:, box.cap, 1] / (box.length * w.params.thickness)
    assert abs(cap.mean() - sigma) / sigma < 0.01
    # independent check: the bottom carries the cap force plus the specimen's weight
    bottom = -h["wall_force_mean"][:, box.bottom, 1].mean()
    weight = float(w.masses.sum()) * G
    side_y = h["wall_force_mean"][:, box.lower[1:] + box.upper, 1].mean(axis=0).sum()
    assert bottom + side_y == pytest.approx(cap.mean() * box.length * w.params.thickness + weight, rel=0.01)


@pytest.fixture(scope="module")
def sheared(consolidated, tmp_path_factory):
    """Frictional and frictionless shears of the same consolidated specimen."""
    res = {}
    for name, mu, mu_w in (("frictional", 0.5, 0.95), ("frictionless", 0.0, 0.0)):
        ds = load(consolidated)
        ds.cfg.friction_shear, ds.cfg.friction_wall = mu, mu_w
        ds.out = str(tmp_path_factory.mktemp(name))
        ds.shear()
        res[name] = ds
    return res


def test_force_balance_of_the_halves(sheared):
    ds = sheared["frictional"]
    c = ds.curves
    past = c["ux_mm"] > 0.2 * c["ux_mm"][-1]
    # the halves' horizontal forces differ by the specimen's momentum change only
    rel = np.abs(c["T_box_N"][past] - c["T_lower_N"][past]).mean() / np.abs(c["T_box_N"][past]).mean()
    assert rel < 0.05
    assert ds.result.force_balance < 0.05
    sigma = c["sigma_kPa"][past]
    # the servo follows the dilation: samples swing by +-30 % in a 60-disc box, the mean holds
    assert abs(sigma.mean() - 100) < 4
    assert ds.result.inertial_reached == pytest.approx(1e-3, rel=0.05)


def test_no_particle_escapes_through_the_gap(sheared):
    ds = sheared["frictional"]
    box = ds.box
    ux = float(ds.world.wall_moved()[box.bottom, 0] - ds.info["ux0"])
    assert ux == pytest.approx(ds.cfg.shear_fraction * box.length, rel=0.01)
    y_cap = float(ds.world.wall_points()[box.cap, 1])
    assert len(escaped(ds.world.positions, box, ux, y_cap)) == 0
    # the check sees a body under the lower half's gap plate, or outside the upper half
    p = ds.world.positions[:, :2].copy()
    p[0] = (0.5 * ux, box.split - 0.5e-3)
    p[1] = (box.length + 0.5 * ux, box.split + 0.5e-3)
    assert set(escaped(p, box, ux, y_cap)) == {0, 1}


def test_frictionless_discs_are_weaker(sheared):
    a, b = sheared["frictional"].result, sheared["frictionless"].result
    assert b.phi_p + 5 < a.phi_p
    assert a.psi_p > 0
    # outputs written
    out = sheared["frictional"].out
    with open(os.path.join(out, "results.json")) as f:
        res = json.load(f)
    assert res["phi_p"] == pytest.approx(a.phi_p) and res["version"] == cc.__version__
    assert os.path.getsize(os.path.join(out, "shear_curves.png")) > 10_000
    rows = np.loadtxt(os.path.join(out, "curves.csv"), delimiter=",", skiprows=1)
    assert rows.shape[0] == len(sheared["frictional"].curves["ux_mm"])


@pytest.mark.slow
def test_a_killed_shear_resumes_bit_identically(consolidated, tmp_path):
    # uninterrupted
    ref = load(consolidated)
    ref.shear()
    # killed after its second in-stage checkpoint, then resumed from the files
    run = load(consolidated)
    run.out = str(tmp_path)
    orig = DirectShear._checkpoint
    count = {"n": 0}

    def dying(self, name):
        orig(self, name)
        if name == "shear":
            count["n"] += 1
            if count["n"] == 2:
                raise KeyboardInterrupt

    DirectShear._checkpoint = dying
    try:
        with pytest.raises(KeyboardInterrupt):
            run.shear()
    finally:
        DirectShear._checkpoint = orig
    again = DirectShear.resume(str(tmp_path), progress=False)
    assert again.stage == "shearing"
    again.run()
    assert again.world.state_hash() == ref.world.state_hash()
    assert again.result.phi_p == ref.result.phi_p
    assert np.array_equal(again.curves["T_N"], ref.curves["T_N"])


def test_a_killed_preparation_resumes_bit_identically(consolidated, tmp_path):
    # killed inside the rain (a hard kill right after an in-stage checkpoint) and inside the
    # consolidation, resumed from the files each time: the consolidated state is the fixture's
    cfg = disc_cfg(prep_checkpoint_steps=4000)
    spec, psd = make_shear_specimen(cfg)
    ds = DirectShear(spec, cfg, out=str(tmp_path), progress=False, psd=psd)
    orig = DirectShear._checkpoint
    seen = []

    def dying(self, name):
        orig(self, name)
        seen.append(name)
        if name in ("rain", "consolidate") and seen.count(name) == 2:
            raise KeyboardInterrupt

    DirectShear._checkpoint = dying
    try:
        with pytest.raises(KeyboardInterrupt):
            ds.prepare()
        again = DirectShear.resume(str(tmp_path), progress=False)
        assert again.stage == "raining" and again.info["taken_rain"] == 8000
        with pytest.raises(KeyboardInterrupt):
            again.run()
        again = DirectShear.resume(str(tmp_path), progress=False)
        assert again.stage == "consolidating" and again.info["taken_consolidate"] == 8000
    finally:
        DirectShear._checkpoint = orig
    again.consolidate()
    ref = load(consolidated)
    assert again.world.state_hash() == ref.world.state_hash()
    assert again.info["steps_prepare"] == ref.info["steps_prepare"]
    assert again.info["n_consolidated"] == ref.info["n_consolidated"]
    # the finished stages superseded their in-stage checkpoints
    names = sorted(os.listdir(tmp_path / "checkpoints"))
    assert names == ["consolidated.h5", "prepared.h5"]
    assert again.info["wall_s_prepare"] > 0 and again.info["cpu_s_consolidate"] > 0


def test_rain_skin_follows_the_fastest_body_within_its_bounds(consolidated):
    # the rule on a world whose velocities are set by hand: the fastest body needs about 10
    # steps to use up half the skin; the engine's own skin at least, rain_skin x it at most
    ds = load(consolidated)
    w, cfg = ds.world, ds.cfg
    auto = w.skin_used
    ds.info["skin_auto"] = auto
    p = w.params
    p.skin = 0.0
    w.params = p

    def skin_at(v):
        w.velocities[:] = 0.0
        w.velocities[0, 0] = v
        ds._adapt_rain_skin()
        return w.params.skin if w.params.skin > 0 else auto

    dt = w.dt
    assert skin_at(100 * auto / dt) == pytest.approx(cfg.rain_skin * auto)     # capped
    assert skin_at(0.0) == pytest.approx(auto)                                # floored
    assert skin_at(2 * auto / (20 * dt)) == pytest.approx(2 * auto)           # 10 steps to half
    assert skin_at(2.1 * auto / (20 * dt)) == pytest.approx(2 * auto)         # within 25 %: kept
    # a whole rain: every skin within the bounds, the engine's own again after it
    cfg2 = disc_cfg()
    spec, psd = make_shear_specimen(cfg2)
    ds2 = DirectShear(spec, cfg2, progress=False, psd=psd)
    seen = []
    orig = DirectShear._adapt_rain_skin

    def spy(self):
        orig(self)
        seen.append(self.world.params.skin)

    DirectShear._adapt_rain_skin = spy
    try:
        ds2.prepare()
    finally:
        DirectShear._adapt_rain_skin = orig
    a2 = ds2.info["skin_auto"]
    assert seen and all(a2 * (1 - 1e-12) <= s <= cfg2.rain_skin * a2 * (1 + 1e-12) for s in seen)
    ds2.world.step(0)
    assert ds2.world.params.skin == 0.0 and ds2.world.skin_used == pytest.approx(a2, rel=1e-12)


def test_sigterm_stops_at_a_chunk_end_and_resumes_bit_identically(sheared, consolidated, tmp_path):
    import signal

    from clumpcore.shear import TestStopped, stop_on_signals

    run = load(consolidated)
    run.out = str(tmp_path)
    calls = {"n": 0}
    orig = DirectShear._step

    def step(self, k):
        orig(self, k)
        calls["n"] += 1
        if calls["n"] == 3:          # inside the first checkpoint interval, not at its end
            signal.raise_signal(signal.SIGTERM)

    DirectShear._step = step
    try:
        with stop_on_signals(), pytest.raises(TestStopped, match="SIGTERM.*resume"):
            run.shear()
    finally:
        DirectShear._step = orig
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL   # the handler is gone again
    again = DirectShear.resume(str(tmp_path), progress=False)
    assert again.stage == "shearing"
    done, total, every = (again.world.steps_done - again.info["shear_start_step"],
                          again.info["shear_steps_total"], again.info["record_every"])
    per_ckpt = every * math.ceil(total / every / again.cfg.checkpoints)
    assert 0 < done < total and done % per_ckpt != 0      # stopped between two checkpoints
    again.run()
    ref = sheared["frictional"]
    assert again.world.state_hash() == ref.world.state_hash()
    assert again.result.phi_p == ref.result.phi_p and again.result.band_mm == ref.result.band_mm


def test_checkpoints_refuse_damage_and_other_versions(consolidated, tmp_path):
    src = os.path.join(consolidated, "checkpoints", "consolidated.h5")
    with open(src, "rb") as f:
        data = f.read()
    cut = tmp_path / "cut.h5"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="truncated|damaged|readable"):
        dem.load_checkpoint(cut)
    import h5py
    other = tmp_path / "v9.h5"
    other.write_bytes(data)
    with h5py.File(other, "a") as f:
        f.attrs["format_version"] = 9
    with pytest.raises(ValueError, match="format version 9"):
        dem.load_checkpoint(other)
    with pytest.raises(ValueError, match="no checkpoint"):
        DirectShear.resume(str(tmp_path / "nothing"))


def test_bad_inputs_are_named(tmp_path):
    with pytest.raises(ValueError, match="normal stress"):
        ShearConfig(sigma_kpa=0)
    with pytest.raises(ValueError, match="inertial"):
        ShearConfig(inertial=-1)
    with pytest.raises(ValueError, match="state"):
        ShearConfig(state="medium")
    with pytest.raises(ValueError, match="unknown soil preset"):
        run_test(ShearConfig(preset="XX"), library=None)
    cfg = disc_cfg(scale=0.03)   # 3 x 1.4 mm: a half is lower than a 1.1 mm bead
    with pytest.raises(ValueError, match="too small|holds no particle"):
        spec, psd = make_shear_specimen(cfg)
        DirectShear(spec, cfg)


def test_a_library_without_the_shapes_is_refused(tmp_path):
    # a library of near-discs only cannot supply angular, elongated IB grains
    lib = cc.ClumpLibrary.build(tmp_path / "round.h5", synthetic=40, seed=2, executor=None,
                                progress=False, chunk=20)
    lib.close()
    import clumpcore.sampling as smp
    far = smp.ShapeDistribution((0.05, 0.1), ((1e-4, 0), (0, 1e-4)))
    from clumpcore.specimen import make_specimen
    with cc.ClumpLibrary.open(tmp_path / "round.h5") as lb, pytest.raises(ValueError, match="does not cover"):
        make_specimen(lb, cc.RosinRammler(1.2, 2.3), far, vessel_mm=(10, 5))


def test_cli_shear_runs_and_resumes(tmp_path, capsys):
    from clumpcore import cli
    out = str(tmp_path / "t")
    rc = cli.main(["shear", "--preset", "GB", "--scale", "0.1", "--box-grains", "0", "--out", out, "--samples", "50",
                   "--shear-fraction", "0.03"])
    assert rc == 0
    line = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert line["N"] > 10 and line["phi_p"] > 0
    assert os.path.exists(os.path.join(out, "results.json"))
    rc = cli.main(["shear", "--preset", "GB", "--scale", "0.1", "--box-grains", "0", "--out", out])
    assert rc == 2 and "already holds a test" in capsys.readouterr().err
    rc = cli.main(["shear", "--out", out, "--resume"])
    assert rc == 0
    rc = cli.main(["shear", "--preset", "GB", "--sigma-kpa", "-5", "--out", str(tmp_path / "u")])
    assert rc == 2 and "normal stress" in capsys.readouterr().err


@pytest.mark.slow
def test_cli_stop_by_sigterm_and_resume_on_other_threads(tmp_path, capsys):
    from conftest import sigterm_when

    from clumpcore import cli
    args = ["shear", "--preset", "GB", "--scale", "0.1", "--box-grains", "0", "--samples", "50", "--shear-fraction", "0.03",
            "--prep-checkpoint-steps", "4000"]
    assert cli.main(args + ["--out", str(tmp_path / "ref")]) == 0
    ref = json.loads((tmp_path / "ref" / "results.json").read_text())
    calls = {"n": 0}

    def fifth(test):                 # the fifth chunk: inside the rain
        calls["n"] += 1
        return calls["n"] == 5

    with sigterm_when(fifth):
        rc = cli.main(args + ["--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert rc == 3 and "stopped by SIGTERM" in err and "--resume" in err
    assert sorted(os.listdir(tmp_path / "run" / "checkpoints")) == ["rain.h5"]
    assert cli.main(["shear", "--out", str(tmp_path / "run"), "--resume", "--threads", "1"]) == 0
    got = json.loads((tmp_path / "run" / "results.json").read_text())
    assert got["phi_p"] == ref["phi_p"] and got["n_consolidated"] == ref["n_consolidated"]
    assert got["config"]["threads"] == 1 and got["steps"] == ref["steps"]


def test_peak_on_an_analytic_curve():
    ux = np.linspace(0, 10, 1001)
    ratio = 0.5 + 0.3 * np.exp(-((ux - 4) / 1.0) ** 2)
    uy = 0.2 * ux - 0.01 * ux ** 2           # slope 0.12 at ux = 4
    pk = peak(ux, uy, ratio * 100, np.full_like(ux, 100.0), window=0.2)
    assert pk.ux == pytest.approx(4, abs=0.02)
    assert pk.phi_p == pytest.approx(math.degrees(math.atan(0.8)), abs=0.05)
    assert pk.psi_p == pytest.approx(math.degrees(math.atan(0.12)), abs=0.05)
    with pytest.raises(ValueError, match="normal force"):
        peak(ux, uy, ratio, np.zeros_like(ux), window=0.2)


@pytest.mark.filterwarnings("ignore:the library is sparse")
def test_simplified_specimen_options(tmp_path):
    # small_ar / small_d50 / disc_rs reach the specimen through ShearConfig (cut at small_d50 x
    # the preset's D50), and impossible values are named before anything runs
    for kw, what in (({"small_ar": 1.2}, "small_ar"), ({"small_ar": 0.0}, "small_ar"),
                     ({"small_d50": -1.0}, "small_d50"), ({"disc_rs": 0.0}, "disc_rs"),
                     ({"disc_rs": 2.0}, "disc_rs")):
        with pytest.raises(ValueError, match=what):
            ShearConfig(**kw)
    lib = cc.ClumpLibrary.build(tmp_path / "l.h5", synthetic=60, seed=4, chunk=30, executor=None, progress=False)
    try:
        base = ShearConfig(scale=0.1, box_grains=0.0)
        full, psd = make_shear_specimen(base, lib)
        cut, _ = make_shear_specimen(ShearConfig(scale=0.1, small_ar=0.95, small_d50=1.0, box_grains=0.0), lib)
        assert cut.keys == full.keys
        d_cut = 1.0 * psd.D50
        info = cut.info["simplified"]
        assert info["small_d_mm"] == pytest.approx(d_cut) and info["reduced_small"] > 0
        fewer = np.diff(cut.offset) < np.diff(full.offset)
        assert (full.d[fewer] < d_cut).all() and len(cut.circles) < len(full.circles)
        assert "simplified" not in full.info
    finally:
        lib.close()


@pytest.mark.slow
def test_cli_status_reads_a_running_test_without_touching_it(tmp_path, capsys):
    # a shear stopped half-way: --status gives the stage, the steps and the provisional peak,
    # which must be the peak of the uninterrupted run's curve cut at the same sample; the
    # checkpoint is left as it was and the test then resumes to the uninterrupted result
    import hashlib

    from conftest import half_sheared, sigterm_when

    from clumpcore import cli
    args = ["shear", "--preset", "GB", "--scale", "0.1", "--box-grains", "0", "--samples", "60", "--shear-fraction", "0.03"]
    assert cli.main(args + ["--out", str(tmp_path / "ref")]) == 0
    ref = json.loads((tmp_path / "ref" / "results.json").read_text())
    curves = np.genfromtxt(tmp_path / "ref" / "curves.csv", delimiter=",", names=True)
    with sigterm_when(half_sheared):
        rc = cli.main(args + ["--out", str(tmp_path / "run")])
    assert rc == 3
    capsys.readouterr()
    ckpt = tmp_path / "run" / "checkpoints" / "shear.h5"
    digest = hashlib.sha256(ckpt.read_bytes()).hexdigest()
    assert cli.main(["shear", "--out", str(tmp_path / "run"), "--status"]) == 0
    st = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert st["stage"] == "shearing" and st["N"] == ref["N"]
    assert st["n_consolidated"] == ref["n_consolidated"] and st["height_mm"] == ref["height_mm"]
    assert st["steps"] == {"rain": ref["steps"]["prepare"], "consolidate": ref["steps"]["consolidate"]}
    sh = st["shear"]
    assert sh["steps_total"] == ref["steps"]["shear"] and 0.5 * sh["steps_total"] <= sh["steps_done"] < sh["steps_total"]
    assert sh["ux_target_mm"] == pytest.approx(0.03 * 10.0) and sh["steps_per_s"] > 0
    assert sh["wall_s_left"] == pytest.approx((sh["steps_total"] - sh["steps_done"]) / sh["steps_per_s"], rel=0.01, abs=0.2)
    n = st["provisional"]["samples"]
    assert 3 <= n < len(curves)
    # the samples so far are the uninterrupted run's first n (resumes are bit-identical)
    assert sh["ux_mm"] >= curves["ux_mm"][n - 1]
    pk = peak(curves["ux_mm"][:n], curves["uy_mm"][:n], curves["T_N"][:n], curves["P_N"][:n], window=0.01 * 10.0)
    # (curves.csv keeps 9 significant digits: a relative 1e-8 in T/P, more in a small slope)
    assert st["provisional"]["phi_p"] == pytest.approx(pk.phi_p, rel=1e-7)
    assert st["provisional"]["psi_p"] == pytest.approx(pk.psi_p, rel=1e-5, abs=1e-6)
    assert st["provisional"]["ux_peak_mm"] == pytest.approx(pk.ux, rel=1e-7)
    assert os.path.exists(st["picture"])
    assert hashlib.sha256(ckpt.read_bytes()).hexdigest() == digest
    assert sorted(os.listdir(tmp_path / "run" / "checkpoints")) == ["consolidated.h5", "prepared.h5", "shear.h5"]
    # resumed, it ends where the uninterrupted run ended; --status then reads the result
    assert cli.main(["shear", "--out", str(tmp_path / "run"), "--resume"]) == 0
    got = json.loads((tmp_path / "run" / "results.json").read_text())
    assert got["phi_p"] == ref["phi_p"] and got["psi_p"] == ref["psi_p"]
    capsys.readouterr()
    assert cli.main(["shear", "--out", str(tmp_path / "run"), "--status"]) == 0
    st = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert st["stage"] == "sheared" and st["result"]["phi_p"] == ref["phi_p"] and "provisional" not in st
    assert st["shear"]["steps_done"] == st["shear"]["steps_total"] and "wall_s_left" not in st["shear"]
    # nothing to read: a named error
    rc = cli.main(["shear", "--out", str(tmp_path / "none"), "--status"])
    assert rc == 2 and "no checkpoint" in capsys.readouterr().err
    rc = cli.main(["shear", "--out", str(tmp_path / "run"), "--status", "--resume"])
    assert rc == 2 and "only reads" in capsys.readouterr().err


# ---- the strength measured on the split plane --------------------------------------------------
def test_split_attribution_sums_to_the_walls_forces():
    """force_above is each wall's force summed over the bodies above the split: all of it when
    the plane lies under every body, none when over every body, and in between the sum of the
    two parts the split divides."""
    w = dem.World(thickness=1e-3, safety=0.2, density=2650.0)
    rng = np.random.default_rng(3)
    for i in range(20):
        w.add_disc(1e-3 + 0.5e-3 * (i % 5) * 2.1, 0.6e-3 + 1.1e-3 * (i // 5), 0.5e-3, 2650.0)
    for a, b in (((0.0, 0.0), (6e-3, 0.0)), ((0.0, 8e-3), (0.0, 0.0)), ((6e-3, 0.0), (6e-3, 8e-3))):
        w.add_wall(a, b)
    w.velocities[:, :2] = rng.normal(0, 0.05, (20, 2))
    w.params = dict_params(w, gravity=(0.0, -9.81 * 50))
    w.set_split(-1.0)
    w.step(300)
    assert np.array_equal(np.asarray(w.wall_forces_above()), np.asarray(w.wall_forces()))
    w.set_split(1.0)
    w.step(1)
    assert not np.asarray(w.wall_forces_above()).any()
    w.set_split(2.2e-3)
    w.record_every = 10
    w.step(200)
    y = w.positions[:, 1]
    assert (y > 2.2e-3).any() and (y < 2.2e-3).any()
    h = w.history()
    assert h["wall_force_above_mean"].shape == h["wall_force_mean"].shape
    # the last sample is the last step's: the mass of the bodies whose centre is above the split
    assert h["above_mass"][-1] == pytest.approx(float(w.masses[y > 2.2e-3].sum()), rel=1e-12)
    assert dem.World().split != dem.World().split       # NaN: off by default


def test_split_plane_leaves_the_dynamics_alone():
    """The attribution only sums: the same scene stepped with and without a split plane reaches
    the same state, bit for bit."""
    hashes = []
    for split in (None, 2.2e-3):
        sc = dem.rain_scene(60, seed=4)
        if split is not None:
            sc.world.set_split(split)
        sc.world.step(3000)
        hashes.append(sc.world.state_hash())
    assert hashes[0] == hashes[1]


def dict_params(w, **kw):
    p = w.params
    for k, v in kw.items():
        setattr(p, k, v)
    return p


def test_frictionless_side_walls_split_plane_normal_force(tmp_path):
    """With frictionless side walls the side walls carry no vertical load, so the normal force
    across the split is the cap's plus the upper half's weight, and the paper's T/P (T: the
    upper half's horizontal load, each wall contact attributed to the half its body is in)
    equals the friction read on the split plane within 0.5 deg. The box walls' total (lower
    bodies at the upper walls' tips and under the upper gap plate counted in) is what the
    attribution removes."""
    cfg = disc_cfg(friction_side=0.0, samples=120)
    ds = run_test(cfg, out=str(tmp_path / "t"), progress=False)
    c, r = ds.curves, ds.result
    assert r.extra["split_attribution"] == "bodies"
    assert abs(r.phi_p - r.phi_split_peak) < 0.5
    # lower-half bodies do load the upper box's walls in this run: the attribution takes them out
    # (seen: 8 to over 10 % of the largest T_box, by the build: the run is chaotic)
    assert np.abs(c["T_box_N"] - c["T_split_N"]).max() > 0.03 * np.abs(c["T_box_N"]).max()
    win = r.smoothing_window_mm
    reach = cfg.peak_range_fraction * cfg.box[0] * 1e3
    on_p = peak(c["ux_mm"], c["uy_mm"], c["T_split_N"], c["P_N"], win, end=reach).phi_p
    assert on_p == pytest.approx(r.phi_p, abs=1e-9)
    assert r.phi_mob is not None and r.phi_cs is not None and 0 < r.n_cs < 0.5
    # every measure is from the same curves: the mobilised friction lies under the peak
    assert r.phi_mob <= r.phi_split_peak + 1e-9
    # the measurement band: clear of every side wall at any displacement, about the split; with
    # smooth side walls its vertical stress is the split plane's (the weight of the band's upper
    # half and the sample scatter of a 60-disc box apart: seen 8 %)
    x0, x1, y0, y1 = (v * 1e-3 for v in r.extra["band_rect_mm"])
    L = cfg.box[0]
    assert x0 == pytest.approx((cfg.shear_fraction + cfg.band_margin) * L) and x1 == pytest.approx(0.9 * L)
    assert y0 < ds.box.split < y1 and (y0 + y1) / 2 == pytest.approx(ds.box.split)
    assert np.mean(c["N_band_N"]) == pytest.approx(np.mean(c["N_split_N"]), rel=0.15)
    assert r.phi_band_mob <= r.phi_band_peak + 1e-9 and 5 < r.phi_band_mob < 60


def test_peak_rule_ignores_a_late_spike():
    ux = np.linspace(0, 3.0, 301)
    ratio = 0.6 + 0.2 * np.exp(-((ux - 0.5) / 0.2) ** 2)          # the peak at 0.5
    ratio[(ux > 2.55) & (ux < 2.7)] = 1.4                           # a late jam
    T, P, uy = ratio * 10.0, np.full_like(ux, 10.0), 0.1 * ux
    assert peak(ux, uy, T, P, 0.1).ux > 2.5                          # the global maximum is the jam
    pk = peak(ux, uy, T, P, 0.1, end=1.5)
    assert pk.ux == pytest.approx(0.5, abs=0.02)
    assert pk.phi_p == pytest.approx(np.degrees(np.arctan(0.8)), abs=0.3)
    st = strength(ux, uy, T, P, np.full_like(ux, 0.2), 0.1, 1.5, (0.3, 1.5), 0.2)
    assert st.ux_split_peak == pytest.approx(0.5, abs=0.02)
    mob = np.degrees(np.arctan(ratio[(ux >= 0.3) & (ux <= 1.5)].mean()))
    assert st.phi_mob == pytest.approx(mob, abs=1e-9)
    assert st.psi_max == pytest.approx(np.degrees(np.arctan(0.1)), abs=1e-6)


def test_a_box_lower_than_six_largest_grains_is_refused_naming_the_scale():
    """GB's largest bead needs a box at least 6 of it high: the 0.12 box (5.76 mm) is refused,
    naming the smallest scale that fits, which fits (and 0.01 less does not)."""
    from clumpcore.shear import BoxTooSmall, largest_grain_mm
    with pytest.raises(BoxTooSmall, match=r"largest grain .* shear it at scale >=") as e:
        make_shear_specimen(ShearConfig(preset="GB", scale=0.12, seed=1))
    need = e.value.scale_needed
    cfg = ShearConfig(preset="GB", scale=need, seed=1)
    spec, _ = make_shear_specimen(cfg)
    d = largest_grain_mm(cfg)
    assert spec.d.max() == pytest.approx(d, rel=1e-9)           # the rule's grain is the drawn one
    assert 48.0 * need >= 6 * d
    below = ShearConfig(preset="GB", scale=need - 0.01, seed=1, box_grains=0.0)
    assert 48.0 * (need - 0.01) < 6 * largest_grain_mm(below)
    # a wide grading's largest grain grows with the box: WGLB needs far more than scale 0.3
    wglb = ShearConfig(preset="WGLB", scale=0.3)
    assert largest_grain_mm(wglb) == pytest.approx(3.98, abs=0.01)
    # the command line: one line, exit 2, before any work
    from clumpcore import cli
    assert cli.main(["shear", "--preset", "GB", "--scale", "0.12", "--out", "/nonexistent/box"]) == 2


def test_drag_gives_the_analytic_terminal_fall():
    """A disc falling through the viscous background: v(t) = (g/c)(1 - exp(-c t)), so it never
    exceeds the terminal speed g/c (the explicit step's error is O(c dt))."""
    w = dem.World(thickness=1e-3, density=2650.0)
    w.add_disc(0.0, 0.0, 0.5e-3, 2650.0)
    w.set_domain((-1.0, -1.0), (1.0, 1.0))
    p = w.params
    p.gravity, p.drag = (0.0, -981.0), 981.0 / 0.5
    w.params = p
    n = 20000
    w.step(n)
    t = float(w.time)
    v = -float(w.velocities[0, 1])
    assert v == pytest.approx(0.5 * (1 - math.exp(-p.drag * t)), rel=1e-3)
    assert v <= 0.5


def test_gentle_deposition_rains_to_rest_and_switches_the_drag_off():
    cfg = disc_cfg(deposit_speed=0.5, samples=50)
    spec, psd = make_shear_specimen(cfg)
    ds = DirectShear(spec, cfg, out=None, progress=False, psd=psd)
    ds.prepare()
    assert "terminal speed 0.5 m/s" in ds.info["rain_end"] and ds.world.params.drag == 0.0
    assert 0 < ds.info["rain_peak_speed"] <= 0.5 * 1.5


def test_a_sparse_pile_at_rest_ends_its_rain():
    """A handful of discs (GB at scale 0.05) never reach the energy rule's peak; at rest after
    twice the column's fall time, the rain ends (it ran 20 million steps to "no equilibrium"
    before 0.11.0)."""
    cfg = disc_cfg(scale=0.05, samples=20)
    spec, psd = make_shear_specimen(cfg)
    assert spec.N < 40
    ds = DirectShear(spec, cfg, out=None, progress=False, psd=psd)
    ds.prepare()
    assert "twice the column's fall time" in ds.info["rain_end"] and ds.info["steps_prepare"] < 500_000
