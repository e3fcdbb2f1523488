"""LIGGGHTS export, verified by running Debian's LIGGGHTS (skipped where it is not installed)."""
import os
import shutil
import subprocess

import numpy as np
import pytest

import clumpcore as cc
from clumpcore import export

LIGGGHTS = shutil.which("liggghts")
R = 0.4e-3


def templates():
    """A lopsided clump of unequal overlapping circles (its sphere union's volume, centre and
    inertia are not the disc union's) and a disc, with exact-union mass properties."""
    lop = np.array([[-0.6 * R, 0, R], [0.4 * R, 0, 0.6 * R], [0.2 * R, 0.5 * R, 0.3 * R]])
    a, cx, cy, j = cc._core.union_properties(lop)[:4]
    lop = lop - [cx, cy, 0]                        # about the centre of mass
    rho, t = 2650.0, 1e-3
    disc = np.array([[0.0, 0.0, 0.7 * R]])
    return [{"circles": lop, "mass": rho * a * t, "inertia": rho * j * t, "count": 4},
            {"circles": disc, "mass": rho * np.pi * (0.7 * R) ** 2 * t,
             "inertia": rho * np.pi * (0.7 * R) ** 4 / 2 * t, "count": 2}]


def test_refuses_impossible_input(tmp_path):
    with pytest.raises(ValueError, match="no templates"):
        export.to_liggghts([], tmp_path, (1e-2, 1e-2))
    with pytest.raises(ValueError, match="box must be > 0"):
        export.to_liggghts(templates(), tmp_path, (0, 1e-2))


@pytest.mark.skipif(LIGGGHTS is None, reason="LIGGGHTS not installed (apt-get install liggghts)")
def test_liggghts_takes_our_mass_inertia_and_centre_and_stays_2d(tmp_path):
    T = templates()
    export.to_liggghts(T, tmp_path, (8e-3, 8e-3), steps=40, dump_every=20)
    r = subprocess.run([LIGGGHTS, "-in", "in.liggghts"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=300, env=dict(os.environ, OMP_NUM_THREADS="1"))
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    bodies = export.read_dump(tmp_path / "bodies.dump")
    spheres = export.read_dump(tmp_path / "spheres.dump")
    frames = [f for f in bodies if len(f["rows"])]
    assert len(frames) >= 2 and frames[-1]["step"] == 40
    rows = frames[-1]["rows"]                     # type, mass, I1 I2 I3, xcm
    assert len(rows) == sum(t["count"] for t in T)
    for row in rows:
        t = T[int(row[0]) - 1]
        assert row[1] == pytest.approx(t["mass"], rel=1e-12)
        np.testing.assert_allclose(sorted(row[2:5]), sorted([t["inertia"] / 2] * 2 + [t["inertia"]]), rtol=1e-12)
    # 2-D: every body inserted in the plane z = 0 and still there
    first = frames[0]["rows"]
    assert np.abs(first[:, 7]).max() <= 1e-2 * R * 2 and np.abs(rows[:, 7]).max() <= 1e-2 * R * 2
    np.testing.assert_array_equal(np.sort(first[:, 7]), np.sort(rows[:, 7]))
    # the template's origin is our centre of mass: each body's spheres sit at the template's
    # distances from its xcm
    atoms = next(f for f in spheres if f["step"] == frames[-1]["step"])["rows"]     # id x y z radius
    xcm = rows[:, 5:8]
    owner = np.argmin(np.linalg.norm(atoms[:, None, 1:4] - xcm[None], axis=2), axis=1)
    for b, row in enumerate(rows):
        c = T[int(row[0]) - 1]["circles"]
        want = np.sort(np.hypot(c[:, 0], c[:, 1]))
        got = np.sort(np.linalg.norm(atoms[owner == b, 1:4] - xcm[b], axis=1))
        if len(c) == 1:
            want = np.repeat(want, 2)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
