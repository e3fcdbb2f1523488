"""The paper's soils, in one place: each preset's Rosin-Rammler sizes (D mm, lambda), its (R, S)
distribution and, for the soils of the paper's Table 1, the table's D50 (mm), Cu, Rm and Sm."""
from __future__ import annotations

import math

from .psd import RosinRammler
from .sampling import ShapeDistribution

__all__ = ["PRESETS", "PAPER_SOILS", "SOIL_TABLE", "STUDIES", "preset", "check_preset", "is_discs"]

# Paper's soils: D (mm), lambda, mean R and S (IB also its covariance). The paper gives only the
# means of the others; their covariance is assumed from IB's: the same coefficients of variation
# of R and S (sd / mean = 0.228 and 0.238) and the same correlation (-0.080). IB's absolute spread
# would put 14 % of 30A's distribution below R = 0, and truncating it there moves the mean from
# 0.15 to 0.185; scaled with the mean, every soil's truncated mean R is within 0.001 of the paper's.
# The S = 1 edge still lowers mean S by 0.02-0.03 where Sm >= 0.72 (IB's own measured spread too).
_IB_COV = ((0.0193, -0.0019), (-0.0019, 0.0293))
_CV = (math.sqrt(_IB_COV[0][0]) / 0.61, math.sqrt(_IB_COV[1][1]) / 0.72)
_RHO = _IB_COV[0][1] / math.sqrt(_IB_COV[0][0] * _IB_COV[1][1])


def _cov_like_ib(mean) -> tuple:
    sr, ss = _CV[0] * mean[0], _CV[1] * mean[1]
    return ((sr * sr, _RHO * sr * ss), (_RHO * sr * ss, ss * ss))


_ASSUMED = "covariance scaled from IB's (same coefficients of variation and correlation)"
PRESETS = {
    "IB": dict(D=1.2, lam=2.3, mean=(0.61, 0.72), cov=_IB_COV),
    "30A": dict(table=dict(D50=0.58, Cu=1.5, Rm=0.15, Sm=0.69), D=0.67, lam=5, mean=(0.15, 0.69), cov=_cov_like_ib((0.15, 0.69)), assumed=_ASSUMED),
    "CG": dict(table=dict(D50=0.80, Cu=1.5, Rm=0.23, Sm=0.56), D=0.87, lam=5, mean=(0.23, 0.56), cov=_cov_like_ib((0.23, 0.56)), assumed=_ASSUMED),
    "LB": dict(table=dict(D50=0.78, Cu=1.3, Rm=0.41, Sm=0.76), D=0.80, lam=9, mean=(0.41, 0.76), cov=_cov_like_ib((0.41, 0.76)), assumed=_ASSUMED),
    "IIA": dict(table=dict(D50=0.80, Cu=1.9, Rm=0.62, Sm=0.72), D=0.90, lam=3, mean=(0.62, 0.72), cov=_cov_like_ib((0.62, 0.72)), assumed=_ASSUMED),
    "GB": dict(table=dict(D50=1.00, Cu=1.1, Rm=1.00, Sm=1.00), D=1.10, lam=10, mean=(1.0, 1.0), cov=None, discs=True),
    "WGLB": dict(table=dict(D50=0.97, Cu=8.7, Rm=0.41, Sm=0.76), D=1.40, lam=1, mean=(0.41, 0.76), cov=_cov_like_ib((0.41, 0.76)), d_cut_mm=0.15,
                 assumed=_ASSUMED),
    # IIA's sizes and roundness with lower sphericity (the paper's sphericity study)
    "IIA_0.52": dict(table=dict(D50=0.80, Cu=1.9, Rm=0.62, Sm=0.52), D=0.90, lam=3, mean=(0.62, 0.52), cov=_cov_like_ib((0.62, 0.52)), assumed=_ASSUMED),
    "IIA_0.32": dict(table=dict(D50=0.80, Cu=1.9, Rm=0.62, Sm=0.32), D=0.90, lam=3, mean=(0.62, 0.32), cov=_cov_like_ib((0.62, 0.32)), assumed=_ASSUMED),
}


def check_preset(name: str) -> dict:
    """The preset ``name``, or a ValueError listing the known ones (the one place they are checked)."""
    if name not in PRESETS:
        raise ValueError(f"unknown soil preset {name!r}; known: {', '.join(PRESETS)}")
    return PRESETS[name]


def is_discs(name: str) -> bool:
    """Whether the preset is a soil of discs (no clump library needed)."""
    return bool(check_preset(name).get("discs"))


def preset(name: str):
    """(RosinRammler, ShapeDistribution or None for discs, extra options) of a paper soil."""
    p = check_preset(name)
    shape = None if p.get("discs") else ShapeDistribution(p["mean"], p["cov"])
    return RosinRammler(p["D"], p["lam"]), shape, {k: p[k] for k in ("d_cut_mm",) if k in p}


# the soils of the paper's Table 1 in the study's order, their table rows, and which soils make
# each of the paper's comparisons, and along what
PAPER_SOILS = ["30A", "CG", "LB", "IIA", "GB", "IIA_0.52", "IIA_0.32", "WGLB"]
SOIL_TABLE = {name: dict(PRESETS[name]["table"]) for name in PAPER_SOILS}
STUDIES = {
    "roundness": dict(soils=["30A", "CG", "LB", "IIA", "GB"], x="Rm"),
    "sphericity": dict(soils=["IIA", "IIA_0.52", "IIA_0.32"], x="Sm"),
    "gradation": dict(soils=["LB", "WGLB"], x="Cu"),
}
