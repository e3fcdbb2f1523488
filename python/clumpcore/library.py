"""The clump library: clumps indexed by roundness and sphericity in one HDF5 file.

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
import hashlib
import json
import math
import os
import shutil
from dataclasses import asdict, dataclass

import numpy as np

from . import _core
from ._io import atomic_h5, atomic_output, isatty
from .clump import DEFAULT_AR, DEFAULT_R_TOL, DEFAULT_S_TOL, clump_params
from .image import EDGE_MARGIN, read_grains
from .shape import R_MIN_D_PX, params as _rparams, params_dict as _rparams_dict
from .synthetic import GrainSpec, random_specs

__all__ = ["ClumpLibrary", "LibraryClump", "FORMAT", "FORMAT_VERSION", "key_of"]

FORMAT = "clumpcore-library"
FORMAT_VERSION = 1
QUANTUM = 2.0 ** -14   # fixed-point step of stored circle coordinates (units of d)
_PER_CLUMP = ("RL", "SL", "id", "R", "S", "d_px", "area", "clump_area", "inertia", "n_c", "label")
_OWN_SHAPE = ("R_clump", "S_clump")   # optional columns (0.8.0): the clump's own R and S, NaN where not measured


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


SHAPE_CHECKS = ("record", "reject", "off")


def _shape_mode(v) -> str:
    """The shape check mode of a build: "record" (default), "reject", "off" (True / False: the
    0.7.0 spellings of "reject" / "off")."""
    if v is True:
        return "reject"
    if v is False or v is None:
        return "off"
    if v not in SHAPE_CHECKS:
        raise ValueError(f"shape_check must be one of {', '.join(SHAPE_CHECKS)}, got {v!r}")
    return v


def _work_one(item, rp, cp, shape_check: str = "off"):
    """(kind, payload) -> (record dict, None) or (None, reason). ``shape_check``: "record"
    measures the clump's own R and S (on a raster at the grain's resolution) and files them
    with it; "reject" makes the clump with ``make_clump``'s shape guard (its retries) and leaves
    out clumps whose own R or S still misses the grain's (the reason names both); "off" files
    the clump maker's clump unmeasured."""
    kind, payload = item
    shape_check = _shape_mode(shape_check)
    try:
        if kind == "synthetic":
            spec = GrainSpec(**payload)
            from .image import grains_from_mask

            gs = grains_from_mask(spec.mask() > 0, source=f"synthetic:{spec.seed}")
            if not gs.grains:
                return None, gs.skipped[0][2] if gs.skipped else "no grain in the raster"
            outline, source, label, bbox = gs.grains[0].outline, "synthetic", spec.seed, gs.grains[0].bbox
        else:
            outline, source, label, bbox = payload["outline"], payload["source"], payload["label"], payload["bbox"]
        own = (math.nan, math.nan)
        c = None
        if shape_check != "off":
            from .clump import make_clump

            try:
                # retries=0 ("record"): the same clump as the maker alone, then measured
                k = make_clump(np.asarray(outline, float), ar=cp.target_ar, max_dev=cp.max_dev or None,
                               roundness=rp, max_circles=cp.max_circles, grid=cp.grid,
                               retries=4 if shape_check == "reject" else 0)
            except ValueError as e:
                if shape_check == "reject" or "re-measured" not in str(e):
                    raise
                k = None     # too thin to re-measure: filed unmeasured (NaN)
            if k is not None:
                missed = [f for f in k.extra["flags"] if f.startswith("shape guard")]
                if missed and shape_check == "reject":
                    return None, missed[0]
                c = {"circles": k.circles, "is_corner": k.is_corner, "ar": k.ar, "R": k.R_grain, "S": k.S_grain,
                     "scale": k.scale, "grain_area": k.grain_area, "clump_area": k.clump_area, "polar": k.polar}
                own = (float(k.R), float(k.S))
        if c is None:
            c = _core.make_clump(outline, cp, rp)
        if len(c["circles"]) >= cp.max_circles and c["ar"] < cp.target_ar:
            return None, (f"stopped at the {cp.max_circles}-circle cap at AR {c['ar']:.3f} short of the "
                          f"target {cp.target_ar:.3f} (a spiral or very ragged outline)")
        if np.abs(c["circles"]).max() >= 32767 * QUANTUM:
            return None, "clump reaches beyond 2 d from its centroid (outside the stored range)"
        if not np.isfinite(c["R"]):
            return None, "roundness undefined (no corner circle could be fitted)"
        rec = dict(R=c["R"], S=c["S"], d_px=c["scale"], area=c["grain_area"], clump_area=c["clump_area"],
                   inertia=c["polar"], circles=c["circles"], is_corner=c["is_corner"], source=source,
                   label=int(label), bbox=np.asarray(bbox, float), R_clump=own[0], S_clump=own[1])
        return rec, None
    except (ValueError, RuntimeError) as e:
        return None, str(e)


