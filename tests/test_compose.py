"""Composing the JSBSim model: the stock elements an aircraft file leaves out (remove_from_stock)."""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET

import pytest

from hfsim.aircraft import compose, load_aircraft
from hfsim.errors import ConfigError

pytestmark = pytest.mark.jsbsim


def _composed(spec, monkeypatch, tmp_path) -> ET.Element:
    monkeypatch.setenv("HFSIM_CACHE_DIR", str(tmp_path))
    model = compose(spec)
    return ET.parse(model.root_dir / "aircraft" / model.model / f"{model.model}.xml").getroot()


def test_the_f16_leaves_out_the_bypassed_pitch_path_and_the_ground_handling(monkeypatch, tmp_path):
    spec = load_aircraft("f16")
    assert "fcs/g-load-pid" in spec.remove_from_stock and "pushback" in spec.remove_from_stock
    root = _composed(spec, monkeypatch, tmp_path)
    names = {e.get("name") for e in root.iter() if e.get("name")}
    assert "fcs/g-load-pid" not in names and "Canopy" not in names and "Hook" not in names
    assert "fcs/elevator-cmd-limiter" in names and "fcs/pitch-scheduler-switch" in names  # still flown
    assert {e.get("file") for e in root.iter("system")} >= {"hfsim_pitch_sas"}
    assert "pushback" not in {e.get("file") for e in root.iter("system")}
    # the bypassed switch still reads fcs/pitch-scheduler: declared, at 0
    declared = {e.text: e.get("value") for e in root.find("flight_control").findall("property")}
    assert declared["fcs/pitch-scheduler"] == "0"


def test_nothing_removed_is_the_stock_model_with_hfsim_systems(monkeypatch, tmp_path):
    spec = dataclasses.replace(load_aircraft("f16"), remove_from_stock=())
    names = {e.get("name") for e in _composed(spec, monkeypatch, tmp_path).iter() if e.get("name")}
    assert {"fcs/g-load-pid", "Canopy", "Hook"} <= names


def test_an_unknown_stock_element_is_one_line_with_a_suggestion(monkeypatch, tmp_path):
    spec = dataclasses.replace(load_aircraft("f16"), remove_from_stock=("fcs/g-load-pdi",))
    with pytest.raises(ConfigError, match=r"^unknown stock element in aircraft.remove_from_stock "
                                          r"'fcs/g-load-pdi'; did you mean 'fcs/g-load-pid'\?"):
        _composed(spec, monkeypatch, tmp_path)


def test_remove_from_stock_must_be_a_list_of_names(tmp_path):
    (tmp_path / "systems").mkdir()
    bad = tmp_path / "x.toml"
    bad.write_text('[aircraft]\njsbsim_model = "f16"\nremove_from_stock = "Hook"\n')
    with pytest.raises(ConfigError, match="^aircraft.remove_from_stock must be a list of names"):
        load_aircraft(bad)
