"""Helpers over sampled curves (the shear test's records): a centred moving average."""
from __future__ import annotations

import numpy as np

__all__ = ["moving_average"]


def moving_average(y: np.ndarray, k: int) -> np.ndarray:
    """Centred moving average over k samples (k odd; shrinks at the ends)."""
    y = np.asarray(y, float)
    if k <= 1 or len(y) < 2:
        return y.copy()
    h = k // 2
    c = np.concatenate([[0.0], np.cumsum(y)])
    i = np.arange(len(y))
    lo, hi = np.maximum(0, i - h), np.minimum(len(y), i + h + 1)
    return (c[hi] - c[lo]) / (hi - lo)
