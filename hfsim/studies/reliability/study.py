"""The reliability study as a dataset: what ``hfsim reliability run`` calls.

:func:`run_reliability` estimates ``P(FPI > fpm_m or departed)`` over a campaign config's
population (Table 1 for ``paper``), or over that population restricted to a region file (a
``box.json`` or an ``hfsim-region`` file: :func:`hfsim.analysis.read_region`), by subset
simulation (``method="subset"``, :func:`~.subset.subset_simulation`) or by subset simulation on
a Gaussian-process surrogate (``"ak-subset"``, :func:`~.ak_subset.ak_subset`).

The question. The limit state is ``g = fpm_m - FPI``: a flight fails when its FPI is above the
margin. A departed flight (it left the flight envelope; FPI NaN in the dataset) is the worst
outcome and counts as a failure at every threshold: the estimate is ``P(FPI > fpm_m or
departed)``. A failed run (a program error, rare) is no answer: it is left out (at level 0 the
level's N is the flights that gave one; in a chain the candidate is rejected), counted in
``failed``, never counted as safe. The factors are mapped to independent standard normals through
their own CDFs (:class:`~hfsim.studies.transform.FactorSpace`), so a Rayleigh factor keeps its
exact Table 1 form. With a region, every flight lies in it (level 0 by rejection from the
population, chain moves that leave it are rejected unflown) and the estimate is
``P(failure | region)``; ``summary.json`` also gives the region's mass under the population. A
region's sides are taken as they are written, a side the file marks as free included (it is the
extreme of the runs the region was found on), as ``hfsim validate`` flies it.

The dataset. Every flight is a run of one normal dataset in `out_dir` (kind ``reliability``):
run k is the k-th point the estimator asked for, with seed ``SeedSequence(seed, spawn_key=(k,))``
and the study columns of its batch: ``repeat``, ``level``, ``chain``, ``step`` (subset) or
``round``, ``level``, ``chain`` (ak-subset); see the estimators for what they mean. The
manifest pins what shapes the flights: the population, the flight (scenario, aircraft, pilot),
the method and its settings (FPM, p0, per-level N, levels, seed, AK's batch and initial design)
and the region's restrictions. A run killed part way resumes by calling the same function again:
the estimators are deterministic given their flights, so they ask for the same batches, which
the dataset answers, and only the missing runs are flown; any run replays with ``hfsim fly
--from DIR --run-id K``. `target_cov` and `max_flights` are not pinned: they say only when to
stop, so running again with a smaller target or a larger budget continues the same study.
The flights keep no trajectories (a study is thousands of flights read through their FPI).

What ``target_cov`` does.

* ``subset``: without it, one subset simulation of `per_level` flights per level. With it,
  independent subset simulations (repeat r from ``SeedSequence(seed, spawn_key=(0, r))``) are
  run one after another until the CoV of their mean, ``sqrt(sum cov_r^2) / R`` (each run's own
  CoV, with its chain correlation estimated), is at most `target_cov`, or until another repeat
  would pass `max_flights` (default 20 000). The subset CoV falls as ``1 / sqrt(N)``, so R
  repeats of N cost what one run of R N does; repeats stop at the first R that reaches the
  target, which a run sized in advance could not know (the number of levels depends on P).
* ``ak-subset``: the total CoV aimed at (default 0.1). Flying stops once the surrogate's
  expected misclassified probability is at most ``target_cov / 2`` of the estimate (or at
  `max_flights`, default 1000); the sampling CoV of the surrogate run is set by `per_level`
  (surrogate samples, no flights: 150 000 by default, about 0.06 at P = 1e-4 and 0.09 at 1e-6).
  The reported CoV is the two in quadrature, and ``target_reached`` says whether it is at most
  `target_cov`.

Outputs in ``out_dir/reliability/``: ``summary.json`` (:meth:`ReliabilityResult.to_dict`),
``levels.csv`` (one row per level of each repeat), ``convergence.csv`` (the estimate against
the flights), and the figures ``levels.png`` (the level thresholds) and ``convergence.png``
(the estimate against flights).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from ...aircraft import load_aircraft
from ...analysis.intervals import wilson_interval
from ...analysis.regions import Region, as_region, read_region
from ...campaign.config import as_campaign, check_names
from ...errors import check_integer, check_number, must_be, unknown_name
from ...files import SUMMARY_JSON, json_safe, write_failed, write_json_atomic
from ...plots import save
from ...seeds import check_seed_value
from ..flights import open_study, study_config, study_dataset_spec
from ..transform import FactorSpace
from .ak_subset import DEFAULT_AK_PER_LEVEL, ak_subset
from .diagnostics import verdict
from .levels import interval, summary_head
from .nais import DEFAULT_DEFENSIVE, DEFAULT_NAIS_PER_LEVEL, nais
from .plots import plot_convergence, plot_levels
from .score import margin_scorer
from .screen import plot_screen, return_levels, screen_rows
from .subset import (
    DEFAULT_P0,
    DEFAULT_PER_LEVEL,
    DEFAULT_SPREAD,
    check_common,
    parts_dict,
    subset_simulation,
)

__all__ = [
    "CONVERGENCE_CSV",
    "CONVERGENCE_PNG",
    "DEFAULT_AK_BATCH",
    "DEFAULT_AK_TARGET_COV",
    "DEFAULT_MAX_FLIGHTS",
    "DEPARTED_RULE",
    "LEVELS_CSV",
    "LEVELS_PNG",
    "METHODS",
    "RELIABILITY_KIND",
    "RESULTS_DIR",
    "STUDY_COLUMNS",
    "ReliabilityResult",
    "ReliabilityStudy",
    "reliability_study",
    "run_reliability",
    "write_reliability",
]

log = logging.getLogger(__name__)

RELIABILITY_KIND = "reliability"
"""The manifest kind of a reliability study's dataset."""
METHODS = ("subset", "ak-subset", "nais")
RESULTS_DIR = "reliability"
"""The study's results go in ``out_dir/reliability/``."""
LEVELS_CSV = "levels.csv"
CONVERGENCE_CSV = "convergence.csv"
LEVELS_PNG = "levels.png"
CONVERGENCE_PNG = "convergence.png"
SCREEN_CSV = "screen_risk.csv"
SCREEN_PNG = "screen_risk.png"
STUDY_COLUMNS = {
    "subset": {"repeat": "int64", "level": "int64", "chain": "int64", "step": "int64"},
    "ak-subset": {"round": "int64", "level": "int64", "chain": "int64"},
    "nais": {"repeat": "int64", "iteration": "int64"},
}
"""The study columns of each method's runs table."""
DEFAULT_MAX_FLIGHTS = {"subset": 20_000, "ak-subset": 1000, "nais": 20_000}
"""The flight budget when none is given (subset: only with a target CoV, which repeats runs)."""
DEFAULT_AK_TARGET_COV = 0.1
MAX_REPEATS = 1000
DEFAULT_AK_BATCH = 10
"""AK subset's flights per round by default (pinned in the manifest: a resume must ask the same
batches). At least the number of workers; on real flights, where each round's surrogate run
costs about as much as ten flights on two cores, a larger batch spends less time per flight."""
REGION_MASS_DRAWS = 100_000
"""Population draws that measure a region's mass (and refuse a region of almost none)."""
MIN_REGION_MASS = 1e-3
"""A region must hold at least this share of the population (the level-0 rejection's limit)."""
DEPARTED_RULE = ("a departed flight (it left the flight envelope, FPI NaN) is the worst outcome: "
                 "it counts as a failure at every threshold")
