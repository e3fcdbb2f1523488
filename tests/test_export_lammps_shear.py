"""The direct shear test exported to LAMMPS (clumpcore.export.lammps_shear): the geometry and masses of
the written files checked against the World, and a tiny box run through every stage in Debian's
LAMMPS on 1 and 2 MPI ranks (skipped where it is not installed)."""
import os
import re
import shutil
import subprocess

import numpy as np
import pytest

from clumpcore.library import ClumpLibrary
from clumpcore.shear import ShearConfig
from clumpcore.shear.analysis import peak
from clumpcore.export.lammps_shear import read_shear_out, to_lammps_shear
from clumpcore.shear.protocol import DirectShear
from clumpcore.shear.run import make_shear_specimen

LMP = shutil.which("lmp") or shutil.which("lmp_serial")
MPI = shutil.which("mpirun")
pytestmark = pytest.mark.filterwarnings("ignore:the library is sparse")


@pytest.fixture(scope="module")
def placed(tmp_path_factory):
    """A placed (unrained) IB box at scale 0.07."""
    d = tmp_path_factory.mktemp("lshear")
    lib = ClumpLibrary.build(d / "lib.h5", synthetic=60, seed=4, chunk=30, progress=False)
    cfg = ShearConfig(scale=0.07, shear_fraction=0.02, samples=60, box_grains=0.0)
    spec, psd = make_shear_specimen(cfg, lib)
    lib.close()
    ds = DirectShear(spec, cfg, progress=False, psd=psd)
    ds.build_world()
    ds.start_rain()
    return ds


def atoms(folder):
    with open(os.path.join(folder, "shear.data")) as f:
        lines = f.read().split("Atoms # hybrid")[1].strip().splitlines()
    return np.array([[float(v) for v in ln.split()] for ln in lines])


