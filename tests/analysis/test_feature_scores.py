"""Extra-trees feature scores (hfsim.analysis.feature_scores) on planted labels.

The planted box model (conftest `planted_labels`: 2000 runs at FPM = 2 m) restricts the good runs
most by pitch observation error, then dwell time and elevator motor error; the altitude perception threshold
is inert. Its two other factors only cut tails, so the inert factor is tied with them there; the
graded model below gives every factor but the threshold a clear effect, and the threshold ranks
last, below every other factor's interval.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from hfsim.analysis.feature_scores import FEATURE_SCORES_COLUMNS, feature_scores
from hfsim.analysis.labels import label_runs
from hfsim.analysis.synthetic import synthetic_runs
from hfsim.dataset import Dataset
from hfsim.errors import ConfigError
from hfsim.factors import FACTOR_NAMES

DWELL, PITCH, ALT_ERR, THRESHOLD, REACTION, ELEVATOR = FACTOR_NAMES


def graded_fpi_m(runs: pd.DataFrame, rng: np.random.Generator) -> np.ndarray:
    def z(name, origin, scale):
        return np.abs(runs[name].to_numpy(float) - origin) / scale

    p, d = z(PITCH, 0.0, 0.02), z(DWELL, 0.05, 0.2)
    return (1.0 + 1.5 * p + 1.2 * d + z(ELEVATOR, 0.0, 2.0) + z(ALT_ERR, 0.0, 2.0) + z(REACTION, 0.05, 0.1369)
            + 0.4 * p * d + rng.normal(0.0, 0.05, len(runs)))


@pytest.fixture(scope="module")
def planted_scores(planted_labels):
    return feature_scores(planted_labels, n_estimators=50, repeats=5, seed=0)


def _check(scores, n):
    frame = scores.to_frame()
    assert list(frame.columns) == FEATURE_SCORES_COLUMNS
    assert list(frame["rank"]) == list(range(1, n + 1))
    assert (frame["score_low"] <= frame["score"]).all() and (frame["score"] <= frame["score_high"]).all()
    assert frame["score"].is_monotonic_decreasing
    assert scores.repeat_scores.sum(axis=1) == pytest.approx(np.ones(scores.repeats))  # impurity shares
    json.dumps(scores.to_dict())


def test_planted_box_model_top_three(planted_scores, planted_labels):
    _check(planted_scores, len(planted_labels.factors))
    assert planted_scores.top(1) == (PITCH,)
    assert set(planted_scores.top(3)) == {PITCH, DWELL, ELEVATOR}
    assert planted_scores.max_features == 2  # six factors / 3 (Jaxa-Rozen & Kwakkel 2018)
    assert planted_scores.min_samples_leaf == 1  # sqrt(2000 / 1000) rounds to 1
    assert planted_scores.fpm_m == 2.0 and planted_scores.n_good == planted_labels.n_good


def test_graded_model_ranks_the_inert_factor_last():
    runs = synthetic_runs(1000, seed=1, fpi=graded_fpi_m, departed_above_m=12.0)
    labels = label_runs(Dataset.from_frame(runs))
    scores = feature_scores(labels, n_estimators=50, repeats=5, seed=0)
    _check(scores, 6)
    assert scores.ranked_factors[-1] == THRESHOLD
    frame = scores.to_frame().set_index("factor")
    others = frame.drop(index=THRESHOLD)
    assert frame.loc[THRESHOLD, "score_high"] < others["score_low"].min()
    assert set(scores.top(2)) == {PITCH, DWELL}


def test_same_seed_same_scores(planted_labels):
    one = feature_scores(planted_labels, n_estimators=10, repeats=2, seed=0)
    same = feature_scores(planted_labels, n_estimators=10, repeats=2, seed=0)
    pd.testing.assert_frame_equal(one.to_frame(), same.to_frame())
    other = feature_scores(planted_labels, n_estimators=10, repeats=2, seed=1)
    assert not np.array_equal(other.repeat_scores, one.repeat_scores)
    ss = np.random.SeedSequence(5)
    a = feature_scores(planted_labels, n_estimators=10, repeats=2, seed=ss, factors=[PITCH, THRESHOLD])
    b = feature_scores(planted_labels, n_estimators=10, repeats=2, seed=ss, factors=[PITCH, THRESHOLD])
    assert np.array_equal(a.repeat_scores, b.repeat_scores) and a.factors == (PITCH, THRESHOLD)
    assert a.max_features == 1


@pytest.mark.parametrize("kwargs, message", [
    ({"repeats": 1}, "repeats must be an integer >= 2; got 1"),
    ({"n_estimators": 5}, "n_estimators must be an integer >= 10; got 5"),
    ({"confidence": 1.0}, "confidence must be a finite number > 0 and < 1; got 1.0"),
    ({"factors": ["pitch_error_rad"]}, "unknown factor 'pitch_error_rad'; did you mean 'pitch_observation_error_rad'?"),
    ({"seed": -3}, "seed must be an integer >= 0 and <= 9223372036854775807 or a numpy.random.SeedSequence; got -3"),
])
def test_errors_are_one_named_line(planted_labels, kwargs, message):
    with pytest.raises(ConfigError) as info:
        feature_scores(planted_labels, **kwargs)
    assert str(info.value) == message
