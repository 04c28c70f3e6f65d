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
    ({"pitch_gain_deg_per_deg": 2.0},
     "pilot.pitch_gain_deg_per_deg must be absent under pilot.model = 'discrete' (a setting of the 'crossover' pilot)"),
    ({"altitude_gate": "all"}, "unknown choice in pilot.altitude_gate 'all'; known: 'action', 'outer_loop'"),
    ({"motor_error_through_nm": "yes"}, "pilot.motor_error_through_nm must be true or false; got 'yes'"),
    ({"hand_limit_deg": 0}, "pilot.hand_limit_deg must be a number > 0 [deg]; got 0"),
    ({"hand_rate_limit_deg_s": -5}, "pilot.hand_rate_limit_deg_s must be a number > 0 [deg/s]; got -5"),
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


# --- the options every family has, under the discrete pilot ---------------------------------------

def test_the_discrete_pilots_options_are_off_by_default_and_left_out_of_the_manifest():
    legacy = {"scan_sequence", "pitch_kp_deg_per_deg", "pitch_ki_deg_per_deg_s", "altitude_kp_deg_per_m",
              "altitude_ki_deg_per_m_s", "max_pitch_command_offset_deg", "law", "error_mode",
              "neuromuscular_time_constant_s", "altitude_error_at"}
    assert set(PilotSettings().to_dict()) == legacy  # what datasets flown before recorded: they resume
    s = settings_from_mapping({"altitude_gate": "outer_loop", "motor_error_through_nm": True,
                               "hand_limit_deg": 8.0, "hand_rate_limit_deg_s": float("inf")})
    d = s.to_dict()
    assert d["altitude_gate"] == "outer_loop" and d["motor_error_through_nm"] is True and d["hand_limit_deg"] == 8.0
    assert "hand_rate_limit_deg_s" not in d
    assert json.loads(json.dumps(PilotSettings(hand_rate_limit_deg_s=20.0).to_dict()))["hand_rate_limit_deg_s"] == 20.0


class _Hand:
    """A plant for unit tests of the agent: it records the writes and integrates the pilot's
    first-order lag exactly between them."""

    def __init__(self, tau_s, pitch_rad=0.0, altitude_m=0.0):
        self.tau_s, self.state = tau_s, {"pitch_rad": pitch_rad, "roll_rad": 0.0, "altitude_m": altitude_m,
                                         "airspeed_mps": 250.0}
        self.command = self.hand = self.motor = 0.0
        self.t = 0.0
        self.max_rate = self.max_abs_hand = 0.0

    def advance(self, t):
        import math

        self.max_rate = max(self.max_rate, abs(self.command - self.hand) / self.tau_s)
        self.hand = self.command + (self.hand - self.command) * math.exp(-(t - self.t) / self.tau_s)
        self.max_abs_hand = max(self.max_abs_hand, abs(self.hand + self.motor), abs(self.command + self.motor))
        self.t = t

    def read(self, name):
        return self.state[name]

    def write(self, name, value):
        if name == "pilot_elevator_command_deg":
            self.command = value
        elif name == "elevator_motor_error_deg":
            self.motor = value


def _agent(settings, **factors):
    from hfsim.pilot import PilotAgent

    values = {**MEDIANS_NO_ERRORS, **factors}
    return PilotAgent(settings, values, lambda t: (0.0, 0.0), 0.0, 0.0)


def _run(agent, plant, until_s=30.0, swing=None):
    while agent.next_event_time_s < until_s:
        t = agent.next_event_time_s
        plant.advance(t)
        if swing is not None:
            plant.state["pitch_rad"] = swing(t)
        agent.handle(t, plant)


def test_the_discrete_hand_limits_hold_the_lagged_hand():
    import math

    swing = (lambda t: 0.3 * math.sin(2.0 * t))  # +-17 deg of pitch error: commands of +-60 deg
    free = _Hand(0.2)
    _run(_agent(PilotSettings(), altitude_threshold_m=0.0), free, swing=swing)
    assert free.max_rate > 100.0 and free.max_abs_hand > 30.0
    limited = _Hand(0.2)
    _run(_agent(PilotSettings(hand_limit_deg=10.0, hand_rate_limit_deg_s=25.0),
                altitude_threshold_m=0.0, elevator_motor_error_deg=1.5), limited, swing=swing)
    assert limited.max_rate <= 25.0 * (1 + 1e-9) and limited.max_abs_hand <= 10.0 + 1e-9


