"""Validation of a good-region box (Fig 8): a campaign drawn inside the box, and its good ratio.

Two halves:

* `validation_config` (pure): the original campaign's config with each box factor's distribution
  replaced by one inside the box, intersected with the factor's support. ``mode="uniform"``
  (default, as the paper) draws uniformly in the box; ``mode="truncated"`` keeps a Normal
  factor's shape as a truncated Normal (other shapes fall back to uniform, as hfsim has no
  truncated Rayleigh). The other factors keep their distributions (Table 1 in the paper).
  `run_validation_campaign` runs it with :mod:`hfsim.campaign` (imported only then).
* `validate_dataset`: labels the original and the validation runs with the same FPM (the box's)
  and compares their good ratios, each with a Wilson score interval
  (``scipy.stats.binomtest(...).proportion_ci(method="wilson")``), plus a one-sided Fisher
  exact test that the validation's good ratio is higher. It works on any pair of datasets.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from ..errors import HfsimError, must_be, unknown_name
from ..factors import FACTORS, parse_distribution
from .boxes import Box
from .dataset import Dataset, load_dataset
from .labels import Labels, label_runs

__all__ = [
    "VALIDATION_MODES",
    "ValidationResult",
    "validation_config",
    "run_validation_campaign",
    "validate_dataset",
    "wilson_interval",
]

log = logging.getLogger(__name__)

VALIDATION_MODES = ("uniform", "truncated")


def _campaign_layout(config: Mapping) -> dict:
    """The config in the TOML layout (``campaign`` table + ``factors`` tables), as a new dict."""
    config = dict(config or {})
    if isinstance(config.get("campaign"), Mapping):
        out = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in config.items()}
        out["campaign"] = dict(config["campaign"])
    else:  # a flat dict (dataclass fields): scalars go to [campaign], tables stay tables
        out = {"campaign": {k: v for k, v in config.items() if not isinstance(v, Mapping)}}
        out.update({k: dict(v) for k, v in config.items() if isinstance(v, Mapping)})
    out["factors"] = {k: dict(v) for k, v in (out.get("factors") or {}).items()}
    return out


def box_distribution(name: str, original: Mapping, low: float, high: float, mode: str = "uniform") -> dict:
    """Distribution table of factor `name` inside [low, high], from its `original` table."""
    if mode not in VALIDATION_MODES:
        raise unknown_name("validation mode", str(mode), VALIDATION_MODES)
    spec = parse_distribution(f"config.factors.{name}", original)
    s_lo, s_hi = spec.support()
    lo, hi = max(float(low), s_lo), min(float(high), s_hi)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise must_be(f"box.limits.{name}", "finite after intersecting with the support", (lo, hi))
    if not lo < hi:
        raise must_be(f"box.limits.{name}", f"overlapping the support {spec.support()}", (low, high))
    if mode == "truncated" and spec.kind in ("normal", "truncnormal"):
        table = {"distribution": "truncnormal", "mean": spec.get("mean"), "sigma": spec.get("sigma"), "low": lo, "high": hi}
    else:
        table = {"distribution": "uniform", "low": lo, "high": hi}
    parse_distribution(f"validation.factors.{name}", table)  # the same checks a campaign makes
    return table


def validation_config(
    config: Mapping,
    box: Box,
    *,
    mode: str = "uniform",
    runs: int | None = None,
    seed: int | None = None,
    name: str | None = None,
) -> dict:
    """The validation campaign's config (TOML layout) built from the original campaign's `config`.

    Box factors are drawn inside the box (see the module docstring); `runs` and `seed` override
    the original's; the seed defaults to the original's + 1 so that the draws are new; the name
    to the original's with ``-validation``.
    """
    out = _campaign_layout(config)
    factors = out["factors"]
    for fname in FACTORS:  # factors missing from an old config are the Table 1 population
        factors.setdefault(fname, dict(FACTORS[fname].table1))
    for fname, (low, high) in box.limits.items():
        if fname not in factors:
            raise unknown_name("factor in box", fname, factors)
        factors[fname] = box_distribution(fname, factors[fname], low, high, mode)
    camp = out["campaign"]
    camp["name"] = name or f"{camp.get('name', 'campaign')}-validation"
    if runs is not None:
        if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
            raise must_be("runs", "an integer >= 1", runs)
        camp["runs"] = runs
    if seed is not None:
        camp["seed"] = int(seed)
    elif isinstance(camp.get("seed"), int):
        camp["seed"] = camp["seed"] + 1
    return out


def run_validation_campaign(
    original: str | Path | Dataset,
    box: Box,
    out_dir: str | Path,
    *,
    mode: str = "uniform",
    runs: int | None = None,
    seed: int | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    dask_local: int | None = None,
    quiet: bool = False,
    progress=None,
) -> Path:
    """Build the validation config and run it with ``hfsim.campaign``; returns the dataset path.

    Calls ``hfsim.campaign.config.CampaignConfig.from_dict(validation_config(...))`` (the TOML
    layout, as stored in the manifest) and
    ``hfsim.campaign.run.run_campaign(config, out_dir, workers=, scheduler=, dask_local=, quiet=,
    progress=)``. Running it again on the same `out_dir` resumes the campaign.
    """
    dataset = original if isinstance(original, Dataset) else load_dataset(original)
    if not dataset.config:
        raise must_be(f"manifest of {str(dataset.path)!r}", "carrying the campaign config", "none")
    try:
        from ..campaign.config import CampaignConfig
        from ..campaign.run import run_campaign
    except ImportError as exc:
        raise HfsimError(f"hfsim validate needs the campaign package (hfsim.campaign), which failed to import: {exc}") from None
    config = validation_config(dataset.config, box, mode=mode, runs=runs, seed=seed)
    campaign = CampaignConfig.from_dict(config)
    log.info("validation campaign %s: %s", config["campaign"]["name"], {k: config["factors"][k] for k in box.limits})
    return Path(run_campaign(campaign, Path(out_dir), workers=workers, scheduler=scheduler,
                             dask_local=dask_local, quiet=quiet, progress=progress))


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k/n."""
    from scipy.stats import binomtest

    if n == 0:
        return (float("nan"), float("nan"))
    ci = binomtest(int(k), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return (float(ci.low), float(ci.high))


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
