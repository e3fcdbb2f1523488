"""PFC2D / PFC3D: clump templates and a scene as a data file (parsed back, not run: no PFC here)."""
from __future__ import annotations

import os

import numpy as np

from .._io import write_text
from .common import number, scene_arrays, union_moments


def _pfc_template(name: str, circles: np.ndarray, dim: int, t: float) -> tuple[list, dict]:
    """``clump template create`` lines for circles given about the body's centre of mass: the
    template's volume and inertia for unit density (PFC's convention for templates)."""
    m = union_moments(circles)
    c = np.asarray(circles, float) - [m["cx"], m["cy"], 0.0]    # about the exact centroid
    if dim == 2:     # a disc of unit thickness (PFC2D): per metre out of plane
        vol = m["area"]
        inertia = [m["Ixx"], m["Iyy"], -m["Ixy"]]
        peb = [f"{number(r)} {number(x)} {number(y)}" for x, y, r in c]
    else:            # a slab of thickness t (PFC3D); pebbles are spheres in the plane z = 0
        vol = m["area"] * t
        plate = m["area"] * t ** 3 / 12
        inertia = [m["Ixx"] * t + plate, m["Iyy"] * t + plate, (m["Ixx"] + m["Iyy"]) * t,
                   -m["Ixy"] * t, 0.0, 0.0]
        peb = [f"{number(r)} {number(x)} {number(y)} 0" for x, y, r in c]
    lines = [f"clump template create name '{name}' ...", f"    pebbles {len(c)} ...",
             *[f"    {p} ..." for p in peb], f"    volume {number(vol)} ...",
             "    inertia " + " ".join(number(v) for v in inertia) + " ...",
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
        sc = scene_arrays(world, "PFC")
        t = world.params.thickness
        pts, rad, body, pos = sc.pts, sc.rad, sc.body, sc.pos
        walls = sc.walls
        reach = float(np.max(np.hypot(*(pts - pos[body, :2]).T) + rad))
        lo = np.minimum(pts.min(0), walls.reshape(-1, 2).min(0)) - 2 * reach
        hi = np.maximum(pts.max(0), walls.reshape(-1, 2).max(0)) + 2 * reach
        ext_ = f"{number(lo[0])} {number(hi[0])} {number(lo[1])} {number(hi[1])}"
        if dim == 3:
            ext_ += f" {number(-reach - t)} {number(reach + t)}"
        mp, mw = world.material("particle"), world.material("wall")
        out += [f"model domain extent {ext_} condition destroy",
                f"contact cmat default model linear method deformability emod {number(mp.modulus)} kratio {number(mp.kappa)} "
                f"property fric {number(mp.friction)} dp_nratio {number(mp.beta_n)} dp_sratio {number(mp.beta_s)}",
                f"contact cmat add 1 model linear method deformability emod {number(mw.modulus)} kratio {number(mw.kappa)} "
                f"property fric {number(mw.friction)} dp_nratio {number(mw.beta_n)} dp_sratio {number(mw.beta_s)} "
                "range contact type 'pebble-facet'"]
        for k, (x0, y0, x1, y1) in enumerate(walls):
            if dim == 2:
                out.append(f"wall create id {k + 1} vertices {number(x0)} {number(y0)} {number(x1)} {number(y1)}")
            else:   # a rectangle through the slab: the segment extruded over ±(reach + t)
                z = number(reach + t)
                out.append(f"wall create id {k + 1} vertices {number(x0)} {number(y0)} -{z} {number(x1)} {number(y1)} -{z} "
                           f"{number(x1)} {number(y1)} {z} {number(x0)} {number(y0)} -{z} {number(x1)} {number(y1)} {z} "
                           f"{number(x0)} {number(y0)} {z}")
        first = np.searchsorted(body, np.arange(world.n_bodies + 1))
        mass, vel = sc.mass, sc.vel
        for b in range(world.n_bodies):
            sl = slice(first[b], first[b + 1])
            circ = np.column_stack([pts[sl] - pos[b, :2], rad[sl]])   # world-frame offsets: angle 0
            lines, tp = _pfc_template(f"b{b}", circ, dim, t)
            out += lines
            cx, cy = pos[b, 0] + tp["centroid"][0], pos[b, 1] + tp["centroid"][1]
            rho = mass[b] / (tp["area"] * t)          # our body's density (mass floors included)
            where = f"{number(cx)} {number(cy)}" + (" 0" if dim == 3 else "")
            out.append(f"clump replicate name 'b{b}' id {b + 1} position {where} density {number(rho)}")
            if np.any(vel[b] != 0):
                v = f"{number(vel[b, 0])} {number(vel[b, 1])}" + (" 0" if dim == 3 else "")
                w = number(vel[b, 2]) if dim == 2 else f"0 0 {number(vel[b, 2])}"
                out.append(f"clump attribute velocity {v} spin {w} range id {b + 1}")
        if dim == 3:   # keep the slab in its plane
            out.append("clump fix velocity-z spin-x spin-y")
        g = world.params.gravity
        out += [f"model gravity {number(g[0])} {number(g[1])}" + (" 0" if dim == 3 else ""),
                f"model timestep fix {number(world.dt)}"]
        if steps:
            out.append(f"model cycle {int(steps)}")
        info.update(templates=world.n_bodies, bodies=world.n_bodies, thickness=t)
    path = os.path.join(folder, f"clumpcore.{ext}")
    write_text(path, "\n".join(out) + "\n")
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
