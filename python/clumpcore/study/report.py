"""A study's summary (per test and per soil: mean and seed-to-seed sd), its CSV, the trend tests
against the paper, and report.md."""
from __future__ import annotations

import csv
import math
import os
import time

import numpy as np

from .._io import atomic_output
from .._version import __version__
from ..soils import SOIL_TABLE, STUDIES, is_discs
from .layout import write_json

__all__ = ["summarize", "write_summary", "trends", "write_report", "STRENGTH_MEASURE", "MEASURES"]

# the soil's strength: the friction mobilised in the measurement band (ShearResult.phi_band_mob):
# the Love-Weber stress about the split, clear of the side walls, read over a fixed displacement
# window, so neither the walls' share, nor which half a straddling grain's centre is in, nor a
# single peak sample decides it (its seed-to-seed sd is the smallest of the strength measures)
STRENGTH_MEASURE = "phi_band_mob"
MEASURES = ("phi_mob", "phi_split_peak", "phi_band_mob", "phi_band_peak", "phi_band_cs", "psi_max", "phi_cs", "n_cs")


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
                        ("N", "n", "height_mm", "phi_p", "psi_p", "phi_p_split", "I", "wall_s") + MEASURES}}
    done = [r for r in rows if r.get("status") == "done"]
    failed = [r for r in rows if str(r.get("status", "")).startswith("failed")]
    return {"plan": plan, "strength_measure": STRENGTH_MEASURE, "rows": rows, "soils": per,
            "tests_done": len(done), "tests_failed": len(failed),
            "tests_not_run": len(rows) - len(done) - len(failed),
            "wall_s_tests": float(sum(r["wall_s"] for r in done if r.get("wall_s")))}


_CSV_COLS = ["soil", "seed", "status", "D50", "Cu", "Rm", "Sm", "R_drawn", "S_drawn", "D50_drawn", "N", "n",
             "height_mm", "phi_p", "psi_p", "phi_p_split", "ux_peak_mm", "I", "wall_s", *MEASURES]


def write_summary(out: str, summary: dict) -> None:
    write_json(os.path.join(out, "summary.json"), summary)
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


def _joint_fit(xy, y):
    """Least-squares y = a + b_R R + b_S S: ((b_R, b_S), (se_R, se_S)), None where the design
    cannot separate them (fewer than 4 tests, or R and S not both varied)."""
    if len(y) < 4:
        return None
    X = np.column_stack([np.asarray(xy, float), np.ones(len(y))])
    if np.linalg.matrix_rank(X) < 3:
        return None
    y = np.asarray(y, float)
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    dof = len(y) - 3
    if dof < 1:
        return None
    s2 = float(((y - X @ coef) ** 2).sum()) / dof
    cov = s2 * np.linalg.inv(X.T @ X)
    return (float(coef[0]), float(coef[1])), (float(math.sqrt(cov[0, 0])), float(math.sqrt(cov[1, 1])))


