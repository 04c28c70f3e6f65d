"""Executors: where runs are flown. Objects the caller builds and passes in, as context managers.

One interface, ``map_unordered(tasks) -> iterator of RunOutcome`` (in completion order), and the
same worker function (:func:`hfsim.campaign.worker.fly_task`) everywhere:

* :class:`LocalExecutor` (``workers`` processes of this machine, default one per core). The
  processes start when the ``with`` block is entered and serve every batch flown inside it, so a
  study that flies many batches (the stages of ``hfsim paper``, the rounds of an adaptive design)
  starts them, and builds each worker's JSBSim model, once. Each process holds one run at a
  time, so when a process dies (a segfault in JSBSim, the OOM killer, ``kill -9``) the parent
  knows which run it was flying: that run is flown again once in a fresh process (``attempt``
  2), and if that process dies too the run is a ``failed`` row. Worker processes ignore SIGINT:
  on Ctrl-C the parent stops them and keeps what finished.
* :class:`DaskExecutor`: a Dask distributed cluster, an existing scheduler
  (``DaskExecutor(address="tcp://HOST:PORT")``) or a ``LocalCluster`` it starts
  (``DaskExecutor(local_workers=N)``). A run that Dask reports lost (its worker died) is
  submitted again once, then ``failed``. Needs the ``dask`` extra (``pip install "hfsim[dask]"``).
* :class:`InlineExecutor`: this process, one run after another (tests, debugging).

**Runs in batches.** A task of a Local or Dask executor flies ``runs_per_task`` runs (K) one
after another and returns their K rows, so that the scheduler's and the pipe's cost per task is
paid once per K runs. By default K is chosen from the run cost this executor has seen (before
any, :data:`DEFAULT_RUN_COST_S`) so that a task lasts about :data:`TARGET_TASK_S`, and never
more than ``ceil(runs / (2 x workers))`` of the runs asked for at once, so that a round of an
adaptive study still spreads over every worker. A worker that dies loses at most its batch: its
runs that did not come back are flown again one per task (the one a local worker was flying,
or every unfinished run of a Dask task, with ``attempt`` 2), and a run that kills its worker on
both attempts is a ``failed`` row, alone.

No executor changes a row: a run's outcome depends on its task only, whatever K. Build the
executor of a command line's ``--workers | --scheduler | --dask-local`` and ``--runs-per-task``
flags with :func:`make_executor`.

On a SLURM or PBS machine, dask-jobqueue starts the workers as batch jobs and gives the address
to pass as ``--scheduler`` (``DaskExecutor(address=cluster.scheduler_address)``); give the
workers one thread each (a flight holds the GIL), and start the scheduler with
``distributed.scheduler.worker-saturation: 1.0`` so that a worker holds one run at a time.
"""

from __future__ import annotations

import contextlib
import logging
import math
import multiprocessing
import multiprocessing.forkserver
import os
import signal
import threading
import time
import uuid
from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import replace
from multiprocessing.connection import wait

from ..errors import ConfigError, HfsimError, check_integer
from .worker import FlightSpec, RunOutcome, RunTask, failed_outcome, fly_task, prepare_flyer

__all__ = [
    "MAX_ATTEMPTS",
    "DEFAULT_RUN_COST_S",
    "TARGET_TASK_S",
    "DaskExecutor",
    "InlineExecutor",
    "LocalExecutor",
    "default_workers",
    "fly_batch",
    "make_executor",
    "runs_per_task",
]

logger = logging.getLogger(__name__)

MAX_ATTEMPTS = 2
"""A run whose worker died is flown once more, then marked failed."""

MAX_WORKERS = 4096
CONNECT_TIMEOUT_S = 4
"""How long a Dask client tries to reach a scheduler before the command fails. [s]"""
MAX_RUNS_PER_TASK = 100_000

TARGET_TASK_S = 2.0
"""How long a task of the default size lasts: within the issue's 1-5 s, long beside the
scheduler's few milliseconds per task, short beside the flying a dead worker loses. [s]"""

