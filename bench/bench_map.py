"""The speed–accuracy map of the direct shear pipeline (resumable; JSON on stdout).

    .venv/bin/python bench/bench_map.py                         # IIA dense, scale 0.2, every knob
    .venv/bin/python bench/bench_map.py --knobs reference ar    # only some knobs
    .venv/bin/python bench/bench_map.py --report-only           # table and picture from what ran

One soil (--preset, default IIA) in the dense state at one box scale (--scale, default 0.2). Each
knob is changed on its own from the reference setting (the package defaults); the reference runs
at --seeds (default 0 1 2) and its seed-to-seed standard deviation of phi_p is the noise floor
that every other difference is read against. Knobs:

  ar        clump accuracy AR 0.97 ... 0.999: libraries of the same synthetic grains (built once in
            --work, aimed at the soil's R-S distribution), compared with that library at 0.995
  inertial  shear rate as the inertial number I (1e-2, 3e-3, 3e-4; reference 1e-3)
  floor     the mass floor for small bodies (0: off, 1.0; reference 0.5 d50)
  fines     the fines cut (d_cut 0.3 mm, 0.45 mm; reference none)
  scale     the box scale (0.3; --big adds 0.5)
  safety    the time-step safety (0.1/0.3 and 0.4/0.9 of the pebble/wall limits; reference 0.25/0.7)
  stiffness E* x 0.1 and x 10 (particles and walls together)
  guard     the stability guard off (reference 0.8)
  simplify  model only what the scene needs: clumps under 0.5 d50 cut to AR 0.95, under 1 d50 to
            AR 0.9 (their corner circles and the first of their own greedy circles), and grains
            with R and S >= 0.8 as discs of the same area

Then ``--combine`` runs two combined settings chosen from the map: "recommended" (each knob at
its cheapest value whose phi_p is within 1 degree of the reference) and "quick look" (within 3
degrees), so their cost and error are measured, not added up. Every test runs in --work/<name>
(default bench/.cache/map) from its checkpoints: rerunning continues and reuses. --figure writes
the Pareto picture (wall time against |delta phi_p|, noise floor shaded).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

import clumpcore as cc
from clumpcore.shear import ShearConfig

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_shear import one  # noqa: E402

WORK = Path(__file__).resolve().parent / ".cache" / "map"
AR_VALUES = (0.97, 0.98, 0.99, 0.995, 0.999)

# knob -> [(label, ShearConfig overrides)]; the reference is {} (the package defaults)
KNOBS = {
    "guard": [("guard off", {"guard": 0.0})],
    "floor": [("mass floor off", {"mass_floor": 0.0}), ("mass floor 1.0", {"mass_floor": 1.0})],
    "fines": [("fines cut 0.3 mm", {"d_cut_mm": 0.3}), ("fines cut 0.45 mm", {"d_cut_mm": 0.45})],
    "inertial": [("I 1e-2", {"inertial": 1e-2}), ("I 3e-3", {"inertial": 3e-3}), ("I 3e-4", {"inertial": 3e-4})],
    "safety": [("safety 0.1/0.3", {"safety": 0.1, "wall_safety": 0.3}),
               ("safety 0.4/0.9", {"safety": 0.4, "wall_safety": 0.9})],
    "stiffness": [("E* x 0.1", {"modulus": 5e7, "wall_modulus": 5e8}),
                  ("E* x 10", {"modulus": 5e9, "wall_modulus": 5e10})],
    "scale": [("scale 0.3", {"scale": 0.3})],
    # model only what the scene needs: fewer circles on the small clumps, discs for round grains
    "simplify": [("small AR 0.95 below 0.5 d50", {"small_ar": 0.95, "small_d50": 0.5}),
                 ("small AR 0.9 below 1 d50", {"small_ar": 0.9, "small_d50": 1.0}),
                 ("discs R,S >= 0.8", {"disc_rs": 0.8})],
}
# the cheaper direction of each knob, for the combined settings
CHEAPER = {"inertial": "inertial", "floor": "mass_floor", "fines": "d_cut_mm", "safety": "safety",
           "stiffness": "modulus", "scale": "scale"}


def map_libraries(work: Path, preset: str, seed: int = 0, grains: int = 3000) -> dict:
    """One library per AR of the same grains: ``grains`` random synthetic ones plus grains aimed
    at the soil's R-S distribution (``ClumpLibrary.extend``); built once, reused."""
    from clumpcore.specimen import preset as soil

    _, shape, _ = soil(preset)
    libs = {}
    for ar in AR_VALUES:
        path = work / f"library_{preset}_ar{ar:g}.h5"
        if not path.exists():
            work.mkdir(parents=True, exist_ok=True)
            tmp = work / f"library_{preset}_ar{ar:g}.base.h5"
            if not tmp.exists():
                cc.ClumpLibrary.build(tmp, synthetic=grains, seed=seed, ar=ar).close()
            cc.ClumpLibrary.extend(tmp, shape, out=path, seed=seed)
            tmp.unlink()
        libs[ar] = str(path)
    return libs


