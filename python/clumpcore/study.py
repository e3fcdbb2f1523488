"""The source paper's parametric studies: direct shear on soils that differ only in roundness,
in sphericity or in gradation (Table 1 of the paper), run as one resumable command.

``run_study(out, scale=0.3, seeds=3)`` runs every (soil, seed) test in its own folder under
``out/tests`` (each resumable from its checkpoints), keeps ``summary.csv`` / ``summary.json``
current after every test, and at the end draws the paper's figures and writes ``report.md``.
"""
from __future__ import annotations

import csv
import json
import math
import os
import shutil
import time
import traceback

import numpy as np

from . import dem
from ._io import atomic_output

__all__ = ["PAPER_SOILS", "SOIL_TABLE", "STUDIES", "run_study", "study_status", "summarize", "trends",
           "write_report"]

# Table 1 of the paper (D50 mm, Cu, Rm, Sm); D and lambda are in specimen.PRESETS
SOIL_TABLE = {
    "30A": dict(D50=0.58, Cu=1.5, Rm=0.15, Sm=0.69),
    "CG": dict(D50=0.80, Cu=1.5, Rm=0.23, Sm=0.56),
    "LB": dict(D50=0.78, Cu=1.3, Rm=0.41, Sm=0.76),
    "IIA": dict(D50=0.80, Cu=1.9, Rm=0.62, Sm=0.72),
    "GB": dict(D50=1.00, Cu=1.1, Rm=1.00, Sm=1.00),
    "IIA_0.52": dict(D50=0.80, Cu=1.9, Rm=0.62, Sm=0.52),
    "IIA_0.32": dict(D50=0.80, Cu=1.9, Rm=0.62, Sm=0.32),
    "WGLB": dict(D50=0.97, Cu=8.7, Rm=0.41, Sm=0.76),
}
PAPER_SOILS = list(SOIL_TABLE)
# which soils make each of the paper's comparisons, and along what
STUDIES = {
    "roundness": dict(soils=["30A", "CG", "LB", "IIA", "GB"], x="Rm"),
    "sphericity": dict(soils=["IIA", "IIA_0.52", "IIA_0.32"], x="Sm"),
    "gradation": dict(soils=["LB", "WGLB"], x="Cu"),
}
_PLAN_KEYS = ("scale", "seeds", "soils", "overrides")


def _test_dir(out: str, soil: str, seed: int) -> str:
    return os.path.join(out, "tests", f"{soil}_seed{seed}")


def _write_json(path: str, obj) -> None:
    with atomic_output(path, ".json") as tmp, open(tmp, "w") as f:
        json.dump(obj, f, indent=1, sort_keys=True, default=_jsonable)