_DESIGN_STREAM = 0
"""The estimators' seeds are ``SeedSequence(seed, spawn_key=(0, r))``: two words, so never a
run's seed ``SeedSequence(seed, spawn_key=(k,))``."""
_MASS_STREAM = 1
RESPONSE = ("margin score: y = nanmax(FPI/FPM, load-factor, alpha, attitude, airspeed and altitude terms of the "
            "envelope), failure y > 1, a departure without margin +inf (hfsim.analysis.margin)")
"""What subset and nais climb (pinned in the manifest); ak-subset stays on the FPI, a departure +inf."""
_T975 = {2: 12.706, 3: 4.303, 4: 3.182, 5: 2.776, 6: 2.571, 7: 2.447, 8: 2.365, 9: 2.306, 10: 2.262}
"""Student's t 97.5 % quantile by number of repeats (degrees of freedom R - 1); 1.96 beyond."""


# --- the result ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class ReliabilityResult:
    """The estimate of ``P(FPI > fpm_m or departed)`` over a population (or a region of it)."""

    method: str
    """``subset`` or ``ak-subset``."""
    p_failure: float
    """The estimate (given the region, if one was given). [1]"""
    cov: float
    """Its coefficient of variation, the chains' correlation estimated (AK: sampling and
    surrogate in quadrature; repeats: the CoV of their mean). NaN if no failure was seen. [1]"""
    ci_low: float
    """Lower end of the 95 % interval (lognormal from the CoV). [1]"""
    ci_high: float
    """Upper end of the 95 % interval (with no failure seen: an upper bound). [1]"""
    flights: int
    """Flights asked for: the runs of the dataset."""
    levels: int
    """Levels of the subset run (with repeats: of the first), level 0 included."""
    thresholds_m: tuple[float, ...]
    """Its intermediate FPI thresholds, level 1 on (the final one is `fpm_m`); with repeats, each
    repeat's are in `runs`. [m]"""
    fpm_m: float
    """The flight performance margin. [m]"""
    p0: float
    per_level: int
    """Samples per level: flights (subset) or surrogate samples (ak-subset)."""
    seed: int
    target_cov: float | None
    target_reached: bool | None
    """Whether `cov` is at most `target_cov` (None without a target)."""
    max_flights: int | None
    departed: int
    failed: int
    """Failed runs (program errors): left out, never counted as safe."""
    population: str
    """The campaign whose population it is."""
    region: Mapping[str, object] | None
    """name, restrictions, mass (the share of the population inside) and its 95 % interval."""
    runs: tuple = field(repr=False)
    """The estimator's result of each repeat (:class:`~.subset.SubsetResult` or
    :class:`~.ak_subset.AKSubsetResult`); one unless subset repeats reached for a target."""
    wall_time_s: float = math.nan
    """Wall time of the call (never used in a decision). [s]"""
    dataset: str = ""
    files: Mapping[str, str] = field(default_factory=dict)
    """What :func:`write_reliability` wrote: name -> path."""
    parts: Mapping[str, tuple[float, float, float, float]] = field(default_factory=dict)
    """``departure`` and ``poor_no_departure``: (p, cov, ci_low, ci_high), disjoint, adding up to
    `p_failure` (subset and nais; ak-subset has none)."""
    diagnostics: Mapping[str, object] = field(default_factory=dict)
    """ESS, largest weight's share, failures found only at level 0, failure clusters, and
    ``poor``: why they are poor (empty when they are not); see :mod:`.diagnostics`."""
    interval_from_spread: bool = False
    """The interval is from the spread of the repeats (``repeats >= 2``)."""
    screen: str | None = None
    screen_rows: tuple = field(default=(), repr=False)
    """With a screen: the rows of ``screen_risk.csv`` (:func:`.screen.screen_rows`)."""

    @property
    def repeats(self) -> int:
        return len(self.runs)

    @property
    def question(self) -> str:
        where = f" | region {self.region['name']!r}" if self.region else ""
        if self.method == "ak-subset":
            return f"P(FPI > {self.fpm_m:g} m or departed{where})"
        return f"P(margin score > 1: FPI > {self.fpm_m:g} m, past an envelope limit or departed{where})"

    def to_frame(self):
        """One row per level of each repeat (the estimator's level table and a ``repeat`` column)."""
        frames = []
        for r, run in enumerate(self.runs):
            frame = run.to_frame()
            frame.insert(0, "repeat", r)
            frames.append(frame)
        return pd.concat(frames, ignore_index=True)

    def convergence_frame(self):
        """The estimate and its interval against the flights so far: after each level of the
        first run (AK: after each round), then, with repeats, the mean after each repeat."""
        first = self.runs[0].convergence_frame()
        first.insert(0, "repeat", 0)
        if self.repeats == 1:
            return first
        rows, flights = [], self.runs[0].flights
        for r in range(1, self.repeats):
            flights += self.runs[r].flights
            est = (spread_interval([x.p_failure for x in self.runs[: r + 1]]) if self.interval_from_spread
                   else combine_repeats(self.runs[: r + 1]))
            rows.append({"repeat": r, "level": math.nan, "flights": flights, "p_failure": est[0], "cov": est[1],
                         "ci_low": est[2], "ci_high": est[3], "p_threshold": math.nan})
        return pd.concat([first, pd.DataFrame(rows)], ignore_index=True)

    def to_dict(self) -> dict:
        """``summary.json``: NaN as null."""
        first = self.runs[0].to_dict()
        if self.repeats == 1:
            how = first.get("interval")
        elif self.interval_from_spread:
            how = "lognormal from the spread of the repeats (Student's t, R - 1 degrees of freedom), 95 %"
        else:
            how = "lognormal from the CoV of the mean of the repeats, 95 %"
        out = {
            "question": self.question,
            **summary_head(self, how),
            "departed_rule": DEPARTED_RULE,
            "departed": self.departed,
            "failed": self.failed,
            "p0": self.p0,
            "per_level": self.per_level,
            "seed": self.seed,
            "target_cov": self.target_cov,
            "target_reached": self.target_reached,
            "max_flights": self.max_flights,
            "repeats": self.repeats,
            "population": self.population,
            "region": dict(self.region) if self.region else None,
            "dataset": self.dataset,
            "wall_time_s": self.wall_time_s,
        }

        out.update(parts_dict(self.parts))
        out["diagnostics"] = dict(self.diagnostics)
        if self.method != "ak-subset":
            out["response"] = RESPONSE
        if self.method == "nais":
            out["fpi_return_levels_m"] = return_levels(self.runs)
        if self.method == "ak-subset":
            for key in ("cov_sampling", "cov_surrogate", "converged", "rounds"):
                out[key] = first[key]
        else:
            one = self.repeats == 1  # else each repeat's are in "runs"
            if self.method == "subset":
                out["cov_uncorrelated"] = self.runs[0].cov_uncorrelated if one else None
                out["gammas"] = first["gammas"] if one else None
                out["conditional_probabilities"] = first["conditional_probabilities"] if one else None
            out["levels_per_repeat"] = [r.levels for r in self.runs]
            out["p_failure_per_repeat"] = [r.p_failure for r in self.runs]
            out["cov_per_repeat"] = [r.cov for r in self.runs]
        out["runs"] = [r.to_dict() for r in self.runs]
        return json_safe(out)


