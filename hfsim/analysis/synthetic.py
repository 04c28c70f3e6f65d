"""Synthetic datasets in the real layout, with planted effects: for tests, benchmarks and demos.

`write_synthetic_dataset` draws the six factors from the Table 1 population and computes an FPI
from a known function of them, then writes ``manifest.json`` and ``runs/part-*.parquet`` exactly
as a campaign does (:mod:`hfsim.schema`). No JSBSim is involved.

The default planted model, `planted_fpi_m`, has a rectangular good region::

    s = max(|e_theta| / 0.012 rad, (t_d - 0.05 s) / 0.30 s, |e_de| / 2.6 deg,
            |e_h| / 4.5 m, (T_RT - 0.05 s) / 0.35 s)
    fpi_m = 2 m * s + N(0, 0.02 m)

so at FPM = s0 * 2 m the good runs are the box ``s <= s0`` (blurred by 1 % noise): at 2 m,
|e_theta| <= 0.012 rad, t_d <= 0.35 s, |e_de| <= 2.6 deg, |e_h| <= 4.5 m, T_RT <= 0.40 s
(`PLANTED_BOX`, about 23 % of the Table 1 population). e_theta is the tightest restriction (the
top factor), e_h and T_RT cut only the tails (weak), and the altitude perception threshold PCT_h is inert.

`band_fpi_m` plants a diagonal band instead, the shape of the paper campaign's good region (the
pitch observation error and the elevator motor error cancel)::

    s = 0.8 e_theta / 0.02 rad + 0.6 e_de / 2 deg      (unit variance under Table 1)
    fpi_m = 10 m * |s| + N(0, 0.1 m)

so at FPM = 5 m (`BAND_FPM_M`) the good runs are the band ``|s| <= 0.5`` (`band_contains`), about
38 % of the population, that no axis-aligned box can cover at a high density; the other four
factors are inert. `null_fpi_m` is an FPI that no factor affects.

`noisy_band_fpi_m` is the band with the paper campaign's blur, for calibration checks of region
claims: its mean grows across the band and with the reaction time, and half-normal noise makes
the good probability a known smooth function (`noisy_band_probability_good`)::

    mu = 6 m * |s| + 5 m * max(T_RT - 0.25 s, 0) / 0.1 s
    fpi_m = mu + 1 m * |N(0, 1)|,   P(good | x) = 2 Phi((FPM - mu) / 1 m) - 1   (mu < FPM)

At FPM = 6 m (`NOISY_BAND_FPM_M`) half the population is good and a region of density 0.9 holds
about half of it, as on the paper campaign, so the true density of any region is a population mean
of the known P(good | x), without flying.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from ..dataset import canonical_hash
from ..factors import FACTOR_NAMES, table1_population
from ..schema import (
    MANIFEST_FORMAT,
    MANIFEST_FORMAT_VERSION,
    MANIFEST_NAME,
    RUNS_DIR,
    STATUS_DEPARTED,
    STATUS_FAILED,
    STATUS_OK,
)

__all__ = [
    "BAND_FPM_M", "BAND_HALF_WIDTH", "BAND_NORMAL", "NOISY_BAND_FPM_M", "PLANTED_BOX", "band_contains", "band_fpi_m",
    "noisy_band_fpi_m", "noisy_band_probability_good", "null_fpi_m", "planted_fpi_m", "synthetic_runs",
    "write_synthetic_dataset",
]

_SCALES = {
    "pitch_observation_error_rad": (0.0, 0.012),
    "dwell_time_s": (0.05, 0.30),
    "elevator_motor_error_deg": (0.0, 2.6),
    "altitude_observation_error_m": (0.0, 4.5),
    "reaction_time_s": (0.05, 0.35),
}
PLANTED_BOX = {
    "pitch_observation_error_rad": (-0.012, 0.012),
    "dwell_time_s": (0.05, 0.35),
    "elevator_motor_error_deg": (-2.6, 2.6),
    "altitude_observation_error_m": (-4.5, 4.5),
    "reaction_time_s": (0.05, 0.40),
}
"""The good region of `planted_fpi_m` at FPM = 2 m (before the weak terms and the noise)."""
PLANTED_FPM_M = 2.0


def planted_fpi_m(runs: pd.DataFrame, rng: np.random.Generator) -> np.ndarray:
    """The default planted FPI (see the module docstring). [m]"""
    s = np.maximum.reduce(
        [np.abs(runs[name].to_numpy(float) - origin) / scale for name, (origin, scale) in _SCALES.items()]
    )
    return 2.0 * s + rng.normal(0.0, 0.02, len(runs))


BAND_NORMAL = {"pitch_observation_error_rad": 0.8 / 0.02, "elevator_motor_error_deg": 0.6 / 2.0}
"""Coefficients of the band's coordinate s on the physical factors. [1/unit]"""
BAND_HALF_WIDTH = 0.5
"""The band |s| <= 0.5 is the good region of `band_fpi_m` at FPM = 5 m. [1]"""
BAND_FPM_M = 5.0


def _band_coordinate(runs: pd.DataFrame) -> np.ndarray:
    return sum(a * runs[name].to_numpy(float) for name, a in BAND_NORMAL.items())


def band_fpi_m(runs: pd.DataFrame, rng: np.random.Generator) -> np.ndarray:
    """The planted diagonal band's FPI (see the module docstring). [m]"""
    return 10.0 * np.abs(_band_coordinate(runs)) + rng.normal(0.0, 0.1, len(runs))


