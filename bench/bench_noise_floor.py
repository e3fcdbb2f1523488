"""Benchmark: how well can *any* method read Wadell's R from a noisy outline? The information
floor, against what clumpcore measures.

bench_noise.py measures R on the exact-R shapes with segmentation-like noise (the boundary
moved along its normal by a Gaussian field of standard deviation ``noise_px`` and covariance
exp(-s^2 / 2 corr^2)). Part of the error it reports is no method's fault: a gentle corner (a
hexagon's 60 degree turn) of 12 px radius moves the boundary by a fraction of a pixel when its
radius changes by a pixel, and 1 px noise correlated over 4 px hides that. This script computes
the Cramer-Rao lower bound on the standard deviation of R for each shape (its exact
parameterisation: apothem or half sides, corner radii, plus position and rotation as nuisance
parameters), with the noise model of ``synthetic.rasterize`` plus the pixel staircase as white
noise of variance 1/12 px^2 along the outline (1 px spacing):

    J = G^T C^-1 G,   G[i, j] = normal displacement of outline point i per unit of parameter j,
    C = noise^2 exp(-ds^2 / 2 corr^2) + I / 12,   sd(R) >= sqrt(grad R^T J^-1 grad R).

An unbiased estimator cannot have a smaller spread; its mean absolute error is at least
sqrt(2/pi) sd. Beside each bound the script measures clumpcore's R on the same setting
(``--seeds`` rasterisations, as bench_noise.py makes them): its bias, spread and mean absolute
error, so a shape's error splits into what the noise forces and what the method adds.

    .venv/bin/python bench/bench_noise_floor.py [--sizes 200 300] [--noise 1] [--corr 4]
        [--seeds 6] [--out FILE]

Prints one JSON object (and a markdown table on stderr); deterministic."""
import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

import clumpcore as cc
from clumpcore import synthetic as sy

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_noise import EXACT, noisy_grains  # noqa: E402
from _common import emit  # noqa: E402


def families():
    """(make(theta) -> AnalyticShape, theta0) for every shape of bench_noise.EXACT, in its order;
    theta ends with (tx, ty, angle): the nuisance pose."""
    out = []
    for s in EXACT:
        name = s.name
        if name == "disc":
            out.append(None)          # R = 1 exactly: no corner, nothing to bound
        elif name.startswith("rounded rectangle"):
            out.append(("rect", (1.0, 0.5, 0.25, 0.4)))
        elif name.startswith("rounded "):
            n = int(name.split()[1].split("-")[0])
            ap, rc, ang = {4: (1, 0.3, 0.3), 3: (1, 0.25, 0.2), 6: (1, 0.15, 0.1)}[n]
            out.append((("poly", n), (ap, rc, ang)))
        else:
            out.append(None)          # the unequal rectangles: filled in below
    rng = np.random.default_rng(7)    # bench_measure.UNEQUAL's draws, in its order
    unequal = [(1.0, hy, *rng.uniform(0, 0.75 * hy, 4), 0.3 + 0.5 * k) for hy in (0.5, 0.7) for k in range(4)]
    j = 0
    for i, s in enumerate(EXACT):
        if s.name.startswith("rectangle with corners"):
            out[i] = ("corners", unequal[j])
            j += 1
    fams = []
    for s, f in zip(EXACT, out):
        if f is None:
            fams.append(None)
            continue
        kind, th = f

        def make(theta, kind=kind):
            *p, tx, ty = theta
            if kind == "rect":
                shp = sy.rounded_rectangle(p[0], p[1], p[2], angle=p[3])
            elif kind == "corners":
                shp = sy.rectangle_with_corners(p[0], p[1], p[2:6], angle=p[6])
            else:
                shp = sy.rounded_polygon(kind[1], p[0], p[1], angle=p[2])
            base = shp.sdf
            return dataclasses.replace(shp, sdf=lambda x, y, base=base: base(x - tx, y - ty))

        theta0 = np.array([*th, 0.0, 0.0], float)
        assert abs(make(theta0).R - s.R) < 1e-12, s.name     # the same shape as bench_noise's
        fams.append((make, theta0))
    return fams


