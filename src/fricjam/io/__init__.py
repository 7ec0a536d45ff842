"""Files other programs read: the modes file (:mod:`fricjam.io.hdf5`) and LAMMPS, XYZ and GSD
(:mod:`fricjam.io.interchange`).  The packing file lives with the packing
(:mod:`fricjam.core.packing`); the names of the former ``fricjam.io`` module stay importable from
here."""

from ..core.packing import FORMAT, SCHEMA, load_packing, save_packing
from ..core.store import atomic_write, check_output_dir, file_format
from .hdf5 import MODES_FORMAT, MODES_SCHEMA, MODES_SCHEMAS, load_modes, save_modes

__all__ = ["FORMAT", "MODES_FORMAT", "MODES_SCHEMA", "MODES_SCHEMAS", "SCHEMA", "atomic_write",
           "check_output_dir", "file_format", "load_modes", "load_packing", "save_modes",
           "save_packing"]
