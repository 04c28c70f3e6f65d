"""The report of `hfsim paper`: ``report/index.html`` (self-contained: inline style, no scripts,
no links outside its folder) beside the PNG figures it shows, built from the stages' files only."""

from __future__ import annotations

import csv
import html
import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ...analysis.intervals import wilson_interval
from ...analysis.kde_ranking import format_p_value
from ...campaign.config import as_campaign, load_campaign
from ...dataset import read_manifest, read_runs, read_trajectories
from ...factors import FACTORS
from ...files import (
    BOX_JSON,
    FEATURE_SCORES_CSV,
    INDEX_HTML,
    INDICES_CSV,
    INDICES_PNG,
    KNN_JSON,
    PRIM_TRAJECTORY_PNG,
    RANKING_CSV,
    REGIONS_CSV,
    REGION_OBLIQUE_JSON,
    REGION_PAPER_JSON,
    SUMMARY_MD,
    TORNADO_CSV,
    VALIDATIONS_CSV,
    write_text_atomic,
)
from ...pilots import settings_from_mapping
from ...plots import plot_trajectories, save
from ...scenario import load_scenario
from ...schema import MANIFEST_NAME
from ..report_style import report_style
from ..findings import (agreements, finding, format_order, good_ratio, kde_groups, symbol, tie_rule_text,
                        tornado_groups)
from ..tornado.config import level_labels, study_tornado
from .human import human_section
from .stages import STAGES

__all__ = ["write_paper_report", "paper_comparison", "golden_numbers"]

_STYLE = report_style(max_width="70em", table_font=".92em", cell_padding=".6em", extra=(
    ".agree { color: #11703a; font-weight: 600; }\n"
    ".differ { color: #a2410a; font-weight: 600; } code { background: #f5f5f5; padding: 0 .2em; }\n"
    "nav.toc { background: #f7f7f7; border: 1px solid #e3e3e3; padding: .5em 1.2em; display: inline-block; }\n"
    "nav.toc ol { margin: .3em 0; padding-left: 1.4em; } details { margin: 1em 0; } summary { cursor: pointer; font-weight: 600; }\n"
    "h3 { font-size: 1.05em; margin-top: 1.2em; }\n"
    ".grid { display: grid; grid-template-columns: repeat(auto-fit, minmax(28em, 1fr)); gap: 1em; }\n"
))


def _regions_html(table: pd.DataFrame, frame: pd.DataFrame) -> list[str]:
    """The HTML table `table` of the regions of `frame` (columns region, restrictions), then the
    list of each region with its restrictions."""
    return [_table(table, numeric=NUMERIC_COLUMNS),
            "<ul>" + "".join(f"<li><b>{html.escape(str(r))}</b>: {html.escape(str(t))}</li>"
                             for r, t in zip(frame["region"], frame["restrictions"])) + "</ul>"]


def _table(frame: pd.DataFrame, numeric_format: str = "{:.4g}", numeric: frozenset[str] = frozenset()) -> str:
    """An HTML table of `frame`; numbers, and the text of the `numeric` columns (numbers already
    formatted), right-aligned."""
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in frame.columns)
    rows = []
    for _, row in frame.iterrows():
        cells = []
        for column, value in row.items():
            if column in numeric and isinstance(value, str):
                cells.append(f'<td class="num">{value}</td>')
            elif isinstance(value, (float, np.floating)):
                cells.append(f'<td class="num">{numeric_format.format(value)}</td>')
            elif isinstance(value, (int, np.integer)) and not isinstance(value, bool):
                cells.append(f'<td class="num">{value}</td>')
            else:
                cells.append(f"<td>{value}</td>")  # callers escape their own text
        rows.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"


