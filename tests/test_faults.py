"""Fault injection: corrupt files, full disks, bad thread counts, interrupted and concurrent
work. Every case must end in a named error (or a clean skip with its reason), never a crash,
a hang or a silently wrong answer; and nothing already written may be lost."""
import errno
import json
import os
import re
import shutil
import subprocess
import sys

import h5py
import numpy as np
import pytest

import clumpcore as cc
from clumpcore.library import ClumpLibrary


@pytest.fixture(scope="module")
def lib_path(tmp_path_factory):
    from concurrent.futures import ThreadPoolExecutor

    p = str(tmp_path_factory.mktemp("faults") / "lib.h5")
    with ThreadPoolExecutor(2) as ex:
        ClumpLibrary.build(p, synthetic=60, seed=3, executor=ex, progress=False).close()
    return p


def _copy(src, tmp_path, name):
    dst = str(tmp_path / name)
    shutil.copyfile(src, dst)
    return dst


def _tmpfs(mnt, options: str, what: str):
    """Mount a tmpfs with ``options`` at ``mnt`` (root only; the test is skipped otherwise)."""
    mnt.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(mnt)],
                                           capture_output=True).returncode != 0:
        pytest.skip(f"needs root and tmpfs to make {what}")
    return mnt


def _read(path):
    with open(path, "rb") as f:
        return f.read()


def _write(path, data):
    with open(path, "wb") as f:
        f.write(data)


def _rewrite(path, name, data, **kw):
    """Rewrite a dataset with a valid HDF5 checksum, as an older clumpcore's file (no seal) would
    carry it: only the structural and value checks can tell (a sealed file is refused by its
    seal first: tests/test_faults_flip.py)."""
    with h5py.File(path, "r+") as f:
        attrs = dict(f[name].attrs)
        del f[name]
        f.create_dataset(name, data=data, **kw)
        for k, v in attrs.items():
            f[name].attrs[k] = v
        if "attrs_sha256" in f.attrs:
            del f.attrs["attrs_sha256"]
            f.attrs["generator"] = "clumpcore 0.10.0"


# ---- library files ----------------------------------------------------------------------------
def test_library_datasets_carry_checksums(lib_path):
    with h5py.File(lib_path, "r") as f:
        for name in ("RL", "SL", "id", "R", "S", "circle_offset", "xy", "r", "map/count", "map/start"):
            assert f[name].fletcher32, name


def test_a_flipped_byte_in_a_checksummed_chunk_is_caught(lib_path, tmp_path):
    with h5py.File(lib_path, "r") as f:
        at = f["map/start"].id.get_chunk_info(0).byte_offset
    p = _copy(lib_path, tmp_path, "flip.h5")
    raw = bytearray(_read(p))
    raw[at + 4 * 101 + 3] ^= 0x01
    _write(p, bytes(raw))
    with pytest.raises(ValueError, match="corrupt library"):
        ClumpLibrary.open(p)


@pytest.mark.parametrize("case, edit, message", [
    ("start_bit", lambda s, c: s.__setitem__((100, 99), s[100, 99] ^ 1), "not the running sum"),
    ("start_negated", lambda s, c: np.negative(s, out=s), "not the running sum"),
    ("count_rolled", lambda s, c: c.__setitem__(slice(None), np.roll(c, 1, axis=0)), "running sum|filed at"),
])
def test_unchecksummed_map_corruption_is_caught_on_open(lib_path, tmp_path, case, edit, message):
    p = _copy(lib_path, tmp_path, f"{case}.h5")
    with h5py.File(p, "r") as f:
        start, count = f["map/start"][()], f["map/count"][()]
    edit(start, count)
    _rewrite(p, "map/start", start)          # rewritten without a checksum: only validation can tell
    _rewrite(p, "map/count", count)
    with pytest.raises(ValueError, match=message):
        ClumpLibrary.open(p)


@pytest.mark.parametrize("case, name, edit, message", [
    ("rl_300", "RL", lambda a: a.__setitem__(0, 300), "is filed at"),
    ("bad_id", "id", lambda a: a.__setitem__(0, a[0] + 1), "ids must count"),
    ("offsets_shuffled", "circle_offset", lambda a: a.__setitem__(slice(1, 3), a[1:3][::-1]), "does not rise|n_c"),
    ("n_c", "n_c", lambda a: a.__setitem__(0, a[0] + 1), "n_c does not match"),
    ("short", "S", None, "rows for the map"),
])
def test_unchecksummed_record_corruption_is_caught_on_open(lib_path, tmp_path, case, name, edit, message):
    p = _copy(lib_path, tmp_path, f"{case}.h5")
    with h5py.File(p, "r") as f:
        a = f[name][()]
    if edit is None:
        a = a[:-1]
    else:
        edit(a)
    _rewrite(p, name, a)
    with pytest.raises(ValueError, match=message):
        ClumpLibrary.open(p)


def test_float_or_negative_circles_are_refused(lib_path, tmp_path):
    p = _copy(lib_path, tmp_path, "float.h5")
    with h5py.File(p, "r") as f:
        xy = f["xy"][()] * 2.0 ** -14
    _rewrite(p, "xy", xy)                     # floats: would shrink every clump by 2^-14
    with pytest.raises(ValueError, match="int16 fixed point"):
        ClumpLibrary.open(p)
    p = _copy(lib_path, tmp_path, "negative.h5")
    with h5py.File(p, "r") as f:
        r = f["r"][()]
    r[0] = -r[0]
    _rewrite(p, "r", r)
    with ClumpLibrary.open(p) as lb:          # structure intact; the bad radius is found on read
        first = lb.keys()[0]
        with pytest.raises(ValueError, match="radius <= 0"):
            lb.get(first)
        with pytest.raises(ValueError, match="radius <= 0"):
            lb.load_geometry()


def test_get_never_returns_another_clump(lib_path, tmp_path):
    # records swapped behind an intact map: the quick open (verify=False) still refuses to hand
    # out the clump filed under another key
    p = _copy(lib_path, tmp_path, "swap.h5")
    with h5py.File(p, "r") as f:
        rl, sl = f["RL"][()], f["SL"][()]
    j = int(np.argmax((rl != rl[0]) | (sl != sl[0])))
    for name in ("RL", "SL"):
        with h5py.File(p, "r") as f:
            a = f[name][()]
        a[[0, j]] = a[[j, 0]]
        _rewrite(p, name, a)
    with pytest.raises(ValueError, match="is filed at"):
        ClumpLibrary.open(p)
    with ClumpLibrary.open(p, verify=False) as lb:
        key = lb.keys()[0]
        with pytest.raises(ValueError, match="says it is"):
            lb.get(key)


