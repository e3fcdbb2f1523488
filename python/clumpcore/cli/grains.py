"""``clumpcore measure`` and ``clumpcore clump``: grains measured, grains turned into clumps."""
from __future__ import annotations

import json
import math
import multiprocessing
import os
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from tqdm.auto import tqdm

from ..clump import make_clump
from ..plots import (
    plot_clump,
    plot_distribution,
    plot_measurement,
)
from ..shape import measure_many, params, resolution_warning
from .common import (
    check_output_dir,
    check_output_file,
    param_overrides,
    params_from_args,
    read_inputs,
    write_csv_atomic,
)


def cmd_measure(a) -> int:
    if a.pixel_size_mm is not None and not (math.isfinite(a.pixel_size_mm) and a.pixel_size_mm > 0):
        raise ValueError(f"--pixel-size-mm must be > 0, got {a.pixel_size_mm}")
    if a.csv:
        check_output_file(a.csv, "--csv")
    if a.plot:
        check_output_dir(a.plot, "--plot")
    gs = read_inputs(a, "measure")
    ms, errors = measure_many(gs.grains, params_from_args(a), threads=a.threads, warn_resolution=False)
    for i, src, lab, msg in errors:
        print(f"failed {os.path.basename(src)}#{lab}: {msg}", file=sys.stderr)

    w = resolution_warning(ms)
    if w:
        print(f"warning: {w}", file=sys.stderr)
    good = [m for m in ms if m is not None]
    if not good:
        raise ValueError(f"none of the {len(gs.grains)} grains could be measured (see the failed lines above)")
    rows = [m.row(a.pixel_size_mm) for m in good]
    if a.csv:
        write_csv_atomic(a.csv, rows)
    if a.plot:
        os.makedirs(a.plot, exist_ok=True)
        todo = [(m, g.outline, os.path.join(a.plot, f"{os.path.splitext(os.path.basename(g.source))[0]}_{g.label:04d}.png"))
                for g, m in zip(gs.grains, ms) if m is not None and (a.plot_grains is None or g.label in a.plot_grains)]
        if a.plot_grains is not None:
            missing = sorted(set(a.plot_grains) - {g.label for g, m in zip(gs.grains, ms) if m is not None})
            if missing:
                print(f"warning: --plot-grains: no measured grain labelled {', '.join(map(str, missing))}",
                      file=sys.stderr)
        if a.plot_max is not None:
            todo = todo[:a.plot_max]
        plot_grains(todo, a.threads)
        plot_distribution(good, os.path.join(a.plot, "distribution.png"))
    R = np.array([m.R for m in good])
    S = np.array([m.S for m in good])
    defined = R[np.isfinite(R)]
    summary = {"grains": len(good), "skipped": len(gs.skipped), "notes": len(gs.notes), "failed": len(errors),
               "R_mean": float(defined.mean()) if len(defined) else None,
               "R_std": float(defined.std()) if len(defined) else None,
               "R_undefined": int(np.isnan(R).sum()),
               "S_mean": float(S.mean()), "S_std": float(S.std())}
    if a.pixel_size_mm is not None:
        d = np.array([r["d_mm"] for r in rows])
        summary.update(pixel_size_mm=a.pixel_size_mm, d_mm_median=float(np.median(d)),
                       d_mm_range=[float(d.min()), float(d.max())])
    print(json.dumps(summary, allow_nan=False))
    return 0


def _plot_one(job):
    plot_measurement(*job)
    return job[2]


def plot_grains(jobs: list, threads: int = 0) -> None:
    """One picture per (measurement, outline, path), in parallel processes (matplotlib draws
    on one core) where there are enough to repay starting them."""
    workers = min(threads or os.cpu_count() or 1, max(1, len(jobs) // 8))
    bar = dict(total=len(jobs), desc="plot", unit="grain", disable=not sys.stderr.isatty())
    if workers <= 1:
        for job in tqdm(jobs, **bar):
            _plot_one(job)
        return
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        for _ in tqdm(pool.map(_plot_one, jobs, chunksize=4), **bar):
            pass


def cmd_clump(a) -> int:
    """Clump every grain of the inputs; one JSON line per clump, pictures on request."""
    rp = params(**param_overrides(a))   # (--max-dev here is the clump's, not the roundness one)
    gs = read_inputs(a, "clump")
    if a.label is not None:
        gs.grains = [g for g in gs.grains if g.label == a.label]
        if not gs.grains:
            why = [r for _, lab, r in gs.skipped if lab == a.label]
            raise ValueError(f"no grain labelled {a.label} in the input" + (f": it was skipped ({why[0]})" if why else
                             " (labels are the component numbers of `clumpcore measure`, or a label image's values)"))
    failed = []
    for i, g in enumerate(gs.grains):
        try:
            c = make_clump(g, ar=a.ar, max_dev=a.max_dev or None, roundness=rp)
        except (ValueError, RuntimeError) as e:
            if a.strict:
                raise
            failed.append((g, e))
            print(f"failed {os.path.basename(g.source)}#{g.label}: {e}", file=sys.stderr)
            continue
        print(json.dumps({"source": g.source, "label": g.label, "n_c": c.n_c, "n_corner": c.n_corner,
                          "ar": round(c.ar, 5), "hausdorff": round(c.hausdorff, 5),
                          "R_grain": c.R_grain, "S_grain": c.S_grain, "R": c.R, "S": c.S}))
        if a.plot:
            path = a.plot if len(gs.grains) == 1 else f"{os.path.splitext(a.plot)[0]}_{i:04d}.png"
            os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
            plot_clump(c, path, g.outline)
    if failed:
        print(f"{len(failed)} of {len(gs.grains)} grains could not be clumped (listed above)", file=sys.stderr)
        if len(failed) == len(gs.grains):
            return 1
    return 0