DEFAULT_RUN_COST_S = 0.25
"""The run cost assumed before an executor has seen a run: a paper flight's wall time on a
2020s core, rounded down so that the first batches are the smaller. [s]"""


def runs_per_task(runs: int, workers: int, run_cost_s: float | None, fixed: int | None = None) -> int:
    """K for `runs` runs asked for at once on `workers` workers: `fixed` if given, else enough
    runs of `run_cost_s` each to last :data:`TARGET_TASK_S`; never more than
    ``ceil(runs / (2 * workers))`` (at least 1)."""
    cap = max(1, math.ceil(runs / (2 * max(1, workers))))
    if fixed is not None:
        return fixed
    cost = run_cost_s if run_cost_s and run_cost_s > 0 else DEFAULT_RUN_COST_S
    return max(1, min(cap, round(TARGET_TASK_S / cost)))


def fly_batch(tasks: tuple[RunTask, ...]) -> list[RunOutcome]:
    """Fly the runs of one task, one after another: their K outcomes, in order."""
    return [fly_task(task) for task in tasks]


class _RunCost:
    """The mean wall time of the runs an executor has seen fly (their ``wall_time_s``)."""

    def __init__(self) -> None:
        self.total_s = 0.0
        self.count = 0

    def add(self, outcome: RunOutcome) -> None:
        wall = outcome.row.get("wall_time_s")
        if isinstance(wall, float) and math.isfinite(wall) and wall > 0:
            self.total_s += wall
            self.count += 1

    @property
    def mean_s(self) -> float | None:
        return self.total_s / self.count if self.count else None


def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _death_outcome(task: RunTask, why: str, retry) -> RunOutcome | None:
    """Retry a run whose worker died (`retry(task)`), or its failed outcome after the last try."""
    if task.attempt < MAX_ATTEMPTS:
        logger.warning("%s flying run %d; flying it again", why, task.run_id)
        retry(replace(task, attempt=task.attempt + 1))
        return None
    return failed_outcome(task, f"{why} on each of {MAX_ATTEMPTS} attempts")


class InlineExecutor:
    """Flies the runs in this process, one after another (no isolation: for tests and debugging)."""

    name = "inline"
    workers = 1

    def describe(self) -> dict[str, object]:
        return {"executor": self.name, "workers": 1}

    def __enter__(self) -> InlineExecutor:
        return self

    def __exit__(self, *exc) -> None:
        return None

    def close(self) -> None:
        return None

    def prepare(self, flight: FlightSpec) -> None:
        prepare_flyer(flight)

    def map_unordered(self, tasks: Iterable[RunTask]) -> Iterator[RunOutcome]:
        for task in tasks:
            yield fly_task(task)


# --- local processes ----------------------------------------------------------------------------------


