"""``hfsim paper [--out DIR] [--runs N] ...``: the whole study, with its report."""

from __future__ import annotations

import argparse
import sys
import time

from ...cli_args import output_folder
from ..core import ExecutorSettings, add_settings, from_args
from .settings import PaperSettings

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "paper",
        help="the whole study: campaign, tornado, analysis, validation, report",
        description="Reproduce Yang et al. (2014) end to end: the Table 1 Monte Carlo campaign, "
        "the Table 2 tornado, the KDE/k-NN/PRIM analysis, a validation campaign inside the "
        "good-region box, and DIR/report/index.html. Run it again to resume or reuse stages.",
    )
    p.add_argument("--out", default="out/paper", metavar="DIR", type=output_folder("--out"),
                   help="output folder (default out/paper)")
    add_settings(p, PaperSettings)
    add_settings(p, ExecutorSettings)
    p.add_argument("--verbose", action="store_true", help="log each step")
    p.set_defaults(func=cmd_paper)


def cmd_paper(args) -> int:
    from tqdm import tqdm

    from .pipeline import run_paper
    from .stages import STAGE_TITLES, STAGES

    settings = from_args(PaperSettings, args)
    started = time.perf_counter()

    def announce(number: int, name: str, what: str) -> None:
        if not args.quiet:
            verb = "reusing" if what == "reused" else "running"
            tqdm.write(f"[{number}/{len(STAGES)}] {verb} {STAGE_TITLES[name]}", file=sys.stderr)

    with from_args(ExecutorSettings, args).executor() as executor:
        index = run_paper(args.out, settings, executor, quiet=args.quiet, announce=announce)
    print(f"report: {index}  ({time.perf_counter() - started:.0f} s)")
    return 0
