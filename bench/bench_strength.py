"""Which strength measure sees grain shape: the paper's T/P against the friction mobilised on the
split plane, on the same tests (controlled: the same box, preparation and settings for every soil).

    .venv/bin/python bench/bench_strength.py --soils CG IIA IIA_0.32 --seeds 2 --scale 0.2 --out bench/strength
    .venv/bin/python bench/bench_strength.py --out bench/strength --report     # the table of what is done

Each test runs in its own folder under --out (resumable: a rerun continues unfinished tests and
reads finished ones back). Prints one JSON line per test and, at the end, per soil the mean and
seed-to-seed standard deviation of each measure, and the joint R + S slopes over the soils run.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

from clumpcore.shear import DirectShear, ShearConfig, run_test
from clumpcore.soils import SOIL_TABLE, is_discs

MEASURES = ("phi_mob", "phi_split_peak", "phi_p", "psi_max", "psi_p", "phi_cs", "n_consolidated")


def one(out: str, soil: str, seed: int, scale: float, over: dict, library=None) -> dict:
    d = os.path.join(out, f"{soil}_seed{seed}")
    res = os.path.join(d, "results.json")
    if not os.path.exists(res):
        if os.path.isdir(os.path.join(d, "checkpoints")):
            DirectShear.resume(d, progress=False).run()
        else:
            run_test(ShearConfig(preset=soil, scale=scale, seed=seed, **over), out=d, progress=False,
                     library=library)
    with open(res) as f:
        r = json.load(f)
    row = {"soil": soil, "seed": seed, **{k: r.get(k) for k in MEASURES},
           "wall_s": round(sum(r["wall_s"].values()), 1), "N": r["N"], **SOIL_TABLE.get(soil, {})}
    return row


def summary(rows: list) -> dict:
    per = {}
    for soil in dict.fromkeys(r["soil"] for r in rows):
        rs = [r for r in rows if r["soil"] == soil]
        per[soil] = {k: (round(float(np.mean([r[k] for r in rs if r[k] is not None])), 3),
                         round(float(np.std([r[k] for r in rs if r[k] is not None], ddof=1)), 3)
                         if len(rs) > 1 else None) for k in MEASURES}
    clumps = [r for r in rows if not is_discs(r["soil"])]
    slopes = {}
    if len({(r["Rm"], r["Sm"]) for r in clumps}) >= 3 and len(clumps) >= 4:
        X = np.column_stack([[r["Rm"] for r in clumps], [r["Sm"] for r in clumps], np.ones(len(clumps))])
        for k in MEASURES:
            y = np.array([r[k] for r in clumps], float)
            coef, *_ = np.linalg.lstsq(X, y, rcond=None)
            dof = len(y) - 3
            se = [None, None]
            if dof > 0:
                cov = float(((y - X @ coef) ** 2).sum()) / dof * np.linalg.inv(X.T @ X)
                se = [round(math.sqrt(cov[0, 0]), 2), round(math.sqrt(cov[1, 1]), 2)]
            slopes[k] = {"d/dR": round(float(coef[0]), 2), "se_R": se[0], "d/dS": round(float(coef[1]), 2),
                         "se_S": se[1]}
    return {"soils": per, "joint_fit_over_clump_soils": slopes}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--soils", nargs="+", default=["CG", "IIA", "IIA_0.32"])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--scale", type=float, default=0.2)
    ap.add_argument("--out", required=True)
    ap.add_argument("--report", action="store_true", help="run nothing: the table of the tests done")
    ap.add_argument("--friction-side", type=float, default=None)
    ap.add_argument("--mass-floor-mm", type=float, default=None)
    ap.add_argument("--threads", type=int, default=0, help="threads per test (0: all cores)")
    ap.add_argument("--library", help="clump library (default: the cached default library)")
    a = ap.parse_args()
    over = {} if a.friction_side is None else {"friction_side": a.friction_side}
    if a.mass_floor_mm is not None:
        over["mass_floor_mm"] = a.mass_floor_mm
    if a.threads:
        over["threads"] = a.threads
    rows = []
    t0 = time.time()
    for seed in range(a.seeds):
        for soil in a.soils:
            if a.report and not os.path.exists(os.path.join(a.out, f"{soil}_seed{seed}", "results.json")):
                continue
            row = one(a.out, soil, seed, a.scale, over, a.library)
            rows.append(row)
            print(json.dumps(row), flush=True)
    print(json.dumps({"scale": a.scale, "tests": len(rows), "wall_s": round(time.time() - t0, 1), **summary(rows)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
