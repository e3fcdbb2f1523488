"""Build a small library of synthetic grains (resumable; all cores), look clumps up by R and S."""
import os
import sys

import clumpcore as cc

out = sys.argv[1] if len(sys.argv) > 1 else "out/examples"
os.makedirs(out, exist_ok=True)
path = os.path.join(out, "library.h5")
if os.path.exists(path):
    os.unlink(path)
with cc.ClumpLibrary.build(path, synthetic=120, seed=0, progress=False) as lib:
    print(f"{len(lib)} clumps; {100 * lib.coverage():.0f} % of R 0.1-0.9 x S 0.2-1.0 filled")
    rl, sl = lib.nearest(60, 70)
    rec = lib.get(f"{rl}_{sl}_1")
    print(f"nearest to R 0.60, S 0.70: {rec.key} with {len(rec.circles)} circles")
    assert len(lib) > 80
