"""Task kinds as data (hfsim/tasks.py): the glideslope approach, its metrics and its errors."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from hfsim.errors import ConfigError
from hfsim.resources import resolve
from hfsim.scenario import load_scenario, scenario_from_dict
from hfsim.tasks import DOT_DEG, Glidepath

APPROACH = tomllib.loads(resolve("scenario", "approach").read_text())


def _approach(**changes):
    data = {k: dict(v) for k, v in APPROACH.items()}
    for section, table in changes.items():
        data.setdefault(section, {}).update(table)
    return data


def ideal_factors():
    """Errors 0, PCT_h 0.5 m, the dwell and reaction times at their Table 1 medians."""
    from hfsim.studies.identify.run import median_factors

    m = median_factors()
    return dict(m, pitch_observation_error_rad=0.0, altitude_observation_error_m=0.0,
                elevator_motor_error_deg=0.0, altitude_threshold_m=0.5)


def test_paper_scenario_is_an_altitude_change_and_unchanged():
    sc = load_scenario("paper")
    assert sc.kind == "altitude_change" and sc.glidepath is None and sc.atmosphere.still
    assert set(sc.to_dict()) == {"scenario", "trim", "timeline", "reference", "performance"}
    assert sc.metric_columns() == {}


def test_glidepath_geometry():
    g = Glidepath(threshold_distance_m=10_000.0, threshold_elevation_m=500.0, path_angle_deg=3.0)
    assert g.start_height_m == pytest.approx(10_000 * math.tan(math.radians(3)))
    assert g.path_altitude_m(10_000.0) == pytest.approx(500.0)
    assert g.position_at_height_m(60.0) == pytest.approx(10_000 - 60 / math.tan(math.radians(3)))
    # one dot is DOT_DEG of angle seen from the threshold: 2 km out, 0.35 deg is 12.2 m
    x = 8_000.0
    above = 500.0 + 2000.0 * math.tan(math.radians(3.0 + DOT_DEG))
    assert g.deviation_dots(above, x) == pytest.approx(1.0)
    assert g.deviation_m(above, x) == pytest.approx(2000.0 * (math.tan(math.radians(3.35)) - math.tan(math.radians(3))))


def test_approach_scenario_reads():
    sc = load_scenario("approach")
    assert sc.kind == "glideslope"
    assert sc.trim_flight_path_deg == -3.0
    assert sc.altitude_m == pytest.approx(500.0 + sc.glidepath.start_height_m)
    assert (sc.fpi_window_start_height_m, sc.fpi_window_end_height_m) == (300.0, 60.0)
    assert sc.metric_columns() == {"glideslope_rms_dots": {"worse": "higher", "unit": "dots"},
                                   "time_outside_band_s": {"worse": "higher", "unit": "s", "band": 1.0}}


@pytest.mark.parametrize("data, message", [
    ({"task": {"kind": "glidslope"}}, "unknown task kind in task.kind 'glidslope'; did you mean 'glideslope'?"),
    (_approach(glideslope={"path_angle_deg": 0.0}), "glideslope.path_angle_deg must be a number > 0 and <= 10 [deg]; got 0.0"),
    (_approach(glideslope={"path_angle_deg": 12}), "glideslope.path_angle_deg must be a number > 0 and <= 10 [deg]; got 12"),
    (_approach(performance={"fpi_window_start_height_m": 900.0}), "performance.fpi_window_start_height_m must be"),
    ({"performance": {"fpi_window_end_s": 90.0}}, "performance.fpi_window_end_s must be a finite number > 10 and <= 70"),
    ({"performance": {"fpi_window_start_s": 5.0}}, "performance.fpi_window_start_s must be a finite number >= 10 and <= 70"),
    ({"atmosphere": {"turbulence": "dryden"}}, "unknown turbulence model in atmosphere.turbulence 'dryden'"),
    ({"atmosphere": {"crosswind_mps": 5.0}}, "atmosphere.crosswind_mps must be absent or 0"),
    ({"metrics": {"glideslope_rms_dot": {}}}, "unknown metric in [metrics] 'glideslope_rms_dot'; did you mean 'glideslope_rms_dots'?"),
    ({"metrics": {"glideslope_rms_dots": {}}}, "metrics.glideslope_rms_dots must be a metric of the tasks ['glideslope']"),
    ({"metrics": {"time_outside_band_s": {"worse": "up"}}}, 'metrics.time_outside_band_s.worse must be "higher" or "lower"'),
    (_approach(trim={"altitude_m": 900.0}), "trim.altitude_m must be absent under task.kind = 'glideslope'"),
])
def test_task_errors(data, message):
    with pytest.raises(ConfigError) as info:
        scenario_from_dict(data)
    text = str(info.value)
    assert message in text and "\n" not in text


def test_unknown_task_kind_is_one_line_on_the_command_line(tmp_path):
    from cli_helpers import assert_one_line_error, run_hfsim

    path = tmp_path / "bad.toml"
    path.write_text('[task]\nkind = "landing"\n')
    assert_one_line_error(run_hfsim("fly", "--scenario", path, "--out", tmp_path / "out"),
                          "unknown task kind in task.kind 'landing'")


@pytest.mark.jsbsim
@pytest.mark.parametrize("scenario, aircraft", [("approach", "f16"), ("approach_c172p", "c172p"),
                                                ("approach_b737", "b737")])
def test_approach_trims_on_the_path_and_an_ideal_pilot_stays_within_0_3_dot(scenario, aircraft):
    from hfsim.flight import Flyer

    signals = ("altitude_m", "pitch_rad", "elevator_deg", "pilot_elevator_command_deg", "throttle_norm",
               "airspeed_mps", "flight_path_rad")
    flyer = Flyer(scenario, aircraft, signals=signals)
    result = flyer.fly(ideal_factors(), 0)
    sc, tr = flyer.scenario, result.trajectory
    assert result.status == "ok", result.reason
    assert math.degrees(tr["flight_path_rad"][0]) == pytest.approx(-3.0, abs=1e-6)  # trimmed on the path
    assert tr["throttle_norm"][0] > 0.05  # a powered descent, the autothrottle holding the speed
    height = tr["reference_altitude_m"] - sc.glidepath.threshold_elevation_m
    assert height[-1] <= sc.fpi_window_end_height_m + 1.0  # the flight ends at the window's end
    window = (height <= sc.fpi_window_start_height_m) & (height >= sc.fpi_window_end_height_m)
    dots = sc.glidepath.deviation_dots(tr["altitude_m"], tr["along_track_m"])
    assert window.sum() > 300  # samples at 10 Hz: 42 s of window on the 737, 52 s on the F-16
    assert np.max(np.abs(dots[window])) <= 0.3
    dev = tr["altitude_m"] - tr["reference_altitude_m"]
    assert result.fpi_m == pytest.approx(float(np.sqrt(np.mean(dev[window & (tr["time_s"] >= 2.0)] ** 2))))
    assert result.metrics["glideslope_rms_dots"] == pytest.approx(float(np.sqrt(np.mean(dots[window] ** 2))))
    assert result.metrics["time_outside_band_s"] == 0.0
    # the pilot read the glideslope indicator, never the altimeter
    indicators = {e.indicator for e in result.events if e.kind == "reading"}
    assert "glideslope" in indicators and "altimeter" not in indicators


@pytest.mark.slow
def test_pitch_disturbance_is_a_campaign_task(tmp_path):
    """hfsim identify's compensatory task flown by the campaign: pitch_rms_error_rad is a column,
    a pitch observation error raises it, and a reset executive flies it as a new one."""
    from hfsim.campaign.config import load_campaign
    from hfsim.campaign.run import run_campaign
    from hfsim.dataset import read_manifest, read_runs
    from hfsim.factors import table2_baseline
    from hfsim.flight import Flyer

    sc = load_scenario("pitch_disturbance")
    assert sc.kind == "pitch_disturbance" and sc.end_time_s == 105.0
    assert "pitch_rms_error_rad" in sc.metric_columns()
    flyer = Flyer(sc)
    calm = flyer.fly(dict(table2_baseline(), pitch_observation_error_rad=0.0), 0)
    off = flyer.fly(dict(table2_baseline(), pitch_observation_error_rad=0.04), 0)
    again = flyer.fly(dict(table2_baseline(), pitch_observation_error_rad=0.0), 0)  # on the reset executive
    assert calm.status == off.status == "ok"
    assert off.metrics["pitch_rms_error_rad"] > calm.metrics["pitch_rms_error_rad"] + 0.02
    assert again.metrics == calm.metrics
    out = tmp_path / "campaign"
    run_campaign(load_campaign("paper").replace(runs=2, scenario="pitch_disturbance"), out, quiet=True)
    runs = read_runs(out).to_pandas()
    assert list(runs["status"]) == ["ok", "ok"] and runs["pitch_rms_error_rad"].gt(0).all()
    assert read_manifest(out)["metrics"]["pitch_rms_error_rad"]["worse"] == "higher"


@pytest.mark.slow
@pytest.mark.jsbsim
@pytest.mark.parametrize("scenario, aircraft", [("approach", "f16"), ("approach_c172p", "c172p"),
                                                ("approach_b737", "b737")])
def test_an_approach_flown_after_other_flights_equals_it_flown_first(scenario, aircraft):
    """The rows must not depend on which runs a worker flew before: one Flyer flies three
    Table 1 pilots in turn, and each equals the same pilot flown by a new Flyer, bit for bit (the
    737's reset executive once flew the approach 1e-11 m apart; it now loads afresh)."""
    from hfsim.design import design_factors
    from hfsim.campaign.config import load_campaign
    from hfsim.design import run_seed
    from hfsim.factors import FACTOR_NAMES
    from hfsim.flight import Flyer

    config = load_campaign("paper").replace(runs=3)
    pilots = [dict(zip(FACTOR_NAMES, map(float, row))) for row in design_factors(config)]
    seeds = [run_seed(config.seed, i) for i in range(3)]
    shared = Flyer(scenario, aircraft)
    in_turn = [shared.fly(p, s) for p, s in zip(pilots, seeds)]
    for p, s, seen in zip(pilots, seeds, in_turn):
        first = Flyer(scenario, aircraft).fly(p, s)
        assert (first.status, first.fpi_m, first.metrics) == (seen.status, seen.fpi_m, seen.metrics)


@pytest.mark.jsbsim
def test_an_approach_into_the_ground_departs():
    """Over the approach's terrain the altitude floor is GROUND_CONTACT_HEIGHT_M above the
    threshold's elevation: a pilot who flies the F-16 down onto its gear short of the threshold
    (a -0.06 rad pitch observation error holds it about 3 deg below the path) departs, it does not end ok."""
    from hfsim.flight import GROUND_CONTACT_HEIGHT_M, Flyer

    flyer = Flyer("approach", "f16")
    result = flyer.fly(dict(ideal_factors(), pitch_observation_error_rad=0.06), 0)
    floor = flyer.scenario.glidepath.threshold_elevation_m + GROUND_CONTACT_HEIGHT_M
    assert result.status == "departed" and result.reason.startswith("altitude ")
    assert result.reason.endswith(f"< floor {floor:g} m")
    assert result.altitude_min_m < floor
