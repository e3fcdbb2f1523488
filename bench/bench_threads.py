"""Two threads against one on small and large scenes, by the engine's parallel threshold.

    .venv/bin/python bench/bench_threads.py [--baseline DIR] [--mins 2048 8192 32768]

Small scenes lose time on two threads when their loops are too short to split; the engine runs
a step on one thread below `parallel_min` (0.8.0: one decision per step from the step's work,
pebbles plus listed pairs; before: each loop by its own length, 2,048 by default). For each
scene: pebble-steps per second on one thread and on two at each threshold (best of --reps, in a
fresh process per scene, --steps steps after a warm-up). Scenes: the packed uniform scenes of
bench/regress.py (300 and 1,000 clumps, 8 pebbles each; packed once and cached), the
consolidated box of its short shear, and the paper's IB box after 262,000 rain steps
(bench_rain.py's state; each used when cached). A checkpoint carries the threshold it was saved
with (``default_parallel_min``). ``--baseline DIR``: a folder holding another version's
``clumpcore`` package, run on the same scenes at its default threshold.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import emit  # noqa: E402

HERE = Path(__file__).resolve().parent
REGRESS = HERE / ".cache" / "regress" / "work-current"

RUN = r"""
import json, sys, time
import numpy as np
from clumpcore import dem
kind, path, steps, reps = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
mins = [int(v) for v in sys.argv[5].split(",")] if sys.argv[5] else [None]

def world():
    if kind == "uniform":
        n = int(path.split(":")[0])
        w = dem.rain_scene(n_clumps=n, seed=0).world
        w.positions[:] = np.load(path.split(":", 1)[1])
        return w
    return dem.load_checkpoint(path)[0]

def rate(threads, pmin):
    best = 0.0
    for _ in range(reps):
        w = world()
        p = w.params
        p.threads = threads
        if pmin is not None:
            p.parallel_min = pmin
        w.params = p
        w.step(200)
        t = time.perf_counter()
        w.step(steps)
        best = max(best, w.n_pebbles * steps / (time.perf_counter() - t))
    return best

w = world()
out = {"pebbles": int(w.n_pebbles), "bodies": int(w.n_bodies), "default_parallel_min": int(w.params.parallel_min),
       "rate_1t": rate(1, None), "rate_2t": {}}
for m in mins:
    out["rate_2t"][str(m if m is not None else w.params.parallel_min)] = rate(2, m)
print(json.dumps(out))
"""


def scenes() -> dict:
    from clumpcore import dem
    import numpy as np

    out = {}
    for n in (300, 1000):
        path = REGRESS / f"uniform{n}.npy"
        if not path.exists():
            print(f"packing the {n}-clump uniform scene (once)", file=sys.stderr)
            REGRESS.mkdir(parents=True, exist_ok=True)
            s = dem.rain_scene(n_clumps=n, seed=0)
            dem.pack(s.world, ratio=1e-3)
            np.save(path, np.asarray(s.world.positions))
        out[f"uniform {n} clumps"] = ("uniform", f"{n}:{path}")
    for name, ck in (("short shear box (regress)", REGRESS / "shear" / "checkpoints" / "consolidated.h5"),
                     ("IB paper box, mid-rain (bench_rain.py's state)", HERE / ".cache" / "rain" / "rain_s1_262000.h5")):
        if ck.exists():
            out[name] = ("checkpoint", str(ck))
    return out


def run(pkg, kind, path, steps, reps, mins) -> dict:
    env = dict(os.environ)
    env.pop("OMP_NUM_THREADS", None)
    if pkg:
        env["PYTHONPATH"] = pkg + os.pathsep + env.get("PYTHONPATH", "")
    r = subprocess.run([sys.executable, "-c", RUN, kind, path, str(steps), str(reps), ",".join(map(str, mins))],
                       env=env, capture_output=True, text=True, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mins", type=int, nargs="*", default=[2048, 8192, 32768])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--reps", type=int, default=2)
    ap.add_argument("--baseline", help="folder holding another version's clumpcore package")
    ap.add_argument("--out", type=Path)
    a = ap.parse_args()
    rows = []
    for name, (kind, path) in scenes().items():
        cur = run(None, kind, path, a.steps, a.reps, a.mins)
        row = {"scene": name, **{k: cur[k] for k in ("pebbles", "bodies", "default_parallel_min", "rate_1t")},
               "ratio_2t_over_1t": {m: r / cur["rate_1t"] for m, r in cur["rate_2t"].items()}}
        if a.baseline:
            base = run(a.baseline, kind, path, a.steps, a.reps, [])
            row["baseline"] = {"rate_1t": base["rate_1t"], "default_parallel_min": base["default_parallel_min"],
                               "ratio_2t_over_1t": next(iter(base["rate_2t"].values())) / base["rate_1t"]}
        rows.append(row)
        print(json.dumps(row), file=sys.stderr, flush=True)
    emit({"steps": a.steps, "reps": a.reps, "rows": rows}, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
