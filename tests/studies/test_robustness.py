"""`hfsim robustness`: variants files, the study through the real machinery on linear fake
flights (no JSBSim), resume, the report; and, with JSBSim, the default variant against `hfsim paper`."""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, replace
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from cli_helpers import assert_one_line_error, run_hfsim

from hfsim.campaign.worker import flyer_path
from hfsim.errors import ConfigError
from hfsim.studies.findings import kde_groups, tornado_groups
from hfsim.studies.robustness.findings import FINDINGS_COLUMNS, findings_row
from hfsim.studies.robustness.variants import load_variants, variants_from_dict

# --- a linear fake flight whose answer depends on the variant ------------------------------------

FLOWN = {"count": 0, "stop_after": None}
"""Flights completed in this process (InlineExecutor), and a Ctrl-C after so many."""


@dataclass(frozen=True)
class LinearFactory:
    """FPI = 5 m + a |z_theta| + 6 |z_de| + z_T + climb_m / 20 + 100 dt_s, with
    z the standardized factors (e_theta / 0.02 rad, e_de / 2 deg, (T_RT - 0.05 s) / 0.137 s)
    and a = 10 m * pitch_kp / 2 (deg/deg): the pitch gain of the variant's pilot scales e_theta's
    weight, the scenario's climb and the aircraft's step shift every FPI. |z_de| > 2.5 departs, and
    with a pitch gain of 3 deg/deg (a = 15 m) so does T_RT = 0.3 s exactly: the tornado's baseline."""

    def __call__(self, scenario, aircraft, pilot, **_):
        from hfsim.aircraft import load_aircraft
        from hfsim.pilot import PilotSettings
        from hfsim.scenario import load_scenario

        settings = PilotSettings.from_mapping(pilot)
        return _LinearFlyer(10.0 * settings.pitch_kp_deg_per_deg / 2.0,
                            load_scenario(scenario).climb_m / 20.0 + 100.0 * load_aircraft(aircraft).dt_s)


class _LinearFlyer:
    def __init__(self, a: float, shift_m: float):
        self.a, self.shift_m = a, shift_m

    def fly(self, factors, seed):
        if FLOWN["stop_after"] is not None and FLOWN["count"] >= FLOWN["stop_after"]:
            raise KeyboardInterrupt
        z_theta = factors["pitch_observation_error_rad"] / 0.02
        z_de = factors["elevator_motor_error_deg"] / 2.0
        z_t = (factors["reaction_time_s"] - 0.05) / 0.137
        departed = (abs(z_de) > 2.5 or (self.a == 15.0 and factors["reaction_time_s"] == 0.3)  # "unstable"
                    or (self.a == 25.0 and abs(abs(z_theta) - 1.0) > 0.05))  # "departs": all but near the baseline
        fpi = math.nan if departed else 5.0 + self.a * abs(z_theta) + 6.0 * abs(z_de) + z_t + self.shift_m
        FLOWN["count"] += 1
        return SimpleNamespace(status="departed" if departed else "ok", fpi_m=fpi, reason="fake departure" if departed
                               else None, n_actions=1, n_readings=1, flight_time_s=1.0,
                               max_abs_altitude_error_m=0.0 if departed else fpi, nz_min_g=1.0, nz_max_g=1.0,
                               trajectory=_TRAJECTORY)


def fake_variants(path):
    """The variants file at `path`, every variant flown by the linear fake (by import path)."""
    return replace(load_variants(path), flyer=flyer_path(LinearFactory()))


_TRAJECTORY = {name: np.zeros(2) for name in ("altitude_m", "reference_altitude_m", "pitch_rad", "elevator_deg",
                                              "pilot_elevator_command_deg", "throttle_norm", "airspeed_mps")}
_TRAJECTORY["time_s"] = np.array([0.0, 1.0])


VARIANTS = """
[variants.default]
description = "as shipped"

[variants.weak_pitch]
description = "a pitch gain of 0.2 deg/deg"
why = "e_theta's weight falls to a tenth"
pilot.pitch_kp_deg_per_deg = 0.2

[variants.climb_300m]
scenario.reference.climb_m = 300.0

[variants.unstable]
why = "the baseline pilot departs"
pilot.pitch_kp_deg_per_deg = 3.0

[variants.dt_60]
aircraft.dt_s = 0.016666666666666666
numerical_check_of = "default"
"""

