"""clumpcore: soil grain images to DEM clumps.

Stages (see DESIGN.md): grain images -> shape measurement -> clumps -> library -> specimen ->
DEM. Implemented so far: reading grains, measuring their size, sphericity and roundness,
turning them into corner-preserving clumps, clump libraries and virtual specimens, and the 2D
DEM engine (``clumpcore.dem``).
"""
import os as _os
import sys as _sys

try:
    from . import dem, shear, synthetic
    from ._core import ComputeError, InputError  # noqa: F401
    from ._version import __version__
    from .clump import DEFAULT_AR, DEFAULT_R_TOL, DEFAULT_S_TOL, Clump, ClumpParams, clump_params, make_clump
    from .image import (
        Grain,
        GrainSet,
        grains_from_labels,
        grains_from_mask,
        mask_of_outline,
        read_grains,
        rotated_masks,
    )
    from .library import ClumpLibrary
    from .psd import RosinRammler, TabulatedPSD, fractions
    from .sampling import ShapeDistribution
    from .shape import R_MIN_D_PX, Measurement, RoundnessParams, measure, measure_many, params
    from .specimen import PRESETS, Specimen, make_specimen
except KeyboardInterrupt:
    # Ctrl-C while the command line program is still importing: it stops quietly, as it does
    # later (exit 130); a program importing clumpcore gets its KeyboardInterrupt
    if _os.path.basename(_sys.argv[0] if _sys.argv else "") == "clumpcore":
        _sys.stderr.write("clumpcore: interrupted\n")
        _os._exit(130)
    raise

__all__ = [
    "Grain", "GrainSet", "read_grains", "grains_from_mask", "grains_from_labels", "mask_of_outline", "rotated_masks",
    "Measurement", "RoundnessParams", "R_MIN_D_PX", "measure", "measure_many", "params",
    "Clump", "ClumpParams", "make_clump", "clump_params", "DEFAULT_AR", "DEFAULT_R_TOL", "DEFAULT_S_TOL", "ClumpLibrary",
    "RosinRammler", "TabulatedPSD", "fractions", "ShapeDistribution", "Specimen", "make_specimen", "PRESETS",
    "synthetic", "dem", "shear", "InputError", "ComputeError", "__version__",
]