def _figure(report_dir: Path, source: Path, caption: str) -> str:
    if not source.is_file():
        return f"<p><em>(figure {html.escape(source.name)} was not made)</em></p>"
    target = report_dir / source.name
    if source.resolve() != target.resolve():
        shutil.copyfile(source, target)
    return (f'<figure><img src="{html.escape(source.name)}" alt="{html.escape(caption)}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def _trajectory_figure(campaign_dir: Path, runs: pd.DataFrame, fpm_m: float, scenario, path: Path) -> None:
    """Fig 2 analogue: ten flights spread over the FPI distribution, against the reference."""
    ok = runs[runs["status"] == "ok"].sort_values("fpi_m")
    if ok.empty:
        return
    picks = ok.iloc[np.unique(np.linspace(0, len(ok) - 1, 10).round().astype(int))]
    ids = [int(i) for i in picks["run_id"]]
    table = read_trajectories(campaign_dir, run_ids=ids).to_pandas()
    trajectories, labels = [], []
    for run_id, fpi in zip(picks["run_id"], picks["fpi_m"]):
        tr = table[table["run_id"] == run_id].sort_values("time_s")
        trajectories.append({c: tr[c].to_numpy() for c in tr.columns})
        labels.append(f"run {run_id}: FPI {fpi:.1f} m ({'good' if fpi <= fpm_m else 'poor'})")
    sc = scenario
    phases = {"B": sc.handover_time_s, "C": sc.handover_time_s + sc.climb_duration_s, "D": sc.end_time_s}
    if getattr(sc, "kind", "altitude_change") != "altitude_change":  # an approach ends by height, not at D
        phases = {"B": sc.handover_time_s}
    save(plot_trajectories(trajectories, labels, phases_s=phases,
                           title="Sample of Monte Carlo flights, from the best to the worst FPI (Fig 2)"), path, dpi=110)


def _fpi_histogram(runs: pd.DataFrame, fpm_m: float, path: Path) -> None:

    fpi = runs.loc[runs["status"] == "ok", "fpi_m"].to_numpy()
    fig = Figure(figsize=(7, 3.6), layout="constrained")
    ax = fig.add_subplot()
    ax.hist(fpi, bins=40, color="C0", alpha=0.8)
    ax.axvline(fpm_m, color="C3", lw=1.5, label=f"FPM = {fpm_m:.1f} m")
    ax.set_xlabel("flight performance index FPI [m]")
    ax.set_ylabel("runs")
    n_dep = int((runs["status"] == "departed").sum())
    ax.set_title(f"FPI of the Monte Carlo runs ({len(fpi)} ok, {n_dep} departed: poor)", fontsize=10)
    ax.legend()
    ax.grid(alpha=0.3)
    save(fig, path, dpi=110)


_WHY = {
    "pitch_observation_error_rad": "a constant pitch observation error is held by the pilot's attitude loop as a standing "
    "pitch offset, which the proportional altitude loop (Eq 8 as printed) can only answer with a standing "
    "altitude error",
    "elevator_motor_error_deg": "a constant elevator motor error is cancelled by a standing pitch error, and so again by a "
    "standing altitude error",
    "reaction_time_s": "Eqs 7-8 as printed multiply the 'integral' term by T_RT, so T_RT sets the loop gain "
    "Kp + Ki T_RT and with it the size of the standing offsets (a longer T_RT flies closer)",
    "dwell_time_s": "the dwell time only sets how often the pilot looks: it changes the loop's dynamics, not "
    "the standing offsets, until a long dwell makes the sampled loop oscillate",
    "altitude_threshold_m": "it acts only through the moment the pilot first notices the error (a discrete "
    "detection): the standing error exceeds any threshold near its mean",
    "altitude_observation_error_m": "it shifts the perceived altitude by a few metres at most, small against "
    "the offsets that e_theta and e_de cause",
}


def _verdict(verdict: str) -> str:
    return f'<span class="{"agree" if verdict == "yes" else "differ"}">{verdict}</span>'


def _names(factors) -> str:
    return ", ".join(symbol(f) for f in factors) or "none"


def paper_comparison(tornado: pd.DataFrame, ranking: pd.DataFrame, validations: pd.DataFrame | None,
                     paper_poor: str = "", population_good_ratio: float = math.nan) -> pd.DataFrame:
    """The paper's reported findings (:data:`hfsim.studies.findings.FINDINGS`, the table
    `hfsim robustness` reads too) beside this run's, with ties and intervals, and the model's
    physics behind each difference.

    The verdicts ("agrees") are :func:`~hfsim.studies.findings.agreements`, by the rules of
    :data:`~hfsim.studies.findings.FINDINGS`, as `hfsim robustness` gives them: a factor tied
    with others (the one tie rule, :func:`~hfsim.studies.findings.tornado_groups`) agrees
    "partly". `population_good_ratio` is the campaign's good ratio, against which the paper's
    box's validation is read.
    """
    groups = tornado_groups(tornado)
    tied = f" (tied: swings {tie_rule_text(tornado)})"
    ranking = ranking.sort_values("rank")
    significant = ranking["significant"].astype(bool)
    ranked = ranking["factor"].tolist()
    alike = ranking.loc[~significant, "factor"].tolist()
    first_group = ranking.loc[ranking["rank_low"] <= 1, "factor"].tolist() if "rank_low" in ranking else ranked[:1]
    rows = []
    v = validations.set_index("region") if validations is not None else pd.DataFrame()
    paper_box = {"ratio": math.nan, "low": math.nan, "high": math.nan, "population": population_good_ratio}
    if "paper" in v.index:
        r = v.loc["paper"]
        paper_box.update(ratio=float(r["good_ratio"]), low=float(r["ci_low"]), high=float(r["ci_high"]))
    baseline_ok = bool(np.isfinite(tornado["fpi_baseline_m"].to_numpy(float)).all())
    verdicts = agreements(groups if baseline_ok else None, kde_groups(ranking), set(ranking.loc[significant, "factor"]),
                          paper_box)

    def add(key: str, ours: str, why: str) -> None:
        f = finding(key)
        rows.append({"finding": f.title, "paper": f.paper, "hfsim": ours, "agrees": _verdict(verdicts[f.column]),
                     "why": html.escape(why)})

    def why_of(factors: list[str]) -> str:
        return "; ".join(f"{symbol(f)}: {_WHY[f]}" for f in dict.fromkeys(factors) if f in _WHY) + "."

    (e_theta,), (pct,), (best,) = (finding(k).factors for k in
                                   ("most_influential_tornado", "least_influential_tornado", "best_discriminator_kde"))
    add("most_influential_tornado", f"{_names(groups[0])}" + (tied if len(groups[0]) > 1 else ""),
        "as in the paper." if groups[0] == [e_theta] else why_of(groups[0]))
    add("least_influential_tornado", f"{_names(groups[-1])}" + (tied if len(groups[-1]) > 1 else ""),
        ("as in the paper, tied with the others of the last group: " + why_of(groups[-1])) if pct in groups[-1]
        else why_of([groups[-1][0], pct]))
    add("best_discriminator_kde",
        f"{_names(first_group)}" + (" (tied for first: rank intervals overlap)" if len(first_group) > 1 else ""),
        "as in the paper." if first_group == [best] else why_of(first_group))
    paper_alike = list(finding("alike_kde").factors)
    both = [f for f in paper_alike if f in alike]
    add("alike_kde", _names(alike),
        "as in the paper." if len(both) == len(paper_alike) and set(alike) == set(paper_alike)
        else why_of([f for f in paper_alike if f not in alike] + [f for f in alike if f not in paper_alike]))
    paper_top = list(finding("top_three").factors)
    ours = ranking.loc[significant, "factor"].tolist()[:3]
    common = len(set(paper_top) & set(ours))
    add("top_three", _names(ours) + (f" (only {len(ours)} significant)" if len(ours) < 3 else ""),
        "as in the paper." if common == 3 else why_of([f for f in ours if f not in paper_top]
                                                     + [f for f in paper_top if f not in ours]))
    if not v.empty:
        if "paper" in v.index:
            r = v.loc["paper"]
            verdict = verdicts[finding("validation_paper_box").column]
            add("validation_paper_box",
                f"{r['good_ratio']:.1%} [{r['ci_low']:.1%}, {r['ci_high']:.1%}] of {int(r['runs'])} runs",
                f"the paper's {finding('validation_paper_box').paper} lies in the interval." if verdict == "yes" else
                "the paper's box holds e_theta and e_de near zero, where their standing offsets are small, but it "
                "leaves the other factors to Table 1; " + (paper_poor or "some flights stay beyond the margin.")
                + (f" It is above the population's good ratio, {population_good_ratio:.1%}: the box selects better "
                   "pilots, by less than in the paper." if verdict == "partly" else ""))
        for name, label in (("prim", "the PRIM box"), ("oblique", "the oblique region")):
            if name in v.index:
                r = v.loc[name]
                held = r["density_held_out"]
                ok = bool(r["claim_holds"]) if "claim_holds" in r.index else bool(np.isfinite(held) and r["ci_low"] <= held <= r["ci_high"])
                rows.append({"finding": f"validation of {label}: good ratio against its held-out density",
                             "paper": "(the paper validates one box)",
                             "hfsim": f"{r['good_ratio']:.1%} [{r['ci_low']:.1%}, {r['ci_high']:.1%}] against "
                                      f"{held:.1%} held out, {r['density_in_sample']:.1%} in sample",
                             "agrees": '<span class="agree">claim holds</span>' if ok
                             else '<span class="differ">claim not borne out</span>',
                             "why": html.escape("The held-out density is what the region claims for new pilots; "
                                                "the in-sample density is optimistic, as the region was fitted "
                                                "to those runs.")})
    return pd.DataFrame(rows)


def write_paper_report(out_dir: Path, report_dir: Path, settings, stages: dict) -> Path:
    """Build report_dir/index.html from the stage folders of out_dir."""
    report_dir.mkdir(parents=True, exist_ok=True)
    campaign_dir, analysis_dir = out_dir / "campaign", out_dir / "analysis"
    tornado_dir, validation_dir = out_dir / "tornado", out_dir / "validation"
    sensitivity_dir = out_dir / "sensitivity"
    manifest = read_manifest(campaign_dir)
    campaign_cfg = manifest.get("config", {})
    scenario = load_scenario(campaign_cfg.get("campaign", {}).get("scenario", "paper"))
    runs = read_runs(campaign_dir).to_pandas()
    knn = json.loads((analysis_dir / KNN_JSON).read_text())
    ranking = pd.read_csv(analysis_dir / RANKING_CSV)
    if "tied_with" in ranking:
        ranking["tied_with"] = ranking["tied_with"].fillna("")
    regions = pd.read_csv(analysis_dir / REGIONS_CSV) if (analysis_dir / REGIONS_CSV).is_file() else None
    tornado = pd.read_csv(tornado_dir / TORNADO_CSV)
    validations_csv = validation_dir / "report" / VALIDATIONS_CSV
    validations = pd.read_csv(validations_csv) if validations_csv.is_file() else None
    if validations is not None:
        validations.to_csv(report_dir / VALIDATIONS_CSV, index=False)  # DIR/report/validations.csv
    indices = pd.read_csv(sensitivity_dir / INDICES_CSV) if (sensitivity_dir / INDICES_CSV).is_file() else None
    features = pd.read_csv(analysis_dir / FEATURE_SCORES_CSV) if (analysis_dir / FEATURE_SCORES_CSV).is_file() else None
    fpm_m = float(json.loads((analysis_dir / REGION_PAPER_JSON).read_text()).get("fpm_m")
                  if (analysis_dir / REGION_PAPER_JSON).is_file() else np.nanmedian(runs["fpi_m"]))

    _trajectory_figure(campaign_dir, runs, fpm_m, scenario, report_dir / "fig2_trajectories.png")
    _fpi_histogram(runs, fpm_m, report_dir / "fpi_histogram.png")

    counts = runs["status"].value_counts().to_dict()
    why_departed = ", ".join(f"{n} {reason}" for reason, n in _departure_reasons(runs).items())
    paper = getattr(settings, "campaign", "paper") == "paper"
    what = ("A reproduction of Yang, Yin, Zhao, Huang and Fu (2014), <i>Human factors quantification via "
            "boundary identification of flight performance margin</i>, on the JSBSim F-16 with hfsim's pilot model."
            if paper else f"The study of the campaign config {html.escape(str(campaign_cfg.get('campaign', {}).get('name', '')))!r}"
            " (hfsim study): the stages of hfsim paper's reproduction of Yang et al. (2014) on its population, "
            "scenario, aircraft and pilot.")
    low_label, high_label = level_labels(study_tornado(getattr(settings, "campaign", "paper"),
                                                       getattr(settings, "tornado", "tornado"),
                                                       load_campaign(getattr(settings, "campaign", "paper"))))
    parts = ["<h1>hfsim: human factors quantification by the flight performance margin</h1>",
             f"<p>{what} Monte Carlo runs: {len(runs)} ({', '.join(f'{k} {v}' for k, v in sorted(counts.items()))}"
             + (f"; departures: {html.escape(why_departed)}" if why_departed else "")
             + f"); FPM = {fpm_m:.2f} m, the median FPI (good: FPI &le; FPM).</p>"]

    parts.append("<h2>1. Monte Carlo campaign: flights against the reference (Fig 2)</h2>")
    parts.append(_figure(report_dir, report_dir / "fig2_trajectories.png",
                         "Altitude of ten flights spread over the FPI distribution, and the reference trajectory."))
    parts.append(_figure(report_dir, report_dir / "fpi_histogram.png",
                         "Distribution of FPI (RMSE of altitude minus reference from B to D) and the FPM." if paper else
                         "Distribution of FPI (the scenario's flight performance index: its [performance] "
                         "formula and window) and the FPM."))

    parts.append("<h2>2. Sensitivity tornado (Table 2, Fig 3)</h2>" if paper else
                 "<h2>2. Sensitivity tornado (Fig 3)</h2>")
    parts.append(_figure(report_dir, tornado_dir / "tornado.png", f"FPI at each factor's {low_label} and {high_label} "
                         "point."))
    compact = pd.DataFrame({
        "rank": tornado["rank"],
        "factor": [html.escape(symbol(f)) for f in tornado["factor"]],
        f"low ({low_label})": [f"{v:g} {FACTORS[f].unit}" for f, v in zip(tornado["factor"], tornado["low_value"])],
        f"high ({high_label})": [f"{v:g} {FACTORS[f].unit}" for f, v in zip(tornado["factor"], tornado["high_value"])],
        **{label: [f"{v:.2f}" for v in tornado[col]] for label, col in (
            ("FPI at low [m]", "fpi_low_m"), ("FPI at baseline [m]", "fpi_baseline_m"),
            ("FPI at high [m]", "fpi_high_m"), ("swing [m]", "swing_m"))}})
    parts.append(_table(compact, numeric=NUMERIC_COLUMNS))
    parts.append(f"<p>Order, with swings {tie_rule_text(tornado)} tied: "
                 f"<b>{html.escape(format_order(tornado_groups(tornado)))}</b>. The full table is "
                 "<code>tornado/tornado.csv</code>.</p>")

    parts.append("<h2>3. Analysis: KDE ranking (Fig 4) and second opinions</h2>")
    parts.append(_figure(report_dir, analysis_dir / "fig4_kde.png",
                         "Kernel density of each factor for good and poor runs, in rank order; '=' marks ties."))
    parts.append(_table(_ranking_table(ranking, _permutations(analysis_dir)), numeric=NUMERIC_COLUMNS))
    parts.append("<p><b>score</b>: the bias-corrected distance (leave-one-out total variation for tv) with its 95 % "
                 "bootstrap interval; <b>p</b>: permutation p of the raw distance (its floor is 1/(n+1)); "
                 "<b>p (Holm)</b>: Holm's adjustment over the factors, which decides <b>significant</b>; factors "
                 "whose rank intervals overlap are tied, and their order is noise.</p>")
    parts.append(_second_opinions(ranking, tornado, indices, features))
    if indices is not None:
        parts.append(_figure(report_dir, sensitivity_dir / INDICES_PNG,
                             "Global sensitivity from the campaign's own runs (HDMR, departures by rank): first-order "
                             "S1 and total ST indices with 95 % intervals."))

    parts.append("<h2>4. k-NN boundary (Figs 5-7)</h2>")
    parts.append(f"<p>One k for every map: k = {knn.get('k')}, chosen by stratified {knn.get('cv_folds', 5)}-fold "
                 f"cross-validation on the top three factors ({_names(knn.get('factors', []))}), balanced accuracy "
                 f"{knn.get('cv_balanced_accuracy', float('nan')):.3f}. Each map is greyed where no run is near.</p>")
    parts.append(_figure(report_dir, analysis_dir / "fig5_top3.png",
                         "Good and poor runs in the space of the top three factors (Fig 5)."))
    figs = []
    for png, (a, b) in _maps_by_importance(analysis_dir, ranking):
        figs.append(_figure(report_dir, png, f"k-NN map of {symbol(a)} and {symbol(b)} (k = {knn.get('k')}): "
                                             "P(good) with its 0.5 boundary, and the regions drawn where they "
                                             "restrict this pair (Figs 6-7)."))
    parts.extend(figs)

    parts.append("<h2>5. Good regions: PRIM's box, the oblique band, the paper's box</h2>")
    if regions is not None and not regions.empty:
        parts.extend(_regions_html(_regions_table(regions), regions))
    parts.append("<p>coverage: share of the good runs inside; density: share of the runs inside that are good, on the "
                 "runs the region was fitted to (in sample) and by 5-fold cross-validation of the whole fit (held "
                 "out); mass: share of all runs inside. The PRIM box is the best coverage x density among PRIM's "
                 "boxes of density at least 0.9 (one default for analyze and paper). The oblique region is PRIM on "
                 "rotated coordinates of the top factors (PCA-PRIM): the good runs form a diagonal band in "
                 "(e_theta, e_de), because a positive pitch observation error and a positive (nose-down) elevator motor error both "
                 "pull the aircraft below the reference, while opposite signs cancel.</p>")
    parts.append(_figure(report_dir, analysis_dir / PRIM_TRAJECTORY_PNG, "PRIM peeling trajectory: coverage against density."))

    parts.append("<h2>6. Validation campaigns inside each region (Fig 8)</h2>")
    parts.append(_figure(report_dir, validation_dir / "report" / "fig8_validation.png",
                         "Good ratio of each region's validation campaign with its 95 % Wilson interval, beside "
                         "the region's densities in sample and held out."))
    if validations is not None:
        parts.extend(_regions_html(_validations_table(validations), validations))
        parts.append("<p>Each campaign draws new pilots from the Table 1 population restricted to the region (by "
                     "rejection) and is compared with what the region claims, never with the population; "
                     "p: two-sided exact binomial test against the held-out density. The paper's box has no "
                     "held-out claim (it was not fitted to these runs; the paper reports 98.8 % inside it): "
                     "\"-\". Also written as <code>report/validations.csv</code>.</p>")
    parts.append(_reliability_section(validation_dir, fpm_m))

    if getattr(settings, "campaign", "paper") == "paper":  # the paper's findings hold for its config only
        parts.append("<h2>8. Beside the paper</h2>")
        comparison = paper_comparison(tornado, ranking, validations, _poor_inside(validation_dir, "paper", fpm_m),
                                  good_ratio(runs["status"], runs["fpi_m"], fpm_m))
        parts.append(_table(comparison.rename(columns={"paper": "the paper", "agrees": "agrees?"})))
        parts.append(_robustness_link(out_dir, report_dir))


    parts.append(human_section(as_campaign(settings.campaign), report_dir, 9))

    parts.append("<h2>10. Settings, versions and stage times</h2>")
    times = pd.DataFrame([{"stage": s, "wall time [s]": f"{stages[s]['seconds']:.1f}"
                           if "seconds" in stages.get(s, {}) else "(this page, being written)"}
                          for s in STAGES if s in stages or s == "report"])
    parts.append(_table(times))
    versions = (manifest.get("sessions") or [{}])[-1].get("versions", {})
    parts.append(_table(pd.DataFrame([{"package": html.escape(k), "version": html.escape(str(v))}
                                      for k, v in versions.items()])))

    cfg = {"paper settings": settings.to_dict() if hasattr(settings, "to_dict") else settings.__dict__,
           "pilot model (effective)": settings_from_mapping(campaign_cfg.get("pilot")).to_dict(),
           "scenario": scenario.to_dict(),
           "campaign": campaign_cfg}
    parts.append("<details><summary>Settings: the study's, the pilot model's, the scenario's and the campaign's "
                 "(click to open)</summary>" + "".join(f"<h3>{html.escape(title)}</h3>" + _settings_table(values)
                                                     for title, values in cfg.items()) + "</details>")

    parts = _with_contents(parts)
    page = ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            "<meta name='viewport' content='width=device-width, initial-scale=1'>"
            f"<title>hfsim paper report</title><style>{_STYLE}</style></head><body>"
            + "\n".join(parts) + "</body></html>\n")
    index = report_dir / INDEX_HTML

    write_text_atomic(page, index)
    return index


