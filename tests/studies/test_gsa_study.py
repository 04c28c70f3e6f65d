"""``hfsim gsa``: Sobol' and Morris designs flown as datasets through the real campaign machinery,
and given-data indices of existing datasets (hfsim.studies.gsa.study and .cli).

Known answers: the Ishigami function (a = 7, b = 0.1) flown as a fake flight (no JSBSim) through
run_sobol, fly_tasks and a real dataset, whose analytic S1 and ST lie inside their intervals;
the planted box model of hfsim.analysis.synthetic, whose top factor (the pitch observation error)
from-data ranks first. Also: one and two workers give the same indices.csv, a killed study
resumes and flies only the missing rows, the one-line errors, and ``--help`` loads nothing heavy.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from cli_helpers import assert_one_line_error, run_hfsim
from hfsim.analysis.synthetic import write_synthetic_dataset
from hfsim.campaign import InlineExecutor, LocalExecutor, load_campaign
from hfsim.campaign.worker import flyer_path
from hfsim.dataset import read_manifest, read_runs
from hfsim.errors import ConfigError
from hfsim.factors import FACTOR_NAMES
from hfsim.studies.gsa import (
    FROM_DATA_METHODS,
    INDICES_COLUMNS,
    MORRIS_MIN_TRAJECTORIES,
    SOBOL_MIN_N,
    make_design,
    run_morris,
    run_sobol,
    write_gsa,
)
from hfsim.studies.gsa.study import indices_from_data

A, B = 7.0, 0.1
X1, X2, X3 = "altitude_observation_error_m", "elevator_motor_error_deg", "altitude_threshold_m"
"""The Ishigami variables: x1 and x2 are the altitude observation error and the elevator motor
error, uniform on [-pi, pi]; x3 is the altitude perception threshold minus pi, the threshold uniform on
[0, 2 pi] (a threshold cannot be negative: the campaign config checks each factor's domain)."""
HEAVY = ("scipy", "pandas", "pyarrow", "matplotlib", "sklearn", "jsbsim", "dask", "distributed", "SALib")


@dataclass(frozen=True)
class IshigamiFactory:
    """A picklable flyer factory whose flight's FPI is the Ishigami function of three factors."""

    a: float = A
    b: float = B

    def __call__(self, scenario, aircraft, pilot, **_):
        return _IshigamiFlyer(self.a, self.b)


class _IshigamiFlyer:
    def __init__(self, a: float, b: float):
        self.a, self.b = a, b

    def fly(self, factors, seed):
        x1, x2, x3 = factors[X1], factors[X2], factors[X3] - math.pi
        y = math.sin(x1) + self.a * math.sin(x2) ** 2 + self.b * x3**4 * math.sin(x1)
        return SimpleNamespace(status="ok", fpi_m=y, reason=None, n_actions=1, n_readings=1, flight_time_s=1.0,
                               max_abs_altitude_error_m=abs(y), nz_min_g=1.0, nz_max_g=1.0, trajectory={})


FACTORY = IshigamiFactory()
FLYER = "studies.test_gsa_study:FACTORY"
"""The Ishigami fake flight, by import path (a config's ``flyer``)."""


@dataclass(frozen=True)
class LinearFactory:
    """A picklable flyer factory: FPI = c1 x1 + c2 x2 [m] (x3 inert)."""

    c1: float
    c2: float

    def __call__(self, scenario, aircraft, pilot, **_):
        return _LinearFlyer(self.c1, self.c2)


class _LinearFlyer(_IshigamiFlyer):
    def fly(self, factors, seed):
        out = super().fly(factors, seed)
        out.fpi_m = self.a * factors[X1] + self.b * factors[X2]
        return out


def ishigami_config(seed: int = 1, flyer: str = FLYER):
    """The Ishigami population (x1, x2, x3 uniform, the others constant), flown by `flyer`."""
    uniform = {"distribution": "uniform", "low": -math.pi, "high": math.pi}
    return load_campaign("paper").replace(name="ishigami", seed=seed, flyer=flyer, factors={
        X1: uniform, X2: uniform, X3: {"distribution": "uniform", "low": 0.0, "high": 2 * math.pi},
        "dwell_time_s": {"distribution": "constant", "value": 0.5},
        "pitch_observation_error_rad": {"distribution": "constant", "value": 0.02},
        "reaction_time_s": {"distribution": "constant", "value": 0.3},
    })


def ishigami_truth():
    """Analytic S1 and ST (Sobol' & Levitan 1999; Saltelli et al. 2008, section 4.7)."""
    v = A**2 / 8 + B * math.pi**4 / 5 + B**2 * math.pi**8 / 18 + 0.5
    v1 = 0.5 * (1 + B * math.pi**4 / 5) ** 2
    v2 = A**2 / 8
    v13 = B**2 * math.pi**8 * (1 / 18 - 1 / 50)
    return {"S1": {X1: v1 / v, X2: v2 / v, X3: 0.0}, "ST": {X1: (v1 + v13) / v, X2: v2 / v, X3: v13 / v}}


N = 512  # 2560 fake flights: about 3 s inline


@pytest.fixture(scope="module")
def sobol_study(tmp_path_factory):
    """The Ishigami Sobol' study flown once, inline, into a real dataset."""
    folder = tmp_path_factory.mktemp("gsa") / "sobol"
    result = run_sobol(ishigami_config(), folder, InlineExecutor(), n=N)
    paths = write_gsa(result, folder)
    return folder, result, paths


class StopAfter:
    """A progress display that stops the study (as Ctrl-C does) after `runs` flights."""

    def __init__(self, runs: int):
        self.left = runs

    def advance(self, runs, counts=None):
        pass

    def update(self, outcome):
        self.left -= 1
        if self.left <= 0:
            raise KeyboardInterrupt


# --- Sobol' through the campaign machinery ----------------------------------------------------


def test_ishigami_sobol_indices_inside_their_intervals(sobol_study):
    _, result, paths = sobol_study
    truth = ishigami_truth()
    frame = result.to_frame()
    assert list(frame.columns) == INDICES_COLUMNS
    assert set(result.factors) == {X1, X2, X3}
    for index in ("S1", "ST"):
        for name, value in truth[index].items():
            row = frame[(frame["factor"] == name) & (frame["index"] == index)].iloc[0]
            assert row.conf_low <= value <= row.conf_high, (index, name, row.to_dict(), value)
            assert row.conf_high - row.conf_low < 0.3, row.to_dict()  # not a vacuous interval
    assert result.top(2) == (X1, X2)  # ST: x1 0.558, x2 0.442, x3 0.244
    assert (result.n_runs, result.n_ok, result.n_departed, result.n_failed) == (N * 5, N * 5, 0, 0)
    assert pd.read_csv(paths["csv"]).equals(frame)
    assert json.loads(paths["json"].read_text())["method"] == "sobol"
    assert paths["figure"].stat().st_size > 0


def test_the_design_is_a_dataset_of_kind_gsa_in_design_row_order(sobol_study):
    folder, _, _ = sobol_study
    manifest = read_manifest(folder)
    assert manifest["kind"] == "gsa" and manifest["complete"] and manifest["runs_total"] == N * 5
    assert manifest["config"]["gsa"] == {"method": "sobol", "name": "ishigami", "scenario": "paper",
                                         "aircraft": "f16", "n": N, "second_order": False, "seed": 1,
                                         "runs": N * 5}
    assert manifest["columns"] == {"design_row": "int64", "design_block": "int64"}
    runs = read_runs(folder).to_pandas().sort_values("run_id").reset_index(drop=True)
    design = make_design(ishigami_config(), "sobol", n=N)
    assert (runs["design_row"] == runs["run_id"]).all()
    assert (runs["design_block"] == runs["run_id"] // 5).all()
    assert (runs["seed_spawn_key"] == runs["run_id"]).all()
    assert np.array_equal(runs[list(FACTOR_NAMES)].to_numpy(), design.factors)


@pytest.mark.slow
def test_one_and_two_workers_give_the_same_indices_csv(tmp_path):
    csv = {}
    for workers in (1, 2):
        executor = InlineExecutor() if workers == 1 else LocalExecutor(2)
        with executor:
            result = run_sobol(ishigami_config(), tmp_path / str(workers), executor, n=128)
        csv[workers] = write_gsa(result, tmp_path / str(workers))["csv"].read_bytes()
        assert read_manifest(tmp_path / str(workers))["sessions"][0]["workers"] == workers
    assert csv[1] == csv[2]


def test_a_killed_study_resumes_flying_only_the_missing_rows(sobol_study, tmp_path):
    _, _, paths = sobol_study
    folder = tmp_path / "killed"
    with pytest.raises(KeyboardInterrupt):
        run_sobol(ishigami_config(), folder, InlineExecutor(), n=N, progress=StopAfter(900))
    assert read_manifest(folder)["runs_done"] == 900
    result = run_sobol(ishigami_config(), folder, InlineExecutor(), n=N)
    sessions = read_manifest(folder)["sessions"]
    assert [s["runs_flown"] for s in sessions] == [900, N * 5 - 900]
    assert [s["ended"] for s in sessions] == ["interrupted", "ok"]
    assert write_gsa(result, folder)["csv"].read_bytes() == paths["csv"].read_bytes()
    again = run_sobol(ishigami_config(), folder, InlineExecutor(), n=N)  # complete: flies none
    assert len(read_manifest(folder)["sessions"]) == 2
    assert again.to_frame().equals(result.to_frame())


def test_a_resume_with_another_n_is_refused(sobol_study):
    folder, _, _ = sobol_study
    with pytest.raises(ConfigError, match=r"holds a gsa with another config \(gsa.n is 512 there, 1024 here"):
        run_sobol(ishigami_config(), folder, InlineExecutor(), n=1024)
    with pytest.raises(ConfigError, match=r"gsa.method is 'sobol' there, 'morris' here"):
        run_morris(ishigami_config(), folder, InlineExecutor(), trajectories=10)


def test_morris_through_the_machinery(tmp_path):
    """FPI = c1 x1 + c2 x2 (x3 inert): a Morris step is half the population in probability, pi in
    x, so every elementary effect per unit probability of x_i is c_i pi / 0.5 = 2 pi c_i [m]."""
    factory = LinearFactory(1.0, -0.5)
    result = run_morris(ishigami_config(flyer=flyer_path(factory)), tmp_path / "m", InlineExecutor(), trajectories=12)
    frame = result.to_frame()
    assert set(frame["index"]) == {"mu_star", "sigma", "mu"}
    manifest = read_manifest(tmp_path / "m")
    assert manifest["runs_total"] == 12 * 4 and manifest["config"]["gsa"]["trajectories"] == 12
    for name, c in ((X1, 1.0), (X2, -0.5), (X3, 0.0)):
        assert result.values("mu_star")[name] == pytest.approx(2 * math.pi * abs(c), abs=1e-9)
        assert result.values("mu")[name] == pytest.approx(2 * math.pi * c, abs=1e-9)
        assert result.values("sigma")[name] == pytest.approx(0.0, abs=1e-9)
    assert (frame["conf_low"] <= frame["value"]).all() and (frame["value"] <= frame["conf_high"]).all()


@pytest.mark.slow
def test_from_data_refuses_a_design_and_names_its_verb(sobol_study, tmp_path):
    folder, _, _ = sobol_study
    with pytest.raises(ConfigError, match="not a random sample of the population") as info:
        indices_from_data(folder, "hdmr", seed=0)
    assert f"hfsim gsa sobol CONFIG --n {N} --seed 1 --out {folder}" in str(info.value)
    run_morris(ishigami_config(), tmp_path / "m", InlineExecutor(), trajectories=10)
    proc = run_hfsim("gsa", "from-data", tmp_path / "m", "--out", tmp_path / "res")
    assert_one_line_error(proc, "is a Morris design", "not a random sample of the population",
                          "hfsim gsa morris CONFIG --trajectories 10 --seed 1")
    assert not (tmp_path / "res").exists()


# --- the verbs ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def planted(tmp_path_factory):
    return write_synthetic_dataset(tmp_path_factory.mktemp("planted") / "ds", 600, seed=3)


@pytest.mark.slow
def test_from_data_verb_ranks_the_planted_top_factor_first(planted, tmp_path):
    out = tmp_path / "res"
    before = sorted(p.name for p in planted.rglob("*"))
    proc = run_hfsim("gsa", "from-data", planted, "--out", out, "--workers", "1", "--quiet")
    assert proc.returncode == 0, proc.stderr
    frame = pd.read_csv(out / "indices.csv")
    assert list(frame.columns) == INDICES_COLUMNS and set(frame["index"]) == {"S1", "ST", "S2"}
    result = json.loads((out / "indices.json").read_text())
    assert (result["method"], result["departed"]) == ("hdmr", "rank")  # the verb's defaults
    assert result["ranked_factors"][0] == "pitch_observation_error_rad"
    lines = proc.stdout.splitlines()
    assert lines[0].startswith(f"hdmr indices of the FPI ({planted}): 600 runs used"), proc.stdout
    assert lines[1] == "top factors by ST, 95 % interval:"
    assert lines[2].startswith("  1  pitch observation error e_theta      ST 0."), proc.stdout
    assert len([line for line in lines if line.startswith("  ")]) == 3
    assert lines[-1] == f"wrote {out / 'indices.csv'}, {out / 'indices.json'}, {out / 'indices.png'}"
    assert sorted(p.name for p in planted.rglob("*")) == before  # the dataset is only read


@pytest.mark.parametrize("method", ["pawn", "rbd-fast"])  # delta (6 s) is tested on planted data in test_gsa
def test_indices_from_data_ranks_the_planted_top_factor_first(planted, method):
    result = indices_from_data(planted, method, seed=0)
    assert result.method == method and result.n_runs == 600
    assert result.top(1) == ("pitch_observation_error_rad",)


@pytest.mark.parametrize("args, fragments", [
    (("sobol", "paper", "--n", "100"), ("argument --n: must be a power of two", "e.g. 64 or 128; got 100")),
    (("sobol", "paper", "--n", "32"), ("argument --n: must be an integer >= 64; got 32",)),
    (("sobol", "papr", "--n", "64"), ("unknown campaign 'papr'; did you mean 'paper'?",)),
    (("sobol", "paper", "--n", "64", "--departed", "cpa"), ("unknown departed rule 'cpa'; did you mean 'cap'?",)),
    (("morris", "paper", "--trajectories", "5"), ("argument --trajectories: must be an integer >= 10; got 5",)),
    (("morris", "paper", "--trajectories", "10", "--levels", "3"), ("levels must be an even integer",)),
])
@pytest.mark.slow
def test_flight_verbs_refuse_before_any_flight(tmp_path, args, fragments):
    out = tmp_path / "out"
    proc = run_hfsim("gsa", *args, "--out", out, "--workers", "1")
    assert_one_line_error(proc, *fragments)
    assert not (out / "manifest.json").exists()


@pytest.mark.slow
def test_from_data_one_line_errors(planted, tmp_path):
    out = tmp_path / "res"
    assert_one_line_error(run_hfsim("gsa", "from-data", planted, "--method", "delt", "--out", out),
                          "unknown method 'delt'; did you mean 'delta'?")
    assert_one_line_error(run_hfsim("gsa", "from-data", planted, "--method", "sobol", "--out", out),
                          "--method sobol is not a given-data method", "hfsim gsa sobol CONFIG")
    small = write_synthetic_dataset(tmp_path / "small", 50, seed=1)
    assert_one_line_error(run_hfsim("gsa", "from-data", small, "--method", "pawn", "--out", out),
                          "usable runs for pawn must be at least 100; got 50")
    assert_one_line_error(run_hfsim("gsa", "from-data", tmp_path / "nowhere", "--out", out), "does not exist")
    assert not out.exists()


def test_sobol_verb_with_fake_flights(tmp_path, monkeypatch, capsys):
    """The verb's own path (config file, checks, fly, analyse, print, write), on fake flights."""
    import hfsim.studies.gsa.cli as gsa_cli
    from hfsim.cli import main

    toml = tmp_path / "ishigami.toml"
    toml.write_text(ishigami_config().to_toml())
    monkeypatch.setattr(gsa_cli, "executor_from_args", lambda args: InlineExecutor())
    out = tmp_path / "out"
    assert main(["gsa", "sobol", str(toml), "--n", "64", "--out", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out.splitlines()
    assert text[0].startswith("sobol indices of the FPI ('ishigami', 320 flights in"), text
    assert text[1] == "top factors by ST, 95 % interval:"
    assert text[2].startswith("  1  altitude observation error e_h") and " ST 0." in text[2]
    assert text[-1].startswith(f"wrote {out / 'indices.csv'}")
    assert read_manifest(out)["kind"] == "gsa" and (out / "indices.png").exists()


@pytest.mark.parametrize("verb", (("gsa",), ("gsa", "sobol"), ("gsa", "morris"), ("gsa", "from-data")))
def test_help_loads_no_heavy_package(verb):
    args = [sys.executable, "-X", "importtime", "-m", "hfsim", *verb, "--help"]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-2000:]
    loaded = {line.rsplit("|", 1)[1].strip().split(".")[0] for line in proc.stderr.splitlines()
              if line.startswith("import time:")}
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


def test_help_states_the_library_limits():
    """One definition (hfsim.studies.gsa.settings) serves the help and the library."""
    from hfsim.studies.gsa import indices, settings

    assert indices.FROM_DATA_METHODS is settings.FROM_DATA_METHODS is FROM_DATA_METHODS
    text = " ".join(run_hfsim("gsa", "sobol", "--help").stdout.split())
    assert f"a power of two >= {SOBOL_MIN_N}" in text
    text = " ".join(run_hfsim("gsa", "morris", "--help").stdout.split())
    assert f">= {MORRIS_MIN_TRAJECTORIES}" in text


# --- real JSBSim ----------------------------------------------------------------------------------


@pytest.mark.jsbsim
@pytest.mark.slow
def test_morris_on_the_paper_campaign(tmp_path):
    """70 real flights (10 trajectories of the Table 1 population) on two workers."""
    out = tmp_path / "morris"
    proc = run_hfsim("gsa", "morris", "paper", "--trajectories", "10", "--out", out, "--workers", "2", "--quiet")
    assert proc.returncode == 0, proc.stderr
    frame = pd.read_csv(out / "indices.csv")
    assert set(frame["factor"]) == set(FACTOR_NAMES)
    assert len(frame[frame["index"] == "mu_star"]) == 6
    assert read_manifest(out)["runs_done"] == 70
    print(proc.stdout)
