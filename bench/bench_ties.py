"""Benchmark: Krumbein-Sloss S near ties, candidate weighting against angle weighting.

Rounded triangles stretched 1.8 : 1 (corner radius 0.1, 0.25, 0.4 of the apothem, 16 base
angles) have two or three minimum-area-rectangle candidates (local minima of the rectangle area
over the angle) whose areas differ by 0.003 % to 5 %. Each is rasterised at 300 px and measured
with sphericity_ties="candidates" (default) and "angle" (0.6.0); the exact S is the minimum
rectangle of the exact outline (20,000 points). Errors are grouped by how much larger the
second-best exact candidate is than the best: below about three tie strips (0.2 %) the two
rectangles are a tie no raster decides, above it the minimum must win.

    .venv/bin/python bench/bench_ties.py [--out FILE]

Prints one JSON object and a markdown table on stderr."""
import argparse
import sys
import time
from pathlib import Path

import numpy as np

import clumpcore as cc

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import emit  # noqa: E402
from clumpcore import synthetic as sy


def stretched_triangle(rc, angle, stretch=1.8):
    base = sy.rounded_polygon(3, 1.0, rc, angle=angle)
    return sy.AnalyticShape(f"triangle rc {rc} angle {np.degrees(angle):.1f} stretched {stretch}",
                            lambda x, y, b=base: b.sdf(x / stretch, y), base.extent * stretch,
                            float("nan"), float("nan"), 1.0, base.area * stretch)


def _hull_indices(pts):
    """indices of the convex hull's vertices (the extents depend on them alone)"""
    import cv2

    return cv2.convexHull(pts.astype(np.float32), returnPoints=False).ravel()


def exact_candidates(shape, n=20000, m=20000):
    """(S of the minimum rectangle, relative area excess of the second-best local minimum)"""
    o = shape.outline(n)
    o = o[_hull_indices(o)]
    th = np.linspace(0, np.pi / 2, m, endpoint=False)
    cu, su = np.cos(th), np.sin(th)
    L = np.ptp(o[:, :1] * cu + o[:, 1:] * su, axis=0)
    W = np.ptp(-o[:, :1] * su + o[:, 1:] * cu, axis=0)
    A = L * W
    loc = [i for i in range(m) if A[i] <= A[i - 1] and A[i] <= A[(i + 1) % m]]
    order = sorted(loc, key=lambda i: A[i])
    best = order[0]
    S = float(min(L[best], W[best]) / max(L[best], W[best]))
    gap = float(A[order[1]] / A[best] - 1) if len(order) > 1 else float("inf")
    return S, gap


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path)
    a = ap.parse_args()
    t0 = time.perf_counter()
    rows = []
    for rc in (0.1, 0.25, 0.4):
        for ang in np.radians(np.arange(0, 120, 7.5)):
            shp = stretched_triangle(rc, ang)
            S0, gap = exact_candidates(shp)
            g = cc.grains_from_mask(sy.rasterize(shp, 300, offset=(0.1, 0.1)) > 0).grains[0]
            row = {"rc": rc, "angle_deg": float(np.degrees(ang)), "S_exact": S0, "second_candidate_excess": gap}
            for mode in ("candidates", "angle"):
                row[mode] = float(cc.measure(g, sphericity_ties=mode).S - S0)
            row["S_box"] = float(cc.measure(g).S_box - S0)
            rows.append(row)
    groups = {"tie (< 0.2 %)": [r for r in rows if r["second_candidate_excess"] < 0.002],
              "0.2-1 %": [r for r in rows if 0.002 <= r["second_candidate_excess"] < 0.01],
              ">= 1 %": [r for r in rows if r["second_candidate_excess"] >= 0.01]}
    summary = {}
    for k, rs in groups.items():
        if not rs:
            continue
        summary[k] = {"n": len(rs), **{f"{mode}_max_abs": float(max(abs(r[mode]) for r in rs))
                                       for mode in ("candidates", "angle", "S_box")},
                      **{f"{mode}_mean_abs": float(np.mean([abs(r[mode]) for r in rs]))
                         for mode in ("candidates", "angle", "S_box")}}
    out = {"version": cc.__version__, "date": time.strftime("%Y-%m-%d"), "wall_s": time.perf_counter() - t0,
           "summary": summary, "rows": rows}
    print("| second candidate | shapes | candidates (default): mean / max abs error | angle (0.6.0) | S_box |", file=sys.stderr)
    print("|---|---|---|---|---|", file=sys.stderr)
    for k, s in summary.items():
        print(f"| {k} | {s['n']} | {s['candidates_mean_abs']:.4f} / {s['candidates_max_abs']:.3f} | "
              f"{s['angle_mean_abs']:.4f} / {s['angle_max_abs']:.3f} | {s['S_box_mean_abs']:.4f} / {s['S_box_max_abs']:.3f} |",
              file=sys.stderr)
    emit(out, a.out)


if __name__ == "__main__":
    main()
