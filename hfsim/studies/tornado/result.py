"""The tornado's result: the baseline FPI and one swing per factor, from the FPI of every flight."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from ...errors import unknown_name
from ...factors import FACTORS, FACTOR_NAMES
from .config import TornadoConfig
from .design import tornado_points

__all__ = ["CONFIDENCE", "FactorSwing", "TornadoResult", "tornado_from_fpis"]

CONFIDENCE = 0.95
"""Level of the intervals of noise-mode points and swings."""

@dataclass(frozen=True)
class FactorSwing:
    """One factor's bar of the tornado."""

    name: str
    low_value: float
    """The factor's low value. [see glossary]"""
    high_value: float
    """The factor's high value. [see glossary]"""
    fpi_low_m: float
    """FPI with the factor at its low value (mean over replicates). [m]"""
    fpi_high_m: float
    """FPI with the factor at its high value (mean over replicates). [m]"""
    swing_m: float
    """Range of the FPI over low, baseline and high. [m]"""
    fpi_low_ci95_m: float = math.nan
    """Half-width of the 95 % interval of fpi_low_m (NaN with one flight per point). [m]"""
    fpi_high_ci95_m: float = math.nan
    """Half-width of the 95 % interval of fpi_high_m. [m]"""
    swing_ci95_m: float = math.nan
    """Half-width of the 95 % interval of FPI(high) - FPI(low), from paired replicates. [m]"""
    departed_low: int = 0
    """Flights that departed at the low value (left out of the mean)."""
    departed_high: int = 0
    """Flights that departed at the high value (left out of the mean)."""

    @property
    def factor(self):
        return FACTORS[self.name]


@dataclass(frozen=True)
class TornadoResult:
    """A tornado: the baseline FPI and one :class:`FactorSwing` per factor (canonical order)."""

    config: TornadoConfig
    baseline_fpi_m: float
    """FPI at the baseline (mean over replicates). [m]"""
    swings: tuple[FactorSwing, ...]
    flights_per_point: int = 1
    baseline_fpi_ci95_m: float = math.nan
    """Half-width of the 95 % interval of baseline_fpi_m. [m]"""
    departed: int = 0
    """Number of departed flights (left out of their points' means)."""
    departed_baseline: int = 0
    """Flights that departed at the baseline point."""
    wall_time_s: float = math.nan
    """Wall-clock time of the run. [s]"""

    def swing(self, name: str) -> FactorSwing:
        for s in self.swings:
            if s.name == name:
                return s
        raise unknown_name("factor", name, FACTORS)

    def ranking(self) -> tuple[str, ...]:
        """Factor names by swing, largest first (NaN first, ties in canonical order)."""
        order = {n: i for i, n in enumerate(FACTOR_NAMES)}

        def key(s: FactorSwing):
            return (0 if math.isnan(s.swing_m) else 1, -np.nan_to_num(s.swing_m), order[s.name])

        return tuple(s.name for s in sorted(self.swings, key=key))

    def fpis(self) -> dict[tuple[str | None, str], float]:
        """FPI of every point: ``(factor, level) -> FPI``; the baseline is ``(None, "baseline")``. [m]"""
        out: dict[tuple[str | None, str], float] = {(None, "baseline"): self.baseline_fpi_m}
        for s in self.swings:
            out[(s.name, "low")] = s.fpi_low_m
            out[(s.name, "high")] = s.fpi_high_m
        return out

    def to_frame(self):
        """One row per factor, largest swing first: the columns of ``tornado.csv``.

        ``rank``, ``factor``, ``symbol``, ``unit``, ``low_value``, ``baseline_value``,
        ``high_value``, ``fpi_low_m``, ``fpi_baseline_m``, ``fpi_high_m``, ``swing_m``; with
        more than one flight per point also ``replicates`` and the ``*_ci95_m`` half-widths.
        """
        rows = []
        for rank, name in enumerate(self.ranking(), start=1):
            s, f = self.swing(name), FACTORS[name]
            row = {
                "rank": rank,
                "factor": name,
                "symbol": f.symbol,
                "unit": f.unit,
                "low_value": s.low_value,
                "baseline_value": self.config.baseline[name],
                "high_value": s.high_value,
                "fpi_low_m": s.fpi_low_m,
                "fpi_baseline_m": self.baseline_fpi_m,
                "fpi_high_m": s.fpi_high_m,
                "swing_m": s.swing_m,
            }
            if self.flights_per_point > 1:
                row.update(
                    replicates=self.flights_per_point,
                    fpi_low_ci95_m=s.fpi_low_ci95_m,
                    fpi_baseline_ci95_m=self.baseline_fpi_ci95_m,
                    fpi_high_ci95_m=s.fpi_high_ci95_m,
                    swing_ci95_m=s.swing_ci95_m,
                    departed_low=s.departed_low,
                    departed_baseline=self.departed_baseline,
                    departed_high=s.departed_high,
                )
            rows.append(row)
        return pd.DataFrame(rows)

    def to_dict(self) -> dict[str, object]:
        """Plain data (JSON-ready; NaN as null): the config, the baseline FPI, the factors."""
        return {
            "config": self.config.to_dict(),
            "error_mode": self.config.error_mode,
            "flights_per_point": self.flights_per_point,
            "baseline_fpi_m": _json_float(self.baseline_fpi_m),
            "baseline_fpi_ci95_m": _json_float(self.baseline_fpi_ci95_m),
            "departed": self.departed,
            "departed_baseline": self.departed_baseline,
            "ranking": list(self.ranking()),
            "factors": [
                {
                    "name": s.name,
                    "low_value": s.low_value,
                    "high_value": s.high_value,
                    "fpi_low_m": _json_float(s.fpi_low_m),
                    "fpi_high_m": _json_float(s.fpi_high_m),
                    "swing_m": _json_float(s.swing_m),
                    "fpi_low_ci95_m": _json_float(s.fpi_low_ci95_m),
                    "fpi_high_ci95_m": _json_float(s.fpi_high_ci95_m),
                    "swing_ci95_m": _json_float(s.swing_ci95_m),
                    "departed_low": s.departed_low,
                    "departed_high": s.departed_high,
                }
                for s in self.swings
            ],
        }


