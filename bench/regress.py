"""Performance and accuracy regression suite: did a change make anything slower or less accurate?

    .venv/bin/python bench/regress.py --quick                          # against the stored reference
    .venv/bin/python bench/regress.py --against 38dd246                # against a git ref, built here
    .venv/bin/python bench/regress.py --record                         # store as bench/history/<version>.json
    .venv/bin/python bench/regress.py --quick --markdown               # the table for RESULTS.md
    .venv/bin/python bench/regress.py --report bench/history/0.6.0-quick.json --stored bench/history/0.3.0-quick.json
    .venv/bin/python bench/regress.py --history          # regenerate RESULTS.md's tables of every stored run

The suite (each item timed over --reps repeats; medians and spread; accuracy figures ride along):

  measure_256     measurement, one thread, the analytic example shapes at 256 px: s per grain;
                  max |R - exact|, max |S - exact|
  image_to_R      a ~290-px grain's mask traced and measured, one thread: s per grain; max |R - exact|
  measure_clump   measure + make_clump on the same grains: s per grain; min AR reached, max |R_clump - R|
  library_build   ClumpLibrary.build of 2,000 synthetic grains (quick: 300) on all cores: s
  specimen_draw   make_specimen of IB (300 x 150 mm vessel; quick: 100 x 50) from that library: s
  dem_packed      steps of a packed specimen (the short shear's consolidated box), 1 and 2 threads:
                  pebble-steps/s
  dem_uniform     steps of the uniform clump scene (dem.rain_scene, packed), 1 and 2 threads
  restitution     two discs, beta 0.5: |e - exp(-pi beta / sqrt(1 - beta^2))| / e
  shear_short     a short direct shear (GB discs, scale 0.12; full: IB dense, scale 0.12): s; phi_p

The reference is the same suite run in the same invocation on another checkout (--against REF:
a git worktree built into its own venv under bench/.cache/regress/, so machine noise cancels:
the two alternate, --rounds times), or, without --against, the newest stored run in
bench/history/ (this version's baseline, else the newest older version's; marked "stored": an
earlier run on possibly another machine state).
Ratios are current / reference (time: > 1 is slower; rates: < 1 is slower). The exit status is
1 when an accuracy figure is outside its tolerance, an item cannot run, or (with --against only:
both builds timed alternately in one invocation, so the machine's state cancels) a stable item
is more than --fail-slower (1.3) times slower; never on time against a stored run.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
HISTORY = HERE / "history"
CACHE = HERE / ".cache" / "regress"

# accuracy figures: (direction, tolerance); a figure outside fails the run
TOLERANCE = {
    "measure_256.R_err_max": ("<=", 0.03),        # measured 0.022 at >= 200 px (RESULTS.md)
    "measure_256.S_err_max": ("<=", 0.012),
    "image_to_R.R_err_max": ("<=", 0.03),
    "measure_clump.AR_min": (">=", 0.985),         # target 0.995; the shape guard may stop earlier
    "measure_clump.R_clump_err_max": ("<=", 0.06),
    "restitution.e_rel_err": ("<=", 0.01),         # safety 0.005 keeps it under 1 % (tests)
    "shear_short.force_balance": ("<=", 0.15),
}


# ---------------------------------------------------------------------------- the suite
def _timed(f, reps):
    ts, out = [], None
    for _ in range(reps):
        t0 = time.perf_counter()
        out = f()
        ts.append(time.perf_counter() - t0)
    return ts, out


def b_measure(cc, quick, reps, work):
    from clumpcore import synthetic as sy

    shapes = [s for s, _ in sy.example_grains()]
    grains = [cc.grains_from_mask(sy.rasterize(s, 256) > 0).grains[0] for s in shapes]
    ts, ms = _timed(lambda: cc.measure_many(grains, threads=1, progress=False)[0], reps)
    R = [(m.R, s.R) for m, s in zip(ms, shapes) if np.isfinite(s.R)]
    return {"time_s": [t / len(grains) for t in ts], "unit": "s/grain",
            "R_err_max": float(max(abs(a - b) for a, b in R)),
            "S_err_max": float(max(abs(m.S - s.S) for m, s in zip(ms, shapes)))}


def b_image(cc, quick, reps, work):
    """Image to R: the mask of one ~290-px grain traced and measured, one thread (what a user's
    single grain costs, the tracing included: measure_256 starts from traced outlines)."""
    from clumpcore import synthetic as sy

    shapes = [s for s, _ in sy.example_grains()][:3]
    masks = [np.pad(sy.rasterize(s, 290) > 0, 5) for s in shapes]

    def run():
        return [cc.measure_many(cc.grains_from_mask(m).grains, threads=1, progress=False)[0][0] for m in masks]

    ts, ms = _timed(run, reps)
    return {"time_s": [t / len(masks) for t in ts], "unit": "s/grain",
            "R_err_max": float(max(abs(m.R - s.R) for m, s in zip(ms, shapes) if np.isfinite(s.R)))}


def b_clump(cc, quick, reps, work):
    from clumpcore import synthetic as sy

    shapes = [s for s, _ in sy.example_grains()][: 4 if quick else None]
    grains = [cc.grains_from_mask(sy.rasterize(s, 256) > 0).grains[0] for s in shapes]

    def run():
        return [(cc.measure(g), cc.make_clump(g)) for g in grains]

    ts, res = _timed(run, reps)
    # the clump's own R (measured on its outline) against its grain's
    errs = [abs(c.R - c.R_grain) for _, c in res if np.isfinite(c.R) and np.isfinite(c.R_grain)]
    return {"time_s": [t / len(grains) for t in ts], "unit": "s/grain",
            "AR_min": float(min(c.ar for _, c in res)),
            "R_clump_err_max": float(max(errs)) if errs else float("nan"),
            "circles_median": float(np.median([c.n_c for _, c in res]))}


def b_library(cc, quick, reps, work):
    n = 300 if quick else 2000
    path = Path(work) / f"lib{n}.h5"

    def run():
        if path.exists():
            path.unlink()
        cc.ClumpLibrary.build(path, synthetic=n, seed=0, progress=False).close()

    ts, _ = _timed(run, max(1, reps // 2))
    return {"time_s": ts, "unit": "s", "grains": n}


def b_specimen(cc, quick, reps, work):
    from clumpcore.specimen import make_specimen, preset

    n = 300 if quick else 2000
    lib = cc.ClumpLibrary.open(Path(work) / f"lib{n}.h5")
    psd, shape, _ = preset("IB")
    vessel = (100, 50) if quick else (300, 150)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ts, spec = _timed(lambda: make_specimen(lib, psd, shape, vessel_mm=vessel, porosity=0.2, seed=0), reps)
    return {"time_s": ts, "unit": "s", "N": int(spec.N)}


def _steps_rate(w, steps, threads, warmup: int = 0):
    """Pebble-steps per second of ``steps`` steps on ``threads`` threads (after ``warmup``;
    bench_shear.py uses it too)."""
    p = w.params
    p.threads = threads
    w.params = p
    w.step(warmup)
    t0 = time.perf_counter()
    w.step(steps)
    return w.n_pebbles * steps / (time.perf_counter() - t0)


def b_dem_packed(cc, quick, reps, work):
    from clumpcore import dem

    ck = Path(work) / "shear" / "checkpoints" / "consolidated.h5"
    if not ck.exists():
        raise RuntimeError("needs shear_short first")
    steps = 2000 if quick else 10000
    out = {"unit": "pebble-steps/s"}
    for th in (1, 2):
        rates = []
        for _ in range(reps):
            w, _, _ = dem.load_checkpoint(str(ck))
            rates.append(_steps_rate(w, steps, th))
        out[f"rate_{th}t"] = rates
    out["rate"] = out["rate_2t"]
    return out


def b_dem_uniform(cc, quick, reps, work):
    from clumpcore import dem

    n = 300 if quick else 1000
    path = Path(work) / f"uniform{n}.npy"     # the packed poses (plain numpy: any version reads them)
    if not path.exists():
        s = dem.rain_scene(n_clumps=n, seed=0)
        dem.pack(s.world, ratio=1e-3)
        np.save(path, np.asarray(s.world.positions))

    def packed():
        w = dem.rain_scene(n_clumps=n, seed=0).world
        w.positions[:] = np.load(path)
        return w

    steps = 2000 if quick else 10000
    out = {"unit": "pebble-steps/s"}
    for th in (1, 2):
        rates = []
        for _ in range(reps):
            rates.append(_steps_rate(packed(), steps, th))
        out[f"rate_{th}t"] = rates
    out["rate"] = out["rate_2t"]
    return out


def b_restitution(cc, quick, reps, work):
    from clumpcore import dem

    beta = 0.5
    w = dem.World(gravity=(0, 0), safety=0.005)
    w.set_material("particle", friction=0.0, beta_n=beta)
    w.add_disc(-1e-3 - 1e-6, 0, 1e-3)
    w.add_disc(1e-3 + 1e-6, 0, 1e-3)
    v = w.velocities
    v[0, 0], v[1, 0] = 0.1, -0.1
    del v
    t0 = time.perf_counter()
    w.step(20000)
    t = time.perf_counter() - t0
    e = (w.velocities[1, 0] - w.velocities[0, 0]) / 0.2
    exact = float(np.exp(-np.pi * beta / np.sqrt(1 - beta * beta)))
    return {"time_s": [t], "unit": "s", "e": float(e), "e_rel_err": float(abs(e - exact) / exact)}


def b_shear(cc, quick, reps, work):
    from clumpcore.shear import ShearConfig, run_test

    out = Path(work) / "shear"
    if out.exists():
        import shutil

        shutil.rmtree(out)
    # the same test on every version: 0.10.0's relative mass floor, and (from 0.11.0) the box
    # rule waived for this small timing box
    same = {"mass_floor": 0.5} | ({"box_grains": 0.0} if "box_grains" in ShearConfig.__dataclass_fields__ else {})
    cfg = ShearConfig(preset="GB" if quick else "IB", scale=0.12, **same)
    lib = None if quick else str(Path(work) / "lib2000.h5")
    t0 = time.perf_counter()
    ds = run_test(cfg, out=str(out), library=lib, progress=False)
    t = time.perf_counter() - t0
    r = ds.result
    return {"time_s": [t], "unit": "s", "phi_p": float(r.phi_p), "psi_p": float(r.psi_p),
            "N": int(r.N), "force_balance": float(r.force_balance)}


SUITE = [("measure_256", b_measure), ("image_to_R", b_image), ("measure_clump", b_clump), ("library_build", b_library),
         ("specimen_draw", b_specimen), ("restitution", b_restitution), ("shear_short", b_shear),
         ("dem_packed", b_dem_packed), ("dem_uniform", b_dem_uniform)]


def run_suite(quick: bool, reps: int, work: str, only=None) -> dict:
    """The suite in this interpreter (whatever clumpcore it imports); items the installed
    version lacks are recorded as errors, not raised."""
    import clumpcore as cc

    os.makedirs(work, exist_ok=True)
    res = {"version": cc.__version__, "clumpcore_path": os.path.dirname(cc.__file__), "quick": quick,
           "reps": reps, "date": time.strftime("%Y-%m-%d %H:%M"), "items": {}}
    for name, f in SUITE:
        if only and name not in only:
            continue
        t0 = time.perf_counter()
        try:
            r = f(cc, quick, reps, work)
        except Exception as e:   # an older version without the feature, or a failure: recorded
            r = {"error": f"{type(e).__name__}: {e}"}
        r["wall_s"] = time.perf_counter() - t0
        res["items"][name] = r
        done = r.get("error") or f"{r['wall_s']:.1f} s"
        print(f"  {name}: {done}", file=sys.stderr, flush=True)
    return res


# ---------------------------------------------------------------------------- reference and report
def build_reference(ref: str) -> Path:
    """A worktree of ``ref`` with its own venv, built by its own scripts/setup.sh; its python."""
    sha = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", ref], check=True,
                         capture_output=True, text=True).stdout.strip()
    tree = CACHE / f"tree-{sha}"
    py = tree / ".venv" / "bin" / "python"
    if not py.exists():
        CACHE.mkdir(parents=True, exist_ok=True)
        if not tree.exists():
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree), sha], check=True)
        print(f"building {ref} ({sha}) in {tree} (once)", file=sys.stderr)
        subprocess.run(["bash", "scripts/setup.sh"], cwd=tree, check=True)
    return py


def worker(python, quick, reps, work, only) -> dict:
    with tempfile.NamedTemporaryFile("r", suffix=".json", delete=False) as f:
        out = f.name
    cmd = [str(python), str(Path(__file__).resolve()), "--worker", out, "--reps", str(reps), "--work", work]
    if quick:
        cmd.append("--quick")
    if only:
        cmd += ["--only", *only]
    subprocess.run(cmd, check=True, cwd=tempfile.gettempdir())   # not the checkout: import the venv's package
    with open(out) as f:
        res = json.load(f)
    os.unlink(out)
    return res


def merge(runs: list) -> dict:
    """Rounds of one side merged: the repeats of every list pooled, scalars from the last."""
    if len(runs) == 1:
        return runs[0]
    base = json.loads(json.dumps(runs[-1]))
    for name, item in base["items"].items():
        for k, v in item.items():
            if isinstance(v, list):
                item[k] = [x for r in runs for x in r["items"].get(name, {}).get(k, [])]
    return base


def _stat(v):
    v = np.asarray(v, float)
    med = float(np.median(v))
    return med, float((v.max() - v.min()) / med) if med and len(v) > 1 else 0.0


STABLE_SPREAD = 0.3   # an item whose repeats spread more than this (max - min over the median) is not timed for the guard


def compare(cur: dict, ref: dict | None, slower: float | None = None) -> tuple[list, list]:
    """Rows of the table and the failures: accuracy outside its tolerance, an item the current
    build cannot run, and, with ``slower`` (a reference run in the same invocation), a stable
    item (repeats within STABLE_SPREAD in both builds) more than ``slower`` x slower."""
    rows, failures = [], []
    # an item the current build cannot run is a failure, not a row to read past
    failures += [f"{name}: {item['error']}" for name, item in cur["items"].items() if "error" in item]
    for name, item in cur["items"].items():
        r_item = (ref or {}).get("items", {}).get(name, {})
        if "error" in item:
            rows.append((name, "error", item["error"][:60], "", "", ""))
            continue
        key = "rate" if "rate" in item else "time_s"
        med, spread = _stat(item[key])
        if "error" in r_item or key not in r_item:
            rmed, ratio = None, None
        else:
            rmed, rspread = _stat(r_item[key])
            ratio = med / rmed
            if slower and spread <= STABLE_SPREAD and rspread <= STABLE_SPREAD:
                factor = ratio if key == "time_s" else 1.0 / ratio
                if factor > slower:
                    failures.append(f"{name}: {factor:.2f}x slower than the reference (limit {slower:g}x; "
                                    f"{key} {med:.4g} against {rmed:.4g})")
        rows.append((name, key, f"{med:.4g} {item.get('unit', '')}", f"±{spread * 50:.0f} %",
                     f"{rmed:.4g}" if rmed is not None else "n/a",
                     f"{ratio:.2f}" if ratio is not None else "n/a"))
        if "rate_1t" in item:
            m1, s1 = _stat(item["rate_1t"])
            r1 = r_item.get("rate_1t")
            rr = m1 / _stat(r1)[0] if r1 else None
            rows.append((name, "rate_1t", f"{m1:.4g} {item.get('unit', '')}", f"±{s1 * 50:.0f} %",
                         f"{_stat(r1)[0]:.4g}" if r1 else "n/a", f"{rr:.2f}" if rr else "n/a"))
        for k, v in item.items():
            if isinstance(v, (int, float)) and k not in ("wall_s", "grains", "N", "reps"):
                tol = TOLERANCE.get(f"{name}.{k}")
                rv = r_item.get(k)
                ok = ""
                if tol:
                    good = v <= tol[1] if tol[0] == "<=" else v >= tol[1]
                    ok = "ok" if good else "FAIL"
                    if not good:
                        failures.append(f"{name}.{k} = {v:.4g}, tolerance {tol[0]} {tol[1]}")
                rows.append((name, k, f"{v:.4g}", ok, f"{rv:.4g}" if isinstance(rv, (int, float)) else "n/a",
                             f"{tol[0]} {tol[1]}" if tol else ""))
    return rows, failures


def table(rows, cur, ref, how) -> str:
    head = (f"clumpcore {cur['version']} against {ref['version'] if ref else 'nothing'} ({how}); "
            f"{'quick' if cur['quick'] else 'full'} suite, {cur['reps']} repeats")
    L = [head, "", "| item | figure | current | spread or check | reference | ratio or tolerance |",
         "|---|---|---|---|---|---|"]
    L += [f"| {' | '.join(str(c) for c in r)} |" for r in rows]
    return "\n".join(L)


BEGIN, END = "<!-- regress-history:begin (bench/regress.py --history) -->", "<!-- regress-history:end -->"


def _vkey(p: Path):
    return [int(x) if x.isdigit() else 0 for x in p.stem.split("-")[0].split(".")]


def history_table(quick: bool) -> str:
    """Every stored run of one suite (quick or full) in bench/history/, side by side: each item's
    median figure and every accuracy figure, by version."""
    files = sorted((p for p in HISTORY.glob("*.json") if p.stem.endswith("-quick") == quick), key=_vkey)
    runs = [json.loads(p.read_text()) for p in files]
    if not runs:
        return "(no stored runs)"
    by_item: dict = {}                   # item -> its figures, in the order first seen
    unit = {}
    for run in runs:
        for name, item in run["items"].items():
            if "error" in item:
                continue
            keys = ["rate" if "rate" in item else "time_s"] + (["rate_1t"] if "rate_1t" in item else [])
            keys += [k for k, v in item.items() if isinstance(v, (int, float)) and k not in ("wall_s", "grains", "N", "reps")]
            have = by_item.setdefault(name, [])
            have += [k for k in keys if k not in have]
            unit.setdefault(name, item.get("unit", ""))
    rows = [(name, k) for name, ks in by_item.items() for k in ks]

    def cell(run, name, k):
        item = run["items"].get(name)
        if item is None or "error" in item or k not in item:
            return "n/a"
        v = item[k]
        return f"{_stat(v)[0]:.4g}" if isinstance(v, list) else f"{v:.4g}"

    head = "| item | figure | " + " | ".join(f"{r['version']} ({r.get('date', '?')})" for r in runs) + " |"
    L = [f"{'Quick' if quick else 'Full'} suite, stored runs (`bench/history/*{'-quick' if quick else ''}.json`); each run "
         "made at its own time (stored with --record), so time ratios across columns carry the machine's "
         "noise between runs (the same-invocation comparisons are in the sections above); accuracy "
         "figures compare exactly.",
         "", head, "|" + "---|" * (len(runs) + 2)]
    for name, k in rows:
        u = unit.get(name, "") if k in ("rate", "rate_1t", "time_s") else ""
        L.append(f"| {name} | {k}{f' ({u})' if u else ''} | " + " | ".join(cell(r, name, k) for r in runs) + " |")
    return "\n".join(L)


def update_results(path: Path) -> None:
    """Replace the block between the history markers in RESULTS.md with the generated tables."""
    text = path.read_text()
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{path}: no {BEGIN} ... {END} block to fill")
    a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
    block = "\n\n" + history_table(True) + "\n\n" + history_table(False) + "\n\n"
    path.write_text(text[:a] + block + text[b:])


def newest_stored(version: str, quick: bool) -> Path | None:
    """The stored run of the same suite (quick or full) of the newest version in bench/history/
    (this version's own baseline when it has one, else the newest older one)."""
    def key(p):
        return [int(x) if x.isdigit() else 0 for x in p.stem.split("-")[0].split(".")]

    files = sorted((p for p in HISTORY.glob("*.json") if p.stem.endswith("-quick") == quick), key=key)
    return files[-1] if files else None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--reps", type=int, default=None, help="repeats per item (default 3, quick 2)")
    ap.add_argument("--rounds", type=int, default=1, help="with --against: alternate the two this many times")
    ap.add_argument("--against", help="git ref of the reference checkout (built once under bench/.cache/regress)")
    ap.add_argument("--stored", type=Path, help="stored reference JSON (default: the newest stored run in bench/history)")
    ap.add_argument("--only", nargs="*", help="run only these items")
    ap.add_argument("--record", action="store_true", help="write bench/history/<version>[-quick].json")
    ap.add_argument("--json", type=Path, help="write the comparison JSON here")
    ap.add_argument("--markdown", action="store_true", help="print the table only (for RESULTS.md)")
    ap.add_argument("--work", default=str(CACHE / "work"))
    ap.add_argument("--report", type=Path, metavar="HISTORY_JSON",
                    help="run nothing: the table of a stored run (bench/history/...) against --stored, "
                         "for RESULTS.md")
    ap.add_argument("--history", action="store_true",
                    help="run nothing: regenerate the tables of every stored run in bench/RESULTS.md")
    ap.add_argument("--fail-slower", type=float, default=1.3,
                    help="with --against: fail when a stable item is more than this many times slower than the "
                         "reference built and run in the same invocation (0: never; default 1.3)")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.history:
        update_results(HERE / "RESULTS.md")
        print(history_table(True) + "\n\n" + history_table(False))
        return 0
    if a.report:
        with open(a.report) as f:
            cur = json.load(f)
        ref = None
        if a.stored:
            with open(a.stored) as f:
                ref = json.load(f)
        rows, failures = compare(cur, ref)
        print(table(rows, cur, ref, f"stored {a.stored.name}" if a.stored else "no reference"))
        return 1 if failures else 0
    reps = a.reps or (2 if a.quick else 3)
    if a.worker:
        res = run_suite(a.quick, reps, a.work, a.only)
        with open(a.worker, "w") as f:
            json.dump(res, f)
        return 0
    t0 = time.perf_counter()
    cur_runs, ref_runs = [], []
    if a.against:
        ref_py = build_reference(a.against)
        for _ in range(a.rounds):
            cur_runs.append(worker(sys.executable, a.quick, reps, a.work + "-current", a.only))
            ref_runs.append(worker(ref_py, a.quick, reps, a.work + "-reference", a.only))
        how = f"git {a.against}, same invocation, {a.rounds} round(s) alternating"
    else:
        cur_runs.append(worker(sys.executable, a.quick, reps, a.work + "-current", a.only))
    cur = merge(cur_runs)
    ref = merge(ref_runs) if ref_runs else None
    if ref is None:
        path = a.stored or newest_stored(cur["version"], a.quick)
        if path and path.exists():
            with open(path) as f:
                ref = json.load(f)
            how = f"stored {path.name}, an earlier run"
        else:
            how = "no reference stored"
    rows, failures = compare(cur, ref, a.fail_slower if (ref_runs and a.fail_slower > 0) else None)
    text = table(rows, cur, ref, how)
    print(text)
    if failures:
        print("\nfailures (accuracy outside tolerance, an item that cannot run, a stable item too slow):\n  "
              + "\n  ".join(failures))
    out = {"current": cur, "reference": ref, "how": how, "failures": failures,
           "suite_s": time.perf_counter() - t0}
    if not a.markdown:
        print(f"\nsuite: {out['suite_s']:.0f} s")
    if a.json:
        a.json.write_text(json.dumps(out, indent=1))
    if a.record:
        HISTORY.mkdir(exist_ok=True)
        name = cur["version"] + ("-quick" if a.quick else "")
        (HISTORY / f"{name}.json").write_text(json.dumps(cur, indent=1))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
