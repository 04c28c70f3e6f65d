"""``hfsim identify [CONFIG] --out DIR [--factor NAME=VALUE ...] [--runs N] [--pilot-model M] [--analytic]
[executor flags] [--quiet]``."""

from __future__ import annotations

import argparse

from ...cli_args import add_executor_arguments, executor_from_args, output_folder, refuse_unused, size

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "identify",
        help="identify a pilot-plus-aircraft pitch loop with a multisine disturbance",
        description="Fly the compensatory pitch-attitude disturbance task (altitude term off, theta_c the trim "
        "pitch, a sum of 10 sines added to the hand after the neuromuscular dynamics, 80 s window after a 20 s "
        "run-in) with one pilot of CONFIG's pilot model at the Table 1 medians (each overridable by --factor), "
        "and estimate the loop: crossover, phase and gain margins, effective delay, linear fraction (and, for the "
        "discrete pilot, the scan cycle's spectral radius). Writes DIR/identify.json and DIR/bode.png. "
        "See docs/pilots.md.",
    )
    p.add_argument("config", nargs="?", default="paper", metavar="CONFIG",
                   help="campaign TOML path or shipped name: its scenario, aircraft, [pilot] (default paper)")
    p.add_argument("--out", required=True, metavar="DIR", type=output_folder("--out"), help="output folder")
    p.add_argument("--factor", action="append", default=[], metavar="NAME=VALUE",
                   help="a factor's value, by canonical name (reaction_time_s=0.4) or paper symbol (T_RT=0.4); repeatable")
    p.add_argument("--pilot-model", choices=("discrete", "crossover", "precision"), default=None,
                   help="override CONFIG's [pilot] model (its family's defaults)")
    p.add_argument("--runs", type=size("study-runs"), default=None, metavar="N",
                   help="N pilots of CONFIG's population instead of one, flown on the executor: DIR is their "
                        "dataset, DIR/identify.csv one row each (resumable)")
    p.add_argument("--analytic", action="store_true",
                   help="discrete pilot only: no flights; the scan cycle's spectral radius and describing-function margins")
    add_executor_arguments(p)  # with --runs; --quiet in every mode
    p.set_defaults(func=cmd_identify)


def cmd_identify(args) -> int:
    from pathlib import Path

    from ...errors import must_be

    from .run import check_setup, identify, identify_population, parse_factors

    factors = parse_factors(args.factor)  # a bad flag is one line before anything flies
    if args.runs is not None:
        if factors:
            raise must_be("--factor", "absent with --runs (the population gives the factors)", args.factor)
        check_setup(args.config, args.pilot_model, args.analytic)  # before any worker starts
        with executor_from_args(args) as executor:
            path = identify_population(args.config, Path(args.out), args.runs, pilot_model=args.pilot_model,
                                       analytic=args.analytic, executor=executor, quiet=args.quiet)
        if not args.quiet:
            print(f"wrote {path}")
        return 0
    for dest in ("workers", "scheduler", "dask_local", "runs_per_task"):
        refuse_unused(args, dest, "without --runs (one pilot flies in this process)")
    summary = identify(args.config, Path(args.out), factors, pilot_model=args.pilot_model, analytic=args.analytic)
    if not args.quiet:
        shown = ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in summary.items()
                          if k not in ("factors", "pilot_settings"))
        print(shown)
        print(f"wrote {args.out}/identify.json" + ("" if args.analytic else ", bode.png"))
    return 0