def band_contains(runs: pd.DataFrame) -> np.ndarray:
    """True inside the planted band ``|s| <= BAND_HALF_WIDTH`` (the good region at `BAND_FPM_M`)."""
    return np.abs(_band_coordinate(runs)) <= BAND_HALF_WIDTH


NOISY_BAND_FPM_M = 6.0
_NOISY_BAND_NOISE_M = 1.0


def _noisy_band_mean_m(runs: pd.DataFrame) -> np.ndarray:
    slow = np.maximum(runs["reaction_time_s"].to_numpy(float) - 0.25, 0.0) / 0.1
    return 6.0 * np.abs(_band_coordinate(runs)) + 5.0 * slow


def noisy_band_fpi_m(runs: pd.DataFrame, rng: np.random.Generator) -> np.ndarray:
    """The blurred band's FPI (see the module docstring). [m]"""
    return _noisy_band_mean_m(runs) + _NOISY_BAND_NOISE_M * np.abs(rng.normal(0.0, 1.0, len(runs)))


def noisy_band_probability_good(runs: pd.DataFrame, fpm_m: float = NOISY_BAND_FPM_M) -> np.ndarray:
    """P(good | factors) of `noisy_band_fpi_m` at margin `fpm_m` [m], exactly. [1]"""
    from scipy.stats import norm

    z = (float(fpm_m) - _noisy_band_mean_m(runs)) / _NOISY_BAND_NOISE_M
    return np.clip(2.0 * norm.cdf(z) - 1.0, 0.0, 1.0)


def null_fpi_m(runs: pd.DataFrame, rng: np.random.Generator) -> np.ndarray:
    """An FPI that no factor affects: N(5 m, 1 m) noise. [m]"""
    return rng.normal(5.0, 1.0, len(runs))


def synthetic_runs(
    runs: int,
    *,
    seed: int = 0,
    fpi: Callable[[pd.DataFrame, np.random.Generator], np.ndarray] = planted_fpi_m,
    departed_above_m: float | None = 8.0,
    failed_fraction: float = 0.0,
    factors: dict | None = None,
) -> pd.DataFrame:
    """A runs table: factors from `factors` (default Table 1) and an FPI from `fpi`.

    Runs whose FPI exceeds `departed_above_m` [m] are marked ``departed``; a random
    `failed_fraction` of runs are ``failed`` (FPI null).
    """
    rng = np.random.default_rng(seed)
    specs = factors or table1_population()
    table = {"run_id": np.arange(runs, dtype=np.int64)}
    for name in FACTOR_NAMES:
        table[name] = specs[name].ppf(rng.random(runs))
    frame = pd.DataFrame(table)
    fpi_m = fpi(frame, rng)
    status = np.full(runs, STATUS_OK, dtype=object)
    error = np.full(runs, None, dtype=object)
    if departed_above_m is not None:
        departed = fpi_m > departed_above_m
        status[departed] = STATUS_DEPARTED
        error[departed] = "altitude error above the envelope"
    failed = rng.random(runs) < failed_fraction
    status[failed] = STATUS_FAILED
    error[failed] = "synthetic failure"
    fpi_m = np.where(failed, np.nan, fpi_m)
    frame["fpi_m"] = fpi_m
    frame["status"] = status
    frame["error"] = error
    frame["seed_entropy"] = str(seed)
    frame["seed_spawn_key"] = frame["run_id"]
    return frame


def write_synthetic_dataset(
    path: str | Path,
    runs: int | pd.DataFrame = 2000,
    *,
    seed: int = 0,
    shards: int = 2,
    **kwargs,
) -> Path:
    """Write a synthetic dataset folder (manifest + runs shards) and return its path.

    `runs` is a number of runs (drawn by `synthetic_runs` with `seed` and `kwargs`) or a runs
    table to write as it is.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(path)
    frame = runs if isinstance(runs, pd.DataFrame) else synthetic_runs(runs, seed=seed, **kwargs)
    specs = kwargs.get("factors") or table1_population()
    (path / RUNS_DIR).mkdir(parents=True, exist_ok=True)
    bounds = np.linspace(0, len(frame), max(shards, 1) + 1).astype(int)
    for i, (a, b) in enumerate(zip(bounds[:-1], bounds[1:])):
        table = pa.Table.from_pandas(frame.iloc[a:b], preserve_index=False)
        pq.write_table(table, path / RUNS_DIR / f"part-{i:05d}.parquet")
    counts = frame["status"].value_counts()
    config = {
        "campaign": {
            "name": "synthetic", "scenario": "synthetic", "aircraft": "none",
            "runs": int(len(frame)), "seed": int(seed), "design": "mc",
        },
        "factors": {name: spec.to_dict() for name, spec in specs.items()},
    }
    manifest = {
        "format": MANIFEST_FORMAT,
        "format_version": MANIFEST_FORMAT_VERSION,
        "kind": "campaign",
        "config": config,
        "config_hash": canonical_hash(config),
        "seed": int(seed),
        "runs": int(len(frame)),
        "status_counts": {s: int(counts.get(s, 0)) for s in (STATUS_OK, STATUS_DEPARTED, STATUS_FAILED)},
        "synthetic": True,
    }
    (path / MANIFEST_NAME).write_text(json.dumps(manifest, indent=2))
    return path
