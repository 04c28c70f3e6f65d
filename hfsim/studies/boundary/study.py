"""The boundary study as a dataset: what ``hfsim boundary run`` and ``hfsim boundary predict`` call.

:func:`run_boundary` learns the boundary {FPI = FPM} of a campaign config's population (Table 1
for ``paper``) with at most `budget` flights, by active learning (:func:`~.active.learn_boundary`:
AK-MCS in batches), and writes what it learned next to its flights.

The dataset. Every flight is a run of one normal dataset in `out_dir` (kind ``boundary``): run k
is the k-th point the study asked for, with seed ``SeedSequence(seed, spawn_key=(k,))`` and the
study column ``round`` (0: the initial Latin hypercube; r: the r-th batch). The manifest pins
what shapes the flights: the population, the flight (scenario, aircraft, pilot), FPM,
budget, batch, initial design, learning function, candidate pool, stop rule and seed. The study
draws its own random numbers from ``SeedSequence(seed, spawn_key=(0, 0, stream, ...))``, never
a run's seed. A study killed part way resumes by calling the same function again: the study is
deterministic given its flights, so it asks for the same batches, which the dataset answers, and
only the missing runs are flown; every run replays with ``hfsim fly --from DIR --run-id K``, and
``hfsim campaign status DIR`` and ``hfsim analyze DIR`` read the dataset like any other. The
flights keep no trajectories (a study is read through its FPIs; ``hfsim fly --from`` flies any
run again with its trajectory).

Departed and failed flights. A departed flight (it left the flight envelope, FPI NaN) is poor,
the worst outcome: the surrogate models departures with a classifier of their own and predicts
poor where either model says so. A failed run (a program error, rare) is no answer: it is left
out of the fits and counted (``n_failed``), never counted as good.

Outputs in ``out_dir/boundary/`` (:func:`write_boundary`):

* ``summary.json``: P(poor) from the surrogate on the candidate pool (1e5 population points by
  default) with its 95 % interval (``ci_low``, ``ci_high``: the shares of the pool surely and
  possibly poor at 1.96 standard deviations of the surrogate, widened by the pool's binomial
  error), flights, rounds, FPM, why it stopped, the good region's mass, the timing of the
  surrogate and of the flights, and with a reference dataset its P(poor), interval and the
  surrogate's balanced accuracy on it;
* ``model.json``: the surrogate as its training rows' run ids, kernel, hyperparameters and target
  transform (no pickle); :func:`load_boundary` rebuilds it from the dataset;
* ``history.csv``: one row per round (flights, P(poor), interval, min U, fit and selection times);
* ``convergence.png``: P(poor) and its interval against flights;
* ``boundary_map.png``: the learned P(good) on two factors beside the k-NN map of a Monte Carlo
  reference (``reference``) or, without one, of the study's own flights;
* ``region_good.json``: the good region {P(good) >= 0.9} (:mod:`.region`), and
  ``good_design.parquet``: 300 pilots of the population drawn inside it, a design file that
  ``hfsim campaign run`` flies (``design = "file"``) to validate it.

:func:`predict_points` gives P(good) and the label of any factor values from a finished study.
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ...analysis.intervals import wilson_interval
from ...analysis.knn_boundary import knn_map
from ...analysis.labels import label_runs
from ...campaign.config import as_campaign, check_names
from ...dataset import Dataset, dataset_error, load_dataset, read_manifest
from ...errors import DatasetError, HfsimError, must_be, unknown_name
from ...factors import FACTOR_NAMES, parse_distribution
from ...files import (
    MODEL_JSON,
    SUMMARY_JSON,
    factor_columns,
    json_safe,
    read_table,
    write_failed,
    write_json_atomic,
    write_parquet_atomic,
)
from ...plots import save
from ..core import flag_of
from ..flights import open_study, study_config, study_dataset_spec
from ..transform import FactorSpace
from .active import (
    BoundaryResult,
    RoundRecord,
    balanced_accuracy,
    check_arguments,
    default_initial,
    learn_boundary,
    rebuild_surrogate,
    sample_good_region,
)
from .maps import boundary_map
from .plots import plot_boundary_map, plot_convergence
from .region import GOOD_LEVEL, good_region
from .settings import (
    BoundarySettings,
    DEFAULT_BATCH,
    DEFAULT_CANDIDATES,
    GOOD_DESIGN_RUNS,
)

__all__ = [
    "BOUNDARY_KIND",
    "BOUNDARY_MAP_PNG",
    "CONVERGENCE_PNG",
    "DEFAULT_BATCH",
    "DEFAULT_CANDIDATES",
    "GOOD_DESIGN_PARQUET",
    "HISTORY_CSV",
    "REGION_GOOD_JSON",
    "RESULTS_DIR",
    "STUDY_COLUMNS",
    "BoundaryStudy",
    "boundary_study",
    "load_boundary",
    "predict_points",
    "read_points",
    "run_boundary",
    "write_boundary",
]

log = logging.getLogger(__name__)

BOUNDARY_KIND = "boundary"
"""The manifest kind of a boundary study's dataset."""
RESULTS_DIR = "boundary"
"""The study's results go in ``out_dir/boundary/``."""
HISTORY_CSV = "history.csv"
CONVERGENCE_PNG = "convergence.png"
BOUNDARY_MAP_PNG = "boundary_map.png"
REGION_GOOD_JSON = "region_good.json"
GOOD_DESIGN_PARQUET = "good_design.parquet"
STUDY_COLUMNS = {"round": "int64"}
METHOD = "AK-MCS in batches"
"""Pilots in ``good_design.parquet`` (a validation campaign's default size)."""
MAP_FACTORS = ("pitch_observation_error_rad", "elevator_motor_error_deg")
"""The default pair of the boundary map: the two biases whose diagonal band is the paper's good
region (or the first two random factors where they are not both random)."""
MAP_GRID_POINTS = 60
MONTE_CARLO_DESIGNS = ("mc", "lhs", "sobol")
STUDY_SPAWN_KEY = (0, 0)
"""The study's streams are ``SeedSequence(seed, spawn_key=(0, 0, stream, ...))``: three words
or more, never a run's ``(k,)``."""
_REGION_KEY = (0, 1)
_DESIGN_KEY = (0, 2)
_KNN_SEED = 0
DEPARTED_RULE = ("a departed flight (it left the flight envelope, FPI NaN) is poor, the worst outcome; a "
                 "classifier of departures predicts poor where a departure is more likely than not")
