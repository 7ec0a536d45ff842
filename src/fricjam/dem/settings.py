"""What a preparation is asked for: the :class:`Protocol` (how a packing is made) and the
:class:`Tolerances` (when it is done), the recipes and their version, and the checks of every
input of :func:`fricjam.dem.prepare.prepare` (see :mod:`fricjam.dem.protocol` for the recipe).
"""

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from ..core.contact import ContactLaw
from ..core.grains import DISTRIBUTIONS, check_shape

RELAX_METHODS = ("fire", "damped")
#: the selectable recipes (:mod:`fricjam.dem.protocol`; fricjam 0.1's: :mod:`fricjam.dem.protocol1`)
#: and their versions, stored with every packing and part of every study task's identity
RECIPE_VERSIONS = {"fricjam-5": 5, "fricjam-4": 4, "fricjam-3": 3, "fricjam-2": 2, "fricjam-1": 1,
                   "gentle": 1}
RECIPES = tuple(RECIPE_VERSIONS)
#: version of the default preparation recipe
PROTOCOL_VERSION = RECIPE_VERSIONS[RECIPES[0]]
#: the gentle recipe's dimensionless inflation rates that name a preparation (``kappa``):
#: "gentle" and "fast" (:mod:`fricjam.dem.protocol`, "The gentle recipe")
GENTLENESS = {"gentle": 0.01, "fast": 3.0}
_FRICJAM = {"gamma_factor": 0.3, "grow_max": 0.1, "quench_window": False}
_FRICJAM_2 = {**_FRICJAM, "c_dt": 0.7, "c_fire": 1.0, "max_corrections": 600}
_FRICJAM_3 = {**_FRICJAM_2, "inflate_tol_liquid": 0.5}
RECIPE_DEFAULTS = {
    "fricjam-5": {**_FRICJAM_3, "quench_window": True, "order_min_n": 10_000},
    "fricjam-4": {**_FRICJAM_3, "quench_window": True},
    "fricjam-3": _FRICJAM_3,
    "fricjam-2": _FRICJAM_2,
    "fricjam-1": {**_FRICJAM, "c_dt": 0.15, "c_fire": 0.5, "max_corrections": 40},
    # the contact oscillation critically damped (gamma = 2 w0): no ringing to take sliding
    # contacts off the cap, and no slower than need be (overdamped relaxation times grow as gamma)
    "gentle": {**_FRICJAM_3, "gamma_factor": 2.0, "kappa": GENTLENESS["gentle"], "grow_max": 10.0}}
"""Defaults of the Protocol fields that depend on the recipe (``order_min_n`` is 0 but in
fricjam-5, ``inflate_tol_liquid`` is ``inflate_tol`` but from fricjam-3 on, ``kappa`` is None but
in the gentle recipe)."""
#: Protocol fields added after studies were first stored: left out of a study task's identity
#: while unset (None), so that an old study folder keeps its task ids and resumes
LATER_FIELDS = ("kappa", "descend_from")


@dataclass(frozen=True)
class Tolerances:
    """Stopping criteria, all evaluated on non-rattlers.

    Attributes
    ----------
    pressure : float
        Largest |p / p_target - 1| [dimensionless].
    force : float
        Largest net force on a grain, in units of the mean contact normal force.
    torque : float
        Largest net torque on a grain, in units of <f_n> <R>.
    kinetic : float
        Largest kinetic energy per grain, in units of <f_n> <delta> (mean contact force times mean
        overlap, the elastic energy scale of a contact).
    window : int
        Steps over which the criteria and the contact network must persist.
    """

    pressure: float = 1e-3
    force: float = 1e-6
    torque: float = 1e-6
    kinetic: float = 1e-12
    window: int = 1000

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"tolerance {f.name} must be a positive number, got {v!r}")


