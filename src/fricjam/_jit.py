"""The one place that sets numba options, and a disk cache that cannot serve stale kernels.

Every kernel in fricjam is compiled with :data:`njit` (or :data:`njit_parallel`) from this module,
so the options are uniform:

* float64 throughout, no ``fastmath`` (it folds ``isnan`` away, numba#2919);
* serial kernels by default, bit-reproducible; the threaded kernels (:data:`njit_parallel`) are
  written so that their results do not depend on the thread count (see :mod:`fricjam.core.forces`);
* on-disk caching on by default, so the compile cost is paid once per machine.
  ``FRICJAM_NUMBA_CACHE=0`` switches it off (e.g. on read-only installs).

**Why the cache is keyed on all kernel sources.**  numba stamps a cached function with the
modification time and size of *its own* file only.  A kernel in ``forces.py`` that inlines the
contact law of ``contact.py`` would keep serving its old machine code after an edit of
``contact.py``, so local runs could test stale physics.  fricjam therefore keeps its cache in a
directory named by a hash of the source of every module that defines kernels
(:func:`kernel_source_key`): any edit of any kernel module starts a fresh cache.  The directory
lies under ``FRICJAM_NUMBA_CACHE_DIR``, else ``NUMBA_CACHE_DIR``, else ``~/.cache/fricjam``
(``$XDG_CACHE_HOME/fricjam``); where none of these is writable, caching is off.  Old directories
are left in place (a few MB each; delete ``~/.cache/fricjam`` to reclaim them).
"""

import hashlib
import os
import types
from pathlib import Path

import numba
from numba.core import config as _numba_config

_PACKAGE = Path(__file__).resolve().parent
_OPTIONS = dict(fastmath=False, error_model="numpy")


def kernel_source_key(package=_PACKAGE):
    """A hash of the source of every module in ``package`` that defines numba kernels.

    Parameters
    ----------
    package : pathlib.Path
        Directory of the package (searched recursively).

    Returns
    -------
    str
        16 hex digits of a sha256 over the (relative path, bytes) of each ``*.py`` file that
        mentions ``njit``, plus the numba version.
    """
    h = hashlib.sha256(numba.__version__.encode())
    for path in sorted(package.rglob("*.py")):
        text = path.read_bytes()
        if b"njit" in text:
            h.update(str(path.relative_to(package)).encode() + b"\0" + text + b"\0")
    return h.hexdigest()[:16]


def _cache_dir():
    """The cache directory of this source version, or None if caching is off or impossible."""
    if os.environ.get("FRICJAM_NUMBA_CACHE", "1").lower() in ("0", "false", "no", "off"):
        return None
    try:
        base = (os.environ.get("FRICJAM_NUMBA_CACHE_DIR") or os.environ.get("NUMBA_CACHE_DIR")
                or Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "fricjam")
        path = Path(base) / f"kernels-{kernel_source_key()}"
        path.mkdir(parents=True, exist_ok=True)
    except (OSError, RuntimeError):  # no writable place, or no home directory
        return None
    return str(path) if os.access(path, os.W_OK) else None


CACHE_DIR = _cache_dir()
"""Where this version's compiled kernels are cached (None: no disk cache)."""


def _decorate(parallel):
    def compile_(func, options):
        if CACHE_DIR is None:
            return numba.njit(cache=False, parallel=parallel, **_OPTIONS, **options)(func)
        # numba fixes a function's cache location when it is decorated: point it at our keyed
        # directory for that moment only, so other numba users in the process are not affected
        saved = _numba_config.CACHE_DIR
        _numba_config.CACHE_DIR = CACHE_DIR
        try:
            return numba.njit(cache=True, parallel=parallel, **_OPTIONS, **options)(func)
        finally:
            _numba_config.CACHE_DIR = saved

    def decorator(func=None, **options):
        if func is None:  # used as @njit(inline="always")
            return lambda f: compile_(f, options)
        return compile_(func, options)

    return decorator


njit = _decorate(parallel=False)
"""Decorator for serial fricjam kernels (``@njit``, or ``@njit(inline="always")`` for helpers
that numba must inline into their callers)."""

njit_parallel = _decorate(parallel=True)
"""Decorator for threaded fricjam kernels (``prange`` loops, thread-count independent results)."""


def variant(func, name, **replace):
    """A copy of the Python function ``func`` named ``name`` whose global names ``replace`` map to
    other objects: one source compiled twice, e.g. serial and threaded with the threaded
    callees swapped in.  The new name keeps the two compilations apart in numba's cache.
    """
    namespace = dict(func.__globals__)
    namespace.update(replace)
    f = types.FunctionType(func.__code__, namespace, name, func.__defaults__, func.__closure__)
    f.__qualname__ = name
    f.__doc__ = func.__doc__
    return f
