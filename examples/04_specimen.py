"""Draw a specimen of the paper's IB sand for a 30 x 15 mm vessel from the library of 03."""
import os
import sys

import clumpcore as cc
from clumpcore.plots import plot_specimen
from clumpcore.specimen import compare, preset

out = sys.argv[1] if len(sys.argv) > 1 else "out/examples"
psd, shape, _ = preset("IB")
with cc.ClumpLibrary.open(os.path.join(out, "library.h5")) as lib:
    spec = cc.make_specimen(lib, psd, shape, vessel_mm=(30, 15), porosity=0.2, seed=0, empty="nearest")
ks = compare(spec, psd, shape)
spec.save(os.path.join(out, "specimen.h5"))
plot_specimen(spec, psd, shape, os.path.join(out, "specimen.png"), ks)
print(f"{spec.N} particles; KS distance of sizes {ks['ks_size_by_volume']:.3f}, R {ks['ks_R_by_number']:.3f}, "
      f"S {ks['ks_S_by_number']:.3f}")
assert spec.N > 50
