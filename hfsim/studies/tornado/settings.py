"""What `hfsim tornado` can be told: one field per setting (:mod:`hfsim.studies.core`)."""

from __future__ import annotations

from dataclasses import dataclass

from ...cli_args import number, output_folder
from ...errors import check_number
from ..core import Settings, config_setting, setting

__all__ = ["SHIPPED", "TornadoSettings", "RTOL", "ATOL_M"]

SHIPPED = "shipped"
"""`--check` with no file: the baseline that ships with hfsim."""


@dataclass(frozen=True)
class TornadoSettings(Settings):
    """A tornado's command: what to fly, where, and what to check it against."""

    config: str = config_setting("tornado", help="tornado (or campaign) TOML file, or a shipped name "
                                 "(default: {default})")
    out: str | None = setting(None, metavar="DIR", type=output_folder("--out"),
                              help="dataset folder of the tornado's flights, with tornado.csv and tornado.png")
    check: str | None = setting(None, metavar="BASELINE", const=SHIPPED,
                                help="baseline JSON to check against (default: the one that ships with hfsim); "
                                "exit 1 when the tornado moved")
    update: bool = setting(switch=True, help="with --check: write this tornado as the new baseline instead of "
                           "checking")
    rtol: float = setting(5e-3, metavar="R", type=number("a number >= 0 and <= 1", lambda v: 0 <= v <= 1),
                          check=lambda f, v: check_number(f, v, low=0, high=1),
                          help="relative tolerance of each FPI (default {default})")
    """Relative tolerance of each FPI of a check (and the regression test's). [1]"""
    atol_m: float = setting(0.05, metavar="M", unit="m",
                            type=number("a number >= 0 and <= 100 [m]", lambda v: 0 <= v <= 100),
                            check=lambda f, v: check_number(f, v, low=0, high=100, unit="m"),
                            help="absolute tolerance of each FPI in metres (default {default})")
    """Absolute tolerance of each FPI of a check. [m]"""


RTOL = TornadoSettings.rtol
ATOL_M = TornadoSettings.atol_m
