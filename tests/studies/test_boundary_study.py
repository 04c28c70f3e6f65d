"""The boundary study as a dataset (`run_boundary`, ``hfsim boundary run | predict``).

Analytic fake flights (tests/studies/analytic.py: FPI = fpm - g(u), u the factors mapped through
the Table 1 population's CDFs, so a flight is poor exactly where g < 0) fly through the real
machinery: FlightsEvaluator, fly_tasks and the dataset writer. The known answers are the issue's
targets: with at most 100 flights a balanced accuracy >= 0.90 on a 4000-run Monte Carlo
reference; with at most 150, |P(poor) - exact| <= 0.02 and the interval covering the exact P.
Everything is seeded, so the checks are deterministic; a known-answer run is one seed of a
method whose result varies with the seed (the core's tests, tests/studies/test_boundary.py, say
how it varies), so a failure after a change of the algorithm is a reason to look at several
seeds, not to pick another.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from cli_helpers import assert_one_line_error, run_hfsim

from hfsim.campaign import InlineExecutor, LocalExecutor
from hfsim.dataset import read_manifest, read_runs
from hfsim.errors import ConfigError
from hfsim.factors import FACTOR_NAMES
from hfsim.files import MODEL_JSON, SUMMARY_JSON
from hfsim.studies.boundary import (
    BOUNDARY_KIND,
    balanced_accuracy,
    load_boundary,
    predict_points,
    read_good_region,
    read_points,
    run_boundary,
)
from hfsim.studies.boundary.study import (
    BOUNDARY_MAP_PNG,
    CONVERGENCE_PNG,
    DEFAULT_BATCH,
    DEFAULT_CANDIDATES,
    GOOD_DESIGN_PARQUET,
    GOOD_DESIGN_RUNS,
    HISTORY_CSV,
    REGION_GOOD_JSON,
    RESULTS_DIR,
    STUDY_COLUMNS,
)
from hfsim.studies.transform import FactorSpace

from . import analytic
from .analytic import AnalyticFactory, paper_flown_by

TESTS = Path(__file__).resolve().parent.parent
FPM_M = 10.0
REFERENCE_RUNS = 4000


def _phi(x: float) -> float:
    return 0.5 * math.erfc(-x / math.sqrt(2.0))


def _rows(folder) -> pd.DataFrame:
    return read_runs(folder).to_pandas().drop(columns="wall_time_s").sort_values("run_id").reset_index(drop=True)


def _summary(folder) -> dict:
    """summary.json without what varies from call to call (wall times, the folder's path)."""
    data = json.loads((Path(folder) / RESULTS_DIR / SUMMARY_JSON).read_text())
    for key in ("timing", "dataset", "fit_s", "select_s"):
        data.pop(key)
    if data.get("reference"):
        data["reference"].pop("dataset")
    return data


def _history(folder) -> pd.DataFrame:
    return pd.read_csv(Path(folder) / RESULTS_DIR / HISTORY_CSV).drop(columns=["fit_s", "select_s"])


def _model(folder) -> dict:
    return json.loads((Path(folder) / RESULTS_DIR / MODEL_JSON).read_text())


def _g(factory: AnalyticFactory, x: np.ndarray) -> np.ndarray:
    return analytic._AnalyticFlyer(factory).g(x)


def _reference_campaign(folder: Path, factory: AnalyticFactory, runs: int = REFERENCE_RUNS) -> Path:
    """A Monte Carlo campaign of the Table 1 population with the analytic flights."""
    from hfsim.campaign.run import run_campaign

    config = paper_flown_by(factory).replace(runs=runs, seed=99, output={"trajectories": False})
    return run_campaign(config, folder, InlineExecutor(), quiet=True)


# --- known answers ------------------------------------------------------------------------------

LINEAR = AnalyticFactory("linear", fpm_m=FPM_M, beta=1.0)
"""g = 1 - u(pitch observation error): P(poor) = Phi(-1) = 0.1587."""
FOUR_BRANCH = AnalyticFactory("four_branch", fpm_m=FPM_M)
"""The four-branch series system (k = 7) on the pitch observation error and the elevator motor
error, the other four factors inert: P(poor) = 2.2228e-3."""


@pytest.fixture(scope="module")
def linear_study(tmp_path_factory):
    """The linear limit state through run_boundary with a Monte Carlo reference of 4000 runs."""
    root = tmp_path_factory.mktemp("linear")
    reference = _reference_campaign(root / "reference", LINEAR)
    result = run_boundary(paper_flown_by(LINEAR), root / "study", InlineExecutor(), fpm_m=FPM_M, budget=100, seed=1,
                          reference=reference)
    return result, root / "study", reference


@pytest.mark.slow
def test_linear_limit_state_meets_the_targets_through_the_dataset(linear_study):
    result, folder, _ = linear_study
    exact = _phi(-1.0)
    assert result.flights <= 100 and result.candidates == DEFAULT_CANDIDATES
    assert abs(result.p_poor - exact) <= 0.02 and result.ci_low <= exact <= result.ci_high, (result.p_poor, exact)
    space = FactorSpace(analytic.table1_population())
    x = space.sample(REFERENCE_RUNS, np.random.default_rng(20_240_613))
    _, label = result.predict(x)
    assert balanced_accuracy(label == "good", _g(LINEAR, x) >= 0) >= 0.90

    summary = json.loads((folder / RESULTS_DIR / SUMMARY_JSON).read_text())
    for key in ("p_poor", "ci_low", "ci_high", "flights", "rounds", "fpm_m"):
        assert key in summary, key
    assert summary["p_poor"] == result.p_poor and summary["flights"] == result.flights
    assert summary["rounds"] == result.rounds and summary["fpm_m"] == FPM_M
    assert summary["candidates"] >= 100_000 and "departed" in summary["departed_rule"]
    ref = summary["reference"]
    assert ref["runs"] == REFERENCE_RUNS and summary["map_knn"] == "reference"
    assert ref["balanced_accuracy"] >= 0.90 and ref["covered"]
    assert ref["ci_low"] <= ref["p_poor"] <= ref["ci_high"] and abs(ref["p_poor"] - exact) < 0.02
    timing = summary["timing"]
    assert timing["flown"] == result.flights and timing["surrogate_s"] > 0 and timing["s_per_flight"] > 0
    for name in (SUMMARY_JSON, MODEL_JSON, HISTORY_CSV, CONVERGENCE_PNG, BOUNDARY_MAP_PNG, REGION_GOOD_JSON,
                 GOOD_DESIGN_PARQUET):
        assert (folder / RESULTS_DIR / name).stat().st_size > 0, name
    assert abs(summary["p_poor_expected"] - exact) <= 0.02
    from hfsim.studies.boundary.cli import summary_lines

    text = "\n".join(summary_lines(summary))
    assert f"P(FPI > 10 m or departed) = {result.p_poor:.4g}" in text and "balanced accuracy" in text
    assert f"{result.flights} flights in {result.rounds} rounds" in text and "s per flight" in text


def test_the_dataset_is_a_normal_dataset_with_its_rounds(linear_study):
    result, folder, _ = linear_study
    manifest = read_manifest(folder)
    assert manifest["kind"] == BOUNDARY_KIND and manifest["complete"]
    assert manifest["columns"] == STUDY_COLUMNS and manifest["runs_done"] == result.flights
    config = manifest["config"]["boundary"]
    for key in ("fpm_m", "budget", "batch", "learning", "candidates", "seed", "initial", "stop_u"):
        assert key in config, key
    assert set(manifest["config"]["factors"]) == set(FACTOR_NAMES)
    runs = _rows(folder)
    assert runs["run_id"].tolist() == list(range(result.flights))
    assert (runs["seed_spawn_key"] == runs["run_id"]).all() and (runs["seed_entropy"] == "1").all()
    assert (runs["round"][: result.initial] == 0).all()
    sizes = runs.groupby("round").size().tolist()
    assert sizes[0] == result.initial and all(n <= DEFAULT_BATCH for n in sizes[1:])
    assert len(sizes) == result.rounds
    history = _history(folder)
    assert history["flights"].tolist() == np.cumsum(sizes).tolist()
    status = run_hfsim("campaign", "status", folder)
    assert status.returncode == 0 and f"{result.flights}/" in status.stdout, status.stdout


@pytest.mark.slow  # tens of seconds (CI runs it; `-m "not slow"` skips it)
def test_four_branch_within_100_flights(tmp_path):
    """A rare, curved failure domain on two of six factors: P = 2.2228e-3. Measured: ~14 poor
    of 4000 reference points, so the balanced accuracy is on a larger independent sample."""
    exact = 2.2228e-3
    result = run_boundary(paper_flown_by(FOUR_BRANCH), tmp_path / "fb", InlineExecutor(), fpm_m=FPM_M, budget=100,
                          seed=1)
    assert result.flights <= 100
    assert abs(result.p_poor - exact) <= 0.02 and result.ci_low <= exact <= result.ci_high, (result.p_poor,
                                                                                           result.ci_low, result.ci_high)
    space = FactorSpace(analytic.table1_population())
    x = space.sample(200_000, np.random.default_rng(20_240_613))
    _, label = result.predict(x)
    assert balanced_accuracy(label == "good", _g(FOUR_BRANCH, x) >= 0) >= 0.90


# --- the same flights after a kill, and on any executor -----------------------------------------

SMALL = {"fpm_m": FPM_M, "budget": 42, "batch": 12, "candidates": 20_000, "seed": 4}


def _interrupt_after(monkeypatch, flights: int, how):
    real = analytic._AnalyticFlyer.fly
    count = {"n": 0}

    def fly(self, factors, seed):
        count["n"] += 1
        if count["n"] > flights:
            how()
        return real(self, factors, seed)

    monkeypatch.setattr(analytic._AnalyticFlyer, "fly", fly)


def _keyboard_interrupt():
    raise KeyboardInterrupt


@pytest.fixture(scope="module")
def small_study(tmp_path_factory):
    folder = tmp_path_factory.mktemp("small") / "study"
    return run_boundary(paper_flown_by(LINEAR), folder, InlineExecutor(), **SMALL), folder


@pytest.mark.slow
def test_an_interrupted_study_resumes_to_the_same_flights(tmp_path, monkeypatch, small_study):
    """Ctrl-C in the middle of round 1; the same call again flies only the rest, and gives the
    same rows, history, model and summary as a study never stopped."""
    whole, whole_dir = small_study
    with monkeypatch.context() as patch:
        _interrupt_after(patch, 24, _keyboard_interrupt)
        with pytest.raises(KeyboardInterrupt):
            run_boundary(paper_flown_by(LINEAR), tmp_path / "cut", InlineExecutor(), **SMALL)
    manifest = read_manifest(tmp_path / "cut")
    assert manifest["runs_done"] == 24 and not manifest["complete"]
    assert not (tmp_path / "cut" / RESULTS_DIR).exists()
    again = run_boundary(paper_flown_by(LINEAR), tmp_path / "cut", InlineExecutor(), **SMALL)
    sessions = read_manifest(tmp_path / "cut")["sessions"]
    assert [s["runs_flown"] for s in sessions] == [24, whole.flights - 24]
    assert again.history == whole.history and again.model_dict() == whole.model_dict()
    assert _rows(tmp_path / "cut").equals(_rows(whole_dir))
    assert _history(tmp_path / "cut").equals(_history(whole_dir))
    assert _summary(tmp_path / "cut") == _summary(whole_dir)
    # a finished study called again flies nothing and writes the same results
    run_boundary(paper_flown_by(LINEAR), tmp_path / "cut", InlineExecutor(), **SMALL)
    assert read_manifest(tmp_path / "cut")["sessions"] == sessions
    assert _summary(tmp_path / "cut") == _summary(whole_dir)


_KILLED = textwrap.dedent("""
    import os, signal, sys
    sys.path.insert(0, {tests!r})
    from hfsim.campaign import InlineExecutor
    from hfsim.studies.boundary import run_boundary
    from studies import analytic
    real = analytic._AnalyticFlyer.fly
    count = [0]
    def fly(self, factors, seed):
        count[0] += 1
        if count[0] > {kill_after}:
            os.kill(os.getpid(), signal.SIGKILL)
        return real(self, factors, seed)
    analytic._AnalyticFlyer.fly = fly
    paper = analytic.paper_flown_by(analytic.AnalyticFactory("linear", fpm_m={fpm}, beta=1.0))
    run_boundary(paper, {folder!r}, InlineExecutor(), fpm_m={fpm}, budget=42, batch=12, candidates=20_000, seed=4)
""")


@pytest.mark.slow
def test_a_killed_study_resumes_to_the_same_flights(tmp_path, small_study):
    """SIGKILL after two rounds and part of the third (no clean close); the same call resumes and
    gives what a study never killed gives."""
    whole, whole_dir = small_study
    script = _KILLED.format(tests=str(TESTS), kill_after=36, folder=str(tmp_path / "cut"), fpm=FPM_M)
    proc = subprocess.run([sys.executable, "-c", script], check=False, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert proc.returncode == -signal.SIGKILL, proc.stderr[-2000:]
    done = read_manifest(tmp_path / "cut")["runs_done"]
    assert done <= 36 and not (tmp_path / "cut" / RESULTS_DIR).exists()
    run_boundary(paper_flown_by(LINEAR), tmp_path / "cut", InlineExecutor(), **SMALL)
    flown = [s["runs_flown"] for s in read_manifest(tmp_path / "cut")["sessions"]]
    assert flown[-1] == whole.flights - done
    assert _rows(tmp_path / "cut").equals(_rows(whole_dir))
    assert _summary(tmp_path / "cut") == _summary(whole_dir)
    assert _model(tmp_path / "cut") == _model(whole_dir)


@pytest.mark.slow
def test_one_or_two_workers_give_the_same_rows_and_results(tmp_path, small_study):
    whole, whole_dir = small_study
    with LocalExecutor(2) as executor:
        two = run_boundary(paper_flown_by(LINEAR), tmp_path / "two", executor, **SMALL)
    assert _rows(tmp_path / "two").equals(_rows(whole_dir))
    assert two.history == whole.history
    assert _summary(tmp_path / "two") == _summary(whole_dir)
    assert _model(tmp_path / "two") == _model(whole_dir)


def test_a_resume_with_other_settings_is_refused(small_study):
    _, folder = small_study
    with pytest.raises(ConfigError, match="boundary.budget is 42 there, 50 here"):
        run_boundary("paper", folder, InlineExecutor(), **{**SMALL, "budget": 50})
    with pytest.raises(ConfigError, match="boundary.fpm_m"):
        run_boundary("paper", folder, InlineExecutor(), **{**SMALL, "fpm_m": 11.0})


# --- model.json, predict, the region ------------------------------------------------------------


def test_model_json_round_trip(small_study):
    """load_boundary rebuilds the surrogate from model.json and the dataset: the same result,
    the same predictions bit for bit."""
    result, folder = small_study
    loaded = load_boundary(folder)
    assert loaded.history == result.history and loaded.to_dict() == result.to_dict()
    assert result.model_dict() == _model(folder)

    def without_lml(model):  # a rebuilt model does not refit: its log marginal likelihood is unknown
        return {k: ({**v, "log_marginal_likelihood": None} if k.endswith("_model") and v else v) for k, v in model.items()}

    assert without_lml(loaded.model_dict()) == without_lml(result.model_dict())
    x = result.surrogate.space.sample(1000, np.random.default_rng(8))
    p_a, label_a = result.predict(x)
    p_b, label_b = loaded.predict(x)
    assert np.array_equal(p_a, p_b) and np.array_equal(label_a, label_b)
    assert _model(folder)["training_run_ids"] == list(range(result.flights))


def _points(tmp_path, result, n: int = 200) -> tuple[Path, pd.DataFrame]:
    x = result.surrogate.space.sample(n, np.random.default_rng(12))
    frame = pd.DataFrame(x, columns=list(FACTOR_NAMES))
    frame.insert(0, "point", np.arange(n)[::-1])  # an id column the output keeps, in input order
    path = tmp_path / "points.csv"
    frame.to_csv(path, index=False)
    return path, frame


@pytest.mark.slow
def test_predict_through_the_cli_equals_the_python_function(tmp_path, small_study, monkeypatch):
    """The CLI's predictions equal the Python function's bit for bit, from a process with
    another BLAS thread count (a Dask LocalCluster leaves OPENBLAS_NUM_THREADS=1 in the
    environment of the process that started it, so every later subprocess had one thread; with
    BLAS in the GP, 5 % of P(good) then differed at 1e-9)."""
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "1")
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    result, folder = small_study
    path, frame = _points(tmp_path, result)
    points = read_points(path)
    expected = predict_points(folder, points)
    assert list(expected.columns) == [*points.columns, "p_good", "label"]
    assert expected["point"].tolist() == frame["point"].tolist()
    p, label = result.predict(points[list(FACTOR_NAMES)].to_numpy(float))
    assert np.array_equal(expected["p_good"].to_numpy(), p) and expected["label"].tolist() == list(label)
    assert set(expected["label"]) == {"good", "poor"}
    proc = run_hfsim("boundary", "predict", folder, path, "--out", tmp_path / "pred.parquet")
    assert proc.returncode == 0, proc.stderr
    assert "200 points" in proc.stdout
    pred = pd.read_parquet(tmp_path / "pred.parquet")
    pd.testing.assert_frame_equal(pred, expected, check_exact=True)
    proc = run_hfsim("boundary", "predict", folder, path, "--out", tmp_path / "pred.csv")
    assert proc.returncode == 0, proc.stderr
    as_csv = pd.read_csv(tmp_path / "pred.csv")
    pd.testing.assert_frame_equal(as_csv, expected, check_exact=True)


def test_the_good_region_samples_and_validates_by_rejection(small_study):
    """region_good.json: a region file whose predictor (no study code) gives the surrogate's
    P(good) bit for bit; hfsim.analysis samples and validates it by rejection today."""
    from hfsim.analysis import sample_region, validate_region
    from hfsim.design import read_design_file

    result, folder = small_study
    region = read_good_region(folder / RESULTS_DIR / REGION_GOOD_JSON)
    assert region.predictor.level == 0.9 and region.fpm_m == FPM_M and region.method == "boundary-surrogate"
    assert "P(good) >= 0.9 under the boundary surrogate of 42 flights" in region.restrictions()
    x = result.surrogate.space.sample(5000, np.random.default_rng(2))
    assert np.array_equal(region.predictor.probability_good(x), result.predict(x)[0])
    assert np.array_equal(region.contains(x), result.contains(x))
    assert 0 < region.stats["mass"] < 1 and region.stats["density"] >= 0.9
    draws = sample_region(region, analytic.table1_population(), 300, 5)
    assert len(draws) == 300 and result.contains(draws.to_numpy(float)).all()
    runs = draws.assign(run_id=np.arange(300), fpi_m=FPM_M - _g(LINEAR, draws.to_numpy(float)), status="ok")
    validation = validate_region(region, runs)
    assert validation.runs == 300 and validation.good_ratio >= 0.95  # the boundary of g is learned exactly
    assert validation.row()["restrictions"] == region.restrictions()
    design = read_design_file(folder / RESULTS_DIR / GOOD_DESIGN_PARQUET)
    assert design.shape == (GOOD_DESIGN_RUNS, 6) and result.contains(design).all()
    data = json.loads((folder / RESULTS_DIR / REGION_GOOD_JSON).read_text())
    assert data["format"] == "hfsim-region" and data["surrogate"]["format"] == "hfsim-gp-predictor"
    from hfsim.analysis import read_region

    plain = read_region(folder / RESULTS_DIR / REGION_GOOD_JSON)  # what hfsim validate --region reads
    assert np.array_equal(plain.contains(x), result.contains(x))


def test_the_good_region_has_a_held_out_density_on_the_reference(linear_study):
    _, folder, _ = linear_study
    region = read_good_region(folder / RESULTS_DIR / REGION_GOOD_JSON)
    held = region.held_out
    assert held["n_inside"] > 0.5 * REFERENCE_RUNS and held["density"] >= 0.97
    assert held["ci_low"] <= held["density"] <= held["ci_high"]


# --- the command line ---------------------------------------------------------------------------


@pytest.mark.parametrize("args, fragments", [
    (["--budget", "10"], ["--budget must be >= the initial design (18 flights); got 10"]),
    (["--budget", "20", "--initial", "30"], ["--budget must be >= the initial design (30 flights); got 20"]),
    (["--fpm", "0"], ["--fpm", "must be a finite number > 0 [m]", "'0'"]),
    (["--fpm", "-5"], ["--fpm", "must be a finite number > 0 [m]"]),
    (["--batch", "0"], ["--batch", "must be an integer >= 1"]),
    (["--learning", "EF"], ["unknown learning function 'EF'; did you mean 'EFF'?"]),
    (["--map-factors", "dwell_time_s,dwel_time_s"], ["--map-factors", "'dwel_time_s'; did you mean 'dwell_time_s'?"]),
    (["--reference", "no-such-folder"], ["dataset folder 'no-such-folder' does not exist"]),
])
@pytest.mark.slow
def test_run_errors_are_one_line_before_any_flight(tmp_path, args, fragments):
    base = {"--fpm": "20", "--budget": "100", "--out": str(tmp_path / "out")}
    for flag, value in zip(args[::2], args[1::2]):
        base[flag] = value
    proc = run_hfsim("boundary", "run", "paper", *[x for kv in base.items() for x in kv], cwd=tmp_path)
    assert_one_line_error(proc, *fragments)
    assert not (tmp_path / "out").exists(), "nothing is written before the arguments are checked"


@pytest.mark.slow
def test_a_reference_that_is_not_monte_carlo_is_refused(tmp_path, small_study):
    _, folder = small_study
    proc = run_hfsim("boundary", "run", "--fpm", "20", "--budget", "100", "--out", tmp_path / "out",
                     "--reference", folder)
    assert_one_line_error(proc, "--reference", "must be a Monte Carlo campaign", "got 'a boundary dataset'")
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_predict_errors_are_one_line(tmp_path, small_study):
    result, folder = small_study
    path, frame = _points(tmp_path, result, n=5)
    frame.drop(columns="reaction_time_s").to_csv(tmp_path / "missing.csv", index=False)
    frame.rename(columns={"dwell_time_s": "dwell_time"}).to_parquet(tmp_path / "misspelt.parquet")
    outside = frame.copy()
    outside.loc[3, "reaction_time_s"] = 0.01  # below the shifted Rayleigh's 0.05 s
    outside.to_csv(tmp_path / "outside.csv", index=False)
    (tmp_path / "campaign").mkdir()
    cases = [
        ((folder, tmp_path / "missing.csv"), ["POINTS 'missing.csv' must have a column 'reaction_time_s'"]),
        ((folder, tmp_path / "misspelt.parquet"), ["must have a column 'dwell_time_s' (is 'dwell_time' a misspelling?)"]),
        ((folder, tmp_path / "outside.csv"), ["POINTS 'outside.csv', row 3, column reaction_time_s must be inside",
                                              "the population's support [0.05, inf]; got 0.01"]),
        ((folder, tmp_path / "nowhere.csv"), ["POINTS", "nowhere.csv' does not exist"]),
        ((tmp_path / "campaign", path), ["is not an hfsim dataset: it has no manifest.json"]),
        ((tmp_path / "nowhere", path), ["dataset folder", "nowhere' does not exist"]),
    ]
    for (where, points), fragments in cases:
        proc = run_hfsim("boundary", "predict", where, points, "--out", tmp_path / "pred.csv")
        assert_one_line_error(proc, *fragments)
    proc = run_hfsim("boundary", "predict", folder, path, "--out", tmp_path / "pred.txt")
    assert_one_line_error(proc, "--out must be a .parquet or .csv file")
    assert not (tmp_path / "pred.csv").exists()


@pytest.mark.slow
def test_predict_refuses_a_dataset_that_is_not_a_boundary_study(tmp_path, linear_study):
    _, _, reference = linear_study
    path = tmp_path / "p.csv"
    pd.DataFrame([analytic.table1_population()["dwell_time_s"].ppf(np.array([0.5]))] * 0).to_csv(path)
    proc = run_hfsim("boundary", "predict", reference, tmp_path / "p.csv", "--out", tmp_path / "pred.csv")
    assert_one_line_error(proc, "must be a boundary study's folder (hfsim boundary run --out DIR)",
                          "got 'a campaign dataset'")


def test_an_unfinished_study_is_named_as_such(tmp_path, monkeypatch):
    with monkeypatch.context() as patch:
        _interrupt_after(patch, 10, _keyboard_interrupt)
        with pytest.raises(KeyboardInterrupt):
            run_boundary(paper_flown_by(LINEAR), tmp_path / "cut", InlineExecutor(), **SMALL)
    from hfsim.errors import DatasetError

    with pytest.raises(DatasetError, match="has no boundary/model.json: its boundary study has not finished"):
        load_boundary(tmp_path / "cut")


def test_help_states_the_library_defaults_and_loads_nothing_heavy():
    """The help's defaults are the settings' (one dataclass, hfsim.studies.core), which the library uses."""
    for verb in ((), ("run",), ("predict",)):
        proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "hfsim", "boundary", *verb, "--help"],
                              check=False, capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0, proc.stderr[-2000:]
        loaded = {line.rsplit("|", 1)[1].strip().split(".")[0] for line in proc.stderr.splitlines()
                  if line.startswith("import time:")}
        assert not loaded & {"numpy", "scipy", "pandas", "pyarrow", "matplotlib", "sklearn", "jsbsim"}, verb
    text = " ".join(run_hfsim("boundary", "run", "--help").stdout.split())
    for fragment in ("DIR/boundary/summary.json", "model.json", "region_good.json", "default 8", "default 100000",
                     "departed flight is poor"):
        assert fragment in text, fragment


