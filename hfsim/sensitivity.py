"""One-at-a-time sensitivity (the paper's Fig 3 tornado) and its regression baseline.

The layers, pvlib style:

* :class:`TornadoConfig` reads and validates the settings (``data/campaigns/tornado.toml``):
  the Table 2 baseline, the +-fraction (20 %), the number of replicates R, the seed, the
  flight (scenario, aircraft, ``[pilot]``);
* :func:`tornado_tasks` turns it into :class:`hfsim.campaign.worker.RunTask` objects: the
  baseline point, then each factor alone at its low and at its high value, the others at the
  baseline;
* :func:`run_tornado` maps them through a campaign executor (local processes or Dask) and returns
  a :class:`TornadoResult` (``.to_frame()``, ``.to_dict()``);
* :func:`compare_tornado` checks a result against a stored one (:func:`read_baseline`) and
  returns a :class:`TornadoComparison`; :func:`write_baseline` stores one;
* :func:`plot_tornado` draws a result.

Each point of the tornado is one flight when the error factors are per-flight constants
(``pilot.error_mode = "bias"``, the default: the flight is deterministic). With
``error_mode = "noise"`` each point is the mean FPI of R replicate flights that use common random
numbers: replicate r has the same seed, ``SeedSequence(seed, spawn_key=(r,))``, at every point,
so the noise that is common to all points cancels out of the differences between them. The
interval of a point is the 95 % Student-t interval of its mean; the interval of a swing is that
of the paired differences FPI(high) - FPI(low) over the replicates.

A factor's swing is the range of the FPI over its three points (low, baseline, high): it equals
``|FPI(high) - FPI(low)|`` when the FPI is monotone in the factor. Factors are ranked by swing,
largest first; a swing that is NaN (a point whose every flight departed) ranks first. A departed
flight has no FPI: with bias errors its point's FPI is NaN; with noise errors it is left out of
its point's mean and counted (``departed_low``, ``departed_baseline``, ``departed_high``).
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import ConfigError, HfsimError, check_integer, check_name, must_be, unknown_name
from .factors import FACTOR_NAMES, FACTORS, table2_baseline, validate_factor_values
from .pilot import PilotSettings
from .resources import read_toml, resolve

__all__ = [
    "ATOL_M",
    "BASELINE_FORMAT",
    "RTOL",
    "ComparisonRow",
    "FactorSwing",
    "TornadoComparison",
    "TornadoConfig",
    "TornadoPoint",
    "TornadoResult",
    "compare_tornado",
    "load_tornado",
    "plot_tornado",
    "write_tornado",
    "read_baseline",
    "run_tornado",
    "tornado_from_fpis",
    "tornado_points",
    "tornado_tasks",
    "write_baseline",
]

logger = logging.getLogger(__name__)

RTOL = 5e-3
"""Default relative tolerance of the baseline check (0.5 % of the reference FPI)."""
ATOL_M = 0.05
"""Default absolute tolerance of the baseline check. [m]"""

CONFIDENCE = 0.95
"""Level of the intervals of noise-mode points and swings."""

ROOT = "tornado"
"""Prefix of field names in errors about the tornado file."""

_SECTIONS = ("tornado", "baseline", "pilot")
_TORNADO_KEYS = ("name", "scenario", "aircraft", "fraction", "replicates", "seed")
_DEFAULTS = {"scenario": "paper", "aircraft": "f16", "fraction": 0.2, "replicates": 20, "seed": 2014}
LEVELS = ("low", "baseline", "high")


def _tidy(value: float) -> float:
    """Round to 12 significant digits, so that 0.02 * 0.8 is the 0.016 of Table 2."""
    return float(f"{value:.12g}")


# -- configuration ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class TornadoConfig:
    """A validated tornado. Build it with :func:`load_tornado` or :meth:`from_dict`."""

    name: str
    scenario: str
    aircraft: str
    baseline: dict[str, float]
    """The baseline value of each factor, in canonical order (Table 2 unless given). [see glossary]"""
    fraction: float = 0.2
    """Each factor's low and high values are ``baseline * (1 -+ fraction)``. [1]"""
    replicates: int = 20
    """R: flights per point with ``pilot.error_mode = "noise"`` (one flight per point with bias)."""
    seed: int = 2014
    """Entropy of the replicates' SeedSequence; replicate r uses spawn key (r,) at every point."""
    pilot: dict[str, object] | None = field(default=None)
    """The ``[pilot]`` table as written (validated by ``hfsim.pilot.PilotSettings``), or None."""

    @classmethod
    def from_dict(cls, data: Mapping[str, object], *, default_name: str | None = None) -> TornadoConfig:
        """Validate a mapping in the TOML layout (``{"tornado": {...}, "baseline": {...}, ...}``).

        A campaign file (one with a ``[campaign]`` section) is read too: its scenario, aircraft,
        seed and ``[pilot]`` table, with the Table 2 baseline and +-20 %.
        """
        if not isinstance(data, Mapping):
            raise must_be(ROOT, "a table", data)
        if "campaign" in data and "tornado" not in data:
            return cls._from_campaign(data, default_name)
        for key in data:
            if key not in _SECTIONS:
                raise unknown_name("section in the tornado file", str(key), _SECTIONS)
        head = data.get("tornado", {})
        if not isinstance(head, Mapping):
            raise must_be(ROOT, "a table", head)
        for key in head:
            if key not in _TORNADO_KEYS:
                raise unknown_name(f"key in [{ROOT}]", str(key), _TORNADO_KEYS)
        head = {**_DEFAULTS, **head}
        if "name" not in head:
            head["name"] = default_name or ROOT
        return cls(
            name=check_name(f"{ROOT}.name", head["name"]),
            scenario=check_name(f"{ROOT}.scenario", head["scenario"]),
            aircraft=check_name(f"{ROOT}.aircraft", head["aircraft"]),
            baseline=_baseline(data.get("baseline", {})),
            fraction=_fraction(head["fraction"]),
            replicates=check_integer(f"{ROOT}.replicates", head["replicates"], minimum=1),
            seed=check_integer(f"{ROOT}.seed", head["seed"], minimum=0),
            pilot=PilotSettings.checked_table(data.get("pilot"), field=f"{ROOT}.pilot"),
        )

    @classmethod
    def _from_campaign(cls, data: Mapping[str, object], default_name: str | None) -> TornadoConfig:
        from .campaign.config import CampaignConfig

        campaign = CampaignConfig.from_dict(data, default_name=default_name)
        return cls(
            name=campaign.name,
            scenario=campaign.scenario,
            aircraft=campaign.aircraft,
            baseline=table2_baseline(),
            seed=campaign.seed,
            pilot=campaign.pilot,
        )

    @property
    def error_mode(self) -> str:
        """``bias`` or ``noise``: the pilot's error mode (``[pilot] error_mode``)."""
        return str((self.pilot or {}).get("error_mode", "bias"))

    @property
    def flights_per_point(self) -> int:
        """R with noise errors, 1 with bias errors (a bias flight is deterministic)."""
        return self.replicates if self.error_mode == "noise" else 1

    def values(self, name: str) -> dict[str, float]:
        """The low, baseline and high value of one factor. [see glossary]"""
        if name not in FACTORS:
            raise unknown_name("factor", name, FACTORS)
        b = self.baseline[name]
        return {"low": _tidy(b * (1.0 - self.fraction)), "baseline": b, "high": _tidy(b * (1.0 + self.fraction))}

    def to_dict(self) -> dict[str, object]:
        """The TOML layout as plain data; ``from_dict(to_dict())`` gives an equal config."""
        data: dict[str, object] = {
            "tornado": {
                "name": self.name,
                "scenario": self.scenario,
                "aircraft": self.aircraft,
                "fraction": self.fraction,
                "replicates": self.replicates,
                "seed": self.seed,
            },
            "baseline": dict(self.baseline),
        }
        if self.pilot is not None:
            data["pilot"] = dict(self.pilot)
        return data

    def replace(self, **changes: object) -> TornadoConfig:
        """A copy with some ``[tornado]`` keys, ``baseline`` or ``pilot`` changed, validated."""
        data = self.to_dict()
        for key, value in changes.items():
            if key in _TORNADO_KEYS:
                data["tornado"][key] = value
            elif key == "baseline":
                data["baseline"] = {**data["baseline"], **dict(value)}
            elif key == "pilot":
                if value is None:
                    data.pop("pilot", None)
                else:
                    data["pilot"] = dict(value)
            else:
                raise unknown_name("tornado field", key, (*_TORNADO_KEYS, "baseline", "pilot"))
        return TornadoConfig.from_dict(data)


