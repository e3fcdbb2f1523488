"""Grain measurement: size, sphericity and Wadell roundness (Zheng & Hryciw's method).

The work is done in C++ (``clumpcore._core``); this module checks arguments, wraps results in
a :class:`Measurement` and runs batches on all cores with a progress bar.

Resolution independence: the outline is scaled to a standard equal-area diameter
(``std_diameter`` = 256 units) and resampled at unit spacing before smoothing, so smoothing
spans and tolerances mean the same fraction of the grain at any image resolution. Some bounds
are kept in input pixels, because pixel noise does not scale with the grain: the LOESS window is
at least ``min_window_px`` pixels, the curvature window at least ``curvature_window_px``, the
discretisation tolerance at least ``max_dev_px``, the fit tolerance has ``pixel_tolerance`` added,
and corner circles smaller than ``resolved_radius_px`` count with a fading weight.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, fields

import numpy as np
from tqdm.auto import tqdm

from . import _core
from ._io import isatty
from .image import Grain, grain_of_image

__all__ = ["Measurement", "RoundnessParams", "R_MIN_D_PX", "measure", "measure_many", "params"]

RoundnessParams = _core.RoundnessParams

# Roundness is taken as reliable from this equal-area diameter (input pixels) up. On real grains
# R rises as the resolution falls, because small corners stop being resolved: downsampled from
# >= 170 px, 25 real grains of the shared masks (0.12.0 outlines) read mean R -0.011 at 150 px
# (90th percentile of |change| 0.059), +0.030 at 120 (0.081), +0.034 at 100 (0.122), +0.061 at 86,
# +0.145 at 43 and +0.269 at 22 px (bench/bench_resolution.py; S moves by <= 0.016). 150 px is the
# smallest size tested where the mean change is within 0.03 and its 90th percentile within 0.06
# (0.7.0-0.11.0: 120 px, on the mean alone). Clean synthetic shapes are accurate at smaller sizes
# (bench_measure.py), so the flag speaks of real images.
R_MIN_D_PX = 150.0

_PARAM_NAMES = ("std_diameter", "spacing", "loess_span", "min_window_px", "max_dev", "max_dev_px",
                "inside_factor", "fit_tolerance", "pixel_tolerance", "flat_factor",
                "min_corner_points", "phases", "corner_method", "curvature_window",
                "curvature_window_px", "corner_split", "corner_level", "corner_softness",
                "resolved_radius_px", "run_hysteresis", "sphericity_tie_px", "window_phases", "window_spread",
                "smoothing_phases", "smoothing_spread", "noise_px", "noise_est_window_px", "noise_floor_px",
                "noise_tolerance", "noise_fit_tolerance", "noise_window", "noise_window_floor_px", "corner_merge_gap", "corner_wedge_flank", "corner_wedge_straight", "noise_arc_merge", "noise_merge_floor_px", "sphericity_ties")


def params(**kw) -> RoundnessParams:
    """RoundnessParams with the defaults, overridden by keyword; unknown names are an error."""
    p = RoundnessParams()
    for k, v in kw.items():
        if k not in _PARAM_NAMES:
            raise ValueError(f"unknown roundness parameter {k!r}; known: {', '.join(_PARAM_NAMES)}")
        if k in ("min_corner_points", "phases", "window_phases", "smoothing_phases"):
            if float(v) != int(v):
                raise ValueError(f"roundness parameter {k} must be an integer, got {v!r}")
            v = int(v)
        if k == "sphericity_ties" and not isinstance(v, str):
            raise ValueError(f"roundness parameter sphericity_ties must be 'candidates' or 'angle', got {v!r}")
        if k == "corner_method" and not isinstance(v, str):
            raise ValueError(f"roundness parameter corner_method must be 'curvature' or 'chords', got {v!r}")
        try:
            setattr(p, k, v)
        except TypeError:
            raise ValueError(f"roundness parameter {k} must be a number, got {v!r}") from None
    p.check()
    return p


def params_dict(p: RoundnessParams) -> dict:
    return {k: getattr(p, k) for k in _PARAM_NAMES}


@dataclass(frozen=True)
class Measurement:
    """Shape of one grain. Lengths in the outline's units (pixels for images)."""

    d: float                     # equal-area diameter 2*sqrt(A/pi)
    area: float
    perimeter: float             # of the outline as given
    centroid: tuple
    length: float                # d1: long side of the minimum-area bounding rectangle
    width: float                 # d2: short side
    box_angle: float             # direction of the long side (rad)
    box_center: tuple            # centre of the minimum-area rectangle
    S: float                     # Krumbein-Sloss sphericity: d2/d1, near-tied rectangles averaged (default)
    S_box: float                 # width / length of the minimum-area rectangle alone
    S_area: float                # A / area of the minimum enclosing circle
    S_diameter: float            # d / diameter of the minimum enclosing circle
    S_circle_ratio: float        # inscribed / circumscribed diameter
    S_perimeter: float           # perimeter of the equal-area circle / smoothed perimeter
    S_ellipse: float             # minor / major axis of the moment-equivalent ellipse
    R: float                     # Wadell roundness; NaN when no corner could be fitted
    r_ins: float                 # maximum inscribed circle radius
    mic: tuple                   # (x, y, r) maximum inscribed circle
    mec: tuple                   # (x, y, r) minimum enclosing circle
    corners: np.ndarray = field(repr=False)      # (k, 3) corner circles x, y, r
    corner_weights: np.ndarray = field(repr=False)  # (k,) weight of each in the mean radius
    smoothed: np.ndarray = field(repr=False)     # smoothed outline
    key_points: np.ndarray = field(repr=False)   # discretisation vertices (indices)
    noise_px: float = 0.0        # segmentation noise level of the outline (estimated or given), px
    source: str = ""
    label: int = 0

    @property
    def n_corners(self) -> int:
        return int(len(self.corners))

    @property
    def R_reliable(self) -> bool:
        """R is trusted: the grain is at least R_MIN_D_PX pixels across (equal-area diameter)
        and R is defined. Below that, R reads high on real grains (see R_MIN_D_PX)."""
        return bool(self.d >= R_MIN_D_PX and math.isfinite(self.R))

    @property
    def RL(self):
        """Library roundness index round(100 R); None when R is undefined."""
        return None if math.isnan(self.R) else int(round(100 * self.R))

    @property
    def SL(self) -> int:
        return int(round(100 * self.S))

    def row(self, pixel_size_mm: float | None = None) -> dict:
        """Flat dict for tables (CSV). With ``pixel_size_mm`` (mm per pixel) the lengths also in
        mm: d_mm, r_ins_mm, length_mm, width_mm, perimeter_mm, area_mm2 and the corner radii's
        weighted mean corner_r_mm (the numerator of R)."""
        out = {"source": self.source, "label": self.label}
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, (float, int)) and f.name not in ("label",):
                out[f.name] = v
        out.update(RL=self.RL, SL=self.SL, n_corners=self.n_corners, R_reliable=self.R_reliable,
                   cx=self.centroid[0], cy=self.centroid[1])
        if pixel_size_mm is not None:
            if not (isinstance(pixel_size_mm, (int, float)) and math.isfinite(pixel_size_mm) and pixel_size_mm > 0):
                raise ValueError(f"pixel size must be > 0 mm, got {pixel_size_mm}")
            k = float(pixel_size_mm)
            w = np.asarray(self.corner_weights, float)
            r = np.asarray(self.corners, float).reshape(-1, 3)[:, 2]
            out.update(d_mm=self.d * k, r_ins_mm=self.r_ins * k, length_mm=self.length * k,
                       width_mm=self.width * k, perimeter_mm=self.perimeter * k, area_mm2=self.area * k * k,
                       corner_r_mm=float((w * r).sum() / w.sum()) * k if w.sum() > 0 else float("nan"))
        return out


