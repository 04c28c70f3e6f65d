"""What `hfsim paper` (and `hfsim study`) can be told; the defaults reproduce the paper's study.

One field per setting (:mod:`hfsim.studies.core`): the command line's flags, their help and
defaults are made from these fields."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from ...cli_args import SIZE_LIMITS, fpm, number, size
from ...errors import check_integer, check_number
from ..core import Settings, setting

__all__ = ["PaperSettings", "StudySettings", "StudyConfig", "check_study_runs"]

MAX_RUNS = SIZE_LIMITS["study-runs"].maximum


def check_study_runs(flag: str, value) -> int:
    return check_integer(flag, value, minimum=20, maximum=MAX_RUNS)


def _fpm(flag: str, value) -> float:
    return check_number(flag, value, low=0, low_open=True, unit="m")


def _fraction(flag: str, value) -> float:
    return check_number(flag, value, low=0, high=1, low_open=True, high_open=True)


def _density(flag: str, value) -> float:
    return check_number(flag, value, low=0, high=1)


@dataclass(frozen=True)
class StudySettings(Settings):
    """The settings of the whole study of any campaign config (``hfsim study``, ``hfsim
    paper``). Defaults reproduce the paper's (500 + 3 x 300 runs)."""

    runs: int = setting(500, help="Monte Carlo runs (default {default})", metavar="N",
                        type=size("study-runs", 20), check=check_study_runs)
    """Monte Carlo runs of the campaign."""
    validation_runs: int = setting(300, help="runs of each region's validation campaign (default {default}; "
                                   "three regions)", metavar="N", type=size("study-runs", 20), check=check_study_runs)
    """Runs of each region's validation campaign (three regions: the PRIM box, the paper's box,
    the oblique region): a Wilson interval of about +-3.5 % at a good ratio of 0.9."""
    fpm_m: float | None = setting(None, flag="--fpm", help="flight performance margin [m] (default: the median FPI)",
                                  metavar="M", type=fpm, check=_fpm, unit="m", group="margin")
    """Flight performance margin; None: the median FPI (``poor_fraction``). [m]"""
    poor_fraction: float = setting(0.5, help="FPM at this quantile of FPI, counted from the top (default {default})",
                                   metavar="P", type=number("a number in (0, 1)", lambda v: 0 < v < 1),
                                   check=_fraction, group="margin")
    """FPM at this quantile of the FPI, counted from the top (with ``fpm_m`` None). [1]"""
    box_density: float | None = setting(
        None, metavar="D", type=number("a number in [0, 1]", lambda v: 0 <= v <= 1), check=_density,
        help="PRIM's density floor: the box of best coverage x density among those with density >= D "
        "(default 0.9, as hfsim analyze; 0: no floor)")
    """PRIM's density floor: None for the analysis's default (0.9): the box of best coverage x
    density among those with at least this share of good runs. [1]"""
    campaign: str = setting("paper", help="campaign TOML file or a shipped name", cli=False)
    tornado: str | None = setting("tornado", help="tornado TOML file or a shipped name; None: from the campaign",
                                  cli=False)
    n_bootstrap: int | None = setting(None, help="bootstrap resamples of the ranking (None: the analysis's default)",
                                      cli=False)
    n_permutations: int | None = setting(None, help="permutations of the ranking (None: the analysis's default)",
                                         cli=False)

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


PaperSettings = StudySettings
"""`hfsim paper`'s settings: the study's on the paper's config (its default)."""


@dataclass(frozen=True, kw_only=True)
class StudyConfig(Settings):
    """``hfsim study CONFIG``: the campaign config the whole study is of."""

    config: str = setting(positional=True, metavar="CONFIG", help="campaign TOML file or a shipped name")
