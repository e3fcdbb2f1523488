"""The direct shear test in LAMMPS (clumpcore.export.lammps_shear) against clumpcore: speed and φp.

    .venv/bin/python bench/bench_lammps_shear.py --speed [--scale 0.2] [--steps 50000]
    .venv/bin/python bench/bench_lammps_shear.py --full [--scale 0.2] [--ranks 1]
    .venv/bin/python bench/bench_lammps_shear.py --stages [--scale 0.07] [--ranks 2]

speed   the same consolidated IB dense box (bench_shear's cache, built if missing), the first
        --steps steps of its shear: clumpcore on 1 and 2 threads, LAMMPS on 1 and 2 MPI ranks
        (the dead load put on at once, no re-consolidation); steps/s and ratios, median of
        --repeat runs. Run it on a quiet machine.
full    LAMMPS consolidates that box again under its dead load and shears it to the end: φp,
        ψp, the force balance and the cap load against clumpcore's run of the same box.
stages  every stage in LAMMPS from the placed (unrained) box: rain, consolidation, shear (the
        path for boxes too big for one machine), on --ranks ranks; n, height, φp, ψp against
        clumpcore's run of the same placed box.

Prints JSON (and writes --out). LAMMPS is Debian's ``lmp`` (``apt-get install lammps``);
work folders under bench/.cache/lammps.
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
import time
from pathlib import Path

import numpy as np

import clumpcore as cc
from clumpcore.shear import ShearConfig, run_test
from clumpcore.shear.analysis import peak
from clumpcore.export.lammps_shear import read_shear_out, to_lammps_shear
from clumpcore.shear.protocol import DirectShear

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import emit  # noqa: E402

HERE = Path(__file__).resolve().parent
WORK = HERE / ".cache" / "lammps"
SHEAR = HERE / ".cache" / "shear"
LMP = shutil.which("lmp") or shutil.which("lmp_serial")
MPI = shutil.which("mpirun")


def consolidated(scale: float) -> Path:
    """bench_shear's consolidated checkpoint of the IB dense box at this scale (run if missing)."""
    out = SHEAR / f"scale{scale:g}"
    ck = out / "checkpoints" / "consolidated.h5"
    if not ck.exists():
        out.mkdir(parents=True, exist_ok=True)
        run_test(ShearConfig(scale=scale, checkpoints=max(10, round(40 * scale))), out=str(out),
                 stages=("prepare", "consolidate"), progress=False)
    return ck