FAILED_RULE = "a failed run (a program error) is left out of the fits and counted, never counted as good"


def _reference_labels(reference, config, fpm_m: float):
    """The labels of a Monte Carlo dataset of the study's population at `fpm_m` (None for None)."""
    if reference is None:
        return None

    ds = reference if isinstance(reference, Dataset) else load_dataset(reference)
    where = f"{flag_of(BoundarySettings, 'reference')} {str(ds.path)!r}"
    kind = ds.manifest.get("kind")
    design = (ds.config.get("campaign") or {}).get("design")
    if kind != "campaign" or design not in MONTE_CARLO_DESIGNS:
        got = f"a {kind} dataset" if kind != "campaign" else f"a campaign of design {design!r}"
        raise must_be(where, "a Monte Carlo campaign (design mc, lhs or sobol) of the study's population", got)
    tables = ds.config.get("factors") or {}
    for name in FACTOR_NAMES:
        mine = config.factors[name].to_dict()
        try:
            theirs = parse_distribution(name, tables[name]).to_dict() if name in tables else None
        except HfsimError:
            theirs = tables.get(name)
        if theirs != mine:
            raise must_be(where, f"a dataset of the study's population ({name}: {mine})", f"{name}: {theirs}")
    if not ds.manifest.get("complete", True):
        log.warning("%s is not complete (%d runs): it is used as it is", where, len(ds.runs))
    return label_runs(ds, fpm_m=fpm_m, allow_one_class=True)


def _map_factors(space, map_factors) -> tuple[str, str] | None:
    if map_factors is None:
        if all(n in space.names for n in MAP_FACTORS):
            return MAP_FACTORS
        return tuple(space.names[:2]) if space.dim >= 2 else None
    pair = tuple(map_factors)
    if len(pair) != 2 or not all(isinstance(n, str) for n in pair):
        raise must_be(flag_of(BoundarySettings, "map_factors"), "a pair of factor names", pair)
    for name in pair:
        if name not in space.names:
            raise unknown_name(f"random factor of the population for {flag_of(BoundarySettings, 'map_factors')}",
                               name, space.names)
    if pair[0] == pair[1]:
        raise must_be(flag_of(BoundarySettings, "map_factors"), "two different factors", pair)
    return pair  # type: ignore[return-value]


class _Timed:
    """An evaluator that measures the wall time spent flying (never used in a decision)."""

    def __init__(self, evaluate):
        self.evaluate = evaluate
        self.seconds = 0.0

    def __call__(self, factors, columns=None):
        start = time.perf_counter()
        try:
            return self.evaluate(factors, columns)
        finally:
            self.seconds += time.perf_counter() - start


