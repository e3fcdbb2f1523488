"""Make a clump: the same grain as circles (corner circles first, then the medial axis) at the
default area ratio, and the clump's own R and S against the grain's."""
import os
import sys

import clumpcore as cc
from clumpcore import synthetic as sy
from clumpcore.plots import plot_clump

out = sys.argv[1] if len(sys.argv) > 1 else "out/examples"
os.makedirs(out, exist_ok=True)
grain = cc.grains_from_mask(sy.rasterize(sy.rounded_polygon(5, rc=0.2), 200) > 0).grains[0]
c = cc.make_clump(grain, params=cc.ClumpParams(ar=0.995))
print(f"{c.n_c} circles ({c.n_corner} at corners), AR {c.ar:.4f}; R {c.R:.3f} (grain {c.R_grain:.3f}), "
      f"S {c.S:.3f} (grain {c.S_grain:.3f})")
plot_clump(c, os.path.join(out, "clump.png"))
assert abs(c.R - c.R_grain) <= cc.DEFAULT_R_TOL and abs(c.S - c.S_grain) <= cc.DEFAULT_S_TOL