def test_the_package_exports_what_it_lists():
    import hfsim.studies.boundary as boundary

    assert sorted(boundary.__all__) == sorted(boundary._WHERE)
    assert all(callable(getattr(boundary, name)) or isinstance(getattr(boundary, name), (str, tuple))
               for name in boundary.__all__)


@pytest.mark.jsbsim
@pytest.mark.slow
def test_fly_from_replays_a_run_of_a_boundary_dataset(tmp_path):
    """``hfsim boundary run`` of six real flights (the initial design only); ``hfsim fly --from``
    flies one of them again to the same FPI, and ``hfsim boundary predict`` reads the study."""
    out = tmp_path / "b"
    proc = run_hfsim("boundary", "run", "paper", "--fpm", "30", "--budget", "6", "--initial", "6", "--candidates",
                     "2000", "--seed", "11", "--workers", "1", "--quiet", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "6 flights in 1 rounds" in proc.stdout and "stopped: budget spent" in proc.stdout, proc.stdout
    assert read_manifest(out)["kind"] == BOUNDARY_KIND and (out / RESULTS_DIR / SUMMARY_JSON).is_file()
    proc = run_hfsim("fly", "--from", out, "--run-id", 3, "--out", tmp_path / "replay")
    assert proc.returncode == 0, proc.stderr
    assert "identical" in proc.stdout
    runs = read_runs(out).to_pandas()
    runs[list(FACTOR_NAMES)].to_csv(tmp_path / "flown.csv", index=False)
    proc = run_hfsim("boundary", "predict", out, tmp_path / "flown.csv", "--out", tmp_path / "pred.csv")
    assert proc.returncode == 0, proc.stderr
    assert len(pd.read_csv(tmp_path / "pred.csv")) == 6
