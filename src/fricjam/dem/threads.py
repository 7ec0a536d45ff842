"""How many threads the time stepper uses: the default by system size, and the check of a request.

The threaded stepper gives the same bits as the serial one for any thread count
(:mod:`fricjam.dem.integrate`), so the choice is one of speed only.
"""

import os
from contextlib import contextmanager

import numba
import numpy as np

#: fewest grains for which the threaded kernels are used by default (see :func:`default_threads`)
THREADED_MIN_N = 5000


def default_threads(n):
    """Threads the engine uses for ``n`` grains by default.

    All of numba's threads (``NUMBA_NUM_THREADS``, by default one per core) from
    :data:`THREADED_MIN_N` grains on, where the threaded kernels gain (benchmarks/README.md);
    one below.  ``FRICJAM_THREADS`` overrides it for every engine.
    """
    env = os.environ.get("FRICJAM_THREADS")
    if env:
        return check_threads(int(env))
    return numba.config.NUMBA_NUM_THREADS if n >= THREADED_MIN_N else 1


def check_threads(threads):
    """``threads`` as an int, if it is a thread count numba can run (ValueError otherwise)."""
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise ValueError(f"threads must be a positive integer, got {threads!r}")
    if threads > numba.config.NUMBA_NUM_THREADS:
        raise ValueError(f"threads={threads} exceeds numba's {numba.config.NUMBA_NUM_THREADS} "
                         "threads (NUMBA_NUM_THREADS)")
    return int(threads)


@contextmanager
def thread_count(threads):
    """Inside the block numba's parallel loops run on ``threads`` threads (restored after).

    Every call of a threaded kernel goes through this, because it also starts numba's thread
    pool: numba 0.68 starts the pool when it loads a cached kernel that records the need, but a
    kernel whose parallel loops sit in a callee loaded from the disk cache (compiled by an earlier
    process) does not record it (the callee's start-up hook, ``reload_init``, is not kept when
    the cached library is linked in), and a call into a pool never started crashes the process
    (numba issues #8578 and #9938, open).
    """
    saved = numba.get_num_threads()  # starts the pool
    numba.set_num_threads(threads)
    try:
        yield
    finally:
        numba.set_num_threads(saved)
