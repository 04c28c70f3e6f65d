"""The tornado (hfsim.studies.tornado) and `hfsim tornado` with its baseline check.

Known-answer tests fly a linear fake whose swings are known in closed form (a planted inert
factor must have swing 0 and rank last; common random numbers must cancel the noise out of its
swing). The JSBSim tests run the command as a user (or a CI job) does: the shipped baseline must
pass, and a change of the pilot model must fail the check.
"""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from cli_helpers import assert_one_line_error, run_hfsim

from hfsim.campaign import DaskExecutor, InlineExecutor, LocalExecutor
from hfsim.errors import ConfigError
from hfsim.factors import FACTOR_NAMES, FACTORS
from hfsim.resources import shipped_folder
from hfsim.studies.tornado import (
    ATOL_M,
    RTOL,
    TornadoConfig,
    compare_tornado,
    load_tornado,
    plot_tornado,
    read_baseline,
    run_tornado,
    tornado_from_fpis,
    tornado_points,
    tornado_tasks,
    write_baseline,
)

SHIPPED_BASELINE = shipped_folder("baseline") / "tornado.json"

# FPI of the fake = 10 m + sum(COEF[name] * value); dwell time is the planted inert factor
COEF = {
    "dwell_time_s": 0.0,
    "pitch_observation_error_rad": 400.0,
    "altitude_observation_error_m": 1.0,
    "altitude_threshold_m": -0.5,
    "reaction_time_s": 10.0,
    "elevator_motor_error_deg": 2.0,
}


class LinearFlyer:
    """A 'flight' whose FPI is linear in the factors, plus seed noise when the pilot is noisy."""

    def __init__(self, noisy: bool) -> None:
        self.noisy = noisy

    def fly(self, factors, seed):
        fpi_m = 10.0 + sum(COEF[n] * factors[n] for n in FACTOR_NAMES)
        if self.noisy:
            fpi_m += np.random.default_rng(seed).normal(0.0, 3.0)
        return SimpleNamespace(status="ok", fpi_m=fpi_m, reason=None, n_actions=1, n_readings=1,
                               flight_time_s=1.0, max_abs_altitude_error_m=fpi_m, trajectory={})


def linear_flyer(scenario, aircraft, pilot):
    return LinearFlyer(noisy=(pilot or {}).get("error_mode") == "noise")


LINEAR = "studies.test_tornado:linear_flyer"
"""The linear fake flight, by import path (a config's ``flyer``)."""


def _fake(config: TornadoConfig) -> TornadoConfig:
    """`config` flown by the linear fake flight."""
    return config.replace(flyer=LINEAR)


def expected_swing(config: TornadoConfig, name: str) -> float:
    return abs(COEF[name]) * 2 * config.fraction * abs(config.baseline[name])


# -- configuration ----------------------------------------------------------------------------------


def test_shipped_config_is_table2_at_20_percent():
    config = load_tornado("tornado")
    assert config.fraction == 0.2 and config.error_mode == "bias" and config.flights_per_point == 1
    for name, factor in FACTORS.items():
        assert config.values(name) == {"low": factor.low, "baseline": factor.baseline, "high": factor.high}


def test_points_are_one_at_a_time():
    config = load_tornado()
    points = tornado_points(config)
    assert len(points) == 13 and points[0].factors == config.baseline
    for point in points[1:]:
        changed = [n for n in FACTOR_NAMES if point.factors[n] != config.baseline[n]]
        assert changed == [point.factor]


def test_noise_replicates_share_seeds_across_points():
    config = load_tornado().replace(pilot={"error_mode": "noise"}, replicates=4)
    tasks = tornado_tasks(config)
    assert len(tasks) == 13 * 4
    assert sorted(t.run_id for t in tasks) == list(range(52))
    for p in range(13):  # replicate r has the same seed at every point
        assert [t.spawn_key for t in tasks[4 * p: 4 * p + 4]] == [(0,), (1,), (2,), (3,)]
    assert len({t.seed_entropy for t in tasks}) == 1


