"""Robustness check: many random point lists through cc.measure, each either measured to
in-range numbers or refused with a ValueError; prints JSON with the slowest call and the refusals
by reason. (tests/test_shape.py runs 150 fixed examples of the same strategy in CI.)

    .venv/bin/python bench/fuzz_measure.py [--examples 4000] [--seed 0]"""
import argparse
import collections
import json
import math
import re
import sys
import time

import numpy as np
from hypothesis import HealthCheck, given, seed, settings, strategies as st

import clumpcore as cc

POINTS = st.lists(st.tuples(st.one_of(st.floats(-1e3, 1e3), st.sampled_from([math.nan, math.inf])),
                            st.floats(-1e3, 1e3)), min_size=0, max_size=40)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--examples", type=int, default=4000)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    stats = {"measured": 0, "refused": collections.Counter(), "slowest_s": 0.0, "slowest_input": None}

    @seed(a.seed)
    @settings(max_examples=a.examples, deadline=None, database=None, suppress_health_check=list(HealthCheck))
    @given(POINTS)
    def run(pts):
        arr = np.array(pts, float).reshape(-1, 2)
        t = time.perf_counter()
        try:
            m = cc.measure(arr)
            assert m.area > 0 and 0 < m.S <= 1 + 1e-12 and m.r_ins > 0
            assert math.isnan(m.R) or 0 < m.R <= 1 + 1e-12
            stats["measured"] += 1
        except ValueError as e:
            stats["refused"][re.sub(r"\(.*?\)|-?\d[\d.e+-]*", "#", str(e))[:80]] += 1
        dt = time.perf_counter() - t
        if dt > stats["slowest_s"]:
            stats["slowest_s"], stats["slowest_input"] = dt, pts

    run()
    stats["refused"] = dict(stats["refused"].most_common(12))
    print(json.dumps(stats, indent=1, default=float))


if __name__ == "__main__":
    sys.exit(main())