def _worker_main(conn) -> None:
    """Body of a local worker process: fly batches of tasks from `conn` until told to stop (None).

    A FlightSpec instead of a task asks the worker to build that flight's flyer (its JSBSim
    model) now, before the first task arrives.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # ... and SIGTERM (a batch scheduler's, to the group)
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):  # the parent is gone
            return
        if task is None:
            return
        if isinstance(task, FlightSpec):
            prepare_flyer(task)
            continue
        for one in task:  # a batch: each outcome goes back as soon as it is flown
            outcome = fly_task(one)
            try:
                conn.send(outcome)
            except (BrokenPipeError, OSError):
                return


PRELOAD = ("hfsim.campaign.forkserver_signals", "hfsim.campaign.worker", "hfsim.flight")
"""Imported once by the fork server, so that each worker starts with them loaded. The first makes
the server ignore SIGINT before its heavy imports: Python's fork server ignores it only after
them, so a Ctrl-C to the process group in that second printed its KeyboardInterrupt traceback."""


def _context(start_method: str | None):
    """Worker processes come from a fork server where there is one (POSIX), else spawn.

    The fork server is a clean single-threaded process started once per Python process: it
    imports :data:`PRELOAD` (numpy, JSBSim, the flight) once, and each worker is a cheap fork of
    it. Plain ``fork`` of the caller's process is avoided because it may run threads (a progress
    bar, a Dask client).
    """
    if start_method is None:
        start_method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
    context = multiprocessing.get_context(start_method)
    if start_method == "forkserver":
        context.set_forkserver_preload(list(PRELOAD))
        _start_fork_server()
    return context


def _start_fork_server() -> None:
    """Start the fork server now, with SIGINT ignored, so that it inherits the ignored SIGINT
    through its exec and Python installs no KeyboardInterrupt handler in it at all.

    :data:`PRELOAD`'s first module ignores SIGINT from its own import on, but a Ctrl-C to the
    process group while the server imported the ``hfsim`` package itself (before that module)
    still printed its traceback (seen once in 1500 tests under load 20). The parent's handler
    is put back at once; a SIGINT that arrives meanwhile is lost, as it would be a moment later
    in the server. Outside the main thread signals cannot be set: there the preload's module
    alone protects the server.
    """
    if threading.current_thread() is not threading.main_thread():
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        multiprocessing.forkserver.ensure_running()
    finally:
        signal.signal(signal.SIGINT, previous)


class _Slot:
    """One worker process, its end of the pipe, and the runs of its batch still to come back
    (the first is the one it is flying)."""

    def __init__(self, context) -> None:
        self.conn, child = context.Pipe(duplex=True)
        self.process = context.Process(target=_worker_main, args=(child,), daemon=True)
        self.process.start()
        child.close()
        self.batch: deque[RunTask] = deque()

    @property
    def busy(self) -> bool:
        return bool(self.batch)

    def give(self, batch: tuple[RunTask, ...]) -> None:
        self.batch = deque(batch)
        try:
            self.conn.send(batch)
        except OSError:  # it just died; its sentinel tells, and the runs are retried
            pass

    def give_spec(self, spec) -> None:
        try:
            self.conn.send(spec)
        except OSError:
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


class LocalExecutor:
    """Worker processes on this machine, one run in flight per process.

    Parameters
    ----------
    workers
        Number of processes (default: one per core).
    runs_per_task
        Runs per task (default: chosen by :func:`runs_per_task`).
    start_method
        ``forkserver`` (default where available) or ``spawn``.
    """

    name = "local"

    def __init__(self, workers: int | None = None, *, runs_per_task: int | None = None,
                 start_method: str | None = None) -> None:
        self.workers = default_workers() if workers is None else check_integer(
            "workers", workers, minimum=1, maximum=MAX_WORKERS)
        self.runs_per_task = _check_runs_per_task(runs_per_task)
        self._cost = _RunCost()
        self._start_method = start_method
        self._context = None
        self._slots: list[_Slot] = []
        self._starting: threading.Thread | None = None
        self._start_error: BaseException | None = None
        self._prepared: list[FlightSpec] = []
        self._returned = 0  # outcomes that came back from a worker, over the executor's life

    def describe(self) -> dict[str, object]:
        return {"executor": self.name, "workers": self.workers}

    def __enter__(self) -> LocalExecutor:
        self.start()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(kill=exc_type is not None)

    def start(self) -> None:
        """Start the processes (entering the ``with`` block does), in the background: they
        import JSBSim, and build the model of any flight :meth:`prepare` names, while the caller
        reads its config and opens its dataset. A first batch waits for them."""
        if self._context is None:
            self._context = _context(self._start_method)
            self._starting = threading.Thread(target=self._start_slots, name="hfsim-workers", daemon=True)
            self._starting.start()

    def _start_slots(self) -> None:
        try:
            for _ in range(self.workers):
                slot = _Slot(self._context)
                for spec in self._prepared:
                    slot.conn.send(spec)
                self._slots.append(slot)
        except BaseException as exc:  # raised again by the caller's next use
            self._start_error = exc

    def _ready(self) -> None:
        """Wait for the processes started in the background."""
        self.start()
        if self._starting is not None:
            self._starting.join()
            self._starting = None
        if self._start_error is not None:
            error, self._start_error = self._start_error, None
            raise error

    def prepare(self, flight: FlightSpec) -> None:
        """Have every worker build this flight's model now (before its first run)."""
        if flight in self._prepared:
            return
        self._prepared.append(flight)
        if self._starting is None and self._slots:  # already started: tell the running ones
            for slot in self._slots:
                slot.give_spec(flight)
        # a start in progress sends the prepared specs to each process it starts

    def close(self, *, kill: bool = False) -> None:
        """Stop the processes (leaving the ``with`` block does)."""
        if self._starting is not None:
            self._starting.join()
            self._starting = None
        for slot in self._slots:
            slot.kill() if kill else slot.stop()
        self._slots = []
        self._context = None

    def map_unordered(self, tasks: Iterable[RunTask]) -> Iterator[RunOutcome]:
        self._ready()
        self._refill()
        queue = _Queue(tasks, self.workers, self.runs_per_task, self._cost)
        slots = self._slots
        clean = False
        try:
            while True:
                self._hand_out(queue)
                busy = [s for s in slots if s.busy]
                if not busy:
                    break
                ready = set(wait([s.conn for s in busy] + [s.process.sentinel for s in busy]))
                outcomes = []
                for slot in busy:
                    if slot.conn in ready or slot.process.sentinel in ready:
                        outcomes.extend(self._collect(slot, queue))
                # hand out the next runs before the caller stores these outcomes, so that no
                # worker waits while the parent writes Parquet or redraws the progress bar
                self._hand_out(queue)
                yield from outcomes
            clean = True
        finally:
            if not clean:  # stopped early (Ctrl-C, an error, the caller closed us): no run is
                for slot in slots:  # left half-flown in a worker that a later batch would reuse
                    if slot.busy:
                        slot.kill()
                self._slots = [s for s in slots if not s.busy]  # the next batch refills

    def _refill(self) -> None:
        """Start processes for the ones a stopped batch killed (not while it stops: a SIGTERM
        to the process group may have ended the fork server too)."""
        while len(self._slots) < self.workers:
            fresh = _Slot(self._context)
            for spec in self._prepared:
                fresh.give_spec(spec)
            self._slots.append(fresh)

    def _hand_out(self, queue: _Queue) -> None:
        for slot in self._slots:
            if not slot.busy and queue:
                slot.give(queue.next_batch())

    def _collect(self, slot: _Slot, queue: _Queue) -> list[RunOutcome]:
        """Take `slot`'s finished outcomes, or handle its death (a fresh process takes its place)."""
        outcomes = []
        try:
            while slot.batch and slot.conn.poll():
                outcome = slot.conn.recv()
                slot.batch.popleft()
                self._returned += 1
                self._cost.add(outcome)
                outcomes.append(outcome)
        except (EOFError, OSError):  # the process is gone; its exit code follows
            slot.process.join(5.0)
        if not slot.batch or slot.process.is_alive():  # done, or woken with nothing more yet
            return outcomes
        flying, *unflown = slot.batch
        slot.batch = deque()
        slot.kill()
        fresh = _Slot(self._context)
        for spec in self._prepared:
            fresh.give_spec(spec)
        self._slots[self._slots.index(slot)] = fresh
        queue.put_back(unflown)  # never started: they fly as if nothing happened
        why = f"worker process died (exit code {slot.process.exitcode})"
        outcome = _death_outcome(flying, why, queue.alone.appendleft)
        if outcome is not None:
            if not self._returned:
                raise HfsimError(
                    f"worker processes die before they return any run ({why}); nothing was recorded for them"
                )
            outcomes.append(outcome)
        return outcomes


