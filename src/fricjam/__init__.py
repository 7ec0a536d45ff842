"""fricjam: jammed packings of frictional Hertz-Mindlin grains, and what makes them solid.

Quick tour::

    import fricjam
    packing = fricjam.prepare(n=256, mu=0.5, pressure=1e-3, seed=0)
    packing.convergence.converged, packing.pressure, packing.z_all
    packing.save("p.h5"); fricjam.Packing.load("p.h5")
"""

import logging

__version__ = "0.1.0"

from .contact import ContactLaw  # noqa: E402
from .engine import Engine  # noqa: E402
from .io import load_packing, save_packing  # noqa: E402
from .packing import Convergence, Packing  # noqa: E402
from .protocol import Protocol, Tolerances, prepare  # noqa: E402

__all__ = ["ContactLaw", "Convergence", "Engine", "Packing", "Protocol", "Tolerances",
           "load_packing", "prepare", "save_packing", "__version__"]

logging.getLogger(__name__).addHandler(logging.NullHandler())