def lammps(folder: Path, ranks: int, timeout: float = 20000) -> dict:
    cmd = [LMP, "-in", "in.shear", "-log", "log.lammps"]
    if ranks > 1:
        cmd = [MPI, "--allow-run-as-root", "--oversubscribe", "-np", str(ranks)] + cmd
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=folder, capture_output=True, text=True, timeout=timeout,
                       env=dict(os.environ, OMP_NUM_THREADS="1"))
    wall = time.perf_counter() - t0
    if r.returncode != 0 or "ERROR" in r.stdout:
        raise RuntimeError(f"LAMMPS failed in {folder}:\n{(r.stdout + r.stderr)[-3000:]}")
    loops = [(float(a), int(b)) for a, b in re.findall(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps", r.stdout)]
    marks = dict(re.findall(r"^(RAIN_STEPS|CONSOLIDATED_CAP|CONSOLIDATED_STEP) (\S+)", r.stdout, re.M))
    return {"wall_s": wall, "loops": loops, "marks": marks, "stdout_tail": r.stdout[-400:]}


def ours_shear(ck: Path, threads: int, steps: int | None) -> tuple[float, DirectShear]:
    """clumpcore's shear stage from the checkpoint (``steps`` steps, or all), wall seconds."""
    ds = DirectShear.from_checkpoint(str(ck), progress=False)
    ds.set_threads(threads)
    if steps is not None:    # the shear displacement that takes this many steps
        from clumpcore.shear.protocol import shear_velocity
        c = ds.cfg
        v = shear_velocity(c.inertial, c.sigma_kpa * 1e3, c.density, c.band_d50)
        c.shear_fraction = steps * v * float(ds.world.dt) / ds.box.length
        c.checkpoints = 1
    t0 = time.perf_counter()
    ds.shear()
    return time.perf_counter() - t0, ds


def speed(scale: float, steps: int, repeat: int) -> dict:
    ck = consolidated(scale)
    ds = DirectShear.from_checkpoint(str(ck), progress=False)
    n_peb, n_bod = ds.world.n_pebbles, ds.world.n_bodies
    rows = {}
    for threads in (1, 2):
        ts = [ours_shear(ck, threads, steps)[0] for _ in range(repeat)]
        rows[f"clumpcore_{threads}t"] = {"s": statistics.median(ts), "runs": ts}
    for ranks in (1, 2):
        folder = WORK / f"speed_s{scale:g}_r{ranks}"
        shutil.rmtree(folder, ignore_errors=True)
        info = to_lammps_shear(DirectShear.from_checkpoint(str(ck), progress=False), folder, consolidate=False,
                               shear_steps=steps)
        ts = []
        for _ in range(repeat):
            r = lammps(folder, ranks)
            ts.append(r["loops"][-1][0])
        rows[f"lammps_{ranks}r"] = {"s": statistics.median(ts), "runs": ts, "atoms": n_peb + info["wall_atoms"]
                                    + info["cap_atoms"]}
    for k, v in rows.items():
        v["steps_per_s"] = steps / v["s"]
        v["pebble_steps_per_s"] = n_peb * steps / v["s"]
    ratio = {"clumpcore_over_lammps_1core": rows["lammps_1r"]["s"] / rows["clumpcore_1t"]["s"],
             "clumpcore_2t_over_lammps_2r": rows["lammps_2r"]["s"] / rows["clumpcore_2t"]["s"],
             "lammps_2r_over_1r": rows["lammps_1r"]["s"] / rows["lammps_2r"]["s"],
             "clumpcore_2t_over_1t": rows["clumpcore_1t"]["s"] / rows["clumpcore_2t"]["s"]}
    return {"scale": scale, "bodies": n_bod, "pebbles": n_peb, "steps": steps, "repeat": repeat, "runs": rows,
            "speedup": ratio}


def _lammps_result(folder: Path, info: dict, run: dict, ds: DirectShear) -> dict:
    c = read_shear_out(folder / "shear.out")
    pk = peak(c["ux"], c["uy"], c["T"], c["P"], info["window"])
    F = info["dead_load_N"]
    shear_s = run["loops"][-1][0]
    return {"phi_p": pk.phi_p, "psi_p": pk.psi_p, "peak_ux_mm": pk.ux * 1e3, "window_mm": pk.window * 1e3,
            "force_balance": float(np.median(np.abs(c["T"] - c["T_lower"])) / max(1e-300, float(np.abs(c["T"]).max()))),
            "P_over_load": float(np.mean(c["P"]) / F), "samples": int(len(c["ux"])),
            "wall_s": run["wall_s"], "shear_loop_s": shear_s, "loops": run["loops"], "marks": run["marks"],
            "steps_per_s_shear": run["loops"][-1][1] / shear_s, **{k: info[k] for k in ("velocity", "dt", "wall_radius",
                                                                                        "wall_atoms", "cap_atoms")}}


def plot_compare(lammps_out: Path, ours_csv: Path, path: Path, title: str) -> None:
    """τ/σn and uy against ux: LAMMPS's curves over clumpcore's (the same consolidated box)."""
    import csv

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = read_shear_out(lammps_out)
    with open(ours_csv) as f:
        rows = list(csv.DictReader(f))
    o = {k: np.array([float(r[k]) for r in rows]) for k in ("ux_mm", "uy_mm", "T_N", "P_N")}
    fig, ax = plt.subplots(2, 1, figsize=(6.5, 6), sharex=True)
    ax[0].plot(o["ux_mm"], o["T_N"] / o["P_N"], lw=0.8, label="clumpcore")
    ax[0].plot(c["ux"] * 1e3, c["T"] / c["P"], lw=0.8, label="LAMMPS")
    ax[0].set_ylabel("T / P")
    ax[0].legend()
    ax[1].plot(o["ux_mm"], o["uy_mm"], lw=0.8)
    ax[1].plot(c["ux"] * 1e3, c["uy"] * 1e3, lw=0.8)
    ax[1].set_ylabel("uy (mm)")
    ax[1].set_xlabel("ux (mm)")
    ax[0].set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def full(scale: float, ranks: int) -> dict:
    ck = consolidated(scale)
    ours = json.loads((ck.parent.parent / "results.json").read_text()) if (ck.parent.parent / "results.json").exists() else None
    if ours is None:    # clumpcore's own shear of this box
        _, ds_o = ours_shear(ck, 2, None)
        r = ds_o.result
        ours = {"phi_p": r.phi_p, "psi_p": r.psi_p}
    folder = WORK / f"full_s{scale:g}_r{ranks}"
    shutil.rmtree(folder, ignore_errors=True)
    ds = DirectShear.from_checkpoint(str(ck), progress=False)
    info = to_lammps_shear(ds, folder)
    run = lammps(folder, ranks)
    res = _lammps_result(folder, info, run, ds)
    h = float(res["marks"].get("CONSOLIDATED_CAP", "nan")) - info["wall_radius"]
    if (ck.parent.parent / "curves.csv").exists():
        plot_compare(folder / "shear.out", ck.parent.parent / "curves.csv", HERE / "shear" / f"lammps_vs_clumpcore_s{scale:g}.png",
                     f"IB dense, scale {scale:g}, the same consolidated box: clumpcore against LAMMPS ({ranks} rank)")
    return {"scale": scale, "ranks": ranks, "from": "clumpcore's consolidated box", "bodies": ds.world.n_bodies,
            "lammps": {**res, "height_mm": h * 1e3},
            "clumpcore": {"phi_p": ours["phi_p"], "psi_p": ours["psi_p"], "height_mm": ds.info["height_mm"],
                          "n": ds.info["n_consolidated"]},
            "d_phi_p": res["phi_p"] - ours["phi_p"], "d_psi_p": res["psi_p"] - ours["psi_p"]}


def stages(scale: float, ranks: int) -> dict:
    from clumpcore.library import open_default_library
    from clumpcore.shear import make_shear_specimen

    cfg = ShearConfig(scale=scale)
    with open_default_library(progress=False) as lib:
        spec, psd = make_shear_specimen(cfg, lib)
    ds = DirectShear(spec, cfg, progress=False, psd=psd)
    ds.build_world()
    ds.start_rain()
    folder = WORK / f"stages_s{scale:g}_r{ranks}"
    shutil.rmtree(folder, ignore_errors=True)
    info = to_lammps_shear(ds, folder)
    run = lammps(folder, ranks)
    res = _lammps_result(folder, info, run, ds)
    y_cap = float(res["marks"]["CONSOLIDATED_CAP"]) - info["wall_radius"]
    # the same placed box in clumpcore, all stages
    t0 = time.perf_counter()
    ours = DirectShear(spec, ShearConfig(scale=scale), progress=False, psd=psd)
    r = ours.run()
    ours_s = time.perf_counter() - t0
    # LAMMPS's porosity from its final positions is not written; its height against ours
    return {"scale": scale, "ranks": ranks, "from": "the placed, unrained box", "bodies": ds.world.n_bodies,
            "lammps": {**res, "height_mm": y_cap * 1e3,
                       "n_from_height": 1 - float(np.sum(ds.areas)) / (ds.box.length * y_cap)},
            "clumpcore": {"phi_p": r.phi_p, "psi_p": r.psi_p, "height_mm": r.height_mm, "n": r.n_consolidated,
                          "wall_s": ours_s, "steps": dict(r.steps)},
            "d_phi_p": res["phi_p"] - r.phi_p, "d_psi_p": res["psi_p"] - r.psi_p}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--speed", action="store_true")
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--stages", action="store_true")
    ap.add_argument("--scale", type=float)
    ap.add_argument("--steps", type=int, default=50000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--ranks", type=int, default=1)
    ap.add_argument("--out", type=Path)
    a = ap.parse_args()
    if LMP is None:
        print("bench_lammps_shear: LAMMPS is not installed (apt-get install lammps)", file=sys.stderr)
        return 2
    out = {"version": cc.__version__, "date": time.strftime("%Y-%m-%d"), "cpus": os.cpu_count(),
           "lammps": subprocess.run([LMP, "-h"], capture_output=True, text=True).stdout.split("\n")[1:3]}
    if a.speed:
        out["speed"] = speed(a.scale or 0.2, a.steps, a.repeat)
    if a.full:
        out["full"] = full(a.scale or 0.2, a.ranks)
    if a.stages:
        out["stages"] = stages(a.scale or 0.07, a.ranks)
    emit(out, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
