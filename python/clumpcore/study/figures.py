"""The paper's Fig. 14-20 from a study folder, and copying a study's pictures elsewhere."""
from __future__ import annotations

import json
import math
import os
import shutil

import numpy as np
from matplotlib import colormaps
from matplotlib.image import imread

from ..curves import moving_average
from ..plots import figure, save
from ..shear import ShearConfig, make_shear_specimen
from ..soils import PAPER_SOILS, STUDIES, is_discs, preset
from .layout import test_dir

__all__ = ["plot_study", "copy_figures", "test_curves"]


def test_curves(out: str, soil: str, seed: int):
    """A test's curves with ``ratio``: T/P smoothed as the peak is taken (a centred moving
    average over the test's smoothing window), so the pictures show what φp was read from."""
    d = test_dir(out, soil, seed)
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


def plot_study(out: str, summary: dict, lib=None, specimens: dict | None = None) -> None:
    """The paper's Fig. 14-20 from a study folder. ``specimens``: {soil: its seed-0 specimen}
    where the caller has them (the others are drawn from ``lib``)."""
    plan = summary["plan"]
    soils = [s for s in plan["soils"]]
    n = plan["seeds"]
    seeds = list(range(max(n.values()) if isinstance(n, dict) else int(n)))   # test_curves skips those not run
    colors = dict(zip(PAPER_SOILS, colormaps["tab10"].colors))

    # Fig. 14: target and drawn PSD, R and S (seed 0 specimens)
    fig = figure((13, 4), layout="constrained")
    ax = fig.subplots(1, 3)
    for soil in soils:
        c = colors.get(soil)
        psd, shape, _ = preset(soil)
        cfg = ShearConfig(preset=soil, scale=plan["scale"], seed=0, **plan["overrides"])
        try:
            spec = (specimens or {}).get(soil) or make_shear_specimen(cfg, None if is_discs(soil) else lib)[0]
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
    save(fig, os.path.join(out, "fig14_distributions.png"), dpi=110)

    def curves_fig(group, name, title):
        g = [s for s in group if s in soils]
        if not g:
            return
        fig = figure((6, 7), layout="constrained")
        ax = fig.subplots(2, 1, sharex=True)
        for soil in g:
            for seed in seeds:
                z = test_curves(out, soil, seed)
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
        save(fig, os.path.join(out, name), dpi=110)

    curves_fig(STUDIES["roundness"]["soils"], "fig15_roundness_curves.png", "soils of different roundness")
    curves_fig(STUDIES["sphericity"]["soils"], "fig18_sphericity_curves.png", "IIA at three sphericities")

    def vs_fig(study, name, xlabel):
        st = STUDIES[study]
        g = [s for s in st["soils"] if s in summary["soils"]]
        if not g:
            return
        fig = figure((9, 3.8), layout="constrained")
        ax = fig.subplots(1, 2)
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
        save(fig, os.path.join(out, name), dpi=110)

    vs_fig("roundness", "fig16_vs_R.png", "mean roundness Rm")
    vs_fig("sphericity", "fig19_vs_S.png", "mean sphericity Sm")

    g = [s for s in STUDIES["gradation"]["soils"] if s in soils]
    if g:
        fig = figure((13, 3.8), layout="constrained")
        ax = fig.subplots(1, 3)
        for soil in g:
            for seed in seeds:
                z = test_curves(out, soil, seed)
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
        save(fig, os.path.join(out, "fig20_gradation.png"), dpi=110)

    # one consolidated specimen per soil (the tests' own pictures, tiled)
    imgs = [(s, os.path.join(test_dir(out, s, 0), "consolidated.png")) for s in soils]
    imgs = [(s, p) for s, p in imgs if os.path.exists(p)]
    if imgs:
        n = len(imgs)
        cols = min(4, n)
        rows_ = math.ceil(n / cols)
        fig = figure((4 * cols, 3 * rows_), layout="constrained")
        ax = fig.subplots(rows_, cols, squeeze=False)
        for a in ax.ravel():
            a.axis("off")
        for a, (s, p) in zip(ax.ravel(), imgs):
            a.imshow(imread(p))
            a.set_title(s, fontsize=9)
        save(fig, os.path.join(out, "consolidated.png"), dpi=110)


def copy_figures(out: str, dest: str) -> list:
    """Copy the study's pictures and report into ``dest`` (e.g. bench/study/); returns the names."""
    os.makedirs(dest, exist_ok=True)
    names = [n for n in sorted(os.listdir(out)) if n.endswith((".png", ".md", ".csv", ".json")) and n != "plan.json"]
    for n in names:
        shutil.copyfile(os.path.join(out, n), os.path.join(dest, n))
    return names
