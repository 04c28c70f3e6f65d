"""Designs and seeds: Table 1 distributions, coverage of each design, seeds stored per run."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from hfsim.design import factor_matrix, run_seed, unit_design
from hfsim.factors import FACTOR_NAMES, parse_distribution, table1_population

# Table 1 of the paper, written out independently of hfsim.factors
TABLE1 = {
    "dwell_time_s": stats.rayleigh(loc=0.05, scale=0.2),
    "pitch_observation_error_rad": stats.norm(0.0, 0.02),
    "altitude_observation_error_m": stats.norm(0.0, 2.0),
    "altitude_threshold_m": stats.rayleigh(scale=5.0),
    "reaction_time_s": stats.rayleigh(loc=0.05, scale=0.1369),
    "elevator_motor_error_deg": stats.norm(0.0, 2.0),
}


@pytest.mark.parametrize("design", ["mc", "lhs", "sobol"])
def test_designs_draw_table1(design):
    values = factor_matrix(table1_population(), 4096, design, seed=2014)
    for j, name in enumerate(FACTOR_NAMES):
        assert stats.kstest(values[:, j], TABLE1[name].cdf).pvalue > 1e-3, name
        mean, sd = TABLE1[name].mean(), TABLE1[name].std()
        assert abs(values[:, j].mean() - mean) < 4 * sd / math.sqrt(len(values)), name
        assert values[:, j].std() == pytest.approx(sd, rel=0.05), name


def test_shifted_rayleigh_moments_have_the_square_in_the_exponent():
    # Eq 13 as printed has no square; the Rayleigh density's mean is shift + sigma sqrt(pi/2)
    values = factor_matrix(table1_population(), 20000, "mc", seed=1)[:, FACTOR_NAMES.index("reaction_time_s")]
    assert values.min() >= 0.05
    assert values.mean() == pytest.approx(0.05 + 0.1369 * math.sqrt(math.pi / 2), rel=0.01)
    assert values.var() == pytest.approx((4 - math.pi) / 2 * 0.1369**2, rel=0.03)


@pytest.mark.parametrize("design, runs", [("lhs", 50), ("lhs", 257), ("sobol", 256)])
def test_stratified_designs_put_one_run_in_each_stratum(design, runs):
    u = unit_design(design, runs, 6, seed=3)
    assert u.shape == (runs, 6)
    for j in range(6):
        assert sorted(np.floor(u[:, j] * runs).astype(int)) == list(range(runs))


@pytest.mark.parametrize("design", ["mc", "lhs", "sobol"])
def test_designs_cover_the_unit_cube_and_the_support(design):
    u = unit_design(design, 1024, 6, seed=5)
    assert (u > 0).all() and (u < 1).all()
    assert (u.min(axis=0) < 0.01).all() and (u.max(axis=0) > 0.99).all()
    box = {
        "dwell_time_s": parse_distribution("f", {"distribution": "uniform", "low": 0.05, "high": 0.45}),
        "elevator_motor_error_deg": parse_distribution(
            "f", {"distribution": "truncnormal", "sigma": 2.0, "low": -0.08, "high": 0.08}),
    }
    values = factor_matrix({**table1_population(), **box}, 1024, design, seed=5)
    td, ede = values[:, 0], values[:, 5]
    assert 0.05 <= td.min() < 0.051 and 0.449 < td.max() <= 0.45
    assert -0.08 <= ede.min() < -0.079 and 0.079 < ede.max() <= 0.08


def test_constant_factor_takes_no_dimension():
    specs = {**table1_population(), "altitude_threshold_m": parse_distribution("f", {"distribution": "constant", "value": 4.0})}
    values = factor_matrix(specs, 64, "lhs", seed=2)
    assert (values[:, FACTOR_NAMES.index("altitude_threshold_m")] == 4.0).all()
    for j in (0, 1, 2, 4, 5):
        assert sorted(np.floor(TABLE1[FACTOR_NAMES[j]].cdf(values[:, j]) * 64).astype(int)) == list(range(64))


def test_same_seed_same_design_and_mc_is_prefix_stable():
    a = factor_matrix(table1_population(), 100, "mc", seed=7)
    assert np.array_equal(a, factor_matrix(table1_population(), 100, "mc", seed=7))
    assert not np.array_equal(a, factor_matrix(table1_population(), 100, "mc", seed=8))
    assert np.array_equal(a[:40], factor_matrix(table1_population(), 40, "mc", seed=7))


def test_run_seed_is_the_spawned_child_and_independent_of_the_design():
    children = np.random.SeedSequence(2014).spawn(5)
    for i, child in enumerate(children):
        seed = run_seed(2014, i)
        assert (seed.entropy, seed.spawn_key) == (2014, (i,))
        assert np.array_equal(seed.generate_state(4), child.generate_state(4))
    design_u = unit_design("mc", 1, 6, seed=2014)[0]
    flight_u = np.random.default_rng(run_seed(2014, 0)).random(6)
    assert not np.allclose(design_u, flight_u)
