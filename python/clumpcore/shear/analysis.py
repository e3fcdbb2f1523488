"""Peak friction and dilation angles from recorded direct shear curves."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..curves import moving_average


@dataclass
class Peak:
    phi_p: float        # degrees: atan(T/P) at the peak of the smoothed stress ratio
    psi_p: float        # degrees: atan(duy/dux), slope of uy(ux) fitted over the window at the peak
    index: int          # sample of the peak
    ux: float           # lower-half displacement at the peak (same unit as the input)
    ratio: float        # T/P at the peak (smoothed)
    window: float       # smoothing window (same unit as ux)
    samples: int        # samples in the window


def _samples(who: str, ux: np.ndarray, normal: np.ndarray, window: float, why: str) -> tuple:
    """(median ux step, odd smoothing width in samples) of checked curves."""
    if len(ux) < 3:
        raise ValueError(f"{who}: need at least 3 samples, got {len(ux)}")
    if not np.all(normal > 0):
        raise ValueError(f"{who}: {why}")
    step = float(np.median(np.diff(ux)))
    if not step > 0:
        raise ValueError(f"{who}: ux must increase")
    k = max(1, int(round(window / step)))
    return step, k + 1 - k % 2


def peak(ux: np.ndarray, uy: np.ndarray, T: np.ndarray, P: np.ndarray, window: float,
         start: float = 0.0, end: float = np.inf) -> Peak:
    """φp and ψp. The ratio T/P is smoothed with a centred moving average ``window`` wide (in
    ux); its maximum for ux in [start, end] is the peak (``end``: a late jam cannot be it); ψp
    is the least-squares slope of uy against ux over the same window centred there. ux and uy
    are displacements (uy > 0: dilation)."""
    ux, uy, T, P = (np.asarray(a, float) for a in (ux, uy, T, P))
    step, k = _samples("peak", ux, P, window, "the normal force must be > 0 at every sample (the cap lost contact)")
    ratio = moving_average(T / P, k)
    ok = np.flatnonzero((ux >= start) & (ux <= end))
    if len(ok) == 0:
        raise ValueError(f"peak: no sample with ux in [{start}, {end}]")
    i = int(ok[np.argmax(ratio[ok])])
    h = max(1, k // 2)
    lo, hi = max(0, i - h), min(len(ux), i + h + 1)
    if hi - lo < 2:
        lo, hi = max(0, i - 1), min(len(ux), i + 2)
    slope = float(np.polyfit(ux[lo:hi], uy[lo:hi], 1)[0])
    return Peak(float(np.degrees(np.arctan(ratio[i]))), float(np.degrees(np.arctan(slope))), i,
                float(ux[i]), float(ratio[i]), float(k * step), k)


@dataclass
class Strength:
    """What a test's curves say of the soil's strength, all from one set of curves (degrees,
    displacements in the unit of ``ux``). ``phi_split_peak`` and ``phi_mob`` are read on the
    split plane: the force the lower half's bodies exert on the upper half's across it (every
    wall contact attributed to the half its body is in, the upper half's weight taken off), so
    the side walls' share is not in them."""

    phi_split_peak: float   # atan(peak of smoothed T_split / N_split) within the peak range
    ux_split_peak: float
    phi_mob: float          # atan(mean of T_split / N_split over the mobilised window)
    mob_window: tuple       # (ux0, ux1) of that window
    psi_max: float          # atan(max of the smoothed dilation rate duy/dux) within the peak range
    phi_cs: float           # atan(mean T_split / N_split over the last cs_fraction of the shear)
    n_cs: float             # mean porosity there
    dilation_cs: float      # mean duy/dux there (about 0 at the critical state)
    cs_window: tuple


def smoothed_rate(ux: np.ndarray, uy: np.ndarray, k: int) -> np.ndarray:
    """duy/dux, a centred least-squares slope over k samples (k odd)."""
    ux, uy = np.asarray(ux, float), np.asarray(uy, float)
    h = max(1, k // 2)
    out = np.empty(len(ux))
    for i in range(len(ux)):
        lo, hi = max(0, i - h), min(len(ux), i + h + 1)
        x, y = ux[lo:hi] - ux[lo:hi].mean(), uy[lo:hi] - uy[lo:hi].mean()
        d = float(np.dot(x, x))
        out[i] = float(np.dot(x, y)) / d if d > 0 else 0.0
    return out


def strength(ux: np.ndarray, uy: np.ndarray, T_split: np.ndarray, N_split: np.ndarray, porosity: np.ndarray,
             window: float, peak_range: float, mob_window: tuple, cs_fraction: float) -> Strength:
    """The measures of :class:`Strength`. ``window``: the smoothing window (in ux);
    ``peak_range``: peaks are looked for at ux <= this (a late jam cannot be the peak);
    ``mob_window``: (ux0, ux1) of the mobilised mean; ``cs_fraction``: the last fraction of the
    shear displacement whose means are the critical-state values."""
    ux, uy, T, N, n = (np.asarray(a, float) for a in (ux, uy, T_split, N_split, porosity))
    step, k = _samples("strength", ux, N, window, "the normal force across the split must be > 0 at every sample")
    mu = T / N
    smooth = moving_average(mu, k)
    rng = np.flatnonzero(ux <= peak_range)
    if len(rng) == 0:
        raise ValueError(f"strength: no sample within the peak range ux <= {peak_range}")
    i = int(rng[np.argmax(smooth[rng])])
    rate = smoothed_rate(ux, uy, k)
    j = int(rng[np.argmax(rate[rng])])
    a, b = mob_window
    inside = (ux >= a) & (ux <= b)
    if not inside.any():
        raise ValueError(f"strength: no sample in the mobilised window [{a}, {b}]")
    tail = ux >= ux[-1] - cs_fraction * (ux[-1] - ux[0])
    deg = lambda x: float(np.degrees(np.arctan(x)))  # noqa: E731
    return Strength(phi_split_peak=deg(smooth[i]), ux_split_peak=float(ux[i]), phi_mob=deg(np.mean(mu[inside])),
                    mob_window=(float(a), float(b)), psi_max=deg(rate[j]), phi_cs=deg(np.mean(mu[tail])),
                    n_cs=float(np.mean(n[tail])), dilation_cs=float(np.mean(rate[tail])),
                    cs_window=(float(ux[tail][0]), float(ux[-1])))
