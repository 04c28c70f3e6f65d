"""Read an hfsim dataset folder (the layout of :mod:`hfsim.schema`) for analysis.

Only ``manifest.json`` and the ``runs`` table are read; trajectories are not needed here. This
module (like all of :mod:`hfsim.analysis`) never imports JSBSim or the flight code, so datasets
can be analysed on a machine without JSBSim.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import DatasetError, HfsimError, must_be
from ..factors import FACTOR_NAMES, FACTORS, DistributionSpec, parse_distribution
from ..schema import (
    MANIFEST_FORMAT,
    MANIFEST_NAME,
    RUNS_DIR,
    STATUS_DEPARTED,
    STATUS_FAILED,
    STATUS_OK,
    STATUSES,
)

__all__ = ["Dataset", "load_dataset", "dataset_error", "factor_supports"]

log = logging.getLogger(__name__)

_READ_COLUMNS = ("run_id", *FACTOR_NAMES, "fpi_m", "status", "error")


def dataset_error(field: str, requirement: str, got: object) -> DatasetError:
    """The one error template (``<field> must be <requirement>; got <got>``) as a DatasetError."""
    return DatasetError(str(must_be(field, requirement, got)))


@dataclass(frozen=True)
class Dataset:
    """The runs of one campaign, as read from its folder."""

    path: Path
    """The dataset folder."""
    manifest: Mapping
    """manifest.json as a dict."""
    runs: pd.DataFrame = field(repr=False)
    """One row per run: run_id, the factor columns, fpi_m [m], status, error."""
    factors: tuple[str, ...]
    """Factors that vary in this campaign (constant factors are left out), canonical order."""
    supports: Mapping[str, tuple[float, float]]
    """Support (low, high) of each factor's campaign distribution, in its unit; +-inf if open."""

    @property
    def config(self) -> Mapping:
        """The campaign configuration stored in the manifest (may be empty)."""
        return self.manifest.get("config") or {}

    def to_frame(self) -> pd.DataFrame:
        return self.runs.copy()

    @classmethod
    def from_frame(
        cls,
        runs: pd.DataFrame,
        *,
        path: Path | str = "<memory>",
        manifest: Mapping | None = None,
    ) -> "Dataset":
        """Build a dataset from a runs table in memory (checked like a folder would be)."""
        manifest = dict(manifest or {"format": MANIFEST_FORMAT})
        return _build(Path(path), manifest, runs)


def _factor_specs(config: Mapping) -> dict[str, DistributionSpec]:
    """The factor distributions of a campaign config, in either TOML or flat layout."""
    tables = config.get("factors") if isinstance(config, Mapping) else None
    specs: dict[str, DistributionSpec] = {}
    if not isinstance(tables, Mapping):
        return specs
    for name, table in tables.items():
        if name not in FACTORS:
            continue
        if isinstance(table, DistributionSpec):
            specs[name] = table
            continue
        try:
            specs[name] = parse_distribution(f"manifest.config.factors.{name}", table)
        except HfsimError as exc:  # an unreadable spec: fall back to the sample range
            log.warning("ignoring factor distribution in manifest: %s", exc)
    return specs


def factor_supports(config: Mapping) -> dict[str, tuple[float, float]]:
    """Support of each factor's distribution in a campaign config; Table 1 where not given."""
    specs = _factor_specs(config)
    out: dict[str, tuple[float, float]] = {}
    for name, factor in FACTORS.items():
        spec = specs.get(name) or parse_distribution(f"factors.{name}", factor.table1)
        out[name] = spec.support()
    return out


def load_dataset(path: str | Path) -> Dataset:
    """Read the manifest and the runs table of the dataset folder `path`.

    Raises `DatasetError` (one line) if the folder is not an hfsim dataset.
    """
    import pyarrow.dataset as pads

    path = Path(path)
    if not path.is_dir():
        raise dataset_error("dataset", "an existing folder", str(path))
    manifest_path = path / MANIFEST_NAME
    if not manifest_path.is_file():
        raise dataset_error(f"dataset {str(path)!r}", f"a folder with {MANIFEST_NAME}", "none")
    try:
        manifest = json.loads(manifest_path.read_text())
    except (OSError, ValueError) as exc:
        raise dataset_error(str(manifest_path), "readable JSON", type(exc).__name__) from None
    if not isinstance(manifest, dict) or manifest.get("format") != MANIFEST_FORMAT:
        got = manifest.get("format") if isinstance(manifest, dict) else manifest
        raise dataset_error(f"{manifest_path}: format", repr(MANIFEST_FORMAT), got)
    runs_dir = path / RUNS_DIR
    parts = sorted(runs_dir.glob("part-*.parquet")) if runs_dir.is_dir() else []
    if not parts:
        raise dataset_error(f"dataset {str(path)!r}", f"a {RUNS_DIR}/ folder with part-*.parquet", "none")
    ds = pads.dataset([str(p) for p in parts], format="parquet")
    columns = [c for c in _READ_COLUMNS if c in ds.schema.names]
    runs = ds.to_table(columns=columns).to_pandas()
    return _build(path, manifest, runs)


def _build(path: Path, manifest: Mapping, runs: pd.DataFrame) -> Dataset:
    missing = [c for c in ("fpi_m", "status") if c not in runs.columns]
    if missing:
        raise dataset_error(f"runs table of {str(path)!r}", "with columns fpi_m and status", f"missing {missing}")
    factors_present = [n for n in FACTOR_NAMES if n in runs.columns]
    if not factors_present:
        raise dataset_error(f"runs table of {str(path)!r}", "with factor columns", "none")
    runs = runs.copy()
    if "run_id" not in runs.columns:
        runs.insert(0, "run_id", np.arange(len(runs), dtype=np.int64))
    if "error" not in runs.columns:
        runs["error"] = None
    runs["status"] = runs["status"].astype(object).where(runs["status"].notna(), STATUS_FAILED)
    unknown = sorted(set(runs["status"]) - set(STATUSES))
    if unknown:
        raise dataset_error(f"status in {str(path)!r}", "one of " + ", ".join(STATUSES), unknown[0])
    runs = runs.sort_values("run_id", kind="stable").reset_index(drop=True)
    runs["fpi_m"] = runs["fpi_m"].astype(float)
    usable = runs["status"] != STATUS_FAILED
    varying = []
    for name in factors_present:
        runs[name] = runs[name].astype(float)
        values = runs.loc[usable, name].to_numpy()
        finite = values[np.isfinite(values)]
        if finite.size and np.ptp(finite) > 0:
            varying.append(name)
        else:
            log.info("factor %s is constant in %s; left out of the analysis", name, path)
    supports = factor_supports(manifest.get("config") or {})
    return Dataset(path, dict(manifest), runs, tuple(varying), supports)


def status_counts(runs: pd.DataFrame) -> dict[str, int]:
    """Number of runs of each status (ok, departed, failed)."""
    counts = runs["status"].value_counts()
    return {s: int(counts.get(s, 0)) for s in (STATUS_OK, STATUS_DEPARTED, STATUS_FAILED)}


def is_finite_number(x: object) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(float(x))
