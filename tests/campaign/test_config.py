"""The campaign TOML: the paper's file, round trips, overrides, and one-line errors by their text."""

from __future__ import annotations

import tomllib

import pytest

from hfsim.campaign.config import CampaignConfig, OutputConfig, load_campaign
from hfsim.cli import main
from hfsim.errors import ConfigError
from hfsim.factors import FACTOR_NAMES, table1_population


def test_paper_campaign_is_table1_with_500_runs():
    config = load_campaign("paper")
    assert (config.name, config.scenario, config.aircraft) == ("paper", "paper", "f16")
    assert (config.runs, config.seed, config.design) == (500, 2014, "mc")
    assert config.factors == table1_population()
    assert list(config.factors) == list(FACTOR_NAMES)
    assert config.output == OutputConfig(trajectories=True, trajectory_rate_hz=2.0)


def test_round_trips_through_dict_and_toml(tmp_path):
    config = load_campaign("paper").replace(
        runs=7, design="sobol", factors={"dwell_time_s": {"distribution": "uniform", "low": 0.05, "high": 0.45}}
    )
    assert CampaignConfig.from_dict(config.to_dict()) == config
    assert CampaignConfig.from_dict(tomllib.loads(config.to_toml())) == config
    path = tmp_path / "mine.toml"
    path.write_text(config.to_toml())
    assert load_campaign(path) == config
    assert config.config_hash() == load_campaign(path).config_hash()
    assert config.config_hash() != load_campaign("paper").config_hash()


