"""`run_robustness`: every variant of a variants file as a complete small study, flown together.

Each variant is a study of its own in ``DIR/variants/<name>/``, laid out as `hfsim paper`'s:
``campaign/`` (the Table 1 Monte Carlo campaign), ``tornado/`` (Table 2), ``analysis/`` (labels,
KDE ranking, k-NN, regions), ``sensitivity/`` (from-data indices of the campaign, no flight:
:func:`~.findings.sensitivity_indices`) and ``validation/{paper,oblique}/`` (a validation campaign inside the
paper's box and inside the oblique region found, with ``validation/report/validations.csv``),
each stage recorded in the variant's ``stages.json`` (:class:`hfsim.studies.core.StageRecord`).
A stage flies every variant at once, interleaved on one executor (:func:`hfsim.campaign.fly.fly_batches`):
all campaigns, then all tornadoes; then the analyses and the sensitivity indices in turn; then
all validation campaigns.
Every dataset resumes, and a finished variant stage is reused on a rerun (a stage whose inputs
changed is redone, with the stages after it).

Then, in ``DIR``: ``findings.csv`` (one row per variant, :mod:`.findings`), ``ranks.csv`` (the
factors' ranks by method and variant), ``across.csv`` (each paper finding across the readings),
``numerical_checks.csv`` (a numerical check's FPI differences against the variant it checks),
``summary.json`` and ``report/index.html`` with its figures.

The FPM of each variant is its own median FPI (``poor_fraction = 0.5``, as `hfsim paper`'s
default): "good" means flying better than the median pilot of that model.
"""

from __future__ import annotations

import contextlib
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from ...analysis import (
    analyze,
    read_region,
    validate_region,
    write_region_validations,
    write_report,
    write_validations,
)
from ...analysis.labels import fpm_at_poor_fraction
from ...campaign import LocalExecutor
from ...campaign.fly import fly_batches
from ...campaign.progress import CampaignProgress
from ...campaign.run import campaign_spec, campaign_tasks, flight_spec
from ...campaign.store import DatasetWriter, inputs_of
from ...dataset import read_runs
from ...errors import DatasetError, HfsimError, check_output_folder
from ...files import (
    FINDINGS_CSV,
    REGION_OBLIQUE_JSON,
    REGION_PAPER_JSON,
    SUMMARY_JSON,
    TORNADO_CSV,
    write_json_atomic,
    write_text_atomic,
)
from ...schema import STATUS_DEPARTED, STATUS_FAILED
from ..gsa.study import write_gsa
from ..core import StageRecord, stage_key
from ..tornado import tornado_from_fpis, tornado_points, tornado_tasks, write_tornado
from ..tornado.design import tornado_flight
from ..tornado.run import tornado_spec
from ..validation import validation_tasks
from .findings import (
    FINDINGS_COLUMNS,
    NOT_JUDGED_JSON,
    across_variants,
    compare_runs,
    sensitivity_indices,
    study_findings,
)
from .report import write_robustness_report
from .settings import RobustnessSettings
from .variants import VariantConfigs, VariantsFile, load_variants, prepare_variant

__all__ = [
    "ACROSS_CSV",
    "CHECKS_CSV",
    "DEFAULT_RUNS",
    "DEFAULT_VALIDATION_RUNS",
    "RANKS_CSV",
    "STUDY_STAGES",
    "VALIDATED_REGIONS",
    "RobustnessResult",
    "planned_flights",
    "run_robustness",
]

log = logging.getLogger(__name__)

DEFAULT_RUNS = RobustnessSettings.runs
"""Monte Carlo runs of each variant's campaign (the paper's 500)."""
DEFAULT_VALIDATION_RUNS = RobustnessSettings.validation_runs
"""Runs of each validation campaign (one per region and variant)."""
VALIDATED_REGIONS = {"paper": REGION_PAPER_JSON, "oblique": REGION_OBLIQUE_JSON}
"""The regions each variant validates, and the analysis's files that hold them."""
STUDY_STAGES = ("campaign", "tornado", "analysis", "sensitivity", "validation")
"""The stages of each variant, in order; each writes the folder of its name in the variant's folder."""
RANKS_CSV = "ranks.csv"
ACROSS_CSV = "across.csv"
CHECKS_CSV = "numerical_checks.csv"
POOR_FRACTION = 0.5


