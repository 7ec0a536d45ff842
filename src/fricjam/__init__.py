"""fricjam: jammed packings of frictional Hertz-Mindlin grains, and what makes them solid.

Quick tour::

    import fricjam
    packing = fricjam.prepare(n=256, mu=0.5, pressure=1e-3, seed=0)
    packing.convergence.converged, packing.pressure, packing.z_all
    packing.save("p.h5"); fricjam.Packing.load("p.h5")
    net = fricjam.contact_network(packing)           # z, rattlers, mobilization, Delta z
    modes = fricjam.vibrational_modes(packing)       # translations + rotations, rattlers removed
    dos = fricjam.density_of_states([modes])         # frequencies / p^(1/6)
    moduli = fricjam.elastic_moduli(packing)         # K, G, tensor by linear response
    check = fricjam.strain_experiment(packing)       # the same by a small-strain DEM run
"""

import logging

__version__ = "0.1.0"

from .contact import ContactLaw  # noqa: E402
from .engine import Engine  # noqa: E402
from .dos import DensityOfStates, density_of_states  # noqa: E402
from .dynamical import DynamicalMatrix, dynamical_matrix  # noqa: E402
from .elasticity import FloppyNetworkError, Moduli, elastic_moduli  # noqa: E402
from .fits import PowerLaw, fit_offset_power_law, fit_power_law  # noqa: E402
from .interchange import read_lammps, read_xyz, write_gsd, write_lammps, write_xyz  # noqa: E402
from .io import load_modes, load_packing, save_modes, save_packing  # noqa: E402
from .modes import Modes, vibrational_modes  # noqa: E402
from .network import Network, contact_network  # noqa: E402
from .collapse import OmegaStar, Spectrum, omega_star, window_scan  # noqa: E402
from .packing import Convergence, Packing  # noqa: E402
from .protocol import Protocol, Tolerances, prepare  # noqa: E402
from .strain import StrainResponse, strain_experiment  # noqa: E402

__all__ = ["ContactLaw", "Convergence", "DensityOfStates", "DynamicalMatrix", "Engine",
           "FloppyNetworkError", "Modes", "Moduli", "Network", "OmegaStar", "Packing", "PowerLaw",
           "Protocol", "Spectrum", "StrainResponse", "Tolerances", "contact_network",
           "density_of_states", "dynamical_matrix", "elastic_moduli", "fit_offset_power_law",
           "fit_power_law", "load_modes", "load_packing", "omega_star", "prepare", "read_lammps",
           "read_xyz", "save_modes", "save_packing", "strain_experiment", "vibrational_modes",
           "window_scan", "write_gsd", "write_lammps", "write_xyz", "__version__"]

logging.getLogger(__name__).addHandler(logging.NullHandler())
