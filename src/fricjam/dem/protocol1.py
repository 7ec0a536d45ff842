"""Protocol 1: fricjam 0.1's preparation recipe, kept selectable as ``Protocol(recipe="fricjam-1")``.

Protocol 2 (:mod:`fricjam.dem.protocol`) changes the trajectory, and on the comparison grid of
``benchmarks/compare_protocols.py`` some states differ beyond two standard errors (the mobilized
fraction at mu = 1, phi at mu = inf; ``benchmarks/README.md``), so the old recipe stays available
to reproduce studies made with it.  For N <= 256 it gives fricjam 0.1's packings bit for bit; above
that, the grain sums of FIRE run over blocks of 256 grains (so that threads cannot change the
result) and the last bits of the trajectory differ.

The recipe, as fricjam 0.1 ran it: inflation at ``rate_fast`` while p < ``p_switch`` p_target and
at ``rate_slow (1 - p/p_target)`` above, with ``c_dt = 0.15``; FIRE 1.0 (Bitzek et al. 2006) with
``c_fire = 0.5`` at fixed radii until force balance; if the packing unjammed, inflation again; else
affine radius corrections by the secant of the last two relaxed states (the affine Hertz slope
before there are two, the secant kept within 0.2-5 times it), each followed by a relaxation, at
most ``max_corrections``; a confirmation window at the end.  It records its stages like
protocol 2 does.  It has no checkpoints and does not reach p <~ 1e-6 reliably (it unjams and
re-inflates until the corrections run out).
"""

import math
import time

import numpy as np

from ..core.contact import contact_frequency, overlap_at_pressure
from ..core.network import force_bearing
from .criteria import is_balanced, is_converged, residuals
from .engine import NonFiniteError
from .integrate import MODE_FIRE, MODE_MD, Control
from .protocol import drag_and_floor, to_packing

#: Protocol defaults of this recipe (the fields that protocol 2 changed)


def _control(engine, protocol, p_target, law, mode, inflate):
    """fricjam 0.1's kernel control: switch inflation, FIRE 1.0."""
    gamma, gamma_r, rate_floor = drag_and_floor(engine, protocol, p_target, law)
    rate_slow = protocol.rate_slow if protocol.rate_slow is not None else \
        protocol.slow_factor * overlap_at_pressure(p_target) * contact_frequency(p_target)
    fire = mode == MODE_FIRE
    return Control(mode=mode, gamma=0.0 if fire else gamma, gamma_r=0.0 if fire else gamma_r,
                   dt_fixed=0.0, c_dt=protocol.c_dt, c_fire=protocol.c_fire, rate_floor=rate_floor,
                   skin=engine.skin, inflate=inflate, p_target=p_target, p_switch=protocol.p_switch,
                   rate_fast=protocol.rate_fast, rate_slow=rate_slow,
                   fire_nmin=5, fire_finc=1.1, fire_fdec=0.5, fire_alpha0=0.1, fire_falpha=0.99)


class _Budget(Exception):
    pass


