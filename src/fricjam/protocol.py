"""Preparation of jammed packings at a target pressure (``physics.md`` 2.4).

:func:`prepare` follows the seed paper's recipe, with fricjam's stricter stopping rules:

1. **Start.** Diameters from the size distribution (mean exactly 1), random sequential addition
   at packing fraction ``phi0`` in a periodic square box, grains at rest.
2. **Inflate.** Damped dynamics (background drag ``gamma`` on v and omega) while all radii grow
   as ``s(t) R0`` with pressure feedback: fast while the system is dilute, then
   ``d ln s / dt = rate_slow (1 - p / p_target)``, deflating on overshoot, until p is within
   ``inflate_tol`` of the target.
3. **Relax and correct.** With the radii fixed, relax (FIRE by default, or the same damped
   dynamics) until the force and torque residuals meet the tolerances; then, if p misses the
   target by more than the pressure tolerance, rescale all radii by a tiny affine factor (a secant
   step in ln s vs ln p) and relax again.
4. **Confirm.** Keep relaxing for a window of steps; the packing is converged when every criterion
   of :class:`Tolerances` holds at the end of the window and the force-bearing contact network
   did not change over it.
5. **Store.** Lengths are rescaled to mean diameter 1 (p / (E_eff <D>) and f_t / f_n are invariant),
   the contact table is re-evaluated on the stored state and the diagnostics are measured on it.

A packing that exhausts ``max_steps`` is returned with ``convergence.converged = False`` and the
reason; it is never passed off as converged.  With ``ladder=True`` one trajectory visits several
ascending target pressures and records a packing at each (cheaper, but frictional packings are
history dependent, so the result differs from independent preparation).
"""

import math
import time
from dataclasses import asdict, dataclass, fields

import numpy as np

from . import __version__
from . import box as _box
from .contact import ContactLaw, hertz
from .engine import Engine, NonFiniteError, random_sequential_addition
from .grains import DISTRIBUTIONS, check_shape, diameters, masses
from .integrate import MODE_FIRE, MODE_MD, Control
from .network import force_bearing, rattlers
from .packing import Convergence, Packing