NOT_APPLICABLE = "-"
"""What a table cell shows where a value does not apply (the paper's box has no held-out claim)."""

NUMERIC_COLUMNS = frozenset({
    "rank", "FPI at low [m]", "FPI at baseline [m]", "FPI at high [m]", "swing [m]", "score [1]", "95 % interval",
    "p", "p (Holm)", "rank interval", "coverage [1]", "density in sample [1]", "density held out [1]",
    "held out, 95 % interval", "mass [1]", "runs inside", "runs", "good", "good ratio", "95 % Wilson interval",
    "p vs held out", "wall time [s]"}) | {f"{level} ({label})" for level, label in (
    ("low", "-20 %"), ("high", "+20 %"), ("low", "25 % quantile"), ("high", "75 % quantile"))}
"""The report's columns of formatted numbers (right-aligned)."""


def _no_claim(region: str) -> bool:
    """True for a region without a held-out claim: the paper's box, which was not fitted to the runs."""
    return region == "paper"


def _ranking_table(ranking: pd.DataFrame, n_permutations: int) -> pd.DataFrame:
    """The KDE ranking with human headers: scores to 0.001, p-values to two significant digits."""
    r = ranking.sort_values("rank")
    out = {"rank": [str(v) for v in r["rank"]], "factor": [html.escape(symbol(f)) for f in r["factor"]],
           "score [1]": [f"{v:+.3f}" for v in r["score"]],
           "95 % interval": [f"[{a:+.3f}, {b:+.3f}]" for a, b in zip(r["score_low"], r["score_high"])],
           "p": [format_p_value(float(v), n_permutations) for v in r["p_value"]]}
    if "p_adjusted" in r:
        out["p (Holm)"] = [f"{v:.2g}" for v in r["p_adjusted"]]
    out["significant"] = ["yes" if bool(v) else "no" for v in r["significant"]]
    if "rank_low" in r:
        out["rank interval"] = [f"{a}-{b}" for a, b in zip(r["rank_low"], r["rank_high"])]
    if "tied_with" in r:
        out["tied with"] = [html.escape(", ".join(symbol(t) for t in str(v).split(";") if t)) or "none"
                            for v in r["tied_with"].fillna("")]
    return pd.DataFrame(out)


