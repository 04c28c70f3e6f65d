"""The KDE ranking on data where no factor matters: at most alpha of the datasets flag a factor
after Holm's adjustment, nothing is an error, and every interval contains its estimate; the same
at the default resample counts, on a null and on a planted dataset.

The null datasets take the fast path: one pool of Table 1 factor draws (no Parquet, no JSBSim),
cut into datasets of 500 runs whose FPI is noise independent of every factor, labelled at its
median (250 good, 250 poor).
"""

import dataclasses

import numpy as np
import pytest
from scipy.stats import binom

from hfsim.analysis.kde_ranking import (
    DEFAULT_N_BOOTSTRAP,
    DEFAULT_N_PERMUTATIONS,
    RANKING_COLUMNS,
    rank_factors,
)
from hfsim.analysis.labels import label_runs
from hfsim.analysis.synthetic import synthetic_runs
from hfsim.dataset import Dataset

N_DATASETS = 100
RUNS = 500
ALPHA = 0.05


def _noise_fpi_m(runs, rng):
    """An FPI no factor affects. [m]"""
    return rng.normal(2.0, 0.5, len(runs))


@pytest.fixture(scope="module")
def null_datasets():
    """N_DATASETS null label sets of RUNS runs each (Labels of the same in-memory dataset shape)."""
    pool = synthetic_runs(N_DATASETS * RUNS, seed=20, fpi=_noise_fpi_m, departed_above_m=None)
    template = label_runs(Dataset.from_frame(pool.iloc[:RUNS].reset_index(drop=True)), poor_fraction=0.5)
    out = []
    for i in range(N_DATASETS):
        runs = pool.iloc[i * RUNS : (i + 1) * RUNS].reset_index(drop=True)
        fpm = float(np.median(runs["fpi_m"]))
        runs["good"] = (runs["fpi_m"] <= fpm).to_numpy()
        out.append(dataclasses.replace(template, runs=runs, fpm_m=fpm))
    return out


def _intervals_contain_estimates(t):
    return bool(((t.score_low <= t.score) & (t.score <= t.score_high)
                 & (t.rank_low <= t["rank"]) & (t["rank"] <= t.rank_high)).all())


@pytest.mark.slow
def test_familywise_rate_after_holm_on_null_datasets(null_datasets):
    """At most alpha = 5 % of null datasets may flag any factor (Holm over six factors).

    The test allows at most 10 of 100: a procedure whose true rate is 5 % exceeds that with
    probability 1.1 % (binomial), so a correct one rarely fails; the old one (no adjustment,
    rate 1 - 0.95^6 = 26 %) passes with probability 6e-5. 200 permutations (p floor 1/201,
    below 0.05/6) keep it fast; the permutation p-values must also be calibrated: of the 600
    raw p-values, 2 % to 9 % are below 0.05 (a fraction outside that has probability below
    0.1 % for exactly calibrated p-values).
    """
    assert binom.sf(10, N_DATASETS, ALPHA) < 0.012 and binom.cdf(10, N_DATASETS, 0.26) < 1e-4
    flagged, flagged_unadjusted, raw_p, contained = 0, 0, [], True
    for i, labels in enumerate(null_datasets):
        assert labels.n_good == RUNS // 2
        t = rank_factors(labels, n_bootstrap=10, n_permutations=200, alpha=ALPHA, seed=i).to_frame()
        assert list(t.columns) == RANKING_COLUMNS and len(t) == 6
        flagged += bool(t.significant.any())
        flagged_unadjusted += bool((t.p_value < ALPHA).any())
        raw_p.extend(t.p_value)
        contained &= _intervals_contain_estimates(t)
    assert flagged <= 10, f"{flagged} of {N_DATASETS} null datasets flag a factor"
    assert 0.02 <= np.mean(np.asarray(raw_p) < ALPHA) <= 0.09
    assert flagged_unadjusted > flagged  # Holm's adjustment is what keeps the rate down
    assert contained


def test_null_dataset_at_the_defaults(null_datasets):
    """The default resample counts: nothing significant, no error, every factor tied with every
    other, the scores near 0 on both sides and their intervals around them.

    "Nothing significant" fails for at most 5 % of null datasets (the familywise rate): the
    pool's first dataset is one of those (T_RT, raw p 0.004, Holm 0.024), so this test takes the
    second, one of the 95 %.
    """
    ranking = rank_factors(null_datasets[1], seed=1)
    t = ranking.to_frame()
    assert (ranking.n_bootstrap, ranking.n_permutations) == (DEFAULT_N_BOOTSTRAP, DEFAULT_N_PERMUTATIONS)
    assert ranking.significant_factors == ()
    assert _intervals_contain_estimates(t)
    assert (t.score.abs() < 0.2).all() and (t.score_low < 0).all() and (t.score_high > 0).all()
    assert set(t.tie_group) == {1} and (t.tied_with.str.count(";") >= 1).all()
    assert (t.p_adjusted >= t.p_value).all()


def test_planted_dataset_at_the_defaults(planted_labels):
    """The default resample counts on the planted dataset: its three planted factors first,
    significant, and ranked apart; every interval contains its estimate."""
    ranking = rank_factors(planted_labels, seed=2)
    t = ranking.to_frame()
    assert ranking.top(3) == ("pitch_observation_error_rad", "dwell_time_s", "elevator_motor_error_deg")
    assert t.significant.iloc[:3].all()
    assert (t.p_value.iloc[:3] == 1 / (1 + DEFAULT_N_PERMUTATIONS)).all()
    assert list(t.tie_group.iloc[:3]) == [1, 2, 3]
    assert _intervals_contain_estimates(t)
    assert not t.set_index("factor").loc["altitude_threshold_m", "significant"]
