"""The chain that runs every analysis step on a dataset and writes the report folder.

`analyze` = load -> label (Eq 12) -> rank factors by KDE distance (Fig 4) -> feature scores
(extra trees) -> k-NN on the top three (Fig 5) and 2-D k-NN maps of the top pairs with the same k
(Figs 6-7) -> good regions: the PRIM box (the default box, `DEFAULT_BOX_DENSITY`), its
reproducibility over subsamples, an oblique region (PCA-PRIM on the top pairs), the paper's own
box; held-out densities by cross-validation -> files. `write_report` writes what
`AnalysisResult` holds; nothing is recomputed.

Report folder::

    ranking.csv            factor, score, score_low, score_high, p_value, rank, ... (kde_ranking)
    feature_scores.csv     factor, score, score_low, score_high, rank (extra trees; where available)
    knn.json               k (one for every map), cross-validated balanced accuracy of each model
    box.json               the PRIM box, format hfsim-box + held_out (absent: no box found)
    region_oblique.json    the oblique region, format hfsim-region (absent: none found)
    region_paper.json      the paper's box with its statistics on these runs
    regions.csv            one row per region: restrictions, coverage, density in sample and held out
    box_knn.json           the box read off the k-NN map (the paper's way), format hfsim-box
    prim_trajectory.csv    PRIM's peeling trajectory (the boxes --box-index picks from)
    prim_resample.csv      per factor: how often PRIM on 50 % subsamples restricts it
    fig4_kde.png, fig5_top3.png, fig6_knn_<a>__<b>.png ..., prim_trajectory.png
    summary.md             the numbers, in words
"""

from __future__ import annotations

import itertools
import logging
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from .feature_scores import feature_scores
from .. import files
from ..dataset import Dataset, NONRANDOM_NOTE, is_random_sample, load_dataset, sample_kind
from ..errors import DatasetError, HfsimError, check_integer, must_be
from ..factors import FACTORS
from ..files import json_safe, write_json_atomic
from . import plots
from .boxes import (
    Box,
    DEFAULT_BOX_DENSITY,
    KnnBoxResult,
    PrimResampleResult,
    PrimResult,
    knn_box,
    prim_box,
    prim_resample,
    subset_labels,
)
from .intervals import wilson_interval
from .kde_ranking import (
    DEFAULT_N_BOOTSTRAP,
    DEFAULT_N_PERMUTATIONS,
    METRIC_LABELS,
    RANKING_COLUMNS,
    RankingResult,
    SCORE_LABELS,
    format_p_value,
    rank_factors,
)
from .knn_boundary import KnnMap, KnnResult, fit_knn, knn_map, stratified_subsample
from .labels import Labels, label_runs
from .oblique import ObliqueResult, oblique_region
from .regions import BOX_FORMAT, Region, as_region, held_out_stats, paper_region
from .validation import validation_table, write_validations

__all__ = [
    "AnalysisResult", "REPORT_FILES", "analyze", "regions_table", "write_region_validations", "write_report",
]

log = logging.getLogger(__name__)

REGION_MAX_RUNS = 20_000
"""Above this many runs, the held-out cross-validation, PRIM's resampling and the oblique fit use
a stratified subsample of this size (their intervals are then about +-0.01 wide or less); the
default PRIM box is peeled on all usable runs, and every region's in-sample statistics are over
all runs."""
REGION_PAPER_JSON = files.REGION_PAPER_JSON
REGIONS_CSV = files.REGIONS_CSV
REPORT_FILES = {
    "ranking": files.RANKING_CSV, "feature_scores": files.FEATURE_SCORES_CSV, "knn": files.KNN_JSON,
    "box": files.BOX_JSON, "oblique": files.REGION_OBLIQUE_JSON, "paper": REGION_PAPER_JSON, "regions": REGIONS_CSV,
    "box_knn": files.BOX_KNN_JSON, "prim_trajectory": files.PRIM_TRAJECTORY_CSV,
    "prim_resample": files.PRIM_RESAMPLE_CSV, "summary": files.SUMMARY_MD,
}
"""The files `write_report` writes, by key (the names other stages read)."""


