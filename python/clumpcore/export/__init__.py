"""Exports for other programs, one module per target: ``csv_json`` (CSV / JSON, the CLUMP
toolbox convention), ``lammps`` (molecule templates, scenes), ``lammps_shear`` (the direct shear
test as a LAMMPS run), ``yade``, ``liggghts``, ``pfc``; ``common`` holds what they share and
``clumpcore.vtk`` the ParaView snapshots. Everything public is re-exported here."""
from ..vtk import VTKRecorder, read_pvd, write_vtu
from .common import read_dump, union_moments
from .csv_json import (
                       clump_to_csv,
                       clump_to_json,
                       read_circles_csv,
                       specimen_to_csv,
                       specimen_to_json,
    templates_to_csv,
    templates_to_json,
                       world_to_csv,
                       world_to_json,
)
from .lammps import lammps_molecule, read_lammps_bodies_dump, read_lammps_molecule, to_lammps, write_rigid_infile
from .liggghts import specimen_templates, to_liggghts
from .pfc import read_pfc, to_pfc
from .yade import to_yade

__all__ = ["to_pfc", "read_pfc", "union_moments", "to_yade", "to_liggghts", "specimen_templates", "read_dump",
           "write_vtu", "VTKRecorder", "read_pvd", "clump_to_csv", "clump_to_json", "specimen_to_csv", "to_lammps",
           "lammps_molecule", "read_lammps_molecule", "read_lammps_bodies_dump", "write_rigid_infile",
           "specimen_to_json", "templates_to_csv", "templates_to_json", "world_to_csv", "world_to_json", "read_circles_csv"]