# ---- full disks -------------------------------------------------------------------------------
def test_a_full_disk_is_an_oserror_and_the_old_file_survives(lib_path, tmp_path, monkeypatch):
    import builtins

    from clumpcore import _io

    out = _copy(lib_path, tmp_path, "keep.h5")
    before = _read(out)
    real_open = builtins.open

    class Full:
        def __init__(self, f):
            self.f = f

        def write(self, data):
            raise OSError(errno.ENOSPC, "No space left on device")

        def __getattr__(self, k):
            return getattr(self.f, k)

        def __enter__(self):
            return self

        def __exit__(self, *a):
            self.f.close()

    def fake_open(path, mode="r", *a, **kw):
        f = real_open(path, mode, *a, **kw)
        return Full(f) if "w" in mode and os.path.basename(str(path)).startswith(".tmp-") else f

    monkeypatch.setattr(_io, "open", fake_open, raising=False)
    spec = cc.make_specimen(None, cc.RosinRammler(1.0, 3.0), None, vessel_mm=(10, 5))
    with pytest.raises(OSError, match=r"cannot write .*keep.h5 \(No space left on device"):
        spec.save(out)
    monkeypatch.undo()
    assert _read(out) == before
    assert not [n for n in os.listdir(tmp_path) if n.startswith(".tmp-")]


@pytest.mark.slow
def test_a_real_full_filesystem(tmp_path):
    """The library build on a 900 KB tmpfs: parts fit, the library does not (root only)."""
    mnt = _tmpfs(tmp_path / "small", "size=860k", "a small filesystem")
    try:
        code = ("import clumpcore as cc\nfrom concurrent.futures import ThreadPoolExecutor\n"
                "with ThreadPoolExecutor(1) as ex:\n"
                f"    cc.ClumpLibrary.build({str(mnt / 'l.h5')!r}, synthetic=600, seed=1, executor=ex, progress=False)\n")
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           env=dict(os.environ, OMP_NUM_THREADS="1"))
        assert r.returncode == 1, r.stderr[-2000:]            # an exception, not SIGSEGV (-11)
        assert "No space left on device" in r.stderr
        assert not [n for n in os.listdir(mnt) if n.startswith(".tmp-")]
        assert os.path.isdir(mnt / "l.h5.parts")              # finished chunks kept: resumable
    finally:
        subprocess.run(["umount", str(mnt)])


def test_new_files_honour_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        spec = cc.make_specimen(None, cc.RosinRammler(1.0, 3.0), None, vessel_mm=(10, 5))
        spec.save(tmp_path / "s.h5")
        assert os.stat(tmp_path / "s.h5").st_mode & 0o777 == 0o644
        os.umask(0o077)
        spec.save(tmp_path / "t.h5")
        assert os.stat(tmp_path / "t.h5").st_mode & 0o777 == 0o600
    finally:
        os.umask(old)


# ---- interrupted and concurrent builds --------------------------------------------------------
def _grain_image(path, shapes):
    from conftest import write_grain_image

    write_grain_image(path, shapes, gap=10)


