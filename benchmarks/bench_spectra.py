#!/usr/bin/env python3
"""Spectra at scale: each method's time, peak memory and accuracy, one packing at a time.

For each packing (mu = 0.5, p = 1e-4 by default, prepared once and cached like bench_modes.py,
or given as files), in a fresh process per method so that its peak memory is its own:

* ``dense``: every mode (LAPACK), up to the dense limit;
* ``kpm``: the DOS by the kernel polynomial method (M moments, R vectors), its stochastic error
  and kernel width at omega*, and, where the dense spectrum exists, the largest |I_KPM - I|;
* ``slice``: every mode below 3 omega* (omega* from the KPM curve's crossover fit), and, where the
  dense spectrum exists, the largest eigenvalue difference.

    python benchmarks/bench_spectra.py --n 1000 4000 [--json FILE]
    python benchmarks/bench_spectra.py --file big.h5 --methods kpm slice
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def one(method, path, moments, vectors):
    """Run one method on one packing file in this process; print a JSON line."""
    import numpy as np

    import fricjam
    from fricjam.analysis.spectrum import Spectrum, crossover_fit

    pk = fricjam.load_packing(path)
    scale = pk.pressure ** (1 / 6)
    row = {"engine": "fricjam", "benchmark": "spectra", "method": method, "N": pk.n,
           "mu": pk.mu, "p": pk.pressure, "file": str(path)}
    t = time.perf_counter()
    if method == "dense":
        m = fricjam.vibrational_modes(pk, method="dense")
        np.save(str(path) + ".dense.npy", m.eigenvalues)
        row.update(n_dof=m.n_dof, modes=len(m.eigenvalues))
    elif method == "kpm":
        m = fricjam.vibrational_modes(pk, method="kpm", n_moments=moments, n_vectors=vectors)
        wall = time.perf_counter() - t
        dos = fricjam.density_of_states([m])
        w_star = float(crossover_fit(Spectrum.from_kpm(dos))[0])
        i, err = dos.integrated(np.array([w_star]), error=True)
        row.update(n_dof=m.n_dof, moments=moments, vectors=vectors, omega_star_crossover=w_star,
                   resolution_at_omega_star=float(dos.resolution(w_star) / w_star),
                   idos_at_omega_star=float(i[0]), idos_error_at_omega_star=float(err[0]),
                   resolved_from=dos.bottom)
        dense = Path(str(path) + ".dense.npy")
        if dense.exists():
            lam = np.sort(np.load(dense))
            w = np.sqrt(np.clip(lam[2:], 0, None)) / scale
            grid = np.linspace(dos.bottom, 0.9 * dos.omega_max, 400)
            exact = np.searchsorted(w, grid, side="right") / len(w)
            got, e = dos.integrated(grid, error=True)
            row.update(max_idos_deviation=float(np.abs(got - exact).max()),
                       max_idos_error=float(e.max()))
        json.dump({**row, "wall": wall, "maxrss_mb": _maxrss_mb()}, sys.stdout)
        print()
        Path(str(path) + ".omega_star").write_text(repr(w_star))
        return
    elif method == "slice":
        w_file = Path(str(path) + ".omega_star")
        if not w_file.exists():
            raise SystemExit(f"run kpm on {path} first (it estimates omega*)")
        w_star = float(w_file.read_text())
        m = fricjam.vibrational_modes(pk, method="slice", omega_max=3 * w_star * scale)
        row.update(n_dof=m.n_dof, modes=len(m.eigenvalues), omega_cut_scaled=3 * w_star)
        dense = Path(str(path) + ".dense.npy")
        if dense.exists():
            lam = np.sort(np.load(dense))
            ref = lam[lam < m.cut]
            row.update(dense_count=len(ref), count_equal=len(ref) == len(m.eigenvalues),
                       max_eigenvalue_difference=float(np.abs(ref - m.eigenvalues).max())
                       if len(ref) == len(m.eigenvalues) else None)
    row.update(wall=time.perf_counter() - t, maxrss_mb=_maxrss_mb())
    json.dump(row, sys.stdout)
    print()


def _maxrss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def packing(n, mu, p, seed):
    sys.path.insert(0, str(HERE))
    from bench_modes import CACHE
    from bench_modes import packing as cached

    cached(n, mu, p, seed)
    return CACHE / f"n{n}_mu{mu:g}_p{p:g}_s{seed}.h5"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="*", default=[])
    ap.add_argument("--file", nargs="*", default=[], help="packing files")
    ap.add_argument("--mu", type=float, default=0.5)
    ap.add_argument("--p", type=float, default=1e-4)
    ap.add_argument("--methods", nargs="+", default=["dense", "kpm", "slice"])
    ap.add_argument("--moments", type=int, default=1024)
    ap.add_argument("--vectors", type=int, default=16)
    ap.add_argument("--json", help="append the JSON lines to this file")
    ap.add_argument("--one", nargs=2, metavar=("METHOD", "FILE"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.one:
        return one(a.one[0], a.one[1], a.moments, a.vectors)
    files = [packing(n, a.mu, a.p, 0) for n in a.n] + [Path(f) for f in a.file]
    for f in files:
        for method in a.methods:
            if method == "dense" and fricjam_dof(f) > 15000:
                continue
            run = subprocess.run([sys.executable, __file__, "--one", method, str(f), "--moments",
                                  str(a.moments), "--vectors", str(a.vectors)],
                                 capture_output=True, text=True, env=os.environ)
            if run.returncode:
                print(run.stderr, file=sys.stderr)
                continue
            row = json.loads(run.stdout.splitlines()[-1])
            print(" ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                           for k, v in row.items() if k not in ("engine", "benchmark", "file")),
                  file=sys.stderr)
            if a.json:
                with open(a.json, "a") as out:
                    out.write(json.dumps(row) + "\n")


def fricjam_dof(path):
    import h5py

    with h5py.File(path, "r") as f:
        return 3 * len(f["radii"])


if __name__ == "__main__":
    main()
