#!/usr/bin/env python3
"""Every seed at the lowest pressures: convergence, steps and wall time of N = 1000 packings.

The performance issue's robustness grid: N = 1000; mu = 0, 0.1, 1, inf; p = 1e-7, 1e-6, 1e-5;
five seeds each, one core, the default protocol and criteria.  One JSON line per packing, then a
table per state (converged count, median wall time and steps, corrections, recoveries).

    python benchmarks/bench_lowp.py --out lowp.jsonl [--seeds 5] [--n 1000]
    python benchmarks/bench_lowp.py --out lowp.jsonl --table        # the table only
    python benchmarks/bench_lowp.py --out lowp.jsonl --p 1e-7       # one pressure of the grid
"""

import argparse
import json
import math
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

GRID = [(p, mu) for p in (1e-5, 1e-6, 1e-7) for mu in (0.0, 0.1, 1.0, math.inf)]


def label(mu):
    return "inf" if math.isinf(mu) else mu


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="JSON lines file (appended; done rows are skipped)")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--p", nargs="+", type=float, help="run only these pressures of the grid")
    ap.add_argument("--table", action="store_true", help="only print the table of --out")
    a = ap.parse_args()
    rows = [json.loads(x) for x in Path(a.out).read_text().splitlines()] if Path(a.out).exists() else []
    if not a.table:
        import fricjam

        fricjam.prepare(64, 0.5, 1e-3, seed=0)  # compile outside the timing
        done = {(r["mu"], r["p"], r["seed"]) for r in rows if r["n"] == a.n}
        for p, mu in GRID:
            if a.p is not None and p not in a.p:
                continue
            for seed in range(a.seeds):
                if (label(mu), p, seed) in done:
                    continue
                t = time.perf_counter()
                pk = fricjam.prepare(a.n, mu, p, seed=seed)
                c = pk.convergence
                row = {"n": a.n, "mu": label(mu), "p": p, "seed": seed, "converged": c.converged,
                       "reason": c.reason, "wall": time.perf_counter() - t, "steps": c.steps,
                       "corrections": c.corrections, "recoveries": c.recoveries,
                       "z": pk.summary()["z"], "phi": pk.phi, "version": fricjam.__version__,
                       "protocol_version": pk.protocol.get("version")}
                rows.append(row)
                with open(a.out, "a") as f:
                    f.write(json.dumps(row) + "\n")
                print(f"N={a.n} mu={row['mu']} p={p:g} seed={seed} {c.reason} wall={row['wall']:.1f}s "
                      f"steps={c.steps}", file=sys.stderr, flush=True)
    print(f"{'mu':>5} {'p':>7} {'converged':>10} {'wall median':>12} {'wall max':>9} "
          f"{'steps median':>13} {'corrections':>12} {'recoveries':>11}")
    for p, mu in GRID:
        sel = [r for r in rows if r["mu"] == label(mu) and r["p"] == p and r["n"] == a.n]
        if not sel:
            continue
        med = lambda k: statistics.median(r[k] for r in sel)  # noqa: E731
        print(f"{label(mu)!s:>5} {p:>7g} {sum(r['converged'] for r in sel):>4}/{len(sel):<5} "
              f"{med('wall'):>11.1f}s {max(r['wall'] for r in sel):>8.1f}s {med('steps'):>13,.0f} "
              f"{med('corrections'):>12.0f} {med('recoveries'):>11.0f}")


if __name__ == "__main__":
    main()