def _jsonable(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return str(v)


def _finite(v):
    """JSON has no NaN: non-finite numbers become null."""
    return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else v


def _row(soil: str, seed: int, res: dict, drawn: dict | None) -> dict:
    ex = res.get("extra", {})
    wall = res.get("wall_s", {})
    row = {"soil": soil, "seed": seed, "status": "done", **SOIL_TABLE.get(soil, {}),
           "N": res["N"], "n": res["n_consolidated"], "height_mm": res["height_mm"],
           "phi_p": res["phi_p"], "psi_p": res["psi_p"], "phi_p_split": ex.get("phi_p_split_plane"),
           "ux_peak_mm": res["ux_peak_mm"], "I": res["inertial_reached"],
           "wall_s": float(sum(wall.values())) if wall else None}
    if drawn:
        row.update(drawn)
    return {k: _finite(v) for k, v in row.items()}


def _drawn_stats(spec) -> dict:
    """Number-mean R and S and the volume-weighted D50 of a drawn specimen."""
    order = np.argsort(spec.d)
    v = np.cumsum(spec.area[order])
    return {"R_drawn": float(np.mean(spec.R)), "S_drawn": float(np.mean(spec.S)),
            "D50_drawn": float(spec.d[order][np.searchsorted(v, 0.5 * v[-1])])}


def run_study(out: str, scale: float = 0.3, seeds: int = 3, soils=None, library=None,
              resume: bool = False, progress: bool | None = None, overrides: dict | None = None,
              figures: bool = True, run_tests: bool = True, only=None) -> dict:
    """Run the paper's soils (dense: friction 0 to consolidate, 0.5 to shear; 100 kPa), every
    soil for seed 0 first, then seed 1, ..., so a partial study already covers every soil.

    ``library``: a path, or None for the default library (built once and extended for these
    soils, see ``shear.run.open_default_library``). ``overrides``: ShearConfig fields applied to
    every test. ``resume``: continue a study in ``out`` (finished tests are read back, started
    ones continue from their checkpoints); without it, a folder that already holds a study is
    refused. ``run_tests=False`` (with ``resume``) runs nothing: the summary, figures and report
    of the tests finished so far, the others listed as not run. ``only``: soils of the plan whose
    tests this run may start or continue (the cheap ones first, say); the plan, summary, figures
    and report still cover every soil, the others' unfinished tests listed as not run. A test that fails (a named SimulationError or ValueError) is recorded with its
    reason and the study goes on; a resumed study retries it. Returns the summary."""
    from .library import ClumpLibrary
    from .shear import ShearConfig
    from .shear.run import make_shear_specimen, open_default_library, run_test
    from .specimen import PRESETS

    soils = list(PAPER_SOILS if soils is None else soils)
    for s in soils:
        if s not in PRESETS:
            raise ValueError(f"unknown soil {s!r}; known: {', '.join(PRESETS)}")
    if int(seeds) < 1:
        raise ValueError(f"seeds must be >= 1, got {seeds}")
    overrides = dict(overrides or {})
    bad = set(overrides) - {f for f in ShearConfig.__dataclass_fields__} | ({"preset", "seed"} & set(overrides))
    if bad:
        raise ValueError(f"not a per-study test setting: {', '.join(sorted(bad))}")
    plan = {"scale": float(scale), "seeds": int(seeds), "soils": soils, "overrides": overrides}
    if only is not None:
        only = list(only)
        if not only or set(only) - set(soils):
            raise ValueError(f"only: {', '.join(sorted(set(only) - set(soils))) or 'no soil'} given; "
                             f"choose among the study's soils ({', '.join(soils)})")
    ShearConfig(scale=scale, **overrides)            # every setting checked before anything runs
    os.makedirs(out, exist_ok=True)
    plan_path = os.path.join(out, "plan.json")
    if os.path.exists(plan_path):
        with open(plan_path) as f:
            old = json.load(f)
        if not resume:
            raise ValueError(f"{out} already holds a study: --resume it, or choose another folder")
        if {k: old.get(k) for k in _PLAN_KEYS} != plan:
            raise ValueError(f"{out} holds a study with other settings ({ {k: old.get(k) for k in _PLAN_KEYS} }); "
                             "resume it with those, or choose another folder")
    from . import __version__

    _write_json(plan_path, plan | {"version": __version__})

    lib, own = library, False
    if any(not PRESETS[s].get("discs") for s in soils):
        if library is None:
            lib, own = open_default_library(progress), True
        elif isinstance(library, (str, os.PathLike)):
            lib, own = ClumpLibrary.open(library), True
    rows = []
    t0 = time.time()
    try:
        supply_rep = _supply(lib, soils) if lib is not None else {}
        _write_json(os.path.join(out, "supply.json"), supply_rep)
        jobs = [(soil, seed) for seed in range(int(seeds)) for soil in soils]
        to_run = set(soils if only is None else only) if run_tests else set()
        for i, (soil, seed) in enumerate(jobs):
            d = _test_dir(out, soil, seed)
            cfg = ShearConfig(preset=soil, state="dense", scale=scale, seed=seed, **overrides)
            spec, _ = make_shear_specimen(cfg, None if PRESETS[soil].get("discs") else lib)
            drawn = _drawn_stats(spec)
            res_path = os.path.join(d, "results.json")
            if os.path.exists(res_path):
                with open(res_path) as f:
                    rows.append(_row(soil, seed, json.load(f), drawn))
                continue
            if soil not in to_run:
                rows.append({"soil": soil, "seed": seed, "status": "not run", **SOIL_TABLE.get(soil, {}), **drawn})
                continue
            _say(progress, f"[{i + 1}/{len(jobs)}] {soil} seed {seed} (scale {scale})")
            os.makedirs(d, exist_ok=True)
            err_path = os.path.join(d, "error.json")
            try:
                if os.path.isdir(os.path.join(d, "checkpoints")):
                    run_test(None, out=d, resume=True, progress=progress)
                else:
                    run_test(cfg, out=d, library=None if PRESETS[soil].get("discs") else lib,
                             progress=progress)
                if os.path.exists(err_path):
                    os.unlink(err_path)
                with open(res_path) as f:
                    rows.append(_row(soil, seed, json.load(f), drawn))
                r = rows[-1]
                _say(progress, f"    done in {(r['wall_s'] or 0) / 60:.1f} min: N {r['N']}, n {r['n']:.3f}, "
                               f"phi_p {r['phi_p']:.1f}, psi_p {r['psi_p']:.1f}")
            except (dem.SimulationError, ValueError) as e:
                _write_json(err_path, {"error": f"{type(e).__name__}: {e}",
                                       "traceback": traceback.format_exc()})
                rows.append({"soil": soil, "seed": seed, "status": f"failed: {e}", **SOIL_TABLE.get(soil, {}),
                             **drawn})
                _say(progress, f"    failed: {e}")
            summary = summarize(rows, plan)
            _write_summary(out, summary)
        summary = summarize(rows, plan)
        summary["study_wall_s_this_run"] = time.time() - t0
        _write_summary(out, summary)
        if figures:
            plot_study(out, summary, lib)
        write_report(out, summary, supply_rep)
    finally:
        if own:
            lib.close()
    return summary


def study_status(out: str) -> dict:
    """Where the study in ``out`` stands, read from its folder without running or rewriting
    anything: each planned test (in the order the study runs them) done (φp, ψp, n, wall time),
    failed (its error), under way (its stage from its newest checkpoint and, while shearing, how
    far it has come and the provisional φp and ψp: ``DirectShear.status``) or not started."""
    from .shear import DirectShear

    plan_path = os.path.join(out, "plan.json")
    if not os.path.exists(plan_path):
        raise ValueError(f"{out}: no study here (no plan.json)")
    with open(plan_path) as f:
        plan = json.load(f)
    tests = []
    for seed in range(int(plan["seeds"])):
        for soil in plan["soils"]:
            d = _test_dir(out, soil, seed)
            row = {"soil": soil, "seed": seed}
            if os.path.exists(os.path.join(d, "results.json")):
                with open(os.path.join(d, "results.json")) as f:
                    res = json.load(f)
                row.update(state="done", phi_p=res["phi_p"], psi_p=res["psi_p"], n=res["n_consolidated"],
                           N=res["N"], wall_s=round(sum(res["wall_s"].values()), 1), version=res.get("version"))
            elif os.path.exists(os.path.join(d, "error.json")):
                with open(os.path.join(d, "error.json")) as f:
                    row.update(state="failed", error=json.load(f).get("error"))
            elif os.path.isdir(os.path.join(d, "checkpoints")) and os.listdir(os.path.join(d, "checkpoints")):
                st = DirectShear.resume(d, progress=False).status()
                row.update(state="under way", stage=st["stage"], steps_done=st["steps_done"],
                           wall_s=round(sum(st["wall_s"].values()), 1))
                if "shear" in st:
                    row.update(ux_mm=st["shear"]["ux_mm"], ux_target_mm=st["shear"]["ux_target_mm"],
                               wall_s_left=st["shear"].get("wall_s_left"))
                if st.get("provisional"):
                    row.update(provisional_phi_p=st["provisional"]["phi_p"],
                               provisional_psi_p=st["provisional"]["psi_p"],
                               still_rising=st["provisional"]["still_rising"])
            else:
                row["state"] = "not started"
            tests.append(row)
    count = {k: sum(t["state"] == k for t in tests) for k in ("done", "failed", "under way", "not started")}
    return {"out": out, "plan": {k: plan.get(k) for k in _PLAN_KEYS}, "version": plan.get("version"),
            "tests": tests, "tests_total": len(tests), **{k.replace(" ", "_"): v for k, v in count.items()},
            "wall_s_done": round(sum(t["wall_s"] for t in tests if t["state"] == "done"), 1)}


def _say(progress, msg: str) -> None:
    import sys

    if progress is not False:
        print(msg, file=sys.stderr, flush=True)


def _supply(lib, soils) -> dict:
    from .sampling import supply
    from .specimen import preset

    out = {}
    for s in soils:
        _, shape, _ = preset(s)
        if shape is not None:
            out[s] = supply(lib.counts(), shape)
    return out


def _stats(vals) -> dict:
    v = np.array([x for x in vals if x is not None and math.isfinite(x)], float)
    if not len(v):
        return {"mean": None, "sd": None, "count": 0}
    return {"mean": float(v.mean()), "sd": float(v.std(ddof=1)) if len(v) > 1 else None, "count": int(len(v))}


def summarize(rows: list, plan: dict | None = None) -> dict:
    """Per-test rows plus, per soil, the mean and seed-to-seed standard deviation (ddof 1) of
    n, height, phi_p, psi_p, I and wall time."""
    per = {}
    for soil in dict.fromkeys(r["soil"] for r in rows):
        rs = [r for r in rows if r["soil"] == soil and r.get("status") == "done"]
        per[soil] = {"tests": len([r for r in rows if r["soil"] == soil and r.get("status") != "not run"]),
                     "planned": len([r for r in rows if r["soil"] == soil]), "done": len(rs),
                     **SOIL_TABLE.get(soil, {}),
                     **{k: _stats([r.get(k) for r in rs]) for k in
                        ("N", "n", "height_mm", "phi_p", "psi_p", "phi_p_split", "I", "wall_s")}}
    done = [r for r in rows if r.get("status") == "done"]
    failed = [r for r in rows if str(r.get("status", "")).startswith("failed")]
    return {"plan": plan, "rows": rows, "soils": per,
            "tests_done": len(done), "tests_failed": len(failed),
            "tests_not_run": len(rows) - len(done) - len(failed),
            "wall_s_tests": float(sum(r["wall_s"] for r in done if r.get("wall_s")))}


_CSV_COLS = ["soil", "seed", "status", "D50", "Cu", "Rm", "Sm", "R_drawn", "S_drawn", "D50_drawn", "N", "n",
             "height_mm", "phi_p", "psi_p", "phi_p_split", "ux_peak_mm", "I", "wall_s"]


def _write_summary(out: str, summary: dict) -> None:
    _write_json(os.path.join(out, "summary.json"), summary)
    with atomic_output(os.path.join(out, "summary.csv"), ".csv") as tmp, open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["kind"] + _CSV_COLS)
        for r in summary["rows"]:
            w.writerow(["test"] + [_fmt(r.get(c)) for c in _CSV_COLS])
        for soil, s in summary["soils"].items():
            for stat in ("mean", "sd"):
                row = [stat, soil, "", f"{s['done']} of {s['tests']} done"]
                for c in _CSV_COLS[3:]:
                    v = s.get(c)
                    row.append(_fmt(v.get(stat) if isinstance(v, dict) else (v if stat == "mean" else None)))
                w.writerow(row)