def _regions_table(regions: pd.DataFrame) -> pd.DataFrame:
    """The good regions with human headers: shares to 0.001; "-" for a held-out density that does
    not apply."""
    held = [NOT_APPLICABLE if _no_claim(n) else f"{d:.3f}" for n, d in zip(regions["region"], regions["density_held_out"])]
    ci = [NOT_APPLICABLE if _no_claim(n) or not np.isfinite(a) else f"[{a:.3f}, {b:.3f}]"
          for n, a, b in zip(regions["region"], regions["held_out_ci_low"], regions["held_out_ci_high"])]
    return pd.DataFrame({"region": [html.escape(str(v)) for v in regions["region"]],
                         "method": [html.escape(str(v)) for v in regions["method"]],
                         "coverage [1]": [f"{v:.3f}" for v in regions["coverage"]],
                         "density in sample [1]": [f"{v:.3f}" for v in regions["density_in_sample"]],
                         "density held out [1]": held, "held out, 95 % interval": ci,
                         "mass [1]": [f"{v:.3f}" for v in regions["mass"]],
                         "runs inside": [str(int(v)) for v in regions["n_inside"]]})


def _validations_table(validations: pd.DataFrame) -> pd.DataFrame:
    """The validation campaigns with human headers: ratios in % to 0.1, densities to 0.001, p to two
    significant digits; "-" where the region has no held-out claim."""
    v = validations
    none = [_no_claim(n) for n in v["region"]]
    return pd.DataFrame({
        "region": [html.escape(str(n)) for n in v["region"]], "runs": [str(int(n)) for n in v["runs"]],
        "good": [str(int(n)) for n in v["good"]], "good ratio": [f"{x:.1%}" for x in v["good_ratio"]],
        "95 % Wilson interval": [f"[{a:.1%}, {b:.1%}]" for a, b in zip(v["ci_low"], v["ci_high"])],
        "density in sample [1]": [f"{x:.3f}" for x in v["density_in_sample"]],
        "density held out [1]": [NOT_APPLICABLE if n else f"{x:.3f}" for n, x in zip(none, v["density_held_out"])],
        "coverage [1]": [f"{x:.3f}" for x in v["coverage"]],
        "p vs held out": [NOT_APPLICABLE if n or not np.isfinite(x) else f"{x:.2g}"
                          for n, x in zip(none, v["p_value_held_out"])]})


