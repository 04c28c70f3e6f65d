"""Known answers of the KDE ranking: the planted factors first and significant after Holm, the
planted inert factor not significant and tied with the other non-significant ones; the score (the
leave-one-out TV) is unbiased on two classes with a known TV and its interval covers it; every
interval contains its estimate; Holm's adjustment, the ties and the boundary-aware KDE by hand."""

import numpy as np
import pytest
from scipy.stats import norm

from hfsim.analysis import kde_ranking as kr
from hfsim.analysis.kde_ranking import (
    RANKING_COLUMNS,
    _kde_from_counts,
    format_p_value,
    holm_adjusted,
    rank_factors,
    silverman_bandwidth,
)
from hfsim.errors import ConfigError, UnknownNameError

# 200 permutations: the p floor 1/201 stays below 0.05/6 after Holm's adjustment over six factors
FAST = {"n_bootstrap": 50, "n_permutations": 200, "seed": 0}
PLANTED = ("pitch_observation_error_rad", "dwell_time_s", "elevator_motor_error_deg")


@pytest.fixture(scope="module")
def ranking(planted_labels):
    return rank_factors(planted_labels, **FAST)


def test_columns_are_the_ranking_csv_columns(ranking):
    table = ranking.to_frame()
    assert list(table.columns) == RANKING_COLUMNS
    assert list(table.columns[:6]) == ["factor", "score", "score_low", "score_high", "p_value", "rank"]
    assert list(table["rank"]) == list(range(1, 7))
    assert (np.diff(table["score"]) <= 0).all()  # ranked by the corrected score


def test_planted_factors_rank_first_and_significant_after_holm(ranking):
    table = ranking.to_frame()
    assert ranking.top(3) == PLANTED
    top = table.iloc[:3]
    assert top.significant.all()
    assert np.allclose(top.p_value, 1 / 201)  # no permutation reaches them
    assert (top.p_adjusted <= 6 / 201 + 1e-12).all()
    # each is ranked apart from every other factor: rank interval of width 0, tied with none
    assert (top.rank_low == top["rank"]).all() and (top.rank_high == top["rank"]).all()
    assert (top.tied_with == "").all() and list(top.tie_group) == [1, 2, 3]
    assert ranking.significant_factors == PLANTED


def test_planted_inert_factor_is_not_significant_and_tied(ranking):
    # The old test asked for the inert factor to rank last. Among factors that do not differ
    # significantly the order is noise, and the inert PCT_h and the weak tail factors e_h and
    # T_RT trade places between seeds; what is known is that PCT_h is not significant, its
    # score is 0 within its interval, its raw distance is inside the permutation null, and its
    # rank interval reaches the last rank (tied with the other non-significant factors).
    t = ranking.to_frame().set_index("factor")
    inert = t.loc["altitude_threshold_m"]
    assert not inert.significant and inert.p_adjusted > 0.2
    assert inert.score_low < 0 < inert.score_high
    assert inert.score_raw < inert.null_q95
    assert inert.rank_high == 6 and inert.rank_low >= 4
    others = set(inert.tied_with.split(";"))
    assert others and others <= {"reaction_time_s", "altitude_observation_error_m"}
    assert len(set(t.loc[list(others) + ["altitude_threshold_m"], "tie_group"])) == 1


def test_every_interval_contains_its_estimate(ranking):
    t = ranking.to_frame()
    assert ((t.score_low <= t.score) & (t.score <= t.score_high)).all()
    assert ((t.rank_low <= t["rank"]) & (t["rank"] <= t.rank_high)).all()
    assert (t.p_value <= t.p_adjusted).all() and (t.p_adjusted <= 1).all()


