"""The findings of one study folder, as one row of ``findings.csv``, and the paper's findings.

A study folder is laid out as `hfsim paper`'s: ``campaign/`` (the Monte Carlo dataset),
``tornado/tornado.csv``, ``analysis/`` (``ranking.csv``, the region files), and
``validation/report/validations.csv``. :func:`findings_row` reads those files (and computes the
from-data sensitivity indices of the campaign) and returns the row; `hfsim paper`'s report calls
the same function, so that the default variant's row and the paper's are equal by construction.

The columns (:data:`FINDINGS_COLUMNS`):

* ``variant``; ``departed_fraction``: departed runs of the campaign over its runs that did not
  fail. [1]
* ``kde_top3``: the KDE ranking's top three, adjusted: by the bias-corrected ``score``, only the
  factors significant after Holm's adjustment, in rank order; two factors whose rank intervals
  overlap (``tie_group``) are joined by ``=``, and a factor tied with the third is shown too.
  ``none`` when no factor is significant.
* ``tornado_order``: the tornado's factors by swing, largest first, tied (``=``) by the one tie
  rule of :func:`hfsim.studies.findings.tornado_groups` (within max(1 m, the 95 % half-width of
  either swing); 1 m with bias errors). A swing that could not be measured (a
  point whose every flight departed) comes first, marked ``(departed)``.
* ``gsa_top3``: the three largest from-data indices (HDMR's ST with departed runs by their rank,
  :func:`hfsim.studies.gsa.indices_from_data`; RBD-FAST's S1 below 300 usable runs; ``n/a``
  below 100), method in ``gsa_method``: read from the folder's ``sensitivity/indices.json``
  where it has one (:func:`sensitivity_indices` wrote it), else computed so.
* ``good_ratio_oblique``, ``good_ratio_paper``: the good ratio of the validation campaign inside
  the oblique region and inside the paper's box (NaN where the region was not found). [1]
* ``agrees_<finding>``: ``yes``, ``partly`` or ``no``, one per finding of the paper
  (:data:`hfsim.studies.findings.FINDINGS`, the paper's findings with their rules: the one table
  that `hfsim paper`'s comparison reads too).
* then ``runs``, ``fpm_m``, ``gsa_method``, ``good_ratio_population`` (the campaign's good ratio
  at its FPM), ``good_ratio_paper_ci_low`` and ``_ci_high`` (its Wilson 95 % interval);
  ``not_judged``: why the runs could not be labelled good and poor (empty when they could).

A campaign whose runs cannot be labelled (more of them departed than the poor fraction) has no
analysis: its folder's ``analysis/not_judged.json`` holds the reason, and the findings that need
good and poor runs (the KDE ones, the top three, the paper's box) are ``n/a``; its tornado and
from-data findings are judged as usual.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ...dataset import read_runs
from ...errors import DatasetError, HfsimError
from ...factors import FACTORS, FACTOR_NAMES
from ...files import (
    BOX_JSON,
    RANKING_CSV,
    REGION_OBLIQUE_JSON,
    REGION_PAPER_JSON,
    TORNADO_CSV,
    VALIDATIONS_CSV,
)
from ..findings import (FINDINGS, TIE_M, agreements, format_order, good_ratio, good_runs, kde_groups, symbol,
                        tornado_groups)
from ..gsa.study import indices_from_data

__all__ = [
    "FINDINGS_COLUMNS",
    "VERDICTS",
    "StudyFindings",
    "across_variants",
    "beside_the_paper",
    "compare_runs",
    "findings_row",
    "paired_fpis",
    "sensitivity_indices",
    "study_findings",
]

log = logging.getLogger(__name__)

VERDICTS = ("yes", "partly", "no", "n/a")
"""A finding's verdicts; ``n/a``: the study cannot judge it (the tornado's baseline flight
departed, so no swing is measured)."""
NO_TORNADO = "n/a (the tornado's baseline flight departed)"
NOT_JUDGED_JSON = "not_judged.json"
"""In a study folder's ``analysis/`` in place of the analysis: why its runs were not labelled."""
LABELLED = ("best_discriminator_kde", "alike_kde", "top_three", "validation_paper_box")
"""The findings that need the runs labelled good and poor: n/a when they cannot be."""
GSA_MIN_HDMR, GSA_MIN_ANY = 300, 100
"""Usable runs for HDMR, and for RBD-FAST below it (no indices below)."""


