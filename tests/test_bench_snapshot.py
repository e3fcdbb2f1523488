"""bench_shear.py's committed snapshots: a long run's checkpoint carried to another machine."""
import gzip
import sys
from pathlib import Path

import pytest

from clumpcore import dem

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from bench_shear import restore_snapshot  # noqa: E402


@pytest.fixture()
def snap(tmp_path):
    sc = dem.disc_scene(30, seed=1, threads=1)
    sc.world.step(200)
    ck = tmp_path / "made.h5"
    dem.save_checkpoint(sc.world, ck, {"stage": "shearing"})
    d = tmp_path / "resume"
    d.mkdir()
    with open(ck, "rb") as src, gzip.open(d / "t1.shear.h5.gz", "wb") as dst:
        dst.write(src.read())
    return ck, d, sc.world.state_hash()


def test_unpacks_the_snapshot_once_into_the_stage_checkpoint(tmp_path, snap):
    ck, d, h = snap
    out = tmp_path / "work" / "t1"
    assert restore_snapshot("t1", out, d)
    got = out / "checkpoints" / "shear.h5"
    assert got.read_bytes() == ck.read_bytes()
    w, attrs, _ = dem.load_checkpoint(got)
    assert w.state_hash() == h and attrs["stage"] == "shearing"
    assert not list((out / "checkpoints").glob(".*"))        # no temporary left
    # a checkpoint already there (the run moved on) is never overwritten
    got.write_bytes(b"newer")
    assert not restore_snapshot("t1", out, d)
    assert got.read_bytes() == b"newer"
    # nor is a finished test touched; another name has no snapshot
    fin = tmp_path / "work" / "done"
    fin.mkdir()
    (fin / "results.json").write_text("{}")
    assert not restore_snapshot("t1", fin, d) and not (fin / "checkpoints").exists()
    assert not restore_snapshot("t2", tmp_path / "work" / "t2", d)


def test_refuses_ambiguous_unknown_or_broken_snapshots(tmp_path, snap):
    _, d, _ = snap
    (d / "t1.consolidated.h5.gz").write_bytes((d / "t1.shear.h5.gz").read_bytes())
    with pytest.raises(SystemExit, match="more than one snapshot"):
        restore_snapshot("t1", tmp_path / "a", d)
    (d / "t1.consolidated.h5.gz").unlink()
    (d / "t1.shear.h5.gz").rename(d / "t1.bogus.h5.gz")
    with pytest.raises(SystemExit, match="stage 'bogus' is not one of"):
        restore_snapshot("t1", tmp_path / "b", d)
    (d / "t1.bogus.h5.gz").unlink()
    (d / "t1.shear.h5.gz").write_bytes(b"not gzip at all")
    with pytest.raises(SystemExit, match="cannot unpack the snapshot"):
        restore_snapshot("t1", tmp_path / "c", d)
    assert not list((tmp_path / "c" / "checkpoints").glob("*"))   # nothing half written