@pytest.mark.parametrize("metric", ["tv", "hellinger", "js", "ks"])
def test_metrics_separate_disjoint_classes_and_not_an_inert_factor(metric, make_labels):
    rng = np.random.default_rng(1)
    x = rng.normal(size=(1200, 2))
    x[:, 1] = rng.random(1200)
    good = x[:, 0] < 0  # factor 0 separates the classes perfectly, factor 1 is inert
    t = rank_factors(make_labels(x, good, ["altitude_observation_error_m", "elevator_motor_error_deg"]),
                     metric=metric, **FAST).to_frame()
    # the raw distances are in [0, 1]; the corrected score of an inert factor is near 0, either side
    assert ((t.score_raw >= 0) & (t.score_raw <= 1)).all() and (t.score <= 1).all()
    assert t.iloc[0].factor == "altitude_observation_error_m"
    assert t.iloc[0].score > 0.85  # disjoint supports: near the maximum 1, less the smoothing at 0
    assert abs(t.iloc[1].score) < 0.1
    assert list(t.significant) == [True, False]


def _two_normals(delta, n_good, n_poor, rng):
    x = np.concatenate([rng.normal(0.0, 1.0, n_good), rng.normal(delta, 1.0, n_poor)])
    return x, np.arange(x.size) < n_good


@pytest.mark.slow
@pytest.mark.parametrize("delta", [0.0, 1.0, 3.0])
def test_score_is_unbiased_and_its_interval_covers_a_known_tv(delta, make_labels):
    """Two normal classes N(0, 1), N(delta, 1): TV = 2 Phi(delta/2) - 1 (0, 0.383, 0.866).

    On 40 datasets of 250/250 runs the mean score is within 0.02 of the TV (its standard error
    is at most 0.075/sqrt(40) = 0.012 at TV 0 and 0.007 above) and at least 34 of the 40 95 %
    intervals cover it: a procedure with the nominal 95 % fails that with probability 0.3 %
    (binomial), one with 70 % coverage passes it with probability 2.4 %. The old raw score (bias
    +0.07 at TV 0) and the raw minus the null mean (bias -0.07 at TV 0.87) both fail.
    """
    tv = 2 * norm.cdf(delta / 2) - 1
    rng = np.random.default_rng(11)
    scores, covered = [], 0
    for i in range(40):
        x, good = _two_normals(delta, 250, 250, rng)
        row = rank_factors(make_labels(x[:, None], good, ["elevator_motor_error_deg"]),
                           n_bootstrap=200, n_permutations=20, seed=i).to_frame().iloc[0]
        scores.append(row.score)
        covered += row.score_low <= tv <= row.score_high
    assert np.mean(scores) == pytest.approx(tv, abs=0.02)
    assert covered >= 34


def test_leave_one_out_tv_matches_the_direct_sum():
    """On runs that sit on the grid nodes, the binned leave-one-out TV is the direct one: each
    run's own kernel (and its mirror at the bound) left out of its class's reflected KDE, both
    classes with the mean of their bandwidths."""
    rng = np.random.default_rng(5)
    for xg, xp, support in ((rng.normal(0, 1, 150), rng.normal(0.7, 1, 250), (-np.inf, np.inf)),
                            (rng.exponential(1.0, 150), rng.exponential(0.5, 250), (0.0, np.inf))):
        x = np.concatenate([xg, xp])
        b = kr._bin_factor(x, np.arange(x.size) < xg.size, support)
        hg, hp = (float(kr._binned_bandwidth(c, b.grid)[0]) for c in (b.counts_good, b.counts_poor))
        cv = kr._loo_score(b, b.counts_good, b.counts_poor, hg, hp)[0]
        hg = hp = 0.5 * (hg + hp)  # one kernel for both classes
        a = b.grid[0] if b.reflect_low else None
        sg, sp = b.grid[b.nodes_good], b.grid[b.nodes_poor]

        def kde(at, pts, h, leave_out, a=a):
            k = np.exp(-0.5 * ((at[:, None] - pts[None, :]) / h) ** 2)
            if a is not None:
                k = k + np.exp(-0.5 * ((at[:, None] + pts[None, :] - 2 * a) / h) ** 2)
            total = k.sum(axis=1) - (np.diag(k) if leave_out else 0.0)
            return total / ((pts.size - leave_out) * h)

        direct = 0.5 * (np.sign(kde(sg, sg, hg, True) - kde(sg, sp, hp, False)).mean()
                        - np.sign(kde(sp, sg, hg, False) - kde(sp, sp, hp, True)).mean())
        assert cv == pytest.approx(direct, abs=2.5 / xg.size)  # a sign or two where f = g to 1 %


