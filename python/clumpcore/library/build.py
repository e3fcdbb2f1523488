"""Building a library: the work list (real grains, synthetic specs), the chunks a process pool or
a Dask client runs, the build lock, and the build and extension passes over resumable parts."""
from __future__ import annotations

import ctypes
import fcntl
import hashlib
import json
import math
import os
import shutil
import signal
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict

import numpy as np
from tqdm.auto import tqdm

from .. import _core
from .._io import atomic_output, isatty, seeded
from ..clump import DEFAULT_AR, ClumpParams, make_clump
from ..image import EDGE_MARGIN, grains_from_mask, read_grains
from ..sampling import supply
from ..shape import R_MIN_D_PX
from ..shape import params as roundness_params
from ..shape import params_dict as roundness_dict
from ..synthetic import GrainSpec, aimed_specs, random_specs
from .format import QUANTUM, assemble, load_part, save_part

SHAPE_CHECKS = ("record", "reject", "off")


def shape_mode(v) -> str:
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
    shape_check = shape_mode(shape_check)
    try:
        if kind == "synthetic":
            spec = GrainSpec(**payload)

            gs = grains_from_mask(spec.mask() > 0, source=f"synthetic:{spec.seed}")
            if not gs.grains:
                return None, gs.skipped[0][2] if gs.skipped else "no grain in the raster"
            outline, source, label, bbox = gs.grains[0].outline, "synthetic", spec.seed, gs.grains[0].bbox
        else:
            outline, source, label, bbox = payload["outline"], payload["source"], payload["label"], payload["bbox"]
        own = (math.nan, math.nan)
        c = None
        if shape_check != "off":
            try:
                # retries=0 ("record"): the same clump as the maker alone, then measured
                k = make_clump(np.asarray(outline, float), params=cp, roundness=rp,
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
            c = _core.make_clump(outline, cp.native(), rp)
        if len(c["circles"]) >= cp.max_circles and c["ar"] < cp.ar:
            return None, (f"stopped at the {cp.max_circles}-circle cap at AR {c['ar']:.3f} short of the "
                          f"target {cp.ar:.3f} (a spiral or very ragged outline)")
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


def work_chunk(items, rp_dict, cp: ClumpParams, shape_check: str = "off"):
    rp = roundness_params(**rp_dict)
    recs, rej = [], []
    for it in items:
        rec, why = _work_one(it, rp, cp, shape_check)
        if rec is None:
            p = it[1]
            rej.append((p.get("source", "synthetic"), int(p.get("label", p.get("seed", 0))), why))
        else:
            recs.append(rec)
    return recs, rej


def item_key(item) -> str:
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
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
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


def stop_pool(executor, own: bool, bar, failed: bool = False) -> bool:
    """End a build's progress bar and, if the build made the pool (``own``), the pool: at once
    after a failure or Ctrl-C (``_abandon``), else by a normal shutdown. Returns False."""
    bar.close()
    if own:
        _abandon(executor) if failed else executor.shutdown()
    return False


def process_pool(workers: int | None = None):
    return ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1, initializer=_worker_init)


class BuildLock:
    """An exclusive lock on ``<path>.lock`` for the life of one build or extension (flock: the
    kernel drops it when the process dies, so a killed build never blocks the next one)."""

    def __init__(self, path):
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


