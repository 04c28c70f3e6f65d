"""Validation campaigns (Fig 8): flights drawn inside a good region, judged against its claims.

A region (a PRIM ``box.json``, the paper's box, an oblique ``region_oblique.json``, any
"hfsim-region" file) says "inside me, this share of flights is good" twice: its density on the
runs it was found on (in sample) and on runs held out of its fitting (cross-validated). A
validation campaign draws new pilots from the original campaign's population restricted to the
region (:func:`hfsim.analysis.sample_region`, by rejection; ``mode="uniform"`` draws uniformly
over the region instead), flies them with :func:`hfsim.campaign.fly_tasks` into a dataset of its
own, and :func:`hfsim.analysis.validate_region` compares its good ratio, with a binomial
interval, against both densities, never against the population.

The validation dataset resumes like any other; its config pins the region, the original
campaign, the number of runs, the seed and the sampling mode.
"""

from __future__ import annotations

import contextlib
import logging
import math
import sys
from dataclasses import dataclass
from pathlib import Path

from ..cli_args import fpm, output_folder, refuse_unused, seed_type, size
from ..errors import ConfigError, check_integer, must_be, unknown_name
from ..seeds import check_seed_value
from .core import (ExecutorSettings, Settings, add_command, executor_from_args, from_args, out_flag, part, setting,
                   verbose_flag)

__all__ = ["SAMPLING_MODES", "run_region_validation", "run_region_validations", "validation_spec",
           "validation_tasks", "register"]

log = logging.getLogger(__name__)

SAMPLING_MODES = ("population", "uniform")
VALIDATION_STREAM = 0x76616C69
"""Second entropy word of a validation's sampling stream (ASCII 'vali'), apart from run seeds."""


def _original(original):
    """The original campaign's dataset and config."""
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from ..campaign.config import CampaignConfig
    from ..dataset import Dataset, load_dataset

    dataset = original if isinstance(original, Dataset) else load_dataset(original)
    layout = {k: v for k, v in (dataset.config or {}).items() if k in ("campaign", "output", "factors", "pilot")}
    if "campaign" not in layout:
        raise must_be(f"manifest of {str(dataset.path)!r}", "that of a campaign (with its population)", "none")
    return dataset, CampaignConfig.from_dict(layout, base_dir=dataset.manifest.get("config_dir"))


def validation_spec(config, region, *, runs: int, seed: int, mode: str, original_hash: str):
    """The dataset a validation campaign writes: the original population and flight, the region."""
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from ..campaign.run import flight_spec
    from ..campaign.store import DatasetSpec

    name = f"{config.name}-validation-{region.name}"
    data = config.replace(name=name, runs=runs, seed=seed).to_dict()
    data["validation"] = {"region": region.to_dict(), "runs": runs, "seed": seed, "mode": mode,
                          "original_config_hash": original_hash}
    return DatasetSpec.for_flight("validation", name, data, flight_spec(config), runs_total=runs, seed=seed)


def validation_tasks(original, region, *, runs: int = 300, seed: int | None = None, mode: str = "population",
                     fpm_m: float | None = None):
    """The dataset spec and the runs of a validation campaign inside `region`: ``(spec, tasks)``.

    `original` is the dataset the region was found on (its population and flight are reused);
    `region` a Region, a Box or a region file's path. `seed` defaults to the original's + 1, so
    the pilots are new.
    """
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    import numpy as np

    from ..analysis import as_region, read_region, sample_region
    from ..campaign.worker import RunTask

    if mode not in SAMPLING_MODES:
        raise unknown_name("sampling mode", str(mode), SAMPLING_MODES)
    runs = check_integer("runs", runs, minimum=1, maximum=1_000_000)
    region = read_region(region) if isinstance(region, (str, Path)) else as_region(region)
    if (region.fpm_m if fpm_m is None else fpm_m) is None:
        raise must_be("--fpm", f"given: region {region.name!r} carries no FPM", None)
    dataset, config = _original(original)
    seed = config.seed + 1 if seed is None else check_seed_value("seed", seed)
    spec = validation_spec(config, region, runs=runs, seed=seed, mode=mode,
                           original_hash=str(dataset.manifest.get("config_hash", "")))
    rng = np.random.default_rng(np.random.SeedSequence([seed, VALIDATION_STREAM]))
    x = sample_region(region, config.factors, runs, rng, mode=mode).to_numpy(float)
    tasks = [RunTask(run_id=i, factors=tuple(float(v) for v in row), seed_entropy=seed, spawn_key=(i,), spec=spec.flight)
             for i, row in enumerate(x)]
    return region, spec, tasks


def run_region_validations(
    original,
    regions: dict,
    out_dirs: dict,
    executor=None,
    *,
    runs: int = 300,
    seed: int | None = None,
    mode: str = "population",
    fpm_m: float | None = None,
    quiet: bool = False,
    progress=None,
) -> list:
    """Fly one validation campaign per region, all at once on one executor (each into its own
    resumable dataset, ``out_dirs[name]``); return their
    :class:`~hfsim.analysis.validation.RegionValidation` rows, in the order of `regions`."""
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from ..analysis import validate_region
    from ..campaign import LocalExecutor
    from ..campaign.fly import fly_batches
    from ..campaign.progress import CampaignProgress
    from ..campaign.store import DatasetWriter

    planned = {name: validation_tasks(original, region, runs=runs, seed=seed, mode=mode, fpm_m=fpm_m)
               for name, region in regions.items()}
    with contextlib.ExitStack() as stack:
        if executor is None:
            executor = stack.enter_context(LocalExecutor())
        bar = progress or stack.enter_context(CampaignProgress("validation", runs * len(planned), quiet=quiet))
        batches = []
        for name, (region, spec, tasks) in planned.items():
            log.info("validation of region %s: %d runs (%s sampling) into %s", name, runs, mode, out_dirs[name])
            batches.append((tasks, stack.enter_context(DatasetWriter(Path(out_dirs[name]), spec))))
        fly_batches(batches, executor, progress=bar)
    return [validate_region(region, out_dirs[name], fpm_m=fpm_m) for name, (region, _, _) in planned.items()]


