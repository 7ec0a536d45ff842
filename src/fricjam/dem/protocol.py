"""Preparation of jammed packings at a target pressure (``physics.md`` 2.4).

:func:`~fricjam.dem.prepare.prepare` follows the seed paper's recipe, radius inflation under linear (background)
damping to the target pressure, with fricjam's stricter stopping rules.  Its stages, each
recorded with its steps and wall time in ``Packing.convergence.stages``:

1. **Start.** Diameters from the size distribution (mean exactly 1), random sequential addition
   at packing fraction ``phi0`` in a periodic square box, grains at rest; from ``order_min_n``
   grains on (fricjam-5: 10 000) the grains are numbered in spatial order, for the cache.
2. **inflate.** Damped dynamics (drag ``gamma`` on v and omega) while all radii grow as
   ``s(t) R0`` with pressure feedback (:mod:`fricjam.dem.integrate`: the linear feedback
   ``d ln s / dt = rate_slow (1 - p / p_target)`` near the target, faster while the pressure is
   below ``p_slow`` of it, deflating on overshoot, never more than ``grow_max`` target overlaps
   per step) until p is within ``inflate_tol`` of the target.  For targets below ``p_liquid``
   the liquid is first compressed at the rates of a ``p_liquid`` target, up to the packing
   fraction ``phi_liquid``: the target's rates, quasi-static on the scale of its tiny overlap,
   would spend most of the run compressing a liquid that relaxes on the drag time.  For those
   targets the inflation at the target's rates ends once p is within ``inflate_tol_liquid``
   (0.5 from fricjam-3 on): its pressure there is mostly dynamic (the relaxation of stage 3 unjams
   the packing whether it stopped at 2 % or at 50 % of the target: measured at p = 1e-6, where
   the last approach from 50 % to 2 % took 70 % of fricjam-2's steps), and the corrections of
   stage 4 find the jammed state either way.
3. **relax.** With the radii fixed, FIRE 2.0 (or the damped dynamics) until the force and torque
   residuals meet the tolerances.  If the pressure falls below ``p_switch`` of the target, the
   packing has unjammed: it is **recovered** by an affine re-inflation (one target overlap in
   ln s, doubled while it keeps unjamming, up to 16) and relaxed again, at most
   ``max_recoveries`` times.
4. **correct.** If p misses the target by more than the pressure tolerance, all radii are
   rescaled by an affine factor and the packing relaxed again.  The step in ln s is Newton's on
   ``p^(2/3)`` (proportional to the mean overlap, so linear in ln s for an affine Hertz
   compression), with the stiffness measured on the packing (the secant through the last two
   relaxed states; before there are two, the affine Hertz estimate, which overestimates it and
   so undershoots), deflating by at most half the overlap at a time, and kept inside the bracket
   of the last relaxed scales above and below the target (bisection when Newton leaves it;
   :meth:`Preparation._next_log_scale`).  A correction after which the packing unjams is
   recovered from as in stage 3, and the record says so.
5. **confirm.** One window of relaxation steps at the end: the packing is converged when every
   criterion of :class:`~fricjam.dem.settings.Tolerances` holds at its end and the force-bearing
   network did not change over it; otherwise back to stage 3.  A window that failed on the kinetic
   criterion alone (forces and torques balanced, pressure at the target, network unchanged) is
   followed, with ``quench_window`` (from fricjam-4 on), by a **quenched** one: every grain is
   stopped and the window runs under the damped dynamics (again after a quenched window that fails
   on the kinetic criterion; back to stage 3 after one that fails otherwise).  FIRE is not a
   dynamics whose kinetic energy measures the distance to equilibrium: along a soft mode of a nearly
   isostatic packing it accelerates on tiny forces, and its velocity is removed only where F.v turns
   negative or at a restart; fricjam-3 has been seen to fail 67 windows in a row (100 000 of a
   packing's 299 000 steps, N = 1000, mu = 0, p = 1e-6) at force residuals inside the tolerance,
   down to 1/25 of it.  Under the damped dynamics from rest the kinetic energy follows the residual
   forces (terminal velocity F / (m gamma)).
6. **Store.** Lengths are rescaled to mean diameter 1 (p / (E_eff <D>) and f_t / f_n are
   invariant), the contact table is re-evaluated on the stored state and the diagnostics are
   measured on it.

A packing that exhausts ``max_steps``, ``max_corrections`` or ``max_recoveries`` is returned with
``convergence.converged = False`` and the reason; it is never passed off as converged.  A
position or force that stops being finite raises :class:`fricjam.dem.engine.NonFiniteError` naming
the step and stage.  With ``ladder=True`` one trajectory visits several ascending target pressures
and records a packing at each (cheaper, but frictional packings are history dependent, so the
result differs from independent preparation).

The trajectory is a function of the engine's arrays and of a small JSON-able record of the
stage machine (:class:`Preparation`), so a preparation can be checkpointed between chunks of
steps and resumed to the same bits (:func:`~fricjam.dem.prepare.prepare` with ``checkpoint=``).

**The gentle recipe** (``Protocol(recipe="gentle")``, issue 28).  The same start and liquid
compression (to ``phi_liquid``, at the rates of a ``max(p_target, p_liquid)`` target, its growth
per step capped by the gentle recipe's ``grow_max``, 10 target overlaps, where the default's 0.1
binds by up to a factor 2), then damped
inflation under the drag ``gamma = 2 w0`` (the contact oscillation critically damped) at the rate
``d ln s / dt = min(1, (1 - x) / x) kappa delta_t / tau`` with ``x = p / p_target`` (the kernel's
ramp with ``rate_fast = rate_slow``, deflating on overshoot), ``tau`` the relaxation time of a
contact under the drag (:func:`relaxation_time`) and ``kappa`` the dimensionless rate, until every
criterion of :class:`~fricjam.dem.settings.Tolerances` holds; then one confirmation window under
the same dynamics (back to the inflation if it fails).  Nothing else: no relaxation at fixed
radii, no FIRE, no affine correction, no quench, so that no artefact of the protocol moves a
sliding contact off its Coulomb cap (a contact loaded on after it stopped sliding is physics).
The damping, not the rate, is what keeps the count of fully mobilized contacts sharp
(benchmarks/README.md, "Gentle packings"): underdamped, the ringing takes sliding contacts off the
cap.  Near the generalized isostaticity line a gently compressed packing creeps (compacts at
constant pressure) and can miss the step budget: at N = 1000 below p ~ 1e-4.  Lower targets are
reached by decompression (``Protocol.descend_from``): the gentle packing at ``descend_from``,
confirmed, then the same feedback dynamics toward the lower target (the rate formula above is
negative for ``x > 1``: the radii shrink at up to kappa target overlaps per relaxation time)
under the drag of the lower target (critical there, underdamped by w0(p) / w0(p_target) above
it: 0.68 at the start of a decade's descent), and the same confirmation window there.  An unloading contact that slides keeps its force on the
shrinking cap, so no sliding contact is moved off it; the step budget covers both legs.

**Protocol versions.** :data:`~fricjam.dem.settings.RECIPE_VERSIONS` numbers the recipes; the
version is stored with every packing and is part of every study task's identity, so that a study
never mixes packings of two recipes.  Version 1 (``fricjam-1``, fricjam 0.1) inflated at
``rate_fast`` up to 1 % of the target pressure and at the feedback rate above it, used
``c_dt = 0.15``, FIRE 1.0 with ``c_fire = 0.5`` and secant corrections without a bracket, and
gave up when the packing unjammed repeatedly; it did not reach p <~ 1e-6.  Version 2
(``fricjam-2``) is this module with ``inflate_tol_liquid = inflate_tol = 0.02``; version 3
(``fricjam-3``) ends the inflation of targets below ``p_liquid`` at 50 % of the target, and is
the same trajectory as version 2, bit for bit, at and above ``p_liquid``.  Version 4
(``fricjam-4``) adds the quenched confirmation window of stage 5, and is the same trajectory as
version 3, bit for bit, until a window fails on the kinetic criterion alone.  Version 5
(``fricjam-5``, the default) numbers the grains of a start of 10 000 or more in spatial order
(``Protocol.order_min_n``): the same start relabeled, so the same physics with the sums over a
grain's contacts in another order, a trajectory that differs from version 4's from the rounding
on; below 10 000 grains it is version 4's, bit for bit.
``benchmarks/compare_protocols.py`` compares each with the one before (z, phi and the mobilized
fraction; benchmarks/README.md).
"""

