"""Steps of one saved scene: this build against a baseline package, rate and state hash.

    .venv/bin/python bench/bench_step.py --checkpoint PATH.h5 --baseline DIR
        [--steps 2000] [--reps 3] [--threads 2] [--out FILE.json]

Loads a World checkpoint (any `clumpcore.dem.save_checkpoint` file, e.g. a direct shear test's
``checkpoints/shear.h5``), runs ``--steps`` steps in a fresh process and reports the steps per
second of the stepping alone and the state hash at the end. ``--baseline DIR``: a folder holding
another build's ``clumpcore`` package (a copy of site-packages/clumpcore), run on the same scene;
the runs alternate (baseline, current, baseline, ...) so that a drift in the machine's speed falls
on both. Prints JSON: each run's rate, the medians, current / baseline, and whether every run
ended in the same state (an engine change that is meant to change no value must keep it).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import emit  # noqa: E402

RUN = r"""
import json, sys, time
path, steps, threads, here = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
sys.path.append(here)                      # bench/ for regress._steps_rate (it holds no package)
import clumpcore
from clumpcore import dem
from regress import _steps_rate
t0 = time.perf_counter()
w, attrs, arrays = dem.load_checkpoint(path)
load = time.perf_counter() - t0
# one warm-up step: lists, forces and guard as the resumed run has them
rate = _steps_rate(w, steps, threads, warmup=1) / w.n_pebbles
print(json.dumps({"load_s": load, "wall_s": steps / rate, "steps_per_s": rate, "hash": w.state_hash(),
                  "bodies": w.n_bodies, "pebbles": w.n_pebbles, "package": clumpcore.__file__}))
"""


def run(pkg_dir: str | None, args) -> dict:
    env = dict(os.environ)
    if pkg_dir:
        env["PYTHONPATH"] = os.pathsep.join([pkg_dir] + [v for v in [env.get("PYTHONPATH")] if v])
    r = subprocess.run([sys.executable, "-c", RUN, args.checkpoint, str(args.steps), str(args.threads),
                        str(Path(__file__).resolve().parent)],
                       env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"bench_step: run with {pkg_dir or 'this build'} failed:\n{r.stderr[-2000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", required=True, help="a World checkpoint (.h5)")
    ap.add_argument("--baseline", help="folder holding another build's clumpcore package")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    if not Path(args.checkpoint).is_file():
        raise SystemExit(f"bench_step: no checkpoint at {args.checkpoint}")
    if args.baseline and not (Path(args.baseline) / "clumpcore").is_dir():
        raise SystemExit(f"bench_step: {args.baseline} holds no clumpcore package")
    if args.steps < 1 or args.reps < 1:
        raise SystemExit("bench_step: --steps and --reps must be >= 1")
    runs = {"baseline": [], "current": []}
    for _ in range(args.reps):
        if args.baseline:
            runs["baseline"].append(run(args.baseline, args))
        runs["current"].append(run(None, args))
    out = {"checkpoint": args.checkpoint, "steps": args.steps, "threads": args.threads, "runs": runs}
    for k, v in runs.items():
        if v:
            out[f"{k}_median_steps_per_s"] = statistics.median(r["steps_per_s"] for r in v)
    if args.baseline:
        out["current_over_baseline"] = out["current_median_steps_per_s"] / out["baseline_median_steps_per_s"]
    hashes = {r["hash"] for v in runs.values() for r in v}
    out["same_state"] = len(hashes) == 1
    emit(out, args.out)


if __name__ == "__main__":
    main()
