"""Flight performance level (Eq 12): label each run good or poor by the margin FPM.

A run is *good* when its status is ``ok`` and ``0 <= fpi_m <= fpm_m``; *poor* otherwise.
Departed runs (the flight left its envelope) are poor whatever their FPI; failed runs (an error,
no flight) are left out and counted. FPM is given in metres (``fpm_m``) or set at a quantile
(``poor_fraction``: the fraction of non-failed runs that are poor, departed ones included).

The paper gives no FPM. The default here is ``poor_fraction = 0.5`` (FPM at the median FPI):
balanced classes give the class-conditional densities, k-NN and PRIM the most data on each side.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..errors import check_number, must_be
from ..schema import STATUS_DEPARTED, STATUS_FAILED, STATUS_OK, metric_columns, metric_direction, unit_of
from ..dataset import Dataset, dataset_error, status_counts

__all__ = ["Labels", "label_runs", "DEFAULT_POOR_FRACTION", "check_label_column"]

DEFAULT_POOR_FRACTION = 0.5


@dataclass(frozen=True)
class Labels:
    """Good/poor labels of a dataset's usable (non-failed) runs."""

    dataset: Dataset = field(repr=False)
    fpm_m: float
    """The flight performance margin used. [m]"""
    poor_fraction: float | None
    """The requested fraction of poor runs when FPM was set by quantile, else None."""
    runs: pd.DataFrame = field(repr=False)
    """The usable runs with a boolean column ``good``."""
    n_failed: int
    """Runs left out because they failed."""
    failed_run_ids: tuple[int, ...] = field(repr=False)
    column: str = "fpi_m"
    """The metric column labelled on (``hfsim analyze --label-column``); FPM is in its unit."""
    worse: str = "higher"
    """Which way the column is worse: good is <= FPM (``higher``) or >= FPM (``lower``)."""

    @property
    def unit(self) -> str:
        return unit_of(self.column)

    @property
    def factors(self) -> tuple[str, ...]:
        return self.dataset.factors

    @property
    def good(self) -> np.ndarray:
        return self.runs["good"].to_numpy(bool)

    @property
    def n_good(self) -> int:
        return int(self.good.sum())

    @property
    def n_poor(self) -> int:
        return int((~self.good).sum())

    @property
    def n_departed(self) -> int:
        return int((self.runs["status"] == STATUS_DEPARTED).sum())

    def values(self, factors=None) -> np.ndarray:
        """Factor values of the usable runs, one column per factor. [factor units]"""
        return self.runs[list(factors or self.factors)].to_numpy(float)

    def classify(self, factor_values, values: np.ndarray, ok: np.ndarray, failed: np.ndarray):
        """The labels' rule applied to other rows of the same dataset (a row group, when streaming):
        `factor_values` maps each of `factors` to its column, `values` is the label column, `ok`
        and `failed` are the rows' status flags. Returns (usable, good), good for the usable rows."""
        keep = ~np.asarray(failed, bool)
        for name in self.factors:
            keep &= np.isfinite(factor_values[name])
        good = np.asarray(ok, bool)[keep] & _good_side(np.asarray(values, float)[keep], self.fpm_m, self.column,
                                                       self.worse)
        return keep, good

    def summary(self) -> dict:
        return {
            **({} if self.column == "fpi_m" else {"label_column": self.column, "worse": self.worse}),
            "fpm_m": self.fpm_m,
            "poor_fraction_requested": self.poor_fraction,
            "n_runs": int(len(self.dataset.runs)),
            "n_used": int(len(self.runs)),
            "n_good": self.n_good,
            "n_poor": self.n_poor,
            "n_departed": self.n_departed,
            "n_failed": self.n_failed,
        }

    def to_frame(self) -> pd.DataFrame:
        cols = ["run_id", *self.factors, *dict.fromkeys(["fpi_m", self.column]), "status", "good"]
        return self.runs[cols].copy()


def _good_side(values: np.ndarray, fpm: float, column: str, worse: str) -> np.ndarray:
    """True where a run's `column` value is on the good side of the margin (its status aside)."""
    with np.errstate(invalid="ignore"):
        if column == "fpi_m":
            return (values >= 0) & (values <= fpm)
        # NaN is on neither side
        return np.isfinite(values) & ((values <= fpm) if worse == "higher" else (values >= fpm))


def _check_fpm(fpm_m: object) -> float:
    return check_number("fpm_m", fpm_m, low=0.0, unit="m")


def _check_fraction(poor_fraction: object) -> float:
    return check_number("poor_fraction", poor_fraction, low=0.0, high=1.0, low_open=True, high_open=True)


def check_label_column(manifest, column: str, field: str = "--label-column") -> str:
    """Which way `column` is worse (``higher`` or ``lower``); one line if it names no metric column."""
    worse = metric_direction(manifest, column)
    if worse is None:
        raise must_be(field, "a metric column of the runs table (" + ", ".join(metric_columns(manifest)) + ")",
                      column)
    return worse