@dataclass(frozen=True)
class AnalysisResult:
    """Every step's result object for one dataset."""

    labels: Labels
    ranking: RankingResult
    knn: KnnResult
    """k-NN on the top three factors (its k is the one every map uses)."""
    maps: tuple[KnnMap, ...]
    """2-D k-NN maps of the top pairs."""
    prim: PrimResult
    knn_box: KnnBoxResult | None
    """None where the k-NN map holds no block of good cells (tiny datasets)."""
    seconds: dict = field(default_factory=dict)
    """Wall time of each step. [s]"""
    box: Box | None = None
    """The PRIM box of the report: the default box, or the box at `box_index`; None: no box found."""
    box_index: int | None = None
    regions: dict = field(default_factory=dict)
    """name -> Region with in-sample and held-out stats: ``prim``, ``oblique`` (where found), ``paper``."""
    oblique: ObliqueResult | None = None
    resample: PrimResampleResult | None = None
    feature_scores: object | None = None
    """The extra-trees feature scores (``.to_frame()``), where hfsim.analysis.feature_scores exists."""

    def to_frame(self) -> pd.DataFrame:
        return self.ranking.to_frame()


def _feature_scores(labels: Labels, seed, repeats: int):
    """Extra-trees feature scores (hfsim.analysis.feature_scores)."""
    return feature_scores(labels, seed=seed, repeats=repeats)


def _spawn(seed, n):
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return ss.spawn(n)


CV_FOLDS = 5
"""Folds of the k-NN's and the regions' cross-validation: each class needs at least this many runs."""