class _Queue:
    """The runs still to hand out: batches of K from the runs asked for, and the runs whose
    worker died, one per task."""

    def __init__(self, tasks: Iterable[RunTask], workers: int, fixed: int | None, cost: _RunCost) -> None:
        self.pending: deque[RunTask] = deque(tasks)
        self.alone: deque[RunTask] = deque()
        self.total = len(self.pending)
        self.workers = workers
        self.fixed = fixed
        self.cost = cost

    def __bool__(self) -> bool:
        return bool(self.pending or self.alone)

    def next_batch(self) -> tuple[RunTask, ...]:
        if self.alone:
            return (self.alone.popleft(),)
        k = runs_per_task(self.total, self.workers, self.cost.mean_s, self.fixed)
        return tuple(self.pending.popleft() for _ in range(min(k, len(self.pending))))

    def put_back(self, tasks) -> None:
        self.pending.extendleft(reversed(list(tasks)))


def _check_runs_per_task(value: int | None) -> int | None:
    return None if value is None else check_integer("runs_per_task", value, minimum=1, maximum=MAX_RUNS_PER_TASK)


# --- Dask ---------------------------------------------------------------------------------------------------


def _import_dask():
    try:
        # on use: dask is optional (the dask extra)
        import dask
        import distributed
    except ImportError:
        raise ConfigError(
            "--scheduler and --dask-local need Dask, which is not installed: pip install \"hfsim[dask]\""
        ) from None
    return dask, distributed


