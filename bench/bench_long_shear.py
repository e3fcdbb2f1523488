"""The same consolidated specimens sheared longer: does the critical state, which should not depend
on the initial density, show the grain-shape effects the peak hides? A controlled experiment: each
test of a finished study (its ``checkpoints/consolidated.h5``) is sheared again from the same
state with only ``--shear-fraction`` changed, and the measures of both runs are put side by side.

    .venv/bin/python bench/bench_long_shear.py bench/measures_0.12 --shear-fraction 0.25 \
        --out bench/long_shear_0.12 --workers 2

Each reshear runs in its own folder under --out (resumable: a rerun continues unfinished ones from
their checkpoints and reads finished ones back). Prints JSON: per test the measures of the study's
run and of the long one, per soil their means and seed-to-seed standard deviations, and the
soil-to-soil differences with standard errors (pairwise against the first soil given by --ref).
"""
from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np

MEASURES = ("phi_p", "phi_split_peak", "phi_mob", "phi_band_peak", "phi_band_mob", "phi_band_cs", "phi_cs",
            "psi_max", "n_cs", "n_consolidated")


def reshear(src: str, dst: str, fraction: float) -> dict:
    """Shear ``src``'s consolidated specimen to ``fraction`` x the box length into ``dst``."""
    from clumpcore.shear import DirectShear
    res = os.path.join(dst, "results.json")
    if not os.path.exists(res):
        if os.path.isdir(os.path.join(dst, "checkpoints")) and os.listdir(os.path.join(dst, "checkpoints")):
            DirectShear.resume(dst, progress=False, threads=1).run()
        else:
            os.makedirs(dst, exist_ok=True)
            ds = DirectShear.from_checkpoint(os.path.join(src, "checkpoints", "consolidated.h5"), dst, False)
            ds.cfg.shear_fraction = fraction
            ds.set_threads(1)
            ds.shear()
    with open(res) as f:
        return json.load(f)


def _stats(v):
    v = np.array([x for x in v if x is not None and math.isfinite(x)], float)
    return {"mean": float(v.mean()) if len(v) else None, "sd": float(v.std(ddof=1)) if len(v) > 1 else None,
            "n": int(len(v))}


def _one(job) -> dict:
    src, dst, fraction = job
    try:
        return {"results": reshear(src, dst, fraction)}
    except Exception as e:       # one failed reshear is recorded, the others go on
        return {"error": f"{type(e).__name__}: {e}"}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("study", help="a study folder whose tests kept their consolidated checkpoints")
    ap.add_argument("--out", required=True)
    ap.add_argument("--shear-fraction", type=float, default=0.25)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--seeds", type=int, nargs="+", help="only these seeds (default: every finished test)")
    ap.add_argument("--ref", default="IIA", help="the soil the others are compared with")
    a = ap.parse_args()
    tests = sorted(d for d in os.listdir(os.path.join(a.study, "tests"))
                   if os.path.exists(os.path.join(a.study, "tests", d, "checkpoints", "consolidated.h5"))
                   and os.path.exists(os.path.join(a.study, "tests", d, "results.json"))
                   and (a.seeds is None or int(d.rsplit("_seed", 1)[1]) in a.seeds))
    if not tests:
        raise SystemExit(f"{a.study}: no finished test with its consolidated checkpoint")
    # seed by seed, so a partial run already compares every soil
    tests.sort(key=lambda d: (int(d.rsplit("_seed", 1)[1]), d))
    jobs = [(os.path.join(a.study, "tests", t), os.path.join(a.out, t), a.shear_fraction) for t in tests]
    os.makedirs(a.out, exist_ok=True)
    with ProcessPoolExecutor(max(1, a.workers), mp_context=multiprocessing.get_context("spawn")) as pool:
        got = list(pool.map(_one, jobs))
    rows, failed = [], {}
    for t, g in zip(tests, got):
        if "error" in g:
            failed[t] = g["error"]
            continue
        lr = g["results"]
        with open(os.path.join(a.study, "tests", t, "results.json")) as f:
            sr = json.load(f)
        soil, seed = t.rsplit("_seed", 1)
        rows.append({"soil": soil, "seed": int(seed), "short": {k: sr.get(k) for k in MEASURES},
                     "long": {k: lr.get(k) for k in MEASURES},
                     "dilation_cs": {"short": sr.get("dilation_cs"), "long": lr.get("dilation_cs")},
                     "shear_s": {"short": sr["wall_s"]["shear"], "long": lr["wall_s"]["shear"]},
                     "shear_fraction": {"short": sr["config"]["shear_fraction"], "long": lr["config"]["shear_fraction"]}})
    soils = list(dict.fromkeys(r["soil"] for r in rows))
    per = {s: {run: {k: _stats([r[run][k] for r in rows if r["soil"] == s]) for k in MEASURES}
               for run in ("short", "long")} for s in soils}
    diff = {}
    for s in soils:
        if s == a.ref or a.ref not in per:
            continue
        diff[f"{s} - {a.ref}"] = {}
        for run in ("short", "long"):
            d = {}
            for k in MEASURES:
                x, y = per[s][run][k], per[a.ref][run][k]
                if x["mean"] is None or y["mean"] is None or not x["sd"] or not y["sd"]:
                    continue
                d[k] = {"diff": x["mean"] - y["mean"],
                        "se": math.sqrt(x["sd"] ** 2 / x["n"] + y["sd"] ** 2 / y["n"])}
            diff[f"{s} - {a.ref}"][run] = d
    print(json.dumps({"study": a.study, "shear_fraction": a.shear_fraction, "rows": rows, "failed": failed,
                      "soils": per, "differences": diff}, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