def _json_float(x: float) -> float | None:
    return None if x is None or math.isnan(x) else float(x)


def _half_width(samples: np.ndarray) -> float:
    """Half-width of the Student-t interval of the mean of `samples` (NaN for fewer than 2)."""
    samples = np.asarray(samples, dtype=float)
    samples = samples[np.isfinite(samples)]
    if samples.size < 2:
        return math.nan

    t = stats.t.ppf(0.5 + CONFIDENCE / 2, samples.size - 1)
    return float(t * samples.std(ddof=1) / math.sqrt(samples.size))


def tornado_from_fpis(
    config: TornadoConfig, fpis_m: np.ndarray, *, wall_time_s: float = math.nan
) -> TornadoResult:
    """Build the result from the FPI of every flight: ``fpis_m[p, r]`` for point p of
    :func:`tornado_points` and replicate r (NaN for a departed flight). [m]

    A point's FPI is the mean over its replicates that did not depart (NaN if all did); the
    interval of a swing uses the replicates that stayed in the envelope at both low and high.
    """
    fpis_m = np.asarray(fpis_m, dtype=float)
    points = tornado_points(config)
    if fpis_m.shape != (len(points), config.flights_per_point):
        raise ValueError(f"fpis_m has shape {fpis_m.shape}; expected {(len(points), config.flights_per_point)}")
    ok = np.isfinite(fpis_m)
    counts = ok.sum(axis=1)
    means = np.where(counts > 0, np.where(ok, fpis_m, 0.0).sum(axis=1) / np.maximum(counts, 1), np.nan)
    lost = (~ok).sum(axis=1)
    base = fpis_m[0]
    swings = []
    for i, name in enumerate(FACTOR_NAMES):
        lo, hi = fpis_m[1 + 2 * i], fpis_m[2 + 2 * i]
        trio = np.array([means[1 + 2 * i], means[0], means[2 + 2 * i]])
        swing = float(trio.max() - trio.min()) if np.all(np.isfinite(trio)) else math.nan
        values = config.values(name)
        swings.append(
            FactorSwing(
                name=name,
                low_value=values["low"],
                high_value=values["high"],
                fpi_low_m=float(means[1 + 2 * i]),
                fpi_high_m=float(means[2 + 2 * i]),
                swing_m=swing,
                fpi_low_ci95_m=_half_width(lo),
                fpi_high_ci95_m=_half_width(hi),
                swing_ci95_m=_half_width(hi - lo),
                departed_low=int(lost[1 + 2 * i]),
                departed_high=int(lost[2 + 2 * i]),
            )
        )
    return TornadoResult(
        config=config,
        baseline_fpi_m=float(means[0]),
        swings=tuple(swings),
        flights_per_point=config.flights_per_point,
        baseline_fpi_ci95_m=_half_width(base),
        departed=int(lost.sum()),
        departed_baseline=int(lost[0]),
        wall_time_s=wall_time_s,
    )