FINDINGS_COLUMNS = (
    ["variant", "departed_fraction", "kde_top3", "tornado_order", "gsa_top3", "good_ratio_oblique",
     "good_ratio_paper"] + [f.column for f in FINDINGS]
    + ["runs", "fpm_m", "gsa_method", "good_ratio_population", "good_ratio_paper_ci_low", "good_ratio_paper_ci_high",
       "not_judged"]
)
"""The columns of ``findings.csv``, in order."""

@dataclass(frozen=True)
class StudyFindings:
    """The findings of one study folder: the row of ``findings.csv`` and the factors' ranks."""

    row: dict
    ranks: object
    """A frame: variant, method (``tornado``, ``kde``, ``gsa``), factor, rank, value, significant."""

    def to_frame(self):
        return pd.DataFrame([self.row], columns=FINDINGS_COLUMNS)


def _not_judged(analysis_dir: Path) -> str:
    """Why the analysis of a study folder labelled no run ("" when it did)."""
    path = analysis_dir / NOT_JUDGED_JSON
    return str(json.loads(path.read_text())["reason"]) if path.is_file() else ""


def _fpm_of(analysis_dir: Path) -> float:
    if _not_judged(analysis_dir):
        return math.nan
    for name in (REGION_PAPER_JSON, BOX_JSON, REGION_OBLIQUE_JSON):
        path = analysis_dir / name
        if path.is_file():
            fpm = json.loads(path.read_text()).get("fpm_m")
            if fpm is not None:
                return float(fpm)
    raise DatasetError(f"{str(analysis_dir)!r} holds no region file with the FPM (region_paper.json); "
                       "run the analysis stage again")


def _read_csv(path: Path, what: str):
    if not path.is_file():
        raise DatasetError(f"{str(path)!r} does not exist: the {what} stage of {str(path.parent.parent)!r} "
                           "has not finished")
    return pd.read_csv(path)


def sensitivity_indices(campaign_dir: str | Path, *, seed: int = 0):
    """The campaign's from-data sensitivity indices: HDMR (departed runs by their rank) with at
    least 300 usable runs, RBD-FAST with at least 100, else None. The rule of the ``sensitivity``
    stage of a study folder. Raises what :func:`hfsim.studies.gsa.indices_from_data` raises."""
    status = read_runs(campaign_dir, columns=["status"]).column("status").to_pylist()
    usable = sum(s in ("ok", "departed") for s in status)
    method = "hdmr" if usable >= GSA_MIN_HDMR else "rbd-fast" if usable >= GSA_MIN_ANY else None
    return None if method is None else indices_from_data(campaign_dir, method, seed=seed, departed="rank")


def _gsa(folder: Path, seed: int) -> tuple[str, tuple[str, ...], dict[str, float]]:
    """(method, ranked factors, main index by factor) from the folder's ``sensitivity/`` stage,
    or computed from its campaign where the folder has none."""
    stored = folder / "sensitivity" / "indices.json"
    if stored.is_file():
        data = json.loads(stored.read_text())
        rows = data.get("indices") or []
        values = {r["factor"]: float(r["value"]) for r in rows
                  if r.get("index") == data.get("main_index") and r.get("factor") in FACTORS and r.get("value") is not None}
        return str(data["method"]), tuple(data["ranked_factors"]), values
    try:
        result = sensitivity_indices(folder / "campaign", seed=seed)
    except (HfsimError, ValueError, ArithmeticError) as exc:  # a degenerate sample (SALib's numerics
        # included, numpy.linalg.LinAlgError is a ValueError): the row says n/a, the log why
        log.warning("no from-data indices of %s: %s", folder, exc)
        return "n/a", (), {}
    if result is None:
        return "n/a", (), {}
    return result.method, tuple(result.ranked_factors), result.values()