import math
import time

import numpy as np

from .._version import __version__
from ..core.contact import contact_frequency, hertz, overlap_at_pressure
from ..core.grains import masses
from ..core.network import force_bearing
from ..core.packing import Convergence, Packing
from ..core.store import jsonable
from .criteria import is_balanced, is_converged, residuals
from .engine import NonFiniteError
from .integrate import INFLATE_RAMP, MODE_FIRE, MODE_MD, Control
from .settings import Tolerances


def drag_and_floor(engine, protocol, p_target, law):
    """The drag on v and omega and the time-step stiffness floor for a target pressure, in the
    engine's current units (t0 grows with <D> = s), as ``(gamma, gamma_rot, rate_floor)``.

    The floor is the stiffness rate of a mean grain (R = s/2, R* = s/4) with 4 contacts at the
    target overlap, from the contact law itself: the time step of the dilute state."""
    s = engine.scale
    w0 = contact_frequency(p_target) / s
    gamma = (protocol.gamma / s if protocol.gamma is not None else protocol.gamma_factor * w0)
    gamma_r = protocol.gamma_rot / s if protocol.gamma_rot is not None else gamma
    m = masses(np.array([0.5 * s]), engine.shape, engine.density)[0][0]
    k = hertz(overlap_at_pressure(p_target) * s, 0.25 * s, law.params())[1]
    return gamma, gamma_r, 4 * k * (1 + law.kt_ratio * engine.inv_ci) / m


