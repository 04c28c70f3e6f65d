"""``hfsim robustness [--variants FILE] --out DIR [--runs N] [executor flags] [--quiet]``."""

from __future__ import annotations

import argparse
import sys
import time

from ..core import ExecutorSettings, add_command, from_args, out_flag, part, verbose_flag
from .settings import RobustnessSettings

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    add_command(
        sub, "robustness",
        help="the whole study under each named reading of the paper: which findings hold",
        flags=(part(RobustnessSettings, only=("variants",)),
               out_flag("output folder: DIR/variants/<name>/ per variant, findings.csv, report/ (resumable)"),
               part(RobustnessSettings, skip=("variants",)), ExecutorSettings, verbose_flag()), func=cmd_robustness)


def cmd_robustness(args) -> int:
    """Repeat the study (campaign, tornado, analysis, validation inside the paper's box and the
    oblique region) under each variant of a variants file: named readings of what the paper leaves
    unspecified (a 300 m climb, true integrals, noise errors, T_RT as a pure delay, a human-like
    pilot, ...). Writes DIR/findings.csv (one row per variant), the factor ranks, a heat map and
    DIR/report/index.html, which says which findings are robust and which depend on a reading. The
    variants' datasets fly at once on one executor and resume; a finished variant stage is reused.
    With the shipped variants file (13 variants) and the default sizes it flies about 10300 flights
    and runs 13 analyses: about 13 minutes on 2 idle cores, longer on a busy machine."""
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from tqdm import tqdm

    from .study import run_robustness
    from .variants import load_variants

    settings = from_args(RobustnessSettings, args)
    variants = load_variants(settings.variants)  # a bad file is one line, before any process starts
    started = time.perf_counter()

    def announce(text: str) -> None:
        if not args.quiet:
            tqdm.write(f"robustness: {text}", file=sys.stderr)

    with from_args(ExecutorSettings, args).executor() as executor:
        result = run_robustness(variants, args.out, executor, runs=settings.runs,
                                validation_runs=settings.validation_runs, seed=settings.seed, quiet=args.quiet,
                                announce=announce)
    for r in result.findings.to_dict(orient="records"):
        print(f"{r['variant']}: departed {100 * r['departed_fraction']:.1f} %; KDE {r['kde_top3']}; "
              f"tornado {r['tornado_order']}; from-data {r['gsa_top3']}"
              + (f"; not labelled: {r['not_judged']}" if r["not_judged"] else ""))
    for a in result.across.to_dict(orient="records"):
        print(f"{a['title']}: {a['robustness']} (yes {a['yes']}, partly {a['partly']}, no {a['no']} "
              f"of {a['readings']})")
    for c in result.checks.to_dict(orient="records") if len(result.checks) else []:
        print(f"{c['variant']} vs {c['reference']}: |dFPI| median {c['median_abs_dfpi_m']:.3g} m, "
              f"p95 {c['p95_abs_dfpi_m']:.3g} m; {c['class_changed']} of {c['runs']} runs change class; "
              f"findings {'the same' if c['findings_same'] else 'changed: ' + c['findings_changed']}")
    print(f"findings: {result.out_dir / 'findings.csv'}")
    print(f"report: {result.report}  ({time.perf_counter() - started:.0f} s)")
    return 0
