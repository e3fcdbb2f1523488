"""How well a clump library supplies each paper soil's (R, S) distribution, before and after the
targeted extension (`clumpcore library extend`). Works on a copy; prints JSON.

    .venv/bin/python bench/bench_supply.py LIB.h5 [--keep EXTENDED.h5]
"""
import argparse
import json
import os
import shutil
import tempfile
import time

import clumpcore as cc
from clumpcore.sampling import supply
from clumpcore.library import extend_for_presets
from clumpcore.specimen import PRESETS, preset


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("library")
    ap.add_argument("--keep", help="keep the extended copy here")
    a = ap.parse_args()
    soils = [n for n in PRESETS if not PRESETS[n].get("discs")]
    with tempfile.TemporaryDirectory() as td:
        work = os.path.join(td, "lib.h5")
        shutil.copyfile(a.library, work)
        with cc.ClumpLibrary.open(work) as lib:
            n0 = len(lib)
            alone = {s: supply(lib.counts(), preset(s)[1]) for s in soils}   # each against the original
        t = time.perf_counter()
        rep = extend_for_presets(work, soils, progress=False)
        wall = time.perf_counter() - t
        with cc.ClumpLibrary.open(work) as lib:
            n1 = len(lib)
            after = {s: supply(lib.counts(), preset(s)[1]) for s in soils}
        if a.keep:
            shutil.copyfile(work, a.keep)
    out = {"library": a.library, "clumps_before": n0, "clumps_after": n1, "extend_wall_s": round(wall, 1),
           "soils": {s: {"empty_mass_original": round(alone[s]["empty_mass"], 4),
                         "mean_shift_original": round(alone[s]["mean_shift"], 4),
                         "grains_made": rep.get(s, {}).get("grains_made", 0),
                         "clumps_added": rep.get(s, {}).get("clumps_added", 0),
                         "empty_mass_after": round(after[s]["empty_mass"], 4),
                         "mean_shift_after": round(after[s]["mean_shift"], 4),
                         "target_mean": [round(v, 3) for v in after[s]["target_mean"]],
                         "drawn_mean_original": [round(v, 3) for v in alone[s]["drawn_mean"]],
                         "drawn_mean_after": [round(v, 3) for v in after[s]["drawn_mean"]]}
                     for s in soils}}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
