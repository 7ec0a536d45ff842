"""The one place that sets numba options.

Every kernel in fricjam is compiled with :data:`njit` from this module, so the options are uniform:

* float64 throughout, no ``fastmath`` (it folds ``isnan`` away, numba#2919);
* serial kernels only: the pair loop scatters into both particles of a half neighbour list, which a
  naive ``prange`` would race on, and serial execution keeps runs bit-reproducible;
* on-disk caching on by default, so the compile cost (a few seconds) is paid once per machine.
  Set ``FRICJAM_NUMBA_CACHE=0`` to switch it off (e.g. on read-only installs).
"""

import os

import numba

CACHE = os.environ.get("FRICJAM_NUMBA_CACHE", "1") not in ("0", "false", "False", "no")

njit = numba.njit(cache=CACHE, fastmath=False, error_model="numpy")
"""Decorator for fricjam kernels (``@njit``)."""
