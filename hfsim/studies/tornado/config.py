"""The tornado's settings: ``data/campaigns/tornado.toml`` (Table 2, +-20 %), read and validated here.

The Table 2 baseline, the +-fraction (20 %), the number of replicates R, the seed, and the flight
(scenario, aircraft, ``[pilot]``). A campaign file is read too: its flight, with Table 2 and +-20 %.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ... import pilots
from ...campaign.config import CampaignConfig, check_flyer, head_table
from ...errors import check_integer, check_name, check_number, must_be, unknown_name
from ...factors import FACTORS, table2_baseline, validate_factor_values
from ...resources import read_toml, resolve
from ...scenario import load_scenario
from ...seeds import check_seed_value
from .settings import ATOL_M, RTOL

__all__ = ["ATOL_M", "RTOL", "LEVELS", "TornadoConfig", "level_labels", "load_tornado", "population_tornado",
           "study_tornado", "tidy"]


ROOT = "tornado"
"""Prefix of field names in errors about the tornado file."""

_SECTIONS = ("tornado", "baseline", "low", "high", "pilot")
_TORNADO_KEYS = ("name", "scenario", "aircraft", "fraction", "replicates", "seed", "flyer")
_DEFAULTS = {"aircraft": "f16", "fraction": 0.2, "replicates": 20, "seed": 2014}
LEVELS = ("low", "baseline", "high")
MAX_REPLICATES = 100_000
"""The most flights per point (13 points: 1.3 million flights)."""


def tidy(value: float) -> float:
    """Round to 12 significant digits, so that 0.02 * 0.8 is the 0.016 of Table 2."""
    return float(f"{value:.12g}")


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
    """The ``[pilot]`` table as written (validated by ``hfsim.pilots``: its ``model`` picks the family), or None."""
    low: dict[str, float] | None = None
    """Each factor's low value, where it is not ``baseline * (1 - fraction)`` (``hfsim study``
    without a ``[tornado]`` section: the population's 25 % quantile). [see glossary]"""
    high: dict[str, float] | None = None
    """Each factor's high value (the population's 75 % quantile, with `low`). [see glossary]"""
    flyer: str | None = None
    """A flyer factory by import path flying instead of JSBSim (tests; :attr:`CampaignConfig.flyer`), or None."""

    @classmethod
    def from_dict(cls, data: Mapping[str, object], *, default_name: str | None = None) -> TornadoConfig:
        """Validate a mapping in the TOML layout (``{"tornado": {...}, "baseline": {...}, ...}``).

        A campaign file (one with a ``[campaign]`` section) is read too: its scenario, aircraft,
        seed and ``[pilot]`` table, with the Table 2 baseline and +-20 %.
        """
        if not isinstance(data, Mapping):
            raise must_be(ROOT, "a table", data)
        if "campaign" in data:
            return cls._from_campaign(data, default_name)
        for key in data:
            if key not in _SECTIONS:
                raise unknown_name("section in the tornado file", str(key), _SECTIONS)
        head = head_table(data, ROOT, _TORNADO_KEYS, _DEFAULTS)
        if "name" not in head:
            head["name"] = default_name or ROOT
        return cls(
            name=check_name(f"{ROOT}.name", head["name"]),
            scenario=check_name(f"{ROOT}.scenario", head["scenario"]),
            aircraft=check_name(f"{ROOT}.aircraft", head["aircraft"]),
            baseline=_baseline(data.get("baseline", {})),
            fraction=_fraction(head["fraction"]),
            replicates=check_integer(f"{ROOT}.replicates", head["replicates"], minimum=1, maximum=MAX_REPLICATES),
            seed=check_seed_value(f"{ROOT}.seed", head["seed"]),
            pilot=pilots.checked_table(data.get("pilot"), field=f"{ROOT}.pilot"),
            low=_levels("low", data.get("low")),
            high=_levels("high", data.get("high")),
            flyer=check_flyer(f"{ROOT}.flyer", head.get("flyer")),
        )

    @classmethod
    def _from_campaign(cls, data: Mapping[str, object], default_name: str | None) -> TornadoConfig:
        """A campaign's flight, with its ``[tornado]`` section's baseline, fraction and
        replicates (Table 2 and +-20 % without one)."""
        campaign = CampaignConfig.from_dict(data, default_name=default_name)
        table = data.get("tornado") or {}
        if not isinstance(table, Mapping):
            raise must_be("campaign.tornado", "a table", table)
        head = {k: v for k, v in table.items() if k != "baseline"}
        for key in head:
            if key not in ("fraction", "replicates"):
                raise unknown_name("key in [campaign.tornado]", str(key), ("fraction", "replicates", "baseline"))
        return cls(
            name=campaign.name,
            scenario=campaign.scenario,
            aircraft=campaign.aircraft,
            baseline=_baseline(table.get("baseline", {})),
            fraction=_fraction(head.get("fraction", _DEFAULTS["fraction"])),
            replicates=check_integer(f"{ROOT}.replicates", head.get("replicates", _DEFAULTS["replicates"]),
                                     minimum=1, maximum=MAX_REPLICATES),
            seed=campaign.seed,
            pilot=campaign.pilot,
            flyer=campaign.flyer,
        )

    @property
    def error_mode(self) -> str:
        """``bias`` or ``noise``: the pilot's error mode (``[pilot] error_mode``)."""
        return str((self.pilot or {}).get("error_mode", "bias"))

    @property
    def stochastic_atmosphere(self) -> bool:
        """True where the scenario's ``[atmosphere]`` has turbulence (each flight a random draw)."""
        return load_scenario(self.scenario).atmosphere.stochastic

    @property
    def flights_per_point(self) -> int:
        """R with noise errors or a turbulent atmosphere, 1 otherwise (a bias flight in still or
        steady air is deterministic)."""
        return self.replicates if self.error_mode == "noise" or self.stochastic_atmosphere else 1

    def values(self, name: str) -> dict[str, float]:
        """The low, baseline and high value of one factor. [see glossary]"""
        if name not in FACTORS:
            raise unknown_name("factor", name, FACTORS)
        b = self.baseline[name]
        low = self.low[name] if self.low else tidy(b * (1.0 - self.fraction))
        high = self.high[name] if self.high else tidy(b * (1.0 + self.fraction))
        return {"low": low, "baseline": b, "high": high}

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
        if self.flyer is not None:
            data["tornado"]["flyer"] = self.flyer
        if self.pilot is not None:
            data["pilot"] = dict(self.pilot)
        for level in ("low", "high"):
            if getattr(self, level) is not None:
                data[level] = dict(getattr(self, level))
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
    return check_number(f"{ROOT}.fraction", value, low=0.0, high=1.0, low_open=True, high_open=True)