def _work_chunk(items, rp_dict, cp_dict):
    rp = _rparams(**rp_dict)
    cp = clump_params(cp_dict["target_ar"], cp_dict["max_dev"] or None, cp_dict["max_circles"], cp_dict["grid"])
    recs, rej = [], []
    for it in items:
        rec, why = _work_one(it, rp, cp, _shape_mode(cp_dict.get("shape_check", False)))
        if rec is None:
            p = it[1]
            rej.append((p.get("source", "synthetic"), int(p.get("label", p.get("seed", 0))), why))
        else:
            recs.append(rec)
    return recs, rej


def _item_key(item) -> str:
    """A work item's identity: a real grain's source, label and outline digest; a synthetic
    grain's recipe."""
    kind, p = item
    if kind == "real":
        o = np.asarray(p["outline"])
        h = hashlib.sha1(np.round(o - o.min(0), 6).tobytes()).hexdigest()[:16]
        return f"{p['source']}#{p['label']}:{h}"
    return "synthetic:" + json.dumps(p, sort_keys=True)


def _worker_init() -> None:
    """Pool workers die with their parent (Linux): a killed build leaves no orphans behind; and
    they leave Ctrl-C to the parent (one quiet exit instead of a traceback per worker)."""
    import signal
    import sys

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            libc = ctypes.CDLL("libc.so.6", use_errno=True)
            libc.prctl(1, signal.SIGTERM)           # PR_SET_PDEATHSIG
            if os.getppid() == 1:                   # the parent died before the call
                os._exit(1)
        except OSError:
            pass


# the first version whose roundness a library built by an older one does not share: 0.9.2
# refits corners between straight flanks as rounded wedges (angular synthetic grains at 128 px
# read R -0.02 lower on average, sd 0.02; bench/RESULTS.md "Roundness at the information floor")
ROUNDNESS_CHANGED_IN = (0, 9, 2)
_warned_old: set = set()


def _warn_if_older_roundness(path: str, generator) -> None:
    """Warn (once per file) when the library was built by a clumpcore whose R measurement
    differs from this one's: its clumps are filed by the older R, while grains measured now
    are not, so a specimen drawn for them is matched against slightly different R."""
    import re
    import warnings

    m = re.fullmatch(r"clumpcore (\d+)\.(\d+)\.(\d+)\S*", str(generator or ""))
    if not m or tuple(int(x) for x in m.groups()) >= ROUNDNESS_CHANGED_IN or path in _warned_old:
        return
    _warned_old.add(path)
    warnings.warn(f"{path}: built by {generator}, whose roundness measurement predates "
                  f"{'.'.join(map(str, ROUNDNESS_CHANGED_IN))} (rounded-wedge corner fits: angular grains now read "
                  f"R about 0.02 lower); rebuild it (delete the file for the default library) so that "
                  f"its R matches grains measured now", stacklevel=3)


def _abandon(executor) -> None:
    """Stop a process pool now: queued chunks cancelled, running ones killed (finished chunks
    are already on disk). A plain shutdown would wait for them, and at interpreter exit it can
    hang when the pool was interrupted mid-result."""
    procs = list(getattr(executor, "_processes", {}).values())
    manager = getattr(executor, "_executor_manager_thread", None)  # shutdown() forgets it
    executor.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        try:
            p.terminate()
        except (OSError, AttributeError):
            pass
    for p in procs:
        p.join(timeout=5)
    # let the pool's manager thread close its wake-up pipe before the interpreter exits: on
    # Python 3.11 the exit hook of concurrent.futures can otherwise write to the pipe as the
    # thread closes it, printing "OSError: Bad file descriptor" after a Ctrl-C (seen on a busy
    # machine in tests/test_faults.py::test_ctrl_c_exits_130_quietly)
    if manager is not None:
        manager.join(timeout=5)


