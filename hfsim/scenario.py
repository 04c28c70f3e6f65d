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

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .atmosphere import ATMOSPHERE_KEYS, Atmosphere, air_path_angle_rad, atmosphere_from_table
from .config_keys import key_names, section_names
from .errors import check_number, must_be, unknown_name
from .performance import FPI_FORMULAS
from .resources import read_toml, resolve
from .tasks import (
    DISTURBANCE_KEYS,
    GLIDESLOPE_KEYS,
    Glidepath,
    MetricSpec as _Metric,
    MetricSpec,
    TASK_KINDS,
    check_worse,
    glidepath_from_table,
    metric_specs,
)

__all__ = ["Scenario", "load_scenario", "FPI_FORMULAS"]

_SHAPES = ("cosine", "ramp")


SCENARIO_KEYS = {name: key_names("scenario", name) for name in section_names("scenario")}
"""The keys of each section of a scenario file (hfsim.config_keys: docs/reference/config.md)."""
_FREE_KEYS = ("metrics",)
"""Sections whose keys are names checked by their own reader (metric names)."""
_KIND_KEYS = {  # keys a task kind refuses: the glide path sets them
    "glideslope": {"trim": ("altitude_m",), "timeline": ("climb_duration_s", "level_duration_s"),
                   "reference": ("shape", "climb_m"), "performance": ("fpi_window_start_s", "fpi_window_end_s"),
                   "disturbance": DISTURBANCE_KEYS},
    "altitude_change": {"glideslope": GLIDESLOPE_KEYS, "disturbance": DISTURBANCE_KEYS,
                        "performance": ("fpi_window_start_height_m", "fpi_window_end_height_m")},
    "pitch_disturbance": {"glideslope": GLIDESLOPE_KEYS, "reference": ("shape", "climb_m"),
                          "timeline": ("climb_duration_s", "level_duration_s"),
                          "performance": ("fpi_window_start_s", "fpi_window_end_s", "fpi_window_start_height_m",
                                          "fpi_window_end_height_m", "fpi_formula")},
}
MAX_PHASE_S = 3600.0
"""The longest a phase (A to B, B to C, C to D) may last: an hour of flight. [s]"""


def _number(table: Mapping, key: str, field: str, default: float, **bounds) -> float:
    return float(check_number(f"{field}.{key}", table.get(key, default), **bounds))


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
    kind: str = "altitude_change"
    """The task: ``altitude_change`` or ``glideslope`` (:mod:`hfsim.tasks`)."""
    glidepath: Glidepath | None = None
    atmosphere: Atmosphere = Atmosphere()
    metrics: tuple[MetricSpec, ...] = ()
    """Extra per-run metrics, each a column of the runs table."""
    fpi_worse: str = "higher"
    disturbance_run_in_s: float = 20.0
    """pitch_disturbance: the run-in from B to the recorded window. [s]"""
    disturbance_window_s: float = 80.0
    """pitch_disturbance: the recorded window (the multisine's period). [s]"""
    fpi_window_start_s: float | None = None
    """Start of the FPI window (None: B). [s]"""
    fpi_window_end_s: float | None = None
    """End of the FPI window (None: D). [s]"""
    fpi_window_start_height_m: float = 300.0
    """Glideslope: the FPI window starts where the path is this high above the threshold. [m]"""
    fpi_window_end_height_m: float = 60.0
    """Glideslope: ... and ends (with the flight) where it is this high. [m]"""

    @property
    def end_time_s(self) -> float:
        """Time of D (a glideslope: the time limit; the flight ends at the window's end). [s]"""
        if self.glidepath is not None:
            return self.glidepath.time_limit_s
        if self.kind == "pitch_disturbance":
            return self.handover_time_s + self.disturbance_run_in_s + self.disturbance_window_s
        return self.handover_time_s + self.climb_duration_s + self.level_duration_s

    @property
    def trim_flight_path_deg(self) -> float:
        """Ground (inertial) flight-path angle of the trim at A: 0, or down the glide path. [deg]"""
        return -self.glidepath.path_angle_deg if self.glidepath is not None else 0.0

    @property
    def air_path_angle_rad(self) -> float:
        """Air-mass flight-path angle of the trim at A, in the scenario's head wind. [rad]"""
        return air_path_angle_rad(self.trim_flight_path_deg * math.pi / 180.0, self.airspeed_mps,
                                  self.atmosphere.head_wind_mps)

    def metric_columns(self) -> dict[str, dict[str, object]]:
        """The extra columns of the runs table: name -> {worse, unit[, band]}."""
        return {m.name: m.to_dict() for m in self.metrics}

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
        """Climb rate of the reference (on a glide path: its descent at the trim airspeed). [m/s]"""
        if self.glidepath is not None:
            return self.airspeed_mps * math.sin(self.air_path_angle_rad)  # the same in still air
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
            **self._task_dict(),
        }

    def _task_dict(self) -> dict:
        """What a task kind, an atmosphere or metrics add (nothing for the paper's scenario)."""
        out: dict = {}
        if self.kind != "altitude_change":
            out["task"] = {"kind": self.kind}
        if self.kind == "pitch_disturbance":
            out["disturbance"] = {"run_in_s": self.disturbance_run_in_s, "window_s": self.disturbance_window_s}
        if self.glidepath is not None:
            g = self.glidepath
            out["glideslope"] = {"threshold_distance_m": g.threshold_distance_m,
                                 "threshold_elevation_m": g.threshold_elevation_m,
                                 "path_angle_deg": g.path_angle_deg, "time_limit_s": g.time_limit_s}
        if not self.atmosphere.still:
            out["atmosphere"] = self.atmosphere.to_dict()
        if self.metrics:
            out["metrics"] = self.metric_columns()
        return out