def test_files_hold_our_box_masses_and_parameters(placed, tmp_path):
    ds = placed
    info = to_lammps_shear(ds, tmp_path)
    a = atoms(tmp_path)
    w, box = ds.world, ds.box
    n_p = w.n_pebbles
    # pebbles where ours are, molecule = body + 1
    np.testing.assert_allclose(a[:n_p, 2:4], w.pebble_positions, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(a[:n_p, 7].astype(int), np.asarray(w.pebble_body) + 1)
    # wall spheres: their surface on our wall lines (the bottom at y = 0, the left walls at x = 0, ...)
    rw = info["wall_radius"]
    walls = a[n_p:]
    assert np.all(walls[:, 1] == 2) and np.allclose(walls[:, 5], 2 * rw)
    bottom = walls[np.isclose(walls[:, 3], -rw)]
    assert bottom[:, 2].min() <= 0 and bottom[:, 2].max() >= box.length
    spacing = np.diff(np.sort(bottom[:, 2]))
    assert spacing.max() <= rw * (1 + 1e-9)          # overlapping: nothing passes between them
    left = walls[np.isclose(walls[:, 2], -rw)]
    assert left[:, 3].min() <= 0 and left[:, 3].max() >= box.top
    # per-atom masses sum to each body's mass; rigid bodies listed with ours, discs separate
    masses = np.loadtxt(tmp_path / "masses.atoms", skiprows=2)[:, 1]
    per_body = np.bincount(np.asarray(w.pebble_body), weights=masses[:n_p])
    np.testing.assert_allclose(per_body, w.masses, rtol=1e-12)
    inf = np.loadtxt(tmp_path / "bodies.infile", skiprows=2)
    disc = np.bincount(np.asarray(w.pebble_body)) == 1
    assert info["discs"] == disc.sum() and len(inf) == (~disc).sum()
    np.testing.assert_allclose(inf[:, 1], w.masses[~disc], rtol=1e-15)
    np.testing.assert_allclose(inf[:, 7], w.inertias[~disc], rtol=1e-15)
    deck = (tmp_path / "in.shear").read_text()
    # the load, the velocity, the time step, the frictions of each stage
    assert f"aveforce NULL {-info['dead_load_N'] / info['cap_atoms']!r} NULL" in deck
    assert f"move linear {info['velocity']!r} 0 0" in deck and f"timestep {w.dt!r}" in deck
    mus = re.findall(r"pair_coeff 1 1 hooke \S+ \S+ tangential linear_history \S+ \S+ (\S+)", deck)
    assert [float(m) for m in mus] == [ds.cfg.mu_consolidate, ds.cfg.friction_shear]
    assert "fix rainend" in deck and "displace_atoms cap" in deck


def test_refuses_a_test_under_way(placed, tmp_path):
    ds = DirectShear(placed.spec, placed.cfg, progress=False)
    ds.build_world()
    ds.start_rain()
    ds.world.step(10)
    with pytest.raises(ValueError, match="the rain has begun"):
        to_lammps_shear(ds, tmp_path)


@pytest.mark.skipif(LMP is None, reason="LAMMPS not installed (apt-get install lammps)")
@pytest.mark.parametrize("ranks", [1, 2])
def test_every_stage_runs_in_lammps(placed, tmp_path, ranks):
    if ranks > 1 and MPI is None:
        pytest.skip("mpirun not installed")
    info = to_lammps_shear(placed, tmp_path, steps_max=2_000_000)
    cmd = [LMP, "-in", "in.shear", "-log", "log.lammps"]
    if ranks > 1:
        cmd = [MPI, "--allow-run-as-root", "--oversubscribe", "-np", str(ranks)] + cmd
    r = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600,
                       env=dict(os.environ, OMP_NUM_THREADS="1"))
    assert r.returncode == 0 and "ERROR" not in r.stdout, (r.stdout + r.stderr)[-3000:]     # no atom lost
    marks = dict(re.findall(r"^(RAIN_STEPS|CONSOLIDATED_CAP|CONSOLIDATED_STEP) (\S+)", r.stdout, re.M))
    # the rain and the consolidation ended by their rules, not by the step limit
    assert int(float(marks["RAIN_STEPS"])) < 2_000_000
    assert int(float(marks["CONSOLIDATED_STEP"])) - int(float(marks["RAIN_STEPS"])) < 2_000_000
    # the cap came down onto the pile, inside the box
    y = float(marks["CONSOLIDATED_CAP"]) - info["wall_radius"]
    assert placed.box.split < y < placed.box.top
    assert "SHEAR_DONE" in r.stdout
    c = read_shear_out(tmp_path / "shear.out")
    assert len(c["ux"]) >= 50
    np.testing.assert_allclose(c["ux"][-1], placed.cfg.shear_fraction * placed.box.length, rtol=0.02)
    # the cap carries the dead load (mean within 2 %: it is a rigid plate at rest on average)
    assert abs(np.mean(c["P"]) / info["dead_load_N"] - 1) < 0.02
    # the two halves carry the same shear force (quasi-static): median gap < 5 % of the peak
    assert np.median(np.abs(c["T"] - c["T_lower"])) < 0.05 * np.abs(c["T"]).max()
    pk = peak(c["ux"], c["uy"], c["T"], c["P"], info["window"])
    assert 10 < pk.phi_p < 70          # a frictional granular box, not a broken one


def test_export_command_writes_a_shear_checkpoint_as_the_lammps_test(placed, tmp_path, capsys):
    import json

    from clumpcore.cli import main

    ds = DirectShear(placed.spec, placed.cfg, out=str(tmp_path / "test"), progress=False)
    ds.build_world()
    ds.start_rain()
    ds._checkpoint("rain")
    rc = main(["export", "lammps", str(tmp_path / "test" / "checkpoints" / "rain.h5"), "--out", str(tmp_path / "l")])
    info = json.loads(capsys.readouterr().out)
    assert rc == 0 and info["kind"] == "shear" and info["start"] == "raining"
    deck = (tmp_path / "l" / "in.shear").read_text()
    assert "fix rainend" in deck and f"timestep {ds.world.dt!r}" in deck