def study_findings(study_dir: str | Path, *, variant: str = "default", tie_m: float = TIE_M,
                   gsa_seed: int = 0) -> StudyFindings:
    """The findings of the study folder `study_dir` (laid out as `hfsim paper`'s), named
    `variant`: its row of ``findings.csv`` and its factors' ranks by each method."""

    folder = Path(study_dir)
    campaign_dir, analysis_dir = folder / "campaign", folder / "analysis"
    runs = read_runs(campaign_dir).to_pandas()
    tornado = _read_csv(folder / "tornado" / TORNADO_CSV, "tornado")
    not_judged = _not_judged(analysis_dir)
    ranking = (pd.DataFrame(columns=["factor", "rank", "score", "significant", "tie_group"]) if not_judged
               else _read_csv(analysis_dir / RANKING_CSV, "analysis"))
    fpm_m = _fpm_of(analysis_dir)
    validation_csv = folder / "validation" / "report" / VALIDATIONS_CSV
    validations = pd.read_csv(validation_csv) if validation_csv.is_file() else pd.DataFrame(columns=["region"])

    status = runs["status"].to_numpy(object)
    usable = status != "failed"
    n_usable = int(usable.sum())
    departed = int((status == "departed").sum())
    population = good_ratio(status, runs["fpi_m"].to_numpy(float), fpm_m) if not not_judged else math.nan

    def region(name: str, column: str) -> float:
        hit = validations[validations["region"] == name]
        return float(hit[column].iloc[0]) if len(hit) else math.nan

    # a tornado whose baseline flight departed measures no swing: its findings are n/a
    baseline_ok = bool(len(tornado)) and bool(np.isfinite(tornado["fpi_baseline_m"].to_numpy(float)).all())
    tgroups = tornado_groups(tornado, tie_m) if baseline_ok else None
    kgroups = kde_groups(ranking)
    significant = set(ranking.loc[ranking["significant"].astype(str).str.lower().isin(("true", "1")), "factor"])
    method, gsa_ranked, gsa_values = _gsa(folder, gsa_seed)
    paper = {"ratio": region("paper", "good_ratio"), "low": region("paper", "ci_low"),
             "high": region("paper", "ci_high"), "population": population}
    lost = {str(f): " (departed)" for f in tornado.loc[tornado["swing_m"].isna(), "factor"]}
    verdicts = agreements(tgroups, kgroups, significant, paper)
    if not_judged:
        verdicts.update({f"agrees_{k}": "n/a" for k in LABELLED})
    row = {
        "variant": variant,
        "departed_fraction": departed / n_usable if n_usable else math.nan,
        "kde_top3": format_order(kgroups) if not not_judged else "n/a",
        "tornado_order": format_order(tgroups, marks=lost) if tgroups is not None else NO_TORNADO,
        "gsa_top3": " > ".join(symbol(f) for f in gsa_ranked[:3]) or "n/a",
        "good_ratio_oblique": region("oblique", "good_ratio"),
        "good_ratio_paper": paper["ratio"],
        **verdicts,
        "runs": len(runs),
        "fpm_m": fpm_m,
        "gsa_method": method,
        "good_ratio_population": population,
        "good_ratio_paper_ci_low": paper["low"],
        "good_ratio_paper_ci_high": paper["high"],
        "not_judged": not_judged,
    }
    ranks = []
    for position, group in enumerate(tgroups or []):
        shared = 1 + sum(len(g) for g in tgroups[:position])  # a tied group shares its best rank
        for f in group:
            swing = float(tornado.loc[tornado["factor"] == f, "swing_m"].iloc[0])
            ranks.append({"variant": variant, "method": "tornado", "factor": f, "rank": shared,
                          "value": abs(swing), "significant": True})
    for r in ranking.sort_values("rank").itertuples():
        ranks.append({"variant": variant, "method": "kde", "factor": str(r.factor), "rank": int(r.rank),
                      "value": float(r.score), "significant": str(r.significant).lower() in ("true", "1")})
    for i, f in enumerate(gsa_ranked, start=1):
        ranks.append({"variant": variant, "method": "gsa", "factor": f, "rank": i, "value": gsa_values.get(f, math.nan),
                      "significant": True})
    return StudyFindings(row, pd.DataFrame(ranks, columns=["variant", "method", "factor", "rank", "value", "significant"]))