def _stop_pool(executor, own: bool, bar, failed: bool = False) -> bool:
    """End a build's progress bar and, if the build made the pool (``own``), the pool: at once
    after a failure or Ctrl-C (``_abandon``), else by a normal shutdown. Returns False."""
    bar.close()
    if own:
        _abandon(executor) if failed else executor.shutdown()
    return False


def _process_pool(workers: int | None = None):
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1, initializer=_worker_init)


class _BuildLock:
    """An exclusive lock on ``<path>.lock`` for the life of one build or extension (flock: the
    kernel drops it when the process dies, so a killed build never blocks the next one)."""

    def __init__(self, path):
        import fcntl

        self.fd = None
        self.path = os.fspath(path) + ".lock"
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.lseek(fd, 0, 0)
                who = os.read(fd, 64).decode(errors="replace").strip() or "another process"
                os.close(fd)
                raise RuntimeError(f"another build of {os.fspath(path)} is running (pid {who}; lock "
                                   f"{self.path}): wait for it, or stop it first") from None
            try:    # the file may have been removed by a finishing build between open and lock
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        self.fd = fd

    def release(self) -> None:
        if self.fd is None:
            return
        try:
            os.unlink(self.path)
        except FileNotFoundError:
            pass
        os.close(self.fd)
        self.fd = None

    def __del__(self):
        self.release()


def _save_part(path, recs, rej, rank: int | None = None):
    """One finished chunk, written atomically; ``rank``: where its clumps file at each location
    relative to other parts (see ``_assemble``; default 0)."""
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


def _load_part(path):
    import zipfile

    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as e:
        raise ValueError(f"{path}: a finished chunk of the interrupted build is unreadable ({e}); remove it "
                         "and rerun: the build makes it again") from None


