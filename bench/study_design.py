"""A study design from measured costs and scatter: how many seeds each clump soil needs so that the
standard error of the roundness effect (R 0.62 -> 0.15) and of the sphericity effect (S 0.72 ->
0.32), from the joint R + S fit over the paper's clump soils, is at most a target, and what that
costs on this machine.

    .venv/bin/python bench/study_design.py bench/strength/s0.2_explib.jsonl --target 1.0 --hours 4

Input: JSON lines of finished tests (``bench/bench_strength.py`` writes them; a study's
``summary.json`` rows work too: ``--summary``), each with soil, seed, the measures and wall_s.
The scatter of a measure is the pooled within-soil (seed-to-seed) standard deviation; the cost
of a soil is its mean wall time (soils not measured take the mean of the measured clump soils,
scaled by their body count where known). Prints JSON: per measure the seeds per soil that reach
the target, the standard errors and the hours (tests one after another, as the study runs them
on one machine, or ``--workers`` at once). ``--soils`` chooses the design's soils.
"""
from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from clumpcore.soils import PAPER_SOILS, SOIL_TABLE, is_discs

MEASURES = ("phi_mob", "phi_split_peak", "phi_band_mob", "phi_band_peak", "phi_band_cs", "phi_p", "psi_max",
            "phi_cs")
R_RANGE, S_RANGE = (0.15, 0.62), (0.32, 0.72)


def load(path: str, summary: bool) -> list:
    if summary:
        with open(path) as f:
            return [r for r in json.load(f)["rows"] if r.get("status") == "done"]
    with open(path) as f:
        return [r for r in (json.loads(x) for x in f if x.strip()) if "soil" in r]


def pooled_sd(rows: list, q: str) -> tuple:
    """(pooled seed-to-seed sd, degrees of freedom) over the soils with two or more values."""
    ss, dof = 0.0, 0
    for soil in {r["soil"] for r in rows if not is_discs(r["soil"])}:
        v = np.array([r[q] for r in rows if r["soil"] == soil and r.get(q) is not None], float)
        if len(v) > 1:
            ss += float(((v - v.mean()) ** 2).sum())
            dof += len(v) - 1
    return (math.sqrt(ss / dof), dof) if dof else (float("nan"), 0)


def lack_of_fit(rows: list, soils: list, q: str, sd_seed: float) -> tuple:
    """(sd of the soils about the R + S plane beyond their seeds' scatter, soils used): the
    residual variance of the soil means' joint fit, less the seeds' share of it."""
    means, n = [], []
    for soil in soils:
        v = [r[q] for r in rows if r["soil"] == soil and r.get(q) is not None]
        if v:
            means.append((soil, float(np.mean(v))))
            n.append(len(v))
    if len(means) < 4:
        return float("nan"), len(means)
    X = np.array([[SOIL_TABLE[s]["Rm"], SOIL_TABLE[s]["Sm"], 1.0] for s, _ in means])
    y = np.array([m for _, m in means])
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    s2 = float(((y - X @ coef) ** 2).sum()) / (len(y) - 3)
    seed_share = sd_seed ** 2 * float(np.mean([1.0 / k for k in n])) if math.isfinite(sd_seed) else 0.0
    return math.sqrt(max(0.0, s2 - seed_share)), len(means)


def effect_se(soils: list, seeds: dict, sd: float, lof: float = 0.0) -> tuple:
    """Standard errors of the R and S effects over the paper's ranges from the joint fit
    phi = a R + b S + c over ``seeds[soil]`` tests of each soil, each with scatter ``sd``."""
    # each soil's mean carries its seeds' scatter / n and the soil's own departure from the plane
    X = np.array([[SOIL_TABLE[s]["Rm"], SOIL_TABLE[s]["Sm"], 1.0] for s in soils])
    w = np.array([1.0 / (lof ** 2 + sd ** 2 / seeds[s]) for s in soils])
    M = np.linalg.inv(X.T @ (w[:, None] * X))
    return ((R_RANGE[1] - R_RANGE[0]) * math.sqrt(M[0, 0]), (S_RANGE[1] - S_RANGE[0]) * math.sqrt(M[1, 1]))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("tests", help="JSON lines of finished tests (or a study's summary.json with --summary)")
    ap.add_argument("--summary", action="store_true")
    ap.add_argument("--target", type=float, default=1.0, help="standard error to reach (deg)")
    ap.add_argument("--hours", type=float, default=4.0, help="time budget of the whole study")
    ap.add_argument("--max-seeds", type=int, default=12)
    ap.add_argument("--soils", nargs="+", help="the design's clump soils (default: the paper's six; three that "
                    "differ in R or S alone, e.g. 30A IIA IIA_0.32, make a controlled design without the discs "
                    "and WGLB)")
    ap.add_argument("--workers", type=int, default=1, help="tests run at once (study --workers): hours / workers")
    a = ap.parse_args()
    rows = load(a.tests, a.summary)
    clumps = a.soils or [s for s in PAPER_SOILS if not is_discs(s) and s != "WGLB"]   # WGLB: the Cu pair, apart
    cost = {}
    measured = {s: [r["wall_s"] for r in rows if r["soil"] == s and r.get("wall_s")] for s in PAPER_SOILS}
    mean_clump = float(np.mean([np.mean(v) for s, v in measured.items() if v and not is_discs(s)]))
    for s in PAPER_SOILS:
        cost[s] = float(np.mean(measured[s])) if measured[s] else mean_clump
    out = {"input": a.tests, "tests": len(rows), "target_deg": a.target, "budget_h": a.hours,
           "cost_s_per_test": {k: round(v, 1) for k, v in cost.items()},
           "cost_measured": sorted(k for k, v in measured.items() if v), "measures": {}}
    for q in MEASURES:
        sd, dof = pooled_sd(rows, q)
        if not math.isfinite(sd):
            continue
        lof, n_soils = lack_of_fit(rows, clumps, q, sd)
        lof = lof if math.isfinite(lof) else 0.0
        # the fewest seeds, equal for every clump soil, that reach the target on both effects
        plan = None
        for n in range(2, a.max_seeds + 1):
            seeds = {s: n for s in clumps}
            se_r, se_s = effect_se(clumps, seeds, sd, lof)
            if max(se_r, se_s) <= a.target:
                plan = (n, se_r, se_s)
                break
        floor_r, floor_s = effect_se(clumps, {s: 10**9 for s in clumps}, sd, lof)
        entry = {"sd_deg": round(sd, 2), "sd_dof": dof, "soils_off_the_plane_sd_deg": round(lof, 2),
                 "soils_fitted": n_soils, "se_with_endless_seeds": [round(floor_r, 2), round(floor_s, 2)]}
        if plan:
            n, se_r, se_s = plan
            extra = 0.0 if a.soils else cost["GB"] * n + cost["WGLB"]     # the paper's design: discs and WGLB too
            hours = (n * sum(cost[s] for s in clumps) + extra) / 3600 / max(1, a.workers)
            entry.update(seeds_per_clump_soil=n, se_R_effect=round(se_r, 2), se_S_effect=round(se_s, 2),
                         hours=round(hours, 2), within_budget=bool(hours <= a.hours))
        else:
            entry.update(seeds_per_clump_soil=None,
                         note=(f"unreachable: the soils' own departure from the R + S plane leaves standard errors "
                               f"of {floor_r:.2f} and {floor_s:.2f} deg with any number of seeds"
                               if max(floor_r, floor_s) > a.target else f"more than {a.max_seeds} seeds per soil"))
        out["measures"][q] = entry
    json.dump(out, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