FAST = {"n_bootstrap": 100, "n_permutations": 200, "feature_repeats": 0, "n_resamples": 0, "figures": False}


def _study(tmp_path, text=VARIANTS, *, runs=200, validation_runs=30, name="study"):
    from hfsim.campaign import InlineExecutor
    from hfsim.studies.robustness.study import run_robustness

    path = tmp_path / "variants.toml"
    path.write_text(text)
    with InlineExecutor() as ex:
        return run_robustness(fake_variants(path), tmp_path / name, ex, runs=runs, validation_runs=validation_runs,
                              quiet=True, analysis_options=FAST)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    FLOWN.update(count=0, stop_after=None)
    tmp = tmp_path_factory.mktemp("robustness")
    return _study(tmp), FLOWN["count"]


@pytest.mark.slow
def test_known_answers(study):
    result, _ = study
    f = result.findings.set_index("variant")
    assert list(result.findings.columns) == FINDINGS_COLUMNS
    assert list(f.index) == ["default", "weak_pitch", "climb_300m", "unstable", "dt_60"]
    # default: e_theta's swing 4 m > e_de's 2.4 m > T_RT's 0.88 m = the inert three (within 1 m)
    assert f.loc["default", "tornado_order"] == "e_theta > e_de > T_RT = t_d = e_h = PCT_h"
    assert f.loc["default", "kde_top3"].startswith("e_theta")
    assert f.loc["default", "agrees_most_influential_tornado"] == "yes"
    assert f.loc["default", "agrees_best_discriminator_kde"] == "yes"
    assert f.loc["default", "agrees_least_influential_tornado"] == "partly"  # PCT_h tied for last
    # a weak pitch gain: e_de leads, e_theta no longer
    assert f.loc["weak_pitch", "tornado_order"].startswith("e_de > ")
    assert f.loc["weak_pitch", "kde_top3"].startswith("e_de")
    assert f.loc["weak_pitch", "agrees_most_influential_tornado"] == "no"
    assert f.loc["weak_pitch", "agrees_best_discriminator_kde"] == "no"
    # the tornado's baseline flight departs: its findings cannot be judged
    assert f.loc["unstable", "tornado_order"] == "n/a (the tornado's baseline flight departed)"
    assert f.loc["unstable", "agrees_most_influential_tornado"] == "n/a"
    assert f.loc["unstable", "kde_top3"].startswith("e_theta")
    assert (result.out_dir / "variants" / "unstable" / "tornado" / "tornado.csv").is_file()
    # the scenario file is flown: +200 m / 20 = +10 m on every FPI, and so on the median
    assert f.loc["climb_300m", "fpm_m"] == pytest.approx(f.loc["default", "fpm_m"] + 10.0, abs=1e-9)
    # |z_de| > 2.5 departs: P = 1.2 %; the fraction is counted from the campaign
    runs = pd.read_parquet(result.out_dir / "variants" / "default" / "campaign" / "runs")
    assert f.loc["default", "departed_fraction"] == pytest.approx((runs["status"] == "departed").mean())
    for column in ("good_ratio_paper", "good_ratio_oblique"):
        assert 0.0 <= f.loc["default", column] <= 1.0
    assert f.loc["default", "gsa_method"] == "rbd-fast"  # HDMR needs 300 runs
    assert f.loc["default", "gsa_top3"].split(" > ")[0] in ("e_theta", "e_de")


def test_each_variant_is_laid_out_as_hfsim_paper(study):
    result, _ = study
    for name in result.variants.names:
        folder = result.out_dir / "variants" / name
        for sub in ("campaign/manifest.json", "tornado/tornado.csv", "analysis/ranking.csv",
                    "sensitivity/indices.json", "validation/paper/manifest.json", "validation/oblique/manifest.json",
                    "validation/report/validations.csv"):
            assert (folder / sub).is_file(), (name, sub)
        stages = json.loads((folder / "stages.json").read_text())
        assert list(stages) == ["campaign", "tornado", "analysis", "sensitivity", "validation"]
        assert all("seconds" in entry for entry in stages.values())
    for name in ("findings.csv", "ranks.csv", "across.csv", "numerical_checks.csv", "summary.json"):
        assert (result.out_dir / name).is_file(), name
    # the variants' own files, written at run time: a scenario, an aircraft with its systems
    inputs = result.out_dir / "variants" / "dt_60" / "inputs" / "aircraft"
    assert (inputs / "f16.toml").is_file() and sorted(p.name for p in (inputs / "systems").glob("*.xml"))
    assert (result.out_dir / "variants" / "climb_300m" / "inputs" / "scenario.toml").is_file()
    assert not (result.out_dir / "variants" / "default" / "inputs").exists()  # as shipped


