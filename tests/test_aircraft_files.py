"""Airframes as data (issue 22): the aircraft TOML's keys, their defaults and their one-line errors,
systems found in the TOML's folder first, default_scenario, tuned_for and the pilot gains per
family. Most need no JSBSim; those that load a model are marked ``jsbsim``."""

from __future__ import annotations

import shutil
import textwrap
from pathlib import Path

import pytest

from hfsim.aircraft import input_files, load_aircraft, tuning_warnings
from hfsim.errors import ConfigError
from hfsim.resources import shipped_folder
from hfsim.scenario import load_scenario

SHIPPED = shipped_folder("aircraft")


def _user_copy(folder: Path, name: str = "c172p", *, systems: bool = False, edit=lambda text: text) -> Path:
    """A user's copy of a shipped aircraft file in `folder` (with a systems/ folder of its own)."""
    folder.mkdir(parents=True, exist_ok=True)
    if systems:
        (folder / "systems").mkdir(exist_ok=True)
        shutil.copy(SHIPPED / "systems" / "hfsim_wing_leveler.xml", folder / "systems")
    path = folder / f"my_{name}.toml"
    path.write_text(edit((SHIPPED / f"{name}.toml").read_text()).replace(f'name = "{name}"', f'name = "my_{name}"'))
    return path


def test_the_shipped_airframes_are_tuned_for_themselves():
    for name, model, scenario in (("f16", "f16", "paper"), ("c172p", "c172p", "c172p_cruise"),
                                  ("b737", "737", "b737_cruise")):
        spec = load_aircraft(name)
        assert (spec.jsbsim_model, spec.default_scenario) == (model, scenario)
        assert tuning_warnings(spec, load_scenario(scenario)) == []


def test_the_f16_keeps_todays_sas_and_elevator_scaling():
    spec = load_aircraft("f16")
    settings = dict(spec.settings)
    assert settings["hfsim/sas/alpha-gain-deg_deg"] == 2.0
    assert settings["hfsim/sas/pitch-rate-gain-deg_degps"] == 0.6
    assert settings["hfsim/sas/elevator-norm-per-deg-up"] == 0.04  # the literal of the old XML, exactly
    assert settings["hfsim/sas/elevator-norm-per-deg-down"] == 0.04
    assert spec.elevator_range_deg == (-25.0, 25.0) and spec.trim_mode == "full"
    assert spec.pilot_defaults == {} and spec.pitch_plant is None


def test_an_untuned_copy_warns_and_a_far_trim_point_warns(tmp_path):
    untuned = load_aircraft(_user_copy(tmp_path, edit=lambda t: t.replace("tuned_for =", "# tuned_for =")))
    assert untuned.tuned_for == {"jsbsim_model": "f16"}  # the default
    (warning,) = tuning_warnings(untuned, load_scenario("c172p_cruise"))
    assert "flies SAS and pilot gains tuned for 'f16'" in warning and "my_c172p.toml" in warning
    (far,) = tuning_warnings(load_aircraft("c172p"), load_scenario("paper"))
    assert "tuned at another trim point (1500 m, not 3000 m; 55 m/s, not 263 m/s" in far


def test_pilot_gains_per_family_and_a_campaign_overrides_them():
    from hfsim.flight import flight_inputs
    from hfsim.pilots import settings_for

    spec = load_aircraft("c172p")
    discrete = settings_for(spec, None)
    assert (discrete.pitch_kp_deg_per_deg, discrete.altitude_kp_deg_per_m) == (0.7354, -0.1913)
    assert settings_for(spec, {"pitch_kp_deg_per_deg": 0.9}).pitch_kp_deg_per_deg == 0.9  # [pilot] wins
    crossover = settings_for(spec, {"model": "crossover"})
    assert crossover.gain_rule == "phase_margin" and crossover.plant().gain == -24.0737
    assert crossover.to_dict()["pitch_plant"]["poles"] == [0.0, [-4.8466, 6.1884], [-4.8466, -6.1884]]
    # the manifest records the effective values
    recorded = flight_inputs("c172p_cruise", "c172p", {"pitch_ki_deg_per_deg_s": 0.5})["pilot settings"]
    assert '"pitch_kp_deg_per_deg": 0.7354' in recorded and '"pitch_ki_deg_per_deg_s": 0.5' in recorded


