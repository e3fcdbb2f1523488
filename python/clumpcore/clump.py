"""Corner-preserving clumps (Zheng & Hryciw): a grain becomes a rigid set of overlapping circles.

The corner circles found while measuring roundness are kept as they are; the rest of the grain
is filled with circles centred on the medial axis and tangent to the outline (inscribed), chosen
greedily by the grain area they add until the clump area ratio AR = clump area / grain area
reaches the target (the single accuracy knob), or the boundary deviation falls below ``max_dev``.

Geometry is normalised as in DESIGN.md: centroid of the grain at the origin, principal axis along
x, unit equal-area diameter; ``scale`` (the grain's d in input units), ``angle`` and ``origin``
map back to the input frame.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

import numpy as np

from . import _core
from .settings import check, setting
from .shape import outline_of
from .shape import params as roundness_params

__all__ = ["Clump", "ClumpParams", "make_clump", "clump_params", "DEFAULT_AR", "DEFAULT_MAX_DEV", "DEFAULT_R_TOL",
           "DEFAULT_S_TOL"]

# Default accuracy: AR = 0.995. In bench/bench_clump.py's scan it is the lowest target at which
# every analytic test shape keeps its R within 0.05 and S within 0.02 of the grain's (11-65
# circles; AR 0.97 gives 5-15 circles but R errors up to 0.4, because the uncovered gaps next to
# the corners read as blunter corners). A grain measured as a disc stays one circle.
DEFAULT_AR = 0.995
DEFAULT_MAX_DEV = None
# Shape guard of make_clump: the tolerances for a clump's own R and S against its grain's.
DEFAULT_R_TOL = 0.05
DEFAULT_S_TOL = 0.02


@dataclass(frozen=True)
class ClumpParams:
    """How a grain becomes a clump, each setting declared once (``clumpcore.settings``; the
    ranges are those the C++ builder checks, tests/test_settings.py). ``native()`` is the C++
    struct with the same field names."""

    ar: float = setting(DEFAULT_AR, "target clump area / grain area (AR)", range="(0, 1]")
    max_dev: float = setting(0.0, "also stop at this Hausdorff deviation (units of d; 0: off)", range=">= 0")
    max_circles: int = setting(400, "circle cap of one clump", range=">= 1", cli=False)
    grid: float = setting(0.01, "spacing of the candidate-circle grid (units of d)", range="(1e-4, 0.1]", cli=False)

    def __post_init__(self):
        check(self)

    def native(self) -> _core.ClumpParams:
        p = _core.ClumpParams()
        p.ar, p.max_dev, p.max_circles, p.grid = self.ar, self.max_dev, self.max_circles, self.grid
        p.check()
        return p

    @classmethod
    def from_dict(cls, d: dict) -> "ClumpParams":
        """From a library's stored parameters (libraries before 0.10.0 name ``ar`` ``target_ar``)."""
        d = dict(d)
        if "target_ar" in d:
            d["ar"] = d.pop("target_ar")
        known = {f.name for f in fields(cls)}
        return cls(**{k: (0.0 if k == "max_dev" and v is None else v) for k, v in d.items() if k in known})


def clump_params(ar: float = DEFAULT_AR, max_dev: float | None = None, max_circles: int = 400,
                 grid: float = 0.01) -> _core.ClumpParams:
    """The C++ builder's struct of these settings (checked): ``ClumpParams(...).native()``."""
    return ClumpParams(ar, 0.0 if max_dev is None else max_dev, max_circles, grid).native()


