"""Pilot models as a choice (hfsim.pilots): settings, errors, and real JSBSim flights."""

from __future__ import annotations

import json

import pytest

from cli_helpers import assert_one_line_error, run_hfsim
from hfsim.campaign import load_campaign
from hfsim.errors import ConfigError
from hfsim.pilot import PilotSettings
from hfsim.pilots import MODELS, checked_table, settings_from_mapping
from hfsim.pilots.continuous import ContinuousSettings

MEDIANS_NO_ERRORS = dict(dwell_time_s=0.05 + 0.2 * 1.1774100225154747, pitch_observation_error_rad=0.0,
                         altitude_observation_error_m=0.0, altitude_threshold_m=5.0 * 1.1774100225154747,
                         reaction_time_s=0.05 + 0.1369 * 1.1774100225154747, elevator_motor_error_deg=0.0)
"""Table 1 medians (a Rayleigh's median is sigma sqrt(2 ln 2)), errors zero."""


def test_the_default_is_the_discrete_pilot_with_the_settings_recorded_before():
    assert settings_from_mapping(None) == PilotSettings()
    assert settings_from_mapping({"model": "discrete", "law": "integral"}) == PilotSettings(law="integral")
    # the manifest's "pilot settings" of a discrete pilot are what datasets flown before recorded
    assert settings_from_mapping({"model": "discrete"}).to_dict() == PilotSettings().to_dict()
    assert "model" not in PilotSettings().to_dict()


def test_continuous_families_have_their_defaults_and_take_overrides():
    cross = settings_from_mapping({"model": "crossover", "pitch_gain_deg_per_deg": 1.8})
    assert isinstance(cross, ContinuousSettings) and cross.model == "crossover"
    assert cross.pitch_gain_deg_per_deg == 1.8
    prec = settings_from_mapping({"model": "precision"})
    assert prec.lead_time_constant_s > 0 and prec.lag_time_constant_s > prec.lead_time_constant_s
    assert json.loads(json.dumps(prec.to_dict()))["model"] == "precision"


@pytest.mark.parametrize("table, message", [
    ({"model": "crossovr"}, "unknown pilot model in pilot.model 'crossovr'; did you mean 'crossover'?"),
    ({"model": 3}, "pilot.model must be a string; got 3"),
    ({"model": "crossover", "law": "integral"},
     "pilot.law must be absent under pilot.model = 'crossover' (a setting of the 'discrete' pilot); got 'integral'"),
    ({"model": "precision", "scan_sequence": ["attitude"]}, "pilot.scan_sequence must be absent under pilot.model"),
    ({"model": "crossover", "lead_time_constant_s": 0.2},
     "pilot.lead_time_constant_s must be absent under pilot.model = 'crossover' (a setting of the 'precision' pilot)"),
    ({"altitude_gate": "action"},
     "pilot.altitude_gate must be absent under pilot.model = 'discrete' (a setting of the 'crossover' pilot)"),
    ({"model": "crossover", "target_phase_margin_deg": 95.0},
     "pilot.target_phase_margin_deg must be a finite number > 0 and < 90 [deg]; got 95.0"),
    ({"model": "crossover", "target_phase_margin_deg": 0},
     "pilot.target_phase_margin_deg must be a finite number > 0 and < 90 [deg]; got 0"),
    ({"model": "crossover", "altitude_gate": "all"}, "unknown choice in pilot.altitude_gate 'all'"),
    ({"model": "crossover", "motor_error_through_nm": 1}, "pilot.motor_error_through_nm must be true or false; got 1"),
    ({"model": "crossover", "pitch_gain_deg_per_deg": -1.0}, "pilot.pitch_gain_deg_per_deg must be a finite number > 0"),
    ({"model": "crossover", "kp": 1.0}, "unknown setting in pilot (model 'crossover') 'kp'"),
])
def test_settings_errors_are_one_line_naming_the_field(table, message):
    with pytest.raises(ConfigError) as info:
        settings_from_mapping(table)
    assert str(info.value).startswith(message), str(info.value)
    assert "\n" not in str(info.value)


def test_the_campaign_file_takes_a_pilot_model(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('[campaign]\nname = "c"\nruns = 2\nseed = 1\n[pilot]\nmodel = "precision"\n')
    assert load_campaign(path).pilot == {"model": "precision"}
    path.write_text('[campaign]\nname = "c"\nruns = 2\nseed = 1\n[pilot]\nmodel = "precision"\nlaw = "integral"\n')
    with pytest.raises(ConfigError, match=r"^campaign.pilot.law must be absent under campaign.pilot.model = 'precision'"):
        load_campaign(path)
    assert checked_table(None) is None


def test_variants_take_a_pilot_model():
    from hfsim.studies.robustness.variants import _pilot

    assert _pilot("variants.x.pilot", {"model": "crossover", "gain_rule": "fixed"})["model"] == "crossover"
    with pytest.raises(ConfigError, match=r"^variants.x.pilot.law must be absent under variants.x.pilot.model"):
        _pilot("variants.x.pilot", {"model": "crossover", "law": "integral"})


@pytest.mark.jsbsim
@pytest.mark.parametrize("model", [m for m in MODELS if m != "discrete"])
def test_t8_a_continuous_pilot_flies_the_paper_climb_smoothly(model):
    """T8: Table 1 medians without errors on the paper's climb: nz 1 +- 0.3 g, overshoot after C
    <= 5 m, FPI <= 3 m; no pilot events."""
    import numpy as np

    from hfsim.flight import Flyer

    flyer = Flyer(pilot=settings_from_mapping({"model": model}))
    result = flyer.fly(MEDIANS_NO_ERRORS)
    assert result.status == "ok", result.reason
    assert 0.7 <= result.nz_min_g and result.nz_max_g <= 1.3, (result.nz_min_g, result.nz_max_g)
    assert result.fpi_m <= 3.0, result.fpi_m
    tr = result.trajectory
    c_s = flyer.scenario.handover_time_s + flyer.scenario.climb_duration_s
    after_c = tr["time_s"] >= c_s
    overshoot_m = float(np.max(tr["altitude_m"][after_c] - tr["reference_altitude_m"][after_c]))
    assert overshoot_m <= 5.0, overshoot_m
    assert result.n_actions == 0 and result.n_readings == 0 and result.events == ()


def test_fly_cli_refuses_a_discrete_setting_under_a_continuous_model(tmp_path):
    proc = run_hfsim("fly", "--pilot-model", "crossover", "--law", "integral", "--out", tmp_path / "f")
    assert_one_line_error(proc, "--law must be absent with --pilot-model crossover")


def test_the_phase_margin_rule_lowers_k_as_the_delay_grows_and_pins_the_plant():
    from hfsim.pilots.gains import effective_settings, phase_margin_gain

    settings = settings_from_mapping({"model": "crossover", "gain_rule": "phase_margin"})
    gains = [phase_margin_gain(settings, tau) for tau in (0.45, 0.8, 1.1)]
    assert gains == sorted(gains, reverse=True)
    assert gains == pytest.approx([2.34, 1.86, 1.50], abs=0.02)  # the 2.39, 1.74, 1.39 had another H_nm
    flown = effective_settings(settings, {"reaction_time_s": 0.45})
    assert flown.gain_rule == "fixed" and flown.pitch_gain_deg_per_deg == gains[0]
    assert "pitch_plant" in settings.to_dict()
