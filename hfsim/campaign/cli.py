"""``hfsim campaign run CONFIG --out DIR`` and ``hfsim campaign status DIR``."""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from dataclasses import dataclass

from ..cli_args import seed_type, size
from ..seeds import check_seed_value
from ..settings import (ExecutorSettings, Settings, add_command, command_group, from_args, out_flag, part, setting,
                        verbose_flag)

__all__ = ["register", "RunSettings", "StatusSettings"]


@dataclass(frozen=True, kw_only=True)
class RunSettings(Settings):
    """``hfsim campaign run``: the config, and what the command line overrides of it."""

    config: str = setting(positional=True, metavar="CONFIG", help="campaign TOML file, or a shipped name (paper)")
    runs: int | None = setting(None, metavar="N", type=size("runs"), help="override campaign.runs")
    seed: int | None = setting(None, metavar="S", type=seed_type(), check=check_seed_value,
                               help="override campaign.seed")


@dataclass(frozen=True, kw_only=True)
class StatusSettings(Settings):
    """``hfsim campaign status``: the dataset reported on."""

    dir: str = setting(positional=True, metavar="DIR", help="dataset folder")


@command_group("campaign", help="run Monte Carlo campaigns into Parquet datasets")
def register(sub) -> None:
    """Run a Monte Carlo campaign into a dataset folder, or report on one."""
    add_command(
        sub, "run",
        help="fly a campaign (or resume it) into --out DIR",
        description="Fly a campaign into a dataset folder. Running it again on the same folder "
        "flies only the runs that are missing.",
        flags=(part(RunSettings, skip=("runs", "seed")), out_flag("dataset folder"), part(RunSettings, skip=("config",)),
               ExecutorSettings, verbose_flag("log what the campaign does")), func=_run)
    add_command(sub, "status", help="counts by status, progress and throughput of a dataset",
                description="Report on a dataset folder: runs done by status, throughput, "
                "the sessions that wrote it (killed ones too), whether it is complete.",
                flags=(StatusSettings,), func=_status)


def _run(args: argparse.Namespace) -> int:
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from .config import load_campaign
    from .run import run_campaign
    from ..dataset import dataset_status

    settings = from_args(RunSettings, args)
    config = load_campaign(settings.config)  # bad input is refused before any process starts
    overrides = {k: v for k, v in (("runs", settings.runs), ("seed", settings.seed)) if v is not None}
    if overrides:
        config = config.replace(**overrides)
    with from_args(ExecutorSettings, args).executor() as executor:  # the workers start while the design is drawn
        out = run_campaign(config, args.out, executor, quiet=args.quiet)
    info = dataset_status(out)
    counts = ", ".join(f"{k} {v}" for k, v in info["counts"].items())
    print(f"{out}: {info['runs_done']}/{info['runs_total']} runs ({counts})")
    return 0


def _status(args: argparse.Namespace) -> int:
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from ..dataset import dataset_status

    folder = from_args(StatusSettings, args).dir
    info = dataset_status(folder)
    counts = "  ".join(f"{k} {v}" for k, v in info["counts"].items())
    rate = "n/a" if info["runs_per_s"] is None else f"{info['runs_per_s']:.2f} runs/s"
    state = "complete" if info["complete"] else ("being written" if info["writing"] else "incomplete (resume with the same command)")
    total = "?" if info["runs_total"] is None else info["runs_total"]
    endings = Counter(info["session_endings"])
    sessions = ", ".join(f"{n} {what}" for what, n in endings.items())
    lines = [
        f"dataset   {folder}  ({info['kind']} {info['name']!r}, config {info['config_hash'][:12]})",
        f"runs      {info['runs_done']}/{total} done: {counts}",
        f"speed     {rate} over {info['sessions']} session(s), {info['wall_time_s']:.1f} s",
        f"sessions  {sessions or 'none'}",
        f"state     {state}",
    ]
    sys.stdout.write("\n".join(lines) + "\n")
    return 0