def test_a_campaign_file_gives_its_flight_with_table2():
    config = load_tornado("paper")
    assert config.scenario == "paper" and config.seed == 2014 and config.fraction == 0.2
    assert config.baseline == {n: f.baseline for n, f in FACTORS.items()}


@pytest.mark.parametrize(
    "data, message",
    [
        ({"baseline": {"dwell_time": 0.5}},
         "unknown factor in tornado.baseline 'dwell_time'; did you mean 'dwell_time_s'?"),
        ({"tornado": {"fraction": -0.2}}, "tornado.fraction must be a finite number > 0 and < 1; got -0.2"),
        ({"tornado": {"fraction": 1.5}}, "tornado.fraction must be a finite number > 0 and < 1; got 1.5"),
        ({"tornado": {"fraction": "20 %"}}, "tornado.fraction must be a finite number > 0 and < 1; got '20 %'"),
        ({"tornado": {"replicates": 0}}, "tornado.replicates must be an integer >= 1 and <= 100000; got 0"),
        ({"tornado": {"replicate": 5}}, "unknown key in [tornado] 'replicate'; did you mean 'replicates'?"),
        ({"baseline": {"reaction_time_s": -0.3}}, "tornado.baseline.reaction_time_s must be >= 0 and <= 10 [s]; got -0.3"),
        ({"baseline": {"dwell_time_s": 0.0}}, "tornado.baseline.dwell_time_s must be >= 0.01 and <= 10 [s]; got 0.0"),
        ({"pilot": {"error_mode": "nois"}}, "unknown error mode in tornado.pilot.error_mode 'nois'; did you mean 'noise'?"),
        ({"factors": {}}, "unknown section in the tornado file 'factors'"),
    ],
)
def test_bad_config_is_named_in_the_error(data, message):
    with pytest.raises(ConfigError) as info:
        TornadoConfig.from_dict(data)
    assert message in str(info.value)


# -- known answers on the fake flight ----------------------------------------------------------------


def test_planted_inert_factor_ranks_last_and_swings_are_exact():
    config = load_tornado()
    result = run_tornado(_fake(config), executor=InlineExecutor())
    assert result.ranking()[-1] == "dwell_time_s"
    assert result.swing("dwell_time_s").swing_m == 0.0
    for name in FACTOR_NAMES:
        assert result.swing(name).swing_m == pytest.approx(expected_swing(config, name), rel=1e-9)
    swings = [expected_swing(config, n) for n in result.ranking()]
    assert swings == sorted(swings, reverse=True)
    frame = result.to_frame()
    assert list(frame.columns) == ["rank", "factor", "symbol", "unit", "low_value", "baseline_value",
                                   "high_value", "fpi_low_m", "fpi_baseline_m", "fpi_high_m", "swing_m"]
    assert list(frame["factor"]) == list(result.ranking())


def test_common_random_numbers_cancel_noise_from_the_swings():
    config = load_tornado().replace(pilot={"error_mode": "noise"}, replicates=8)
    result = run_tornado(_fake(config), executor=InlineExecutor())
    assert result.flights_per_point == 8
    inert = result.swing("dwell_time_s")
    assert inert.swing_m == pytest.approx(0.0, abs=1e-9)  # the same noise at every point
    assert inert.swing_ci95_m == pytest.approx(0.0, abs=1e-9)
    assert inert.fpi_low_ci95_m > 1.0  # while each point's own interval is wide (sigma 3 m)
    for name in FACTOR_NAMES:
        assert result.swing(name).swing_m == pytest.approx(expected_swing(config, name), abs=1e-9)
    assert result.ranking()[-1] == "dwell_time_s"
    frame = result.to_frame()
    assert {"replicates", "fpi_low_ci95_m", "swing_ci95_m", "departed_high"} <= set(frame.columns)


def test_departed_flights_are_left_out_and_counted():
    config = load_tornado().replace(pilot={"error_mode": "noise"}, replicates=3)
    fpis = np.full((13, 3), 20.0)
    fpis[2, 1] = np.nan  # t_d high, replicate 1 departed
    fpis[3, :] = np.nan  # e_theta low: every replicate departed
    result = tornado_from_fpis(config, fpis)
    assert result.departed == 4
    assert result.swing("dwell_time_s").departed_high == 1
    assert result.swing("dwell_time_s").fpi_high_m == 20.0
    assert math.isnan(result.swing("pitch_observation_error_rad").swing_m)
    assert result.ranking()[0] == "pitch_observation_error_rad"  # NaN (all departed) ranks first