def _fmt(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.6g}"
    return v


# ---- trends -------------------------------------------------------------------------------------
def _slope(x, y):
    """Least-squares slope of y on x and its standard error (None where it cannot be had)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if len(x) < 3 or np.ptp(x) == 0:
        return None, None
    A = np.column_stack([x, np.ones_like(x)])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    res = y - A @ coef
    dof = len(x) - 2
    s2 = float(res @ res) / dof
    se = math.sqrt(s2 / float(((x - x.mean()) ** 2).sum()))
    return float(coef[0]), se


def trends(summary: dict) -> list:
    """The paper's trends, each judged against the seed-to-seed spread:

    - along R (30A, CG, LB, IIA, GB) and along S (IIA, IIA_0.52, IIA_0.32): the least-squares slope
      of each test's phi_p (psi_p, n) on the soil's Rm (Sm); the trend "holds" when the slope has
      the paper's sign and is more than 2 standard errors from 0 (the errors come from the
      scatter of single tests about the line, i.e. seed-to-seed spread plus misfit), "opposite"
      when it is that far on the other side, else "within the spread";
    - gradation (LB vs WGLB): the difference of the means against 2 standard errors of the
      difference (Welch), "undetermined" with fewer than 2 tests per soil."""
    rows = [r for r in summary["rows"] if r.get("status") == "done"]
    out = []

    def judge(key, name, value, se, sign):
        if value is None or se is None:
            verdict = "undetermined (too few tests)"
        elif sign * value > 2 * se:
            verdict = "holds"
        elif sign * value < -2 * se:
            verdict = "opposite"
        else:
            verdict = "within the spread"
        out.append({"key": key, "trend": name, "estimate": value, "se": se, "verdict": verdict})

    for study, q, sign, text in (("roundness", "phi_p", -1, "phi_p rises as R falls"),
                                 ("roundness", "psi_p", -1, "psi_p rises as R falls"),
                                 ("sphericity", "phi_p", -1, "phi_p rises as S falls"),
                                 ("sphericity", "psi_p", -1, "psi_p rises as S falls"),
                                 ("sphericity", "n", -1, "elongated soils consolidate to a larger porosity")):
        st = STUDIES[study]
        rs = [r for r in rows if r["soil"] in st["soils"] and r.get(q) is not None]
        b, se = _slope([r[st["x"]] for r in rs], [r[q] for r in rs])
        judge(f"{q}~{study}", f"{text} (slope d{q}/d{st['x']})", b, se, sign)
    for q, text in (("phi_p", "phi_p rises with Cu (WGLB > LB)"), ("psi_p", "psi_p rises with Cu (WGLB > LB)")):
        a = [r[q] for r in rows if r["soil"] == "LB" and r.get(q) is not None]
        b = [r[q] for r in rows if r["soil"] == "WGLB" and r.get(q) is not None]
        if len(a) >= 2 and len(b) >= 2:
            diff = float(np.mean(b) - np.mean(a))
            se = math.sqrt(np.var(a, ddof=1) / len(a) + np.var(b, ddof=1) / len(b))
        else:
            diff = float(np.mean(b) - np.mean(a)) if a and b else None
            se = None
        judge(f"{q}~gradation", f"{text} (difference of means)", diff, se, +1)
    return out


def write_report(out: str, summary: dict, supply_rep: dict | None = None) -> str:
    """``report.md``: the table of soils, the library's supply of each, and the trends."""
    from . import __version__

    plan = summary.get("plan") or {}
    L = [f"# Parametric study (clumpcore {__version__}, {time.strftime('%Y-%m-%d')})", "",
         f"Scale {plan.get('scale')} of the paper's 100 x 48 mm box, seeds {plan.get('seeds')}, dense "
         "(friction 0 to consolidate, 0.5 to shear, 0.95 on the walls), sigma_n 100 kPa. "
         f"{summary['tests_done']} tests done, {summary['tests_failed']} failed, "
         f"{summary.get('tests_not_run', 0)} not run yet (`--resume` runs them); "
         f"{summary['wall_s_tests'] / 60:.1f} min of test wall time.", "",
         "Covariance of (R, S): IB's measured one for IB; for the other soils, whose means alone the "
         "paper gives, IB's coefficients of variation and correlation scaled to each soil's means.", "",
         "| soil | Rm | Sm | Cu | tests | N | n | height mm | phi_p deg | psi_p deg | phi_p split plane | I | wall min |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def ms(s, k, f="{:.1f}"):
        v = s.get(k) or {}
        if v.get("mean") is None:
            return "-"
        return f.format(v["mean"]) + ("" if v.get("sd") is None else " ± " + f.format(v["sd"]))

    for soil, s in summary["soils"].items():
        wall = (s.get("wall_s") or {}).get("mean")
        L.append(f"| {soil} | {s.get('Rm')} | {s.get('Sm')} | {s.get('Cu')} | {s['done']}/{s.get('planned', s['tests'])} | "
                 f"{ms(s, 'N', '{:.0f}')} | {ms(s, 'n', '{:.3f}')} | {ms(s, 'height_mm', '{:.2f}')} | "
                 f"{ms(s, 'phi_p')} | {ms(s, 'psi_p')} | {ms(s, 'phi_p_split')} | {ms(s, 'I', '{:.1e}')} | "
                 f"{'-' if wall is None else f'{wall / 60:.1f}'} |")
    failed = [r for r in summary["rows"] if r.get("status", "").startswith("failed")]
    if failed:
        L += ["", "Failed tests:", ""] + [f"- {r['soil']} seed {r['seed']}: {r['status']}" for r in failed]
    L += ["", "## The paper's trends, against the seed-to-seed spread", "",
          "| trend | estimate | standard error | verdict |", "|---|---|---|---|"]
    for t in trends(summary):
        e = "-" if t["estimate"] is None else f"{t['estimate']:.3g}"
        se = "-" if t["se"] is None else f"{t['se']:.2g}"
        L.append(f"| {t['trend']} | {e} | {se} | {t['verdict']} |")
    if supply_rep:
        L += ["", "## Library supply of each soil's (R, S) distribution", "",
              "| soil | mass on empty locations | mean move (R, S units) | target mean R, S | drawn mean R, S |",
              "|---|---|---|---|---|"]
        for soil, s in supply_rep.items():
            L.append(f"| {soil} | {100 * s['empty_mass']:.1f} % | {s['mean_shift']:.4f} | "
                     f"{s['target_mean'][0]:.3f}, {s['target_mean'][1]:.3f} | "
                     f"{s['drawn_mean'][0]:.3f}, {s['drawn_mean'][1]:.3f} |")
        L += ["", "Target means are those of the Gaussian truncated to [0, 1]; the library's locations "
              "were extended for these soils where they were empty (`clumpcore library extend`)."]
    L += ["", "Figures: fig14_distributions.png, fig15_roundness_curves.png, fig16_vs_R.png, "
          "fig18_sphericity_curves.png, fig19_vs_S.png, fig20_gradation.png, consolidated.png.", ""]
    text = "\n".join(L)
    with atomic_output(os.path.join(out, "report.md"), ".md") as tmp, open(tmp, "w") as f:
        f.write(text)
    return text


# ---- pictures -----------------------------------------------------------------------------------
def _curves(out: str, soil: str, seed: int):
    """A test's curves with ``ratio``: T/P smoothed as the peak is taken (a centred moving
    average over the test's smoothing window), so the pictures show what φp was read from."""
    from .shear.analysis import moving_average

    d = _test_dir(out, soil, seed)
    p = os.path.join(d, "curves.csv")
    if not os.path.exists(p):
        return None
    z = np.genfromtxt(p, delimiter=",", names=True)
    win = 0.0
    try:
        with open(os.path.join(d, "results.json")) as f:
            win = float(json.load(f)["smoothing_window_mm"])
    except (OSError, KeyError, ValueError):
        pass
    dux = float(np.median(np.diff(z["ux_mm"]))) if len(z) > 2 else 0.0
    k = int(round(win / dux)) | 1 if dux > 0 and win > 0 else 1
    ratio = moving_average(z["T_N"], k) / np.maximum(moving_average(z["P_N"], k), 1e-30)
    return {"ux_mm": z["ux_mm"], "uy_mm": z["uy_mm"], "ratio": ratio}


def _legend(ax, **kw) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kw)


