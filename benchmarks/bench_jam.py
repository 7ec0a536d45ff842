#!/usr/bin/env python3
"""Time to a converged jammed packing: the workload of shared/bench/lammps/jam_lammps.py.

N = 1000 polydisperse unit-density spheres, Hertz-Mindlin mu = 0.5, target p = 1e-4, one core,
with fricjam's default protocol (or ``--recipe``) and its stopping criteria (|p/p_t - 1| < 1e-3, max net force
< 1e-6 <f_n>, max net torque < 1e-6 <f_n><R>, kinetic energy, a stable network over 1000 steps),
which are much stricter than the baseline's (|p/p_t - 1| < 2 %, KE/N < 1e-12).

    python benchmarks/bench_jam.py --n 1000 --p 1e-4 --seed 12345 [--json FILE]
"""

import argparse
import json
import os
import sys
import time

from _threads import threads_from_argv  # benchmarks/_threads.py

os.environ.setdefault("NUMBA_NUM_THREADS", threads_from_argv())

import fricjam  # noqa: E402
from fricjam.dem.settings import RECIPES  # noqa: E402


def stage_steps(stages):
    """Steps per kind of stage (inflate, relax, correct, confirm)."""
    out = {}
    for st in stages:
        out[st["stage"]] = out.get(st["stage"], 0) + st["steps"]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--p", type=float, default=1e-4)
    ap.add_argument("--mu", type=float, default=0.5)
    ap.add_argument("--seed", type=int, nargs="+", default=[12345, 1, 2])
    ap.add_argument("--threads", type=int, default=None,
                    help="threads of the stepper (default: fricjam's choice for N; the script "
                    "sets NUMBA_NUM_THREADS to this, or 1, unless it is set)")
    ap.add_argument("--recipe", default=RECIPES[0], choices=RECIPES,
                    help=f"the preparation recipe (default {RECIPES[0]})")
    ap.add_argument("--json", help="append one JSON line per run to this file")
    a = ap.parse_args()
    protocol = fricjam.Protocol(recipe=a.recipe)
    fricjam.prepare(64, a.mu, 1e-2, seed=0)  # compile outside the timing
    for seed in a.seed:
        t = time.perf_counter()
        pk = fricjam.prepare(a.n, a.mu, a.p, seed=seed, threads=a.threads, protocol=protocol)
        wall = time.perf_counter() - t
        c = pk.convergence
        row = {"engine": "fricjam", "benchmark": "jam", "N": a.n, "p_target": a.p, "mu": a.mu,
               "seed": seed, "wall": wall, "steps": c.steps, "converged": c.converged,
               "p": pk.pressure, "phi": pk.phi, "z": pk.z_all, "rattlers": c.rattlers,
               "force_residual": c.force_residual, "torque_residual": c.torque_residual,
               "pressure_error": c.pressure_error, "corrections": c.corrections,
               "recoveries": c.recoveries, "stage_steps": stage_steps(c.stages),
               "version": fricjam.__version__, "protocol_version": pk.protocol["version"],
               "threads": a.threads}
        print(f"N={a.n} seed={seed} wall={wall:.2f} s steps={c.steps} converged={c.converged} "
              f"p={pk.pressure:.5e} phi={pk.phi:.4f} z={pk.z_all:.3f} |F|res={c.force_residual:.1e} "
              f"|tau|res={c.torque_residual:.1e} stages={row['stage_steps']}", file=sys.stderr)
        if a.json:
            with open(a.json, "a") as f:
                f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
