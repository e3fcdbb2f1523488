"""A direct shear test from a preset soil: library → specimen → DirectShear, resumable."""
from __future__ import annotations

import os
import sys

from .protocol import DirectShear, ShearConfig, ShearResult, stop_on_signals


def default_library_path() -> str:
    """Where the default library is cached: $CLUMPCORE_CACHE, else $XDG_CACHE_HOME/clumpcore,
    else ~/.cache/clumpcore; the file is library-default.h5."""
    base = os.environ.get("CLUMPCORE_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "clumpcore")
    return os.path.join(base, "library-default.h5")


def extend_for_presets(path, names=None, progress: bool | None = None) -> dict:
    """Extend the library at ``path`` (in place, atomically) with grains aimed at the
    locations each preset soil's shape distribution needs but finds (nearly) empty; presets the
    library was already extended for are skipped, so the result depends only on the list.
    Returns {preset: report of ``ClumpLibrary.extend``}."""
    import json

    from ..library import ClumpLibrary
    from ..specimen import PRESETS, preset

    names = [n for n in PRESETS if not PRESETS[n].get("discs")] if names is None else list(names)
    with ClumpLibrary.open(path) as lib:
        done = {e.get("name") for e in json.loads(lib.attrs["parameters"]).get("extensions", [])}
    out = {}
    for i, name in enumerate(names):
        if name in done:
            continue
        _, shape, _ = preset(name)
        out[name] = ClumpLibrary.extend(path, shape, name=name, seed=1000 + list(PRESETS).index(name),
                                        progress=progress)
    return out


def open_default_library(progress: bool | None = None):
    """The default library (50,000 uniform + 50,000 targeted synthetic grains, seed 0, plus the
    real grains of ../shared/data/grains when present), extended with grains aimed at what the
    paper's soils need (``extend_for_presets``), built on first use (about 10 minutes on 2
    cores; resumable) and cached at ``default_library_path()``."""
    from ..library import ClumpLibrary

    path = default_library_path()
    if not os.path.exists(path):
        from ..cli import default_data_dir

        d = default_data_dir()
        print(f"building the default clump library at {path} (once; about 10 minutes on 2 cores)",
              file=sys.stderr)
        ClumpLibrary.build(path, sources=[d] if d else [], synthetic=50_000, targeted=50_000, seed=0,
                           progress=progress)
    extend_for_presets(path, progress=progress)
    return ClumpLibrary.open(path)


def make_shear_specimen(cfg: ShearConfig, lib=None):
    """(specimen, psd) of ``cfg.preset`` for the scaled box at ``cfg.porosity``, seeded."""
    from ..specimen import make_specimen, preset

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
    return spec, psd


def run_test(cfg: ShearConfig, out: str | None = None, library=None, resume: bool = False,
             progress: bool | None = None, stages: tuple = ("prepare", "consolidate", "shear"),
             threads: int | None = None) -> DirectShear:
    """Run (or, with ``resume``, continue) a test; ``library``: a path, an open ClumpLibrary or
    None for the default library. Returns the DirectShear (``.result``, ``.curves``). SIGTERM or
    a first Ctrl-C stops it at a chunk's end with a checkpoint (``TestStopped``). ``threads``
    with ``resume``: continue on that many threads (the results do not depend on it)."""
    with stop_on_signals():
        return _run_test(cfg, out, library, resume, progress, stages, threads)


def _run_test(cfg, out, library, resume, progress, stages, threads=None) -> DirectShear:
    if resume:
        if out is None:
            raise ValueError("resume needs the output folder of the run")
        ds = DirectShear.resume(out, progress, threads)
        ds.run()
        return ds
    from ..library import ClumpLibrary
    from ..specimen import PRESETS

    if cfg.preset not in PRESETS:
        raise ValueError(f"unknown soil preset {cfg.preset!r}; known: {', '.join(PRESETS)}")
    lib, own = library, False
    if PRESETS[cfg.preset].get("discs"):
        lib = None
    elif isinstance(library, (str, os.PathLike)):
        lib, own = ClumpLibrary.open(library), True
    elif library is None:
        lib, own = open_default_library(progress), True
    try:
        spec, psd = make_shear_specimen(cfg, lib)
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


__all__ = ["default_library_path", "open_default_library", "extend_for_presets", "make_shear_specimen", "run_test",
           "ShearResult"]
