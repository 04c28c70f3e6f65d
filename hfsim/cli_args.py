"""Command-line pieces that several commands share: typed arguments with the error template's
wording, and the flags that choose where runs are flown."""

from __future__ import annotations

import argparse
import importlib
import math
from dataclasses import dataclass
from pathlib import Path

from .errors import ConfigError, check_output_folder, first_existing, why_unwritable
from .schema import MANIFEST_NAME
from .seeds import MAX_SEED  # re-exported for the CLIs

__all__ = ["MAX_SEED", "SIZE_LIMITS", "SizeLimit", "fpm", "integer", "number", "real", "seed_type", "size",
           "output_folder", "output_file", "refuse_inside", "refuse_unused", "given"]


def integer(minimum: int, maximum: int | None = None):
    """An argparse type: an integer >= `minimum` (and <= `maximum`), e.g. ``must be an integer
    >= 1; got '0'``."""
    bound = f">= {minimum}" + ("" if maximum is None else f" and <= {maximum}")

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < minimum or (maximum is not None and value > maximum):
            raise argparse.ArgumentTypeError(f"must be an integer {bound}; got {text!r}")
        return value

    parse.minimum, parse.maximum = minimum, maximum
    return parse


# --- the upper bound of every size flag, in one table ------------------------------------------

@dataclass(frozen=True)
class SizeLimit:
    """The fixed upper bound of one kind of size flag, and what it stands for (memory, flights)."""

    maximum: int
    means: str
    """What the bound stands for, for the docs (docs/guide/flags.md is generated from it)."""


SIZE_LIMITS: dict[str, SizeLimit] = {
    "runs": SizeLimit(10_000_000, "flights of one campaign (campaign.runs' own bound): its design is "
                      "0.5 GB (6 factors of 8 bytes a run) and its runs table about 3 GB in memory"),
    "study-runs": SizeLimit(1_000_000, "flights of each campaign of a study (paper, robustness, validate, identify): "
                            "about 0.3 GB of runs rows per campaign"),
    "budget": SizeLimit(10_000, "flights of a boundary study: its Gaussian process holds a budget x budget "
                        "kernel matrix, 0.8 GB at the bound"),
    "batch": SizeLimit(10_000, "flights of one round of an adaptive study (boundary, ak-subset)"),
    "candidates": SizeLimit(1_000_000, "points of a surrogate's candidate pool: 48 MB of factor values, "
                            "each predicted against every training flight"),
    "sobol-n": SizeLimit(2**19, "Saltelli base sample: 8 N flights (4.2e6), or 14 N (7.3e6) with "
                         "--second-order, within a campaign's 1e7"),
    "trajectories": SizeLimit(1_000_000, "Morris trajectories: 7 R flights (7e6), within a campaign's 1e7"),
    "levels": SizeLimit(20, "Morris grid levels (the design's own bound)"),
    "per-level": SizeLimit(1_000_000, "samples of one subset-simulation level: flights (subset) or "
                           "surrogate samples (ak-subset), 48 MB of factor values a level"),
    "max-flights": SizeLimit(10_000_000, "flights of a reliability study, within a campaign's 1e7"),
    "repeats": SizeLimit(1000, "independent runs of a reliability study (subset, nais), each a whole estimate"),
    "bootstrap": SizeLimit(100_000, "bootstrap resamples of the ranking: each a pass over the runs"),
    "permutations": SizeLimit(1_000_000, "permutations of the ranking's test: each a pass over the runs"),
    "feature-repeats": SizeLimit(1000, "extra-trees fits of the feature scores"),
    "box-index": SizeLimit(100_000, "a step of PRIM's peeling trajectory (far more than it has)"),
    "workers": SizeLimit(4096, "worker processes or Dask workers (the executors' MAX_WORKERS)"),
    "runs-per-task": SizeLimit(100_000, "runs of one task (the executors' MAX_RUNS_PER_TASK): a worker loses at most "
                              "one task when it dies"),
}
"""Every size flag's upper bound: checked when the flag is parsed, before anything is allocated,
in one line naming the flag and the bound. The docs' flag tables are generated from this table
(``python scripts/flags_doc.py``) and a test holds every verb's size flags to it."""


