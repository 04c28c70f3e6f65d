"""Task kinds as data: the scenario's ``[task] kind``, the glide path, and the per-run metrics.

* ``altitude_change`` (the default, the paper's task): ``[timeline]`` and ``[reference]`` as
  they always were; its datasets are bit for bit those flown before task kinds existed.
* ``glideslope``: an ILS-style approach, longitudinal only (:class:`Glidepath`). The reference
  is a function of the aircraft's along-track position, not of time, so a head wind or a speed
  change keeps the path right. The flight trims on the path at the approach speed with the
  autothrottle holding it, and ends where the path reaches the FPI window's lower end: flare and
  touchdown are out of scope.
* ``pitch_disturbance``: the compensatory task of ``hfsim identify`` as a campaign task
  (:mod:`hfsim.studies.identify.task`): sum-of-sines forcing at the hand, theta_c the trim pitch.
  Its metric is ``pitch_rms_error_rad`` (always a column); its ``fpi_m`` is NaN.

Lateral tasks are out of scope: every pilot model flies the elevator only.

Metrics are data too: ``[performance]`` names the FPI's formula and window, and ``[metrics.NAME]``
asks for extra columns of the runs table, each with its unit in its name and a direction
(``worse = "higher" | "lower"``, default higher) that ``hfsim analyze --label-column`` uses.
This module knows no JSBSim: the flight hands it sampled arrays.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .errors import check_number, must_be, unknown_name
from .units import DEG_PER_DOT, DEG_PER_RAD, RAD_PER_DEG

__all__ = ["TASK_KINDS", "DOT_DEG", "Glidepath", "MetricSpec", "METRICS", "metric_specs",
           "compute_metrics", "WORSE"]

TASK_KINDS = ("altitude_change", "glideslope", "pitch_disturbance")
DOT_DEG = DEG_PER_DOT
"""One dot of glideslope deviation: 0.35 deg of angular error, so the indicator's 2-dot full
scale is 0.7 deg (the ICAO Annex 10 glide path sector of +-0.7 deg for a 3 deg path, about 0.12
of the path angle per dot). [deg]"""
WORSE = ("higher", "lower")

GLIDESLOPE_KEYS = ("threshold_distance_m", "threshold_elevation_m", "path_angle_deg", "time_limit_s")
MAX_PATH_ANGLE_DEG = 10.0
DISTURBANCE_KEYS = ("run_in_s", "window_s")
"""[disturbance]: the run-in after the hand-over (default 20 s) and the recorded window (80 s)."""


@dataclass(frozen=True)
class Glidepath:
    """The glide path of a ``glideslope`` task.

    Along-track position x is measured from point A (the trim point) along the scenario's
    heading; the runway threshold is at ``threshold_distance_m``. The path passes through the
    threshold at its elevation and rises at ``path_angle_deg`` away from it; its angular
    deviation is seen from the threshold (the glideslope antenna is taken at the threshold).
    """

    threshold_distance_m: float
    """Along-track distance from A to the runway threshold. [m]"""
    threshold_elevation_m: float
    """Elevation of the threshold above mean sea level (JSBSim's terrain is put there). [m]"""
    path_angle_deg: float = 3.0
    time_limit_s: float = 600.0
    """A flight that has not reached the window's lower end by then departs. [s]"""

    @property
    def tan_gamma(self) -> float:
        return math.tan(self.path_angle_deg * RAD_PER_DEG)

    @property
    def start_height_m(self) -> float:
        """The path's height above the threshold at A. [m]"""
        return self.threshold_distance_m * self.tan_gamma

    def path_altitude_m(self, x_m):
        """The path's altitude (mean sea level) at along-track position x. [m]"""
        return self.threshold_elevation_m + (self.threshold_distance_m - np.asarray(x_m, dtype=float)) * self.tan_gamma

    def position_at_height_m(self, height_m: float) -> float:
        """The along-track position where the path is `height_m` above the threshold. [m]"""
        return self.threshold_distance_m - height_m / self.tan_gamma

    def deviation_m(self, altitude_m, x_m):
        """Vertical deviation from the path, positive above. [m]"""
        return np.asarray(altitude_m, dtype=float) - self.path_altitude_m(x_m)

    def deviation_dots(self, altitude_m, x_m):
        """Angular deviation seen from the threshold, in dots (1 dot = DOT_DEG), positive above. [dots]"""
        dist = np.maximum(self.threshold_distance_m - np.asarray(x_m, dtype=float), 1.0)
        height = np.asarray(altitude_m, dtype=float) - self.threshold_elevation_m
        angle_deg = np.arctan2(height, dist) * DEG_PER_RAD - self.path_angle_deg
        return angle_deg / DOT_DEG


def glidepath_from_table(table: Mapping, field: str = "glideslope") -> Glidepath:
    angle = table.get("path_angle_deg", 3.0)
    if not isinstance(angle, (int, float)) or isinstance(angle, bool) or not 0 < angle <= MAX_PATH_ANGLE_DEG:
        raise must_be(f"{field}.path_angle_deg", f"a number > 0 and <= {MAX_PATH_ANGLE_DEG:g} [deg]", angle)
    if "threshold_distance_m" not in table:
        raise must_be(f"{field}.threshold_distance_m", "given (the along-track distance from A to the "
                      "threshold) [m]", None)
    return Glidepath(
        threshold_distance_m=float(check_number(f"{field}.threshold_distance_m", table["threshold_distance_m"],
                                                low=100, high=200_000, unit="m")),
        threshold_elevation_m=float(check_number(f"{field}.threshold_elevation_m",
                                                 table.get("threshold_elevation_m", 0.0), low=-500,
                                                 high=5000, unit="m")),
        path_angle_deg=float(angle),
        time_limit_s=float(check_number(f"{field}.time_limit_s", table.get("time_limit_s", 600.0),
                                        low=1, high=3600, unit="s")),
    )


# --- metrics --------------------------------------------------------------------------------


@dataclass(frozen=True)
class MetricDef:
    """A metric hfsim can compute: its unit, meaning and the tasks it applies to."""

    unit: str
    meaning: str
    tasks: tuple[str, ...]
    options: tuple[str, ...] = ()


METRICS: dict[str, MetricDef] = {
    "glideslope_rms_dots": MetricDef("dots", "RMS angular deviation from the glide path over the FPI window.",
                                     ("glideslope",)),
    "glideslope_max_abs_dots": MetricDef("dots", "Largest |angular deviation| over the FPI window.",
                                         ("glideslope",)),
    "time_outside_band_s": MetricDef(
        "s", "Time within the FPI window with the deviation outside the band (band_dots on a glideslope, "
        "band_m on the others).", TASK_KINDS, ("band_dots", "band_m")),
    "pitch_rms_error_rad": MetricDef("rad", "RMS of pitch minus the commanded pitch over the FPI window.",
                                     TASK_KINDS),
}
"""Extra per-run metrics by column name. The runs table always has ``fpi_m``,
``max_abs_altitude_error_m``, ``nz_min_g`` and ``nz_max_g``."""


@dataclass(frozen=True)
class MetricSpec:
    """One extra metric the scenario asks for: a float64 column of the runs table."""

    name: str
    worse: str = "higher"
    band: float | None = None
    """The band of ``time_outside_band_s``, in dots (glideslope) or metres."""

    @property
    def unit(self) -> str:
        return METRICS[self.name].unit

    def to_dict(self) -> dict[str, object]:
        out: dict[str, object] = {"worse": self.worse, "unit": self.unit}
        if self.band is not None:
            out["band"] = self.band
        return out


def check_worse(field: str, value: object) -> str:
    if value not in WORSE:
        raise must_be(field, '"higher" or "lower"', value)
    return str(value)


def metric_specs(table: Mapping, kind: str, field: str = "metrics") -> tuple[MetricSpec, ...]:
    """The ``[metrics]`` section: ``[metrics.NAME]`` tables (``worse``, and a metric's options)."""
    out = []
    for name, options in table.items():
        if name not in METRICS:
            raise unknown_name(f"metric in [{field}]", str(name), METRICS)
        if not isinstance(options, Mapping):
            raise must_be(f"{field}.{name}", "a table (worse = ..., and the metric's options)", options)
        known = ("worse", *METRICS[name].options)
        for key in options:
            if key not in known:
                raise unknown_name(f"key in [{field}.{name}]", str(key), known)
        if kind not in METRICS[name].tasks:
            raise must_be(f"{field}.{name}", f"a metric of the tasks {list(METRICS[name].tasks)}", kind)
        band = None
        if name == "time_outside_band_s":
            want = "band_dots" if kind == "glideslope" else "band_m"
            other = "band_m" if want == "band_dots" else "band_dots"
            if other in options:
                raise must_be(f"{field}.{name}.{other}", f"absent on a {kind!r} task (give {want})", options[other])
            band = float(check_number(f"{field}.{name}.{want}", options.get(want, 1.0), low=0, low_open=True))
        out.append(MetricSpec(str(name), check_worse(f"{field}.{name}.worse", options.get("worse", "higher")), band))
    return tuple(out)


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x))) if x.size else math.nan


def compute_metrics(specs, *, window: np.ndarray, time_s: np.ndarray, deviation_m: np.ndarray,
                    deviation_dots: np.ndarray | None, pitch_error_rad: np.ndarray | None,
                    period_s: float) -> dict[str, float]:
    """The extra metrics of one flight from its samples (`window` selects those of the FPI window)."""
    out: dict[str, float] = {}
    for spec in specs:
        if spec.name == "glideslope_rms_dots":
            out[spec.name] = _rms(deviation_dots[window])
        elif spec.name == "glideslope_max_abs_dots":
            d = deviation_dots[window]
            out[spec.name] = float(np.max(np.abs(d))) if d.size else math.nan
        elif spec.name == "time_outside_band_s":
            d = deviation_dots[window] if deviation_dots is not None else deviation_m[window]
            out[spec.name] = float(np.count_nonzero(np.abs(d) > spec.band) * period_s)
        elif spec.name == "pitch_rms_error_rad":
            out[spec.name] = _rms(pitch_error_rad[window]) if pitch_error_rad is not None else math.nan
    return out
