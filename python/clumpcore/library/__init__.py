"""The clump library: clumps indexed by roundness and sphericity in one HDF5 file.

``format`` (the file: layout, records, writing it from build parts), ``build`` (the work list,
the process pool or Dask client, the resumable build and extension passes), ``store``
(``ClumpLibrary``: opening, validating, querying) and ``default`` (the default library and where
its data live)."""
from .build import BuildLock, items_from, process_pool
from .default import default_data_dir, default_library_path, extend_for_presets, open_default_library
from .format import FORMAT, FORMAT_VERSION, QUANTUM, LibraryClump, key_of
from .store import ClumpLibrary

__all__ = ["ClumpLibrary", "LibraryClump", "FORMAT", "FORMAT_VERSION", "QUANTUM", "key_of", "BuildLock",
           "items_from", "process_pool", "default_data_dir", "default_library_path", "extend_for_presets",
           "open_default_library"]
