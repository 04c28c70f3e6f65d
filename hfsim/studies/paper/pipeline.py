"""`hfsim paper`: the whole study of Yang et al. (2014) in one command, with a report.

Stages, in order, each in its own sub-folder of ``DIR``:

1. ``campaign/``   the Table 1 Monte Carlo campaign (``data/campaigns/paper.toml``, 500 runs);
2. ``tornado/``    the one-at-a-time sensitivity of Table 2 (Fig 3), a dataset of its own;
3. ``analysis/``   FPL labels, KDE ranking, k-NN maps, the good-region box (Figs 4-7);
4. ``validation/`` a new campaign with the top factors drawn inside the box (Fig 8);
5. ``report/``     ``index.html`` and its figures.

Every stage is resumable: the campaigns continue where they stopped (their datasets know which
runs are missing), and a finished stage is recorded in ``DIR/stages.json`` with the key of its
inputs, so running the command again reuses it. Changing an input (``--runs``, ``--fpm``) redoes
that stage and the ones after it. One executor flies every stage: its worker processes start,
and build their JSBSim model, once.

FPM default: the median FPI of the Monte Carlo campaign (``poor_fraction = 0.5``). The paper
does not give its FPM. The FPI of the Table 1 population is unimodal and right-skewed with no gap
to put a margin in, so hfsim takes the margin that splits the population into equal classes:
"good" means flying better than the median pilot of the population, and balanced classes give
the KDE comparison and the k-NN classifier the most power.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from ...analysis import analyze, read_region, write_region_validations, write_report
from ...campaign import LocalExecutor
from ...campaign.config import load_campaign
from ...campaign.progress import CampaignProgress
from ...campaign.run import run_campaign
from ...errors import DatasetError, check_output_folder
from ...files import BOX_JSON, INDEX_HTML, REGION_OBLIQUE_JSON, REGION_PAPER_JSON, SUMMARY_MD, write_text_atomic
from ..gsa.study import indices_from_data, write_gsa
from ..tornado import load_tornado, run_tornado, tornado_points, write_tornado
from ..tornado.config import study_tornado
from ..validation import run_region_validations
from .report import write_paper_report
from .settings import PaperSettings, StudySettings
from .stages import STAGES, STAGE_TITLES, StageRecord, stage_key

__all__ = ["STAGES", "STAGE_TITLES", "run_paper", "run_study"]

log = logging.getLogger(__name__)


VALIDATED_REGIONS = {"prim": BOX_JSON, "paper": REGION_PAPER_JSON, "oblique": REGION_OBLIQUE_JSON}
"""The regions `hfsim paper` validates side by side, and the analysis's files that hold them."""

SENSITIVITY_METHODS = ("hdmr", "rbd-fast")
"""The given-data method of the sensitivity stage, and its fallback below HDMR's 300 runs. HDMR
with departures by rank: its top three are stable over seeds on the paper campaign, it separates
the influential factors (intervals clear of 0) from the others, and it takes a second."""

Announce = Callable[[int, str, str], None]
"""announce(stage number, stage name, what happens: 'running' | 'reused'), for a log."""


def given_data_indices(campaign_dir: Path, indices_from_data):
    """The campaign's global sensitivity indices by HDMR (RBD-FAST below its minimum runs)."""
    try:
        return indices_from_data(campaign_dir, SENSITIVITY_METHODS[0], seed=0, departed="rank")
    except DatasetError:
        log.info("sensitivity: too few runs for HDMR; using RBD-FAST")
        return indices_from_data(campaign_dir, SENSITIVITY_METHODS[1], seed=0, departed="rank")


def run_study(out_dir: str | Path, config: str | Path, settings: StudySettings | None = None, executor=None, *,
              quiet: bool = False, announce: Announce | None = None) -> Path:
    """`hfsim study`: the whole study (:func:`run_paper`'s stages) of any campaign config; the
    tornado from its ``[tornado]`` section or its population (:func:`study_tornado`). The
    comparison with the paper's findings is shown for the paper's config only."""
    settings = replace(settings or StudySettings(), campaign=str(config), tornado=None)
    return run_paper(out_dir, settings, executor, quiet=quiet, announce=announce)


