"""Benchmark: how roundness R and sphericity S drift as the image resolution falls, on real grains.

Real grains of at least --min-d px (the shared segmentation masks barton_creek_mask.png and
torrey_pines_beach_mask.png, cut grains refused) are downsampled by area averaging to target
equal-area diameters (a mask pixel is grain where more than half of it was) and measured
again; the change against the full-resolution R and S, per target size, is the bias curve.
R rises as resolution falls (small corners stop being resolved); the smallest size whose mean
R bias stays within --tolerance is what clumpcore.shape.R_MIN_D_PX is chosen from.

    .venv/bin/python bench/bench_resolution.py [--min-d 170] [--out FILE]

Prints one JSON object and a markdown table on stderr; skips (exit 0, a note) when the shared
data folder is absent."""
import argparse
import json
import math
import sys
import time
from pathlib import Path

import cv2
import numpy as np

import clumpcore as cc

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import emit  # noqa: E402

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "grains"
SIZES = (150, 120, 100, 86, 70, 60, 50, 43, 35, 30, 22)


def downsampled(g, d_target):
    """the grain's mask scaled so its equal-area diameter is about d_target px"""
    mask = cc.mask_of_outline(g.outline, pad=8).astype(np.float32)
    f = d_target / (2 * math.sqrt(g.area_px / math.pi))
    small = cv2.resize(mask, None, fx=f, fy=f, interpolation=cv2.INTER_AREA)
    small = cv2.copyMakeBorder((small > 0.5).astype(np.uint8), 6, 6, 6, 6, cv2.BORDER_CONSTANT, value=0)
    gs = cc.grains_from_mask(small > 0, min_area=10).grains
    return max(gs, key=lambda x: x.area_px) if gs else None


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, default=DATA)
    ap.add_argument("--min-d", dest="min_d", type=float, default=170.0)
    ap.add_argument("--tolerance", type=float, default=0.03, help="mean R bias accepted (default 0.03)")
    ap.add_argument("--out", type=Path)
    ap.add_argument("--params", default="{}", help='roundness parameters as JSON, e.g. the 0.6.0 corner finding: '
                    '\'{"noise_px": 0, "corner_merge_gap": -1, "sphericity_ties": "angle"}\'')
    a = ap.parse_args()
    files = [a.data / n for n in ("barton_creek_mask.png", "torrey_pines_beach_mask.png")]
    if not all(f.exists() for f in files):
        print(json.dumps({"skipped": f"no data in {a.data}"}))
        return 0
    t0 = time.perf_counter()
    grains = [g for f in files for g in cc.read_grains(str(f), min_area=2000).grains
              if 2 * math.sqrt(g.area_px / math.pi) >= a.min_d]
    kw = json.loads(a.params)
    full = [cc.measure(g, **kw) for g in grains]
    rows = []
    for d in SIZES:
        dR, dS, n_fail = [], [], 0
        for g, m in zip(grains, full):
            small = downsampled(g, d)
            try:
                ms = cc.measure(small, **kw)
            except (ValueError, AttributeError):
                n_fail += 1
                continue
            if not (math.isfinite(ms.R) and math.isfinite(m.R)):
                n_fail += 1
                continue
            dR.append(ms.R - m.R)
            dS.append(ms.S - m.S)
        dR, dS = np.array(dR), np.array(dS)
        rows.append({"d_px": d, "grains": int(dR.size), "failed": n_fail,
                     "R_bias_mean": float(dR.mean()), "R_bias_median": float(np.median(dR)),
                     "R_abs_p90": float(np.percentile(np.abs(dR), 90)),
                     "S_bias_mean": float(dS.mean()), "S_abs_p90": float(np.percentile(np.abs(dS), 90))})
        print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    ok = [r["d_px"] for r in rows if abs(r["R_bias_mean"]) <= a.tolerance]
    # the smallest size from which every larger tested size is also within tolerance
    reliable = None
    for r in sorted(rows, key=lambda r: -r["d_px"]):
        if abs(r["R_bias_mean"]) > a.tolerance:
            break
        reliable = r["d_px"]
    out = {"version": cc.__version__, "date": time.strftime("%Y-%m-%d"), "wall_s": time.perf_counter() - t0,
           "params": kw, "grains": len(grains), "full_d_px_median": float(np.median([m.d for m in full])),
           "full_R_mean": float(np.mean([m.R for m in full])), "tolerance": a.tolerance,
           "within_tolerance_from_d_px": reliable, "sizes_within": ok, "R_MIN_D_PX_in_use": cc.shape.R_MIN_D_PX,
           "rows": rows}
    print(f"{len(grains)} grains >= {a.min_d:g} px (median {out['full_d_px_median']:.0f} px, mean R {out['full_R_mean']:.3f})",
          file=sys.stderr)
    print("| d px | grains | mean R bias | median | 90th pct abs | mean S bias | 90th pct abs S |", file=sys.stderr)
    print("|---|---|---|---|---|---|---|", file=sys.stderr)
    for r in rows:
        print(f"| {r['d_px']} | {r['grains']} | {r['R_bias_mean']:+.3f} | {r['R_bias_median']:+.3f} | {r['R_abs_p90']:.3f} | "
              f"{r['S_bias_mean']:+.3f} | {r['S_abs_p90']:.3f} |", file=sys.stderr)
    emit(out, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
