"""State hashes and results of fixed scenes, to compare two builds run one after the other:

    OMP_NUM_THREADS=1 bench/.cache/regress/tree-REF/.venv/bin/python bench/bench_same_state.py
    OMP_NUM_THREADS=1 .venv/bin/python bench/bench_same_state.py

A packed clump scene stepped on, a short GB direct shear test (its final state), and one grain
measured and clumped; equal lines mean the two builds compute the same (bit for bit).
"""
import json
import tempfile

import clumpcore as cc
from clumpcore import dem
from clumpcore.shear import ShearConfig, run_test

sc = dem.rain_scene(300, seed=1)
dem.pack(sc.world)
sc.world.step(2000)
out = {"version": cc.__version__, "rain_scene": sc.world.state_hash()}
with tempfile.TemporaryDirectory() as d:
    ds = run_test(ShearConfig(preset="GB", scale=0.1, seed=0, samples=50, shear_fraction=0.03), out=d, progress=False)
    out["gb_shear_final"] = ds.world.state_hash()
    out["gb_phi_p"] = ds.result.phi_p
g = cc.grains_from_mask(cc.synthetic.rasterize(cc.synthetic.rounded_polygon(5, rc=0.2), 200) > 0).grains[0]
m = cc.measure(g); c = cc.make_clump(g)
out["R"], out["S"], out["clump_circles_sum"] = m.R, m.S, float(c.circles.sum())
print(json.dumps(out))
