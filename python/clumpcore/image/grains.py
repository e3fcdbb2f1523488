"""A grain (an outline polygon in pixel coordinates with its provenance) and a set of them with
the grains that were skipped and why."""
from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

IMAGE_SUFFIXES = {".png", ".tif", ".tiff", ".bmp", ".jpg", ".jpeg"}


@dataclass
class Grain:
    """One grain outline with where it came from."""

    outline: np.ndarray                 # (n, 2) float64, pixel coordinates
    source: str = ""                    # file the grain came from ("" when built in memory)
    label: int = 0                      # component label / feature index inside the source
    bbox: tuple = (0, 0, 0, 0)          # (x0, y0, width, height) in pixels
    area_px: float = 0.0                # pixel count (images) or polygon area (GeoJSON)
    lobes: int = 1                      # > 1: likely that many touching grains merged into one
    parent: int = 0                     # a piece of a merged grain cut apart: that grain's label

    @property
    def key(self) -> str:
        return f"{os.path.basename(self.source)}#{self.label}"


@dataclass
class GrainSet:
    """Grains read from a source plus the ones that were rejected, with reasons."""

    grains: list = field(default_factory=list)
    skipped: list = field(default_factory=list)   # (source, label, reason)
    notes: list = field(default_factory=list)     # (source, label, note) of grains read all the same

    def __iter__(self):
        return iter(self.grains)

    def __len__(self):
        return len(self.grains)

    def __getitem__(self, i):
        return self.grains[i]

    def extend(self, other: "GrainSet"):
        self.grains.extend(other.grains)
        self.skipped.extend(other.skipped)
        self.notes.extend(other.notes)

    @property
    def merged(self) -> list:
        """Grains that look like touching grains joined by a narrow neck (``Grain.lobes`` > 1)."""
        return [g for g in self.grains if g.lobes > 1]
