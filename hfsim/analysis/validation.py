"""Statistics of validation campaigns: one row of ``validations.csv`` per good region.

A validation campaign draws its runs from the population restricted to a region
(:func:`hfsim.analysis.regions.sample_region`), so its good ratio estimates the region's density
under the population. `validate_region` compares that ratio, with a Wilson score interval
(``scipy.stats.binomtest(...).proportion_ci(method="wilson")``), against the two densities the
region claims: its in-sample density (over the runs it was found on, inflated by the selection)
and its held-out density (cross-validated, :func:`hfsim.analysis.regions.held_out_stats`). It
does not compare against the original population, which is 50 % good by construction at the
median FPM.

The tests are two-sided exact binomial tests (``scipy.stats.binomtest``) of the campaign's good
runs against each claimed density taken as exact. Under the null hypothesis (the campaign's true
good ratio equals the claimed density) each rejects at the 5 % level at most 5 % of the time (the
exact test is conservative). The claimed densities are themselves estimates (the held-out one
from a few hundred runs), so a large campaign can reject a small, unimportant gap: read the
intervals beside the p-values.

``validations.csv`` (`write_validations`) has the columns `VALIDATION_COLUMNS`, then
p_value_in_sample, p_value_held_out, coverage_held_out, runs_outside, failed, departed, method,
fpm_m, interval.

`validate_dataset` is the first version's comparison of a validation dataset with the original
campaign (four rows: original, original inside the box, validation, validation inside the box),
kept for its callers; `validate_region` supersedes it.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import check_number, must_be, unknown_name
from ..dataset import Dataset, load_dataset
from ..files import VALIDATIONS_CSV
from .boxes import Box
from .intervals import binomial_p_value, wilson_interval
from .labels import Labels, label_runs
from .regions import as_region

__all__ = [
    "VALIDATION_COLUMNS", "RegionValidation", "ValidationResult", "binomial_p_value", "validate_dataset",
    "validate_region", "validation_table", "wilson_interval", "write_validations",
]

log = logging.getLogger(__name__)

VALIDATION_COLUMNS = ["region", "restrictions", "runs", "good", "good_ratio", "ci_low", "ci_high",
                      "density_in_sample", "density_held_out", "coverage"]
"""The first columns of ``validations.csv``, in order."""
VALIDATIONS_FILE = VALIDATIONS_CSV


@dataclass(frozen=True)
class RegionValidation:
    """A validation campaign's good ratio inside a region, beside the densities the region claims."""

    region: object
    """The `~hfsim.analysis.regions.Region` validated."""
    fpm_m: float
    """The FPM the validation runs were labelled with. [m]"""
    confidence: float
    labels: Labels = field(repr=False)
    """The validation runs' labels (all of them, inside the region or not)."""
    runs: int
    """Validation runs inside the region (failed runs left out)."""
    good: int
    good_ratio: float
    ci_low: float
    ci_high: float
    """Wilson score interval of good_ratio at `confidence`."""
    p_value_in_sample: float
    """Two-sided exact binomial test of good/runs against density_in_sample."""
    p_value_held_out: float
    """Two-sided exact binomial test of good/runs against density_held_out."""
    runs_outside: int
    """Validation runs outside the region (0 for a campaign drawn by sample_region); left out."""

    @property
    def inside(self) -> np.ndarray:
        return self.region.contains(self.labels.runs)

    def row(self) -> dict:
        r = self.region
        return {
            "region": r.name, "restrictions": r.restrictions(), "runs": self.runs, "good": self.good,
            "good_ratio": self.good_ratio, "ci_low": self.ci_low, "ci_high": self.ci_high,
            "density_in_sample": r.density_in_sample, "density_held_out": r.density_held_out,
            "coverage": r.coverage, "p_value_in_sample": self.p_value_in_sample,
            "p_value_held_out": self.p_value_held_out,
            "coverage_held_out": float(r.held_out.get("coverage", np.nan) if r.held_out.get("coverage") is not None
                                       else np.nan),
            "runs_outside": self.runs_outside, "failed": self.labels.n_failed,
            "departed": int((self.labels.runs["status"][self.inside] == "departed").sum()),
            "method": r.method, "fpm_m": self.fpm_m,
            "interval": f"Wilson {100 * self.confidence:.0f} %",
        }

    def to_frame(self) -> pd.DataFrame:
        return pd.DataFrame([self.row()])