@dataclass
class Clump:
    """A clump in the normalised frame (d = 1)."""

    circles: np.ndarray          # (n, 3) x, y, r
    is_corner: np.ndarray        # (n,) bool
    grain_area: float            # normalised grain area (pi/4 up to the polygon's shape)
    clump_area: float            # exact area of the union of circles
    ar: float                    # clump_area / grain_area
    polar: float                 # polar second moment of the union about its centroid
    centroid: tuple              # union centroid (close to the origin)
    hausdorff: float             # boundary deviation (units of d)
    mean_dev: float
    protrusion: float            # how far the worst circle reaches outside the grain (units of d)
    scale: float                 # grain d in input units
    angle: float                 # principal-axis angle of the grain in the input frame
    origin: tuple                # grain centroid in input units
    R_grain: float = float("nan")
    S_grain: float = float("nan")
    R: float = float("nan")      # roundness of the clump's own outline
    S: float = float("nan")      # sphericity of the clump's own outline
    source: str = ""
    label: int = 0
    extra: dict = field(default_factory=dict)

    @property
    def n_c(self) -> int:
        return int(len(self.circles))

    @property
    def n_corner(self) -> int:
        return int(self.is_corner.sum())

    def in_input_frame(self) -> np.ndarray:
        """Circles (x, y, r) mapped back to the input frame (e.g. pixels)."""
        c, s = np.cos(self.angle), np.sin(self.angle)
        xy = self.circles[:, :2] @ np.array([[c, s], [-s, c]]) * self.scale + np.asarray(self.origin)
        return np.column_stack([xy, self.circles[:, 2] * self.scale])

    def outline(self, px: int = 256) -> np.ndarray:
        """Outer outline of the union, traced on a raster with ``px`` pixels per unit d."""
        return union_outline(self.circles, px)


MIN_D_PX = 16   # smallest grain (equal-area diameter, px) make_clump accepts


def union_outline(circles: np.ndarray, px: int = 256) -> np.ndarray:
    """Marching-squares outline of a union of circles rasterised at px pixels per unit."""
    return _core.union_outline(np.asarray(circles, float), float(px))


