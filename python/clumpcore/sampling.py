"""Shape distributions of R and S and drawing library locations from them."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ShapeDistribution", "Draw", "draw_locations", "supply"]

_GRID = np.arange(101) / 100.0


@dataclass(frozen=True)
class ShapeDistribution:
    """2-D Gaussian of (R, S) with mean ``eta`` and covariance ``cov``; or, with ``samples``,
    the measured pairs themselves (keeps skewed distributions skewed)."""

    mean: tuple = (0.5, 0.7)
    cov: tuple = ((0.02, 0.0), (0.0, 0.02))
    samples: tuple | None = None

    def __post_init__(self):
        if self.samples is None:
            m = np.asarray(self.mean, float)
            c = np.asarray(self.cov, float)
            if m.shape != (2,) or c.shape != (2, 2) or not (np.isfinite(m).all() and np.isfinite(c).all()):
                raise ValueError("shape distribution needs a mean of 2 values and a 2 x 2 covariance")
            if not np.allclose(c, c.T) or np.linalg.eigvalsh(c).min() <= 0:
                raise ValueError(f"covariance must be symmetric positive definite, got {c.tolist()}")
            if not ((0 <= m) & (m <= 1)).all():
                raise ValueError(f"mean (R, S) must lie in [0, 1] (the library's map), got {m.tolist()}")

    @classmethod
    def fit(cls, R, S) -> "ShapeDistribution":
        x = _finite_pairs(R, S, 3, "to fit a shape distribution")
        return cls(tuple(x.mean(1)), tuple(map(tuple, np.cov(x))))

    @classmethod
    def empirical(cls, R, S) -> "ShapeDistribution":
        x = _finite_pairs(R, S, 1, "to sample from")
        return cls(samples=tuple(zip(x[0].tolist(), x[1].tolist())))

    def grid_weights(self) -> np.ndarray:
        """Probability of each (RL, SL) location, 101 x 101, summing to 1 over [0, 1]^2."""
        if self.samples is not None:
            w = np.zeros((101, 101))
            s = np.asarray(self.samples)
            np.add.at(w, (np.clip(np.rint(100 * s[:, 0]), 0, 100).astype(int),
                          np.clip(np.rint(100 * s[:, 1]), 0, 100).astype(int)), 1.0)
            return w / w.sum()
        m = np.asarray(self.mean)
        ci = np.linalg.inv(np.asarray(self.cov))
        r, s = np.meshgrid(_GRID - m[0], _GRID - m[1], indexing="ij")
        q = ci[0, 0] * r * r + 2 * ci[0, 1] * r * s + ci[1, 1] * s * s
        w = np.exp(-0.5 * (q - q.min()))          # no underflow to all zeros for narrow spreads
        return w / w.sum()


def _finite_pairs(R, S, need: int, what: str) -> np.ndarray:
    """(2, n) array of the finite (R, S) pairs; at least ``need`` of them."""
    R, S = np.asarray(R, float).ravel(), np.asarray(S, float).ravel()
    if R.shape != S.shape:
        raise ValueError(f"{R.size} roundness values but {S.size} sphericity values")
    ok = np.isfinite(R) & np.isfinite(S)
    if ok.sum() < need:
        raise ValueError(f"need at least {need} finite (R, S) pairs {what}, got {int(ok.sum())}")
    return np.stack([R[ok], S[ok]])


@dataclass
class Draw:
    rl: np.ndarray               # drawn locations, one per particle
    sl: np.ndarray
    empty_mass: float            # probability the distribution puts on empty library locations
    policy: str                  # what was done with it
    mean_shift: float = 0.0      # probability-weighted move to the nearest clump (R, S units)


def draw_locations(counts: np.ndarray, dist: ShapeDistribution, n: int, rng,
                   empty: str = "nearest", max_shift: float = 0.08) -> Draw:
    """Draw ``n`` occupied library locations with probability proportional to the distribution.

    Mass on empty locations: ``"nearest"`` moves each empty cell's mass to the nearest occupied
    location (keeps the shape of the distribution where the library is sparse);
    ``"renormalize"`` drops it and rescales the rest. The library does not cover the target, and
    this raises, when the probability-weighted distance from the target's cells to the nearest
    occupied location exceeds ``max_shift`` (in R and S units; "nearest"), or when (almost) no
    probability falls on occupied locations ("renormalize")."""
    counts = np.asarray(counts)
    occ = counts > 0
    if not occ.any():
        raise ValueError("the library is empty")
    w = dist.grid_weights()
    empty_mass = float(w[~occ].sum())
    if 1 - empty_mass < 1e-6 and empty == "renormalize":
        raise ValueError(f"the library does not cover the target shape distribution: "
                         f"{100 * empty_mass:.4f} % of its probability falls on empty locations")
    if empty == "nearest":
        p, shift = _nearest_moved(occ, w)
        if shift > max_shift:
            raise ValueError(f"the library does not cover the target shape distribution: its "
                             f"probability lies on average {shift:.3f} (in R, S) from the nearest "
                             f"stored clump (limit max_shift = {max_shift}); "
                             f"{100 * empty_mass:.1f} % of it falls on empty locations")
        policy = "mass on empty locations moved to the nearest occupied location"
    elif empty == "renormalize":
        p = np.where(occ, w, 0.0)
        policy = "mass on empty locations dropped; the rest rescaled"
    else:
        raise ValueError(f"unknown empty-location policy {empty!r}: use 'nearest' or 'renormalize'")
    p = p.ravel() / p.sum()
    k = rng.choice(p.size, size=int(n), p=p)
    return Draw(k // 101, k % 101, empty_mass, policy, shift if empty == "nearest" else 0.0)


def supply(counts: np.ndarray, dist: ShapeDistribution) -> dict:
    """How well a library (its ``counts`` map) supplies ``dist``: the probability mass on empty
    locations, the mean distance it moves to the nearest occupied one (R, S units), and the
    mean R and S a draw then has against the distribution's own (truncated to [0, 1]) means."""
    occ = np.asarray(counts) > 0
    if not occ.any():
        raise ValueError("the library is empty")
    w = dist.grid_weights()
    p, shift = _nearest_moved(occ, w)
    g = np.arange(101) / 100.0
    return {"empty_mass": float(w[~occ].sum()), "mean_shift": shift,
            "target_mean": [float((w.sum(1) * g).sum()), float((w.sum(0) * g).sum())],
            "drawn_mean": [float((p.sum(1) * g).sum()), float((p.sum(0) * g).sum())],
            "occupied_cells": int(occ.sum())}


def _nearest_moved(occ: np.ndarray, w: np.ndarray):
    """(weights with every empty cell's mass moved to its nearest occupied cell, mean move in R,
    S units). Exact Euclidean nearest (ties: the first occupied cell in row-major order)."""
    occ_idx = np.argwhere(occ)
    emp_idx = np.argwhere(~occ)
    p = np.where(occ, w, 0.0)
    moved = 0.0
    for a in range(0, len(emp_idx), 512):
        e = emp_idx[a:a + 512]
        d2 = ((e[:, None, :] - occ_idx[None, :, :]) ** 2).sum(-1)
        k = np.argmin(d2, axis=1)
        we = w[e[:, 0], e[:, 1]]
        np.add.at(p, (occ_idx[k, 0], occ_idx[k, 1]), we)
        moved += float((we * np.sqrt(d2[np.arange(len(e)), k])).sum())
    return p, moved / 100.0