def size(name: str, minimum: int = 1):
    """The argparse type of a size flag: an integer >= `minimum` and <= the bound of `name` in
    `SIZE_LIMITS` (``argument --runs: must be an integer >= 1 and <= 10000000; got 'x'``)."""
    parse = integer(minimum, SIZE_LIMITS[name].maximum)
    parse.size_limit = name
    parse.__name__ = name
    return parse




def seed_type():
    """An argparse type: a seed, an integer from 0 to MAX_SEED."""
    return integer(0, MAX_SEED)


def real(text: str) -> float:
    """An argparse type: any float, nan and inf included (the caller checks its range)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number; got {text!r}") from None


def number(requirement: str, ok):
    """An argparse type: a float for which ``ok(value)`` holds (``must be <requirement>; got 'x'``)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = None
        if value is None or not ok(value):
            raise argparse.ArgumentTypeError(f"must be {requirement}; got {text!r}")
        return value

    return parse


fpm = number("a finite number > 0 [m]", lambda v: math.isfinite(v) and v > 0)
"""The argparse type of a study's ``--fpm``: a flight performance margin [m]."""


def output_folder(flag: str = "--out"):
    """An argparse type: a folder hfsim can write (checked before any work is done)."""

    def parse(text: str) -> str:
        try:
            check_output_folder(flag, text)
        except ConfigError as exc:
            message = str(exc)
            raise argparse.ArgumentTypeError(message[len(flag) + 1:] if message.startswith(flag) else message) from None
        return text

    return parse


# --- flags that do nothing in the mode given -----------------------------------------------------

def given(args: argparse.Namespace, dest: str) -> bool:
    """Whether the flag of `dest` was written on the command line (not left at its default).
    ``hfsim.cli.OneLineParser`` records the flags written in ``args.given``."""
    return dest in getattr(args, "given", {})


def refuse_unused(args: argparse.Namespace, dest: str, why: str) -> None:
    """Refuse a flag written in a mode where it does nothing, in one line:
    ``--max-flights does nothing without --target-cov (...); drop it``."""
    if given(args, dest):
        flag = args.given[dest]
        raise ConfigError(f"{flag} does nothing {why}; drop it")


def output_file(flag: str, path) -> None:
    """Check, before any work, that hfsim can write the file `path` (replace it atomically: the
    first folder that exists above it is writable; it is not a folder, nor under a file)."""

    path = Path(path).expanduser()
    if path.is_dir():
        raise ConfigError(f"{flag} must be a file, not a folder; got {str(path)!r}")
    existing = first_existing(path.parent)
    if not existing.is_dir():
        raise ConfigError(f"{flag} must be a file hfsim can write, not under the file {str(existing)!r}; "
                          f"got {str(path)!r}")
    why = why_unwritable(existing)
    if why:
        raise ConfigError(f"{flag} must be a file in a folder hfsim can write ({why}: {str(existing)!r}); "
                          f"got {str(path)!r}")


def refuse_inside(flag: str, out, dataset) -> None:
    """Refuse an output folder that is the dataset folder `dataset` or inside it (a report
    written into a dataset it reads): one line naming `flag`. A folder that is no dataset is left
    to the dataset reader's own error."""

    if not (Path(dataset).expanduser() / MANIFEST_NAME).is_file():
        return
    out_path, data_path = Path(out).expanduser().resolve(), Path(dataset).expanduser().resolve()
    if out_path == data_path or data_path in out_path.parents:
        raise ConfigError(f"{flag} must be a folder outside the dataset {str(dataset)!r}, which is read, "
                          f"never written; got {str(out)!r}")


def __getattr__(name: str):
    """The executor flags' old home (``add_executor_arguments``, ``executor_from_args``): they are
    :mod:`hfsim.settings`'s now; kept here for one release for code written against it."""
    if name in ("add_executor_arguments", "executor_from_args"):
        return getattr(importlib.import_module("hfsim.settings"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
