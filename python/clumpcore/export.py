"""Exports: VTK snapshots for ParaView, and clumps, specimens and scenes as CSV / JSON.

VTK (XML UnstructuredGrid, ASCII, readable by ParaView, the vtk package and meshio): one ``.vtu``
per snapshot holding the pebbles as points (a VTK_VERTEX cell each) followed by the two end
points of every wall (a VTK_LINE cell each), with point data ``radius`` (m; 0 on wall points),
``body_id`` (-1 on wall points), ``velocity`` and ``force`` (of the pebble's body; the wall's
velocity and force on wall points; 3 components, z = 0), and cell data ``kind`` (0 pebble,
1 wall) and ``wall_id``. A ``.pvd`` collection lists the snapshots with their physical time.
Lengths in m, SI throughout (the DEM's units).

CSV / JSON (the CLUMP toolbox convention, per circle x, y, r): ``clump_to_csv`` writes one clump's
circles (in units of its grain's d), ``specimen_to_csv`` / ``world_to_csv`` every circle with its
particle / body id, and ``*_to_json`` the same with each body's mass properties (exact union:
area, mass, centre of mass, polar moment), which DEM codes that sum member spheres double-count.
"""
from __future__ import annotations

import csv
import io
import json
import os
from xml.sax.saxutils import quoteattr

import numpy as np

from ._io import atomic_output

__all__ = ["to_pfc", "read_pfc", "union_moments", "to_yade", "to_liggghts", "specimen_templates", "read_dump", "write_vtu", "VTKRecorder", "read_pvd", "clump_to_csv", "clump_to_json", "specimen_to_csv", "to_lammps",
           "lammps_molecule", "read_lammps_molecule", "read_lammps_bodies_dump",
           "specimen_to_json", "world_to_csv", "world_to_json", "read_circles_csv"]


def _write_text(path, text: str) -> None:
    with atomic_output(os.fspath(path)) as tmp:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)


# ---------------------------------------------------------------------------------------- VTK
def _data_array(name: str, a: np.ndarray, kind: str, comps: int = 1) -> str:
    fmt = {"Float64": "%.17g", "Int32": "%d", "UInt8": "%d", "Int64": "%d"}[kind]
    flat = np.asarray(a).ravel()
    body = " ".join(fmt % v for v in flat)
    nc = f' NumberOfComponents="{comps}"' if comps > 1 else ""
    return f'<DataArray type="{kind}" Name={quoteattr(name)}{nc} format="ascii">{body}</DataArray>'


def _snapshot(world) -> dict:
    """Arrays of one VTK snapshot of a World: points, point data, cells."""
    pos = np.asarray(world.pebble_positions, float)
    rad = np.asarray(world.pebble_radii, float)
    body = np.asarray(world.pebble_body, np.int64)
    vel = np.asarray(world.velocities, float)[body] if len(body) else np.zeros((0, 3))
    frc = np.asarray(world.forces, float)[body] if len(body) else np.zeros((0, 3))
    walls = np.asarray(world.wall_points(), float).reshape(-1, 4)
    wf = np.asarray(world.wall_forces(), float).reshape(-1, 2)
    moved_v = np.asarray(world.wall_velocities(), float).reshape(-1, 2)
    n, m = len(pos), len(walls)
    pts = np.zeros((n + 2 * m, 3))
    pts[:n, :2] = pos
    pts[n::2, :2], pts[n + 1::2, :2] = walls[:, :2], walls[:, 2:]
    v3 = np.zeros((n + 2 * m, 3))
    f3 = np.zeros((n + 2 * m, 3))
    v3[:n, :2], f3[:n, :2] = vel[:, :2], frc[:, :2]
    v3[n:, :2] = np.repeat(moved_v, 2, axis=0)
    f3[n:, :2] = np.repeat(wf, 2, axis=0)
    radius = np.concatenate([rad, np.zeros(2 * m)])
    body_id = np.concatenate([body, -np.ones(2 * m, np.int64)])
    conn = np.concatenate([np.arange(n), n + np.arange(2 * m)])
    offsets = np.concatenate([np.arange(1, n + 1), n + 2 * np.arange(1, m + 1)])
    types = np.concatenate([np.full(n, 1, np.uint8), np.full(m, 3, np.uint8)])   # VTK_VERTEX, VTK_LINE
    kind = np.concatenate([np.zeros(n, np.int32), np.ones(m, np.int32)])
    wall_id = np.concatenate([-np.ones(n, np.int32), np.arange(m, dtype=np.int32)])
    return {"points": pts, "radius": radius, "body_id": body_id, "velocity": v3, "force": f3,
            "connectivity": conn, "offsets": offsets, "types": types, "kind": kind, "wall_id": wall_id}


def write_vtu(world, path) -> None:
    """One snapshot of ``world`` as a VTK XML UnstructuredGrid (ASCII), written atomically."""
    s = _snapshot(world)
    npts, ncells = len(s["points"]), len(s["types"])
    parts = ['<?xml version="1.0"?>',
             '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">',
             "<UnstructuredGrid>", f'<Piece NumberOfPoints="{npts}" NumberOfCells="{ncells}">',
             "<Points>", _data_array("Points", s["points"], "Float64", 3), "</Points>",
             '<PointData Scalars="radius" Vectors="velocity">',
             _data_array("radius", s["radius"], "Float64"),
             _data_array("body_id", s["body_id"], "Int64"),
             _data_array("velocity", s["velocity"], "Float64", 3),
             _data_array("force", s["force"], "Float64", 3), "</PointData>",
             '<CellData Scalars="kind">', _data_array("kind", s["kind"], "Int32"),
             _data_array("wall_id", s["wall_id"], "Int32"), "</CellData>",
             "<Cells>", _data_array("connectivity", s["connectivity"], "Int64"),
             _data_array("offsets", s["offsets"], "Int64"), _data_array("types", s["types"], "UInt8"),
             "</Cells>", "</Piece>", "</UnstructuredGrid>", "</VTKFile>", ""]
    _write_text(path, "\n".join(parts))


