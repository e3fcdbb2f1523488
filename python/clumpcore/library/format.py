"""The clump library file: its format, its records, and writing it from build parts.

Layout (format ``clumpcore-library``, ``format_version`` 1; see DESIGN.md):

- per clump, sorted by (RL, SL, provenance) so that one map location is one contiguous slice:
  ``RL SL id R S d_px area clump_area inertia n_c circle_offset source label bbox``;
  keys are ``"RL_SL_id"`` with id counting from 1 within a location;
- circles of all clumps concatenated (normalised frame, d = 1): ``xy (m, 2)``, ``r (m)``,
  ``is_corner (m)``; clump k owns rows ``circle_offset[k]:circle_offset[k + 1]``. Coordinates
  and radii are stored as 16-bit fixed point with step ``2**-14`` d (attribute ``quantum``):
  6e-5 d, far below the clump's own boundary deviation (~1e-3 d), and it keeps a 100,000-clump
  library under 60 MB; the mass properties are stored in float64 from the exact circles;
- ``map/count`` and ``map/start`` (101 x 101) for O(1) location queries;
- ``rejected``: every grain that was not filed, with its reason.

Builds run chunk by chunk through a ``concurrent.futures``-style executor (a Dask distributed
client works unchanged); each finished chunk is saved next to the target (``<path>.parts/``),
so an interrupted build resumes where it stopped; the HDF5 file is written to a temporary name
and renamed into place, so readers never see a half-written library.
"""
from __future__ import annotations

import datetime as _dt
import json
import math
import re
import warnings
import zipfile
from dataclasses import dataclass

import h5py
import numpy as np

from .._io import atomic_h5, atomic_output, seal_attrs
from .._version import __version__

__all__ = ["FORMAT", "FORMAT_VERSION", "QUANTUM", "PER_CLUMP", "OWN_SHAPE", "key_of", "LibraryClump",
           "save_part", "load_part", "part_of_library", "assemble", "warn_if_older_roundness"]

FORMAT = "clumpcore-library"
FORMAT_VERSION = 1
QUANTUM = 2.0 ** -14   # fixed-point step of stored circle coordinates (units of d)
PER_CLUMP = ("RL", "SL", "id", "R", "S", "d_px", "area", "clump_area", "inertia", "n_c", "label")
OWN_SHAPE = ("R_clump", "S_clump")   # optional columns (0.8.0): the clump's own R and S, NaN where not measured


def key_of(rl: int, sl: int, i: int) -> str:
    return f"{int(rl)}_{int(sl)}_{int(i)}"


@dataclass
class LibraryClump:
    key: str
    R: float
    S: float
    d_px: float
    n_c: int
    circles: np.ndarray       # (n_c, 3) x, y, r in the normalised frame (d = 1)
    is_corner: np.ndarray
    area: float               # grain area (normalised)
    clump_area: float         # exact union area (normalised)
    inertia: float            # polar second moment of the union about its centroid (normalised)
    source: str
    label: int
    R_clump: float = math.nan  # the clump's own R and S, measured at build time (NaN: not measured)
    S_clump: float = math.nan


# ---------------------------------------------------------------------------------------------
# building


ROUNDNESS_CHANGED_IN = (0, 9, 2)
_warned_old: set = set()


def warn_if_older_roundness(path: str, generator) -> None:
    """Warn (once per file) when the library was built by a clumpcore whose R measurement
    differs from this one's: its clumps are filed by the older R, while grains measured now
    are not, so a specimen drawn for them is matched against slightly different R."""
    m = re.fullmatch(r"clumpcore (\d+)\.(\d+)\.(\d+)\S*", str(generator or ""))
    if not m or tuple(int(x) for x in m.groups()) >= ROUNDNESS_CHANGED_IN or path in _warned_old:
        return
    _warned_old.add(path)
    warnings.warn(f"{path}: built by {generator}, whose roundness measurement predates "
                  f"{'.'.join(map(str, ROUNDNESS_CHANGED_IN))} (rounded-wedge corner fits: angular grains now read "
                  f"R about 0.02 lower); rebuild it (delete the file for the default library) so that "
                  f"its R matches grains measured now", stacklevel=3)


