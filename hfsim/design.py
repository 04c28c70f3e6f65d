"""Sampling designs and per-run seeds.

A design is a matrix of uniforms in (0, 1), one row per run and one column per random factor,
mapped through each factor's inverse CDF:

* ``mc``: plain Monte Carlo, independent uniforms;
* ``lhs``: Latin hypercube (``scipy.stats.qmc.LatinHypercube``): each factor's range is cut in
  ``runs`` equiprobable strata and each stratum holds exactly one run;
* ``sobol``: scrambled Sobol points (``scipy.stats.qmc.Sobol``); its balance properties hold for
  a power-of-two number of runs.
* ``file``: the rows of a Parquet or CSV file (``design_file``), one run per row in file order,
  with the six factor columns by canonical name (a SALib sample, a hand-made design).

Seeds (STYLE rule 6): the campaign's master seed is the entropy of a ``numpy.random.SeedSequence``
and run ``i`` gets the child ``SeedSequence(seed, spawn_key=(i,))``, which is what
``SeedSequence(seed).spawn(n)[i]`` gives. A run's seed is therefore known from (master seed,
run_id) alone and is stored in its row. The design's own uniforms come from a separate stream,
``SeedSequence([seed, DESIGN_STREAM])``, so they are never correlated with a flight's noise.
MC rows are prefix-stable: the first N rows of a bigger campaign are those of the N-run one.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .errors import check_integer, unknown_name
from .factors import DistributionSpec, FACTOR_NAMES
from .files import factor_columns, read_table

__all__ = [
    "DESIGNS", "DESIGN_STREAM", "unit_design", "factor_matrix", "unit_to_factors", "run_seed", "design_rng", "read_design_file",
    "design_factors",
]

logger = logging.getLogger(__name__)

DESIGNS = ("mc", "lhs", "sobol", "file")
_SAMPLED = ("mc", "lhs", "sobol")
DESIGN_STREAM = 0x64657369
"""Second entropy word of the design's stream (ASCII 'desi'), apart from the runs' seeds."""

_U_LOW = 2.0**-54  # keeps ppf finite where a generator returns exactly 0


def design_rng(seed: int) -> np.random.Generator:
    """The generator of the design's uniforms for master seed `seed`."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), DESIGN_STREAM]))


def run_seed(seed: int, run_id: int) -> np.random.SeedSequence:
    """The SeedSequence of run `run_id` of a campaign with master seed `seed`."""
    return np.random.SeedSequence(int(seed), spawn_key=(int(run_id),))


def _qmc_engine(cls, d: int, rng: np.random.Generator, **kwargs):
    try:
        return cls(d, rng=rng, **kwargs)
    except TypeError:  # scipy < 1.15 calls it `seed`
        return cls(d, seed=rng, **kwargs)


def unit_design(design: str, runs: int, d: int, seed: int) -> np.ndarray:
    """Uniforms in (0, 1) of shape ``(runs, d)`` for a design ("mc", "lhs" or "sobol")."""
    if design not in _SAMPLED:
        raise unknown_name("design", str(design), _SAMPLED)
    runs = check_integer("runs", runs, minimum=1)
    rng = design_rng(seed)
    if d == 0:
        return np.empty((runs, 0))
    if design == "mc":
        u = rng.random((runs, d))
    elif design == "lhs":
        from scipy.stats import qmc  # on use: scipy.stats takes a second to import

        u = _qmc_engine(qmc.LatinHypercube, d, rng).random(runs)
    else:
        # on use: scipy.stats takes a second to import
        from scipy.stats import qmc

        engine = _qmc_engine(qmc.Sobol, d, rng, scramble=True)
        if runs & (runs - 1):
            logger.warning("Sobol design with %d runs: its balance needs a power of two", runs)
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*balance properties of Sobol.*")
            u = engine.random(runs)
    return np.clip(u, _U_LOW, 1.0 - 2.0**-53)


def factor_matrix(
    specs: Mapping[str, DistributionSpec], runs: int, design: str, seed: int
) -> np.ndarray:
    """Factor values of shape ``(runs, 6)``, columns in ``FACTOR_NAMES`` order.

    Constant factors take no dimension of the design; the others take one each, in canonical
    order, through their inverse CDF.
    """
    for name in specs:
        if name not in FACTOR_NAMES:
            raise unknown_name("factor", name, FACTOR_NAMES)
    random_names = [n for n in FACTOR_NAMES if specs[n].kind != "constant"]
    return unit_to_factors(specs, random_names, unit_design(design, runs, len(random_names), seed))


def unit_to_factors(specs: Mapping[str, DistributionSpec], names, unit: np.ndarray) -> np.ndarray:
    """Factor values of shape ``(len(unit), 6)``, columns in ``FACTOR_NAMES`` order, of the unit
    values `unit` (column k: the factor ``names[k]``): each random factor through its inverse CDF,
    each constant one its value."""
    out = np.empty((len(unit), len(FACTOR_NAMES)))
    for j, name in enumerate(FACTOR_NAMES):
        spec = specs[name]
        if spec.kind == "constant":
            out[:, j] = spec.get("value")
        else:
            out[:, j] = spec.ppf(unit[:, names.index(name)])
    return out


def read_design_file(path, *, field: str = "design_file") -> np.ndarray:
    """The factor values of a design file (Parquet or CSV), shape (rows, 6) in FACTOR_NAMES order.

    The file has one column per factor by canonical name (other columns are ignored) and one
    run per row. A missing column, an empty file, a non-finite value or a value outside its
    factor's domain is one ConfigError naming the column and the row.
    """

    path = Path(path)
    frame = read_table(path, field)
    return factor_columns(frame, f"{field} {path.name!r}")


def design_factors(config) -> np.ndarray:
    """Factor values of every run of a campaign config, shape (runs, 6) in FACTOR_NAMES order."""
    if config.design == "file":
        return read_design_file(config.design_file)[: config.runs]
    return factor_matrix(config.factors, config.runs, config.design, config.seed)
