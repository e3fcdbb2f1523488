"""Clump library: build, round trip, queries, corruption, resumable and atomic builds."""
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import h5py
import numpy as np
import pytest

import clumpcore as cc
from clumpcore import _core, synthetic as sy
from clumpcore._io import seal_attrs
from clumpcore.library import FORMAT_VERSION, QUANTUM, ClumpLibrary, items_from


@pytest.fixture(scope="module")
def small_lib(tmp_path_factory):
    path = tmp_path_factory.mktemp("lib") / "lib.h5"
    with ThreadPoolExecutor(2) as ex:
        lib = ClumpLibrary.build(path, synthetic=60, seed=7, chunk=16, executor=ex)
    yield lib
    lib.close()


def test_round_trip_equals_direct_clumps(small_lib):
    import json

    gen = json.loads(small_lib.attrs["parameters"])
    items, _ = items_from([], 60, 7, 2000, gen["diameter_px"])
    by_seed = {it[1]["seed"]: sy.GrainSpec(**it[1]) for it in items}
    keys = small_lib.keys()
    assert len(set(keys)) == len(keys) == len(small_lib)
    for key in keys[::7]:
        rec = small_lib.get(key)
        spec = by_seed[rec.label]
        g = cc.grains_from_mask(spec.mask() > 0).grains[0]
        direct = _core.make_clump(g.outline, cc.clump_params(), cc.params())
        assert rec.n_c == len(direct["circles"])
        # stored as 16-bit fixed point: equal to half a quantum
        assert np.abs(rec.circles - direct["circles"]).max() <= QUANTUM / 2 + 1e-12
        assert rec.clump_area == pytest.approx(direct["clump_area"], rel=1e-12)
        assert rec.R == direct["R"] and rec.S == direct["S"]
        rl, sl, _ = (int(v) for v in key.split("_"))
        assert rl == int(np.rint(100 * rec.R)) and sl == int(np.rint(100 * rec.S))


def test_map_counts_equal_records_and_queries(small_lib):
    counts = small_lib.counts()
    assert counts.sum() == len(small_lib)
    for rl, sl in np.argwhere(counts > 0)[:10]:
        keys = small_lib.at(rl, sl)
        assert len(keys) == counts[rl, sl]
        for k in keys:
            assert small_lib.get(k).key == k
    rl, sl = np.argwhere(counts > 0)[0]
    assert small_lib.nearest(rl, sl) == (rl, sl)
    idx = small_lib.rect(0.2, 0.6, 0.4, 0.9)
    assert all(0.2 <= small_lib.R[i] <= 0.6 and 0.4 <= small_lib.S[i] <= 0.9 for i in idx)
    blocks = list(small_lib.iter_blocks(25))
    assert sum(len(b) for _, b in blocks) == len(small_lib)
    xy, r, corner, off = small_lib.load_geometry()
    assert len(r) == off[-1] == small_lib.n_c.sum()


def test_library_is_sorted_by_location(small_lib):
    loc = small_lib.RL.astype(int) * 101 + small_lib.SL
    assert np.all(np.diff(loc) >= 0)


def test_interrupted_build_resumes_to_the_same_file(tmp_path):
    a, b = tmp_path / "a.h5", tmp_path / "b.h5"
    kw = dict(synthetic=30, seed=3, chunk=8)
    with ThreadPoolExecutor(2) as ex:
        ClumpLibrary.build(a, executor=ex, **kw).close()
        assert ClumpLibrary.build(b, executor=ex, _stop_after=2, **kw) is None   # "killed"
        assert not b.exists() and (tmp_path / "b.h5.parts").is_dir()
        ClumpLibrary.build(b, executor=ex, **kw).close()
    assert not (tmp_path / "b.h5.parts").exists()
    with h5py.File(a) as fa, h5py.File(b) as fb:
        names = []
        fa.visit(names.append)
        for n in names:
            if isinstance(fa[n], h5py.Dataset):
                assert np.array_equal(fa[n][()], fb[n][()]), n
        assert fa.attrs["parameters"] == fb.attrs["parameters"]


def test_parts_from_other_settings_are_refused(tmp_path):
    p = tmp_path / "c.h5"
    with ThreadPoolExecutor(1) as ex:
        ClumpLibrary.build(p, synthetic=10, seed=1, chunk=4, executor=ex, _stop_after=1)
        with pytest.raises(ValueError, match="other settings"):
            ClumpLibrary.build(p, synthetic=10, seed=2, chunk=4, executor=ex)


