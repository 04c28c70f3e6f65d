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
from dataclasses import asdict

from ...cli_args import refuse_unused
from ..core import ExecutorSettings, add_command, command_group, from_args, out_flag, part, verbose_flag
from .settings import ReliabilitySettings

__all__ = ["register"]


@command_group("reliability", help="rare-event probability of a poor or departed flight (subset simulation)")
def register(sub) -> None:
    """Rare-event estimation: the probability that a pilot of the population flies a poor flight
    (FPI above the margin) or departs, with flights chosen level by level (subset simulation)
    instead of a Monte Carlo sample."""
    add_command(
        sub, "run",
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
        flags=(part(ReliabilitySettings, only=("config", "fpm_m")),
               out_flag("dataset folder of the study's flights, with the results in DIR/reliability/"),
               part(ReliabilitySettings, skip=("config", "fpm_m")), ExecutorSettings,
               verbose_flag("log what the study does, level by level")), func=_run)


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
    if result.method in ("ak-subset", "ak-sys"):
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


def _run(args: argparse.Namespace) -> int:
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from .study import reliability_study

    if args.method in ("subset", "nais"):
        refuse_unused(args, "batch_size", f"with --method {args.method} (its flights fly level by level; --batch is "
                      "the round of ak-subset)")
        if args.target_cov is None and (args.repeats or 1) <= 1:
            refuse_unused(args, "max_flights", f"without --target-cov or --repeats under --method {args.method} "
                          "(one run goes to its end; the budget bounds repeated ones)")
    study = reliability_study(**asdict(from_args(ReliabilitySettings, args)))
    with from_args(ExecutorSettings, args).executor() as executor:
        result = study.run(args.out, executor, quiet=args.quiet)
    print("\n".join(summary_lines(result)))
    print("wrote " + ", ".join(result.files.values()))
    return 0