def test_resuming_after_the_sources_changed_is_refused(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    from clumpcore import synthetic

    src = tmp_path / "grains"
    src.mkdir()
    _grain_image(src / "a.png", [(synthetic.ellipse(1, b), 70) for b in (0.5, 0.6, 0.7, 0.8)])
    _grain_image(src / "b.png", [(synthetic.rounded_polygon(n, rc=0.3), 70) for n in (3, 4, 5, 6)])
    out = str(tmp_path / "lib.h5")
    with ThreadPoolExecutor(1) as ex:
        # (70-px grains: min_d_px=0 files them although their R is below the reliable size)
        assert ClumpLibrary.build(out, sources=[str(src)], executor=ex, chunk=2, _stop_after=1,
                                  progress=False, min_d_px=0) is None        # interrupted
        # the folder changes under the interrupted build: b.png now holds other grains
        _grain_image(src / "b.png", [(synthetic.rounded_polygon(n, rc=0.1), 70) for n in (3, 4, 5, 7)])
        with pytest.raises(ValueError, match="grains changed since the interrupted build.*remove that folder"):
            ClumpLibrary.build(out, sources=[str(src)], executor=ex, chunk=2, progress=False, min_d_px=0)
        assert not os.path.exists(out + ".lock")                             # the refusal let go of it
        shutil.rmtree(out + ".parts")
        lb = ClumpLibrary.build(out, sources=[str(src)], executor=ex, chunk=2, progress=False, min_d_px=0)
        assert len(lb) == 8
        lb.close()


def test_a_second_build_of_the_same_path_is_refused(tmp_path, capsys):
    from concurrent.futures import ThreadPoolExecutor

    from clumpcore.cli import main
    from clumpcore.library import BuildLock

    out = str(tmp_path / "lib.h5")
    held = BuildLock(out)                       # a build in progress (this process)
    try:
        with ThreadPoolExecutor(1) as ex:
            with pytest.raises(RuntimeError, match=f"another build of {out} is running \\(pid {os.getpid()}"):
                ClumpLibrary.build(out, synthetic=4, executor=ex, progress=False)
        assert main(["library", "build", out, "--synthetic", "4"]) == 2
        assert "another build" in capsys.readouterr().err
    finally:
        held.release()
    # a lock file left by a killed build (no process holds it) does not block
    with open(out + ".lock", "w") as f:
        f.write("999999")
    with ThreadPoolExecutor(1) as ex:
        ClumpLibrary.build(out, synthetic=4, executor=ex, progress=False).close()
    assert not os.path.exists(out + ".lock")


def _running(pid) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def test_pool_workers_die_with_their_parent(tmp_path):
    """The build's process pool: SIGKILL the parent, its workers must exit (not idle forever)."""
    import signal
    import time

    code = ("import os, time\nfrom clumpcore.library import process_pool\n"
            "ex = process_pool(2)\n"
            "pids = {ex.submit(os.getpid).result() for _ in range(20)}\n"
            "ex.submit(time.sleep, 60)\n"
            "print(' '.join(map(str, sorted(pids))), flush=True)\n"
            "time.sleep(120)\n")
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    workers = [int(v) for v in p.stdout.readline().split()]
    p.stdout.close()
    assert workers
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    deadline = time.time() + 10
    alive = workers
    while alive and time.time() < deadline:
        time.sleep(0.1)
        alive = [w for w in workers if _running(w)]
    assert not alive, f"orphaned workers still alive: {alive}"


# ---- the command line: one line and a non-zero exit, never a traceback -------------------------
def _cli(*args, env=None, timeout=300):
    r = subprocess.run([sys.executable, "-m", "clumpcore.cli", *map(str, args)], capture_output=True, text=True,
                       env=dict(os.environ, OMP_NUM_THREADS="1", **(env or {})), timeout=timeout)
    return r.returncode, r.stdout, r.stderr


def _one_line_error(code, err, what):
    assert code == 2, err
    assert "Traceback" not in err, err
    lines = [ln for ln in err.strip().splitlines() if ln.startswith("clumpcore")]
    assert len(lines) == 1 and what in lines[0], err


@pytest.fixture(scope="module")
def grain_folder(tmp_path_factory):
    from clumpcore import synthetic

    d = tmp_path_factory.mktemp("cli_grains")
    _grain_image(d / "good.png", [(synthetic.ellipse(1, 0.6), 80), (synthetic.rounded_polygon(5, rc=0.3), 80)])
    import cv2

    cv2.imwrite(str(d / "blank.png"), np.zeros((40, 40), np.uint8))
    (d / "text.png").write_text("not an image")
    (d / "bad.geojson").write_text('{"type": "FeatureCollection", "features": [{"geometry": [1, 2]}, '
                                   '{"geometry": {"type": "Polygon", "coordinates": []}}, '
                                   '{"geometry": {"type": "Polygon", "coordinates": [[[0, 0], [1]]]}}]}')
    return d


@pytest.mark.slow
def test_cli_skips_unreadable_files_in_a_folder_and_strict_stops(grain_folder):
    code, out, err = _cli("measure", grain_folder)
    assert code == 0, err
    assert json.loads(out.strip().splitlines()[-1])["grains"] == 2
    for name in ("blank.png", "text.png"):
        assert f"skipped {name}: file skipped" in err
    assert "geometry is list, not Polygon" in err and "no coordinate rings" in err
    assert "not all numbers of equal dimension" in err
    code, out, err = _cli("measure", grain_folder, "--strict")
    _one_line_error(code, err, "blank.png")


@pytest.mark.slow
def test_cli_checks_outputs_before_the_work(grain_folder, tmp_path):
    code, _, err = _cli("measure", grain_folder / "good.png", "--csv", tmp_path)
    _one_line_error(code, err, "is a folder, not a file")
    code, _, err = _cli("library", "build", tmp_path, "--synthetic", "5000")
    _one_line_error(code, err, "is a folder, not a file")
    f = tmp_path / "file"
    f.write_text("x")
    code, _, err = _cli("demo", "--quick", "--out", f)
    _one_line_error(code, err, "exists and is not a folder")
    code, _, err = _cli("measure", grain_folder / "good.png", "--csv", f / "t.csv")
    _one_line_error(code, err, "cannot be created")


@pytest.mark.slow
def test_cli_on_a_read_only_filesystem(grain_folder, tmp_path):
    mnt = _tmpfs(tmp_path / "ro", "ro,size=64k", "a read-only filesystem")
    try:
        for args in (("measure", grain_folder / "good.png", "--csv", mnt / "t.csv"),
                     ("measure", grain_folder / "good.png", "--plot", mnt / "p"),
                     ("library", "build", mnt / "l.h5", "--synthetic", "4"),
                     ("demo", "--quick", "--out", mnt / "demo")):
            code, _, err = _cli(*args)
            _one_line_error(code, err, "cannot write in")
    finally:
        subprocess.run(["umount", str(mnt)])


@pytest.mark.slow
def test_cli_names_bad_parameters(tmp_path):
    code, _, err = _cli("specimen", "--preset", "IB", "--out", tmp_path / "s.h5")
    _one_line_error(code, err, "needs a library")
    code, _, err = _cli("specimen", "--D", "1", "--lam", "0.001", "--out", tmp_path / "s.h5")
    _one_line_error(code, err, "floating-point range")
    code, _, err = _cli("specimen", "--D", "1", "--lam", "3", "--width-mm", "0.1", "--height-mm", "0.1",
                        "--out", tmp_path / "s.h5")
    _one_line_error(code, err, "holds no particle")
    code, _, err = _cli("library", "build", tmp_path / "l.h5", "--synthetic", "-3")
    _one_line_error(code, err, "--synthetic (random synthetic grains) must be in [0, 1e+07], got -3")
    assert not os.path.exists(tmp_path / "l.h5")


def test_cli_measure_never_prints_invalid_json(tmp_path):
    import cv2

    # a grain too small to measure anything but the size: R undefined everywhere -> null, not NaN
    img = np.zeros((40, 40), np.uint8)
    cv2.circle(img, (20, 20), 6, 255, -1)
    cv2.imwrite(str(tmp_path / "tiny.png"), img)
    code, out, err = _cli("measure", tmp_path / "tiny.png", "--min-area", "10")
    if code == 0:
        def no_nan(name):
            raise AssertionError(f"invalid JSON constant {name}")

        summary = json.loads(out.strip().splitlines()[-1], parse_constant=no_nan)   # strict JSON
        assert summary["grains"] >= 1
    else:
        _one_line_error(code, err, "could be measured")


@pytest.mark.slow
def test_ctrl_c_exits_130_quietly(tmp_path):
    import signal
    import time

    out = tmp_path / "l.h5"
    p = subprocess.Popen([sys.executable, "-m", "clumpcore.cli", "library", "build", str(out), "--synthetic", "20000"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=dict(os.environ, OMP_NUM_THREADS="1"),
                         # a shell's background job starts with SIGINT ignored, which the child
                         # would inherit; give it the terminal's default, as a user's shell does
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 60
    while not list((tmp_path).glob("l.h5.parts/chunk_*")) and time.time() < deadline:
        time.sleep(0.2)
    p.send_signal(signal.SIGINT)
    try:
        _, err = p.communicate(timeout=60)
    finally:
        p.kill()
    assert p.returncode == 130, err[-3000:]
    assert "Traceback" not in err and len(err) < 600, err[-3000:]
    assert "interrupted" in err
    assert list(tmp_path.glob("l.h5.parts/chunk_*"))        # finished chunks kept for the rerun


def test_huge_dense_outlines_measure_in_linear_time():
    # 200,000 vertices: the minimum-area rectangle is a linear sweep now (it was quadratic: 20 s
    # at 100,000); no timing is asserted, but the quadratic search would take minutes here
    t = np.linspace(0, 2 * np.pi, 200_000, endpoint=False)
    m = cc.measure(np.column_stack([300 * np.cos(t), 150 * np.sin(t)]))
    assert m.S_box == pytest.approx(0.5, abs=1e-6)
    assert m.d == pytest.approx(2 * np.sqrt(300 * 150), rel=1e-6)


# ---- silent garbage and misleading messages ------------------------------------------------------
def test_bad_values_are_named_not_accepted():
    from clumpcore import dem

    w = dem.World()
    w.add_disc(0, 0, 1e-3)
    wall = w.add_wall((-0.01, -0.002), (0.01, -0.002))
    with pytest.raises(cc.InputError, match="listed twice"):
        w.add_servo([wall, wall], (0.0, -1.0), target=1e3, length=0.02)
    spec = cc.make_specimen(None, cc.RosinRammler(1.0, 3.0), None, vessel_mm=(10, 5))
    for bad in (float("nan"), -1.0, 0.0):
        with pytest.raises(cc.InputError, match="strip width"):
            dem.World().add_specimen(spec, bad)
    mask = np.zeros((60, 60))
    mask[20:40, 20:40] = 0.4                                  # a probability map, not a mask
    with pytest.raises(ValueError, match="not binary .*0.4"):
        cc.grains_from_mask(mask)
    for bad in (float("nan"), -5):
        with pytest.raises(ValueError, match="min_area must be a number >= 0"):
            cc.grains_from_mask(mask > 0.2, min_area=bad)
    # integer masks: nonzero is grain (0/255 images)
    assert len(cc.grains_from_mask((mask > 0.2).astype(np.uint8) * 255).grains) == 1


def test_messages_name_the_real_problem(tmp_path):
    from clumpcore import dem
    from clumpcore.sampling import ShapeDistribution

    bowtie = np.array([[0, 0], [100, 100], [100, 0], [0, 100]], float)
    with pytest.raises(cc.InputError, match="self-intersecting"):
        cc.measure(bowtie)
    # two side-by-side rings in one Polygon are not a hole
    sq = lambda x0: [[x0, 0], [x0 + 60, 0], [x0 + 60, 60], [x0, 60], [x0, 0]]  # noqa: E731
    gj = tmp_path / "two.geojson"
    gj.write_text(json.dumps({"type": "Polygon", "coordinates": [sq(0), sq(100)]}))
    gs = cc.read_grains(str(gj))
    assert "not nested" in gs.skipped[0][2]
    gj.write_text(json.dumps({"type": "Polygon", "coordinates": [sq(0), [[20, 20], [30, 20], [30, 30], [20, 20]]]}))
    assert "has a hole" in cc.read_grains(str(gj)).skipped[0][2]
    # 3-D positions are GeoJSON too
    gj.write_text(json.dumps({"type": "Polygon", "coordinates": [[p + [5.0] for p in sq(0)]]}))
    assert len(cc.read_grains(str(gj)).grains) == 1
    # a body placed across a wall is a placement error, not "time step too large"
    w = dem.World(gravity=(0, 0))
    w.add_disc(0, 0, 1e-3)
    w.add_wall((-0.01, 0), (0.01, 0))
    with pytest.raises(dem.SimulationError, match="placed across wall 0"):
        w.step(1)
    w = dem.World(gravity=(0, 0))
    w.add_disc(0, 0, 1e-3)
    w.add_disc(0.1e-3, 0, 1e-3)
    with pytest.raises(dem.SimulationError, match="placed overlapping"):
        w.step(1)
    with pytest.raises(ValueError, match=r"mean \(R, S\) must lie in \[0, 1\]"):
        ShapeDistribution((3.0, 0.5), ((0.01, 0), (0, 0.01)))
    # a very narrow spread does not underflow to NaN
    w8 = ShapeDistribution((0.5, 0.5), ((1e-8, 0), (0, 1e-8))).grid_weights()
    assert np.isfinite(w8).all() and w8[50, 50] == pytest.approx(1)
    # outlines in mm are too small to clump, and say so
    t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    with pytest.raises(ValueError, match="px across .* scale vector outlines"):
        cc.make_clump(np.column_stack([0.3 * np.cos(t), 0.2 * np.sin(t)]))
    # a 2000:1 sliver is no grain outline (perimeter 79 x d), and the message says why
    with pytest.raises(ValueError, match="more than 40.*a sliver"):
        cc.make_clump(np.array([[0, 0], [20000, 0], [20000, 10], [0, 10]], float))


def test_format_version_that_is_not_a_number(lib_path, tmp_path):
    p = _copy(lib_path, tmp_path, "fv.h5")
    with h5py.File(p, "r+") as f:
        f.attrs["format_version"] = "one"
    with pytest.raises(ValueError, match="'one' is not a version number"):
        ClumpLibrary.open(p)


def test_huge_vector_outlines_clump(tmp_path):
    # an ellipse a million pixels across: the clump's shape check rasterises at 2048 px, not 1e6
    t = np.linspace(0, 2 * np.pi, 4000, endpoint=False)
    c = cc.make_clump(np.column_stack([1e6 * np.cos(t), 6e5 * np.sin(t)]))
    assert c.scale == pytest.approx(2 * np.sqrt(1e6 * 6e5), rel=1e-3)
    assert abs(c.S - c.S_grain) < 0.05 and c.ar > 0.98


def _spiral(path):
    import cv2

    img = np.zeros((700, 700), np.uint8)
    t = np.linspace(0, 6 * np.pi, 3000)
    r = 30 + 14 * t
    pts = np.column_stack([350 + r * np.cos(t), 350 + r * np.sin(t)]).astype(np.int32)
    cv2.polylines(img, [pts], False, 255, 12)
    cv2.imwrite(str(path), img)
    return img


def test_clumps_stopped_by_the_circle_cap_are_flagged_and_kept_out_of_libraries(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    img = _spiral(tmp_path / "spiral.png")
    c = cc.make_clump(cc.grains_from_mask(img > 0).grains[0])
    assert c.n_c == 400 and c.ar < 0.95
    assert any("400-circle cap" in f for f in c.extra["flags"])
    # an ordinary grain carries no flag
    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    assert cc.make_clump(np.column_stack([120 * np.cos(t), 70 * np.sin(t)])).extra["flags"] == []
    out = str(tmp_path / "lib.h5")
    with ThreadPoolExecutor(1) as ex:
        lb = ClumpLibrary.build(out, sources=[str(tmp_path / "spiral.png")], synthetic=4, executor=ex,
                                progress=False)
    rej = lb.rejected()
    lb.close()
    assert any("circle cap" in r[2] and "spiral.png" in r[0] for r in rej), rej


@pytest.mark.slow
def test_touching_grains_are_flagged_and_can_be_split(tmp_path):
    import cv2

    img = np.zeros((200, 300), np.uint8)
    cv2.circle(img, (100, 100), 50, 1, -1)
    cv2.circle(img, (195, 100), 50, 1, -1)          # touching: one component, a narrow neck
    gs = cc.grains_from_mask(img)
    assert len(gs.grains) == 1 and gs.grains[0].lobes == 2 and gs.merged == gs.grains
    split = cc.grains_from_mask(img, split_merged=True)
    assert len(split.grains) == 2
    for g in split.grains:
        m = cc.measure(g)
        # each half is its disc less the neck cut: d within 1 % of 100 px, round again
        assert m.d == pytest.approx(100, rel=0.01) and m.R > 0.9 and m.S > 0.95
    # single grains of any elongation are not flagged (a 3:1 ellipse, a rounded square)
    e = np.zeros((200, 300), np.uint8)
    cv2.ellipse(e, (150, 100), (120, 40), 0, 0, 360, 1, -1)
    cv2.rectangle(e, (20, 150), (70, 190), 1, -1)
    assert [g.lobes for g in cc.grains_from_mask(e).grains] == [1, 1]
    cv2.imwrite(str(tmp_path / "pair.png"), 255 * img)
    code, out, err = _cli("measure", tmp_path / "pair.png")
    assert code == 0 and "looks like 2 touching grains" in err
    code, out, err = _cli("measure", tmp_path / "pair.png", "--split-merged")
    assert code == 0 and json.loads(out.strip().splitlines()[-1])["grains"] == 2


def test_library_shape_check_and_corrupt_chunks(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    out = str(tmp_path / "lib.h5")
    with ThreadPoolExecutor(1) as ex:
        # with the shape check every filed clump keeps its grain's R and S within the guard's
        # tolerances, or is left out with a reason naming both
        lb = ClumpLibrary.build(out, synthetic=24, seed=4, executor=ex, shape_check="reject", progress=False)
        assert json.loads(lb.attrs["parameters"])["clump"]["shape_check"] == "reject"
        # every grain is either filed or left out with its reason
        assert len(lb) + len(lb.rejected()) == 24
        assert all(r[2] for r in lb.rejected())
        # what is filed keeps its shape, and says so
        assert lb.shape_measured() == len(lb) and len(lb.shape_misses()) == 0
        guard_out = {int(r[1]) for r in lb.rejected() if r[2].startswith("shape guard missed")}
        lb.close()
        # the default records instead: the clump maker's own clumps (the same circles as with
        # the check off), each with its own R and S; what the guard leaves out after its
        # retries missed at the first try, so it is among the recorded misses
        rec = ClumpLibrary.build(str(tmp_path / "rec.h5"), synthetic=24, seed=4, executor=ex, progress=False)
        off = ClumpLibrary.build(str(tmp_path / "off.h5"), synthetic=24, seed=4, executor=ex, shape_check="off",
                                 progress=False)
        assert json.loads(rec.attrs["parameters"])["clump"]["shape_check"] == "record"
        assert "shape_check" not in json.loads(off.attrs["parameters"])["clump"]
        assert len(rec) == len(off) and rec.shape_measured() == len(rec) and off.shape_measured() == 0
        assert np.array_equal(rec.load_geometry()[1], off.load_geometry()[1]) and np.array_equal(rec.R, off.R)
        misses = {int(rec.column("label")[k]) for k in rec.shape_misses()}
        assert guard_out and guard_out <= misses
        # the recorded R of a clump at AR 0.995 is near its grain's for most grains
        dr = np.abs(rec.column("R_clump") - rec.R)
        assert np.median(dr) < 0.05 and np.isfinite(rec.get(rec.keys()[0]).R_clump)
        assert np.isnan(off.get(off.keys()[0]).R_clump)
        # a looser tolerance finds fewer
        assert len(rec.shape_misses(r_tol=0.5, s_tol=0.5)) <= len(rec.shape_misses())
        rec.close(), off.close()
        with pytest.raises(ValueError, match="shape_check must be one of"):
            ClumpLibrary.build(str(tmp_path / "x.h5"), synthetic=2, shape_check="maybe", executor=ex)
        # a damaged chunk of an interrupted build is named, not an anonymous OSError
        out2 = str(tmp_path / "l2.h5")
        assert ClumpLibrary.build(out2, synthetic=8, seed=1, executor=ex, chunk=4, _stop_after=1,
                                  progress=False) is None
        part = sorted((tmp_path / "l2.h5.parts").glob("chunk_*"))[0]
        part.write_bytes(b"not a zip")
        with pytest.raises(ValueError, match=f"{part.name}: a finished chunk .* unreadable"):
            ClumpLibrary.build(out2, synthetic=8, seed=1, executor=ex, chunk=4, progress=False)


def test_ctrl_c_stops_a_long_step_call_between_steps():
    # one World.step call of many steps: a SIGINT lands between two steps (the call runs in
    # chunks of about 0.2 s), the state stays whole, and the run continues from where it stopped
    import signal
    import threading

    class Stop(Exception):
        pass

    def handler(signum, frame):
        raise Stop()

    old = signal.signal(signal.SIGINT, handler)
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    try:
        w = cc.dem.disc_scene(200, seed=0).world
        timer.start()
        with pytest.raises(Stop):
            w.step(10**9)  # hours if not stopped
        timer.join()
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, old)
    done = w.steps_done
    assert 0 < done < 10**9
    ref = cc.dem.disc_scene(200, seed=0).world
    ref.step(done)
    assert ref.state_hash() == w.state_hash()
    w.step(100)
    ref.step(100)
    assert ref.state_hash() == w.state_hash()


@pytest.mark.parametrize("args, message", [
    (["shear", "--preset", "GB", "--friction-side=inf"], "--friction-side .* must be finite"),
    (["shear", "--preset", "GB", "--inertial=1e10"], r"--inertial .* must be in \(0, 0.01\]"),
    (["shear", "--preset", "GB", "--sigma-kpa=1e30"], "sigma_kpa .* more than 1 % of the contact modulus"),
    (["shear", "--preset", "GB", "--threads=100000"], "threads must be at most"),
    (["study", "paper", "--soils", "GB", "--threads=100000"], "threads must be at most"),
    (["study", "paper", "--resume", "--report-only"], "no study here"),
])
def test_settings_are_refused_before_any_work(tmp_path, capsys, args, message):
    """Every setting is checked, naming it and its range, before the first step: exit 2 and
    nothing written (these ran 12-15 s, or exited 0 with a failed test, before 0.11.0)."""
    from clumpcore import cli
    out = tmp_path / "out"
    rc = cli.main(args[:2] + ["--out", str(out)] + args[2:] if args[0] == "study" else
                  args + ["--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and re.search(message, err), err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def _scene_checkpoint(path):
    from clumpcore import dem
    sc = dem.rain_scene(10, seed=1)
    sc.world.step(10)
    dem.save_checkpoint(sc.world, path)
    return path


@pytest.mark.parametrize("extra, message", [
    (["--keys", "50_50_1"], "--keys does not apply to a checkpoint"),
    (["--dim", "3"], "--dim does not apply to a checkpoint"),
    (["--steps", str(10**26)], "--steps must be at most"),
    (["--density", "0"], "--density .* must be > 0"),
    (["--density", "nan"], "--density .* must be finite"),
    (["--thickness-mm", "-1"], "--thickness-mm .* must be > 0"),
])
def test_exports_refuse_options_that_do_not_apply_or_make_no_sense(tmp_path, capsys, extra, message):
    from clumpcore import cli
    src = _scene_checkpoint(str(tmp_path / "scene.h5"))
    out = tmp_path / "out"
    rc = cli.main(["export", "lammps", src, "--out", str(out)] + extra)
    err = capsys.readouterr().err
    assert rc == 2 and re.search(message, err), err
    assert not out.exists()


def test_a_nan_checkpoint_is_refused_on_load_naming_the_field(tmp_path):
    """A checkpoint whose positions hold NaN (written by hand: our writer never does) is refused
    on load, before an export could write 'nan nan xlo xhi'."""
    from clumpcore import dem
    src = _scene_checkpoint(str(tmp_path / "scene.h5"))
    with h5py.File(src, "r+") as f:
        pos = f["world/pos"][()]
        pos[3] = np.nan
        del f["world/pos"]
        f["world"].create_dataset("pos", data=pos)
        del f.attrs["attrs_sha256"]; f.attrs["generator"] = "clumpcore 0.10.0"    # as an older file
    with pytest.raises(ValueError, match="field 'pos' holds a non-finite value at 3"):
        dem.load_checkpoint(src)


def test_a_library_of_a_trillion_grains_is_refused_before_work(tmp_path, capsys):
    from clumpcore import cli
    out = tmp_path / "lh.h5"
    assert cli.main(["library", "build", str(out), "--synthetic", "1000000000000"]) == 2
    assert "--synthetic" in capsys.readouterr().err and not out.exists()
    with pytest.raises(ValueError, match="synthetic must be a whole number in"):
        ClumpLibrary.build(out, synthetic=10**12)
    assert not out.exists()


@pytest.mark.slow
def test_sigterm_during_the_first_use_library_build_stops_it_at_once(tmp_path):
    """`clumpcore shear` on a machine without the default library builds it first (minutes);
    SIGTERM then stops the build at once (it resumes from its finished chunks), not after it
    (before 0.11.0 the stop waited about 6 minutes for the build to end)."""
    import signal
    import time
    env = dict(os.environ, CLUMPCORE_CACHE=str(tmp_path / "cache"))
    p = subprocess.Popen([sys.executable, "-m", "clumpcore.cli", "shear", "--preset", "IB", "--out", str(tmp_path / "t")],
                         env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        t0 = time.time()
        while time.time() - t0 < 60 and not (tmp_path / "cache").exists():
            time.sleep(0.2)
        time.sleep(3.0)                           # the build is under way
        assert p.poll() is None
        p.send_signal(signal.SIGTERM)
        p.wait(timeout=20)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode != 0
    assert not (tmp_path / "t" / "results.json").exists()


def test_a_deeply_nested_json_in_a_folder_is_skipped_with_its_name(tmp_path, capsys):
    import cv2

    from clumpcore import cli
    m = np.zeros((200, 200), np.uint8)
    cv2.circle(m, (100, 100), 60, 255, -1)
    cv2.imwrite(str(tmp_path / "disc.png"), m)
    (tmp_path / "deep.json").write_text("[" * 100000 + "]" * 100000)
    rc = cli.main(["measure", str(tmp_path)])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert "deep.json" in cap.err and "nested too deeply" in cap.err and "Traceback" not in cap.err
    assert json.loads(cap.out.strip().splitlines()[-1])["grains"] == 1


def test_one_line_messages_for_folders_truncated_images_and_bad_calls(tmp_path, capsys):
    """One clean line each: a folder given for a file, a truncated TIFF (no OpenCV [ERROR] lines
    before ours), World(threads=2**40), run(2.5)."""
    import cv2

    from clumpcore import cli, dem
    for args, what in ((["library", "info", str(tmp_path)], "a folder, not a library file"),
                       (["export", "csv", str(tmp_path), "--out", str(tmp_path / "x")], "a folder, not a")):
        assert cli.main(args) == 2
        err = capsys.readouterr().err
        assert what in err and len(err.strip().splitlines()) == 1, err
    m = (np.random.default_rng(0).random((400, 400)) > 0.5).astype(np.uint8) * 255
    cv2.imwrite(str(tmp_path / "n.tif"), m)
    data = (tmp_path / "n.tif").read_bytes()
    (tmp_path / "t.tif").write_bytes(data[:len(data) // 2])
    r = subprocess.run([sys.executable, "-m", "clumpcore.cli", "measure", str(tmp_path / "t.tif")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.strip().splitlines() == [
        f"clumpcore measure: error: {tmp_path / 't.tif'}: not a readable image"], r.stderr
    with pytest.raises(cc.InputError, match="threads = 1099511627776 is above the limit"):
        dem.World(threads=2**40)
    w = dem.World()
    w.add_disc(0.0, 0.0, 1e-3)
    with pytest.raises(cc.InputError, match="whole number of steps"):
        w.run(2.5)
    assert w.steps_done == 0


def test_no_leftovers_on_refusal(tmp_path, capsys):
    """`library extend --out DIR` refuses the folder and leaves no temporary copy; `specimen
    --plot` into a folder nobody can write refuses before writing the specimen; a shear folder
    whose checkpoints folder is empty (a full disk before the first checkpoint) starts again."""
    from clumpcore import cli
    lib = str(tmp_path / "lib.h5")
    ClumpLibrary.build(lib, synthetic=12, seed=1, shape_check="off", progress=False).close()
    d = tmp_path / "dir"
    d.mkdir()
    assert cli.main(["library", "extend", lib, "--out", str(d), "--preset", "IB"]) == 2
    assert "is a folder" in capsys.readouterr().err
    assert sorted(os.listdir(tmp_path)) == ["dir", "lib.h5"]
    out = tmp_path / "s2.h5"
    rc = cli.main(["specimen", "--preset", "GB", "--out", str(out), "--plot", "/proc/s.png"])
    assert rc == 2 and "--plot" in capsys.readouterr().err and not out.exists()
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    args = ["shear", "--preset", "GB", "--scale", "0.1", "--box-grains", "0", "--samples", "20",
            "--shear-fraction", "0.01", "--out", str(run)]
    assert cli.main(args) == 0, capsys.readouterr().err
    assert (run / "results.json").exists()


@pytest.mark.parametrize("field, edit, message", [
    ("radius", lambda v: v * 1e6, "above the critical step"),
    ("dt", lambda v: np.array([1.0]), "above the critical step"),
    ("step", lambda v: np.array([-5]), "'step' must be >= 0"),
    ("record_every", lambda v: np.array([-1]), "'record_every' must be >= 0"),
    ("wall_contacts", lambda v: v + 10**9, "'wall_contacts' must count"),
    ("format_version", lambda v: v + 1, "world state version"),
    ("vel", lambda v: np.where(np.arange(len(v)) == 4, np.inf, v), "'vel' holds a non-finite value at 4"),
    ("pos", lambda v: np.where(np.arange(len(v)) % 3 == 2, v, 0.0), "state is impossible: .* overlapping"),
])
def test_impossible_checkpoint_contents_are_refused_on_load(tmp_path, field, edit, message):
    """Well-formed files with impossible values (written by hand or by another program: our own
    files carry checksums) are refused on load, naming the field, not at the first step."""
    from clumpcore import dem
    src = _scene_checkpoint(str(tmp_path / "scene.h5"))
    with h5py.File(src, "r+") as f:
        v = f["world"][field][()]
        del f["world"][field]
        f["world"].create_dataset(field, data=edit(v))
        del f.attrs["attrs_sha256"]
        f.attrs["generator"] = "clumpcore 0.10.0"
    with pytest.raises(ValueError, match=message):
        dem.load_checkpoint(src)


def _unsealed(path):
    """Open a file of ours for a hand edit as an older program would make it (no checksums)."""
    f = h5py.File(path, "r+")
    del f.attrs["attrs_sha256"]
    if "generator" in f.attrs:
        f.attrs["generator"] = "clumpcore 0.10.0"
    return f


def _replace(f, name, v):
    del f[name]
    f.create_dataset(name, data=v)


def _edited(src, tmp_path, name, edit):
    """A copy of ``src`` edited by ``edit(h5py.File)`` as an older program would (no seal)."""
    p = _copy(src, tmp_path, name)
    with _unsealed(p) as f:
        edit(f)
    return p


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory):
    from clumpcore.specimen import make_specimen, preset
    psd, _, _ = preset("GB")
    p = str(tmp_path_factory.mktemp("spec") / "gb.h5")
    make_specimen(None, psd, None, vessel_mm=(8.0, 5.0), seed=1).save(p)
    return p


@pytest.mark.parametrize("edit, message", [
    (lambda f: f.attrs.__setitem__("format_version", 99), "format_version 99"),
    (lambda f: f.attrs.__delitem__("format_version"), "format_version None"),
    (lambda f: _replace(f, "R", np.full(f["R"].shape, 5.0)), "R must lie in"),
    (lambda f: _replace(f, "S", -f["S"][()]), "S in"),
    (lambda f: _replace(f, "key_loc", f["key_loc"][()] + [0, 500, 0]), "map levels"),
    (lambda f: _replace(f, "d", f["d"][()] * 1000), "does not fit its circles"),
    (lambda f: f.attrs.__setitem__("thickness_mm", 1e300), "thickness must be in"),
])
def test_impossible_specimen_contents_are_refused(spec_file, tmp_path, edit, message):
    from clumpcore.specimen import Specimen
    with pytest.raises(ValueError, match=message):
        Specimen.load(_edited(spec_file, tmp_path, "s.h5", edit))


@pytest.mark.parametrize("edit, message", [
    (lambda f: (lambda r, s: (_replace(f, "R", s), _replace(f, "S", r)))(f["R"][()], f["S"][()]),
     "does not belong at level"),
    (lambda f: _replace(f, "area", -f["area"][()]), "area = .* must be finite and > 0"),
    (lambda f: _replace(f, "R", np.where(np.arange(f["R"].shape[0]) == 2, np.nan, f["R"][()])), "record 2: R = nan"),
    (lambda f: f.attrs.__setitem__("parameters", "{not json"), "parameters"),
])
def test_impossible_library_contents_are_refused(lib_path, tmp_path, edit, message):
    with pytest.raises(ValueError, match=message):
        ClumpLibrary.open(_edited(lib_path, tmp_path, "l.h5", edit))


def test_a_jagged_outline_is_refused_before_minutes_of_work():
    """A 1000-px outline zig-zagging by 1.5 px at every vertex (perimeter 60 x d) took 138 s to
    measure before 0.11.0; it is refused at once, naming the ratio; the same outline zig-zagging
    by 0.6 px (24 x d) is still measured."""
    n = 20000
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    zig = np.where(np.arange(n) % 2, 1.0, -1.0)
    for amp, ok in ((1.5, False), (0.6, True)):
        r = 500 + amp * zig
        xy = np.column_stack([r * np.cos(t), r * np.sin(t)])
        if ok:
            assert cc.measure(xy).R == pytest.approx(1.0, abs=0.02)
        else:
            with pytest.raises(cc.InputError, match="more than 40.*jagged"):
                cc.measure(xy)


def test_geojson_far_from_the_origin_or_huge(tmp_path):
    """A grain in map coordinates (offset 5e9, size 300) measures as at the origin; at an offset
    of 1e15 a 100-unit square is below double precision and is skipped saying so (it read "0 px"
    before 0.11.0); a ring spanning 1e200 is skipped saying why, with no numpy overflow warning."""
    import warnings

    from clumpcore.image import read_grains
    t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    base = np.column_stack([150 + 150 * np.cos(t), 150 + 90 * np.sin(t)])

    def write(name, xy):
        p = tmp_path / f"{name}.json"
        ring = xy.tolist() + [xy[0].tolist()]
        p.write_text(json.dumps({"type": "Feature", "properties": {},
                                 "geometry": {"type": "Polygon", "coordinates": [ring]}}))
        return str(p)

    near = read_grains(write("near", base))
    far = read_grains(write("far", base + 5e9))
    a, b = cc.measure(near.grains[0]), cc.measure(far.grains[0])
    assert b.S == pytest.approx(a.S, abs=1e-6) and b.d == pytest.approx(a.d, rel=1e-9)
    assert far.grains[0].bbox[0] == pytest.approx(5e9)
    sq = np.array([[0, 0], [100, 0], [100, 100], [0, 100]], float)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        off = read_grains(write("off", sq + 1e15))
        huge = read_grains(write("huge", sq * 1e198))
    assert not off.grains and "double-precision resolution" in off.skipped[0][2]
    assert not huge.grains and "too large" in huge.skipped[0][2]


@pytest.mark.parametrize("delay", [0.05, 0.15, 0.3])
def test_ctrl_c_while_the_program_starts_is_quiet(tmp_path, delay):
    """Ctrl-C in the first moments of `clumpcore measure` (while it imports) printed a
    KeyboardInterrupt traceback before 0.11.0; it exits 130 with one line."""
    import shutil
    import signal
    import time

    exe = shutil.which("clumpcore", path=os.path.dirname(sys.executable))
    if exe is None:
        pytest.skip("the clumpcore console script is not installed beside this Python")
    import cv2
    m = np.zeros((100, 100), np.uint8)
    cv2.circle(m, (50, 50), 30, 255, -1)
    cv2.imwrite(str(tmp_path / "d.png"), m)
    p = subprocess.Popen([exe, "measure", str(tmp_path / "d.png")], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(delay)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    if p.returncode == 0:
        pytest.skip("the program finished before the signal")
    assert p.returncode == 130 and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1


def test_a_checkpoint_with_bad_user_json_names_the_file(tmp_path):
    from clumpcore import dem
    src = _scene_checkpoint(str(tmp_path / "scene.h5"))
    with _unsealed(src) as f:
        f.attrs["user"] = "{not json"
    with pytest.raises(ValueError, match=r"scene.h5: checkpoint attribute 'user' is not valid JSON"):
        dem.load_checkpoint(src)


def test_a_specimen_without_particles_is_refused(spec_file, tmp_path):
    from clumpcore.specimen import Specimen

    def empty(f):
        for name in ("key_loc", "d", "R", "S", "area", "polar", "circles"):
            _replace(f, name, f[name][()][:0])
        _replace(f, "offset", np.zeros(1, np.int64))
    with pytest.raises(ValueError, match="holds no particle"):
        Specimen.load(_edited(spec_file, tmp_path, "s.h5", empty))


def test_a_chunk_damaged_after_a_quick_open_names_the_file_and_record(lib_path, tmp_path):
    """open(verify=False) checks the map only; a damaged circle chunk read later is a ValueError
    naming the file and the record, not a raw 'filter returned failure'."""
    p = _copy(lib_path, tmp_path, "l.h5")
    with h5py.File(p, "r") as f:
        info = f["xy"].id.get_chunk_info(0)
    with open(p, "r+b") as fh:
        fh.seek(info.byte_offset + info.size // 2)
        b = fh.read(1)
        fh.seek(info.byte_offset + info.size // 2)
        fh.write(bytes([b[0] ^ 0xFF]))
    with ClumpLibrary.open(p, verify=False) as lib:
        with pytest.raises(ValueError, match=r"l.h5: corrupt library: record 0 cannot be read"):
            lib.record(0)
    with pytest.raises(ValueError, match="l.h5"):
        ClumpLibrary.open(p)


def test_a_negative_seed_is_named_in_the_python_api(tmp_path):
    """numpy's "expected non-negative integer" named nothing; every seeded call names its seed."""
    with pytest.raises(ValueError, match="seed must be a whole number >= 0, got -1"):
        ClumpLibrary.build(str(tmp_path / "y.h5"), synthetic=5, seed=-1, progress=False)
    assert not (tmp_path / "y.h5").exists()
    with pytest.raises(ValueError, match="seed must be a whole number >= 0, got -1"):
        cc.make_specimen(None, cc.RosinRammler(1.0, 4.0), None, vessel_mm=(8, 5), seed=-1)
    with pytest.raises(ValueError, match="seed must be a whole number >= 0, got 1.5"):
        cc.make_specimen(None, cc.RosinRammler(1.0, 4.0), None, vessel_mm=(8, 5), seed=1.5)
