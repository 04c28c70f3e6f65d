"""PRIM recovers planted rectangular good regions; box.json round trip and its errors."""

import json

import numpy as np
import pytest

import pandas as pd

from hfsim.analysis.boxes import DEFAULT_BOX_DENSITY, Box, box_stats, knn_box, prim_box, prim_resample, read_box
from hfsim.analysis.knn_boundary import fit_knn
from hfsim.dataset import load_dataset
from hfsim.analysis.labels import label_runs
from hfsim.analysis.synthetic import PLANTED_BOX, write_synthetic_dataset
from hfsim.errors import ConfigError, UnknownNameError
from hfsim.factors import FACTORS, table1_population

NAMES = ("pitch_observation_error_rad", "elevator_motor_error_deg", "altitude_observation_error_m", "altitude_threshold_m")


def test_prim_recovers_planted_box_in_unit_cube(make_labels):
    # good iff 0.2 <= x0 <= 0.7 and x1 >= 0.3 (one-sided), 2 % label noise, x2 and x3 inert
    rng = np.random.default_rng(10)
    x = rng.random((4000, 4))
    good = (x[:, 0] >= 0.2) & (x[:, 0] <= 0.7) & (x[:, 1] >= 0.3)
    good ^= rng.random(4000) < 0.02
    prim = prim_box(make_labels(x, good, NAMES), seed=0)
    box = prim.box
    assert set(box.limits) == {NAMES[0], NAMES[1]}  # inert factors left free
    assert box.limits[NAMES[0]] == pytest.approx((0.2, 0.7), abs=0.03)
    assert box.limits[NAMES[1]][0] == pytest.approx(0.3, abs=0.03)
    assert box.restricted[NAMES[1]] == (True, False)  # the top side is free (the sample's max)
    assert box.stats["density"] > 0.95 and box.stats["coverage"] > 0.93
    assert box.stats["mass"] == pytest.approx(0.35, abs=0.03)
    assert (prim.restrictions["quasi_p_value"] < 1e-10).all()
    t = prim.trajectory
    assert t.iloc[0].mass == 1 and t.mass.is_monotonic_decreasing
    assert t.mass.iloc[-1] >= 0.05 - 1e-9  # min_mass


def test_prim_recovers_planted_box_of_synthetic_campaign(planted_labels):
    box = prim_box(planted_labels, seed=0).box
    for name in ("pitch_observation_error_rad", "dwell_time_s", "elevator_motor_error_deg"):
        sd = table1_population()[name].frozen().std()
        lo, hi = PLANTED_BOX[name]
        lo_r, hi_r = box.restricted[name]
        if lo_r:
            assert box.limits[name][0] == pytest.approx(lo, abs=0.1 * sd)
        assert hi_r and box.limits[name][1] == pytest.approx(hi, abs=0.1 * sd)
    assert "altitude_threshold_m" not in box.limits  # the inert factor
    assert box.stats["density"] > 0.9 and box.stats["coverage"] > 0.9


def test_density_floor_and_the_one_default_box(planted_labels):
    # the default box: the best coverage * density among the boxes with density >= 0.9
    default = prim_box(planted_labels, seed=0)
    assert default.threshold == DEFAULT_BOX_DENSITY == 0.9 and default.threshold_reached
    assert prim_box(planted_labels, threshold=0.9, seed=0).box == default.box  # what the paper passed
    assert prim_box(planted_labels, threshold=None, seed=0).box == default.box  # None: the default
    t = default.trajectory
    dense = t[t.density >= 0.9]
    assert default.selected_step == dense.objective.idxmax()
    # a higher floor gives a denser, smaller box; no floor gives the best coverage * density
    strict = prim_box(planted_labels, threshold=0.99, seed=0).box
    assert strict.stats["density"] >= 0.99 and strict.stats["mass"] < default.box.stats["mass"]
    free = prim_box(planted_labels, threshold=0, seed=0)
    assert free.selected_step == t.objective.idxmax()


def test_an_unreachable_floor_falls_back_to_the_best_objective(planted_labels, caplog):
    result = prim_box(planted_labels, threshold=1.0, min_mass=0.2, seed=0)
    assert not result.threshold_reached
    assert result.selected_step == result.trajectory.objective.idxmax()
    assert "no PRIM box reaches density 1" in caplog.text
    assert result.box.details["selection"] == "the best coverage * density (no box reaches density 1)"


def test_no_structure_gives_no_box(null_labels):
    # no factor matters: PRIM's selected box is the whole space or holds no supported restriction
    result = prim_box(null_labels, seed=0)
    assert result.box is None and not result.found
    assert result.restrictions.empty
    assert len(result.trajectory) > 10  # the peeling still ran and is kept