@dataclass(frozen=True)
class _Part:
    p_failure: float
    cov: float
    ci_low: float
    ci_high: float


def spread_interval(estimates) -> tuple[float, float, float, float]:
    """``(p, cov, ci_low, ci_high)`` of the mean of R independent estimates, from their spread:
    ``cov = sd / (mean sqrt(R))``, the interval lognormal with Student's t quantile of R - 1
    degrees of freedom in place of 1.96 (an interval from R = 2 is wide, as it must be)."""
    p = np.asarray(estimates, dtype=float)
    mean = float(p.mean())
    if mean <= 0.0:
        return 0.0, math.nan, 0.0, math.nan
    cov = float(p.std(ddof=1) / (mean * math.sqrt(len(p))))
    t = _T975.get(len(p), 1.959963984540054)
    sd = math.sqrt(math.log1p(cov * cov))
    return mean, cov, mean * math.exp(-t * sd), mean * math.exp(t * sd)


def _diagnostics(runs) -> dict:
    """The diagnostics of the repeats: the worst of each (the smallest ESS, ...), and why poor."""

    diags = [dict(getattr(r, "diagnostics", {}) or {}) for r in runs]
    if not any(diags):
        return {}
    out: dict[str, object] = {}
    for key, pick in (("ess", min), ("largest_weight_share", max), ("level0_failure_share", max),
                      ("failure_clusters", max)):
        values = [d[key] for d in diags if d.get(key) is not None and not (isinstance(d[key], float) and math.isnan(d[key]))]
        if values:
            out[key] = pick(values)
    out["cluster_method"] = diags[0].get("cluster_method")
    if len(runs) > 1:
        out["over"] = f"the worst of {len(runs)} repeats"
    out["poor"] = verdict(out)
    return out