def _table(data: Mapping, key: str, where: str) -> Mapping:
    value = data.get(key, {})
    if not isinstance(value, Mapping):
        raise must_be(where, "a table", value)
    return value


MAX_WIND_PER_AIRSPEED = 0.4
"""The largest head or tail wind, as a fraction of the trim airspeed: JSBSim's initial airspeed
vector in a wind is the wanted one plus twice the wind (hfsim.sim.Sim.trim), which must still point
ahead (at half the airspeed it points nowhere, and the trim fails)."""


def scenario_from_dict(data: Mapping, default_name: str = "scenario", *, field: str = "") -> Scenario:
    """Validate a scenario's TOML tables; an unknown section or key is an error with a
    did-you-mean, as a misspelt key would otherwise leave its default in place unnoticed.

    Errors name a key by its section (``reference.climb_m``), after `field` where given (the
    tables' place in another file: ``variants.climb.scenario.reference.climb_m``)."""

    def at(section: str) -> str:
        return f"{field}.{section}" if field else section

    for key in data:
        if key not in SCENARIO_KEYS:
            raise unknown_name(f"section in {field or 'the scenario file'}", str(key), SCENARIO_KEYS)
    tables = {name: _table(data, name, at(name)) for name in SCENARIO_KEYS}
    for name, table in tables.items():
        if name in _FREE_KEYS:
            continue
        for key in table:
            if key not in SCENARIO_KEYS[name]:
                raise unknown_name(f"key in [{at(name)}]", str(key), SCENARIO_KEYS[name])
    kind = tables["task"].get("kind", "altitude_change")
    if not isinstance(kind, str) or kind not in TASK_KINDS:
        raise unknown_name(f"task kind in {at('task')}.kind", str(kind), TASK_KINDS)
    for name, keys in _KIND_KEYS[kind].items():
        for key in keys:
            if key in tables[name]:
                raise must_be(f"{at(name)}.{key}", f"absent under task.kind = {kind!r}", tables[name][key])
    head, trim, timeline = tables["scenario"], tables["trim"], tables["timeline"]
    ref, perf = tables["reference"], tables["performance"]
    shape = ref.get("shape", "cosine")
    if shape not in _SHAPES:
        raise unknown_name(f"shape in {at('reference')}.shape", str(shape), _SHAPES)
    formula = perf.get("fpi_formula", "rmse")
    if formula not in FPI_FORMULAS:
        raise unknown_name(f"formula in {at('performance')}.fpi_formula", str(formula), FPI_FORMULAS)
    phase = dict(high=MAX_PHASE_S, unit="s")
    glidepath = glidepath_from_table(tables["glideslope"], at("glideslope")) if kind == "glideslope" else None
    default_altitude_m = 3000.0
    if glidepath is not None:
        default_altitude_m = glidepath.threshold_elevation_m + glidepath.start_height_m
    default_handover_s = {"altitude_change": 10.0, "glideslope": 2.0, "pitch_disturbance": 5.0}[kind]
    disturbance = tables["disturbance"]
    run_in_s = _number(disturbance, "run_in_s", at("disturbance"), 20.0, low=0, high=600, unit="s")
    window_s = _number(disturbance, "window_s", at("disturbance"), 80.0, low=10, high=1200, unit="s")
    metrics = metric_specs(tables["metrics"], kind, at("metrics"))
    if kind == "pitch_disturbance" and "pitch_rms_error_rad" not in {m.name for m in metrics}:
        metrics = (_Metric("pitch_rms_error_rad"), *metrics)  # the task's own metric
    scenario = Scenario(
        name=str(head.get("name", default_name)),
        description=str(head.get("description", "")),
        altitude_m=_number(trim, "altitude_m", at("trim"), default_altitude_m, low=0, low_open=True, high=20_000, unit="m"),
        airspeed_mps=_number(trim, "airspeed_mps", at("trim"), 263.0, low=0, low_open=True, high=700, unit="m/s"),
        heading_deg=_number(trim, "heading_deg", at("trim"), 0.0, low=-360, high=360, unit="deg"),
        handover_time_s=_number(timeline, "handover_time_s", at("timeline"), default_handover_s, low=0, **phase),
        climb_duration_s=_number(timeline, "climb_duration_s", at("timeline"), 30.0, low=0, low_open=True, **phase),
        level_duration_s=_number(timeline, "level_duration_s", at("timeline"), 30.0, low=0, **phase),
        climb_m=_number(ref, "climb_m", at("reference"), 100.0, low=-10_000, high=10_000, unit="m"),
        shape=str(shape),
        fpi_sample_rate_hz=_number(perf, "fpi_sample_rate_hz", at("performance"), 10.0, low=0, low_open=True,
                                   high=120, unit="Hz"),
        fpi_formula=str(formula),
        kind=kind,
        glidepath=glidepath,
        atmosphere=atmosphere_from_table(tables["atmosphere"], at("atmosphere")),
        metrics=metrics,
        disturbance_run_in_s=run_in_s,
        disturbance_window_s=window_s,
        fpi_worse=check_worse(f"{at('performance')}.fpi_worse", perf.get("fpi_worse", "higher")),
    )
    wind = scenario.atmosphere.head_wind_mps
    if wind and kind == "pitch_disturbance":
        raise must_be(f"{at('atmosphere')}.head_wind_mps", "absent or 0 under task.kind = 'pitch_disturbance' "
                      "(hfsim identify's trim flies in still air)", wind)
    if abs(wind) > MAX_WIND_PER_AIRSPEED * scenario.airspeed_mps:
        raise must_be(f"{at('atmosphere')}.head_wind_mps", f"at most {MAX_WIND_PER_AIRSPEED:g} times trim.airspeed_mps in "
                      f"size, <= {MAX_WIND_PER_AIRSPEED * scenario.airspeed_mps:g} [m/s]", wind)
    return _with_window(scenario, perf, at("performance"))


