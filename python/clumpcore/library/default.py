"""The default library: where it is cached, where the real grains it mixes in are found, and
building, extending and opening it on first use."""
from __future__ import annotations

import json
import os
import sys

from ..soils import PRESETS, is_discs, preset
from .store import ClumpLibrary

__all__ = ["default_data_dir", "default_library_path", "extend_for_presets", "open_default_library",
           "open_library_for"]


def default_data_dir():
    """../shared/data/grains beside the checkout, when present (the real grains)."""
    here = os.path.dirname(os.path.abspath(__file__))
    for up in (4, 5):
        d = os.path.join(here, *[".."] * up, "shared", "data", "grains")
        if os.path.isdir(d):
            return os.path.normpath(d)
    return None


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
    names = [n for n in PRESETS if not PRESETS[n].get("discs")] if names is None else list(names)
    with ClumpLibrary.open(path) as lib:
        done = {e.get("name") for e in json.loads(lib.attrs["parameters"]).get("extensions", [])}
    out = {}
    for name in names:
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
    path = default_library_path()
    if not os.path.exists(path):
        d = default_data_dir()
        print(f"building the default clump library at {path} (once; about 10 minutes on 2 cores)",
              file=sys.stderr)
        ClumpLibrary.build(path, sources=[d] if d else [], synthetic=50_000, targeted=50_000, seed=0,
                           progress=progress)
    extend_for_presets(path, progress=progress)
    return ClumpLibrary.open(path)


def open_library_for(soils, library=None, progress: bool | None = None):
    """(library or None, whether the caller owns it and must close it) for running ``soils``:
    None when every soil is of discs; ``library`` opened when a path, used as it is when an open
    ClumpLibrary, and the default library when None. The one place this choice is made."""
    if all(is_discs(s) for s in soils):
        return None, False
    if isinstance(library, (str, os.PathLike)):
        return ClumpLibrary.open(library), True
    if library is None:
        return open_default_library(progress), True
    return library, False
