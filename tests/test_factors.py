"""The six factors, their presets and distribution parsing."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from hfsim.errors import ConfigError
from hfsim.factors import FACTOR_NAMES, FACTORS, parse_distribution, table1_population, table2_baseline, validate_factor_values


def test_canonical_names_carry_units():
    assert FACTOR_NAMES == ("dwell_time_s", "pitch_observation_error_rad", "altitude_observation_error_m",
                            "altitude_threshold_m", "reaction_time_s", "elevator_motor_error_deg")
    for name, f in FACTORS.items():
        assert name.endswith("_" + f.unit)
        assert f.low == pytest.approx(0.8 * f.baseline) and f.high == pytest.approx(1.2 * f.baseline)


def test_shifted_rayleigh_is_the_rayleigh_density_not_eq13_as_printed():
    spec = table1_population()["dwell_time_s"]
    x = np.array([0.1, 0.25, 0.6])
    x0, sigma = 0.05, 0.2
    density = (x - x0) / sigma**2 * np.exp(-((x - x0) ** 2) / (2 * sigma**2))  # with the square
    assert spec.frozen().pdf(x) == pytest.approx(density)
    assert spec.support() == (0.05, math.inf)


def test_table1_means():
    pop = table1_population()
    # PCT_h: Rayleigh sigma 5, "such that its mean value is about 6 m"
    assert pop["altitude_threshold_m"].frozen().mean() == pytest.approx(5 * math.sqrt(math.pi / 2))
    assert pop["reaction_time_s"].frozen().mean() == pytest.approx(0.05 + 0.1369 * math.sqrt(math.pi / 2))
    assert pop["pitch_observation_error_rad"].frozen().std() == pytest.approx(0.02)


@pytest.mark.parametrize(
    "table, message",
    [
        ({"distribution": "normal", "sigma": -0.2}, "campaign.factors.x.sigma must be a finite number > 0; got -0.2"),
        ({"distribution": "nromal", "sigma": 1}, "did you mean 'normal'?"),
        ({"distribution": "uniform", "low": 1.0, "high": 0.5}, "campaign.factors.x.high must be > low (1.0); got 0.5"),
        ({"distribution": "normal"}, "campaign.factors.x.sigma must be given for a normal distribution"),
        ({"distribution": "normal", "sigma": 1, "scale": 2}, "unknown key in campaign.factors.x (normal) 'scale'"),
        ({"distribution": "rayleigh", "sigma": "5"}, "campaign.factors.x.sigma must be a finite number > 0; got '5'"),
        ({"sigma": 5}, "campaign.factors.x.distribution must be one of"),
    ],
)
def test_distribution_errors(table, message):
    with pytest.raises(ConfigError) as info:
        parse_distribution("campaign.factors.x", table)
    assert message in str(info.value)


def test_truncnormal_bounds_follow_the_mass_rule_of_truncate():
    """A truncnormal 40 sigma outside its bounds gave every run its upper bound; the same numbers
    written as normal with truncate were refused. Both are refused, by one rule."""
    own = {"distribution": "truncnormal", "mean": 0.0, "sigma": 0.1, "low": 4.0, "high": 5.0}
    truncated = {"distribution": "normal", "mean": 0.0, "sigma": 0.1, "truncate": [4.0, 5.0]}
    for factor in (None, FACTORS["elevator_motor_error_deg"]):
        with pytest.raises(ConfigError, match=r"^x.low and .high must be bounds that hold some of the truncnormal "
                           r"distribution's mass \(mean 0, sigma 0.1\); got \[4.0, 5.0\]$"):
            parse_distribution("x", own, factor)
        with pytest.raises(ConfigError, match=r"^x.truncate must be bounds that hold some of the normal"):
            parse_distribution("x", truncated, factor)
    # 5 sigma out still holds mass (3e-7): it is a legitimate tail, and its values stay inside
    tail = parse_distribution("x", {**own, "low": 0.5, "high": 0.6})
    assert np.all((tail.ppf([0.0, 0.5, 1.0]) >= 0.5) & (tail.ppf([0.0, 0.5, 1.0]) <= 0.6))


@pytest.mark.parametrize("table", [
    {"distribution": "uniform", "low": -1e308, "high": 1e308},
    {"distribution": "rayleigh", "sigma": 1e308},
    {"distribution": "shifted_rayleigh", "shift": 1e308, "sigma": 1e308},
    {"distribution": "normal", "mean": 1e308, "sigma": 1e308},
])
def test_a_distribution_that_overflows_is_refused_without_a_factor(table):
    """Domain check of every distribution, with no factor range to hold it: its values must be finite."""
    with pytest.raises(ConfigError, match=rf"^x must be a {table['distribution']} distribution of finite values; got "):
        parse_distribution("x", table)


def test_truncnormal_and_uniform_ppf_stay_inside():
    u = np.linspace(0.001, 0.999, 50)
    tn = parse_distribution("f", {"distribution": "truncnormal", "sigma": 2.0, "low": -0.08, "high": 0.08})
    assert np.all((tn.ppf(u) >= -0.08) & (tn.ppf(u) <= 0.08))
    un = parse_distribution("f", {"distribution": "uniform", "low": 0.05, "high": 0.45})
    assert stats.kstest(un.ppf(u), "uniform", args=(0.05, 0.4)).pvalue > 0.9


def test_validate_factor_values():
    assert validate_factor_values(table2_baseline()) == table2_baseline()
    with pytest.raises(ConfigError, match=r"factors.dwell_time_s must be >= 0.01 and <= 10 \[s\]; got -1.0"):
        validate_factor_values(dict(table2_baseline(), dwell_time_s=-1.0))
    with pytest.raises(ConfigError, match=r"factors.dwell_time_s must be >= 0.01 and <= 10 \[s\]; got 0.0"):
        validate_factor_values(dict(table2_baseline(), dwell_time_s=0.0))
    with pytest.raises(ConfigError, match=r"factors.reaction_time_s must be >= 0 and <= 10 \[s\]; got 1e\+308"):
        validate_factor_values(dict(table2_baseline(), reaction_time_s=1e308))
    with pytest.raises(ConfigError, match=r"^--reaction-time-s must be >= 0 and <= 10 \[s\]; got -1.0$"):
        validate_factor_values(dict(table2_baseline(), reaction_time_s=-1.0), name_of=lambda n: "--" + n.replace("_", "-"))
    with pytest.raises(ConfigError, match="unknown factor 'dwell_time'; did you mean 'dwell_time_s'"):
        validate_factor_values(dict(table2_baseline(), dwell_time=1.0))
    with pytest.raises(ConfigError, match="must be a finite number; got nan"):
        validate_factor_values(dict(table2_baseline(), reaction_time_s=float("nan")))
    negative_bias = dict(table2_baseline(), elevator_motor_error_deg=-2.0)  # errors may be negative
    assert validate_factor_values(negative_bias)["elevator_motor_error_deg"] == -2.0