def findings_row(study_dir: str | Path, *, variant: str = "default", tie_m: float = TIE_M, gsa_seed: int = 0) -> dict:
    """The row of ``findings.csv`` of the study folder `study_dir` (laid out as `hfsim paper`'s:
    campaign/, tornado/, analysis/, validation/), as a dict of :data:`FINDINGS_COLUMNS`.

    `tie_m` is the tornado's tie tolerance [m]; `gsa_seed` seeds the bootstrap of the from-data
    indices. Reads the folder and never writes it.
    """
    return study_findings(study_dir, variant=variant, tie_m=tie_m, gsa_seed=gsa_seed).row


# --- across variants ------------------------------------------------------------------------------


def across_variants(findings, *, reference: str | None = None, checks: Sequence[str] = ()):
    """One row per finding of the paper: how the readings (the variants of `findings`, the frame
    of ``findings.csv``, less the numerical `checks`) judge it.

    Columns: ``finding``, ``title``, ``paper``, ``reference`` (the verdict of the `reference`
    variant, by default ``default`` or the first), ``yes``, ``partly``, ``no``, ``n/a`` (counts),
    ``readings`` (those that judge the finding: not n/a), ``robustness`` and ``differ`` (the
    variants whose verdict is not the reference's nor n/a, ``name (verdict)``). A finding is
    ``robust`` when every reading that judges it gives the reference's verdict, ``mostly robust``
    when at least two thirds of them do, else ``depends on the reading``.
    """
    readings = findings[~findings["variant"].isin(list(checks))]
    if reference is None:
        reference = "default" if (readings["variant"] == "default").any() else str(readings["variant"].iloc[0])
    ref = readings[readings["variant"] == reference]
    rows = []
    for f in FINDINGS:
        verdicts = readings[f.column].astype(str)
        mine = str(ref[f.column].iloc[0]) if len(ref) else "n/a"
        judged = verdicts[verdicts != "n/a"]
        same = int((judged == mine).sum())
        n = len(judged)
        kind = ("robust" if same == n else "mostly robust" if 3 * same >= 2 * n else "depends on the reading")
        differ = [f"{v} ({x})" for v, x in zip(readings["variant"], verdicts) if x not in (mine, "n/a")]
        rows.append({"finding": f.key, "title": f.title, "paper": f.paper, "reference": mine,
                     **{k: int((verdicts == k).sum()) for k in VERDICTS}, "readings": n, "robustness": kind,
                     "differ": ", ".join(differ)})
    return pd.DataFrame(rows)


def beside_the_paper(row: dict, across=None, why: dict | None = None):
    """The "Beside the paper" table of a study's row (:func:`findings_row`): finding, paper,
    hfsim, agrees, and, given `across` (:func:`across_variants` of a robustness study, the frame
    of its ``across.csv``), the verdicts across the readings; given `why` (finding key -> text),
    a ``why`` column."""
    shown = {
        "most_influential_tornado": row["tornado_order"], "least_influential_tornado": row["tornado_order"],
        "best_discriminator_kde": row["kde_top3"], "alike_kde": _alike_text(row), "top_three": row["kde_top3"],
        "validation_paper_box": (f"{row['good_ratio_paper']:.1%} [{row['good_ratio_paper_ci_low']:.1%}, "
                                 f"{row['good_ratio_paper_ci_high']:.1%}], population {row['good_ratio_population']:.1%}"
                                 if isinstance(row.get("good_ratio_paper"), float) and math.isfinite(row["good_ratio_paper"])
                                 else "no validation inside the paper's box"),
    }
    rows = []
    for f in FINDINGS:
        item = {"finding": f.title, "paper": f.paper, "hfsim": shown[f.key], "agrees": row[f.column]}
        if across is not None:
            a = across.set_index("finding").loc[f.key]
            item["across readings"] = (f"yes {a['yes']}, partly {a['partly']}, no {a['no']} of {a['readings']}"
                                       + (f" (n/a in {a['n/a']})" if a["n/a"] else "") + f": {a['robustness']}")
        if why is not None:
            item["why"] = why.get(f.key, "")
        rows.append(item)
    return pd.DataFrame(rows)


def _alike_text(row: dict) -> str:
    return f"significant: {row['kde_top3']}" if row["kde_top3"] != "none" else "nothing significant"


# --- a numerical check ----------------------------------------------------------------------------


