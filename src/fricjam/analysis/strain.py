"""Small-strain DEM experiment: the cross-check of the linear-response moduli (``physics.md`` 6).

Each unit strain of the Voigt basis (xx, yy, xy) is applied as an affine step ``+eps`` and
``-eps`` to a copy of the packing (:meth:`fricjam.dem.engine.Engine.strain`: cell and positions
deform, the tangential springs of every pair, boundary-crossing ones included, are advanced by the
affine slip), and the grains are relaxed at fixed cell with the engine's FIRE to the force and
torque tolerances.  The measured tensor is ``C = -(sigma(+eps) - sigma(-eps)) / (2 eps)``, and the
moduli follow as in :mod:`fricjam.analysis.elasticity`.

Fully mobilized contacts slide under an arbitrarily small strain in one direction, so their DEM
response is not linear.  ``mobilized="stick"`` (default, the counterpart of the matrix's default)
lifts the Coulomb cap for the experiment, which holds them elastically, and then checks that no
other contact went past its cap (``would_slide``); ``mobilized="slide"`` keeps the packing's
law and reports the contacts that newly reach the cap.  Force-bearing contacts between
non-rattlers that open or close are counted (``contacts_changed``).  Both counts should be zero
for a linear measurement.  ``nonlinearity`` (the relative difference between the ``+`` and ``-``
responses) is ~1e-6 for the force-increment rule ``mindlin/force``; the default
``mindlin_rescale/force`` rescales f_t when a contact unloads, so its + and - responses follow
different branches (at mu = 1 they differ by ~10%, and their average by ~1% from the loading-
branch ``"full"`` linear response).

The stress reference is the unstrained packing relaxed to the same tolerances.

The default step ``eps = 1e-3 (1.4 p)^(2/3)`` is a thousandth of the typical overlap (near-
contacts with gaps below eps <D> close under it: then pass a smaller eps).  The relaxation
tolerances default to 1e-9 (force per <f_n>, torque per <f_n><R>): the contact-force change of a
step is ~1.5 eps / delta of the force, so a residual r gives a relative stress error
~r delta / eps, amplified by soft modes.
"""

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..core.contact import at_coulomb_cap, mobilization, overlap_at_pressure
from ..core.network import MOBILIZED_TOL, contact_network, force_bearing
from ..core.store import jsonable
from ..dem.engine import Engine
from .dynamical import check_converged, unconverged_alias
from .elasticity import STRAINS, moduli_from_tensor

#: treatments of fully mobilized contacts in the experiment
EXPERIMENT_MOBILIZED = ("stick", "slide")
#: names of the Voigt unit strains
STRAIN_NAMES = ("xx", "yy", "xy")


@dataclass(frozen=True)
class StrainResponse:
    """Result of a small-strain experiment.

    Attributes
    ----------
    eps : float
        Strain amplitude.
    tensor : ndarray, shape (3, 3)
        Measured -d sigma / d eps, Voigt (xx, yy, xy; engineering shear) [E_eff].
    bulk, shear, shear_1, shear_2 : float
        K, G, G_1, G_2 from the tensor.
    pressure : float
        Pressure of the unstrained packing.
    nonlinearity : ndarray, shape (3,)
        |d sigma(+) + d sigma(-)| / |d sigma(+) - d sigma(-)| per strain (0 for a linear response).
    contacts_changed : int
        Force-bearing contacts opened or closed, summed over the six runs.
    would_slide, held : int
        Contacts past their Coulomb cap at the end of a run (stick mode: not counting the ``held``
        mobilized ones, which the experiment holds elastically); maximum over runs.
    force_residual : float
        Largest final force residual / <f_n> over the runs.
    steps : int
        Relaxation steps, all runs.
    wall : float
        Wall time [s].
    meta : dict
    """

    eps: float
    tensor: np.ndarray
    bulk: float
    shear: float
    shear_1: float
    shear_2: float
    pressure: float
    nonlinearity: np.ndarray
    contacts_changed: int
    would_slide: int
    held: int
    force_residual: float
    steps: int
    wall: float
    meta: dict = field(default_factory=dict)

    @property
    def ratio(self):
        return self.shear / self.bulk

    def summary(self):
        return jsonable({
            **self.meta, "eps": self.eps, "pressure": self.pressure, "K": self.bulk,
            "G": self.shear, "G1": self.shear_1, "G2": self.shear_2, "G/K": self.ratio,
            "tensor": self.tensor.tolist(), "nonlinearity": self.nonlinearity.tolist(),
            "contacts_changed": self.contacts_changed, "would_slide": self.would_slide,
            "held": self.held, "force_residual": self.force_residual, "steps": self.steps,
            "wall": self.wall,
        })


