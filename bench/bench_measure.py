"""Benchmark: measurement time per grain at 64, 256 and 1024 px, one thread and all cores,
plus accuracy against exact answers; optionally partimorph (peer) on the same grains.

    .venv/bin/python bench/bench_measure.py [--peer /path/to/python3.12-with-partimorph]

Prints one JSON object. Timings are medians of repeated runs (machines are noisy)."""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import clumpcore as cc
from clumpcore import _core, synthetic as sy

SHAPES = [sy.disc(), sy.rounded_polygon(4, 1, 0.3, 0.3), sy.rounded_polygon(3, 1, 0.25, 0.2),
          sy.rounded_rectangle(1, 0.5, 0.25, 0.4), sy.rounded_polygon(6, 1, 0.15, 0.1),
          sy.ellipse(1, 0.6)]

# rectangles whose four corners have their own radii (0 to 0.75 r_ins, seeded): Wadell's mean
# weighs every corner alike, so a weighting that favours sharp corners shows here (on SHAPES
# every corner of a grain is alike and such a weighting cancels)
_rng = np.random.default_rng(7)
UNEQUAL = [sy.rectangle_with_corners(1.0, hy, _rng.uniform(0, 0.75 * hy, 4), angle=0.3 + 0.5 * k)
           for hy in (0.5, 0.7) for k in range(4)]
# the corner settings of version 0.2 (the baseline, measured in the same run)
V02 = dict(corner_softness=1.0, run_hysteresis=0.0, smoothing_phases=1, resolved_radius_px=0.0)


def unequal_section(dpx=256):
    gs = [cc.grains_from_mask(sy.rasterize(s, dpx, offset=(0.17, 0.29)) > 0).grains[0] for s in UNEQUAL]
    out = {"shapes": len(gs), "d_px": dpx}
    for name, kw in (("default", {}), ("v0.2_corner_settings", V02)):
        e = np.abs([cc.measure(g, **kw).R - s.R for g, s in zip(gs, UNEQUAL)])
        out[name] = {"R_abs_err_median": float(np.median(e)), "R_abs_err_max": float(np.max(e)),
                     "within_0.03": int(np.sum(e <= 0.03))}
    return out


def grains_at(dpx):
    return [cc.grains_from_mask(sy.rasterize(s, dpx) > 0).grains[0] for s in SHAPES]


def time_mic(outlines, method, reps):
    """median over outlines of the median time of one max_inscribed_circle call"""
    per = []
    for o in outlines:
        ts = []
        for _ in range(reps):
            t = time.perf_counter()
            _core.max_inscribed_circle(o, method)
            ts.append(time.perf_counter() - t)
        per.append(statistics.median(ts))
    return statistics.median(per)


def tiny_section(reps):
    """time of the slowest grain at 10-48 px (four shapes each): every pixel floor on the
    windows spans most of such an outline"""
    out = {}
    for dpx in (10, 12, 16, 20, 24, 32, 48):
        gs = [cc.grains_from_mask(sy.rasterize(s, dpx) > 0, min_area=4).grains[0]
              for s in (sy.disc(), sy.rounded_polygon(3, 1, 0.2), sy.rounded_rectangle(1, 0.4, 0.1, angle=0.4),
                        sy.rounded_polygon(6, 1, 0.15))]
        per = []
        for g in gs:
            cc.measure(g)
            ts = []
            for _ in range(reps):
                t = time.perf_counter()
                cc.measure(g)
                ts.append(time.perf_counter() - t)
            per.append(statistics.median(ts))
        out[dpx] = {"ms_slowest": 1e3 * max(per), "ms_median": 1e3 * statistics.median(per)}
    return out


def mic_section(outlines, reps):
    """the default MIC (branch and bound) against CGAL's segment Voronoi diagram, same outlines"""
    new, sdg = time_mic(outlines, "auto", reps), time_mic(outlines, "sdg", reps)
    diff = max(abs(_core.max_inscribed_circle(o).r - _core.max_inscribed_circle(o, "sdg").r)
               / _core.max_inscribed_circle(o, "sdg").r for o in outlines)
    return {"grains": len(outlines), "ms_bnb": 1e3 * new, "ms_segment_voronoi": 1e3 * sdg,
            "speedup": sdg / new, "max_rel_diff_r": diff}


def time_batch(grains, threads, reps):
    ts = []
    for _ in range(reps):
        t = time.perf_counter()
        cc.measure_many(grains, threads=threads, progress=False)
        ts.append((time.perf_counter() - t) / len(grains))
    return statistics.median(ts)