@dataclass(frozen=True)
class RobustnessResult:
    """A robustness study: its findings, ranks, the findings across readings, numerical checks."""

    out_dir: Path
    variants: VariantsFile
    findings: object = field(repr=False)
    """One row per variant (``findings.csv``; columns :data:`~.findings.FINDINGS_COLUMNS`)."""
    ranks: object = field(repr=False)
    """variant, method, factor, rank, value, significant (``ranks.csv``)."""
    across: object = field(repr=False)
    """One row per paper finding across the readings (``across.csv``)."""
    checks: object = field(repr=False)
    """One row per numerical check (``numerical_checks.csv``)."""
    settings: dict = field(default_factory=dict)
    seconds: dict = field(default_factory=dict)
    """Wall time of each stage of the study (all variants together). [s]"""
    report: Path | None = None

    @property
    def check_names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.variants.variants if v.is_check)

    def to_frame(self):
        return self.findings.copy()

    def to_dict(self) -> dict:
        def plain(frame):
            return [{k: (None if isinstance(v, float) and math.isnan(v) else (v.item() if hasattr(v, "item") else v))
                     for k, v in row.items()} for row in frame.to_dict(orient="records")]

        return {"variants": self.variants.to_dict(), "settings": dict(self.settings),
                "findings": plain(self.findings), "across": plain(self.across), "checks": plain(self.checks),
                "seconds": dict(self.seconds)}


def planned_flights(configs: dict[str, VariantConfigs], validation_runs: int) -> int:
    """The flights of a study: campaigns, tornadoes and two validation campaigns per variant."""
    total = 0
    for c in configs.values():
        total += c.campaign.runs + len(tornado_points(c.tornado)) * c.tornado.flights_per_point
        total += len(VALIDATED_REGIONS) * validation_runs
    return total