def analyze(
    dataset: str | Path | Dataset,
    *,
    fpm_m: float | None = None,
    poor_fraction: float | None = None,
    metric: str = "tv",
    n_bootstrap: int = DEFAULT_N_BOOTSTRAP,
    n_permutations: int = DEFAULT_N_PERMUTATIONS,
    n_top: int = 3,
    prim_threshold: float | None = None,
    box_index: int | None = None,
    n_resamples: int = 10,
    held_out_folds: int = 5,
    feature_repeats: int = 10,
    seed: int | np.random.SeedSequence | None = 0,
    label_column: str = "fpi_m",
) -> AnalysisResult:
    """Run every analysis step on a dataset folder (or a loaded `Dataset`).

    `prim_threshold` is the PRIM box's density floor (None: `DEFAULT_BOX_DENSITY`, the one
    default box of analyze, prim_box and the paper; 0: none) and the oblique region's; `box_index` takes the box at that step of the
    peeling trajectory instead. `n_resamples` subsamples of 50 % test PRIM's reproducibility;
    held-out densities are by `held_out_folds`-fold stratified cross-validation; the extra-trees
    feature scores repeat their fit `feature_repeats` times (0: no feature scores).
    """
    n_top = check_integer("n_top", n_top, minimum=2)
    seconds = {}
    t = time.perf_counter()
    ds = dataset if isinstance(dataset, Dataset) else load_dataset(dataset, columns=(label_column,))
    labels = label_runs(ds, fpm_m=fpm_m, poor_fraction=poor_fraction, column=label_column)
    smaller = min(labels.n_good, labels.n_poor)
    if smaller < CV_FOLDS:
        how = f"FPM {labels.fpm_m:.4g} {labels.unit}"
        raise DatasetError(
            f"the smaller class has {smaller} run(s) ({labels.n_good} good, {labels.n_poor} poor at {how}); the "
            f"analysis needs at least {CV_FOLDS} of each: fly more runs, or move the margin with --fpm M or "
            "--poor-fraction P")
    seconds["load_and_label"] = time.perf_counter() - t
    # seeds[0..3] as before (ranking, k-NN, maps, PRIM); the rest for the new steps
    seeds = _spawn(seed, 9)
    t = time.perf_counter()
    ranking = rank_factors(labels, metric=metric, n_bootstrap=n_bootstrap, n_permutations=n_permutations, seed=seeds[0])
    seconds["kde_ranking"] = time.perf_counter() - t
    if len(ranking.ranked_factors) < 2:
        raise must_be(f"varying factors of {str(ds.path)!r}", "at least 2 for k-NN maps", ranking.ranked_factors)

    t = time.perf_counter()
    prim_seed = int(np.random.default_rng(seeds[3]).integers(2**31 - 1))
    prim = prim_box(labels, threshold=prim_threshold, seed=prim_seed)
    if box_index is None:
        box = prim.box
        fit_box = lambda lab: prim_box(lab, threshold=prim_threshold, seed=prim_seed).box  # noqa: E731
        how = "default"
    else:
        box = prim.box_at(box_index)

        def fit_box(lab):
            fold = prim_box(lab, threshold=prim_threshold, seed=prim_seed)
            step = min(int(box_index), len(fold.trajectory) - 1)
            return fold.box_at(step) if step >= 1 else None

        how = f"step {box_index} of the peeling trajectory"
    seconds["prim"] = time.perf_counter() - t
    t = time.perf_counter()
    scores = _feature_scores(labels, seeds[8], feature_repeats) if feature_repeats else None
    seconds["feature_scores"] = time.perf_counter() - t
    t = time.perf_counter()
    top = ranking.top(min(n_top, len(ranking.ranked_factors)))
    knn = fit_knn(labels, factors=top[:3], seed=seeds[1])
    map_seeds = seeds[2].spawn(3)
    pairs = list(itertools.combinations(top[:3], 2))
    maps = tuple(knn_map(labels, pair, k=knn.k, k_chosen_on=knn.factors, seed=s) for pair, s in zip(pairs, map_seeds))
    try:
        kbox = knn_box(labels, knn)
    except HfsimError as exc:  # a tiny or degenerate dataset: the k-NN map has no good block
        log.warning("no k-NN box: %s", exc)
        kbox = None
    seconds["knn"] = time.perf_counter() - t

    t = time.perf_counter()
    # held-out statistics, reproducibility and the oblique fit on at most REGION_MAX_RUNS runs
    sub = labels
    if len(labels.runs) > REGION_MAX_RUNS:
        rng = np.random.default_rng(seeds[4].spawn(1)[0])
        sub = subset_labels(labels, stratified_subsample(labels.good, REGION_MAX_RUNS, rng))
    regions: dict[str, Region] = {}
    if box is not None:
        held = {**held_out_stats(sub, fit_box, region=box, folds=held_out_folds, seed=seeds[4]), "n_runs": len(sub.runs)}
        region = as_region(box, name="prim", held_out=held)
        regions["prim"] = replace(region, settings={**region.settings, "box": how}, label_column=labels.column)
    resample = prim_resample(sub, prim, n=n_resamples, seed=seeds[5]) if n_resamples else None
    seconds["prim_resample_and_held_out"] = time.perf_counter() - t

    t = time.perf_counter()
    order = ranking.ranked_factors
    oblique = oblique_region(labels, factors=order, threshold=prim_threshold, max_runs=REGION_MAX_RUNS, seed=seeds[6])
    if oblique.region is not None:
        held = held_out_stats(
            sub, lambda lab: oblique_region(lab, factors=order, threshold=prim_threshold, seed=seeds[6]).region,
            region=oblique.region, folds=held_out_folds, seed=seeds[7])
        held["n_runs"] = len(sub.runs)
        regions["oblique"] = oblique.region.with_held_out(held)
    seconds["oblique"] = time.perf_counter() - t
    try:
        paper = paper_region().with_stats(labels)
    except HfsimError as exc:  # a dataset without the paper's factors
        log.info("no paper box statistics: %s", exc)
    else:
        st = paper.stats
        lo, hi = wilson_interval(st["n_good_inside"], st["n_inside"])
        regions["paper"] = paper.with_held_out({
            "method": "all runs (the region was not fit on them)", "n_inside": st["n_inside"],
            "n_good_inside": st["n_good_inside"], "density": st["density"], "coverage": st["coverage"],
            "ci_low": lo, "ci_high": hi})
    log.info("analysis of %s done in %.1f s", ds.path, sum(seconds.values()))
    return AnalysisResult(labels, ranking, knn, maps, prim, kbox, seconds, box, box_index, regions, oblique,
                          resample, scores)


# ------------------------------------------------------------------------------------ summary


def _p_text(p, n_permutations) -> str:
    return format_p_value(float(p), n_permutations) if np.isfinite(p) else "n/a"


