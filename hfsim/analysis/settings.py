"""What `hfsim analyze` can be told: one field per setting (:mod:`hfsim.settings`), and the
constants its help and the analysis share. Light: the command line is built from it."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..cli_args import number, seed_type, size
from ..errors import must_be
from ..seeds import check_seed_value
from ..settings import Settings, setting

__all__ = ["METRICS", "DEFAULT_BOX_DENSITY", "AnalyzeSettings"]

METRICS = ("tv", "hellinger", "js", "ks")
"""The distances between the good and the poor runs' KDEs (:mod:`.kde_ranking`)."""
DEFAULT_BOX_DENSITY = 0.9
"""The density the default PRIM box reaches: the largest box of the trajectory at least this good."""


def _feature_repeats(flag: str, value) -> int:
    if value == 1:
        raise must_be(flag, "0 or an integer >= 2", 1)
    return value


@dataclass(frozen=True, kw_only=True)
class AnalyzeSettings(Settings):
    """``hfsim analyze DIR``: how the runs are labelled, ranked and boxed."""

    dataset: str = setting(positional=True, metavar="DIR", help="dataset folder (manifest.json + runs/)")
    fpm_m: float | None = setting(None, flag="--fpm", metavar="M", unit="m", group="margin",
                                  type=number("a finite number >= 0 [m]", lambda v: math.isfinite(v) and v >= 0),
                                  help="flight performance margin [m; in the --label-column's unit]")
    poor_fraction: float | None = setting(None, metavar="P", group="margin",
                                          type=number("a number in (0, 1)", lambda v: 0 < v < 1),
                                          help="set FPM so that this fraction of runs is poor (default 0.5)")
    label_column: str = setting("fpi_m", metavar="COLUMN",
                                help="label good and poor on this metric column of the runs table, by its direction "
                                "(default {default}; --fpm is then in its unit); the region files record it for "
                                "hfsim validate")
    metric: str = setting("tv", choices=METRICS, help="distance between the KDEs (default {default})")
    n_bootstrap: int | None = setting(None, flag="--bootstrap", metavar="N", type=size("bootstrap", 10),
                                      help="bootstrap resamples of the ranking (default 1000, at most 100000)")
    n_permutations: int | None = setting(None, flag="--permutations", metavar="N", type=size("permutations", 10),
                                         help="permutations of the ranking's test (default 2000, at most 1000000)")
    feature_repeats: int = setting(10, metavar="N", type=size("feature-repeats", 0), check=_feature_repeats,
                                   help="extra-trees fits of the feature scores (default {default}; 0 skips them)")
    box_density: float | None = setting(
        None, metavar="D", type=number("a density in [0, 1]", lambda v: 0 <= v <= 1),
        help="PRIM's density floor: the box of best coverage*density among those with density >= D "
        f"(default {DEFAULT_BOX_DENSITY:g}: the one default box of analyze, prim_box and paper; 0: no floor)")
    box_index: int | None = setting(None, metavar="I", type=size("box-index"),
                                    help="write the box at step I of PRIM's peeling trajectory (prim_trajectory.csv) "
                                    "instead")
    seed: int = setting(0, metavar="S", type=seed_type(), check=check_seed_value,
                        help="seed of the resampling (default {default})")
    no_figures: bool = setting(switch=True, help="skip the PNG figures")
    allow_nonrandom: bool = setting(switch=True, help="analyse a dataset that is not a random sample (a boundary, "
                                    "tornado, ... study, a file design); the report then says its numbers are not "
                                    "the population's")
