"""The crossover pilot (McRuer & Jex 1967): delta_hand = K e^(-tau s) H_nm(s) (theta_pec - theta_c).

A pure gain with the processing delay tau = T_RT and second-order neuromuscular dynamics; the
outer altitude loop, scan and options are those of :mod:`hfsim.pilots.continuous`. Defaults
and their sources: docs/pilots.md.
"""

from __future__ import annotations

from .continuous import SHARED_SETTING_NAMES, ContinuousSettings, family

MODEL = "crossover"
SETTING_NAMES = SHARED_SETTING_NAMES
DEFAULTS = ContinuousSettings(model=MODEL, pitch_gain_deg_per_deg=2.0)

settings_from_mapping, make_agent = family(MODEL, DEFAULTS, SETTING_NAMES)
