"""YADE export, verified by running Debian's YADE (skipped where it is not installed)."""
import json
import os
import shutil
import subprocess

import numpy as np
import pytest

from clumpcore import dem, export

YADE = shutil.which("yade")
MM = 1e-3


def scene():
    """Clumps of unequal overlapping pebbles (whose sphere sums differ from the exact union in
    mass, centre and inertia), a disc, in a box, falling."""
    w = dem.World()
    w.set_material("particle", friction=0.3)
    w.add_box(8 * MM, 12 * MM)
    r = 0.4 * MM
    lopsided = np.array([[-0.6 * r, 0, r], [0.4 * r, 0, 0.6 * r], [0.2 * r, 0.5 * r, 0.3 * r]])
    three = np.array([[-0.5 * r, 0, r], [0.5 * r, 0, r], [0, 0.6 * r, r]])
    w.add_clump(lopsided, 2 * MM, 4 * MM, 0.3)
    w.add_clump(three, 5 * MM, 4 * MM, 1.1)
    w.add_clump(lopsided, 3 * MM, 7 * MM, 2.0)
    w.add_disc(6 * MM, 8 * MM, 0.5 * r)
    return w


@pytest.mark.skipif(YADE is None, reason="YADE not installed (apt-get install yade)")
def test_yade_reads_our_mass_centre_and_inertia_and_falls_alike(tmp_path):
    w = scene()
    steps = 300
    export.to_yade(w, tmp_path, steps=steps)
    r = subprocess.run([YADE, "-n", "-x", "yade_scene.py"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=300, env=dict(os.environ, OMP_NUM_THREADS="1"))
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    start = json.loads((tmp_path / "yade_start.json").read_text())["bodies"]
    assert [b["body"] for b in start] == list(range(w.n_bodies))
    # the sphere sums of these clumps are off by percents; YADE must hold the exact union's
    m = np.array([b["mass"] for b in start])
    np.testing.assert_allclose(m, w.masses, rtol=1e-9)
    xy = np.array([[b["x"], b["y"]] for b in start])
    np.testing.assert_allclose(xy, np.asarray(w.positions)[:, :2], rtol=0, atol=1e-9 * MM)
    np.testing.assert_allclose([b["izz"] for b in start], w.inertias, rtol=1e-9)
    assert all(b["z"] == 0 for b in start)
    # a few hundred steps of free fall (no contact yet): the same velocities and heights
    end = json.loads((tmp_path / "yade_end.json").read_text())
    assert end["step"] == steps
    w.step(steps)
    vy = np.array([b["vy"] for b in end["bodies"]])
    np.testing.assert_allclose(vy, np.asarray(w.velocities)[:, 1], rtol=1e-9)
    y = np.array([b["y"] for b in end["bodies"]])
    np.testing.assert_allclose(y, np.asarray(w.positions)[:, 1], rtol=0, atol=1e-6 * MM)
