#!/usr/bin/env python3
"""Where a preparation near jamming spends its steps, and what a recipe without pressure
corrections would save (issue 27, item 6).

Near jamming the default recipe (``fricjam.dem.protocol``) counts many pressure corrections and
recoveries (a median of 68 and 35 at N = 1000, mu = 0, p = 1e-6).  A count is not a cost: each
correction is a relaxation at fixed radii, and a nearly isostatic packing relaxes slowly whatever
brought it there.  This benchmark splits the default recipe's steps by what its stages were doing,
from each packing's stage record (``Packing.convergence.stages``):

* ``inflate``: the damped inflation (stage 2);
* ``unjammed``: corrections that re-inflate a packing that lost its contact network (recoveries);
* ``far``: relaxations and corrections of a jammed packing more than a factor 2 from the target
  pressure (at their end);
* ``near``: those within a factor 2, the last approach and the FIRE relaxation that ends it;
* ``confirm``: the confirmation windows;

and prepares the same starts with a **barostat** variant that has no corrections at all: after the
inflation, FIRE 2.0 runs with the radius feedback of the inflation stage left on (the kernel's
``inflate`` control, its gain ``slow_factor * delta_t * w0`` times ``--gain``), until forces,
torques and pressure meet the tolerances; then the same confirmation window at fixed radii.  It is
not a recipe of fricjam (it replaces ``Preparation``'s relaxation stages in this process only):
it measures whether removing the corrections would pay.

    python benchmarks/bench_corrections.py --n 1024 --mu 0 1 --pressure 1e-6 --seeds 6
    python benchmarks/bench_corrections.py --n 1024 --mu 0 --pressure 1e-6 --seeds 3 --gain 10
"""

import argparse
import dataclasses
import json
import math
import statistics
import time

import fricjam.dem.prepare as _prepare
from fricjam.core.contact import ContactLaw
from fricjam.core.network import contact_network
from fricjam.dem import protocol as _protocol
from fricjam.dem.criteria import is_balanced, residuals


class Barostat(_protocol.Preparation):
    """The default stage machine with its relaxation and corrections replaced by one FIRE
    relaxation under the inflation's pressure feedback (no affine corrections, no recoveries)."""

    gain = 1.0

    def _stage_control(self):
        if self.stage in ("relax", "correct"):
            pr = dataclasses.replace(self.protocol, slow_factor=self.protocol.slow_factor * self.gain)
            return _protocol._control(self.engine, pr, self.p_target, self.law, self.relax_mode,
                                      True)
        return super()._stage_control()

    def _after_relax(self):
        res = residuals(self.engine, self.p_target, self.law.frictional)
        if is_balanced(res, self.tol) and res["pressure_error"] < self.tol.pressure:
            self.record["network"] = sorted(res["network"])
            self.record["window"] = 0
            self._open("confirm")

    _after_correct = _after_relax


def split(stages):
    """Steps per kind of stage (the module docstring's classes)."""
    out = dict.fromkeys(("inflate", "unjammed", "far", "near", "confirm"), 0)
    for s in stages:
        if s["stage"] in ("inflate", "confirm"):
            kind = s["stage"]
        elif "recovery" in s["note"]:
            kind = "unjammed"
        else:
            ratio = s["p_ratio"] or 0.0
            kind = "near" if ratio > 0 and abs(math.log(ratio)) <= math.log(2) else "far"
        out[kind] += s["steps"]
    return out


def one(n, mu, p, seed, variant):
    _prepare.Preparation = Barostat if variant == "barostat" else _protocol.Preparation
    t0 = time.perf_counter()
    pk = _prepare.prepare(n, pressure=p, seed=seed, law=ContactLaw(mu=mu))
    wall = time.perf_counter() - t0
    c, net = pk.convergence, contact_network(pk)
    return {"variant": variant, "n": n, "mu": mu, "p": p, "seed": seed,
            "converged": bool(c.converged), "steps": int(c.steps), "wall": wall,
            "corrections": int(c.corrections), "recoveries": int(c.recoveries),
            "z": float(net.z), "phi": float(pk.phi),
            "mobilized_fraction": float(net.mobilized_fraction), "split": split(c.stages)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=1024)
    ap.add_argument("--mu", type=float, nargs="+", default=[0.0])
    ap.add_argument("--pressure", type=float, default=1e-6)
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--gain", type=float, default=1.0, help="barostat gain, in slow_factor units")
    ap.add_argument("--json", help="append every packing's row to this JSON-lines file")
    a = ap.parse_args()
    Barostat.gain = a.gain
    rows = []
    for mu in a.mu:
        for seed in range(a.seeds):
            for variant in ("default", "barostat"):  # alternating, side by side
                r = one(a.n, mu, a.pressure, seed, variant)
                rows.append(r)
                print(json.dumps(r), flush=True)
                if a.json:
                    with open(a.json, "a") as f:
                        f.write(json.dumps(r) + "\n")
    print(f"\nN = {a.n}, p = {a.pressure:g}, barostat gain {a.gain:g}; medians over "
          f"{a.seeds} seeds")
    print("mu     variant   steps    wall [s]  corr  rec  z       phi      zeta    "
          "inflate unjammed far     near    confirm")
    for mu in a.mu:
        for variant in ("default", "barostat"):
            sel = [r for r in rows if r["mu"] == mu and r["variant"] == variant]
            med = {k: statistics.median(r[k] for r in sel)
                   for k in ("steps", "wall", "corrections", "recoveries", "z", "phi",
                             "mobilized_fraction")}
            tot = sum(r["steps"] for r in sel)
            share = {k: sum(r["split"][k] for r in sel) / tot for k in sel[0]["split"]}
            print(f"{mu:<6g} {variant:<9} {med['steps']:<8.0f} {med['wall']:<9.2f} "
                  f"{med['corrections']:<5.0f} {med['recoveries']:<4.0f} {med['z']:<7.4f} "
                  f"{med['phi']:<8.5f} {med['mobilized_fraction']:<7.4f} "
                  + " ".join(f"{100 * share[k]:<7.0f}" for k in share))
    print("(the last five columns: % of all steps by stage kind)")


if __name__ == "__main__":
    main()