def run_map(a) -> dict:
    work = a.work
    base = {"preset": a.preset, "scale": a.scale, "state": "dense"}
    rows = []

    def run(knob, label, over, seed=0, library=None):
        cfg = ShearConfig(**(base | over | {"seed": seed}))
        name = f"{a.preset}_s{a.scale:g}_{knob}_{label.replace(' ', '_').replace('/', '-')}_seed{seed}"
        if a.report_only and not (work / name / "results.json").exists():
            return None
        r = one(name, cfg, work, library if library is not None else a.library, a.progress)
        r |= {"knob": knob, "label": label, "overrides": over, "circles_per_clump": r["pebbles"] / r["N"]}
        rows.append(r)
        return r

    if "reference" in a.knobs:
        for s in a.seeds:
            run("reference", "reference", {}, seed=s)
    if "ar" in a.knobs and not a.report_only:
        map_libraries(work, a.preset)
    if "ar" in a.knobs:
        for ar in AR_VALUES:
            run("ar", f"AR {ar:g}", {"ar": ar}, library=str(work / f"library_{a.preset}_ar{ar:g}.h5"))
    for knob, variants in KNOBS.items():
        if knob in a.knobs:
            for label, over in variants:
                for s in a.knob_seeds:
                    run(knob, label, over, seed=s)
    if a.big and "scale" in a.knobs:
        run("scale", "scale 0.5", {"scale": 0.5})
    return {"rows": rows}


def analyse(rows: list) -> dict:
    """Delta phi_p against each knob's reference (the reference rows of the same seed; for AR the
    map library at 0.995), the noise floor, and the per-knob cheapest values within 1 and 3 deg."""
    ref = [r for r in rows if r["knob"] == "reference"]
    if not ref:
        return {}
    ref0 = next((r for r in ref if r["seed"] == 0), ref[0])
    phis = np.array([r["phi_p"] for r in ref])
    noise = float(np.std(phis, ddof=1)) if len(phis) > 1 else float("nan")
    ar_ref = next((r for r in rows if r["knob"] == "ar" and r["label"] == "AR 0.995"), None)
    ref_by_seed = {r["seed"]: r for r in ref}
    for r in rows:
        if r["knob"] == "ar" and ar_ref is not None:
            base = ar_ref
        elif r["knob"] == "reference":
            base = ref0
        else:
            base = ref_by_seed.get(r["seed"], ref0)
        r["d_phi_p"] = r["phi_p"] - base["phi_p"]
        r["d_psi_p"] = r["psi_p"] - base["psi_p"]
        r["cost_ratio"] = r["total_s"] / base["total_s"]
        # a single-seed difference below twice the seed-to-seed sd is not resolved
        r["resolved"] = bool(np.isfinite(noise) and abs(r["d_phi_p"]) > 2 * noise)
    choice = {}
    for tol in (1.0, 3.0):
        pick = {}
        for knob in CHEAPER:
            ok = [r for r in rows if r["knob"] == knob and abs(r["d_phi_p"]) <= tol and r["cost_ratio"] < 0.95]
            if ok:
                best = min(ok, key=lambda r: r["cost_ratio"])
                pick[knob] = {"label": best["label"], "overrides": best["overrides"],
                              "cost_ratio": best["cost_ratio"], "d_phi_p": best["d_phi_p"]}
        choice[f"within_{tol:g}deg"] = pick
    # variants run on several seeds: the mean difference and its standard error
    by_label = {}
    for r in rows:
        if r["knob"] != "reference":
            by_label.setdefault(r["label"], []).append(r)
    multi = {}
    for label, rs in by_label.items():
        if len(rs) > 1:
            d = np.array([r["d_phi_p"] for r in rs])
            multi[label] = {"seeds": [r["seed"] for r in rs], "d_phi_p_mean": float(d.mean()),
                            "d_phi_p_se": float(d.std(ddof=1) / np.sqrt(len(d))),
                            "d_psi_p_mean": float(np.mean([r["d_psi_p"] for r in rs])),
                            "cost_ratio_median": float(np.median([r["cost_ratio"] for r in rs]))}
    return {"noise_floor_phi_p": noise, "reference_phi_p_mean": float(phis.mean()), "multi_seed": multi,
            "reference_total_s_median": float(np.median([r["total_s"] for r in ref])), "choice": choice}


def combine(a, analysis: dict) -> list:
    base = {"preset": a.preset, "scale": a.scale, "state": "dense"}
    out = []
    for name, key in (("recommended", "within_1deg"), ("quick look", "within_3deg")):
        over = {}
        for pick in analysis["choice"][key].values():
            over |= pick["overrides"]
        if not over:
            continue
        for seed in a.combine_seeds:
            cfg = ShearConfig(**(base | over | {"seed": seed}))
            test = f"{a.preset}_s{a.scale:g}_combined_{name.replace(' ', '_')}_seed{seed}"
            if a.report_only and not (a.work / test / "results.json").exists():
                continue
            r = one(test, cfg, a.work, a.library, a.progress)
            r |= {"knob": "combined", "label": name, "overrides": over, "circles_per_clump": r["pebbles"] / r["N"]}
            out.append(r)
    return out