def validate_region(
    region,
    validation: str | Path | Dataset | Labels | pd.DataFrame,
    *,
    fpm_m: float | None = None,
    confidence: float = 0.95,
) -> RegionValidation:
    """The row of validations.csv for `region` (a Region or Box) and its validation campaign.

    `validation` is a dataset folder, a `Dataset`, a runs frame (run_id, factors, fpi_m, status),
    or `Labels`. Runs are labelled at `fpm_m` [m] (default: the region's, the FPM it was found
    with); the runs inside the region are counted (a campaign drawn by `sample_region` has none
    outside).
    """
    region = as_region(region)
    confidence = check_number("confidence", confidence, low=0.0, high=1.0, low_open=True, high_open=True)
    if isinstance(validation, Labels):
        labels = validation
        if fpm_m is not None and not np.isclose(fpm_m, labels.fpm_m):
            raise must_be("fpm_m", f"the labels' FPM ({labels.fpm_m:g} m) when labels are given", fpm_m)
    else:
        fpm = region.fpm_m if fpm_m is None else fpm_m
        if fpm is None:
            raise must_be("fpm_m", f"given (region {region.name!r} carries no FPM)", None)
        if isinstance(validation, pd.DataFrame):
            ds = Dataset.from_frame(validation)
        elif isinstance(validation, Dataset):
            ds = validation
        else:
            ds = load_dataset(validation, columns=(region.label_column,))
        for name in region.factors:
            if name not in ds.runs.columns:
                raise unknown_name(f"factor of dataset {str(ds.path)!r}", name, ds.factors)
        labels = label_runs(ds, fpm_m=fpm, allow_one_class=True, column=region.label_column)
    inside = region.contains(labels.runs)
    outside = int((~inside).sum())
    if outside:
        log.warning("validation of region %s: %d of %d runs lie outside it and are left out",
                    region.name, outside, len(inside))
    good = labels.good[inside]
    n, k = int(good.size), int(good.sum())
    lo, hi = wilson_interval(k, n, confidence)
    return RegionValidation(
        region, float(labels.fpm_m), float(confidence), labels, n, k, k / n if n else float("nan"), lo, hi,
        binomial_p_value(k, n, region.density_in_sample), binomial_p_value(k, n, region.density_held_out), outside,
    )


def validation_table(validations: Sequence[RegionValidation]) -> pd.DataFrame:
    """One row per region: `VALIDATION_COLUMNS`, then the tests and counts (see the module doc)."""
    rows = [v.row() for v in validations]
    if not rows:
        return pd.DataFrame(columns=VALIDATION_COLUMNS)
    return pd.DataFrame(rows)


def write_validations(validations: Sequence[RegionValidation], path: str | Path) -> Path:
    """Write ``validations.csv`` (a folder gets ``validations.csv`` inside it); returns its path."""
    path = Path(path)
    if path.is_dir():
        path = path / VALIDATIONS_FILE
    validation_table(validations).to_csv(path, index=False)
    return path


@dataclass(frozen=True)
class ValidationResult:
    """Good ratios of the original campaign, inside the box, and of the validation campaign."""

    box: Box
    fpm_m: float
    confidence: float
    original: Labels = field(repr=False)
    validation: Labels = field(repr=False)
    table: pd.DataFrame = field(repr=False)
    p_value: float
    """One-sided Fisher exact p-value: validation good ratio > original good ratio."""

    def to_frame(self) -> pd.DataFrame:
        """Rows: original, original inside the box, validation, validation inside the box."""
        return self.table.copy()

    def ratio(self, sample: str) -> float:
        return float(self.table.set_index("sample").loc[sample, "good_ratio"])


def validate_dataset(
    original_dir: str | Path | Dataset,
    validation_dir: str | Path | Dataset,
    box: Box,
    *,
    fpm_m: float | None = None,
    confidence: float = 0.95,
) -> ValidationResult:
    """Compare the good ratio of a validation dataset with the original's at the same FPM.

    `fpm_m` [m] defaults to the box's (the FPM it was found with).
    """
    from scipy.stats import fisher_exact

    fpm = box.fpm_m if fpm_m is None else fpm_m
    if fpm is None:
        raise must_be("fpm_m", "given (the box carries no FPM)", None)
    original = original_dir if isinstance(original_dir, Dataset) else load_dataset(original_dir)
    validation = validation_dir if isinstance(validation_dir, Dataset) else load_dataset(validation_dir)
    for name in box.limits:
        for ds in (original, validation):
            if name not in ds.runs.columns:
                raise unknown_name(f"factor of dataset {str(ds.path)!r}", name, ds.factors)
    lab_o = label_runs(original, fpm_m=fpm, allow_one_class=True)
    lab_v = label_runs(validation, fpm_m=fpm, allow_one_class=True)
    rows = []
    for sample, lab, mask in (
        ("original", lab_o, None),
        ("original inside box", lab_o, box.contains(lab_o.runs)),
        ("validation", lab_v, None),
        ("validation inside box", lab_v, box.contains(lab_v.runs)),
    ):
        good = lab.good if mask is None else lab.good[mask]
        n, k = int(good.size), int(good.sum())
        lo, hi = wilson_interval(k, n, confidence)
        rows.append({"sample": sample, "n_runs": n, "n_good": k, "n_poor": n - k,
                     "good_ratio": k / n if n else float("nan"), "ci_low": lo, "ci_high": hi,
                     "n_failed": lab.n_failed, "n_departed": int(lab.n_departed if mask is None else
                                                                 (lab.runs["status"][mask] == "departed").sum())})
    table = pd.DataFrame(rows)
    o, v = table.iloc[0], table.iloc[2]
    _, p = fisher_exact([[v.n_good, v.n_poor], [o.n_good, o.n_poor]], alternative="greater")
    return ValidationResult(box, float(fpm), confidence, lab_o, lab_v, table, float(p))
