"""``clumpcore export``: checkpoints, specimens and library records for other programs."""
from __future__ import annotations

import dataclasses
import json
import os

import numpy as np

from .. import export as ex
from .._core import union_properties
from .._io import open_h5
from ..dem import load_checkpoint
from ..export.lammps_shear import to_lammps_shear
from ..library import ClumpLibrary
from ..settings import given
from ..shear import DirectShear
from ..specimen import Specimen
from .common import check_output_dir
from .options import Export


def _export_source(path: str):
    """('scene', World) for a checkpoint, ('specimen', Specimen) or ('library', ClumpLibrary)."""
    with open_h5(path, "checkpoint, specimen or library") as f:
        fmt = f.attrs.get("format")
    fmt = fmt.decode() if isinstance(fmt, bytes) else fmt
    if fmt == "clumpcore-checkpoint":
        world, attrs, _ = load_checkpoint(path)
        if "stage" in attrs and "config" in attrs:     # a direct shear test's checkpoint
            return "shear", world
        return "scene", world
    if fmt == "clumpcore-specimen":
        return "specimen", Specimen.load(path)

    try:
        return "library", ClumpLibrary.open(path)
    except ValueError:
        raise ValueError(f"{path}: neither a checkpoint, a specimen nor a clump library (format {fmt!r})") from None


def _library_templates(lib, a) -> list:
    """Templates (SI, about the centre of mass) of the chosen library records at size --d-mm."""
    if a.keys:
        idx = [lib.index(k) for k in a.keys]
    elif a.window:
        idx = [int(k) for k in lib.rect(*a.window)]
    else:
        raise ValueError("exporting from a library needs --keys or --window R_MIN R_MAX S_MIN S_MAX")
    if not idx:
        raise ValueError(f"no clump of {lib.path} in the R-S window {a.window}")
    if len(idx) > a.max_clumps:
        raise ValueError(f"{len(idx)} clumps chosen, more than --max-clumps {a.max_clumps}")
    k, t = a.d_mm * 1e-3, a.thickness_mm * 1e-3
    out = []
    for i in idx:
        rec = lib.record(i)
        c = np.asarray(rec.circles, float) * k
        area, cx, cy, polar = union_properties(c)
        out.append({"name": rec.key, "circles": c - [cx, cy, 0.0], "mass": a.density * area * t,
                    "inertia": a.density * polar * t, "count": 1})
    return out


def _scene_templates(world) -> tuple[list, tuple]:
    """One template per body of a World (its pebbles about its centre of mass, the engine's mass
    and inertia) and the walls' bounding box (L, H)."""
    pts, rad, body = (np.asarray(v) for v in (world.pebble_positions, world.pebble_radii, world.pebble_body))
    pos, m, inertia = (np.asarray(v, float) for v in (world.positions, world.masses, world.inertias))
    first = np.searchsorted(body, np.arange(world.n_bodies + 1))
    temps = [{"name": f"b{b}", "circles": np.column_stack([pts[first[b]:first[b + 1]] - pos[b, :2], rad[first[b]:first[b + 1]]]),
              "mass": float(m[b]), "inertia": float(inertia[b]), "count": 1} for b in range(world.n_bodies)]
    wp = np.asarray(world.wall_points(), float).reshape(-1, 2)
    if not len(wp):
        raise ValueError("the scene has no walls to take a box from")
    lo, hi = wp.min(0), wp.max(0)
    return temps, (float(hi[0] - lo[0]), float(hi[1] - lo[1]))


# the options each source and format uses; any other one typed is refused, not ignored
_RUNS = ("lammps", "yade", "pfc", "liggghts")


def _options_used(kind: str, fmt: str) -> set:
    used = {"format", "source", "out"}
    if kind in ("scene", "shear"):
        # a shear test to LAMMPS runs its own remaining stages: no step count to give
        used |= {"steps"} if fmt in _RUNS and not (kind == "shear" and fmt == "lammps") else set()
    else:
        used |= {"density"} if fmt != "csv" else set()
        if kind == "library":
            used |= {"keys", "window", "max_clumps", "d_mm", "thickness_mm"}
        if fmt == "liggghts":
            used |= {"box", "steps"}
    if fmt == "pfc":
        used |= {"dim"}
    return used