def figure(rows: list, analysis: dict, path: Path) -> None:
    from clumpcore.plots import figure as new_figure, save

    fig = new_figure((6.5, 4.5))
    ax = fig.add_subplot(111)
    noise = analysis.get("noise_floor_phi_p", float("nan"))
    colors = {}
    for r in rows:
        if r["knob"] == "reference":
            continue
        c = colors.setdefault(r["knob"], f"C{len(colors)}")
        ax.scatter(r["total_s"] / 60, abs(r["d_phi_p"]), color=c, marker="s" if r["knob"] == "combined" else "o",
                   label=r["knob"])
        ax.annotate(r["label"], (r["total_s"] / 60, abs(r["d_phi_p"])), fontsize=6, xytext=(3, 2),
                    textcoords="offset points")
    ref = [r for r in rows if r["knob"] == "reference"]
    for r in ref:
        ax.axvline(r["total_s"] / 60, color="0.6", lw=0.6, ls=":")
    if np.isfinite(noise):
        ax.axhspan(0, noise, color="0.85", zorder=0, label=f"seed-to-seed sd {noise:.1f} deg")
    ax.axhline(1.0, color="k", lw=0.6, ls="--")
    ax.axhline(3.0, color="k", lw=0.6, ls="-.")
    ax.set_xscale("log")
    ax.set_xlabel("wall time from nothing to phi_p (min, 2 cores)")
    ax.set_ylabel("|phi_p - reference| (deg)")
    handles, labels = ax.get_legend_handles_labels()
    seen = {}
    for h, l in zip(handles, labels):
        seen.setdefault(l, h)
    ax.legend(seen.values(), seen.keys(), fontsize=7, loc="upper right")
    ax.set_title(f"speed-accuracy map ({cc.__version__}); dotted: reference runs", fontsize=9)
    fig.tight_layout()
    save(fig, path, dpi=130)


def _bold(v: float, on) -> str:
    return f"**{v:+.1f}**" if on else f"{v:+.1f}"


def table(rows: list) -> str:
    L = ["| knob | setting | seed | N | circles/clump | n | phi_p | d phi_p | psi_p | d psi_p | I | wall s | cost x |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    # d phi_p in bold where it exceeds twice the reference's seed-to-seed sd (resolved)
    for r in rows:
        L.append(f"| {r['knob']} | {r['label']} | {r['seed']} | {r['N']} | {r['circles_per_clump']:.1f} | "
                 f"{r['n']:.3f} | {r['phi_p']:.1f} | {_bold(r.get('d_phi_p', 0), r.get('resolved'))} | {r['psi_p']:.1f} | "
                 f"{r.get('d_psi_p', 0):+.1f} | {r['I']:.2g} | {r['total_s']:.0f} | {r.get('cost_ratio', 1):.2f} |")
    return "\n".join(L)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--preset", default="IIA")
    ap.add_argument("--scale", type=float, default=0.2)
    ap.add_argument("--seeds", type=int, nargs="*", default=[0, 1, 2], help="seeds of the reference")
    ap.add_argument("--knobs", nargs="*", default=["reference", *KNOBS, "ar"],
                    help="which knobs (run in the order of KNOBS, ar after them)")
    ap.add_argument("--big", action="store_true", help="also scale 0.5")
    ap.add_argument("--combine", action="store_true", help="run the recommended and quick-look settings")
    ap.add_argument("--knob-seeds", dest="knob_seeds", type=int, nargs="*", default=[0],
                    help="seeds of each knob's variants (each compared with the reference of its seed)")
    ap.add_argument("--combine-seeds", dest="combine_seeds", type=int, nargs="*", default=[0])
    ap.add_argument("--library", help="clump library (default: the cached default library)")
    ap.add_argument("--work", type=Path, default=WORK)
    ap.add_argument("--figure", type=Path, help="write the Pareto picture here")
    ap.add_argument("--table", type=Path, help="write the markdown table here")
    ap.add_argument("--out", type=Path, help="write the JSON here too")
    ap.add_argument("--report-only", dest="report_only", action="store_true",
                    help="run nothing: the table and picture of the tests already finished")
    a = ap.parse_args()
    a.progress = sys.stderr.isatty()
    t0 = time.perf_counter()
    out = {"version": cc.__version__, "date": time.strftime("%Y-%m-%d"), "cpus": os.cpu_count(),
           "preset": a.preset, "scale": a.scale}
    res = run_map(a)
    rows = res["rows"]
    out["analysis"] = analyse(rows)
    if a.combine and out["analysis"]:
        rows += combine(a, out["analysis"])
        analyse(rows)
    out["rows"] = rows
    out["this_run_s"] = time.perf_counter() - t0
    text = json.dumps(out, indent=1, default=float)
    print(text)
    if a.out:
        a.out.write_text(text)
    if a.table:
        a.table.write_text(table(rows) + "\n")
    if a.figure and out["analysis"]:
        figure(rows, out["analysis"], a.figure)
    return 0


if __name__ == "__main__":
    sys.exit(main())
