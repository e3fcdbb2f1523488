"""Pictures (matplotlib, drawn on Agg canvases without pyplot, so importing clumpcore never
changes a user's backend): grains, clumps, libraries, specimens, DEM scenes and shear curves.
Each function draws what it is given and imports nothing of the pipeline."""
from __future__ import annotations

import matplotlib.patches as mp
import numpy as np
from matplotlib.collections import LineCollection, PatchCollection
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import NullFormatter, NullLocator

from .curves import moving_average

__all__ = ["figure", "save", "plot_measurement", "plot_distribution", "plot_clump", "plot_library_map",
           "plot_library_histograms", "plot_library_gallery", "plot_specimen", "plot_world",
           "plot_shear_box", "plot_shear_curves"]


def figure(figsize=(4.5, 4.5), **kw) -> Figure:
    """A new figure on its own Agg canvas (``kw``: e.g. ``layout="constrained"``)."""
    return Figure(figsize=figsize, **kw)


def save(fig: Figure, path, dpi: int = 110) -> None:
    """Write ``fig`` to ``path`` (PNG by the suffix)."""
    fig.savefig(path, dpi=dpi)


def plot_measurement(m, outline: np.ndarray, path, title: str | None = None) -> None:
    """Outline, smoothed outline, corner circles, maximum inscribed circle and the min-area
    rectangle of one measured grain (like Fig. 1 of Zheng & Hryciw-style reports)."""
    fig = figure()
    ax = fig.add_subplot(111)
    o = np.vstack([outline, outline[:1]])
    ax.plot(o[:, 0], o[:, 1], color="0.55", lw=0.8, label="outline")
    s = np.vstack([m.smoothed, m.smoothed[:1]])
    ax.plot(s[:, 0], s[:, 1], color="k", lw=1.0, label="smoothed")
    t = np.linspace(0, 2 * np.pi, 200)
    wts = np.asarray(m.corner_weights, float) if len(m.corner_weights) == len(m.corners) else np.ones(len(m.corners))
    full = weak = False
    for (x, y, r), wt in zip(m.corners, wts):
        # a corner's weight in the mean radius: full ones solid, partial ones fainter, weight 0
        # (found but not counted) dotted
        style = dict(color="tab:red", lw=0.9 * max(wt, 0.3), alpha=0.35 + 0.65 * min(max(wt, 0), 1),
                     ls="-" if wt > 0 else ":")
        lab = None
        if wt >= 1 and not full:
            lab, full = "corner circles", True
        elif wt < 1 and not weak:
            lab, weak = "corners (partial or no weight)", True
        ax.plot(x + r * np.cos(t), y + r * np.sin(t), label=lab, **style)
    x, y, r = m.mic
    ax.plot(x + r * np.cos(t), y + r * np.sin(t), color="tab:blue", lw=1.2, label="inscribed circle")
    c, sn = np.cos(m.box_angle), np.sin(m.box_angle)
    e1, e2 = np.array([c, sn]), np.array([-sn, c])
    bx, by = m.box_center
    pts = [np.array([bx, by]) + a * m.length / 2 * e1 + b * m.width / 2 * e2
           for a, b in ((1, 1), (-1, 1), (-1, -1), (1, -1), (1, 1))]
    pts = np.array(pts)
    ax.plot(pts[:, 0], pts[:, 1], color="tab:green", lw=0.8, ls="--", label="min-area box")
    ax.set_aspect("equal")
    ax.invert_yaxis()  # image coordinates: y down
    ax.set_title(title or f"R = {m.R:.2f}  S = {m.S:.2f}  d = {m.d:.0f} px  corners = {m.n_corners}",
                 fontsize=9)
    # the same legend on every grain's picture (entries for corner kinds it lacks included), below
    # the grain, where it cannot cover a small one
    if not full:
        ax.plot([], [], color="tab:red", lw=0.9, label="corner circles")
    if not weak:
        ax.plot([], [], color="tab:red", lw=0.4, alpha=0.5, label="corners (partial or no weight)")
    order = ["outline", "smoothed", "corner circles", "corners (partial or no weight)", "inscribed circle",
             "min-area box"]
    handles = {h.get_label(): h for h in ax.get_lines() if not h.get_label().startswith("_")}
    ax.legend([handles[k] for k in order], order, fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.02),
              ncol=3, frameon=False)
    ax.set_xticks([]), ax.set_yticks([])
    fig.tight_layout()
    save(fig, path, dpi=110)