def _items_from(sources, synthetic, seed, min_area, diameter_px, target=None, kind="auto",
                edge_margin=EDGE_MARGIN, pattern=None, min_d_px=0.0):
    """Deterministic work list: real grains (duplicates and grains under min_d_px dropped) then
    synthetic recipes."""
    items, rejected, seen = [], [], {}
    if sources:
        gs = read_grains(sources, kind=kind, min_area=min_area, edge_margin=edge_margin, pattern=pattern)
        rejected.extend((s, int(lab), why) for s, lab, why in gs.skipped)
        for g in gs.grains:
            d = 2 * math.sqrt(g.area_px / math.pi)
            if d < min_d_px:
                rejected.append((g.source, int(g.label),
                                 f"roundness unreliable: d = {d:.0f} px is under the {min_d_px:g} px its R needs "
                                 "(R_MIN_D_PX; min_d_px=0 files it anyway)"))
                continue
            h = hashlib.sha1(np.round(g.outline - g.outline.min(0), 6).tobytes()).hexdigest()
            if h in seen:
                rejected.append((g.source, int(g.label), f"duplicate of {seen[h]}"))
                continue
            seen[h] = f"{g.source}#{g.label}"
            items.append(("real", {"outline": g.outline, "source": g.source, "label": int(g.label),
                                   "bbox": tuple(float(v) for v in g.bbox)}))
    if synthetic:
        for s in random_specs(synthetic, seed=seed, target=target, diameter_px=diameter_px):
            items.append(("synthetic", asdict(s)))
    return items, rejected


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
        ``min_d_px`` (default ``shape.R_MIN_D_PX``, 120 px): real grains smaller across than
        this are left out, their R unreliable (it reads high as small corners stop being
        resolved); 0 files them. Synthetic grains are clean rasters, accurate at their size."""
        for name, v in (("synthetic", synthetic), ("targeted", targeted)):
            if not (isinstance(v, (int, np.integer)) and v >= 0):
                raise ValueError(f"{name} must be a whole number >= 0, got {v!r}")
        if not (isinstance(chunk, (int, np.integer)) and chunk >= 1):
            raise ValueError(f"chunk must be a whole number >= 1, got {chunk!r}")
        from tqdm.auto import tqdm

        path = os.fspath(path)
        rp = roundness if roundness is not None else _rparams()
        cp = clump_params(ar)
        rp_d = _rparams_dict(rp)
        cp_d = {"target_ar": cp.target_ar, "max_dev": cp.max_dev, "max_circles": cp.max_circles, "grid": cp.grid}
        shape_check = _shape_mode(shape_check)
        if shape_check != "off":     # recorded only when on, so "off" stamps match 0.7.0's
            cp_d["shape_check"] = shape_check
        if min_d_px is None:
            min_d_px = R_MIN_D_PX
        if not (isinstance(min_d_px, (int, float)) and math.isfinite(min_d_px) and min_d_px >= 0):
            raise ValueError(f"min_d_px must be >= 0, got {min_d_px!r}")
        items, pre_rej = _items_from(list(sources) if not isinstance(sources, (str, os.PathLike)) else [sources],
                                     synthetic, seed, min_area, diameter_px, kind=kind,
                                     edge_margin=edge_margin, pattern=pattern, min_d_px=float(min_d_px))
        if not items:
            raise ValueError("nothing to build: no readable grain in the sources and synthetic = 0")
        gen = {"roundness": rp_d, "clump": cp_d, "sources": [os.fspath(s) for s in (sources if not isinstance(sources, (str, os.PathLike)) else [sources])],
               "synthetic": int(synthetic), "seed": int(seed), "min_area": min_area, "diameter_px": diameter_px,
               "chunk": int(chunk), "targeted": int(targeted)}
        if sources:         # recorded where it applies, so synthetic-only stamps still match
            gen["edge_margin"], gen["pattern"], gen["min_d_px"] = int(edge_margin), pattern, float(min_d_px)
        parts = path + ".parts"
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)   # e.g. a new ~/.cache
        lock = _BuildLock(path)          # a second build of the same path stops here, named
        try:
            os.makedirs(parts, exist_ok=True)
            # a parts folder from a build with other settings, or over other grains, must not be
            # mixed in: the stamp holds the settings and a digest of the whole work list
            stamp = os.path.join(parts, "settings.json")
            real = [_item_key(it) for it in items if it[0] == "real"]
            work = hashlib.sha1("\n".join(_item_key(it) for it in items).encode()).hexdigest()
            mine = {"settings": gen, "work": work, "real": real}
            if os.path.exists(stamp):
                with open(stamp) as f:
                    try:
                        old = json.load(f)
                    except ValueError:
                        old = {}
                if not isinstance(old, dict) or old.get("settings") != json.loads(json.dumps(gen)):
                    raise ValueError(f"{parts} holds an interrupted build with other settings; "
                                     "remove it or rerun with the same arguments")
                if old.get("work") != work:
                    a, b = set(old.get("real", [])), set(real)
                    raise ValueError(f"the grains changed since the interrupted build in {parts}: {len(b - a)} new "
                                     f"or modified, {len(a - b)} gone or modified (e.g. "
                                     f"{next(iter(sorted(b - a) or sorted(a - b) or ['the synthetic list']))}); "
                                     "its finished chunks would mix stale grains in: remove that folder to start over")
            else:
                with atomic_output(stamp, ".json") as tmp, open(tmp, "w") as f:
                    json.dump(mine, f, sort_keys=True)
            chunks = [items[i:i + chunk] for i in range(0, len(items), chunk)]
            part = lambda i: os.path.join(parts, f"chunk_{i:06d}.npz")  # noqa: E731
            own = executor is None
            if own:
                executor = _process_pool()
            budget = [_stop_after]
            bar = tqdm(total=len(items) + targeted, desc="library", unit="grain",
                       disable=(progress is False) or (progress is None and not isatty()))

            def run(first, cs):
                """Process chunks first.. first+len(cs)-1 that have no part file yet."""
                todo = [i for i in range(len(cs)) if not os.path.exists(part(first + i))]
                bar.update(sum(len(cs[i]) for i in range(len(cs)) if i not in todo))
                if budget[0] is not None:
                    todo, budget[0] = todo[:budget[0]], max(0, budget[0] - len(todo))
                futs = {i: executor.submit(_work_chunk, cs[i], rp_d, cp_d) for i in todo}
                for i in todo:
                    recs, rej = futs[i].result()
                    _save_part(part(first + i), recs, rej)
                    bar.update(len(cs[i]))
                return all(os.path.exists(part(first + i)) for i in range(len(cs)))

            try:
                complete = run(0, chunks)
                if complete and targeted:
                    # second pass, aimed at the emptiest locations of the first pass (deterministic)
                    count = np.zeros((101, 101), int)
                    for i in range(len(chunks)):
                        p = _load_part(part(i))
                        np.add.at(count, (np.rint(100 * p["R"]).astype(int), np.rint(100 * p["S"]).astype(int)), 1)
                    cells = [(c[0] / 100, c[1] / 100) for c in np.argwhere(np.ones((81, 81), bool)) + [10, 20]]
                    cells.sort(key=lambda c: (count[int(round(100 * c[0])), int(round(100 * c[1]))], c))
                    more = [("synthetic", asdict(sp)) for sp in
                            random_specs(targeted, seed=seed + 1, target=cells[:max(1, targeted)], diameter_px=diameter_px)]
                    chunks2 = [more[i:i + chunk] for i in range(0, len(more), chunk)]
                    complete = run(len(chunks), chunks2)
                    chunks = chunks + chunks2
            except BaseException:
                own = _stop_pool(executor, own, bar, failed=True)
                raise
            _stop_pool(executor, own, bar)
            if not complete:
                return None  # interrupted on purpose (tests)
            _assemble(path, [part(i) for i in range(len(chunks))], pre_rej, gen)
            shutil.rmtree(parts, ignore_errors=True)
        finally:
            lock.release()
        return cls.open(path)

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
        lock = _BuildLock(out)
        try:
            return cls._extend(path, shape, out, per_cell, min_weight, rounds, max_grains, seed, executor,
                               progress, name)
        finally:
            lock.release()

    @classmethod
    def _extend(cls, path, shape, out, per_cell, min_weight, rounds, max_grains, seed, executor, progress,
                name) -> dict:
        from tqdm.auto import tqdm

        from .sampling import supply
        from .synthetic import aimed_specs

        with cls.open(path) as lib:
            gen = json.loads(lib.attrs["parameters"])
            count = lib.counts()
            before = supply(count, shape)
            old = _part_of_library(lib)
        rp_d, cp_d = gen["roundness"], gen["clump"]
        w = shape.grid_weights()
        rng = np.random.default_rng(seed)
        new_parts, made, added = [], 0, 0
        own = executor is None
        if own:
            executor = _process_pool()
        bar = tqdm(desc=f"extend {name or 'library'}", unit="grain",
                   disable=(progress is False) or (progress is None and not isatty()))
        try:
            for _ in range(rounds):
                need = np.argwhere((w >= min_weight) & (count < per_cell))
                if not len(need) or made >= max_grains:
                    break
                targets = [(rl / 100, sl / 100) for rl, sl in need
                           for _ in range(per_cell - int(count[rl, sl]))]
                targets = targets[:max_grains - made]
                specs = aimed_specs(targets, seed=int(rng.integers(0, 2**31 - 1)),
                                    diameter_px=int(gen.get("diameter_px", 112)))
                items = [("synthetic", asdict(sp)) for sp in specs]
                chunk = max(1, int(gen.get("chunk", 64)))
                futs = [executor.submit(_work_chunk, items[i:i + chunk], rp_d, cp_d)
                        for i in range(0, len(items), chunk)]
                recs = []
                for fu in futs:
                    r_, _rej = fu.result()      # grains that fail are simply not added
                    recs += r_
                    bar.update(chunk)
                made += len(items)
                for r_ in recs:
                    rl, sl = int(np.rint(100 * r_["R"])), int(np.rint(100 * r_["S"]))
                    if 0 <= rl <= 100 and 0 <= sl <= 100:
                        count[rl, sl] += 1
                added += len(recs)
                new_parts.append(recs)
        except BaseException:
            _stop_pool(executor, own, bar, failed=True)
            raise
        _stop_pool(executor, own, bar)
        after = supply(count, shape)
        if added:
            import tempfile

            ext = {"name": name, "shape": {"mean": list(shape.mean), "cov": [list(c) for c in shape.cov]}
                   if shape.samples is None else "empirical", "per_cell": per_cell, "min_weight": min_weight,
                   "rounds": rounds, "seed": seed, "grains": made, "added": added}
            gen["extensions"] = list(gen.get("extensions", [])) + [ext]
            with tempfile.TemporaryDirectory(dir=os.path.dirname(os.path.abspath(out))) as td:
                paths = [os.path.join(td, "old.npz")]
                np.savez(paths[0], **old)
                for i, recs in enumerate(new_parts):
                    paths.append(os.path.join(td, f"new_{i}.npz"))
                    _save_part(paths[-1], recs, [], rank=(1 << 40) + i)   # after every old id
                _assemble(out, paths, [], gen)
        elif out != path:
            shutil.copyfile(path, out)
        return {"grains_made": made, "clumps_added": added, "before": before, "after": after}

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
            if name in _OWN_SHAPE and name not in self._f:    # a library written before 0.8.0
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
        import h5py

        path = os.fspath(path)
        if not os.path.exists(path):
            raise FileNotFoundError(f"{path}: no such library file")
        try:
            f = h5py.File(path, "r")
        except OSError as e:
            raise ValueError(f"{path}: not a readable HDF5 file (truncated or corrupt: {e})") from None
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
            have = set(f.keys()) | {f"map/{k}" for k in (f["map"].keys() if "map" in f else ())}
            for name in _PER_CLUMP + ("circle_offset", "xy", "r", "is_corner", "map/count", "map/start", "source", "sources"):
                if name not in have:
                    raise ValueError(f"{path}: library is missing dataset {name!r} (corrupt file)")
            lib = cls(path, f)
        except ValueError:
            f.close()
            raise
        except (OSError, KeyError) as e:
            f.close()
            raise ValueError(f"{path}: corrupt library (a dataset fails to read or fails its checksum: {e})") from None
        try:
            lib._validate_map() if not verify else lib._validate()
        except ValueError as e:
            f.close()
            raise ValueError(f"{path}: corrupt library: {e}") from None
        except (OSError, KeyError) as e:      # a Fletcher-32 checksum mismatch lands here
            f.close()
            raise ValueError(f"{path}: corrupt library (a dataset fails to read: {e})") from None
        _warn_if_older_roundness(path, f.attrs.get("generator"))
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
        for name in _PER_CLUMP + ("source",):
            if f[name].shape != (n,):
                raise ValueError(f"{name} has {f[name].shape[0] if f[name].shape else 0} rows for the map's {n} clumps")
        for name in _OWN_SHAPE:
            if name in f and (f[name].shape != (n,) or f[name].dtype.kind != "f"):
                raise ValueError(f"{name} must be {n} floats, got {f[name].dtype} {f[name].shape}")
        if f["bbox"].shape != (n, 4):
            raise ValueError(f"bbox has shape {f['bbox'].shape}, expected ({n}, 4)")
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


def _part_of_library(lib) -> dict:
    """Every record of an open library as one build part (arrays as ``_save_part`` writes
    them), ranked by its id so re-assembly keeps the keys."""
    f = lib._f
    n = len(lib)
    xy, r, corner, off = lib.load_geometry()
    part = {k: f[k][()].astype(float) for k in ("R", "S", "d_px", "area", "clump_area", "inertia")}
    for k in _OWN_SHAPE:
        part[k] = lib.column(k).astype(float)
    part["label"] = f["label"][()].astype(np.int64)
    part["bbox"] = f["bbox"][()].astype(float).reshape(n, 4)
    part["source"] = np.asarray(lib._sources, dtype=object)[f["source"][()]].astype(str)
    part["circles"] = np.column_stack([xy, r])
    part["is_corner"] = corner.astype(bool)
    part["offset"] = np.asarray(off, np.int64)
    part["rejected"] = f["rejected"].asstr()[()].astype(str) if len(f["rejected"]) else np.zeros(0, str)
    part["rank"] = f["id"][()].astype(np.int64)
    return part


def _assemble(path, part_paths, pre_rej, gen):
    """Concatenate finished chunks, sort by (RL, SL, provenance), write HDF5 atomically."""
    import h5py

    parts = [_load_part(p) for p in part_paths]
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
        from . import __version__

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
        for name in _OWN_SHAPE:   # the clump's own R and S (NaN: not measured; parts before 0.8.0 lack them)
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
