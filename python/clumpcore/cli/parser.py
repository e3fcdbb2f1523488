"""The command line's parser, made from the declarations in ``options`` and in the pipeline's own
settings classes (``ShearConfig``, ``ClumpParams``): no default, range or help is written here."""
from __future__ import annotations

import argparse

from ..clump import ClumpParams
from ..settings import add_options
from ..shear import ShearConfig
from . import options as o
from .demo import cmd_demo
from .export import cmd_export
from .grains import cmd_clump, cmd_measure
from .library import cmd_library
from .shear import cmd_shear, cmd_study
from .specimen import cmd_specimen

__all__ = ["build_parser"]



def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="clumpcore", description="soil grain images to DEM clumps")
    sub = p.add_subparsers(dest="cmd", required=True)

    m = sub.add_parser("measure", help="measure d, S and R of grains in images/GeoJSON/folders")
    add_options(m, o.Measure)
    add_options(m, o.Reading)
    add_options(m, o.GrainChoice)
    add_options(m, o.Roundness, group="roundness parameters (defaults: clumpcore.params())")
    add_options(m, o.Param)
    m.set_defaults(func=cmd_measure)

    c = sub.add_parser("clump", help="turn grains into corner-preserving clumps")
    add_options(c, o.Clump)
    add_options(c, ClumpParams)
    add_options(c, o.Reading)
    add_options(c, o.GrainChoice)
    add_options(c, o.Param)
    c.set_defaults(func=cmd_clump)

    lb = sub.add_parser("library", help="build, inspect or draw a clump library (HDF5)")
    lsub = lb.add_subparsers(dest="action", required=True)
    b = lsub.add_parser("build", help="build a library (resumable: rerun after an interruption)")
    add_options(b, o.LibraryBuild)
    add_options(b, ClumpParams, names=["ar"])
    add_options(b, o.Reading)
    add_options(b, o.Param)
    add_options(lsub.add_parser("info", help="what a library holds, and how it supplies the presets"), o.LibraryInfo)
    add_options(lsub.add_parser("extend", help="add grains aimed at the R-S locations a soil needs but finds empty"),
                o.LibraryExtend)
    add_options(lsub.add_parser("plot", help="the library's map, histograms and a gallery"), o.LibraryPlot)
    lb.set_defaults(func=cmd_library)

    sp = sub.add_parser("specimen", help="draw a virtual specimen from a library")
    add_options(sp, o.Specimen)
    add_options(sp, o.Reading)
    sp.set_defaults(func=cmd_specimen)

    sh = sub.add_parser("shear", help="a 2D DEM direct shear test: rain, consolidate, shear; phi_p and psi_p")
    add_options(sh, o.ShearRun)
    # the test's settings: only those typed are passed (a resumed test keeps its own)
    add_options(sh, ShearConfig, defaults=False, group="test settings (ShearConfig; unset: the default shown)")
    sh.set_defaults(func=cmd_shear)

    st = sub.add_parser("study", help="the paper's parametric studies (roundness, sphericity, gradation)")
    add_options(st, o.StudyRun)
    add_options(st, ShearConfig, names=["scale"])
    add_options(st, ShearConfig, exclude=o.STUDY_OWN, defaults=False,
                group="settings of every test (ShearConfig; unset: the default shown)")
    st.set_defaults(func=cmd_study)

    ex = sub.add_parser("export", help="a checkpoint, specimen or library records for LAMMPS, YADE, LIGGGHTS, "
                                       "PFC, CSV/JSON or ParaView (VTK)")
    add_options(ex, o.Export)
    ex.set_defaults(func=cmd_export)

    d = sub.add_parser("demo", help="the main job on built-in defaults: example grains measured and "
                                     "clumped, a small library, a specimen drawn from it")
    add_options(d, o.Demo)
    d.set_defaults(func=cmd_demo)
    return p
