"""The scenario's [atmosphere] (hfsim/atmosphere.py) through JSBSim's own turbulence models."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from hfsim.atmosphere import atmosphere_from_table
from hfsim.errors import ConfigError
from hfsim.resources import resolve
from hfsim.scenario import scenario_from_dict


def _scenario(name: str, **atmosphere):
    data = tomllib.loads(resolve("scenario", name).read_text())
    data["atmosphere"] = atmosphere
    return scenario_from_dict(data)


def test_atmosphere_reads():
    a = atmosphere_from_table({"turbulence": "milspec", "severity": "light"})
    assert (a.turbulence, a.severity_index, a.stochastic) == ("milspec", 3, True)
    assert atmosphere_from_table({}).still
    assert not atmosphere_from_table({"turbulence": "tustin"}).stochastic  # no intensity: no draws
    with pytest.raises(ConfigError, match=r"^unknown severity in atmosphere.severity 'lite'; did you mean 'light'\?$"):
        atmosphere_from_table({"turbulence": "milspec", "severity": "lite"})
    with pytest.raises(ConfigError, match=r"^atmosphere.severity must be an integer >= 0 and <= 7; got 9$"):
        atmosphere_from_table({"severity": 9})


def _fly(flyer, seed):
    from hfsim.factors import table2_baseline

    result = flyer.fly(table2_baseline(), seed)
    return result, np.column_stack([result.trajectory[k] for k in ("altitude_m", "pitch_rad", "elevator_deg")])


@pytest.mark.jsbsim
@pytest.mark.parametrize("model", ["milspec", "tustin"])
def test_same_seed_same_flight_on_a_new_and_a_reset_executive(model):
    from hfsim.flight import Flyer

    sc = _scenario("paper", turbulence=model, severity="moderate")
    calm, turbulent = Flyer(_scenario("paper")), Flyer(sc)
    first, a = _fly(turbulent, 7)
    _, b = _fly(turbulent, 8)  # another draw in between ...
    _, c = _fly(turbulent, 7)  # ... then the first seed again, on the reset executive (milspec) or a new one
    _, fresh = _fly(Flyer(sc), 7)
    assert first.status == "ok", first.reason
    assert np.array_equal(a, c) and np.array_equal(a, fresh)
    assert not np.array_equal(a, b)
    _, still = _fly(calm, 7)
    assert not np.array_equal(a, still)


@pytest.mark.jsbsim
def test_an_up_gust_lifts_the_approach_and_the_ideal_pilot_corrects_it():
    from test_tasks import ideal_factors

    from hfsim.flight import Flyer

    still = Flyer("approach").fly(ideal_factors(), 0)
    gust = Flyer(_scenario("approach", gust_up_mps=3.0, gust_start_s=30.0, gust_ramp_s=2.0,
                           gust_hold_s=3.0)).fly(ideal_factors(), 0)
    assert still.status == gust.status == "ok"
    assert gust.max_abs_altitude_error_m > still.max_abs_altitude_error_m + 1.0
    assert gust.metrics["glideslope_rms_dots"] < 0.3


@pytest.mark.slow
def test_same_seed_identical_rows_on_1_and_2_workers(tmp_path):
    from hfsim.campaign.config import load_campaign
    from hfsim.campaign.executors import LocalExecutor
    from hfsim.campaign.run import run_campaign
    from hfsim.dataset import read_runs

    scenario = tmp_path / "turbulent.toml"
    scenario.write_text(resolve("scenario", "paper").read_text()
                        + '\n[atmosphere]\nturbulence = "milspec"\nseverity = "light"\n')
    config = load_campaign("paper").replace(runs=6, scenario=str(scenario))
    tables = []
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        with LocalExecutor(workers) as executor:
            run_campaign(config, out, executor, quiet=True)
        tables.append(read_runs(out).to_pandas().drop(columns=["wall_time_s"]).sort_values("run_id")
                      .reset_index(drop=True))
    assert tables[0].equals(tables[1])
    assert (tables[0]["status"] == "ok").sum() >= 3


def test_the_tornado_replicates_each_point_under_turbulence(tmp_path):
    from hfsim.studies.tornado import load_tornado
    from hfsim.studies.tornado.design import tornado_tasks

    still = load_tornado("tornado")
    assert still.flights_per_point == 1  # bias errors in still air: one flight per point
    turbulent = still.replace(scenario="approach_turbulent", replicates=3)
    assert turbulent.stochastic_atmosphere and turbulent.flights_per_point == 3
    tasks = tornado_tasks(turbulent)
    assert len(tasks) == 13 * 3
    # common random numbers: replicate r has the same seed at every point
    seeds = {(dict(t.columns)["point"], dict(t.columns)["replicate"]): t.spawn_key for t in tasks}
    assert seeds[(0, 1)] == seeds[(7, 1)] != seeds[(0, 2)]


# --- a steady head or tail wind ---------------------------------------------------------------


def test_head_wind_reads():
    assert atmosphere_from_table({"head_wind_mps": 10}).head_wind_mps == 10.0
    assert not atmosphere_from_table({"head_wind_mps": -5.0}).still  # a tail wind
    assert atmosphere_from_table({}).to_dict().get("head_wind_mps") is None  # absent from still air's dict
    assert _scenario("approach", head_wind_mps=10.0).to_dict()["atmosphere"]["head_wind_mps"] == 10.0


@pytest.mark.parametrize("name, table, message", [
    ("approach", {"head_wind_mps": "10"}, "atmosphere.head_wind_mps must be a finite number >= -30 and <= 30 "
                                          "[m/s (negative: a tail wind)]; got '10'"),
    ("approach", {"head_wind_mps": 31.0}, "atmosphere.head_wind_mps must be a finite number >= -30 and <= 30"),
    ("approach_c172p", {"head_wind_mps": -20.0}, "atmosphere.head_wind_mps must be at most 0.4 times "
                                                 "trim.airspeed_mps in size, <= 16 [m/s]; got -20.0"),
    ("pitch_disturbance", {"head_wind_mps": 5.0}, "atmosphere.head_wind_mps must be absent or 0 under "
                                                  "task.kind = 'pitch_disturbance'"),
])
def test_head_wind_errors_are_one_line(name, table, message):
    with pytest.raises(ConfigError) as info:
        _scenario(name, **table)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_the_air_mass_path_that_flies_a_ground_path():
    import math

    from hfsim.atmosphere import air_path_angle_rad

    g, v = math.radians(-3.0), 90.0
    assert air_path_angle_rad(g, v, 0.0) == g
    for wind in (10.0, -10.0, 25.0):
        a = air_path_angle_rad(g, v, wind)
        # the ground velocity is the air velocity plus the wind: it climbs along the ground path
        assert math.atan2(v * math.sin(a), v * math.cos(a) - wind) == pytest.approx(g, abs=1e-12)
    # a head wind: the same descent rate over less ground speed, so the air-mass path is shallower
    assert math.degrees(air_path_angle_rad(g, v, 10.0)) == pytest.approx(-2.6668, abs=1e-4)
    assert air_path_angle_rad(g, v, -10.0) < g


@pytest.mark.jsbsim
def test_the_approach_trims_in_a_head_or_tail_wind_at_its_airspeed_on_its_ground_path():
    import math

    from hfsim.aircraft import load_aircraft
    from hfsim.atmosphere import air_path_angle_rad
    from hfsim.sim import Sim

    sim = Sim(load_aircraft("f16"))
    for wind in (10.0, -10.0, 0.0):  # the still-air trim last: the wind of the one before is gone
        sc = _scenario("approach", head_wind_mps=wind)
        trim = sim.trim(sc.altitude_m, sc.airspeed_mps, sc.heading_deg, flight_path_deg=sc.trim_flight_path_deg,
                        terrain_elevation_m=sc.glidepath.threshold_elevation_m, head_wind_mps=wind)
        ground_speed_mps, climb_mps = sim.ground_velocity_mps()
        assert trim.airspeed_mps == pytest.approx(90.0, abs=1e-3)  # not 90 -+ 2 x the wind, as JSBSim's ic/vw-* alone
        assert math.degrees(math.atan2(climb_mps, ground_speed_mps)) == pytest.approx(-3.0, abs=1e-3)
        air_path = air_path_angle_rad(math.radians(-3.0), 90.0, wind)
        assert ground_speed_mps == pytest.approx(90.0 * math.cos(air_path) - wind, abs=0.01)
    # level flight (the paper's task, JSBSim's full trim) in a 20 m/s head wind
    trim = sim.trim(3000.0, 263.0, 0.0, head_wind_mps=20.0)
    ground_speed_mps, climb_mps = sim.ground_velocity_mps()
    assert trim.airspeed_mps == pytest.approx(263.0, abs=1e-3)
    assert (ground_speed_mps, climb_mps) == (pytest.approx(243.0, abs=0.01), pytest.approx(0.0, abs=1e-3))


def _approach_in(wind: float):
    from hfsim.flight import Flyer

    return Flyer(_scenario("approach", head_wind_mps=wind),
                 signals=("altitude_m", "airspeed_mps", "flight_path_rad", "throttle_norm"))


def _window(flyer, result):
    sc, tr = flyer.scenario, result.trajectory
    height = tr["reference_altitude_m"] - sc.glidepath.threshold_elevation_m
    return (height <= sc.fpi_window_start_height_m) & (height >= sc.fpi_window_end_height_m)


@pytest.mark.jsbsim
def test_an_ideal_pilot_flies_the_approach_in_a_10_mps_head_wind():
    """The autothrottle holds the airspeed it holds in still air, the ground speed is 10 m/s lower,
    the ground path is the glide path, and the ideal pilot stays within 0.3 dot over the window."""
    from test_tasks import ideal_factors

    still_flyer, windy_flyer = _approach_in(0.0), _approach_in(10.0)
    still, windy = still_flyer.fly(ideal_factors(), 0), windy_flyer.fly(ideal_factors(), 0)
    assert still.status == windy.status == "ok", windy.reason
    s, w = _window(still_flyer, still), _window(windy_flyer, windy)
    # the same airspeed along the path: compare at the same heights above the threshold
    s_h, w_h = still.trajectory["reference_altitude_m"][s], windy.trajectory["reference_altitude_m"][w]
    w_air = np.interp(s_h[::-1], w_h[::-1], windy.trajectory["airspeed_mps"][w][::-1])
    assert np.max(np.abs(w_air - still.trajectory["airspeed_mps"][s][::-1])) < 0.2
    def ground_speed(result, window):
        tr = result.trajectory
        return np.diff(tr["along_track_m"])[window[1:]] / np.diff(tr["time_s"])[window[1:]]
    assert np.mean(ground_speed(windy, w)) == pytest.approx(np.mean(ground_speed(still, s)) - 10.0, abs=0.2)
    assert windy.trajectory["flight_path_rad"][0] == pytest.approx(np.radians(-3.0), abs=1e-6)  # over the ground
    dots = windy_flyer.scenario.glidepath.deviation_dots(windy.trajectory["altitude_m"],
                                                         windy.trajectory["along_track_m"])
    assert np.max(np.abs(dots[w])) <= 0.3
    assert windy.flight_time_s > still.flight_time_s + 5.0  # the same path over the ground, flown slower


@pytest.mark.slow
@pytest.mark.jsbsim
def test_same_seed_same_flight_in_a_head_wind_on_a_new_and_a_reset_executive():
    from hfsim.factors import table2_baseline

    flyer = _approach_in(10.0)
    first = flyer.fly(table2_baseline(), 3)
    flyer.fly(dict(table2_baseline(), pitch_observation_error_rad=0.01), 4)  # another flight in between
    again, fresh = flyer.fly(table2_baseline(), 3), _approach_in(10.0).fly(table2_baseline(), 3)
    assert first.status == "ok", first.reason
    for name in ("altitude_m", "airspeed_mps", "along_track_m"):
        assert np.array_equal(first.trajectory[name], again.trajectory[name])
        assert np.array_equal(first.trajectory[name], fresh.trajectory[name])
    assert first.fpi_m == again.fpi_m == fresh.fpi_m
