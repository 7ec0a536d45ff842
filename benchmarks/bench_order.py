#!/usr/bin/env python3
"""What the numbering of the grains costs the stepper: random against spatial order, N = 1e4-9e4.

The dense static state of ``bench_static.py`` (N = 1e4, phi = 0.85, mu = 0.5; stored with its
``--state FILE``) is tiled ``k x k`` times into a periodic cell k times wider (a dense state of
k^2 1e4 grains, with no preparation), and its grains are numbered either in a random order (that
of random sequential addition, fricjam-4's start) or in :func:`fricjam.dem.prepare.spatial_order`
(fricjam-5's from 10 000 grains on).  Each is timed on the stepper of ``bench_static.py`` (damped
dynamics, dt = 0.1, fresh pair list without history), best of ``--repeat`` runs of ``--steps``.

    python benchmarks/bench_static.py --n 10000 --steps 10 --repeat 1 --state st.pkl   # the state
    python benchmarks/bench_order.py --state st.pkl --tiles 1 2 3 [--threads 1 2] [--json FILE]
"""

import argparse
import json
import os
import pickle
import sys
import time

from _threads import threads_from_argv  # benchmarks/_threads.py

os.environ.setdefault("NUMBA_NUM_THREADS", threads_from_argv())

import numpy as np  # noqa: E402
from bench_static import control  # noqa: E402

import fricjam  # noqa: E402
from fricjam.dem.engine import Engine  # noqa: E402
from fricjam.dem.prepare import spatial_order  # noqa: E402


def tiled(snap, k):
    """Positions, radii and cell of the stored state repeated k x k times."""
    cell = np.asarray(snap["cell"])
    side = cell[0, 0]
    if abs(cell[0, 1]) > 1e-12 or abs(cell[1, 0]) > 1e-12 or abs(cell[1, 1] - side) > 1e-12:
        raise ValueError("the stored state must be in a square cell")
    pos = np.asarray(snap["pos"]) % side
    pos = np.concatenate([pos + side * np.array([a, b]) for a in range(k) for b in range(k)])
    return pos, np.tile(np.asarray(snap["r0"]), k * k), cell * k


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--state", required=True, help="bench_static.py's --state file (N = 1e4)")
    ap.add_argument("--tiles", type=int, nargs="+", default=[1, 2, 3], help="k of the k x k tiling")
    ap.add_argument("--threads", type=int, nargs="+", default=[1])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", help="append one JSON line per run to this file")
    a = ap.parse_args()
    with open(a.state, "rb") as f:
        snap = pickle.load(f)["snapshot"]
    law = fricjam.ContactLaw(mu=0.5)
    for k in a.tiles:
        pos, r0, cell = tiled(snap, k)
        orders = {"random": np.random.default_rng(0).permutation(len(r0)),
                  "spatial": spatial_order(pos, 2.0 * r0.mean())}
        for name, order in orders.items():
            for threads in a.threads:
                e = Engine(pos[order], r0[order], cell, law, threads=threads,
                           skin=float(snap["skin"]) / (2.0 * r0.mean()))
                ctl = control(e, 0.1, 0.05)
                e.run(20, ctl)  # compiled and warm
                walls = []
                for _ in range(a.repeat):
                    t = time.perf_counter()
                    e.run(a.steps, ctl)
                    walls.append(time.perf_counter() - t)
                best = len(r0) * a.steps / min(walls)
                row = {"engine": "fricjam", "benchmark": "order", "N": len(r0), "order": name,
                       "threads": threads, "steps": a.steps, "wall": min(walls),
                       "particle_steps_per_s": best, "pairs": e.n_pairs,
                       "version": fricjam.__version__}
                print(f"N={len(r0)} order={name} threads={threads} particle-steps/s={best:.3g} "
                      f"(best of {a.repeat})", file=sys.stderr, flush=True)
                if a.json:
                    with open(a.json, "a") as f:
                        f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