def cmd_export(a) -> int:
    """A checkpoint (a scene), a specimen or library records in another DEM code's format."""
    check_output_dir(a.out, "--out")
    kind, src = _export_source(a.source)
    defaults = {f.name: f.default for f in dataclasses.fields(Export)}
    typed = {n for n, v in given(a, Export).items() if v != defaults.get(n)}     # the default is no request
    unused = sorted(typed - _options_used(kind, a.format))
    if unused:
        what = {"scene": "a checkpoint (a scene)", "shear": "a direct shear checkpoint", "specimen": "a specimen",
                "library": "a clump library"}[kind]
        raise ValueError(f"{', '.join('--' + n.replace('_', '-') for n in unused)} does not apply to {what} exported "
                         f"as {a.format}: leave it out")
    if (a.steps or 0) > 10**10:
        raise ValueError(f"--steps must be at most 1e10, got {a.steps}")
    os.makedirs(a.out, exist_ok=True)
    f, out = a.format, a.out
    info = {"format": f, "source": a.source, "kind": kind, "out": out}
    if kind == "shear" and f == "lammps":
        # the test's stages still to do, as a LAMMPS run (the box, the dead-load cap, shear.out)

        info.update(to_lammps_shear(DirectShear.from_checkpoint(a.source, progress=False), out))
        return _print_export(info)
    if kind == "shear":
        kind = info["kind"] = "scene"
    if kind == "scene":
        w = src
        w.step(0)
        if f == "lammps":
            info.update(ex.to_lammps(w, out, steps=a.steps))
        elif f == "yade":
            info.update(ex.to_yade(w, out, steps=a.steps))
        elif f == "pfc":
            info.update(ex.to_pfc(w, out, dim=a.dim, steps=a.steps))
        elif f == "liggghts":
            temps, box = _scene_templates(w)
            info.update(ex.to_liggghts(temps, out, box, thickness=w.params.thickness, steps=a.steps, dt=w.dt))
        elif f == "csv":
            ex.world_to_csv(w, os.path.join(out, "scene.csv"))
        elif f == "json":
            ex.world_to_json(w, os.path.join(out, "scene.json"))
        elif f == "vtk":
            ex.write_vtu(w, os.path.join(out, "scene.vtu"))
    else:
        if f in ("yade", "vtk"):
            raise ValueError(f"{f} exports a scene (a checkpoint); a {kind} has no placements: "
                             "export its templates as lammps, liggghts, pfc, csv or json")
        if kind == "specimen":
            if f == "csv":
                ex.specimen_to_csv(src, os.path.join(out, "specimen.csv"))
                return _print_export(info)
            if f == "json":
                ex.specimen_to_json(src, os.path.join(out, "specimen.json"), density=a.density)
                return _print_export(info)
            temps = ex.specimen_templates(src, density=a.density)
            for k, tp in enumerate(temps):
                tp["name"] = src.keys[k]
            t = src.thickness_mm * 1e-3
        else:
            temps = _library_templates(src, a)
            t = a.thickness_mm * 1e-3
        if f == "lammps":
            os.makedirs(os.path.join(out, "mol"), exist_ok=True)
            for k, tp in enumerate(temps):
                ex.lammps_molecule(tp["circles"], tp["mass"], tp["inertia"], os.path.join(out, "mol", f"clump_{k + 1}.txt"),
                                   comment=f"clumpcore {tp['name']}")
        elif f == "pfc":
            info.update(ex.to_pfc(temps, out, dim=a.dim))
        elif f == "liggghts":
            if not a.box:
                raise ValueError("a LIGGGHTS export of templates needs the box to insert them into: --box L_MM H_MM")
            info.update(ex.to_liggghts(temps, out, (a.box[0] * 1e-3, a.box[1] * 1e-3), thickness=t, steps=a.steps))
        elif f in ("csv", "json"):
            if f == "csv":
                ex.templates_to_csv(temps, os.path.join(out, "clumps.csv"))
            else:
                ex.templates_to_json(temps, os.path.join(out, "clumps.json"), t)
        info["templates"] = len(temps)
        if kind == "library":
            src.close()
    return _print_export(info)


def _print_export(info: dict) -> int:
    print(json.dumps({k: v for k, v in info.items() if isinstance(v, (str, int, float))}))
    return 0
