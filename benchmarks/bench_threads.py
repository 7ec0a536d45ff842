#!/usr/bin/env python3
"""What a second thread gives the stepper, against what it gives the simplest parallel loops at
the same moment.

This project's VMs do not give a constant second core: the compute loop of
``bench_streaming.py`` has run 1.1x-2.5x faster on 2 threads than on 1, from one second to the
next (benchmarks/README.md).  A stepper speed-up measured alone cannot tell the code's limit from
the machine's.  So each round here times, for 1 thread and then 2, the two loops of
``bench_streaming.py`` (a compute-bound one with no dependence between iterations, and the triad)
and then the stepper of ``bench_order.py`` (the static N = 1e4 state of ``bench_static.py``, tiled
k x k, in spatial order, damped dynamics at dt = 0.1), each the best of ``--repeat`` calls after
one to warm.  Each row holds the three speed-ups of one round, so the stepper's can be read
against the machine's own ceiling of that round.

    python benchmarks/bench_static.py --n 10000 --steps 10 --repeat 1 --state st.pkl   # the state
    python benchmarks/bench_threads.py --state st.pkl --tiles 1 3 --rounds 10 [--json FILE]
"""

import argparse
import json
import os
import pickle
import sys

os.environ.setdefault("NUMBA_NUM_THREADS", "2")

import numba  # noqa: E402
import numpy as np  # noqa: E402
from bench_order import tiled  # noqa: E402
from bench_static import control  # noqa: E402
from bench_streaming import best, compute, triad  # noqa: E402

import fricjam  # noqa: E402
from fricjam.dem.engine import Engine  # noqa: E402
from fricjam.dem.prepare import spatial_order  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--state", required=True, help="bench_static.py's --state file (N = 1e4)")
    ap.add_argument("--tiles", type=int, nargs="+", default=[1, 3], help="k of the k x k tiling")
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--steps", type=int, default=100, help="stepper steps per timing")
    ap.add_argument("--repeat", type=int, default=3, help="timings per loop and round (best)")
    ap.add_argument("--json", help="append one JSON line per round to this file")
    a = ap.parse_args()
    if numba.config.NUMBA_NUM_THREADS < 2:
        sys.exit("bench_threads.py needs NUMBA_NUM_THREADS >= 2")
    with open(a.state, "rb") as f:
        snap = pickle.load(f)["snapshot"]
    rng = np.random.default_rng(0)
    b, c, out = rng.random(4_000_000), rng.random(4_000_000), np.empty(4_000_000)
    small, small_out = rng.random(100_000), np.empty(100_000)
    loops = {"compute": lambda: compute(small_out, small), "triad": lambda: triad(out, b, c, 2.0)}
    law = fricjam.ContactLaw(mu=0.5)
    for k in a.tiles:
        pos, r0, cell = tiled(snap, k)
        order = spatial_order(pos, 2.0 * r0.mean())
        engines = {t: Engine(pos[order], r0[order], cell, law, threads=t,
                             skin=float(snap["skin"]) / (2.0 * r0.mean())) for t in (1, 2)}
        ctl = control(engines[1], 0.1, 0.05)
        for e in engines.values():
            e.run(20, ctl)  # compiled and warm
        for r in range(a.rounds):
            walls = {}
            for t, e in engines.items():
                numba.set_num_threads(t)
                for name, f in loops.items():
                    walls[name, t] = best(f, a.repeat)
                walls["stepper", t] = best(lambda: e.run(a.steps, ctl), a.repeat)
            gain = {name: walls[name, 1] / walls[name, 2] for name in ("compute", "triad",
                                                                        "stepper")}
            row = {"engine": "fricjam", "benchmark": "threads", "N": len(r0), "round": r,
                   "steps": a.steps,
                   **{f"{name}_wall_{t}": w for (name, t), w in walls.items()},
                   **{f"{name}_gain": g for name, g in gain.items()},
                   "version": fricjam.__version__}
            print(f"N={len(r0)} round {r}: 2 threads / 1 thread: stepper {gain['stepper']:.2f}x, "
                  f"compute loop {gain['compute']:.2f}x, triad {gain['triad']:.2f}x "
                  f"(stepper {a.steps * len(r0) / walls['stepper', 2]:.3g} particle-steps/s)",
                  file=sys.stderr, flush=True)
            if a.json:
                with open(a.json, "a") as f:
                    f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