def test_missing_factors_default_to_table1(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text('[campaign]\nruns = 3\nseed = 1\n[factors.altitude_threshold_m]\ndistribution = "constant"\nvalue = 4.0\n')
    config = load_campaign(path)
    assert config.name == "short" and config.scenario == "paper" and config.design == "mc"
    assert config.factors["altitude_threshold_m"].kind == "constant"
    others = {k: v for k, v in config.factors.items() if k != "altitude_threshold_m"}
    assert others == {k: v for k, v in table1_population().items() if k != "altitude_threshold_m"}


def test_replace_validates_like_a_file():
    config = load_campaign("paper")
    assert config.replace(runs=5, seed=9).runs == 5
    with pytest.raises(ConfigError, match=r"^campaign.runs must be an integer >= 1 and <= 10000000; got 0$"):
        config.replace(runs=0)
    with pytest.raises(ConfigError, match="unknown campaign field 'rnus'; did you mean 'runs'"):
        config.replace(rnus=5)


BASE = '[campaign]\nname = "t"\nruns = 4\nseed = 1\n'

BAD = [
    (BASE + '[factors.dwell_time_s]\ndistribution = "shifted_rayleigh"\nshift = 0.05\nsigma = -0.2\n',
     "campaign.factors.dwell_time_s.sigma must be a finite number > 0; got -0.2"),
    ('[campaign]\nname = "t"\nruns = 0\nseed = 1\n', "campaign.runs must be an integer >= 1 and <= 10000000; got 0"),
    ('[campaign]\nname = "t"\nruns = "many"\nseed = 1\n', "campaign.runs must be an integer >= 1 and <= 10000000; got 'many'"),
    ('[campaign]\nname = "t"\nruns = 4\n', "campaign.seed must be given; got None"),
    ('[campaign]\nname = "t"\nruns = 4\nseed = -1\n', "campaign.seed must be an integer >= 0 and <= 9223372036854775807; got -1"),
    (BASE + 'design = "lh"\n', "unknown design in campaign.design 'lh'; did you mean 'lhs'?"),
    (BASE + 'sed = 3\n', "unknown key in [campaign] 'sed'; did you mean 'seed'?"),
    (BASE + '[factors.dwell_time]\ndistribution = "normal"\nsigma = 1.0\n',
     "unknown factor in campaign.factors 'dwell_time'; did you mean 'dwell_time_s'?"),
    (BASE + '[factors.altitude_threshold_m]\ndistribution = "raleigh"\nsigma = 5.0\n',
     "unknown distribution in campaign.factors.altitude_threshold_m.distribution 'raleigh'; did you mean 'rayleigh'?"),
    (BASE + '[factors.dwell_time_s]\ndistribution = "uniform"\nlow = 0.5\nhigh = 0.1\n',
     "campaign.factors.dwell_time_s.high must be > low (0.5); got 0.1"),
    (BASE + '[output]\ntrajectory_rate_hz = -1\n', "campaign.output.trajectory_rate_hz must be a finite number > 0 and <= 120 [Hz]; got -1"),
    (BASE + '[output]\ntrajectories = "yes"\n', "campaign.output.trajectories must be true or false; got 'yes'"),
    (BASE + '[outputs]\ntrajectories = true\n', "unknown section in the campaign file 'outputs'; did you mean 'output'?"),
    (BASE + '[pilot]\nno_such_setting = 1.0\n', "unknown setting in campaign.pilot 'no_such_setting'"),
]


@pytest.mark.parametrize("text, message", BAD, ids=[m.split(" ")[0] + str(i) for i, (_, m) in enumerate(BAD)])
def test_bad_config_is_one_line_error(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_campaign(path)
    assert str(info.value).startswith(message)
    assert "\n" not in str(info.value)


def test_unknown_campaign_name_suggests():
    with pytest.raises(ConfigError, match=r"^unknown campaign 'papr'; did you mean 'paper'\?$"):
        load_campaign("papr")


def test_invalid_toml_names_the_file(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[campaign\nruns = 3\n")
    with pytest.raises(ConfigError, match="campaign file .*broken.toml' is not valid TOML"):
        load_campaign(path)


def test_cli_prints_the_error_on_one_line_and_exits_2(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(BAD[0][0])
    assert main(["campaign", "run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err == f"hfsim campaign run: error: {BAD[0][1]}\n"
    assert not (tmp_path / "out").exists()


def test_cli_rejects_two_executors(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["campaign", "run", "paper", "--out", str(tmp_path), "--workers", "2", "--dask-local", "2"])
    assert info.value.code == 2
    assert "not allowed with argument" in capsys.readouterr().err


def test_cli_overrides_are_validated(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["campaign", "run", "paper", "--out", str(tmp_path), "--runs", "0"])
    assert "--runs: must be an integer >= 1 and <= 10000000; got '0'" in capsys.readouterr().err


def test_a_tornado_file_given_as_a_campaign_says_so():
    with pytest.raises(ConfigError, match=r"this is a tornado file, not a campaign: run it with `hfsim tornado FILE`"):
        load_campaign("tornado")


# -- the flyer, by import path -------------------------------------------------------------------


def test_the_flyer_key_round_trips_and_leaves_a_jsbsim_config_unchanged(tmp_path):
    """A config's ``flyer`` is the one way to fly a fake; without it the config (and its hash) is
    the one it always was."""
    from hfsim.campaign.run import flight_spec

    paper = load_campaign("paper")
    assert paper.flyer is None and "flyer" not in paper.to_dict()["campaign"] and flight_spec(paper).flyer is None
    fake = paper.replace(flyer="campaign.fakes:fake_flyer")
    assert fake.to_dict()["campaign"]["flyer"] == "campaign.fakes:fake_flyer"
    assert fake.config_hash() != paper.config_hash() and fake.replace(flyer=None) == paper
    path = tmp_path / "fake.toml"
    path.write_text(fake.to_toml())
    assert load_campaign(path).flyer == "campaign.fakes:fake_flyer"
    assert flight_spec(fake).flyer == "campaign.fakes:fake_flyer" and flight_spec(fake).fake
    with pytest.raises(ConfigError, match=r"^campaign.flyer must be an import path 'module:callable'; got 3$"):
        paper.replace(flyer=3)
    from hfsim.campaign import InlineExecutor, run_campaign

    with pytest.raises(ConfigError, match=r"^campaign.flyer must be an importable .*; got 'nowhere:x'$"):
        run_campaign(paper.replace(flyer="nowhere:x"), tmp_path / "d", InlineExecutor(), quiet=True)
    assert not (tmp_path / "d").exists()


def test_a_flyer_path_names_a_factory_that_loads_back_equal():
    from campaign.fakes import FAKE, RaisingFakeFactory, fake_flyer

    from hfsim.campaign.worker import flyer_path, load_flyer

    assert flyer_path(fake_flyer) == FAKE and load_flyer(FAKE) is fake_flyer
    raising = RaisingFakeFactory((1, 4))
    assert flyer_path(raising) == "campaign.fakes:RaisingFakeFactory(raise_on=(1, 4))"
    assert load_flyer(flyer_path(raising)) == raising
    with pytest.raises(ConfigError, match=r"^flyer must be an importable 'module:callable' .*No module named 'nowhere'.*; got 'nowhere:x'$"):
        load_flyer("nowhere:x")
    with pytest.raises(ConfigError, match=r"^flyer must be an importable .*; got 'campaign.fakes:RaisingFakeFactory\(1\)'$"):
        load_flyer("campaign.fakes:RaisingFakeFactory(1)")  # keywords only
    with pytest.raises(ConfigError, match=r"^flyer must be a module-level callable or a dataclass instance"):
        flyer_path(lambda scenario, aircraft, pilot: None)
