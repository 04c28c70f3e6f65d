"""Known answers of the KDE ranking: planted top factor first, planted inert factor last and not
significant; the boundary-aware KDE integrates to one and does not dip at a bound."""

import numpy as np
import pytest

from hfsim.analysis.kde_ranking import (
    _kde_from_counts,
    rank_factors,
    silverman_bandwidth,
)
from hfsim.errors import ConfigError, UnknownNameError

FAST = dict(n_bootstrap=40, n_permutations=60, seed=0)


@pytest.fixture(scope="module")
def ranking(planted_labels):
    return rank_factors(planted_labels, **FAST)


def test_planted_top_factor_ranks_first(ranking):
    table = ranking.to_frame()
    assert list(table.columns[:6]) == ["factor", "score", "score_low", "score_high", "p_value", "rank"]
    top = table.iloc[0]
    assert top.factor == "pitch_observation_error_rad"
    assert top["rank"] == 1 and top.significant
    assert top.p_value == pytest.approx(1 / 61)  # no permutation reaches it
    assert ranking.top(3) == ("pitch_observation_error_rad", "dwell_time_s", "elevator_motor_error_deg")


def test_planted_inert_factor_ranks_last_and_not_significant(ranking):
    last = ranking.to_frame().iloc[-1]
    assert last.factor == "altitude_threshold_m"
    assert not last.significant and last.p_value > 0.1
    # an inert factor's score is KDE noise: inside its permutation null
    assert last.score < last.null_q95


def test_intervals_bracket_the_scores(ranking):
    t = ranking.to_frame()
    assert (t.score_low <= t.score_high).all()
    top = t.iloc[0]
    assert top.score_low <= top.score <= top.score_high


@pytest.mark.parametrize("metric", ["tv", "hellinger", "js", "ks"])
def test_metrics_are_distances_in_unit_interval(metric, make_labels):
    rng = np.random.default_rng(1)
    x = rng.normal(size=(1200, 2))
    x[:, 1] = rng.random(1200)
    good = x[:, 0] < 0  # factor 0 separates the classes perfectly, factor 1 is inert
    t = rank_factors(make_labels(x, good, ["altitude_observation_error_m", "elevator_motor_error_deg"]),
                     metric=metric, **FAST).to_frame()
    assert ((t.score >= 0) & (t.score <= 1)).all()
    assert t.iloc[0].factor == "altitude_observation_error_m"
    assert t.iloc[0].score > 0.85  # disjoint supports: near the maximum 1, less the smoothing at 0
    assert t.iloc[1].score < 0.15


def test_reflection_keeps_the_density_up_at_the_bound():
    # exponential sample: the true density at 0 is 1; a plain KDE gives about 0.5 there
    rng = np.random.default_rng(2)
    x = rng.exponential(size=20000)
    grid = np.linspace(0.0, 8.0, 1024)
    dx = grid[1] - grid[0]
    counts = np.bincount(np.rint(x / dx).astype(int).clip(0, 1023), minlength=1024)
    h = silverman_bandwidth(x)
    reflected = _kde_from_counts(counts, [h], dx, True, False)[0]
    assert reflected.sum() * dx == pytest.approx(1.0)
    assert reflected[0] == pytest.approx(1.0, abs=0.1)
    assert reflected[np.searchsorted(grid, 2.0)] == pytest.approx(np.exp(-2.0), abs=0.02)


def test_silverman_rule():
    x = np.random.default_rng(3).normal(0, 2, 5000)
    assert silverman_bandwidth(x) == pytest.approx(0.9 * 2 * 5000**-0.2, rel=0.05)


def test_same_seed_same_table(planted_labels):
    a = rank_factors(planted_labels, **FAST).to_frame()
    b = rank_factors(planted_labels, **FAST).to_frame()
    assert a.equals(b)


def test_bad_arguments(planted_labels):
    with pytest.raises(UnknownNameError, match=r"^unknown metric 'hellinge'; did you mean 'hellinger'\?$"):
        rank_factors(planted_labels, metric="hellinge")
    with pytest.raises(ConfigError, match=r"^n_bootstrap must be an integer >= 10; got 3$"):
        rank_factors(planted_labels, n_bootstrap=3)
    with pytest.raises(UnknownNameError, match=r"unknown factor 'dwell_time'; did you mean 'dwell_time_s'\?"):
        rank_factors(planted_labels, factors=["dwell_time"])