@dataclass(frozen=True)
class BoundaryStudy:
    """A checked boundary study, ready to fly (:meth:`run`); build it with :func:`boundary_study`,
    which checks every setting before any flight."""

    config: object
    """The :class:`~hfsim.campaign.config.CampaignConfig` whose population and flight it uses."""
    fpm_m: float
    budget: int
    batch: int
    initial: int
    candidates: int
    learning: str
    stop_u: float
    seed: int
    space: object = field(repr=False)
    map_factors: tuple[str, str] | None = None
    reference: object = field(default=None, repr=False)
    """The :class:`~hfsim.analysis.labels.Labels` of the Monte Carlo reference, or None."""

    @property
    def seed_sequence(self) -> np.random.SeedSequence:
        """The study's own seed (design, candidate pool, optimizer, k-means)."""
        return np.random.SeedSequence(self.seed, spawn_key=STUDY_SPAWN_KEY)

    def design_config(self) -> dict:
        """What the manifest pins (its ``config``): everything that shapes the flights."""
        c = self.config
        return study_config("boundary", {
            "method": METHOD, "name": c.name, "scenario": c.scenario, "aircraft": c.aircraft,
            "fpm_m": self.fpm_m, "budget": self.budget, "batch": self.batch, "initial": self.initial,
            "initial_design": "lhs", "learning": self.learning, "candidates": self.candidates,
            "stop_u": self.stop_u, "seed": self.seed,
        }, c)

    def dataset_spec(self):
        """The :class:`~hfsim.campaign.store.DatasetSpec` of the study's dataset."""
        return study_dataset_spec(BOUNDARY_KIND, self.config, self.design_config(),
                                  seed=self.seed, columns=dict(STUDY_COLUMNS))

    def run(self, out_dir: str | Path, executor=None, *, quiet: bool = True, progress=None):
        """Fly the study (or resume it) into the dataset folder `out_dir`, mark it complete, write
        ``out_dir/boundary/`` (:func:`write_boundary`) and return the
        :class:`~.active.BoundaryResult`."""
        start = time.perf_counter()
        with open_study(Path(out_dir), self.dataset_spec(), executor, quiet=quiet, progress=progress,
                        total=self.budget) as (evaluate, store):
            on_disk = len(store.done_ids)
            timed = _Timed(evaluate)
            result = learn_boundary(timed, self.space, self.fpm_m, budget=self.budget, batch=self.batch,
                                    initial=self.initial, candidates=self.candidates, learning=self.learning,
                                    stop_u=self.stop_u, seed=self.seed_sequence)
            store.mark_complete()
            flown = len(store.done_ids) - on_disk
        timing = {"study_s": time.perf_counter() - start, "flight_s": timed.seconds, "flown": flown,
                  "read_back": result.flights - flown}
        write_boundary(result, out_dir, self, timing=timing)
        return result


def boundary_study(config="paper", **settings) -> BoundaryStudy:
    """Check every setting (nothing is flown, nothing written) and return the study.

    `config` and the keywords `settings` are the fields of :class:`.settings.BoundarySettings`
    (their defaults, units and meaning are there); the config's ``flyer`` replaces the JSBSim
    flight (tests). A setting's error names its flag.
    """
    settings = BoundarySettings(config=config, **settings)
    config = as_campaign(settings.config)
    if config.flyer is None:
        check_names(config)
    seed = config.seed if settings.seed is None else settings.seed
    space = FactorSpace(config.factors)
    initial = default_initial(space.dim) if settings.initial is None else settings.initial
    if settings.budget < initial:
        raise must_be(flag_of(BoundarySettings, "budget"), f">= the initial design ({initial} flights)",
                      settings.budget)
    fpm_m, budget, batch, initial, candidates, stop_u, _ = check_arguments(
        space, settings.fpm_m, settings.budget, settings.batch, initial, settings.candidates, settings.learning,
        settings.stop_u, seed
    )
    pair = _map_factors(space, settings.map_factors)
    labels = _reference_labels(settings.reference, config, fpm_m)
    return BoundaryStudy(config=config, fpm_m=fpm_m, budget=budget, batch=batch, initial=initial,
                         candidates=candidates, learning=settings.learning, stop_u=stop_u, seed=seed, space=space,
                         map_factors=pair, reference=labels)