def items_from(sources, synthetic, seed, min_area, diameter_px, target=None, kind="auto",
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



MAX_SYNTHETIC = 10_000_000


def build_library(path, sources=(), synthetic: int = 0, seed: int = 0, ar: float = DEFAULT_AR,
                  executor=None, chunk: int = 64, progress=None, min_area: float = 2000,
                  diameter_px: int = 112, roundness=None, targeted: int = 0, kind: str = "auto",
                  shape_check: str = "record", edge_margin: int = EDGE_MARGIN, pattern: str | None = None,
                  min_d_px: float | None = None, stop_after: int | None = None) -> bool:
    """Build the library at ``path`` (see ``ClumpLibrary.build``); False when stopped on purpose
    after ``stop_after`` chunks (tests), True when the file is written."""
    seeded(seed, "seed")                  # checked before any work, naming it
    for name, v in (("synthetic", synthetic), ("targeted", targeted)):
        if not (isinstance(v, (int, np.integer)) and 0 <= v <= MAX_SYNTHETIC):
            raise ValueError(f"{name} must be a whole number in [0, {MAX_SYNTHETIC:,}] (100 times the default "
                             f"library, about a day of 2-core time), got {v!r}")
    if not (isinstance(chunk, (int, np.integer)) and chunk >= 1):
        raise ValueError(f"chunk must be a whole number >= 1, got {chunk!r}")

    path = os.fspath(path)
    rp = roundness if roundness is not None else roundness_params()
    cp = ClumpParams(ar=ar)
    rp_d = roundness_dict(rp)
    cp_d = asdict(cp)
    shape_check = shape_mode(shape_check)
    if shape_check != "off":     # recorded only when on, so "off" stamps match 0.7.0's
        cp_d["shape_check"] = shape_check
    if min_d_px is None:
        min_d_px = R_MIN_D_PX
    if not (isinstance(min_d_px, (int, float)) and math.isfinite(min_d_px) and min_d_px >= 0):
        raise ValueError(f"min_d_px must be >= 0, got {min_d_px!r}")
    items, pre_rej = items_from(list(sources) if not isinstance(sources, (str, os.PathLike)) else [sources],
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
    lock = BuildLock(path)          # a second build of the same path stops here, named
    try:
        os.makedirs(parts, exist_ok=True)
        # a parts folder from a build with other settings, or over other grains, must not be
        # mixed in: the stamp holds the settings and a digest of the whole work list
        stamp = os.path.join(parts, "settings.json")
        real = [item_key(it) for it in items if it[0] == "real"]
        work = hashlib.sha1("\n".join(item_key(it) for it in items).encode()).hexdigest()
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
            executor = process_pool()
        budget = [stop_after]
        bar = tqdm(total=len(items) + targeted, desc="library", unit="grain",
                   disable=(progress is False) or (progress is None and not isatty()))

        def run(first, cs):
            """Process chunks first.. first+len(cs)-1 that have no part file yet."""
            todo = [i for i in range(len(cs)) if not os.path.exists(part(first + i))]
            bar.update(sum(len(cs[i]) for i in range(len(cs)) if i not in todo))
            if budget[0] is not None:
                todo, budget[0] = todo[:budget[0]], max(0, budget[0] - len(todo))
            futs = {i: executor.submit(work_chunk, cs[i], rp_d, cp, shape_check) for i in todo}
            for i in todo:
                recs, rej = futs[i].result()
                save_part(part(first + i), recs, rej)
                bar.update(len(cs[i]))
            return all(os.path.exists(part(first + i)) for i in range(len(cs)))

        try:
            complete = run(0, chunks)
            if complete and targeted:
                # second pass, aimed at the emptiest locations of the first pass (deterministic)
                count = np.zeros((101, 101), int)
                for i in range(len(chunks)):
                    p = load_part(part(i))
                    np.add.at(count, (np.rint(100 * p["R"]).astype(int), np.rint(100 * p["S"]).astype(int)), 1)
                cells = [(c[0] / 100, c[1] / 100) for c in np.argwhere(np.ones((81, 81), bool)) + [10, 20]]
                cells.sort(key=lambda c: (count[int(round(100 * c[0])), int(round(100 * c[1]))], c))
                more = [("synthetic", asdict(sp)) for sp in
                        random_specs(targeted, seed=seed + 1, target=cells[:max(1, targeted)], diameter_px=diameter_px)]
                chunks2 = [more[i:i + chunk] for i in range(0, len(more), chunk)]
                complete = run(len(chunks), chunks2)
                chunks = chunks + chunks2
        except BaseException:
            own = stop_pool(executor, own, bar, failed=True)
            raise
        stop_pool(executor, own, bar)
        if not complete:
            return False  # interrupted on purpose (tests)
        assemble(path, [part(i) for i in range(len(chunks))], pre_rej, gen)
        shutil.rmtree(parts, ignore_errors=True)
    finally:
        lock.release()
    return True


def extend_library(state, path, shape, out, per_cell, min_weight, rounds, max_grains, seed, executor, progress,
                   name) -> dict:
    """Extend the library at ``path`` (see ``ClumpLibrary.extend``); ``state`` is what its open file
    holds: (parameters, map counts, every record as one build part)."""
    gen, count, old = state
    before = supply(count, shape)
    rp_d, cp = gen["roundness"], ClumpParams.from_dict(gen["clump"])
    shape_check = shape_mode(gen["clump"].get("shape_check", False))
    w = shape.grid_weights()
    rng = seeded(seed)
    new_parts, made, added = [], 0, 0
    own = executor is None
    if own:
        executor = process_pool()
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
            futs = [executor.submit(work_chunk, items[i:i + chunk], rp_d, cp, shape_check)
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
        stop_pool(executor, own, bar, failed=True)
        raise
    stop_pool(executor, own, bar)
    after = supply(count, shape)
    if added:
        ext = {"name": name, "shape": {"mean": list(shape.mean), "cov": [list(c) for c in shape.cov]}
               if shape.samples is None else "empirical", "per_cell": per_cell, "min_weight": min_weight,
               "rounds": rounds, "seed": seed, "grains": made, "added": added}
        gen["extensions"] = list(gen.get("extensions", [])) + [ext]
        with tempfile.TemporaryDirectory(dir=os.path.dirname(os.path.abspath(out))) as td:
            paths = [os.path.join(td, "old.npz")]
            np.savez(paths[0], **old)
            for i, recs in enumerate(new_parts):
                paths.append(os.path.join(td, f"new_{i}.npz"))
                save_part(paths[-1], recs, [], rank=(1 << 40) + i)   # after every old id
            assemble(out, paths, [], gen)
    elif out != path:
        shutil.copyfile(path, out)
    return {"grains_made": made, "clumps_added": added, "before": before, "after": after}
