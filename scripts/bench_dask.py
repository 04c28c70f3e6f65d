"""Benchmark: what a Dask task costs, and where the scheduler saturates, for K runs per task.

    python scripts/bench_dask.py [--runs 200] [--noop-tasks 4000]

On a LocalCluster of 2 single-thread worker processes (the DaskExecutor's own):

* **per-run overhead** for K = 1, 10 and 100 runs per task: ``--runs`` paper flights through
  ``DaskExecutor.map_unordered`` (no Parquet: the executor alone), against the flying itself.
  The overhead of a run is the worker time not spent in a flight,
  ``(wall x workers - sum of the runs' wall_time_s) / runs``: pickling the tasks and the rows,
  the scheduler's round trip between a task's end and the next one's start, the model's build
  in each worker. Beside it the bare flight (the mean wall_time_s) and the ratio.
* **scheduler cost per task**: ``--noop-tasks`` tasks that do nothing, submitted at once
  (``client.map``), from the first submit to the last result: the scheduler's throughput,
  1 / cost. And the same tasks one in flight per worker thread, as the executor submits them:
  the round trip a worker waits between two tasks.

From both, on paper: one worker asks for a task every K x t_run seconds; the scheduler serves
1 / c tasks per second; so it saturates at about ``W = K x t_run / c`` workers.

Not a test: numbers depend on the machine.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("JSBSIM_DEBUG", "0")

from hfsim.campaign import DaskExecutor  # noqa: E402
from hfsim.campaign.config import load_campaign  # noqa: E402
from hfsim.campaign.run import campaign_tasks  # noqa: E402

WORKERS = 2


def noop(i: int) -> int:
    return i


def per_run_overhead(tasks, k: int) -> tuple[float, float, float]:
    """(wall, sum of flight wall times, runs) of flying `tasks` K per task on a fresh cluster."""
    with DaskExecutor(local_workers=WORKERS, runs_per_task=k) as executor:
        executor._client.run(lambda: __import__("hfsim.flight"))  # imports are not a run's cost
        start = time.perf_counter()
        flying = sum(o.row["wall_time_s"] for o in executor.map_unordered(tasks))
        return time.perf_counter() - start, flying, len(tasks)


def scheduler_cost(n: int) -> tuple[float, float]:
    """Seconds per no-op task: submitted at once, and one in flight per worker thread."""
    from distributed import as_completed

    with DaskExecutor(local_workers=WORKERS) as executor:
        client = executor._client
        client.gather(client.map(noop, range(100), pure=False))  # warm up
        start = time.perf_counter()
        client.gather(client.map(noop, range(n), pure=False))
        bulk = (time.perf_counter() - start) / n
        start = time.perf_counter()
        pending = iter(range(n))
        done = as_completed([client.submit(noop, next(pending), pure=False) for _ in range(WORKERS)])
        for future in done:
            future.release()
            i = next(pending, None)
            if i is not None:
                done.add(client.submit(noop, i, pure=False))
        windowed = (time.perf_counter() - start) / n
    return bulk, windowed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--noop-tasks", type=int, default=4000)
    args = parser.parse_args()

    tasks = campaign_tasks(load_campaign("paper").replace(runs=args.runs, seed=1))
    rows = []
    for k in (1, 10, 100):
        wall, flying, n = per_run_overhead(tasks, k)
        overhead = (wall * WORKERS - flying) / n
        rows.append((k, flying / n, overhead))
    bulk, windowed = scheduler_cost(args.noop_tasks)

    print(f"LocalCluster of {WORKERS} single-thread workers, {args.runs} paper flights per K")
    print(f"| K | bare flight [ms] | overhead per run [ms] | overhead / flight | tasks per worker-second |")
    print("| ---: | ---: | ---: | ---: | ---: |")
    for k, flight, overhead in rows:
        print(f"| {k} | {flight * 1e3:.1f} | {overhead * 1e3:.2f} | {overhead / flight:.3f} | "
              f"{1 / (k * (flight + overhead)):.3f} |")
    print(f"\nscheduler, {args.noop_tasks} no-op tasks: {bulk * 1e3:.3f} ms per task submitted at once "
          f"({1 / bulk:.0f} tasks/s); {windowed * 1e3:.3f} ms per task one in flight per worker thread")
    print("\nsaturation on paper: W = K x t_run / c (c = the bulk cost per task)")
    print("| K | task length [s] | workers at saturation |")
    print("| ---: | ---: | ---: |")
    for k, flight, overhead in rows:
        length = k * (flight + overhead)
        print(f"| {k} | {length:.2f} | {length / bulk:,.0f} |")


if __name__ == "__main__":
    main()
