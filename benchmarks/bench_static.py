#!/usr/bin/env python3
"""Throughput of the DEM engine on a static packing: the workload of shared/bench/lammps/bench_lammps.py.

Same model and protocol as the LAMMPS baseline: N polydisperse unit-density spheres (D uniform in
[0.8, 1.2]) in a 2D periodic box, Hertz E_eff = 1 with Mindlin k_t = k_n and mu = 0.5; random
sequential addition at phi0 = 0.40, compression (here: radius inflation) to phi = 0.85 over 20000
steps, 20000 steps of relaxation, then timed runs at dt = 0.1 with drag 0.05, one core.
(LAMMPS additionally evaluates a viscoelastic normal dashpot; fricjam uses background drag only.)

    python benchmarks/bench_static.py --n 1000 --steps 20000 --repeat 5 [--json FILE]

With several thread counts (``--threads 1 2``) every round times each of them in turn on the same
prepared state, so that a VM whose second vCPU comes and goes is seen by both alike;
``--state FILE`` keeps the prepared state (an engine snapshot) for the next call.  The start is
the default recipe's: from fricjam-5 on, from 10 000 grains, numbered in spatial order (the rates
of earlier tables at N >= 1e4 are of the random numbering of random sequential addition).
"""

import argparse
import json
import math
import os
import pickle
import sys
import time

from _threads import threads_from_argv  # benchmarks/_threads.py

os.environ.setdefault("NUMBA_NUM_THREADS", threads_from_argv())

import fricjam  # noqa: E402
from fricjam.dem.engine import Engine  # noqa: E402
from fricjam.dem.integrate import MODE_MD, Control  # noqa: E402
from fricjam.dem.prepare import random_start
from fricjam.dem.settings import Protocol

#: the protocol of the start: the default recipe's, whose numbering of a start of 10 000 grains
#: or more is spatial from fricjam-5 on (the tables before 2026-12-21 are of the random numbering)
STATIC_PROTOCOL = Protocol(skin=0.2)


def control(engine, dt, gamma, inflate_rate=0.0):
    return Control(mode=MODE_MD, gamma=gamma, gamma_r=gamma, dt_fixed=dt, c_dt=0.15, c_fire=0.5,
                   rate_floor=1e-30, skin=engine.skin, inflate=inflate_rate > 0, p_target=1.0,
                   p_switch=2.0, rate_fast=inflate_rate, rate_slow=0.0, fire_nmin=5,
                   fire_finc=1.1, fire_fdec=0.5, fire_alpha0=0.1, fire_falpha=0.99)


def prepare_static(n, seed, phi=0.85, dt=0.1, gamma=0.05, threads=1):
    """The static phi = 0.85 state, in units of the final mean diameter."""
    e = random_start(n, fricjam.ContactLaw(mu=0.5), STATIC_PROTOCOL, seed, threads)
    phi0 = e.packing_fraction()
    steps = 20000
    # d ln s / dt, with dt in units of the current <D> (the kernel divides by s)
    rate = math.log(math.sqrt(phi / phi0)) / (steps * dt)
    done = 0
    while e.packing_fraction() < phi and done < 2 * steps:
        e.run(100, control(e, dt * e.scale, gamma, rate))
        done += 100
    e.set_scale(math.sqrt(phi / phi0))
    e = e.rescaled()
    e.run(20000, control(e, dt, gamma))
    return e


def prepared(a):
    """The static state (an engine on one thread), from ``a.state`` if it holds one of this N, seed
    and numbering, else prepared (and stored there); and the seconds its preparation took."""
    if a.state and os.path.exists(a.state):
        with open(a.state, "rb") as f:
            saved = pickle.load(f)
        ident = (a.n, a.seed, STATIC_PROTOCOL.order_min_n)
        if (saved["n"], saved["seed"], saved.get("order_min_n", 0)) == ident:
            return saved["snapshot"], saved["prep_wall"]
    t0 = time.perf_counter()
    e = prepare_static(a.n, a.seed, threads=max(a.threads))
    prep = time.perf_counter() - t0
    snap = e.snapshot()
    if a.state:
        with open(a.state + ".tmp", "wb") as f:
            pickle.dump({"n": a.n, "seed": a.seed, "order_min_n": STATIC_PROTOCOL.order_min_n,
                         "snapshot": snap, "prep_wall": prep}, f)
        os.replace(a.state + ".tmp", a.state)
    return snap, prep


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=5, help="rounds (each thread count once per round)")
    ap.add_argument("--seed", type=int, default=12345)
    ap.add_argument("--threads", type=int, nargs="+", default=[1],
                    help="thread counts of the stepper, timed in turn (default 1)")
    ap.add_argument("--state", help="file that keeps the prepared state between calls")
    ap.add_argument("--json", help="append one JSON line per run to this file")
    a = ap.parse_args()
    snap, prep = prepared(a)
    law = fricjam.ContactLaw(mu=0.5)
    engines = {t: Engine.from_snapshot(snap, law, threads=t) for t in a.threads}
    ctl = control(engines[a.threads[0]], 0.1, 0.05)
    for e in engines.values():
        e.run(10, ctl)  # compiled and warm
    for k in range(a.repeat):
        for threads, e in engines.items():
            builds = e.n_builds
            t = time.perf_counter()
            e.run(a.steps, ctl)
            wall = time.perf_counter() - t
            c = e.contacts()
            row = {"engine": "fricjam", "benchmark": "static", "N": a.n, "steps": a.steps,
                   "wall": wall, "particle_steps_per_s": a.n * a.steps / wall,
                   "steps_per_s": a.steps / wall, "z": 2 * len(c.f_n) / a.n, "p": e.pressure,
                   "phi": e.packing_fraction(), "pairs": e.n_pairs,
                   "neigh_builds": e.n_builds - builds, "run_index": k, "prep_wall": prep,
                   "mu": 0.5, "dt": 0.1, "seed": a.seed, "threads": threads,
                   "version": fricjam.__version__}
            print(f"N={a.n} threads={threads} steps={a.steps} wall={wall:.3f} s "
                  f"particle-steps/s={row['particle_steps_per_s']:.3g} z={row['z']:.3f} "
                  f"p={row['p']:.4e} pairs={e.n_pairs} neigh_builds={row['neigh_builds']}",
                  file=sys.stderr)
            if a.json:
                with open(a.json, "a") as f:
                    f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
