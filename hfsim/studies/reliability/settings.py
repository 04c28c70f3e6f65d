"""What `hfsim reliability run` can be told: one field per setting (:mod:`hfsim.studies.core`), and
the defaults its help shows and the estimators use. Light: the command line is built from it."""

from __future__ import annotations

from dataclasses import dataclass

from ...cli_args import number, seed_type, size
from ...errors import check_integer, check_number, unknown_name
from ...seeds import check_seed_value
from ..core import Settings, config_setting, fpm_setting, setting

__all__ = ["METHODS", "METHOD_DEFAULTS", "MethodDefaults", "DEFAULT_P0", "DEFAULT_PER_LEVEL", "DEFAULT_MAX_FLIGHTS", "DEFAULT_AK_TARGET_COV",
           "DEFAULT_AK_BATCH", "MAX_REPEATS", "ReliabilitySettings"]

@dataclass(frozen=True)
class MethodDefaults:
    """What an estimator of ``--method`` uses when the flags do not say."""

    per_level: int
    """Samples per level: flights (subset, nais), surrogate samples (ak-subset)."""
    max_flights: int
    """The flight budget (subset and nais: only with a target CoV or repeats)."""


METHOD_DEFAULTS = {
    "subset": MethodDefaults(per_level=500, max_flights=20_000),
    "ak-subset": MethodDefaults(per_level=150_000, max_flights=1000),
    "nais": MethodDefaults(per_level=1000, max_flights=20_000),
    "ak-sys": MethodDefaults(per_level=150_000, max_flights=1000),
}
"""The estimators of ``--method`` and their defaults: a method more is one line here, and its
branch in :mod:`.study`."""
METHODS = tuple(METHOD_DEFAULTS)
DEFAULT_PER_LEVEL = {method: d.per_level for method, d in METHOD_DEFAULTS.items()}
DEFAULT_MAX_FLIGHTS = {method: d.max_flights for method, d in METHOD_DEFAULTS.items()}
DEFAULT_P0 = 0.1
"""Conditional probability of each intermediate level of subset simulation. [1]"""
DEFAULT_AK_TARGET_COV = 0.1
"""ak-subset's total CoV aimed at when none is given. [1]"""
DEFAULT_AK_BATCH = 10
"""AK subset's flights per round by default (pinned in the manifest: a resume must ask the same
batches). At least the number of workers; on real flights, where each round's surrogate run
costs about as much as ten flights on two cores, a larger batch spends less time per flight."""
MAX_REPEATS = 1000
"""Most independent runs of subset or nais."""


def _method(flag: str, value) -> str:
    if not isinstance(value, str) or value not in METHODS:
        raise unknown_name("method", str(value), METHODS)
    return value


def _open_unit(flag: str, value) -> float:
    return check_number(flag, value, low=0.0, high=1.0, low_open=True, high_open=True)


@dataclass(frozen=True, kw_only=True)
class ReliabilitySettings(Settings):
    """The settings of a reliability study (:func:`.study.reliability_study`)."""

    config: object = config_setting()
    """A campaign config, a campaign TOML file or a shipped name."""
    fpm_m: float = fpm_setting(help="flight performance margin in metres: a flight fails when its FPI is above it")
    """The flight performance margin: a flight fails when its FPI is above it (or it departs). [m]"""
    region: object = setting(None, metavar="FILE",
                             help="restrict the population to a region: a box.json or a region file of hfsim "
                             "analyze (default: the whole population); the estimate is then P(failure | region)")
    """A region file, a Region or a PRIM Box, or None for the whole population."""
    method: str = setting(
        "subset", metavar="METHOD", check=_method,
        help=f"{', '.join(METHODS)}: subset simulation on the margin score, subset simulation on a "
        "Gaussian-process surrogate of the FPI that flies only the points it is unsure of, or nonparametric "
        "adaptive importance sampling on the margin score (recommended where departures matter), or one "
        "Gaussian process per failure mode of the margin score (ak-sys: like ak-subset, with its flags; "
        "default {default})")
    repeats: int | None = setting(None, type=size("repeats"), metavar="R",
                                  check=lambda f, v: check_integer(f, v, minimum=1, maximum=MAX_REPEATS),
                                  help="subset and nais: R independent runs (default 1; 4 recommended for nais), "
                                  "the interval from their spread; with --target-cov more are run until it is met")
    screen: str | None = setting(None, metavar="FACTOR",
                                 help="nais: write DIR/reliability/screen_risk.csv and screen_risk.png, "
                                 "P(departure | FACTOR <= x) over x by reweighting the run (no new flights), with "
                                 "the ESS at each x")
    target_cov: float | None = setting(
        None, type=number("a number > 0 and < 1", lambda v: 0 < v < 1), metavar="T", check=_open_unit,
        help="subset: run independent subset simulations of --per-level flights per level until the CoV of their "
        "mean is at most T, or another would pass --max-flights (default: one run). ak-subset: the total CoV "
        "aimed at: flying stops when the surrogate's misclassified probability is at most T/2 of the estimate, "
        "the rest is the sampling CoV of --per-level surrogate samples "
        f"(default {DEFAULT_AK_TARGET_COV:g})")
    per_level: int | None = setting(None, type=size("per-level", 10), metavar="N",
                                    check=lambda f, v: check_integer(f, v, minimum=10),
                                    help="samples per level, >= 10 with p0 N whole: flights for subset "
                                    f"(default {DEFAULT_PER_LEVEL['subset']}) and per iteration for nais (default "
                                    f"{DEFAULT_PER_LEVEL['nais']}), surrogate samples for ak-subset and ak-sys "
                                    f"(default {DEFAULT_PER_LEVEL['ak-subset']})")
    p0: float = setting(DEFAULT_P0, type=number("a number > 0 and <= 0.5", lambda v: 0 < v <= 0.5), metavar="P",
                        check=lambda f, v: check_number(f, v, low=0.0, high=0.5, low_open=True),
                        help="conditional probability of each intermediate level, in (0, 0.5] (default {default})")
    max_flights: int | None = setting(None, type=size("max-flights"), metavar="N",
                                      check=lambda f, v: check_integer(f, v, minimum=1),
                                      help=f"flight budget (default {DEFAULT_MAX_FLIGHTS['subset']} for subset and nais "
                                      f"with --target-cov or --repeats, {DEFAULT_MAX_FLIGHTS['ak-subset']} for "
                                      "ak-subset)")
    batch_size: int | None = setting(None, flag="--batch", type=size("batch"), metavar="N",
                                     check=lambda f, v: check_integer(f, v, minimum=1),
                                     help="ak-subset: flights per round, at least the number of workers "
                                     f"(default {DEFAULT_AK_BATCH})")
    seed: int | None = setting(None, type=seed_type(), metavar="S", check=check_seed_value,
                               help="seed of the estimator and of every run (default: the campaign's seed)")
    max_levels: int | None = setting(None, cli=False, check=lambda f, v: check_integer(f, v, minimum=1, maximum=100),
                                     help="most levels, level 0 included (default: enough to reach P = 1e-10)")