def _ranking_rows(rk: RankingResult) -> tuple[list[str], bool, bool]:
    """Markdown rows of the ranking; whether it has Holm-adjusted p-values; whether any is significant."""
    t = rk.to_frame()
    adjusted = "p_adjusted" in t.columns
    ranked = "rank_low" in t.columns
    head = ("| rank | factor | score | interval | p-value |" + (" p (Holm) |" if adjusted else "")
            + (" rank interval | tied with |" if ranked else "") + " significant |")
    rows = [head, "| " + " | ".join(["---"] * (head.count("|") - 1)) + " |"]
    for r in t.itertuples():
        cells = [str(r.rank), f"{FACTORS[r.factor].symbol} ({r.factor})", f"{r.score:+.4f}",
                 f"[{r.score_low:.4f}, {r.score_high:.4f}]", _p_text(r.p_value, rk.n_permutations)]
        if adjusted:
            cells.append(f"{r.p_adjusted:.2g}")
        if ranked:
            ties = [FACTORS[f].symbol for f in str(r.tied_with or "").split(";") if f in FACTORS]
            cells += [f"{r.rank_low}-{r.rank_high}", ", ".join(ties) or "none"]
        cells.append("yes" if bool(getattr(r, "significant", False)) else "no")
        rows.append("| " + " | ".join(cells) + " |")
    any_sig = bool(t["significant"].astype(bool).any()) if "significant" in t.columns else True
    return rows, adjusted, any_sig


def _fmt_held(region: Region) -> str:
    h = region.held_out
    d = h.get("density")
    if d is None or not np.isfinite(d):
        return "held out: n/a"
    lo, hi = h.get("ci_low"), h.get("ci_high")
    ci = f" [{lo:.3f}, {hi:.3f}]" if lo is not None and np.isfinite(lo) else ""
    sub = f" of a stratified subsample of {h['n_runs']} runs" if h.get("n_runs") and \
        h["n_runs"] < region.stats.get("n_runs", 0) else ""
    folds = h.get("density_folds")
    pooled = f", {folds:.3f}" if folds is not None and np.isfinite(folds) else ""
    return (f"held out ({h.get('method')}{sub}): density {d:.3f}{ci}, coverage "
            f"{h.get('coverage', float('nan')):.3f} (the fold regions: {h.get('n_good_inside')} good of "
            f"{h.get('n_inside')} held-out runs inside{pooled})")


def _fmt_stats(st) -> str:
    return (f"coverage {st['coverage']:.3f}, density {st['density']:.3f}, mass {st['mass']:.3f} "
            f"({st['n_good_inside']} good of {st['n_inside']} runs inside)")


def regions_table(regions: dict) -> pd.DataFrame:
    """One row per region: name, method, restrictions, coverage, density in sample and held out."""
    rows = []
    for name, r in regions.items():
        h = r.held_out
        rows.append({"region": name, "method": r.method, "restrictions": r.restrictions(),
                     "coverage": r.coverage, "density_in_sample": r.density_in_sample,
                     "mass": r.stats.get("mass", np.nan), "n_inside": r.stats.get("n_inside", 0),
                     "density_held_out": r.density_held_out,
                     "held_out_ci_low": h.get("ci_low", np.nan), "held_out_ci_high": h.get("ci_high", np.nan),
                     "coverage_held_out": h.get("coverage", np.nan), "held_out_method": h.get("method", "")})
    return pd.DataFrame(rows, columns=["region", "method", "restrictions", "coverage", "density_in_sample", "mass",
                                       "n_inside", "density_held_out", "held_out_ci_low", "held_out_ci_high",
                                       "coverage_held_out", "held_out_method"])


