"""A direct shear test from a preset soil: library → specimen → DirectShear, resumable."""
from __future__ import annotations

import math
import os

import numpy as np

from ..library.default import open_library_for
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


def largest_grain_mm(psd, k: int = 200) -> float:
    """The soil's largest grain (mm): the size of the top one of the ``k`` equal-volume fractions
    its sieve curve is cut into (``psd.fractions``), whatever the box; a small box may hold none
    of that fraction, a larger one does."""
    return float(np.asarray(psd.size_at(np.array([1 - 0.5 / k])), float)[0])


def check_box(cfg: ShearConfig, psd) -> None:
    """Refuse a box lower than ``box_grains`` x the soil's largest grain (BoxTooSmall, naming the
    scale that fits)."""
    if not cfg.box_grains > 0:
        return
    d = largest_grain_mm(psd)
    H = cfg.box_mm[1] * cfg.scale
    if H < cfg.box_grains * d:
        need = cfg.box_grains * d / cfg.box_mm[1]
        raise BoxTooSmall(f"{cfg.preset}: its largest grain ({d:.3g} mm, the top of its sieve curve) is more than "
                          f"1/{cfg.box_grains:g} of the box height ({H:.3g} mm at scale {cfg.scale:g}); shear it at "
                          f"scale >= {math.ceil(need * 1000) / 1000:g} (or lower --box-grains, knowing that the box "
                          f"then sets the result)", need)


def run_test(cfg: ShearConfig, out: str | None = None, library=None, resume: bool = False,
             progress: bool | None = None, stages: tuple = ("prepare", "consolidate", "shear"),
             threads: int | None = None, specimen=None) -> DirectShear:
    """Run (or, with ``resume``, continue) a test; ``library``: a path, an open ClumpLibrary or
    None for the default library. Returns the DirectShear (``.result``, ``.curves``). SIGTERM or
    a first Ctrl-C stops it at a chunk's end with a checkpoint (``TestStopped``). ``threads``
    with ``resume``: continue on that many threads (the results do not depend on it). ``specimen``:
    the (specimen, psd) that ``make_shear_specimen(cfg, library)`` gives, when the caller has it
    already (it is not drawn again)."""
    with stop_on_signals():
        return _run_test(cfg, out, library, resume, progress, stages, threads, specimen)


def _run_test(cfg, out, library, resume, progress, stages, threads=None, specimen=None) -> DirectShear:
    if resume:
        if out is None:
            raise ValueError("resume needs the output folder of the run")
        ds = DirectShear.resume(out, progress, threads)
        ds.run()
        return ds
    check_preset(cfg.preset)
    lib, own = open_library_for([cfg.preset], library, progress)
    try:
        spec, psd = specimen if specimen is not None else make_shear_specimen(cfg, lib)
        lib_info = None if lib is None else {"path": os.path.abspath(lib.path), "clumps": len(lib),
                                             "generator": str(lib.attrs.get("generator", ""))}
    finally:
        if own:
            lib.close()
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
