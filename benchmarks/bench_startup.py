#!/usr/bin/env python3
"""What a user waits for: whole processes, start-up included (issue 29).

Alternating, in rounds: ``fricjam --help``, ``fricjam info FILE``, and the one-packing job
``fricjam pack --n 1000 --mu 0.5 --pressure 1e-4`` (whole process, beside the packing's own wall
from its ``--json``), with this checkout's code and, given ``--old-src``, an older source tree
(``PYTHONPATH``) on the same interpreter and kernel cache; then the LAMMPS job of
``../shared/bench/lammps/jam_lammps.py`` (same N, mu, p), whole process.  Start-up overhead is
the whole process minus the packing's own wall.

    python benchmarks/bench_startup.py --rounds 3 --old-src /tmp/old/src
    LAMMPS_VENV=.venv python benchmarks/bench_startup.py --rounds 3   # lammps from this venv
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

LAMMPS = Path(__file__).resolve().parents[2] / "shared" / "bench" / "lammps" / "jam_lammps.py"


def timed(cmd, env):
    t0 = time.perf_counter()
    out = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{out.stderr[-2000:]}")
    return wall, out.stdout


#: in one fresh process: the imports of a preparation, then a tiny packing, which loads every
#: kernel of ``prepare`` from numba's disk cache (its steps take milliseconds)
LOAD = """
import json, time
t0 = time.perf_counter()
from fricjam.dem.prepare import prepare
t1 = time.perf_counter()
prepare(64, 0.5, 1e-2, seed=0)
t2 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "kernels": t2 - t1}))
"""


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--old-src", help="an older fricjam source tree (its src/ directory)")
    ap.add_argument("--no-lammps", action="store_true")
    a = ap.parse_args()
    versions = {"new": dict(os.environ)}
    if a.old_src:
        versions["old"] = {**os.environ, "PYTHONPATH": a.old_src}
    fj = [sys.executable, "-m", "fricjam"]
    work = Path(tempfile.mkdtemp())
    info_file = None
    rows = []
    for r in range(a.rounds):
        for name, env in versions.items():
            out = work / f"{name}{r}"
            wall, text = timed(fj + ["pack", "--n", "1000", "--mu", "0.5", "--pressure", "1e-4",
                                     "--seed", "0", "--out", str(out), "--quiet", "--json"], env)
            packing = json.loads(text)["packings"][0]
            info_file = info_file or next(out.glob("*.h5"))
            help_wall, _ = timed(fj + ["--help"], env)
            info_wall, _ = timed(fj + ["info", str(info_file)], env)
            load = json.loads(timed([sys.executable, "-c", LOAD], env)[1])
            rows.append({"version": name, "round": r, "help": help_wall, "info": info_wall,
                         "import": load["import"], "kernels": load["kernels"],
                         "pack": wall, "pack_own": packing["convergence"]["wall"]})
            print(json.dumps(rows[-1]), flush=True)
        if not a.no_lammps:
            wall, text = timed([sys.executable, str(LAMMPS), "--n", "1000", "--p", "1e-4",
                                "--json"], dict(os.environ))
            line = json.loads(text.strip().splitlines()[-1])
            rows.append({"version": "lammps", "round": r, "pack": wall, "pack_own": line["wall"]})
            print(json.dumps(rows[-1]), flush=True)
    print("\nmedians over rounds [s]")
    print("version  --help  info   import prepare  load kernels  pack (whole)  pack (own wall)  "
          "start-up overhead")
    med = {}
    for name in list(versions) + ([] if a.no_lammps else ["lammps"]):
        sel = [x for x in rows if x["version"] == name]
        m = {k: statistics.median(x[k] for x in sel) for k in sel[0] if k not in ("version", "round")}
        med[name] = m
        nan = float("nan")
        print(f"{name:<8} {m.get('help', nan):<7.3f} {m.get('info', nan):<6.3f} "
              f"{m.get('import', nan):<15.2f} {m.get('kernels', nan):<13.2f} "
              f"{m['pack']:<13.2f} {m['pack_own']:<16.2f} "
              f"{statistics.median(x['pack'] - x['pack_own'] for x in sel):.2f}")
    if "lammps" in med:
        for name in versions:
            ratios = [x["pack"] / y["pack"] for x, y in
                      zip([x for x in rows if x["version"] == name],
                          [y for y in rows if y["version"] == "lammps"])]
            print(f"whole-process ratio {name} / LAMMPS, per round: "
                  + ", ".join(f"{q:.3f}" for q in ratios))


if __name__ == "__main__":
    main()
