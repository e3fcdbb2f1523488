"""Benchmark: the speed-accuracy trade of clumps, and measurement + clump time per grain.

    .venv/bin/python bench/bench_clump.py [--data ../shared/data/grains] [--real 40]

For AR targets 0.90 ... 0.995: median and 95th percentile of the circle count n_c, AR reached,
boundary deviation (Hausdorff and mean, units of d), |R_clump - R_grain| and time per grain, on
synthetic grains (analytic shapes at 256 px, several rotations) and on real grains when the
data folder is present. Prints JSON; --plot PNG draws the trade curve."""
import argparse
import json
import os
import statistics
import sys
import time

import numpy as np

import clumpcore as cc
from clumpcore import _core, synthetic as sy

TARGETS = [0.90, 0.93, 0.95, 0.97, 0.98, 0.99, 0.995]


def rotated(shape, ang):
    c, s = np.cos(ang), np.sin(ang)
    f = shape.sdf
    return sy.AnalyticShape(shape.name, lambda x, y: f(c * x + s * y, -s * x + c * y), shape.extent,
                            shape.R, shape.S, shape.r_ins, shape.area)


def synthetic_grains():
    shapes = [sy.ellipse(1, 0.6), sy.ellipse(1, 0.35), sy.rounded_rectangle(1, 0.5, 0.25),
              sy.rounded_rectangle(1, 0.3, 0.08), sy.rounded_polygon(3, 1, 0.25),
              sy.rounded_polygon(5, 1, 0.6), sy.rounded_polygon(6, 1, 0.15), sy.rounded_polygon(4, 1, 1.0)]
    out = []
    for s in shapes:
        for a in (0.0, 0.4, 1.1):
            out.append(cc.grains_from_mask(sy.rasterize(rotated(s, a), 256, offset=(0.3, 0.2)) > 0).grains[0])
    return out


def stats(v):
    v = np.asarray(v, float)
    v = v[np.isfinite(v)]
    return {"median": float(np.median(v)), "p95": float(np.percentile(v, 95))} if len(v) else None


def trade(grains, targets, with_R=True, guard=True):
    rows = []
    for t in targets:
        n, ar, haus, mean, dR, dt = [], [], [], [], [], []
        for g in grains:
            t0 = time.perf_counter()
            tol = {} if guard else {"r_tol": None, "s_tol": None}
            c = cc.make_clump(g, ar=t, measure_self=with_R, **tol)
            dt.append(time.perf_counter() - t0)
            n.append(c.n_c), ar.append(c.ar), haus.append(c.hausdorff), mean.append(c.mean_dev)
            if with_R:
                dR.append(abs(c.R - c.R_grain))
        row = {"target_ar": t, "shape_guard": guard and t >= 0.99, "n_c": stats(n), "ar": stats(ar), "hausdorff": stats(haus),
               "mean_dev": stats(mean), "ms_per_grain": 1e3 * statistics.median(dt)}
        if with_R:
            row["abs_dR"] = stats(dR)
        rows.append(row)
    return rows


def timing(grains, reps=3):
    """measure alone vs measure + clump (one thread, default settings), median per grain"""
    rp, cp = cc.params(), cc.clump_params()
    tm, tc = [], []
    for _ in range(reps):
        for g in grains:
            t0 = time.perf_counter()
            _core.measure(g.outline, rp)
            t1 = time.perf_counter()
            _core.make_clump(g.outline, cp, rp)
            t2 = time.perf_counter()
            tm.append(t1 - t0), tc.append(t2 - t1)
    return {"measure_ms": 1e3 * statistics.median(tm), "measure_plus_clump_ms": 1e3 * statistics.median(tc)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default=os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data", "grains"))
    ap.add_argument("--real", type=int, default=40, help="number of real grains (largest first)")
    ap.add_argument("--plot")
    a = ap.parse_args()
    syn = synthetic_grains()
    res = {"synthetic": {"grains": len(syn), "trade": trade(syn, TARGETS) + trade(syn, [0.995], guard=False),
                         "timing_256px": timing(syn)}}
    path = os.path.join(a.data, "barton_creek_mask.png")
    if os.path.exists(path):
        gs = cc.read_grains(path, min_area=2000).grains
        gs = sorted(gs, key=lambda g: -g.area_px)[:a.real]
        res["real"] = {"source": "barton_creek_mask.png (largest grains)", "grains": len(gs),
                       "d_px_median": float(np.median([2 * np.sqrt(g.area_px / np.pi) for g in gs])),
                       "trade": trade(gs, TARGETS) + trade(gs, [0.995], guard=False), "timing": timing(gs, 1)}
    print(json.dumps(res, indent=1))
    if a.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axs = plt.subplots(1, 3, figsize=(11, 3.3))
        for key, style in (("synthetic", "o-"), ("real", "s--")):
            if key not in res:
                continue
            tr = [r for r in res[key]["trade"] if r["shape_guard"] or r["target_ar"] < 0.99]
            x = [r["target_ar"] for r in tr]
            axs[0].plot(x, [r["n_c"]["median"] for r in tr], style, label=f"{key} median")
            axs[0].plot(x, [r["n_c"]["p95"] for r in tr], style, alpha=0.4, label=f"{key} p95")
            axs[1].plot([r["n_c"]["median"] for r in tr], [r["mean_dev"]["median"] for r in tr], style, label=key)
            axs[2].plot(x, [r["abs_dR"]["median"] for r in tr], style, label=key)
        axs[0].set_xlabel("target AR"), axs[0].set_ylabel("circles n_c"), axs[0].legend(fontsize=7)
        axs[1].set_xlabel("median n_c"), axs[1].set_ylabel("mean boundary deviation / d"), axs[1].set_yscale("log")
        axs[2].set_xlabel("target AR"), axs[2].set_ylabel("median |R_clump - R_grain|")
        fig.tight_layout()
        fig.savefig(a.plot, dpi=110)


if __name__ == "__main__":
    sys.exit(main())