@dataclass(frozen=True)
class Protocol:
    """Parameters of the preparation.  Times are in t0 = <D> sqrt(rho / E_eff), lengths in <D>.

    Attributes
    ----------
    phi0 : float
        Packing fraction of the random start.
    distribution : {"uniform", "bidisperse"}
        Size distribution; ``dmin, dmax`` bound the uniform law, ``size_ratio`` is the diameter
        ratio of the 50:50 bidisperse mix.
    shape : {"sphere", "disc"}
        Grain shape for masses and inertia (spheres of unit density by default).
    gamma : float or None
        Background drag rate on v [1/t0]; None: ``gamma_factor * w0(p)``, with the typical contact
        frequency w0 = 1.5 p^(1/6) (``physics.md`` 3).
    gamma_factor : float or None
        See ``gamma``: 0.3 (project decision 4) in the fricjam recipes, 2 (the contact oscillation
        critically damped) in the gentle recipe.
    gamma_rot : float or None
        Drag rate on omega [1/t0]; None: same as the translational rate.
    rate_fast : float
        Largest inflation rate d ln s / dt [1/t0].
    rate_slow : float or None
        Feedback gain near the target [1/t0]; None: ``slow_factor * delta_t * w0`` with the
        target overlap delta_t = (1.4 p)^(2/3) (the quasi-static condition of ``physics.md`` 2.4).
    slow_factor : float
        See ``rate_slow``.
    p_slow : float
        Below ``p_slow`` of the target pressure the inflation rate grows as 1 / p, up to
        ``rate_fast`` (:mod:`fricjam.dem.integrate`).
    grow_max : float or None
        Largest growth of ln s in one step, in units of the target overlap delta_t: 0.1 in the
        fricjam recipes, 10 in the gentle recipe (whose rate ``kappa`` sets the growth, up to
        ``kappa`` of about 30 at the cap).
    p_liquid, phi_liquid : float
        Below the target ``p_liquid``, the inflation runs at the rates of a ``p_liquid`` target
        up to the packing fraction ``phi_liquid`` (below jamming at every mu: phi_J >= 0.76), and
        at the target's rates from there: far from jamming the liquid relaxes on the drag time,
        so its compression need not be quasi-static on the scale of the (tiny) target overlap.
    p_switch : float
        Fraction of the target pressure below which a relaxed packing counts as unjammed.
    inflate_tol : float
        The inflation stage ends once |p / p_target - 1| < inflate_tol.
    inflate_tol_liquid : float or None
        The same for targets below ``p_liquid`` (those reached from a compressed liquid): 0.5 from
        fricjam-3 on, ``inflate_tol`` in the older recipes.  There the inflation at the target's
        rates is not quasi-static (its pressure is mostly dynamic: the first relaxation
        at fixed radii unjams the packing), so its slow last approach to the target is not run
        and the corrections find the jammed state (:mod:`fricjam.dem.protocol`).
    quench_window : bool or None
        After a confirmation window that failed on the kinetic criterion alone (balanced, at the
        target pressure, the network unchanged), stop every grain and run the next window under the
        damped dynamics (True from fricjam-4 on), rather than relax again and open a new window
        under the ``relax`` method (the older recipes).  A quenched window that fails on the kinetic
        criterion again is followed by another (the damped dynamics goes on relaxing the forces);
        one that fails otherwise goes back to the relaxation.  FIRE's velocity along a soft mode of
        a nearly isostatic packing is removed only where F.v turns negative or at a restart, so
        under FIRE such a packing can fail dozens of windows in a row at force residuals inside the
        tolerance.
    order_min_n : int or None
        From this many grains on, the grains of the random start are numbered in spatial order
        (:func:`fricjam.dem.prepare.spatial_order`); 0: never, they keep the order in which random
        sequential addition placed them (uniformly random in space).  10 000 in fricjam-5, 0 in
        the older recipes (fricjam-1 honours it too if it is set).  The numbering is no physics
        (the same start, relabeled), but it is numerics: a grain's contacts are summed in
        another order, so the trajectory is another one at the level of rounding.  It is speed:
        in spatial order a grain's neighbours lie close to it in memory, which on this project's
        machine ran the stepper 2.0-3.0x faster at N = 9e4 (one thread) and the N = 1e5 packing
        2.1x faster; at N = 1e4 the order gained nothing there (benchmarks/README.md, section
        "Protocol 5").
    relax : {"fire", "damped"}
        Relaxation at fixed radii: FIRE 2.0 (Guenole et al. 2020) or the damped dynamics (the
        gentle recipe settles under its own damped dynamics, never by FIRE).
    kappa : float or None
        The gentle recipe's dimensionless inflation rate: the largest ``d ln s / dt`` in target
        overlaps per relaxation time of a contact under the drag,
        ``kappa = (d ln s / dt) tau / delta_t`` (:func:`fricjam.dem.protocol.relaxation_time`;
        ``tau = 1 / w0`` at the gentle recipe's critical damping); :data:`GENTLENESS` names the
        "gentle" and "fast" rates.  None (and not allowed) in the other recipes.
    descend_from : float or None
        The gentle recipe's decompression: a target below this pressure is reached by a gentle
        packing at ``descend_from`` first, then decompressed under the same feedback dynamics
        (the inflation rate of ``kappa`` at the target, negative above it; the drag critical at
        the target, so underdamped by w0(p) / w0(target) above it) to the target and confirmed
        there (:mod:`fricjam.dem.protocol`, "The gentle recipe").  A
        contact that slides while it unloads keeps its force on the shrinking cap, so the
        decompression keeps mobilized contacts mobilized.  Targets at or above it are prepared
        as without it.  None (the default): every target is reached by compression.  Not
        allowed in the other recipes.
    c_dt : float
        Time step dt = c_dt / sqrt(max_i sum_c (k_n + k_t/c_I) / m_i) of the damped dynamics:
        ``omega_max dt`` of the stiffest mode (:mod:`fricjam.dem.integrate`), stable below 2.
    c_fire : float
        Largest FIRE time step, in the same form.
    skin : float
        Verlet skin [<D>].
    chunk : int
        Steps between convergence checks and progress reports.
    max_steps : int
        Step budget per packing (per target along a ladder).
    max_corrections : int
        Largest number of affine pressure corrections.
    max_recoveries : int
        Largest number of re-inflations of a packing that unjammed (recipes 2 to 5).
    recipe : {"fricjam-5", "fricjam-4", "fricjam-3", "fricjam-2", "fricjam-1", "gentle"}
        The preparation recipe (:mod:`fricjam.dem.protocol`): "gentle" inflates at the
        dimensionless rate ``kappa`` under the drag to the target and stops there, with no
        relaxation at fixed radii and no affine correction (:mod:`fricjam.dem.protocol`, "The
        gentle recipe"); fricjam-5 (default) is fricjam-4
        with ``order_min_n`` (the same trajectory, bit for bit, below 10 000 grains); fricjam-4
        is fricjam-3 with ``quench_window`` (the same trajectory up to a confirmation window
        failed on the kinetic criterion alone); fricjam-3 and fricjam-2 differ only in
        ``inflate_tol_liquid`` (and so only below ``p_liquid``); fricjam-1 is fricjam 0.1's
        (:mod:`fricjam.dem.protocol1`, which ignores ``p_slow``, ``grow_max``, ``p_liquid``,
        ``phi_liquid``, ``max_recoveries`` and ``quench_window``).
        ``c_dt``, ``c_fire``, ``max_corrections``, ``inflate_tol_liquid``, ``quench_window`` and
        ``order_min_n`` default to the recipe's values (:data:`RECIPE_DEFAULTS`).
    """

    phi0: float = 0.4
    distribution: str = "uniform"
    dmin: float = 0.8
    dmax: float = 1.2
    size_ratio: float = 1.4
    shape: str = "sphere"
    gamma: float | None = None
    gamma_factor: float | None = None
    gamma_rot: float | None = None
    rate_fast: float = 1e-3
    rate_slow: float | None = None
    slow_factor: float = 0.05
    p_slow: float = 1.0
    grow_max: float | None = None
    p_liquid: float = 1e-4
    phi_liquid: float = 0.7
    p_switch: float = 0.01
    inflate_tol: float = 0.02
    inflate_tol_liquid: float | None = None
    quench_window: bool | None = None
    order_min_n: int | None = None
    relax: str = "fire"
    c_dt: float | None = None
    c_fire: float | None = None
    skin: float = 0.25
    chunk: int = 500
    max_steps: int = 3_000_000
    max_corrections: int | None = None
    max_recoveries: int = 300
    recipe: str = "fricjam-5"
    kappa: float | None = None
    descend_from: float | None = None

    def __post_init__(self):
        if self.recipe not in RECIPES:
            raise ValueError(f"recipe must be one of {RECIPES}, got {self.recipe!r}")
        defaults = {"inflate_tol_liquid": self.inflate_tol, "order_min_n": 0,
                    **RECIPE_DEFAULTS[self.recipe]}
        for name, value in defaults.items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, value)
        check_shape(self.shape)
        if self.recipe != "gentle" and self.kappa is not None:
            raise ValueError(f"protocol parameter kappa (the gentle recipe's inflation rate) needs "
                             f"recipe='gentle', got recipe={self.recipe!r}")
        if self.recipe != "gentle" and self.descend_from is not None:
            raise ValueError(f"protocol parameter descend_from (the gentle recipe's decompression) "
                             f"needs recipe='gentle', got recipe={self.recipe!r}")
        if not isinstance(self.quench_window, bool):
            raise ValueError(f"protocol parameter quench_window must be True or False, got "
                             f"{self.quench_window!r}")
        if self.distribution not in DISTRIBUTIONS:
            raise ValueError(f"distribution must be one of {DISTRIBUTIONS}, got {self.distribution!r}")
        if self.relax not in RELAX_METHODS:
            raise ValueError(f"relax must be one of {RELAX_METHODS}, got {self.relax!r}")
        if not (0 < self.phi0 < 0.6):
            raise ValueError(f"phi0 must be in (0, 0.6) for random sequential addition, got {self.phi0!r}")
        positive = ("dmin", "dmax", "size_ratio", "gamma_factor", "rate_fast", "slow_factor",
                    "p_slow", "grow_max", "p_liquid", "phi_liquid", "p_switch", "inflate_tol",
                    "inflate_tol_liquid", "c_dt", "c_fire", "skin", "chunk", "max_steps",
                    "max_corrections")
        for name in positive + ("gamma", "gamma_rot", "rate_slow", "kappa", "descend_from"):
            v = getattr(self, name)
            if v is None and name not in positive:
                continue
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"protocol parameter {name} must be a positive number, got {v!r}")
        for name in ("max_recoveries", "order_min_n"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"protocol parameter {name} must be an integer >= 0, got {v!r}")
        if self.c_dt >= 2 or self.c_fire >= 2:
            raise ValueError(f"c_dt and c_fire must be below 2 (velocity Verlet stability: omega_max "
                             f"dt < 2), got c_dt={self.c_dt!r}, c_fire={self.c_fire!r}")
        if self.p_slow > 1:
            raise ValueError(f"p_slow must be in (0, 1], got {self.p_slow!r}")
        if self.phi_liquid >= 0.9:
            raise ValueError(f"phi_liquid must be below 0.9 (a liquid, below jamming), got "
                             f"{self.phi_liquid!r}")


