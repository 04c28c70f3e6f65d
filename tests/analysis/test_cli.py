"""`hfsim analyze` and `hfsim validate` end to end on synthetic datasets; bad input is one line, exit 2."""

import json

import numpy as np
import pandas as pd
import pytest

from hfsim.analysis.boxes import prim_box, read_box
from hfsim.analysis.labels import label_runs
from hfsim.analysis.regions import read_region
from hfsim.analysis.synthetic import synthetic_runs, write_synthetic_dataset
from hfsim.cli import main
from hfsim.dataset import load_dataset

FAST = ["--bootstrap", "20", "--permutations", "20", "--feature-repeats", "2"]


def _one_line_error(capsys, argv, text):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert "\n" not in err and text in err, err
    return err


@pytest.fixture(scope="module")
def small_dir(tmp_path_factory):
    """800 planted runs: enough for the CLI's paths, quicker than the 2000 of planted_dir."""
    return write_synthetic_dataset(tmp_path_factory.mktemp("small"), 800, seed=5)


@pytest.fixture(scope="module")
def report(planted_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    assert main(["analyze", str(planted_dir), "--out", str(out), "--fpm", "2", *FAST]) == 0
    return out


@pytest.mark.slow
def test_analyze_writes_every_output(report):
    names = {p.name for p in report.iterdir()}
    assert {"ranking.csv", "knn.json", "box.json", "box_knn.json", "summary.md", "fig4_kde.png",
            "fig5_top3.png", "prim_trajectory.png", "prim_trajectory.csv", "prim_resample.csv", "regions.csv",
            "region_oblique.json", "region_paper.json"} <= names
    assert sum(n.startswith("fig6_knn_") for n in names) == 3
    ranking = pd.read_csv(report / "ranking.csv")
    assert list(ranking.columns[:6]) == ["factor", "score", "score_low", "score_high", "p_value", "rank"]
    assert ranking.iloc[0].factor == "pitch_observation_error_rad"
    assert "altitude_threshold_m" in set(ranking.factor.iloc[-3:])  # inert (e_h and T_RT cut only tails)
    assert (report / "feature_scores.csv").is_file()
    knn = json.loads((report / "knn.json").read_text())
    assert knn["k"] % 2 == 1 and 0.5 < knn["cv_balanced_accuracy"] <= 1
    assert knn["k_for_every_map"] == knn["k"] and all(m["k"] == knn["k"] for m in knn["maps"])
    box = json.loads((report / "box.json").read_text())
    assert box["format"] == "hfsim-box" and box["method"] == "prim" and box["fpm_m"] == 2.0
    assert box["name"] == "prim" and 0.8 < box["held_out"]["density"] <= 1
    assert box["held_out"]["method"] == "5-fold stratified cross-validation, optimism-corrected"
    oblique = read_region(report / "region_oblique.json")
    assert oblique.method == "pca-prim" and oblique.halfspaces and np.isfinite(oblique.density_held_out)
    regions = pd.read_csv(report / "regions.csv")
    assert list(regions.region) == ["prim", "oblique", "paper"]
    assert regions.density_held_out.notna().all()
    resample = pd.read_csv(report / "prim_resample.csv")
    assert list(resample.columns) == ["factor", "in_box", "reproduce_coverage_pct", "reproduce_density_pct"]
    summary = (report / "summary.md").read_text()
    assert "FPM = 2 m" in summary and "failed and left out" in summary
    assert "the best coverage x density among the boxes of the peeling trajectory with density >= 0.9" in summary
    assert "held out (5-fold stratified cross-validation, optimism-corrected): density" in summary
    assert "#### Reproducibility (prim_resample.csv)" in summary


@pytest.mark.slow
def test_analyze_and_the_paper_give_the_same_box(small_dir, tmp_path):
    # hfsim paper passes --box-density 0.9 (prim_threshold=0.9); the default is the same box
    for name, extra in (("default", []), ("paper", ["--box-density", "0.9"])):
        assert main(["analyze", str(small_dir), "--out", str(tmp_path / name), "--fpm", "2", *extra,
                     "--no-figures", "--quiet", *FAST]) == 0
    default = read_box(tmp_path / "default" / "box.json")
    assert read_box(tmp_path / "paper" / "box.json") == default
    labels = label_runs(load_dataset(small_dir), fpm_m=2.0)
    from hfsim.analysis.report import analyze

    for threshold in (None, 0.9):  # what hfsim paper passes: its box_density, None by default
        paper_style = analyze(small_dir, fpm_m=2.0, prim_threshold=threshold, n_bootstrap=20, n_permutations=20,
                              n_resamples=0, held_out_folds=2, feature_repeats=0)
        assert paper_style.box.limits == default.limits
    assert prim_box(labels).box == paper_style.box  # and prim_box's default is that box too


@pytest.mark.slow
def test_box_index_and_quiet(small_dir, tmp_path, capsys):
    assert main(["analyze", str(small_dir), "--out", str(tmp_path), "--fpm", "2", "--box-index", "3",
                 "--no-figures", "--quiet", *FAST]) == 0
    assert capsys.readouterr().out == ""
    box = read_box(tmp_path / "box.json")
    assert box.details["step"] == 3 and box.details["pasted"] is False
    trajectory = pd.read_csv(tmp_path / "prim_trajectory.csv")
    assert box.stats["mass"] == pytest.approx(trajectory.loc[3, "mass"], abs=0.01)
    assert "the box at step 3 of the peeling trajectory" in (tmp_path / "summary.md").read_text()
    _one_line_error(capsys, ["analyze", str(small_dir), "--out", str(tmp_path), "--fpm", "2", "--box-index",
                             "999", "--no-figures", *FAST], "box index must be an integer >= 1 and <= ")
    _one_line_error(capsys, ["analyze", str(small_dir), "--out", str(tmp_path), "--box-index", "0"],
                    "argument --box-index: must be an integer >= 1 and <= 100000; got '0'")
    _one_line_error(capsys, ["analyze", str(small_dir), "--out", str(tmp_path), "--box-density", "1.5"],
                    "argument --box-density: must be a density in [0, 1]; got '1.5'")


def test_cli_constants_are_the_library_s():
    """One definition (hfsim.analysis.settings) serves the help and the analysis."""
    from hfsim.analysis import boxes, kde_ranking, settings

    assert kde_ranking.METRICS is settings.METRICS and boxes.DEFAULT_BOX_DENSITY == settings.DEFAULT_BOX_DENSITY
    assert settings.AnalyzeSettings.__dataclass_fields__["metric"].metadata["hfsim.setting"].choices is settings.METRICS


@pytest.mark.slow
def test_no_structure_is_not_an_error(null_runs, tmp_path, capsys):
    ds = write_synthetic_dataset(tmp_path / "null", null_runs)
    out = tmp_path / "r"
    (out).mkdir()
    (out / "box.json").write_text("{}")  # a stale box of an earlier report is removed
    assert main(["analyze", str(ds), "--out", str(out), "--no-figures", *FAST]) == 0  # figures: test_plots
    printed = capsys.readouterr().out
    assert "no PRIM box found" in printed
    assert not (out / "box.json").exists()
    summary = (out / "summary.md").read_text()
    assert "**No box found**" in summary
    ranking = pd.read_csv(out / "ranking.csv")
    if not ranking["significant"].any():
        assert "no factor is significant" in printed and "**No factor is significant**" in summary


def test_analyze_prints_a_short_report(small_dir, tmp_path, capsys):
    assert main(["analyze", str(small_dir), "--out", str(tmp_path), "--poor-fraction", "0.4",
                 "--no-figures", *FAST]) == 0
    out = capsys.readouterr().out
    assert "top factor pitch_observation_error_rad" in out
    assert not list(tmp_path.glob("*.png"))


def test_not_a_dataset(tmp_path, capsys):
    _one_line_error(capsys, ["analyze", str(tmp_path), "--out", str(tmp_path / "r")],
                    "is not an hfsim dataset: it has no manifest.json")


@pytest.mark.parametrize("fpm", ["-1", "nan"])
def test_negative_or_nan_fpm(planted_dir, tmp_path, capsys, fpm):
    _one_line_error(capsys, ["analyze", str(planted_dir), "--out", str(tmp_path), "--fpm", fpm],
                    f"argument --fpm: must be a finite number >= 0 [m]; got '{fpm}'")


def test_no_poor_runs(tmp_path, capsys):
    frame = synthetic_runs(100, seed=2, departed_above_m=None)
    ds = write_synthetic_dataset(tmp_path / "d", frame)
    _one_line_error(capsys, ["analyze", str(ds), "--out", str(tmp_path / "r"), "--fpm", "1000"],
                    "poor runs in dataset")


def test_no_good_runs(planted_dir, tmp_path, capsys):
    _one_line_error(capsys, ["analyze", str(planted_dir), "--out", str(tmp_path), "--fpm", "0"],
                    "good runs in dataset")


def test_validate_box_naming_unknown_factor(planted_dir, tmp_path, capsys):
    box = tmp_path / "box.json"
    box.write_text(json.dumps({"format": "hfsim-box", "fpm_m": 2.0, "limits": {"pitch_error": [0, 0.01]}}))
    _one_line_error(capsys, ["validate", str(planted_dir), "--box", str(box), "--out", str(tmp_path / "v")],
                    "unknown factor in box 'pitch_error'")


def test_validate_analyze_only_on_a_given_dataset(planted_dir, report, tmp_path, capsys):
    val = write_synthetic_dataset(tmp_path / "val", 300, seed=21)
    code = main(["validate", str(planted_dir), "--box", str(report / "box.json"), "--out", str(val),
                 "--analyze-only", "--report", str(tmp_path / "vr")])
    assert code == 0
    out = capsys.readouterr().out
    assert "region prim:" in out and "good =" in out and "claimed density" in out
    table = pd.read_csv(tmp_path / "vr" / "validations.csv")
    assert list(table.columns[:10]) == ["region", "restrictions", "runs", "good", "good_ratio", "ci_low", "ci_high",
                                        "density_in_sample", "density_held_out", "coverage"]
    assert list(table["region"]) == ["prim"]
    assert (tmp_path / "vr" / "fig8_validation.png").is_file()


def test_a_tiny_or_one_sided_dataset_names_the_flags_that_move_the_margin(tmp_path, capsys):
    ds = write_synthetic_dataset(tmp_path / "tiny", 3, seed=1)
    err = _one_line_error(capsys, ["analyze", str(ds), "--out", str(tmp_path / "r")], "the smaller class has")
    assert "--fpm M or --poor-fraction P" in err


@pytest.mark.parametrize("key, value", [("stats", 5), ("details", [1]), ("held_out", "x")])
def test_a_region_or_box_file_with_a_malformed_table_is_one_line(report, tmp_path, key, value, capsys):
    import json

    data = json.loads((report / "box.json").read_text())
    data[key] = value
    (tmp_path / "bad.json").write_text(json.dumps(data))
    _one_line_error(capsys, ["validate", str(report), "--region", str(tmp_path / "bad.json"), "--out",
                             str(tmp_path / "v")], f"bad.json.{key} must be an object")
