"""The source paper's parametric studies: direct shear on soils that differ only in roundness,
in sphericity or in gradation (Table 1 of the paper), run as one resumable command.

``run_study(out, scale=0.3, seeds=3)`` runs every (soil, seed) test in its own folder under
``out/tests`` (each resumable from its checkpoints), keeps ``summary.csv`` / ``summary.json``
current after every test, and at the end draws the paper's figures and writes ``report.md``.
"""
from __future__ import annotations

import json
import multiprocessing
import os
import signal
import sys
import threading
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import replace

import numpy as np

from .. import dem
from .._version import __version__
from ..library.default import open_library_for
from ..sampling import supply
from ..shear import BoxTooSmall, DirectShear, ShearConfig, TestStopped, make_shear_specimen, run_test
from ..soils import PAPER_SOILS, SOIL_TABLE, check_preset, is_discs, preset
from .figures import plot_study
from .layout import PLAN_KEYS, finite, test_dir, write_json
from .report import MEASURES, summarize, write_report, write_summary

__all__ = ["run_study", "study_status"]


def _row(soil: str, seed: int, res: dict, drawn: dict | None) -> dict:
    ex = res.get("extra", {})
    wall = res.get("wall_s", {})
    row = {"soil": soil, "seed": seed, "status": "done", **SOIL_TABLE.get(soil, {}),
           "N": res["N"], "n": res["n_consolidated"], "height_mm": res["height_mm"],
           "phi_p": res["phi_p"], "psi_p": res["psi_p"], "phi_p_split": ex.get("phi_p_split_plane"),
           "ux_peak_mm": res["ux_peak_mm"], "I": res["inertial_reached"],
           **{k: res.get(k) for k in MEASURES},
           "wall_s": float(sum(wall.values())) if wall else None}
    if drawn:
        row.update(drawn)
    return {k: finite(v) for k, v in row.items()}


def _drawn_stats(spec) -> dict:
    """Number-mean R and S and the volume-weighted D50 of a drawn specimen."""
    order = np.argsort(spec.d)
    v = np.cumsum(spec.area[order])
    return {"R_drawn": float(np.mean(spec.R)), "S_drawn": float(np.mean(spec.S)),
            "D50_drawn": float(spec.d[order][np.searchsorted(v, 0.5 * v[-1])])}


def _run_one(cfg: ShearConfig | None, d: str, library_path: str | None, threads: int | None = None) -> dict:
    """One test of a study in its folder (started, or continued from its checkpoints): a task
    that runs where it is sent (this process, a local worker process, or a Dask worker sharing the
    file system); ``threads``: its thread count (None: the test's own). Returns {"results": ...}
    or {"error": ..., "traceback": ...}."""
    os.makedirs(d, exist_ok=True)
    try:
        if os.path.isdir(os.path.join(d, "checkpoints")) and os.listdir(os.path.join(d, "checkpoints")):
            run_test(None, out=d, resume=True, progress=False, threads=threads)
        else:
            if threads is not None:
                cfg = replace(cfg, threads=threads)
            run_test(cfg, out=d, library=library_path, progress=False)
        with open(os.path.join(d, "results.json")) as f:
            return {"results": json.load(f)}
    except (dem.SimulationError, ValueError) as e:
        return {"error": f"{type(e).__name__}: {e}", "traceback": traceback.format_exc()}


def soil_scale(soil: str, scale: float, overrides: dict, lib, grow: float = 2.0) -> tuple:
    """(scale, specimen, psd) for ``soil``: the study's scale, or the smallest at which the box is
    at least box_grains x its largest grain high, up to ``grow`` x the study's scale (a box
    beyond that costs more than ``grow``^3 x a test; BoxTooSmall, recorded as the soil's failure)."""
    cfg = ShearConfig(preset=soil, state="dense", scale=scale, seed=0, **overrides)
    try:
        spec, psd = make_shear_specimen(cfg, None if is_discs(soil) else lib)
        return scale, spec, psd
    except BoxTooSmall as e:
        if e.scale_needed is None or e.scale_needed > grow * scale:
            raise
        cfg = replace(cfg, scale=e.scale_needed)
    spec, psd = make_shear_specimen(cfg, None if is_discs(soil) else lib)
    return cfg.scale, spec, psd


