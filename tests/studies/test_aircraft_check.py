"""`hfsim aircraft list` and `hfsim aircraft check` (issue 22): the estimators on known answers, and
the check on every shipped airframe (real JSBSim)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from hfsim.aircraft import load_aircraft
from hfsim.cli import main
from hfsim.resources import shipped_folder
from hfsim.studies.aircraft_check.check import (StepResponse, _second_order_step, elevator_warning,
                                                fit_pitch_plant, fit_short_period, pitch_bandwidth)

FIELDS = ("trimmed", "trim_elevator_deg", "trim_pitch_rad", "pitch_bandwidth_rad_s", "nz_per_hand_g_per_deg",
          "short_period_frequency_rad_s", "short_period_damping_ratio", "warnings")


def test_list_names_the_shipped_airframes(capsys):
    assert main(["aircraft", "list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) >= 3
    assert [line.split()[0] for line in lines] == ["b737", "c172p", "f16"]
    assert "JSBSim 737" in lines[0] and "scenario c172p_cruise" in lines[1]


@pytest.mark.parametrize("w, zeta", [(7.0, 0.7), (1.8, 0.5), (8.0, 1.1)])
def test_the_short_period_fit_recovers_a_known_second_order_step(w, zeta):
    t = np.arange(-1.0, 10.0, 1 / 120)
    alpha = 0.4 * _second_order_step(t, w, zeta) * (t >= 0) + 0.01 * np.maximum(t, 0)  # plus a drift
    step = StepResponse(-1.0, t, alpha, alpha, alpha, alpha, alpha)
    w_fit, zeta_fit = fit_short_period(step)
    assert w_fit == pytest.approx(w, rel=1e-3) and zeta_fit == pytest.approx(zeta, rel=1e-3)


def test_the_bandwidth_criterion_on_a_known_plant():
    """theta/delta = -K/(s (s + a)) e^(-tau s): phase -135 deg where 90 + atan(w/a) + tau w deg = 135."""
    w = np.logspace(-1, 1.6, 40)
    a, tau = 2.0, 0.05
    s = 1j * w
    plant = -4.0 / (s * (s + a)) * np.exp(-tau * s)
    from scipy.optimize import brentq

    expected_135 = brentq(lambda x: math.degrees(math.atan(x / a) + tau * x) - 45.0, 0.1, 20)
    expected_180 = brentq(lambda x: math.degrees(math.atan(x / a) + tau * x) - 90.0, 0.1, 40)
    got = pitch_bandwidth(w, plant)
    assert got["phase_bandwidth_rad_s"] == pytest.approx(expected_135, rel=0.02)
    assert got["phase_crossover_rad_s"] == pytest.approx(expected_180, rel=0.02)
    assert got["pitch_bandwidth_rad_s"] == min(got["phase_bandwidth_rad_s"], got["gain_bandwidth_rad_s"] or math.inf)


def test_the_plant_fit_recovers_the_f16_plant_form():
    from hfsim.pilots.plant import F16_PITCH_PLANT

    w = 2 * np.pi * np.array([5, 7, 11, 17, 29, 47, 79, 151]) / 80.0
    fit = fit_pitch_plant(w, F16_PITCH_PLANT.response(w))
    assert fit["gain"] == pytest.approx(-25.4, rel=1e-3) and fit["zeros"][0] == pytest.approx(-1.355, rel=1e-3)
    assert sorted(fit["poles"][1:]) == pytest.approx([-12.3, -5.23], rel=1e-3)
    assert fit["delay_s"] == pytest.approx(0.010, abs=1e-4) and fit["fit_max_error_db"] < 1e-3


def test_a_trim_using_most_of_the_elevator_warns():
    spec = load_aircraft("c172p")  # elevator range [-28, 23] deg, warning above 80 %
    assert elevator_warning(spec, 18.0) is None and elevator_warning(spec, -22.0) is None
    assert "the trim uses 83 % of the elevator's travel (19.0 deg of [-28, 23] deg" in elevator_warning(spec, 19.0)
    assert "86 %" in elevator_warning(dataclasses.replace(spec, elevator_warning_fraction=0.5), -24.0)


@pytest.mark.slow
@pytest.mark.jsbsim
@pytest.mark.parametrize("name", ["f16", "c172p", "b737"])
def test_check_passes_on_every_shipped_airframe(name, tmp_path, capsys):
    out = tmp_path / name
    assert main(["aircraft", "check", name, "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "warning" not in captured.err
    summary = json.loads((out / "aircraft_check.json").read_text())
    assert all(field in summary for field in FIELDS)
    assert summary["trimmed"] is True and summary["warnings"] == []
    assert (out / "aircraft_check.png").stat().st_size > 10_000
    # the tuning rule's target, measured back (scripts/tune_aircraft.py: +- 0.005 when tuned)
    if name != "f16":
        assert abs(summary["short_period_damping_ratio"] - 0.70) < 0.01
    assert summary["nz_per_hand_g_per_deg"] < 0 and summary["pitch_bandwidth_rad_s"] > 1.0
    assert "trim_elevator_deg" in captured.out


@pytest.mark.slow
@pytest.mark.jsbsim
def test_an_airframe_flown_with_another_airframes_gains_warns(tmp_path, monkeypatch, capsys):
    """A C172 copy without tuned_for (so "f16") and without its own gains: check warns, and a
    campaign warns once on stderr even with --quiet."""
    text = (shipped_folder("aircraft") / "c172p.toml").read_text()
    text = text.replace("tuned_for =", "# tuned_for =").split("\n# Made by `python scripts/tune_aircraft.py")[0]
    text = text.replace('name = "c172p"', 'name = "copy"')
    (tmp_path / "copy.toml").write_text(text)
    monkeypatch.setenv("HFSIM_CACHE_DIR", str(tmp_path / "cache"))
    assert main(["aircraft", "check", str(tmp_path / "copy.toml"), "--out", str(tmp_path / "c"), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "warning: aircraft 'copy' (JSBSim 'c172p') flies SAS and pilot gains tuned for 'f16'" in err
    assert json.loads((tmp_path / "c" / "aircraft_check.json").read_text())["warnings"][0] in err
    (tmp_path / "campaign.toml").write_text(f'[campaign]\nname = "w"\naircraft = "{tmp_path / "copy.toml"}"\n'
                                            'runs = 2\nseed = 1\n')
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", "hfsim", "campaign", "run", str(tmp_path / "campaign.toml"),
                           "--out", str(tmp_path / "ds"), "--quiet", "--workers", "1"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stderr.count("flies SAS and pilot gains tuned for 'f16'") == 1
    assert done.stderr.startswith("hfsim: warning: aircraft 'copy'")
