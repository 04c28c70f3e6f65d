"""``hfsim reliability run [CONFIG] --fpm M --out DIR``: the probability of a poor or departed flight.

Estimates ``P(FPI > M or departed)`` over the campaign's population (or the part of it inside
``--region FILE``) by subset simulation, or by subset simulation on a Gaussian-process surrogate
(``--method ak-subset``). The flights are the dataset DIR (resumable: the same command flies
only what is missing; ``hfsim fly --from DIR --run-id K`` replays a run); the estimate, its
interval and the figures go in ``DIR/reliability/``. A user's mistake is one line and exit 2,
before any flight.
"""

from __future__ import annotations

import argparse
import math

from ...cli_args import fpm, number, output_folder, refuse_unused, seed_type, size
from ...errors import ConfigError
from ..core import add_executor_arguments, executor_from_args

__all__ = ["register"]

# Shown in the help without importing the library (tests check that they match it).
_METHODS = ("subset", "ak-subset", "nais")
_DEFAULT_P0 = 0.1
_DEFAULT_PER_LEVEL = {"subset": 500, "ak-subset": 150_000, "nais": 1000}
_DEFAULT_AK_TARGET = 0.1
_DEFAULT_MAX_FLIGHTS = {"subset": 20_000, "ak-subset": 1000, "nais": 20_000}
_DEFAULT_AK_BATCH = 10

_p0 = number("a number > 0 and <= 0.5", lambda v: 0 < v <= 0.5)
_cov = number("a number > 0 and < 1", lambda v: 0 < v < 1)


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "reliability",
        help="rare-event probability of a poor or departed flight (subset simulation)",
        description="Rare-event estimation: the probability that a pilot of the population flies "
        "a poor flight (FPI above the margin) or departs, with flights chosen level by level "
        "(subset simulation) instead of a Monte Carlo sample.",
    )
    sub = parser.add_subparsers(dest="reliability_command", metavar="SUBCOMMAND", parser_class=type(parser))
    sub.required = True
    run = sub.add_parser(
        "run",
        help="estimate P(FPI > FPM or departed), flying into --out DIR",
        description="Estimate P(FPI > FPM or departed) over the campaign's population (each factor "
        "mapped to a standard normal through its own CDF), or over the part of it inside a region "
        "file, and its 95 % interval. The limit state is g = FPM - FPI; a departed flight is the "
        "worst outcome and counts as a failure; a failed run (a program error) is left out and "
        "counted. Every flight is a run of the dataset DIR, with its level and chain; running the "
        "command again on DIR flies only what is missing, and with a smaller --target-cov or a "
        "larger --max-flights continues the study. Writes DIR/reliability/summary.json, "
        "levels.csv, convergence.csv, levels.png (the level thresholds) and convergence.png "
        "(the estimate against flights).",
    )
    run.add_argument("config", nargs="?", default="paper", metavar="CONFIG",
                     help="campaign TOML file or a shipped name: its population, scenario, aircraft and "
                     "pilot (default: paper, the Table 1 population)")
    run.add_argument("--fpm", required=True, type=fpm, metavar="M",
                     help="flight performance margin in metres: a flight fails when its FPI is above it")
    run.add_argument("--out", required=True, metavar="DIR", type=output_folder("--out"),
                     help="dataset folder of the study's flights, with the results in DIR/reliability/")
    run.add_argument("--region", metavar="FILE",
                     help="restrict the population to a region: a box.json or a region file of hfsim "
                     "analyze (default: the whole population); the estimate is then P(failure | region)")
    run.add_argument("--method", default="subset", metavar="METHOD",
                     help=f"{', '.join(_METHODS)}: subset simulation on the margin score, subset simulation on a "
                     "Gaussian-process surrogate of the FPI that flies only the points it is unsure of, or "
                     "nonparametric adaptive importance sampling on the margin score (recommended where "
                     "departures matter; default subset)")
    run.add_argument("--repeats", type=size("repeats"), default=None, metavar="R",
                     help="subset and nais: R independent runs (default 1; 4 recommended for nais), the "
                     "interval from their spread; with --target-cov more are run until it is met")
    run.add_argument("--screen", default=None, metavar="FACTOR",
                     help="nais: write DIR/reliability/screen_risk.csv and screen_risk.png, P(departure | "
                     "FACTOR <= x) over x by reweighting the run (no new flights), with the ESS at each x")
    run.add_argument("--target-cov", type=_cov, default=None, metavar="T",
                     help="subset: run independent subset simulations of --per-level flights per level "
                     "until the CoV of their mean is at most T, or another would pass --max-flights "
                     "(default: one run). ak-subset: the total CoV aimed at: flying stops when the "
                     "surrogate's misclassified probability is at most T/2 of the estimate, the rest is "
                     f"the sampling CoV of --per-level surrogate samples (default {_DEFAULT_AK_TARGET:g})")
    run.add_argument("--per-level", type=size("per-level", 10), default=None, metavar="N",
                     help="samples per level, >= 10 with p0 N whole: flights for subset (default "
                     f"{_DEFAULT_PER_LEVEL['subset']}) and per iteration for nais (default "
                     f"{_DEFAULT_PER_LEVEL['nais']}), surrogate samples for ak-subset (default "
                     f"{_DEFAULT_PER_LEVEL['ak-subset']})")
    run.add_argument("--p0", type=_p0, default=_DEFAULT_P0, metavar="P",
                     help=f"conditional probability of each intermediate level, in (0, 0.5] (default {_DEFAULT_P0:g})")
    run.add_argument("--max-flights", type=size("max-flights"), default=None, metavar="N",
                     help=f"flight budget (default {_DEFAULT_MAX_FLIGHTS['subset']} for subset with --target-cov, "
                     f"{_DEFAULT_MAX_FLIGHTS['ak-subset']} for ak-subset)")
    run.add_argument("--batch", type=size("batch"), default=None, metavar="N",
                     help=f"ak-subset: flights per round, at least the number of workers (default {_DEFAULT_AK_BATCH})")
    run.add_argument("--seed", type=seed_type(), default=None, metavar="S",
                     help="seed of the estimator and of every run (default: the campaign's seed)")
    add_executor_arguments(run)
    run.add_argument("--verbose", action="store_true", help="log what the study does, level by level")
    run.set_defaults(func=_run)


