"""``hfsim analyze``: the command-line face of :mod:`hfsim.analysis`."""

from __future__ import annotations

from ..cli_args import refuse_inside
from ..settings import add_command, from_args, out_flag, part, quiet_flag, verbose_flag
from .settings import AnalyzeSettings

__all__ = ["register", "cmd_analyze"]


def register(subparsers) -> None:
    add_command(
        subparsers, "analyze",
        help="rank factors (KDE), k-NN maps, good regions (PRIM box, oblique region) of a dataset",
        description="Label runs good/poor by FPM, rank the factors by the distance between their good "
        "and poor KDEs, map the k-NN boundary of the top factors, and find the good regions: PRIM's box, "
        "an oblique region (PCA-PRIM), with held-out densities and PRIM's reproducibility.",
        flags=(part(AnalyzeSettings, only=("dataset",)), out_flag("report folder to write"),
               part(AnalyzeSettings, skip=("dataset",)), quiet_flag("print nothing but errors"),
               verbose_flag()), func=cmd_analyze)


def cmd_analyze(args) -> int:
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from .labels import check_label_column
    from .report import analyze, write_report

    from ..dataset import check_random_sample, read_manifest

    refuse_inside("--out", args.out, args.dataset)
    s = from_args(AnalyzeSettings, args)
    manifest = read_manifest(s.dataset)
    note = check_random_sample(manifest, s.dataset, "hfsim analyze", allow_nonrandom=s.allow_nonrandom)
    if s.label_column != "fpi_m":
        check_label_column(manifest, s.label_column)
    result = analyze(
        s.dataset, fpm_m=s.fpm_m, poor_fraction=s.poor_fraction, metric=s.metric,
        **{k: v for k, v in (("n_bootstrap", s.n_bootstrap), ("n_permutations", s.n_permutations)) if v is not None},
        prim_threshold=s.box_density, box_index=s.box_index, feature_repeats=s.feature_repeats, seed=s.seed,
        label_column=s.label_column,
    )
    files = write_report(result, args.out, figures=not s.no_figures)
    if args.quiet:
        return 0
    if note:
        print(f"note: {note}")
    lab, ranking = result.labels, result.ranking.to_frame()
    top = ranking.iloc[0]
    significant = ranking["significant"].astype(bool) if "significant" in ranking.columns else None
    print(f"{'' if lab.column == 'fpi_m' else lab.column + ' '}FPM {lab.fpm_m:.4g} {lab.unit}: {lab.n_good} good, "
          f"{lab.n_poor} poor, {lab.n_failed} failed (left out)")
    if significant is not None and not significant.any():
        print("no factor is significant")
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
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
