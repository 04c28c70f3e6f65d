"""What `hfsim robustness` can be told: one field per setting (:mod:`hfsim.studies.core`)."""

from __future__ import annotations

from dataclasses import dataclass

from ...cli_args import seed_type, size
from ...seeds import check_seed_value
from ..core import Settings, setting
from ..paper.settings import check_study_runs

__all__ = ["RobustnessSettings"]


@dataclass(frozen=True)
class RobustnessSettings(Settings):
    """The variants, sizes and seed of a robustness study (the output folder is the study's
    argument)."""

    variants: str | None = setting(None, metavar="FILE",
                                   help="variants TOML file, or a shipped name (default: the shipped 'default', "
                                   "data/variants/default.toml)")
    """A variants TOML file or a shipped name (None: the shipped ``default``); from Python, what
    :func:`.variants.load_variants` accepts."""

    runs: int = setting(500, metavar="N", type=size("study-runs", 20), check=check_study_runs,
                        help="Monte Carlo runs of each variant's campaign (default {default}; HDMR indices need 300)")
    """Monte Carlo runs of each variant's campaign (the paper's 500)."""
    validation_runs: int = setting(120, metavar="N", type=size("study-runs", 20), check=check_study_runs,
                                   help="runs of each validation campaign, one per region and variant "
                                   "(default {default})")
    """Runs of each validation campaign (one per region and variant)."""
    seed: int | None = setting(None, metavar="S", type=seed_type(), check=check_seed_value,
                               help="seed of every campaign and tornado (default: the shipped files', 2014, "
                               "as hfsim paper)")