def test_build_into_a_folder_that_does_not_exist(tmp_path):
    # a new user's first `clumpcore shear` builds the default library under ~/.cache/clumpcore,
    # which a fresh machine does not have: the folders are made, not a FileNotFoundError
    p = tmp_path / "cache" / "clumpcore" / "lib.h5"
    with ThreadPoolExecutor(1) as ex:
        lib = ClumpLibrary.build(p, synthetic=4, seed=3, chunk=4, executor=ex)
    try:
        assert p.is_file() and len(lib.keys()) == 4
    finally:
        lib.close()


def test_a_library_from_an_older_roundness_warns_once(tmp_path, small_lib):
    # its clumps are filed by the R of the clumpcore that built it: from before 0.9.2's wedge
    # refit, angular grains are filed about 0.02 higher than grains measured now
    import shutil
    import warnings

    import h5py

    for gen, warns in (("clumpcore 0.9.1", True), ("clumpcore 0.9.2", False), ("clumpcore 1.0.0rc1", False)):
        p = tmp_path / f"{gen.split()[1]}.h5"
        shutil.copy(small_lib.path, p)
        with h5py.File(p, "r+") as f:
            f.attrs["generator"] = gen
            if gen in ("clumpcore 0.9.1", "clumpcore 0.9.2"):
                del f.attrs["attrs_sha256"]      # as written before 0.11.0: no seal
            else:
                seal_attrs(f)                    # as that version writes it
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            ClumpLibrary.open(p).close()
            ClumpLibrary.open(p).close()          # once per file
        msgs = [str(x.message) for x in w]
        assert len(msgs) == (1 if warns else 0), (gen, msgs)
        if warns:
            assert "0.9.1" in msgs[0] and "rebuild" in msgs[0]


def test_real_grains_with_duplicates_and_rejections(tmp_path, grains_dir):
    with ThreadPoolExecutor(2) as ex:
        lib = ClumpLibrary.build(tmp_path / "r.h5", sources=[grains_dir / "o1.png", grains_dir / "o1.png"],
                                 synthetic=5, seed=0, executor=ex)
    rej = lib.rejected()
    assert any("duplicate" in r[2] for r in rej)
    assert len(lib) == 6
    real = [k for k in lib.keys() if lib.get(k).source.endswith("o1.png")]
    assert len(real) == 1
    lib.close()