def run_paper(
    out_dir: str | Path,
    settings: PaperSettings | None = None,
    executor=None,
    *,
    quiet: bool = False,
    announce: Announce | None = None,
) -> Path:
    """Run (or resume) the whole study into `out_dir`; return the report's index.html.

    `executor` flies every stage (default: local processes, one per core, started and stopped
    here). One progress bar counts every flight of the study, its description naming the
    stage; `quiet` hides it.
    """
    settings = settings or PaperSettings()
    out = check_output_folder("--out", out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stages = StageRecord(out)
    say = announce or (lambda i, name, what: None)

    config = load_campaign(settings.campaign).replace(runs=settings.runs)
    tornado_config = study_tornado(settings.campaign, settings.tornado, config)
    tornado_flights = len(tornado_points(tornado_config)) * tornado_config.flights_per_point
    flights = {"campaign": settings.runs, "tornado": tornado_flights,
               "validation": len(VALIDATED_REGIONS) * settings.validation_runs}

    with contextlib.ExitStack() as stack:
        if executor is None:
            executor = stack.enter_context(LocalExecutor())
        bar = stack.enter_context(CampaignProgress("study", sum(flights.values()), quiet=quiet))
        lent = dict(quiet=quiet, progress=bar)  # every stage that flies counts on the one bar

        def stage(name: str, key: str, body: Callable[[], object]) -> None:
            number = STAGES.index(name) + 1
            bar.describe(f"[{number}/{len(STAGES)}] {name}")
            reused = stages.done(name, key)
            say(number, name, "reused" if reused else "running")
            if reused:
                bar.advance(flights.get(name, 0))
            stages.run(name, key, body)

        campaign_dir = out / "campaign"
        stage("campaign", stage_key(config.config_hash()),
              lambda: run_campaign(config, campaign_dir, executor, **lent))
        tornado_dir = out / "tornado"
        stage("tornado", stage_key(tornado_config.to_dict()),
              lambda: write_tornado(run_tornado(tornado_config, tornado_dir, executor, **lent), tornado_dir))

        analysis_dir = out / "analysis"
        analysis_options = {k: v for k, v in (("n_bootstrap", settings.n_bootstrap),
                                              ("n_permutations", settings.n_permutations)) if v is not None}
        analysis_key = stage_key(config.config_hash(), settings.fpm_m, settings.poor_fraction,
                                 settings.box_density, analysis_options)

        def do_analysis():
            result = analyze(
                campaign_dir,
                fpm_m=settings.fpm_m,
                poor_fraction=None if settings.fpm_m is not None else settings.poor_fraction,
                prim_threshold=settings.box_density,
                **analysis_options,
            )
            write_report(result, analysis_dir)

        stage("analysis", analysis_key, do_analysis)

        sensitivity_dir = out / "sensitivity"

        def do_sensitivity():  # the campaign's own runs: no flight
            sensitivity_dir.mkdir(parents=True, exist_ok=True)
            try:
                write_gsa(given_data_indices(campaign_dir, indices_from_data), sensitivity_dir)
            except DatasetError as exc:  # a small campaign: the study goes on without it
                log.warning("no given-data sensitivity: %s", exc)
                write_text_atomic(f"No given-data sensitivity: {exc}\n", sensitivity_dir / SUMMARY_MD)

        stage("sensitivity", stage_key(config.config_hash(), SENSITIVITY_METHODS), do_sensitivity)

        validation_dir = out / "validation"
        # the regions the analysis found (a region it did not find is absent: no box, no band)
        regions = {name: read_region(analysis_dir / file) for name, file in VALIDATED_REGIONS.items()
                   if (analysis_dir / file).is_file()}
        skipped = len(VALIDATED_REGIONS) - len(regions)
        if skipped:
            bar.advance(skipped * settings.validation_runs)

        def do_validation():  # the regions' campaigns fly at once, interleaved on the executor
            rows = run_region_validations(campaign_dir, regions, {n: validation_dir / n for n in regions}, executor,
                                          runs=settings.validation_runs, **lent)
            write_region_validations(rows, validation_dir / "report")

        stage("validation", stage_key(analysis_key, settings.validation_runs,
                                      {n: r.to_dict() for n, r in regions.items()}), do_validation)

        report_dir = out / "report"
        # the report is cheap and shows the stage times: it is written every time
        stages.forget("report")
        stage("report", stage_key(stages.data), lambda: write_paper_report(out, report_dir, settings, stages.data))
    return report_dir / INDEX_HTML