def save_part(path, recs, rej, rank: int | None = None):
    """One finished chunk, written atomically; ``rank``: where its clumps file at each location
    relative to other parts (see ``assemble``; default 0)."""
    n = len(recs)
    off = np.zeros(n + 1, np.int64)
    if n:
        off[1:] = np.cumsum([len(r["circles"]) for r in recs])
    arrays = {k: np.array([r[k] for r in recs], float)
              for k in ("R", "S", "d_px", "area", "clump_area", "inertia", "R_clump", "S_clump")}
    arrays["label"] = np.array([r["label"] for r in recs], np.int64)
    arrays["bbox"] = np.array([r["bbox"] for r in recs], float).reshape(n, 4)
    arrays["source"] = np.array([r["source"] for r in recs], dtype=object).astype(str)
    arrays["circles"] = np.concatenate([r["circles"] for r in recs]) if n else np.zeros((0, 3))
    arrays["is_corner"] = np.concatenate([r["is_corner"] for r in recs]) if n else np.zeros(0, bool)
    arrays["offset"] = off
    arrays["rejected"] = np.array([json.dumps(list(x)) for x in rej], dtype=str)
    if rank is not None:
        arrays["rank"] = np.full(n, rank, np.int64)
    with atomic_output(path, ".npz") as tmp, open(tmp, "wb") as f:
        np.savez(f, **arrays)


def load_part(path):
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as e:
        raise ValueError(f"{path}: a finished chunk of the interrupted build is unreadable ({e}); remove it "
                         "and rerun: the build makes it again") from None


def part_of_library(lib) -> dict:
    """Every record of an open library as one build part (arrays as ``save_part`` writes
    them), ranked by its id so re-assembly keeps the keys."""
    f = lib.file
    n = len(lib)
    xy, r, corner, off = lib.load_geometry()
    part = {k: f[k][()].astype(float) for k in ("R", "S", "d_px", "area", "clump_area", "inertia")}
    for k in OWN_SHAPE:
        part[k] = lib.column(k).astype(float)
    part["label"] = f["label"][()].astype(np.int64)
    part["bbox"] = f["bbox"][()].astype(float).reshape(n, 4)
    part["source"] = np.asarray(lib.sources, dtype=object)[f["source"][()]].astype(str)
    part["circles"] = np.column_stack([xy, r])
    part["is_corner"] = corner.astype(bool)
    part["offset"] = np.asarray(off, np.int64)
    part["rejected"] = f["rejected"].asstr()[()].astype(str) if len(f["rejected"]) else np.zeros(0, str)
    part["rank"] = f["id"][()].astype(np.int64)
    return part