def test_holm_by_hand():
    p = [0.01, 0.04, 0.03, 0.005]
    # sorted 0.005, 0.01, 0.03, 0.04 times 4, 3, 2, 1 = 0.02, 0.03, 0.06, 0.04 -> running max
    assert holm_adjusted(p) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm_adjusted([0.5, 0.9]) == pytest.approx([1.0, 1.0])
    assert holm_adjusted([]).size == 0


def test_ties_by_hand():
    names = ["a", "b", "c", "d", "e"]
    low, high = np.array([1, 2, 2, 4, 5]), np.array([1, 3, 4, 5, 5])
    tied, group = kr._ties(names, low, high)
    assert tied == ["", "c", "b;d", "c;e", "d"]
    assert list(group) == [1, 2, 2, 2, 2]  # b-c-d-e chained by overlaps, a alone


def test_p_value_at_its_floor_is_shown_as_below_it():
    assert format_p_value(1 / 2001, 2000) == "< 0.0005"
    assert format_p_value(1 / 201, 200) == "< 0.005"
    assert format_p_value(0.0201, 200) == "0.02"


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


def test_fft_kernel_is_the_sampled_gaussian():
    counts = np.zeros((3, 256))
    counts[:, 128] = 1.0
    dens = _kde_from_counts(counts, np.array([0.3, 2.0, 10.0]), 1.0, False, False)
    for row, h in zip(dens, (0.5, 2.0, 10.0)):  # bandwidths are floored at half a node
        k = np.exp(-0.5 * ((np.arange(256) - 128) / h) ** 2)
        assert row == pytest.approx(k / k.sum(), abs=1e-9)


def test_silverman_rule():
    x = np.random.default_rng(3).normal(0, 2, 5000)
    assert silverman_bandwidth(x) == pytest.approx(0.9 * 2 * 5000**-0.2, rel=0.05)


def test_same_seed_same_table_and_a_factor_does_not_depend_on_the_others(planted_labels):
    a = rank_factors(planted_labels, **FAST).to_frame()
    b = rank_factors(planted_labels, **FAST).to_frame()
    assert a.equals(b)
    one = rank_factors(planted_labels, factors=["dwell_time_s"], **FAST).to_frame().iloc[0]
    row = a.set_index("factor").loc["dwell_time_s"]
    for col in ("score", "score_low", "score_high", "p_value", "score_raw", "null_mean"):
        assert one[col] == row[col]


def test_bad_arguments(planted_labels):
    with pytest.raises(UnknownNameError, match=r"^unknown metric 'hellinge'; did you mean 'hellinger'\?$"):
        rank_factors(planted_labels, metric="hellinge")
    with pytest.raises(ConfigError, match=r"^n_bootstrap must be an integer >= 10; got 3$"):
        rank_factors(planted_labels, n_bootstrap=3)
    with pytest.raises(ConfigError, match=r"^alpha must be a finite number > 0 and < 1; got 1.5$"):
        rank_factors(planted_labels, alpha=1.5)
    with pytest.raises(ConfigError, match=r"^confidence must be a finite number > 0 and < 1; got 0$"):
        rank_factors(planted_labels, confidence=0)
    with pytest.raises(UnknownNameError, match=r"unknown factor 'dwell_time'; did you mean 'dwell_time_s'\?"):
        rank_factors(planted_labels, factors=["dwell_time"])
