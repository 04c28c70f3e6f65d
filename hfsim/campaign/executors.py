"""Executors: map :func:`hfsim.campaign.worker.fly_task` over runs, results in completion order.

Two executors, one interface (``map_unordered(tasks) -> iterator of RunOutcome``) and the same
worker function:

* :class:`LocalExecutor`: ``workers`` processes of this machine (default: one per core). Each
  process holds one run at a time, so when a process dies (a segfault in JSBSim, the OOM
  killer, ``kill -9``) the parent knows exactly which run it was flying: that run is flown again
  once in a fresh process (``attempt`` 2), and if that process dies too the run is a ``failed``
  row. Worker processes ignore SIGINT: on Ctrl-C the parent stops them and keeps what finished.
* :class:`DaskExecutor`: a Dask distributed cluster, either an existing scheduler
  (``tcp://HOST:PORT``) or a ``LocalCluster`` it starts. A task that Dask reports lost (its
  worker died: ``KilledWorker`` or a lost connection) is submitted again once, then ``failed``.

Neither executor changes a row: a run's outcome depends on its task only.

On a SLURM or PBS machine, dask-jobqueue starts the workers as batch jobs and gives the address
to pass as ``--scheduler`` (or ``scheduler=``); every worker needs hfsim installed::

    from dask_jobqueue import SLURMCluster          # or PBSCluster
    cluster = SLURMCluster(cores=1, processes=1, memory="2GB", walltime="02:00:00")
    cluster.scale(jobs=64)
    run_campaign(load_campaign("paper"), "out/paper", scheduler=cluster.scheduler_address)

Give the workers one thread each (``cores=1, processes=1`` or ``--nthreads 1``): a flight is
pure Python and C++ holding the GIL, and threads only share one core.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
import uuid
from collections import deque
from collections.abc import Iterator, Sequence
from dataclasses import replace
from multiprocessing.connection import wait

from ..errors import ConfigError, HfsimError, must_be
from .worker import RunOutcome, RunTask, failed_outcome, fly_task

__all__ = ["LocalExecutor", "DaskExecutor", "make_executor", "default_workers", "MAX_ATTEMPTS"]

logger = logging.getLogger(__name__)

MAX_ATTEMPTS = 2
"""A run whose worker died is flown once more, then marked failed."""


def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _worker_main(conn) -> None:
    """Body of a local worker process: fly tasks from `conn` until told to stop (None)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):  # the parent is gone
            return
        if task is None:
            return
        outcome = fly_task(task)
        try:
            conn.send(outcome)
        except (BrokenPipeError, OSError):
            return


PRELOAD = ("hfsim.campaign.worker", "hfsim.flight")
"""Imported once by the fork server, so that each worker starts with them loaded."""


def _context(start_method: str | None):
    """Worker processes come from a fork server where there is one (POSIX), else spawn.

    The fork server is a clean single-threaded process started once per Python process: it
    imports :data:`PRELOAD` (numpy, scipy, JSBSim, the flight) once, and each worker is a cheap
    fork of it. Plain ``fork`` of the campaign's own process is avoided because that process may
    run threads (a progress bar, a Dask client).
    """
    if start_method is None:
        start_method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
    context = multiprocessing.get_context(start_method)
    if start_method == "forkserver":
        context.set_forkserver_preload(list(PRELOAD))
    return context


class _Slot:
    """One worker process, its end of the pipe, and the run it is flying."""

    def __init__(self, context) -> None:
        self.conn, child = context.Pipe(duplex=True)
        self.process = context.Process(target=_worker_main, args=(child,), daemon=True)
        self.process.start()
        child.close()
        self.task: RunTask | None = None

    def give(self, task: RunTask) -> None:
        self.task = task
        try:
            self.conn.send(task)
        except OSError:  # it just died; its sentinel tells, and the run is retried
            pass

    def stop(self, timeout_s: float = 5.0) -> None:
        try:
            self.conn.send(None)
        except OSError:
            pass
        self.process.join(timeout_s)
        self.kill()

    def kill(self) -> None:
        if self.process.is_alive():
            self.process.kill()
            self.process.join(5.0)
        self.conn.close()