def _fraction(value: object) -> float:
    name = f"{ROOT}.fraction"
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise must_be(name, "a number > 0 and < 1", value)
    if not 0.0 < value < 1.0:
        raise must_be(name, "> 0 and < 1", value)
    return float(value)


def _baseline(value: object) -> dict[str, float]:
    name = f"{ROOT}.baseline"
    if not isinstance(value, Mapping):
        raise must_be(name, "a table of factor values", value)
    for key in value:
        if key not in FACTORS:
            raise unknown_name(f"factor in {name}", str(key), FACTORS)
    return validate_factor_values({**table2_baseline(), **value}, field=name)


def load_tornado(path_or_name: str | Path = "tornado") -> TornadoConfig:
    """Read a tornado TOML file, or a shipped one by name (``"tornado"``, or a campaign's)."""
    path = resolve("campaign", path_or_name)
    return TornadoConfig.from_dict(read_toml(path, "tornado"), default_name=path.stem)


# -- points and tasks ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class TornadoPoint:
    """One point of the tornado: a factor at a level (``baseline`` has factor None)."""

    factor: str | None
    level: str
    factors: dict[str, float]
    """All six factor values of the point. [see glossary]"""


def tornado_points(config: TornadoConfig) -> list[TornadoPoint]:
    """The baseline, then each factor at its low and at its high value (the others at baseline)."""
    points = [TornadoPoint(None, "baseline", dict(config.baseline))]
    for name in FACTOR_NAMES:
        values = config.values(name)
        for level in ("low", "high"):
            points.append(TornadoPoint(name, level, {**config.baseline, name: values[level]}))
    return points


