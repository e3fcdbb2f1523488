"""Benchmark and result runs of the direct shear test (resumable; JSON on stdout).

    .venv/bin/python bench/bench_shear.py --only scales --scales 0.2 0.3      # cost by box scale
    .venv/bin/python bench/bench_shear.py --only states --seeds 0 1 2          # IB dense/loose
    .venv/bin/python bench/bench_shear.py --only options                       # cost knobs vs phi_p
    .venv/bin/python bench/bench_shear.py --only threads                       # engine, 1 vs 2 threads
    .venv/bin/python bench/bench_shear.py --only critical                      # what sets the time step
    .venv/bin/python bench/bench_shear.py --only extremes                      # the edges users ask for
    .venv/bin/python bench/bench_shear.py --quick                              # GB discs, a minute

Sections:
  scales   IB dense at each --scales: wall time and steps per stage, pebble-steps/s, phi_p, psi_p, n.
  states   IB dense and loose at --scale for each --seeds: n, height, phi_p, psi_p.
  options  IB dense at --scale, one knob changed at a time from the defaults: the mass floor,
           the fines cut, the time-step safety, the rate (inertial number), frictionless side
           walls, raining under real gravity.
  rain     preparation under 1 g against 100 g (prepare + consolidate, --rain-scale, 2 seeds).
  critical the time step of the placed specimen by mode (pebble pairs, walls, rotation) and mass
           floor: what sets it and what each knob buys.
  threads  steps of a consolidated specimen (wide size range, many small pebbles) and of the
           uniform 2,500-clump scene of bench_dem.py on 1 and 2 threads.
Every test runs in --work/<name> (default bench/.cache/shear) from its checkpoints: rerunning the
command continues unfinished tests and reuses finished ones (delete the folder to start again).
A test with no checkpoint there starts from its committed snapshot, if bench/shear/resume holds
one (``<name>.<stage>.h5.gz``, a gzipped checkpoint of a long run): a run of hours survives a
change of machine.
The library is --library (default: the cached default library, built once).
"""
from __future__ import annotations

import argparse
import gzip
import json
import logging
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np

import clumpcore as cc
from clumpcore import dem
from clumpcore.shear import DirectShear, ShearConfig, TestStopped, run_test
from clumpcore.shear.persistence import CHECKPOINTS  # the checkpoint stages, newest first

sys.path.insert(0, str(Path(__file__).resolve().parent))
from regress import _steps_rate  # noqa: E402
from _common import emit  # noqa: E402

WORK = Path(__file__).resolve().parent / ".cache" / "shear"
SNAPSHOTS = Path(__file__).resolve().parent / "shear" / "resume"


def restore_snapshot(name: str, out: Path, snapshots: Path = SNAPSHOTS) -> bool:
    """Unpack ``snapshots/<name>.<stage>.h5.gz`` into ``out/checkpoints/<stage>.h5`` when ``out``
    has neither results nor a checkpoint; True when it did. The file is written under a temporary
    name and renamed, so a run stopped while unpacking leaves nothing half written."""
    ck = out / "checkpoints"
    if (out / "results.json").exists() or (ck.is_dir() and any(ck.glob("*.h5"))):
        return False
    snaps = sorted(snapshots.glob(f"{name}.*.h5.gz")) if snapshots.is_dir() else []
    if not snaps:
        return False
    if len(snaps) > 1:
        raise SystemExit(f"bench_shear: {name}: more than one snapshot in {snapshots}: "
                         + ", ".join(p.name for p in snaps))
    stage = snaps[0].name[len(name) + 1:-len(".h5.gz")]
    if stage not in CHECKPOINTS:
        raise SystemExit(f"bench_shear: {snaps[0]}: stage {stage!r} is not one of {', '.join(CHECKPOINTS)}")
    ck.mkdir(parents=True, exist_ok=True)
    tmp = ck / f".{stage}.h5.part"
    try:
        with gzip.open(snaps[0], "rb") as src, open(tmp, "wb") as dst:
            shutil.copyfileobj(src, dst, 1 << 20)
    except (OSError, EOFError) as e:
        tmp.unlink(missing_ok=True)
        raise SystemExit(f"bench_shear: {snaps[0]}: cannot unpack the snapshot ({e})") from None
    os.replace(tmp, ck / f"{stage}.h5")
    print(f"bench_shear: {name}: no checkpoint in {out}; starting from the snapshot {snaps[0]}",
          file=sys.stderr, flush=True)
    return True