def assemble(path, part_paths, pre_rej, gen):
    """Concatenate finished chunks, sort by (RL, SL, provenance), write HDF5 atomically."""
    parts = [load_part(p) for p in part_paths]
    R = np.concatenate([p["R"] for p in parts])
    S = np.concatenate([p["S"] for p in parts])
    src = np.concatenate([p["source"] for p in parts]).astype(str)
    lab = np.concatenate([p["label"] for p in parts])
    # rank keeps clumps of an extended library at their old ids (new ones file after them)
    rank = np.concatenate([p["rank"] if "rank" in p else np.zeros(len(p["R"]), np.int64) for p in parts])
    n_c = np.concatenate([np.diff(p["offset"]) for p in parts])
    circles = np.concatenate([p["circles"] for p in parts]) if parts else np.zeros((0, 3))
    corner = np.concatenate([p["is_corner"] for p in parts])
    off_all = np.concatenate([[0], np.cumsum(n_c)])
    RL = np.rint(100 * R).astype(np.int16)
    SL = np.rint(100 * S).astype(np.int16)
    order = np.lexsort((lab, src, rank, SL, RL))
    # ids count from 1 within each location, in sorted order
    ids = np.zeros(len(order), np.int32)
    count = np.zeros((101, 101), np.int64)
    for j, k in enumerate(order):
        count[RL[k], SL[k]] += 1
        ids[j] = count[RL[k], SL[k]]
    start = np.zeros((101, 101), np.int64)
    flat = count.ravel()
    start.ravel()[:] = np.concatenate([[0], np.cumsum(flat)[:-1]])
    # circles in sorted order
    seg = [circles[off_all[k]:off_all[k + 1]] for k in order]
    segc = [corner[off_all[k]:off_all[k + 1]] for k in order]
    n_sorted = n_c[order]
    off = np.concatenate([[0], np.cumsum(n_sorted)]).astype(np.int64)
    cs = np.concatenate(seg) if seg else np.zeros((0, 3))
    rej = list(pre_rej) + [tuple(json.loads(s)) for p in parts for s in p["rejected"]]
    with atomic_h5(path) as f:
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        f.attrs["generator"] = f"clumpcore {__version__}"
        f.attrs["parameters"] = json.dumps(gen, sort_keys=True)
        # small chunks: reading one clump decompresses a few KB per column, not megabytes
        n_rec, n_circ = len(order), len(cs)
        zc = dict(compression="gzip", compression_opts=4, shuffle=True, fletcher32=True)   # checksummed
        z = dict(zc, chunks=(max(1, min(n_rec, 2048)),))
        zx = dict(zc, chunks=(max(1, min(n_circ, 8192)),))
        if n_rec == 0 or n_circ == 0:   # an empty library (every grain rejected): no chunks
            raise ValueError("no grain could be filed; see the rejected reasons: "
                             + "; ".join(f"{r[0]}#{r[1]}: {r[2]}" for r in rej[:5]))
        cat = lambda name: np.concatenate([p[name] for p in parts])[order]  # noqa: E731
        f.create_dataset("RL", data=RL[order], **z)
        f.create_dataset("SL", data=SL[order], **z)
        f.create_dataset("id", data=ids, **z)
        f.create_dataset("R", data=R[order], **z)
        f.create_dataset("S", data=S[order], **z)
        for name in ("d_px", "area", "clump_area", "inertia"):
            f.create_dataset(name, data=cat(name), **z)
        for name in OWN_SHAPE:   # the clump's own R and S (NaN: not measured; parts before 0.8.0 lack them)
            own = np.concatenate([p[name] if name in p else np.full(len(p["R"]), np.nan) for p in parts])
            f.create_dataset(name, data=own[order], **z)
        f.create_dataset("n_c", data=n_sorted.astype(np.int32), **z)
        f.create_dataset("circle_offset", data=off, compression="gzip", shuffle=True, fletcher32=True,
                         chunks=(max(1, min(n_rec + 1, 2048)),))
        # provenance: a table of distinct sources and an index into it per clump
        names, inv = np.unique(src[order], return_inverse=True)
        f.create_dataset("sources", data=names.astype(object), dtype=h5py.string_dtype())
        f.create_dataset("source", data=inv.astype(np.int32), **z)
        f.create_dataset("label", data=lab[order].astype(np.int64), **z)
        f.create_dataset("bbox", data=np.concatenate([p["bbox"] for p in parts])[order].reshape(-1, 4),
                         compression="gzip", fletcher32=True, chunks=(max(1, min(n_rec, 2048)), 4))
        if len(cs) and np.abs(cs).max() >= 32767 * QUANTUM:
            raise ValueError("a clump reaches beyond 2 d from its centroid; cannot store it")
        f.create_dataset("xy", data=np.rint(cs[:, :2] / QUANTUM).astype(np.int16).reshape(-1, 2),
                         compression="gzip", shuffle=True, fletcher32=True, chunks=(max(1, min(n_circ, 8192)), 2))
        f.create_dataset("r", data=np.rint(cs[:, 2] / QUANTUM).astype(np.int16), **zx)
        f["xy"].attrs["quantum"] = QUANTUM
        f["r"].attrs["quantum"] = QUANTUM
        f.create_dataset("is_corner", data=(np.concatenate(segc) if segc else np.zeros(0, bool)), **zx)
        # read at every open: uncompressed, one checksummed chunk each
        f.create_dataset("map/count", data=count.astype(np.int32), chunks=(101, 101), fletcher32=True)
        f.create_dataset("map/start", data=start, chunks=(101, 101), fletcher32=True)
        f.create_dataset("rejected", data=np.array([json.dumps(list(map(str, r))) for r in rej], dtype=object),
                         dtype=h5py.string_dtype())
        seal_attrs(f)
