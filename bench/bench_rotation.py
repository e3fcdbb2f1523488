"""Accuracy check: how much R and S of real grains change when the image is rotated.

    .venv/bin/python bench/bench_rotation.py [--data ../shared/data/grains] [--min-d 200] [--params JSON]

o1.png is rotated as an image (as in tests/test_shape.py). Each barton_creek_mask.png grain
with an equal-area diameter of at least --min-d pixels is redrawn from its traced outline into
a padded canvas: the pixels whose centres lie inside it, which are the grain's own pixels. That
raster is then rotated (bilinear, threshold at half). Each grain is measured at 7 angles with
both corner methods. Prints JSON: per grain the R and S values and their spread (max - min; a
grain whose R is undefined at some angle counts as failing), the spread of S_box (the minimum-area
rectangle alone, without averaging near ties) for comparison, and a summary over the grains."""
import argparse
import json
import os
import sys

import numpy as np

import clumpcore as cc

ANGLES = (0, 17, 45, 90, 133, 200, 301)
METHODS = ("curvature", "chords")


def rotate_all(img):
    return [cc.grains_from_mask(m).grains[0] for m in cc.rotated_masks(img, ANGLES)]


def from_image(path):
    import cv2

    img = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
    return rotate_all(cv2.copyMakeBorder((img < 128).astype(np.uint8) * 255, 200, 200, 200, 200,
                                         cv2.BORDER_CONSTANT, value=0))


def spread(v):
    v = np.asarray(v, float)
    return float(np.ptp(v)) if np.all(np.isfinite(v)) else float("inf")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default=os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data", "grains"))
    ap.add_argument("--min-d", type=float, default=200.0, help="smallest equal-area diameter, px")
    ap.add_argument("--params", type=json.loads, default={},
                    help="measurement parameters (JSON), e.g. '{\"corner_wedge_flank\": 0, \"noise_arc_merge\": 0}'")
    a = ap.parse_args()
    sets = {"o1.png": from_image(os.path.join(a.data, "o1.png"))}
    for g in cc.read_grains(os.path.join(a.data, "barton_creek_mask.png"), min_area=2000).grains:
        if 2 * np.sqrt(g.area_px / np.pi) >= a.min_d:
            sets[f"barton_creek label {g.label}"] = rotate_all(cc.mask_of_outline(g.outline))
    res = {"version": cc.__version__, "angles": ANGLES, "min_d_px": a.min_d, "params": a.params, "grains": {}}
    for name, s in sets.items():
        row = {}
        for meth in METHODS:
            ms = [cc.measure(g, **{**a.params, "corner_method": meth}) for g in s]
            row["d_px"] = ms[0].d
            row[meth] = {"R": [m.R for m in ms], "R_spread": spread([m.R for m in ms])}
            row["S"], row["S_spread"] = [m.S for m in ms], spread([m.S for m in ms])
            row["S_box_spread"] = spread([m.S_box for m in ms])
            row["S_ellipse_spread"] = spread([m.S_ellipse for m in ms])
        res["grains"][name] = row
    rows = list(res["grains"].values())
    summary = {}
    for meth in METHODS:
        v = np.array([r[meth]["R_spread"] for r in rows])
        summary[f"R_spread_{meth}"] = {"median": float(np.median(v)), "max": float(np.max(v)),
                                       "within_0.05": int(np.sum(v <= 0.05)), "of": len(v)}
    for key in ("S_spread", "S_box_spread", "S_ellipse_spread"):
        v = np.array([r[key] for r in rows])
        summary[key] = {"median": float(np.median(v)), "max": float(np.max(v)),
                        "within_0.02": int(np.sum(v <= 0.02)), "of": len(v)}
    res["summary"] = summary
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    sys.exit(main())