def test_same_tasks_same_result_in_any_order():
    config = load_tornado().replace(pilot={"error_mode": "noise"}, replicates=3)
    a = run_tornado(_fake(config), executor=InlineExecutor())
    with LocalExecutor(2) as executor:
        b = run_tornado(_fake(config), executor=executor)
    assert a.to_dict() == b.to_dict()


# -- comparison and the baseline file ---------------------------------------------------------------


@pytest.fixture(scope="module")
def fake_result():
    return run_tornado(_fake(load_tornado()), executor=InlineExecutor())


def _moved(result, factor, level, delta_m):
    fpis = np.array([[result.baseline_fpi_m]] + [[getattr(result.swing(n), f"fpi_{lv}_m")]
                                                  for n in FACTOR_NAMES for lv in ("low", "high")])
    index = 0 if factor is None else 1 + 2 * FACTOR_NAMES.index(factor) + (level == "high")
    fpis[index, 0] += delta_m
    return tornado_from_fpis(result.config, fpis)


def test_comparison_passes_within_tolerance_and_fails_beyond(fake_result):
    assert compare_tornado(fake_result, fake_result).passed
    ref = fake_result.swing("elevator_motor_error_deg").fpi_high_m
    tol = ATOL_M + RTOL * ref
    assert compare_tornado(_moved(fake_result, "elevator_motor_error_deg", "high", 0.9 * tol), fake_result).passed
    comparison = compare_tornado(_moved(fake_result, "elevator_motor_error_deg", "high", 1.1 * tol), fake_result)
    assert not comparison.passed and comparison.ranking_same
    (row,) = comparison.moved
    assert (row.factor, row.level) == ("elevator_motor_error_deg", "high")
    assert row.change_m == pytest.approx(1.1 * tol)
    report = comparison.report()
    assert "e_de high" in report and "MOVED" in report and "tornado check FAILED: 1 of 13 FPIs moved" in report


def test_comparison_fails_when_the_ranking_changes(fake_result):
    # raise e_h's high FPI so that its swing overtakes T_RT's, with a tolerance that hides the move
    swapped = _moved(fake_result, "altitude_observation_error_m", "high", 2.0)
    comparison = compare_tornado(swapped, fake_result, rtol=1.0, atol_m=10.0)
    assert not comparison.moved and not comparison.ranking_same and not comparison.passed
    assert "(CHANGED)" in comparison.report() and "the ranking changed" in comparison.report()


def test_comparison_fails_when_the_points_differ(fake_result):
    other = run_tornado(load_tornado().replace(fraction=0.1, flyer=LINEAR), executor=InlineExecutor())
    comparison = compare_tornado(other, fake_result, rtol=1.0, atol_m=100.0)
    assert not comparison.passed
    assert "reaction_time_s low is 0.27; the reference's is 0.24" in comparison.report()


def test_baseline_round_trip_keeps_versions_and_command(tmp_path, fake_result):
    path = write_baseline(fake_result, tmp_path / "b.json", command="hfsim tornado x --check b.json --update")
    stored = read_baseline(path)
    assert set(stored.versions) == {"hfsim", "jsbsim", "numpy"}
    assert stored.command == "hfsim tornado x --check b.json --update"
    assert stored.result.to_dict() == fake_result.to_dict()
    assert compare_tornado(fake_result, stored).passed


@pytest.mark.parametrize(
    "text, message",
    [
        ("{not json", "is not valid JSON: Expecting property name enclosed in double quotes: line 1 column 2"),
        ('{"format": "something"}', "is not a tornado baseline: its format must be 'hfsim-tornado-baseline'; got 'something'"),
        ('{"format": "hfsim-tornado-baseline"}', "is not a tornado baseline: it has no 'config'"),
        ("[1, 2]", "is not a tornado baseline"),
    ],
)
def test_malformed_baseline_is_a_config_error(tmp_path, text, message):
    path = tmp_path / "b.json"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        read_baseline(path)
    assert message in str(info.value)