def _summary(result: AnalysisResult, figures: list[str]) -> str:
    lab, rk = result.labels, result.ranking
    s = lab.summary()
    how = (f"set at the {100 * (1 - lab.poor_fraction):.0f} % quantile of the FPI (poor fraction {lab.poor_fraction})"
           if lab.poor_fraction is not None else "given")
    rows, adjusted, any_sig = _ranking_rows(rk)
    out = [
        f"# hfsim analysis of `{lab.dataset.path}`",
        "",
        *([] if is_random_sample(lab.dataset.manifest) else [
            f"**Not a random sample**: {NONRANDOM_NOTE.format(where=str(lab.dataset.path), what=sample_kind(lab.dataset.manifest))}.", ""]),
        "## Labels (Eq 12)",
        f"- FPM = {lab.fpm_m:.4g} m ({how})." if lab.column == "fpi_m" else
        f"- Labelled on `{lab.column}` (worse {lab.worse}): FPM = {lab.fpm_m:.4g} {lab.unit} ({how}).",
        f"- {s['n_runs']} runs: {s['n_good']} good, {s['n_poor']} poor (of which {s['n_departed']} departed), "
        f"{s['n_failed']} failed and left out.",
        "",
        f"## Factor ranking (Fig 4): {METRIC_LABELS[rk.metric]} between the good and poor KDEs",
        f"score = {SCORE_LABELS.get(rk.metric, rk.metric)}, with its {100 * rk.confidence:.0f} % bootstrap "
        f"interval ({rk.n_bootstrap} resamples); p = permutation p-value of the distance ({rk.n_permutations} "
        "permutations" + (f"; Holm-adjusted over the {len(rows) - 2} factors; significant = Holm-adjusted p < "
                          f"{getattr(rk, 'alpha', 0.05):g}" if adjusted else "")
        + "). Factors whose 95 % bootstrap rank intervals overlap are tied: their order is not resolved. "
        "Bandwidth: Silverman's rule; reflection at bounded supports.",
        "",
        *rows,
    ]
    if not any_sig:
        out += ["", "**No factor is significant** at the 5 % level"
                + (" (Holm-adjusted permutation p-values)" if adjusted else " (permutation p-values)")
                + ": the good and poor runs are alike in every factor."]
    if result.feature_scores is not None:
        fs = result.feature_scores.to_frame()
        out += ["", "## Feature scores (extra trees; feature_scores.csv)", "",
                "| rank | factor | score | interval |", "| --- | --- | --- | --- |"]
        for r in fs.sort_values("rank").itertuples():
            out.append(f"| {r.rank} | {r.factor} | {r.score:.4f} | [{r.score_low:.4f}, {r.score_high:.4f}] |")
    kn = result.knn
    out += ["", "## k-NN (Figs 5-7)",
            f"- k = {kn.k} for the top-three model and every map, chosen by {kn.cv_folds}-fold stratified CV "
            f"(balanced accuracy) on {', '.join(kn.factors)}: CV balanced accuracy {kn.cv_balanced_accuracy:.3f} "
            f"({kn.n_train} runs used; chance is 0.5)."]
    for m in result.maps:
        out.append(f"- Map {m.factors[0]} x {m.factors[1]}: CV balanced accuracy at k = {m.knn.k}: "
                   f"{m.knn.cv_balanced_accuracy:.3f}; grey where no run is near (standardized k-th neighbour "
                   f"distance above {m.radius:.3g}, the {100 * m.near_quantile:.0f} % quantile of the runs').")
    out += ["", "## Good regions", "",
            "Coverage: share of the good runs inside; density: share of the runs inside that are good. "
            "In-sample numbers are over the runs the region was found on (the selection inflates them); "
            "held-out numbers are of the same method on runs it did not see (cross-validation). A validation "
            "campaign drawn from the population restricted to a region estimates its held-out density.", ""]
    pr, box = result.prim, result.box
    if result.box_index is not None:
        rule = (f"the box at step {result.box_index} of the peeling trajectory (`--box-index`; as peeled, not "
                "pasted; its held-out density is that of the box at the same step, the same mass, of each fold)")
    elif pr.threshold == 0:
        rule = "the best coverage x density (no density floor)"
    elif pr.threshold_reached:
        rule = (("the default box: " if pr.threshold == DEFAULT_BOX_DENSITY else "") +
                "the best coverage x density among the boxes of the peeling trajectory with "
                f"density >= {pr.threshold:g}")
    else:
        rule = f"the best coverage x density (no box of the trajectory reaches density {pr.threshold:g})"
    out += [f"### PRIM box (box.json; alpha {pr.alpha}, paste {pr.paste_alpha}, PRIM on {pr.n_used} runs)",
            f"Selection: {rule}. Restrictions with a quasi-p-value above {pr.max_p_value:g} are released unless "
            "that takes the box below its density floor.", ""]
    if box is None:
        out += ["**No box found**: no restriction of PRIM's peeling is supported by the data (the selected box "
                "is the whole space, or every restriction has a quasi-p-value above "
                f"{pr.max_p_value:g}). No box.json is written."]
    else:
        region = result.regions["prim"]
        out += ["| factor | low | high | quasi-p |", "| --- | --- | --- | --- |"]
        for _, r in box.to_frame().iterrows():
            lo = f"{r.low:.4g}" if r.low_restricted else f"({r.low:.4g}, free)"
            hi = f"{r.high:.4g}" if r.high_restricted else f"({r.high:.4g}, free)"
            p = box.details.get("quasi_p_values", {}).get(r.factor)
            out.append(f"| {r.factor} | {lo} | {hi} | " + (f"{p:.2g} |" if p is not None else " |"))
        out += ["", f"- {region.restrictions()}", f"- in sample: {_fmt_stats(box.stats)}", f"- {_fmt_held(region)}"]
    if result.resample is not None:
        rs = result.resample
        left = rs.resamples
        out += ["", f"#### Reproducibility (prim_resample.csv): PRIM on {rs.n_resamples} subsamples of "
                f"{100 * rs.fraction:.0f} % of the runs",
                "In each subsample's trajectory, the box nearest the reference box's coverage "
                f"({rs.reference_coverage:.3f}) or density ({rs.reference_density:.3f}) restricts these factors "
                "this often (EMA Workbench's resample):", "",
                "| factor | in box | reproduce coverage [%] | reproduce density [%] |", "| --- | --- | --- | --- |"]
        for r in rs.table.itertuples():
            out.append(f"| {r.factor} | {'yes' if r.in_box else 'no'} | {r.reproduce_coverage_pct:.0f} | "
                       f"{r.reproduce_density_pct:.0f} |")
        found = left["box_found"].astype(bool)
        if found.any():
            out += ["", f"Each subsample's default box on the runs left out of it: density "
                    f"{np.nanmean(left['density_left_out']):.3f} (from {np.nanmin(left['density_left_out']):.3f} to "
                    f"{np.nanmax(left['density_left_out']):.3f}), coverage {np.nanmean(left['coverage_left_out']):.3f}; "
                    f"{int(found.sum())} of {len(left)} subsamples found a box, "
                    f"{int(left['same_factors'].astype(bool).sum())} with the same factors."]
    ob = result.oblique
    out += ["", "### Oblique region (region_oblique.json)"]
    if ob is None or ob.region is None:
        out += ["No oblique region found."]
    else:
        region = result.regions["oblique"]
        out += [f"Method: {ob.method} (PCA-PRIM: PRIM on the principal axes of the good runs of a rotated pair, "
                "Dalal et al. 2013), same density floor as the box; the pair with the best coverage x density:", "",
                "| rotated pair | coverage | density | chosen |", "| --- | --- | --- | --- |"]
        for r in ob.candidates.itertuples():
            out.append(f"| {r.rotate} | {r.coverage:.3f} | {r.density:.3f} | {'yes' if r.chosen else ''} |")
        out += ["", f"- {region.restrictions()}", f"- in sample: {_fmt_stats(region.stats)}", f"- {_fmt_held(region)}"]
    if "paper" in result.regions:
        region = result.regions["paper"]
        out += ["", "### The paper's box (region_paper.json)", f"- {region.restrictions()}",
                f"- on these runs: {_fmt_stats(region.stats)}"]
    if result.regions:
        t = regions_table(result.regions)
        out += ["", "### Regions side by side (regions.csv)", "",
                "| region | coverage | density in sample | density held out | runs inside |", "| --- | --- | --- | --- | --- |"]
        for r in t.itertuples():
            ci = (f" [{r.held_out_ci_low:.3f}, {r.held_out_ci_high:.3f}]"
                  if np.isfinite(r.held_out_ci_low) else "")
            out.append(f"| {r.region} | {r.coverage:.3f} | {r.density_in_sample:.3f} | {r.density_held_out:.3f}{ci} | "
                       f"{r.n_inside} |")
    out += ["", "### Box read off the k-NN map (box_knn.json)",
            "The paper's way: the block of cells of the top-three k-NN map, cells holding equal shares of the "
            "runs, that holds the most runs while every cell of it is classed good (P(good) >= 0.5). Not drawn "
            "on the maps."]
    if result.knn_box is not None:
        out += [f"- {as_region(result.knn_box.box).restrictions()}", f"- {_fmt_stats(result.knn_box.box.stats)}"]
    else:
        out += ["- No block of the k-NN map is classed good."]
    out += ["", "## Figures", *[f"- `{f}`" for f in figures],
            "", "Step times [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in result.seconds.items())]
    return "\n".join(out) + "\n"


def _write_or_remove(path: Path, writer) -> Path | None:
    """Write a file, or remove a stale one from an earlier report when there is nothing to write."""
    if writer is None:
        path.unlink(missing_ok=True)
        return None
    return writer(path)


def write_report(result: AnalysisResult, out_dir: str | Path, *, figures: bool = True) -> dict[str, Path]:
    """Write the report folder (see the module doc) to `out_dir`; returns the paths by key."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    f = {k: out / v for k, v in REPORT_FILES.items()}
    frame = result.ranking.to_frame()
    frame[[c for c in RANKING_COLUMNS if c in frame.columns]].to_csv(f["ranking"], index=False)
    written["ranking"] = f["ranking"]
    if result.feature_scores is not None:
        result.feature_scores.to_frame().to_csv(f["feature_scores"], index=False)
        written["feature_scores"] = f["feature_scores"]
    knn_info = {**result.knn.to_dict(), "maps": [m.knn.to_dict() for m in result.maps],
                "k_for_every_map": result.knn.k}
    write_json_atomic(json_safe(knn_info), f["knn"])
    written["knn"] = f["knn"]
    regions = result.regions
    for key, name, fmt in (("box", "prim", BOX_FORMAT), ("oblique", "oblique", None), ("paper", "paper", None)):
        region = regions.get(name)
        path = _write_or_remove(f[key], None if region is None else
                                (lambda p, r=region, fm=fmt: r.write(p, **({"format": fm} if fm else {}))))
        if path is not None:
            written[key] = path
    regions_table(regions).to_csv(f["regions"], index=False)
    written["regions"] = f["regions"]
    kbox = result.knn_box.box if result.knn_box is not None else None
    path = _write_or_remove(f["box_knn"], None if kbox is None else kbox.write)
    if path is not None:
        written["box_knn"] = path
    result.prim.trajectory.to_csv(f["prim_trajectory"], index=False)
    written["prim_trajectory"] = f["prim_trajectory"]
    if result.resample is not None:
        result.resample.to_frame().to_csv(f["prim_resample"], index=False)
        written["prim_resample"] = f["prim_resample"]
    names = []
    if figures:
        shown = [regions[n] for n in ("prim", "oblique", "paper") if n in regions]
        figs = {"fig4_kde.png": plots.plot_kde(result.ranking),
                "fig5_top3.png": plots.plot_top3(result.labels, result.ranking, result.box)}
        for m in result.maps:
            figs[f"fig6_knn_{m.factors[0]}__{m.factors[1]}.png"] = plots.plot_knn_map(m, shown)
        figs[files.PRIM_TRAJECTORY_PNG] = plots.plot_prim_trajectory(result.prim)
        for name, fig in figs.items():
            written[name] = plots.save(fig, out / name)
            names.append(name)
    f["summary"].write_text(_summary(result, names))
    written["summary"] = f["summary"]
    write_json_atomic(json_safe({"dataset": str(result.labels.dataset.path), "label_column": result.labels.column,
                                 "worse": result.labels.worse, "unit": result.labels.unit,
                                 **result.labels.summary()}), out / files.ANALYSIS_JSON)
    written["analysis"] = out / files.ANALYSIS_JSON
    return written


def write_region_validations(validations, out_dir: str | Path) -> dict[str, Path]:
    """Write validations.csv (one row per region), fig8_validation.png and summary.md of a list of
    :class:`~hfsim.analysis.validation.RegionValidation` to `out_dir`."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = {"validations": write_validations(validations, out / files.VALIDATIONS_CSV),
               "figure": plots.save(plots.plot_validations(validations), out / "fig8_validation.png"),
               "summary": out / files.SUMMARY_MD}
    table = validation_table(validations)
    conf = validations[0].confidence if validations else 0.95
    lines = ["# Validation campaigns, one per region", "",
             "Each campaign draws its runs from the population restricted to its region; its good ratio is compared "
             "with the region's in-sample density and its held-out (cross-validated) density by two-sided exact "
             "binomial tests.", "",
             f"| region | restrictions | runs | good | good ratio [{100 * conf:.0f} % Wilson] | density in sample "
             "| density held out | coverage | p vs held out |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in table.itertuples():
        lines.append(f"| {r.region} | {r.restrictions} | {r.runs} | {r.good} | {r.good_ratio:.3f} "
                     f"[{r.ci_low:.3f}, {r.ci_high:.3f}] | {r.density_in_sample:.3f} | {r.density_held_out:.3f} | "
                     f"{r.coverage:.3f} | {r.p_value_held_out:.2g} |")
    written["summary"].write_text("\n".join(lines) + "\n")
    return written