THREADS = [None]   # --threads: every test (and every resume) on that many threads


def one(name: str, cfg: ShearConfig, work: Path, library, progress: bool) -> dict:
    """Run (or resume, or reuse) one test; its results as a dict."""
    out = work / name
    res = out / "results.json"
    if res.exists():
        with open(res) as f:
            r = json.load(f)
    else:
        t0 = time.perf_counter()
        restore_snapshot(name, out)
        if (out / "checkpoints").exists():
            run_test(None, out=str(out), resume=True, progress=progress, threads=THREADS[0])
        else:
            out.mkdir(parents=True, exist_ok=True)
            if THREADS[0] is not None:
                cfg.threads = THREADS[0]
            run_test(cfg, out=str(out), library=library, progress=progress)
        with open(res) as f:
            r = json.load(f)
        r["this_run_s"] = time.perf_counter() - t0
    steps, wall = r["steps"], r["wall_s"]
    row = {"name": name, "scale": r["config"]["scale"], "state": r["config"]["state"],
           "seed": r["config"]["seed"], "N": r["N"], "pebbles": r["pebbles"],
           "phi_p": r["phi_p"], "psi_p": r["psi_p"], "n": r["n_consolidated"], "height_mm": r["height_mm"],
           "I": r["inertial_reached"], "dt": r["dt"], "steps": steps, "wall_s": wall,
           "total_s": sum(wall.values()),
           "pebble_steps_per_s": {k: r["pebbles"] * steps[k] / wall[k] for k in steps if wall[k] > 0},
           "mass_floor_bodies": r["extra"]["mass_floor_bodies"],
           "mass_floor_area_fraction": r["extra"]["mass_floor_area_fraction"],
           "dropped_fines_fraction": r["extra"]["dropped_fines_fraction"],
           "force_balance": r["force_balance"], "band_mm": r["band_mm"],
           "phi_p_split_plane": r["extra"].get("phi_p_split_plane")}
    print(json.dumps(row), file=sys.stderr, flush=True)
    return row


def threads_section(work: Path, steps: int) -> list:
    rows = []
    ck = work / "scale0.3" / "checkpoints" / "consolidated.h5"
    scenes = []
    if ck.exists():
        scenes.append(("IB scale 0.3, consolidated", lambda: dem.load_checkpoint(ck)[0]))
    else:
        print(f"threads: {ck} missing (run --only scales --scales 0.3 first); uniform scene only", file=sys.stderr)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_dem import packed_state, world_from  # noqa: E402,F401

    if (Path(__file__).resolve().parent / ".cache" / "packed_2500x8_s0.npz").exists():
        scenes.append(("uniform 2,500 x 8-pebble clumps, packed",
                       lambda: world_from(packed_state(2500, 8, 0))))
    else:   # packing it takes minutes: the unpacked lattice instead (bench_dem.py packs it)
        scenes.append(("uniform 2,500 x 8-pebble clumps, lattice (unpacked)",
                       lambda: dem.rain_scene(2500, 8, seed=0).world))
    for label, make in scenes:
        for th in (1, 2):
            w = make()
            s = w.n_pebbles * steps / _steps_rate(w, steps, th, warmup=200)
            rows.append({"scene": label, "threads": th, "bodies": w.n_bodies, "pebbles": w.n_pebbles,
                         "contacts": w.contacts(), "steps": steps, "seconds": s,
                         "pebble_steps_per_s": w.n_pebbles * steps / s})
            print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    return rows


