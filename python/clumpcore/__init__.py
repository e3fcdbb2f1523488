"""clumpcore: soil grain images to DEM clumps.

Stages (see DESIGN.md): grain images -> shape measurement -> clumps -> library -> specimen ->
DEM. Implemented so far: reading grains, measuring their size, sphericity and roundness,
turning them into corner-preserving clumps, clump libraries and virtual specimens, and the 2D
DEM engine (``clumpcore.dem``).
"""
import os as _os
import signal as _signal
import sys as _sys


def _quiet_interrupt(signum, frame):         # pragma: no cover (a process that ends here)
    _sys.stderr.write("clumpcore: interrupted\n")
    _os._exit(130)


# Ctrl-C while the command line program is still importing stops it quietly, as it does later
# (exit 130, one line); `clumpcore.cli.main` puts Python's own handler back. A program that
# imports clumpcore keeps its KeyboardInterrupt.
if (_os.path.basename(_sys.argv[0] if _sys.argv else "") == "clumpcore"
        and _signal.getsignal(_signal.SIGINT) is _signal.default_int_handler):
    _signal.signal(_signal.SIGINT, _quiet_interrupt)

from . import dem, shear, synthetic  # noqa: E402
from ._core import ComputeError, InputError  # noqa: E402, F401
from ._version import __version__  # noqa: E402
from .clump import (  # noqa: E402
    DEFAULT_AR,
    DEFAULT_R_TOL,
    DEFAULT_S_TOL,
    Clump,
    ClumpParams,
    clump_params,
    make_clump,
)
from .image import (  # noqa: E402
    Grain,
    GrainSet,
    grains_from_labels,
    grains_from_mask,
    mask_of_outline,
    read_grains,
    rotated_masks,
)
from .library import ClumpLibrary  # noqa: E402
from .psd import RosinRammler, TabulatedPSD, fractions  # noqa: E402
from .sampling import ShapeDistribution  # noqa: E402
from .shape import R_MIN_D_PX, Measurement, RoundnessParams, measure, measure_many, params  # noqa: E402
from .specimen import PRESETS, Specimen, make_specimen  # noqa: E402

__all__ = [
    "Grain", "GrainSet", "read_grains", "grains_from_mask", "grains_from_labels", "mask_of_outline", "rotated_masks",
    "Measurement", "RoundnessParams", "R_MIN_D_PX", "measure", "measure_many", "params",
    "Clump", "ClumpParams", "make_clump", "clump_params", "DEFAULT_AR", "DEFAULT_R_TOL", "DEFAULT_S_TOL", "ClumpLibrary",
    "RosinRammler", "TabulatedPSD", "fractions", "ShapeDistribution", "Specimen", "make_specimen", "PRESETS",
    "synthetic", "dem", "shear", "InputError", "ComputeError", "__version__",
]
