"""Every command-line argument, declared once (``clumpcore.settings``): its type, default, range
or choices, and help. The settings of the pipeline itself are declared where they are used
(``ShearConfig`` for the shear test, ``ClumpParams`` for clumps, ``RoundnessParams`` in C++ for
roundness); the command line takes those declarations as they are. What is declared here is
what only the command line has: inputs, outputs and the choices of each command."""
from __future__ import annotations

from dataclasses import dataclass

from .. import _core
from ..image import EDGE_MARGIN
from ..settings import setting
from ..shape import R_MIN_D_PX
from ..soils import PRESETS

KINDS = ("auto", "image", "mask012", "labels")
EXPORT_FORMATS = ("lammps", "yade", "liggghts", "pfc", "csv", "json", "vtk")
# ShearConfig settings that a study sets itself for every test
STUDY_OWN = ("preset", "seed", "state", "scale")
_RP = _core.RoundnessParams()   # the C++ defaults of the roundness parameters


@dataclass
class Reading:
    """How grain images are read (every command that reads them)."""

    kind: str = setting("auto", "how image files are read (auto: from their contents)", choices=KINDS)
    edge_margin: int = setting(EDGE_MARGIN, "px of clearance a grain needs from the image edge or a mask's frame "
                               "(nearer: cut, skipped)", unit="px", range=">= 0")
    glob: str | None = setting(None, "in folders, read only files matching this pattern, e.g. '*_mask.tif'",
                               type=str, none="every image file")


@dataclass
class GrainChoice:
    """Which grains a measuring command keeps."""

    min_area: float = setting(100.0, "grains smaller than this are skipped", unit="px", range=">= 0")
    strict: bool = setting(False, "stop at the first unreadable file (or failed grain)")
    split_merged: bool = setting(False, "cut grains that look like touching grains (narrow necks) apart first")


@dataclass
class Roundness:
    """The roundness parameters offered by name (the others through --param); their defaults
    are the C++ ones (``clumpcore.params()``)."""

    loess_span: float | None = setting(None, "LOESS window, fraction of the outline's points", range="> 0",
                                       none=f"{_RP.loess_span:g}")
    min_window_px: float | None = setting(None, "smallest LOESS window", unit="px", range=">= 0",
                                          none=f"{_RP.min_window_px:g}")
    max_dev: float | None = setting(None, "chord discretisation tolerance (standard units)", range=">= 0",
                                    none=f"{_RP.max_dev:g}")
    max_dev_px: float | None = setting(None, "smallest chord tolerance", unit="px", range=">= 0",
                                       none=f"{_RP.max_dev_px:g}")
    inside_factor: float | None = setting(None, "corner circles must lie inside the grain to this factor",
                                          range="> 0", none=f"{_RP.inside_factor:g}")


@dataclass
class Param:
    param: list | None = setting(None, "any roundness parameter as NAME=VALUE (docs/parameters.md), e.g. "
                                 "corner_softness=0; repeatable", type=str, repeat=True, metavar="NAME=VALUE",
                                 none="the defaults")


@dataclass
class Measure:
    """``clumpcore measure``."""

    paths: list = setting(None, "grain images, masks, label images, GeoJSON files or folders", type=str,
                          positional=True, nargs="+")
    csv: str | None = setting(None, "write the table here (atomically)", type=str, none="no table")
    plot: str | None = setting(None, "write one picture per grain into this folder", type=str, metavar="DIR",
                               none="no pictures")
    plot_grains: list | None = setting(None, "with --plot: pictures of these grains only (labels, as in the CSV)",
                                       type=int, nargs="+", metavar="LABEL", none="every grain")
    plot_max: int | None = setting(None, "with --plot: at most this many grain pictures (the first in the CSV's "
                                   "order; the distribution picture is always drawn)", type=int, range=">= 0",
                                   none="every grain")
    pixel_size_mm: float | None = setting(None, "mm per pixel: adds d_mm, r_ins_mm, corner_r_mm ... to the CSV "
                                          "and summary", unit="mm", range="> 0", none="pixels only")
    threads: int = setting(0, "threads (0: all cores)", range=">= 0")


@dataclass
class Clump:
    """``clumpcore clump``."""

    paths: list = setting(None, "grain images, masks, label images, GeoJSON files or folders", type=str,
                          positional=True, nargs="+")
    plot: str | None = setting(None, "picture path (one grain) or prefix (several)", type=str, none="none")
    label: int | None = setting(None, "clump only the grain with this label (a component of a mask, a label value)",
                                type=int, range=">= 0", none="every grain")