def run_study(out: str, scale: float = 0.3, seeds=3, soils=None, library=None,
              resume: bool = False, progress: bool | None = None, overrides: dict | None = None,
              figures: bool = True, run_tests: bool = True, only=None, executor=None, workers: int = 1) -> dict:
    """Run the paper's soils (dense: friction 0 to consolidate, 0.5 to shear; 100 kPa), every
    soil for seed 0 first, then seed 1, ..., so a partial study already covers every soil.

    ``library``: a path, or None for the default library (built once and extended for these
    soils, see ``library.open_default_library``). ``overrides``: ShearConfig fields applied to
    every test. ``resume``: continue a study in ``out`` (finished tests are read back, started
    ones continue from their checkpoints); without it, a folder that already holds a study is
    refused, except for more seeds (``resume`` with a larger ``seeds`` extends the study). ``run_tests=False``
    (with ``resume``) runs nothing: the summary, figures and report
    of the tests finished so far, the others listed as not run. ``only``: soils of the plan whose
    tests this run may start or continue (the cheap ones first, say); the plan, summary, figures
    and report still cover every soil, the others' unfinished tests listed as not run. ``workers``
    (without an ``executor``): tests run at once in that many local processes, each on one thread
    (same results: a test's result does not depend on its thread count). A test that fails (a named SimulationError or ValueError) is recorded with its
    reason and the study goes on; a resumed study retries it. Returns the summary."""
    soils = list(PAPER_SOILS if soils is None else soils)
    for s in soils:
        check_preset(s)
    if isinstance(seeds, dict):
        if set(seeds) != set(soils) or any(int(v) < 1 for v in seeds.values()):
            raise ValueError(f"seeds per soil must give every soil ({', '.join(soils)}) at least 1, got {seeds}")
        seeds = {k: int(seeds[k]) for k in soils}
    elif int(seeds) < 1:
        raise ValueError(f"seeds must be >= 1, got {seeds}")
    else:
        seeds = int(seeds)
    n_seeds = (lambda soil: seeds[soil]) if isinstance(seeds, dict) else (lambda soil: seeds)
    overrides = dict(overrides or {})
    bad = set(overrides) - {f for f in ShearConfig.__dataclass_fields__} | ({"preset", "seed"} & set(overrides))
    if bad:
        raise ValueError(f"not a per-study test setting: {', '.join(sorted(bad))}")
    plan = {"scale": float(scale), "seeds": seeds, "soils": soils, "overrides": overrides}
    if only is not None:
        only = list(only)
        if not only or set(only) - set(soils):
            raise ValueError(f"only: {', '.join(sorted(set(only) - set(soils))) or 'no soil'} given; "
                             f"choose among the study's soils ({', '.join(soils)})")
    ShearConfig(scale=scale, **overrides)            # every setting checked before anything runs
    if int(workers) < 1 or (int(workers) > 1 and executor is not None):
        raise ValueError(f"workers must be >= 1 and, above 1, come without an executor; got {workers}")
    os.makedirs(out, exist_ok=True)
    plan_path = os.path.join(out, "plan.json")
    if resume and not run_tests and not os.path.exists(plan_path):
        raise ValueError(f"{out}: no study here (no plan.json) to report on")
    if os.path.exists(plan_path):
        with open(plan_path) as f:
            old = json.load(f)
        if not resume:
            raise ValueError(f"{out} already holds a study: --resume it, or choose another folder")
        def more_seeds(a, b):
            # a resumed study may ask for more seeds (of every soil, or per soil): its tests stay valid
            if isinstance(a, dict) or isinstance(b, dict):
                a = a if isinstance(a, dict) else {k: a for k in plan["soils"]}
                b = b if isinstance(b, dict) else {k: b for k in plan["soils"]}
                return set(a) == set(b) and all(int(b[k]) >= int(a[k]) for k in a)
            return a is not None and int(b) >= int(a)

        same = {k: old.get(k) for k in PLAN_KEYS if k != "seeds"} == {k: plan[k] for k in PLAN_KEYS if k != "seeds"}
        if not (same and more_seeds(old.get("seeds"), plan["seeds"])):
            raise ValueError(f"{out} holds a study with other settings ({ {k: old.get(k) for k in PLAN_KEYS} }); "
                             "resume it with those, or choose another folder")
    lib, own = open_library_for(soils, library, progress)
    rows = {}
    first = {}   # soil: its seed-0 specimen
    t0 = time.time()
    try:
        # the box of each soil: the study's scale, or larger where its largest grain needs it
        scales, refused = {}, {}
        for soil in soils:
            try:
                scales[soil], first[soil], _ = soil_scale(soil, float(scale), overrides, lib)
            except BoxTooSmall as e:     # its tests are recorded as refused, the study goes on
                scales[soil], refused[soil] = None, str(e)
                _say(progress, f"{soil}: not run: {e}")
        plan = plan | {"soil_scales": scales, "refused": refused}
        write_json(plan_path, plan | {"version": __version__})
        supply_rep = _supply(lib, soils) if lib is not None else {}
        write_json(os.path.join(out, "supply.json"), supply_rep)
        jobs = [(soil, seed) for seed in range(max(n_seeds(s) for s in soils)) for soil in soils
                if seed < n_seeds(soil)]
        to_run = set(soils if only is None else only) if run_tests else set()
        pending = []
        for i, (soil, seed) in enumerate(jobs):
            d = test_dir(out, soil, seed)
            if soil in refused:
                rows[soil, seed] = {"soil": soil, "seed": seed, "status": f"failed: {refused[soil]}",
                                    **SOIL_TABLE.get(soil, {})}
                continue
            cfg = ShearConfig(preset=soil, state="dense", scale=scales[soil], seed=seed, **overrides)
            spec = first[soil] if seed == 0 else make_shear_specimen(cfg, None if is_discs(soil) else lib)[0]
            drawn = _drawn_stats(spec)
            res_path = os.path.join(d, "results.json")
            if os.path.exists(res_path):
                with open(res_path) as f:
                    rows[soil, seed] = _row(soil, seed, json.load(f), drawn)
                continue
            if soil not in to_run:
                rows[soil, seed] = {"soil": soil, "seed": seed, "status": "not run", **SOIL_TABLE.get(soil, {}),
                                    **drawn}
                continue
            pending.append((i, soil, seed, cfg, d, drawn))

        def record(soil, seed, d, drawn, got):
            err_path = os.path.join(d, "error.json")
            if "results" in got:
                if os.path.exists(err_path):
                    os.unlink(err_path)
                rows[soil, seed] = r = _row(soil, seed, got["results"], drawn)
                _say(progress, f"    {soil} seed {seed} done in {(r['wall_s'] or 0) / 60:.1f} min: N {r['N']}, "
                               f"n {r['n']:.3f}, phi_mob {_deg(r.get('phi_mob'))} (split plane), "
                               f"phi_p {r['phi_p']:.1f} (T/P), psi_p {r['psi_p']:.1f}")
            else:
                write_json(err_path, got)
                rows[soil, seed] = {"soil": soil, "seed": seed, "status": f"failed: {got['error']}",
                                    **SOIL_TABLE.get(soil, {}), **drawn}
                _say(progress, f"    {soil} seed {seed} failed: {got['error']}")
            write_summary(out, summarize(_ordered(rows, jobs), plan))

        lib_path = None if lib is None else os.path.abspath(lib.path)
        threads = None
        if executor is None and int(workers) > 1 and len(pending) > 1:
            # local worker processes (spawned: a forked OpenMP runtime can hang), one thread each
            executor = own_pool = ProcessPoolExecutor(min(int(workers), len(pending)),
                                                      mp_context=multiprocessing.get_context("spawn"))
            threads = 1

            def forward(sig, frame):
                # SIGTERM to the study reaches its workers: each stops its test at a chunk's end
                # with a checkpoint (TestStopped, raised here in turn), none is left running
                for proc in list(getattr(own_pool, "_processes", {}).values()):
                    try:
                        os.kill(proc.pid, sig)
                    except (ProcessLookupError, PermissionError):
                        pass

            old_term = signal.signal(signal.SIGTERM, forward) if threading.current_thread() is threading.main_thread() \
                else None
        else:
            own_pool = None
        if executor is None:
            for i, soil, seed, cfg, d, drawn in pending:
                _say(progress, f"[{i + 1}/{len(jobs)}] {soil} seed {seed} (scale {scales[soil]:g})")
                record(soil, seed, d, drawn, _run_one(cfg, d, None if is_discs(soil) else lib_path))
        elif pending:
            # every test a task, run where the executor sends it (a Dask cluster: each worker
            # writes into the test's folder, so the folders must be on a shared file system)
            _say(progress, f"{len(pending)} tests sent to the executor")
            try:
                futs = {executor.submit(_run_one, cfg, os.path.abspath(d), None if is_discs(soil) else lib_path,
                                        threads): (soil, seed, d, drawn) for _, soil, seed, cfg, d, drawn in pending}
                for f in as_completed(futs):
                    soil, seed, d, drawn = futs[f]
                    try:
                        got = f.result()
                    except TestStopped:             # a worker stopped by Ctrl-C or SIGTERM, at a checkpoint
                        raise
                    except Exception as e:          # the task itself was lost (a worker died)
                        got = {"error": f"{type(e).__name__}: {e}", "traceback": traceback.format_exc()}
                    record(soil, seed, d, drawn, got)
            finally:
                if own_pool is not None:
                    own_pool.shutdown(cancel_futures=True)
                    if old_term is not None:
                        signal.signal(signal.SIGTERM, old_term)
        rows = _ordered(rows, jobs)
        summary = summarize(rows, plan)
        summary["study_wall_s_this_run"] = time.time() - t0
        write_summary(out, summary)
        if figures:
            plot_study(out, summary, lib, specimens=first)
        write_report(out, summary, supply_rep)
    finally:
        if own:
            lib.close()
    return summary


