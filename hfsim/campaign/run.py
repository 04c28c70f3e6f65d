"""`run_campaign`: a campaign config flown into a dataset folder.

config -> design (one row per run: six factor values and a run seed) -> :func:`fly_tasks` on an
executor -> the dataset. Running it again on the same folder resumes: only the runs without a
row are flown.
"""

from __future__ import annotations

import contextlib
import logging
from pathlib import Path

from ..design import design_factors
from .config import EXTENSIBLE_DESIGNS, CampaignConfig, check_names, load_campaign
from .executors import LocalExecutor
from .fly import fly_tasks
from .progress import CampaignProgress
from .store import DatasetSpec, DatasetWriter, flight_metrics, inputs_of
from .worker import FlightSpec, RunTask, load_flyer

__all__ = ["run_campaign", "campaign_tasks", "campaign_spec", "flight_spec"]

logger = logging.getLogger(__name__)


def flight_spec(config: CampaignConfig) -> FlightSpec:
    """What every run of the campaign shares: scenario, aircraft, pilot, what to keep, its flyer."""
    return FlightSpec(
        scenario=config.scenario,
        aircraft=config.aircraft,
        pilot=config.pilot,
        trajectories=config.output.trajectories,
        trajectory_rate_hz=config.output.trajectory_rate_hz,
        signals=config.output.trajectory_signals,
        flyer=config.flyer,
    )


def campaign_spec(config: CampaignConfig, *, kind: str = "campaign",
                  columns: dict | None = None) -> DatasetSpec:
    """The dataset a campaign writes: its config, flight, input hashes and run count; its identity
    (the config without ``runs``), so that a larger ``runs`` extends an mc or file campaign."""
    flight = flight_spec(config)
    inputs = inputs_of(flight)
    if config.design_file is not None:
        inputs[f"design file {Path(config.design_file).name}"] = config.design_file_sha256()
    metrics = flight_metrics(flight)
    return DatasetSpec(kind, config.name, config.to_dict(), flight, inputs, runs_total=config.runs,
                       seed=config.seed, columns={**{m: "float64" for m in metrics}, **dict(columns or {})},
                       metrics=metrics, identity=config.identity_hash(),
                       extensible=config.design in EXTENSIBLE_DESIGNS, config_dir=config.base_dir)



def campaign_tasks(
    config: CampaignConfig, run_ids=None
) -> list[RunTask]:
    """The tasks of a campaign (all runs, or those of `run_ids`), in run_id order."""
    spec = flight_spec(config)
    values = design_factors(config)
    ids = range(config.runs) if run_ids is None else sorted(run_ids)
    return [
        RunTask(run_id=i, factors=tuple(float(v) for v in values[i]), seed_entropy=config.seed,
                spawn_key=(i,), spec=spec)
        for i in ids
    ]


def run_campaign(
    config: CampaignConfig | str | Path,
    out_dir: str | Path,
    executor=None,
    *,
    quiet: bool = False,
    progress: CampaignProgress | None = None,
    shard_runs: int | None = None,
    merge: bool = True,
) -> Path:
    """Fly a campaign into the dataset folder `out_dir` (or resume it there); return the folder.

    `executor` is where the runs fly (a :class:`LocalExecutor`, :class:`DaskExecutor`, ...; the
    caller keeps it open across calls); by default local processes, one per core, started and
    stopped here. `progress` is a bar of the caller's to count the runs on, else the campaign
    shows its own (unless `quiet`). The config's `flyer` replaces the JSBSim flight (tests); `shard_runs`
    writes a shard every so many runs (default every 2 s or 200 runs) and ``merge=False`` keeps
    them unmerged when the session ends (tests). Ctrl-C
    stops cleanly: finished runs are on disk and the next call resumes.
    """
    if not isinstance(config, CampaignConfig):
        config = load_campaign(config)
    if config.flyer is None:
        check_names(config)
    else:  # a flyer that cannot be imported is the config's mistake, before any flight
        load_flyer(config.flyer, field="campaign.flyer")
    own = executor is None
    executor = LocalExecutor() if own else executor
    executor.prepare(flight_spec(config))  # the workers build the model meanwhile
    tasks = campaign_tasks(config)
    bar = progress or CampaignProgress(config.name, config.runs, quiet=quiet)
    try:
        options = {"merge": merge, **({} if shard_runs is None else {"shard_runs": shard_runs})}
        with DatasetWriter(Path(out_dir), campaign_spec(config), **options) as store, \
                (contextlib.nullcontext(bar) if progress else bar):
            fly_tasks(tasks, store, executor, progress=bar)
    finally:
        if own:
            executor.close()
    return Path(out_dir)
