"""A direct shear test from a preset soil: library → specimen → DirectShear, resumable."""
from __future__ import annotations

import math
import os
from dataclasses import replace

from ..library.default import open_library_for
from ..psd import fractions
from ..soils import check_preset, preset
from ..specimen import make_specimen
from .protocol import DirectShear, ShearConfig, ShearResult, stop_on_signals


def make_shear_specimen(cfg: ShearConfig, lib=None):
    """(specimen, psd) of ``cfg.preset`` for the scaled box at ``cfg.porosity``, seeded."""
    psd, shape, extra = preset(cfg.preset)
    if shape is not None and lib is None:
        raise ValueError(f"preset {cfg.preset} needs a clump library (give one, or use the default)")
    L, H = (v * cfg.scale for v in cfg.box_mm)
    d_cut = cfg.d_cut_mm if cfg.d_cut_mm is not None else extra.get("d_cut_mm")
    spec = make_specimen(lib, psd, shape, vessel_mm=(L, H), porosity=cfg.porosity,
                         thickness_mm=cfg.thickness_mm, seed=cfg.seed, d_cut_mm=d_cut,
                         small_ar=cfg.small_ar,
                         small_d_mm=cfg.small_d50 * float(psd.D50) if cfg.small_ar is not None else 0.0,
                         disc_rs=cfg.disc_rs)
    if spec.N == 0:
        raise ValueError(f"the {L:.3g} x {H:.3g} mm box holds no particle of {cfg.preset} (raise scale)")
    check_box(cfg, psd)
    return spec, psd


class BoxTooSmall(ValueError):
    """The box is too low for the specimen's largest grain (``scale_needed``: the scale that fits)."""

    def __init__(self, msg: str, scale_needed: float):
        super().__init__(msg)
        self.scale_needed = scale_needed


def largest_grain_mm(cfg: ShearConfig, psd=None) -> float:
    """The largest grain (mm) the box of ``cfg`` holds: the size of the coarsest of the sieve
    curve's equal-volume fractions that has a particle in it (the fractions rule of
    ``psd.fractions``; the same for every seed). A larger box holds coarser grains of a wide
    grading: WGLB's largest is 3.98 mm at scale 0.3, 6.03 mm at 0.75."""
    if psd is None:
        psd = preset(cfg.preset)[0]
    extra = preset(cfg.preset)[2]
    d_cut = cfg.d_cut_mm if cfg.d_cut_mm is not None else extra.get("d_cut_mm")
    L, H = (v * cfg.scale for v in cfg.box_mm)
    fr = fractions(psd, L * H * cfg.thickness_mm, cfg.porosity, 200, cfg.thickness_mm, d_cut)
    return float(fr.size_mm[fr.count > 0].max()) if fr.N else 0.0


def smallest_scale(cfg: ShearConfig, psd=None, limit: float = 10.0) -> float | None:
    """The smallest box scale (to 0.01, from cfg.scale up) whose box is at least box_grains x
    its largest grain high; None when none up to ``limit`` is."""
    s = cfg.scale
    while s <= limit:
        c = replace(cfg, scale=s)
        if c.box_mm[1] * s >= cfg.box_grains * largest_grain_mm(c, psd):
            return s
        s = math.ceil(s * 100 + 1e-9) / 100 if s * 100 != int(s * 100) else s + 0.01
    return None


def check_box(cfg: ShearConfig, psd) -> None:
    """Refuse a box lower than ``box_grains`` x its largest grain (BoxTooSmall, naming the
    smallest scale that fits)."""
    if not cfg.box_grains > 0:
        return
    d = largest_grain_mm(cfg, psd)
    H = cfg.box_mm[1] * cfg.scale
    if H < cfg.box_grains * d:
        need = smallest_scale(cfg, psd)
        where = f"shear it at scale >= {need:g}" if need else "no box up to scale 10 fits it"
        raise BoxTooSmall(f"{cfg.preset}: its largest grain ({d:.3g} mm) is more than 1/{cfg.box_grains:g} of the "
                          f"box height ({H:.3g} mm at scale {cfg.scale:g}); {where} (or lower --box-grains, "
                          f"knowing that the box then sets the result)", need)


def run_test(cfg: ShearConfig, out: str | None = None, library=None, resume: bool = False,
             progress: bool | None = None, stages: tuple = ("prepare", "consolidate", "shear"),
             threads: int | None = None, specimen=None) -> DirectShear:
    """Run (or, with ``resume``, continue) a test; ``library``: a path, an open ClumpLibrary or
    None for the default library. Returns the DirectShear (``.result``, ``.curves``). SIGTERM or
    a first Ctrl-C stops it at a chunk's end with a checkpoint (``TestStopped``). ``threads``
    with ``resume``: continue on that many threads (the results do not depend on it). ``specimen``:
    the (specimen, psd) that ``make_shear_specimen(cfg, library)`` gives, when the caller has it
    already (it is not drawn again)."""
    if resume:
        if out is None:
            raise ValueError("resume needs the output folder of the run")
        with stop_on_signals():
            ds = DirectShear.resume(out, progress, threads)
            ds.run()
            return ds
    # the library and the specimen first, outside the signal handling: a library build on first
    # use stops at once on SIGTERM or Ctrl-C (it resumes from its finished chunks), not after it
    check_preset(cfg.preset)
    lib, own = open_library_for([cfg.preset], library, progress)
    try:
        spec, psd = specimen if specimen is not None else make_shear_specimen(cfg, lib)
        lib_info = None if lib is None else {"path": os.path.abspath(lib.path), "clumps": len(lib),
                                             "generator": str(lib.attrs.get("generator", ""))}
    finally:
        if own:
            lib.close()
    with stop_on_signals():
        return _run_test(cfg, out, spec, psd, lib_info, progress, stages)


def _run_test(cfg, out, spec, psd, lib_info, progress, stages) -> DirectShear:
    ds = DirectShear(spec, cfg, out, progress, psd=psd)
    ds.info["library"] = lib_info
    if "prepare" in stages:
        ds.prepare()
    if "consolidate" in stages:
        ds.consolidate()
    if "shear" in stages:
        ds.shear()
    return ds


__all__ = ["make_shear_specimen", "run_test", "ShearResult"]
