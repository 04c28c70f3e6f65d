"""`fly_tasks`: the one primitive that flies a list of runs into a dataset.

Every study flies through it: a campaign, the tornado, a validation, the rounds of an adaptive
design. The caller opens the dataset (a :class:`~hfsim.campaign.store.DatasetWriter`, which
holds the lock and knows every run on disk) and an executor, both as context managers, and may
fly one batch or many into it::

    with make_executor(workers=2) as executor, DatasetWriter(folder, spec) as store:
        status, fpi_m = fly_tasks(tasks, store, executor, progress=bar)

Runs already on disk are not flown again (a resume), after checking that they were flown with
the same factors and seed; the others are flown on the executor and written as they finish.
Ctrl-C (or SIGTERM) stops cleanly: finished runs are on disk and the same call resumes.
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from .progress import CampaignProgress
from .store import DatasetWriter
from .worker import RunTask

__all__ = ["fly_tasks", "fly_batches"]

logger = logging.getLogger(__name__)


def fly_tasks(
    tasks: Sequence[RunTask],
    store: DatasetWriter,
    executor,
    *,
    progress: CampaignProgress | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Fly the runs of `tasks` that `store` does not hold yet; return every task's outcome.

    Returns ``(status, fpi_m)``, arrays aligned with `tasks`: the status of each run (``ok``,
    ``departed`` or ``failed``) and its FPI (NaN unless ok) [m], from disk for the runs flown
    before and from the executor for the others. `progress` counts both.
    """
    return fly_batches([(tasks, store)], executor, progress=progress)[0]


def fly_batches(
    batches: Sequence[tuple[Sequence[RunTask], DatasetWriter]],
    executor,
    *,
    progress: CampaignProgress | None = None,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Fly several datasets' runs at once, interleaved on one executor (the variants of a study,
    the validation campaigns of several regions): no worker waits while one dataset finishes
    its last runs. Returns ``(status, fpi_m)`` per batch, as :func:`fly_tasks` does."""
    todo: list[RunTask] = []
    for tag, (tasks, store) in enumerate(batches):
        tasks = list(tasks)
        store.check_tasks(tasks)
        mine = [t for t in tasks if t.run_id not in store.done_ids]
        if progress is not None and len(mine) < len(tasks):
            before = Counter(store.result(t.run_id)[0] for t in tasks if t.run_id in store.done_ids)
            progress.advance(len(tasks) - len(mine), before)
        if mine:
            executor.prepare(mine[0].spec)
            store.begin_session(executor.describe())
            todo.extend(replace(t, tag=tag) if t.tag != tag else t for t in mine)
    if todo:
        stores = [store for _, store in batches]
        outcomes = executor.map_unordered(_interleave(todo))
        try:
            for outcome in outcomes:
                stores[outcome.tag].add(outcome)
                if progress is not None:
                    progress.update(outcome)
        finally:
            outcomes.close()
        for store in stores:
            store.flush()
    results = []
    for tasks, store in batches:
        flown = [store.result(t.run_id) for t in tasks]
        results.append((np.array([r[0] for r in flown], dtype=object), np.array([r[1] for r in flown], dtype=float)))
    return results


def _interleave(tasks: list[RunTask]) -> list[RunTask]:
    """Alternate between the datasets, so that each progresses and all finish together."""
    queues: dict[int, list[RunTask]] = {}
    for task in tasks:
        queues.setdefault(task.tag, []).append(task)
    out, lists = [], list(queues.values())
    for i in range(max(len(q) for q in lists)):
        out.extend(q[i] for q in lists if i < len(q))
    return out