def _maps_by_importance(analysis_dir: Path, ranking: pd.DataFrame) -> list[tuple[Path, tuple[str, str]]]:
    """The k-NN maps of the analysis, the pair of the best-ranked factors first (by the sum of the
    two ranks, then the better of them)."""
    rank = dict(zip(ranking["factor"], ranking["rank"]))
    maps = []
    for png in analysis_dir.glob("fig6_knn_*.png"):
        a, b = png.stem[len("fig6_knn_"):].split("__")
        maps.append((png, (a, b)))
    worst = len(rank) + 1
    return sorted(maps, key=lambda m: (rank.get(m[1][0], worst) + rank.get(m[1][1], worst),
                                       min(rank.get(m[1][0], worst), rank.get(m[1][1], worst)), m[0].name))


def _flat(values: object, prefix: str = "") -> list[tuple[str, str]]:
    """Nested settings as (dotted key, text) rows: lists joined by commas."""
    if isinstance(values, dict):
        return [row for k, v in values.items() for row in _flat(v, f"{prefix}.{k}" if prefix else str(k))]
    if isinstance(values, (list, tuple)):
        if all(not isinstance(v, (dict, list, tuple)) for v in values):
            return [(prefix, ", ".join(str(v) for v in values))]
        return [row for i, v in enumerate(values) for row in _flat(v, f"{prefix}[{i}]")]
    return [(prefix, "-" if values is None else str(values))]


