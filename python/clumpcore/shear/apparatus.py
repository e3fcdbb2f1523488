"""The 2D direct shear box as wall groups of a DEM World.

Geometry (SI inside; x along the box, y up, the box's lower left corner at the origin):

    upper half:  left wall   (0, H/2)-(0, top)      right wall (L, H/2)-(L, top)
                 gap plate   (L, H/2)-(L + e, H/2)  closes the lower half's right side
    lower half:  bottom      (0, 0)-(L, 0)
                 left wall   (0, 0)-(0, H/2)        right wall (L, 0)-(L, H/2)
                 gap plate   (-e, H/2)-(0, H/2)     closes the upper half's left side
    cap:         (0, y_cap)-(L, y_cap), servo-controlled to the normal stress

The lower half moves to +x; its gap plate then lies under the part of the upper half it has
uncovered, and the upper half's plate over the part of the lower half that has left the upper
half, so no particle can leave through the split at any displacement up to e. The side walls run
up to ``top`` (above the rained specimen) so that the box is also the raining column.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import _core


@dataclass
class ShearBox:
    """Wall ids of the box in a World (see the module docstring for the layout)."""

    length: float                 # L (m)
    height: float                 # H (m): nominal box height; the split is at H/2
    top: float                    # side walls run up to here (m)
    plate: float                  # gap plates reach this far beyond the box (m)
    lower: list = field(default_factory=list)
    upper: list = field(default_factory=list)
    bottom: int = -1
    cap: int = -1                 # -1 until consolidation adds it
    servo: int = -1

    @property
    def split(self) -> float:
        return 0.5 * self.height

    @property
    def side_walls(self) -> list:
        """The four vertical walls (lower left, lower right, upper left, upper right)."""
        return [self.lower[1], self.lower[2], self.upper[0], self.upper[1]]

    def walls_of(self, group: str) -> list:
        return {"lower": self.lower, "upper": self.upper + ([self.cap] if self.cap >= 0 else [])}[group]


def build_box(world, length: float, height: float, top: float, plate: float) -> ShearBox:
    """Add the two halves' walls (no cap yet) to ``world``; lengths in m."""
    for name, v in (("length", length), ("height", height), ("plate", plate)):
        if not (np.isfinite(v) and v > 0):
            raise _core.InputError(f"shear box: {name} must be > 0, got {v}")
    if not top > height / 2:
        raise _core.InputError(f"shear box: the side walls must reach above the split ({top} <= {height / 2})")
    L, h2 = float(length), 0.5 * float(height)
    box = ShearBox(float(length), float(height), float(top), float(plate))
    box.bottom = world.add_wall((0.0, 0.0), (L, 0.0))
    box.lower = [box.bottom,
                 world.add_wall((0.0, h2), (0.0, 0.0)),
                 world.add_wall((L, 0.0), (L, h2)),
                 world.add_wall((-plate, h2), (0.0, h2))]
    box.upper = [world.add_wall((0.0, top), (0.0, h2)),
                 world.add_wall((L, h2), (L, top)),
                 world.add_wall((L, h2), (L + plate, h2))]
    return box


def add_cap(world, box: ShearBox, y: float, sigma: float, alpha: float = 0.5, vmax: float = 0.05,
            ki: float = 0.0) -> None:
    """The top cap at height ``y`` (m), servo-controlled to the normal stress ``sigma`` (Pa)
    (``ki``: the servo's integral action, see ``World.add_servo``)."""
    box.cap = world.add_wall((box.length, y), (0.0, y))
    box.servo = world.add_servo([box.cap], (0.0, -1.0), sigma, box.length, alpha, vmax, ki)


def measurement_band(box: ShearBox, cfg, d50: float, cap_y: float) -> tuple:
    """(x0, x1, y0, y1) of the measurement band (m): ``cfg.band_height_d50`` × d50 high centred
    on the split (at most half the specimen's height), and from ``cfg.band_margin`` × L beyond the
    lower half's left wall at the end of the shear to the same margin short of the upper half's
    right wall, so no side wall is in it at any displacement."""
    L = box.length
    x0 = (cfg.shear_fraction + cfg.band_margin) * L
    x1 = (1.0 - cfg.band_margin) * L
    if not x1 - x0 >= 0.1 * L:
        raise _core.InputError(f"measurement band: band_margin {cfg.band_margin:g} and shear_fraction "
                               f"{cfg.shear_fraction:g} leave less than a tenth of the box length for it")
    half = 0.5 * min(cfg.band_height_d50 * d50, 0.5 * (cap_y - 0.0))
    return x0, x1, box.split - half, box.split + half


def escaped(positions: np.ndarray, box: ShearBox, ux: float, y_cap: float) -> np.ndarray:
    """Indices of bodies whose centre of mass is outside the box: below the split outside the
    lower half (shifted by ``ux``), above it outside the upper half, under the bottom or over
    the cap."""
    x, y = positions[:, 0], positions[:, 1]
    below = y < box.split
    lo_x, hi_x = np.where(below, ux, 0.0), np.where(below, box.length + ux, box.length)
    out = (x < lo_x) | (x > hi_x) | (y < 0.0) | (y > y_cap)
    return np.flatnonzero(out)


def porosity(areas: np.ndarray, positions: np.ndarray, x0: float, x1: float, y0: float, y1: float,
             thickness: float | None = None) -> float:
    """Porosity of the rectangle [x0, x1] × [y0, y1]: 1 − (solid area)/(rectangle area), the solid
    being the exact union area of each clump (its own overlapping circles counted once) whose
    centre of mass lies inside. ``areas`` per body (m²)."""
    if not (x1 > x0 and y1 > y0):
        raise _core.InputError(f"porosity: empty region [{x0}, {x1}] x [{y0}, {y1}]")
    x, y = positions[:, 0], positions[:, 1]
    inside = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
    return 1.0 - float(np.sum(areas[inside])) / ((x1 - x0) * (y1 - y0))
