"""``hfsim tornado [CONFIG] [--out DIR] [--check [BASELINE] [--update]]``.

* ``--out DIR`` flies the tornado into the dataset folder DIR (resumable) and writes
  ``tornado.csv`` and ``tornado.png`` there;
* ``--check [BASELINE]`` compares the tornado with a stored one (without a file: the baseline
  that ships with hfsim): exit 0 when the ranking is the same and every FPI is within the
  tolerance, exit 1 (and a table of what moved) otherwise;
* ``--check BASELINE --update`` writes the tornado as the new baseline instead (exit 0).

A user's mistake (a bad config, a missing or malformed baseline) is one line and exit 2.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from ...cli_args import output_file, refuse_unused
from ...errors import ConfigError
from ..core import ExecutorSettings, add_command, from_args, verbose_flag
from .settings import SHIPPED, TornadoSettings

__all__ = ["register"]


def register(subparsers) -> None:
    add_command(
        subparsers, "tornado",
        help="one-at-a-time sensitivity (Fig 3) and its regression check",
        description="Fly the tornado of Table 2: the baseline, then each factor alone at its low "
        "and high value. Write tornado.csv and tornado.png (--out), and/or check the result "
        "against a stored baseline (--check), or rewrite that baseline (--check FILE --update).",
        flags=(TornadoSettings, ExecutorSettings, verbose_flag("log what the tornado does")), func=_tornado)


def _table(result) -> str:
    frame = result.to_frame()
    lines = [f"{'rank':>4}  {'factor':<34}{'low':>8}{'high':>8}{'FPI low':>10}{'base':>9}{'high':>9}{'swing':>8}",
             f"{'':>4}  {'':<34}{'':>8}{'':>8}{'[m]':>10}{'[m]':>9}{'[m]':>9}{'[m]':>8}"]
    for row in frame.itertuples():
        label = f"{row.symbol} {row.factor}"
        lines.append(f"{row.rank:>4}  {label:<34}{row.low_value:>8g}{row.high_value:>8g}"
                     f"{row.fpi_low_m:>10.3f}{row.fpi_baseline_m:>9.3f}{row.fpi_high_m:>9.3f}{row.swing_m:>8.3f}")
    mode = (f"{result.flights_per_point} flights per point (noise errors or turbulence)"
            if result.flights_per_point > 1 else "one flight per point (bias errors)")
    lines.append(f"{len(frame) * 2 + 1} points, {mode}, {result.wall_time_s:.1f} s")
    return "\n".join(lines)


def _tornado(args: argparse.Namespace) -> int:
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from . import compare_tornado, load_tornado, read_baseline, run_tornado, shipped_baseline, write_baseline, write_tornado

    if args.update and not args.check:
        raise ConfigError("--update needs --check BASELINE: the file to rewrite")
    if not args.check:
        for dest in ("rtol", "atol_m"):
            refuse_unused(args, dest, "without --check (it is the tolerance of the comparison)")
    if args.check == SHIPPED:
        if args.update:
            raise ConfigError("--check --update needs the baseline file to rewrite: --check FILE --update")
        args.check = str(shipped_baseline())
    if args.update:
        output_file("--check", args.check)  # before any flight: a read-only baseline fails fast
    config = load_tornado(args.config)
    stored = None
    if args.check and not args.update:
        stored = read_baseline(args.check)  # before flying: a bad baseline fails fast
    elif args.check and Path(args.check).exists():
        try:
            stored = read_baseline(args.check)
        except ConfigError as exc:  # --update replaces it anyway
            print(f"the old baseline cannot be read and will be replaced: {exc}", file=sys.stderr)
    with from_args(ExecutorSettings, args).executor() as executor:
        result = run_tornado(config, args.out, executor, quiet=args.quiet)
    print(_table(result))
    if result.departed:
        print(f"{result.departed} flight(s) departed: their points' FPI is NaN", file=sys.stderr)
    if args.out:
        csv, png = write_tornado(result, args.out)
        print(f"wrote {csv} and {png}")
    if not args.check:
        return 0
    if args.update:
        if stored is not None:
            print(f"\nagainst the old baseline {args.check}:")
            print(compare_tornado(result, stored, rtol=args.rtol, atol_m=args.atol_m).report())
        command = f"hfsim tornado {shlex.quote(args.config)} --check {shlex.quote(args.check)} --update"
        path = write_baseline(result, args.check, command=command)
        print(f"wrote the baseline {path}")
        return 0
    comparison = compare_tornado(result, stored, rtol=args.rtol, atol_m=args.atol_m)
    print(f"\ncheck against {args.check} (made by: {stored.command}):")
    print(comparison.report())
    return 0 if comparison.passed else 1