def test_plot_takes_the_result(tmp_path, fake_result):
    from matplotlib.figure import Figure

    from hfsim.plots import save

    fig = plot_tornado(fake_result)
    assert isinstance(fig, Figure)
    save(fig, tmp_path / "t.png")
    assert (tmp_path / "t.png").stat().st_size > 10_000


def test_the_flights_are_a_dataset_in_the_output_folder(tmp_path):
    from hfsim.dataset import dataset_status, read_runs

    config = load_tornado().replace(pilot={"error_mode": "noise"}, replicates=3)
    result = run_tornado(_fake(config), tmp_path / "t", InlineExecutor())
    status = dataset_status(tmp_path / "t")
    assert status["kind"] == "tornado" and status["complete"] and status["runs_done"] == 39
    runs = read_runs(tmp_path / "t").to_pandas()
    assert runs["point"].tolist() == [p for p in range(13) for _ in range(3)]
    assert runs["replicate"].tolist() == [0, 1, 2] * 13
    again = run_tornado(_fake(config), tmp_path / "t", InlineExecutor())  # all on disk
    assert again.to_dict() == result.to_dict()


# -- the command, bad input (nothing is flown) --------------------------------------------------------


@pytest.mark.slow
def test_unknown_factor_in_config_is_one_line(tmp_path):
    config = tmp_path / "t.toml"
    config.write_text("[baseline]\npitch_error_rad = 0.02\n")
    assert_one_line_error(run_hfsim("tornado", config, "--out", tmp_path),
                          "hfsim tornado: error: unknown factor in tornado.baseline 'pitch_error_rad'")


def test_negative_fraction_is_one_line(tmp_path):
    config = tmp_path / "t.toml"
    config.write_text("[tornado]\nfraction = -0.2\n")
    assert_one_line_error(run_hfsim("tornado", config, "--out", tmp_path),
                          "tornado.fraction must be a finite number > 0 and < 1; got -0.2")


@pytest.mark.slow
def test_missing_baseline_is_one_line(tmp_path):
    assert_one_line_error(run_hfsim("tornado", "--check", tmp_path / "nowhere.json"),
                          "baseline file", "nowhere.json' does not exist (write one with --update)")


@pytest.mark.slow
def test_malformed_baseline_is_one_line(tmp_path):
    path = tmp_path / "b.json"
    path.write_text('{"format": "hfsim-tornado-baseline", "config": ')
    assert_one_line_error(run_hfsim("tornado", "--check", path), "b.json' is not valid JSON")


@pytest.mark.slow
def test_unknown_config_name_and_update_without_check_are_one_line():
    assert_one_line_error(run_hfsim("tornado", "tornadoo"), "unknown campaign 'tornadoo'; did you mean 'tornado'?")
    assert_one_line_error(run_hfsim("tornado", "--update"), "--update needs --check BASELINE")


# -- the command with JSBSim: the regression guard ----------------------------------------------------


@pytest.mark.slow
@pytest.mark.jsbsim
def test_shipped_baseline_passes_and_outputs_are_written(tmp_path):
    """The CI guard: fails when a change anywhere moves the tornado beyond the tolerance."""
    proc = run_hfsim("tornado", "--check", SHIPPED_BASELINE, "--out", tmp_path, "--quiet")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "tornado check passed: 13 of 13 FPIs within tolerance" in proc.stdout
    frame = pd.read_csv(tmp_path / "tornado.csv")
    assert list(frame["rank"]) == [1, 2, 3, 4, 5, 6]
    assert frame["swing_m"].is_monotonic_decreasing
    assert (frame[["fpi_low_m", "fpi_baseline_m", "fpi_high_m"]] > 0).all().all()
    assert (tmp_path / "tornado.png").stat().st_size > 20_000
    stored = json.loads(SHIPPED_BASELINE.read_text())
    assert stored["command"] == "hfsim tornado tornado --check data/baselines/tornado.json --update"
    assert list(frame["factor"]) == stored["ranking"]


