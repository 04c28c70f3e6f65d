"""``hfsim analyze``: the command-line face of :mod:`hfsim.analysis`."""

from __future__ import annotations

import math

from ..cli_args import number, output_folder, refuse_inside, seed_type, size
from ..errors import must_be

__all__ = ["register", "cmd_analyze"]


_fpm = number("a finite number >= 0 [m]", lambda v: math.isfinite(v) and v >= 0)
_fraction = number("a number in (0, 1)", lambda v: 0 < v < 1)
_density = number("a density in [0, 1]", lambda v: 0 <= v <= 1)
METRIC_CHOICES = ("tv", "hellinger", "js", "ks")
"""kde_ranking.METRICS, written here so that ``hfsim analyze --help`` imports no pandas (tested equal)."""
BOX_DENSITY = 0.9
"""boxes.DEFAULT_BOX_DENSITY, for the help text (tested equal)."""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "analyze",
        help="rank factors (KDE), k-NN maps, good regions (PRIM box, oblique region) of a dataset",
        description="Label runs good/poor by FPM, rank the factors by the distance between their good "
        "and poor KDEs, map the k-NN boundary of the top factors, and find the good regions: PRIM's box, "
        "an oblique region (PCA-PRIM), with held-out densities and PRIM's reproducibility.",
    )
    p.add_argument("dataset", metavar="DIR", help="dataset folder (manifest.json + runs/)")
    p.add_argument("--out", metavar="DIR", required=True, type=output_folder("--out"), help="report folder to write")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--fpm", type=_fpm, metavar="M", help="flight performance margin [m; in the --label-column's unit]")
    g.add_argument("--poor-fraction", type=_fraction, metavar="P",
                   help="set FPM so that this fraction of runs is poor (default 0.5)")
    p.add_argument("--label-column", metavar="COLUMN", default="fpi_m",
                   help="label good and poor on this metric column of the runs table, by its direction "
                   "(default fpi_m; --fpm is then in its unit); the region files record it for hfsim validate")
    p.add_argument("--metric", choices=METRIC_CHOICES, default="tv", help="distance between the KDEs (default tv)")
    p.add_argument("--bootstrap", type=size("bootstrap", 10), default=None, metavar="N",
                   help="bootstrap resamples of the ranking (default 1000, at most 100000)")
    p.add_argument("--permutations", type=size("permutations", 10), default=None, metavar="N",
                   help="permutations of the ranking's test (default 2000, at most 1000000)")
    p.add_argument("--feature-repeats", type=size("feature-repeats", 0), default=10, metavar="N",
                   help="extra-trees fits of the feature scores (default 10; 0 skips them)")
    p.add_argument("--box-density", type=_density, default=None, metavar="D",
                   help="PRIM's density floor: the box of best coverage*density among those with density >= D "
                   f"(default {BOX_DENSITY:g}: the one default box of analyze, prim_box and paper; 0: no floor)")
    p.add_argument("--box-index", type=size("box-index"), metavar="I",
                   help="write the box at step I of PRIM's peeling trajectory (prim_trajectory.csv) instead")
    p.add_argument("--seed", type=seed_type(), default=0, metavar="S", help="seed of the resampling (default 0)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--allow-nonrandom", action="store_true",
                   help="analyse a dataset that is not a random sample (a boundary, tornado, ... study, "
                   "a file design); the report then says its numbers are not the population's")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.add_argument("--verbose", action="store_true", help="log each step")
    p.set_defaults(func=cmd_analyze)


def cmd_analyze(args) -> int:
    from .report import analyze, write_report

    from ..dataset import check_random_sample, read_manifest

    refuse_inside("--out", args.out, args.dataset)
    if args.feature_repeats == 1:
        raise must_be("--feature-repeats", "0 or an integer >= 2", 1)
    manifest = read_manifest(args.dataset)
    note = check_random_sample(manifest, args.dataset, "hfsim analyze", allow_nonrandom=args.allow_nonrandom)
    if args.label_column != "fpi_m":
        from .labels import check_label_column

        check_label_column(manifest, args.label_column)
    result = analyze(
        args.dataset, fpm_m=args.fpm, poor_fraction=args.poor_fraction, metric=args.metric,
        **{k: v for k, v in (("n_bootstrap", args.bootstrap), ("n_permutations", args.permutations)) if v is not None},
        prim_threshold=args.box_density,
        box_index=args.box_index, feature_repeats=args.feature_repeats, seed=args.seed,
        label_column=args.label_column,
    )
    files = write_report(result, args.out, figures=not args.no_figures)
    if args.quiet:
        return 0
    if note:
        print(f"note: {note}")
    lab, ranking = result.labels, result.ranking.to_frame()
    top = ranking.iloc[0]
    significant = ranking["significant"].astype(bool) if "significant" in ranking.columns else None
    print(f"{'' if lab.column == 'fpi_m' else lab.column + ' '}FPM {lab.fpm_m:.4g} {lab.unit}: {lab.n_good} good, {lab.n_poor} poor, {lab.n_failed} failed (left out)")
    if significant is not None and not significant.any():
        print("no factor is significant")
    from .kde_ranking import format_p_value

    held = ranking[ranking["significant"].astype(bool)] if significant is not None else ranking.iloc[:0]
    print(f"top factor {top.factor} ({result.ranking.metric} {top.score:+.3f} [{top.score_low:.3f}, "
          f"{top.score_high:.3f}], p {format_p_value(top.p_value, result.ranking.n_permutations)}, "
          f"Holm {top.p_adjusted:.2g}); significant after Holm: {', '.join(held['factor']) or 'none'}")
    print(f"k-NN k={result.knn.k}, balanced accuracy {result.knn.cv_balanced_accuracy:.3f}")
    for name, what in (("prim", "PRIM box"), ("oblique", "oblique region")):
        region = result.regions.get(name)
        if region is None:
            print(f"no {what} found")
            continue
        print(f"{what}: {region.restrictions()}; coverage {region.coverage:.3f}, density "
              f"{region.density_in_sample:.3f} in sample, {region.density_held_out:.3f} held out")
    print(f"wrote {len(files)} files to {args.out} (summary.md, ranking.csv, regions.csv, "
          f"{'box.json, ' if 'box' in files else ''}figures)")
    return 0
