"""The immutable :class:`Packing`: a static frictional packing and everything needed to analyse it.

Its file (HDF5, ``format = "fricjam-packing"``, schema :data:`SCHEMA`): root attributes
``format``, ``schema``, ``fricjam_version``, scalars (``shape``, ``density``,
``pressure_target``, ``pressure``, ``phi``, ``seed``) and JSON strings ``law``, ``protocol``,
``convergence``; one dataset per array of :class:`Packing` (``positions``, ``radii``, ``cell``,
..., ``contact_history``, ``stress``), float64 except ``contact_pairs`` (int64), each with a
``units`` attribute.  Written atomically (:func:`fricjam.core.store.atomic_write`).
"""

import json
from dataclasses import asdict, dataclass, field, fields, replace
from functools import cached_property
from pathlib import Path

import h5py
import numpy as np

from .contact import ContactLaw, mobilization
from .network import contact_network
from .store import atomic_write, jsonable, open_checked


@dataclass(frozen=True)
class Convergence:
    """How well a packing meets the stopping criteria (all measured on non-rattlers).

    Attributes
    ----------
    converged : bool
        Every criterion below held at once, and kept holding over the stability window.
    pressure_error : float
        |p / p_target - 1|.
    force_residual : float
        max_i |sum_j F_ij| / <f_n>.
    torque_residual : float
        max_i |tau_i| / (<f_n> <R>) (0 without friction).
    kinetic : float
        Kinetic energy per grain / (<f_n> <delta>).
    network_stable : bool
        The set of force-bearing contacts did not change over the last window.
    steps : int
        Time steps taken to make the packing (cumulative along a pressure ladder).
    time : float
        Simulated time [t0 of the final packing's units].
    wall : float
        Wall-clock time [s].
    corrections : int
        Affine radius corrections used to hit the pressure.
    rattlers : int
        Number of rattlers excluded from the checks.
    reason : str
        "converged", or why not (e.g. "step budget exhausted").
    tolerances : dict
        The criteria in force.
    recoveries : int
        Affine re-inflations after the packing unjammed.
    stages : list of dict
        The preparation stage by stage, in order: ``stage`` ("inflate", "relax", "correct",
        "confirm"), ``steps`` and ``wall`` [s] spent in it, ``p_ratio`` (p / p_target at its end)
        and a ``note`` (which correction or recovery).  The steps add up to ``steps`` for an
        independent preparation; along a ladder ``steps`` is cumulative and the stages are
        this target's.  Empty for packings made by fricjam 0.1.
    """

    converged: bool
    pressure_error: float
    force_residual: float
    torque_residual: float
    kinetic: float
    network_stable: bool
    steps: int
    time: float
    wall: float
    corrections: int
    rattlers: int
    reason: str
    tolerances: dict = field(default_factory=dict)
    recoveries: int = 0
    stages: list = field(default_factory=list)


