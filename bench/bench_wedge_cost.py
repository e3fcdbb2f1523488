"""Benchmark: what 0.9.2's corner refits (rounded wedge, whole arcs) cost in measurement time,
against the same build with both off (0.9.1's fits), alternating in the same run, one thread,
median of 5 repeats per set. Prints one JSON line per set.

    .venv/bin/python bench/bench_wedge_cost.py
"""
import json
import sys
import time
from pathlib import Path

import numpy as np

import clumpcore as cc
from clumpcore import synthetic as sy

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_measure import SHAPES  # noqa: E402
from bench_noise import noisy_grains  # noqa: E402

OFF = dict(corner_wedge_flank=0, noise_arc_merge=0)   # 0.9.1's corner fits


def main():
    sets = {
        "noisy 1px 200px": [g for g, _ in noisy_grains(1.0, 4.0, 200, range(3))],
        "clean 256px": [cc.grains_from_mask(sy.rasterize(s, 256, offset=(0.17, 0.29)) > 0).grains[0]
                        for s in SHAPES] * 6,
        "library synthetic 128px": [cc.grains_from_mask(s.mask() > 0).grains[0]
                                    for s in sy.random_specs(200, seed=1)],
    }
    for name, gs in sets.items():
        t = {"on": [], "off": []}
        for _ in range(5):
            for k, kw in (("on", {}), ("off", OFF)):
                t0 = time.perf_counter()
                cc.measure_many(gs, progress=False, warn_resolution=False, threads=1, **kw)
                t[k].append((time.perf_counter() - t0) / len(gs))
        on, off = float(np.median(t["on"])), float(np.median(t["off"]))
        print(json.dumps({"version": cc.__version__, "set": name, "grains": len(gs),
                          "ms_per_grain": round(on * 1e3, 3), "ms_per_grain_0.9.1_fits": round(off * 1e3, 3),
                          "ratio": round(on / off, 3)}), flush=True)


if __name__ == "__main__":
    main()