def test_corrupt_truncated_and_wrong_files(tmp_path, small_lib):
    src = small_lib.path
    with open(src, "rb") as fh:
        data = fh.read()
    t = tmp_path / "trunc.h5"
    t.write_bytes(data[: len(data) // 3])
    with pytest.raises(ValueError, match="truncated or corrupt|corrupt"):
        ClumpLibrary.open(t)
    g = tmp_path / "garbage.h5"
    g.write_bytes(b"\x00" * 4096)
    with pytest.raises(ValueError, match="not a readable HDF5"):
        ClumpLibrary.open(g)
    w = tmp_path / "wrong.h5"
    with h5py.File(w, "w") as f:
        f.attrs["format"] = "something-else"
    with pytest.raises(ValueError, match="not a clumpcore library"):
        ClumpLibrary.open(w)
    v = tmp_path / "version.h5"
    v.write_bytes(data)
    with h5py.File(v, "a") as f:
        f.attrs["format_version"] = FORMAT_VERSION + 1
    with pytest.raises(ValueError, match="format_version"):
        ClumpLibrary.open(v)
    with pytest.raises(FileNotFoundError):
        ClumpLibrary.open(tmp_path / "none.h5")


def test_two_processes_read_at_once(small_lib):
    code = ("import sys; from clumpcore.library import ClumpLibrary as L; "
            "l = L.open(sys.argv[1]); print(len(l), l.get(l.keys()[0]).n_c)")
    procs = [subprocess.Popen([sys.executable, "-c", code, small_lib.path], stdout=subprocess.PIPE, text=True)
             for _ in range(2)]
    outs = [p.communicate(timeout=60)[0].split() for p in procs]
    assert all(p.returncode == 0 for p in procs)
    assert outs[0] == outs[1] == [str(len(small_lib)), str(small_lib.get(small_lib.keys()[0]).n_c)]


def test_bad_keys_and_locations(small_lib):
    with pytest.raises(ValueError, match="bad library key"):
        small_lib.get("abc")
    with pytest.raises(KeyError):
        small_lib.get("0_0_99")
    with pytest.raises(ValueError, match="outside"):
        small_lib.at(101, 5)


def test_synthetic_generator_covers_the_map():
    """Measured R and S of random recipes span R 0.1-0.9 and S 0.2-1.0."""
    specs = sy.random_specs(120, seed=11, diameter_px=96)
    R, S = [], []
    for s in specs:
        m = cc.measure(cc.grains_from_mask(s.mask() > 0).grains[0])
        R.append(m.R), S.append(m.S)
    R, S = np.array(R), np.array(S)
    assert np.nanmin(R) < 0.15 and np.nanmax(R) > 0.85
    assert S.min() < 0.3 and S.max() > 0.95
    # the recipe's knobs steer the measured values (they are not copied into them)
    assert np.corrcoef([s.rounding for s in specs], np.nan_to_num(R))[0, 1] > 0.6
    assert np.corrcoef([s.elongation for s in specs], S)[0, 1] > 0.6


def test_same_seed_same_recipes():
    a = sy.random_specs(20, seed=5)
    b = sy.random_specs(20, seed=5)
    assert a == b
    assert np.array_equal(a[3].mask(), b[3].mask())


def test_targeted_pass_and_cli(tmp_path, capsys):
    from clumpcore import cli

    p = tmp_path / "t.h5"
    assert cli.main(["library", "build", str(p), "--synthetic", "12", "--targeted", "12", "--seed", "4",
                     "--chunk", "6"]) == 0
    with ClumpLibrary.open(p) as lib:
        assert len(lib) + len(lib.rejected()) == 24
    capsys.readouterr()
    assert cli.main(["library", "info", str(p)]) == 0
    info = capsys.readouterr().out
    assert '"clumps":' in info
    assert cli.main(["library", "plot", str(p), "--out", str(tmp_path / "pl")]) == 0
    for name in ("library_map.png", "library_histograms.png", "library_gallery.png"):
        assert (tmp_path / "pl" / name).stat().st_size > 2000
    assert cli.main(["library", "info", str(tmp_path / "missing.h5")]) == 2
    # --workers: the same file from one local worker process; with --scheduler it is refused
    p1 = tmp_path / "w1.h5"
    assert cli.main(["library", "build", str(p1), "--synthetic", "12", "--targeted", "12", "--seed", "4",
                     "--chunk", "6", "--workers", "1"]) == 0
    with ClumpLibrary.open(p) as a, ClumpLibrary.open(p1) as b:
        assert a.keys() == b.keys()
        assert all(np.array_equal(a.get(k).circles, b.get(k).circles) for k in list(a.keys())[:5])
    capsys.readouterr()
    assert cli.main(["library", "build", str(tmp_path / "w2.h5"), "--synthetic", "2", "--workers", "2",
                     "--scheduler", "tcp://127.0.0.1:9"]) == 2
    assert "--workers" in capsys.readouterr().err


def test_killed_build_resumes_to_the_same_file(tmp_path):
    """A build process killed midway (SIGKILL) and rerun gives the file of an uninterrupted build."""
    import signal
    import time

    code = ("import sys; from clumpcore.library import ClumpLibrary as L; "
            "from concurrent.futures import ThreadPoolExecutor as T; "
            "L.build(sys.argv[1], synthetic=48, seed=13, chunk=4, executor=T(1), progress=False)")
    killed = tmp_path / "k.h5"
    p = subprocess.Popen([sys.executable, "-c", code, str(killed)])
    parts = tmp_path / "k.h5.parts"
    t0 = time.time()
    while time.time() - t0 < 60 and len(list(parts.glob("chunk_*.npz"))) < 3:
        time.sleep(0.05)
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert not killed.exists() and len(list(parts.glob("chunk_*.npz"))) >= 3
    with ThreadPoolExecutor(2) as ex:
        ClumpLibrary.build(killed, synthetic=48, seed=13, chunk=4, executor=ex).close()
        ClumpLibrary.build(tmp_path / "full.h5", synthetic=48, seed=13, chunk=4, executor=ex).close()
    with h5py.File(killed) as fa, h5py.File(tmp_path / "full.h5") as fb:
        names = []
        fa.visit(names.append)
        for n in names:
            if isinstance(fa[n], h5py.Dataset):
                assert np.array_equal(fa[n][()], fb[n][()]), n