def test_numerical_check_reports_fpi_differences(study):
    result, _ = study
    c = result.checks.set_index("variant").loc["dt_60"]
    # 100 * (1/60 - 1/120) = 0.8333 m on every run
    assert c["median_abs_dfpi_m"] == pytest.approx(100 / 120, rel=1e-9)
    assert c["max_abs_dfpi_m"] == pytest.approx(100 / 120, rel=1e-9)
    assert c["tornado_max_abs_dfpi_m"] == pytest.approx(100 / 120, rel=1e-9)
    assert c["status_changed"] == 0 and c["class_changed"] == 0  # the FPM moves with every run
    assert c["findings_same"]
    assert "dt_60" not in set(result.across["differ"].str.cat(sep=","))  # not counted as a reading
    assert int(result.across["readings"].iloc[0]) == 3


def test_across_variants_counts_verdicts(study):
    result, _ = study
    a = result.across.set_index("finding")
    row = a.loc["most_influential_tornado"]
    assert (row["yes"], row["no"], row["n/a"], row["robustness"]) == (2, 1, 1, "mostly robust")
    assert row["differ"] == "weak_pitch (no)"


def test_report_is_self_contained(study):
    result, _ = study
    index = result.out_dir / "report" / "index.html"
    page = index.read_text()
    images = re.findall(r'<img src="([^"]+)"', page)
    assert {"rank_heatmap.png", "tornado_swings.png", "check_dt_60.png"} <= set(images)
    for src in images:
        assert "/" not in src and (index.parent / src).is_file(), src
    assert "http" not in page and "<script" not in page
    for heading in ("The readings", "Findings by variant", "robust", "Numerical checks", "How each finding is judged"):
        assert heading in page, heading
    assert "e_theta&#x27;s weight falls to a tenth" in page or "e_theta's weight falls to a tenth" in page
    summary = json.loads((result.out_dir / "summary.json").read_text())
    assert [r["variant"] for r in summary["findings"]] == list(result.findings["variant"])


@pytest.mark.slow  # about 10 s: two small studies with their analyses
def test_a_variant_departing_more_than_the_poor_fraction_is_not_judged(tmp_path):
    """60 runs, as `hfsim robustness --runs 60`: the "departs" variant departs in about 70 % of its
    campaign, more than the poor fraction 0.5, so its runs cannot be labelled. The study goes on:
    that variant's labelled findings are n/a with the reason, the others are judged, and the
    files and the report are written."""
    text = VARIANTS.split("[variants.weak_pitch]")[0] + "[variants.departs]\npilot.pitch_kp_deg_per_deg = 5.0\n"
    result = _study(tmp_path, text, runs=60, validation_runs=20)
    rows = result.findings.set_index("variant")
    departs, default = rows.loc["departs"], rows.loc["default"]
    assert departs["departed_fraction"] > 0.5
    assert re.fullmatch(r".*poor_fraction must be >= the departed fraction 0\.\d+; got 0\.5", departs["not_judged"])
    for key in ("best_discriminator_kde", "alike_kde", "top_three", "validation_paper_box"):
        assert departs[f"agrees_{key}"] == "n/a", key
        assert default[f"agrees_{key}"] != "n/a", key
    assert departs["kde_top3"] == "n/a" and math.isnan(departs["fpm_m"])
    assert departs["agrees_most_influential_tornado"] in ("yes", "partly", "no")  # the tornado needs no labels
    assert default["not_judged"] == ""
    on_disk = pd.read_csv(result.out_dir / "findings.csv").set_index("variant")
    assert on_disk.loc["departs", "not_judged"] == departs["not_judged"]
    across = result.across.set_index("finding")
    assert across.loc["top_three", "n/a"] == 1 and across.loc["top_three", "readings"] == 1
    page = result.report.read_text()
    assert "departs: " in page and "departed fraction" in page


