"""A clump library opened for reading: the map, the per-clump columns, location queries, records."""
from __future__ import annotations

import json
import math
import os

import h5py
import numpy as np

from .._io import check_attrs, open_h5
from ..clump import DEFAULT_AR, DEFAULT_R_TOL, DEFAULT_S_TOL
from ..image import EDGE_MARGIN
from .build import BuildLock, build_library, extend_library
from .format import (
    FORMAT,
    FORMAT_VERSION,
    OWN_SHAPE,
    PER_CLUMP,
    QUANTUM,
    LibraryClump,
    key_of,
    part_of_library,
    warn_if_older_roundness,
)


class ClumpLibrary:
    """A clump library file opened for reading (see :meth:`build` to make one)."""

    # ---------------------------------------------------------------- build
    @classmethod
    def build(cls, path, sources=(), synthetic: int = 0, seed: int = 0, ar: float = DEFAULT_AR,
              executor=None, chunk: int = 64, progress=None, min_area: float = 2000,
              diameter_px: int = 112, roundness=None, targeted: int = 0, kind: str = "auto",
              shape_check: str = "record", edge_margin: int = EDGE_MARGIN, pattern: str | None = None,
              min_d_px: float | None = None, _stop_after: int | None = None):
        """Build a library at ``path`` from real grain files/folders ``sources`` plus
        ``synthetic`` random grains (reproducible from ``seed``).

        ``executor``: a ``concurrent.futures``-style executor (``submit`` returning futures
        with ``result()``); default: a process pool on all cores. Finished chunks are kept in
        ``<path>.parts/`` until the library is complete, so rerunning an interrupted build
        continues where it stopped and gives the same file.

        ``targeted``: that many more synthetic grains aimed at the least filled map locations
        of R 0.1-0.9, S 0.2-1.0 after the first pass (their measured R and S still decide
        where they are filed).

        ``min_area``: real grains smaller than this many pixels (default 2000, d ~ 50 px) are
        not filed: below that the roundness of a raster grain is unreliable (bench/RESULTS.md,
        accuracy against size). ``kind``, ``edge_margin`` (clearance from the image edge or a
        mask's frame; nearer grains are cut) and ``pattern`` (file names in folders): how images
        are read (see ``read_grains``). Every grain
        left out is listed with its reason in the library (``rejected()``). ``shape_check``:
        "record" (default) measures every clump's own R and S and files them with it
        (``R_clump``, ``S_clump``; ``shape_misses()`` lists the clumps that miss their grain's
        by more than the shape guard's tolerance); "reject" runs ``make_clump``'s shape guard
        (its retries) and leaves out the clumps that still miss, with the reason; "off" files
        the clump maker's clumps unmeasured (the fastest; bench/RESULTS.md has the costs).
        Clumps stopped by the circle cap short of the target area ratio are always left out.
        ``min_d_px`` (default ``shape.R_MIN_D_PX``, 150 px): real grains smaller across than
        this are left out, their R unreliable (it reads high as small corners stop being
        resolved); 0 files them. Synthetic grains are clean rasters, accurate at their size."""
        done = build_library(path, sources, synthetic, seed, ar, executor, chunk, progress, min_area, diameter_px,
                             roundness, targeted, kind, shape_check, edge_margin, pattern, min_d_px, _stop_after)
        return cls.open(path) if done else None

    @classmethod
    def extend(cls, path, shape, out=None, per_cell: int = 3, min_weight: float = 1e-4,
               rounds: int = 3, max_grains: int = 20_000, seed: int = 0, executor=None,
               progress=None, name: str | None = None) -> dict:
        """Add synthetic grains aimed at the locations a target shape distribution ``shape``
        needs but the library at ``path`` leaves (nearly) empty: every (RL, SL) cell holding
        probability >= ``min_weight`` and fewer than ``per_cell`` clumps gets grains aimed at it
        (the recipe inverts S for the rounding, see ``synthetic.aimed_specs``), in up to
        ``rounds`` passes, since where a grain is filed is decided by its measured R and S. The
        grains are made with the library's own measurement and clump settings. Existing clumps
        keep their keys (new ones file after them). Writes ``out`` (default: ``path``, replaced
        atomically) and returns what the target's supply was before and after."""
        path = os.fspath(path)
        out = path if out is None else os.fspath(out)
        if per_cell < 1 or rounds < 1 or max_grains < 1:
            raise ValueError("per_cell, rounds and max_grains must be >= 1")
        lock = BuildLock(out)
        try:
            with cls.open(path) as lib:
                state = json.loads(lib.attrs["parameters"]), lib.counts(), part_of_library(lib)
            return extend_library(state, path, shape, out, per_cell, min_weight, rounds, max_grains, seed, executor,
                                  progress, name)
        finally:
            lock.release()

    # ---------------------------------------------------------------- read

    # ---------------------------------------------------------------- read
    def __init__(self, path, f):
        # opening reads only the two 101 x 101 maps; per-clump columns load on first use, so
        # open + one location query stays well under a millisecond at 100,000 clumps
        self.path, self._f = path, f
        self._count = f["map/count"][()]
        self._start = f["map/start"][()]
        self._cache = {}

    @property
    def attrs(self) -> dict:
        """Root attributes: format, format_version, created, generator, parameters (JSON)."""
        return dict(self._f.attrs)

    def column(self, name):
        """One per-clump column (RL, SL, id, R, S, d_px, area, clump_area, inertia, n_c, ...),
        read on first use and kept."""
        if name not in self._cache:
            if name in OWN_SHAPE and name not in self._f:    # a library written before 0.8.0
                self._cache[name] = np.full(len(self), np.nan)
            else:
                self._cache[name] = self._f[name][()]
        return self._cache[name]

    RL = property(lambda self: self.column("RL"))
    SL = property(lambda self: self.column("SL"))
    id = property(lambda self: self.column("id"))
    R = property(lambda self: self.column("R"))
    S = property(lambda self: self.column("S"))
    n_c = property(lambda self: self.column("n_c"))
    offset = property(lambda self: self.column("circle_offset"))

    @property
    def file(self):
        """The open h5py.File (read-only)."""
        return self._f

    @property
    def sources(self) -> list:
        """The distinct provenance strings of the records."""
        return self._sources

    @property
    def _sources(self):
        if "sources" not in self._cache:
            self._cache["sources"] = list(self._f["sources"].asstr()[()])
        return self._cache["sources"]

    @classmethod
    def open(cls, path, verify: bool = True):
        """Open a library read-only; a wrong, truncated or corrupt file is a clear ValueError.
        ``verify``: check every record against the map (about 20 ms at 100,000 clumps, see
        ``_validate``); False checks the map alone (open + one query stays under a millisecond),
        and ``get`` still refuses a record that is not the one its key names."""
        path = os.fspath(path)
        f = open_h5(path, "library")
        try:
            fmt = f.attrs.get("format")
            if fmt != FORMAT:
                raise ValueError(f"{path}: not a clumpcore library (format attribute {fmt!r})")
            try:
                ver = int(f.attrs.get("format_version", -1))
            except (TypeError, ValueError):
                raise ValueError(f"{path}: library format_version {f.attrs.get('format_version')!r} is not a "
                                 f"version number (this clumpcore reads version {FORMAT_VERSION})") from None
            if ver != FORMAT_VERSION:
                raise ValueError(f"{path}: library format_version {ver} is not supported "
                                 f"(this clumpcore reads version {FORMAT_VERSION})")
            check_attrs(f, path, "library", data=verify)
            have = set(f.keys()) | {f"map/{k}" for k in (f["map"].keys() if "map" in f else ())}
            for name in PER_CLUMP + ("circle_offset", "xy", "r", "is_corner", "map/count", "map/start", "source", "sources"):
                if name not in have:
                    raise ValueError(f"{path}: library is missing dataset {name!r} (corrupt file)")
            lib = cls(path, f)
        except ValueError as e:
            f.close()
            if str(e).startswith(path):
                raise
            raise ValueError(f"{path}: corrupt library ({e})") from None     # h5py's own
        except (OSError, KeyError, RuntimeError, AttributeError, TypeError) as e:
            f.close()
            raise ValueError(f"{path}: corrupt library (a dataset fails to read or fails its checksum: {e})") from None
        try:
            lib._validate_map() if not verify else lib._validate()
        except ValueError as e:
            f.close()
            raise ValueError(f"{path}: corrupt library: {e}") from None
        except (OSError, KeyError, RuntimeError, AttributeError, TypeError) as e:      # a Fletcher-32 checksum mismatch lands here
            f.close()
            raise ValueError(f"{path}: corrupt library (a dataset fails to read: {e})") from None
        warn_if_older_roundness(path, f.attrs.get("generator"))
        return lib

    def _validate_map(self) -> None:
        """The map alone (already in memory): shapes, counts >= 0, start = running sum of the
        counts, and as many records as the counts say."""
        cnt, st = self._count, self._start
        for name, a in (("map/count", cnt), ("map/start", st)):
            if a.shape != (101, 101) or a.dtype.kind not in "iu":
                raise ValueError(f"{name} must be a 101 x 101 integer table, got {a.dtype} {a.shape}")
        if (cnt < 0).any():
            raise ValueError("map/count has negative entries")
        flat = cnt.ravel().astype(np.int64)
        run = np.concatenate([[0], np.cumsum(flat)[:-1]])
        if not np.array_equal(st.ravel(), run):
            k = int(np.argmax(st.ravel() != run))
            raise ValueError(f"map/start at ({k // 101}, {k % 101}) is not the running sum of map/count")
        if self._f["RL"].shape != (int(flat.sum()),):
            raise ValueError(f"the map counts {int(flat.sum())} clumps but the file holds {self._f['RL'].shape}")

    def _validate(self) -> None:
        """The structure every reader relies on: the map's start is the running sum of its
        counts, the records sit in the map's order (RL, SL of each record match its location, ids
        count 1.. at each location), per-clump tables have one row per record, circle offsets
        rise from 0 to the circle count with at least one circle each, circles are stored as
        int16 fixed point. About 20 ms at 100,000 clumps; radii are checked as circles are read."""
        self._validate_map()
        f = self._f
        cnt, st = self._count, self._start
        flat = cnt.ravel().astype(np.int64)
        n = int(flat.sum())
        for name in PER_CLUMP + ("source",):
            if f[name].shape != (n,):
                raise ValueError(f"{name} has {f[name].shape[0] if f[name].shape else 0} rows for the map's {n} clumps")
        for name in OWN_SHAPE:
            if name in f and (f[name].shape != (n,) or f[name].dtype.kind != "f"):
                raise ValueError(f"{name} must be {n} floats, got {f[name].dtype} {f[name].shape}")
        if f["bbox"].shape != (n, 4):
            raise ValueError(f"bbox has shape {f['bbox'].shape}, expected ({n}, 4)")
        # every dataset read once, so a chunk failing its checksum is refused here, not at get()
        # (the per-clump columns are kept; circles and the rest are read and dropped)
        for name in f:
            if isinstance(f[name], h5py.Dataset) and name not in self._cache:
                f[name][()]
        loc = np.repeat(np.arange(101 * 101), flat)
        RL, SL, ids = self.column("RL"), self.column("SL"), self.column("id")
        bad = np.nonzero((RL != loc // 101) | (SL != loc % 101))[0]
        if len(bad):
            k = int(bad[0])
            raise ValueError(f"record {k} (RL {RL[k]}, SL {SL[k]}) is filed at ({loc[k] // 101}, {loc[k] % 101})")
        want = np.arange(n) - np.repeat(st.ravel(), flat) + 1
        if not np.array_equal(ids, want):
            k = int(np.argmax(ids != want))
            raise ValueError(f"record {k}: id {ids[k]} where {want[k]} belongs (ids must count 1.. per location)")
        off, n_c = self.column("circle_offset"), self.column("n_c")
        m = f["r"].shape[0]
        if off.shape != (n + 1,) or (n and (off[0] != 0 or off[-1] != m)):
            raise ValueError(f"circle_offset must run from 0 to the {m} circles over {n + 1} entries")
        if n and (np.diff(off) < 1).any():
            raise ValueError(f"circle_offset does not rise at record {int(np.argmax(np.diff(off) < 1))}")
        if not np.array_equal(np.diff(off), n_c):
            raise ValueError("n_c does not match circle_offset")
        for name, shape in (("xy", (m, 2)), ("r", (m,)), ("is_corner", (m,))):
            if f[name].shape != shape:
                raise ValueError(f"{name} has shape {f[name].shape}, expected {shape}")
        for name in ("xy", "r"):
            if f[name].dtype != np.int16 or float(f[name].attrs.get("quantum", -1)) != QUANTUM:
                raise ValueError(f"{name} must be int16 fixed point with quantum 2^-14, got {f[name].dtype}")
        if self._sources and len(self._sources) and n:
            src = self.column("source")
            if src.min() < 0 or src.max() >= len(self._sources):
                raise ValueError("source index outside the table of sources")
        # the values themselves: R and S are what their levels say (a swapped or damaged column is
        # caught), sizes and areas positive, the build parameters a JSON table
        R, S = self.column("R"), self.column("S")
        for name, v, lv in (("R", R, RL), ("S", S, SL)):
            bad = np.flatnonzero(~np.isfinite(v) | (v < 0) | (v > 1) | (np.rint(100 * v) != lv))
            if len(bad):
                k = int(bad[0])
                raise ValueError(f"record {k}: {name} = {float(v[k])!r} does not belong at level {int(lv[k])} "
                                 f"({len(bad)} records so; {name} must lie in [0, 1] with level round(100 {name}))")
        for name in ("d_px", "area", "clump_area", "inertia"):
            v = self.column(name)
            bad = np.flatnonzero(~np.isfinite(v) | (v <= 0))
            if len(bad):
                raise ValueError(f"record {int(bad[0])}: {name} = {float(v[bad[0]])!r} must be finite and > 0 "
                                 f"({len(bad)} records so)")
        try:
            par = json.loads(f.attrs.get("parameters", "{}"))
        except (TypeError, ValueError, RecursionError):
            par = None
        if not isinstance(par, dict):
            raise ValueError("the build parameters (attribute 'parameters') are not a JSON table")

    def close(self):
        self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __len__(self):
        return int(self._f["RL"].shape[0])

    def keys(self):
        return [key_of(a, b, c) for a, b, c in zip(self.RL, self.SL, self.id)]

    def counts(self) -> np.ndarray:
        """(101, 101) number of clumps per (RL, SL)."""
        return self._count.copy()

    def first_record(self, rl, sl):
        """Record index of the first clump stored at each (rl, sl) (array-friendly)."""
        return self._start[rl, sl]

    def _slice(self, rl, sl):
        if not (0 <= rl <= 100 and 0 <= sl <= 100):
            raise ValueError(f"map location ({rl}, {sl}) is outside 0..100")
        s = int(self._start[rl, sl])
        return s, s + int(self._count[rl, sl])

    def index(self, key: str) -> int:
        try:
            rl, sl, i = (int(v) for v in key.split("_"))
        except ValueError:
            raise ValueError(f"bad library key {key!r}: expected 'RL_SL_id'") from None
        a, b = self._slice(rl, sl)
        if not 1 <= i <= b - a:
            raise KeyError(f"no clump {key!r} in {self.path}")
        return a + i - 1

    def record(self, k: int) -> LibraryClump:
        try:
            return self._record(k)
        except (OSError, KeyError, RuntimeError, AttributeError, TypeError) as e:     # a chunk failing its checksum, read after open
            raise ValueError(f"{self.path}: corrupt library: record {k} cannot be read ({e})") from None

    def _record(self, k: int) -> LibraryClump:
        f = self._f
        a, b = (int(v) for v in f["circle_offset"][k:k + 2])
        xy = f["xy"][a:b] * QUANTUM
        r = f["r"][a:b] * QUANTUM
        if not (r > 0).all():
            raise ValueError(f"{self.path}: corrupt library: clump {k} has a radius <= 0")
        src = self._sources[int(f["source"][k])]
        return LibraryClump(key=key_of(f["RL"][k], f["SL"][k], f["id"][k]), R=float(f["R"][k]), S=float(f["S"][k]),
                            d_px=float(f["d_px"][k]), n_c=b - a, circles=np.column_stack([xy, r]),
                            is_corner=f["is_corner"][a:b].astype(bool), area=float(f["area"][k]),
                            clump_area=float(f["clump_area"][k]), inertia=float(f["inertia"][k]),
                            source=src, label=int(f["label"][k]),
                            R_clump=float(f["R_clump"][k]) if "R_clump" in f else math.nan,
                            S_clump=float(f["S_clump"][k]) if "S_clump" in f else math.nan)

    def get(self, key: str) -> LibraryClump:
        c = self.record(self.index(key))
        if c.key != key:
            raise ValueError(f"{self.path}: corrupt library: the record filed under {key!r} says it is {c.key!r}")
        return c

    def at(self, rl: int, sl: int) -> list:
        """Keys stored at one map location (O(1) lookup)."""
        a, b = self._slice(int(rl), int(sl))
        return [key_of(rl, sl, i) for i in range(1, b - a + 1)]

    def rect(self, r_min, r_max, s_min, s_max) -> np.ndarray:
        """Record indices with r_min <= R <= r_max and s_min <= S <= s_max."""
        return np.nonzero((self.R >= r_min) & (self.R <= r_max) & (self.S >= s_min) & (self.S <= s_max))[0]

    def nearest(self, rl: int, sl: int) -> tuple:
        """Nearest occupied map location to (rl, sl) (Euclidean in index units)."""
        occ = np.argwhere(self._count > 0)
        if not len(occ):
            raise ValueError(f"{self.path}: library is empty")
        d = ((occ - [rl, sl]) ** 2).sum(1)
        return tuple(int(v) for v in occ[int(np.argmin(d))])

    def iter_blocks(self, size: int = 4096):
        """Yield (start, records) blocks without loading the whole file."""
        for a in range(0, len(self), size):
            yield a, [self.record(k) for k in range(a, min(a + size, len(self)))]

    def load_geometry(self):
        """All circles at once: (xy, r, is_corner, circle_offset)."""
        f = self._f
        r = f["r"][()]
        if len(r) and r.min() <= 0:
            raise ValueError(f"{self.path}: corrupt library: circle {int(np.argmin(r))} has a radius <= 0")
        return f["xy"][()] * QUANTUM, r * QUANTUM, f["is_corner"][()], self.offset

    def shape_misses(self, r_tol: float | None = None, s_tol: float | None = None) -> np.ndarray:
        """Record indices of clumps whose own R (or S), measured at build time, misses their
        grain's by more than ``r_tol`` (``s_tol``; defaults: the shape guard's DEFAULT_R_TOL and
        DEFAULT_S_TOL). Clumps not measured (NaN: built with shape_check "off", or before 0.8.0)
        are not counted: ``shape_measured()`` says how many were."""
        r_tol = DEFAULT_R_TOL if r_tol is None else r_tol
        s_tol = DEFAULT_S_TOL if s_tol is None else s_tol
        dr = np.abs(self.column("R_clump") - self.R)
        ds = np.abs(self.column("S_clump") - self.S)
        with np.errstate(invalid="ignore"):
            return np.nonzero((dr > r_tol) | (ds > s_tol))[0]

    def shape_measured(self) -> int:
        """How many clumps had their own R and S measured at build time."""
        return int(np.count_nonzero(np.isfinite(self.column("R_clump"))))

    def rejected(self) -> list:
        return [tuple(json.loads(s)) for s in self._f["rejected"].asstr()[()]]

    def coverage(self, r_range=(0.1, 0.9), s_range=(0.2, 1.0)) -> float:
        """Fraction of map locations in the given R, S ranges that hold at least one clump."""
        r0, r1 = int(round(100 * r_range[0])), int(round(100 * r_range[1]))
        s0, s1 = int(round(100 * s_range[0])), int(round(100 * s_range[1]))
        return float((self._count[r0:r1 + 1, s0:s1 + 1] > 0).mean())
