"""Benchmark: time to draw a 40,000-particle specimen from a large library (fresh open), with
the same draw from the paper's smaller vessel for reference.

    .venv/bin/python bench/bench_specimen.py --library /tmp/lib100k.h5
"""
import argparse
import json
import statistics
import sys
import time

from clumpcore.library import ClumpLibrary
from clumpcore.specimen import compare, make_specimen, preset


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--library", required=True)
    ap.add_argument("--reps", type=int, default=5)
    a = ap.parse_args()
    psd, shape, _ = preset("IB")
    out = {}
    for name, vessel in (("paper_100x48mm", (100, 48)), ("40k_180x88mm", (180, 88))):
        ts = []
        for r in range(a.reps):
            t = time.perf_counter()
            with ClumpLibrary.open(a.library) as lib:
                sp = make_specimen(lib, psd, shape, vessel_mm=vessel, seed=r)
            ts.append(time.perf_counter() - t)
        out[name] = {"N": sp.N, "seconds_median": statistics.median(ts), **compare(sp, psd, shape),
                     "empty_mass": sp.info["empty_mass"], "mean_shift": sp.info["mean_shift"]}
    with ClumpLibrary.open(a.library) as lib:
        out["library_clumps"] = len(lib)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    sys.exit(main())
