"""Clumps, specimens and scenes as CSV / JSON (the CLUMP toolbox convention, per circle x, y, r):
``clump_to_csv`` writes one clump's circles (in units of its grain's d), ``specimen_to_csv`` /
``world_to_csv`` every circle with its particle / body id, and ``*_to_json`` the same with each
body's mass properties (exact union: area, mass, centre of mass, polar moment), which DEM codes
that sum member spheres double-count."""
from __future__ import annotations

import csv
import json
import os

import numpy as np

from .._io import write_text
from .common import mass_props, write_rows


def clump_to_csv(clump, path) -> None:
    """One clump's circles x, y, r in units of its grain's equal-area diameter d."""
    write_rows(path, ["x", "y", "r"], np.asarray(clump.circles, float))


def clump_to_json(clump, path, d_mm: float = 1.0, density: float = 2650.0, thickness_mm: float = 1.0) -> None:
    """One clump at size ``d_mm``: circles (m) about its centre of mass, and its mass properties
    from the exact union (area, mass, centre of mass, polar moment) for ``density`` and the
    out-of-plane ``thickness_mm``."""
    k = d_mm * 1e-3
    c = np.asarray(clump.circles, float) * [k, k, k]
    com = np.asarray(clump.centroid, float) * k
    doc = {"format": "clumpcore-clump", "units": "SI", "d_m": k, "thickness_m": thickness_mm * 1e-3,
           "density": density, "circles": (c - [com[0], com[1], 0]).tolist(),
           **mass_props(clump.clump_area * k * k, clump.polar * k ** 4, [0.0, 0.0], density, thickness_mm * 1e-3)}
    write_text(path, json.dumps(doc, indent=1))


def specimen_to_csv(spec, path) -> None:
    """Every circle of a specimen (mm, particle frame) with its particle id."""
    owner = np.repeat(np.arange(spec.N), np.diff(spec.offset))
    write_rows(path, ["particle", "x_mm", "y_mm", "r_mm"],
                [(int(k), *c) for k, c in zip(owner, np.asarray(spec.circles, float))])


def specimen_to_json(spec, path, density: float = 2650.0) -> None:
    """A specimen's particles: key, size, R, S, circles (mm, particle frame) and mass properties."""
    t = spec.thickness_mm * 1e-3
    parts = []
    for k in range(spec.N):
        parts.append({"key": spec.keys[k], "d_mm": float(spec.d[k]), "R": float(spec.R[k]), "S": float(spec.S[k]),
                      "circles_mm": spec.circles[spec.offset[k]:spec.offset[k + 1]].tolist(),
                      **mass_props(spec.area[k] * 1e-6, spec.polar[k] * 1e-12, [0.0, 0.0], density, t)})
    doc = {"format": "clumpcore-specimen", "thickness_mm": spec.thickness_mm, "density": density, "particles": parts}
    write_text(path, json.dumps(doc))


def world_to_csv(world, path) -> None:
    """Every pebble of a World in the world frame (m) with its body id."""
    pos = np.asarray(world.pebble_positions, float)
    rad = np.asarray(world.pebble_radii, float)
    body = np.asarray(world.pebble_body)
    write_rows(path, ["body", "x", "y", "r"], [(int(b), p[0], p[1], r) for b, p, r in zip(body, pos, rad)])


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
    write_text(path, json.dumps(doc))


def read_circles_csv(path) -> np.ndarray:
    """Circles x, y, r back from ``clump_to_csv`` (the round trip)."""
    with open(os.fspath(path), newline="") as f:
        rows = list(csv.reader(f))
    if not rows or [h.strip() for h in rows[0]] != ["x", "y", "r"]:
        raise ValueError(f"{path}: not a circle CSV (header x, y, r)")
    return np.array([[float(v) for v in r] for r in rows[1:]], float).reshape(-1, 3)


def templates_to_csv(templates, path) -> None:
    """Export templates (``specimen_templates`` or library records: name, circles in m) as CSV
    rows key, x, y, r."""
    write_rows(path, ["key", "x", "y", "r"], [(tp["name"], *c) for tp in templates for c in tp["circles"]])


def templates_to_json(templates, path, thickness_m: float) -> None:
    """Export templates as JSON: per clump its key, circles (m), mass (kg) and inertia about z (kg m²)."""
    doc = {"format": "clumpcore-templates", "units": "SI", "thickness_m": thickness_m,
           "clumps": [{"key": tp["name"], "circles": np.asarray(tp["circles"]).tolist(), "mass_kg": tp["mass"],
                       "inertia_kg_m2": tp["inertia"]} for tp in templates]}
    write_text(path, json.dumps(doc))
