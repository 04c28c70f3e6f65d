"""`hfsim study`'s tornado: the config's [tornado] section, else the population's medians and
quartiles; the paper's config keeps Table 2 (so `hfsim paper` is unchanged)."""

from __future__ import annotations

import pytest

from hfsim.campaign.config import load_campaign
from hfsim.factors import table2_baseline
from hfsim.studies.paper import PaperSettings, StudySettings
from hfsim.studies.tornado.config import study_tornado as _study_tornado


def study_tornado(settings, config):
    return _study_tornado(settings.campaign, settings.tornado, config)

CAMPAIGN = """[campaign]
name = "small"
scenario = "paper"
aircraft = "f16"
runs = 40
seed = 7
design = "mc"

[factors.dwell_time_s]
distribution = "constant"
value = 0.5
"""


def test_the_paper_keeps_table_2():
    t = study_tornado(PaperSettings(), load_campaign("paper"))
    assert t.baseline == table2_baseline() and t.fraction == 0.2 and t.low is None and t.high is None


def test_without_a_tornado_section_the_population_gives_medians_and_quartiles(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(CAMPAIGN)
    config = load_campaign(path)
    t = study_tornado(StudySettings(campaign=str(path), tornado=None), config)
    for name, spec in config.factors.items():
        low, median, high = (float(v) for v in spec.ppf([0.25, 0.5, 0.75]))
        assert t.values(name) == {"low": low, "baseline": median, "high": high}
    # a zero median still swings (the symmetric errors); a constant factor does not
    assert t.values("pitch_observation_error_rad")["baseline"] == 0.0
    assert t.values("pitch_observation_error_rad")["low"] < 0 < t.values("pitch_observation_error_rad")["high"]
    assert t.values("dwell_time_s") == {"low": 0.5, "baseline": 0.5, "high": 0.5}


def test_a_tornado_section_gives_the_baseline_and_fraction(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(CAMPAIGN + "\n[tornado]\nfraction = 0.1\nbaseline = { reaction_time_s = 0.4 }\n")
    t = study_tornado(StudySettings(campaign=str(path), tornado=None), load_campaign(path))
    assert t.fraction == 0.1 and t.baseline["reaction_time_s"] == 0.4
    assert t.values("reaction_time_s") == {"low": 0.36, "baseline": 0.4, "high": 0.44}


def test_a_bad_tornado_section_is_one_line(tmp_path):
    from hfsim.errors import ConfigError

    path = tmp_path / "c.toml"
    path.write_text(CAMPAIGN + "\n[tornado]\nfractoin = 0.1\n")
    with pytest.raises(ConfigError, match=r"unknown key in \[campaign.tornado\] 'fractoin'; did you mean 'fraction'"):
        study_tornado(StudySettings(campaign=str(path), tornado=None), load_campaign(path))