def plot_distribution(ms, path, title: str = "") -> None:
    """Histograms of R and S and the R-S scatter of a set of measurements."""
    fig = figure((9, 3))
    R = np.array([m.R for m in ms], float)
    S = np.array([m.S for m in ms], float)
    ok = np.isfinite(R)
    axs = fig.subplots(1, 3)
    axs[0].hist(R[ok], bins=np.linspace(0, 1, 21), color="tab:red")
    axs[0].set_xlabel("roundness R")
    axs[1].hist(S, bins=np.linspace(0, 1, 21), color="tab:blue")
    axs[1].set_xlabel("sphericity S")
    axs[2].scatter(R[ok], S[ok], s=6)
    axs[2].set_xlim(0, 1), axs[2].set_ylim(0, 1)
    axs[2].set_xlabel("R"), axs[2].set_ylabel("S")
    fig.suptitle(title or f"{ok.sum()} grains", fontsize=9)
    fig.tight_layout()
    save(fig, path, dpi=110)


def plot_clump(clump, path, outline: np.ndarray | None = None, title: str | None = None) -> None:
    """The clump in its normalised frame: corner circles and non-corner circles in two colours
    over the grain outline (like Fig. 2d of the corner-preserving method)."""
    fig = figure()
    ax = fig.add_subplot(111)
    if outline is not None:
        c, s = np.cos(-clump.angle), np.sin(-clump.angle)
        u = (np.asarray(outline) - np.asarray(clump.origin)) / clump.scale
        g = u @ np.array([[c, s], [-s, c]])
        g = np.vstack([g, g[:1]])
        ax.plot(g[:, 0], g[:, 1], color="k", lw=1.0)
    for (x, y, r), corner in zip(clump.circles, clump.is_corner):
        ax.add_patch(mp.Circle((x, y), r, fill=False, lw=0.8,
                               color="tab:red" if corner else "tab:blue"))
    ax.set_aspect("equal")
    lim = np.abs(clump.circles[:, :2]).max() + clump.circles[:, 2].max()
    ax.set_xlim(-lim, lim), ax.set_ylim(-lim, lim)
    ax.set_title(title or f"n_c = {clump.n_c} ({clump.n_corner} corner, red)  AR = {clump.ar:.3f}\n"
                 f"grain R={clump.R_grain:.2f} S={clump.S_grain:.2f}  clump R={clump.R:.2f} S={clump.S:.2f}",
                 fontsize=8)
    ax.set_xticks([]), ax.set_yticks([])
    fig.tight_layout()
    save(fig, path, dpi=110)


def plot_library_map(lib, path) -> None:
    """Clumps per (RL, SL) location (like the paper's Fig. 4)."""
    fig = figure((5.2, 4.5))
    ax = fig.add_subplot(111)
    c = lib.counts().astype(float)
    c[c == 0] = np.nan
    im = ax.imshow(c.T, origin="lower", extent=(-0.5, 100.5, -0.5, 100.5), cmap="viridis")
    fig.colorbar(im, ax=ax, label="clumps per location")
    ax.set_xlabel("RL = round(100 R)"), ax.set_ylabel("SL = round(100 S)")
    ax.set_title(f"{len(lib)} clumps, {int((lib.counts() > 0).sum())} locations occupied", fontsize=9)
    fig.tight_layout()
    save(fig, path, dpi=110)


def plot_library_histograms(lib, path) -> None:
    """Histograms of RL and SL (like the paper's Fig. 5)."""
    fig = figure((8, 3))
    axs = fig.subplots(1, 2)
    axs[0].hist(lib.RL, bins=np.arange(-0.5, 101.5, 2), color="tab:red")
    axs[0].set_xlabel("RL")
    axs[1].hist(lib.SL, bins=np.arange(-0.5, 101.5, 2), color="tab:blue")
    axs[1].set_xlabel("SL")
    for a in axs:
        a.set_ylabel("clumps")
    fig.tight_layout()
    save(fig, path, dpi=110)


