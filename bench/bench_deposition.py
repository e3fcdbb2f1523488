"""Porosity after consolidation against the energy of deposition: the free fall under the raining
gravity (the 0.10.0 preparation: impact speeds of several m/s that differ by soil) against the
gentle deposition through a viscous background (``deposit_speed``: every body lands at most at
that speed, alike for every soil).

    .venv/bin/python bench/bench_deposition.py --library L.h5 --scale 0.15 --out bench/deposition
    .venv/bin/python bench/bench_deposition.py --out bench/deposition --report

Each case (soil, state, deposition, seed) is prepared and consolidated at 100 kPa (no shear) and
appended as one JSON line to OUT/cases.jsonl when done (a rerun skips the cases done). Two cases
run at a time, one thread each. ``n_full`` is n corrected for the wall layer of the reduced box
(n_full = n - 0.0058 / scale, measured on IB: bench/RESULTS.md).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed

from clumpcore.shear import DirectShear, ShearConfig, make_shear_specimen

WALL_LAYER = 0.0058        # n(scale) - n(full box) ~ WALL_LAYER / scale, measured on IB


def case_key(c: dict) -> str:
    mu = "" if c.get("rain_friction") is None else f"_mu{c['rain_friction']}"
    return f"{c['soil']}_{c['state']}_v{c['speed']}{mu}_s{c['seed']}"


def one(c: dict, scale: float, library: str | None) -> dict:
    speed = None if c["speed"] == "free" else float(c["speed"])
    over = {"rain_friction": float(c["rain_friction"])} if c.get("rain_friction") is not None else {}
    cfg = ShearConfig(preset=c["soil"], state=c["state"], scale=scale, seed=c["seed"], threads=1,
                      deposit_speed=speed, prep_checkpoint_steps=0, box_grains=0.0, **over)
    from clumpcore.library import ClumpLibrary
    lib = ClumpLibrary.open(library) if library else None
    t0 = time.perf_counter()
    spec, psd = make_shear_specimen(cfg, lib)
    ds = DirectShear(spec, cfg, out=None, progress=False, psd=psd)
    ds.prepare()
    t_rain = time.perf_counter() - t0
    drop = ds.info["column_top_mm"] * 1e-3
    ds.consolidate()
    i = ds.info
    g = 9.81 * cfg.rain_gravity
    v_fall = math.sqrt(2 * g * max(drop - i["height_mm"] * 1e-3, 0.0))
    return {**c, "scale": scale, "n": i["n_consolidated"], "n_full": i["n_consolidated"] - WALL_LAYER / scale,
            "height_mm": i["height_mm"], "N": i["N"], "pebbles": i["pebbles"],
            "column_top_mm": i["column_top_mm"],
            "impact_speed_max": speed if speed is not None else v_fall,
            "energy_per_kg_max": 0.5 * (speed if speed is not None else v_fall) ** 2,
            "rain_steps": i["steps_prepare"], "consolidate_steps": i["steps_consolidate"],
            "wall_s_rain": round(t_rain, 1), "wall_s": round(time.perf_counter() - t0, 1),
            "rain_end": i.get("rain_end"), "coordination": i["coordination_consolidated"]}


def report(path: str) -> dict:
    rows = [json.loads(x) for x in open(path)] if os.path.exists(path) else []
    table = {}
    for r in rows:
        k = f"{r['soil']} {r['state']} {r['speed']}" + ("" if r.get("rain_friction") is None
                                                          else f" rain friction {r['rain_friction']}")
        table.setdefault(k, []).append(r)
    out = {}
    for k, rs in table.items():
        ns = [r["n"] for r in rs]
        out[k] = {"n": round(sum(ns) / len(ns), 4), "n_full": round(sum(r["n_full"] for r in rs) / len(rs), 4),
                  "seeds": len(rs), "impact_speed_max": round(max(r["impact_speed_max"] for r in rs), 2),
                  "rain_steps": int(sum(r["rain_steps"] for r in rs) / len(rs)),
                  "wall_s": round(sum(r["wall_s"] for r in rs) / len(rs), 1)}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--soils", nargs="+", default=["IB:dense", "IB:loose", "30A:dense", "IIA:dense", "GB:dense"],
                    help="SOIL:STATE")
    ap.add_argument("--speeds", nargs="+", default=["free", "2", "0.5"],
                    help="'free' (free fall under rain_gravity) or terminal speeds in m/s")
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--rain-friction", type=float, default=None,
                    help="friction while raining only (then the state's for the consolidation)")
    ap.add_argument("--scale", type=float, default=0.15)
    ap.add_argument("--library")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", required=True)
    ap.add_argument("--report", action="store_true")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    path = os.path.join(a.out, "cases.jsonl")
    if not a.report:
        done = {case_key(json.loads(x)) for x in open(path)} if os.path.exists(path) else set()
        cases = [{"soil": s.split(":")[0], "state": s.split(":")[1], "speed": v, "seed": k,
                  "rain_friction": a.rain_friction}
                 for k in range(a.seeds) for v in a.speeds for s in a.soils]
        todo = [c for c in cases if case_key(c) not in done]
        with ProcessPoolExecutor(a.workers) as ex:
            futs = {ex.submit(one, c, a.scale, a.library): c for c in todo}
            for f in as_completed(futs):
                try:
                    row = f.result()
                except Exception as e:      # a failed case is reported, the others go on
                    print(json.dumps({**futs[f], "error": f"{type(e).__name__}: {e}"}), flush=True)
                    continue
                with open(path, "a") as fh:
                    fh.write(json.dumps(row) + "\n")
                print(json.dumps(row), flush=True)
    json.dump(report(path), sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
