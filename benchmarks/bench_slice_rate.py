#!/usr/bin/env python3
"""Every mode below 3 omega* of a large packing: the exact count, the slicing rate, the memory.

Slicing the low end of a 10^5-grain spectrum takes hours on 2 cores, so this measures what it
can within a budget: the exact number of modes below the cut (one LDL^T inertia count), the
first slices of the run (wall time, modes found), the peak memory, and the whole run's time
extrapolated at the measured rate (slices cost about the same across the low end: each takes
the SLICE_K eigenvalues nearest its shift).

    python benchmarks/bench_slice_rate.py --file n100000.h5 --budget 900
    python benchmarks/bench_slice_rate.py --n 100000 --threads 2 --budget 900   # packing first
"""

import argparse
import json
import resource
import time


class _Budget(Exception):
    pass


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--file", help="packing HDF5 file")
    ap.add_argument("--n", type=int, help="prepare a packing of N grains (mu 0.5, p 1e-4, seed 1)")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--cut", type=float, default=3.0, help="cut in units of omega* (default 3)")
    ap.add_argument("--budget", type=float, default=900.0, help="seconds of slicing (default 900)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    import fricjam
    from fricjam.analysis.dynamical import dynamical_matrix
    from fricjam.analysis.slicing import count_below, eigenvalues_below
    from fricjam.analysis.spectrum import Spectrum, crossover_fit

    row = {"benchmark": "slice_rate"}
    if args.file:
        pk = fricjam.load_packing(args.file)
    else:
        t = time.perf_counter()
        pk = fricjam.prepare(args.n, 0.5, 1e-4, seed=1, threads=args.threads)
        row["prepare_s"] = time.perf_counter() - t
    d = dynamical_matrix(pk).matrix()
    t = time.perf_counter()
    kpm = fricjam.vibrational_modes(pk, method="kpm")
    w_star = float(crossover_fit(Spectrum.from_kpm(fricjam.density_of_states([kpm])))[0])
    row["kpm_s"] = time.perf_counter() - t
    lam_cut = (args.cut * w_star * pk.pressure ** (1 / 6)) ** 2
    t = time.perf_counter()
    total = count_below(d, lam_cut)
    row.update(N=pk.n, n_dof=d.shape[0], omega_star=w_star, cut_omega_star=args.cut,
               modes_below_cut=total, count_s=time.perf_counter() - t)
    marks = []
    t0 = time.perf_counter()

    def progress(found, _total):
        marks.append((time.perf_counter() - t0, found))
        if marks[-1][0] > args.budget:
            raise _Budget

    try:
        eigenvalues_below(d, lam_cut, progress=progress)
        complete = True
    except _Budget:
        complete = False
    elapsed, found = marks[-1] if marks else (time.perf_counter() - t0, 0)
    row.update(complete=complete, slices=len(marks), modes_found=found, slicing_s=elapsed,
               seconds_per_slice=elapsed / max(len(marks), 1),
               extrapolated_total_s=elapsed * total / max(found, 1),
               peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
    if args.json:
        print(json.dumps(row))
    else:
        for k, v in row.items():
            print(f"{k:>22}: {v:.4g}" if isinstance(v, float) else f"{k:>22}: {v}")


if __name__ == "__main__":
    main()