def test_box_at_walks_the_peeling_trajectory(planted_labels):
    prim = prim_box(planted_labels, seed=0)
    last = len(prim.trajectory) - 1
    boxes = [prim.box_at(i) for i in (1, prim.selected_step, last)]
    masses = [b.stats["mass"] for b in boxes]
    assert masses[0] > masses[1] > masses[2]
    for i, b in zip((1, prim.selected_step, last), boxes):
        assert b.stats["mass"] == pytest.approx(prim.trajectory.loc[i, "mass"])  # no subsample: the same runs
        assert b.details["step"] == i and b.details["pasted"] is False
        assert set(b.details["quasi_p_values"]) == set(b.limits)
    assert boxes[0].details["quasi_p_values"]  # one restriction at step 1
    with pytest.raises(ConfigError, match=rf"^box index must be an integer >= 1 and <= {last}; got 0$"):
        prim.box_at(0)
    with pytest.raises(ConfigError, match=r"^box index must be an integer >= 1 and <= "):
        prim.box_at(last + 1)


def test_prim_resample_reproduces_the_planted_factors(planted_labels):
    prim = prim_box(planted_labels, seed=0)
    result = prim_resample(planted_labels, prim, n=6, seed=1)
    t = result.to_frame().set_index("factor")
    assert list(t.columns) == ["in_box", "reproduce_coverage_pct", "reproduce_density_pct"]
    for name in ("pitch_observation_error_rad", "dwell_time_s", "elevator_motor_error_deg"):
        assert t.loc[name, "in_box"] and t.loc[name, "reproduce_coverage_pct"] == 100
        assert t.loc[name, "reproduce_density_pct"] == 100
    assert t.loc["altitude_threshold_m", "reproduce_coverage_pct"] <= 50  # the inert factor
    r = result.resamples
    assert len(r) == 6 and r.box_found.all() and (r.n_runs == len(planted_labels.runs) // 2).all()
    assert (r.density_left_out > 0.85).all()  # the planted box holds on the runs left out
    again = prim_resample(planted_labels, prim, n=6, seed=1)
    pd.testing.assert_frame_equal(again.resamples, r)


def test_knn_box_lies_in_the_good_region(planted_labels):
    top = ("pitch_observation_error_rad", "dwell_time_s", "elevator_motor_error_deg")
    result = knn_box(planted_labels, fit_knn(planted_labels, factors=top, seed=0))
    box = result.box
    assert box.method == "knn" and box.stats["density"] > 0.85
    for name, (lo, hi) in box.limits.items():
        p_lo, p_hi = PLANTED_BOX[name]
        slack = 0.1 * table1_population()[name].frozen().std()
        assert p_lo - slack <= lo < hi <= p_hi + slack


def test_box_json_round_trip(tmp_path, planted_labels):
    box = prim_box(planted_labels, seed=0).box
    path = box.write(tmp_path / "box.json")
    again = read_box(path)
    assert again.limits == box.limits  # JSON keeps a float exactly (repr round-trips)
    assert again.restricted == box.restricted and again.fpm_m == 2.0
    assert box_stats(again, planted_labels.runs, planted_labels.good) == box.stats
    data = json.loads(path.read_text())
    assert data["format"] == "hfsim-box"
    assert set(data["stats"]) >= {"coverage", "density", "mass"}


def test_box_naming_unknown_factor(tmp_path):
    path = tmp_path / "box.json"
    path.write_text(json.dumps({"format": "hfsim-box", "limits": {"dwell_tim": {"low": 0.05, "high": 0.4}}}))
    with pytest.raises(UnknownNameError, match=r"^unknown factor in box 'dwell_tim'; did you mean 'dwell_time_s'\?$"):
        read_box(path)


def test_box_errors(tmp_path):
    with pytest.raises(ConfigError, match=r"^box.limits.dwell_time_s.high must be > low \(0.5\); got 0.4$"):
        Box({"dwell_time_s": (0.5, 0.4)})
    with pytest.raises(ConfigError, match=r"^box file must be an existing box.json; got '.*missing.json'$"):
        read_box(tmp_path / "missing.json")
    assert set(FACTORS) >= set(PLANTED_BOX)


def _diagonal_band_fpi_m(runs, rng):
    """Good where e_theta and e_de cancel (as in the real campaign), T_RT a weak third factor."""
    a = runs["pitch_observation_error_rad"].to_numpy() / 0.02
    b = runs["elevator_motor_error_deg"].to_numpy() / 2.0
    r = (runs["reaction_time_s"].to_numpy() - 0.22) / 0.09
    return 10 * np.abs(a + b) + 1.5 * r + rng.normal(0, 2.0, len(runs))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_density_target_survives_pasting_and_releasing(tmp_path, seed):
    # a box cannot fit a diagonal band: releasing a weak restriction used to take the box from
    # the 0.9 asked for down to about 0.8
    path = write_synthetic_dataset(tmp_path / "band", 500, seed=seed, fpi=_diagonal_band_fpi_m, departed_above_m=None)
    labels = label_runs(load_dataset(path), poor_fraction=0.5)
    result = prim_box(labels, threshold=0.9, seed=0)
    assert result.trajectory["density"].max() >= 0.9
    assert result.box.stats["density"] >= 0.9