def combine_repeats(runs) -> tuple[float, float, float, float]:
    """``(p, cov, ci_low, ci_high)`` of the mean of independent runs.

    ``p`` is the mean of the runs' estimates and ``cov = sqrt(sum cov_r^2) / R``, each run's
    variance taken as ``(cov_r p)^2`` about the common mean (a run's own estimate would give its
    low draws a small variance). A run without a failure (no CoV) is given the mean CoV of the
    others; if no run saw a failure, p is 0 and the upper bound is the first run's.
    """
    p = np.array([r.p_failure for r in runs], dtype=float)
    cov = np.array([r.cov for r in runs], dtype=float)
    if not (p > 0).any():
        return 0.0, math.nan, 0.0, float(runs[0].ci_high)
    known = np.isfinite(cov) & (p > 0)
    cov = np.where(known, cov, cov[known].mean())
    mean = float(p.mean())
    c = float(math.sqrt(np.sum(cov ** 2)) / len(runs))
    est = interval(mean, c, math.nan)
    return est.p, est.cov, est.ci_low, est.ci_high


# --- the study ----------------------------------------------------------------------------------


def _region(region):
    if region is None:
        return None

    if isinstance(region, (str, Path)):
        return read_region(region)
    if isinstance(region, Region):
        return region
    return as_region(region)  # a PRIM Box; anything else is refused there


