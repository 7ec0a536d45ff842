"""What a benchmark row must say about the threads and kernels it ran on: the thread count it asks
numba for, read from its command line before numba starts (numba fixes ``NUMBA_NUM_THREADS`` when
it is imported), and the OpenBLAS kernel set that ran."""

import sys


def threads_from_argv(default=1):
    """The largest of ``--threads T [T ...]`` (or ``--threads=T``) in ``sys.argv``, else
    ``default``, as a string for ``NUMBA_NUM_THREADS``."""
    argv = sys.argv[1:]
    counts = []
    for k, a in enumerate(argv):
        if a.startswith("--threads="):
            counts.append(int(a.split("=", 1)[1]))
        elif a == "--threads":
            for b in argv[k + 1:]:
                if b.startswith("-"):
                    break
                counts.append(int(b))
    return str(max(counts, default=default))


def blas_kernels():
    """The kernel set of each OpenBLAS the process loaded (threadpoolctl's ``architecture``, e.g.
    ``"SkylakeX"`` or ``"Haswell"``): dense LAPACK times depend on it as much as on the CPU, and
    ``OPENBLAS_CORETYPE`` in the environment overrides OpenBLAS's own choice."""
    from threadpoolctl import threadpool_info

    return sorted({i.get("architecture", "?") for i in threadpool_info()
                   if i["internal_api"] == "openblas"})
