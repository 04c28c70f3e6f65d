"""The gain rule of the continuous pilots: ``fixed`` (the setting's K) or ``phase_margin``.

``phase_margin`` picks, for each run's processing delay tau = T_RT, the K that gives the pitch loop
``L = K Y(jw) Yc(jw)`` the target phase margin, where Y is the family's pilot shape (delay,
lead-lag, neuromuscular dynamics; K = 1) and Yc the airframe's identified pitch plant: the
lowest frequency at which the phase of ``Y Yc`` reaches ``-180 deg + PM`` is the crossover, and
``K = 1/|Y Yc|`` there. K is a pure function of (settings, T_RT, plant), so every executor flies
the same K bit for bit; the manifest pins the settings and the plant.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .plant import F16_PITCH_PLANT, PitchPlant

__all__ = ["effective_settings", "pilot_shape", "phase_margin_gain"]


def pilot_shape(settings, delay_s: float, w_rad_s) -> np.ndarray:
    """The family's pilot at unit gain, as implemented: delay, lead-lag, H_nm. [deg/deg]"""
    s = 1j * np.asarray(w_rad_s, dtype=float)
    y = np.exp(-delay_s * s)
    if settings.model == "precision":
        y = y * (settings.lead_time_constant_s * s + 1) / (settings.lag_time_constant_s * s + 1)
    if settings.neuromuscular_model == "second_order":
        wn, z = settings.neuromuscular_frequency_rad_s, settings.neuromuscular_damping
        y = y * wn * wn / (s * s + 2 * z * wn * s + wn * wn)
    else:
        y = y / (settings.neuromuscular_time_constant_s * s + 1)
    return y


def phase_margin_gain(settings, delay_s: float, plant: PitchPlant = F16_PITCH_PLANT) -> float:
    """K giving the loop ``settings.target_phase_margin_deg`` of phase margin. [deg/deg]"""
    w = np.logspace(-1.5, 1.5, 3001)
    shape = pilot_shape(settings, delay_s, w) * -plant.response(w)
    phase = np.degrees(np.unwrap(np.angle(shape)))
    phase -= 360.0 * np.round((phase[0] + 90.0) / 360.0)
    target = -180.0 + settings.target_phase_margin_deg
    below = np.nonzero(phase <= target)[0]
    if below.size == 0 or below[0] == 0:
        return math.nan
    i = below[0]
    f = (target - phase[i - 1]) / (phase[i] - phase[i - 1])
    logw = np.log(w[i - 1]) + f * (np.log(w[i]) - np.log(w[i - 1]))
    mag = np.interp(logw, np.log(w[i - 1:i + 1]), np.log(np.abs(shape[i - 1:i + 1])))
    return float(math.exp(-mag))


def effective_settings(settings, factors):
    """The settings a flight flies: with ``gain_rule = "phase_margin"`` K set for its T_RT."""
    if settings.gain_rule == "fixed":
        return settings
    gain = phase_margin_gain(settings, float(factors["reaction_time_s"]), settings.plant())
    return replace(settings, gain_rule="fixed", pitch_gain_deg_per_deg=gain)
