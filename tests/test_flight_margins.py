"""The departure margins a flight records (real JSBSim): the extremes at the envelope's samples."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hfsim.aircraft import load_aircraft
from hfsim.analysis.margin import margin_score
from hfsim.factors import table2_baseline
from hfsim.flight import Flyer
from hfsim.pilot import PilotSettings

pytestmark = pytest.mark.jsbsim

DEPARTING = dict(dwell_time_s=0.474, pitch_observation_error_rad=0.0288, altitude_observation_error_m=-3.0416,
                 altitude_threshold_m=2.5137, reaction_time_s=0.4465, elevator_motor_error_deg=3.5263)
"""A run of the paper campaign that departs (its load factor below -3 g)."""
PULL_UP = dict(dwell_time_s=0.1, pitch_observation_error_rad=0.0, altitude_observation_error_m=-900.0,
               altitude_threshold_m=0.5, reaction_time_s=0.1, elevator_motor_error_deg=0.0)
HARD_HANDS = PilotSettings(pitch_kp_deg_per_deg=4.0, max_pitch_command_offset_deg=30.0)
SIGNALS = ("altitude_m", "pitch_rad", "roll_rad", "alpha_rad", "airspeed_mps")


def _score(result, fpm_m=120.0):
    row = {"fpi_m": [result.fpi_m], "status": [result.status], "nz_min_g": [result.nz_min_g],
           "nz_max_g": [result.nz_max_g]}
    row.update({k: [getattr(result, k)] for k in ("alpha_min_rad", "alpha_max_rad", "max_abs_pitch_rad",
                                                  "max_abs_roll_rad", "airspeed_min_mps", "altitude_min_m")})
    return margin_score(row, load_aircraft("f16").envelope, fpm_m)


def test_the_margins_are_the_extremes_of_the_samples_the_envelope_checks():
    result = Flyer(signals=SIGNALS).fly(table2_baseline())
    tr = result.trajectory  # sampled at the same samples as the envelope's test
    assert result.alpha_min_rad == tr["alpha_rad"].min() and result.alpha_max_rad == tr["alpha_rad"].max()
    assert result.max_abs_pitch_rad == np.abs(tr["pitch_rad"]).max()
    assert result.max_abs_roll_rad == np.abs(tr["roll_rad"]).max()
    assert result.airspeed_min_mps == tr["airspeed_mps"].min()
    assert result.altitude_min_m == tr["altitude_m"].min()
    score = _score(result)
    assert result.status == "ok" and score.y[0] == pytest.approx(max(result.fpi_m / 120.0, score.y[0]))
    assert 0.0 < score.y[0] < 1.0 and not score.legacy


def test_a_departure_below_the_load_limit_scores_its_margin_not_inf():
    result = Flyer().fly(DEPARTING)
    assert result.status == "departed" and result.reason.startswith("load factor -")
    score = _score(result)
    assert 1.0 < score.terms["nz_min"][0] < math.inf
    assert score.y[0] == score.terms["nz_min"][0]  # the other terms are below 1


def test_a_departure_for_load_factor_scores_its_nz_term_above_one():
    result = Flyer(pilot=HARD_HANDS).fly(PULL_UP)
    assert result.status == "departed"
    score = _score(result)
    assert score.terms["nz_max"][0] > 1.0 and math.isfinite(score.y[0])
