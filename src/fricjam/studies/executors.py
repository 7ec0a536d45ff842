"""Executors: where the tasks of a study run, behind one interface.

Both take a function ``fn(task, root)`` and yield its results as tasks complete:

* :class:`LocalExecutor` (default): a pool of ``workers`` local processes (spawned, with one
  numba thread and one BLAS thread each).
* :class:`DaskExecutor`: a Dask distributed cluster, given by a scheduler address, a
  ``distributed.Client`` or, for tests, a ``LocalCluster``.  Needs the ``cluster`` extra
  (``pip install fricjam[cluster]``).  On Slurm, with dask-jobqueue::

      from dask_jobqueue import SLURMCluster
      from distributed import Client
      cluster = SLURMCluster(cores=1, processes=1, memory="4GB", walltime="04:00:00",
                             job_extra_directives=["--cpus-per-task=1"],
                             job_script_prologue=["export NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1"])
      cluster.scale(jobs=64)
      fricjam.run_study("paper", "paper-study", executor=DaskExecutor(Client(cluster)))

  or start a scheduler and workers yourself and pass ``fricjam study run ... --scheduler
  tcp://host:8786``.  The study directory must be on a file system every worker sees.

A task's result does not depend on where it ran (each is a deterministic function of its
parameters), so every executor gives the same files.
"""

import concurrent.futures as cf
import multiprocessing as mp
import os
from contextlib import contextmanager

#: the thread counts a worker process is started with (one numba and one BLAS thread each)
THREAD_VARIABLES = ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@contextmanager
def single_threaded():
    """Within the block, processes started inherit one numba and one BLAS thread; the caller's
    environment is restored after it (numba refuses a thread count that changes under it)."""
    saved = {var: os.environ.get(var) for var in THREAD_VARIABLES}
    os.environ.update({var: "1" for var in THREAD_VARIABLES})
    try:
        yield
    finally:
        for var, value in saved.items():
            if value is None:
                os.environ.pop(var, None)
            else:
                os.environ[var] = value


class LocalExecutor:
    """Local worker processes."""

    def __init__(self, workers=None):
        n = os.cpu_count() or 1
        workers = n if workers is None else int(workers)
        if workers < 1:
            raise ValueError(f"workers must be a positive integer, got {workers!r}")
        self.workers = workers

    def map(self, fn, tasks, root):
        tasks = list(tasks)
        if not tasks:
            return
        with cf.ProcessPoolExecutor(self.workers, mp_context=mp.get_context("spawn")) as pool:
            with single_threaded():  # the workers are spawned by these submits
                futures = [pool.submit(fn, t, str(root)) for t in tasks]
            for f in cf.as_completed(futures):
                yield f.result()


class DaskExecutor:
    """Tasks on a Dask distributed cluster."""

    def __init__(self, scheduler):
        try:
            from distributed import Client
        except ImportError:
            raise ImportError("the Dask executor needs the 'distributed' package: "
                              "pip install 'fricjam[cluster]'") from None
        self.client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
        self.workers = max(len(self.client.scheduler_info().get("workers", {})), 1)

    def map(self, fn, tasks, root):
        from distributed import as_completed

        tasks = list(tasks)
        if not tasks:
            return
        futures = self.client.map(fn, tasks, root=str(root), pure=False)
        for f in as_completed(futures):
            yield f.result()