def _settings_table(values: object) -> str:
    rows = _flat(values)
    return ("<table><thead><tr><th>setting</th><th>value</th></tr></thead><tbody>"
            + "".join(f"<tr><td><code>{html.escape(k)}</code></td><td>{html.escape(v)}</td></tr>" for k, v in rows)
            + "</tbody></table>")


def _with_contents(parts: list[str]) -> list[str]:
    """The page's parts with an id on each numbered section heading, numbered in order, and a
    table of contents after the introduction."""
    items, out = [], []
    for part in parts:
        m = re.match(r"<h2>(\d+)\. (.*?)</h2>", part)
        if m:  # numbered in order of appearance: a study without the paper's section has no gap
            number = len(items) + 1
            items.append(f'<li><a href="#s{number}">{m.group(2)}</a></li>')
            part = f'<h2 id="s{number}">{number}. {m.group(2)}</h2>' + part[m.end():]
        out.append(part)
    return out[:2] + ['<nav class="toc"><b>Contents</b><ol>' + "".join(items) + "</ol></nav>"] + out[2:]


_DEPARTURES = (("load factor", "past the structural load-factor limits"), ("alpha", "with alpha out of the "
                "aerodynamic tables"), ("|pitch|", "past the pitch limit"), ("|roll|", "past the roll limit"),
               ("altitude", "below the altitude floor"), ("JSBSim", "where JSBSim stopped"))


def _permutations(analysis_dir: Path) -> int:
    """The number of permutations the ranking used (read from its summary; 2000 by default)."""
    text = (analysis_dir / SUMMARY_MD).read_text() if (analysis_dir / SUMMARY_MD).is_file() else ""
    m = re.search(r"\((\d+) permutations", text)
    return int(m.group(1)) if m else 2000