def run_boundary(config, out_dir: str | Path, executor=None, *, quiet: bool = True, progress=None, **settings):
    """:func:`boundary_study` (the same settings, all checked before any flight), run into the
    dataset folder `out_dir` (or resuming it there): the :class:`~.active.BoundaryResult`, with
    ``out_dir/boundary/`` written.

    `executor` is where the flights run (default: local processes, one per core, started and
    stopped here); `progress` a caller's bar, else one of its own unless `quiet`.
    """
    study = boundary_study(config, **settings)
    return study.run(out_dir, executor, quiet=quiet, progress=progress)


# --- the outputs --------------------------------------------------------------------------------


def candidate_pool(result) -> np.ndarray:
    """The study's candidate pool in u-space, (candidates, dim), rebuilt from its seed as
    ``model.json`` describes it (``study.candidates``). [1]"""
    pool = result.model_dict()["study"]["candidates"]
    seq = np.random.SeedSequence(int(pool["seed_entropy"]), spawn_key=tuple(int(k) for k in pool["seed_spawn_key"]))
    return np.random.default_rng(seq).standard_normal((int(pool["n"]), result.surrogate.space.dim))


def expected_p_poor(result) -> float:
    """The surrogate's expected share of poor flights on its candidate pool, ``1 - mean P(good)``
    (Dubourg et al. 2011's probabilistic classification), beside the core's ``p_poor`` (the share of
    candidates whose posterior mean is poor). The two agree where the labels are known (U large);
    where they are not, this one counts each candidate by its probability: a departure region
    that the classifier sees as 30 % likely adds 30 % of its mass, not nothing. [1]"""
    return float(1.0 - np.mean(result.surrogate.posterior_u(candidate_pool(result)).probability_good()))


def reference_scores(result, labels) -> dict:
    """P(poor) of a Monte Carlo reference (its labels at the study's FPM) with its 95 % Wilson
    interval, whether the study's interval covers it, and the surrogate's balanced accuracy on
    the reference runs (the mean of the recall of good and of poor). [1]"""
    good = labels.good
    n = int(good.size)
    k_poor = int((~good).sum())
    lo, hi = wilson_interval(k_poor, n)
    _, label = result.predict(labels.runs[list(FACTOR_NAMES)].to_numpy(float))
    p_ref = k_poor / n if n else math.nan
    return {
        "dataset": str(labels.dataset.path), "runs": n, "failed": int(labels.n_failed),
        "departed": int((labels.runs["status"] == "departed").sum()),
        "p_poor": p_ref, "ci_low": lo, "ci_high": hi, "interval": "Wilson 95 %",
        "covered": bool(result.ci_low <= p_ref <= result.ci_high) if n else None,
        "p_poor_error": result.p_poor - p_ref if n else math.nan,
        "balanced_accuracy": balanced_accuracy(label == "good", good),
    }


def _knn_map(study: BoundaryStudy, result, out_dir: Path):
    """The k-NN map of the reference or of the study's own flights (None where it cannot be fit)."""
    try:
        if study.reference is not None:
            labels, source = study.reference, "reference"
        else:
            labels = label_runs(load_dataset(out_dir), fpm_m=study.fpm_m, allow_one_class=True)
            source = "study"
        return knn_map(labels, study.map_factors, grid_points=MAP_GRID_POINTS, seed=_KNN_SEED), source
    except HfsimError as exc:
        log.warning("no k-NN map beside the boundary map: %s", exc)
        return None, None


def _boundary_figure(study: BoundaryStudy, result, out_dir: Path):
    kmap, source = _knn_map(study, result, out_dir)
    grid: dict = {}
    if kmap is not None:
        grid = {"grid_x": kmap.grid_x, "grid_y": kmap.grid_y}
    if source == "reference":
        grid["prior_good"] = kmap.knn.prior_good
    elif source == "study" and 0 < result.p_poor < 1:  # the population's prior, as the surrogate estimates it
        grid["prior_good"] = 1.0 - result.p_poor
    bmap = boundary_map(result, study.map_factors, **grid)
    title = None
    if source == "study":
        title = f"(b) k-NN map of the study's {kmap.knn.n_train} flights (not Monte Carlo), k = {kmap.knn.k}"
    return plot_boundary_map(result, study.map_factors, knn_map=kmap, boundary=bmap, knn_title=title), source


