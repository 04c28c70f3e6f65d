"""Campaigns: flying runs into Parquet datasets, on local processes or a Dask cluster.

The layers, pvlib style:

* :mod:`hfsim.campaign.config` reads and validates the campaign TOML (``CampaignConfig``);
* :mod:`hfsim.design` turns it into one row per run: six factor values and a run seed;
* :mod:`hfsim.campaign.worker` flies one run (:func:`fly_task`, the same function everywhere);
* :mod:`hfsim.campaign.executors` says where runs fly (``LocalExecutor``, ``DaskExecutor``);
* :mod:`hfsim.campaign.store` writes the dataset (manifest, input hashes, shards, lock, resume);
* :func:`fly_tasks` (:mod:`hfsim.campaign.fly`) is the one primitive that flies a list of runs
  into a dataset; every study uses it;
* :func:`run_campaign` is the chain for a campaign config.

Typical use::

    from hfsim.campaign import LocalExecutor, load_campaign, run_campaign

    config = load_campaign("paper").replace(runs=50, seed=7)
    with LocalExecutor(workers=2) as executor:
        run_campaign(config, "out/paper-50", executor)
"""

from __future__ import annotations

from ..lazy import lazy_exports

__all__ = [
    "CampaignConfig", "DaskExecutor", "DatasetSpec", "DatasetWriter", "InlineExecutor", "LocalExecutor",
    "OutputConfig", "RunTask", "fly_batches", "fly_tasks", "load_campaign", "make_executor", "run_campaign",
]

_EXPORTS = {
    "run": ("run_campaign",),
    "fly": ("fly_tasks", "fly_batches"),
    "store": ("DatasetSpec", "DatasetWriter"),
    "executors": ("LocalExecutor", "DaskExecutor", "InlineExecutor", "make_executor"),
    "worker": ("RunTask",),
    "config": ("CampaignConfig", "OutputConfig", "load_campaign"),
}
_WHERE, __getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)  # on use: --help waits for no numpy
