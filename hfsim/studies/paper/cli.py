"""``hfsim paper [--out DIR] [--runs N] ...``: the whole study, with its report."""

from __future__ import annotations

import argparse
import sys
import time

from ...cli_args import add_executor_arguments, executor_from_args, fpm, number, output_folder, size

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
    p.add_argument("--runs", type=size("study-runs", 20), default=500, metavar="N", help="Monte Carlo runs (default 500)")
    p.add_argument("--validation-runs", type=size("study-runs", 20), default=300, metavar="N",
                   help="runs of each region's validation campaign (default 300; three regions)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--fpm", type=fpm,
                   default=None, metavar="M", help="flight performance margin [m] (default: the median FPI)")
    g.add_argument("--poor-fraction", type=number("a number in (0, 1)", lambda v: 0 < v < 1), default=0.5,
                   metavar="P", help="FPM at this quantile of FPI, counted from the top (default 0.5)")
    p.add_argument("--box-density", type=number("a number in [0, 1]", lambda v: 0 <= v <= 1), default=None,
                   metavar="D", help="PRIM's density floor: the box of best coverage x density among those with "
                   "density >= D (default 0.9, as hfsim analyze; 0: no floor)")
    add_executor_arguments(p)
    p.add_argument("--verbose", action="store_true", help="log each step")
    p.set_defaults(func=cmd_paper)


def cmd_paper(args) -> int:
    from tqdm import tqdm

    from .pipeline import run_paper
    from .stages import STAGE_TITLES, STAGES
    from .settings import PaperSettings

    settings = PaperSettings(
        runs=args.runs,
        validation_runs=args.validation_runs,
        fpm_m=args.fpm,
        poor_fraction=args.poor_fraction,
        box_density=args.box_density,
    )
    started = time.perf_counter()

    def announce(number: int, name: str, what: str) -> None:
        if not args.quiet:
            verb = "reusing" if what == "reused" else "running"
            tqdm.write(f"[{number}/{len(STAGES)}] {verb} {STAGE_TITLES[name]}", file=sys.stderr)

    with executor_from_args(args) as executor:
        index = run_paper(args.out, settings, executor, quiet=args.quiet, announce=announce)
    print(f"report: {index}  ({time.perf_counter() - started:.0f} s)")
    return 0
