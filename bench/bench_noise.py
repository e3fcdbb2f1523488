"""Benchmark: roundness R on noisy outlines, against the exact answers.

Segmentation masks are not clean rasters: their boundaries wander by 1-3 px. This script
rasterises the analytic shapes with exact R (bench_measure's SHAPES with finite R and its
UNEQUAL rectangles, 13 shapes) with the boundary displaced along its normal by a smooth
Gaussian random field (``synthetic.rasterize(noise_px=..., noise_corr_px=...)``: standard
deviation ``noise_px``, covariance exp(-r^2 / 2 corr^2)), at several amplitudes, correlation
lengths and sizes, three seeds each (pixel phase and noise field), and measures R

  * with the defaults (the outline's noise level estimated and the windows set from it), and
  * with ``noise_px=0`` (the outline taken as clean: 0.6.0's corner finding),

reporting the mean and max |R - R_exact| per setting and the estimated noise level.

    .venv/bin/python bench/bench_noise.py [--quick] [--out FILE] [--params JSON]

``--params``: measurement parameters for both columns (e.g. '{"corner_wedge_flank": 0,
"noise_arc_merge": 0}': 0.9.1's corner fits).

Prints one JSON object (and a markdown table on stderr). Seeds are fixed: the same run gives
the same numbers."""
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import clumpcore as cc
from clumpcore import synthetic as sy

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_measure import SHAPES, UNEQUAL  # noqa: E402
from _common import emit  # noqa: E402

EXACT = [s for s in SHAPES if np.isfinite(s.R)] + UNEQUAL
AMPLITUDES = (0.0, 0.5, 1.0, 2.0)
CORRELATIONS = (2.0, 4.0, 8.0)


def noisy_grains(amp, corr, d, seeds):
    """(grain, exact R) for every exact shape and seed; the largest component, holes filled
    (noise can pinch off a speck or close a pocket, as segmentation does)"""
    out = []
    for si, s in enumerate(EXACT):
        for sd in seeds:
            img = sy.rasterize(s, d, offset=(0.13 * sd, 0.37 * sd), noise_px=amp, noise_corr_px=corr,
                               seed=1000 * si + sd)
            gs = cc.grains_from_mask(img > 0, max_hole_px=1e9).grains
            out.append((max(gs, key=lambda g: g.area_px), s.R))
    return out


def errors(gs, **kw):
    ms, _ = cc.measure_many([g for g, _ in gs], progress=False, **kw)
    e = np.array([m.R - R for m, (_, R) in zip(ms, gs)])
    return e, np.array([m.noise_px for m in ms])


def summary(e):
    a = np.abs(e)
    return {"mean_abs": float(a.mean()), "max_abs": float(a.max()), "bias": float(e.mean()),
            "within_0.06": int((a <= 0.06).sum()), "n": int(a.size)}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="1 px at 4 px correlation and the clean set only, d 200")
    ap.add_argument("--sizes", type=int, nargs="*", default=[100, 200, 300])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--params", type=json.loads, default={}, help="measurement parameters (JSON)")
    a = ap.parse_args()
    settings = [(0.0, 4.0)] + [(amp, c) for amp in AMPLITUDES[1:] for c in CORRELATIONS]
    sizes = a.sizes
    if a.quick:
        settings, sizes = [(0.0, 4.0), (1.0, 4.0)], [200]
    seeds = range(a.seeds)
    t0 = time.perf_counter()
    rows = []
    for d in sizes:
        for amp, corr in settings:
            gs = noisy_grains(amp, corr, d, seeds)
            e_new, nz = errors(gs, **a.params)
            e_old, _ = errors(gs, **{**a.params, "noise_px": 0})
            rows.append({"d_px": d, "noise_px": amp, "corr_px": corr, "shapes": len(EXACT),
                         "estimated_noise_median": float(np.median(nz)),
                         "default": summary(e_new), "as_clean": summary(e_old)})
            print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    out = {"version": cc.__version__, "date": time.strftime("%Y-%m-%d"), "wall_s": time.perf_counter() - t0,
           "params": a.params, "rows": rows}
    print("| d px | noise px | corr px | est. level | default: mean / max abs error | as clean (noise_px=0): mean / max |",
          file=sys.stderr)
    print("|---|---|---|---|---|---|", file=sys.stderr)
    for r in rows:
        n, o = r["default"], r["as_clean"]
        print(f"| {r['d_px']} | {r['noise_px']:g} | {r['corr_px']:g} | {r['estimated_noise_median']:.2f} | "
              f"{n['mean_abs']:.3f} / {n['max_abs']:.2f} | {o['mean_abs']:.3f} / {o['max_abs']:.2f} |", file=sys.stderr)
    emit(out, a.out)


if __name__ == "__main__":
    main()