def test_findings_row_reads_the_folder(study):
    result, _ = study
    row = findings_row(result.out_dir / "variants" / "default")
    expected = result.findings.set_index("variant").loc["default"].to_dict()
    for key, value in row.items():
        if key == "variant":
            continue
        if isinstance(value, float) and math.isnan(value):
            assert math.isnan(expected[key]), key
        else:
            assert value == expected[key], key


def test_beside_the_paper_table(study):
    from hfsim.studies.findings import FINDINGS
    from hfsim.studies.robustness.findings import beside_the_paper

    result, _ = study
    row = result.findings.iloc[0].to_dict()
    table = beside_the_paper(row, result.across, why={"alike_kde": "because"})
    assert list(table.columns) == ["finding", "paper", "hfsim", "agrees", "across readings", "why"]
    assert list(table["finding"]) == [f.title for f in FINDINGS]
    assert list(table["agrees"]) == [row[f.column] for f in FINDINGS]
    assert table["across readings"].iloc[0] == "yes 2, partly 0, no 1 of 3 (n/a in 1): mostly robust"
    assert list(beside_the_paper(row).columns) == ["finding", "paper", "hfsim", "agrees"]


def test_a_rerun_flies_nothing(study, tmp_path):
    result, _ = study
    before = FLOWN["count"]
    from hfsim.campaign import InlineExecutor
    from hfsim.studies.robustness.study import run_robustness

    with InlineExecutor() as ex:
        again = run_robustness(result.variants, result.out_dir, ex, runs=200, validation_runs=30, quiet=True,
                               analysis_options=FAST)
    assert FLOWN["count"] == before
    pd.testing.assert_frame_equal(again.findings, result.findings)


@pytest.mark.slow  # tens of seconds (CI runs it; `-m "not slow"` skips it)
def test_interrupted_study_resumes_without_flying_twice(tmp_path):
    text = VARIANTS.split("[variants.climb_300m]")[0]  # default and weak_pitch
    FLOWN.update(count=0, stop_after=None)
    reference = _study(tmp_path, text, runs=200, name="whole")
    whole = FLOWN["count"]
    assert whole == 2 * (200 + 13 + 2 * 30)
    FLOWN.update(count=0, stop_after=250)  # Ctrl-C in the campaigns (400 runs), then again in the tornadoes
    with pytest.raises(KeyboardInterrupt):
        _study(tmp_path, text, runs=200, name="cut")
    FLOWN["stop_after"] = 410
    with pytest.raises(KeyboardInterrupt):
        _study(tmp_path, text, runs=200, name="cut")
    FLOWN["stop_after"] = None
    resumed = _study(tmp_path, text, runs=200, name="cut")
    assert FLOWN["count"] == whole  # every flight flown once over the three calls
    cols = [c for c in FINDINGS_COLUMNS if c != "variant"]
    pd.testing.assert_frame_equal(resumed.findings[cols], reference.findings[cols])


def test_tie_rules():
    tornado = pd.DataFrame({"factor": ["pitch_observation_error_rad", "reaction_time_s", "elevator_motor_error_deg",
                                       "altitude_threshold_m", "altitude_observation_error_m", "dwell_time_s"],
                            "swing_m": [8.63, 8.00, 6.40, 1.0036, 0.78, 0.26]})
    groups = tornado_groups(tornado)
    assert groups == [["pitch_observation_error_rad", "reaction_time_s"], ["elevator_motor_error_deg"],
                      ["altitude_threshold_m", "altitude_observation_error_m", "dwell_time_s"]]
    # a group holds swings within 1 m of its largest: 3.0, 2.2, 1.5 is two groups, not a chain
    chain = pd.DataFrame({"factor": ["dwell_time_s", "reaction_time_s", "altitude_threshold_m"],
                          "swing_m": [3.0, 2.2, 1.5]})
    assert tornado_groups(chain) == [["dwell_time_s", "reaction_time_s"], ["altitude_threshold_m"]]
    lost = pd.DataFrame({"factor": ["dwell_time_s", "reaction_time_s"], "swing_m": [np.nan, 2.0]})
    assert tornado_groups(lost) == [["dwell_time_s"], ["reaction_time_s"]]
    ranking = pd.DataFrame({"factor": ["a", "b", "c", "d", "e"], "rank": [1, 2, 3, 4, 5],
                            "significant": [True, True, True, True, False], "tie_group": [1, 2, 3, 3, 3]})
    assert kde_groups(ranking) == [["a"], ["b"], ["c", "d"]]  # d is tied with the third
    ranking["significant"] = False
    assert kde_groups(ranking) == []


