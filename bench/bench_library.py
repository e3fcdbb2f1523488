"""Benchmark: build a clump library at scale, then time opening, querying and loading it.

    .venv/bin/python bench/bench_library.py --n 100000 --out /tmp/lib100k.h5 [--data ../shared/data/grains]

Prints JSON: build wall time and clumps per second on all cores, file size, open + one location
query (median of 20 fresh opens), load of all geometry, and the R-S map coverage reached."""
import argparse
import json
import os
import statistics
import sys
import time

import numpy as np

from clumpcore.library import ClumpLibrary


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100_000, help="synthetic grains (half uniform, half targeted)")
    ap.add_argument("--out", default="/tmp/clumpcore-bench-library.h5")
    ap.add_argument("--data", default=None, help="real grain folder to add")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    for p in (a.out, a.out + ".parts"):
        if os.path.isdir(p):
            import shutil
            shutil.rmtree(p)
        elif os.path.exists(p):
            os.unlink(p)
    t0 = time.perf_counter()
    lib = ClumpLibrary.build(a.out, sources=[a.data] if a.data else [], synthetic=a.n // 2,
                             targeted=a.n - a.n // 2, seed=a.seed, chunk=256)
    build_s = time.perf_counter() - t0
    n = len(lib)
    occupied = np.argwhere(lib.counts() > 0)
    lib.close()
    opens = {True: [], False: []}
    for verify in (True, False):     # full validation on open (the default), and the map alone
        for k in range(20):
            t = time.perf_counter()
            with ClumpLibrary.open(a.out, verify=verify) as lb:
                rl, sl = occupied[k % len(occupied)]
                keys = lb.at(rl, sl)
                lb.get(keys[0])
            opens[verify].append(time.perf_counter() - t)
    with ClumpLibrary.open(a.out) as lb:
        t = time.perf_counter()
        xy, r, corner, off = lb.load_geometry()
        load_s = time.perf_counter() - t
        q = []
        for k in range(200):
            rl, sl = occupied[(7 * k) % len(occupied)]
            t = time.perf_counter()
            lb.at(rl, sl)
            q.append(time.perf_counter() - t)
        res = {"clumps": n, "rejected": len(lb.rejected()), "build_s": build_s,
               "clumps_per_s": n / build_s, "cores": os.cpu_count(),
               "file_MB": os.path.getsize(a.out) / 2**20, "circles": int(off[-1]),
               "open_verified_plus_query_ms_median": 1e3 * statistics.median(opens[True]),
               "open_map_only_plus_query_ms_median": 1e3 * statistics.median(opens[False]),
               "location_query_us_median": 1e6 * statistics.median(q),
               "load_all_geometry_s": load_s, "coverage_R0.1-0.9_S0.2-1.0": lb.coverage(),
               "n_c_median": float(np.median(lb.n_c))}
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    sys.exit(main())