def relaxation_time(gamma, p):
    """Decay time of a contact's oscillation under the background drag ``gamma`` [1/t0], at the
    typical contact frequency w0 of pressure p [t0]: ``2 / gamma`` when underdamped
    (``gamma <= 2 w0``), ``2 / (gamma - sqrt(gamma^2 - 4 w0^2))`` (about ``gamma / w0^2``) when
    overdamped: the time on which the packing follows an imposed change of its overlaps."""
    w0 = contact_frequency(p)
    if gamma <= 2 * w0:
        return 2.0 / gamma
    return 2.0 / (gamma - math.sqrt(gamma * gamma - 4 * w0 * w0))


def gentle_rate(kappa, gamma, p):
    """The gentle recipe's inflation rate ``d ln s / dt`` [1/t0]: ``kappa`` target overlaps
    ``delta_t = (1.4 p)^(2/3)`` per :func:`relaxation_time`."""
    return kappa * overlap_at_pressure(p) / relaxation_time(gamma, p)


def _control(engine, protocol, p_target, law, mode, inflate, p_drive=None):
    """Kernel control numbers for the current state (rates in 1/t0 of the current <D>).

    ``p_drive`` (default ``p_target``) is the pressure the inflation rates are set for and fed
    back on: ``max(p_target, p_liquid)`` while the liquid is compressed (stage 2 of the module
    docstring); the drag and the time-step floor always follow the target.
    """
    gamma, gamma_r, rate_floor = drag_and_floor(engine, protocol, p_target, law)
    rate_fast = protocol.rate_fast
    if protocol.recipe == "gentle" and p_drive is None and inflate:
        # kappa target overlaps per relaxation time of a contact under the drag, at most
        rate_slow = rate_fast = gentle_rate(protocol.kappa, gamma * engine.scale, p_target)
        p_drive = p_target
    else:
        p_drive = p_target if p_drive is None else p_drive
        rate_slow = protocol.rate_slow if protocol.rate_slow is not None else \
            protocol.slow_factor * overlap_at_pressure(p_drive) * contact_frequency(p_drive)
    fire = mode == MODE_FIRE
    # FIRE 2.0 (Guenole et al. 2020, table 1): N_delay 20, f_inc 1.1, f_dec 0.5, alpha_start
    # 0.25, f_alpha 0.99, dt_min 0.02 dt_MD, inertia correction, initial delay
    return Control(mode=mode, gamma=0.0 if fire else gamma, gamma_r=0.0 if fire else gamma_r,
                   dt_fixed=0.0, c_dt=protocol.c_dt, c_fire=protocol.c_fire, rate_floor=rate_floor,
                   skin=engine.skin, inflate=inflate, p_target=p_drive, p_switch=protocol.p_switch,
                   rate_fast=rate_fast, rate_slow=rate_slow,
                   fire_nmin=20, fire_finc=1.1, fire_fdec=0.5, fire_alpha0=0.25, fire_falpha=0.99,
                   inflation=INFLATE_RAMP, p_slow=protocol.p_slow,
                   grow_max=protocol.grow_max * overlap_at_pressure(p_drive), fire_dtmin=0.02,
                   fire_backtrack=True,
                   fire_delay=True)