# --- the variants file --------------------------------------------------------------------------


def test_shipped_variants_file():
    vf = load_variants()
    assert vf.names[0] == "default" and len(vf.names) >= 9
    assert vf.get("default").settings() == {}
    assert vf.get("dt_60").numerical_check_of == "default"
    pure = vf.get("pure_delay").pilot
    # Kp matched to the default's effective gain Kp + Ki T_RT at T_RT = 0.30 s
    from hfsim.studies.robustness.variants import effective_gains_deg

    gains = effective_gains_deg(None)
    assert pure["pitch_kp_deg_per_deg"] == pytest.approx(gains["pitch_deg_per_deg"])
    assert pure["altitude_kp_deg_per_m"] == pytest.approx(gains["altitude_deg_per_m"])
    assert pure["pitch_ki_deg_per_deg_s"] == 0 and pure["altitude_ki_deg_per_m_s"] == 0
    for v in vf.variants:
        assert v.description, v.name
        assert v.why, v.name


@pytest.mark.parametrize("text, fragment", [
    ("[variants.a]\npilot.pitch_kp = 1.0\n",
     "unknown setting 'variants.a.pilot.pitch_kp'; did you mean 'variants.a.pilot.pitch_kp_deg_per_deg'?"),
    ("[variants.a]\npilot.law = \"intgral\"\n", "variants.a.pilot.law"),
    ("[variants.a]\npilot.pitch_kp_deg_per_deg = \"x\"\n",
     "variants.a.pilot.pitch_kp_deg_per_deg must be a finite number; got 'x'"),
    ("[variants.a]\nscenario.reference.climb_m = 1e6\n", "variants.a.scenario.reference.climb_m must be"),
    ("[variants.a]\nscenario.reference.climbm = 300\n",
     "unknown setting 'variants.a.scenario.reference.climbm'; did you mean 'variants.a.scenario.reference.climb_m'?"),
    ("[variants.a]\nscenario.referense.climb_m = 300\n", "did you mean 'variants.a.scenario.reference'?"),
    ("[variants.a]\naircraft.dt_s = 0.5\n", "variants.a.aircraft.dt_s must be a finite number > 0 and <= 0.05 [s]; got 0.5"),
    ("[variants.a]\naircraft.dt = 0.01\n", "did you mean 'variants.a.aircraft.dt_s'?"),
    ("[variants.a]\ntornado.replicates = 0\n", "variants.a.tornado.replicates must be an integer >= 1"),
    ("[variants.a]\ndescripton = \"x\"\n", "unknown setting 'variants.a.descripton'; did you mean 'variants.a.description'?"),
    ("[variants.a]\n[variants.b]\nnumerical_check_of = \"c\"\n", "unknown variant in variants.b.numerical_check_of 'c'"),
    ("[variants.a]\n[variants.b]\npilot.law = \"integral\"\nnumerical_check_of = \"a\"\n",
     "variants.b.numerical_check_of must be given only on a variant whose settings are numerical"),
    ("[variant.a]\n", "unknown section 'variant'"),
    ("[variants]\n", "variants of"),
    ("[variants.\"a b\"]\n", "variant name 'a b' must be"),
])
def test_bad_variants_files(text, fragment):
    import tomllib

    with pytest.raises(ConfigError) as info:
        variants_from_dict(tomllib.loads(text), source="v.toml")
    assert fragment in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("text, fragment", [
    ("[variants.a]\npilot.pitch_kp = 1.0\n", "did you mean 'variants.a.pilot.pitch_kp_deg_per_deg'?"),
    ("[variants.a]\npilot.error_mode = \"nosie\"\n", "variants.a.pilot.error_mode"),
    ("[variants.a]\nflavour = 1\n", "unknown setting 'variants.a.flavour'"),
    ("[variants.a\n", "is not valid TOML"),
])
@pytest.mark.slow
def test_cli_refuses_a_bad_variants_file_before_any_flight(tmp_path, text, fragment):
    path = tmp_path / "v.toml"
    path.write_text(text)
    out = tmp_path / "out"
    proc = run_hfsim("robustness", "--variants", path, "--out", out, "--workers", 1)
    assert_one_line_error(proc, "hfsim robustness: error:", fragment)
    assert not out.exists()  # nothing written, nothing flown


