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


def peak(ux: np.ndarray, uy: np.ndarray, T: np.ndarray, P: np.ndarray, window: float,
         start: float = 0.0) -> Peak:
    """φp and ψp. The ratio T/P is smoothed with a centred moving average ``window`` wide (in
    ux); its maximum after ``start`` is the peak; ψp is the least-squares slope of uy against ux
    over the same window centred there. ux and uy are displacements (uy > 0: dilation)."""
    ux, uy, T, P = (np.asarray(a, float) for a in (ux, uy, T, P))
    if len(ux) < 3:
        raise ValueError(f"peak: need at least 3 samples, got {len(ux)}")
    if not np.all(P > 0):
        raise ValueError("peak: the normal force must be > 0 at every sample (the cap lost contact)")
    step = float(np.median(np.diff(ux)))
    if not step > 0:
        raise ValueError("peak: ux must increase")
    k = max(1, int(round(window / step)))
    k += 1 - k % 2
    ratio = moving_average(T / P, k)
    ok = np.flatnonzero(ux >= start)
    if len(ok) == 0:
        raise ValueError(f"peak: no sample past ux = {start}")
    i = int(ok[np.argmax(ratio[ok])])
    h = max(1, k // 2)
    lo, hi = max(0, i - h), min(len(ux), i + h + 1)
    if hi - lo < 2:
        lo, hi = max(0, i - 1), min(len(ux), i + 2)
    slope = float(np.polyfit(ux[lo:hi], uy[lo:hi], 1)[0])
    return Peak(float(np.degrees(np.arctan(ratio[i]))), float(np.degrees(np.arctan(slope))), i,
                float(ux[i]), float(ratio[i]), float(k * step), k)
