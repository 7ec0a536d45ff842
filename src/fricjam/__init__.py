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
    mu0plus = fricjam.AnalysisOptions(friction="on")  # one value for every analysis's options
    fricjam.vibrational_modes(frictionless_packing, options=mu0plus)
    check = fricjam.strain_experiment(packing)       # the same by a small-strain DEM run
"""

import logging

from ._version import __version__
from .analysis.collapse import OmegaStar, omega_star, window_scan
from .analysis.dos import DensityOfStates, density_of_states
from .analysis.dynamical import DynamicalMatrix, dynamical_matrix
from .analysis.elasticity import FloppyNetworkError, Moduli, elastic_moduli
from .analysis.fits import PowerLaw, fit_offset_power_law, fit_power_law
from .analysis.modes import Modes, vibrational_modes
from .analysis.options import AnalysisOptions
from .analysis.spectrum import Spectrum
from .analysis.strain import StrainResponse, strain_experiment
from .core.contact import ContactLaw
from .core.network import Network, contact_network
from .core.packing import Convergence, Packing, load_packing, save_packing
from .dem.engine import Engine
from .dem.prepare import prepare
from .dem.protocol import relax
from .dem.settings import Protocol, Tolerances
from .io.hdf5 import load_modes, save_modes
from .io.interchange import read_lammps, read_xyz, write_gsd, write_lammps, write_xyz

__all__ = ["AnalysisOptions", "ContactLaw", "Convergence", "DensityOfStates", "DynamicalMatrix", "Engine",
           "FloppyNetworkError", "Modes", "Moduli", "Network", "OmegaStar", "Packing", "PowerLaw",
           "Protocol", "Spectrum", "StrainResponse", "Tolerances", "contact_network",
           "density_of_states", "dynamical_matrix", "elastic_moduli", "fit_offset_power_law",
           "fit_power_law", "load_modes", "load_packing", "omega_star", "prepare", "read_lammps",
           "read_xyz", "relax", "save_modes", "save_packing", "strain_experiment", "vibrational_modes",
           "window_scan", "write_gsd", "write_lammps", "write_xyz", "__version__"]

logging.getLogger(__name__).addHandler(logging.NullHandler())