PAPER_RANGE = {"R": (0.15, 0.62), "S": (0.32, 0.72)}   # the clump soils' span of Rm and Sm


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
    # the soil's strength on the split plane, over the clump soils only (the discs apart): a joint
    # least-squares fit q = a + b_R Rm + b_S Sm over every test of those soils
    clumps = [r for r in rows if not is_discs(r["soil"])]
    for q in (STRENGTH_MEASURE, "phi_band_cs", "phi_mob", "phi_split_peak", "psi_max", "phi_cs", "phi_p"):
        rs = [r for r in clumps if r.get(q) is not None]
        fit = _joint_fit([(r["Rm"], r["Sm"]) for r in rs], [r[q] for r in rs])
        for k, x in ((0, "R"), (1, "S")):
            b, se = (None, None) if fit is None else (fit[0][k], fit[1][k])
            judge(f"{q}~{x}|clumps", f"{q} rises as {x} falls among the clump soils (joint fit, d{q}/d{x}m)",
                  b, se, -1)
            # the same as the change over the paper's range (R 0.62 -> 0.15, S 0.72 -> 0.32)
            lo, hi = PAPER_RANGE[x]
            out[-1].update(effect=None if b is None else b * (lo - hi), effect_se=None if se is None else se * (hi - lo),
                           effect_range=f"{x} {hi:g} -> {lo:g}")
    discs = [r[STRENGTH_MEASURE] for r in rows if is_discs(r["soil"]) and r.get(STRENGTH_MEASURE) is not None]
    others = [r[STRENGTH_MEASURE] for r in clumps if r.get(STRENGTH_MEASURE) is not None]
    if len(discs) >= 2 and len(others) >= 2:
        judge(f"{STRENGTH_MEASURE}~discs", f"the discs are weaker than the clump soils ({STRENGTH_MEASURE}, "
              "difference of means)", float(np.mean(others) - np.mean(discs)),
              math.sqrt(np.var(discs, ddof=1) / len(discs) + np.var(others, ddof=1) / len(others)), +1)
    for q, text in (("phi_p", "phi_p rises with Cu (WGLB > LB)"), ("psi_p", "psi_p rises with Cu (WGLB > LB)"),
                    (STRENGTH_MEASURE, f"{STRENGTH_MEASURE} rises with Cu (WGLB > LB)")):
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
    plan = summary.get("plan") or {}
    L = [f"# Parametric study (clumpcore {__version__}, {time.strftime('%Y-%m-%d')})", "",
         f"Scale {plan.get('scale')} of the paper's 100 x 48 mm box, seeds {plan.get('seeds')}, dense "
         "(friction 0 to consolidate, 0.5 to shear, 0.95 on the walls), sigma_n 100 kPa. "
         f"{summary['tests_done']} tests done, {summary['tests_failed']} failed, "
         f"{summary.get('tests_not_run', 0)} not run yet (`--resume` runs them); "
         f"{summary['wall_s_tests'] / 60:.1f} min of test wall time.", "",
         "Covariance of (R, S): IB's measured one for IB; for the other soils, whose means alone the "
         "paper gives, IB's coefficients of variation and correlation scaled to each soil's means.", "",
         f"The soil's strength is `{STRENGTH_MEASURE}`: the friction mobilised in the measurement band (the Love-Weber "
         "stress of a band about the split, clear of the side walls), averaged over a fixed displacement window; "
         "`phi_mob` is the same on the split plane (wall contacts attributed to the half a body's centre is in); "
         "`phi_p` is the paper's atan(T/P) at the peak (T the upper half's load, P the cap's: the side walls' "
         "vertical share is in it).", "",
         *(["Boxes per soil (each at least 6 of its largest grains high): "
            + ", ".join(f"{k} {'refused' if v is None else v}" for k, v in plan["soil_scales"].items()) + ".", ""]
           if plan.get("soil_scales") else []),
         "| soil | Rm | Sm | Cu | tests | N | n | phi_band_mob deg | phi_mob deg | phi_p (T/P) deg | psi_max deg | "
         "psi_p deg | phi_band_cs deg | n_cs | I | wall min |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def ms(s, k, f="{:.1f}"):
        v = s.get(k) or {}
        if v.get("mean") is None:
            return "-"
        return f.format(v["mean"]) + ("" if v.get("sd") is None else " ± " + f.format(v["sd"]))

    for soil, s in summary["soils"].items():
        wall = (s.get("wall_s") or {}).get("mean")
        L.append(f"| {soil} | {s.get('Rm')} | {s.get('Sm')} | {s.get('Cu')} | {s['done']}/{s.get('planned', s['tests'])} | "
                 f"{ms(s, 'N', '{:.0f}')} | {ms(s, 'n', '{:.3f}')} | {ms(s, 'phi_band_mob')} | {ms(s, 'phi_mob')} | "
                 f"{ms(s, 'phi_p')} | {ms(s, 'psi_max')} | {ms(s, 'psi_p')} | {ms(s, 'phi_band_cs')} | "
                 f"{ms(s, 'n_cs', '{:.3f}')} | "
                 f"{ms(s, 'I', '{:.1e}')} | "
                 f"{'-' if wall is None else f'{wall / 60:.1f}'} |")
    failed = [r for r in summary["rows"] if r.get("status", "").startswith("failed")]
    if failed:
        L += ["", "Failed tests:", ""] + [f"- {r['soil']} seed {r['seed']}: {r['status']}" for r in failed]
    L += ["", "## The paper's trends, against the seed-to-seed spread", "",
          "| trend | estimate | standard error | as a change over the paper's range | verdict |",
          "|---|---|---|---|---|"]
    for t in trends(summary):
        e = "-" if t["estimate"] is None else f"{t['estimate']:.3g}"
        se = "-" if t["se"] is None else f"{t['se']:.2g}"
        ch = "" if t.get("effect") is None else (
            f"{t['effect']:+.1f}" + ("" if t.get("effect_se") is None else f" ± {t['effect_se']:.1f}")
            + f" ({t['effect_range']})")
        L.append(f"| {t['trend']} | {e} | {se} | {ch} | {t['verdict']} |")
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