@contextlib.contextmanager
def _environment_kept():
    """Keep this process's environment as it was: a Nanny sets ``OPENBLAS_NUM_THREADS``,
    ``OMP_NUM_THREADS`` and ``MKL_NUM_THREADS`` to 1 in the process that starts it (its
    ``pre_spawn_environ``, meant for the workers) and never resets them, so every process this
    one starts afterwards would run BLAS on one thread."""
    before = dict(os.environ)
    try:
        yield
    finally:
        for name in set(os.environ) - set(before):
            del os.environ[name]
        os.environ.update(before)


class DaskExecutor:
    """A Dask distributed cluster: an existing scheduler, or a LocalCluster of `local_workers`.

    Parameters
    ----------
    address
        Address of a running scheduler, ``tcp://HOST:PORT``.
    local_workers
        Start a LocalCluster of this many single-threaded worker processes instead (no
        dashboard), and close it on exit.
    runs_per_task
        Runs per Dask task (default: chosen by :func:`runs_per_task`).
    """

    name = "dask"

    def __init__(self, address: str | None = None, *, local_workers: int | None = None,
                 runs_per_task: int | None = None) -> None:
        if (address is None) == (local_workers is None):
            raise ConfigError("give a Dask scheduler address or a number of local Dask workers, not both")
        if local_workers is not None:
            local_workers = check_integer("dask_local", local_workers, minimum=1, maximum=MAX_WORKERS)
        if address is not None and (not isinstance(address, str) or "://" not in address):
            raise ConfigError(f"scheduler must be an address like 'tcp://HOST:PORT'; got {address!r}")
        self.address = address
        self.local_workers = local_workers
        self.runs_per_task = _check_runs_per_task(runs_per_task)
        self._cost = _RunCost()
        self._cluster = None
        self._client = None

    @property
    def workers(self) -> int:
        if self._client is not None:
            return max(1, sum(self._client.nthreads().values()))
        return self.local_workers or 1

    def describe(self) -> dict[str, object]:
        if self.local_workers is not None:
            return {"executor": "dask-local", "workers": self.local_workers}
        return {"executor": self.name, "scheduler": self.address}

    def __enter__(self) -> DaskExecutor:
        dask, distributed = _import_dask()
        # the library is quiet: distributed logs its start-up at INFO on its own handlers
        for name in ("distributed", "distributed.scheduler", "distributed.nanny", "distributed.worker",
                     "distributed.core", "distributed.http.proxy"):
            logging.getLogger(name).setLevel(logging.WARNING)
        # a lost scheduler is this executor's one line (HfsimError), not the client's log
        logging.getLogger("distributed.client").setLevel(logging.CRITICAL)
        if self.local_workers is not None:
            # One try per task inside Dask (this executor's own retry makes it two), and one run
            # per worker at a time: with the default saturation a 1-thread worker also holds the
            # next run, which a worker that dies would take down with it.
            # A Nanny writes its workers' pre-spawn environment into this process's own (BLAS on
            # one thread for every process this one starts later): only the memory setting is
            # asked of it, and the environment is put back once the workers are up.
            with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                                  "distributed.scheduler.worker-saturation": 1.0,
                                  "distributed.nanny.pre-spawn-environ": {"MALLOC_TRIM_THRESHOLD_": 65536}}), \
                    _environment_kept():
                self._cluster = distributed.LocalCluster(
                    n_workers=self.local_workers,
                    threads_per_worker=1,
                    processes=True,
                    # no dashboard; the scheduler's own HTTP routes (health, metrics) on a free
                    # loopback port rather than 8787, where a user's own dashboard may be
                    scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
                    # the workers log in their own processes; a heartbeat that races the cluster's
                    # shutdown logs a traceback at ERROR (seen), and a run's own errors are rows
                    silence_logs=logging.CRITICAL,
                )
            self._client = distributed.Client(self._cluster)
        else:
            try:
                with dask.config.set({"distributed.comm.timeouts.connect": f"{CONNECT_TIMEOUT_S}s"}):
                    self._client = distributed.Client(self.address, timeout=f"{CONNECT_TIMEOUT_S}s")
            except (OSError, TimeoutError, ValueError) as exc:
                why = " ".join(str(exc).split()) or type(exc).__name__
                raise ConfigError(f"cannot reach the Dask scheduler at {self.address!r} "
                                  f"within {CONNECT_TIMEOUT_S} s: {why}") from None
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def prepare(self, flight: FlightSpec) -> None:
        """Nothing to do ahead: each Dask worker builds its model with its first run."""

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            # Every run has come back by now. On a loaded machine a worker process may take more
            # than the Nanny's 4 s to exit, and the Nanny logs that it kills it at WARNING in this
            # process (seen at load 20): not the user's concern, so not on their terminal.
            nanny = logging.getLogger("distributed.nanny")
            level = nanny.level
            nanny.setLevel(logging.ERROR)
            try:
                self._cluster.close()
            finally:
                nanny.setLevel(level)
        self._client = self._cluster = None

    def map_unordered(self, tasks: Iterable[RunTask]) -> Iterator[RunOutcome]:
        # on use: dask is optional (the dask extra)
        from distributed import as_completed

        if self._client is None:
            self.__enter__()
        client = self._client
        # One run in flight per worker thread. The scheduler's worker-saturation queue holds back
        # only "root-ish" task groups, larger than twice the threads, which a window never is:
        # a window of 2x the threads let a worker take two runs, and a worker that died then
        # took a healthy run down with it (seen in CI). At one per thread, every new run goes
        # to the one idle thread. After a death, no more than the live workers have threads (until
        # the dead are back), so that the survivor does not hold two and take both down with it.
        window = self.workers
        token = uuid.uuid4().hex[:8]
        queue = _Queue(tasks, window, self.runs_per_task, self._cost)
        in_flight: dict[str, tuple[tuple[RunTask, ...], object]] = {}
        count = iter(range(1 << 62))

        def submit(batch: tuple[RunTask, ...]):
            first = batch[0]
            key = f"hfsim-runs-{first.tag}-{first.run_id}-k{len(batch)}-a{first.attempt}-{next(count)}-{token}"
            future = client.submit(fly_batch, batch, key=key, pure=False)
            in_flight[key] = (batch, future)
            return future

        degraded = False  # a worker died: hold no more tasks than the live workers have threads

        def capacity() -> int:
            nonlocal degraded
            if not degraded:
                return window
            alive = sum(self._alive_threads().values())
            degraded = alive < window
            return min(alive, window)

        done = as_completed()
        idle_since = None
        try:
            while True:
                free = capacity() - len(in_flight)
                while queue and free > 0:
                    done.add(submit(queue.next_batch()))
                    free -= 1
                if not in_flight:
                    if not queue:
                        break
                    idle_since = idle_since or time.monotonic()  # every worker is gone or restarting
                    if time.monotonic() - idle_since > NO_WORKER_TIMEOUT_S:
                        raise HfsimError(f"no Dask worker {self._where()} for {NO_WORKER_TIMEOUT_S} s; the runs "
                                         f"that came back are kept: run the same command again to resume")
                    time.sleep(0.1)
                    continue
                idle_since = None
                future = next(done)
                batch, _ = in_flight.pop(future.key)
                try:
                    outcomes = future.result()
                except Exception as exc:  # the worker died, the task was lost, or the scheduler
                    if isinstance(exc, OSError) and client.status == "running":
                        # A lost connection (Dask's CommClosedError) can reach a result before the
                        # client's status says the scheduler is gone (seen): ask the scheduler, which
                        # raises the lost-scheduler error when it is gone; else a worker's death.
                        self._alive_threads()
                    if future.cancelled() or client.status != "running":
                        if not self._reconnected():
                            raise HfsimError(_lost_scheduler(self.address, exc)) from None
                        queue.put_back(batch)  # back within the connect timeout: not a death
                        continue
                    degraded = True
                    why = f"Dask lost the run ({type(exc).__name__}: {exc})"
                    outcomes = []
                    for task in batch:  # which of them killed the worker is not known: each alone
                        outcome = _death_outcome(task, why, queue.alone.append)
                        if outcome is not None:
                            outcomes.append(outcome)
                future.release()
                for outcome in outcomes:
                    self._cost.add(outcome)
                yield from outcomes
        finally:
            if in_flight:  # stopped early (Ctrl-C, an error): drop the runs still queued
                try:
                    client.cancel([f for _, f in in_flight.values()])
                except Exception:  # the scheduler is gone: nothing to cancel
                    pass
            done.clear()

    def _reconnected(self) -> bool:
        """Whether the client, which lost its scheduler, is back within the connect timeout."""
        deadline = time.monotonic() + CONNECT_TIMEOUT_S + 2.0
        while time.monotonic() < deadline:
            if self._client.status == "running":
                return True
            if self._client.status in ("closing", "closed", "failed"):
                return False
            time.sleep(0.05)
        return False

    def _where(self) -> str:
        return f"at the scheduler {self.address!r}" if self.address else "in the local cluster"

    def _alive_threads(self) -> dict[str, int]:
        try:
            return self._client.nthreads()
        except Exception as exc:  # the scheduler is gone
            raise HfsimError(_lost_scheduler(self.address, exc)) from None


