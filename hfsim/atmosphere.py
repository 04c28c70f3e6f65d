"""The scenario's ``[atmosphere]``: a steady head or tail wind, turbulence and a gust.

Everything flies through JSBSim's own models (:meth:`hfsim.sim.Sim.set_atmosphere`); this module
only reads and checks the section, and knows no JSBSim property.

* ``turbulence = "none" | "milspec" | "tustin"``: JSBSim's MIL-F-8785C Dryden (``milspec``) or
  its Tustin-discretised form (``tustin``). Its intensity is ``severity``, the probability of
  exceedance of JSBSim's table, by name (``light`` = index 3, 10^-2; ``moderate`` = 4, 10^-3;
  ``severe`` = 6, 10^-5, as JSBSim's FGWinds documentation maps them) or index 1 to 7, and
  ``wind_at_20ft_mps``, the mean wind 20 ft above the ground that sets the intensity below
  1000 ft (JSBSim blends the two between 1000 and 2000 ft above the ground).
* ``head_wind_mps``: a steady wind along the track, from ahead (negative: a tail wind), the same at
  every height. The flight trims in it at the scenario's airspeed: the air-mass path angle is then
  :func:`air_path_angle_rad` of the ground path (a glide path is a ground path), and
  :meth:`hfsim.sim.Sim.trim` works round JSBSim's initial conditions, which count the wind with
  the opposite sign to the flight's (docs/model.md, "Wind"). A crosswind is refused: a pitch-only
  pilot cannot correct the drift.
* ``gust_up_mps`` from ``gust_start_s``: JSBSim's one-minus-cosine gust, vertical (positive up),
  ramping in over ``gust_ramp_s``, held ``gust_hold_s``, ramping out over ``gust_ramp_s``.

Turbulence is stochastic: it is seeded from the run's seed (``simulation/randomseed``), so the
same row gives the same flight on any worker and after the executive is reset.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from .config_keys import key_names
from .errors import check_integer, check_number, must_be, unknown_name

__all__ = ["Atmosphere", "TURBULENCE_MODELS", "SEVERITIES", "ATMOSPHERE_KEYS", "MAX_HEAD_WIND_MPS",
           "atmosphere_from_table", "air_path_angle_rad"]

TURBULENCE_MODELS = ("none", "milspec", "tustin")
SEVERITIES = {"light": 3, "moderate": 4, "severe": 6}
"""Severity name -> JSBSim's probability-of-exceedance index (FGWinds: 10^-2, 10^-3, 10^-5)."""
ATMOSPHERE_KEYS = key_names("scenario", "atmosphere")
"""The keys of ``[atmosphere]`` (hfsim.config_keys: docs/reference/config.md)."""
MAX_HEAD_WIND_MPS = 30.0
"""The largest head or tail wind accepted (about 58 kt). [m/s]"""


@dataclass(frozen=True)
class Atmosphere:
    """A checked ``[atmosphere]`` section (the default: still air)."""

    head_wind_mps: float = 0.0
    """Steady wind along the track from ahead; negative: a tail wind. [m/s]"""
    turbulence: str = "none"
    severity_index: int = 0
    """JSBSim's probability-of-exceedance index, 0 (none) to 7. [1]"""
    wind_at_20ft_mps: float = 0.0
    """Mean wind 20 ft above the ground, which sets the turbulence below 1000 ft. [m/s]"""
    gust_up_mps: float = 0.0
    """Peak of the vertical one-minus-cosine gust, positive up. [m/s]"""
    gust_start_s: float = 0.0
    gust_ramp_s: float = 1.0
    gust_hold_s: float = 0.0

    @property
    def stochastic(self) -> bool:
        """True where a flight depends on the turbulence's random draws."""
        return self.turbulence != "none" and (self.severity_index > 0 or self.wind_at_20ft_mps > 0)

    @property
    def still(self) -> bool:
        return not self.stochastic and self.gust_up_mps == 0.0 and self.head_wind_mps == 0.0

    def to_dict(self) -> dict[str, object]:
        wind = {"head_wind_mps": self.head_wind_mps} if self.head_wind_mps else {}
        return {**wind, "turbulence": self.turbulence, "severity": self.severity_index,
                "wind_at_20ft_mps": self.wind_at_20ft_mps,
                "gust_up_mps": self.gust_up_mps, "gust_start_s": self.gust_start_s,
                "gust_ramp_s": self.gust_ramp_s, "gust_hold_s": self.gust_hold_s}


def atmosphere_from_table(table: Mapping, field: str = "atmosphere") -> Atmosphere:
    """Check a scenario's ``[atmosphere]`` table; every mistake is one line naming the key."""
    if table.get("crosswind_mps", 0) != 0:
        raise must_be(f"{field}.crosswind_mps", "absent or 0 (a pitch-only pilot cannot correct the drift)", table["crosswind_mps"])
    model = table.get("turbulence", "none")
    if not isinstance(model, str) or model not in TURBULENCE_MODELS:
        raise unknown_name(f"turbulence model in {field}.turbulence", str(model), TURBULENCE_MODELS)
    severity = table.get("severity", 0)
    if isinstance(severity, str):
        if severity not in SEVERITIES:
            raise unknown_name(f"severity in {field}.severity", severity, SEVERITIES)
        severity = SEVERITIES[severity]
    else:
        severity = check_integer(f"{field}.severity", severity, minimum=0, maximum=7)

    def number(key, default, **bounds):
        return float(check_number(f"{field}.{key}", table.get(key, default), **bounds))

    return Atmosphere(
        head_wind_mps=number("head_wind_mps", 0.0, low=-MAX_HEAD_WIND_MPS, high=MAX_HEAD_WIND_MPS,
                             unit="m/s (negative: a tail wind)"),
        turbulence=model,
        severity_index=int(severity),
        wind_at_20ft_mps=number("wind_at_20ft_mps", 0.0, low=0, high=50, unit="m/s"),
        gust_up_mps=number("gust_up_mps", 0.0, low=-30, high=30, unit="m/s"),
        gust_start_s=number("gust_start_s", 0.0, low=0, high=3600, unit="s"),
        gust_ramp_s=number("gust_ramp_s", 1.0, low=0, low_open=True, high=600, unit="s"),
        gust_hold_s=number("gust_hold_s", 0.0, low=0, high=600, unit="s"),
    )


def air_path_angle_rad(ground_path_rad: float, airspeed_mps: float, head_wind_mps: float) -> float:
    """The air-mass flight-path angle that flies a ground path of `ground_path_rad` at a true
    airspeed of `airspeed_mps` in a steady head wind of `head_wind_mps` (negative: a tail wind).

    The ground velocity is the air velocity plus the wind: along the track ``V cos(g_a) - W``, up
    ``V sin(g_a)``, so ``tan(g) = V sin(g_a) / (V cos(g_a) - W)``, whose solution is
    ``g_a = g - asin(W sin(g) / V)``. A head wind makes the air-mass path shallower than the
    ground path (the same descent rate over a lower ground speed); a tail wind steeper. [rad]
    """
    return ground_path_rad - math.asin(head_wind_mps * math.sin(ground_path_rad) / airspeed_mps)