def test_a_campaign_naming_an_aircraft_and_no_scenario_flies_its_default_scenario(tmp_path):
    from hfsim.campaign.config import CampaignConfig

    c172 = CampaignConfig.from_dict({"campaign": {"name": "t", "aircraft": "c172p", "runs": 3, "seed": 1}})
    assert c172.scenario == "c172p_cruise"
    f16 = CampaignConfig.from_dict({"campaign": {"name": "t", "runs": 3, "seed": 1}})
    assert f16.scenario == "paper"
    assert f16.config_hash() == CampaignConfig.from_dict({"campaign": {"name": "t", "scenario": "paper", "runs": 3, "seed": 1}}).config_hash()
    from hfsim.studies.tornado.config import TornadoConfig

    assert TornadoConfig.from_dict({"tornado": {"aircraft": "b737"}}).scenario == "b737_cruise"
    assert TornadoConfig.from_dict({"tornado": {}}).scenario == "paper"
    # a user's default_scenario is a path relative to the aircraft file
    scenario = tmp_path / "ac" / "low.toml"
    path = _user_copy(tmp_path / "ac", edit=lambda t: t.replace('"c172p_cruise"', '"low.toml"'))
    shutil.copy(shipped_folder("scenario") / "c172p_cruise.toml", scenario)
    cfg = CampaignConfig.from_dict({"campaign": {"name": "t", "aircraft": str(path), "runs": 3, "seed": 1}})
    assert cfg.scenario == str(scenario.resolve())


def test_systems_come_from_the_toml_folder_first_and_the_path_is_recorded(tmp_path):
    own = load_aircraft(_user_copy(tmp_path / "with", systems=True))
    sources = dict(own.system_sources)
    assert sources["hfsim_wing_leveler"] == str((tmp_path / "with" / "systems").resolve())
    assert sources["hfsim_pitch_sas"] == "shipped"
    labels = set(input_files(own))
    assert "system hfsim_wing_leveler.xml from ./systems" in labels  # beside the TOML: a moved folder resumes
    assert "system hfsim_pitch_sas.xml" in labels
    plain = load_aircraft(_user_copy(tmp_path / "without"))
    assert set(dict(plain.system_sources).values()) == {"shipped"}


def test_every_file_of_the_stock_airframe_folder_is_an_input():
    labels = set(input_files(load_aircraft("f16")))
    assert {"JSBSim model f16.xml", "JSBSim file f16/reset00.xml", "JSBSim file f16/Systems/hook.xml"} <= labels


# --- one-line errors -------------------------------------------------------------------------------

def _load_error(tmp_path, edit) -> str:
    """The message of loading a user's copy of the C172P's file, edited by `edit`."""
    with pytest.raises(ConfigError) as info:
        load_aircraft(_user_copy(tmp_path, edit=edit))
    return str(info.value)


def test_an_unknown_jsbsim_model_lists_the_package_airframes_with_a_suggestion(tmp_path):
    text = _load_error(tmp_path, lambda t: t.replace('jsbsim_model = "c172p"', 'jsbsim_model = "c172"'))
    assert text.startswith("unknown JSBSim aircraft in aircraft.jsbsim_model 'c172'; did you mean ")
    assert "the jsbsim package has: 737, 787-8," in text and "c172x" in text and "\n" not in text