class Preparation:
    """One preparation trajectory toward one target pressure: the stages of the module docstring,
    a chunk of steps at a time.

    Everything the trajectory depends on is the engine's arrays and :attr:`record`, a dict of
    numbers, strings and lists (JSON-able), so that :meth:`fricjam.dem.checkpoint.save` of both
    resumes it bit for bit.

    Parameters
    ----------
    engine : Engine
        The state to continue (advanced in place).
    law : ContactLaw
    protocol : Protocol
    tolerances : Tolerances
    p_target : float
    progress : callable, optional
        ``progress(stage=..., steps=..., pressure=..., p_target=..., residual=...)`` after every
        chunk.
    record : dict, optional
        The record of an interrupted preparation of this engine (from a checkpoint).
    frames : (int, callable), optional
        ``(every, write)``: :meth:`run` calls ``write(engine, stage)`` at the start, every
        ``every`` steps and at the end (:mod:`fricjam.dem.trajectory`); the steps are the same.
    """

    def __init__(self, engine, law, protocol, tolerances, p_target, progress=None, record=None,
                 frames=None):
        self.engine, self.law, self.protocol, self.tol = engine, law, protocol, tolerances
        self.p_target = float(p_target)
        self.progress = progress
        self.frames = frames
        self.relax_mode = MODE_FIRE if protocol.relax == "fire" else MODE_MD
        self.gentle = protocol.recipe == "gentle"
        # the gentle decompression: a gentle packing at descend_from first ("target" in the
        # record is then the final target, "p_target" the current one)
        first = self.p_target
        if self.gentle and protocol.descend_from is not None and protocol.descend_from > first:
            first = float(protocol.descend_from)
        # the liquid is compressed at the rates of a p_liquid target (of the target itself if
        # higher) up to phi_liquid: below p_liquid by every recipe, at every target by the gentle
        drive = max(first, protocol.p_liquid) \
            if (self.gentle or first < protocol.p_liquid) \
            and engine.packing_fraction() < protocol.phi_liquid else None
        self.record = record if record is not None else {
            "p_target": first, "start": engine.steps, "stage": "inflate", "stages": [],
            "drive": drive,
            "corrections": 0, "recoveries": 0, "lo": None, "hi": None, "clipped": None,
            "up": 0.0, "aim": None, "relaxed": [], "window": 0, "network": None,
            "quenched": False,
            "finished": False, "stable": False, "reason": "", "wall": 0.0,
            **({"target": self.p_target} if first != self.p_target else {})}
        self.p_target = float(self.record["p_target"])
        if record is None:
            self._open("inflate", "the liquid" if self.record["drive"] else "")

    # -- the record ------------------------------------------------------------------------------
    @property
    def finished(self):
        return self.record["finished"]

    @property
    def stage(self):
        return self.record["stage"]

    def _close(self):
        """Record the pressure at the end of the current stage."""
        if self.record["stages"]:
            self.record["stages"][-1]["p_ratio"] = self.engine.pressure / self.p_target

    def _open(self, stage, note=""):
        """Close the current stage record (unless done) and start ``stage``."""
        r = self.record
        if r["stages"] and r["stages"][-1]["p_ratio"] is None:
            self._close()
        r["stage"] = stage
        r["stages"].append({"stage": stage, "steps": 0, "wall": 0.0, "p_ratio": None,
                            "note": note})
        e = self.engine
        if stage in ("relax", "correct"):
            e.reset_fire(self._stage_control())
        elif stage == "confirm" and r["quenched"]:  # a quenched window starts at rest
            e.vel[:] = 0.0
            e.omega[:] = 0.0
            e.reset_dt(self._stage_control())
        elif stage == "inflate":
            e.reset_dt(self._stage_control())

    def _finish(self, reason, stable=False):
        r = self.record
        self._close()
        r["finished"], r["stable"], r["reason"] = True, bool(stable), reason

    @property
    def _inflate_tol(self):
        pr = self.protocol
        return pr.inflate_tol_liquid if self.p_target < pr.p_liquid else pr.inflate_tol

    def _ctl(self, mode, inflate):
        return _control(self.engine, self.protocol, self.p_target, self.law, mode, inflate,
                        self.record["drive"] if inflate else None)

    def _stage_control(self):
        """The dynamics of the current stage: the damped inflation, the damped dynamics of a
        quenched confirmation window, or the relaxation method (FIRE or damped); the gentle
        recipe's confirmation window goes on with its inflation."""
        if self.stage == "inflate" or (self.gentle and self.stage == "confirm"):
            return self._ctl(MODE_MD, True)
        if self.stage == "confirm" and self.record["quenched"]:
            return self._ctl(MODE_MD, False)
        return self._ctl(self.relax_mode, False)

    # -- running -----------------------------------------------------------------------------
    def run(self, every=None, on_checkpoint=None):
        """Advance until finished; call ``on_checkpoint(self)`` every ``every`` seconds of wall
        time (at a chunk boundary)."""
        last = time.perf_counter()
        e = self.engine
        if self.frames is not None and e.steps == self.record["start"]:
            self.frames[1](e, self.stage)
        while not self.finished:
            self.advance()
            if on_checkpoint is not None and time.perf_counter() - last >= every:
                on_checkpoint(self)
                last = time.perf_counter()
        if self.frames is not None and (e.steps - self.record["start"]) % self.frames[0]:
            self.frames[1](e, self.stage)
        return self

    def _steps(self, n, ctl):
        """``n`` steps, in calls that end on the frame steps when frames are written (the kernel
        carries its whole state between calls, so the bits do not change)."""
        e = self.engine
        if self.frames is None:
            e.run(n, ctl)
            return
        every, write = self.frames
        end = e.steps + n
        while e.steps < end:
            done = e.steps - self.record["start"]
            e.run(min(every - done % every, end - e.steps), ctl)
            if (e.steps - self.record["start"]) % every == 0:
                write(e, self.stage)

    def advance(self):
        """Run one chunk of the current stage and take the transition it calls for."""
        e, pr, r = self.engine, self.protocol, self.record
        used = e.steps - r["start"]
        if used >= pr.max_steps:
            self._finish(f"step budget of {pr.max_steps} steps exhausted during stage {self.stage!r}")
            return
        stage = self.stage
        ctl = self._stage_control()
        n = min(pr.chunk, pr.max_steps - used)
        if stage == "confirm":
            n = min(n, self.tol.window - r["window"])
        t0, s0 = time.perf_counter(), e.steps
        try:
            self._steps(n, ctl)
        except NonFiniteError as err:
            err.stage = stage
            raise
        now = r["stages"][-1]
        now["steps"] += e.steps - s0
        if self.progress is not None:
            self.progress(stage=stage, steps=e.steps, pressure=e.pressure, p_target=self.p_target,
                          residual=float(np.sqrt(np.max(np.sum(e.force**2, axis=1)))) /
                          max(e.pressure * e.mean_diameter, 1e-300))
        getattr(self, "_after_" + stage)()
        dt = time.perf_counter() - t0  # the checks and the transition count to the stage run
        now["wall"] += dt
        r["wall"] += dt

    def _after_inflate(self):
        r, p = self.record, self.engine.pressure
        if r["drive"] is not None:
            if self.engine.packing_fraction() >= self.protocol.phi_liquid:
                r["drive"] = None
                self._open("inflate", "at the target's rates" if not self.gentle else
                           f"gentle, kappa = {self.protocol.kappa:g}")
        elif self.gentle:
            # stopped where the inflation itself has balanced the packing at the target
            res = residuals(self.engine, self.p_target, self.law.frictional)
            if is_converged(res, self.tol):
                r["network"] = sorted(res["network"])
                r["window"] = 0
                self._open("confirm")
        elif abs(p / self.p_target - 1) < self._inflate_tol:
            self._open("relax")

    def _after_relax(self):
        e, r, tol = self.engine, self.record, self.tol
        jammed = e.pressure >= self.protocol.p_switch * self.p_target
        if jammed:
            res = residuals(e, self.p_target, self.law.frictional)
            # far from the target a correction needs the pressure, not the last digits of force
            # balance: relax to a residual of a hundredth of the pressure error
            loose = max(1.0, 1e-2 * res["pressure_error"] / tol.force)
            if not is_balanced(res, Tolerances(force=tol.force * loose, torque=tol.torque * loose)):
                return
            if res["pressure_error"] < tol.pressure:
                if loose > 1.0 and not is_balanced(res, tol):
                    return
                r["network"] = sorted(res["network"])
                r["window"] = 0
                self._open("confirm")
                return
        where = r["stages"][-1]["note"].split(",")[0] if self.stage == "correct" else "relaxation"
        if not jammed:
            r["recoveries"] += 1
            if r["recoveries"] > self.protocol.max_recoveries:
                self._finish(f"contact network lost during {where} (p/p_target = "
                             f"{e.pressure / self.p_target:.3g}); {self.protocol.max_recoveries} "
                             "recoveries exhausted")
                return
        if r["corrections"] >= self.protocol.max_corrections:
            self._finish(f"{r['corrections']} pressure corrections exhausted "
                         f"(p/p_target = {e.pressure / self.p_target:.6g})")
            return
        self._close()
        e.set_scale(math.exp(self._next_log_scale(jammed)))
        r["corrections"] += 1
        note = f"correction {r['corrections']}"
        if not jammed:
            note += f", recovery {r['recoveries']}: contact network lost during {where}"
        self._open("correct", note)

    _after_correct = _after_relax

    def _after_confirm(self):
        e, r, tol = self.engine, self.record, self.tol
        r["window"] = r["stages"][-1]["steps"]
        if r["window"] < tol.window:
            return
        res = residuals(e, self.p_target, self.law.frictional)
        same = sorted(res["network"]) == r["network"]
        if is_converged(res, tol) and same:
            if r.get("target", self.p_target) < self.p_target:
                self._descend()
            else:
                self._finish("converged", stable=True)
        elif self.gentle:
            self._open("inflate", "the confirmation window failed")
        elif self.protocol.quench_window and same and is_balanced(res, tol) \
                and res["pressure_error"] < tol.pressure:
            # only the kinetic criterion failed: stop the grains, damped dynamics for the window
            r["window"], r["quenched"] = 0, True
            self._open("confirm", f"quenched: kinetic energy {res['kinetic']:.3g} after the "
                                  "last window")
        else:
            r["quenched"] = False
            r["clipped"], r["up"], r["aim"] = None, 0.0, None
            self._open("relax", "the confirmation window failed")

    def _descend(self):
        """From the confirmed gentle packing at ``descend_from`` on to the final target: the same
        damped feedback dynamics, now deflating, then the same end."""
        r = self.record
        self._close()
        r["p_target"] = self.p_target = float(r["target"])
        r["window"] = 0
        self._open("inflate", f"gentle decompression from {self.protocol.descend_from:g}")

    def _next_log_scale(self, jammed):
        """The next radius scale (ln s) after a relaxed state: Newton's step from the measured
        stiffness, accelerated while the target is not yet reached from below, kept inside the
        bracket of relaxed scales below and above the target.

        * Jammed: Newton's step on ``y = p^(2/3)``, which is proportional to the mean overlap
          and so linear in ln s under an affine Hertz compression (a step in ln p is not: from
          100 p_target it would deflate three times too far), ``(y_target - y) / slope``, the
          slope dy / d ln s being the secant through the last two relaxed jammed states, or
          before there are two the affine estimate ``y <R_i + R_j> / <delta>`` (an overestimate:
          its steps fall short).  Going down, the slope is never below the affine one, so the
          packing is approached from above and not unjammed by an overshoot.
        * Unjammed (recovered from): an up-step of one target overlap delta_t.
        * An up-step that follows an up-step which fell short (it unjammed the packing, or the
          relaxation ate more than half of the pressure rise it aimed at) is at least twice as
          long: an annealing packing, or one that keeps unjamming, is pushed until bracketed.
        * A step that would cross a bracket bound stops halfway (bisection); if the next one
          would cross the same bound again, the bound is stale (frictional packings are
          hysteretic: reloaded to a scale, they sit at a lower pressure than when first loaded
          there) and is dropped.
        """
        e, r = self.engine, self.record
        ls = math.log(e.scale)
        above = jammed and e.pressure > self.p_target
        if above:
            r["hi"] = ls
            if r["lo"] is not None and r["lo"] >= ls:
                r["lo"] = None
        else:
            r["lo"] = ls
            if r["hi"] is not None and r["hi"] <= ls:
                r["hi"] = None
        before = r["relaxed"][-1][1] if r["relaxed"] else None  # y of the last relaxed state
        y_target = self.p_target ** (2.0 / 3.0)
        if jammed:
            y = e.pressure ** (2.0 / 3.0)
            c = e.contacts()
            bearing = force_bearing(c.f_n)
            delta = c.overlap[bearing].mean()
            rsum = (e.radii[c.pairs[bearing, 0]] + e.radii[c.pairs[bearing, 1]]).mean()
            slope = y * rsum / delta  # affine estimate of dy / d ln s (y ~ delta)
            if r["relaxed"]:
                ls0, y0 = r["relaxed"][-1]
                if ls != ls0:
                    secant = (y - y0) / (ls - ls0)
                    # down, never softer than affine: a step that falls short from above is
                    # safe, one that overshoots unjams the packing
                    if 0.02 * slope < secant < 2 * slope and (not above or secant > slope):
                        slope = secant
            r["relaxed"] = [[ls, y]]
            # down by at most half the overlap at a time: a packing deflated far in one step
            # rearranges when relaxed and unjams
            step = max(y_target - y, -0.5 * y) / slope
        else:
            r["relaxed"] = []  # the secant must not span an unjamming
            step = overlap_at_pressure(self.p_target)
        # the last up-step fell short: it unjammed the packing, or its relaxation ate more than
        # half of the pressure rise it aimed at; the next is twice as long, up to 16 target
        # overlaps (a jump far past jamming has to be deflated back, and a frictional packing
        # unloaded far slides and unjams again)
        short = r["up"] > 0 and (not jammed or (not above and r["aim"] is not None and before
                                                 is not None and y - before < 0.5 * r["aim"]))
        if step > 0 and short:
            step = max(step, min(2.0 * r["up"], 16 * overlap_at_pressure(self.p_target)))
        new, clipped = ls + step, None
        for side, beyond in (("hi", lambda b: new >= b), ("lo", lambda b: new <= b)):
            bound = r[side]
            if bound is None or not beyond(bound):
                continue
            if r["clipped"] == side:
                # the last step already stopped halfway to this bound, and the packing is still
                # on the same side of the target: a frictional (hysteretic) or rearranged
                # packing no longer has the target there, so the bound is dropped
                r[side] = None
            else:
                new, clipped = 0.5 * (ls + bound), side
        r["clipped"] = clipped
        r["up"] = step if step > 0 and clipped is None else 0.0
        r["aim"] = y_target - y if jammed else None
        return new

    # -- the result -------------------------------------------------------------------------
    def packing(self, seed, meta):
        """The finished trajectory as a :class:`Packing` (lengths in <D> = 1), for its final
        target (also when it stopped before its decompression)."""
        return to_packing(self.engine, self, self.record.get("target", self.p_target), seed, meta)