def _with_window(sc: Scenario, perf: Mapping, where: str = "performance") -> Scenario:
    """The FPI window, checked against the flight: it must lie inside it."""
    if sc.glidepath is not None:
        top = sc.glidepath.start_height_m
        start = _number(perf, "fpi_window_start_height_m", where, min(300.0, top), low=0,
                        high=top, unit="m (the path's height above the threshold at A)")
        end = _number(perf, "fpi_window_end_height_m", where, min(60.0, start), low=0,
                      high=start, unit="m (at most the window's start height)")
        return dataclasses.replace(sc, fpi_window_start_height_m=start, fpi_window_end_height_m=end)
    if "fpi_window_start_s" not in perf and "fpi_window_end_s" not in perf:
        return sc
    end_flight = sc.end_time_s
    start = _number(perf, "fpi_window_start_s", where, sc.handover_time_s, low=sc.handover_time_s,
                    high=end_flight, unit="s (within the pilot's part of the flight, B to D)")
    end = _number(perf, "fpi_window_end_s", where, end_flight, low=start, low_open=True,
                  high=end_flight, unit="s (after the window's start and by the end of the flight, D)")
    return dataclasses.replace(sc, fpi_window_start_s=start, fpi_window_end_s=end)


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read a scenario by name (``paper``) or path."""
    path = resolve("scenario", name_or_path)
    return scenario_from_dict(read_toml(path, "scenario"), default_name=path.stem)
