"""R and S of every interior grain of at least 2000 px in the shared masks (issue 2 asks for the
distributions), with the version 0.2 corner settings measured in the same run for comparison.

    .venv/bin/python bench/grain_distributions.py [--data ../shared/data/grains] [--plot out.png]

Prints JSON: per mask the number of grains, and mean, standard deviation and the 10/50/90th
percentiles of d (px), R and S; R also with 0.2's corner settings."""
import argparse
import json
import os
import sys

import numpy as np

import clumpcore as cc

MASKS = ("torrey_pines_mask.png", "torrey_pines_beach_mask.png", "barton_creek_mask.png")
V02 = dict(corner_softness=1.0, run_hysteresis=0.0, smoothing_phases=1, resolved_radius_px=0.0)


def summary(v):
    v = np.asarray(v, float)
    v = v[np.isfinite(v)]
    p10, p50, p90 = np.percentile(v, [10, 50, 90])
    return {"n": int(v.size), "mean": float(v.mean()), "sd": float(v.std(ddof=1)),
            "p10": float(p10), "median": float(p50), "p90": float(p90)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default=os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data", "grains"))
    ap.add_argument("--plot", help="PNG of the R-S scatter and histograms")
    a = ap.parse_args()
    res, pts = {}, {}
    for name in MASKS:
        path = os.path.join(a.data, name)
        if not os.path.exists(path):
            continue
        gs = cc.read_grains(path, min_area=2000).grains
        ms, errors = cc.measure_many(gs, progress=False)
        old, _ = cc.measure_many(gs, cc.params(**V02), progress=False)
        res[name] = {"grains": len(gs), "errors": len(errors), "d_px": summary([m.d for m in ms]),
                     "R": summary([m.R for m in ms]), "S": summary([m.S for m in ms]),
                     "R_v0.2_settings": summary([m.R for m in old])}
        pts[name] = (np.array([m.R for m in ms]), np.array([m.S for m in ms]))
    if not res:
        sys.exit(f"no masks found in {a.data}")
    print(json.dumps(res, indent=1))
    if a.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(1, 3, figsize=(13, 4))
        for name, (R, S) in pts.items():
            label = name.replace("_mask.png", "")
            ax[0].scatter(S, R, s=6, label=label)
            ax[1].hist(R[np.isfinite(R)], bins=np.linspace(0, 1, 41), histtype="step", label=label)
            ax[2].hist(S, bins=np.linspace(0, 1, 41), histtype="step", label=label)
        ax[0].set(xlabel="S (Krumbein-Sloss)", ylabel="R (Wadell)", xlim=(0, 1), ylim=(0, 1))
        ax[1].set(xlabel="R", ylabel="grains")
        ax[2].set(xlabel="S", ylabel="grains")
        ax[0].legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(a.plot, dpi=110)


if __name__ == "__main__":
    sys.exit(main())
