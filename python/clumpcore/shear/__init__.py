"""The 2D direct shear test (the paper's experiment): a box of wall groups over the DEM engine
(``apparatus``), the staged protocol with checkpoints (``protocol``) and the peak analysis
(``analysis``). Start with ``run_test`` or ``DirectShear``."""
from ..library.default import default_library_path
from .analysis import Peak, Strength, moving_average, peak, strength
from .apparatus import ShearBox, add_cap, build_box, escaped, porosity
from .protocol import STAGES, DirectShear, ShearConfig, ShearResult, TestStopped, shear_velocity, stop_on_signals
from .run import BoxTooSmall, check_box, largest_grain_mm, make_shear_specimen, run_test, smallest_scale

__all__ = ["Peak", "Strength", "strength", "moving_average", "peak", "ShearBox", "add_cap", "build_box", "escaped", "porosity",
           "STAGES", "DirectShear", "ShearConfig", "ShearResult", "TestStopped", "shear_velocity",
           "stop_on_signals",
           "default_library_path", "make_shear_specimen", "run_test", "BoxTooSmall", "check_box", "largest_grain_mm", "smallest_scale"]
