"""The discrete pilot of Yang et al. (2014): scan, decide, act at events (:mod:`hfsim.pilot`).

It stays in :mod:`hfsim.pilot`, so that its flights are bit for bit those flown before pilot
models were a choice; this module puts it behind the family interface of :mod:`hfsim.pilots`.
"""

from __future__ import annotations

from dataclasses import fields

from ..pilot import PilotAgent, PilotSettings

SETTING_NAMES = tuple(f.name for f in fields(PilotSettings))


def settings_from_mapping(table, field):
    return PilotSettings.from_mapping(table, field=field)


def make_agent(settings, factors, reference, start_time_s, take_over_deg, seed, *, scenario, dt_s):
    return PilotAgent(settings, factors, reference, start_time_s, take_over_deg, seed)