def _region_content(region) -> dict:
    """What of a region shapes the flights (pinned in the manifest): its restrictions."""
    data = region.to_dict()
    return {"name": data["name"], "restrictions": data["restrictions"],
            "limits": {n: [v["low"], v["high"]] for n, v in data["limits"].items()},
            "halfspaces": data["halfspaces"]}


@dataclass(frozen=True)
class ReliabilityStudy:
    """A checked reliability study, ready to fly (:meth:`run`); build it with
    :func:`reliability_study`, which checks every setting before any flight."""

    config: object
    """The :class:`~hfsim.campaign.config.CampaignConfig` whose population and flight it uses."""
    method: str
    fpm_m: float
    p0: float
    per_level: int
    max_levels: int
    seed: int
    target_cov: float | None
    max_flights: int | None
    batch_size: int
    """AK subset's flights per round (unused by subset, whose batches are its chains' steps)."""
    region: object | None
    """The :class:`~hfsim.analysis.regions.Region`, or None for the whole population."""
    region_mass: tuple[float, float, float] | None
    """(mass, 95 % low, 95 % high): the share of the population inside the region. [1]"""
    space: object = field(repr=False)
    flyer_factory: object = field(default=None, repr=False)
    repeats: int = 1
    """Independent runs at least (subset, nais); with two or more the interval is their spread's."""
    screen: str | None = None
    """A factor to screen (nais): P(departure | factor <= x) by reweighting (:mod:`.screen`)."""
    envelope: Mapping[str, float] = field(default_factory=dict, repr=False)
    """The aircraft's envelope, whose limits make the margin score."""

    @property
    def columns(self) -> dict[str, str]:
        return dict(STUDY_COLUMNS[self.method])

    def design_config(self) -> dict:
        """What the manifest pins (its ``config``): everything that shapes the flights."""
        c = self.config
        head: dict[str, object] = {
            "method": self.method, "name": c.name, "scenario": c.scenario, "aircraft": c.aircraft,
            "fpm_m": self.fpm_m, "p0": self.p0, "per_level": self.per_level, "max_levels": self.max_levels,
            "seed": self.seed,
        }
        if self.method == "ak-subset":
            head["batch_size"] = self.batch_size
            head["n_initial"] = _ak_initial(self.space.dim)
        else:
            head["response"] = RESPONSE
        if self.method == "nais":
            head["defensive"] = DEFAULT_DEFENSIVE
        region = _region_content(self.region) if self.region is not None else None
        return study_config("reliability", head, c, region=region)

    def dataset_spec(self):
        """The :class:`~hfsim.campaign.store.DatasetSpec` of the study's dataset."""
        return study_dataset_spec(RELIABILITY_KIND, self.config, self.design_config(), flyer_factory=self.flyer_factory,
                                  seed=self.seed, columns=self.columns)

    def run(self, out_dir: str | Path, executor=None, *, quiet: bool = True, progress=None) -> ReliabilityResult:
        """Fly the study (or resume it) into the dataset folder `out_dir`, mark it complete, write
        ``out_dir/reliability/`` (:func:`write_reliability`) and return the result."""
        start = time.perf_counter()
        spec = self.dataset_spec()
        inside = None if self.region is None else self.region.contains
        with open_study(Path(out_dir), spec, executor, quiet=quiet, progress=progress) as (evaluate, store):
            if self.method == "ak-subset":
                runs = (self._ak(evaluate, inside),)
            else:
                runs = self._repeat(evaluate, inside)
            store.mark_complete()
        result = self._result(runs, time.perf_counter() - start, str(out_dir))
        if self.screen:
            result = replace(result, screen_rows=tuple(screen_rows(runs, self.space, self.screen)))
        files = write_reliability(result, out_dir)
        return replace(result, files={k: str(v) for k, v in files.items()})

    def _design_seed(self, repeat: int) -> np.random.SeedSequence:
        return np.random.SeedSequence(self.seed, spawn_key=(_DESIGN_STREAM, repeat))

    def _once(self, evaluate, inside, r: int):
        score = margin_scorer(self.envelope, self.fpm_m)
        ev = _WithColumns(evaluate, repeat=r)
        if self.method == "nais":
            mass = None
            if self.region_mass is not None:
                m = self.region_mass[0]
                mass = (m, math.sqrt((1.0 - m) / (m * REGION_MASS_DRAWS)))
            return nais(ev, self.space, self.fpm_m, p0=self.p0, per_level=self.per_level, max_levels=self.max_levels,
                        inside=inside, region_mass=mass, seed=self._design_seed(r), score=score)
        return subset_simulation(ev, self.space, self.fpm_m, p0=self.p0, per_level=self.per_level,
                                 max_levels=self.max_levels, inside=inside, seed=self._design_seed(r), score=score)

    def _repeat(self, evaluate, inside) -> tuple:
        """At least `repeats` independent runs, more (with a target CoV) until it is reached or
        another would pass the budget."""
        runs: list = []
        flights = 0
        while True:
            r = len(runs)
            run = self._once(evaluate, inside, r)
            runs.append(run)
            flights += run.flights
            if len(runs) < self.repeats:
                if self.max_flights is not None and flights + flights / len(runs) > self.max_flights:
                    log.warning("%s: stopped at %d of %d repeats (%d flights): another would pass the budget of "
                                "%d flights", self.method, len(runs), self.repeats, flights, self.max_flights)
                    break
                continue
            if self.target_cov is None:
                break
            p, cov, _, _ = self._combine(runs)
            log.info("%s repeat %d: p = %.4g (cov %.3f); mean of %d: p = %.4g, cov %.3f, %d flights", self.method,
                     r, run.p_failure, run.cov, len(runs), p, cov, flights)
            if math.isfinite(cov) and cov <= self.target_cov:
                break
            if flights + flights / len(runs) > self.max_flights or len(runs) >= MAX_REPEATS:
                log.warning("%s: stopped at %d repeats (%d flights): another would pass the budget of %d "
                            "flights; CoV %.3g, target %.3g", self.method, len(runs), flights, self.max_flights, cov,
                            self.target_cov)
                break
        return tuple(runs)

    def _combine(self, runs) -> tuple[float, float, float, float]:
        """The estimate of several repeats: from their spread when repeats were asked for."""
        if len(runs) == 1:
            r = runs[0]
            return r.p_failure, r.cov, r.ci_low, r.ci_high
        if self.repeats >= 2:
            return spread_interval([r.p_failure for r in runs])
        return combine_repeats(runs)

    def _ak(self, evaluate, inside):
        return ak_subset(evaluate, self.space, self.fpm_m, p0=self.p0, per_level=self.per_level,
                         n_initial=_ak_initial(self.space.dim), batch_size=self.batch_size, max_flights=self.max_flights,
                         surrogate_cov=self.target_cov / 2.0, max_levels=self.max_levels, inside=inside,
                         seed=self._design_seed(0))

    def _result(self, runs, wall_time_s: float, dataset: str) -> ReliabilityResult:
        first = runs[0]
        p, cov, lo, hi = self._combine(runs)
        reached = None if self.target_cov is None else bool(math.isfinite(cov) and cov <= self.target_cov)
        region = None
        if self.region is not None:
            mass, m_lo, m_hi = self.region_mass
            region = {"name": self.region.name, "restrictions": self.region.restrictions(), "mass": mass,
                      "mass_ci_low": m_lo, "mass_ci_high": m_hi,
                      "mass_draws": REGION_MASS_DRAWS}
        return ReliabilityResult(
            method=self.method, p_failure=float(p), cov=float(cov), ci_low=float(lo), ci_high=float(hi),
            flights=int(sum(r.flights for r in runs)), levels=int(first.levels),
            thresholds_m=tuple(first.thresholds_m), fpm_m=self.fpm_m, p0=self.p0, per_level=self.per_level,
            seed=self.seed, target_cov=self.target_cov, target_reached=reached, max_flights=self.max_flights,
            departed=int(sum(r.departed for r in runs)), failed=int(sum(r.failed for r in runs)),
            population=self.config.name, region=region, runs=tuple(runs), wall_time_s=wall_time_s,
            dataset=dataset, parts=self._parts(runs), diagnostics=_diagnostics(runs),
            interval_from_spread=len(runs) > 1 and self.repeats >= 2, screen=self.screen,
        )

    def _parts(self, runs) -> dict:
        """``departure`` and ``poor_no_departure``: (p, cov, ci_low, ci_high) over the repeats."""
        if not all(getattr(r, "parts", None) for r in runs):
            return {}
        out = {}
        for name in runs[0].parts:
            if len(runs) == 1:
                out[name] = tuple(runs[0].parts[name])
            elif self.repeats >= 2:
                out[name] = spread_interval([r.parts[name][0] for r in runs])
            else:
                out[name] = combine_repeats([_Part(*r.parts[name]) for r in runs])
        return out


