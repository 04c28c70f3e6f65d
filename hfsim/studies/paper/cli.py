"""``hfsim paper [--out DIR] [--runs N] ...`` and ``hfsim study CONFIG --out DIR ...``: the whole
study, with its report (the paper's config, or any campaign config)."""

from __future__ import annotations

import argparse
import sys
import time

from ..core import ExecutorSettings, add_command, from_args, out_flag, verbose_flag
from .settings import PaperSettings, StudyConfig, StudySettings
from .stages import STAGES, STAGE_TITLES, STUDY_STAGE_TITLES

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    add_command(
        sub, "paper",
        help="the whole study: campaign, tornado, analysis, validation, report",
        flags=(out_flag("output folder (default out/paper)", required=False, default="out/paper"),
               PaperSettings, ExecutorSettings, verbose_flag()), func=cmd_paper)

    add_command(
        sub, "study",
        help="the whole study of any campaign config: campaign, tornado, analysis, validation, report",
        flags=(StudyConfig, out_flag("output folder"),
               StudySettings, ExecutorSettings, verbose_flag()), func=cmd_study)


def cmd_study(args) -> int:
    """hfsim paper's stages for any campaign config (its aircraft, scenario, pilot and population):
    the Monte Carlo campaign, the tornado (from the config's [tornado] section, else the
    population's medians with its 25 % and 75 % quantiles as low and high), the analysis, the
    given-data sensitivity, the validation of the found regions, and DIR/report/index.html. The
    comparison with the paper's findings is shown for the paper's config only. Run it again to
    resume or reuse stages."""
    return cmd_paper(args, config=from_args(StudyConfig, args).config)


def cmd_paper(args, config: str | None = None) -> int:
    """Reproduce Yang et al. (2014) end to end: the Table 1 Monte Carlo campaign, the Table 2
    tornado, the KDE/k-NN/PRIM analysis, a validation campaign inside the good-region box, and
    DIR/report/index.html. Run it again to resume or reuse stages."""
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from tqdm import tqdm

    from .pipeline import run_paper, run_study

    settings = from_args(PaperSettings, args)
    started = time.perf_counter()

    titles = STAGE_TITLES if config is None else STUDY_STAGE_TITLES

    def announce(number: int, name: str, what: str) -> None:
        if not args.quiet:
            verb = "reusing" if what == "reused" else "running"
            tqdm.write(f"[{number}/{len(STAGES)}] {verb} {titles[name]}", file=sys.stderr)

    with from_args(ExecutorSettings, args).executor() as executor:
        if config is None:
            index = run_paper(args.out, settings, executor, quiet=args.quiet, announce=announce)
        else:
            index = run_study(args.out, config, settings, executor, quiet=args.quiet, announce=announce)
    print(f"report: {index}  ({time.perf_counter() - started:.0f} s)")
    return 0
