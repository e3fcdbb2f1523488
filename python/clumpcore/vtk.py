"""VTK output for ParaView (XML UnstructuredGrid, ASCII; readable by ParaView, the vtk package and
meshio): one ``.vtu`` per snapshot holding the pebbles as points (a VTK_VERTEX cell each) followed
by the two end points of every wall (a VTK_LINE cell each), with point data ``radius`` (m; 0 on wall
points), ``body_id`` (-1 on wall points), ``velocity`` and ``force`` (of the pebble's body; the
wall's velocity and force on wall points; 3 components, z = 0), and cell data ``kind`` (0 pebble,
1 wall) and ``wall_id``. A ``.pvd`` collection lists the snapshots with their physical time.
Lengths in m, SI throughout (the DEM's units).

This module sits beside the DEM engine (``dem`` records snapshots while stepping); the export
command writes one snapshot of a scene through ``write_vtu``.
"""
from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from xml.sax.saxutils import quoteattr

import numpy as np

from ._io import write_text

__all__ = ["write_vtu", "VTKRecorder", "read_pvd"]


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
    write_text(path, "\n".join(parts))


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
        write_text(os.path.join(self.folder, f"{self.prefix}.pvd"), "\n".join(lines))
        return name


def read_pvd(path) -> list:
    """[(time, file path)] of a .pvd collection."""
    root = ET.parse(os.fspath(path)).getroot()
    base = os.path.dirname(os.fspath(path))
    return [(float(d.get("timestep")), os.path.join(base, d.get("file"))) for d in root.iter("DataSet")]
