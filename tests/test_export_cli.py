"""``clumpcore export FORMAT SOURCE``: every format from a checkpoint, a specimen and library
records, read back and compared with the source; bad requests get one-line errors."""
import json

import numpy as np
import pytest

import clumpcore as cc
from clumpcore import dem, export
from clumpcore.cli import main
from clumpcore.library import ClumpLibrary
from clumpcore.specimen import make_specimen, preset

pytestmark = pytest.mark.filterwarnings("ignore:the library is sparse")
MM = 1e-3


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("ex")
    lib = ClumpLibrary.build(d / "lib.h5", synthetic=40, seed=2, chunk=20, progress=False)
    psd, shape, _ = preset("IB")
    spec = make_specimen(lib, psd, shape, vessel_mm=(8, 5), porosity=0.3, seed=1)
    spec.save(d / "spec.h5")
    w = dem.World()
    w.add_box(12 * MM, 10 * MM)
    w.add_specimen(spec, 12 * MM, origin=(0.0, 0.0), gap=0.05, seed=0)
    w.step(10)
    w.save_checkpoint(d / "scene.h5")
    keys = lib.keys()[:3]
    lib.close()
    return {"dir": d, "lib": d / "lib.h5", "spec": d / "spec.h5", "scene": d / "scene.h5", "keys": keys,
            "spec_obj": spec, "world": dem.load_checkpoint(d / "scene.h5")[0]}


def run(capsys, *args):
    rc = main(["export", *map(str, args)])
    out, err = capsys.readouterr()
    return rc, (json.loads(out) if rc == 0 else None), err


def test_scene_formats(files, tmp_path, capsys):
    w = files["world"]
    w.step(0)
    for fmt in ("lammps", "yade", "pfc", "liggghts", "csv", "json", "vtk"):
        rc, info, err = run(capsys, fmt, files["scene"], "--out", tmp_path / fmt)
        assert rc == 0, err
        assert info["kind"] == "scene"
    # read back: the LAMMPS molecules, the PFC file, the CSV and the VTK carry the scene's numbers
    mol = export.read_lammps_molecule(tmp_path / "lammps" / "mol" / "body_1.txt")
    np.testing.assert_allclose(mol["mass"], w.masses[0], rtol=1e-15)
    pfc = export.read_pfc(tmp_path / "pfc" / "clumpcore.p2dat")
    assert len(pfc["replicates"]) == w.n_bodies
    rows = np.loadtxt(tmp_path / "csv" / "scene.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(rows[:, 1:3], w.pebble_positions, rtol=1e-15)
    doc = json.loads((tmp_path / "json" / "scene.json").read_text())
    assert len(doc["bodies"]) == w.n_bodies
    meshio = pytest.importorskip("meshio")
    m = meshio.read(tmp_path / "vtk" / "scene.vtu")
    np.testing.assert_allclose(m.point_data["radius"][:w.n_pebbles], w.pebble_radii, rtol=1e-12)
    lig = (tmp_path / "liggghts" / "in.liggghts").read_text()
    assert lig.count("particletemplate/multisphere") == w.n_bodies


def test_specimen_and_library_templates(files, tmp_path, capsys):
    spec = files["spec_obj"]
    for fmt in ("lammps", "pfc", "csv", "json"):
        rc, info, err = run(capsys, fmt, files["spec"], "--out", tmp_path / fmt)
        assert rc == 0, err
    # a specimen particle as a LAMMPS molecule: the exact-union mass for its thickness
    t = spec.thickness_mm * MM
    mol = export.read_lammps_molecule(tmp_path / "lammps" / "mol" / f"clump_{spec.N}.txt")
    np.testing.assert_allclose(mol["mass"], 2650 * spec.area[-1] * 1e-6 * t, rtol=1e-12)
    pfc = export.read_pfc(tmp_path / "pfc" / "clumpcore.p2dat")
    assert len(pfc["templates"]) == spec.N
    # the template's exact union of the exported circles; the specimen's stored area was taken
    # before the library quantised the circles (a relative 1e-5)
    c0 = np.asarray(spec.circles[spec.offset[0]:spec.offset[1]], float) * MM
    np.testing.assert_allclose(pfc["templates"]["c0"]["volume"], cc._core.union_properties(c0)[0], rtol=1e-12)
    np.testing.assert_allclose(pfc["templates"]["c0"]["volume"], spec.area[0] * 1e-6, rtol=1e-4)
    # library records by key, scaled to 2 mm
    keys = files["keys"]
    rc, info, err = run(capsys, "json", files["lib"], "--keys", *keys, "--d-mm", 2, "--out", tmp_path / "lib")
    assert rc == 0, err
    assert info["templates"] == 3
    doc = json.loads((tmp_path / "lib" / "clumps.json").read_text())
    assert [c["key"] for c in doc["clumps"]] == keys
    with ClumpLibrary.open(files["lib"]) as lib:
        rec = lib.get(keys[0])
    area, cx, cy, polar = cc._core.union_properties(np.asarray(rec.circles) * 2 * MM)
    np.testing.assert_allclose(doc["clumps"][0]["mass_kg"], 2650 * area * MM, rtol=1e-12)
    np.testing.assert_allclose(doc["clumps"][0]["inertia_kg_m2"], 2650 * polar * MM, rtol=1e-12)
    c = np.array(doc["clumps"][0]["circles"])
    np.testing.assert_allclose(cc._core.union_properties(c)[1:3], [0, 0], atol=1e-15)    # about the centroid
    rc, info, err = run(capsys, "pfc", files["lib"], "--window", 0, 1, 0, 1, "--out", tmp_path / "win")
    assert rc == 0, err
    assert info["templates"] == 40


def test_export_errors_name_the_problem(files, tmp_path, capsys):
    rc, _, err = run(capsys, "yade", files["spec"], "--out", tmp_path / "a")
    assert rc == 2 and "has no placements" in err
    rc, _, err = run(capsys, "pfc", files["lib"], "--out", tmp_path / "b")
    assert rc == 2 and "--keys or --window" in err
    rc, _, err = run(capsys, "liggghts", files["spec"], "--out", tmp_path / "c")
    assert rc == 2 and "--box" in err
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"not hdf5")
    rc, _, err = run(capsys, "csv", bad, "--out", tmp_path / "d")
    assert rc == 2 and "not a readable HDF5 file" in err
    rc, _, err = run(capsys, "csv", files["lib"], "--keys", "1_1_999", "--out", tmp_path / "e")
    assert rc == 2 and "1_1_999" in err
