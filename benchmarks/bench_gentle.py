#!/usr/bin/env python3
"""Gentle, fast and default packings side by side: wall time, steps, z, phi and how sharp the count
of fully mobilized contacts is (issue 28).

Each (preparation, mu, p, seed) is prepared from the same random start by the default recipe
(``fricjam-5``), the gentle recipe at its "gentle" and "fast" rates
(:data:`fricjam.dem.settings.GENTLENESS`), or "descent": the gentle recipe decompressing from
``DESCEND_FROM`` (``Protocol.descend_from``) to lower targets, two at a time (one per core, alternating
preparations so that both cores see each), and one JSON line per packing goes to ``--out``:
wall time, steps, z, phi, n_m at the tolerances 1e-12 ... 1e-2, their spread and the contacts just
below the cap (:func:`fricjam.core.network.mobilized_sensitivity`), z - z_iso^m.

    python benchmarks/bench_gentle.py --n 1000 --mu 0.1 1 --pressure 1e-6 --seeds 700 701 \
        --out gentle.jsonl
    python benchmarks/bench_gentle.py --preparations descent --pressure 1e-5 --out descent.jsonl
"""

import argparse
import json
import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor

PREPARATIONS = ("default", "gentle", "fast", "descent")
#: where the "descent" preparation starts its decompression
DESCEND_FROM = 1e-4


def protocol_of(preparation):
    from fricjam.dem.settings import GENTLENESS, Protocol

    if preparation == "default":
        return Protocol()
    if preparation == "descent":
        return Protocol(recipe="gentle", descend_from=DESCEND_FROM)
    return Protocol(recipe="gentle", kappa=GENTLENESS[preparation])


def one(job):
    import fricjam
    from fricjam.core.network import contact_network, mobilized_sensitivity

    preparation, n, mu, p, seed = job
    t = time.perf_counter()
    pk = fricjam.prepare(n, mu, p, seed=seed, protocol=protocol_of(preparation))
    wall = time.perf_counter() - t
    net = contact_network(pk)
    s = mobilized_sensitivity(pk)
    return {"preparation": preparation, "n": n, "mu": mu, "pressure": p, "seed": seed,
            "converged": pk.converged, "wall": wall, "steps": pk.convergence.steps,
            "z": net.z, "phi": pk.phi, "n_m": {f"{k:g}": v for k, v in s["n_m"].items()},
            "spread": s["spread"], "below_cap": s["below_cap"],
            "z_minus_z_iso_m": net.z - 3 - s["n_m"][1e-6], "cpu": platform.processor() or
            platform.machine()}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--mu", type=float, nargs="+", default=[0.1, 1.0])
    ap.add_argument("--pressure", type=float, nargs="+", default=[1e-6])
    ap.add_argument("--seeds", type=int, nargs="+", default=[700, 701])
    ap.add_argument("--preparations", nargs="+", choices=PREPARATIONS, default=["default", "gentle"])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="gentle.jsonl")
    a = ap.parse_args()
    jobs = [(prep, a.n, mu, p, seed) for mu in a.mu for p in a.pressure for seed in a.seeds
            for prep in a.preparations]
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    with ProcessPoolExecutor(a.workers) as pool, open(a.out, "a") as out:
        for row in pool.map(one, jobs):
            out.write(json.dumps(row) + "\n")
            out.flush()
            print(f"{row['preparation']:8s} mu={row['mu']:<5g} p={row['pressure']:<7g} "
                  f"seed={row['seed']} {'ok ' if row['converged'] else 'NOT'} "
                  f"wall {row['wall']:7.1f} s  steps {row['steps']:8d}  z {row['z']:.4f}  "
                  f"n_m(1e-6) {row['n_m']['1e-06']:.4f}  spread {row['spread']:.3f}  "
                  f"z - z_iso^m {row['z_minus_z_iso_m']:+.4f}", flush=True)


if __name__ == "__main__":
    main()
