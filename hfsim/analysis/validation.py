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

**Does the claim hold?** The held-out density is an estimate with an interval (``claim_low``,
``claim_high``: :func:`hfsim.analysis.regions.held_out_stats`), and the campaign's ratio has its
own binomial noise at its number of runs. ``predicted_low`` and ``predicted_high`` bound where the
campaign's good ratio falls if the claim is right: ``claim +- z sqrt(se^2 + claim (1 - claim) /
runs)``, with ``se`` the claim's standard error (its ``se``, or its interval's half-width over z
for a region file without one); ``claim_holds`` says whether it falls there and ``p_value_claim``
is the matching two-sided normal test. ``tests/analysis/test_region_calibration.py`` checks on
planted populations that a correct claim holds in at least 90 % of validations.

``validations.csv`` (`write_validations`) has the columns `VALIDATION_COLUMNS`, then
p_value_in_sample, p_value_held_out, coverage_held_out, claim_low, claim_high, predicted_low,
predicted_high, p_value_claim, claim_holds, runs_outside, failed, departed, method, fpm_m, interval.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import norm

from ..dataset import Dataset, load_dataset
from ..errors import check_number, must_be, unknown_name
from ..factors import table1_population
from ..files import VALIDATIONS_CSV
from .boxes import prim_box
from .intervals import binomial_p_value, wilson_interval
from .labels import Labels, label_runs
from .oblique import oblique_region
from .regions import as_region, held_out_stats, sample_region
from .synthetic import NOISY_BAND_FPM_M, noisy_band_fpi_m, noisy_band_probability_good, synthetic_runs

__all__ = [
    "VALIDATION_COLUMNS", "RegionValidation", "binomial_p_value", "claim_prediction",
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
    predicted_low: float = float("nan")
    predicted_high: float = float("nan")
    """Where the good ratio falls, at `confidence`, if the held-out claim is right (module doc)."""
    p_value_claim: float = float("nan")
    """Two-sided normal test of good_ratio against the claim, with both uncertainties."""

    @property
    def claim_holds(self) -> bool:
        """The good ratio lies in [predicted_low, predicted_high] (False where there is no claim)."""
        return bool(self.predicted_low <= self.good_ratio <= self.predicted_high)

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
            "claim_low": _number(r.held_out.get("ci_low")), "claim_high": _number(r.held_out.get("ci_high")),
            "predicted_low": self.predicted_low, "predicted_high": self.predicted_high,
            "p_value_claim": self.p_value_claim, "claim_holds": self.claim_holds,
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
    ratio = k / n if n else float("nan")
    return RegionValidation(
        region, float(labels.fpm_m), float(confidence), labels, n, k, ratio, lo, hi,
        binomial_p_value(k, n, region.density_in_sample), binomial_p_value(k, n, region.density_held_out), outside,
        *claim_prediction(region.held_out, ratio, n, confidence),
    )


def _number(x) -> float:
    return float("nan") if x is None else float(x)


def claim_prediction(held_out: dict, ratio: float, runs: int, confidence: float = 0.95) -> tuple[float, float, float]:
    """``(predicted_low, predicted_high, p_value_claim)`` of a validation's good ratio `ratio` over
    `runs` runs against a held-out claim (its ``density`` and ``se``, or ``ci_low``/``ci_high``);
    NaN where there is no claim or no run. See the module doc."""
    nan = float("nan")
    claim = _number(held_out.get("density"))
    if not (np.isfinite(claim) and runs):
        return nan, nan, nan
    z = float(norm.ppf(0.5 + confidence / 2))
    se = _number(held_out.get("se"))
    if not np.isfinite(se):
        se = (_number(held_out.get("ci_high")) - _number(held_out.get("ci_low"))) / (2 * z)
    if not np.isfinite(se):
        return nan, nan, nan
    spread = float(np.sqrt(se**2 + claim * (1 - claim) / runs))
    p = float(2 * norm.sf(abs(ratio - claim) / spread)) if spread > 0 else float(ratio == claim)
    return max(claim - z * spread, 0.0), min(claim + z * spread, 1.0), p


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


# ------------------------------------------------------------------------------- calibration


CALIBRATION_METHODS = ("oblique", "prim")


def claim_calibration(
    method: str = "oblique",
    *,
    populations: int = 120,
    runs: int = 500,
    validation_runs: int = 300,
    truth_draws: int = 300_000,
    seed: int = 0,
) -> pd.DataFrame:
    """Do region claims predict their validations? One row per planted population, flying nothing.

    Each population is `runs` runs of the blurred band (:func:`~hfsim.analysis.synthetic.noisy_band_fpi_m`,
    labelled at its FPM, seed ``seed + i``); the region `method` finds (``oblique``: PCA-PRIM on the
    factors in their planted order, as ``hfsim analyze`` after its ranking; ``prim``: the default
    box) gets its claim by :func:`~hfsim.analysis.regions.held_out_stats` as in ``hfsim analyze``;
    its true density ``truth`` is the mean of the known P(good | x) over `truth_draws` population
    draws inside it; a validation campaign of `validation_runs` pilots is drawn inside it by
    :func:`~hfsim.analysis.regions.sample_region`, labelled by the planted FPI and judged by
    `validate_region`. Columns: population, truth, density_in_sample, claim, claim_low, claim_high,
    density_folds, folds_low, folds_high (the former pooled-folds claim), good_ratio, claim_holds,
    mass. Populations where no region is found are left out.
    """
    if method not in CALIBRATION_METHODS:
        raise unknown_name("calibration method", str(method), CALIBRATION_METHODS)
    specs = table1_population()
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x63616C69]))
    draws = pd.DataFrame({name: specs[name].ppf(rng.random(truth_draws)) for name in specs})
    p_good = noisy_band_probability_good(draws)
    order = ("pitch_observation_error_rad", "elevator_motor_error_deg", "reaction_time_s", "dwell_time_s",
             "altitude_observation_error_m", "altitude_threshold_m")
    rows = []
    for i in range(populations):
        s = seed + i
        frame = synthetic_runs(runs, seed=s, fpi=noisy_band_fpi_m, departed_above_m=None)
        labels = label_runs(Dataset.from_frame(frame), fpm_m=NOISY_BAND_FPM_M)
        if method == "oblique":
            def fit(lab):
                return oblique_region(lab, factors=order, seed=s).region
        else:
            def fit(lab):
                return prim_box(lab, seed=s).box
        found = fit(labels)
        if found is None:
            continue
        region = as_region(found, name=method)
        region = region.with_stats(labels, held_out=held_out_stats(labels, fit, region=region, seed=s))
        inside = region.contains(draws)
        x = sample_region(region, specs, validation_runs, np.random.default_rng([s, 1]))
        val = x.assign(run_id=np.arange(validation_runs), status="ok",
                       fpi_m=noisy_band_fpi_m(x, np.random.default_rng([s, 2])))
        v = validate_region(region, val)
        h = region.held_out
        rows.append({"population": s, "truth": float(p_good[inside].mean()), "density_in_sample": region.density_in_sample,
                     "claim": h["density"], "claim_low": h["ci_low"], "claim_high": h["ci_high"],
                     "density_folds": h["density_folds"], "folds_low": h["ci_low_folds"],
                     "folds_high": h["ci_high_folds"], "good_ratio": v.good_ratio, "claim_holds": v.claim_holds,
                     "mass": float(inside.mean())})
    return pd.DataFrame(rows)
