"""LAMMPS export, verified by running Debian's LAMMPS (skipped where it is not installed)."""
import os
import shutil
import subprocess

import numpy as np
import pytest

from clumpcore import dem, export

LMP = shutil.which("lmp") or shutil.which("lmp_serial")
MPI = shutil.which("mpirun")
MM = 1e-3


def scene(n=6, seed=0):
    """n identical clumps of three equal overlapping pebbles above the floor of a box: equal pebble
    radii and equal masses make LAMMPS's single kn and single damping constant exact."""
    rng = np.random.default_rng(seed)
    w = dem.World()
    w.set_material("particle", friction=0.3)
    w.set_material("wall", friction=0.3)
    w.add_box(8 * MM, 12 * MM)
    r = 0.4 * MM
    circles = np.array([[-0.5 * r, 0, r], [0.5 * r, 0, r], [0, 0.6 * r, r]])
    for k in range(n):
        w.add_clump(circles, (1.5 + 2.5 * (k % 3)) * MM, (2 + 2.5 * (k // 3)) * MM, rng.uniform(0, np.pi))
    return w


def test_molecule_file_round_trip(tmp_path):
    c = np.array([[-1e-4, 0, 2e-4], [1e-4, 0, 1.5e-4]])
    export.lammps_molecule(c, 1.25e-6, 3.5e-14, tmp_path / "m.txt")
    back = export.read_lammps_molecule(tmp_path / "m.txt")
    np.testing.assert_array_equal(back["circles"], c)
    assert back["mass"] == 1.25e-6 and back["com"] == [0, 0, 0]
    assert back["inertia"] == [1.75e-14, 1.75e-14, 3.5e-14, 0, 0, 0]


@pytest.mark.parametrize("to", [export.to_lammps, export.to_yade])
def test_refuses_walls_lammps_and_yade_planes_cannot_hold(tmp_path, to):
    w = dem.World()
    w.add_wall((0, 0), (1e-3, 1e-3))
    w.add_disc(0.5e-3, 2e-3, 1e-4)
    with pytest.raises(ValueError, match="wall 0 is neither horizontal nor vertical"):
        to(w, tmp_path)


def run_lammps(folder, ranks=1):
    cmd = [LMP, "-in", "in.clumpcore", "-log", "log.lammps"]
    if ranks > 1:
        cmd = [MPI, "--allow-run-as-root", "--oversubscribe", "-np", str(ranks)] + cmd
    r = subprocess.run(cmd, cwd=folder, capture_output=True, text=True, timeout=300,
                       env=dict(os.environ, OMP_NUM_THREADS="1"))
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    return export.read_lammps_bodies_dump(os.path.join(folder, "bodies.dump"))


@pytest.mark.skipif(LMP is None, reason="LAMMPS not installed (apt-get install lammps)")
@pytest.mark.parametrize("ranks", [1, 2])
def test_lammps_reads_our_mass_centre_and_inertia(tmp_path, ranks):
    if ranks > 1 and MPI is None:
        pytest.skip("mpirun not installed")
    w = scene()
    export.to_lammps(w, tmp_path, steps=0)
    frames = run_lammps(tmp_path, ranks)
    rows = frames[0]["rows"]
    assert len(rows) == w.n_bodies
    np.testing.assert_allclose(rows[:, 1], w.masses, rtol=1e-6)
    np.testing.assert_allclose(rows[:, 2:4], np.asarray(w.positions)[:, :2], rtol=0, atol=1e-6 * MM)
    np.testing.assert_allclose(rows[:, 6:9].max(axis=1), w.inertias, rtol=1e-6)
    # the pebbles overlap: LAMMPS's own sum over them would be heavier
    naive = (np.pi * np.asarray(w.pebble_radii) ** 2 * w.density * w.params.thickness)[:3].sum()
    assert naive > 1.1 * float(w.masses[0])


@pytest.mark.skipif(LMP is None, reason="LAMMPS not installed (apt-get install lammps)")
def test_settled_heights_agree_with_lammps(tmp_path):
    steps = 200000
    w = scene()
    p = w.params
    p.gravity = (0.0, -981.0)      # 100 g: the pile settles within the run (14 ms)
    w.params = p
    export.to_lammps(w, tmp_path, steps=steps)
    last = run_lammps(tmp_path)[-1]["rows"]
    w.step(steps)
    ours = np.asarray(w.positions)[:, 1]
    assert np.all(np.abs(last[:, 5]) < 1e-3) and float(w.kinetic_energy()) < 1e-12    # at rest
    # same pile height within a tenth of a pebble radius on average (different rigid integrators)
    assert abs(last[:, 3].mean() - ours.mean()) < 0.1 * 0.4 * MM