PEER = r'''
import json, sys, time, cv2
import partimorph
out = []
for p in json.loads(sys.argv[1]):
    mask = cv2.imread(p, cv2.IMREAD_GRAYSCALE) > 0
    partimorph.analyze_mask(mask)                      # warm-up (imports, caches)
    ts = []
    for _ in range(3):
        t = time.perf_counter()
        r = partimorph.analyze_mask(mask)
        ts.append(time.perf_counter() - t)
    ts.sort()
    out.append({"t": ts[1], "R": r["roundness"]["val"], "S_aspect": r["aspect_ratio"]["val"]})
print(json.dumps(out))
'''


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--peer", help="python with partimorph installed")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--only", choices=["tiny"], help="just the tiny-grain timing section")
    ap.add_argument("--data", default=os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data", "grains"))
    a = ap.parse_args()
    if a.only == "tiny":
        print(json.dumps({"version": cc.__version__, "tiny": tiny_section(a.reps)}, indent=1))
        return
    res = {"machine_cores": os.cpu_count(), "sizes": {}, "mic": {}}
    res["tiny"] = tiny_section(a.reps)
    for dpx in (64, 256, 1024):
        gs = grains_at(dpx) * (8 if dpx <= 256 else 2)
        t1 = time_batch(gs, 1, a.reps)
        tn = time_batch(gs, 0, a.reps)
        ms, _ = cc.measure_many(gs[:len(SHAPES)], progress=False)
        errs = [abs(m.R - s.R) for m, s in zip(ms, SHAPES) if np.isfinite(s.R) and np.isfinite(m.R)]
        res["mic"][f"synthetic_{dpx}px"] = mic_section([g.outline for g in gs[:len(SHAPES)]], a.reps)
        res["sizes"][dpx] = {"ms_per_grain_1thread": 1e3 * t1, "ms_per_grain_all_cores": 1e3 * tn,
                             "speedup_all_cores": t1 / tn, "R_abs_err_median": float(np.median(errs)),
                             "R_abs_err_max": float(np.max(errs))}
    res["unequal_corners"] = unequal_section()
    real = os.path.join(a.data, "barton_creek_mask.png")
    if os.path.exists(real):
        gs = sorted(cc.read_grains(real, min_area=2000).grains, key=lambda g: -g.area_px)[:40]
        res["real"] = {"source": "barton_creek_mask.png, 40 largest grains",
                       "d_px_median": float(np.median([2 * np.sqrt(g.area_px / np.pi) for g in gs])),
                       "ms_per_grain_1thread": 1e3 * time_batch(gs, 1, a.reps)}
        res["mic"]["real"] = mic_section([g.outline for g in gs], a.reps)
    if a.peer:
        with tempfile.TemporaryDirectory() as d:
            import cv2
            paths = []
            for i, s in enumerate(SHAPES + UNEQUAL):
                p = os.path.join(d, f"g{i}.png")
                cv2.imwrite(p, sy.rasterize(s, 256, offset=(0.0, 0.0) if i < len(SHAPES) else (0.17, 0.29)) * 255)
                paths.append(p)
            r = subprocess.run([a.peer, "-c", PEER, json.dumps(paths)], capture_output=True, text=True)
            if r.returncode != 0:
                res["peer"] = {"error": r.stderr[-500:]}
            else:
                peer = json.loads(r.stdout)
                ours, _ = cc.measure_many([cc.grains_from_mask(cv2.imread(p, 0) > 0).grains[0]
                                           for p in paths], progress=False)
                rows = [{"shape": s.name, "R_exact": s.R, "R_clumpcore": m.R, "R_partimorph": x["R"],
                         "S_exact": s.S, "S_clumpcore": m.S, "S_partimorph_aspect": x["S_aspect"]}
                        for s, m, x in zip(SHAPES, ours, peer)]
                uneq = [(abs(m.R - s.R), abs(x["R"] - s.R))
                        for s, m, x in zip(UNEQUAL, ours[len(SHAPES):], peer[len(SHAPES):])]
                res["unequal_corners"]["partimorph_same_images"] = {
                    "R_abs_err_median_clumpcore": float(np.median([u[0] for u in uneq])),
                    "R_abs_err_max_clumpcore": float(np.max([u[0] for u in uneq])),
                    "R_abs_err_median_partimorph": float(np.median([u[1] for u in uneq])),
                    "R_abs_err_max_partimorph": float(np.max([u[1] for u in uneq]))}
                peer = peer[:len(SHAPES)]
                ok = [r for r in rows if np.isfinite(r["R_exact"])]
                res["peer"] = {"tool": "partimorph", "grains_256px": rows,
                               "R_abs_err_median_clumpcore": float(np.median([abs(r["R_clumpcore"] - r["R_exact"]) for r in ok])),
                               "R_abs_err_median_partimorph": float(np.median([abs(r["R_partimorph"] - r["R_exact"]) for r in ok])),
                               "ms_per_grain_median": 1e3 * statistics.median(x["t"] for x in peer)}
                res["peer"]["speed_ratio_clumpcore_vs_peer_256px"] = (
                    res["peer"]["ms_per_grain_median"] / res["sizes"][256]["ms_per_grain_1thread"])
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    sys.exit(main())