def write_boundary(result, out_dir: str | Path, study: BoundaryStudy, *, timing: Mapping | None = None) -> dict[str, Path]:
    """Write ``model.json``, ``history.csv``, the figures, ``region_good.json``,
    ``good_design.parquet`` and, last, ``summary.json`` into ``out_dir/boundary/``; return
    their paths (``summary.json`` on disk means the study has finished)."""

    out_dir = Path(out_dir)
    folder = out_dir / RESULTS_DIR
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise write_failed(folder, exc) from None
    paths = {"model": folder / MODEL_JSON, "history": folder / HISTORY_CSV,
             "convergence_figure": folder / CONVERGENCE_PNG}
    write_json_atomic(result.model_dict(), paths["model"])
    reference = None if study.reference is None else reference_scores(result, study.reference)
    try:
        result.to_frame().to_csv(paths["history"], index=False)
        save(plot_convergence(result, reference=None if reference is None else reference["p_poor"]),
             paths["convergence_figure"])
        source = None
        if study.map_factors is not None:
            fig, source = _boundary_figure(study, result, out_dir)
            paths["boundary_map"] = save(fig, folder / BOUNDARY_MAP_PNG)
    except OSError as exc:
        raise write_failed(folder, exc) from None

    runs = load_dataset(out_dir).runs
    region = good_region(result, runs, level=GOOD_LEVEL, seed=np.random.SeedSequence(study.seed, spawn_key=_REGION_KEY),
                         reference=study.reference,
                         settings={"dataset": str(out_dir.resolve()), "model": f"{RESULTS_DIR}/{MODEL_JSON}"})
    paths["region"] = region.write(folder / REGION_GOOD_JSON)
    design = None
    try:
        x = sample_good_region(result, GOOD_DESIGN_RUNS, level=GOOD_LEVEL,
                               seed=np.random.SeedSequence(study.seed, spawn_key=_DESIGN_KEY))
        design = folder / GOOD_DESIGN_PARQUET
        write_parquet_atomic(pd.DataFrame(x, columns=list(FACTOR_NAMES)), design)
        paths["good_design"] = design
    except HfsimError as exc:  # a good region of almost no population
        log.warning("no good_design.parquet: %s", exc)

    c = study.config
    summary = {
        "question": f"P(FPI > {result.fpm_m:g} m or departed)",
        **result.to_dict(),
        "p_poor_expected": expected_p_poor(result),
        "p_poor_expected_note": "the mean of 1 - P(good) over the same pool: each candidate counted by its "
                                "probability of a poor flight, not by the posterior mean's label (see the notes)",
        "method": METHOD,
        "departed_rule": DEPARTED_RULE,
        "failed_rule": FAILED_RULE,
        "population": c.name,
        "scenario": c.scenario,
        "aircraft": c.aircraft,
        "seed": study.seed,
        "good_region": {"level": GOOD_LEVEL, "mass": region.stats["mass"], "density": region.stats["density"],
                        "density_reference": region.held_out.get("density"), "file": REGION_GOOD_JSON,
                        "design": GOOD_DESIGN_PARQUET if design is not None else None,
                        "design_runs": GOOD_DESIGN_RUNS if design is not None else 0},
        "map_factors": list(study.map_factors) if study.map_factors is not None else None,
        "map_knn": source,
        "reference": reference,
        "dataset": str(out_dir),
        "timing": _timing(result, timing),
    }
    paths["summary"] = write_json_atomic(json_safe(summary), folder / SUMMARY_JSON)
    return paths


def _timing(result, timing: Mapping | None) -> dict:
    """Wall times of the surrogate and of the flights (measured, never used in a decision). [s]"""
    out = {"fit_s": float(sum(result.fit_s)), "select_s": float(sum(result.select_s)),
           "surrogate_s": result.surrogate_s}
    if timing:
        flown = int(timing.get("flown", 0))
        out.update({"flight_s": float(timing["flight_s"]), "study_s": float(timing["study_s"]), "flown": flown,
                    "read_back": int(timing.get("read_back", 0)),
                    "s_per_flight": float(timing["flight_s"]) / flown if flown else None})
    return out


# --- reading a finished study -------------------------------------------------------------------