def default_eps(pressure):
    """A thousandth of the typical overlap, 1e-3 (1.4 p)^(2/3)."""
    return 1e-3 * overlap_at_pressure(pressure)


@unconverged_alias
def strain_experiment(packing, eps=None, *, mobilized="stick", tolerances=None, law=None,
                      max_steps=1_000_000, mobilized_tol=MOBILIZED_TOL, allow_unconverged=False,
                      progress=None):
    """Measure the elastic tensor by straining and relaxing the packing in the DEM engine.

    Parameters
    ----------
    packing : Packing
    eps : float, optional
        Strain amplitude, 0 < eps <= 0.1 <delta> (a tenth of the mean overlap; default
        :func:`default_eps`).
    mobilized : {"stick", "slide"}
        Treatment of fully mobilized contacts (module docstring).
    tolerances : fricjam.dem.settings.Tolerances, optional
        Force and torque tolerances of the relaxations (default 1e-9 each).
    law : ContactLaw, optional
        Contact law of the experiment (default the packing's), e.g. another force-history rule
        reading the same stored spring forces; the kind of history (force or displacement) must
        be the packing's.
    max_steps : int
        Step budget of each relaxation.
    mobilized_tol : float
        Tolerance of a fully mobilized contact (:mod:`fricjam.core.network`).
    allow_unconverged : bool
        Run on a packing that is not converged.
    progress : callable, optional
        Progress callback of :func:`fricjam.prepare`.

    Returns
    -------
    StrainResponse

    Raises
    ------
    ValueError
        For bad input, or if a relaxation misses the tolerances (budget exhausted, or the
        strained packing unjammed).
    """
    from ..dem.criteria import residuals
    from ..dem.protocol import relax
    from ..dem.settings import Protocol, Tolerances

    if mobilized not in EXPERIMENT_MOBILIZED:
        raise ValueError(f"mobilized must be one of {list(EXPERIMENT_MOBILIZED)}, got {mobilized!r}")
    check_converged(packing, allow_unconverged)
    eps = default_eps(packing.pressure) if eps is None else float(eps)
    limit = 0.1 * float(np.mean(packing.overlap))
    if not (0 < eps <= limit):
        raise ValueError(f"eps must be in (0, {limit:.3g}] (a tenth of the mean overlap), got {eps!r}")
    if not (isinstance(max_steps, int) and max_steps > 0):
        raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}")
    tol = tolerances or Tolerances(force=1e-9, torque=1e-9)
    law = law or packing.law
    if (law.tangential == "mindlin") != (packing.law.tangential == "mindlin"):
        raise ValueError(f"law.tangential={law.tangential!r} reads a different spring history than "
                         f"the packing's {packing.law.tangential!r} (displacement vs force)")
    net = contact_network(packing.replace(law=law), mobilized_tol=mobilized_tol)
    mob = packing.contact_pairs[net.mobilized]
    run_law = replace(law, mu=math.inf) if mobilized == "stick" and law.frictional else law
    base = packing.replace(law=run_law)
    protocol = Protocol(**packing.protocol.get("protocol", {}))
    t0 = time.perf_counter()

    def relaxed(strain, what):
        engine = Engine.from_packing(base)
        if strain is not None:
            engine.strain(strain)
        res = relax(engine, run_law, protocol, tol, packing.pressure, max_steps, progress)
        if res is None:
            raise ValueError(f"the relaxation {what} missed the tolerances within {max_steps} "
                             "steps, or the packing unjammed; use a smaller eps or a larger "
                             "max_steps")
        c = engine.contacts()
        return engine, c, residuals(engine, packing.pressure, run_law.frictional, c)

    # the reference: the unstrained packing relaxed to the same tolerances
    engine, c, res = relaxed(None, "of the unstrained packing")
    sigma0, steps, worst = engine.stress(c), engine.steps, res["force_residual"]
    keys0 = _network_keys(packing.n, c, net.rattler)
    at_cap0 = _at_cap(c, law)
    stresses, changed, slide = {}, 0, 0
    for k, name in enumerate(STRAIN_NAMES):
        for sign in (1, -1):
            engine, c, res = relaxed(sign * eps * STRAINS[k], f"after {'+' if sign > 0 else '-'}eps {name}")
            stresses[name, sign] = engine.stress(c)
            changed += len(keys0 ^ _network_keys(packing.n, c, net.rattler))
            if not law.frictional:
                over = np.zeros(len(c.f_n), dtype=bool)
            elif mobilized == "stick":  # past the cap, not counting the held mobilized contacts
                over = (mobilization(c.f_n, c.f_t, law.mu) > 1.0) & ~_in(c.pairs, mob, packing.n)
            else:  # newly at the cap
                over = _in(c.pairs, _at_cap(c, law), packing.n) & ~_in(c.pairs, at_cap0, packing.n)
            # only contacts of the network count (a rattler's contact may carry 1e-10 <f_n>)
            network = force_bearing(c.f_n) & ~net.rattler[c.pairs].any(axis=1)
            slide = max(slide, int((over & network).sum()))
            worst = max(worst, res["force_residual"])
            steps += engine.steps
    tensor = np.zeros((3, 3))
    nonlinear = np.zeros(3)
    for k, name in enumerate(STRAIN_NAMES):
        plus, minus = stresses[name, 1] - sigma0, stresses[name, -1] - sigma0
        d = (plus - minus) / (2 * eps)
        tensor[:, k] = -np.array([d[0, 0], d[1, 1], 0.5 * (d[0, 1] + d[1, 0])])
        nonlinear[k] = np.abs(plus + minus).max() / np.abs(plus - minus).max()
    bulk, shear, g1, g2 = moduli_from_tensor(tensor)
    meta = {"n": packing.n, "mu": packing.mu, "pressure_target": packing.pressure_target,
            "seed": packing.seed, "mobilized": mobilized, "tangential": law.tangential,
            "tolerances": {"force": tol.force, "torque": tol.torque}}
    return StrainResponse(
        eps=eps, tensor=tensor, bulk=bulk, shear=shear, shear_1=g1, shear_2=g2,
        pressure=packing.pressure, nonlinearity=nonlinear, contacts_changed=changed,
        would_slide=slide, held=len(mob) if mobilized == "stick" else 0,
        force_residual=float(worst), steps=int(steps), wall=time.perf_counter() - t0,
        meta=jsonable(meta))


def _at_cap(c, law):
    """Pairs (C', 2) of the contacts of table ``c`` at their Coulomb cap."""
    return c.pairs[at_coulomb_cap(c.f_n, c.f_t, law.mu, 1e-12)]


def _network_keys(n, c, rattler):
    """Force-bearing contacts between non-rattlers of a contact table, as keys i N + j."""
    keep = force_bearing(c.f_n) & ~(rattler[c.pairs[:, 0]] | rattler[c.pairs[:, 1]])
    return set((c.pairs[keep, 0] * n + c.pairs[keep, 1]).tolist())


def _in(pairs, subset, n):
    """Mask of rows of ``pairs`` that appear in ``subset``."""
    return np.isin(pairs[:, 0] * n + pairs[:, 1], subset[:, 0] * n + subset[:, 1])