def relax(engine, law, protocol, tolerances, p_ref, max_steps, progress=None):
    """Relax an engine at fixed radii to the force and torque tolerances (FIRE 2.0 or damped, as
    the protocol says): the relaxation stage of :func:`~fricjam.dem.prepare.prepare`, on its own.

    Parameters
    ----------
    engine : Engine
        Advanced in place.
    law : ContactLaw
        The law the engine runs (for the rattler rule).
    protocol : Protocol
    tolerances : Tolerances
        Only ``force`` and ``torque`` are used.
    p_ref : float
        Reference pressure of the packing: it sets the time scales, and a relaxation that falls
        below ``protocol.p_switch * p_ref`` has unjammed.
    max_steps : int
        Step budget.
    progress : callable, optional
        As in :func:`~fricjam.dem.prepare.prepare`.

    Returns
    -------
    dict or None
        The :func:`residuals` of the relaxed state, or None if the budget ran out or the packing
        unjammed.
    """
    mode = MODE_FIRE if protocol.relax == "fire" else MODE_MD
    ctl = _control(engine, protocol, p_ref, law, mode, False)
    engine.reset_fire(ctl)
    start = engine.steps
    while engine.steps - start < max_steps:
        engine.run(min(protocol.chunk, max_steps - (engine.steps - start)), ctl)
        if progress is not None:
            progress(stage="relax", steps=engine.steps, pressure=engine.pressure, p_target=p_ref,
                     residual=math.nan)
        if engine.pressure < protocol.p_switch * p_ref:
            return None
        res = residuals(engine, p_ref, law.frictional)
        if is_balanced(res, tolerances):
            return res
    return None