class _WithColumns:
    """An evaluator that adds fixed study columns to every batch."""

    def __init__(self, evaluate, **fixed: int):
        self.evaluate = evaluate
        self.fixed = fixed

    def __call__(self, factors, columns=None):
        cols = dict(columns or {})
        n = len(factors)
        for name, value in self.fixed.items():
            cols[name] = np.full(n, value, dtype=np.int64)
        return self.evaluate(factors, cols)


def _ak_initial(dim: int) -> int:
    return max(10, 2 * dim + 2)


def _region_mass(space, region, seed: int) -> tuple[float, float, float]:
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(_MASS_STREAM, 0)))
    x = space.to_factors(rng.standard_normal((REGION_MASS_DRAWS, space.dim)))
    k = int(np.count_nonzero(region.contains(x)))
    lo, hi = wilson_interval(k, REGION_MASS_DRAWS)
    if k < MIN_REGION_MASS * REGION_MASS_DRAWS:
        raise must_be(f"region {region.name!r}", f"holding at least {MIN_REGION_MASS:g} of the population",
                      f"{k} of {REGION_MASS_DRAWS} draws inside")
    return k / REGION_MASS_DRAWS, float(lo), float(hi)


def reliability_study(
    config="paper",
    *,
    fpm_m: float,
    method: str = "subset",
    region=None,
    p0: float | None = None,
    per_level: int | None = None,
    target_cov: float | None = None,
    max_flights: int | None = None,
    max_levels: int | None = None,
    batch_size: int | None = None,
    seed: int | None = None,
    flyer_factory=None,
    repeats: int | None = None,
    screen: str | None = None,
) -> ReliabilityStudy:
    """Check every setting (nothing is flown, nothing written) and return the study.

    Parameters
    ----------
    config
        A :class:`~hfsim.campaign.config.CampaignConfig`, a campaign TOML file or a shipped name
        (``paper``: Table 1): its population, scenario, aircraft and pilot.
    fpm_m
        The flight performance margin: a flight fails when its FPI is above it (or it departs). [m]
    method
        ``subset`` (flights at every level) or ``ak-subset`` (a GP surrogate flies what it must).
    region
        A region file (``box.json`` or ``hfsim-region``), a Region or a PRIM Box, or None for the
        whole population.
    p0
        Conditional probability of each intermediate level, in (0, 0.5] (default 0.1). [1]
    per_level
        Samples per level, >= 10 with ``p0 * per_level`` whole: flights (subset, default 500;
        nais, per iteration, default 1000) or surrogate samples (ak-subset, default 150 000).
    target_cov
        See the module: subset repeats until the CoV of their mean reaches it (default: one run);
        ak-subset's total CoV aimed at (default 0.1). [1]
    max_flights
        Flight budget (default 20 000 for subset repeats, 1000 for ak-subset).
    max_levels
        Most levels, level 0 included (default: enough to reach P = 1e-10).
    batch_size
        ak-subset: flights per round (default 10; at least the number of workers).
    seed
        Seed of the estimator and of every run (default: the campaign's).
    flyer_factory
        Replaces the JSBSim flight (tests).
    repeats
        subset and nais: independent runs at least (default 1; 4 recommended for nais); with two
        or more the interval is from their spread.
    screen
        nais: a random factor of the population; writes ``screen_risk.csv`` and
        ``screen_risk.png``, P(departure | factor <= x) by reweighting the run (:mod:`.screen`).
    """
    if not isinstance(method, str) or method not in METHODS:
        raise unknown_name("method", str(method), METHODS)
    config = as_campaign(config)
    if flyer_factory is None:
        check_names(config)
    seed = config.seed if seed is None else check_seed_value("seed", seed)
    p0 = DEFAULT_P0 if p0 is None else p0
    if per_level is None:
        per_level = {"subset": DEFAULT_PER_LEVEL, "nais": DEFAULT_NAIS_PER_LEVEL}.get(method, DEFAULT_AK_PER_LEVEL)
    space = FactorSpace(config.factors)
    fpm_m, p0, per_level, max_levels, _ = check_common(space, fpm_m, p0, per_level, max_levels, None,
                                                       DEFAULT_SPREAD)
    if target_cov is None and method == "ak-subset":
        target_cov = DEFAULT_AK_TARGET_COV
    if target_cov is not None:
        target_cov = check_number("target_cov", target_cov, low=0.0, high=1.0, low_open=True, high_open=True)
    if max_flights is None and (method == "ak-subset" or target_cov is not None):
        max_flights = DEFAULT_MAX_FLIGHTS[method]
    if max_flights is not None:
        least = _ak_initial(space.dim) if method == "ak-subset" else 1
        max_flights = check_integer("max_flights", max_flights, minimum=least)
    batch_size = DEFAULT_AK_BATCH if batch_size is None else check_integer("batch_size", batch_size, minimum=1)
    repeats = 1 if repeats is None else check_integer("repeats", repeats, minimum=1, maximum=MAX_REPEATS)
    if repeats > 1 and method == "ak-subset":
        raise must_be("repeats", "1 with method ak-subset (its CoV is the surrogate's and its sampling's)", repeats)
    if screen is not None:
        if not isinstance(screen, str) or screen not in space.names:
            raise unknown_name("screen factor", str(screen), space.names)
        if method != "nais":
            raise must_be("screen", "used with method nais (it reweights one importance-sampling run)", method)
    region = _region(region)
    mass = _region_mass(space, region, seed) if region is not None else None
    envelope = dict(load_aircraft(config.aircraft).envelope)
    return ReliabilityStudy(config=config, method=method, fpm_m=fpm_m, p0=p0, per_level=per_level,
                            max_levels=max_levels, seed=seed, target_cov=target_cov, max_flights=max_flights,
                            batch_size=batch_size, region=region, region_mass=mass, space=space, flyer_factory=flyer_factory,
                            repeats=repeats, screen=screen, envelope=envelope)