def run_region_validation(original, region, out_dir: str | Path, executor=None, **kwargs):
    """Fly a validation campaign inside `region` into `out_dir` (or resume it); return its
    :class:`~hfsim.analysis.validation.RegionValidation`. Keywords as
    :func:`run_region_validations`."""
    return run_region_validations(original, {"region": region}, {"region": out_dir}, executor, **kwargs)[0]


# --- command line: hfsim validate ---------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class ValidateSettings(Settings):
    """``hfsim validate DIR --region FILE --out DIR2``: what is flown inside which region."""

    dataset: str = setting(positional=True, metavar="DIR", help="the original campaign's dataset folder")
    region: str = setting(required=True, metavar="FILE", aliases=("--box",),
                          help="region file: box.json, region_oblique.json, region_paper.json (hfsim analyze)")
    analyze_only: bool = setting(switch=True, help="--out is an existing dataset: fly nothing, only compare")
    fpm_m: float | None = setting(None, flag="--fpm", metavar="M", unit="m", type=fpm,
                                  help="FPM [m] (default: the region's)")
    mode: str = setting("population", choices=SAMPLING_MODES,
                        help="population: the population restricted to the region (default); uniform: uniform over it")
    runs: int = setting(300, metavar="N", type=size("study-runs"), help="runs of the validation campaign (default {default})")
    seed: int | None = setting(None, metavar="S", type=seed_type(), help="seed (default: the original campaign's + 1)")
    report: str | None = setting(None, metavar="DIR", type=output_folder("--report"),
                                 help="where to write validations.csv and the figure (default: DIR/report of --out)")
    allow_nonrandom: bool = setting(switch=True, help="validate against a dataset that is not a random sample of its "
                                    "population (its in-sample densities are then not the population's; the summary "
                                    "says so)")


def register(subparsers) -> None:
    add_command(
        subparsers, "validate",
        help="fly a campaign inside a good region and compare its good ratio with the region's claims (Fig 8)",
        description="Fly a validation campaign whose pilots are drawn from the original campaign's "
        "population restricted to a region (a box.json, region_oblique.json or any region file of "
        "hfsim analyze), then compare its good ratio, with a binomial interval, against the region's "
        "density in sample and held out.",
        flags=(part(ValidateSettings, only=("dataset", "region")), out_flag("validation dataset folder (resumable)"),
               part(ValidateSettings, skip=("dataset", "region", "allow_nonrandom")), ExecutorSettings,
               part(ValidateSettings, only=("allow_nonrandom",)), verbose_flag()), func=cmd_validate)


def cmd_validate(args) -> int:
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from ..analysis import read_region, validate_region, write_region_validations

    if args.analyze_only:
        for dest in ("runs", "seed", "mode", "workers", "scheduler", "dask_local"):
            refuse_unused(args, dest, "with --analyze-only (it flies nothing)")
    v = from_args(ValidateSettings, args)
    region = read_region(v.region)
    if region.fpm_m is None and v.fpm_m is None:
        raise ConfigError(f"--fpm must be given: region file {v.region!r} carries no FPM")
    out = Path(args.out)
    # on use: `hfsim --help` imports nothing heavy (tests/test_architecture.py)
    from ..dataset import check_random_sample

    original, _ = _original(args.dataset)  # a bad original dataset is refused before any process starts
    note = check_random_sample(original.manifest, args.dataset, "hfsim validate", allow_nonrandom=args.allow_nonrandom)
    if args.analyze_only:
        validation = validate_region(region, out, fpm_m=v.fpm_m)
    else:
        with executor_from_args(args) as executor:
            validation = run_region_validation(v.dataset, region, out, executor, runs=v.runs, seed=v.seed,
                                               mode=v.mode, fpm_m=v.fpm_m, quiet=args.quiet)
    report = Path(v.report) if v.report else out / "report"
    files = write_region_validations([validation], report)
    if note:
        with open(files["summary"], "a", encoding="utf-8") as fh:
            fh.write(f"\n**Not a random sample**: {note}.\n")
        print(f"note: {note}")
    r = validation.row()

    def f(x, spec=".3f"):
        return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)

    print(f"region {r['region']}: {r['restrictions']}")
    print(f"{r['good']}/{r['runs']} good = {f(r['good_ratio'])} [{f(r['ci_low'])}, {f(r['ci_high'])}] "
          f"({r['interval']}); claimed density {f(r['density_in_sample'])} in sample, "
          f"{f(r['density_held_out'])} [{f(r['claim_low'])}, {f(r['claim_high'])}] held out: the claim "
          f"{'holds' if r['claim_holds'] else 'is not borne out'} (predicted {f(r['predicted_low'])} to "
          f"{f(r['predicted_high'])} at {r['runs']} runs, p {f(r['p_value_claim'], '.2g')})")
    print(f"wrote {report}", file=sys.stdout)
    return 0