def _from_dict(d: dict, source: str = "", label: int = 0) -> Measurement:
    cx, cy, length, width, ang = d["box"]
    return Measurement(
        d=d["d"], area=d["area"], perimeter=d["perimeter"], centroid=tuple(d["centroid"]),
        length=length, width=width, box_angle=ang, box_center=(cx, cy), S=d["S"], S_box=d["S_box"], S_area=d["S_area"],
        S_diameter=d["S_diameter"], S_circle_ratio=d["S_circle_ratio"],
        S_perimeter=d["S_perimeter"], S_ellipse=d["S_ellipse"], R=d["R"], r_ins=d["mic"][2],
        mic=tuple(d["mic"]), mec=tuple(d["mec"]), corners=d["corners"], corner_weights=d["corner_weights"], smoothed=d["smoothed"],
        key_points=d["key_points"], noise_px=d.get("noise_px", 0.0), source=source, label=label)


def outline_of(g) -> tuple:
    """(outline, source, label) of a Grain, an (n, 2) outline, or a single-grain image array."""
    if isinstance(g, Grain):
        return g.outline, g.source, g.label
    a = np.asarray(g)
    if a.ndim == 2 and min(a.shape) >= 8 and a.dtype.kind in "biuf":   # an image (an outline is (n, 2))
        return grain_of_image(a).outline, "", 0
    a = np.asarray(g, dtype=float)
    if a.ndim != 2 or a.shape[1] != 2:
        raise ValueError(f"outline must be an (n, 2) array of x, y or a 2-D single-grain image "
                         f"(at least 8 x 8 px); got shape {a.shape}")
    return a, "", 0


