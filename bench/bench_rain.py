"""The engine while raining: steps per second from one mid-rain state, this build against a baseline.

    .venv/bin/python bench/bench_rain.py                              # this build only
    .venv/bin/python bench/bench_rain.py --baseline /tmp/oldpkg       # and a baseline package

Raining is the direct shear test's costliest stage per step: bodies falling at metres per second
use up the neighbour-list skin in a few steps, so the lists are rebuilt (and the stability guard
recomputed) every few steps. The state is the IB specimen of the --scale box (seed 0) rained
for --before steps as the protocol rains it (made once with this build and cached; the same
file for every run; the rain checkpoint of bench_shear.py's scale run at that step is the same
state). Each row runs --steps steps from it in a fresh process, --reps times (median), on 1 and 2
threads, at the engine's own skin and at the protocol's rain skin (3x). ``--baseline DIR``: a
folder holding another version's ``clumpcore`` package (e.g. an unpacked wheel, or a copy of
the installed package with its own ``_core`` module); its rows run the same state. The state
hash after the steps is printed: equal hashes mean identical trajectories.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import emit  # noqa: E402

WORK = Path(__file__).resolve().parent / ".cache" / "rain"

RUN = r"""
import json, sys, time
import numpy as np
import clumpcore
from clumpcore import dem
path, th, f, n = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
w, attrs, arrays = dem.load_checkpoint(path)
p = w.params
p.threads = th
# f x the engine's automatic skin (0.15 x the median pebble radius; 1: the automatic one itself)
p.skin = 0.0 if f == 1.0 else f * 0.15 * float(np.median(w.pebble_radii))
w.params = p
w.step(0)
r0, t = w.rebuilds, time.perf_counter()
w.step(n)
dt = time.perf_counter() - t
print(json.dumps({"version": clumpcore.__version__, "s": dt, "rebuilds": w.rebuilds - r0,
                  "hash": str(w.state_hash()), "pebbles": int(w.n_pebbles)}))
"""


def make_state(scale: float, before: int, path: Path) -> None:
    from clumpcore.shear import DirectShear, ShearConfig, make_shear_specimen
    from clumpcore.library import open_default_library

    cfg = ShearConfig(scale=scale)      # seed 0: bench_shear.py's scales run rains the same way
    with open_default_library(False) as lib:
        spec, psd = make_shear_specimen(cfg, lib)
    ds = DirectShear(spec, cfg, None, False, psd=psd)
    w = ds.build_world()
    ds.start_rain()
    w.step(before)
    path.parent.mkdir(parents=True, exist_ok=True)
    w.save_checkpoint(path, {"scale": scale, "steps": before})


def run(pkg: str | None, path: Path, threads: int, skin: float, steps: int) -> dict:
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    if pkg:
        env["PYTHONPATH"] = pkg + os.pathsep + env.get("PYTHONPATH", "")
    out = subprocess.run([sys.executable, "-c", RUN, str(path), str(threads), str(skin), str(steps)],
                         env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scale", type=float, default=1.0, help="box scale of the specimen (1: the paper's box)")
    ap.add_argument("--before", type=int, default=200_000, help="rain steps before the timed ones")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--baseline", help="folder holding another version's clumpcore package")
    ap.add_argument("--out", type=Path)
    a = ap.parse_args()
    path = WORK / f"rain_s{a.scale:g}_{a.before}.h5"
    if not path.exists():
        print(f"making the mid-rain state {path} (once)", file=sys.stderr)
        make_state(a.scale, a.before, path)
    rows = []
    for name, pkg in (("current", None), ("baseline", a.baseline)):
        if name == "baseline" and not pkg:
            continue
        for threads in (1, 2):
            for skin in (1.0, 3.0):
                reps = [run(pkg, path, threads, skin, a.steps) for _ in range(a.reps)]
                s = sorted(r["s"] for r in reps)[len(reps) // 2]
                row = {"build": name, "version": reps[0]["version"], "threads": threads, "skin_x": skin,
                       "s": s, "steps_per_s": a.steps / s, "pebble_steps_per_s": reps[0]["pebbles"] * a.steps / s,
                       "rebuilds": reps[0]["rebuilds"], "hash": reps[0]["hash"],
                       "same_hash_every_rep": len({r["hash"] for r in reps}) == 1}
                rows.append(row)
                print(json.dumps(row), file=sys.stderr, flush=True)
    out = {"date": time.strftime("%Y-%m-%d"), "state": str(path), "steps": a.steps, "reps": a.reps, "rows": rows}
    base = {(r["threads"], r["skin_x"]): r for r in rows if r["build"] == "baseline"}
    out["speedup_vs_baseline"] = {f"{r['threads']}t_skin{r['skin_x']:g}": base[(r["threads"], 1.0)]["s"] / r["s"]
                                  for r in rows if r["build"] == "current" and (r["threads"], 1.0) in base}
    emit(out, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
