"""Flights for studies: the :class:`~hfsim.studies.batch.Evaluator` that flies each batch into a
dataset, and the opening of a study's dataset.

An adaptive study (the boundary, subset simulation, ...) is a plain function that calls its
evaluator batch after batch. :class:`FlightsEvaluator` gives the k-th point ever asked for the
run id k and the seed ``SeedSequence(study seed, spawn_key=(k,))``, flies each batch with
:func:`hfsim.campaign.fly_tasks` into the study's dataset (the batch's study columns in the runs
table), and returns every point's status and FPI. A resumed study calls the same function again:
the batches already on disk are answered from there (after checking that their factors and seeds
are those asked for), and only the rest is flown. So every flight of a study is a normal run of a
normal dataset: it resumes after a kill, reads in the analysis, and replays with ``hfsim fly
--from``.
"""

from __future__ import annotations

import contextlib
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..campaign import LocalExecutor
from ..campaign.fly import fly_tasks
from ..campaign.progress import CampaignProgress
from ..campaign.store import DatasetSpec, DatasetWriter, EXTREME_COLUMNS
from ..campaign.worker import FlightSpec, RunTask
from ..factors import FACTOR_NAMES
from .batch import Evaluated, check_batch

__all__ = ["FlightsEvaluator", "open_study", "study_config", "study_dataset_spec"]


def study_config(kind: str, settings: Mapping, config, **extra) -> dict:
    """What a study's manifest pins (its ``config``): the study's own `settings` under `kind`,
    the population of the campaign `config` (its factors), no trajectories, its pilot settings
    when it has any, and any `extra` sections, as plain data."""
    data: dict[str, object] = {
        kind: dict(settings),
        "factors": {name: config.factors[name].to_dict() for name in FACTOR_NAMES},
        **extra,
        "output": {"trajectories": False},
    }
    if config.pilot is not None:
        data["pilot"] = dict(config.pilot)
    return data


def study_dataset_spec(kind: str, config, study_config: Mapping, **kwargs):
    """The :class:`~hfsim.campaign.store.DatasetSpec` of a study's dataset: its runs fly the
    campaign `config`'s scenario, aircraft, pilot and flyer without trajectories; `study_config` is what
    the manifest pins (:func:`study_config`); `kwargs` go to ``DatasetSpec`` (seed, columns, ...)."""
    flight = FlightSpec(scenario=config.scenario, aircraft=config.aircraft, pilot=config.pilot,
                        trajectories=False, flyer=config.flyer)
    return DatasetSpec.for_flight(kind, config.name, study_config, flight, **kwargs)


class FlightsEvaluator:
    """Flies batches of points as runs of one dataset.

    Parameters
    ----------
    store
        The open :class:`~hfsim.campaign.store.DatasetWriter` of the study's dataset.
    flight
        The :class:`~hfsim.campaign.worker.FlightSpec` every run shares.
    executor
        Where the runs fly.
    seed
        The study's master seed (entropy of every run's SeedSequence).
    columns
        The study's own columns: name -> arrow type (``int64`` or ``float64``); every batch
        gives each of them.
    progress
        A :class:`~hfsim.campaign.progress.CampaignProgress` to count the runs on.
    """

    def __init__(self, store, flight, executor, *, seed: int, columns: Mapping[str, str], progress=None):
        self.store = store
        self.flight = flight
        self.executor = executor
        self.seed = int(seed)
        self.columns = dict(columns)
        self.progress = progress
        self.next_run_id = 0

    @property
    def flights(self) -> int:
        """Points asked for so far (flown now or read back from disk)."""
        return self.next_run_id

    def __call__(self, factors, columns=None) -> Evaluated:
        x, cols = check_batch(factors, columns)
        if set(cols) != set(self.columns):
            raise ValueError(f"a batch must give the study columns {sorted(self.columns)}; got {sorted(cols)}")
        ids = np.arange(self.next_run_id, self.next_run_id + len(x), dtype=np.int64)
        kinds = {name: (int if typ.startswith("int") else float) for name, typ in self.columns.items()}
        tasks = [
            RunTask(run_id=int(i), factors=tuple(float(v) for v in row), seed_entropy=self.seed,
                    spawn_key=(int(i),), spec=self.flight,
                    columns=tuple((name, kinds[name](cols[name][k])) for name in self.columns))
            for k, (i, row) in enumerate(zip(ids, x))
        ]

        status, fpi = fly_tasks(tasks, self.store, self.executor, progress=self.progress)
        self.next_run_id += len(x)
        ext = np.array([self.store.extremes(int(i)) for i in ids], dtype=float).reshape(len(ids), len(EXTREME_COLUMNS))
        return Evaluated(ids, np.where(status == "ok", fpi, np.nan), status,
                         {name: ext[:, j] for j, name in enumerate(EXTREME_COLUMNS)})


@contextlib.contextmanager
def open_study(folder: str | Path, spec, executor=None, *, quiet: bool = False, progress=None, total: int | None = None):
    """Open a study's dataset and executor for batch after batch: yields ``(evaluator, store)``.

    `spec` is the study's :class:`~hfsim.campaign.store.DatasetSpec` (its ``columns`` are the
    evaluator's study columns; its ``seed`` the master seed). `executor` None starts local
    processes, one per core, for the study and stops them after. A progress bar over `total`
    runs is shown unless `quiet` (or the caller's `progress` is used).
    """
    with contextlib.ExitStack() as stack:
        if executor is None:
            executor = stack.enter_context(LocalExecutor())
        bar = progress or stack.enter_context(CampaignProgress(spec.name, total, quiet=quiet))
        store = stack.enter_context(DatasetWriter(Path(folder), spec))
        evaluator = FlightsEvaluator(store, spec.flight, executor, seed=spec.seed, columns=spec.columns, progress=bar)
        yield evaluator, store
