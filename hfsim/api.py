"""`experiments`: fly a campaign and get its runs as a pandas DataFrame, in one call.

The notebook entry point, in the manner of EMA Workbench's ``perform_experiments``: a campaign
config (a shipped name, a TOML file or a :class:`~hfsim.campaign.config.CampaignConfig`), changed
by the fields of :meth:`CampaignConfig.replace`, flown by the same primitive as ``hfsim
campaign run``, so the rows are those that command writes for the same config and seed.
"""

from __future__ import annotations

import tempfile
from contextlib import nullcontext
from pathlib import Path

import pandas as pd

from .campaign.config import CampaignConfig, as_campaign
from .campaign.executors import MAX_WORKERS, InlineExecutor, LocalExecutor
from .campaign.run import run_campaign
from .dataset import read_runs
from .errors import check_integer, check_output_folder

__all__ = ["experiments"]


def experiments(
    config: CampaignConfig | str | Path = "paper",
    runs: int | None = None,
    out: str | Path | None = None,
    workers: int = 1,
    **overrides: object,
) -> pd.DataFrame:
    """Fly the campaign `config` and return its runs, one row per run, by ``run_id``.

    `runs` is the number of runs (None: the config's own); `overrides` are other fields of
    :meth:`CampaignConfig.replace` (``seed=7``, ``design="lhs"``, ``factors={...}``, ...), checked
    as a campaign file is: a bad one raises :class:`~hfsim.errors.ConfigError`, one line naming
    the field. ``workers=1`` flies the runs in this process, one after another; more use that
    many local worker processes. With `out`, the dataset is written (or resumed) in that folder
    and kept; without it, it is written in a temporary folder that is removed before the call
    returns (the rows are in the frame).

    The columns are the dataset's runs table (``hfsim campaign run``'s): ``run_id``, the six
    factors by their canonical names, ``fpi_m`` [m], ``status`` (``ok``, ``departed``,
    ``failed``), the seeds and the flight's other metrics. The same config and seed give the
    same rows for any number of workers.
    """
    config = as_campaign(config)
    fields = dict(overrides)
    if runs is not None:
        fields["runs"] = runs
    if fields:
        config = config.replace(**fields)
    workers = check_integer("workers", workers, minimum=1, maximum=MAX_WORKERS)
    kept = None if out is None else check_output_folder("out", out)
    with tempfile.TemporaryDirectory(prefix="hfsim-experiments-") if kept is None else nullcontext() as temporary:
        dataset = kept or Path(temporary) / "campaign"
        with InlineExecutor() if workers == 1 else LocalExecutor(workers) as executor:
            run_campaign(config, dataset, executor, quiet=True)
        return read_runs(dataset).to_pandas().sort_values("run_id", ignore_index=True)