def _lost_scheduler(address: str | None, exc: BaseException) -> str:
    where = f"at {address!r}" if address else "of the local cluster"
    return (f"lost the Dask scheduler {where} mid-campaign ({type(exc).__name__}); the runs that came "
            f"back are kept: run the same command again (on a new cluster) to resume")


NO_WORKER_TIMEOUT_S = 120
"""How long a Dask campaign waits for a worker when every one it had is gone. [s]"""


def make_executor(
    workers: int | None = None, scheduler: str | None = None, dask_local: int | None = None,
    runs_per_task: int | None = None,
) -> LocalExecutor | DaskExecutor:
    """The executor of one of ``workers``, ``scheduler`` or ``dask_local`` (default: local
    processes, one per core), flying ``runs_per_task`` runs per task (default: chosen by
    :func:`runs_per_task`): what a command line's executor flags ask for."""
    given = [n for n, v in (("workers", workers), ("scheduler", scheduler), ("dask_local", dask_local)) if v is not None]
    if len(given) > 1:
        raise ConfigError(f"give one of workers, scheduler and dask_local; got {' and '.join(given)}")
    if scheduler is not None:
        return DaskExecutor(scheduler, runs_per_task=runs_per_task)
    if dask_local is not None:
        return DaskExecutor(local_workers=dask_local, runs_per_task=runs_per_task)
    return LocalExecutor(workers, runs_per_task=runs_per_task)