def test_the_motor_error_enters_before_the_lag_when_asked():
    plant = _Hand(0.2, pitch_rad=0.01)
    agent = _agent(PilotSettings(motor_error_through_nm=True), altitude_threshold_m=0.0, elevator_motor_error_deg=1.5)
    _run(agent, plant, until_s=2.0)
    assert agent.n_actions > 0 and plant.motor == 0.0
    assert plant.command == [e.value for e in agent.events if e.kind == "action"][-1]
    after = _Hand(0.2, pitch_rad=0.01)
    agent = _agent(PilotSettings(), altitude_threshold_m=0.0, elevator_motor_error_deg=1.5)
    _run(agent, after, until_s=2.0)
    assert after.motor == 1.5 and plant.command == pytest.approx(after.command + 1.5)


def test_the_outer_loop_gate_acts_at_every_decision_with_a_dead_zone_on_altitude():
    # 3 m off, inside a 6 m threshold: the action gate never acts; the outer-loop gate acts at
    # every decision, and its altitude term is the dead zone's (zero): only the pitch error counts
    plant = _Hand(0.2, pitch_rad=0.01, altitude_m=3.0)
    gated = _agent(PilotSettings(), altitude_threshold_m=6.0)
    _run(gated, plant, until_s=10.0)
    assert gated.n_actions == 0
    plant = _Hand(0.2, pitch_rad=0.01, altitude_m=3.0)
    every = _agent(PilotSettings(altitude_gate="outer_loop"), altitude_threshold_m=6.0)
    _run(every, plant, until_s=10.0)
    assert every.n_actions > 10
    no_altitude = _Hand(0.2, pitch_rad=0.01, altitude_m=0.0)
    ref = _agent(PilotSettings(altitude_gate="outer_loop"), altitude_threshold_m=6.0)
    _run(ref, no_altitude, until_s=10.0)
    assert [e.value for e in every.events if e.kind == "action"] == [e.value for e in ref.events if e.kind == "action"]


@pytest.mark.jsbsim
def test_the_outer_loop_gate_at_a_zero_threshold_flies_the_paper_pilot_bit_for_bit():
    """With PCT_h = 0 both readings of Eq 6 act at every decision with the whole altitude error."""
    import numpy as np

    from hfsim.flight import Flyer

    factors = {**MEDIANS_NO_ERRORS, "altitude_threshold_m": 0.0, "pitch_observation_error_rad": 0.01}
    a = Flyer().fly(factors)
    b = Flyer(pilot=settings_from_mapping({"altitude_gate": "outer_loop"})).fly(factors)
    assert a.fpi_m == b.fpi_m and a.n_actions == b.n_actions > 0
    assert np.array_equal(a.trajectory["pitch_rad"], b.trajectory["pitch_rad"])
    hand = a.trajectory["pilot_elevator_command_deg"][a.trajectory["time_s"] > 5.0]
    assert np.max(np.abs(hand)) > 1.3  # the free hand's commands reach +-1.4 deg, in steps up to 1.9 deg
    c = Flyer(pilot=settings_from_mapping({"hand_rate_limit_deg_s": 3.0, "hand_limit_deg": 1.0})).fly(factors)
    assert c.status == "ok" and c.fpi_m != a.fpi_m
    assert np.max(np.abs(c.trajectory["pilot_elevator_command_deg"][c.trajectory["time_s"] > 5.0])) <= 1.0 + 1e-9


# --- the remnant of the continuous families ------------------------------------------------------