def outline(shape, k, spacing=1.0):
    """Points (shape units) on the zero set of the sdf at `spacing` px of arc, by bisection on
    rays from the origin (every shape here is star-shaped about it)."""
    m = 4096
    a = np.linspace(0, 2 * np.pi, m, endpoint=False)
    d = np.stack([np.cos(a), np.sin(a)], 1)
    lo, hi = np.zeros(m), np.full(m, 2.0 * shape.extent)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        inside = shape.sdf(mid * d[:, 0], mid * d[:, 1]) < 0
        lo, hi = np.where(inside, mid, lo), np.where(inside, hi, mid)
    p = 0.5 * (lo + hi)[:, None] * d
    seg = np.linalg.norm(np.roll(p, -1, 0) - p, axis=1) * k
    s = np.concatenate([[0], np.cumsum(seg)])
    n = int(round(s[-1] / spacing))
    t = np.arange(n) * s[-1] / n
    q = np.stack([np.interp(t, s, np.append(p[:, c], p[0, c])) for c in (0, 1)], 1)
    return q, s[-1]


def floor_sd(make, theta0, d_px, noise, corr):
    """Cramer-Rao bound on sd(R) for one shape at d_px with the given noise (px)."""
    s0 = make(theta0)
    k = d_px / (2 * math.sqrt(s0.area / math.pi))
    q, perim = outline(s0, k)
    n = len(q)
    h = 1e-6
    G = np.empty((n, len(theta0)))
    gradR = np.zeros(len(theta0))
    for j in range(len(theta0)):
        tp, tm = theta0.copy(), theta0.copy()
        tp[j] += h
        tm[j] -= h
        sp, sm = make(tp), make(tm)
        # an outward move of the boundary makes the old boundary point's sdf negative
        G[:, j] = -(sp.sdf(q[:, 0], q[:, 1]) - sm.sdf(q[:, 0], q[:, 1])) / (2 * h) * k
        gradR[j] = (sp.R - sm.R) / (2 * h)
    ds = np.abs(np.arange(n)[:, None] - np.arange(n)[None, :]) * perim / n
    ds = np.minimum(ds, perim - ds)
    C = noise ** 2 * np.exp(-ds ** 2 / (2 * corr ** 2)) + np.eye(n) / 12.0
    J = G.T @ np.linalg.solve(C, G)
    var = gradR @ np.linalg.lstsq(J, gradR, rcond=None)[0]
    return float(math.sqrt(max(var, 0.0)))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="*", default=[200, 300])
    ap.add_argument("--noise", type=float, default=1.0)
    ap.add_argument("--corr", type=float, default=4.0)
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--out", type=Path)
    a = ap.parse_args()
    t0 = time.perf_counter()
    fams = families()
    rows = []
    for d in a.sizes:
        gs = noisy_grains(a.noise, a.corr, d, range(a.seeds))
        ms, _ = cc.measure_many([g for g, _ in gs], progress=False)
        err = np.array([m.R - R for m, (_, R) in zip(ms, gs)]).reshape(len(EXACT), a.seeds)
        for i, (s, f) in enumerate(zip(EXACT, fams)):
            e = err[i]
            sd = floor_sd(*f, d, a.noise, a.corr) if f is not None else 0.0
            rows.append({"d_px": d, "shape": s.name, "R": s.R, "floor_sd": sd,
                         "floor_mean_abs": sd * math.sqrt(2 / math.pi),
                         "floor_p_over_0.06": math.erfc(0.06 / (sd * math.sqrt(2))) if sd > 0 else 0.0,
                         "bias": float(e.mean()), "sd": float(e.std(ddof=1)),
                         "mean_abs": float(np.abs(e).mean()), "max_abs": float(np.abs(e).max())})
    out = {"version": cc.__version__, "date": time.strftime("%Y-%m-%d"), "noise_px": a.noise, "corr_px": a.corr,
           "seeds": a.seeds, "wall_s": time.perf_counter() - t0, "rows": rows}
    for d in a.sizes:
        rs = [r for r in rows if r["d_px"] == d]
        out[f"d{d}"] = {"floor_mean_abs": float(np.mean([r["floor_mean_abs"] for r in rs])),
                        "measured_mean_abs": float(np.mean([r["mean_abs"] for r in rs])),
                        "measured_max_abs": float(max(r["max_abs"] for r in rs))}
    print("| d px | shape | R | floor sd(R) | floor mean abs | P(abs err > 0.06) for an ideal estimator | "
          "measured bias | measured sd | measured mean abs / max |", file=sys.stderr)
    print("|---|---|---|---|---|---|---|---|---|", file=sys.stderr)
    for r in rows:
        print(f"| {r['d_px']} | {r['shape']} | {r['R']:.3f} | {r['floor_sd']:.3f} | {r['floor_mean_abs']:.3f} | "
              f"{r['floor_p_over_0.06']:.2f} | {r['bias']:+.3f} | {r['sd']:.3f} | {r['mean_abs']:.3f} / "
              f"{r['max_abs']:.3f} |", file=sys.stderr)
    emit(out, a.out)


if __name__ == "__main__":
    main()
