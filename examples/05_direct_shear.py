"""A small direct shear test of glass beads (discs, no library needed): rain, consolidate at
100 kPa, shear; the results and curves land in OUT/shear."""
import os
import sys

from clumpcore.shear import ShearConfig, run_test

out = sys.argv[1] if len(sys.argv) > 1 else "out/examples"
# a quick look: this box is 4 beads high, under the 6 largest grains a results box needs
# (box_grains; `clumpcore shear` refuses such a box unless told)
cfg = ShearConfig(preset="GB", scale=0.12, seed=0, samples=100, shear_fraction=0.05, box_grains=0.0)
ds = run_test(cfg, out=os.path.join(out, "shear"), progress=False)
r = ds.result
print(f"{r.N} discs, n = {r.n_consolidated:.3f}; phi_p = {r.phi_p:.1f} deg (T/P), "
      f"{r.extra['phi_p_split_plane']:.1f} deg on the split plane; psi_p = {r.psi_p:.1f} deg")
assert 0.05 < r.n_consolidated < 0.35 and 10 < r.phi_p < 70