def load_boundary(folder: str | Path):
    """The :class:`~.active.BoundaryResult` of a finished boundary study in `folder`: the
    surrogate rebuilt from ``model.json`` and the dataset's training rows, the history from
    ``history.csv``, the rest from ``summary.json``. A folder that is not a finished boundary
    study is a one-line :class:`~hfsim.errors.DatasetError`."""

    folder = Path(folder)
    manifest = read_manifest(folder)
    kind = manifest.get("kind")
    if kind != BOUNDARY_KIND:
        raise dataset_error(f"DIR {str(folder)!r}", "a boundary study's folder (hfsim boundary run --out DIR)",
                            f"a {kind} dataset")
    files = {name: folder / RESULTS_DIR / name for name in (MODEL_JSON, SUMMARY_JSON, HISTORY_CSV)}
    for path in files.values():
        if not path.is_file():
            raise DatasetError(f"{str(folder)!r} has no {RESULTS_DIR}/{path.name}: its boundary study has not "
                               "finished; run `hfsim boundary run` again with the same arguments to resume it")
    try:
        model = json.loads(files[MODEL_JSON].read_text())
        summary = json.loads(files[SUMMARY_JSON].read_text())
        history = pd.read_csv(files[HISTORY_CSV])
    except (OSError, ValueError) as exc:
        raise DatasetError(f"the results in {str(folder / RESULTS_DIR)!r} cannot be read ({type(exc).__name__}); "
                           "run `hfsim boundary run` again with the same arguments to write them again") from None
    surrogate = rebuild_surrogate(model, load_dataset(folder).runs)
    fields = RoundRecord.__dataclass_fields__
    ints = {name for name, f in fields.items() if f.type in ("int", int)}
    records = tuple(
        RoundRecord(**{name: (int(row[name]) if name in ints else float(row[name])) for name in fields})
        for _, row in history.iterrows()
    )
    study = model.get("study", {})
    seed = study.get("candidates", {})

    def number(key):
        value = summary.get(key)
        return math.nan if value is None else float(value)

    return BoundaryResult(
        number("p_poor"), number("ci_low"), number("ci_high"), int(summary["flights"]), int(summary["rounds"]),
        float(summary["fpm_m"]), str(summary["stopped"]), str(summary["learning"]), int(summary["batch"]),
        int(summary["initial"]), int(summary["budget"]), int(summary["candidates"]), float(summary["stop_u"]),
        int(seed.get("seed_entropy", 0)), tuple(int(k) for k in seed.get("seed_spawn_key", [])[:-1]),
        records, tuple(float(v) for v in history["fit_s"]), tuple(float(v) for v in history["select_s"]), surrogate,
    )


def read_points(path: str | Path, *, field: str = "POINTS"):
    """The rows of a Parquet or CSV file of factor values, as a pandas DataFrame (one-line
    errors: no such file, another suffix, unreadable). Its columns are checked by
    :func:`predict_points`."""
    return read_table(path, field)


def _points_array(points, space, where: str) -> np.ndarray:
    """Factor values (n, 6) of a frame of points, checked: every factor column, finite numbers in
    each factor's domain and inside the population's support on the random factors."""
    x = factor_columns(points, where)
    u = space.to_normal(x)
    for k, name in enumerate(space.names):
        for i in np.flatnonzero(~np.isfinite(u[:, k]))[:1]:
            low, high = space.specs[name].support()
            raise must_be(f"{where}, row {int(i)}, column {name}",
                          f"inside the population's support [{low:g}, {high:g}]", float(x[i, FACTOR_NAMES.index(name)]))
    return x


def predict_points(folder, points, *, where: str = "points"):
    """P(good) and the label of each row of `points`, in input order: `points` (a pandas
    DataFrame with the six factor columns, by canonical name, in their units; other columns are
    kept) with the columns ``p_good`` [1] and ``label`` (``good`` / ``poor``) added.

    `folder` is a finished boundary study (or its :class:`~.active.BoundaryResult`). The label is
    ``poor`` where either model's mean is on the poor side, so it agrees with ``p_good < 0.5``
    except where the two models disagree. Factors the population holds constant are taken at
    their constant value whatever the table says. A missing column, a value that is not a finite
    number in its factor's domain and the population's support is a one-line ConfigError
    naming `where`, the row and the column.
    """
    result = folder if hasattr(folder, "surrogate") else load_boundary(folder)
    if not isinstance(points, pd.DataFrame):
        raise must_be(where, "a pandas DataFrame", type(points).__name__)
    space = result.surrogate.space
    x = _points_array(points, space, where)
    constant = [n for n in FACTOR_NAMES if n not in space.names
                and not np.all(x[:, FACTOR_NAMES.index(n)] == space.specs[n].get("value"))]
    if constant:
        log.warning("%s: the population holds %s constant; the predictions are at its constant value",
                    where, ", ".join(constant))
    p_good, label = result.predict(x)
    out = points.copy()
    out["p_good"] = p_good
    out["label"] = pd.Series(label, index=points.index, dtype=object).astype(str)
    return out