def compare_runs(check_dir: str | Path, reference_dir: str | Path) -> dict:
    """FPI differences between two study folders flown on the same pilots (the same campaign
    design: the same factors and seeds, run by run), e.g. dt 1/60 s against 1/120 s.

    Returns plain data: ``runs`` compared, ``median_abs_dfpi_m``, ``p95_abs_dfpi_m``,
    ``max_abs_dfpi_m`` over the runs ok in both [m], ``median_rel_dfpi`` (over the reference's
    FPI) [1], ``status_changed`` (ok <-> departed), ``class_changed`` (good <-> poor, each at its
    own FPM), ``class_changed_at_reference_fpm``, both FPMs [m], ``tornado_max_abs_dfpi_m`` (over
    the 13 points) [m] and ``tornado_same_ranking``.
    """
    a_dir, b_dir = Path(check_dir), Path(reference_dir)
    pairs = paired_fpis(a_dir, b_dir)
    fa, fb = pairs["fpi_m"].to_numpy(float), pairs["reference_fpi_m"].to_numpy(float)
    sa, sb = pairs["status"].to_numpy(object), pairs["reference_status"].to_numpy(object)
    both = (sa == "ok") & (sb == "ok")
    d = np.abs(fa[both] - fb[both])
    fpm_a, fpm_b = _fpm_of(a_dir / "analysis"), _fpm_of(b_dir / "analysis")

    usable = (sa != "failed") & (sb != "failed")
    ta = _read_csv(a_dir / "tornado" / TORNADO_CSV, "tornado").set_index("factor")
    tb = _read_csv(b_dir / "tornado" / TORNADO_CSV, "tornado").set_index("factor")
    cols_t = ["fpi_low_m", "fpi_baseline_m", "fpi_high_m"]
    dt = np.abs(ta.loc[tb.index, cols_t].to_numpy(float) - tb[cols_t].to_numpy(float))

    def stat(fn, x):
        return float(fn(x)) if x.size else math.nan

    return {
        "runs": len(pairs),
        "runs_ok_in_both": int(both.sum()),
        "median_abs_dfpi_m": stat(np.median, d),
        "p95_abs_dfpi_m": stat(lambda x: np.quantile(x, 0.95), d),
        "max_abs_dfpi_m": stat(np.max, d),
        "median_rel_dfpi": stat(np.median, d / np.abs(fb[both])) if d.size else math.nan,
        "status_changed": int(((sa != sb) & usable).sum()),
        "class_changed": int((good_runs(sa, fa, fpm_a) != good_runs(sb, fb, fpm_b))[usable].sum()),
        "class_changed_at_reference_fpm": int((good_runs(sa, fa, fpm_b) != good_runs(sb, fb, fpm_b))[usable].sum()),
        "fpm_m": fpm_a,
        "reference_fpm_m": fpm_b,
        "tornado_max_abs_dfpi_m": float(np.nanmax(dt)) if np.isfinite(dt).any() else math.nan,
        "tornado_same_ranking": list(ta.index) == list(tb.index),
    }


def paired_fpis(check_dir: str | Path, reference_dir: str | Path):
    """The campaign runs of two study folders side by side, run by run: ``run_id``, ``fpi_m``,
    ``status`` (of `check_dir`), ``reference_fpi_m``, ``reference_status``. Raises DatasetError
    unless both flew the same pilots (factors and seeds equal run by run)."""

    a_dir, b_dir = Path(check_dir), Path(reference_dir)
    a = read_runs(a_dir / "campaign").to_pandas().set_index("run_id")
    b = read_runs(b_dir / "campaign").to_pandas().set_index("run_id")
    common = a.index.intersection(b.index)
    a, b = a.loc[common], b.loc[common]
    cols = list(FACTOR_NAMES)
    if not (np.array_equal(a[cols].to_numpy(float), b[cols].to_numpy(float))
            and (a["seed_entropy"].astype(str) == b["seed_entropy"].astype(str)).all()
            and (a["seed_spawn_key"] == b["seed_spawn_key"]).all()):
        raise DatasetError(f"{str(a_dir)!r} and {str(b_dir)!r} were not flown on the same pilots (their campaigns' "
                           "factors or seeds differ run by run): they cannot be compared run by run")
    out = a[["fpi_m", "status"]].copy()
    out["reference_fpi_m"] = b["fpi_m"].to_numpy(float)
    out["reference_status"] = b["status"].to_numpy(object)
    return out.reset_index()
