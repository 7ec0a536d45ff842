#!/usr/bin/env python3
"""The numba compile time a user pays on a first run, and what a cached run costs.

Each measurement is a fresh Python process with its own, initially empty, kernel cache
directory (``FRICJAM_NUMBA_CACHE_DIR``): the first process compiles every kernel its job needs
and writes them to the cache, the second loads them.

    python benchmarks/bench_compile.py [--json FILE]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

JOBS = {
    "import": "import fricjam",
    "prepare N=64 (serial stepper)": "import fricjam; fricjam.prepare(64, 0.5, 1e-3, seed=0)",
    "prepare N=700, 2 threads": "import fricjam; fricjam.prepare(700, 0.5, 1e-3, seed=0, threads=2)",
    "modes + moduli N=64": ("import fricjam; pk = fricjam.prepare(64, 0.5, 1e-3, seed=0); "
                            "fricjam.vibrational_modes(pk); fricjam.elastic_moduli(pk)"),
}


def timed(code, cache):
    env = {**os.environ, "FRICJAM_NUMBA_CACHE_DIR": cache, "FRICJAM_NUMBA_CACHE": "1",
           "NUMBA_NUM_THREADS": "2"}
    run = subprocess.run([sys.executable, "-c", f"import time; t = time.perf_counter(); {code}; "
                          "print(time.perf_counter() - t)"], env=env, capture_output=True,
                         text=True, check=True)
    return float(run.stdout.split()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="append one JSON line per job to this file")
    a = ap.parse_args()
    for name, code in JOBS.items():
        with tempfile.TemporaryDirectory() as cache:
            first = timed(code, cache)
            cached = timed(code, cache)
        row = {"engine": "fricjam", "benchmark": "compile", "job": name, "first_run": first,
               "cached_run": cached, "compile": first - cached}
        print(f"{name:<32} first run {first:6.2f} s   cached {cached:6.2f} s   "
              f"compile {first - cached:6.2f} s", file=sys.stderr)
        if a.json:
            with open(a.json, "a") as f:
                f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