def _departure_reasons(runs: pd.DataFrame) -> dict[str, int]:
    """Departed runs counted by the kind of their reason."""
    out: dict[str, int] = {}
    for reason in runs.loc[runs["status"] == "departed", "error"].fillna(""):
        kind = next((text for prefix, text in _DEPARTURES if reason.startswith(prefix)), "for another reason")
        out[kind] = out.get(kind, 0) + 1
    return out


def _poor_inside(validation_dir: Path, region_name: str, fpm_m: float) -> str:
    """What sets the poor flights of a region's validation campaign apart: the free factor whose
    means differ most between its good and poor flights (in standard deviations)."""
    folder = validation_dir / region_name
    if not (folder / MANIFEST_NAME).is_file():
        return ""
    runs = read_runs(folder).to_pandas()
    runs = runs[runs["status"] != "failed"]
    good = (runs["status"] == "ok") & (runs["fpi_m"] <= fpm_m)
    poor = runs[~good]
    if poor.empty or good.sum() < 2:
        return ""
    best, gap = None, 0.0
    for name in FACTORS:
        sd = runs[name].std()
        if sd > 0:
            d = abs(poor[name].mean() - runs.loc[good, name].mean()) / sd
            if d > gap:
                best, gap = name, d
    n_dep = int((poor["status"] == "departed").sum())
    f = FACTORS[best]
    return (f"measured: {len(poor)} of {len(runs)} flights are poor ({n_dep} departed); what sets them apart most is "
            f"{f.symbol}, free in the box ({poor[best].mean():.3g} {f.unit} on average against "
            f"{runs.loc[good, best].mean():.3g} {f.unit} for the good ones, {gap:.1f} standard deviations).")


def second_opinions(ranking: pd.DataFrame, tornado: pd.DataFrame, indices, features) -> list[tuple[str, list[str]]]:
    """The KDE's top three beside the tornado's, the given-data sensitivity's and the extra trees':
    (method, its top three factors) in that order."""
    kde = ranking.sort_values("rank")
    kde = kde.loc[kde["significant"].astype(bool), "factor"].tolist()[:3]
    torn = [f for g in tornado_groups(tornado) for f in g][:3]
    rows = [("KDE ranking (significant after Holm)", kde), ("tornado (largest swings)", torn)]
    if indices is not None:
        main = indices[indices["index"] == "ST"] if (indices["index"] == "ST").any() else indices[indices["index"] == "S1"]
        gsa = main.sort_values("value", ascending=False)["factor"].tolist()[:3]
        rows.append((f"global sensitivity from the runs ({html.escape(str(indices['method'].iloc[0]))}, "
                     f"{html.escape(str(main['index'].iloc[0]))})", gsa))
    if features is not None:
        rows.append(("extra-trees feature scores", features.sort_values("rank")["factor"].tolist()[:3]))
    return rows


def _second_opinions(ranking: pd.DataFrame, tornado: pd.DataFrame, indices, features) -> str:
    """The table of `second_opinions` and a sentence on where they agree."""
    rows = second_opinions(ranking, tornado, indices, features)
    kde, torn = rows[0][1], rows[1][1]
    frame = pd.DataFrame([{"method": m, "top three": _names(t)} for m, t in rows])
    sets = [set(t) for _, t in rows if t]
    common = set.intersection(*sets) if sets else set()
    if sets and all(s == sets[0] for s in sets):
        sentence = "All agree on the top three."
    else:
        agreed = [f for f in dict.fromkeys(kde + torn) if f in common][:3]  # each factor once, in rank order
        sentence = (f"They agree on {_names(agreed) or 'no factor'}; "
                    "the tornado measures the FPI's response to a factor at its baseline point, the others how "
                    "the factor separates good from poor pilots over the whole population, so a factor that "
                    "matters only in combination (the e_theta x e_de band) or only far from the baseline ranks "
                    "differently.")
    return _table(frame) + f"<p>{html.escape(sentence)}</p>"


def tail_probability(validation_dir: Path, fpm_m: float, regions=("oblique", "prim")) -> dict | None:
    """P(FPI > 2 FPM or departed) for pilots inside the first validated region of `regions`, counted
    on its validation campaign (new pilots drawn from the population inside the region), with a
    95 % Wilson interval; None where no such campaign was flown."""
    for name in regions:
        folder = validation_dir / name
        if not (folder / MANIFEST_NAME).is_file():
            continue
        runs = read_runs(folder, columns=["status", "fpi_m"]).to_pandas()
        runs = runs[runs["status"] != "failed"]
        bad = (runs["status"] == "departed") | (runs["fpi_m"] > 2 * fpm_m)
        k, n = int(bad.sum()), int(len(runs))
        lo, hi = wilson_interval(k, n)
        return {"region": name, "threshold_m": 2 * fpm_m, "failures": k, "departed": int((runs["status"] == "departed").sum()),
                "runs": n, "p": k / n if n else float("nan"), "ci_low": lo, "ci_high": hi}
    return None


def _reliability_section(validation_dir: Path, fpm_m: float) -> str:
    """The tail of the validated region: how often a pilot inside it flies far beyond the margin."""
    t = tail_probability(validation_dir, fpm_m)
    if t is None:
        return ""
    return ("<h2>7. The tail inside the validated region</h2>"
            f"<p>P(FPI &gt; 2 FPM = {t['threshold_m']:.1f} m, or departed) for pilots drawn from the "
            f"{html.escape(t['region'])} region: <b>{t['p']:.2%}</b> [{t['ci_low']:.2%}, {t['ci_high']:.2%}] "
            f"(95 % Wilson), {t['failures']} of {t['runs']} validation flights ({t['departed']} departed). "
            "Counted on the region's own validation campaign, so it costs no flight; for probabilities far "
            "below 1/runs use <code>hfsim reliability run paper --fpm M --region "
            "analysis/region_oblique.json</code> (subset simulation).</p>")


