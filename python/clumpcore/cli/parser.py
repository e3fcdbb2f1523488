"""The command line's parser."""
from __future__ import annotations

import argparse

from ..specimen import PRESETS
from .common import add_param_args, image_args
from .demo import cmd_demo
from .export import EXPORT_FORMATS, cmd_export
from .grains import cmd_clump, cmd_measure
from .library import cmd_library
from .shear import cmd_shear, cmd_study
from .specimen import cmd_specimen


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="clumpcore", description="soil grain images to DEM clumps")
    sub = p.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("measure", help="measure d, S and R of grains in images/GeoJSON/folders")
    m.add_argument("paths", nargs="+")
    m.add_argument("--csv", help="write the table here (atomically)")
    m.add_argument("--plot", metavar="DIR", help="write one picture per grain into DIR")
    m.add_argument("--kind", default="auto", choices=["auto", "image", "mask012", "labels"])
    m.add_argument("--pixel-size-mm", dest="pixel_size_mm", type=float,
                   help="mm per pixel: adds d_mm, r_ins_mm, corner_r_mm ... to the CSV and summary")
    image_args(m)
    m.add_argument("--min-area", dest="min_area", type=float, default=100.0, help="pixels")
    m.add_argument("--threads", type=int, default=0, help="0: all cores")
    m.add_argument("--strict", action="store_true", help="stop at the first unreadable file")
    m.add_argument("--split-merged", action="store_true",
                   help="cut grains that look like touching grains (narrow necks) apart before measuring")
    add_param_args(m)
    m.set_defaults(func=cmd_measure)
    c = sub.add_parser("clump", help="turn grains into corner-preserving clumps")
    c.add_argument("paths", nargs="+")
    c.add_argument("--ar", type=float, default=0.995, help="target clump area / grain area")
    c.add_argument("--max-dev", dest="max_dev", type=float, default=0.0,
                   help="also stop at this Hausdorff deviation (units of d); 0: off")
    c.add_argument("--plot", help="picture path (one grain) or prefix (several)")
    c.add_argument("--kind", default="auto", choices=["auto", "image", "mask012", "labels"])
    c.add_argument("--label", type=int, help="clump only the grain with this label (a component of a mask, a label value)")
    image_args(c)
    c.add_argument("--min-area", dest="min_area", type=float, default=100.0)
    c.add_argument("--strict", action="store_true", help="stop at the first unreadable file or failed grain")
    c.add_argument("--split-merged", action="store_true", help="cut likely touching grains apart first")
    c.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="any roundness parameter (README table); repeatable")
    c.set_defaults(func=cmd_clump)
    lb = sub.add_parser("library", help="build, inspect or draw a clump library (HDF5)")
    lsub = lb.add_subparsers(dest="action", required=True)
    b = lsub.add_parser("build", help="build a library (resumable: rerun after an interruption)")
    b.add_argument("path")
    b.add_argument("sources", nargs="*", help="real grain files or folders")
    b.add_argument("--synthetic", type=int, default=0, help="random synthetic grains")
    b.add_argument("--scheduler", metavar="ADDRESS",
                   help="build on a Dask distributed cluster (e.g. tcp://host:8786) instead of local processes")
    b.add_argument("--scheduler-timeout", dest="scheduler_timeout", type=float, default=30.0,
                   help="seconds to wait for the scheduler")
    b.add_argument("--targeted", type=int, default=0, help="more synthetic grains aimed at empty map cells")
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--ar", type=float, default=0.995)
    b.add_argument("--chunk", type=int, default=64)
    b.add_argument("--min-area", type=float, default=2000.0,
                   help="real grains under this many pixels are left out")
    b.add_argument("--min-d-px", dest="min_d_px", type=float, default=None,
                   help="real grains smaller across (equal-area diameter) are left out, their roundness "
                        "unreliable (default R_MIN_D_PX = 120; 0 keeps them)")
    b.add_argument("--kind", default="auto", choices=["auto", "image", "mask012", "labels"])
    image_args(b)
    b.add_argument("--shape-check", dest="shape_check", nargs="?", const="reject", default="record",
                   choices=["record", "reject", "off"],
                   help="record (default): measure each clump's own R and S and file them; reject (the bare "
                        "flag): leave out clumps whose own R or S misses the grain's after the shape guard's "
                        "retries; off: file unmeasured (fastest)")
    b.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="any roundness parameter (README table); repeatable")
    b.add_argument("--default", action="store_true",
                   help="the default library: 50,000 uniform + 50,000 targeted synthetic grains (seed 0) "
                        "plus the real grains of ../shared/data/grains when present")
    i = lsub.add_parser("info")
    i.add_argument("path")
    i.add_argument("--rejected", action="store_true", help="list every grain left out, with its reason")
    i.add_argument("--preset", action="append", choices=list(PRESETS),
                   help="report how well the library supplies this soil's R-S distribution (repeatable)")
    ex = lsub.add_parser("extend", help="add grains aimed at the R-S locations a soil needs but finds empty")
    ex.add_argument("path")
    ex.add_argument("--preset", action="append", choices=list(PRESETS),
                    help="soil to extend for (repeatable; default: every non-disc preset)")
    ex.add_argument("--out", help="write the extended library here (default: replace PATH atomically)")
    ex.add_argument("--per-cell", type=int, default=3, help="clumps wanted at every location the soil needs")
    ex.add_argument("--max-grains", type=int, default=20_000, help="at most this many new grains per soil")
    ex.add_argument("--seed", type=int, default=0)
    pl = lsub.add_parser("plot")
    pl.add_argument("path")
    pl.add_argument("--out", default="out/library")
    lb.set_defaults(func=cmd_library)
    sp = sub.add_parser("specimen", help="draw a virtual specimen from a library")
    sp.add_argument("library", nargs="?", help="clump library (not needed for discs)")
    sp.add_argument("--preset", choices=list(PRESETS))
    sp.add_argument("--D", type=float, help="Rosin-Rammler D (mm)")
    sp.add_argument("--lam", type=float, help="Rosin-Rammler lambda")
    sp.add_argument("--mean", type=float, nargs=2, metavar=("R", "S"))
    sp.add_argument("--cov", type=float, nargs=3, metavar=("RR", "RS", "SS"), default=(0.0193, -0.0019, 0.0293))
    sp.add_argument("--width-mm", dest="width_mm", type=float, default=100.0)
    sp.add_argument("--height-mm", dest="height_mm", type=float, default=48.0)
    sp.add_argument("--porosity", type=float, default=0.2)
    sp.add_argument("--d-cut-mm", dest="d_cut_mm", type=float)
    sp.add_argument("--seed", type=int, default=0)
    sp.add_argument("--out", default="specimen.h5")
    sp.add_argument("--plot")
    sp.add_argument("--from-grains", nargs="+", metavar="PATH",
                    help="measure these grain images/GeoJSON/folders and draw a specimen of that soil")
    sp.add_argument("--pixel-size-mm", type=float, help="size of one pixel of the grain images (mm)")
    sp.add_argument("--psd", choices=["fit", "measured"], default="fit",
                    help="sizes: Rosin-Rammler fitted to the area-weighted curve, or the curve itself")
    sp.add_argument("--shape", choices=["gaussian", "empirical"], default="gaussian",
                    help="(R, S): the fitted 2-D Gaussian, or the measured pairs")
    sp.add_argument("--kind", default="auto", choices=["auto", "image", "mask012", "labels"])
    image_args(sp)
    sp.add_argument("--shear", metavar="DIR", help="run the direct shear test on it (box at --scale) into DIR")
    sp.add_argument("--scale", type=float, default=0.3, help="box scale for --shear")
    sp.add_argument("--state", choices=["dense", "loose"], default="dense", help="for --shear")
    sp.set_defaults(func=cmd_specimen)
    sh = sub.add_parser("shear", help="a 2D DEM direct shear test: rain, consolidate, shear; phi_p and psi_p")
    sh.add_argument("--preset", default="IB", choices=list(PRESETS), help="soil preset (the paper's soils)")
    sh.add_argument("--state", default="dense", choices=["dense", "loose"])
    sh.add_argument("--library", help="clump library (default: the cached default library, built once)")
    sh.add_argument("--scale", type=float, default=0.3, help="box scale (1: the paper's 100 x 48 mm box)")
    sh.add_argument("--sigma-kpa", dest="sigma_kpa", type=float, default=100.0)
    sh.add_argument("--inertial", type=float, default=1e-3, help="target inertial number (sets the velocity)")
    sh.add_argument("--seed", type=int, default=0)
    sh.add_argument("--mass-floor", dest="mass_floor", type=float, default=0.5,
                    help="bodies lighter than a disc of this x d50 weigh as much (0: off)")
    sh.add_argument("--d-cut-mm", dest="d_cut_mm", type=float, help="drop fines below this size")
    sh.add_argument("--small-ar", dest="small_ar", type=float,
                    help="clumps smaller than --small-d50 x d50 keep only the circles reaching this AR")
    sh.add_argument("--small-d50", dest="small_d50", type=float, help="size below which --small-ar applies, in d50 (0.5)")
    sh.add_argument("--disc-rs", dest="disc_rs", type=float,
                    help="grains whose R and S are both at least this become discs of the same area")
    sh.add_argument("--shear-fraction", dest="shear_fraction", type=float, default=0.1,
                    help="shear displacement / box length")
    sh.add_argument("--safety", type=float, help="time step / critical step of pebble contacts")
    sh.add_argument("--wall-safety", dest="wall_safety", type=float, help="... of wall contacts")
    sh.add_argument("--friction-shear", dest="friction_shear", type=float)
    sh.add_argument("--friction-wall", dest="friction_wall", type=float)
    sh.add_argument("--friction-side", dest="friction_side", type=float,
                    help="friction of the four side walls while shearing (default: --friction-wall)")
    sh.add_argument("--friction-consolidate", dest="friction_consolidate", type=float)
    sh.add_argument("--samples", type=int, help="recorder samples over the shear")
    sh.add_argument("--vtk-every", dest="vtk_every", type=int,
                    help="write VTK snapshots (DIR/vtk/shear.pvd, for ParaView) every so many steps")
    sh.add_argument("--checkpoints", type=int, help="checkpoints during the shear (default 10)")
    sh.add_argument("--prep-checkpoint-steps", dest="prep_checkpoint_steps", type=int,
                    help="checkpoint raining and consolidation every so many steps (default 100000; 0: none)")
    sh.add_argument("--threads", type=int, default=None,
                    help="0: all cores (the default; with --resume: the test's own setting)")
    sh.add_argument("--out", required=True)
    sh.add_argument("--resume", action="store_true", help="continue the test in --out from its newest checkpoint")
    sh.add_argument("--force", action="store_true", help="start again even if --out holds a test")
    sh.add_argument("--status", action="store_true",
                    help="where the test in --out stands, from its newest checkpoint, without running it "
                         "(stage, steps, time, time left; provisional phi_p and psi_p while shearing)")
    sh.set_defaults(func=cmd_shear)
    st = sub.add_parser("study", help="the paper's parametric studies (roundness, sphericity, gradation)")
    st.add_argument("which", choices=["paper"], help="which study: the paper's Table 1 soils")
    st.add_argument("--out", required=True, help="study folder (summary, figures, report, one folder per test)")
    st.add_argument("--scale", type=float, default=0.3, help="box scale (1: the paper's 100 x 48 mm)")
    st.add_argument("--seeds", type=int, default=3)
    st.add_argument("--soils", nargs="+", choices=list(PRESETS), help="a subset of the soils")
    st.add_argument("--only", nargs="+", choices=list(PRESETS),
                    help="run (or continue) only these soils' tests this time; the plan, summary and "
                         "report still cover every soil of the study")
    st.add_argument("--library", help="clump library (default: the cached default library, extended)")
    st.add_argument("--resume", action="store_true", help="continue the study in --out")
    st.add_argument("--status", action="store_true",
                    help="where the study in --out stands, running nothing: each test done, failed, "
                         "under way (its stage, provisional phi_p) or not started")
    st.add_argument("--report-only", action="store_true",
                    help="with --resume: run nothing, write the summary, figures and report of the tests done")
    st.add_argument("--inertial", type=float)
    st.add_argument("--mass-floor", type=float)
    st.add_argument("--safety", type=float)
    st.add_argument("--d-cut-mm", type=float)
    st.add_argument("--small-ar", type=float, help="as for shear: small clumps cut to this AR")
    st.add_argument("--small-d50", type=float, help="as for shear: the size below which --small-ar applies, in d50")
    st.add_argument("--disc-rs", type=float, help="as for shear: grains with R and S at least this become discs")
    st.add_argument("--threads", type=int)
    st.set_defaults(func=cmd_study)
    ex = sub.add_parser("export", help="a checkpoint, specimen or library records for LAMMPS, YADE, LIGGGHTS, "
                                       "PFC, CSV/JSON or ParaView (VTK)")
    ex.add_argument("format", choices=EXPORT_FORMATS)
    ex.add_argument("source", help="a DEM checkpoint (.h5: the scene), a specimen (.h5) or a clump library (.h5)")
    ex.add_argument("--out", required=True, help="folder to write into")
    ex.add_argument("--steps", type=int, default=0, help="steps the exported run takes (scene formats)")
    ex.add_argument("--dim", type=int, default=2, choices=[2, 3], help="PFC2D or PFC3D")
    ex.add_argument("--keys", nargs="+", help="library records by key RL_SL_id")
    ex.add_argument("--window", type=float, nargs=4, metavar=("R_MIN", "R_MAX", "S_MIN", "S_MAX"),
                    help="library records in an R-S window")
    ex.add_argument("--max-clumps", dest="max_clumps", type=int, default=10000)
    ex.add_argument("--d-mm", dest="d_mm", type=float, default=1.0, help="size library records are scaled to")
    ex.add_argument("--thickness-mm", dest="thickness_mm", type=float, default=1.0)
    ex.add_argument("--density", type=float, default=2650.0)
    ex.add_argument("--box", type=float, nargs=2, metavar=("L_MM", "H_MM"), help="LIGGGHTS insertion box")
    ex.set_defaults(func=cmd_export)
    d = sub.add_parser("demo", help="the main job on built-in defaults: example grains measured and "
                                     "clumped, a small library, a specimen drawn from it")
    d.add_argument("--out", default="out/demo")
    d.add_argument("--synthetic", type=int, default=600, help="library size of the demo (x2 with targeted)")
    d.add_argument("--quick", action="store_true", help="measure the example grains only")
    d.add_argument("--shear-scale", dest="shear_scale", type=float, default=0.15,
                   help="box scale of the closing direct shear test (0: skip it)")
    d.add_argument("--shear-fraction", dest="shear_fraction", type=float, default=0.1,
                   help="shear displacement / box length of that test")
    d.set_defaults(func=cmd_demo)
    return p