def test_an_unknown_system_names_both_folders(tmp_path):
    text = _load_error(tmp_path, lambda t: t.replace('"hfsim_wing_leveler",', '"hfsim_wing_levler",'))
    assert text.startswith("unknown system in aircraft.systems 'hfsim_wing_levler'; did you mean 'hfsim_wing_leveler'?")
    assert f"(searched {(tmp_path / 'systems').resolve()}, {(SHIPPED / 'systems').resolve()})" in text


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("[sas]\n", "[sas]\nalpha_gain = 1.0\n"),
     "unknown key in [sas] 'alpha_gain'; did you mean 'alpha_gain_deg_per_deg'?"),
    (lambda t: t.replace('"hfsim_wing_leveler",', "") + "\n[wing_leveler]\nbank_gain_norm_per_deg = 0.1\n",
     "wing_leveler.bank_gain_norm_per_deg must be absent: the aircraft has no system 'hfsim_wing_leveler'; got 0.1"),
    (lambda t: t.replace('elevator_range_deg = [-28.0, 23.0]', 'elevator_range_deg = [5.0, 23.0]'),
     "sas.elevator_range_deg must be [min, max] in degrees, min < 0 < max; got [5.0, 23.0]"),
    (lambda t: t.replace('mode = "longitudinal"', 'mode = "ful"'), "unknown mode in trim.mode 'ful'; did you mean 'full'?"),
    (lambda t: t.replace("[pilot.crossover]", "[pilot.crosover]"),
     "unknown pilot model in [pilot] 'crosover'; did you mean 'crossover'?"),
    (lambda t: t.replace("[pilot.crossover]\n", "[pilot.crossover]\nlaw = \"integral\"\n"),
     "pilot.crossover.law must be absent under pilot.crossover.model = 'crossover'"),
    (lambda t: t.replace("min_airspeed_mps = 27.0", "min_airspeed_mps = -1.0"),
     "envelope.min_airspeed_mps must be a finite number >= 0 [m/s]; got -1.0"),
    (lambda t: t.replace("tuned_for = {", "tuned_for = { speed = 1.0,"),
     "unknown key in aircraft.tuned_for 'speed'"),
])
def test_bad_airframe_keys_are_one_line(tmp_path, edit, message):
    text = _load_error(tmp_path, edit)
    assert message in text and "\n" not in text


@pytest.mark.jsbsim
def test_a_property_the_airframe_does_not_have_is_one_line_naming_it(tmp_path):
    from hfsim.sim import Sim

    path = _user_copy(tmp_path, edit=lambda t: t.replace('"propulsion/set-running" = -1.0',
                                                         '"propulsion/set-running" = -1.0\n"fcs/fbw-override" = 1.0'))
    with pytest.raises(ConfigError, match=r"^aircraft 'my_c172p': aircraft.properties 'fcs/fbw-override' is not a "
                                          r"property of JSBSim model 'c172p' \(remove it from my_c172p.toml\)$"):
        Sim(load_aircraft(path))


@pytest.mark.jsbsim
def test_a_trim_that_fails_names_the_trim_point_with_a_hint(tmp_path):
    from hfsim.errors import TrimError
    from hfsim.sim import Sim

    with pytest.raises(TrimError) as info:
        Sim(load_aircraft("c172p")).trim(1500.0, 15.0)
    text = str(info.value)
    assert text.startswith("JSBSim could not trim 'c172p' at 1500 m, 15 m/s (longitudinal trim): ")
    assert "hint: choose a trim point inside the airframe's envelope (the scenario's [trim])" in text


@pytest.mark.jsbsim
def test_c172x_loads_and_trims(tmp_path, monkeypatch):
    """The c172x's model names its autopilot file (c172ap.xml) beside it: composed and hashed."""
    from hfsim.aircraft import compose
    from hfsim.sim import Sim

    monkeypatch.setenv("HFSIM_CACHE_DIR", str(tmp_path / "cache"))
    path = _user_copy(tmp_path, edit=lambda t: t.replace('jsbsim_model = "c172p"', 'jsbsim_model = "c172x"'))
    spec = load_aircraft(path)
    model = compose(spec)
    assert (model.root_dir / "aircraft" / model.model / "c172ap.xml").is_file()
    assert "JSBSim file c172x/c172ap.xml" in input_files(spec)
    trim = Sim(spec, model=model).trim(1500.0, 55.0)
    assert abs(trim.airspeed_mps - 55.0) < 1e-6 and -28.0 < trim.elevator_deg < 23.0


