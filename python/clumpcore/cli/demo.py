"""``clumpcore demo``: the main job on built-in defaults."""
from __future__ import annotations

import os
import shutil
import warnings

import numpy as np

from .. import dem
from ..clump import make_clump
from ..image import grains_from_mask
from ..library import ClumpLibrary
from ..plots import (
    plot_clump,
    plot_library_map,
    plot_measurement,
    plot_specimen,
    plot_world,
)
from ..shape import measure
from ..shear import ShearConfig, run_test
from ..specimen import compare, make_specimen, preset
from ..synthetic import example_grains, rasterize
from .common import check_output_dir, write_csv_atomic


def cmd_demo(a) -> int:
    """The pipeline on built-in defaults: analytic example grains measured (against their exact
    values) and clumped, a small synthetic library built, an IB specimen drawn from it, and its
    largest clumps settled in a box by the DEM engine."""
    check_output_dir(a.out, "--out")
    os.makedirs(a.out, exist_ok=True)
    rows = []
    for i, (shape, dpx) in enumerate(example_grains()):
        img = rasterize(shape, dpx)
        g = grains_from_mask(img > 0, source=f"example:{shape.name}").grains[0]
        g.label = i
        m = measure(g)
        plot_measurement(m, g.outline, os.path.join(a.out, f"example_{i:02d}.png"),
                         title=f"{shape.name}: R={m.R:.3f} (exact {shape.R:.3f}), S={m.S:.3f}")
        row = m.row()
        row.update(shape=shape.name, diameter_px=dpx, R_exact=shape.R)
        rows.append(row)
        print(f"{shape.name:26s} d={dpx:4d}px  R={m.R:.3f} exact={shape.R:.3f}  S={m.S:.3f}  "
              f"corners={m.n_corners}")
    write_csv_atomic(os.path.join(a.out, "examples.csv"), rows)
    print(f"wrote {len(rows)} rows to {os.path.join(a.out, 'examples.csv')} and pictures to {a.out}/")
    if a.quick:
        return 0

    # the rest of the pipeline on built-in defaults: clumps, a small library, a specimen

    for i, (shape, dpx) in enumerate(example_grains()[:4]):
        g = grains_from_mask(rasterize(shape, dpx) > 0).grains[0]
        c = make_clump(g)
        plot_clump(c, os.path.join(a.out, f"clump_{i:02d}.png"), g.outline)
        print(f"clump of {shape.name:22s}: {c.n_c:3d} circles ({c.n_corner} corner), AR {c.ar:.3f}, "
              f"R {c.R_grain:.2f} -> {c.R:.2f}, S {c.S_grain:.2f} -> {c.S:.2f}")
    lib_path = os.path.join(a.out, "demo_library.h5")
    lib = ClumpLibrary.build(lib_path, synthetic=a.synthetic, targeted=a.synthetic, seed=0)
    plot_library_map(lib, os.path.join(a.out, "library_map.png"))
    print(f"library: {len(lib)} clumps in {lib_path} ({100 * lib.coverage():.1f} % of the R-S map)")
    psd, shp, _ = preset("IB")

    # the demo library is small on purpose: its sparseness is reported below, not warned about
    warnings.filterwarnings("ignore", message="the library is sparse")
    spec = make_specimen(lib, psd, shp, vessel_mm=(40, 20), porosity=0.2, seed=0)
    spec.save(os.path.join(a.out, "demo_specimen.h5"))
    ks = compare(spec, psd, shp)
    plot_specimen(spec, psd, shp, os.path.join(a.out, "specimen.png"), ks,
                  title=f"IB sand, 40 x 20 mm vessel: {spec.N} particles")
    print(f"specimen: IB sand in a 40 x 20 mm vessel, {spec.N} particles; KS size {ks['ks_size_by_volume']:.3f}, "
          f"R {ks['ks_R_by_number']:.3f}, S {ks['ks_S_by_number']:.3f} (small library: "
          f"{100 * spec.info['empty_mass']:.0f} % of the R-S target moved {spec.info['mean_shift']:.3f} on average)")
    lib.close()

    # DEM: the specimen's 80 largest clumps settled under gravity in a box

    big = np.argsort(-spec.d, kind="stable")[:80]
    width = 12 * float(spec.d[big].max()) * 1e-3
    w = dem.World()
    w.set_material("particle", friction=0.3)
    w.set_material("wall", friction=0.3)
    w.add_specimen(spec, width, select=big, seed=0)
    w.add_box(width, float(w.positions[:, 1].max()) + float(spec.d.max()) * 1e-3)
    steps = dem.pack(w, ratio=1e-4)
    weight = float(w.masses.sum()) * 9.81
    plot_world(w, os.path.join(a.out, "dem_packed.png"))
    print(f"dem: {w.n_bodies} clumps ({w.n_pebbles} pebbles) packed in {steps} steps of {w.dt:.3g} s; "
          f"{w.contacts()} contacts, Z = {w.coordination():.2f}; wall reactions / weight = "
          f"{-float(w.wall_forces()[:, 1].sum()) / weight:.5f}")
    if a.shear_scale <= 0:
        return 0

    # a small direct shear test of IB sand (dense) drawn from the demo library

    # a teaching box, lower than 6 of IB's largest grains (box_grains): said so in the output
    cfg = ShearConfig(preset="IB", state="dense", scale=a.shear_scale, shear_fraction=a.shear_fraction, seed=0,
                      box_grains=0.0)
    shear_out = os.path.join(a.out, "shear")
    if os.path.isdir(os.path.join(shear_out, "checkpoints")):
        shutil.rmtree(os.path.join(shear_out, "checkpoints"))
    ds = run_test(cfg, out=shear_out, library=lib_path)
    r = ds.result
    mob = "n/a" if r.phi_band_mob is None else f"{r.phi_band_mob:.1f} deg"
    low = cfg.box[1] * 1e3 / max(r.extra.get("largest_grain_mm") or 1e-9, 1e-9)
    print(f"direct shear: IB dense in a {cfg.box[0] * 1e3:.0f} x {cfg.box[1] * 1e3:.1f} mm box, {r.N} clumps, "
          f"n = {r.n_consolidated:.3f} at {cfg.sigma_kpa:g} kPa; the soil's friction (the stress about the split, "
          f"clear of the side walls, mobilised over ux {cfg.mob_window[0] * 100:g}-{cfg.mob_window[1] * 100:g} % of "
          f"the box) {mob}; the paper's "
          f"phi_p = atan(T/P) {r.phi_p:.1f} deg (T: the upper half's load, P: the cap's; the side walls' friction "
          f"is in it); psi_p = {r.psi_p:.1f} deg (I = {r.inertial_reached:.2g}; "
          f"{sum(r.wall_s.values()):.0f} s); {shear_out}/shear_curves.png")
    if low < 6:
        print(f"note: this teaching box is {low:.1f} largest grains high, under the 6 that a test to be trusted "
              f"needs (box_grains); `clumpcore shear` refuses such a box")
    return 0