def test_the_remnant_is_off_by_default_and_left_out_of_the_manifest():
    s = settings_from_mapping({"model": "crossover"})
    assert s.observation_remnant_ratio == 0 and s.motor_remnant_ratio == 0
    assert not {"observation_remnant_ratio", "remnant_window_s"} & set(s.to_dict())
    on = settings_from_mapping({"model": "precision", "motor_remnant_ratio": 0.1})
    assert on.to_dict()["motor_remnant_ratio"] == 0.1 and on.to_dict()["remnant_bandwidth_rad_s"] == 10.0
    with pytest.raises(ConfigError, match=r"^pilot.motor_remnant_ratio must be a finite number >= 0 and <= 10; got -0.1$"):
        settings_from_mapping({"model": "crossover", "motor_remnant_ratio": -0.1})
    with pytest.raises(ConfigError, match=r"^pilot.remnant_bandwidth_rad_s must be a finite number > 0; got 0"):
        settings_from_mapping({"model": "crossover", "remnant_bandwidth_rad_s": 0})


def test_the_remnants_variance_is_its_ratio_of_the_signals():
    """The added noise's variance over 600 s of a 2 deg sine is 0.25 of the sine's (2 deg^2).
    Its bandwidth (10 rad/s) leaves about 6000 independent samples: the variance estimate's
    relative standard deviation is about 2 %, so the 10 % band fails a correct remnant with
    probability far below 1 %."""
    import math

    from hfsim.pilots.continuous import _Remnant

    dt = 1 / 120
    remnant = _Remnant(settings_from_mapping({"model": "crossover", "observation_remnant_ratio": 0.25}), dt, 3)
    x = [2.0 * math.sin(1.3 * k * dt) for k in range(72000)]
    noise = [remnant.observation(v) - v for v in x]
    late = noise[12000:]  # after the running variance's window has filled
    assert sum(n * n for n in late) / len(late) == pytest.approx(0.25 * 2.0, rel=0.10)
    again = _Remnant(settings_from_mapping({"model": "crossover", "observation_remnant_ratio": 0.25}), dt, 3)
    assert [again.observation(v) - v for v in x[:100]] == noise[:100]  # seeded from the run's seed
    assert remnant.motor(1.0) == 1.0  # the motor ratio is 0: no noise there


@pytest.mark.slow
@pytest.mark.jsbsim
def test_a_pilot_with_remnant_is_less_linear_and_the_same_for_the_same_seed():
    from hfsim.studies.identify.task import fly_identification

    factors = dict(MEDIANS_NO_ERRORS)
    quiet = fly_identification(settings_from_mapping({"model": "precision"}), factors, seed=1)
    noisy = settings_from_mapping({"model": "precision", "motor_remnant_ratio": 0.1, "observation_remnant_ratio": 0.1})
    a = fly_identification(noisy, factors, seed=1)
    b = fly_identification(noisy, factors, seed=1)
    assert quiet.estimate.linear_fraction > 0.99
    assert 0.6 < a.estimate.linear_fraction < 0.9, a.estimate.linear_fraction  # 0.77 measured
    assert (a.hand_deg == b.hand_deg).all()


# --- the Must show's one-line errors, as a user meets them ---------------------------------------

@pytest.mark.parametrize("pilot, fragment", [
    ('model = "crossovr"', "unknown pilot model in campaign.pilot.model 'crossovr'; did you mean 'crossover'?"),
    ('model = "precision"\ntarget_phase_margin_deg = 90',
     "campaign.pilot.target_phase_margin_deg must be a finite number > 0 and < 90 [deg]; got 90"),
    ('model = "crossover"\ntarget_phase_margin_deg = -5',
     "campaign.pilot.target_phase_margin_deg must be a finite number > 0 and < 90 [deg]; got -5"),
    ('model = "crossover"\naltitude_error_at = "reading"',
     "campaign.pilot.altitude_error_at must be absent under campaign.pilot.model = 'crossover' (a setting of the "
     "'discrete' pilot)"),
])
@pytest.mark.slow
def test_a_campaign_file_with_a_bad_pilot_is_one_line(tmp_path, pilot, fragment):
    path = tmp_path / "c.toml"
    path.write_text(f'[campaign]\nname = "c"\nruns = 2\nseed = 1\n[pilot]\n{pilot}\n')
    assert_one_line_error(run_hfsim("campaign", "run", path, "--out", tmp_path / "d"), fragment)


def test_an_unknown_pilot_model_flag_is_one_line(tmp_path):
    for verb in ("fly", "identify"):
        proc = run_hfsim(verb, "--pilot-model", "crosover", "--out", tmp_path / verb)
        assert_one_line_error(proc, "argument --pilot-model: invalid choice: 'crosover'")