def critical_section(scale: float, library) -> list:
    """What sets the time step of a real specimen: the single-contact critical steps of the
    placed IB specimen (before raining) by mode, for several mass floors."""
    from clumpcore.shear import make_shear_specimen
    from clumpcore.library import open_default_library

    lib = cc.ClumpLibrary.open(library) if library else open_default_library()
    rows = []
    spec = psd = None
    for floor in (0.0, 0.25, 0.5, 1.0):
        cfg = ShearConfig(scale=scale, mass_floor=floor)
        if spec is None:
            spec, psd = make_shear_specimen(cfg, lib)
        ds = DirectShear(spec, cfg, progress=False, psd=psd)
        w = ds.build_world()
        m, inertia = w.masses, w.inertias
        loc, own = w.pebble_local, w.pebble_body
        arm = np.zeros(w.n_bodies)
        np.maximum.at(arm, own, np.hypot(loc[:, 0], loc[:, 1]))
        mq = 1 + m * arm ** 2 / inertia         # rotation's share of a contact's effective mass
        kp, kw = cfg.modulus * 1e-3, 2 * cfg.wall_modulus * 1e-3

        def crit(k, pair, q):
            om = np.sqrt(k * pair * q / m)
            be = cfg.beta * np.sqrt(q)
            return float(np.min(2 * (np.sqrt(1 + be ** 2) - be) / om))

        rows.append({"scale": scale, "mass_floor": floor, "bodies": w.n_bodies, "pebbles": w.n_pebbles,
                     "lightest_body_kg": float(m.min()), "d_min_mm": float(spec.d.min()),
                     "max_rotation_factor_mq": float(mq.max()),
                     "critical_particles": w.critical_step_particles(), "critical_walls": w.critical_step_walls(),
                     "critical_walls_no_rotation": crit(kw, 1, np.ones_like(m)),
                     "critical_particles_no_rotation": crit(kp, 2, np.ones_like(m)),
                     "dt_safety_0.25_both": 0.25 * w.critical_step(),
                     "dt_default": float(w.dt), "floored_bodies": ds.info["mass_floor_bodies"],
                     "floored_area_fraction": ds.info["mass_floor_area_fraction"]})
        print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    lib.close()
    return rows


def rain_section(scale: float, seeds: list, library) -> list:
    """Preparation under 1 g against the default 100 g: n and height after consolidation."""
    rows = []
    for seed in seeds:
        for g in (1.0, 100.0):
            cfg = ShearConfig(scale=scale, rain_gravity=g, seed=seed, threads=1)
            t = time.perf_counter()
            ds = run_test(cfg, out=None, library=library, stages=("prepare", "consolidate"))
            rows.append({"rain_g": g, "seed": seed, "scale": scale, "n": ds.info["n_consolidated"],
                         "height_mm": ds.info["height_mm"], "steps_prepare": ds.info["steps_prepare"],
                         "wall_s_prepare": ds.info["wall_s_prepare"],
                         "steps_consolidate": ds.info["steps_consolidate"], "wall_s": time.perf_counter() - t})
            print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    return rows


EXTREMES = {   # IB dense at --extreme-scale unless said; the soils' own extremes run in the study
    "sigma_10kPa": dict(sigma_kpa=10.0),
    "sigma_1MPa": dict(sigma_kpa=1000.0),
    "friction_0": dict(friction_shear=0.0),
    "friction_1": dict(friction_shear=1.0),
    "tiny_box": dict(scale=0.07),
}


