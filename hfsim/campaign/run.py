"""`run_campaign`: the chain from a config to a dataset folder.

config -> design (factor values, run seeds) -> executor maps ``fly_task`` -> DatasetWriter.
Running it again on the same folder resumes: only the runs without a row are flown.
"""

from __future__ import annotations

import logging
from pathlib import Path

from ..design import factor_matrix
from .config import CampaignConfig, check_names, load_campaign
from .executors import make_executor
from .progress import CampaignProgress, shown
from .store import DatasetWriter
from .worker import FlightSpec, FlyerFactory, RunTask

__all__ = ["run_campaign", "campaign_tasks"]

logger = logging.getLogger(__name__)

DEFAULT_SHARD_RUNS = 100
"""Runs per shard; a shard is also written every 30 s, so a kill loses at most that much."""


def campaign_tasks(
    config: CampaignConfig, run_ids=None, *, flyer_factory: FlyerFactory | None = None
) -> list[RunTask]:
    """The tasks of a campaign (all runs, or those of `run_ids`), in run_id order."""
    spec = FlightSpec(
        scenario=config.scenario,
        aircraft=config.aircraft,
        pilot=config.pilot,
        trajectories=config.output.trajectories,
        trajectory_rate_hz=config.output.trajectory_rate_hz,
        flyer_factory=flyer_factory,
    )
    values = factor_matrix(config.factors, config.runs, config.design, config.seed)
    ids = range(config.runs) if run_ids is None else sorted(run_ids)
    return [
        RunTask(run_id=i, factors=tuple(float(v) for v in values[i]), seed_entropy=config.seed,
                spawn_key=(i,), spec=spec)
        for i in ids
    ]


def run_campaign(
    config: CampaignConfig | str | Path,
    out_dir: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    dask_local: int | None = None,
    quiet: bool = False,
    flyer_factory: FlyerFactory | None = None,
    shard_runs: int | None = None,
    progress: CampaignProgress | None = None,
) -> Path:
    """Fly a campaign into the dataset folder `out_dir` (or resume it there); return the folder.

    Give at most one of `workers` (local processes, default one per core), `scheduler` (a Dask
    scheduler address, ``tcp://HOST:PORT``) and `dask_local` (start a Dask LocalCluster of that
    many workers). `flyer_factory` replaces the JSBSim flight (tests); `shard_runs` is the number
    of runs per Parquet shard (default :data:`DEFAULT_SHARD_RUNS`); `progress` is a bar of the
    caller's to count this campaign's runs on (instead of a bar of its own). Ctrl-C stops cleanly:
    finished runs are on disk and the next call resumes.
    """
    if not isinstance(config, CampaignConfig):
        config = load_campaign(config)
    executor = make_executor(workers=workers, scheduler=scheduler, dask_local=dask_local)
    if flyer_factory is None:
        check_names(config)
    out_dir = Path(out_dir)
    with DatasetWriter(out_dir, config, shard_runs=shard_runs or DEFAULT_SHARD_RUNS) as store:
        todo = [i for i in range(config.runs) if i not in store.done_ids]
        if not todo:
            logger.info("%s is complete: %d runs", out_dir, config.runs)
            if progress is not None:
                progress.advance(config.runs, store.counts)
            return out_dir
        tasks = campaign_tasks(config, todo, flyer_factory=flyer_factory)
        with executor, shown(
            progress, config.name, config.runs, len(store.done_ids), store.counts, quiet=quiet
        ) as bar:
            store.begin_session(executor.describe())
            outcomes = executor.map_unordered(tasks)
            try:
                for outcome in outcomes:
                    store.add(outcome)
                    bar.update(outcome)
            finally:
                outcomes.close()
    return out_dir