@dataclass
class LibraryBuild:
    """``clumpcore library build``."""

    path: str = setting(None, "the library file to write (HDF5)", type=str, positional=True)
    sources: list = setting(None, "real grain files or folders", type=str, positional=True, nargs="*",
                            none="synthetic grains only")
    synthetic: int = setting(0, "random synthetic grains (at most 10 million: 100 times the default library, "
                             "about a day of 2-core time)", range="[0, 10000000]")
    targeted: int = setting(0, "more synthetic grains aimed at empty map cells", range="[0, 10000000]")
    seed: int = setting(0, "seed of the synthetic grains", range=">= 0")
    chunk: int = setting(64, "grains per work chunk (a resumable part)", range="[1, 100000]")
    min_area: float = setting(2000.0, "real grains under this many pixels are left out", unit="px", range=">= 0")
    min_d_px: float | None = setting(None, "real grains smaller across (equal-area diameter) are left out, their "
                                     "roundness unreliable (0 keeps them)", unit="px", range=">= 0",
                                     none=f"R_MIN_D_PX = {R_MIN_D_PX:g}")
    shape_check: str = setting("record", "record: measure each clump's own R and S and file them; reject (the "
                               "bare flag): leave out clumps whose own R or S misses the grain's after the shape "
                               "guard's retries; off: file unmeasured (fastest)", choices=("record", "reject", "off"),
                               nargs="?", const="reject")
    workers: int | None = setting(None, "local worker processes", type=int, range=">= 1", none="one per core")
    scheduler: str | None = setting(None, "build on a Dask distributed cluster (e.g. tcp://host:8786)", type=str,
                                    metavar="ADDRESS", none="local processes")
    scheduler_timeout: float = setting(30.0, "seconds to wait for the scheduler", unit="s", range="> 0")
    default: bool = setting(False, "the default library: 50,000 uniform + 50,000 targeted synthetic grains "
                            "(seed 0) plus the real grains of ../shared/data/grains when present")


@dataclass
class LibraryInfo:
    """``clumpcore library info``."""

    path: str = setting(None, "the library file", type=str, positional=True)
    rejected: bool = setting(False, "list every grain left out, with its reason")
    preset: list | None = setting(None, "report how well the library supplies this soil's R-S distribution "
                                  "(repeatable)", type=str, repeat=True, choices=tuple(PRESETS), none="none")


@dataclass
class LibraryExtend:
    """``clumpcore library extend``."""

    path: str = setting(None, "the library file", type=str, positional=True)
    preset: list | None = setting(None, "soil to extend for (repeatable)", type=str, repeat=True,
                                  choices=tuple(PRESETS), none="every non-disc preset")
    out: str | None = setting(None, "write the extended library here", type=str, none="replace PATH atomically")
    per_cell: int = setting(3, "clumps wanted at every location the soil needs", range=">= 1")
    max_grains: int = setting(20_000, "at most this many new grains per soil", range=">= 1")
    seed: int = setting(0, "seed of the new grains", range=">= 0")


@dataclass
class LibraryPlot:
    """``clumpcore library plot``."""

    path: str = setting(None, "the library file", type=str, positional=True)
    out: str = setting("out/library", "folder for the pictures", type=str)


@dataclass
class Specimen:
    """``clumpcore specimen``."""

    library: str | None = setting(None, "clump library (not needed for discs)", type=str, positional=True,
                                  nargs="?", none="none")
    preset: str | None = setting(None, "soil preset", type=str, choices=tuple(PRESETS), none="give --D, --lam, --mean")
    D: float | None = setting(None, "Rosin-Rammler D", unit="mm", range="> 0", none="the preset's", flag="--D")
    lam: float | None = setting(None, "Rosin-Rammler lambda", range="> 0", none="the preset's")
    mean: tuple | None = setting(None, "mean roundness and sphericity", range="[0, 1]", length=2,
                                 metavar=("R", "S"), none="the preset's")
    cov: tuple = setting((0.0193, -0.0019, 0.0293), "covariance of R and S (IB's by default)", length=3,
                         metavar=("RR", "RS", "SS"))
    width_mm: float = setting(100.0, "vessel width", unit="mm", range="> 0")
    height_mm: float = setting(48.0, "vessel height", unit="mm", range="> 0")
    porosity: float = setting(0.2, "the vessel's porosity, which sets the solid volume", range="(0, 1)")
    d_cut_mm: float | None = setting(None, "drop fines below this size", unit="mm", range=">= 0", none="the preset's")
    seed: int = setting(0, "seed of the specimen", range=">= 0")
    out: str = setting("specimen.h5", "the specimen file to write", type=str)
    plot: str | None = setting(None, "picture of the specimen against its targets", type=str, none="none")
    from_grains: list | None = setting(None, "measure these grain images/GeoJSON/folders and draw a specimen of "
                                       "that soil", type=str, nargs="+", metavar="PATH", none="a preset or --D ...")
    pixel_size_mm: float | None = setting(None, "size of one pixel of the grain images", unit="mm", range="> 0",
                                          none="required with --from-grains")
    psd: str = setting("fit", "sizes: Rosin-Rammler fitted to the area-weighted curve, or the curve itself",
                       choices=("fit", "measured"))
    shape: str = setting("gaussian", "(R, S): the fitted 2-D Gaussian, or the measured pairs",
                         choices=("gaussian", "empirical"))
    shear: str | None = setting(None, "run the direct shear test on it (box at --scale) into DIR", type=str,
                                metavar="DIR", none="no test")
    scale: float = setting(0.3, "box scale for --shear", range="> 0")
    state: str = setting("dense", "for --shear", choices=("dense", "loose"))