@pytest.mark.jsbsim
def test_a_users_toml_works_from_another_folder_with_and_without_systems(tmp_path, monkeypatch):
    """~/my_aircraft/ with a systems/ folder of its own (its wing leveler shadows the shipped one),
    and without one, named by path from a different working directory."""
    from hfsim.cli import main

    home = tmp_path / "home"
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.setenv("HFSIM_CACHE_DIR", str(tmp_path / "cache"))
    _user_copy(home / "my_aircraft", systems=True)
    _user_copy(home / "bare_aircraft")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    for folder in ("my_aircraft", "bare_aircraft"):
        assert main(["fly", "--aircraft", f"~/{folder}/my_c172p.toml", "--out", f"out_{folder}"]) == 0
        assert (elsewhere / f"out_{folder}" / "flight.json").is_file()


@pytest.mark.jsbsim
def test_a_reused_executive_keeps_the_airframes_settings_and_the_tunables():
    """JSBSim's reset puts declared properties back to their system file's values (the F-16's):
    Sim.reset sets the airframe's [sas] values and the tunables again, so the second flight of a
    Flyer flies as a fresh one (bit for bit)."""
    from hfsim.factors import table2_baseline
    from hfsim.flight import Flyer

    first, again = dict(table2_baseline(), elevator_motor_error_deg=1.5), table2_baseline()
    for tunables in ({}, {"sas_pitch_rate_gain_deg_per_deg_s": 0.3}):
        reused = Flyer("b737_cruise", "b737", tunables=tunables)
        reused.fly(first, seed=1)
        assert reused.fly(again, seed=2).fpi_m == Flyer("b737_cruise", "b737", tunables=tunables).fly(again, seed=2).fpi_m


@pytest.mark.jsbsim
def test_a_dataset_flown_before_airframes_as_data_is_readable_and_its_resume_refused_in_one_line(tmp_path):
    """A dataset whose manifest has the inputs of the commit before this change (the F-16's TOML
    and pitch SAS of then, no stock-folder files): its rows read; resuming it names what changed."""
    import hashlib
    import json
    import subprocess

    from hfsim.campaign import InlineExecutor
    from hfsim.campaign.config import load_campaign
    from hfsim.campaign.run import run_campaign
    from hfsim.dataset import canonical_hash, read_runs

    config = load_campaign("paper").replace(runs=2)
    out = run_campaign(config, tmp_path / "d", InlineExecutor(), quiet=True)
    manifest_path = out / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    old = {k: v for k, v in manifest["inputs"].items() if not k.startswith("JSBSim file ")}
    root = Path(__file__).resolve().parent.parent
    for label, path in (("aircraft f16.toml", "aircraft/f16.toml"),
                        ("system hfsim_pitch_sas.xml", "aircraft/systems/hfsim_pitch_sas.xml")):
        then = subprocess.run(["git", "-C", str(root), "show", f"4de2b67:{path}"], capture_output=True)
        if then.returncode != 0:
            pytest.skip("not a git checkout with the commit before this change")
        old[label] = hashlib.sha256(then.stdout).hexdigest()
    manifest["inputs"], manifest["inputs_hash"] = old, canonical_hash(old)
    manifest_path.write_text(json.dumps(manifest))
    assert len(read_runs(out)) == 2
    with pytest.raises(ConfigError) as info:
        run_campaign(config, out, InlineExecutor(), quiet=True)
    text = str(info.value)
    assert "was flown with other inputs than these (JSBSim file f16/Systems/hook.xml was absent, is " in text
    assert "\n" not in text
