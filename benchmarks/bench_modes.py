"""Dynamical-matrix assembly and eigenmodes, against the raw LAPACK call on the same matrix.

For each N: the packing is prepared once (cached under ~/.cache/fricjam-bench/packings), then

* ``assembly``: contact table from the engine kernel, network, sparse K and D (best of repeats);
* ``modes``: :func:`fricjam.vibrational_modes`, the whole user-facing call (assembly + solve);
* ``lapack``: ``scipy.linalg.lapack.dsyevd`` (eigenvalues only) on the same dense D, LAPACK's
  two-stage ``dsyevd_2stage``; ``vibrational_modes`` calls the latter from
  ``TWO_STAGE_MIN_ORDER`` dof and the former below, and that one is the floor of the dense path
  (``overhead_vs_lapack``); and
  ``scipy.linalg.eigh(driver="evr")``, the anchor's call (``../shared/bench/README.md``);
* ``--blas-threads``: OpenBLAS threads (default: all cores; a study task runs with 1);
* ``blas_kernels`` in each row: the OpenBLAS kernel set that ran (``OPENBLAS_CORETYPE`` overrides it);
* above the dense size (or with ``--k``), the lowest k modes by shift-invert.

Example::

    python benchmarks/bench_modes.py --n 1000 4000 --repeat 3
    python benchmarks/bench_modes.py --n 10000 --k 200 --repeat 1
    python benchmarks/bench_modes.py --n 1000 --mu 0 --friction off     # the 2000 x 2000 anchor
"""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import scipy.linalg as la
from _threads import blas_kernels
from threadpoolctl import threadpool_limits

import fricjam
from fricjam.analysis.dynamical import dynamical_matrix
from fricjam.analysis.lapack import TWO_STAGE_MIN_ORDER, symmetric_eigenvalues

CACHE = Path.home() / ".cache" / "fricjam-bench" / "packings"


def packing(n, mu, p, seed):
    CACHE.mkdir(parents=True, exist_ok=True)
    path = CACHE / f"n{n}_mu{mu:g}_p{p:g}_s{seed}.h5"
    if path.exists():
        return fricjam.load_packing(path)
    t0 = time.perf_counter()
    pk = fricjam.prepare(n, mu, p, seed)
    print(f"prepared N={n} mu={mu:g} p={p:g} in {time.perf_counter() - t0:.1f} s "
          f"(converged={pk.converged})", file=sys.stderr)
    pk.save(path)
    return pk


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[1000])
    ap.add_argument("--mu", type=float, default=0.5)
    ap.add_argument("--p", type=float, default=1e-4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--friction", default="packing")
    ap.add_argument("--k", type=int, default=None, help="lowest k modes by shift-invert instead")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=None, help="append JSON lines here")
    ap.add_argument("--blas-threads", type=int, default=None, help="OpenBLAS threads (default: all)")
    args = ap.parse_args()
    with threadpool_limits(args.blas_threads):
        return run(args)


def run(args):
    # warm the kernels (compile or load the numba cache) outside the timings
    small = packing(64, args.mu, args.p, args.seed)
    fricjam.vibrational_modes(small, friction=args.friction)
    for n in args.n:
        pk = packing(n, args.mu, args.p, args.seed)
        t_asm, dm = best(lambda: dynamical_matrix(pk, friction=args.friction), args.repeat)
        t_d, d = best(dm.matrix, args.repeat)
        row = {"engine": "fricjam", "benchmark": "modes", "N": n, "mu": args.mu, "p": args.p,
               "friction": args.friction, "blas_threads": args.blas_threads, "n_dof": dm.n_dof,
               "nnz": int(d.nnz), "blas_kernels": blas_kernels(), "assembly": t_asm + t_d}
        if args.k is None and dm.n_dof <= fricjam.analysis.modes.DENSE_MAX_DOF:
            row["modes"], m = best(
                lambda: fricjam.vibrational_modes(pk, friction=args.friction, method="dense"), args.repeat)
            dense = d.toarray()
            fortran = np.asfortranarray(dense)
            lwork, liwork, _ = la.lapack.dsyevd_lwork(dm.n_dof, compute_v=0, lower=1)
            lwork = int(lwork)
            row["lapack_dsyevd"], out = best(
                lambda: la.lapack.dsyevd(fortran, compute_v=0, lower=1, lwork=lwork,
                                         liwork=liwork), args.repeat)
            w = out[0]
            copies = iter([fortran.copy(order="F") for _ in range(args.repeat)])  # it destroys its input
            row["lapack_dsyevd_2stage"], w2 = best(
                lambda: symmetric_eigenvalues(next(copies), two_stage=True), args.repeat)
            row["two_stage_speedup"] = row["lapack_dsyevd"] / row["lapack_dsyevd_2stage"]
            row["max_eig_diff_2stage"] = float(np.max(np.abs(np.sort(w) - w2)) / w.max())
            row["scipy_evr"], _ = best(
                lambda: la.eigh(dense, eigvals_only=True, driver="evr"), args.repeat)
            row["max_eig_diff"] = float(np.max(np.abs(np.sort(w) - m.eigenvalues)) / w.max())
            floor = "lapack_dsyevd_2stage" if dm.n_dof >= TWO_STAGE_MIN_ORDER else "lapack_dsyevd"
            row["overhead_vs_lapack"] = row["modes"] / row[floor]
        else:
            k = args.k or fricjam.analysis.modes.DEFAULT_K
            row["k"] = k
            row["modes_sparse"], m = best(
                lambda: fricjam.vibrational_modes(pk, friction=args.friction, k=k), args.repeat)
        row["zero_modes"] = m.n_zero
        row["z"] = m.meta["network"]["z"]
        emit(row, args.json)
    return 0


def emit(row, path=None):
    """Print a result row on stderr and append it to the JSON-lines file ``path``."""
    print(json.dumps(row), file=sys.stderr)
    if path:
        with open(path, "a") as f:
            f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    sys.exit(main())
