"""Command-line pieces that several commands share: typed arguments with the error template's
wording, and the flags that choose where runs are flown."""

from __future__ import annotations

import argparse
import math

__all__ = ["MAX_SEED", "fpm", "integer", "number", "real", "seed_type", "output_folder", "add_executor_arguments",
           "executor_from_args"]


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

    return parse


MAX_SEED = 2**63 - 1
"""The largest seed hfsim accepts (it is stored as the entropy of every run's SeedSequence)."""


def seed_type():
    """An argparse type: a seed, an integer from 0 to 2**63 - 1."""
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
        from .errors import ConfigError, check_output_folder

        try:
            check_output_folder(flag, text)
        except ConfigError as exc:
            message = str(exc)
            raise argparse.ArgumentTypeError(message[len(flag) + 1:] if message.startswith(flag) else message) from None
        return text

    return parse


def add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    """``--workers N | --scheduler ADDR | --dask-local N``, ``--runs-per-task K`` and ``--quiet``."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=integer(1), metavar="N", help="local worker processes (default: one per core)")
    where.add_argument("--scheduler", metavar="ADDR", help="address of a Dask scheduler, tcp://HOST:PORT")
    where.add_argument("--dask-local", type=integer(1), metavar="N", help="start a Dask LocalCluster of N workers")
    parser.add_argument("--runs-per-task", type=integer(1), metavar="K",
                        help="runs flown by one task of a worker (default: about 2 s of flying, at most "
                             "a half of the runs per worker of each batch)")
    parser.add_argument("--quiet", action="store_true", help="no progress display")


def executor_from_args(args: argparse.Namespace):
    """The executor the ``--workers | --scheduler | --dask-local`` and ``--runs-per-task`` flags ask
    for (not started)."""
    from .campaign.executors import make_executor

    return make_executor(workers=args.workers, scheduler=args.scheduler, dask_local=args.dask_local,
                         runs_per_task=getattr(args, "runs_per_task", None))