def _fmt_p(p: float) -> str:
    return f"{p:.3g}" if math.isfinite(p) else "n/a"


def summary_lines(result) -> list[str]:
    """What the verb prints: the question, the estimate and how it was reached."""
    region = ""
    if result.region:
        r = result.region
        region = f" (region {r['name']!r}: {r['restrictions']}; {100 * r['mass']:.3g} % of the population)"
    lines = [f"{result.question}{region}"]
    if result.p_failure > 0:
        lines.append(f"  = {_fmt_p(result.p_failure)}, 95 % interval [{_fmt_p(result.ci_low)}, "
                     f"{_fmt_p(result.ci_high)}], CoV {result.cov:.3f}")
    else:
        lines.append(f"  no failure seen: P < {_fmt_p(result.ci_high)} (95 %)")
    how = f"{result.method}, {result.flights} flights ({result.departed} departed, {result.failed} failed)"
    if result.method == "ak-subset":
        run = result.runs[0]
        how += (f", {run.rounds} rounds; CoV sampling {run.cov_sampling:.3f}, surrogate {run.cov_surrogate:.3f}"
                + ("" if run.converged else ", budget spent before the surrogate converged"))
    elif result.repeats > 1:
        how += f", mean of {result.repeats} independent runs" + (" (interval from their spread)"
                                                                  if result.interval_from_spread else "")
    thresholds = ", ".join(f"{t:.3g}" for t in result.thresholds_m)
    how += f"; {result.levels} levels" + (f", thresholds {thresholds} m" if thresholds else "")
    lines.append("  " + how)
    if result.parts:
        dep, poor = result.parts["departure"], result.parts["poor_no_departure"]
        lines.append(f"  departure {_fmt_p(dep[0])} [{_fmt_p(dep[2])}, {_fmt_p(dep[3])}], poor without departure "
                     f"{_fmt_p(poor[0])} [{_fmt_p(poor[2])}, {_fmt_p(poor[3])}]")
    poor_diag = (result.diagnostics or {}).get("poor")
    if poor_diag:
        lines.append("  DIAGNOSTICS POOR, the CoV is not to be trusted: " + "; ".join(poor_diag))
    if result.target_cov is not None:
        lines.append(f"  target CoV {result.target_cov:g}: {'reached' if result.target_reached else 'not reached'}")
    lines.append(f"  {result.wall_time_s:.1f} s")
    return lines


_FLAGS = {"fpm_m": "--fpm", "p0": "--p0", "per_level": "--per-level", "target_cov": "--target-cov",
          "max_flights": "--max-flights", "batch_size": "--batch", "seed": "--seed", "repeats": "--repeats",
          "screen": "--screen"}


def _run(args: argparse.Namespace) -> int:
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from .study import reliability_study

    if args.method in ("subset", "nais"):
        refuse_unused(args, "batch", f"with --method {args.method} (its flights fly level by level; --batch is "
                      "the round of ak-subset)")
        if args.target_cov is None and (args.repeats or 1) <= 1:
            refuse_unused(args, "max_flights", f"without --target-cov or --repeats under --method {args.method} "
                          "(one run goes to its end; the budget bounds repeated ones)")
    try:
        study = reliability_study(args.config, fpm_m=args.fpm, method=args.method, region=args.region, p0=args.p0,
                                  per_level=args.per_level, target_cov=args.target_cov,
                                  max_flights=args.max_flights, batch_size=args.batch, seed=args.seed,
                                  repeats=args.repeats, screen=args.screen)
    except ConfigError as exc:  # the library names its arguments; say the flags
        text = str(exc)
        if text.startswith("unknown screen factor"):
            raise type(exc)("unknown --screen factor" + text[len("unknown screen factor"):]) from None
        for name, flag in _FLAGS.items():
            if text.startswith(f"{name} must be "):
                raise type(exc)(flag + text[len(name):]) from None
        raise
    with executor_from_args(args) as executor:
        result = study.run(args.out, executor, quiet=args.quiet)
    print("\n".join(summary_lines(result)))
    print("wrote " + ", ".join(result.files.values()))
    return 0
