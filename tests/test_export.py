"""Exports (VTK for ParaView, CSV / JSON), each read back by an independent reader."""
import json

import numpy as np
import pytest

import clumpcore as cc
from clumpcore import dem, export

meshio = pytest.importorskip("meshio")

MM = 1e-3


def small_world():
    w = dem.World()
    w.set_material("particle", friction=0.3)
    w.set_material("wall", friction=0.3)
    w.add_box(10 * MM, 10 * MM)
    w.add_disc(3 * MM, 2 * MM, 0.8 * MM)
    w.add_clump(np.array([[-0.5 * MM, 0, 0.6 * MM], [0.5 * MM, 0, 0.4 * MM]]), 6 * MM, 3 * MM, 0.3)
    w.set_wall_velocity(0, (1e-3, 0.0))
    return w


def test_vtu_snapshot_reads_back_with_meshio(tmp_path):
    w = small_world()
    w.step(500)
    export.write_vtu(w, tmp_path / "s.vtu")
    m = meshio.read(tmp_path / "s.vtu")
    n, nw = w.n_pebbles, w.n_walls
    assert len(m.points) == n + 2 * nw
    np.testing.assert_array_equal(m.points[:n, :2], w.pebble_positions)
    np.testing.assert_array_equal(m.point_data["radius"][:n], w.pebble_radii)
    np.testing.assert_array_equal(m.point_data["body_id"][:n], w.pebble_body)
    body = np.asarray(w.pebble_body)
    np.testing.assert_array_equal(m.point_data["velocity"][:n, :2], np.asarray(w.velocities)[body, :2])
    np.testing.assert_array_equal(m.point_data["force"][:n, :2], np.asarray(w.forces)[body, :2])
    # walls as line cells between their end points, with their velocity
    lines = [c for c in m.cells if c.type == "line"][0].data
    assert len(lines) == nw
    walls = np.asarray(w.wall_points())
    np.testing.assert_array_equal(m.points[lines[:, 0], :2], walls[:, :2])
    np.testing.assert_array_equal(m.points[lines[:, 1], :2], walls[:, 2:])
    np.testing.assert_array_equal(m.point_data["velocity"][lines[0, 0], :2], [1e-3, 0.0])
    assert sum(len(c.data) for c in m.cells if c.type == "vertex") == n


def test_recorder_writes_a_time_collection(tmp_path):
    w = small_world()
    rec = w.record_vtk(tmp_path / "vtk", every=300)
    w.run(1000, progress=False, chunk=250)
    entries = export.read_pvd(tmp_path / "vtk" / "dem.pvd")
    steps = [int(f.rsplit("_", 1)[1].split(".")[0]) for _, f in entries]
    assert steps == [0, 300, 600, 900]
    times = [t for t, _ in entries]
    assert times == pytest.approx([s * w.dt for s in steps], rel=1e-12)
    last = meshio.read(entries[-1][1])
    assert len(last.points) == w.n_pebbles + 2 * w.n_walls
    # a recorder on the same folder (a resumed run) keeps the snapshots it has
    again = export.VTKRecorder(tmp_path / "vtk", every=300)
    assert len(again.entries) == 4 and again.last == 3
    with pytest.raises(ValueError, match="interval"):
        export.VTKRecorder(tmp_path / "x", every=0)
    assert rec is w.vtk


def test_clump_csv_round_trip_and_json_mass_properties(tmp_path):
    from clumpcore import synthetic as sy

    g = cc.grains_from_mask(sy.rasterize(sy.rounded_polygon(5, 1, 0.3), 160) > 0).grains[0]
    c = cc.make_clump(g, measure_self=False)
    export.clump_to_csv(c, tmp_path / "c.csv")
    np.testing.assert_array_equal(export.read_circles_csv(tmp_path / "c.csv"), c.circles)
    export.clump_to_json(c, tmp_path / "c.json", d_mm=2.0, density=2650, thickness_mm=1.0)
    doc = json.loads((tmp_path / "c.json").read_text())
    # independent check: the same clump as a DEM body gets its mass and inertia from the union
    w = dem.World()
    circles = np.asarray(doc["circles"])
    w.add_clump(circles, 0.0, 0.0, 0.0)
    assert doc["mass_kg"] == pytest.approx(float(w.masses[0]), rel=1e-9)
    assert doc["inertia_kg_m2"] == pytest.approx(float(w.inertias[0]), rel=1e-6)
    # a sum over the member discs double-counts the overlaps
    naive = (np.pi * circles[:, 2] ** 2).sum() * 1e-3 * 2650
    assert naive > 1.05 * doc["mass_kg"]


def test_world_json_and_csv(tmp_path):
    w = small_world()
    w.step(10)
    export.world_to_json(w, tmp_path / "w.json")
    export.world_to_csv(w, tmp_path / "w.csv")
    doc = json.loads((tmp_path / "w.json").read_text())
    assert len(doc["bodies"]) == w.n_bodies and len(doc["walls"]) == w.n_walls
    assert doc["bodies"][1]["mass"] == float(w.masses[1])
    assert len(doc["bodies"][1]["pebbles"]) == 2
    rows = (tmp_path / "w.csv").read_text().splitlines()
    assert rows[0] == "body,x,y,r" and len(rows) == 1 + w.n_pebbles


def test_shear_test_writes_vtk_snapshots(tmp_path):
    from clumpcore.shear import ShearConfig, run_test

    cfg = ShearConfig(preset="GB", scale=0.08, vtk_every=20000, shear_fraction=0.02, box_grains=0.0)
    ds = run_test(cfg, out=str(tmp_path / "t"), progress=False)
    entries = export.read_pvd(tmp_path / "t" / "vtk" / "shear.pvd")
    assert len(entries) >= 3
    steps = [int(f.rsplit("_", 1)[1].split(".")[0]) for _, f in entries]
    assert steps == sorted(steps) and steps[-1] <= ds.world.steps_done
    m = meshio.read(entries[-1][1])
    assert len(m.points) == ds.world.n_pebbles + 2 * ds.world.n_walls
    with pytest.raises(ValueError, match="vtk_every"):
        ShearConfig(vtk_every=-1)