@pytest.mark.slow
@pytest.mark.jsbsim
def test_a_changed_neuromuscular_lag_fails_the_check(tmp_path):
    shipped = (shipped_folder("campaign") / "tornado.toml").read_text()
    config = tmp_path / "slower-hands.toml"
    config.write_text(shipped.replace('error_mode = "bias"', 'error_mode = "bias"\nneuromuscular_time_constant_s = 0.25'))
    assert load_tornado(config).pilot["neuromuscular_time_constant_s"] == 0.25
    proc = run_hfsim("tornado", config, "--check", SHIPPED_BASELINE, "--quiet")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "tornado check FAILED:" in proc.stdout and "FPIs moved beyond tolerance" in proc.stdout
    table = proc.stdout.split("check against", 1)[1]
    assert table.count("MOVED") >= 7  # most points move (tau_NS 0.2 -> 0.25 s moves FPIs by up to 8 %)
    assert "pilot.neuromuscular_time_constant_s is 0.25; the reference's is 'the default'" in proc.stdout


@pytest.mark.jsbsim
def test_a_changed_pitch_gain_fails_in_the_library():
    stored = read_baseline(SHIPPED_BASELINE)
    config = load_tornado().replace(pilot={"error_mode": "bias", "pitch_kp_deg_per_deg": 2.1})
    with LocalExecutor(2) as executor:
        comparison = compare_tornado(run_tornado(config, executor=executor), stored)
    assert not comparison.passed and len(comparison.moved) >= 7


@pytest.mark.slow
@pytest.mark.jsbsim
def test_dask_gives_the_same_tornado():
    with LocalExecutor(1) as executor:
        local = run_tornado(executor=executor)
    with DaskExecutor(local_workers=1) as executor:
        dask = run_tornado(executor=executor)
    assert dask.to_dict() == local.to_dict()


@pytest.mark.slow
@pytest.mark.jsbsim
def test_check_without_a_file_checks_the_shipped_baseline_from_an_empty_folder(tmp_path):
    proc = run_hfsim("tornado", "--check", "--quiet", "--workers", "2", cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "tornado check passed: 13 of 13 FPIs within tolerance" in proc.stdout
    assert not list(tmp_path.iterdir())  # without --out nothing is written


@pytest.mark.slow
@pytest.mark.jsbsim
def test_a_tornado_killed_mid_way_flies_only_the_missing_points(tmp_path):
    """SIGKILL after the first shard: the rerun flies only the missing points and writes the
    same tornado.csv as a tornado flown in one go."""
    import os
    import signal
    import subprocess
    import sys
    import textwrap
    import time

    from hfsim.dataset import read_manifest, read_runs

    out = tmp_path / "t"
    script = textwrap.dedent(f"""
        from hfsim.campaign.store import DatasetWriter
        from hfsim.cli import main
        DatasetWriter.__init__.__kwdefaults__["shard_runs"] = 2  # a shard every 2 flights
        DatasetWriter.__init__.__kwdefaults__["flush_interval_s"] = 1e9  # ... and only then, however slow
        main(["tornado", "--out", {str(out)!r}, "--workers", "1", "--quiet"])
    """)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    proc = subprocess.Popen([sys.executable, "-c", script], env=env, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while len(list((out / "runs").glob("part-*.parquet"))) < 2 if (out / "runs").exists() else True:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = len(read_runs(out))
    assert 4 <= done < 13, done
    rerun = run_hfsim("tornado", "--out", out, "--workers", "2", "--quiet")
    assert rerun.returncode == 0, rerun.stderr
    sessions = read_manifest(out)["sessions"]
    assert sessions[-1]["runs_flown"] == 13 - done  # only the missing points
    assert sorted(read_runs(out).column("run_id").to_pylist()) == list(range(13))
    whole = run_hfsim("tornado", "--out", tmp_path / "whole", "--workers", "2", "--quiet")
    assert whole.returncode == 0, whole.stderr
    assert (out / "tornado.csv").read_text() == (tmp_path / "whole" / "tornado.csv").read_text()
