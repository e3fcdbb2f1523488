"""clumpcore: soil grain images to DEM clumps.

Stages (see DESIGN.md): grain images -> shape measurement -> clumps -> library -> specimen ->
DEM. Implemented so far: reading grains, measuring their size, sphericity and roundness,
turning them into corner-preserving clumps, clump libraries and virtual specimens, and the 2D
DEM engine (``clumpcore.dem``).
"""
from ._core import InputError, ComputeError  # noqa: F401
from .image import Grain, GrainSet, read_grains, grains_from_mask, grains_from_labels, mask_of_outline, rotated_masks
from .shape import R_MIN_D_PX, Measurement, RoundnessParams, measure, measure_many, params
from .clump import Clump, make_clump, clump_params, DEFAULT_AR, DEFAULT_R_TOL, DEFAULT_S_TOL
from .library import ClumpLibrary
from .psd import RosinRammler, TabulatedPSD, fractions
from .sampling import ShapeDistribution
from .specimen import Specimen, make_specimen, PRESETS
from . import synthetic
from . import dem
from . import shear

__version__ = "0.9.5"

__all__ = [
    "Grain", "GrainSet", "read_grains", "grains_from_mask", "grains_from_labels", "mask_of_outline", "rotated_masks",
    "Measurement", "RoundnessParams", "R_MIN_D_PX", "measure", "measure_many", "params",
    "Clump", "make_clump", "clump_params", "DEFAULT_AR", "DEFAULT_R_TOL", "DEFAULT_S_TOL", "ClumpLibrary",
    "RosinRammler", "TabulatedPSD", "fractions", "ShapeDistribution", "Specimen", "make_specimen", "PRESETS",
    "synthetic", "dem", "shear", "InputError", "ComputeError", "__version__",
]
