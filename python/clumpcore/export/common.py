"""What the exporters share: number formatting, per-sphere mass shares, the arrays of a scene,
CSV rows, union mass properties and the exact second moments of a union of circles."""
from __future__ import annotations

import csv
import io
import os
from types import SimpleNamespace

import numpy as np

from .._io import write_text

__all__ = ["number", "mass_shares", "scene_arrays", "write_rows", "mass_props", "union_moments", "read_dump"]


def number(x) -> str:
    return repr(float(x))


def mass_shares(local: np.ndarray, r: np.ndarray, mass: float) -> np.ndarray:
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


def scene_arrays(world, who: str):
    """The arrays an exporter needs from a World (pebbles, bodies) and its walls as axis-aligned
    planes [(axis 0: x = value, 1: y = value, value)], refusing moving or slanted walls."""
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


def write_rows(path, header, rows) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        w.writerow([repr(float(v)) if isinstance(v, (float, np.floating)) else v for v in r])
    write_text(path, buf.getvalue())


def mass_props(area_m2, polar_m4, com, density, t):
    return {"area_m2": float(area_m2), "mass_kg": float(density * area_m2 * t), "com_m": [float(c) for c in com],
            "inertia_kg_m2": float(density * polar_m4 * t)}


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
