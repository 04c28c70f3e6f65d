"""The paper report's section "How human is the pilot" (hfsim/studies/paper/human.py), on real
JSBSim identification flights."""

from __future__ import annotations

import json

import pytest

from hfsim.campaign.config import as_campaign
from hfsim.studies.paper.human import ACCEPTANCE, HUMAN_JSON, human_section


@pytest.mark.slow
@pytest.mark.jsbsim
def test_the_section_identifies_the_studys_pilot_beside_the_continuous_ones(tmp_path):
    page = human_section(as_campaign("paper"), tmp_path, 9)
    assert page.startswith("<h2>9. How human is the pilot</h2>")
    data = json.loads((tmp_path / HUMAN_JSON).read_text())
    rows = {r["row"]: r for r in data["pilots"]}
    assert list(rows) == ["medians", "table2", "crossover", "precision"]
    assert rows["medians"]["pilot_model"] == "discrete" and rows["table2"]["factors"]["reaction_time_s"] == 0.3
    for key in ("medians", "table2"):  # the discrete pilot is not human-like by T6: a delay of 0.7 s or more
        assert rows[key]["effective_delay_s"] > ACCEPTANCE["effective_delay_s"][1]
        assert 0 < rows[key]["scan_spectral_radius"] < 1
    precision = rows["precision"]
    for field, (low, high, _, _) in ACCEPTANCE.items():  # T6, met by the precision family
        assert low <= precision[field] <= high, field
    assert "McRuer &amp; Jex (1967)" in page and page.count("class='num differ'") >= 4
    assert all((tmp_path / f"pilot_bode_{k}.png").is_file() for k in rows)
