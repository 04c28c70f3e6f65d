"""`hfsim fly` as a user runs it."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from cli_helpers import assert_one_line_error, run_hfsim

pytestmark = pytest.mark.jsbsim


@pytest.mark.slow
def test_fly_writes_trajectory_plot_and_prints_fpi(tmp_path):
    proc = run_hfsim("fly", "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "status ok; FPI " in proc.stdout
    assert "JSBSim" not in proc.stdout + proc.stderr  # the banner stays quiet
    traj = pd.read_parquet(tmp_path / "trajectory.parquet")
    for column in ("time_s", "altitude_m", "reference_altitude_m", "pitch_rad", "elevator_deg",
                   "pilot_elevator_command_deg", "throttle_norm", "airspeed_mps"):
        assert column in traj.columns
    assert traj["time_s"].iloc[-1] == pytest.approx(70.0)
    events = pd.read_parquet(tmp_path / "events.parquet")
    assert set(events["kind"]) == {"reading", "decision", "action"}
    summary = json.loads((tmp_path / "flight.json").read_text())
    assert f"FPI {summary['fpi_m']:.3f} m" in proc.stdout
    assert (tmp_path / "flight.png").stat().st_size > 10_000


@pytest.mark.slow
def test_factor_flags_change_the_flight(tmp_path):
    a = run_hfsim("fly", "--out", tmp_path / "a")
    b = run_hfsim("fly", "--out", tmp_path / "b", "--pitch-observation-error-rad", "0.0")
    assert a.returncode == b.returncode == 0
    fpi_a = json.loads((tmp_path / "a" / "flight.json").read_text())["fpi_m"]
    fpi_b = json.loads((tmp_path / "b" / "flight.json").read_text())["fpi_m"]
    assert fpi_b < fpi_a


@pytest.mark.slow
def test_jsbsim_messages_let_jsbsim_speak(tmp_path):
    proc = run_hfsim("fly", "--out", tmp_path, "--jsbsim-messages")
    assert proc.returncode == 0
    assert "JSBSim Flight Dynamics Model" in proc.stdout


@pytest.mark.parametrize(
    "args, fragments",
    [
        (["--aircraft", "f61"], ["unknown aircraft 'f61'; did you mean 'f16'?"]),
        (["--scenario", "papr"], ["unknown scenario 'papr'; did you mean 'paper'?"]),
        (["--dwell-time-s", "-0.5"], ["--dwell-time-s must be >= 0.01 and <= 10 [s]; got -0.5"]),
        (["--reaction-time-s", "nan"], ["--reaction-time-s must be a finite number; got nan"]),
        (["--dwell-time-s", "0"], ["--dwell-time-s must be >= 0.01 and <= 10 [s]; got 0.0"]),
        (["--dwell-time-s", "1e308"], ["--dwell-time-s must be >= 0.01 and <= 10 [s]; got 1e+308"]),
        (["--seed", "-1"], ["argument --seed: must be an integer >= 0 and <= 9223372036854775807; got '-1'"]),
        (["--out", "/proc/version"], ["argument --out: must be a folder, not a file; got '/proc/version'"]),
        (["--scenario", "missing/nowhere.toml"], ["scenario file 'missing/nowhere.toml' does not exist"]),
        (["--altitude-threshold-m", "abc"], ["argument --altitude-threshold-m: must be a number; got 'abc'"]),
    ],
)
@pytest.mark.slow
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, fragments):
    assert_one_line_error(run_hfsim("fly", "--out", tmp_path, *args), *fragments)


@pytest.mark.slow
def test_malformed_scenario_toml(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[trim]\naltitude_m = = 3000\n")
    assert_one_line_error(run_hfsim("fly", "--out", tmp_path, "--scenario", bad),
                          "is not valid TOML")
    bad.write_text("[trim]\naltitude_m = -5.0\n")
    assert_one_line_error(run_hfsim("fly", "--out", tmp_path, "--scenario", bad),
                          "trim.altitude_m must be a finite number > 0 and <= 20000 [m]; got -5.0")


def test_trim_failure_is_one_line(tmp_path):
    slow = tmp_path / "slow.toml"
    slow.write_text("[trim]\naltitude_m = 3000.0\nairspeed_mps = 20.0\n")
    assert_one_line_error(run_hfsim("fly", "--out", tmp_path, "--scenario", slow), "could not trim")


@pytest.mark.slow
def test_fly_from_a_campaign_reproduces_its_run(tmp_path):
    from hfsim.campaign import InlineExecutor, load_campaign, run_campaign

    config = load_campaign("paper").replace(name="replay", runs=6, seed=11)
    dataset = run_campaign(config, tmp_path / "c", InlineExecutor(), quiet=True)
    proc = run_hfsim("fly", "--from", dataset, "--run-id", 4, "--out", tmp_path / "again")
    assert proc.returncode == 0, proc.stderr
    assert "identical" in proc.stdout
    assert (tmp_path / "again" / "trajectory.parquet").is_file()
    assert_one_line_error(run_hfsim("fly", "--from", dataset, "--run-id", 9, "--out", tmp_path / "x"),
                          "run_id must be in 0 .. 5; got 9")
    assert_one_line_error(run_hfsim("fly", "--from", tmp_path / "nothing", "--run-id", 0, "--out", tmp_path / "x"),
                          "nothing")
    assert_one_line_error(run_hfsim("fly", "--run-id", 0, "--out", tmp_path / "x"),
                          "--from and --run-id must be given together")
