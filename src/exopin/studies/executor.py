"""Where the runs of a study execute: in this process, a local process pool, or a Dask cluster.

Every backend offers the same two things, so a study has one code path whatever runs it:
``workers`` (how many runs can execute at once) and :meth:`Backend.map_unordered` (submit every
item, yield ``(item, result)`` as each finishes). Results do not depend on the backend: each run
is a pure function of its :class:`~exopin.studies.runs.RunSpec`.

- :class:`InlineBackend`: one worker, this process (``workers=1``).
- :class:`PoolBackend`: ``concurrent.futures.ProcessPoolExecutor`` with the ``spawn`` start
  method (fresh interpreters: no state inherited from the caller), one process per core by
  default.
- :class:`DaskBackend`: ``dask.distributed``; ``address`` is an existing scheduler
  (``tcp://host:8786``), or ``"local"`` to start a ``LocalCluster`` of ``workers`` processes with
  one thread each (the simulation is pure Python: threads would share one interpreter lock, so
  start cluster workers with ``--nthreads 1`` too).
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any

from exopin.errors import ConfigError
from exopin.simulation.resources import cap_workers, check_workers
from exopin.studies.extra import import_studies_module

#: How often a worker checks that its parent is alive [s] (where prctl is not available).
WATCHDOG_S = 0.5
_PR_SET_PDEATHSIG = 1


def init_worker(parent: int) -> None:
    """Initialise a pool worker: it ends with its parent and leaves shutdown to the parent.

    - SIGTERM gets its default action (a forked worker inherits the parent's handler, which
      raises in the parent so that its pool is stopped; in a worker it would only fail the run);
    - SIGINT is ignored (Ctrl-C reaches every process of the terminal's group: the parent stops
      the pool and terminates its workers, which would otherwise each print a traceback);
    - on Linux, ``prctl(PR_SET_PDEATHSIG, SIGTERM)`` has the kernel send SIGTERM to the worker
      when its parent dies, even by SIGKILL; everywhere, a watchdog thread checks
      ``os.getppid()`` every :data:`WATCHDOG_S` s and exits when the parent is gone (an orphan is
      re-parented), so no worker outlives its study holding memory and the caller's stdout;
    - the reference plausibility warnings are not repeated (the parent printed them).

    Args:
        parent: the parent's process id (``os.getpid()`` where the pool was made).
    """
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(WATCHDOG_S)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="exopin-parent-watchdog", daemon=True).start()
    from exopin.reference.checks import ReferenceWarning

    warnings.simplefilter("ignore", ReferenceWarning)


def stop_pool(pool: ProcessPoolExecutor) -> None:
    """Cancel the queued work of ``pool``, terminate its workers (running runs too), and wait.

    For an interrupted caller (an exception, Ctrl-C, SIGTERM): ``shutdown(wait=True)`` alone
    would wait for every running run to finish.
    """
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        with contextlib.suppress(Exception):
            if process.is_alive():
                process.terminate()
    for process in processes:
        with contextlib.suppress(Exception):
            process.join(timeout=5)
            if process.is_alive():
                process.kill()
                process.join(timeout=5)


class Backend:
    """The interface of every backend (also a context manager that closes it)."""

    workers: int = 1
    name: str = "inline"

    def map_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple]:
        """Run ``fn`` on every item; yield ``(item, fn(item))`` in order of completion."""
        raise NotImplementedError

    def close(self) -> None:
        """Release the workers."""

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class InlineBackend(Backend):
    """Run every item in this process, one after the other."""

    def map_unordered(self, fn, items):
        """Yield ``(item, fn(item))`` in the order of ``items``."""
        for item in items:
            yield item, fn(item)


class PoolBackend(Backend):
    """A pool of ``workers`` local processes."""

    name = "process-pool"

    def __init__(self, workers: int):
        self.workers = int(workers)
        self._pool = ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=init_worker,
            initargs=(os.getpid(),),
        )

    def map_unordered(self, fn, items):
        """Submit every item; yield each as it finishes; cancel the rest if one fails."""
        pending = {self._pool.submit(fn, item): item for item in items}
        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    item = pending.pop(future)
                    yield item, future.result()
        finally:
            for future in pending:
                future.cancel()

    def close(self) -> None:
        """Stop the pool (queued runs are cancelled)."""
        self._pool.shutdown(wait=True, cancel_futures=True)

    def terminate(self) -> None:
        """Stop the pool now: queued runs are cancelled and running ones killed."""
        stop_pool(self._pool)

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is None:
            self.close()
        else:  # interrupted (an error, Ctrl-C, SIGTERM): do not wait for the running runs
            self.terminate()


class DaskBackend(Backend):
    """A ``dask.distributed`` cluster: an existing scheduler, or a local one."""

    name = "dask"

    def __init__(self, address: str, workers: int | None = None):
        distributed = import_studies_module("distributed", "a Dask cluster (--scheduler)")
        Client, LocalCluster = distributed.Client, distributed.LocalCluster
        self._cluster = None
        if address == "local":
            self._cluster = LocalCluster(
                n_workers=workers or os.cpu_count() or 1,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
            )
            address = self._cluster.scheduler_address
        try:
            self._client = Client(address, timeout="20s")
        except OSError as exc:
            if self._cluster is not None:
                self._cluster.close()
            raise ConfigError(
                f"cannot reach a Dask scheduler at {address!r} ({exc}); start one "
                "(dask scheduler; dask worker ADDRESS --nthreads 1) or pass --scheduler local"
            ) from exc
        self.address = address
        self.workers = max(1, sum(self._client.nthreads().values()))

    def map_unordered(self, fn, items):
        """Submit every item to the cluster; yield each as it finishes."""
        from distributed import as_completed

        futures = {}
        for item in items:
            futures[self._client.submit(fn, item, pure=False)] = item
        try:
            for future in as_completed(futures):
                yield futures[future], future.result()
        finally:
            self._client.cancel(list(futures))

    def close(self) -> None:
        """Disconnect (and stop the local cluster, if this backend started it)."""
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()


def open_backend(workers: int | None = None, scheduler: str | None = None) -> Backend:
    """The backend for ``--workers`` and ``--scheduler``.

    Args:
        workers: processes on this machine (default: one per core, at most the cores:
            :func:`exopin.simulation.resources.cap_workers`); with ``scheduler="local"`` the size
            of the local Dask cluster. Ignored for an existing cluster (but still must be >= 1).
        scheduler: a Dask scheduler address, ``"local"``, or None for this machine.

    Raises:
        ConfigError: ``workers`` is not a whole number >= 1, or the scheduler cannot be reached.
    """
    if scheduler:
        if scheduler == "local":
            workers = cap_workers(workers)  # a local cluster shares this machine's cores
        elif workers is not None:
            check_workers(workers)
        return DaskBackend(scheduler, workers)
    workers = cap_workers(workers)
    return InlineBackend() if workers == 1 else PoolBackend(workers)