@dataclass(frozen=True, eq=False)
class Packing:
    """A static packing of frictional grains in a periodic cell (lengths in units of <D> = 1).

    Attributes
    ----------
    positions : ndarray, shape (N, 2)
        Centres, wrapped into the cell [length].
    radii : ndarray, shape (N,)
        Radii, number-mean diameter 1 [length].
    cell : ndarray, shape (2, 2)
        Cell matrix, columns are lattice vectors [length].
    angles : ndarray, shape (N,)
        Rotation angles accumulated during preparation [rad].
    velocities : ndarray, shape (N, 2)
        Final velocities [length / t0].
    angular_velocities : ndarray, shape (N,)
        Final angular velocities [rad / t0].
    contact_pairs : ndarray of int64, shape (C, 2)
        Overlapping pairs (i < j); the normal n points from i to j.
    overlap, f_n, f_t, k_n, k_t : ndarray, shape (C,)
        Overlap [length], normal force, tangential force on j along t = z x n [force], normal and
        tangential stiffness [force / length] of each contact.
    contact_history : ndarray, shape (C, 3)
        Tangential spring state (stored force, accumulated slip, previous contact radius; see
        :mod:`fricjam.core.contact`), enough to continue the simulation exactly.
    law : ContactLaw
    shape : str
        Grain shape for masses ("sphere" or "disc").
    density : float
        Mass density.
    pressure_target, pressure : float
        Target and achieved p / (E_eff <D>).
    phi : float
        Packing fraction sum pi R^2 / A.
    stress : ndarray, shape (2, 2)
        Contact stress tensor (compression positive) [E_eff <D>].
    seed : int
        Seed of the preparation.
    protocol : dict
        The preparation parameters.
    convergence : Convergence
    version : str
        fricjam version that made the packing.
    """

    positions: np.ndarray
    radii: np.ndarray
    cell: np.ndarray
    angles: np.ndarray
    velocities: np.ndarray
    angular_velocities: np.ndarray
    contact_pairs: np.ndarray
    overlap: np.ndarray
    f_n: np.ndarray
    f_t: np.ndarray
    k_n: np.ndarray
    k_t: np.ndarray
    contact_history: np.ndarray
    law: ContactLaw
    shape: str
    density: float
    pressure_target: float
    pressure: float
    phi: float
    stress: np.ndarray
    seed: int
    protocol: dict
    convergence: Convergence
    version: str

    ARRAYS = ("positions", "radii", "cell", "angles", "velocities", "angular_velocities",
              "contact_pairs", "overlap", "f_n", "f_t", "k_n", "k_t", "contact_history", "stress")

    def __post_init__(self):
        n = len(self.radii)
        for name in self.ARRAYS:
            arr = np.array(getattr(self, name), dtype=np.int64 if name == "contact_pairs" else np.float64)
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        c = len(self.f_n)
        expect = {"positions": (n, 2), "velocities": (n, 2), "angles": (n,),
                  "angular_velocities": (n,), "cell": (2, 2), "stress": (2, 2),
                  "contact_pairs": (c, 2), "contact_history": (c, 3)}
        expect.update({k: (c,) for k in ("overlap", "f_t", "k_n", "k_t")})
        for name, shp in expect.items():
            if getattr(self, name).shape != shp:
                raise ValueError(f"Packing.{name} must have shape {shp}, got {getattr(self, name).shape}")

    # -- derived quantities -------------------------------------------------------------------
    @property
    def n(self):
        """Number of grains."""
        return len(self.radii)

    @property
    def mu(self):
        """Coulomb friction coefficient."""
        return self.law.mu

    @property
    def area(self):
        from .box import area  # (box.py holds kernels: numba is imported where it is used)

        return area(self.cell)

    @property
    def converged(self):
        return self.convergence.converged

    @cached_property
    def contacts(self):
        """The :class:`~fricjam.core.contacts.Contacts` of the stored state under its own law (one
        evaluation of the force kernel, rows following ``contact_pairs``)."""
        return self.evaluate_contacts()

    def evaluate_contacts(self, law=None):
        """The contacts of the stored state under ``law`` (default: the packing's own), e.g. a
        frictionless packing's springs at mu = inf.

        Raises
        ------
        ValueError
            If the stored contacts no longer overlap as stored (relative 1e-9): positions or radii
            were modified after preparation.  (Pairs that came to overlap anew are not searched
            for here; the DEM engine's neighbour list does that.)
        """
        from .contacts import evaluate_contacts

        c = evaluate_contacts(self.positions, self.radii, self.cell, law or self.law,
                              self.contact_pairs, self.contact_history, self.shape)
        if len(c) != len(self.contact_pairs) or not np.allclose(c.overlap, self.overlap,
                                                                  rtol=1e-9, atol=0.0):
            raise ValueError("the packing's contact list does not match its positions and radii "
                             "(was it modified after preparation?)")
        return c

    @property
    def z_all(self):
        """Force-bearing contacts per grain, rattlers included (2 N_c / N; see
        :func:`fricjam.core.network.contact_network` for the threshold)."""
        return contact_network(self).z_all

    @property
    def mobilization(self):
        """|f_t| / (mu f_n) per contact (:func:`fricjam.core.contact.mobilization`)."""
        return mobilization(self.f_n, self.f_t, self.mu)

    def replace(self, **changes):
        """A copy with some fields replaced (validated again)."""
        return replace(self, **changes)

    def summary(self):
        """Scalar description of the packing (JSON-ready; infinities as the string "inf").

        The network numbers (z of the non-rattlers, rattlers, mobilized fraction, Delta z) are
        those of :func:`fricjam.core.network.contact_network` with its default thresholds.
        """
        net = contact_network(self)
        return jsonable({
            "n": self.n,
            "mu": self.mu,
            "pressure_target": self.pressure_target,
            "pressure": self.pressure,
            "phi": self.phi,
            "contacts": int(len(self.f_n)),
            "z": net.z,
            "z_all": net.z_all,
            "rattlers": int(net.rattler.sum()),
            "rattler_fraction": net.rattler_fraction,
            "mobilized_fraction": net.mobilized_fraction,
            "z_iso": net.z_iso,
            "z_iso_m": net.z_iso_m,
            "delta_z": net.delta_z,
            "shear_stress": float(self.stress[0, 1]),
            "seed": self.seed,
            "converged": self.converged,
            "convergence": asdict(self.convergence),
            "law": self.law.to_dict(),
            "shape": self.shape,
            "version": self.version,
        })

    def save(self, path):
        """Write to one HDF5 file (see :func:`save_packing`)."""
        return save_packing(self, path)

    @classmethod
    def load(cls, path):
        """Read a packing written by :meth:`save`."""
        return load_packing(path)

    def __eq__(self, other):
        if not isinstance(other, Packing):
            return NotImplemented
        for f in fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, np.ndarray):
                if a.shape != b.shape or a.dtype != b.dtype or a.tobytes() != b.tobytes():
                    return False
            elif f.name == "convergence":
                if _without_wall(a) != _without_wall(b):
                    return False
            elif a != b:
                return False
        return True

    __hash__ = None


