"""Benchmark: build a clump library at scale, then time opening, querying and loading it.

    .venv/bin/python bench/bench_library.py --n 100000 --out /tmp/lib100k.h5 [--data ../shared/data/grains]

Prints JSON: build wall time and clumps per second on all cores, file size, open + one location
query (median of 20 fresh opens), load of all geometry, and the R-S map coverage reached.

    .venv/bin/python bench/bench_library.py --shape-check-modes --n 2000 [--data ../shared/data/grains]

builds the same grains with each shape check (off, record: the default, reject), --reps times in
turn, and prints the build time of each (median), how many clumps each files, measures and
leaves out, and how many recorded clumps miss their grain's R or S (the shape guard's
tolerances)."""
import argparse
import json
import os
import statistics
import sys
import time

import numpy as np

from clumpcore.library import ClumpLibrary


def _fresh(path):
    import shutil

    for p in (path, path + ".parts"):
        if os.path.isdir(p):
            shutil.rmtree(p)
        elif os.path.exists(p):
            os.unlink(p)


def shape_check_modes(a):
    modes = ("off", "record", "reject")
    times = {m: [] for m in modes}
    rows = {}
    for _ in range(a.reps):
        for m in modes:
            _fresh(a.out)
            t0 = time.perf_counter()
            lib = ClumpLibrary.build(a.out, sources=[a.data] if a.data else [], synthetic=a.n, seed=a.seed,
                                     chunk=64, shape_check=m, progress=False)
            times[m].append(time.perf_counter() - t0)
            rej = lib.rejected()
            rows[m] = {"mode": m, "filed": len(lib), "left_out": len(rej),
                       "left_out_by_shape_guard": sum(1 for r in rej if str(r[2]).startswith("shape guard")),
                       "measured": lib.shape_measured(), "recorded_misses": int(len(lib.shape_misses()))}
            lib.close()
    _fresh(a.out)
    base = statistics.median(times["off"])
    for m in modes:
        rows[m].update(build_s=statistics.median(times[m]), all_s=times[m], vs_off=statistics.median(times[m]) / base)
    print(json.dumps({"n": a.n, "data": a.data, "reps": a.reps, "cpus": os.cpu_count(),
                      "modes": [rows[m] for m in modes]}, indent=1))
    return 0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100_000, help="synthetic grains (half uniform, half targeted)")
    ap.add_argument("--out", default="/tmp/clumpcore-bench-library.h5")
    ap.add_argument("--data", default=None, help="real grain folder to add")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--shape-check-modes", action="store_true", help="time the three shape checks instead")
    ap.add_argument("--reps", type=int, default=3)
    a = ap.parse_args()
    if a.shape_check_modes:
        return shape_check_modes(a)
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