RELAX_METHODS = ("fire", "damped")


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
    gamma_factor : float
        See ``gamma`` (default 0.3, project decision 4).
    gamma_rot : float or None
        Drag rate on omega [1/t0]; None: same as the translational rate.
    rate_fast : float
        Inflation rate d ln s / dt while p < p_switch p_target [1/t0].
    rate_slow : float or None
        Feedback gain near the target [1/t0]; None: ``slow_factor * delta_t * w0`` with the
        target overlap delta_t = (1.4 p)^(2/3) (the quasi-static condition of ``physics.md`` 2.4).
    slow_factor : float
        See ``rate_slow``.
    p_switch : float
        Fraction of the target pressure below which inflation is fast.
    inflate_tol : float
        The inflation stage ends once |p / p_target - 1| < inflate_tol.
    relax : {"fire", "damped"}
        Relaxation at fixed radii: FIRE (Bitzek et al. 2006) or the damped dynamics.
    c_dt : float
        Time step dt = c_dt / sqrt(max_i sum_c (k_n + k_t/c_I) / m_i) of the damped dynamics.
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
    """

    phi0: float = 0.4
    distribution: str = "uniform"
    dmin: float = 0.8
    dmax: float = 1.2
    size_ratio: float = 1.4
    shape: str = "sphere"
    gamma: float | None = None
    gamma_factor: float = 0.3
    gamma_rot: float | None = None
    rate_fast: float = 1e-3
    rate_slow: float | None = None
    slow_factor: float = 0.05
    p_switch: float = 0.01
    inflate_tol: float = 0.02
    relax: str = "fire"
    c_dt: float = 0.15
    c_fire: float = 0.5
    skin: float = 0.25
    chunk: int = 500
    max_steps: int = 3_000_000
    max_corrections: int = 40

    def __post_init__(self):
        check_shape(self.shape)
        if self.distribution not in DISTRIBUTIONS:
            raise ValueError(f"distribution must be one of {DISTRIBUTIONS}, got {self.distribution!r}")
        if self.relax not in RELAX_METHODS:
            raise ValueError(f"relax must be one of {RELAX_METHODS}, got {self.relax!r}")
        if not (0 < self.phi0 < 0.6):
            raise ValueError(f"phi0 must be in (0, 0.6) for random sequential addition, got {self.phi0!r}")
        positive = ("dmin", "dmax", "size_ratio", "gamma_factor", "rate_fast", "slow_factor",
                    "p_switch", "inflate_tol", "c_dt", "c_fire", "skin", "chunk", "max_steps")
        for name in positive + ("gamma", "gamma_rot", "rate_slow"):
            v = getattr(self, name)
            if v is None and name not in positive:
                continue
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"protocol parameter {name} must be a positive number, got {v!r}")
        if self.c_dt >= 1 or self.c_fire >= 1:
            raise ValueError("c_dt and c_fire must be below 1 (velocity Verlet stability)")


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
    ps = [_check_target(p) for p in np.atleast_1d(pressures)]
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


def _w0(p):
    return 1.5 * p ** (1.0 / 6.0)


def _control(engine, protocol, p_target, law, mode, inflate):
    """Kernel control numbers for the current state (rates in 1/t0 of the current <D>)."""
    s = engine.scale
    w0 = _w0(p_target) / s  # 1 / time in current units (t0 grows with <D> = s)
    gamma = (protocol.gamma / s if protocol.gamma is not None else protocol.gamma_factor * w0)
    gamma_r = protocol.gamma_rot / s if protocol.gamma_rot is not None else gamma
    delta_t = (1.4 * p_target) ** (2.0 / 3.0)
    rate_slow = protocol.rate_slow if protocol.rate_slow is not None else \
        protocol.slow_factor * delta_t * _w0(p_target)
    # stiffness floor for dt in the dilute state: a mean grain (R = s/2, R* = s/4) with 4 contacts
    # at the target overlap, from the contact law itself
    m = masses(np.array([0.5 * s]), engine.shape, engine.density)[0][0]
    k = hertz(delta_t * s, 0.25 * s, law.params())[1]
    rate_floor = 4 * k * (1 + law.kt_ratio * engine.inv_ci) / m
    fire = mode == MODE_FIRE
    return Control(mode=mode, gamma=0.0 if fire else gamma, gamma_r=0.0 if fire else gamma_r,
                   dt_fixed=0.0, c_dt=protocol.c_dt, c_fire=protocol.c_fire, rate_floor=rate_floor,
                   skin=engine.skin, inflate=inflate, p_target=p_target, p_switch=protocol.p_switch,
                   rate_fast=protocol.rate_fast, rate_slow=rate_slow,
                   fire_nmin=5, fire_finc=1.1, fire_fdec=0.5, fire_alpha0=0.1, fire_falpha=0.99)


def residuals(engine, p_target, frictional, contacts=None):
    """Convergence measures of the engine's current state (see :class:`Convergence`);
    ``contacts`` is the engine's contact table if already at hand.

    Returns
    -------
    dict
        ``pressure_error``, ``force_residual``, ``torque_residual``, ``kinetic``, ``rattlers``,
        ``network`` (set of force-bearing non-rattler contact keys i * N + j).
    """
    c = engine.contacts() if contacts is None else contacts
    n = engine.n
    if len(c["f_n"]) == 0:
        return {"pressure_error": 1.0, "force_residual": math.inf, "torque_residual": math.inf,
                "kinetic": math.inf, "rattlers": n, "network": frozenset()}
    rat = rattlers(n, c["pairs"], c["f_n"], frictional)
    live = ~rat
    bearing = force_bearing(c["f_n"]) & live[c["pairs"][:, 0]] & live[c["pairs"][:, 1]]
    fmean = float(c["f_n"][bearing].mean()) if bearing.any() else float(c["f_n"].mean())
    rmean = float(engine.radii.mean())
    dmean = float(c["overlap"][bearing].mean()) if bearing.any() else float(c["overlap"].mean())
    fnet = np.sqrt(np.sum(engine.force[live] ** 2, axis=1)) if live.any() else np.zeros(1)
    tnet = np.abs(engine.torque[live]) if live.any() else np.zeros(1)
    m = engine.masses[live]
    ke = 0.5 * (np.sum(m[:, None] * engine.vel[live] ** 2) + np.sum(engine.inertia[live] * engine.omega[live] ** 2))
    keys = c["pairs"][bearing, 0] * n + c["pairs"][bearing, 1]
    return {
        "pressure_error": abs(engine.pressure / p_target - 1.0),
        "force_residual": float(fnet.max(initial=0.0)) / fmean,
        "torque_residual": float(tnet.max(initial=0.0)) / (fmean * rmean) if frictional else 0.0,
        "kinetic": float(ke) / max(int(live.sum()), 1) / (fmean * dmean),
        "rattlers": int(rat.sum()),
        "network": frozenset(keys.tolist()),
    }


def _meets(res, tol, pressure=True):
    ok = res["force_residual"] < tol.force and res["torque_residual"] < tol.torque
    return ok and (not pressure or res["pressure_error"] < tol.pressure)


class _Budget(Exception):
    pass


class _Run:
    """One preparation trajectory (shared by independent preparation and the ladder)."""

    def __init__(self, engine, law, protocol, tol, progress):
        self.engine, self.law, self.protocol, self.tol = engine, law, protocol, tol
        self.progress = progress
        self.relax_mode = MODE_FIRE if protocol.relax == "fire" else MODE_MD
        self.limit = 0

    def steps(self, n, control, stage, p_target):
        e = self.engine
        if e.steps >= self.limit:
            raise _Budget
        try:
            e.run(min(n, self.limit - e.steps), control)
        except NonFiniteError as err:
            err.stage = stage
            raise
        if self.progress is not None:
            self.progress(stage=stage, steps=e.steps, pressure=e.pressure, p_target=p_target,
                          residual=float(np.sqrt(np.max(np.sum(e.force**2, axis=1)))) /
                          max(e.pressure * e.mean_diameter, 1e-300))

    def inflate(self, p_target):
        e, pr = self.engine, self.protocol
        while True:
            ctl = _control(e, pr, p_target, self.law, MODE_MD, True)
            self.steps(pr.chunk, ctl, "inflate", p_target)
            if abs(e.pressure / p_target - 1) < pr.inflate_tol:
                return

    def relax(self, p_target, until):
        """Relax at fixed radii until ``until(residuals)`` holds or the packing unjams
        (p < p_switch p_target); return the residuals."""
        e, pr = self.engine, self.protocol
        ctl = _control(e, pr, p_target, self.law, self.relax_mode, False)
        e.reset_fire(ctl)
        while True:
            self.steps(pr.chunk, ctl, "relax", p_target)
            res = residuals(e, p_target, self.law.frictional)
            if until(res) or e.pressure < pr.p_switch * p_target:
                return res

    def converge(self, p_target):
        """Stages 2-4; returns (residuals, corrections, stable)."""
        e, tol, pr = self.engine, self.tol, self.protocol
        corrections = 0
        while True:
            self.inflate(p_target)
            history = []  # (ln s, ln p) of force-balanced states
            while True:
                res = self.relax(p_target, lambda r: _meets(r, tol, pressure=False))
                if e.pressure < pr.p_switch * p_target:
                    break  # not jammed after all: inflate again
                if res["pressure_error"] >= tol.pressure:
                    if corrections >= pr.max_corrections:
                        return res, corrections, False
                    history.append((math.log(e.scale), math.log(e.pressure)))
                    e.set_scale(math.exp(self._next_log_scale(history, p_target)))
                    corrections += 1
                    continue
                # window: the criteria and the network must persist
                net = res["network"]
                ctl = _control(e, pr, p_target, self.law, self.relax_mode, False)
                done = 0
                while done < tol.window:
                    k = min(pr.chunk, tol.window - done)
                    self.steps(k, ctl, "confirm", p_target)
                    done += k
                res = residuals(e, p_target, self.law.frictional)
                if _meets(res, tol) and res["network"] == net and res["kinetic"] < tol.kinetic:
                    return res, corrections, True

    def _next_log_scale(self, history, p_target):
        ls, lp = history[-1]
        c = self.engine.contacts()
        bearing = force_bearing(c["f_n"])
        delta = c["overlap"][bearing].mean()
        rsum = (self.engine.radii[c["pairs"][bearing, 0]] + self.engine.radii[c["pairs"][bearing, 1]]).mean()
        slope = 1.5 * rsum / delta  # affine estimate of d ln p / d ln s (p ~ delta^(3/2))
        if len(history) >= 2:
            ls0, lp0 = history[-2]
            if ls != ls0:
                secant = (lp - lp0) / (ls - ls0)
                if 0.2 * slope < secant < 5 * slope:
                    slope = secant
        return ls + (math.log(p_target) - lp) / slope


def prepare(n, mu, pressure, seed=0, *, law=None, protocol=None, tolerances=None, ladder=False,
            progress=None):
    """Make jammed packings of frictional grains at target pressures.

    Parameters
    ----------
    n : int
        Number of grains (>= 22 with the default sizes and skin, so that the periodic box is
        wider than three times the largest diameter plus the skin).
    mu : float
        Coulomb friction coefficient (0 <= mu <= inf); ignored if ``law`` is given.
    pressure : float or sequence of float
        Target pressure(s) p / (E_eff <D>), each in (0, 0.1].
    seed : int
        Seed of the random start; the same seed gives bit-identical packings.
    law : ContactLaw, optional
        Full contact law (default ``ContactLaw(mu=mu)``: Hertz-Mindlin, nu = 0, E_eff = 1).
    protocol : Protocol, optional
    tolerances : Tolerances, optional
    ladder : bool
        If True, one trajectory visits the targets in ascending order (pressure ladder);
        otherwise each target is prepared independently from the same random start.
    progress : callable, optional
        Called after every chunk of steps as ``progress(stage=..., steps=..., pressure=...,
        p_target=..., residual=...)``.

    Returns
    -------
    Packing or list of Packing
        One packing per target pressure (a list if ``pressure`` is a sequence), in the order given.
    """
    protocol = Protocol() if protocol is None else protocol
    tolerances = Tolerances() if tolerances is None else tolerances
    law, targets = validate(n, mu, pressure, seed, protocol, tolerances, law)
    single = np.ndim(pressure) == 0

    meta = {"protocol": asdict(protocol), "tolerances": asdict(tolerances), "ladder": bool(ladder)}
    if ladder:
        order = np.argsort(targets, kind="stable")
        run = _Run(_start(n, law, protocol, seed), law, protocol, tolerances, progress)
        out = [None] * len(targets)
        for k in order:
            out[k] = _make_one(run, targets[k], seed, meta)
    else:
        out = [_make_one(_Run(_start(n, law, protocol, seed), law, protocol, tolerances, progress),
                         p, seed, meta) for p in targets]
    return out[0] if single else out


def _start(n, law, protocol, seed):
    """The random dilute start: diameters, random sequential addition at phi0."""
    rng = np.random.default_rng(seed)
    d = diameters(n, rng, protocol.distribution, protocol.dmin, protocol.dmax, protocol.size_ratio)
    r0 = 0.5 * d
    side = math.sqrt(math.pi * np.sum(r0**2) / protocol.phi0)
    pos = np.zeros((n, 2))
    placed = random_sequential_addition(r0, side, rng.uniform(0.0, side, size=(200 * n, 2)), pos)
    if placed < n:
        raise RuntimeError(f"random sequential addition placed only {placed} of {n} grains at "
                           f"phi0={protocol.phi0}; lower phi0")
    return Engine(pos, r0, _box.square(side), law, shape=protocol.shape, skin=protocol.skin)


def _make_one(run, p_target, seed, meta):
    e = run.engine
    t0 = time.perf_counter()
    start_steps = e.steps
    run.limit = start_steps + run.protocol.max_steps
    reason = "converged"
    corrections, stable = 0, False
    try:
        run.inflate(p_target)
        res, corrections, stable = run.converge(p_target)
        if not stable:
            reason = "pressure corrections exhausted"
    except _Budget:
        reason = f"step budget of {run.protocol.max_steps} steps exhausted"
    return _to_packing(e, run, p_target, seed, meta, reason, corrections, stable,
                       time.perf_counter() - t0)


def _to_packing(e, run, p_target, seed, meta, reason, corrections, stable, wall):
    """Rescale the engine state to <D> = 1 and freeze it into a Packing with diagnostics."""
    s = e.scale
    final = e.rescaled()
    c = final.contacts()
    res = residuals(final, p_target, e.law.frictional, c)
    tol = run.tol
    converged = bool(stable and _meets(res, tol) and res["kinetic"] < tol.kinetic)
    if stable and not converged:
        reason = "criteria lost in the final rescale"
    conv = Convergence(
        converged=converged, pressure_error=res["pressure_error"],
        force_residual=res["force_residual"], torque_residual=res["torque_residual"],
        kinetic=res["kinetic"], network_stable=bool(stable), steps=int(e.steps),
        time=float(e.time / s), wall=float(wall), corrections=int(corrections),
        rattlers=res["rattlers"], reason=reason, tolerances=meta["tolerances"])
    return Packing(
        positions=final.pos, radii=final.radii, cell=final.cell, angles=final.theta,
        velocities=final.vel, angular_velocities=final.omega, contact_pairs=c["pairs"],
        overlap=c["overlap"], f_n=c["f_n"], f_t=c["f_t"], k_n=c["k_n"], k_t=c["k_t"],
        contact_history=c["history"], law=e.law, shape=e.shape, density=e.density,
        pressure_target=float(p_target), pressure=final.pressure, phi=final.packing_fraction(),
        stress=final.stress(c), seed=int(seed),
        protocol={k: v for k, v in meta.items() if k != "tolerances"}, convergence=conv,
        version=__version__)