@dataclass
class ShearRun:
    """What ``clumpcore shear`` has besides the test's settings (``ShearConfig``)."""

    preset: str = setting("IB", "soil preset (the paper's soils)", choices=tuple(PRESETS))
    library: str | None = setting(None, "clump library", type=str, none="the cached default library, built once")
    out: str = setting(None, "the test's folder", type=str, required=True)
    resume: bool = setting(False, "continue the test in --out from its newest checkpoint")
    force: bool = setting(False, "start again even if --out holds a test")
    status: bool = setting(False, "where the test in --out stands, from its newest checkpoint, without running it "
                           "(stage, steps, time, time left; provisional phi_p and psi_p while shearing)")


@dataclass
class StudyRun:
    """What ``clumpcore study`` has besides the settings of its tests (``ShearConfig``)."""

    which: str = setting("paper", "which study: the paper's Table 1 soils", positional=True, choices=("paper",))
    out: str = setting(None, "study folder (summary, figures, report, one folder per test)", type=str,
                       required=True)
    resume: bool = setting(False, "continue the study in --out")
    report_only: bool = setting(False, "with --resume: run nothing, write the summary, figures and report of the "
                                "tests done")
    status: bool = setting(False, "where the study in --out stands, running nothing")
    library: str | None = setting(None, "clump library", type=str, none="the cached default library, extended")
    seeds: int = setting(3, "seeds per soil", range=">= 1")
    soils: list | None = setting(None, "a subset of the soils", type=str, nargs="+", choices=tuple(PRESETS),
                                 none="the paper's eight")
    only: list | None = setting(None, "run (or continue) only these soils' tests this time; the plan, summary and "
                                "report still cover every soil of the study", type=str, nargs="+",
                                choices=tuple(PRESETS), none="every soil")
    workers: int = setting(1, "tests run at once here, each on one thread (the core count keeps every core "
                           "busy; the results do not depend on it)", range=">= 1")
    scheduler: str | None = setting(None, "run the tests as tasks on a Dask distributed cluster (e.g. "
                                    "tcp://host:8786; the study folder on a file system the workers share)",
                                    type=str, metavar="ADDRESS", none="one test after another here")
    scheduler_timeout: float = setting(30.0, "seconds to wait for the scheduler", unit="s", range="> 0")


@dataclass
class Export:
    """``clumpcore export``."""

    format: str = setting(None, "the target program or format", type=str, positional=True, choices=EXPORT_FORMATS)
    source: str = setting(None, "a DEM checkpoint (.h5: the scene), a specimen (.h5) or a clump library (.h5)",
                          type=str, positional=True)
    out: str = setting(None, "folder to write into", type=str, required=True)
    steps: int = setting(0, "steps the exported run takes (scene formats)", range=">= 0")
    dim: int = setting(2, "PFC2D or PFC3D", choices=(2, 3))
    keys: list | None = setting(None, "library records by key RL_SL_id", type=str, nargs="+", none="--window")
    window: tuple | None = setting(None, "library records in an R-S window", range="[0, 1]", length=4,
                                   metavar=("R_MIN", "R_MAX", "S_MIN", "S_MAX"), none="--keys")
    max_clumps: int = setting(10_000, "at most this many library records", range=">= 1")
    d_mm: float = setting(1.0, "size library records are scaled to", unit="mm", range="> 0")
    thickness_mm: float = setting(1.0, "out-of-plane thickness", unit="mm", range="> 0")
    density: float = setting(2650.0, "solid density", unit="kg/m3", range="> 0")
    box: tuple | None = setting(None, "LIGGGHTS insertion box", unit="mm", range="> 0", length=2,
                                metavar=("L_MM", "H_MM"), none="required for LIGGGHTS templates")


@dataclass
class Demo:
    """``clumpcore demo``."""

    out: str = setting("out/demo", "folder for everything the demo writes", type=str)
    synthetic: int = setting(600, "library size of the demo (x2 with targeted)", range=">= 1")
    quick: bool = setting(False, "measure the example grains only")
    shear_scale: float = setting(0.15, "box scale of the closing direct shear test (0: skip it)", range=">= 0")
    shear_fraction: float = setting(0.1, "shear displacement / box length of that test", range="(0, 0.5]")


__all__ = ["Reading", "GrainChoice", "Roundness", "Param", "Measure", "Clump", "LibraryBuild", "LibraryInfo",
           "LibraryExtend", "LibraryPlot", "Specimen", "ShearRun", "StudyRun", "Export", "Demo", "KINDS",
           "EXPORT_FORMATS", "STUDY_OWN"]