def to_packing(e, prep, p_target, seed, meta):
    """Rescale the engine state to <D> = 1 and freeze it into a Packing with diagnostics."""
    r = prep.record
    s = e.scale
    final = e.rescaled()
    c = final.contacts()
    res = residuals(final, p_target, e.law.frictional, c)
    tol = prep.tol
    stable = r["stable"]
    converged = bool(stable and is_converged(res, tol))
    reason = r["reason"]
    if stable and not converged:
        reason = "criteria lost in the final rescale"
    stages = jsonable(r["stages"], nonfinite="null")
    conv = Convergence(
        converged=converged, pressure_error=res["pressure_error"],
        force_residual=res["force_residual"], torque_residual=res["torque_residual"],
        kinetic=res["kinetic"], network_stable=bool(stable), steps=int(e.steps),
        time=float(e.time / s), wall=float(r["wall"]), corrections=int(r["corrections"]),
        rattlers=res["rattlers"], reason=reason, tolerances=meta["tolerances"],
        recoveries=int(r["recoveries"]), stages=stages)
    return Packing(
        positions=final.pos, radii=final.radii, cell=final.cell, angles=final.theta,
        velocities=final.vel, angular_velocities=final.omega, contact_pairs=c.pairs,
        overlap=c.overlap, f_n=c.f_n, f_t=c.f_t, k_n=c.k_n, k_t=c.k_t,
        contact_history=c.history, law=e.law, shape=e.shape, density=e.density,
        pressure_target=float(p_target), pressure=final.pressure, phi=final.packing_fraction(),
        stress=final.stress(c), seed=int(seed),
        protocol={k: v for k, v in meta.items() if k != "tolerances"}, convergence=conv,
        version=__version__)