def _death_outcome(task: RunTask, exitcode: object, pending: deque) -> RunOutcome | None:
    """Retry a run whose worker died (put back on `pending`), or its failed outcome."""
    if task.attempt < MAX_ATTEMPTS:
        logger.warning("worker died (exit code %s) flying run %d; flying it again", exitcode, task.run_id)
        pending.appendleft(replace(task, attempt=task.attempt + 1))
        return None
    return failed_outcome(
        task, f"worker process died (exit code {exitcode}) on each of {MAX_ATTEMPTS} attempts"
    )


class LocalExecutor:
    """Worker processes on this machine, one run in flight per process."""

    name = "local"

    def __init__(self, workers: int | None = None, *, start_method: str | None = None) -> None:
        if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
            raise must_be("workers", "an integer >= 1", workers)
        self.workers = workers or default_workers()
        self._context = _context(start_method)

    def describe(self) -> dict[str, object]:
        return {"executor": self.name, "workers": self.workers}

    def __enter__(self) -> LocalExecutor:
        return self

    def __exit__(self, *exc) -> None:
        return None

    def map_unordered(self, tasks: Sequence[RunTask]) -> Iterator[RunOutcome]:
        pending: deque[RunTask] = deque(tasks)
        slots: list[_Slot] = []
        clean = False
        returned = 0  # outcomes that came back from a worker
        try:
            for _ in range(min(self.workers, len(pending))):
                slots.append(_Slot(self._context))
            while True:
                for slot in slots:
                    if slot.task is None and pending:
                        slot.give(pending.popleft())
                busy = [s for s in slots if s.task is not None]
                if not busy:
                    break
                ready = set(wait([s.conn for s in busy] + [s.process.sentinel for s in busy]))
                outcomes = []
                for slot in busy:
                    if slot.conn in ready or slot.process.sentinel in ready:
                        outcome, alive = self._collect(slot, pending)
                        if alive and outcome is not None:
                            returned += 1
                        elif not alive and outcome is not None and not returned:
                            raise HfsimError(
                                "worker processes die before they return any run "
                                f"({outcome.row['error']}); nothing was recorded for them"
                            )
                        if not alive:
                            slots.remove(slot)
                            if pending:  # a fresh process for the runs left
                                slots.append(_Slot(self._context))
                        if outcome is not None:
                            outcomes.append(outcome)
                # hand out the next runs before the caller stores these outcomes, so that no
                # worker waits while the parent writes Parquet or redraws the progress bar
                for slot in slots:
                    if slot.task is None and pending:
                        slot.give(pending.popleft())
                yield from outcomes
            clean = True
        finally:
            for slot in slots:
                slot.stop() if clean else slot.kill()

    def _collect(self, slot: _Slot, pending: deque) -> tuple[RunOutcome | None, bool]:
        """Take `slot`'s finished outcome, or handle its death. Returns (outcome, still alive)."""
        try:
            if slot.conn.poll():
                outcome = slot.conn.recv()
                slot.task = None
                return outcome, True
        except (EOFError, OSError):  # the process is gone; its exit code follows
            slot.process.join(5.0)
        if slot.process.is_alive():  # woken without a message: nothing to do yet
            return None, True
        task, slot.task = slot.task, None
        slot.kill()
        return _death_outcome(task, slot.process.exitcode, pending), False


