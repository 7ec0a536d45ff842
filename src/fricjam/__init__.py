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

import importlib
import logging

from ._version import __version__

#: the public names and the modules that define them, imported on first use (PEP 562), so that
#: ``import fricjam`` and ``fricjam --help`` load neither numba, scipy nor matplotlib
_WHERE = {
    "analysis.collapse": ["OmegaStar", "omega_star", "window_scan"],
    "analysis.dos": ["DensityOfStates", "density_of_states"],
    "analysis.dynamical": ["DynamicalMatrix", "dynamical_matrix"],
    "analysis.elasticity": ["FloppyNetworkError", "Moduli", "elastic_moduli"],
    "analysis.fits": ["PowerLaw", "fit_offset_power_law", "fit_power_law"],
    "analysis.modes": ["Modes", "vibrational_modes"],
    "analysis.options": ["AnalysisOptions"],
    "analysis.spectrum": ["Spectrum"],
    "analysis.strain": ["StrainResponse", "strain_experiment"],
    "core.contact": ["ContactLaw"],
    "core.network": ["Network", "contact_network"],
    "core.packing": ["Convergence", "Packing", "load_packing", "save_packing"],
    "dem.engine": ["Engine"],
    "dem.prepare": ["prepare"],
    "dem.protocol": ["relax"],
    "dem.settings": ["Protocol", "Tolerances"],
    "io.hdf5": ["load_modes", "save_modes"],
    "io.interchange": ["read_lammps", "read_xyz", "write_gsd", "write_lammps", "write_xyz"],
}
_MODULE = {name: module for module, names in _WHERE.items() for name in names}

__all__ = sorted(_MODULE) + ["__version__"]


def __getattr__(name):
    if name not in _MODULE:
        raise AttributeError(f"module 'fricjam' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_MODULE[name]}", __name__), name)
    globals()[name] = value  # once imported, an ordinary attribute
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))


logging.getLogger(__name__).addHandler(logging.NullHandler())