def fpm_at_poor_fraction(runs: pd.DataFrame, poor_fraction: float, column: str = "fpi_m",
                         worse: str = "higher") -> float:
    """FPM such that `poor_fraction` of the non-failed runs are poor (departed ones count poor). [m]"""
    usable = (runs["status"] != STATUS_FAILED).to_numpy()  # columns, not a copy of the runs
    values = runs[column].to_numpy(float)[usable]
    status_ok = (runs["status"] == STATUS_OK).to_numpy()[usable]
    if worse == "lower":  # good is high: the same quantile of the negated column
        return -_fpm_at(status_ok, -values, poor_fraction, floor=False)
    return _fpm_at(status_ok, values, poor_fraction, floor=column == "fpi_m")


def _fpm_at(status_ok: np.ndarray, fpi: np.ndarray, poor_fraction: float, floor: bool) -> float:
    ok = status_ok & np.isfinite(fpi)
    # departed runs (and ok runs without an FPI) are poor: they sort above every finite FPI
    keyed = np.where(ok, fpi, np.inf)
    n_good = int(math.floor((1.0 - poor_fraction) * keyed.size + 1e-9))
    if n_good < 1:
        raise dataset_error("poor_fraction", f"small enough to leave a good run of {keyed.size}", poor_fraction)
    fpm = float(np.partition(keyed, n_good - 1)[n_good - 1])
    if not math.isfinite(fpm):
        n_bad = int((~ok).sum())
        raise dataset_error(
            "poor_fraction", f">= the departed fraction {n_bad / keyed.size:.3g}", poor_fraction
        )
    return max(fpm, 0.0) if floor else fpm


def label_runs(
    dataset: Dataset,
    *,
    fpm_m: float | None = None,
    poor_fraction: float | None = None,
    allow_one_class: bool = False,
    column: str = "fpi_m",
) -> Labels:
    """Label runs good/poor by Eq 12 with margin `fpm_m` [m] or at the quantile `poor_fraction`.

    Give at most one of them; with neither, ``poor_fraction = 0.5``. Raises `DatasetError` when
    either class is empty (unless `allow_one_class`, as for a validation campaign), `ConfigError`
    for a negative or NaN FPM. `column` labels on another metric column of the runs table, by its
    direction (the manifest's or ``schema.METRIC_DIRECTIONS``): FPM is then in its unit.
    """
    if fpm_m is not None and poor_fraction is not None:
        raise must_be("fpm_m and poor_fraction", "not both given", (fpm_m, poor_fraction))
    runs = dataset.runs
    worse = "higher"
    if column != "fpi_m":
        worse = check_label_column(dataset.manifest, column)
        if column not in runs.columns:
            raise dataset_error(f"runs table of {str(dataset.path)!r}", f"with the column {column!r}", "none")
    counts = status_counts(runs)
    if fpm_m is not None:
        fpm = _check_fpm(fpm_m) if column == "fpi_m" else check_number("fpm", fpm_m, unit=unit_of(column))
    else:
        poor_fraction = _check_fraction(DEFAULT_POOR_FRACTION if poor_fraction is None else poor_fraction)
        if counts[STATUS_OK] + counts[STATUS_DEPARTED] == 0:
            raise dataset_error(f"dataset {str(dataset.path)!r}", "with runs that did not fail", "all failed")
        fpm = fpm_at_poor_fraction(runs, poor_fraction, column, worse)
    failed = (runs["status"] == STATUS_FAILED).to_numpy()
    keep = ~failed  # usable: not failed, every factor finite (one column at a time: one copy of the runs)
    for name in dataset.factors:
        keep &= np.isfinite(runs[name].to_numpy(float))
    usable = runs.loc[keep].reset_index(drop=True)
    good = (usable["status"] == STATUS_OK).to_numpy() & _good_side(usable[column].to_numpy(float), fpm, column, worse)
    usable["good"] = good
    where = f"dataset {str(dataset.path)!r} at " + (f"fpm_m={fpm:g}" if column == "fpi_m" else f"{column} = {fpm:g}")
    if not good.any() and not (allow_one_class and len(usable)):
        raise dataset_error(f"good runs in {where}", "at least 1 (raise the FPM)" if worse == "higher"
                            else "at least 1 (lower the FPM)", 0)
    if good.all() and not allow_one_class:
        raise dataset_error(f"poor runs in {where}", "at least 1 (lower the FPM)" if worse == "higher"
                            else "at least 1 (raise the FPM)", 0)
    failed_ids = tuple(int(i) for i in runs.loc[failed, "run_id"])
    return Labels(dataset, float(fpm) if column != "fpi_m" else fpm, poor_fraction if fpm_m is None else None,
                  usable, len(failed_ids), failed_ids, column, worse)
