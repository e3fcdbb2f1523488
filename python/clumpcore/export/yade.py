"""YADE: a scene as a Python script for ``yade -n -x`` with its CSV tables."""
from __future__ import annotations

import json
import os

import numpy as np

from .._io import write_text
from .common import mass_shares, number, scene_arrays, write_rows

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
    sc = scene_arrays(world, "YADE")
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
    write_text(os.path.join(folder, "yade_params.json"), json.dumps(params, indent=1) + "\n")
    first = np.searchsorted(body, np.arange(world.n_bodies + 1))
    share = np.concatenate([mass_shares(local[first[b]:first[b + 1]], rad[first[b]:first[b + 1]], mass[b])
                            for b in range(world.n_bodies)])
    write_rows(os.path.join(folder, "yade_pebbles.csv"), ["body", "x", "y", "r", "mass"],
                [(int(body[i]), number(pts[i, 0]), number(pts[i, 1]), number(rad[i]), number(share[i]))
                 for i in range(len(rad))])
    write_rows(os.path.join(folder, "yade_bodies.csv"), ["body", "mass", "x", "y", "inertia", "vx", "vy", "w"],
                [(b, number(mass[b]), number(pos[b, 0]), number(pos[b, 1]), number(inertia[b]), number(vel[b, 0]),
                  number(vel[b, 1]), number(vel[b, 2])) for b in range(world.n_bodies)])
    write_text(os.path.join(folder, "yade_scene.py"), _YADE_SCRIPT)
    return {"folder": folder, "bodies": world.n_bodies, "pebbles": world.n_pebbles, "steps": int(steps),
            **{k: params[k] for k in ("kn_mat", "cn_mat", "dt")}}