def plot_study(out: str, summary: dict, lib=None) -> None:
    """The paper's Fig. 14-20 from a study folder (Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .shear import ShearConfig
    from .shear.run import make_shear_specimen
    from .specimen import PRESETS, preset

    plan = summary["plan"]
    soils = [s for s in plan["soils"]]
    seeds = list(range(plan["seeds"]))
    colors = dict(zip(PAPER_SOILS, plt.cm.tab10.colors))

    # Fig. 14: target and drawn PSD, R and S (seed 0 specimens)
    fig, ax = plt.subplots(1, 3, figsize=(13, 4), constrained_layout=True)
    for soil in soils:
        c = colors.get(soil)
        psd, shape, _ = preset(soil)
        cfg = ShearConfig(preset=soil, scale=plan["scale"], seed=0, **plan["overrides"])
        try:
            spec, _ = make_shear_specimen(cfg, None if PRESETS[soil].get("discs") else lib)
        except ValueError:
            continue
        dd = np.geomspace(0.05, 10, 300)
        ax[0].semilogx(dd, 100 * np.asarray(psd.cdf(dd)), color=c, lw=1)
        o = np.argsort(spec.d)
        ax[0].semilogx(spec.d[o], 100 * np.cumsum(spec.area[o]) / spec.area.sum(), color=c, lw=2.5, alpha=0.5,
                       label=soil)
        if shape is not None:
            w = shape.grid_weights()
            g = np.arange(101) / 100
            ax[1].plot(g, np.cumsum(w.sum(1)), color=c, lw=1)
            ax[2].plot(g, np.cumsum(w.sum(0)), color=c, lw=1)
        for k, v in ((1, spec.R), (2, spec.S)):
            x = np.sort(v)
            ax[k].step(x, np.arange(1, len(x) + 1) / len(x), color=c, lw=2.5, alpha=0.5, where="post")
    ax[0].set(xlabel="d (mm)", ylabel="% finer by volume", xlim=(0.1, 6), title="size: target (thin), drawn (thick)")
    ax[0].set_xticks([0.1, 0.2, 0.5, 1, 2, 5], ["0.1", "0.2", "0.5", "1", "2", "5"])
    ax[0].minorticks_off()
    ax[1].set(xlabel="roundness R", ylabel="cumulative fraction", title="R: target (thin), drawn (thick)")
    ax[2].set(xlabel="sphericity S", ylabel="cumulative fraction", title="S: target (thin), drawn (thick)")
    _legend(ax[0], fontsize=7)
    fig.savefig(os.path.join(out, "fig14_distributions.png"), dpi=110)
    plt.close(fig)

    def curves_fig(group, name, title):
        g = [s for s in group if s in soils]
        if not g:
            return
        fig, ax = plt.subplots(2, 1, figsize=(6, 7), sharex=True, constrained_layout=True)
        for soil in g:
            for seed in seeds:
                z = _curves(out, soil, seed)
                if z is None:
                    continue
                kw = dict(color=colors.get(soil), lw=1.2 if seed == 0 else 0.6, alpha=1 if seed == 0 else 0.5,
                          label=soil if seed == 0 else None)
                ax[0].plot(z["ux_mm"], z["ratio"], **kw)
                ax[1].plot(z["ux_mm"], z["uy_mm"], **kw)
        ax[0].set(ylabel="τ / σn (T/P, smoothed as for φp)", title=title)
        ax[1].set(xlabel="horizontal displacement ux (mm)", ylabel="vertical displacement uy (mm)")
        _legend(ax[0], fontsize=8)
        for a in ax:
            a.grid(alpha=0.3)
        fig.savefig(os.path.join(out, name), dpi=110)
        plt.close(fig)

    curves_fig(STUDIES["roundness"]["soils"], "fig15_roundness_curves.png", "soils of different roundness")
    curves_fig(STUDIES["sphericity"]["soils"], "fig18_sphericity_curves.png", "IIA at three sphericities")

    def vs_fig(study, name, xlabel):
        st = STUDIES[study]
        g = [s for s in st["soils"] if s in summary["soils"]]
        if not g:
            return
        fig, ax = plt.subplots(1, 2, figsize=(9, 3.8), constrained_layout=True)
        for k, q in enumerate(("phi_p", "psi_p")):
            for soil in g:
                s = summary["soils"][soil]
                rs = [r for r in summary["rows"] if r["soil"] == soil and r.get(q) is not None]
                ax[k].plot([s[st["x"]]] * len(rs), [r[q] for r in rs], "o", color="0.6", ms=3)
                if s[q]["mean"] is not None:
                    ax[k].errorbar(s[st["x"]], s[q]["mean"], yerr=s[q]["sd"] or 0, fmt="s", color=colors.get(soil),
                                   capsize=3, label=soil)
            ax[k].set(xlabel=xlabel, ylabel={"phi_p": "φp (deg)", "psi_p": "ψp (deg)"}[q])
            ax[k].grid(alpha=0.3)
        _legend(ax[0], fontsize=7)
        fig.savefig(os.path.join(out, name), dpi=110)
        plt.close(fig)

    vs_fig("roundness", "fig16_vs_R.png", "mean roundness Rm")
    vs_fig("sphericity", "fig19_vs_S.png", "mean sphericity Sm")

    g = [s for s in STUDIES["gradation"]["soils"] if s in soils]
    if g:
        fig, ax = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
        for soil in g:
            for seed in seeds:
                z = _curves(out, soil, seed)
                if z is None:
                    continue
                kw = dict(color=colors.get(soil), lw=1.2 if seed == 0 else 0.6, label=soil if seed == 0 else None)
                ax[0].plot(z["ux_mm"], z["ratio"], **kw)
                ax[1].plot(z["ux_mm"], z["uy_mm"], **kw)
        for j, q in enumerate(("phi_p", "psi_p")):
            m = [summary["soils"].get(s, {}).get(q, {}).get("mean") for s in g]
            sd = [summary["soils"].get(s, {}).get(q, {}).get("sd") or 0 for s in g]
            ax[2].bar(np.arange(len(g)) + 0.38 * j, [v if v is not None else 0 for v in m], 0.36, yerr=sd,
                      capsize=3, label={"phi_p": "φp", "psi_p": "ψp"}[q])
        ax[2].set_xticks(np.arange(len(g)) + 0.19, g)
        ax[2].set(ylabel="deg")
        _legend(ax[2], fontsize=8)
        ax[0].set(xlabel="ux (mm)", ylabel="τ / σn", title="LB (Cu 1.3) against WGLB (Cu 8.7)")
        ax[1].set(xlabel="ux (mm)", ylabel="uy (mm)")
        _legend(ax[0], fontsize=8)
        fig.savefig(os.path.join(out, "fig20_gradation.png"), dpi=110)
        plt.close(fig)

    # one consolidated specimen per soil (the tests' own pictures, tiled)
    imgs = [(s, os.path.join(_test_dir(out, s, 0), "consolidated.png")) for s in soils]
    imgs = [(s, p) for s, p in imgs if os.path.exists(p)]
    if imgs:
        n = len(imgs)
        cols = min(4, n)
        rows_ = math.ceil(n / cols)
        fig, ax = plt.subplots(rows_, cols, figsize=(4 * cols, 3 * rows_), squeeze=False, constrained_layout=True)
        for a in ax.ravel():
            a.axis("off")
        for a, (s, p) in zip(ax.ravel(), imgs):
            a.imshow(plt.imread(p))
            a.set_title(s, fontsize=9)
        fig.savefig(os.path.join(out, "consolidated.png"), dpi=110)
        plt.close(fig)


def copy_figures(out: str, dest: str) -> list:
    """Copy the study's pictures and report into ``dest`` (e.g. bench/study/); returns the names."""
    os.makedirs(dest, exist_ok=True)
    names = [n for n in sorted(os.listdir(out)) if n.endswith((".png", ".md", ".csv", ".json")) and n != "plan.json"]
    for n in names:
        shutil.copyfile(os.path.join(out, n), os.path.join(dest, n))
    return names