def run_reliability(
    config,
    out_dir: str | Path,
    executor=None,
    *,
    fpm_m: float,
    method: str = "subset",
    region=None,
    p0: float | None = None,
    per_level: int | None = None,
    target_cov: float | None = None,
    max_flights: int | None = None,
    max_levels: int | None = None,
    batch_size: int | None = None,
    seed: int | None = None,
    quiet: bool = True,
    progress=None,
    flyer_factory=None,
    repeats: int | None = None,
    screen: str | None = None,
) -> ReliabilityResult:
    """Estimate ``P(FPI > fpm_m or departed)`` over the population of `config` (or a region of
    it), flying into the dataset folder `out_dir` (or resuming it there); write
    ``out_dir/reliability/`` and return the result.

    The settings are those of :func:`reliability_study` (all checked before any flight).
    `executor` is where the flights run (default: local processes, one per core, started and
    stopped here); `progress` a caller's bar, else one of its own unless `quiet`.
    """
    study = reliability_study(config, fpm_m=fpm_m, method=method, region=region, p0=p0, per_level=per_level,
                              target_cov=target_cov, max_flights=max_flights, max_levels=max_levels,
                              batch_size=batch_size, seed=seed, flyer_factory=flyer_factory, repeats=repeats,
                              screen=screen)
    return study.run(out_dir, executor, quiet=quiet, progress=progress)


