"""``hfsim analyze`` and ``hfsim validate``: the command-line face of :mod:`hfsim.analysis`."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ..cli_args import add_executor_arguments, integer, number
from ..errors import must_be

__all__ = ["register", "cmd_analyze", "cmd_validate"]


_fpm = number("a finite number >= 0 [m]", lambda v: math.isfinite(v) and v >= 0)
_fraction = number("a number in (0, 1)", lambda v: 0 < v < 1)


def register(subparsers) -> None:
    from .kde_ranking import METRICS

    p = subparsers.add_parser(
        "analyze",
        help="rank factors (KDE), k-NN maps, good-region box (PRIM) of a dataset",
        description="Label runs good/poor by FPM, rank the factors by the distance between their good "
        "and poor KDEs, map the k-NN boundary of the top factors and find the good-region box.",
    )
    p.add_argument("dataset", metavar="DIR", help="dataset folder (manifest.json + runs/)")
    p.add_argument("--out", metavar="REPORT", required=True, help="report folder to write")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--fpm", type=_fpm, metavar="M", help="flight performance margin [m]")
    g.add_argument("--poor-fraction", type=_fraction, metavar="P",
                   help="set FPM so that this fraction of runs is poor (default 0.5)")
    p.add_argument("--metric", choices=METRICS, default="tv", help="distance between the KDEs (default tv)")
    p.add_argument("--bootstrap", type=int, default=200, metavar="N", help="bootstrap resamples (default 200)")
    p.add_argument("--permutations", type=int, default=200, metavar="N", help="permutations (default 200)")
    p.add_argument("--box-density", type=float, default=None, metavar="D",
                   help="PRIM: the largest box with density >= D (default: best coverage*density)")
    p.add_argument("--seed", type=int, default=0, help="seed of the resampling (default 0)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--verbose", action="store_true", help="log each step")
    p.set_defaults(func=cmd_analyze)

    v = subparsers.add_parser(
        "validate",
        help="run a campaign inside a good-region box and compare its good ratio (Fig 8)",
        description="Write and run a validation campaign in which the box's factors are drawn inside "
        "the box and the others as in the original campaign, then compare good ratios.",
    )
    v.add_argument("dataset", metavar="DIR", help="the original dataset folder")
    v.add_argument("--box", required=True, metavar="BOX", help="box.json written by hfsim analyze")
    v.add_argument("--out", required=True, metavar="DIR2", help="validation dataset folder")
    v.add_argument("--analyze-only", action="store_true",
                   help="DIR2 is an existing dataset: do not run a campaign, only compare")
    v.add_argument("--fpm", type=_fpm, metavar="M", help="FPM [m] (default: the box's)")
    v.add_argument("--mode", choices=("uniform", "truncated"), default="uniform",
                   help="box factors uniform in the box (default) or truncated Normal")
    v.add_argument("--runs", type=integer(1), metavar="N", help="runs of the validation campaign (default: the original's)")
    v.add_argument("--seed", type=integer(0), metavar="S", help="seed (default: the original's + 1)")
    v.add_argument("--report", metavar="DIR3", help="where to write the comparison (default DIR2/report)")
    add_executor_arguments(v)
    v.add_argument("--verbose", action="store_true", help="log each step")
    v.set_defaults(func=cmd_validate)


def cmd_analyze(args) -> int:
    from .report import analyze, write_report

    if args.bootstrap < 10:
        raise must_be("--bootstrap", "an integer >= 10", args.bootstrap)
    if args.permutations < 10:
        raise must_be("--permutations", "an integer >= 10", args.permutations)
    result = analyze(
        args.dataset, fpm_m=args.fpm, poor_fraction=args.poor_fraction, metric=args.metric,
        n_bootstrap=args.bootstrap, n_permutations=args.permutations, prim_threshold=args.box_density,
        seed=args.seed,
    )
    files = write_report(result, args.out, figures=not args.no_figures)
    lab, top = result.labels, result.ranking.to_frame().iloc[0]
    print(f"FPM {lab.fpm_m:.4g} m: {lab.n_good} good, {lab.n_poor} poor, {lab.n_failed} failed (left out)")
    print(f"top factor {top.factor} ({result.ranking.metric} {top.score:.3f}, p={top.p_value:.3g}); "
          f"k-NN k={result.knn.k}, balanced accuracy {result.knn.cv_balanced_accuracy:.3f}")
    print(f"wrote {len(files)} files to {args.out} (summary.md, ranking.csv, knn.json, box.json, figures)")
    return 0


def cmd_validate(args) -> int:
    from .boxes import read_box
    from .report import write_validation_report
    from .validation import run_validation_campaign, validate_dataset

    box = read_box(args.box)
    out = Path(args.out)
    if not args.analyze_only:
        out = run_validation_campaign(
            args.dataset, box, out, mode=args.mode, runs=args.runs, seed=args.seed,
            workers=args.workers, scheduler=args.scheduler, dask_local=args.dask_local, quiet=args.quiet,
        )
    result = validate_dataset(args.dataset, out, box, fpm_m=args.fpm)
    report = Path(args.report) if args.report else out / "report"
    write_validation_report(result, report, title=args.box)
    table = result.to_frame()
    for r in table.itertuples():
        print(f"{r.sample}: {r.n_good}/{r.n_runs} good = {r.good_ratio:.3f} [{r.ci_low:.3f}, {r.ci_high:.3f}]")
    print(f"wrote {report}", file=sys.stdout)
    return 0