def _without_wall(conv):
    """A Convergence as a dict without its wall-clock times (which differ between runs)."""
    d = {k: v for k, v in asdict(conv).items() if k != "wall"}
    d["stages"] = [{k: v for k, v in st.items() if k != "wall"} for st in d["stages"]]
    return d


FORMAT = "fricjam-packing"
SCHEMA = 1

_UNITS = {
    "positions": "<D>", "radii": "<D>", "cell": "<D>", "angles": "rad",
    "velocities": "<D>/t0", "angular_velocities": "rad/t0", "contact_pairs": "index",
    "overlap": "<D>", "f_n": "E_eff <D>^2", "f_t": "E_eff <D>^2", "k_n": "E_eff <D>",
    "k_t": "E_eff <D>", "contact_history": "[E_eff <D>^2, <D>, <D>]", "stress": "E_eff <D>",
}


def save_packing(packing, path):
    """Write ``packing`` to the HDF5 file ``path`` (atomically).

    Returns
    -------
    pathlib.Path
        The path written.
    """
    with atomic_write(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["schema"] = SCHEMA
        f.attrs["fricjam_version"] = packing.version
        for key in ("shape", "density", "pressure_target", "pressure", "phi", "seed"):
            f.attrs[key] = getattr(packing, key)
        f.attrs["law"] = json.dumps(packing.law.to_dict())
        f.attrs["protocol"] = json.dumps(packing.protocol)
        f.attrs["convergence"] = json.dumps(asdict(packing.convergence))
        for name in Packing.ARRAYS:
            d = f.create_dataset(name, data=getattr(packing, name))
            d.attrs["units"] = _UNITS[name]
    return Path(path)


def load_packing(path):
    """Read a packing written by :func:`save_packing`.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If it is not a fricjam packing file of a known schema.
    """
    path = Path(path)
    with open_checked(path, FORMAT, SCHEMA, "packing") as f:
        missing = [k for k in Packing.ARRAYS if k not in f] + \
            [k for k in ("law", "protocol", "convergence", "shape", "seed") if k not in f.attrs]
        if missing:
            raise ValueError(f"{str(path)!r} is missing {', '.join(map(repr, missing))}: "
                             "truncated or corrupt packing file")
        try:
            arrays = {name: f[name][()] for name in Packing.ARRAYS}
            scalars = {k: f.attrs[k] for k in ("density", "pressure_target", "pressure", "phi")}
            return Packing(
                **arrays,
                law=ContactLaw(**json.loads(f.attrs["law"])),
                shape=str(f.attrs["shape"]),
                seed=int(f.attrs["seed"]),
                protocol=json.loads(f.attrs["protocol"]),
                convergence=Convergence(**json.loads(f.attrs["convergence"])),
                version=str(f.attrs["fricjam_version"]),
                **{k: float(v) for k, v in scalars.items()},
            )
        except (KeyError, TypeError, json.JSONDecodeError) as e:
            raise ValueError(f"{str(path)!r} is a corrupt packing file: {e}") from None