def test_cli_defaults_are_the_study_defaults():
    from hfsim.studies.robustness.study import DEFAULT_RUNS, DEFAULT_VALIDATION_RUNS

    text = " ".join(run_hfsim("robustness", "--help").stdout.split())
    assert f"(default {DEFAULT_RUNS};" in text and f"(default {DEFAULT_VALIDATION_RUNS})" in text
    assert f"({len(load_variants().variants)} variants)" in text


@pytest.mark.slow
def test_cli_bad_arguments(tmp_path):
    assert_one_line_error(run_hfsim("robustness", "--out", tmp_path, "--runs", 5), "--runs: must be an integer >= 20")
    assert_one_line_error(run_hfsim("robustness", "--variants", "defualt", "--out", tmp_path),
                          "unknown variants file 'defualt'; did you mean 'default'?")


# --- with JSBSim: the default variant is hfsim paper's study ------------------------------------


@pytest.mark.slow
@pytest.mark.jsbsim
def test_robustness_with_60_runs_completes_with_the_noise_variant_not_judged(tmp_path):
    """The issue's case, `hfsim robustness --runs 60`, on the variant that stopped it: with noise
    errors 35 of the 60 flights of the campaign depart (0.583 > the poor fraction 0.5). The
    tornado's replicates are cut to 2 to keep the test short; the campaign does not depend on them."""
    path = tmp_path / "v.toml"
    path.write_text('[variants.default]\n\n[variants.noise]\npilot.error_mode = "noise"\ntornado.replicates = 2\n')
    proc = run_hfsim("robustness", "--variants", path, "--out", tmp_path / "r", "--runs", 60,
                     "--validation-runs", 20, "--quiet", timeout=1200)
    assert proc.returncode == 0, proc.stderr[-3000:]
    findings = pd.read_csv(tmp_path / "r" / "findings.csv", keep_default_na=False).set_index("variant")
    assert findings.loc["noise", "not_judged"].endswith("poor_fraction must be >= the departed fraction 0.583; got 0.5")
    assert findings.loc["noise", "agrees_top_three"] == "n/a"
    assert findings.loc["default", "not_judged"] == "" and findings.loc["default", "agrees_top_three"] != "n/a"
    assert re.search(r"^noise: departed 58.3 %; .*; not labelled: poor_fraction must be", proc.stdout, re.M)
    assert (tmp_path / "r" / "report" / "index.html").is_file()


@pytest.mark.slow
@pytest.mark.jsbsim
def test_default_row_equals_paper(tmp_path):
    from hfsim.campaign import LocalExecutor
    from hfsim.studies.paper import PaperSettings, run_paper
    from hfsim.studies.robustness.study import run_robustness

    path = tmp_path / "v.toml"
    path.write_text("[variants.default]\n")
    runs, validation_runs = 100, 20
    with LocalExecutor(2) as ex:
        run_paper(tmp_path / "paper", PaperSettings(runs=runs, validation_runs=validation_runs), ex, quiet=True)
        result = run_robustness(path, tmp_path / "robustness", ex, runs=runs, validation_runs=validation_runs,
                                quiet=True)
    paper = findings_row(tmp_path / "paper")
    ours = result.findings.iloc[0].to_dict()
    assert ours["gsa_method"] == "rbd-fast"  # 100 runs
    for key in FINDINGS_COLUMNS:
        a, b = ours[key], paper[key]
        if isinstance(b, float) and math.isnan(b):
            assert math.isnan(a), key
        else:
            assert a == b, (key, a, b)