class VTKRecorder:
    """Snapshots of a World into ``folder``: ``<prefix>_<step>.vtu`` and ``<prefix>.pvd`` (the
    collection, with each snapshot's physical time), rewritten after each snapshot so that a run
    stopped half way still opens in ParaView. ``every``: steps between snapshots (the owner
    calls :meth:`maybe` after each chunk of steps; a snapshot is due once a multiple of
    ``every`` has passed)."""

    def __init__(self, folder, every: int, prefix: str = "dem"):
        if not (isinstance(every, (int, np.integer)) and every >= 1):
            raise ValueError(f"VTK snapshot interval must be an integer >= 1 step, got {every!r}")
        self.folder, self.every, self.prefix = os.fspath(folder), int(every), prefix
        os.makedirs(self.folder, exist_ok=True)
        self.entries: list[tuple[float, str]] = []
        self.last = None
        pvd = os.path.join(self.folder, f"{prefix}.pvd")
        if os.path.exists(pvd):            # a resumed run carries on with the snapshots it has
            self.entries = [(t, os.path.basename(f)) for t, f in read_pvd(pvd)]
            if self.entries:
                self.last = int(self.entries[-1][1].rsplit("_", 1)[1].split(".")[0]) // self.every

    def next_due(self, step: int) -> int:
        """The step of the next snapshot at or after ``step``."""
        return -(-step // self.every) * self.every

    def clip(self, step: int, k: int) -> int:
        """``k`` steps from ``step``, shortened to end on the next snapshot step."""
        return min(k, max(1, self.next_due(step + 1) - step))

    def maybe(self, world) -> bool:
        k = int(world.steps_done) // self.every
        if self.last is not None and k <= self.last:
            return False
        self.write(world)
        self.last = k
        return True

    def write(self, world) -> str:
        name = f"{self.prefix}_{int(world.steps_done):010d}.vtu"
        write_vtu(world, os.path.join(self.folder, name))
        self.entries = [e for e in self.entries if e[1] != name] + [(float(world.time), name)]
        lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="0.1">', "<Collection>"]
        lines += [f'<DataSet timestep="{t:.17g}" group="" part="0" file={quoteattr(f)}/>' for t, f in self.entries]
        lines += ["</Collection>", "</VTKFile>", ""]
        _write_text(os.path.join(self.folder, f"{self.prefix}.pvd"), "\n".join(lines))
        return name


def read_pvd(path) -> list:
    """[(time, file path)] of a .pvd collection."""
    import xml.etree.ElementTree as ET

    root = ET.parse(os.fspath(path)).getroot()
    base = os.path.dirname(os.fspath(path))
    return [(float(d.get("timestep")), os.path.join(base, d.get("file"))) for d in root.iter("DataSet")]


# ---------------------------------------------------------------------------------------- CSV / JSON
def _write_rows(path, header, rows) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        w.writerow([repr(float(v)) if isinstance(v, (float, np.floating)) else v for v in r])
    _write_text(path, buf.getvalue())


def clump_to_csv(clump, path) -> None:
    """One clump's circles x, y, r in units of its grain's equal-area diameter d."""
    _write_rows(path, ["x", "y", "r"], np.asarray(clump.circles, float))


def _mass_props(area_m2, polar_m4, com, density, t):
    return {"area_m2": float(area_m2), "mass_kg": float(density * area_m2 * t), "com_m": [float(c) for c in com],
            "inertia_kg_m2": float(density * polar_m4 * t)}


def clump_to_json(clump, path, d_mm: float = 1.0, density: float = 2650.0, thickness_mm: float = 1.0) -> None:
    """One clump at size ``d_mm``: circles (m) about its centre of mass, and its mass properties
    from the exact union (area, mass, centre of mass, polar moment) for ``density`` and the
    out-of-plane ``thickness_mm``."""
    k = d_mm * 1e-3
    c = np.asarray(clump.circles, float) * [k, k, k]
    com = np.asarray(clump.centroid, float) * k
    doc = {"format": "clumpcore-clump", "units": "SI", "d_m": k, "thickness_m": thickness_mm * 1e-3,
           "density": density, "circles": (c - [com[0], com[1], 0]).tolist(),
           **_mass_props(clump.clump_area * k * k, clump.polar * k ** 4, [0.0, 0.0], density, thickness_mm * 1e-3)}
    _write_text(path, json.dumps(doc, indent=1))


def specimen_to_csv(spec, path) -> None:
    """Every circle of a specimen (mm, particle frame) with its particle id."""
    owner = np.repeat(np.arange(spec.N), np.diff(spec.offset))
    _write_rows(path, ["particle", "x_mm", "y_mm", "r_mm"],
                [(int(k), *c) for k, c in zip(owner, np.asarray(spec.circles, float))])


def specimen_to_json(spec, path, density: float = 2650.0) -> None:
    """A specimen's particles: key, size, R, S, circles (mm, particle frame) and mass properties."""
    t = spec.thickness_mm * 1e-3
    parts = []
    for k in range(spec.N):
        parts.append({"key": spec.keys[k], "d_mm": float(spec.d[k]), "R": float(spec.R[k]), "S": float(spec.S[k]),
                      "circles_mm": spec.circles[spec.offset[k]:spec.offset[k + 1]].tolist(),
                      **_mass_props(spec.area[k] * 1e-6, spec.polar[k] * 1e-12, [0.0, 0.0], density, t)})
    doc = {"format": "clumpcore-specimen", "thickness_mm": spec.thickness_mm, "density": density, "particles": parts}
    _write_text(path, json.dumps(doc))


def world_to_csv(world, path) -> None:
    """Every pebble of a World in the world frame (m) with its body id."""
    pos = np.asarray(world.pebble_positions, float)
    rad = np.asarray(world.pebble_radii, float)
    body = np.asarray(world.pebble_body)
    _write_rows(path, ["body", "x", "y", "r"], [(int(b), p[0], p[1], r) for b, p, r in zip(body, pos, rad)])


def world_to_json(world, path) -> None:
    """A World's bodies (pose, velocity, mass, inertia, pebbles in the body frame), walls and
    parameters (SI). Mass and inertia are the engine's (exact union; density-scaled bodies
    included), not sums over pebbles."""
    pos = np.asarray(world.positions, float)
    vel = np.asarray(world.velocities, float)
    body = np.asarray(world.pebble_body)
    local = np.asarray(world.pebble_local, float)
    rad = np.asarray(world.pebble_radii, float)
    m, inertia = np.asarray(world.masses, float), np.asarray(world.inertias, float)
    first = np.searchsorted(body, np.arange(world.n_bodies + 1))
    bodies = [{"x": pos[b, :2].tolist(), "theta": float(pos[b, 2]), "v": vel[b].tolist(), "mass": float(m[b]),
               "inertia": float(inertia[b]),
               "pebbles": np.column_stack([local[first[b]:first[b + 1]], rad[first[b]:first[b + 1]]]).tolist()}
              for b in range(world.n_bodies)]
    p = world.params
    doc = {"format": "clumpcore-scene", "units": "SI", "time": float(world.time), "step": int(world.steps_done),
           "dt": float(world.dt), "thickness": p.thickness, "gravity": list(p.gravity),
           "materials": {k: {f: getattr(world.material(k), f) for f in ("modulus", "kappa", "friction", "beta_n", "beta_s")}
                         for k in ("particle", "wall")},
           "walls": np.asarray(world.wall_points(), float).tolist(), "bodies": bodies}
    _write_text(path, json.dumps(doc))


def read_circles_csv(path) -> np.ndarray:
    """Circles x, y, r back from ``clump_to_csv`` (the round trip)."""
    with open(os.fspath(path), newline="") as f:
        rows = list(csv.reader(f))
    if not rows or [h.strip() for h in rows[0]] != ["x", "y", "r"]:
        raise ValueError(f"{path}: not a circle CSV (header x, y, r)")
    return np.array([[float(v) for v in r] for r in rows[1:]], float).reshape(-1, 3)


# ---------------------------------------------------------------------------------------- LAMMPS
def _num(x) -> str:
    return repr(float(x))


def lammps_molecule(circles_m, mass: float, inertia_zz: float, path, comment: str = "clumpcore clump") -> None:
    """A LAMMPS molecule template of one clump: circles (x, y, r in m, about the centre of mass)
    as spheres, with the header lines ``mass``, ``com`` and ``inertia`` giving the exact-union
    values (LAMMPS would otherwise sum the member spheres and count their overlaps twice). In 2-D
    only Izz acts; Ixx = Iyy = Izz/2 (a plate's, for a disc exactly) keep the tensor valid."""
    c = np.asarray(circles_m, float).reshape(-1, 3)
    lines = [f"# {comment}", "", f"{len(c)} atoms", f"mass {_num(mass)}", "com 0 0 0",
             f"inertia {_num(inertia_zz / 2)} {_num(inertia_zz / 2)} {_num(inertia_zz)} 0 0 0", "", "Coords", ""]
    lines += [f"{i + 1} {_num(x)} {_num(y)} 0" for i, (x, y, _) in enumerate(c)]
    lines += ["", "Types", ""] + [f"{i + 1} 1" for i in range(len(c))]
    lines += ["", "Diameters", ""] + [f"{i + 1} {_num(2 * r)}" for i, (_, _, r) in enumerate(c)]
    share = _shares(c[:, :2], c[:, 2], mass)      # per-sphere masses: the body's, centred on its COM
    lines += ["", "Masses", ""] + [f"{i + 1} {_num(m)}" for i, m in enumerate(share)]
    _write_text(path, "\n".join(lines) + "\n")


def read_lammps_molecule(path) -> dict:
    """circles (x, y, r), mass, com and inertia back from :func:`lammps_molecule` (round trip)."""
    with open(os.fspath(path)) as f:
        text = f.read().splitlines()
    out, sec, coords, diam = {}, None, {}, {}
    for line in text:
        s = line.split("#")[0].strip()
        if not s:
            continue
        w = s.split()
        if w[0] in ("Coords", "Types", "Diameters", "Masses"):
            sec = w[0]
            continue
        if sec is None:
            if len(w) == 2 and w[1] == "atoms":
                out["atoms"] = int(w[0])
            elif w[0] in ("mass", "com", "inertia"):
                vals = [float(v) for v in w[1:]]
                out[w[0]] = vals[0] if w[0] == "mass" else vals
        elif sec == "Coords":
            coords[int(w[0])] = (float(w[1]), float(w[2]))
        elif sec == "Diameters":
            diam[int(w[0])] = float(w[1])
    ids = sorted(coords)
    out["circles"] = np.array([[coords[i][0], coords[i][1], diam[i] / 2] for i in ids])
    return out


def _shares(local: np.ndarray, r: np.ndarray, mass: float) -> np.ndarray:
    """Masses of a body's spheres: area shares corrected (least norm) so that they sum to
    ``mass`` and their centre lies at the body's centre of mass (the origin of ``local``)."""
    m0 = r ** 2 / (r ** 2).sum() * mass
    if len(r) == 1:
        return m0
    A = np.vstack([np.ones(len(r)), local[:, 0], local[:, 1]])
    b = np.array([mass, 0.0, 0.0])
    lam = np.linalg.lstsq(A @ A.T, b - A @ m0, rcond=None)[0]
    m = m0 + A.T @ lam
    if np.any(m <= 0):         # a lopsided clump: keep the shares (the weight still sums right)
        return m0
    return m


def _scene(world, who: str):
    """The arrays an exporter needs from a World (pebbles, bodies) and its walls as axis-aligned
    planes [(axis 0: x = value, 1: y = value, value)], refusing moving or slanted walls."""
    from types import SimpleNamespace

    world.step(0)
    sc = SimpleNamespace(pts=np.asarray(world.pebble_positions, float), rad=np.asarray(world.pebble_radii, float),
                         body=np.asarray(world.pebble_body), local=np.asarray(world.pebble_local, float),
                         pos=np.asarray(world.positions, float), vel=np.asarray(world.velocities, float),
                         mass=np.asarray(world.masses, float), inertia=np.asarray(world.inertias, float),
                         walls=np.asarray(world.wall_points(), float).reshape(-1, 4), planes=[])
    wv = np.asarray(world.wall_velocities(), float).reshape(-1, 2)
    for k, (x0, y0, x1, y1) in enumerate(sc.walls):
        if np.any(wv[k] != 0):
            raise ValueError(f"{who} export: wall {k} moves; only fixed walls are exported")
        if x0 == x1:
            sc.planes.append((0, float(x0)))
        elif y0 == y1:
            sc.planes.append((1, float(y0)))
        else:
            raise ValueError(f"{who} export: wall {k} is neither horizontal nor vertical; "
                             "only axis-aligned walls (a box) are exported")
    return sc


def write_rigid_infile(path, bodies, mass, pos, vel, inertia) -> None:
    """``fix rigid/small ... infile`` lines for the given body indices (molecule ID = index + 1):
    our exact-union mass, centre of mass, inertia (Ixx = Iyy = Izz/2) and velocities."""
    bodies = list(bodies)
    inf = ["# clumpcore: exact-union mass, centre of mass and inertia per body (molecule ID)", f"{len(bodies)}"]
    for b in bodies:
        izz = inertia[b]
        inf.append(" ".join([str(b + 1), _num(mass[b]), _num(pos[b, 0]), _num(pos[b, 1]), "0",
                             _num(izz / 2), _num(izz / 2), _num(izz), "0", "0", "0",
                             _num(vel[b, 0]), _num(vel[b, 1]), "0", "0", "0", _num(izz * vel[b, 2]), "0", "0", "0"]))
    _write_text(path, "\n".join(inf) + "\n")


def to_lammps(world, folder, steps: int = 0, thermo: int = 1000) -> dict:
    """A World as a LAMMPS run: ``clumps.data`` (every pebble a sphere, molecule = its body),
    ``bodies.infile`` (each body's exact-union mass, centre of mass and inertia, given to
    ``fix rigid/small ... infile`` so that LAMMPS does not sum the pebbles), one molecule
    template per body (``mol/body_<k>.txt``) and ``in.clumpcore``: 2-D, gran/hooke/history,
    fix rigid/small, enforce2d, gravity, the box as wall/gran planes, the same time step, and a
    ``compute rigid/local`` dump of every body (``bodies.dump``) at the first and last step.

    Mapping (stated because LAMMPS's model is not ours): LAMMPS has one kn per pair style, we
    have kn = E*·t·2 r_min/(r1+r2) per pebble pair: kn = E*·t (equal radii) is used; walls 2·E*_w·t;
    kt = kn/κ; LAMMPS's dashpots are m_eff·γ·v with one γ, so γn = 2βn·sqrt(kn/m_eff) for two
    median bodies (m_eff = m/2; walls: m) and γt likewise. Walls must be fixed, horizontal or
    vertical segments (an add_box); other walls are refused with their index."""
    folder = os.fspath(folder)
    os.makedirs(os.path.join(folder, "mol"), exist_ok=True)
    sc = _scene(world, "LAMMPS")
    pts, rad, body, local, pos, vel = sc.pts, sc.rad, sc.body, sc.local, sc.pos, sc.vel
    mass, inertia, walls = sc.mass, sc.inertia, sc.walls
    xplanes = {v for axis, v in sc.planes if axis == 0}
    yplanes = {v for axis, v in sc.planes if axis == 1}
    if not xplanes and not yplanes:
        raise ValueError("LAMMPS export: the scene has no walls")
    t = world.params.thickness
    mp, mw = world.material("particle"), world.material("wall")
    m_med = float(np.median(mass))
    kn, knw = mp.modulus * t, 2 * mw.modulus * t
    kt, ktw = kn / mp.kappa, knw / mw.kappa
    gn, gt = 2 * mp.beta_n * np.sqrt(kn / (m_med / 2)), 2 * mp.beta_s * np.sqrt(kt / (m_med / 2))
    gnw, gtw = 2 * mw.beta_n * np.sqrt(knw / m_med), 2 * mw.beta_s * np.sqrt(ktw / m_med)
    reach = float(np.max(np.hypot(*(pts - pos[body, :2]).T) + rad))
    lo = np.minimum(pts.min(0), walls.reshape(-1, 2).min(0)) - 2 * reach
    hi = np.maximum(pts.max(0), walls.reshape(-1, 2).max(0)) + 2 * reach
    skin = world.skin_used        # the skin the engine uses (chosen at the step(0) of _scene)
    data = ["clumpcore scene", "", f"{len(rad)} atoms", "1 atom types", "0 bonds", "1 bond types", "",
            f"{_num(lo[0])} {_num(hi[0])} xlo xhi", f"{_num(lo[1])} {_num(hi[1])} ylo yhi",
            f"{_num(-t / 2)} {_num(t / 2)} zlo zhi", "", "Masses", "", "1 1.0", "", "Atoms # hybrid", ""]
    # hybrid sphere bond: id type x y z diameter density molecule; the density gives each sphere a
    # mass (pair damping uses the rigid body's, from the infile)
    dens = world.density * t
    data += [f"{i + 1} 1 {_num(pts[i, 0])} {_num(pts[i, 1])} 0 {_num(2 * rad[i])} {_num(dens)} {body[i] + 1}"
             for i in range(len(rad))]
    _write_text(os.path.join(folder, "clumps.data"), "\n".join(data) + "\n")
    write_rigid_infile(os.path.join(folder, "bodies.infile"), range(world.n_bodies), mass, pos, vel, inertia)
    first = np.searchsorted(body, np.arange(world.n_bodies + 1))
    # per-sphere masses that sum to each body's mass with their centre at its centre of mass, so
    # that LAMMPS's per-atom gravity gives the right weight and no torque
    atom_mass = np.concatenate([_shares(local[first[b]:first[b + 1]], rad[first[b]:first[b + 1]], mass[b])
                                for b in range(world.n_bodies)])
    _write_text(os.path.join(folder, "masses.atoms"),
                f"# atom-ID mass (kg)\n{len(atom_mass)}\n" + "\n".join(f"{i + 1} {_num(m)}" for i, m in enumerate(atom_mass)) + "\n")
    for b in range(world.n_bodies):
        circ = np.column_stack([local[first[b]:first[b + 1]], rad[first[b]:first[b + 1]]])
        lammps_molecule(circ, mass[b], inertia[b], os.path.join(folder, "mol", f"body_{b + 1}.txt"),
                        comment=f"clumpcore body {b}")
    xs, ys = sorted(xplanes), sorted(yplanes)
    wall_fixes = []
    if xs:
        wall_fixes.append(f"fix xwalls all wall/gran hooke/history {_num(knw)} {_num(ktw)} {_num(gnw)} {_num(gtw)} "
                          f"{_num(mw.friction)} 1 xplane {_num(xs[0])} {_num(xs[-1]) if len(xs) > 1 else 'NULL'}")
    if ys:
        wall_fixes.append(f"fix ywalls all wall/gran hooke/history {_num(knw)} {_num(ktw)} {_num(gnw)} {_num(gtw)} "
                          f"{_num(mw.friction)} 1 yplane {_num(ys[0])} {_num(ys[-1]) if len(ys) > 1 else 'NULL'}")
    g = world.params.gravity
    gmag = float(np.hypot(*g))
    deck = [
        "# clumpcore scene for LAMMPS (written by clumpcore.export.to_lammps)",
        "units si", "dimension 2", "atom_style hybrid sphere bond", "boundary f f p", "atom_modify map array",
        f"comm_modify vel yes cutoff {_num(2.5 * reach)}", "newton off", "read_data clumps.data",
        "variable m atomfile masses.atoms", "set group all mass v_m",
        f"neighbor {_num(skin)} bin", "neigh_modify delay 0 every 1 check yes exclude molecule/intra all",
        f"pair_style gran/hooke/history {_num(kn)} {_num(kt)} {_num(gn)} {_num(gt)} {_num(mp.friction)} 1",
        "pair_coeff * *", *wall_fixes,
        (f"fix grav all gravity {_num(gmag)} vector {_num(g[0] / gmag)} {_num(g[1] / gmag)} 0" if gmag > 0 else ""),
        "fix bodies all rigid/small molecule infile bodies.infile", "fix 2d all enforce2d",
        f"timestep {_num(world.dt)}",
        "compute rb all rigid/local bodies mol mass x y vx vy inertiax inertiay inertiaz",
        f"dump rbd all local {max(1, int(steps))} bodies.dump c_rb[1] c_rb[2] c_rb[3] c_rb[4] c_rb[5] c_rb[6] c_rb[7] c_rb[8] c_rb[9]",
        "dump_modify rbd format float %.17g",
        "thermo_style custom step time", f"thermo {max(1, int(thermo))}", f"run {int(steps)}", ""]
    _write_text(os.path.join(folder, "in.clumpcore"), "\n".join(line for line in deck if line != "") + "\n")
    return {"folder": folder, "bodies": world.n_bodies, "pebbles": world.n_pebbles, "kn": kn, "kn_wall": knw,
            "gamma_n": gn, "gamma_n_wall": gnw, "steps": int(steps)}


def read_lammps_bodies_dump(path) -> list:
    """[{step, rows}] from the ``compute rigid/local`` dump of :func:`to_lammps`: each row the
    body's molecule ID (our body index + 1), mass, x, y, vx, vy and principal inertias, by ID."""
    return [{"step": f["step"], "rows": f["rows"][np.argsort(f["rows"][:, 0])] if len(f["rows"]) else f["rows"]}
            for f in read_dump(path)]


# ---- YADE -------------------------------------------------------------------------------------

_YADE_SCRIPT = '''\
# clumpcore scene for YADE (written by clumpcore.export.to_yade); run in this folder:
#   yade -n -x yade_scene.py
# Every clump is built from its pebbles with appendClumped; each pebble has its own material,
# of the same contact parameters, whose density gives it its share of the body's exact-union
# mass (the shares sum to that mass and centre on its centre of mass), so YADE's clump has our
# mass and centre of mass; the inertia about z is then set to the exact-union value. 2-D: the
# clumps' z translation and x, y rotations are blocked.
import csv, json, math, os
from yade import utils
here = os.getcwd()      # yade runs scripts with its own __file__
with open(os.path.join(here, "yade_params.json")) as f:
    P = json.load(f)
wall_mat = O.materials.append(ViscElMat(kn=P["kn_wall_mat"], ks=P["ks_wall_mat"], cn=P["cn_wall_mat"],
                                        cs=P["cs_wall_mat"], frictionAngle=math.atan(P["mu_wall"]), density=1000))
pebbles = {}
with open(os.path.join(here, "yade_pebbles.csv")) as f:
    for row in csv.DictReader(f):
        pebbles.setdefault(int(row["body"]), []).append(row)
with open(os.path.join(here, "yade_bodies.csv")) as f:
    bodies = list(csv.DictReader(f))
ids = []
for row in bodies:
    b = int(row["body"])
    members = []
    for p in pebbles[b]:
        r, m = float(p["r"]), float(p["mass"])
        mat = O.materials.append(ViscElMat(kn=P["kn_mat"], ks=P["ks_mat"], cn=P["cn_mat"], cs=P["cs_mat"],
                                           frictionAngle=math.atan(P["mu"]), density=m / (4 / 3 * math.pi * r ** 3)))
        members.append(utils.sphere((float(p["x"]), float(p["y"]), 0), r, material=mat))
    if len(members) == 1:
        cid = O.bodies.append(members[0])
    else:
        cid, _ = O.bodies.appendClumped(members)
    c = O.bodies[cid]
    # the exact-union inertia about z on the local axis that is (anti)parallel to z
    R = c.state.ori.toRotationMatrix()
    k = max(range(3), key=lambda i: abs(R[2, i]))
    izz = float(row["inertia"])
    c.state.inertia = Vector3(*[izz if i == k else izz / 2 for i in range(3)])
    c.state.mass = float(row["mass"])
    c.state.vel = Vector3(float(row["vx"]), float(row["vy"]), 0)
    c.state.angVel = Vector3(0, 0, float(row["w"]))
    c.state.blockedDOFs = "zXY"
    ids.append((b, cid))
for axis, pos, sense in P["walls"]:
    O.bodies.append(utils.wall(pos, axis=axis, sense=sense, material=wall_mat))
O.engines = [ForceResetter(),
             InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()], verletDist=P["skin"]),
             InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()],
                             [Ip2_ViscElMat_ViscElMat_ViscElPhys()], [Law2_ScGeom_ViscElPhys_Basic()]),
             NewtonIntegrator(gravity=tuple(P["gravity"]) + (0,), damping=0.0)]
O.dt = P["dt"]


def report(name):
    out = []
    for b, cid in ids:
        s = O.bodies[cid].state
        R = s.ori.toRotationMatrix()
        I = [[sum(R[i, k] * s.inertia[k] * R[j, k] for k in range(3)) for j in range(3)] for i in range(3)]
        out.append({"body": b, "mass": s.mass, "x": s.pos[0], "y": s.pos[1], "z": s.pos[2],
                    "vx": s.vel[0], "vy": s.vel[1], "izz": I[2][2]})
    with open(os.path.join(here, name), "w") as f:
        json.dump({"step": O.iter, "time": O.time, "bodies": out}, f)


report("yade_start.json")
O.run(P["steps"], True)
report("yade_end.json")
'''


def to_yade(world, folder, steps: int = 0) -> dict:
    """A World as a YADE script (``yade_scene.py``, with ``yade_bodies.csv``,
    ``yade_pebbles.csv`` and ``yade_params.json`` beside it): the clumps with our exact-union
    mass, centre of mass and inertia, 2-D by blocked DOFs, the box walls as YADE walls, gravity
    and our time step; it runs ``steps`` steps and writes each body's mass, position, velocity
    and inertia about z at the start and the end (``yade_start.json``, ``yade_end.json``).

    Mapping (YADE's model is not ours): the linear viscoelastic law (ViscElMat) combines the
    two materials of a contact in series, so the particle material gets kn = 2·E*·t (two equal
    pebbles: E*·t, ours for equal radii), ks = kn/κ, and dashpots cn = 2 · 2βn·sqrt(m_eff·kn/2)
    for two median bodies (m_eff = m/2); a wall contact cannot be stiffer than the particle
    material alone, so the wall material is 1000x stiffer and a wall contact gets about 2·E*·t
    (ours: 2·E*_w·t). Walls must be fixed, horizontal or vertical (an add_box); other walls
    are refused with their index."""
    folder = os.fspath(folder)
    os.makedirs(folder, exist_ok=True)
    sc = _scene(world, "YADE")
    pts, rad, body, local, pos, vel, mass, inertia = sc.pts, sc.rad, sc.body, sc.local, sc.pos, sc.vel, sc.mass, sc.inertia
    centre = pts.mean(axis=0) if len(pts) else np.zeros(2)
    # a YADE wall pushes towards its sense: the side the bodies are on
    planes = [[axis, v, 1 if centre[axis] > v else -1] for axis, v in sc.planes]
    t = world.params.thickness
    mp, mw = world.material("particle"), world.material("wall")
    m_med = float(np.median(mass))
    kn = mp.modulus * t
    c_n = 2 * mp.beta_n * np.sqrt(m_med / 2 * kn)
    c_s = 2 * mp.beta_s * np.sqrt(m_med / 2 * kn / mp.kappa)
    skin = world.skin_used        # the skin the engine uses (chosen at the step(0) of _scene)
    params = {"kn_mat": 2 * kn, "ks_mat": 2 * kn / mp.kappa, "cn_mat": 2 * c_n, "cs_mat": 2 * c_s,
              "kn_wall_mat": 2000 * kn, "ks_wall_mat": 2000 * kn / mw.kappa, "cn_wall_mat": 2000 * c_n,
              "cs_wall_mat": 2000 * c_s, "mu": mp.friction, "mu_wall": mw.friction, "walls": planes,
              "gravity": [float(v) for v in world.params.gravity], "dt": float(world.dt), "skin": skin,
              "steps": int(steps)}
    _write_text(os.path.join(folder, "yade_params.json"), json.dumps(params, indent=1) + "\n")
    first = np.searchsorted(body, np.arange(world.n_bodies + 1))
    share = np.concatenate([_shares(local[first[b]:first[b + 1]], rad[first[b]:first[b + 1]], mass[b])
                            for b in range(world.n_bodies)])
    _write_rows(os.path.join(folder, "yade_pebbles.csv"), ["body", "x", "y", "r", "mass"],
                [(int(body[i]), _num(pts[i, 0]), _num(pts[i, 1]), _num(rad[i]), _num(share[i]))
                 for i in range(len(rad))])
    _write_rows(os.path.join(folder, "yade_bodies.csv"), ["body", "mass", "x", "y", "inertia", "vx", "vy", "w"],
                [(b, _num(mass[b]), _num(pos[b, 0]), _num(pos[b, 1]), _num(inertia[b]), _num(vel[b, 0]),
                  _num(vel[b, 1]), _num(vel[b, 2])) for b in range(world.n_bodies)])
    _write_text(os.path.join(folder, "yade_scene.py"), _YADE_SCRIPT)
    return {"folder": folder, "bodies": world.n_bodies, "pebbles": world.n_pebbles, "steps": int(steps),
            **{k: params[k] for k in ("kn_mat", "cn_mat", "dt")}}


# ---- LIGGGHTS ---------------------------------------------------------------------------------

def _primes(n: int, above: int = 15_000_000) -> list:
    """n primes above ``above`` (LIGGGHTS wants prime seeds greater than 10,000)."""
    out, k = [], above + 1
    while len(out) < n:
        if k % 2 and all(k % d for d in range(3, int(k ** 0.5) + 1, 2)):
            out.append(k)
        k += 1
    return out


def specimen_templates(spec, density: float = 2650.0) -> list:
    """A specimen's particles as export templates: circles (m, about the centre of mass),
    exact-union mass and inertia about z for its thickness, count 1 each."""
    t = spec.thickness_mm * 1e-3
    return [{"circles": np.asarray(spec.circles[spec.offset[k]:spec.offset[k + 1]], float) * 1e-3,
             "mass": float(density * spec.area[k] * 1e-6 * t), "inertia": float(density * spec.polar[k] * 1e-12 * t),
             "count": 1} for k in range(spec.N)]


def to_liggghts(templates, folder, box, thickness: float = 1e-3, steps: int = 0, modulus: float = 5e8,
                poisson: float = 0.3, beta: float = 0.5, friction: float = 0.5, dt: float = 1e-7,
                gravity: float = 9.81, seed: int = 0, dump_every: int | None = None) -> dict:
    """Clump templates as a LIGGGHTS run (``in.liggghts`` and one ``templates/clump_<k>.multisphere``
    sphere file each): ``fix particletemplate/multisphere`` with the exact-union ``mass`` and
    ``inertia_tensor`` given (LIGGGHTS would otherwise integrate the sphere union by Monte Carlo,
    and a 3-D union of spheres is not a 2-D union of discs), the template's origin at our centre of
    mass; 2-D by the templates' fflag (no z motion) and tflag (rotation about z only); a
    ``particledistribution/discrete`` weighted by the templates' counts (as the mass fractions
    LIGGGHTS's weights are) and one ``insert/pack`` of
    their sum into the box (centres within 1 % of a body's reach of the plane z = 0, a reach inside 0 < x < L,
    0 < y < H; LIGGGHTS draws which template goes where, and
    places them itself: the mix, not the arrangement, is what LIGGGHTS takes). The run dumps each
    body's template type, mass, inertia and centre of mass (``bodies.dump``) and its spheres
    (``spheres.dump``) every ``dump_every`` steps (default: at the start and the end;
    ``read_dump`` reads them).

    ``templates``: dicts with circles (m, x y r about the centre of mass), mass (kg), inertia
    (about z, kg m²) and count (see ``specimen_templates``); a one-circle body is written as two
    coincident spheres (LIGGGHTS's multisphere needs two). Mapping: LIGGGHTS's Hooke model
    takes Young's modulus (``modulus``, our E*), a Poisson ratio and a restitution coefficient:
    e = exp(-πβ/sqrt(1-β²)) for our critical ratio β."""
    folder = os.fspath(folder)
    os.makedirs(os.path.join(folder, "templates"), exist_ok=True)
    if not templates:
        raise ValueError("LIGGGHTS export: no templates")
    L, H = (float(v) for v in box)
    if not (L > 0 and H > 0):
        raise ValueError(f"LIGGGHTS export: box must be > 0, got {box}")
    if not 0 <= beta < 1:
        raise ValueError(f"LIGGGHTS export: beta must be in [0, 1), got {beta}")
    e = float(np.exp(-np.pi * beta / np.sqrt(1 - beta ** 2)))
    reach = max(float(np.max(np.hypot(t["circles"][:, 0], t["circles"][:, 1]) + t["circles"][:, 2])) for t in templates)
    zhalf = max(2 * reach, thickness)
    seeds = _primes(len(templates) + 2, above=15_000_000 + 1000 * int(seed))
    total = sum(int(t["count"]) for t in templates)
    mass_total = sum(int(t["count"]) * float(t["mass"]) for t in templates)
    every = max(1, int(dump_every or steps or 1))
    deck = ["# clumpcore clump templates for LIGGGHTS (written by clumpcore.export.to_liggghts)",
            "atom_style granular", "atom_modify map array", "boundary f f f", "newton off",
            "communicate single vel yes", "units si",
            f"region domain block {_num(-reach)} {_num(L + reach)} {_num(-reach)} {_num(H + reach)} "
            f"{_num(-zhalf)} {_num(zhalf)} units box",
            "create_box 1 domain", f"neighbor {_num(0.1 * reach)} bin", "neigh_modify delay 0",
            f"fix m1 all property/global youngsModulus peratomtype {_num(modulus)}",
            f"fix m2 all property/global poissonsRatio peratomtype {_num(poisson)}",
            f"fix m3 all property/global coefficientRestitution peratomtypepair 1 {_num(e)}",
            f"fix m4 all property/global coefficientFriction peratomtypepair 1 {_num(friction)}",
            "fix m5 all property/global characteristicVelocity scalar 1.0",
            "pair_style gran model hooke tangential history", "pair_coeff * *", f"timestep {_num(dt)}",
            f"fix gravi all gravity {_num(gravity)} vector 0.0 -1.0 0.0"]
    dist = []
    for k, t in enumerate(templates):
        c = np.asarray(t["circles"], float).reshape(-1, 3)
        if len(c) == 1:      # a multisphere template needs two spheres: a disc is given twice
            c = np.vstack([c, c])
        _write_text(os.path.join(folder, "templates", f"clump_{k + 1}.multisphere"),
                    "\n".join(f"{_num(x)} {_num(y)} 0 {_num(r)}" for x, y, r in c) + "\n")
        izz = float(t["inertia"])
        deck.append(f"fix tpl{k + 1} all particletemplate/multisphere {seeds[k]} atom_type 1 density constant 2650 "
                    f"nspheres {len(c)} ntry 100000 spheres file templates/clump_{k + 1}.multisphere scale 1 "
                    f"type {k + 1} mass {_num(t['mass'])} inertia_tensor {_num(izz / 2)} 0 0 {_num(izz / 2)} 0 "
                    f"{_num(izz)} use_density fflag on on off tflag off off on")
        dist += [f"tpl{k + 1}", _num(int(t["count"]) * float(t["mass"]) / mass_total)]   # LIGGGHTS weighs by mass
    deck += [f"fix pdd all particledistribution/discrete {seeds[-2]} {len(templates)} {' '.join(dist)}",
             # centres within 1 % of a body's reach of the plane z = 0 (a thinner region defeats
             # LIGGGHTS's Monte Carlo region volume), and a reach inside the box
             f"region inbox block {_num(reach)} {_num(L - reach)} {_num(reach)} {_num(H - reach)} "
             f"{_num(-1e-2 * reach)} {_num(1e-2 * reach)} units box",
             f"fix ins all insert/pack seed {seeds[-1]} distributiontemplate pdd insert_every once "
             f"overlapcheck yes all_in no particles_in_region {total} region inbox",
             "fix integr all multisphere",
             "compute mt all multisphere property clumptype", "compute mm all multisphere property masstotal",
             "compute mi all multisphere property inertia", "compute mx all multisphere property xcm",
             f"dump bd all local {every} bodies.dump c_mt c_mm c_mi[1] c_mi[2] c_mi[3] c_mx[1] c_mx[2] c_mx[3]",
             'dump_modify bd format "' + " ".join(["%.17g"] * 8) + '"',
             f"dump sd all custom {every} spheres.dump id x y z radius",
             'dump_modify sd format "%d' + " %.17g" * 4 + '" sort id',
             "thermo 1000", f"run {max(1, int(steps))}", ""]
    _write_text(os.path.join(folder, "in.liggghts"), "\n".join(deck))
    return {"folder": folder, "templates": len(templates), "bodies": total, "restitution": e, "steps": int(steps)}


def read_dump(path) -> list:
    """[{step, columns, rows}] of a LAMMPS or LIGGGHTS text dump, local or per atom."""
    with open(os.fspath(path)) as f:
        lines = f.read().splitlines()
    out, i = [], 0
    while i < len(lines):
        if lines[i].startswith("ITEM: TIMESTEP"):
            step, n = int(lines[i + 1]), int(lines[i + 3])
            j = i + 4
            while not (lines[j].startswith("ITEM: ENTRIES") or lines[j].startswith("ITEM: ATOMS")):
                j += 1
            cols = lines[j].split()[2:]
            rows = np.array([[float(v) for v in lines[j + 1 + k].split()] for k in range(n)]).reshape(n, len(cols))
            out.append({"step": step, "columns": cols, "rows": rows})
            i = j + 1 + n
        else:
            i += 1
    return out


# ---- exact second moments of a union of circles ---------------------------------------------

_GL_X, _GL_W = np.polynomial.legendre.leggauss(24)


def union_moments(circles) -> dict:
    """Area, centroid and second moments of area (about the centroid) of a union of circles
    (x, y, r; any units), exactly up to round-off: the union's boundary is the set of arcs of each
    circle that no other circle covers, and Green's theorem turns the area integrals into arc
    integrals (Gauss-Legendre, 24 points per arc of at most a quarter turn: trigonometric
    polynomials of degree 4, integrated to round-off). Returns area, cx, cy, and Ixx = ∫y² dA,
    Iyy = ∫x² dA, Ixy = ∫xy dA about the centroid; Ixx + Iyy is the polar moment."""
    c = np.asarray(circles, float).reshape(-1, 3)
    s = np.zeros(6)     # ∮ x dy, ∫x, ∫y, ∫x², ∫y², ∫xy  (as boundary integrals)
    for i, (a, b, r) in enumerate(c):
        d = np.hypot(c[:, 0] - a, c[:, 1] - b)
        rj = c[:, 2]
        other = np.arange(len(c)) != i
        # inside another circle (ties: the first of identical copies stays)
        inside = other & (d + r <= rj) & ((d + r < rj) | (rj > r) | (np.arange(len(c)) < i))
        if inside.any():
            continue
        cut = np.flatnonzero(other & (d < r + rj) & (d + rj > r))    # neither apart nor inside i
        phi = np.arctan2(c[cut, 1] - b, c[cut, 0] - a)
        al = np.arccos(np.clip((d[cut] ** 2 + r * r - rj[cut] ** 2) / (2 * d[cut] * r), -1.0, 1.0))
        covered = list(zip(phi - al, phi + al))
        # the uncovered arcs: complement of the covered intervals on [0, 2π)
        iv = []
        for lo, hi in covered:
            w = hi - lo
            lo %= 2 * np.pi
            if lo + w > 2 * np.pi:
                iv += [(lo, 2 * np.pi), (0.0, lo + w - 2 * np.pi)]
            else:
                iv.append((lo, lo + w))
        iv.sort()
        free, at = [], 0.0
        for lo, hi in iv:
            if lo > at:
                free.append((at, lo))
            at = max(at, hi)
        if at < 2 * np.pi:
            free.append((at, 2 * np.pi))
        for lo, hi in free:
            n = max(1, int(np.ceil((hi - lo) / (np.pi / 2))))
            edges = np.linspace(lo, hi, n + 1)
            for t0, t1 in zip(edges[:-1], edges[1:]):
                th = 0.5 * (t1 - t0) * _GL_X + 0.5 * (t0 + t1)
                w = 0.5 * (t1 - t0) * _GL_W
                x, y = a + r * np.cos(th), b + r * np.sin(th)
                dx, dy = -r * np.sin(th), r * np.cos(th)
                s += [np.dot(w, x * dy), np.dot(w, x * x / 2 * dy), -np.dot(w, y * y / 2 * dx),
                      np.dot(w, x ** 3 / 3 * dy), -np.dot(w, y ** 3 / 3 * dx), np.dot(w, x * x * y / 2 * dy)]
    area = s[0]
    if not area > 0:
        raise ValueError("union_moments: the circles have no area")
    cx, cy = s[1] / area, s[2] / area
    return {"area": area, "cx": cx, "cy": cy, "Iyy": s[3] - area * cx * cx, "Ixx": s[4] - area * cy * cy,
            "Ixy": s[5] - area * cx * cy}


# ---- PFC2D / PFC3D -----------------------------------------------------------------------------

def _pfc_template(name: str, circles: np.ndarray, dim: int, t: float) -> tuple[list, dict]:
    """``clump template create`` lines for circles given about the body's centre of mass: the
    template's volume and inertia for unit density (PFC's convention for templates)."""
    m = union_moments(circles)
    c = np.asarray(circles, float) - [m["cx"], m["cy"], 0.0]    # about the exact centroid
    if dim == 2:     # a disc of unit thickness (PFC2D): per metre out of plane
        vol = m["area"]
        inertia = [m["Ixx"], m["Iyy"], -m["Ixy"]]
        peb = [f"{_num(r)} {_num(x)} {_num(y)}" for x, y, r in c]
    else:            # a slab of thickness t (PFC3D); pebbles are spheres in the plane z = 0
        vol = m["area"] * t
        plate = m["area"] * t ** 3 / 12
        inertia = [m["Ixx"] * t + plate, m["Iyy"] * t + plate, (m["Ixx"] + m["Iyy"]) * t,
                   -m["Ixy"] * t, 0.0, 0.0]
        peb = [f"{_num(r)} {_num(x)} {_num(y)} 0" for x, y, r in c]
    lines = [f"clump template create name '{name}' ...", f"    pebbles {len(c)} ...",
             *[f"    {p} ..." for p in peb], f"    volume {_num(vol)} ...",
             "    inertia " + " ".join(_num(v) for v in inertia) + " ...",
             "    position " + " ".join(["0"] * dim)]
    return lines, {"area": m["area"], "volume": vol, "centroid": (m["cx"], m["cy"])}


def to_pfc(source, folder, dim: int = 2, steps: int = 0, density: float = 2650.0) -> dict:
    """A World (a scene: templates, one ``clump replicate`` per body, walls, contact model,
    gravity, time step) or a list of templates (``specimen_templates``: templates only) as a PFC
    data file ``clumpcore.p2dat`` (dim 2) or ``clumpcore.p3dat`` (dim 3).

    Templates carry our exact-union volume and inertia explicitly (unit density, as PFC's
    templates assume; PFC would otherwise integrate the pebbles itself), each replicated clump
    its density so that it has our body's mass. PFC2D works per metre of thickness (a
    template's volume is its area × 1 m; mass and stiffness both per metre, so the dynamics and
    the stresses are ours); PFC3D gets the clump as a slab of our thickness t with spheres in
    the plane z = 0 (inertia tensor of the slab). 2-D inertia is written as the in-plane tensor
    (∫y², ∫x², −∫xy) whose trace is the polar moment. Contacts: PFC's linear model with the
    deformability method (``emod`` = our E*, ``kratio`` = κ*: the same kn = E*·A/L as ours),
    critical damping ratios ``dp_nratio`` / ``dp_sratio`` = βn / βs, friction; the walls' model
    for pebble-facet contacts. Walls: our segments as ``wall create vertices``.

    Not run here (no PFC on this machine): the syntax follows the PFC 6/7 command reference as
    we read it; tests parse the file back (``read_pfc``) and compare every number."""
    if dim not in (2, 3):
        raise ValueError(f"PFC export: dim must be 2 or 3, got {dim}")
    folder = os.fspath(folder)
    os.makedirs(folder, exist_ok=True)
    ext = "p2dat" if dim == 2 else "p3dat"
    out = [f"; clumpcore scene for PFC{dim}D (written by clumpcore.export.to_pfc; SI units)", "model new"]
    info = {"dim": dim, "folder": folder}
    if isinstance(source, (list, tuple)):
        temps = list(source)
        t = 1e-3
        for k, tp in enumerate(temps):
            lines, _ = _pfc_template(f"c{k}", np.asarray(tp["circles"], float), dim, t)
            out += lines
        info.update(templates=len(temps), bodies=0)
    else:
        world = source
        sc = _scene(world, "PFC")
        t = world.params.thickness
        pts, rad, body, pos = sc.pts, sc.rad, sc.body, sc.pos
        walls = sc.walls
        reach = float(np.max(np.hypot(*(pts - pos[body, :2]).T) + rad))
        lo = np.minimum(pts.min(0), walls.reshape(-1, 2).min(0)) - 2 * reach
        hi = np.maximum(pts.max(0), walls.reshape(-1, 2).max(0)) + 2 * reach
        ext_ = f"{_num(lo[0])} {_num(hi[0])} {_num(lo[1])} {_num(hi[1])}"
        if dim == 3:
            ext_ += f" {_num(-reach - t)} {_num(reach + t)}"
        mp, mw = world.material("particle"), world.material("wall")
        out += [f"model domain extent {ext_} condition destroy",
                f"contact cmat default model linear method deformability emod {_num(mp.modulus)} kratio {_num(mp.kappa)} "
                f"property fric {_num(mp.friction)} dp_nratio {_num(mp.beta_n)} dp_sratio {_num(mp.beta_s)}",
                f"contact cmat add 1 model linear method deformability emod {_num(mw.modulus)} kratio {_num(mw.kappa)} "
                f"property fric {_num(mw.friction)} dp_nratio {_num(mw.beta_n)} dp_sratio {_num(mw.beta_s)} "
                "range contact type 'pebble-facet'"]
        for k, (x0, y0, x1, y1) in enumerate(walls):
            if dim == 2:
                out.append(f"wall create id {k + 1} vertices {_num(x0)} {_num(y0)} {_num(x1)} {_num(y1)}")
            else:   # a rectangle through the slab: the segment extruded over ±(reach + t)
                z = _num(reach + t)
                out.append(f"wall create id {k + 1} vertices {_num(x0)} {_num(y0)} -{z} {_num(x1)} {_num(y1)} -{z} "
                           f"{_num(x1)} {_num(y1)} {z} {_num(x0)} {_num(y0)} -{z} {_num(x1)} {_num(y1)} {z} "
                           f"{_num(x0)} {_num(y0)} {z}")
        first = np.searchsorted(body, np.arange(world.n_bodies + 1))
        mass, vel = sc.mass, sc.vel
        for b in range(world.n_bodies):
            sl = slice(first[b], first[b + 1])
            circ = np.column_stack([pts[sl] - pos[b, :2], rad[sl]])   # world-frame offsets: angle 0
            lines, tp = _pfc_template(f"b{b}", circ, dim, t)
            out += lines
            cx, cy = pos[b, 0] + tp["centroid"][0], pos[b, 1] + tp["centroid"][1]
            rho = mass[b] / (tp["area"] * t)          # our body's density (mass floors included)
            where = f"{_num(cx)} {_num(cy)}" + (" 0" if dim == 3 else "")
            out.append(f"clump replicate name 'b{b}' id {b + 1} position {where} density {_num(rho)}")
            if np.any(vel[b] != 0):
                v = f"{_num(vel[b, 0])} {_num(vel[b, 1])}" + (" 0" if dim == 3 else "")
                w = _num(vel[b, 2]) if dim == 2 else f"0 0 {_num(vel[b, 2])}"
                out.append(f"clump attribute velocity {v} spin {w} range id {b + 1}")
        if dim == 3:   # keep the slab in its plane
            out.append("clump fix velocity-z spin-x spin-y")
        g = world.params.gravity
        out += [f"model gravity {_num(g[0])} {_num(g[1])}" + (" 0" if dim == 3 else ""),
                f"model timestep fix {_num(world.dt)}"]
        if steps:
            out.append(f"model cycle {int(steps)}")
        info.update(templates=world.n_bodies, bodies=world.n_bodies, thickness=t)
    path = os.path.join(folder, f"clumpcore.{ext}")
    _write_text(path, "\n".join(out) + "\n")
    info["path"] = path
    return info


def read_pfc(path) -> dict:
    """What ``to_pfc`` wrote, parsed back: templates {name: pebbles (n × 3 or 4: r, x, y[, z]),
    volume, inertia, position}, replicates [{name, id, position, density}], walls [{id,
    vertices}], the contact models [{emod, kratio, fric, dp_nratio, dp_sratio}], gravity,
    timestep, cycles. Continuation lines (``...``) are joined; comments (``;``) dropped."""
    with open(os.fspath(path)) as f:
        raw = [ln.split(";", 1)[0].rstrip() for ln in f]
    cmds, cur = [], ""
    for ln in raw:
        if ln.endswith("..."):
            cur += ln[:-3] + " "
            continue
        cur += ln
        if cur.strip():
            cmds.append(cur.split())
        cur = ""
    out = {"templates": {}, "replicates": [], "walls": [], "cmat": [], "gravity": None, "timestep": None,
           "cycles": 0, "attributes": []}

    def kv(words, key, n):
        i = words.index(key)
        return [float(v) for v in words[i + 1:i + 1 + n]]

    for w in cmds:
        if w[:3] == ["clump", "template", "create"]:
            name = w[w.index("name") + 1].strip("'")
            i = w.index("pebbles")
            n = int(w[i + 1])
            j = w.index("volume")
            vals = [float(v) for v in w[i + 2:j]]
            width = len(vals) // n
            if width * n != len(vals) or width not in (3, 4):
                raise ValueError(f"{path}: template {name}: {len(vals)} pebble numbers for {n} pebbles")
            k = w.index("inertia")
            p = w.index("position")
            out["templates"][name] = {"pebbles": np.array(vals).reshape(n, width), "volume": float(w[j + 1]),
                                      "inertia": [float(v) for v in w[k + 1:p]],
                                      "position": [float(v) for v in w[p + 1:]]}
        elif w[:2] == ["clump", "replicate"]:
            i, d = w.index("position"), w.index("density")
            out["replicates"].append({"name": w[w.index("name") + 1].strip("'"), "id": int(w[w.index("id") + 1]),
                                      "position": [float(v) for v in w[i + 1:d]], "density": float(w[d + 1])})
        elif w[:2] == ["clump", "attribute"]:
            i, s, r = w.index("velocity"), w.index("spin"), w.index("range")
            out["attributes"].append({"id": int(w[-1]), "velocity": [float(v) for v in w[i + 1:s]],
                                      "spin": [float(v) for v in w[s + 1:r]]})
        elif w[:2] == ["wall", "create"]:
            i = w.index("vertices")
            out["walls"].append({"id": int(w[w.index("id") + 1]), "vertices": [float(v) for v in w[i + 1:]]})
        elif w[:2] == ["contact", "cmat"]:
            out["cmat"].append({k: kv(w, k, 1)[0] for k in ("emod", "kratio", "fric", "dp_nratio", "dp_sratio")}
                               | {"range": " ".join(w[w.index("range") + 1:]) if "range" in w else ""})
        elif w[:2] == ["model", "gravity"]:
            out["gravity"] = [float(v) for v in w[2:]]
        elif w[:3] == ["model", "timestep", "fix"]:
            out["timestep"] = float(w[3])
        elif w[:2] == ["model", "cycle"]:
            out["cycles"] = int(w[2])
    return out
