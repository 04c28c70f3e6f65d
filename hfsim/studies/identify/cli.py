"""``hfsim identify [CONFIG] --out DIR [--factor NAME=VALUE ...] [--runs N] [--pilot-model M] [--analytic]
[executor flags] [--quiet]``."""

from __future__ import annotations

import argparse
from pathlib import Path

from ...cli_args import refuse_unused
from ...errors import must_be
from ...settings import ExecutorSettings, add_command, from_args, out_flag, part
from .settings import IdentifySettings

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    add_command(
        sub, "identify",
        help="identify a pilot-plus-aircraft pitch loop with a multisine disturbance",
        # the executor's flags serve --runs; --quiet serves every mode
        flags=(part(IdentifySettings, only=("config",)), out_flag("output folder"),
               part(IdentifySettings, skip=("config",)), ExecutorSettings), func=cmd_identify)


def cmd_identify(args) -> int:
    """Fly the compensatory pitch-attitude disturbance task (altitude term off, theta_c the trim
    pitch, a sum of 10 sines added to the hand after the neuromuscular dynamics, 80 s window after a
    20 s run-in) with one pilot of CONFIG's pilot model at the Table 1 medians (each overridable by
    --factor), and estimate the loop: crossover, phase and gain margins, effective delay, linear
    fraction (and, for the discrete pilot, the scan cycle's spectral radius). Writes
    DIR/identify.json and DIR/bode.png. See docs/pilots.md."""

    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from .run import check_setup, identify, identify_population, parse_factors

    s = from_args(IdentifySettings, args)
    factors = parse_factors(list(s.factor))  # a bad flag is one line before anything flies
    if s.runs is not None:
        if factors:
            raise must_be("--factor", "absent with --runs (the population gives the factors)", list(s.factor))
        check_setup(s.config, s.pilot_model, s.analytic)  # before any worker starts
        with from_args(ExecutorSettings, args).executor() as executor:
            path = identify_population(s.config, Path(args.out), s.runs, pilot_model=s.pilot_model,
                                       analytic=s.analytic, executor=executor, quiet=args.quiet)
        if not args.quiet:
            print(f"wrote {path}")
        return 0
    for dest in ("workers", "scheduler", "dask_local", "runs_per_task"):
        refuse_unused(args, dest, "without --runs (one pilot flies in this process)")
    summary = identify(s.config, Path(args.out), factors, pilot_model=s.pilot_model, analytic=s.analytic)
    if not args.quiet:
        shown = ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in summary.items()
                          if k not in ("factors", "pilot_settings"))
        print(shown)
        print(f"wrote {args.out}/identify.json" + ("" if s.analytic else ", bode.png"))
    return 0