def _robustness_link(out_dir: Path, report_dir: Path) -> str:
    """A link to the robustness study's page where it was run beside this study."""
    page = out_dir / "robustness" / "report" / INDEX_HTML
    if page.is_file():
        return ('<p>Which of these findings hold across the paper\'s ambiguous readings (the climb, the integral, '
                'the errors as noise, the gains, the time step): see the <a href="../robustness/report/index.html">'
                "robustness study</a>.</p>")
    return ("<p>Which of these findings hold across the paper's ambiguous readings (the climb's size, true "
            "integrals, errors as noise, gains, the time step) is the robustness study's question: "
            f"<code>hfsim robustness --out {html.escape(str(out_dir / 'robustness'))}</code>.</p>")


# --- the golden of the report's numbers ---------------------------------------------------------

def _cell(text: str) -> object:
    """A CSV cell as written: an int, a float (exactly the written decimal), None when empty, or
    the text itself."""
    if text == "":
        return None
    for kind in (int, float):
        try:
            value = kind(text)
        except ValueError:
            continue
        return value if kind is int or math.isfinite(value) else str(value)
    return text


def _csv_rows(path: Path) -> list[dict[str, object]] | None:
    if not path.is_file():
        return None
    with open(path, newline="", encoding="utf-8") as fh:
        return [{k: _cell(v) for k, v in row.items()} for row in csv.DictReader(fh)]


def _json_or_none(path: Path) -> object:
    return json.loads(path.read_text()) if path.is_file() else None


def _finite(value: object) -> object:
    """Numbers as JSON keeps them exactly: numpy scalars as Python ones, NaN and infinities as text."""
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else str(value)
    if isinstance(value, (np.integer, np.bool_)):
        return value.item()
    if isinstance(value, dict):
        return {str(k): _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def _text(cell: str) -> str:
    """A report cell without its HTML markup."""
    return html.unescape(re.sub(r"<[^>]+>", "", str(cell)))


GOLDEN_SECTIONS = ("campaign", "tornado", "ranking", "feature_scores", "second_opinions", "knn", "regions",
                   "region_files", "sensitivity", "validations", "tail", "comparison")
"""The sections of `golden_numbers`, always present (None where a stage made no such file)."""


def golden_numbers(out_dir: str | Path) -> dict[str, object]:
    """Every number the report of `hfsim paper --out out_dir` shows (tables, verdicts, intervals),
    read from the files its stages wrote, as one JSON-ready dict: CSV cells exactly as written,
    JSON files as stored. Clock readings (stage times, wall times) and versions are left out.
    ``tests/golden/paper.json`` holds it for the defaults (``tests/test_paper_golden.py``)."""
    out = Path(out_dir)
    campaign_dir, analysis_dir = out / "campaign", out / "analysis"
    validation_dir, sensitivity_dir = out / "validation", out / "sensitivity"
    runs = read_runs(campaign_dir, columns=["status", "error", "fpi_m"]).to_pandas()
    paper_region = _json_or_none(analysis_dir / REGION_PAPER_JSON)
    fpm_m = float(paper_region["fpm_m"] if paper_region else np.nanmedian(runs["fpi_m"]))
    tornado = pd.read_csv(out / "tornado" / TORNADO_CSV)
    ranking = pd.read_csv(analysis_dir / RANKING_CSV)
    indices_csv, features_csv = sensitivity_dir / INDICES_CSV, analysis_dir / FEATURE_SCORES_CSV
    validations_csv = validation_dir / "report" / VALIDATIONS_CSV
    indices = pd.read_csv(indices_csv) if indices_csv.is_file() else None
    features = pd.read_csv(features_csv) if features_csv.is_file() else None
    validations = pd.read_csv(validations_csv) if validations_csv.is_file() else None
    comparison = paper_comparison(tornado, ranking, validations, _poor_inside(validation_dir, "paper", fpm_m),
                                  good_ratio(runs["status"], runs["fpi_m"], fpm_m))
    numbers = {
        "campaign": {"runs": len(runs), "status_counts": dict(sorted(runs["status"].value_counts().items())),
                     "departure_reasons": _departure_reasons(runs), "fpm_m": fpm_m},
        "tornado": {"rows": _csv_rows(out / "tornado" / TORNADO_CSV),
                    "order": format_order(tornado_groups(tornado))},
        "ranking": _csv_rows(analysis_dir / RANKING_CSV),
        "feature_scores": _csv_rows(features_csv),
        "second_opinions": [{"method": _text(m), "top_three": t}
                            for m, t in second_opinions(ranking, tornado, indices, features)],
        "knn": _json_or_none(analysis_dir / KNN_JSON),
        "regions": _csv_rows(analysis_dir / REGIONS_CSV),
        "region_files": {name: _json_or_none(analysis_dir / file) for name, file in
                         (("prim", BOX_JSON), ("oblique", REGION_OBLIQUE_JSON), ("paper", REGION_PAPER_JSON))},
        "sensitivity": _csv_rows(indices_csv),
        "validations": _csv_rows(validations_csv),
        "tail": tail_probability(validation_dir, fpm_m),
        "comparison": [{"finding": r["finding"], "paper": _text(r["paper"]), "hfsim": _text(r["hfsim"]),
                        "agrees": _text(r["agrees"])} for r in comparison.to_dict("records")],
    }
    return _finite(numbers)
