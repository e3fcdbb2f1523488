"""Benchmark of the DEM engine, with LAMMPS as the peer in the same run.

    .venv/bin/python bench/bench_dem.py                 # everything (about 10 min on 2 cores)
    .venv/bin/python bench/bench_dem.py --only throughput --steps 40000
    .venv/bin/python bench/bench_dem.py --quick         # small sizes, a minute

Sections (JSON on stdout; `--out FILE` writes it too):
  throughput  a dense packing of 2,500 eight-pebble clumps (20,000 pebbles) stepped `--steps`
              times by clumpcore on 1 and 2 threads and by LAMMPS (Debian `lammps`: 2d,
              atom_style sphere, gran/hooke/history, fix rigid/small, enforce2d, wall/gran)
              from the same positions, same step, comparable stiffness, damping and friction.
  scaling     pebble-steps per second from 1,000 to 200,000 pebbles (windows and tiles of the
              same packing), 1 and 2 threads.
  skin        the Verlet skin: throughput, neighbour pairs and rebuilds, settled and agitated.
  features    friction off (no shear history) and a disc packing (the disc fast path).
  timestep    restitution error and energy drift against the safety factor.
The packing (fall and settle, `clumpcore.dem.pack`) is cached in bench/.cache/.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from clumpcore import dem

CACHE = Path(__file__).resolve().parent / ".cache"


# ---- scenes -------------------------------------------------------------------------------

def packed_state(n_clumps: int, pebbles: int, seed: int) -> dict:
    """Bodies (local circles and poses) of a packed rain_scene, from the cache or made now."""
    CACHE.mkdir(exist_ok=True)
    path = CACHE / f"packed_{n_clumps}x{pebbles}_s{seed}.npz"
    if path.exists():
        z = np.load(path)
        return {k: z[k] for k in z.files}
    sc = dem.rain_scene(n_clumps, pebbles, seed=seed)
    t = time.perf_counter()
    steps = dem.pack(sc.world)
    w = sc.world
    st = {"local": np.column_stack([w.pebble_local, w.pebble_radii]), "body": w.pebble_body.copy(),
          "pos": w.positions.copy(), "vel": w.velocities.copy(),
          "box": np.array([sc.width, sc.height]), "pack_steps": np.array(steps),
          "pack_seconds": np.array(time.perf_counter() - t)}
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, **st)
    os.replace(tmp, path)
    return st


def world_from(st: dict, tiles: int = 1, keep=None, threads: int = 1, skin: float = 0.0,
               friction: float = 0.3) -> dem.World:
    """A world holding the packed bodies (optionally a subset, or tiled side by side)."""
    width, height = st["box"]
    w = dem.World(threads=threads, skin=skin)
    w.set_material("particle", friction=friction)
    w.set_material("wall", friction=friction)
    bodies = np.arange(len(st["pos"])) if keep is None else np.asarray(keep)
    first = np.searchsorted(st["body"], np.arange(len(st["pos"]) + 1))
    xmax = width
    w.add_box(xmax * tiles, height)
    for k in range(tiles):
        for b in bodies:
            x, y, th = st["pos"][b]
            w.add_clump(st["local"][first[b]:first[b + 1]], x + k * xmax, y, th)
    return w


def time_steps(w: dem.World, steps: int, reps: int = 1) -> dict:
    w.step(0)
    r0 = w.rebuilds
    ts = []
    for _ in range(reps):
        t = time.perf_counter()
        w.step(steps)
        ts.append(time.perf_counter() - t)
    sec = statistics.median(ts)
    return {"pebbles": w.n_pebbles, "steps": steps, "seconds": sec,
            "pebble_steps_per_s": w.n_pebbles * steps / sec, "rebuilds": w.rebuilds - r0,
            "neighbour_pairs": w.neighbour_pairs, "contacts": w.contacts(),
            "coordination": w.coordination(), "dt": w.dt}


# ---- LAMMPS peer ----------------------------------------------------------------------------

def lammps_run(w: dem.World, steps: int, friction: float = 0.3) -> dict:
    """The same bodies in LAMMPS (the scene as `clumpcore.export.to_lammps` writes it: exact
    masses and inertias through fix rigid/small's infile), one process, one thread; returns its
    loop time. ``friction`` is the scene's own (kept in the signature for the callers)."""
    from clumpcore.export import to_lammps

    lmp = shutil.which("lmp") or shutil.which("lmp_serial")
    if lmp is None:
        return {"skipped": "LAMMPS not installed (apt-get install lammps)"}
    with tempfile.TemporaryDirectory() as d:
        to_lammps(w, d, steps=steps, thermo=steps)
        env = dict(os.environ, OMP_NUM_THREADS="1")
        t0 = time.perf_counter()
        r = subprocess.run([lmp, "-in", "in.clumpcore", "-log", "none"], cwd=d, capture_output=True,
                           text=True, env=env)
        wall = time.perf_counter() - t0
    if r.returncode != 0:
        return {"error": (r.stdout + r.stderr)[-2000:]}
    loop = float(re.search(r"Loop time of ([0-9.eE+-]+)", r.stdout).group(1))
    neigh = re.search(r"Neighbor list builds = (\d+)", r.stdout)
    version = r.stdout.splitlines()[0].strip()
    return {"version": version, "pebbles": w.n_pebbles, "steps": steps, "seconds": loop,
            "process_seconds": wall, "pebble_steps_per_s": w.n_pebbles * steps / loop,
            "neighbour_builds": int(neigh.group(1)) if neigh else None}


# ---- sections ---------------------------------------------------------------------------------

def throughput(st: dict, steps: int) -> dict:
    out = {}
    for th in (1, 2):
        out[f"clumpcore_{th}thread"] = time_steps(world_from(st, threads=th), steps)
    out["lammps_1core"] = lammps_run(world_from(st, threads=1), steps)
    if "seconds" in out["lammps_1core"]:
        for th in (1, 2):
            out[f"ratio_vs_lammps_{th}thread"] = (out["lammps_1core"]["seconds"]
                                                 / out[f"clumpcore_{th}thread"]["seconds"])
    return out


def scaling(st: dict, steps: int, sizes: list[int]) -> list[dict]:
    rows = []
    order = np.lexsort((st["pos"][:, 0], st["pos"][:, 1]))  # bottom up: a band on the floor stays packed
    n_all = len(st["pos"])
    per = len(st["body"]) / n_all
    for target in sizes:
        n_bodies = int(round(target / per))
        if n_bodies <= n_all:
            keep, tiles = np.sort(order[:n_bodies]), 1
        else:
            keep, tiles = None, int(round(n_bodies / n_all))
        for th in (1, 2):
            w = world_from(st, tiles=tiles, keep=keep, threads=th)
            r = time_steps(w, steps)
            r["threads"] = th
            rows.append(r)
    return rows


def skin_sweep(st: dict, steps: int) -> list[dict]:
    """Skin against throughput on the settled packing and on the same packing agitated
    (random velocities of 0.5 m/s, about raining speed: bodies move, lists are rebuilt)."""
    rmed = float(np.median(st["local"][:, 2]))
    rows = []
    for f in (0.05, 0.1, 0.15, 0.25, 0.5, 1.0):
        w = world_from(st, threads=1, skin=f * rmed)
        r = time_steps(w, steps)
        r.update(scene="settled", skin_over_median_radius=f,
                 steps_per_rebuild=steps / max(1, r["rebuilds"]))
        rows.append(r)
        w = world_from(st, threads=1, skin=f * rmed)
        v = w.velocities
        v[:, :2] = np.random.default_rng(0).normal(0, 0.5, (w.n_bodies, 2))
        r = time_steps(w, steps)
        r.update(scene="agitated", skin_over_median_radius=f,
                 steps_per_rebuild=steps / max(1, r["rebuilds"]))
        rows.append(r)
    return rows


def features(st: dict, steps: int, n_discs: int) -> dict:
    out = {"clumps_mu0.3": time_steps(world_from(st, threads=1), steps),
           "clumps_mu0": time_steps(world_from(st, threads=1, friction=0.0), steps)}
    sc = dem.disc_scene(n_discs, radius=0.25e-3, threads=1)
    t = time.perf_counter()
    dem.pack(sc.world)
    out["discs_pack_seconds"] = time.perf_counter() - t
    out["discs_mu0.3"] = time_steps(sc.world, steps)
    out["radius_span"] = radius_span(n_discs)
    return out


def rsa_discs(n: int, rmin: float, rmax: float, seed: int, fill: float = 0.4,
              skin: float = 0.0) -> dem.World:
    """n discs, radii log-uniform in [rmin, rmax], dropped largest first at random free spots
    of a box sized for an area fraction ``fill`` (random sequential addition)."""
    rng = np.random.default_rng(seed)
    r = np.sort(np.exp(rng.uniform(np.log(rmin), np.log(rmax), n)))[::-1]
    side = float(np.sqrt(np.pi * np.sum(r ** 2) / fill))
    xs, ys, rs = np.empty(n), np.empty(n), np.empty(n)
    k = 0
    for ri in r:
        for _ in range(20000):
            x, y = rng.uniform(ri, side - ri, 2)
            if k == 0 or np.all(np.hypot(xs[:k] - x, ys[:k] - y) > rs[:k] + ri):
                xs[k], ys[k], rs[k] = x, y, ri
                k += 1
                break
    w = dem.World(threads=1, skin=skin, gravity=(0, 0))
    w.add_box(side, side)
    for i in range(k):
        w.add_disc(xs[i], ys[i], rs[i])
    return w


def radius_span(n: int, steps: int = 200) -> dict:
    """Cost of the broad phase when radii span 100:1, against equal radii (same count and area
    fraction): a skin of 1e-12 m rebuilds the lists every step, so the time per step is the
    grid + narrow phase + list merge."""
    out = {}
    for name, lo in (("equal", 1.0), ("span_10", 0.1), ("span_100", 0.01)):
        w = rsa_discs(n, lo * 1e-3, 1e-3, seed=1, skin=1e-12)
        v = w.velocities
        v[:, :2] = np.random.default_rng(0).normal(0, 1e-3, (w.n_bodies, 2))  # keep them moving
        r = time_steps(w, steps)
        r["us_per_rebuild_per_1000_bodies"] = r["seconds"] / max(1, r["rebuilds"]) / w.n_bodies * 1e9
        out[name] = r
    return out


def timestep_trade(safeties: list[float]) -> list[dict]:
    """Restitution of a binary impact (beta = 0.5; 9 onset phases within a step) and the energy
    drift of an elastic gas over 1e5 steps, against the safety factor."""
    rows = []
    beta = 0.5
    e_exact = float(np.exp(-np.pi * beta / np.sqrt(1 - beta ** 2)))
    for s in safeties:
        errs = []
        for phase in np.linspace(0.05, 0.95, 9):
            w = dem.World(gravity=(0, 0), safety=s)
            w.set_material("particle", friction=0.0, beta_n=beta)
            r = 1e-3
            w.add_disc(-2 * r, 0, r)
            w.add_disc(2 * r, 0, r)
            gap = 1e-6 + phase * 0.2 * w.dt  # where in a step the contact begins
            x = w.positions
            x[0, 0], x[1, 0] = -r - gap / 2, r + gap / 2
            v = w.velocities
            v[0, 0], v[1, 0] = 0.1, -0.1
            tc = np.pi / (np.sqrt(2 * 5e5 / w.masses[0]) * np.sqrt(1 - beta ** 2))
            w.step(int((gap / 0.2 + 2 * tc) / w.dt) + 2)
            v = w.velocities
            errs.append(abs((v[1, 0] - v[0, 0]) / 0.2 - e_exact) / e_exact)
        g = gas(s)
        e0 = g.energy()["total"]
        g.step(100_000)
        drift = abs(g.energy()["total"] - e0) / e0
        rows.append({"safety": s, "restitution_rel_error_median": float(np.median(errs)),
                     "restitution_rel_error_max": float(np.max(errs)),
                     "energy_drift_1e5_steps": drift, "gas_simulated_seconds": g.time})
    return rows


def gas(safety: float) -> dem.World:
    """60 discs in a 30 mm box, no gravity, no damping, no friction (as the native test)."""
    rng = np.random.default_rng(5)
    w = dem.World(gravity=(0, 0), safety=safety)
    for kind in ("particle", "wall"):
        w.set_material(kind, friction=0.0, beta_n=0.0, beta_s=0.0)
    w.add_box(30e-3, 30e-3)
    pitch, per = 2.64e-3, 10
    for i in range(60):
        w.add_disc(pitch * (1 + i % per), 1e-3 + pitch * (0.5 + i // per), 0.8e-3 + 0.4e-3 * rng.random())
    v = w.velocities
    v[:, :2] = rng.normal(0, 0.2, (60, 2))
    w.step(0)
    return w


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", nargs="*", default=["throughput", "scaling", "skin", "features", "timestep"])
    ap.add_argument("--steps", type=int, default=40_000, help="steps of the throughput section")
    ap.add_argument("--quick", action="store_true", help="small sizes and step counts")
    ap.add_argument("--out", type=Path)
    a = ap.parse_args()
    n_clumps = 250 if a.quick else 2500
    st = packed_state(n_clumps, 8, seed=0)
    steps = 2000 if a.quick else a.steps
    out: dict = {"scene": {"clumps": int(len(st["pos"])), "pebbles": int(len(st["body"])),
                           "pack_steps": int(st["pack_steps"]), "pack_seconds": float(st["pack_seconds"])},
                 "machine": {"cpus": os.cpu_count()}}
    if "throughput" in a.only:
        out["throughput"] = throughput(st, steps)
    if "scaling" in a.only:
        sizes = [1000, 2000] if a.quick else [1000, 5000, 20000, 100000, 200000]
        out["scaling"] = scaling(st, 400 if a.quick else 2000, sizes)
    if "skin" in a.only:
        out["skin"] = skin_sweep(st, 1000 if a.quick else 4000)
    if "features" in a.only:
        out["features"] = features(st, 1000 if a.quick else 4000, 500 if a.quick else 5000)
    if "timestep" in a.only:
        out["timestep"] = timestep_trade([0.1, 0.5] if a.quick else [0.005, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5, 0.9])
    text = json.dumps(out, indent=1)
    print(text)
    if a.out:
        a.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
