"""Particle size distributions by volume (weight): Rosin-Rammler fits and tabulated curves, and
their discretisation into equal volume fractions with particle counts for a test vessel."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["RosinRammler", "TabulatedPSD", "Fractions", "fractions"]


def _check_sizes(sizes, passing):
    d = np.asarray(sizes, float).ravel()
    p = np.asarray(passing, float).ravel()
    if d.size == 0 or p.size == 0:
        raise ValueError("sieve data is empty: give sieve sizes and percent passing")
    if d.size != p.size:
        raise ValueError(f"{d.size} sieve sizes but {p.size} passing values")
    if not (np.isfinite(d).all() and np.isfinite(p).all()):
        raise ValueError("sieve data contains NaN or infinite values")
    if (d <= 0).any():
        raise ValueError(f"sieve sizes must be > 0 mm, got {d[d <= 0][:3].tolist()}")
    if (p < 0).any() or (p > 100).any():
        raise ValueError("percent passing must lie in [0, 100]")
    o = np.argsort(d)
    d, p = d[o], p[o]
    if (np.diff(p) < -1e-9).any():
        raise ValueError("percent passing must not decrease with sieve size")
    return d, p / 100.0


@dataclass(frozen=True)
class RosinRammler:
    """V(d) = 1 - exp(-(d / D)^lam), d in mm, V the volume (weight) fraction finer than d."""

    D: float
    lam: float
    r2: float = float("nan")        # coefficient of determination of a fit (NaN when given)
    rmse: float = float("nan")      # of passing fraction

    def __post_init__(self):
        if not (self.D > 0 and math.isfinite(self.D)):
            raise ValueError(f"Rosin-Rammler D must be > 0 mm, got {self.D}")
        if not (self.lam > 0 and math.isfinite(self.lam)):
            raise ValueError(f"Rosin-Rammler lambda must be > 0, got {self.lam}")

    def cdf(self, d):
        d = np.asarray(d, float)
        return 1.0 - np.exp(-np.power(np.maximum(d, 0) / self.D, self.lam))

    def size_at(self, V):
        """Size (mm) at volume fraction finer V (0 <= V < 1)."""
        V = np.asarray(V, float)
        if ((V < 0) | (V >= 1)).any():
            raise ValueError("volume fraction must lie in [0, 1)")
        return self.D * np.power(-np.log1p(-V), 1.0 / self.lam)

    @property
    def D50(self) -> float:
        return float(self.size_at(0.5))

    @property
    def Cu(self) -> float:
        """Coefficient of uniformity D60 / D10."""
        return float(self.size_at(0.6) / self.size_at(0.1))

    @classmethod
    def fit(cls, sizes_mm, percent_passing) -> "RosinRammler":
        """Least squares on the passing fraction (Gauss-Newton), started from the linearised
        fit ln(-ln(1 - V)) = lam ln d - lam ln D on the points with 0 < V < 1."""
        d, V = _check_sizes(sizes_mm, percent_passing)
        ok = (V > 1e-6) & (V < 1 - 1e-6)
        if ok.sum() < 2:
            raise ValueError("need at least two sieves with 0 < passing < 100 % to fit Rosin-Rammler")
        x, y = np.log(d[ok]), np.log(-np.log1p(-V[ok]))
        lam, c = np.polyfit(x, y, 1)
        if not lam > 0:
            raise ValueError("sieve data do not increase with size; cannot fit Rosin-Rammler")
        p = np.array([math.log(math.exp(-c / lam)), math.log(lam)])  # log D, log lam
        for _ in range(100):
            D, lm = math.exp(p[0]), math.exp(p[1])
            z = np.power(d / D, lm)
            model = 1 - np.exp(-z)
            r = model - V
            # derivatives with respect to log D and log lam
            g = np.exp(-z) * z
            J = np.stack([-lm * g, lm * g * np.log(d / D)], 1)
            step, *_ = np.linalg.lstsq(J, -r, rcond=None)
            p = p + step
            if np.abs(step).max() < 1e-12:
                break
        D, lm = math.exp(p[0]), math.exp(p[1])
        res = (1 - np.exp(-np.power(d / D, lm))) - V
        ss = ((V - V.mean()) ** 2).sum()
        return cls(D, lm, float(1 - (res ** 2).sum() / ss) if ss > 0 else float("nan"),
                   float(np.sqrt((res ** 2).mean())))


@dataclass(frozen=True)
class TabulatedPSD:
    """Any measured curve (gap-graded soils do not follow Rosin-Rammler): V(d) interpolated
    linearly in log d between sieves; below the finest sieve V falls to 0 at ``d_min``."""

    sizes: tuple
    passing: tuple              # fraction in [0, 1]
    d_min: float = 0.0

    @classmethod
    def from_sieves(cls, sizes_mm, percent_passing, d_min=None):
        d, V = _check_sizes(sizes_mm, percent_passing)
        if V[-1] < 1:
            raise ValueError("the coarsest sieve must pass 100 % (the curve must close)")
        dm = d[0] / 2 if d_min is None else float(d_min)
        return cls(tuple(d), tuple(V), dm)

    def size_at(self, V):
        V = np.asarray(V, float)
        d = np.concatenate([[self.d_min], self.sizes])
        v = np.concatenate([[0.0], self.passing])
        # flat steps of the curve (gaps) stay as repeated V values, so the inverse jumps across
        return np.exp(np.interp(V, v, np.log(np.maximum(d, 1e-12))))

    def cdf(self, x):
        d = np.concatenate([[self.d_min], self.sizes])
        v = np.concatenate([[0.0], self.passing])
        return np.interp(np.log(np.maximum(np.asarray(x, float), 1e-12)), np.log(np.maximum(d, 1e-12)), v)


@dataclass
class Fractions:
    """Equal-volume fractions of a PSD with particle counts for a vessel."""

    size_mm: np.ndarray          # representative size of each fraction
    count: np.ndarray            # particles in each fraction
    dV: float                    # volume fraction of each (after the fines cut: of the kept part)
    solid_volume_mm3: float
    dropped_fraction: float = 0.0    # volume fraction of the curve below d_cut (not modelled)
    rule: str = field(default="")
    leftover_fraction: float = 0.0   # solid volume left after the coarsest fraction (less than one of its particles)

    @property
    def N(self) -> int:
        return int(self.count.sum())


def fractions(psd, vessel_volume_mm3: float, porosity: float, k: int = 200,
              thickness_mm: float = 1.0, d_cut_mm: float | None = None) -> Fractions:
    """Discretise ``psd`` into ``k`` equal volume fractions and count the particles of each.

    Rule (stated, and checked against the paper's Indiana Beach example): fraction i covers
    volume fractions ((i-1)/k, i/k]; its size is the curve's size at the upper bound i/k, except
    for the open-ended top fraction, which takes the size at 1 - 1/(2k). Its count is
    num_i = floor((V_t (1 - n_p) dV + carry) / v_i) with v_i = (pi/4) d_i^2 t, the 2-D particle
    volume (disc of the fraction's size and thickness t): whole particles that fit in the
    fraction's solid volume, the remainder carried to the next coarser fraction (IB example:
    N = 12,387 against the paper's 12,518, and 27 particles of 0.94 mm). With ``d_cut_mm`` the part of the curve finer than the cut is dropped and the
    rest rescaled to the full solid volume (the dropped volume fraction is reported).
    """
    if not (0 < porosity < 1):
        raise ValueError(f"porosity must lie in (0, 1), got {porosity}")
    if not (vessel_volume_mm3 > 0 and math.isfinite(vessel_volume_mm3)):
        raise ValueError(f"vessel volume must be > 0 mm^3, got {vessel_volume_mm3}")
    if not (thickness_mm > 0):
        raise ValueError(f"thickness must be > 0 mm, got {thickness_mm}")
    if int(k) < 1:
        raise ValueError(f"number of fractions must be >= 1, got {k}")
    k = int(k)
    v0 = 0.0
    if d_cut_mm is not None:
        if not d_cut_mm > 0:
            raise ValueError(f"fines cut must be > 0 mm, got {d_cut_mm}")
        v0 = float(psd.cdf(d_cut_mm))
        if v0 >= 1:
            raise ValueError(f"the fines cut {d_cut_mm} mm removes the whole curve")
    # fractions of the kept part of the curve, upper-bound rule, capped top fraction
    u = np.arange(1, k + 1) / k
    u[-1] = 1 - 0.5 / k
    V = v0 + (1 - v0) * u
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        try:
            d = np.asarray(psd.size_at(V), float)
        except OverflowError:
            d = np.full(k, np.inf)
    if not (np.isfinite(d).all() and (d > 0).all()):
        raise ValueError("the size curve gives fraction sizes outside the floating-point range "
                         f"(from {np.nanmin(d):.3g} to {np.nanmax(d):.3g} mm): is lambda far too small?")
    solid = vessel_volume_mm3 * (1 - porosity)
    dv = 1.0 / k
    v = math.pi / 4 * d ** 2 * thickness_mm
    # whole particles per fraction, finest first; the volume left over (less than one particle)
    # is carried to the next coarser fraction, so no solid volume is lost to rounding
    n = np.zeros(k, np.int64)
    left = 0.0
    for i in range(k):
        left += solid * dv
        n[i] = int(left // v[i])
        left -= n[i] * v[i]
    return Fractions(d, n, dv, solid, v0,
                     "size at the upper bound of each fraction (top: 1 - 1/(2k)); "
                     "floor, leftover volume carried to the next coarser fraction",
                     leftover_fraction=float(left / solid) if solid > 0 else 0.0)
