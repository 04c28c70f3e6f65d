"""Regions (boxes and half-spaces): files, restrictions text, samplers that never draw outside,
held-out statistics; the oblique region recovers a planted diagonal band that no box can fit."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from hfsim.analysis.boxes import Box, prim_box, read_box
from hfsim.analysis.oblique import oblique_region
from hfsim.analysis.regions import (
    PAPER_BOX, HalfSpace, Region, as_region, held_out_stats, paper_region, read_region, region_stats, sample_region,
)
from hfsim.analysis.labels import label_runs
from hfsim.analysis.synthetic import BAND_NORMAL, band_contains, band_fpi_m, null_fpi_m, synthetic_runs
from hfsim.analysis.validation import wilson_interval
from hfsim.dataset import Dataset
from hfsim.errors import ConfigError, UnknownNameError
from hfsim.factors import FACTOR_NAMES, parse_distribution, table1_population

TH, DE, TD, RT = "pitch_observation_error_rad", "elevator_motor_error_deg", "dwell_time_s", "reaction_time_s"


def _band(width=0.5, limits=None):
    """The planted band |s| <= width as two half-spaces, with optional limits."""
    a = dict(BAND_NORMAL)
    return Region("band", limits or {}, {k: (False, True) for k in (limits or {})},
                  (HalfSpace(a, width), HalfSpace({k: -v for k, v in a.items()}, width)),
                  {TH: (-0.08, 0.08), DE: (-8.0, 8.0)}, method="manual", fpm_m=5.0)


def test_region_file_round_trip(tmp_path):
    region = _band(limits={RT: (0.05, 0.3)})
    region = region.with_held_out({"density": 0.9, "coverage": float("nan"), "method": "5-fold"})
    again = read_region(region.write(tmp_path / "r.json"))
    assert again == region or (again.halfspaces == region.halfspaces and again.limits == region.limits)
    assert again.halfspaces == region.halfspaces and again.extent == region.extent
    assert again.restricted == region.restricted and again.fpm_m == 5.0
    assert again.density_held_out == 0.9 and math.isnan(again.held_out["coverage"])  # NaN written as null
    data = json.loads((tmp_path / "r.json").read_text())
    assert data["format"] == "hfsim-region" and data["held_out"]["coverage"] is None
    assert data["halfspaces"][0] == {"coefficients": {TH: 40.0, DE: 0.3}, "bound": 0.5}


def test_restrictions_text_names_a_band_and_one_sided_limits():
    text = _band(limits={RT: (0.05, 0.3)}).restrictions()
    assert text == "T_RT <= 0.3 s; -0.0125 <= e_theta + 0.0075 rad/deg * e_de <= 0.0125 rad"
    one = Region("h", halfspaces=(HalfSpace({DE: -2.0, TH: 1.0}, 1.0),))
    assert one.restrictions() == "e_de - 0.5 deg/rad * e_theta >= -0.5 deg"
    assert paper_region().restrictions() == "t_d in [0.05, 0.45] s; e_theta in [0, 0.02] rad; e_de in [-0.08, 0.08] deg"


def test_box_json_is_a_region_file_and_stays_readable_by_read_box(tmp_path, planted_labels):
    box = prim_box(planted_labels, seed=0).box
    held = {"density": 0.95, "coverage": 0.9, "method": "5-fold stratified cross-validation"}
    region = as_region(box, name="prim", held_out=held)
    path = region.write(tmp_path / "box.json", format="hfsim-box")
    old = read_box(path)
    assert old.limits == box.limits and old.restricted == box.restricted and old.stats == box.stats
    assert old.details["quasi_p_values"] == box.details["quasi_p_values"]
    again = read_region(path)
    assert again.name == "prim" and again.limits == box.limits and again.density_held_out == 0.95
    assert np.array_equal(again.contains(planted_labels.runs), box.contains(planted_labels.runs))
    assert region_stats(again, planted_labels) == box.stats
    with pytest.raises(ConfigError, match=r"^region 'band' must be without half-spaces to be written as a box"):
        _band().write(tmp_path / "x.json", format="hfsim-box")


def test_region_file_errors(tmp_path):
    path = tmp_path / "r.json"
    path.write_text(json.dumps({"format": "hfsim-region", "halfspaces": [{"coefficients": {"e_theta": 1}, "bound": 0}]}))
    with pytest.raises(UnknownNameError, match=r"^unknown factor in half-space 'e_theta'"):
        read_region(path)
    path.write_text(json.dumps({"format": "hfsim-regio"}))
    with pytest.raises(ConfigError, match=r"^r.json.format must be 'hfsim-region' or 'hfsim-box'; got 'hfsim-regio'$"):
        read_region(path)
    path.write_text(json.dumps({"format": "hfsim-region", "limits": {}}))
    with pytest.raises(ConfigError, match=r"^region 'region' must be restricting some factor"):
        read_region(path)
    with pytest.raises(ConfigError, match=r"^region file must be an existing region or box JSON file"):
        read_region(tmp_path / "missing.json")
    with pytest.raises(ConfigError, match=r"^halfspace.coefficients must be not all zero"):
        HalfSpace({TH: 0.0}, 1.0)


def test_contains_takes_a_frame_or_an_array():
    region = _band()
    runs = synthetic_runs(2000, seed=5)
    inside = region.contains(runs)
    assert np.array_equal(inside, band_contains(runs))
    assert np.array_equal(region.contains(runs[list(FACTOR_NAMES)].to_numpy()), inside)
    with pytest.raises(ConfigError, match=r"^factor values must be an \(n, 6\) array"):
        region.contains(np.zeros((3, 2)))
    with pytest.raises(ConfigError, match=r"^unknown factor column 'pitch_observation_error_rad'"):
        region.contains(runs.drop(columns=[TH]))  # a frame's columns are read as they are, checked the same


@pytest.mark.parametrize("mode", ["population", "uniform"])
def test_sampler_never_draws_outside(mode):
    region = _band(limits={TD: (0.05, 0.3)})
    x = sample_region(region, table1_population(), 3000, np.random.default_rng(1), mode=mode)
    assert list(x.columns) == list(FACTOR_NAMES) and len(x) == 3000
    assert region.contains(x).all()
    assert x[TD].between(0.05, 0.3).all()
    again = sample_region(region, table1_population(), 3000, np.random.default_rng(1), mode=mode)
    pd.testing.assert_frame_equal(x, again)  # deterministic given the generator


def test_population_sampler_draws_the_population_restricted_to_the_region():
    from scipy import stats

    specs = table1_population()
    region = _band(limits={TD: (0.05, 0.3)})
    x = sample_region(region, specs, 4000, np.random.default_rng(2))
    # a factor the region leaves free keeps its population law
    assert stats.kstest(x["altitude_threshold_m"], specs["altitude_threshold_m"].frozen().cdf).pvalue > 0.01
    # a limited factor follows the population truncated to its interval
    td = specs[TD].frozen()
    lo, hi = td.cdf(0.05), td.cdf(0.3)
    assert stats.kstest(x[TD], lambda v: (td.cdf(v) - lo) / (hi - lo)).pvalue > 0.01
    # the band coordinate, standard normal under Table 1, restricted to [-0.5, 0.5]
    s = sum(a * x[n] for n, a in BAND_NORMAL.items())
    z = stats.norm()
    assert stats.kstest(s, lambda v: (z.cdf(v) - z.cdf(-0.5)) / (z.cdf(0.5) - z.cdf(-0.5))).pvalue > 0.01
    # uniform mode: the band's factors uniform in the extent (restricted to the band), others population
    u = sample_region(region, specs, 4000, np.random.default_rng(3), mode="uniform")
    assert stats.kstest(u[TD], stats.uniform(0.05, 0.25).cdf).pvalue > 0.01
    assert u[TH].std() > 1.5 * x[TH].std()


def test_paper_region_is_sampled_by_truncation():
    region = paper_region()
    assert dict(region.limits) == PAPER_BOX
    x = sample_region(region, None, 500, 7)  # specs None: Table 1; an int seed
    assert region.contains(x).all()
    assert x[TH].between(0, 0.02).all() and x[DE].between(-0.08, 0.08).all()
    assert x["altitude_observation_error_m"].std() == pytest.approx(2.0, rel=0.15)  # as the population


def test_sampler_errors():
    tiny = Region("tiny", halfspaces=(HalfSpace({TH: 1.0}, -0.2),))  # e_theta <= -0.2 rad: 10 sigma
    with pytest.raises(ConfigError, match=r"^region 'tiny' must be of a mass large enough to sample 10 runs "
                                          r"in 20000 draws; got '0 inside of 20000 draws'$"):
        sample_region(tiny, None, 10, 0, max_draws=20000)
    with pytest.raises(ConfigError, match=r"^region.limits.elevator_motor_error_deg must be finite for uniform "
                                          r"sampling \(give limits or extent\)"):
        sample_region(Region("h", halfspaces=(HalfSpace({DE: 1.0}, 0.0),)), None, 10, 0, mode="uniform")
    with pytest.raises(UnknownNameError, match=r"^unknown sampling mode 'uniforn'; did you mean 'uniform'\?$"):
        sample_region(paper_region(), None, 10, 0, mode="uniforn")
    specs = {**table1_population(), TD: parse_distribution(TD, {"distribution": "uniform", "low": 1, "high": 2})}
    with pytest.raises(ConfigError, match=r"^region.limits.dwell_time_s must be holding some of the population's mass"):
        sample_region(paper_region(), specs, 10, 0)
    with pytest.raises(ConfigError, match=r"^specs.pitch_observation_error_rad must be given \(a distribution for "
                                          r"each of the six factors\); got None$"):
        sample_region(paper_region(), {TD: specs[TD]}, 10, 0)


def test_held_out_density_of_a_planted_box_and_of_noise(planted_labels):
    held = held_out_stats(planted_labels, lambda lab: prim_box(lab, seed=0).box, folds=4, seed=0)
    assert held["method"] == "4-fold stratified cross-validation, optimism-corrected"
    assert held["density"] > 0.9 and held["coverage"] > 0.85 and held["ci_low"] < held["density"] < held["ci_high"]
    # a region fit to noise (the best of 10 quantile bins of e_theta by good share) does not hold
    # on held-out runs: pooled over five null datasets its held-out density is the base rate 0.5,
    # its in-sample density is not
    def overfit(lab):
        v = lab.runs[TH].to_numpy()
        edges = np.quantile(v, np.linspace(0, 1, 11))
        shares = [lab.good[(v >= a) & (v <= b)].mean() for a, b in zip(edges[:-1], edges[1:])]
        i = int(np.argmax(shares))
        return Box({TH: (edges[i], edges[i + 1])})

    in_sample, k, n = [], 0, 0
    for s in range(5):
        runs = synthetic_runs(500, seed=s, fpi=null_fpi_m, departed_above_m=None)
        lab = label_runs(Dataset.from_frame(runs), poor_fraction=0.5)
        in_sample.append(region_stats(overfit(lab), lab)["density"])
        held = held_out_stats(lab, overfit, folds=5, seed=0)
        k, n = k + held["n_good_inside"], n + held["n_inside"]
    low, high = wilson_interval(k, n)
    assert np.mean(in_sample) > 0.57 and low < 0.5 < high


def test_oblique_region_recovers_the_planted_band(band_labels):
    fresh = synthetic_runs(100_000, seed=99, fpi=band_fpi_m, departed_above_m=None)
    truth = band_contains(fresh)
    box = prim_box(band_labels, seed=0).box
    inside = box.contains(fresh)
    assert inside[truth].mean() < 0.5  # no box covers the band at density 0.9
    result = oblique_region(band_labels, factors=(TH, DE, TD, RT), seed=0)
    region = result.region
    assert result.method == "pca-prim" and result.rotate == (TH, DE)
    assert result.candidates.chosen.sum() == 1 and len(result.candidates) == 3
    assert region.stats["density"] > 0.95 and region.stats["coverage"] > 0.95
    inside = region.contains(fresh)
    assert truth[inside].mean() > 0.95 and inside[truth].mean() > 0.95  # against the true band
    # the band's normal: the half-spaces' coefficients are parallel to the planted ones
    a = np.array([region.halfspaces[0].coefficients[n] for n in (TH, DE)]) * np.array([0.02, 2.0])
    cos = abs(a @ np.array([0.8, 0.6])) / np.linalg.norm(a)
    assert cos > 0.998  # within 3.6 degrees
    assert len(region.halfspaces) == 2 and "<= e_theta +" in region.restrictions()
    # one logistic half-space cannot hold a band: both sides of it are poor
    logistic = oblique_region(band_labels, factors=(TH, DE, TD), method="logistic", seed=0).region
    assert len(logistic.halfspaces) == 1 and logistic.stats["density"] < 0.7


def test_oblique_region_round_trips_and_samples_inside(band_labels, tmp_path):
    region = oblique_region(band_labels, factors=(TH, DE, TD), rotate=(TH, DE), seed=0).region
    again = read_region(region.write(tmp_path / "region_oblique.json"))
    assert again.halfspaces == region.halfspaces and again.limits == region.limits
    assert again.settings["rotate"] == [TH, DE]
    x = sample_region(again, None, 2000, np.random.default_rng(0))
    assert again.contains(x).all() and region.contains(x).all()
    good = band_contains(x)
    assert good.mean() > 0.95  # a validation campaign of the band


def test_oblique_region_on_noise_is_not_found_or_does_not_hold(null_labels):
    result = oblique_region(null_labels, seed=0)
    if result.region is not None:
        held = held_out_stats(null_labels, lambda lab: oblique_region(lab, seed=0).region, seed=0)
        assert held["density"] < 0.65