def _ordered(rows: dict, jobs: list) -> list:
    return [rows[j] for j in jobs if j in rows]


def study_status(out: str) -> dict:
    """Where the study in ``out`` stands, read from its folder without running or rewriting
    anything: each planned test (in the order the study runs them) done (φp, ψp, n, wall time),
    failed (its error), under way (its stage from its newest checkpoint and, while shearing, how
    far it has come and the provisional φp and ψp: ``DirectShear.status``) or not started."""
    plan_path = os.path.join(out, "plan.json")
    if not os.path.exists(plan_path):
        raise ValueError(f"{out}: no study here (no plan.json)")
    with open(plan_path) as f:
        plan = json.load(f)
    tests = []
    seeds = plan["seeds"]
    per = (lambda soil: int(seeds[soil])) if isinstance(seeds, dict) else (lambda soil: int(seeds))
    for seed in range(max(per(s) for s in plan["soils"])):
        for soil in plan["soils"]:
            if seed >= per(soil):
                continue
            d = test_dir(out, soil, seed)
            row = {"soil": soil, "seed": seed}
            if os.path.exists(os.path.join(d, "results.json")):
                with open(os.path.join(d, "results.json")) as f:
                    res = json.load(f)
                row.update(state="done", phi_p=res["phi_p"], psi_p=res["psi_p"], n=res["n_consolidated"],
                           N=res["N"], wall_s=round(sum(res["wall_s"].values()), 1), version=res.get("version"))
            elif os.path.exists(os.path.join(d, "error.json")):
                with open(os.path.join(d, "error.json")) as f:
                    row.update(state="failed", error=json.load(f).get("error"))
            elif os.path.isdir(os.path.join(d, "checkpoints")) and os.listdir(os.path.join(d, "checkpoints")):
                st = DirectShear.resume(d, progress=False).status()
                row.update(state="under way", stage=st["stage"], steps_done=st["steps_done"],
                           wall_s=round(sum(st["wall_s"].values()), 1))
                if "shear" in st:
                    row.update(ux_mm=st["shear"]["ux_mm"], ux_target_mm=st["shear"]["ux_target_mm"],
                               wall_s_left=st["shear"].get("wall_s_left"))
                if st.get("provisional"):
                    row.update(provisional_phi_p=st["provisional"]["phi_p"],
                               provisional_psi_p=st["provisional"]["psi_p"],
                               still_rising=st["provisional"]["still_rising"])
            else:
                row["state"] = "not started"
            tests.append(row)
    count = {k: sum(t["state"] == k for t in tests) for k in ("done", "failed", "under way", "not started")}
    return {"out": out, "plan": {k: plan.get(k) for k in PLAN_KEYS}, "version": plan.get("version"),
            "tests": tests, "tests_total": len(tests), **{k.replace(" ", "_"): v for k, v in count.items()},
            "wall_s_done": round(sum(t["wall_s"] for t in tests if t["state"] == "done"), 1)}


def _deg(v) -> str:
    return "n/a" if v is None else f"{v:.1f}"


def _say(progress, msg: str) -> None:
    if progress is not False:
        print(msg, file=sys.stderr, flush=True)


def _supply(lib, soils) -> dict:
    out = {}
    for s in soils:
        _, shape, _ = preset(s)
        if shape is not None:
            out[s] = supply(lib.counts(), shape)
    return out
