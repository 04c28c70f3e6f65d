"""What `hfsim identify` can be told: one field per setting (:mod:`hfsim.settings`)."""

from __future__ import annotations

from dataclasses import dataclass

from ...cli_args import size
from ...settings import Settings, config_setting, setting

__all__ = ["IdentifySettings"]


@dataclass(frozen=True, kw_only=True)
class IdentifySettings(Settings):
    """``hfsim identify [CONFIG]``: which loop is identified, and how."""

    config: str = config_setting(help="campaign TOML path or shipped name: its scenario, aircraft, [pilot] "
                                 "(default {default})")
    factor: tuple[str, ...] = setting(repeat=True, metavar="NAME=VALUE",
                                      help="a factor's value, by canonical name (reaction_time_s=0.4) or paper symbol "
                                      "(T_RT=0.4); repeatable")
    pilot_model: str | None = setting(None, choices=("discrete", "crossover", "precision"),
                                      help="override CONFIG's [pilot] model (its family's defaults)")
    runs: int | None = setting(None, metavar="N", type=size("study-runs"),
                               help="N pilots of CONFIG's population instead of one, flown on the executor: DIR is "
                               "their dataset, DIR/identify.csv one row each (resumable)")
    analytic: bool = setting(switch=True, help="discrete pilot only: no flights; the scan cycle's spectral radius and "
                             "describing-function margins")