def tornado_tasks(config: TornadoConfig, *, flyer_factory=None) -> list:
    """The flights of the tornado as campaign tasks: point p, replicate r is run ``p * R + r``.

    Replicate r has the seed ``SeedSequence(config.seed, spawn_key=(r,))`` at every point
    (common random numbers).
    """
    from .campaign.worker import FlightSpec, RunTask

    spec = FlightSpec(
        scenario=config.scenario,
        aircraft=config.aircraft,
        pilot=config.pilot,
        trajectories=False,
        flyer_factory=flyer_factory,
    )
    r_count = config.flights_per_point
    tasks = []
    for p, point in enumerate(tornado_points(config)):
        values = tuple(float(point.factors[n]) for n in FACTOR_NAMES)
        for r in range(r_count):
            tasks.append(RunTask(run_id=p * r_count + r, factors=values, seed_entropy=config.seed,
                                 spawn_key=(r,), spec=spec))
    return tasks


# -- results --------------------------------------------------------------------------------------------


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
        import pandas as pd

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
    from scipy import stats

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


def run_tornado(
    config: TornadoConfig | str | Path = "tornado",
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    dask_local: int | None = None,
    quiet: bool = True,
    flyer_factory=None,
    progress=None,
) -> TornadoResult:
    """Fly the tornado through a campaign executor and return its result.

    Give at most one of `workers` (local processes, default one per core), `scheduler` (a Dask
    scheduler address) and `dask_local` (a Dask LocalCluster of that many workers). `quiet=False`
    shows a progress bar (`progress`: a caller's bar to count the flights on instead).
    `flyer_factory` replaces the JSBSim flight (tests). A flight that
    fails (an error in the flight, not a departure) raises :class:`HfsimError`.
    """
    from .campaign.executors import make_executor
    from .campaign.progress import shown
    from .schema import STATUS_DEPARTED, STATUS_FAILED

    if not isinstance(config, TornadoConfig):
        config = load_tornado(config)
    executor = make_executor(workers=workers, scheduler=scheduler, dask_local=dask_local)
    if flyer_factory is None:
        from .aircraft import load_aircraft
        from .scenario import load_scenario

        load_scenario(config.scenario)
        load_aircraft(config.aircraft)
    tasks = tornado_tasks(config, flyer_factory=flyer_factory)
    r_count = config.flights_per_point
    fpis = np.full((len(tasks) // r_count, r_count), np.nan)
    start = time.perf_counter()
    with executor, shown(progress, config.name, len(tasks), 0, Counter(), quiet=quiet) as bar:
        outcomes = executor.map_unordered(tasks)
        try:
            for outcome in outcomes:
                bar.update(outcome)
                row = outcome.row
                if row["status"] == STATUS_FAILED:
                    raise HfsimError(f"tornado flight {outcome.run_id} failed: {row['error']}")
                p, r = divmod(outcome.run_id, r_count)
                fpis[p, r] = math.nan if row["status"] == STATUS_DEPARTED else float(row["fpi_m"])
        finally:
            outcomes.close()
    result = tornado_from_fpis(config, fpis, wall_time_s=time.perf_counter() - start)
    if result.departed:
        logger.warning("%d of %d tornado flights departed; they are left out of their points' means",
                       result.departed, len(tasks))
    return result


# -- the baseline file ------------------------------------------------------------------------------------

BASELINE_FORMAT = "hfsim-tornado-baseline"
BASELINE_FORMAT_VERSION = 1


def _versions() -> dict[str, str]:
    from . import package_versions

    return package_versions("jsbsim", "numpy")


def write_baseline(result: TornadoResult, path: str | Path, *, command: str) -> Path:
    """Store `result` as a baseline JSON file with the versions that made it and `command`, the
    command line that regenerates it."""
    path = Path(path)
    data = {
        "format": BASELINE_FORMAT,
        "format_version": BASELINE_FORMAT_VERSION,
        "command": command,
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "versions": _versions(),
        **result.to_dict(),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    tmp.replace(path)
    return path


@dataclass(frozen=True)
class StoredTornado:
    """A baseline file, read back: the result it holds and its provenance."""

    result: TornadoResult
    command: str
    versions: dict[str, str]
    created_utc: str
    path: Path


def _float_or_nan(where: str, value: object) -> float:
    if value is None:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise must_be(where, "a number or null", value)
    return float(value)


def read_baseline(path: str | Path) -> StoredTornado:
    """Read a baseline file written by :func:`write_baseline`; any defect is a one-line ConfigError."""
    path = Path(path)
    where = f"baseline file {str(path)!r}"
    if not path.is_file():
        raise ConfigError(f"{where} does not exist (write one with --update)")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{where} is not valid JSON: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{where} cannot be read: {exc}") from None
    if not isinstance(data, dict) or data.get("format") != BASELINE_FORMAT:
        got = data.get("format") if isinstance(data, dict) else data
        raise ConfigError(f"{where} is not a tornado baseline: its format must be {BASELINE_FORMAT!r}; got {got!r}")
    for key in ("config", "factors", "baseline_fpi_m", "versions", "command"):
        if key not in data:
            raise ConfigError(f"{where} is not a tornado baseline: it has no {key!r}")
    try:
        config = TornadoConfig.from_dict(data["config"])
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    factors = data["factors"]
    if not isinstance(factors, list) or sorted(f.get("name") for f in factors if isinstance(f, dict)) != sorted(FACTOR_NAMES):
        raise ConfigError(f"{where}: factors must be a list of the six factors; got {factors!r:.80}")
    swings = []
    for i, f in enumerate(sorted(factors, key=lambda f: FACTOR_NAMES.index(f["name"]))):
        def field_(key, i=i):
            return f"{where}: factors[{i}].{key}"

        try:
            swings.append(
                FactorSwing(
                    name=f["name"],
                    low_value=_float_or_nan(field_("low_value"), f["low_value"]),
                    high_value=_float_or_nan(field_("high_value"), f["high_value"]),
                    fpi_low_m=_float_or_nan(field_("fpi_low_m"), f["fpi_low_m"]),
                    fpi_high_m=_float_or_nan(field_("fpi_high_m"), f["fpi_high_m"]),
                    swing_m=_float_or_nan(field_("swing_m"), f["swing_m"]),
                    fpi_low_ci95_m=_float_or_nan(field_("fpi_low_ci95_m"), f.get("fpi_low_ci95_m")),
                    fpi_high_ci95_m=_float_or_nan(field_("fpi_high_ci95_m"), f.get("fpi_high_ci95_m")),
                    swing_ci95_m=_float_or_nan(field_("swing_ci95_m"), f.get("swing_ci95_m")),
                    departed_low=int(f.get("departed_low", 0)),
                    departed_high=int(f.get("departed_high", 0)),
                )
            )
        except KeyError as exc:
            raise ConfigError(f"{where}: factors[{i}] has no {exc.args[0]!r}") from None
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{where}: factors[{i}] is malformed: {exc}") from None
    try:
        result = TornadoResult(
            config=config,
            baseline_fpi_m=_float_or_nan(f"{where}: baseline_fpi_m", data["baseline_fpi_m"]),
            swings=tuple(swings),
            flights_per_point=int(data.get("flights_per_point", 1)),
            baseline_fpi_ci95_m=_float_or_nan(f"{where}: baseline_fpi_ci95_m", data.get("baseline_fpi_ci95_m")),
            departed=int(data.get("departed", 0)),
            departed_baseline=int(data.get("departed_baseline", 0)),
        )
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where} is malformed: {exc}") from None
    versions = data["versions"] if isinstance(data["versions"], dict) else {}
    return StoredTornado(result, str(data["command"]), {str(k): str(v) for k, v in versions.items()},
                         str(data.get("created_utc", "")), path)


# -- comparison -------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ComparisonRow:
    """One point of the tornado, now against the reference."""

    factor: str | None
    level: str
    reference_fpi_m: float
    """[m]"""
    fpi_m: float
    """[m]"""
    tolerance_m: float
    """``atol_m + rtol * |reference_fpi_m|``. [m]"""

    @property
    def change_m(self) -> float:
        """fpi_m - reference_fpi_m. [m]"""
        return self.fpi_m - self.reference_fpi_m

    @property
    def change_rel(self) -> float:
        """change_m / |reference_fpi_m|. [1]"""
        return self.change_m / abs(self.reference_fpi_m) if self.reference_fpi_m else math.inf

    @property
    def within(self) -> bool:
        if math.isnan(self.reference_fpi_m) or math.isnan(self.fpi_m):
            return math.isnan(self.reference_fpi_m) and math.isnan(self.fpi_m)
        return abs(self.change_m) <= self.tolerance_m

    @property
    def label(self) -> str:
        return "baseline" if self.factor is None else f"{FACTORS[self.factor].symbol} {self.level}"


@dataclass(frozen=True)
class TornadoComparison:
    """A tornado checked against a reference: every point's FPI, the ranking, the settings."""

    rows: tuple[ComparisonRow, ...]
    reference_ranking: tuple[str, ...]
    ranking: tuple[str, ...]
    rtol: float
    atol_m: float
    """[m]"""
    point_differences: tuple[str, ...] = ()
    """Factor values of the points that differ from the reference's (the points are not the same)."""
    notes: tuple[str, ...] = ()
    """Other differences (flight settings, versions): they do not fail a check by themselves."""

    @property
    def moved(self) -> tuple[ComparisonRow, ...]:
        return tuple(r for r in self.rows if not r.within)

    @property
    def ranking_same(self) -> bool:
        return self.ranking == self.reference_ranking

    @property
    def passed(self) -> bool:
        return self.ranking_same and not self.moved and not self.point_differences

    def to_frame(self):
        """One row per point: ``point``, ``reference_fpi_m``, ``fpi_m``, ``change_m``,
        ``change_rel``, ``tolerance_m``, ``within``."""
        import pandas as pd

        return pd.DataFrame(
            [
                {"point": r.label, "factor": r.factor, "level": r.level, "reference_fpi_m": r.reference_fpi_m,
                 "fpi_m": r.fpi_m, "change_m": r.change_m, "change_rel": r.change_rel,
                 "tolerance_m": r.tolerance_m, "within": r.within}
                for r in self.rows
            ]
        )

    def report(self) -> str:
        """A plain-text table of every point and the verdict (what the CLI prints)."""
        def sym(names):
            return " > ".join(FACTORS[n].symbol for n in names)

        lines = [
            (f"{'point':<14}{'reference [m]':>15}{'now [m]':>12}{'change [m]':>12}{'change':>10}"
             f"{'tol [m]':>9}  status"),
        ]
        for r in self.rows:
            rel = "" if not math.isfinite(r.change_rel) else f"{100 * r.change_rel:+.2f} %"
            lines.append(
                f"{r.label:<14}{r.reference_fpi_m:>15.4f}{r.fpi_m:>12.4f}{r.change_m:>+12.4f}{rel:>10}"
                f"{r.tolerance_m:>9.3f}  {'ok' if r.within else 'MOVED'}"
            )
        lines.append("")
        lines.append(f"ranking now       {sym(self.ranking)}")
        lines.append(f"ranking reference {sym(self.reference_ranking)}"
                     f"  ({'same' if self.ranking_same else 'CHANGED'})")
        for d in self.point_differences:
            lines.append(f"point values differ: {d}")
        for n in self.notes:
            lines.append(f"note: {n}")
        tol = f"|change| <= {self.atol_m:g} m + {self.rtol:g} * |reference|"
        if self.passed:
            lines.append(f"tornado check passed: {len(self.rows)} of {len(self.rows)} FPIs within tolerance ({tol}), ranking unchanged")
        else:
            why = []
            if self.moved:
                why.append(f"{len(self.moved)} of {len(self.rows)} FPIs moved beyond tolerance ({tol})")
            if not self.ranking_same:
                why.append("the ranking changed")
            if self.point_differences:
                why.append("the points' factor values differ from the reference's")
            lines.append("tornado check FAILED: " + "; ".join(why))
        return "\n".join(lines)


def _points_of(result: TornadoResult) -> dict[tuple[str | None, str], float]:
    """Factor value of each point ((None, baseline) excluded)."""
    out = {}
    for s in result.swings:
        out[(s.name, "low")] = s.low_value
        out[(s.name, "baseline")] = result.config.baseline[s.name]
        out[(s.name, "high")] = s.high_value
    return out


def compare_tornado(
    result: TornadoResult,
    reference: TornadoResult | StoredTornado,
    *,
    rtol: float = RTOL,
    atol_m: float = ATOL_M,
) -> TornadoComparison:
    """Check `result` against `reference`: each FPI within ``atol_m + rtol * |reference|``, the
    same ranking, and the same factor values at every point. [m]"""
    if isinstance(rtol, bool) or not isinstance(rtol, (int, float)) or not (rtol >= 0 and math.isfinite(rtol)):
        raise must_be("rtol", ">= 0", rtol)
    if isinstance(atol_m, bool) or not isinstance(atol_m, (int, float)) or not (atol_m >= 0 and math.isfinite(atol_m)):
        raise must_be("atol_m", ">= 0", atol_m)
    notes: list[str] = []
    if isinstance(reference, StoredTornado):
        mine = _versions()
        for dist, version in reference.versions.items():
            if mine.get(dist) != version:
                notes.append(f"the reference was made with {dist} {version}; this is {dist} {mine.get(dist)}")
        reference = reference.result
    ref_fpis, fpis = reference.fpis(), result.fpis()
    rows = tuple(
        ComparisonRow(factor, level, ref_fpis[(factor, level)], fpis[(factor, level)],
                      atol_m + rtol * abs(ref_fpis[(factor, level)]) if math.isfinite(ref_fpis[(factor, level)]) else atol_m)
        for (factor, level) in ref_fpis
    )
    differences = []
    ref_points, points = _points_of(reference), _points_of(result)
    for key, ref_value in ref_points.items():
        if not math.isclose(points[key], ref_value, rel_tol=1e-12, abs_tol=1e-15):
            differences.append(f"{key[0]} {key[1]} is {points[key]:g}; the reference's is {ref_value:g}")
    a, b = result.config.to_dict(), reference.config.to_dict()
    for key in ("scenario", "aircraft"):
        if a["tornado"][key] != b["tornado"][key]:
            notes.append(f"{key} is {a['tornado'][key]!r}; the reference's is {b['tornado'][key]!r}")
    if result.flights_per_point > 1 or reference.flights_per_point > 1:
        for key in ("replicates", "seed"):
            if a["tornado"][key] != b["tornado"][key]:
                notes.append(f"{key} is {a['tornado'][key]!r}; the reference's is {b['tornado'][key]!r}")
    pa, pb = a.get("pilot") or {}, b.get("pilot") or {}
    for key in sorted(set(pa) | set(pb)):
        if pa.get(key) != pb.get(key):
            notes.append(f"pilot.{key} is {pa.get(key, 'the default')!r}; the reference's is {pb.get(key, 'the default')!r}")
    return TornadoComparison(
        rows=rows,
        reference_ranking=reference.ranking(),
        ranking=result.ranking(),
        rtol=float(rtol),
        atol_m=float(atol_m),
        point_differences=tuple(differences),
        notes=tuple(notes),
    )


# -- figure ------------------------------------------------------------------------------------------------


def plot_tornado(result: TornadoResult, path: str | Path | None = None, *, title: str | None = None):
    """The tornado (the paper's Fig 3): one bar per factor from its FPI at low to its FPI at high,
    largest swing at the top, the baseline FPI as a vertical line. Noise-mode intervals are
    drawn as error bars. Returns the figure (closed once saved to `path`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(result.ranking())[::-1]  # matplotlib draws the first bar at the bottom
    base = result.baseline_fpi_m
    fig, ax = plt.subplots(figsize=(9, 0.62 * len(names) + 1.8))
    y = np.arange(len(names))
    height = 0.6
    labelled: set[str] = set()
    lows_highs: list[float] = [base]
    for yi, name in zip(y, names):
        s, f = result.swing(name), FACTORS[name]
        bars = [("low", s.fpi_low_m, s.fpi_low_ci95_m, "C0"), ("high", s.fpi_high_m, s.fpi_high_ci95_m, "C3")]
        # both on one side of the baseline: the farther bar first, so the nearer one shows on top
        bars.sort(key=lambda b: -abs(b[1] - base) if math.isfinite(b[1]) else 0.0)
        for level, fpi, ci, color in bars:
            if not math.isfinite(fpi):
                continue
            left, width = min(base, fpi), abs(fpi - base)
            ax.barh(yi, width, left=left, height=height, color=color, alpha=0.85,
                    label=None if level in labelled else f"factor at its {level} value")
            labelled.add(level)
            if math.isfinite(ci):
                offset = 0.13 if level == "low" else -0.13
                ax.errorbar(fpi, yi + offset, xerr=ci, color="k", lw=0.8, capsize=3)
            lows_highs.extend([fpi - (ci if math.isfinite(ci) else 0.0), fpi + (ci if math.isfinite(ci) else 0.0)])
        value_text = f"{s.low_value:g} / {s.high_value:g} {f.unit}"
        swing_text = "departed" if math.isnan(s.swing_m) else f"swing {s.swing_m:.2f} m"
        if result.flights_per_point > 1 and (s.departed_low or s.departed_high):
            swing_text += f"\ndeparted {s.departed_low} / {s.departed_high} of {result.flights_per_point}"
        ax.annotate(f"{value_text}\n{swing_text}", (1.0, yi), xycoords=("axes fraction", "data"),
                    xytext=(6, 0), textcoords="offset points", va="center", fontsize=8, color="0.25")
    ax.axvline(base, color="k", lw=1.0, ls="--", label=f"baseline FPI {base:.2f} m")
    ax.set_yticks(y, [FACTORS[n].axis_label for n in names], fontsize=9)
    ax.set_xlabel("flight performance index FPI [m]")
    lo, hi = min(lows_highs), max(lows_highs)
    pad = 0.06 * (hi - lo) if hi > lo else 1.0
    ax.set_xlim(lo - pad, hi + pad)
    ax.grid(axis="x", alpha=0.3)
    mode = ("bias errors: one flight per point" if result.flights_per_point == 1
            else f"noise errors: mean of {result.flights_per_point} flights, 95 % intervals")
    pct = f"{100 * result.config.fraction:g} %"
    ax.set_title(title or f"Tornado: each factor at baseline -{pct} and +{pct}, the others at baseline\n({mode})",
                 fontsize=10)
    handles, labels = ax.get_legend_handles_labels()
    order = sorted(range(len(labels)), key=lambda i: ("baseline" not in labels[i], "high" in labels[i]))
    ax.legend([handles[i] for i in order], [labels[i] for i in order], loc="upper center",
              bbox_to_anchor=(0.5, -0.13), ncol=3, fontsize=8, frameon=False)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120, bbox_inches="tight")
        plt.close(fig)
    return fig


def write_tornado(result: TornadoResult, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``tornado.csv`` and ``tornado.png`` into `out_dir`; return their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    result.to_frame().to_csv(out / "tornado.csv", index=False)
    plot_tornado(result, out / "tornado.png")
    return out / "tornado.csv", out / "tornado.png"
