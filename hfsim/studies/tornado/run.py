"""Flying the tornado: a campaign with a one-at-a-time design, into a normal dataset.

The tornado's flights are a dataset (``manifest.json``, ``runs/part-*.parquet``) in its output
folder, beside ``tornado.csv`` and ``tornado.png``: an interrupted tornado resumes and flies only
the missing points, and its flights read like any campaign's (``hfsim fly --from DIR``).
"""

from __future__ import annotations

import contextlib
import logging
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from ...aircraft import load_aircraft, warn_if_untuned
from ...campaign import LocalExecutor
from ...campaign.fly import fly_tasks
from ...campaign.progress import CampaignProgress
from ...campaign.store import DatasetSpec, DatasetWriter
from ...errors import HfsimError
from ...files import TORNADO_CSV, TORNADO_PNG
from ...plots import save
from ...scenario import load_scenario
from ...schema import STATUS_DEPARTED, STATUS_FAILED
from .config import TornadoConfig, load_tornado
from .design import STUDY_COLUMNS, tornado_flight, tornado_points, tornado_tasks
from .plots import plot_tornado
from .result import TornadoResult, tornado_from_fpis

__all__ = ["run_tornado", "write_tornado", "tornado_spec", "TORNADO_CSV", "TORNADO_PNG"]

logger = logging.getLogger(__name__)



def tornado_spec(config: TornadoConfig):
    """The dataset the tornado writes."""
    flights = len(tornado_points(config)) * config.flights_per_point
    return DatasetSpec.for_flight("tornado", config.name, config.to_dict(), tornado_flight(config),
                                  runs_total=flights, seed=config.seed, columns=dict(STUDY_COLUMNS))


def run_tornado(
    config: TornadoConfig | str | Path = "tornado",
    out_dir: str | Path | None = None,
    executor=None,
    *,
    quiet: bool = True,
    progress=None,
) -> TornadoResult:
    """Fly the tornado (or resume it) into the dataset folder `out_dir` and return its result.

    `out_dir` None flies into a temporary folder (nothing to resume). `executor` is where the
    flights run (default: local processes, one per core, started and stopped here); `progress`
    a caller's bar to count them on, else a bar of its own unless `quiet`. The config's `flyer`
    replaces the JSBSim flight (tests). A flight that fails (an error, not a departure) raises
    :class:`HfsimError`.
    """
    if not isinstance(config, TornadoConfig):
        config = load_tornado(config)
    if config.flyer is None:
        warn_if_untuned(load_aircraft(config.aircraft), load_scenario(config.scenario))
    tasks = tornado_tasks(config)
    own = executor is None
    executor = LocalExecutor() if own else executor
    start = time.perf_counter()
    with contextlib.ExitStack() as stack:
        if own:
            stack.callback(executor.close)
        folder = Path(out_dir) if out_dir is not None else Path(stack.enter_context(tempfile.TemporaryDirectory()))
        bar = progress or stack.enter_context(CampaignProgress(config.name, len(tasks), quiet=quiet))
        store = stack.enter_context(DatasetWriter(folder, tornado_spec(config)))
        status, fpi = fly_tasks(tasks, store, executor, progress=bar)
    failed = np.flatnonzero(status == STATUS_FAILED)
    if failed.size:
        where = f"; its row in {str(out_dir)!r} has the error" if out_dir is not None else ""
        raise HfsimError(f"tornado flight {tasks[failed[0]].run_id} failed ({failed.size} of {len(tasks)} flights){where}")
    r_count = config.flights_per_point
    fpis = np.where(status == STATUS_DEPARTED, math.nan, fpi).reshape(len(tasks) // r_count, r_count)
    result = tornado_from_fpis(config, fpis, wall_time_s=time.perf_counter() - start)
    if result.departed:
        logger.warning("%d of %d tornado flights departed; they are left out of their points' means",
                       result.departed, len(tasks))
    return result


def write_tornado(result: TornadoResult, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``tornado.csv`` and ``tornado.png`` into `out_dir`; return their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    result.to_frame().to_csv(out / TORNADO_CSV, index=False)
    save(plot_tornado(result), out / TORNADO_PNG)
    return out / TORNADO_CSV, out / TORNADO_PNG