def write_reliability(result: ReliabilityResult, out_dir: str | Path) -> dict[str, Path]:
    """Write ``summary.json``, ``levels.csv``, ``convergence.csv``, ``levels.png`` and
    ``convergence.png`` into ``out_dir/reliability/``; return their paths."""
    folder = Path(out_dir) / RESULTS_DIR
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise write_failed(folder, exc) from None
    paths = {"summary": folder / SUMMARY_JSON, "levels_table": folder / LEVELS_CSV,
             "convergence_table": folder / CONVERGENCE_CSV, "levels_figure": folder / LEVELS_PNG,
             "convergence_figure": folder / CONVERGENCE_PNG}
    if result.screen:
        paths["screen_table"] = folder / SCREEN_CSV
        paths["screen_figure"] = folder / SCREEN_PNG
    write_json_atomic(result.to_dict(), paths["summary"])
    try:
        result.to_frame().to_csv(paths["levels_table"], index=False)
        result.convergence_frame().to_csv(paths["convergence_table"], index=False)
        save(plot_levels(result), paths["levels_figure"])
        save(plot_convergence(result), paths["convergence_figure"])
        if result.screen:
            pd.DataFrame(list(result.screen_rows)).to_csv(paths["screen_table"], index=False)
            title = (f"one NAIS run reweighted: {result.flights} flights, "
                     f"P(departure) = {result.parts.get('departure', (math.nan,))[0]:.3g}")
            save(plot_screen(result.screen_rows, result.screen, title), paths["screen_figure"])
    except OSError as exc:
        raise write_failed(folder, exc) from None
    return paths