def plot_library_gallery(lib, path, keys=None, n: int = 12) -> None:
    """Selected clumps with their R, S and n_c (like the paper's Fig. 3). By default the clumps
    nearest to an even spread of R at three sphericities."""
    if keys is None:
        keys = []
        for s in (0.45, 0.7, 0.95):
            for r in np.linspace(0.15, 0.85, n // 3):
                k = lib.at(*lib.nearest(int(round(100 * r)), int(round(100 * s))))[0]
                if k not in keys:
                    keys.append(k)
    cols = min(len(keys), n // 3 if n >= 3 else 1) or 1
    rows = int(np.ceil(len(keys) / cols))
    fig = figure((2.0 * cols, 2.1 * rows))
    for i, k in enumerate(keys):
        c = lib.get(k)
        ax = fig.add_subplot(rows, cols, i + 1)
        for (x, y, r), corner in zip(c.circles, c.is_corner):
            ax.add_patch(mp.Circle((x, y), r, lw=0.5, fill=True, alpha=0.5,
                                   color="tab:red" if corner else "tab:blue"))
        ax.set_xlim(-1.1, 1.1), ax.set_ylim(-1.1, 1.1), ax.set_aspect("equal")
        ax.set_xticks([]), ax.set_yticks([])
        ax.set_title(f"{k}\nR={c.R:.2f} S={c.S:.2f} n={c.n_c}", fontsize=6)
    fig.tight_layout()
    save(fig, path, dpi=110)


def _log_ticks(ax, lo: float, hi: float) -> None:
    """Plain labels at 1-2-5 steps on a log axis (the default minor labels overlap)."""
    ticks = [m * 10.0 ** e for e in range(int(np.floor(np.log10(lo))) - 1, int(np.ceil(np.log10(hi))) + 1)
             for m in (1, 2, 5)]
    ticks = [t for t in ticks if lo / 1.5 <= t <= hi * 1.5]
    if len(ticks) >= 2:
        ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
        ax.xaxis.set_minor_locator(NullLocator())
        ax.xaxis.set_minor_formatter(NullFormatter())


def plot_specimen(spec, psd, shape, path, ks: dict, title: str = "") -> None:
    """Specimen against its targets (like the paper's Fig. 11: size by volume, R and S by number)
    and the R-S locations drawn (Fig. 10); ``ks``: ``specimen.compare(spec, psd, shape)``."""
    fig = figure((13, 3.2))
    axs = fig.subplots(1, 4)
    o = np.argsort(spec.d)
    axs[0].semilogx(spec.d[o], np.cumsum(spec.area[o]) / spec.area.sum(), label="specimen")
    dd = np.geomspace(spec.d.min(), spec.d.max(), 200)
    F = psd.cdf(dd)
    lo = float(psd.cdf(spec.d.min()))
    axs[0].semilogx(dd, (F - lo) / (1 - lo), "--", label="target")
    axs[0].set_xlabel("d (mm)"), axs[0].set_ylabel("passing by volume")
    _log_ticks(axs[0], spec.d.min(), spec.d.max())
    axs[0].set_title(f"KS = {ks['ks_size_by_volume']:.3f}", fontsize=8)
    axs[0].legend(fontsize=7)
    if shape is not None:
        w = shape.grid_weights()
        g = np.arange(101) / 100
        for ax, name, vals, marg in ((axs[1], "R", spec.R, w.sum(1)), (axs[2], "S", spec.S, w.sum(0))):
            x = np.sort(vals)
            ax.plot(x, np.arange(1, len(x) + 1) / len(x), label="specimen")
            ax.plot(g, np.cumsum(marg), "--", label="target")
            ax.set_xlabel(name), ax.set_ylabel("cumulative by number")
            ax.set_title(f"KS = {ks[f'ks_{name}_by_number']:.3f}", fontsize=8)
        axs[3].scatter(spec.R, spec.S, s=1, alpha=0.3)
        axs[3].set_xlim(0, 1), axs[3].set_ylim(0, 1)
        axs[3].set_xlabel("R"), axs[3].set_ylabel("S"), axs[3].set_title("locations drawn", fontsize=8)
    else:
        for ax in axs[1:]:
            ax.axis("off")
        axs[1].text(0, 0.5, "discs: R = S = 1", fontsize=9, transform=axs[1].transAxes)
    fig.suptitle(title or f"{spec.N} particles", fontsize=9)
    fig.tight_layout()
    save(fig, path, dpi=110)


def plot_world(world, path, title: str | None = None, color_by: str = "body") -> None:
    """A DEM world: every pebble (filled, coloured by body or by speed), the walls, and a line
    of state (bodies, contacts, coordination, time). ``color_by``: "body" or "speed"."""
    fig = figure((6, 6))
    ax = fig.add_subplot(111)
    pts, rad, owner = world.pebble_positions, world.pebble_radii, world.pebble_body
    patches = [mp.Circle((x, y), r) for (x, y), r in zip(pts, rad)]
    if color_by == "speed":
        v = world.velocities
        values = np.hypot(v[owner, 0], v[owner, 1])
        cmap = "viridis"
    elif color_by == "body":
        values = (owner * 0.618034) % 1.0
        cmap = "tab20"
    else:
        raise ValueError(f"color_by must be 'body' or 'speed', got {color_by!r}")
    pc = PatchCollection(patches, array=values, cmap=cmap, linewidths=0)
    ax.add_collection(pc)
    if color_by == "speed":
        fig.colorbar(pc, ax=ax, label="speed (m/s)", shrink=0.7)
    walls = world.wall_points()
    if len(walls):
        ax.add_collection(LineCollection(walls.reshape(-1, 2, 2), colors="k", linewidths=1.5))
    xy = np.vstack([pts - rad[:, None], pts + rad[:, None], walls.reshape(-1, 2)]) if len(walls) \
        else np.vstack([pts - rad[:, None], pts + rad[:, None]])
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    pad = 0.02 * (hi - lo).max()
    ax.set_xlim(lo[0] - pad, hi[0] + pad), ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_title(title or f"{world.n_bodies} bodies, {world.n_pebbles} pebbles, "
                 f"{world.contacts()} contacts, Z = {world.coordination():.2f}, "
                 f"t = {world.time * 1e3:.3g} ms", fontsize=8)
    ax.set_xlabel("x (m)"), ax.set_ylabel("y (m)")
    fig.tight_layout()
    save(fig, path, dpi=120)


def _pebbles(ax, world, lw=0.0):
    pts, rad, owner = world.pebble_positions * 1e3, world.pebble_radii * 1e3, world.pebble_body
    pc = PatchCollection([mp.Circle((x, y), r) for (x, y), r in zip(pts, rad)],
                         array=(owner * 0.618034) % 1.0, cmap="tab20", linewidths=lw,
                         edgecolors="0.2" if lw > 0 else "face")
    ax.add_collection(pc)
    walls = world.wall_points() * 1e3
    if len(walls):
        ax.add_collection(LineCollection(walls.reshape(-1, 2, 2), colors="k", linewidths=1.2))
    ax.set_aspect("equal")


def plot_shear_box(world, box, path, title: str | None = None) -> None:
    """A specimen in the shear box (mm), in the manner of the paper's Fig. 12: the whole box
    and two magnified insets (one at the split plane, one at the bottom corner)."""
    fig = figure((10, 6.2))
    gs = fig.add_gridspec(2, 2, height_ratios=[1.6, 1])
    ax = fig.add_subplot(gs[0, :])
    _pebbles(ax, world)
    L, H = box.length * 1e3, box.height * 1e3
    y_cap = float(world.wall_points()[box.cap, 1]) * 1e3 if box.cap >= 0 else H
    pad = 0.03 * L
    ax.set_xlim(-pad - box.plate * 1e3 * 0.3, L + pad + box.plate * 1e3 * 0.3)
    ax.set_ylim(-pad, max(y_cap, H / 2) + pad)
    ax.set_xlabel("x (mm)"), ax.set_ylabel("y (mm)")
    ax.set_title(title or f"{world.n_bodies} clumps, {world.n_pebbles} pebbles", fontsize=9)
    d = 0.12 * L
    for k, (x0, y0, name) in enumerate(((0.5 * L - d / 2, H / 2 - d / 2, "at the split plane"),
                                        (0.0, 0.0, "bottom left corner"))):
        a = fig.add_subplot(gs[1, k])
        _pebbles(a, world, lw=0.2)
        a.set_xlim(x0 - 0.05 * d, x0 + d), a.set_ylim(y0 - 0.05 * d, y0 + d)
        a.set_title(f"magnified: {name}", fontsize=8)
        a.tick_params(labelsize=7)
        ax.add_patch(Rectangle((x0 - 0.05 * d, y0 - 0.05 * d), 1.05 * d, 1.05 * d, fill=False, ec="r", lw=1))
    fig.tight_layout()
    save(fig, path, dpi=130)


def plot_shear_curves(test, path, label: str | None = None, ux_max_mm: float | None = None) -> None:
    """τ/σn and uy against ux with the peak marked (the paper's Fig. 13), for a finished
    ``DirectShear`` (or anything with ``curves``, ``result`` and ``cfg``); ``ux_max_mm``: the
    axis to this displacement (an unfinished test against its target)."""
    fig = figure((6.5, 6))
    c, r = test.curves, test.result
    a1 = fig.add_subplot(211)
    ratio = c["T_N"] / c["P_N"]
    k = max(1, int(round(r.smoothing_window_mm / max(np.median(np.diff(c["ux_mm"])), 1e-12))))
    a1.plot(c["ux_mm"], ratio, color="0.7", lw=0.6, label="T/P (recorded)")
    a1.plot(c["ux_mm"], moving_average(ratio, k | 1), color="C0", lw=1.4,
            label=f"smoothed over {r.smoothing_window_mm:.2f} mm")
    tp = np.tan(np.radians(r.phi_p))
    a1.plot([r.ux_peak_mm], [tp], "o", color="C3", label=f"peak: φp = {r.phi_p:.1f}°")
    if "T_split_N" in c and getattr(r, "phi_mob", None) is not None:
        split = moving_average(c["T_split_N"] / c["N_split_N"], k | 1)
        a1.plot(c["ux_mm"], split, color="C1", lw=1.4, label="split plane, smoothed")
        lo, hi = (v * test.cfg.box[0] * 1e3 for v in test.cfg.mob_window)
        a1.plot([lo, hi], [np.tan(np.radians(r.phi_mob))] * 2, color="C1", lw=3, alpha=0.6,
                label=f"mobilised: φmob = {r.phi_mob:.1f}°")
    if "T_band_N" in c and getattr(r, "phi_band_mob", None) is not None:
        band = moving_average(c["T_band_N"] / np.maximum(c["N_band_N"], 1e-30), k | 1)
        a1.plot(c["ux_mm"], band, color="C4", lw=1.4, label="measurement band, smoothed (the soil's strength)")
        lo, hi = (v * test.cfg.box[0] * 1e3 for v in test.cfg.mob_window)
        a1.plot([lo, hi], [np.tan(np.radians(r.phi_band_mob))] * 2, color="C4", lw=3, alpha=0.6,
                label=f"mobilised in the band: {r.phi_band_mob:.1f}°")
    a1.set_ylabel("τ / σn")
    a1.legend(fontsize=7, loc="lower right")
    a1.grid(alpha=0.3)
    a2 = fig.add_subplot(212, sharex=a1)
    a2.plot(c["ux_mm"], c["uy_mm"], color="C2", lw=1.4)
    i = int(np.argmin(np.abs(c["ux_mm"] - r.ux_peak_mm)))
    s = np.tan(np.radians(r.psi_p))
    xs = np.array([-1, 1]) * r.smoothing_window_mm * 2 + r.ux_peak_mm
    a2.plot(xs, c["uy_mm"][i] + s * (xs - r.ux_peak_mm), "--", color="C3", label=f"ψp = {r.psi_p:.1f}°")
    a2.plot([r.ux_peak_mm], [c["uy_mm"][i]], "o", color="C3")
    a2.set_xlabel("ux, lower half displacement (mm)")
    a2.set_ylabel("uy, cap displacement (mm; + dilation)")
    a2.legend(fontsize=7, loc="upper left")
    a2.grid(alpha=0.3)
    if ux_max_mm is not None:
        a2.set_xlim(0, ux_max_mm)
    cfg = test.cfg
    a1.set_title(label or f"{cfg.preset} {cfg.state}, scale {cfg.scale:g}, σn = {cfg.sigma_kpa:g} kPa, "
                          f"I = {cfg.inertial:g}, n = {r.n_consolidated:.3f}, N = {r.N}", fontsize=9)
    fig.tight_layout()
    save(fig, path, dpi=130)
