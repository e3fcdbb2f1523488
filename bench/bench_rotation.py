"""Accuracy check: how much R and S of real grains change when the image is rotated.

    .venv/bin/python bench/bench_rotation.py [--data ../shared/data/grains] [--grains 10]

o1.png is rotated as an image (as in tests/test_shape.py); grains of barton_creek_mask.png are
filled from their outlines into a padded canvas and that raster is rotated (bilinear, threshold at
half). Each is measured at 7 angles with the default parameters and, for comparison, with R
averaged over 4 discretisation phases. Prints JSON: per grain the R and S values and their spread
(max - min; a grain whose R is undefined at some angle counts as failing)."""
import argparse
import json
import os
import sys

import numpy as np

import clumpcore as cc

ANGLES = (0, 17, 45, 90, 133, 200, 301)


def rotate_all(img, centre):
    import cv2

    h, w = img.shape
    out = []
    for a in ANGLES:
        rot = cv2.warpAffine(img, cv2.getRotationMatrix2D(centre, a, 1.0), (w, h), flags=cv2.INTER_LINEAR)
        out.append(cc.grains_from_mask(rot > 127).grains[0])
    return out


def from_image(path):
    import cv2

    img = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
    fg = cv2.copyMakeBorder((img < 128).astype(np.uint8) * 255, 200, 200, 200, 200, cv2.BORDER_CONSTANT, value=0)
    ys, xs = np.nonzero(fg)
    return rotate_all(fg, (float(xs.mean()), float(ys.mean())))


def from_outline(o):
    import cv2

    ext = np.linalg.norm(o.max(0) - o.min(0)) + 40
    lo = (o.min(0) + o.max(0)) / 2 - ext / 2
    img = np.zeros((int(ext), int(ext)), np.uint8)
    cv2.fillPoly(img, [np.round(o - lo).astype(np.int32)], 255)
    return rotate_all(img, tuple(map(float, (o - lo).mean(0))))


def spread(v):
    v = np.asarray(v, float)
    return float(np.ptp(v)) if np.all(np.isfinite(v)) else float("inf")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default=os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data", "grains"))
    ap.add_argument("--grains", type=int, default=10)
    a = ap.parse_args()
    sets = {"o1.png": from_image(os.path.join(a.data, "o1.png"))}
    gs = sorted(cc.read_grains(os.path.join(a.data, "barton_creek_mask.png"), min_area=2000).grains,
                key=lambda g: -g.area_px)
    step = max(1, len(gs[:4 * a.grains]) // a.grains)
    for g in gs[:4 * a.grains:step][:a.grains]:
        sets[f"barton_creek label {g.label}"] = from_outline(np.asarray(g.outline))
    res = {"angles": ANGLES, "grains": {}}
    for name, s in sets.items():
        ms = [cc.measure(g) for g in s]
        r4 = [cc.measure(g, phases=4).R for g in s]
        res["grains"][name] = {"d_px": ms[0].d, "R": [m.R for m in ms], "S": [m.S for m in ms],
                               "R_spread": spread([m.R for m in ms]), "S_spread": spread([m.S for m in ms]),
                               "R_spread_phases4": spread(r4)}
    real = [v for k, v in res["grains"].items() if k != "o1.png"]
    for key in ("R_spread", "S_spread", "R_spread_phases4"):
        v = np.array([x[key] for x in real])
        res[key + "_real"] = {"median": float(np.median(v)), "max": float(np.max(v)),
                              "fraction_within_target": float(np.mean(v <= (0.02 if key == "S_spread" else 0.05)))}
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    sys.exit(main())
