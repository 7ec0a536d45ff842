#!/usr/bin/env python3
"""What a second thread can give on this machine at all: a numba ``prange`` loop with no
dependence between iterations, on 1 and 2 threads.

The threaded stepper's speed-up (``bench_static.py --threads 2``) is bounded by what the machine's
cores give to the simplest parallel loop.  Two loops, each best of ``--repeat``: a memory-bound
triad ``a = b + s c`` over arrays of ``--n`` doubles, and a compute-bound one (a few
transcendental functions per element, on data that stays in cache).

    python benchmarks/bench_streaming.py [--n 4000000] [--repeat 5] [--json]
"""

import argparse
import json
import time

import numba
import numpy as np
from numba import njit, prange


@njit(parallel=True, cache=True)
def triad(a, b, c, s):
    for i in prange(a.shape[0]):
        a[i] = b[i] + s * c[i]


@njit(parallel=True, cache=True)
def compute(a, b):
    for i in prange(a.shape[0]):
        x = b[i]
        for _ in range(20):
            x = np.sin(x) + np.sqrt(x * x + 1.0)
        a[i] = x


def best(f, repeat, *args):
    f(*args)  # compile and warm
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f(*args)
        times.append(time.perf_counter() - t)
    return min(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4_000_000, help="doubles per array (default 4e6)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    rng = np.random.default_rng(0)
    b, c = rng.random(a.n), rng.random(a.n)
    out = np.empty(a.n)
    small = rng.random(100_000)
    small_out = np.empty_like(small)
    rows = {}
    for threads in range(1, numba.config.NUMBA_NUM_THREADS + 1):
        numba.set_num_threads(threads)
        rows[threads] = {"triad_GBps": 3 * 8 * a.n / best(triad, a.repeat, out, b, c, 2.0) / 1e9,
                         "compute_Mps": small.size / best(compute, a.repeat, small_out, small) / 1e6}
    if a.json:
        print(json.dumps(rows))
        return
    for threads, r in rows.items():
        gain = {k: r[k] / rows[1][k] for k in r}
        print(f"{threads} thread(s): triad {r['triad_GBps']:.2f} GB/s ({gain['triad_GBps']:.2f}x), "
              f"compute {r['compute_Mps']:.2f} M elements/s ({gain['compute_Mps']:.2f}x)")


if __name__ == "__main__":
    main()