def make_clump(grain, ar: float = DEFAULT_AR, max_dev: float | None = DEFAULT_MAX_DEV,
               measure_self: bool = True, roundness=None, r_tol: float | None | str = "auto",
               s_tol: float | None | str = "auto", retries: int = 4, params: ClumpParams | None = None,
               **kw) -> Clump:
    """Clump of a grain (a :class:`Grain` or an (n, 2) outline).

    ``params``: the :class:`ClumpParams`; without it they are made of ``ar`` (target clump area
    / grain area), ``max_dev`` (also stop when the Hausdorff boundary deviation, units of d, is
    below it; None: AR alone decides) and ``kw`` (``max_circles``, ``grid``). ``measure_self`` measures R and S of the
    clump's own outline (and of the grain) so the shape kept can be compared.

    Shape guard (with ``measure_self``): when the clump's own R differs from the grain's by more
    than ``r_tol``, or its S by more than ``s_tol``, the clump is made again, up to ``retries``
    times, with in turn: the remaining area gap halved (AR target 1 - (1 - ar)/2), a coverage
    grid of half the spacing (more and smaller candidate circles), both, a quarter of the
    spacing. The clump that keeps the shape best is returned (the fewer circles on a tie). None switches a tolerance
    off; "auto" (the default) means DEFAULT_R_TOL / DEFAULT_S_TOL for targets ar >= 0.99 and off
    below, where a clump is not expected to keep R (the trade table in bench/RESULTS.md) and the
    user has asked for fewer circles. ``extra["ar_target"]`` and ``extra["grid"]`` record the
    settings that were used.
    """
    if params is None:
        params = ClumpParams(ar=ar, max_dev=0.0 if max_dev is None else max_dev, **kw)
    ar = params.ar
    if r_tol == "auto":
        r_tol = DEFAULT_R_TOL if ar >= 0.99 else None
    if s_tol == "auto":
        s_tol = DEFAULT_S_TOL if ar >= 0.99 else None
    outline, src, lab = outline_of(grain)
    rp = roundness if roundness is not None else roundness_params()
    o = np.asarray(outline, float)
    if o.ndim == 2 and o.shape[0] >= 3 and o.shape[1] == 2 and np.isfinite(o).all():
        a = 0.5 * abs(np.dot(o[:, 0], np.roll(o[:, 1], -1)) - np.dot(o[:, 1], np.roll(o[:, 0], -1)))
        d_px = 2 * np.sqrt(a / np.pi)
        if 0 < d_px < MIN_D_PX:
            raise ValueError(f"the grain is {d_px:.3g} px across (equal-area diameter), under the {MIN_D_PX} px a "
                             "clump needs: outlines are read in pixels, so scale vector outlines (e.g. in mm) "
                             "to pixels first")

    grid = params.grid

    def one(target, grid):
        cp = replace(params, ar=target, grid=grid).native()
        d = _core.make_clump(outline, cp, rp)
        c = Clump(circles=d["circles"], is_corner=d["is_corner"], grain_area=d["grain_area"],
                  clump_area=d["clump_area"], ar=d["ar"], polar=d["polar"], centroid=tuple(d["offset"]),
                  hausdorff=d["hausdorff"], mean_dev=d["mean_dev"], protrusion=d["protrusion"],
                  scale=d["scale"], angle=d["angle"], origin=tuple(d["origin"]), R_grain=d["R"],
                  S_grain=d["S"], source=src, label=lab, extra={"ar_target": target, "grid": grid})
        if measure_self:
            # measured on a raster at the grain's own resolution (d pixels per d, at least 64), so
            # that grain and clump are seen alike: the pixel-based floors of the roundness
            # parameters then mean the same for both
            # parameters then mean the same for both (capped at 2048 px: a larger raster adds
            # nothing to R and would not fit in memory for huge vector outlines)
            px = int(min(2048, max(64, round(c.scale))))
            try:
                own = _core.measure(c.outline(px) * px, rp)
            except (ValueError, RuntimeError) as e:
                raise ValueError(f"the clump of this grain (S {c.S_grain:.3g}, d {c.scale:.3g} px) cannot be "
                                 f"re-measured for the shape check ({e}): the grain is too thin for a raster "
                                 "of its clump; pass measure_self=False to skip the check") from None
            c.R, c.S = own["R"], own["S"]
        return c

    def miss(c):
        """how far the clump's shape is outside the tolerances (0: within them)"""
        m = 0.0
        if r_tol is not None and np.isfinite(c.R_grain):
            m = max(m, (abs(c.R - c.R_grain) if np.isfinite(c.R) else 1.0) - r_tol)
        if s_tol is not None:
            m = max(m, abs(c.S - c.S_grain) - s_tol)
        return max(m, 0.0)

    c = one(ar, grid)
    if not measure_self or (r_tol is None and s_tol is None):
        return _flag(c, params.max_circles, None)
    ar2 = 1 - (1 - ar) / 2
    attempts = [(ar2, grid), (ar, grid / 2), (ar2, grid / 2), (ar, grid / 4)]
    for target, g in attempts[:retries]:
        if miss(c) == 0:
            break
        if g <= 1e-4:
            continue  # below the finest grid clump_params accepts
        c2 = one(target, g)
        if (miss(c2), c2.n_c) < (miss(c), c.n_c):
            c = c2
    return _flag(c, params.max_circles, miss(c))


def _flag(c: "Clump", max_circles: int, shape_miss) -> "Clump":
    """Record in ``c.extra["flags"]`` what a user must know before using the clump: the circle
    cap stopped it short of its target area ratio, or (after every retry of the shape guard) its
    own R or S still misses the grain's by more than the tolerance."""
    flags = []
    target = c.extra.get("ar_target", 0)
    if c.n_c >= max_circles and c.ar < target:
        flags.append(f"stopped at the {max_circles}-circle cap at AR {c.ar:.3f} (target {target:.3f})")
    if shape_miss:
        flags.append(f"shape guard missed: clump R {c.R:.3f} / S {c.S:.3f} against the grain's "
                     f"{c.R_grain:.3f} / {c.S_grain:.3f} (beyond the tolerance by {shape_miss:.3f})")
    c.extra["flags"] = flags
    return c