def _levels(level: str, value: object) -> dict[str, float] | None:
    """The ``[low]`` or ``[high]`` table: every factor's value at that level (None when absent)."""
    if value is None:
        return None
    name = f"{ROOT}.{level}"
    if not isinstance(value, Mapping) or set(value) != set(FACTORS):
        raise must_be(name, "a table of every factor's value", value)
    return validate_factor_values(dict(value), field=name)


def study_tornado(campaign: str | Path, tornado: str | Path | None, config) -> TornadoConfig:
    """The tornado of a study of the campaign config `config` (read from `campaign`): the named
    tornado file (`hfsim paper`: Table 2), else the config's ``[tornado]`` section, else the
    population's medians and 25 %/75 % quantiles (:func:`population_tornado`)."""
    if tornado is not None:
        return load_tornado(tornado)
    path = resolve("campaign", campaign)
    if "tornado" in read_toml(path, "campaign"):
        return load_tornado(path)
    return population_tornado(config)


def level_labels(config: TornadoConfig) -> tuple[str, str]:
    """What the low and high values are, for a report's headers (``-20 %``, ``25 % quantile``)."""
    if config.low is not None:
        return "25 % quantile", "75 % quantile"
    pct = f"{100 * config.fraction:g} %"
    return f"-{pct}", f"+{pct}"


def population_tornado(campaign) -> TornadoConfig:
    """The tornado of a campaign config's population: the baseline is each factor's median, its
    low and high values the 25 % and 75 % quantiles (a constant factor has no swing; +-20 % of
    a zero median would be none either). The campaign's flight and seed."""
    quantiles = {name: [float(v) for v in spec.ppf([0.25, 0.5, 0.75])] for name, spec in campaign.factors.items()}
    return TornadoConfig(
        name=campaign.name, scenario=campaign.scenario, aircraft=campaign.aircraft,
        baseline=validate_factor_values({n: q[1] for n, q in quantiles.items()}, field=f"{ROOT}.baseline"),
        seed=campaign.seed, pilot=campaign.pilot,
        low={n: q[0] for n, q in quantiles.items()}, high={n: q[2] for n, q in quantiles.items()},
    )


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


