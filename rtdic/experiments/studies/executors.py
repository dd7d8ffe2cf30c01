"""Where the points of a study run: this process, a local process pool, or a Dask cluster.

Every executor maps one picklable function over the tasks of a study and yields the results
as they finish, in any order (the study orders them by point). They share nothing else, so
the results are the same, bit for bit, whichever runs them: each point is a whole experiment
built from its file and overrides in the worker, with its own seeds.

* :class:`SerialExecutor` (``--jobs 1``): in this process, one point after another.
* :class:`PoolExecutor` (``--jobs N``, the default with the CPU count): a
  :class:`multiprocessing.pool.Pool` of ``N`` processes; an interrupted study terminates
  them, so it loses only the points in flight.
* :class:`DaskExecutor` (``--scheduler dask``): a ``dask.distributed`` cluster, at
  ``--address tcp://HOST:PORT`` or a ``LocalCluster`` of ``--jobs`` worker processes
  started (and closed) here. Needs the ``cluster`` extra (``pip install "rtdic[cluster]"``).
"""

from __future__ import annotations

import logging
import multiprocessing
import multiprocessing.pool
import os
import signal
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from rtdic.errors import RtdicError, shown

#: What a task function returns for a task it could not run (a worker lost, say).
Failure = Callable[[Any, BaseException], Any]


class SerialExecutor:
    """Runs the tasks in this process, in order."""

    name = "serial"

    def __init__(self) -> None:
        self.workers = 1

    def run(self, fn: Callable[[Any], Any], tasks: Iterable[Any], failure: Failure
            ) -> Iterator[Any]:
        """``fn(task)`` for each task, as each finishes."""
        for task in tasks:
            yield fn(task)

    def close(self) -> None:
        """Nothing to release."""

    def __enter__(self) -> SerialExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class PoolExecutor(SerialExecutor):
    """A local pool of ``jobs`` processes (the platform's default start method).

    Args:
        jobs: worker processes (``None``: the CPU count).
    """

    name = "local pool"

    def __init__(self, jobs: int | None = None) -> None:
        self.workers = jobs or os.cpu_count() or 1
        self._pool: multiprocessing.pool.Pool | None = None

    def run(self, fn: Callable[[Any], Any], tasks: Iterable[Any], failure: Failure
            ) -> Iterator[Any]:
        """``fn(task)`` in the pool, yielded as each finishes."""
        tasks = list(tasks)
        if not tasks:
            return
        self._pool = multiprocessing.Pool(min(self.workers, len(tasks)), _quiet_worker)
        yield from self._pool.imap_unordered(fn, tasks, chunksize=1)

    def close(self) -> None:
        """Terminate the workers (a point still in flight is lost, never half written)."""
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None


def _quiet_worker() -> None:
    """A pool worker leaves Ctrl-C to the study and dies quietly when it is terminated."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


class DaskExecutor(SerialExecutor):
    """A ``dask.distributed`` cluster: the one at ``address``, or a ``LocalCluster``.

    Args:
        address: the scheduler (``tcp://HOST:PORT``); ``None`` starts a ``LocalCluster`` of
            ``jobs`` single-threaded worker processes, closed with the executor.
        jobs: the LocalCluster's workers (``None``: the CPU count).

    Raises:
        RtdicError: when ``dask.distributed`` is not installed or the scheduler cannot be
            reached.
    """

    name = "dask"

    def __init__(self, address: str | None = None, jobs: int | None = None) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError as e:
            raise RtdicError('--scheduler dask needs dask.distributed: pip install '
                             '"rtdic[cluster]" (or "dask[distributed]")') from e
        self._cluster = None
        try:
            if address is None:
                self._cluster = LocalCluster(
                    n_workers=jobs or os.cpu_count() or 1, threads_per_worker=1,
                    processes=True, dashboard_address=None, silence_logs=logging.WARNING)
                self.client = Client(self._cluster)
            else:
                self.client = Client(address, timeout="20s")
        except OSError as e:
            self.close()
            raise RtdicError(f"cannot reach the Dask scheduler at {address}: {e}") from e
        self.address = self.client.scheduler.address
        self.workers = len(self.client.scheduler_info().get("workers", {})) or 1
        self._futures: list[Any] = []

    def run(self, fn: Callable[[Any], Any], tasks: Iterable[Any], failure: Failure
            ) -> Iterator[Any]:
        """``fn(task)`` on the cluster, yielded as each finishes (a lost task: ``failure``)."""
        from distributed import as_completed

        tasks = list(tasks)
        self._futures = [self.client.submit(fn, t, pure=False) for t in tasks]
        index = {f.key: t for f, t in zip(self._futures, tasks, strict=True)}
        for fut in as_completed(self._futures):
            try:
                yield fut.result()
            except Exception as e:  # a worker lost (KilledWorker) or the scheduler gone
                yield failure(index[fut.key], e)

    def close(self) -> None:
        """Cancel what is left, close the client and the LocalCluster started here."""
        client = getattr(self, "client", None)
        if client is not None:
            if self._futures:
                client.cancel(self._futures)
            client.close()
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None


def make_executor(scheduler: str = "local", jobs: int | None = None,
                  address: str | None = None) -> SerialExecutor:
    """The executor that ``--scheduler``, ``--jobs`` and ``--address`` name.

    Raises:
        RtdicError: for an unknown scheduler, or an address without ``--scheduler dask``.
    """
    if jobs is not None and jobs < 1:
        raise RtdicError(f"--jobs must be >= 1, got {jobs}")
    if scheduler == "dask":
        return DaskExecutor(address, jobs)
    if scheduler != "local":
        raise RtdicError(f"unknown scheduler {shown(scheduler)} (local, dask)")
    if address is not None:
        raise RtdicError("--address needs --scheduler dask")
    return SerialExecutor() if jobs == 1 else PoolExecutor(jobs)
