"""What `hfsim gsa sobol | morris | from-data` can be told: one field per setting
(:mod:`hfsim.studies.core`), and the constants and checks its help and the library share.
Light: the command line is built from it."""

from __future__ import annotations

import argparse
from dataclasses import dataclass

from ...cli_args import SIZE_LIMITS, seed_type, size
from ...errors import ConfigError, check_integer, must_be, unknown_name
from ...seeds import check_seed_value
from ..core import Settings, config_setting, setting

__all__ = ["SOBOL_MIN_N", "MORRIS_MIN_TRAJECTORIES", "MORRIS_MAX_TRAJECTORIES", "FROM_DATA_METHODS", "DEPARTED_RULES",
           "DEFAULT_FROM_DATA_METHOD", "DEFAULT_FROM_DATA_DEPARTED", "check_sobol_n", "check_departed",
           "SobolSettings", "MorrisSettings", "FromDataSettings"]

SOBOL_MIN_N = 64
"""Smallest base sample of a Sobol' design. A confidence half-width near 10 % of an index (the
rule of thumb of SALib's maintainers) usually needs n of 1024 or more."""
MORRIS_MIN_TRAJECTORIES = 10
"""Fewest Morris trajectories (10 to 50 are usual: Campolongo et al. 2007, Saltelli et al. 2008)."""
MORRIS_MAX_TRAJECTORIES = SIZE_LIMITS["trajectories"].maximum
"""7e6 flights for six factors, within a campaign's 1e7 (the CLI's ``SIZE_LIMITS['trajectories']``)."""
FROM_DATA_METHODS = ("delta", "pawn", "rbd-fast", "hdmr")
DEPARTED_RULES = ("cap", "rank")
DEFAULT_FROM_DATA_METHOD = "hdmr"
DEFAULT_FROM_DATA_DEPARTED = "rank"
"""The given-data method and departed rule when not given: HDMR's total indices of the FPI's
ranks (variance-based, so an inert factor's interval contains 0; insensitive to the heavy tail
of the RMSE; under a second per 500 runs). The designs keep ``cap``: Morris's effects stay in
metres."""


def check_sobol_n(n: object, field: str = "n") -> int:
    n = check_integer(field, n, minimum=SOBOL_MIN_N)
    if n & (n - 1):
        lower = 1 << (n.bit_length() - 1)
        raise must_be(field, f"a power of two (Sobol' points balance only there), e.g. {lower} or {2 * lower}", n)
    return n


def check_trajectories(value: object, field: str = "trajectories") -> int:
    return check_integer(field, value, minimum=MORRIS_MIN_TRAJECTORIES)


def check_departed(rule: object, field: str = "departed") -> str:
    if rule not in DEPARTED_RULES:
        raise unknown_name("departed rule", str(rule), DEPARTED_RULES)
    return rule  # type: ignore[return-value]


def _checked(check, flag: str, limit: str, minimum: int):
    """An argparse type that checks the size bound `limit` (cli_args.SIZE_LIMITS), then `check`,
    and words its error as argparse does (``argument --n: must be a power of two ...; got 100``)."""
    bounded = size(limit, minimum)

    def parse(text: str):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer; got {text!r}") from None
        if value > SIZE_LIMITS[limit].maximum:
            bounded(text)  # the bound's own message
        try:
            return check(value)
        except ConfigError as exc:
            message = str(exc)
            head = message.split(" must be ", 1)
            raise argparse.ArgumentTypeError(f"must be {head[1]}" if len(head) == 2 else message) from None

    parse.__name__ = flag.lstrip("-")  # argparse names the type in "invalid <name> value"
    parse.minimum, parse.maximum, parse.size_limit = bounded.minimum, bounded.maximum, limit
    return parse


_DEPARTED_HELP = ("how departed runs (FPI NaN, the worst outcome) enter: cap = at the largest FPI of the ok runs, "
                  "rank = every FPI replaced by its rank in (0, 1], departures above all (default {default})")
_FLY_SEED_HELP = "seed of the design, of every run and of the intervals' bootstrap (default: the campaign's seed)"


def _seed(help: str = _FLY_SEED_HELP):  # noqa: A002
    return setting(None, metavar="S", type=seed_type(), check=check_seed_value, help=help)


def _departed(default: str = "cap"):
    return setting(default, metavar="RULE", check=lambda f, v: check_departed(v, f), help=_DEPARTED_HELP)


@dataclass(frozen=True, kw_only=True)
class SobolSettings(Settings):
    """``hfsim gsa sobol``: a Saltelli design and its Sobol' indices."""

    config: str = config_setting()
    n: int = setting(required=True, metavar="N", type=_checked(check_sobol_n, "--n", "sobol-n", SOBOL_MIN_N),
                     check=lambda f, v: check_sobol_n(v, f),
                     help=f"base sample: a power of two >= {SOBOL_MIN_N} (1024 or more for intervals near 10 %% "
                     "of the indices)")
    second_order: bool = setting(switch=True, help="also the second-order indices S2 (14 N flights instead of 8 N)")
    seed: int | None = _seed()
    departed: str = _departed()


@dataclass(frozen=True, kw_only=True)
class MorrisSettings(Settings):
    """``hfsim gsa morris``: Morris trajectories and their elementary effects."""

    config: str = config_setting()
    trajectories: int = setting(
        required=True, metavar="R", check=lambda f, v: check_trajectories(v, f),
        type=_checked(check_trajectories, "--trajectories", "trajectories", MORRIS_MIN_TRAJECTORIES),
        help=f"number of trajectories, >= {MORRIS_MIN_TRAJECTORIES} (10 to 50 are usual)")
    levels: int = setting(4, metavar="P", type=size("levels", 2),
                          help="probability levels of the grid, even (default {default}: probabilities 0.125, "
                          "0.375, 0.625, 0.875)")
    seed: int | None = _seed()
    departed: str = _departed()


@dataclass(frozen=True, kw_only=True)
class FromDataSettings(Settings):
    """``hfsim gsa from-data``: given-data indices of a campaign dataset."""

    dataset: str = setting(positional=True, metavar="DIR", help="dataset folder of a campaign (read, never written)")
    method: str = setting(DEFAULT_FROM_DATA_METHOD, metavar="M",
                          help=f"one of {', '.join(FROM_DATA_METHODS)} (default {{default}}); delta needs >= 100 "
                          "usable runs, pawn and rbd-fast 100, hdmr 300")
    allow_nonrandom: bool = setting(switch=True, help="read a dataset that is not a random sample (a file design, "
                                    "another study's runs); its indices then describe those runs, not the population")
    seed: int | None = _seed("seed of the intervals' bootstrap (default 0)")
    departed: str = _departed(DEFAULT_FROM_DATA_DEPARTED)
