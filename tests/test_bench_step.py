"""bench/bench_step.py: the state it reports is the one the same steps reach in this process."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

import clumpcore
from clumpcore import dem

SCRIPT = Path(__file__).resolve().parents[1] / "bench" / "bench_step.py"


@pytest.fixture(scope="module")
def packed(tmp_path_factory):
    sc = dem.rain_scene(120, pebbles=6, seed=3, threads=1)
    p = sc.world.params
    p.gravity = (0.0, -2e5)                   # the lattice collapses within a few thousand steps
    sc.world.params = p
    sc.world.step(8000)
    assert sc.world.coordination() > 1        # the stepped state has contacts to compute
    path = tmp_path_factory.mktemp("step") / "scene.h5"
    dem.save_checkpoint(sc.world, path)
    return path


@pytest.mark.slow
def test_reports_the_state_an_uninterrupted_run_reaches(packed, tmp_path):
    out = tmp_path / "step.json"
    pkg_parent = str(Path(clumpcore.__file__).resolve().parents[1])
    r = subprocess.run([sys.executable, str(SCRIPT), "--checkpoint", str(packed), "--baseline", pkg_parent,
                        "--steps", "150", "--reps", "2", "--threads", "2", "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    d = json.loads(out.read_text())
    assert d["same_state"] is True
    assert len(d["runs"]["baseline"]) == 2 and len(d["runs"]["current"]) == 2
    assert d["current_over_baseline"] > 0
    # the same steps here, in this process and on one thread: the same state hash
    w, _, _ = dem.load_checkpoint(packed)
    p = w.params
    p.threads = 1
    w.params = p
    w.step(1)
    w.step(150)
    assert d["runs"]["current"][0]["hash"] == w.state_hash()
    assert d["runs"]["current"][0]["pebbles"] == w.n_pebbles == 720


def test_names_a_missing_checkpoint_or_baseline(tmp_path, packed):
    r = subprocess.run([sys.executable, str(SCRIPT), "--checkpoint", str(tmp_path / "none.h5")],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "no checkpoint at" in r.stderr
    r = subprocess.run([sys.executable, str(SCRIPT), "--checkpoint", str(packed), "--baseline", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "holds no clumpcore package" in r.stderr
