"""The precision pilot (McRuer et al. 1965): the crossover pilot with McRuer's lead-lag,
delta_hand = K (T_L s + 1)/(T_I s + 1) e^(-tau s) H_nm(s) (theta_pec - theta_c).

The defaults of T_L and T_I are the adaptation McRuer's verbal adjustment rules predict on the
F-16's pitch plant: the lag cancels the plant's zero (T_I = 1/1.355 s) and the lead its first pole
(T_L = 1/5.23 s), so that the pilot-plus-plant loop is K/s-like near crossover; and its gain adapts
to its delay (``gain_rule = "phase_margin"``, 45 deg): with the fixed K = 3.5, 5 of 500 Table 1
pilots (all with T_RT >= 0.45 s) departed. Defaults and their sources: docs/pilots.md.
"""

from __future__ import annotations

from .continuous import SHARED_SETTING_NAMES, ContinuousSettings, family

MODEL = "precision"
SETTING_NAMES = (*SHARED_SETTING_NAMES, "lead_time_constant_s", "lag_time_constant_s")
DEFAULTS = ContinuousSettings(model=MODEL, gain_rule="phase_margin", pitch_gain_deg_per_deg=3.5,
                              lead_time_constant_s=0.19, lag_time_constant_s=0.74)

settings_from_mapping, make_agent = family(MODEL, DEFAULTS, SETTING_NAMES)