def measure(grain, p: RoundnessParams | None = None, **kw) -> Measurement:
    """Measure one grain (a :class:`Grain` or an (n, 2) outline). Keyword arguments override
    roundness parameters (see :func:`params`)."""
    if p is None:
        p = params(**kw)
    elif kw:
        raise ValueError("give either a RoundnessParams or keyword parameters, not both")
    outline, src, lab = outline_of(grain)
    return _from_dict(_core.measure(outline, p), src, lab)


def resolution_warning(ms) -> str | None:
    """A one-line warning when most of the measured grains are below R_MIN_D_PX, else None."""
    ms = [m for m in ms if m is not None]
    low = sum(1 for m in ms if m.d < R_MIN_D_PX)
    if len(ms) >= 5 and low > len(ms) / 2:
        return (f"{low} of {len(ms)} grains are smaller than {R_MIN_D_PX:g} px across: their roundness reads "
                f"high (+0.03 at 120 px to +0.27 at 22 px on real grains; R_reliable is False for them)")
    return None


def measure_many(grains, p: RoundnessParams | None = None, threads: int = 0,
                 progress: bool | None = None, chunk: int = 256, warn_resolution: bool = True, **kw):
    """Measure many grains in C++ on ``threads`` threads (0: all cores).

    Returns ``(measurements, errors)``: ``measurements[i]`` is a Measurement or None, and
    ``errors`` lists ``(index, source, label, message)`` for the grains that failed. Results do
    not depend on the thread count or chunk size. When most grains are below R_MIN_D_PX a
    ``UserWarning`` says so (``warn_resolution=False``: silent).
    """
    if p is None:
        p = params(**kw)
    items = [outline_of(g) for g in grains]
    out, errors = [None] * len(items), []
    bar = tqdm(total=len(items), desc="measure", unit="grain",
               disable=(progress is False) or (progress is None and not isatty()))
    for c0 in range(0, len(items), chunk):
        part = items[c0:c0 + chunk]
        res = _core.measure_batch([o for o, _, _ in part], p, threads)
        for k, r in enumerate(res):
            i = c0 + k
            _, src, lab = items[i]
            if isinstance(r, str):
                errors.append((i, src, lab, r))
            else:
                out[i] = _from_dict(r, src, lab)
        bar.update(len(part))
    bar.close()
    if warn_resolution:
        w = resolution_warning(out)
        if w:
            warnings.warn(w, stacklevel=2)
    return out, errors
