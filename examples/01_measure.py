"""Measure a grain: an analytic rounded square rasterised at 256 px, its d, S and R against the
exact values, and a picture of its corner circles."""
import os
import sys

import clumpcore as cc
from clumpcore import synthetic as sy
from clumpcore.plots import plot_measurement

out = sys.argv[1] if len(sys.argv) > 1 else "out/examples"
os.makedirs(out, exist_ok=True)
shape = sy.rounded_polygon(4, apothem=1.0, rc=0.3)           # a rounded square: S 1, R known exactly
grain = cc.grains_from_mask(sy.rasterize(shape, 256) > 0).grains[0]
m = cc.measure(grain)
print(f"d = {m.d:.1f} px, S = {m.S:.3f} (exact 1), R = {m.R:.3f} (exact {shape.R:.3f}), "
      f"{m.n_corners} corners, R reliable: {m.R_reliable}")
plot_measurement(m, grain.outline, os.path.join(out, "grain.png"), title="rounded square")
assert abs(m.R - shape.R) < 0.03 and abs(m.S - 1.0) < 0.02
