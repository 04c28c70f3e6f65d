"""The margin score from a runs table (no flights)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hfsim.analysis.margin import margin_score
from hfsim.errors import ConfigError

ENVELOPE = {"alpha_min_deg": -10.0, "alpha_max_deg": 45.0, "max_abs_pitch_deg": 60.0, "max_abs_roll_deg": 60.0,
            "min_altitude_m": 300.0, "nz_min_g": -3.0, "nz_max_g": 9.0}
D = math.pi / 180


def _runs(**over):
    base = {"fpi_m": [60.0], "status": ["ok"], "nz_min_g": [-1.5], "nz_max_g": [3.0], "alpha_min_rad": [-2 * D],
            "alpha_max_rad": [9 * D], "max_abs_pitch_rad": [12 * D], "max_abs_roll_rad": [0.0],
            "airspeed_min_mps": [250.0], "altitude_min_m": [2900.0]}
    base.update({k: [v] for k, v in over.items()})
    return base


@pytest.mark.parametrize("column, value, term, expected", [
    ("fpi_m", 150.0, "fpi", 1.25), ("nz_min_g", -3.3, "nz_min", 1.1), ("nz_max_g", 9.9, "nz_max", 1.1),
    ("alpha_min_rad", -11 * D, "alpha_min", 1.1), ("alpha_max_rad", 49.5 * D, "alpha_max", 1.1),
    ("max_abs_pitch_rad", 66 * D, "pitch", 1.1), ("max_abs_roll_rad", 66 * D, "roll", 1.1),
    ("altitude_min_m", 250.0, "altitude", 1.2),
])
def test_each_term_passes_one_exactly_where_its_limit_is_passed(column, value, term, expected):
    score = margin_score(_runs(**{column: value}), ENVELOPE, 120.0)
    assert score.terms[term][0] == pytest.approx(expected)
    assert score.y[0] == pytest.approx(expected)
    assert margin_score(_runs(), ENVELOPE, 120.0).y[0] == pytest.approx(0.5)  # the FPI term, 60/120


def test_an_airspeed_floor_counts_only_where_the_envelope_has_one():
    assert "airspeed" not in margin_score(_runs(), ENVELOPE, 120.0).terms
    score = margin_score(_runs(airspeed_min_mps=100.0), {**ENVELOPE, "min_airspeed_mps": 120.0}, 120.0)
    assert score.y[0] == pytest.approx(1.2)


def test_a_departure_without_margin_scores_inf_and_a_failed_run_nan():
    runs = {"fpi_m": [np.nan, np.nan, np.nan], "status": ["departed", "departed", "failed"],
            "nz_min_g": [-3.6, -1.0, np.nan], "nz_max_g": [2.0, 2.0, np.nan]}
    score = margin_score(runs, ENVELOPE, 120.0)
    assert score.y[0] == pytest.approx(1.2)  # departed for its load factor: its margin
    assert score.y[1] == math.inf  # departed with every margin below 1 (a non-finite state)
    assert math.isnan(score.y[2])
    assert score.legacy  # a dataset flown before the margin columns: only the FPI and nz terms


def test_a_zero_limit_is_refused_in_one_line():
    with pytest.raises(ConfigError, match=r"^envelope.nz_min_g must be non-zero"):
        margin_score(_runs(), {**ENVELOPE, "nz_min_g": 0.0}, 120.0)