def extremes_section(scale: float, library, work: Path, progress: bool) -> list:
    """Each extreme either runs (its row) or stops with a named error (recorded, not raised)."""
    from clumpcore import dem

    rows = []
    for name, kw in EXTREMES.items():
        cfg = ShearConfig(**({"scale": scale} | kw))
        try:
            row = one(f"extreme_{name}_s{cfg.scale:g}", cfg, work, library, progress)
            row["outcome"] = "ran"
        except (dem.SimulationError, ValueError) as e:
            row = {"name": name, "outcome": f"stopped: {type(e).__name__}: {e}"}
            print(json.dumps(row), file=sys.stderr, flush=True)
        row["case"] = name
        rows.append(row)
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", nargs="*", default=["scales", "states", "options", "threads"])
    ap.add_argument("--scales", type=float, nargs="*", default=[0.2, 0.3, 0.5, 1.0])
    ap.add_argument("--scale", type=float, default=0.3, help="box scale of the states and options sections")
    ap.add_argument("--seeds", type=int, nargs="*", default=[0, 1, 2])
    ap.add_argument("--states", nargs="*", default=["dense", "loose"], choices=["dense", "loose"],
                    help="states of the states section")
    ap.add_argument("--library", help="clump library (default: the cached default library)")
    ap.add_argument("--work", type=Path, default=WORK)
    ap.add_argument("--steps", type=int, default=5000, help="steps of the threads section")
    ap.add_argument("--rain-scale", dest="rain_scale", type=float, default=0.15, help="box scale of the rain section")
    ap.add_argument("--quick", action="store_true", help="GB discs at scale 0.12 only")
    ap.add_argument("--extreme-scale", dest="extreme_scale", type=float, default=0.15,
                    help="box scale of the extremes section")
    ap.add_argument("--out", type=Path, help="write the JSON here too")
    ap.add_argument("--threads", type=int, help="run (and resume) every test on this many threads (0: all)")
    a = ap.parse_args()
    THREADS[0] = a.threads
    progress = sys.stderr.isatty()
    if not progress:   # a log line per checkpoint instead of the bars
        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s", stream=sys.stderr)
    out = {"version": cc.__version__, "date": time.strftime("%Y-%m-%d"), "cpus": os.cpu_count()}
    if a.quick:
        out["quick"] = [one("quick_gb", ShearConfig(preset="GB", scale=0.12), a.work, None, progress)]
        a.only = []
    if "scales" in a.only:
        # more checkpoints in the longer shears (they do not change the test)
        out["scales"] = [one(f"scale{s:g}", ShearConfig(scale=s, checkpoints=max(10, round(40 * s))),
                             a.work, a.library, progress) for s in a.scales]
    if "states" in a.only:
        out["states"] = [one(f"{st}_s{a.scale:g}_seed{sd}",
                             ShearConfig(scale=a.scale, state=st, seed=sd, checkpoints=max(10, round(40 * a.scale))),
                             a.work, a.library, progress)
                         for st in a.states for sd in a.seeds]
    if "options" in a.only:
        # the default setting is the scales/states run of seed 0 at this scale (same config)
        rows = [one(f"scale{a.scale:g}", ShearConfig(scale=a.scale), a.work, a.library, progress)]
        variants = {"mass_floor_0": {"mass_floor": 0.0}, "mass_floor_1": {"mass_floor": 1.0},
                    "d_cut_0.3mm": {"d_cut_mm": 0.3}, "inertial_3.3e-4": {"inertial": 1e-3 / 3},
                    "smooth_side_walls": {"friction_side": 0.0}, "rain_1g": {"rain_gravity": 1.0},
                    "safety_0.1": {"safety": 0.1, "wall_safety": 0.3}}
        libs = {}
        for ar in (0.97, 0.995):   # clump accuracy: two 10,000-grain libraries of the same grains
            path = a.work / f"library_ar{ar:g}.h5"
            if not path.exists():
                cc.ClumpLibrary.build(path, synthetic=5000, targeted=5000, seed=0, ar=ar).close()
            libs[ar] = str(path)
        for k, kw in variants.items():
            rows.append(one(f"opt_{k}_s{a.scale:g}", ShearConfig(scale=a.scale, **kw), a.work, a.library, progress))
            if k == "smooth_side_walls":
                for ar, path in libs.items():
                    rows.append(one(f"opt_ar{ar:g}_10k_s{a.scale:g}", ShearConfig(scale=a.scale, ar=ar),
                                    a.work, path, progress))
        out["options"] = rows
    if "threads" in a.only:
        out["threads"] = threads_section(a.work, a.steps)
    if "rain" in a.only:
        out["rain"] = rain_section(a.rain_scale, a.seeds[:2], a.library)
    if "critical" in a.only:
        out["critical"] = critical_section(a.scale, a.library)
    if "extremes" in a.only:
        out["extremes"] = extremes_section(a.extreme_scale, a.library, a.work, progress)
    emit(out, a.out)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except TestStopped as e:    # SIGTERM / Ctrl-C: checkpointed, rerun the same command to continue
        print(f"bench_shear: {e}", file=sys.stderr)
        sys.exit(3)
