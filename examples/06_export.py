"""Export the consolidated test of 05 to LAMMPS (a data file and an input deck) and to ParaView."""
import os
import sys

from clumpcore import dem, export

out = sys.argv[1] if len(sys.argv) > 1 else "out/examples"
world, attrs, _ = dem.load_checkpoint(os.path.join(out, "shear", "checkpoints", "consolidated.h5"))
for w in range(world.n_walls):
    world.set_wall_velocity(w, (0.0, 0.0))        # LAMMPS takes fixed walls: the box as it stands
info = export.to_lammps(world, os.path.join(out, "lammps"), steps=100)
export.write_vtu(world, os.path.join(out, "consolidated.vtu"))
print(f"LAMMPS: {info['bodies']} bodies, {info['pebbles']} pebbles in {info['folder']}; VTK: consolidated.vtu")