class DaskExecutor:
    """A Dask distributed cluster: an existing scheduler, or a LocalCluster of `local_workers`."""

    name = "dask"

    def __init__(self, scheduler: str | None = None, local_workers: int | None = None) -> None:
        if (scheduler is None) == (local_workers is None):
            raise ConfigError("give a Dask scheduler address or a number of local Dask workers, not both")
        if local_workers is not None and (
            isinstance(local_workers, bool) or not isinstance(local_workers, int) or local_workers < 1
        ):
            raise must_be("dask_local", "an integer >= 1", local_workers)
        if scheduler is not None and (not isinstance(scheduler, str) or "://" not in scheduler):
            raise must_be("scheduler", "an address like 'tcp://HOST:PORT'", scheduler)
        self.scheduler = scheduler
        self.local_workers = local_workers
        self._cluster = None
        self._client = None

    def describe(self) -> dict[str, object]:
        if self.local_workers is not None:
            return {"executor": "dask-local", "workers": self.local_workers}
        return {"executor": self.name, "scheduler": self.scheduler}

    def __enter__(self) -> DaskExecutor:
        import dask
        from distributed import Client, LocalCluster

        if self.local_workers is not None:
            # One try per task inside Dask (this executor's own retry makes it two), and one run
            # per worker at a time: with the default saturation a 1-thread worker also holds the
            # next run, which a worker that dies would take down with it.
            with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                                  "distributed.scheduler.worker-saturation": 1.0}):
                self._cluster = LocalCluster(
                    n_workers=self.local_workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    silence_logs=logging.ERROR,
                )
            self._client = Client(self._cluster)
        else:
            try:
                self._client = Client(self.scheduler, timeout="30s")
            except OSError as exc:
                raise ConfigError(f"cannot reach the Dask scheduler at {self.scheduler!r}: {exc}") from None
        return self

    def __exit__(self, *exc) -> None:
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()
        self._client = self._cluster = None

    def map_unordered(self, tasks: Sequence[RunTask]) -> Iterator[RunOutcome]:
        from distributed import as_completed

        client = self._client
        if client is None:
            raise RuntimeError("use DaskExecutor as a context manager")
        window = max(2, 2 * sum(client.nthreads().values()))
        token = uuid.uuid4().hex[:8]
        pending: deque[RunTask] = deque(tasks)
        in_flight: dict[str, tuple[RunTask, object]] = {}

        def submit(task: RunTask):
            key = f"hfsim-run-{task.run_id}-a{task.attempt}-{token}"
            future = client.submit(fly_task, task, key=key)
            in_flight[key] = (task, future)
            return future

        done = as_completed([submit(pending.popleft()) for _ in range(min(window, len(pending)))])
        try:
            for future in done:
                task, _ = in_flight.pop(future.key)
                try:
                    outcome = future.result()
                except Exception as exc:  # the worker died or the task was lost
                    logger.warning("Dask lost run %d: %s", task.run_id, exc)
                    outcome = None
                    if task.attempt < MAX_ATTEMPTS:
                        done.add(submit(replace(task, attempt=task.attempt + 1)))
                    else:
                        outcome = failed_outcome(
                            task,
                            f"Dask lost the run on each of {MAX_ATTEMPTS} attempts: "
                            f"{type(exc).__name__}: {exc}",
                        )
                future.release()
                if pending:
                    done.add(submit(pending.popleft()))
                if outcome is not None:
                    yield outcome
        finally:
            if in_flight:  # stopped early (Ctrl-C, an error): drop the runs still queued
                client.cancel([f for _, f in in_flight.values()])
            done.clear()


def make_executor(
    workers: int | None = None, scheduler: str | None = None, dask_local: int | None = None
) -> LocalExecutor | DaskExecutor:
    """The executor for one of ``workers``, ``scheduler`` or ``dask_local`` (default: local)."""
    given = [n for n, v in (("workers", workers), ("scheduler", scheduler), ("dask_local", dask_local)) if v is not None]
    if len(given) > 1:
        raise ConfigError(f"give one of workers, scheduler and dask_local; got {' and '.join(given)}")
    if scheduler is not None or dask_local is not None:
        return DaskExecutor(scheduler=scheduler, local_workers=dask_local)
    return LocalExecutor(workers)
