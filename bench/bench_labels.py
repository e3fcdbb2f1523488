"""Reading a large label image: per-label bounding boxes against the 0.5.0 way (each label
compared with the whole image) and against the same grains as a 0/1/2 mask (JSON on stdout).

    .venv/bin/python bench/bench_labels.py                       # 5472 x 3648 px, about 4,400 grains
    .venv/bin/python bench/bench_labels.py --width 2000 --height 1500

The label image is synthetic: touching ellipses of random size and orientation on a jittered
lattice (seeded), int32 labels in shuffled order; the 0/1/2 mask of it draws a boundary line (2)
between neighbouring labels. The 0.5.0 method is timed on --old-sample labels and scaled to all.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

import clumpcore as cc
from clumpcore.image import grains_from_labels, grains_from_mask


def label_image(width: int, height: int, pitch: int, seed: int = 0) -> np.ndarray:
    import cv2

    rng = np.random.default_rng(seed)
    lab = np.zeros((height, width), np.int32)
    rows, cols = height // pitch, width // pitch
    ids = rng.permutation(rows * cols) + 1
    k = 0
    for i in range(rows):
        for j in range(cols):
            cx = int(j * pitch + pitch / 2 + rng.uniform(-0.15, 0.15) * pitch)
            cy = int(i * pitch + pitch / 2 + rng.uniform(-0.15, 0.15) * pitch)
            a = pitch * rng.uniform(0.45, 0.62)
            b = a * rng.uniform(0.5, 1.0)
            pts = cv2.ellipse2Poly((cx, cy), (int(a), int(b)), int(rng.uniform(0, 180)), 0, 360, 5)
            cv2.fillPoly(lab, [pts], int(ids[k]))    # later ellipses overlap earlier ones: touching
            k += 1
    return lab


def mask012(lab: np.ndarray) -> np.ndarray:
    """0 background, 1 grain, 2 where a pixel's right or lower neighbour has another label."""
    m = (lab > 0).astype(np.uint8)
    edge = np.zeros(lab.shape, bool)
    edge[:, :-1] |= (lab[:, :-1] != lab[:, 1:]) & (lab[:, :-1] > 0) & (lab[:, 1:] > 0)
    edge[:-1, :] |= (lab[:-1, :] != lab[1:, :]) & (lab[:-1, :] > 0) & (lab[1:, :] > 0)
    m[edge] = 2
    return m


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--width", type=int, default=5472)
    ap.add_argument("--height", type=int, default=3648)
    ap.add_argument("--pitch", type=int, default=67, help="lattice spacing (px): grain size")
    ap.add_argument("--old-sample", dest="old_sample", type=int, default=30)
    ap.add_argument("--reps", type=int, default=3)
    a = ap.parse_args()
    lab = label_image(a.width, a.height, a.pitch)
    n_labels = int(np.unique(lab).size - 1)

    def timed(f):
        ts, res = [], None
        for _ in range(a.reps):
            t0 = time.perf_counter()
            res = f()
            ts.append(time.perf_counter() - t0)
        return float(np.median(ts)), res

    t_new, gs = timed(lambda: grains_from_labels(lab, "synthetic", min_area=100))
    m = mask012(lab)
    t_mask, gm = timed(lambda: grains_from_mask(m == 1, "synthetic", 100, connectivity=4))
    # 0.5.0: one whole-image comparison and component search per label
    vals = np.unique(lab)[1:][: a.old_sample]
    t0 = time.perf_counter()
    for v in vals:
        grains_from_mask(lab == v, "synthetic", 100)
    t_old = (time.perf_counter() - t0) / len(vals) * n_labels
    out = {"version": cc.__version__, "date": time.strftime("%Y-%m-%d"), "cpus": os.cpu_count(),
           "image": [a.height, a.width], "labels": n_labels,
           "grains_read_labels": len(gs), "grains_read_mask012": len(gm),
           "labels_s": t_new, "mask012_s": t_mask, "old_labels_s_extrapolated": t_old,
           "speedup_vs_old": t_old / t_new, "labels_over_mask012": t_new / t_mask}
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
