"""``clumpcore specimen``: a virtual specimen from a library (and, with --shear, its direct shear test)."""
from __future__ import annotations

import json
import os
import sys

from ..library import ClumpLibrary, open_default_library
from ..plots import (
    plot_specimen,
)
from ..psd import RosinRammler
from ..sampling import ShapeDistribution
from ..shear import DirectShear, ShearConfig
from ..specimen import compare, from_grains, make_specimen, preset
from .common import check_output_dir, check_output_file


def cmd_specimen(a) -> int:
    psd, shape, extra = preset(a.preset) if a.preset else (None, None, {})
    soil = None
    if a.from_grains:
        if a.preset or a.D is not None or a.lam is not None or a.mean is not None:
            raise ValueError("--from-grains makes the size and shape distributions: leave out --preset, "
                             "--D, --lam and --mean")
        if a.pixel_size_mm is None:
            raise ValueError("--from-grains needs --pixel-size-mm (the size of one pixel in mm)")
        soil = from_grains(a.from_grains, a.pixel_size_mm, psd=a.psd, shape=a.shape, kind=a.kind,
                           edge_margin=a.edge_margin, pattern=a.glob)
        psd, shape = soil.psd, soil.shape
        print(json.dumps({"from_grains": soil.report}, default=float), file=sys.stderr)
    elif a.shear:
        raise ValueError("--shear runs on a specimen made --from-grains (for the presets use `clumpcore shear`)")
    if a.D is not None or a.lam is not None:
        if a.D is None or a.lam is None:
            raise ValueError("give both --D and --lam (or a --preset)")
        psd = RosinRammler(a.D, a.lam)
    if psd is None:
        raise ValueError("give a --preset, --D and --lam, or --from-grains for the size distribution")
    if a.mean is not None:
        shape = ShapeDistribution(tuple(a.mean), ((a.cov[0], a.cov[1]), (a.cov[1], a.cov[2])))
    if a.shear:
        return _shear_from_grains(a, soil)
    if shape is not None and a.library is None:
        raise ValueError("a specimen of clumps needs a library: give its path")
    check_output_file(a.out, "--out")
    if a.plot:
        check_output_file(a.plot, "--plot")           # before anything is written
    lib = ClumpLibrary.open(a.library) if shape is not None else None
    spec = make_specimen(lib, psd, shape, vessel_mm=(a.width_mm, a.height_mm), porosity=a.porosity,
                         seed=a.seed, d_cut_mm=a.d_cut_mm if a.d_cut_mm is not None else extra.get("d_cut_mm"))
    spec.save(a.out)
    ks = compare(spec, psd, shape)
    if a.plot:
        plot_specimen(spec, psd, shape, a.plot, ks)
    print(json.dumps({"out": a.out, "N": spec.N, **ks,
                      **{k: v for k, v in spec.info.items() if k in ("empty_mass", "empty_policy", "dropped_fines_fraction")}}))
    return 0


def _shear_from_grains(a, soil) -> int:
    """Direct shear on a specimen drawn for the (scaled) box from a soil measured on images."""
    check_output_dir(a.shear, "--shear")
    cfg = ShearConfig(preset="from-grains", state=a.state, scale=a.scale, seed=a.seed, porosity=a.porosity)
    L, H = (v * cfg.scale for v in cfg.box_mm)
    lib = ClumpLibrary.open(a.library) if a.library else open_default_library()
    with lib:
        spec = make_specimen(lib, soil.psd, soil.shape, vessel_mm=(L, H), porosity=cfg.porosity,
                             seed=cfg.seed, d_cut_mm=a.d_cut_mm)
    if spec.N == 0:
        raise ValueError(f"the {L:.3g} x {H:.3g} mm box holds no particle of these grains (raise --scale, "
                         "or check --pixel-size-mm)")
    spec.info["from_grains"] = soil.report
    os.makedirs(a.shear, exist_ok=True)
    spec.save(os.path.join(a.shear, "specimen.h5"))
    ds = DirectShear(spec, cfg, a.shear, psd=soil.psd)
    ds.run()
    r = ds.result
    print(json.dumps({"out": a.shear, "N": spec.N, **compare(spec, soil.psd, soil.shape),
                      **r.summary(),
                      "wall_s": {k: round(v, 1) for k, v in r.wall_s.items()}}))
    return 0
