"""``clumpcore library build | info | extend | plot``."""
from __future__ import annotations

import json
import os
import shutil
import sys
from collections import Counter

import numpy as np

from .._io import atomic_output
from ..library import ClumpLibrary, default_data_dir, extend_for_presets
from ..library.build import process_pool
from ..plots import (
    plot_library_gallery,
    plot_library_histograms,
    plot_library_map,
)
from ..sampling import supply
from ..shape import params
from ..specimen import PRESETS, preset
from .common import check_output_dir, check_output_file, dask_executor, param_overrides, reason_class


def _build(a, sources, executor):
    return ClumpLibrary.build(a.path, sources=sources, synthetic=a.synthetic, targeted=a.targeted,
                              seed=a.seed, ar=a.ar, chunk=a.chunk, min_area=a.min_area, kind=a.kind,
                              edge_margin=a.edge_margin, pattern=a.glob, min_d_px=a.min_d_px,
                              shape_check=a.shape_check, executor=executor, roundness=params(**param_overrides(a)))


def cmd_library(a) -> int:
    if a.action == "build":
        sources = a.sources
        if a.default:
            d = default_data_dir()
            sources = [d] if d else []
            if not a.synthetic and not a.targeted:   # the default size: ~100,000 clumps
                a.synthetic, a.targeted = 50_000, 50_000
            print(f"default library: {a.synthetic} synthetic + {a.targeted} targeted grains, seed {a.seed}, "
                  f"real grains from {d or '(none: data folder absent)'}", file=sys.stderr)
        check_output_file(a.path, "library path")
        if a.workers is not None and a.scheduler:
            raise ValueError("--workers builds here, --scheduler on a cluster: give one of them")
        with dask_executor(a.scheduler, a.scheduler_timeout, "building") as executor:
            pool = process_pool(a.workers) if executor is None and a.workers is not None else None
            if pool is not None:
                executor = pool
            try:
                lib = _build(a, sources, executor)
            finally:
                if pool is not None:
                    pool.shutdown(cancel_futures=True)
        rej = lib.rejected()
        if lib.shape_measured():
            miss = lib.shape_misses()
            print(f"{len(miss)} of {lib.shape_measured()} clumps measured miss their grain's R or S by more than "
                  f"the shape guard's tolerance (recorded: R_clump, S_clump; --shape-check reject leaves them "
                  f"out)", file=sys.stderr)
        if rej:
            why = Counter(reason_class(r[2]) for r in rej)
            print(f"{len(rej)} grains left out: " + "; ".join(f"{n} {k}" for k, n in why.most_common()) +
                  f" (every one with its reason: clumpcore library info {a.path} --rejected)", file=sys.stderr)
        if a.default:
            lib.close()
            extend_for_presets(a.path)
            lib = ClumpLibrary.open(a.path)
        print(json.dumps({"path": a.path, "clumps": len(lib), "rejected": len(lib.rejected()),
                          "coverage_R0.1-0.9_S0.2-1.0": round(lib.coverage(), 4),
                          "bytes": os.path.getsize(a.path)}))
        return 0
    if a.action == "extend":
        if a.out and a.out != a.path:
            check_output_file(a.out, "--out")
            ClumpLibrary.open(a.path, verify=False).close()        # a library, before copying it
            with atomic_output(a.out, ".h5") as tmp:               # nothing left behind on failure
                shutil.copyfile(a.path, tmp)
        target = a.out or a.path
        rep = {}
        for name in a.preset or [n for n in PRESETS if not PRESETS[n].get("discs")]:
            _, shape, _ = preset(name)
            if shape is None:
                raise ValueError(f"preset {name} is made of discs; it needs no library")
            rep[name] = ClumpLibrary.extend(target, shape, per_cell=a.per_cell, seed=a.seed, name=name,
                                            max_grains=a.max_grains)
        print(json.dumps({"path": target, **{k: {"clumps_added": v["clumps_added"],
                                                  "empty_mass": [round(v["before"]["empty_mass"], 4),
                                                                 round(v["after"]["empty_mass"], 4)],
                                                  "mean_shift": [round(v["before"]["mean_shift"], 4),
                                                                 round(v["after"]["mean_shift"], 4)]}
                                              for k, v in rep.items()}}))
        return 0
    lib = ClumpLibrary.open(a.path)
    if a.action == "info":
        if a.rejected:
            for src, lab, why in lib.rejected():
                print(json.dumps({"source": src, "label": lab, "reason": why}))
            return 0
        if a.preset:
            out = {}
            for name in a.preset:
                _, shape, _ = preset(name)
                if shape is not None:
                    out[name] = {k: (round(v, 4) if isinstance(v, float) else
                                     [round(x, 4) for x in v] if isinstance(v, list) else v)
                                 for k, v in supply(lib.counts(), shape).items()}
            print(json.dumps({"path": a.path, "supply": out}))
            return 0
        n_c = lib.n_c
        print(json.dumps({"path": a.path, "clumps": len(lib), "locations": int((lib.counts() > 0).sum()),
                          "coverage_R0.1-0.9_S0.2-1.0": round(lib.coverage(), 4),
                          "n_c_median": float(np.median(n_c)) if len(n_c) else None,
                          "R_range": [float(lib.R.min()), float(lib.R.max())] if len(lib) else None,
                          "S_range": [float(lib.S.min()), float(lib.S.max())] if len(lib) else None,
                          "rejected": len(lib.rejected()), "shape_measured": lib.shape_measured(),
                          "shape_misses": int(len(lib.shape_misses())),
                          "format_version": int(lib.attrs["format_version"]),
                          "created": str(lib.attrs["created"])}))
        return 0
    check_output_dir(a.out, "--out")
    os.makedirs(a.out, exist_ok=True)
    plot_library_map(lib, os.path.join(a.out, "library_map.png"))
    plot_library_histograms(lib, os.path.join(a.out, "library_histograms.png"))
    plot_library_gallery(lib, os.path.join(a.out, "library_gallery.png"))
    print(f"wrote library_map.png, library_histograms.png, library_gallery.png to {a.out}/")
    return 0
