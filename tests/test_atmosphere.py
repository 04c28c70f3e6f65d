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