@dataclass
class _Variants:
    """One run of the study over its variants: their configs, folders, stage records and keys,
    and where they fly. Each stage below is one method; a flying stage flies every variant at
    once, interleaved on the one executor (:meth:`fly`)."""

    configs: dict[str, VariantConfigs]
    folders: dict[str, Path]
    records: dict[str, StageRecord]
    keys: dict[str, dict[str, str]]
    executor: object
    bar: object
    say: Callable[[str], None]
    options: dict
    figures: bool
    validation_runs: int
    seconds: dict[str, float] = field(default_factory=dict)

    def fly(self, stage: str, plans: dict[str, tuple[str, list, int]]):
        """plans: variant -> (key, [(spec, tasks, folder)], flights). Flies the datasets of the
        variants whose stage is not done; returns those variants, each with its datasets'
        outcomes (``(status, fpi_m)`` per dataset), and the stage's wall time."""
        self.bar.describe(f"{stage} of {len(plans)} variants")
        self.say(stage)
        t0 = time.perf_counter()
        batches, owners, started = [], [], {}
        with contextlib.ExitStack() as writers:
            for name, (key, datasets, flights) in plans.items():
                if self.records[name].done(stage, key):
                    self.bar.advance(flights)
                    continue
                self.records[name].start(stage, key)
                started[name] = []
                for spec, tasks, folder in datasets:
                    batches.append((tasks, writers.enter_context(DatasetWriter(Path(folder), spec))))
                    owners.append(name)
            outcomes = fly_batches(batches, self.executor, progress=self.bar) if batches else []
        for name, outcome in zip(owners, outcomes):
            started[name].append(outcome)
        self.seconds[stage] = time.perf_counter() - t0
        return started, self.seconds[stage]

    def campaign(self) -> None:
        """1. every campaign at once."""
        plans = {}
        for name, c in self.configs.items():
            tasks = campaign_tasks(c.campaign)
            plans[name] = (self.keys[name]["campaign"], [(campaign_spec(c.campaign), tasks,
                                                          self.folders[name] / "campaign")], len(tasks))
        flown, took = self.fly("campaign", plans)
        for name in flown:
            self.records[name].finish("campaign", took)

    def tornado(self) -> None:
        """2. every tornado at once; a failed tornado flight ends the study (its row has the error)."""
        plans, task_lists = {}, {}
        for name, c in self.configs.items():
            tasks = task_lists[name] = tornado_tasks(c.tornado)
            plans[name] = (self.keys[name]["tornado"], [(tornado_spec(c.tornado), tasks,
                                                         self.folders[name] / "tornado")], len(tasks))
        flown, took = self.fly("tornado", plans)
        broken = []
        for name, [(status, fpi)] in flown.items():
            tasks, tc = task_lists[name], self.configs[name].tornado
            failed = np.flatnonzero(status == STATUS_FAILED)
            if failed.size:
                broken.append(f"variant {name}: tornado flight {tasks[failed[0]].run_id} failed ({failed.size} of "
                              f"{len(tasks)}; its row in {str(self.folders[name] / 'tornado')!r} has the error)")
                continue
            r_count = tc.flights_per_point
            fpis = np.where(status == STATUS_DEPARTED, math.nan, fpi).reshape(len(tasks) // r_count, r_count)
            _write_tornado(tornado_from_fpis(tc, fpis), self.folders[name] / "tornado", write_tornado)
            self.records[name].finish("tornado", took)
        if broken:
            raise HfsimError("; ".join(broken))

    def in_turn(self, stage: str, key_of: Callable[[str], str], body: Callable[[str, Path], None]) -> None:
        """A stage that flies nothing, variant after variant: `body(name, folder)` unless done."""
        t0 = time.perf_counter()
        for i, name in enumerate(self.configs, start=1):
            key = key_of(name)
            if self.records[name].done(stage, key):
                continue
            self.bar.describe(f"{stage} {i}/{len(self.configs)}: {name}")
            self.say(f"{stage} of {name}")
            self.records[name].start(stage, key)
            t1 = time.perf_counter()
            body(name, self.folders[name])
            self.records[name].finish(stage, time.perf_counter() - t1)
        self.seconds[stage] = time.perf_counter() - t0

    def analysis(self) -> None:
        """3. the analyses, in turn; a variant whose runs cannot be labelled gets its reason."""
        def body(name: str, folder: Path) -> None:
            reason = _unlabelled(folder / "campaign")
            if reason is None:
                result = analyze(folder / "campaign", poor_fraction=POOR_FRACTION, **self.options)
                write_report(result, folder / "analysis", figures=self.figures)
            else:  # this variant's findings that need good and poor runs are n/a; the others go on
                log.warning("variant %s: no analysis (%s); its labelled findings are n/a", name, reason)
                (folder / "analysis").mkdir(parents=True, exist_ok=True)
                write_json_atomic({"reason": reason}, folder / "analysis" / NOT_JUDGED_JSON)

        self.in_turn("analysis", lambda name: self.keys[name]["analysis"], body)

    def sensitivity(self) -> None:
        """4. the from-data sensitivity indices of each campaign, in turn (no flight)."""
        def body(name: str, folder: Path) -> None:
            indices = _sensitivity(folder / "campaign")
            if indices is not None:
                write_gsa(indices, folder / "sensitivity")

        self.in_turn("sensitivity", lambda name: stage_key(self.keys[name]["campaign"],
                                                           "hdmr >= 300, rbd-fast >= 100 usable runs", 0), body)

    def validation(self) -> None:
        """5. every validation campaign at once, inside the regions each analysis found."""
        plans, validation_regions = {}, {}
        for name in self.configs:
            analysis_dir, validation_dir = self.folders[name] / "analysis", self.folders[name] / "validation"
            regions = {r: read_region(analysis_dir / f) for r, f in VALIDATED_REGIONS.items()
                       if (analysis_dir / f).is_file()}
            lost = (len(VALIDATED_REGIONS) - len(regions)) * self.validation_runs
            if lost:
                self.bar.advance(lost)
            datasets = []
            for r, region in regions.items():
                region, spec, tasks = validation_tasks(self.folders[name] / "campaign", region,
                                                       runs=self.validation_runs)
                datasets.append((spec, tasks, validation_dir / r))
                regions[r] = region
            validation_regions[name] = regions
            key = stage_key(self.keys[name]["analysis"], self.validation_runs,
                            {r: g.to_dict() for r, g in regions.items()})
            plans[name] = (key, datasets, self.validation_runs * len(regions))
        flown, took = self.fly("validation", plans)
        for name in flown:
            report_dir = self.folders[name] / "validation" / "report"
            rows = [validate_region(region, self.folders[name] / "validation" / r)
                    for r, region in validation_regions[name].items()]
            if rows and self.figures:
                write_region_validations(rows, report_dir)
            else:  # no figure (or the analysis found no region: an empty table)
                report_dir.mkdir(parents=True, exist_ok=True)
                write_validations(rows, report_dir)
            self.records[name].finish("validation", took)


def _stage_keys(configs: dict[str, VariantConfigs], flyer: str | None, options: dict, figures: bool) -> dict:
    """Each variant's keys of its campaign, tornado and analysis stages (the inputs they hash)."""
    keys: dict[str, dict[str, str]] = {}
    for name, c in configs.items():
        campaign_key = stage_key(c.campaign.config_hash(), inputs_of(flight_spec(c.campaign)), repr(flyer))
        keys[name] = {"campaign": campaign_key,
                      "tornado": stage_key(c.tornado.to_dict(), inputs_of(tornado_flight(c.tornado)), repr(flyer)),
                      "analysis": stage_key(campaign_key, None, POOR_FRACTION, None, options, figures)}
    return keys


def run_robustness(
    variants: VariantsFile | str | Path | None,
    out_dir: str | Path,
    executor=None,
    *,
    runs: int = DEFAULT_RUNS,
    validation_runs: int = DEFAULT_VALIDATION_RUNS,
    seed: int | None = None,
    quiet: bool = False,
    progress=None,
    analysis_options: dict | None = None,
    announce: Callable[[str], None] | None = None,
) -> RobustnessResult:
    """Run (or resume) the study of every variant of `variants` (a :class:`VariantsFile`, a
    variants file, a shipped name; None: the shipped ``default``) into `out_dir`.

    `runs` Monte Carlo runs per variant, `validation_runs` per validation campaign; `seed` the
    campaigns' and tornadoes' seed (None: the shipped files', 2014, so that the ``default``
    variant is `hfsim paper`'s study). `executor` flies everything (default: local processes,
    one per core, started and stopped here); one progress bar (`progress`, or the study's own
    unless `quiet`) counts every flight. The variants file's `flyer` replaces the JSBSim flight
    (tests); `analysis_options` are passed to :func:`hfsim.analysis.analyze` (``figures=False``:
    no figures of the analyses and validations, for tests), the same for every variant (default:
    the analysis's defaults, as `hfsim paper`). `announce(text)` is told each stage as it starts.
    """

    vf = variants if isinstance(variants, VariantsFile) else load_variants(variants)
    checked = RobustnessSettings(runs=runs, validation_runs=validation_runs, seed=seed)
    runs, validation_runs, seed = checked.runs, checked.validation_runs, checked.seed
    options = dict(analysis_options or {})
    figures = bool(options.pop("figures", True))
    out = check_output_folder("--out", out_dir)
    out.mkdir(parents=True, exist_ok=True)
    say = announce or (lambda text: None)
    folders = {v.name: out / "variants" / v.name for v in vf.variants}
    configs = {v.name: prepare_variant(v, folders[v.name], runs=runs, seed=seed, flyer=vf.flyer) for v in vf.variants}
    records = {name: StageRecord(folder) for name, folder in folders.items()}
    for folder in folders.values():
        folder.mkdir(parents=True, exist_ok=True)

    with contextlib.ExitStack() as stack:
        if executor is None:
            executor = stack.enter_context(LocalExecutor())
        bar = progress or stack.enter_context(
            CampaignProgress("robustness", planned_flights(configs, validation_runs), quiet=quiet))
        study = _Variants(configs, folders, records, _stage_keys(configs, vf.flyer, options, figures), executor, bar,
                          say, options, figures, validation_runs)
        for run_stage in (study.campaign, study.tornado, study.analysis, study.sensitivity, study.validation):
            run_stage()  # STUDY_STAGES, in order
    seconds = study.seconds

    # 6. findings, checks, report
    t0 = time.perf_counter()
    say("findings and report")
    result = _findings(out, vf, folders, seconds, settings={
        "runs": runs, "validation_runs": validation_runs, "seed": seed, "poor_fraction": POOR_FRACTION,
        "analysis_options": options, "variants_file": vf.source})
    seconds["findings"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    report = write_robustness_report(result, out / "report")
    seconds["report"] = time.perf_counter() - t0
    result = replace(result, report=report, seconds=dict(seconds))
    write_json_atomic(result.to_dict(), out / SUMMARY_JSON)
    return result


def _write_tornado(result, folder: Path, write_tornado) -> None:
    """tornado.csv and tornado.png; only the CSV where the baseline flight departed (the figure
    has no baseline to draw the bars from)."""
    if math.isfinite(result.baseline_fpi_m):
        write_tornado(result, folder)
        return
    log.warning("tornado of %s: the baseline flight departed; no swing can be measured (tornado.csv only)", folder)
    write_text_atomic(result.to_frame().to_csv(index=False), folder / TORNADO_CSV)


def _unlabelled(campaign_dir: Path) -> str | None:
    """Why the campaign's runs cannot be labelled good and poor at :data:`POOR_FRACTION` (more
    of them departed than that fraction, say), or None when they can."""
    runs = read_runs(campaign_dir, columns=["status", "fpi_m"]).to_pandas()
    try:
        fpm_at_poor_fraction(runs, POOR_FRACTION)
    except DatasetError as exc:
        return str(exc)
    return None


def _sensitivity(campaign_dir: Path):
    """The sensitivity stage's indices (None: too few runs, or a sample the method cannot fit)."""
    try:
        return sensitivity_indices(campaign_dir, seed=0)
    except (HfsimError, ValueError, ArithmeticError) as exc:  # SALib's numerics on a degenerate sample
        log.warning("no from-data indices of %s: %s", campaign_dir, exc)
        return None


def _findings(out: Path, vf: VariantsFile, folders: dict[str, Path], seconds: dict, settings: dict) -> RobustnessResult:

    found = {v.name: study_findings(folders[v.name], variant=v.name) for v in vf.variants}
    findings = pd.DataFrame([f.row for f in found.values()], columns=FINDINGS_COLUMNS)
    ranks = pd.concat([f.ranks for f in found.values()], ignore_index=True)
    checks_names = [v.name for v in vf.variants if v.is_check]
    across = across_variants(findings, checks=checks_names)
    rows = []
    compared = ["kde_top3", "tornado_order", "gsa_top3"] + [c for c in FINDINGS_COLUMNS if c.startswith("agrees_")]
    for v in vf.variants:
        if not v.is_check:
            continue
        diff = compare_runs(folders[v.name], folders[v.numerical_check_of])
        mine = found[v.name].row
        ref = found[v.numerical_check_of].row
        changed = [c for c in compared if mine[c] != ref[c]]
        rows.append({"variant": v.name, "reference": v.numerical_check_of, "settings": v.settings_text(), **diff,
                     "findings_same": not changed, "findings_changed": ", ".join(changed),
                     "departed_fraction_change": mine["departed_fraction"] - ref["departed_fraction"],
                     "good_ratio_paper_change": mine["good_ratio_paper"] - ref["good_ratio_paper"],
                     "good_ratio_oblique_change": mine["good_ratio_oblique"] - ref["good_ratio_oblique"]})
    checks = pd.DataFrame(rows)
    findings.to_csv(out / FINDINGS_CSV, index=False)
    ranks.to_csv(out / RANKS_CSV, index=False)
    across.to_csv(out / ACROSS_CSV, index=False)
    checks.to_csv(out / CHECKS_CSV, index=False)
    return RobustnessResult(out, vf, findings, ranks, across, checks, settings=settings, seconds=dict(seconds))
