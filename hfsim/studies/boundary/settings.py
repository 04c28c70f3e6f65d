"""What `hfsim boundary run` can be told: one field per setting (:mod:`hfsim.studies.core`), and
the constants its help shows. Light: the command line is built from it."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

from ...cli_args import seed_type, size
from ...errors import check_integer, check_number, check_output_folder, must_be, unknown_name
from ...seeds import check_seed_value
from ..core import Settings, config_setting, fpm_setting, setting

__all__ = ["BoundarySettings", "PredictSettings", "DEFAULT_BATCH", "DEFAULT_CANDIDATES", "DEFAULT_LEARNING", "DEFAULT_STOP_U",
           "GOOD_DESIGN_RUNS", "GOOD_LEVEL", "LEARNING_FUNCTIONS"]

LEARNING_FUNCTIONS = ("U", "EFF")
"""The learning functions of :mod:`.active`."""
GOOD_LEVEL = 0.9
"""The good region is {P(good) >= GOOD_LEVEL}. [1]"""
GOOD_DESIGN_RUNS = 300
"""Pilots drawn inside the good region: the design file that validates it."""


def _pair(text: str) -> tuple[str, str]:
    parts = tuple(p.strip() for p in text.split(","))
    if len(parts) != 2 or not all(parts):
        raise argparse.ArgumentTypeError(f"must be two factor names separated by a comma; got {text!r}")
    return parts  # type: ignore[return-value]


def _learning(flag: str, value) -> str:
    if not isinstance(value, str) or value not in LEARNING_FUNCTIONS:
        raise unknown_name("learning function", str(value), LEARNING_FUNCTIONS)
    return value


@dataclass(frozen=True, kw_only=True)
class BoundarySettings(Settings):
    """The settings of a boundary study (:func:`.study.boundary_study`)."""

    config: object = config_setting()
    """A campaign config, a campaign TOML file or a shipped name."""
    fpm_m: float = fpm_setting(help="flight performance margin in metres: a flight is good when ok and FPI <= M")
    """Flight performance margin: a flight is good when ok and FPI <= FPM. [m]"""
    budget: int = setting(required=True, type=size("budget"), metavar="N",
                          check=lambda f, v: check_integer(f, v, minimum=1),
                          help="most flights, the initial design included (>= the initial design: 18 for Table 1)")
    """Most flights, the initial design included (>= `initial`)."""
    batch: int = setting(8, type=size("batch"), metavar="B", check=lambda f, v: check_integer(f, v, minimum=1),
                         help="flights per round after the initial design (default {default}; a multiple of the "
                         "workers keeps them busy)")
    """Flights per round after the initial design (the last round may be smaller)."""
    seed: int | None = setting(None, type=seed_type(), metavar="S", check=check_seed_value,
                               help="seed of the study and of every run (default: the campaign's)")
    learning: str = setting("U", metavar="F", check=_learning,
                            help=f"learning function: {' or '.join(LEARNING_FUNCTIONS)} (default {{default}})")
    """``"U"`` or ``"EFF"`` (see :mod:`.active`)."""
    initial: int | None = setting(None, type=size("budget", 2), metavar="N",
                                  check=lambda f, v: check_integer(f, v, minimum=2),
                                  help="flights of the initial Latin hypercube (default 3 per random factor, at least 10)")
    candidates: int = setting(100_000, type=size("candidates", 100), metavar="N",
                              check=lambda f, v: check_integer(f, v, minimum=100),
                              help="size of the candidate pool of the population (default {default})")
    """Candidate pool of the population on which P(poor) is estimated and the next flights chosen."""
    reference: object = setting(None, metavar="DIR",
                                help="a Monte Carlo campaign dataset of the same population: its k-NN map beside the "
                                "learned one, and its P(poor) and the surrogate's balanced accuracy on it in "
                                "summary.json (default: none; the map shows the k-NN map of the study's own flights)")
    map_factors: tuple[str, str] | None = setting(
        None, type=_pair, metavar="A,B",
        help="the two factors of the boundary map (default: pitch_observation_error_rad,elevator_motor_error_deg)")
    stop_u: float = setting(2.0, cli=False, check=lambda f, v: check_number(f, v, low=0.0, low_open=True),
                            help="stop before the budget once every candidate's label is known with U >= stop_u")


def _prediction_file(flag: str, value) -> str:
    """A .parquet or .csv file hfsim can write (checked before anything is read)."""
    out = Path(value)
    if out.suffix.lower() not in (".parquet", ".csv"):
        raise must_be(flag, "a .parquet or .csv file", str(out))
    if out.is_dir():
        raise must_be(flag, "a file, not a folder", str(out))
    check_output_folder(flag, out.parent if str(out.parent) else ".")
    return value


@dataclass(frozen=True, kw_only=True)
class PredictSettings(Settings):
    """``hfsim boundary predict``: which study predicts, where, and into which file."""

    dir: str = setting(positional=True, metavar="DIR", help="the folder of a finished hfsim boundary run")
    points: str = setting(positional=True, metavar="POINTS", help="Parquet or CSV file of factor values, one point a row")
    out: str = setting(required=True, metavar="PRED", check=_prediction_file,
                       help="file to write: .parquet or .csv, the rows of POINTS with p_good and label")


DEFAULT_BATCH = BoundarySettings.batch
DEFAULT_CANDIDATES = BoundarySettings.candidates
DEFAULT_LEARNING = BoundarySettings.learning
DEFAULT_STOP_U = BoundarySettings.stop_u
