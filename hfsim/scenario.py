"""Scenario: the points A-B-C-D of the altitude-tracking task and its reference trajectory.

- **A** (t = 0): trimmed straight and level; altitude hold and autothrottle engaged.
- **B** (``handover_time_s``): the altitude hold is disengaged and the pilot takes the elevator.
- **B -> C** (``climb_duration_s``): the reference climbs by ``climb_m``.
- **C -> D** (``level_duration_s``): the reference is level; the flight ends at D.

The paper does not give the reference's shape. hfsim's default climb is a half-cosine,
``h_ref = h_A + climb_m (1 - cos(pi tau)) / 2`` with ``tau = (t - t_B) / climb_duration_s``: it
starts and ends with zero climb rate, so a pilot can follow it without an instant change of
flight path, and 100 m in 30 s peaks at 5.2 m/s (a 1.1 deg climb at 263 m/s). ``shape = "ramp"``
gives a constant-rate climb instead. The expected pitch is the trim pitch plus the reference's
flight-path angle.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .config_keys import key as config_key
from .config_keys import key_names, section_names
from .errors import check_number, must_be, unknown_name
from .performance import FPI_FORMULAS
from .resources import read_toml, resolve

__all__ = ["Scenario", "load_scenario", "FPI_FORMULAS"]

_SHAPES = ("cosine", "ramp")


SCENARIO_KEYS = {name: key_names("scenario", name) for name in section_names("scenario")}
"""The keys of each section of a scenario file (hfsim.config_keys: docs/reference/config.md)."""
MAX_PHASE_S = 3600.0
"""The longest a phase (A to B, B to C, C to D) may last: an hour of flight. [s]"""


def _number(table: Mapping, key: str, field: str, **bounds) -> float:
    """The number `key` of the section `field`, its default the key table's."""
    return float(check_number(f"{field}.{key}", table.get(key, config_key("scenario", field, key).default), **bounds))


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. Times from A. [s]"""

    name: str
    altitude_m: float
    """Trim altitude at A (mean sea level). [m]"""
    airspeed_mps: float
    """Trim and autothrottle true airspeed. [m/s]"""
    heading_deg: float
    handover_time_s: float
    climb_duration_s: float
    level_duration_s: float
    climb_m: float
    """Altitude gained by the reference from B to C (negative: a descent). [m]"""
    shape: str
    fpi_sample_rate_hz: float
    fpi_formula: str
    description: str = ""

    @property
    def end_time_s(self) -> float:
        """Time of D. [s]"""
        return self.handover_time_s + self.climb_duration_s + self.level_duration_s

    def reference_altitude_m(self, time_s):
        """The reference altitude (the hold altitude before B), for a time or an array. [m]"""
        if isinstance(time_s, (int, float)):
            tau = min(max((time_s - self.handover_time_s) / self.climb_duration_s, 0.0), 1.0)
            frac = 0.5 * (1.0 - math.cos(math.pi * tau)) if self.shape == "cosine" else tau
            return self.altitude_m + self.climb_m * frac
        t = np.asarray(time_s, dtype=float)
        tau = np.clip((t - self.handover_time_s) / self.climb_duration_s, 0.0, 1.0)
        frac = 0.5 * (1.0 - np.cos(np.pi * tau)) if self.shape == "cosine" else tau
        return self.altitude_m + self.climb_m * frac

    def reference_climb_rate_mps(self, time_s: float) -> float:
        """Climb rate of the reference. [m/s]"""
        t = time_s - self.handover_time_s
        if t <= 0.0 or t >= self.climb_duration_s:
            return 0.0
        if self.shape == "cosine":
            tau = t / self.climb_duration_s
            return self.climb_m * 0.5 * math.pi * math.sin(math.pi * tau) / self.climb_duration_s
        return self.climb_m / self.climb_duration_s

    def reference_flight_path_rad(self, time_s: float) -> float:
        """Flight-path angle of the reference at the scenario's airspeed. [rad]"""
        ratio = self.reference_climb_rate_mps(time_s) / self.airspeed_mps
        return math.asin(max(-1.0, min(1.0, ratio)))

    def to_dict(self) -> dict:
        return {
            "scenario": {"name": self.name, "description": self.description},
            "trim": {"altitude_m": self.altitude_m, "airspeed_mps": self.airspeed_mps,
                     "heading_deg": self.heading_deg},
            "timeline": {"handover_time_s": self.handover_time_s,
                         "climb_duration_s": self.climb_duration_s,
                         "level_duration_s": self.level_duration_s},
            "reference": {"shape": self.shape, "climb_m": self.climb_m},
            "performance": {"fpi_sample_rate_hz": self.fpi_sample_rate_hz,
                            "fpi_formula": self.fpi_formula},
        }


def _table(data: Mapping, key: str) -> Mapping:
    value = data.get(key, {})
    if not isinstance(value, Mapping):
        raise must_be(key, "a table", value)
    return value


def scenario_from_dict(data: Mapping, default_name: str = "scenario") -> Scenario:
    """Validate a scenario's TOML tables; an unknown section or key is an error with a
    did-you-mean, as a misspelt key would otherwise leave its default in place unnoticed."""
    for key in data:
        if key not in SCENARIO_KEYS:
            raise unknown_name("section in the scenario file", str(key), SCENARIO_KEYS)
    tables = {name: _table(data, name) for name in SCENARIO_KEYS}
    for name, table in tables.items():
        for key in table:
            if key not in SCENARIO_KEYS[name]:
                raise unknown_name(f"key in [{name}]", str(key), SCENARIO_KEYS[name])
    head, trim, timeline = tables["scenario"], tables["trim"], tables["timeline"]
    ref, perf = tables["reference"], tables["performance"]
    shape = ref.get("shape", config_key("scenario", "reference", "shape").default)
    if shape not in _SHAPES:
        raise unknown_name("shape in reference.shape", str(shape), _SHAPES)
    formula = perf.get("fpi_formula", config_key("scenario", "performance", "fpi_formula").default)
    if formula not in FPI_FORMULAS:
        raise unknown_name("formula in performance.fpi_formula", str(formula), FPI_FORMULAS)
    phase = dict(high=MAX_PHASE_S, unit="s")
    return Scenario(
        name=str(head.get("name", default_name)),
        description=str(head.get("description", "")),
        altitude_m=_number(trim, "altitude_m", "trim", low=0, low_open=True, high=20_000, unit="m"),
        airspeed_mps=_number(trim, "airspeed_mps", "trim", low=0, low_open=True, high=700, unit="m/s"),
        heading_deg=_number(trim, "heading_deg", "trim", low=-360, high=360, unit="deg"),
        handover_time_s=_number(timeline, "handover_time_s", "timeline", low=0, **phase),
        climb_duration_s=_number(timeline, "climb_duration_s", "timeline", low=0, low_open=True, **phase),
        level_duration_s=_number(timeline, "level_duration_s", "timeline", low=0, **phase),
        climb_m=_number(ref, "climb_m", "reference", low=-10_000, high=10_000, unit="m"),
        shape=str(shape),
        fpi_sample_rate_hz=_number(perf, "fpi_sample_rate_hz", "performance", low=0, low_open=True,
                                   high=120, unit="Hz"),
        fpi_formula=str(formula),
    )


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read a scenario by name (``paper``) or path."""
    path = resolve("scenario", name_or_path)
    return scenario_from_dict(read_toml(path, "scenario"), default_name=path.stem)