class Fricjam1:
    """One protocol-1 trajectory toward one target (the interface of
    :class:`fricjam.dem.protocol.Preparation` that :func:`fricjam.dem.prepare.prepare` uses)."""

    def __init__(self, engine, law, protocol, tolerances, p_target, progress=None):
        self.engine, self.law, self.protocol, self.tol = engine, law, protocol, tolerances
        self.p_target = float(p_target)
        self.progress = progress
        self.relax_mode = MODE_FIRE if protocol.relax == "fire" else MODE_MD
        self.limit = engine.steps + protocol.max_steps
        self.record = {"p_target": self.p_target, "stages": [], "corrections": 0,
                       "recoveries": 0, "stable": False, "reason": "", "wall": 0.0}

    def _stage(self, name, note=""):
        if self.record["stages"]:
            self.record["stages"][-1]["p_ratio"] = self.engine.pressure / self.p_target
        self.record["stages"].append({"stage": name, "steps": 0, "wall": 0.0, "p_ratio": None,
                                      "note": note})

    def _steps(self, n, control, stage):
        e = self.engine
        if e.steps >= self.limit:
            raise _Budget
        t0, s0 = time.perf_counter(), e.steps
        try:
            e.run(min(n, self.limit - e.steps), control)
        except NonFiniteError as err:
            err.stage = stage
            raise
        now = self.record["stages"][-1]
        now["steps"] += e.steps - s0
        dt = time.perf_counter() - t0
        now["wall"] += dt
        self.record["wall"] += dt
        if self.progress is not None:
            self.progress(stage=stage, steps=e.steps, pressure=e.pressure, p_target=self.p_target,
                          residual=float(np.sqrt(np.max(np.sum(e.force**2, axis=1)))) /
                          max(e.pressure * e.mean_diameter, 1e-300))

    def _inflate(self):
        e, pr = self.engine, self.protocol
        while True:
            self._steps(pr.chunk, _control(e, pr, self.p_target, self.law, MODE_MD, True), "inflate")
            if abs(e.pressure / self.p_target - 1) < pr.inflate_tol:
                return

    def _relax(self):
        e, pr = self.engine, self.protocol
        ctl = _control(e, pr, self.p_target, self.law, self.relax_mode, False)
        e.reset_fire(ctl)
        while True:
            self._steps(pr.chunk, ctl, "relax")
            res = residuals(e, self.p_target, self.law.frictional)
            if is_balanced(res, self.tol) or e.pressure < pr.p_switch * self.p_target:
                return res

    def _converge(self):
        e, tol, pr, r = self.engine, self.tol, self.protocol, self.record
        self._inflate()
        while True:
            self._stage("inflate", f"recovery {r['recoveries']}" if r["recoveries"] else "")
            self._inflate()
            history = []  # (ln s, ln p) of force-balanced states
            self._stage("relax")
            while True:
                res = self._relax()
                if e.pressure < pr.p_switch * self.p_target:
                    r["recoveries"] += 1  # not jammed after all: inflate again
                    break
                if res["pressure_error"] >= tol.pressure:
                    if r["corrections"] >= pr.max_corrections:
                        r["reason"] = "pressure corrections exhausted"
                        return
                    history.append((math.log(e.scale), math.log(e.pressure)))
                    e.set_scale(math.exp(self._next_log_scale(history)))
                    r["corrections"] += 1
                    self._stage("correct", f"correction {r['corrections']}")
                    continue
                net = res["network"]
                ctl = _control(e, pr, self.p_target, self.law, self.relax_mode, False)
                self._stage("confirm")
                done = 0
                while done < tol.window:
                    k = min(pr.chunk, tol.window - done)
                    self._steps(k, ctl, "confirm")
                    done += k
                res = residuals(e, self.p_target, self.law.frictional)
                if is_converged(res, tol) and res["network"] == net:
                    r["stable"], r["reason"] = True, "converged"
                    return
                self._stage("relax", "the confirmation window failed")

    def _next_log_scale(self, history):
        ls, lp = history[-1]
        c = self.engine.contacts()
        bearing = force_bearing(c.f_n)
        delta = c.overlap[bearing].mean()
        rsum = (self.engine.radii[c.pairs[bearing, 0]] +
                self.engine.radii[c.pairs[bearing, 1]]).mean()
        slope = 1.5 * rsum / delta  # affine estimate of d ln p / d ln s (p ~ delta^(3/2))
        if len(history) >= 2:
            ls0, lp0 = history[-2]
            if ls != ls0:
                secant = (lp - lp0) / (ls - ls0)
                if 0.2 * slope < secant < 5 * slope:
                    slope = secant
        return ls + (math.log(self.p_target) - lp) / slope

    def run(self):
        self._stage("inflate")
        try:
            self._converge()
        except _Budget:
            self.record["reason"] = f"step budget of {self.protocol.max_steps} steps exhausted"
        self.record["stages"][-1]["p_ratio"] = self.engine.pressure / self.p_target
        return self

    def packing(self, seed, meta):
        return to_packing(self.engine, self, self.p_target, seed, meta)