def protocol_record(protocol):
    """The Protocol's fields as stored with a packing or a checkpoint and hashed into a study
    task's identity: every field, but those of :data:`LATER_FIELDS` that are unset (so that the
    records of older versions still match)."""
    return {k: v for k, v in asdict(protocol).items() if not (k in LATER_FIELDS and v is None)}


def _check_target(pressure):
    try:
        p = float(pressure)
    except (TypeError, ValueError):
        raise ValueError(f"pressure must be a number, got {pressure!r}") from None
    if not (math.isfinite(p) and p > 0):
        raise ValueError(f"pressure must be a positive finite number, got {pressure!r}")
    if p > 0.1:
        raise ValueError(f"pressure {p!r} is beyond the Hertz regime fricjam supports (p <= 0.1)")
    return p


def validate(n, mu, pressures, seed, protocol, tolerances, law=None):
    """Check every input of :func:`prepare`; raise ValueError naming the offending parameter."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise ValueError(f"n must be an integer, got {n!r}")
    if n < 2:
        raise ValueError(f"n must be >= 2 grains, got {n}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    if not isinstance(protocol, Protocol):
        raise TypeError("protocol must be a Protocol")
    if not isinstance(tolerances, Tolerances):
        raise TypeError("tolerances must be a Tolerances")
    if law is None:
        law = ContactLaw(mu=mu)
    elif not isinstance(law, ContactLaw):
        raise TypeError("law must be a ContactLaw")
    # the values as the user gave them (an error message shows -1, not np.int64(-1))
    given = np.asarray(pressures, dtype=object).ravel().tolist() if np.ndim(pressures) else [pressures]
    ps = [_check_target(p) for p in given]
    if not ps:
        raise ValueError("at least one pressure is needed")
    # the final box must hold a grain and its neighbours without self-interaction
    dmax = protocol.dmax / (0.5 * (protocol.dmin + protocol.dmax)) if protocol.distribution == "uniform" \
        else 2 * protocol.size_ratio / (1 + protocol.size_ratio)
    side = math.sqrt(n * math.pi / 4 / 0.9)  # at phi = 0.9, beyond any jammed state
    need = 3 * (dmax + protocol.skin)
    if side < need:
        n_min = math.ceil(need**2 * 0.9 * 4 / math.pi)
        raise ValueError(f"n={n} is too small: the periodic box (side ~{side:.2f} <D>) must be at least "
                         f"3 x (largest diameter + skin) = {need:.2f} wide; use n >= {n_min}")
    return law, ps
