"""Designs of the global sensitivity studies, as data: a Saltelli (Sobol') design and Morris trajectories.

SALib (1.6) samples each design in the unit hypercube, one dimension per *random* factor of the
population (constant factors take none and keep their value in every row); each unit column is
then mapped through its factor's own inverse CDF, :meth:`hfsim.factors.DistributionSpec.ppf`, so
that a Rayleigh or shifted Rayleigh factor keeps its Table 1 form (SALib has no Rayleigh
distribution). A design is plain data: the unit matrix, the factor matrix it gives, the SALib
problem and the method's settings; :meth:`GsaDesign.to_dict` / :meth:`GsaDesign.from_dict` store
it as JSON and rebuild it bit for bit.

Sobol' (Saltelli 2002, Saltelli et al. 2010): ``sobol_design(specs, n)`` is SALib's
``sample.sobol`` (scrambled Sobol' points, two independent halves A and B and their cross
matrices), ``n (D + 2)`` rows, or ``n (2 D + 2)`` with second order, for ``D`` random factors. Rows
come in *blocks* of ``D + 2`` (``2 D + 2``), one per base point: A, the D cross rows AB_j, (the D
rows BA_j), B. `n` must be a power of two (the balance of Sobol' points) and at least
:data:`SOBOL_MIN_N`. Unit values are clipped into ``[2^-54, 1 - 2^-53]`` so that no factor with
an unbounded support maps to an infinite value.

Morris (Morris 1991, Campolongo et al. 2007): ``morris_design(specs, trajectories)`` is SALib's
``sample.morris``: `trajectories` one-at-a-time paths of ``D + 1`` rows on a grid of `levels`
(even) levels, jump ``Delta = levels / (2 (levels - 1))`` of the unit range. SALib's grid
``{0, 1/(p-1), ..., 1}`` reaches 0 and 1, which are the infinite tails of a normal factor (and a
clip to 2^-54 would fly it at 8 standard deviations). Each level ``k`` is therefore mapped to the
midpoint of the ``k``-th of ``p`` equiprobable strata, the probability ``q = (k + 1/2) / p``
(0.125, 0.375, 0.625, 0.875 for four levels): every flight stays inside the population's central
``1 - 1/p`` probability, and a Morris step is a step of ``Delta (1 - 1/p) = 1/2`` in probability
for every factor, whatever its distribution.

**Reading Morris indices.** An elementary effect is then per unit of *quantile* (probability) of
each factor: ``EE_j = (FPI(q + dq e_j) - FPI(q)) / dq`` [m per unit probability]. mu_star is
the mean |EE| [m]: the change of FPI when a factor moves across its whole population (from its
lowest to its highest quantile), the same yardstick for every factor whatever its unit and
spread; it is *not* a derivative in the factor's own unit. A factor with a wide population and a
small per-unit effect can rank above one with a narrow population and a large per-unit effect:
that is the intent (the ranking is over the population, as for the Sobol' indices). sigma large
against mu_star means nonlinearity or interactions.

The lead's wiring: fly ``design.factors`` as runs, one per row, in row order, with
``design.columns()`` as study columns, and pass the FPI (and status) back in design-row order to
:mod:`hfsim.studies.gsa.indices`.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from SALib.sample import morris as salib_morris, sobol as salib_sobol

from ...design import unit_to_factors
from ...errors import check_integer, must_be, unknown_name
from ...factors import DistributionSpec, FACTOR_NAMES, parse_distribution
from ...seeds import child
from .settings import MORRIS_MAX_TRAJECTORIES, MORRIS_MIN_TRAJECTORIES, SOBOL_MIN_N, check_sobol_n

__all__ = [
    "DESIGN_METHODS",
    "SOBOL_MIN_N",
    "MORRIS_MIN_TRAJECTORIES",
    "MORRIS_MAX_TRAJECTORIES",
    "GsaDesign",
    "sobol_design",
    "morris_design",
    "sobol_runs",
]

log = logging.getLogger(__name__)

DESIGN_METHODS = ("sobol", "morris")
MORRIS_MAX_LEVELS = 20

_U_LOW = 2.0**-54
_U_HIGH = 1.0 - 2.0**-53
FORMAT = "hfsim-gsa-design"
FORMAT_VERSION = 1


GSA_STREAM = 0x677361
"""First spawn-key word of the GSA streams (ASCII 'gsa'): a key of two words never equals a
campaign run's one-word key ``(run_id,)``, so no GSA stream repeats a flight's noise."""


def child_seed(seed, stream: int) -> np.random.SeedSequence:
    """The child stream `stream` of `seed`, derived without spawning (the same SeedSequence
    object gives the same child every time): spawn key ``(*seed.spawn_key, GSA_STREAM, stream)``."""
    return child(seed, GSA_STREAM, stream)


def _seed_to_data(seed) -> object:
    if isinstance(seed, np.random.SeedSequence):
        return {"entropy": int(seed.entropy) if not isinstance(seed.entropy, (list, tuple)) else
                [int(e) for e in seed.entropy], "spawn_key": [int(k) for k in seed.spawn_key]}
    return int(seed)


def _random_names(specs: Mapping[str, DistributionSpec]) -> tuple[str, ...]:
    if not isinstance(specs, Mapping):
        raise must_be("specs", "a mapping of the six factors to DistributionSpec", type(specs).__name__)
    for name in specs:
        if name not in FACTOR_NAMES:
            raise unknown_name("factor", str(name), FACTOR_NAMES)
    for name in FACTOR_NAMES:
        if name not in specs:
            raise must_be(f"specs.{name}", "given (all six factors)", None)
        if not isinstance(specs[name], DistributionSpec):
            raise must_be(f"specs.{name}", "a DistributionSpec", specs[name])
    names = tuple(n for n in FACTOR_NAMES if specs[n].kind != "constant")
    if not names:
        raise must_be("specs", "a population with at least 1 random factor", "all constant")
    return names


def _problem(names: tuple[str, ...]) -> dict:
    """A fresh SALib problem dict (SALib's analyses may modify the one they are given)."""
    return {"num_vars": len(names), "names": list(names), "bounds": [[0.0, 1.0] for _ in names]}


def _factor_matrix(specs: Mapping[str, DistributionSpec], names: tuple[str, ...], unit: np.ndarray) -> np.ndarray:
    x = unit_to_factors(specs, names, unit)
    if not np.isfinite(x).all():  # pragma: no cover - the unit values stay inside (0, 1)
        raise RuntimeError("a GSA design mapped to a non-finite factor value")
    return x


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class GsaDesign:
    """A global sensitivity design: the runs to fly, in order, and what the analysis needs."""

    method: str
    """``sobol`` or ``morris``."""
    specs: Mapping[str, DistributionSpec] = field(repr=False)
    """The population: one distribution per factor (all six)."""
    names: tuple[str, ...]
    """The random factors, canonical order: the variables of the SALib problem."""
    unit: np.ndarray = field(repr=False)
    """Probabilities in (0, 1), shape (n_runs, len(names)): each factor's quantile in each row."""
    factors: np.ndarray = field(repr=False)
    """Factor values, shape (n_runs, 6), columns in ``FACTOR_NAMES`` order (constants filled).
    [factor units]"""
    settings: Mapping[str, object]
    """Sobol': ``n``, ``second_order``, ``seed``; Morris: ``trajectories``, ``levels``, ``seed``."""

    @property
    def dim(self) -> int:
        """Number of random factors D."""
        return len(self.names)

    @property
    def n_runs(self) -> int:
        return int(self.factors.shape[0])

    @property
    def block_size(self) -> int:
        """Rows per block: D + 2 (2 D + 2 with second order) for Sobol', D + 1 for Morris."""
        if self.method == "sobol":
            return (2 * self.dim + 2) if self.settings["second_order"] else (self.dim + 2)
        return self.dim + 1

    @property
    def n_blocks(self) -> int:
        """Base points (Sobol') or trajectories (Morris)."""
        return self.n_runs // self.block_size

    @property
    def problem(self) -> dict:
        """The SALib problem (unit bounds), a new dict at each call."""
        return _problem(self.names)

    def columns(self) -> dict[str, np.ndarray]:
        """Study columns for the runs table, one value per row: ``design_row`` (0 .. n_runs-1,
        the row of the design) and ``design_block`` (the Sobol' base point or Morris trajectory
        the row belongs to)."""
        rows = np.arange(self.n_runs, dtype=np.int64)
        return {"design_row": rows, "design_block": rows // self.block_size}

    def to_dict(self) -> dict:
        """Plain JSON-ready data; :meth:`from_dict` rebuilds the same design bit for bit."""
        return {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "method": self.method,
            "settings": dict(self.settings),
            "names": list(self.names),
            "specs": {name: self.specs[name].to_dict() for name in FACTOR_NAMES},
            "unit": self.unit.tolist(),
        }

    @classmethod
    def from_dict(cls, data: Mapping) -> GsaDesign:
        """Rebuild a design from :meth:`to_dict` (the factor values are recomputed from the
        stored probabilities through the stored distributions)."""
        if not isinstance(data, Mapping) or data.get("format") != FORMAT:
            raise must_be("design", f"a mapping with format {FORMAT!r}",
                          data.get("format") if isinstance(data, Mapping) else type(data).__name__)
        method = data.get("method")
        if method not in DESIGN_METHODS:
            raise unknown_name("design method", str(method), DESIGN_METHODS)
        tables = data.get("specs")
        if not isinstance(tables, Mapping):
            raise must_be("design.specs", "a table of the six factors", tables)
        specs = {name: parse_distribution(f"design.specs.{name}", table) for name, table in tables.items()}
        names = _random_names(specs)
        if list(names) != list(data.get("names") or []):
            raise must_be("design.names", f"the random factors of design.specs {list(names)}", data.get("names"))
        unit = np.asarray(data.get("unit"), dtype=float)
        settings = dict(data.get("settings") or {})
        if unit.ndim != 2 or unit.shape[1] != len(names):
            raise must_be("design.unit", f"an array of shape (n, {len(names)})", unit.shape)
        if not ((unit > 0) & (unit < 1)).all():
            raise must_be("design.unit", "probabilities inside (0, 1)", "values outside")
        design = cls(method, specs, names, _readonly(unit), _readonly(_factor_matrix(specs, names, unit)), settings)
        if design.n_runs != design.n_blocks * design.block_size or design.n_blocks < 1:
            raise must_be("design.unit", f"whole blocks of {design.block_size} rows", design.n_runs)
        return design


def sobol_runs(n: int, dim: int, *, second_order: bool = False) -> int:
    """Flights of a Sobol' design: ``n (D + 2)``, or ``n (2 D + 2)`` with second order."""
    return int(n) * ((2 * dim + 2) if second_order else (dim + 2))


def sobol_design(
    specs: Mapping[str, DistributionSpec],
    n: int,
    *,
    second_order: bool = False,
    seed: int | np.random.SeedSequence,
) -> GsaDesign:
    """A Saltelli design of base sample `n` over the random factors of `specs`.

    `n` is a power of two >= :data:`SOBOL_MIN_N`; the design has :func:`sobol_runs` rows
    (``8 n`` flights for the six Table 1 factors, ``14 n`` with `second_order`). The Sobol'
    points are scrambled with a generator from `seed`.
    """
    names = _random_names(specs)
    n = check_sobol_n(n)
    if not isinstance(second_order, bool):
        raise must_be("second_order", "true or false", second_order)

    rng = np.random.default_rng(child_seed(seed, 0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy's "balance properties" warning: n is a power of two
        unit = salib_sobol.sample(_problem(names), n, calc_second_order=second_order, scramble=True, seed=rng)
    unit = np.clip(np.asarray(unit, dtype=float), _U_LOW, _U_HIGH)
    settings = {"n": n, "second_order": second_order, "seed": _seed_to_data(seed)}
    log.info("Sobol' design: n=%d, D=%d, %d runs", n, len(names), len(unit))
    factors = _readonly(_factor_matrix(specs, names, unit))
    return GsaDesign("sobol", dict(specs), names, _readonly(unit), factors, settings)


def morris_design(
    specs: Mapping[str, DistributionSpec],
    trajectories: int,
    *,
    levels: int = 4,
    seed: int | np.random.SeedSequence,
) -> GsaDesign:
    """Morris trajectories over the random factors of `specs`, on `levels` probability levels.

    `trajectories` from :data:`MORRIS_MIN_TRAJECTORIES` to :data:`MORRIS_MAX_TRAJECTORIES`; `levels` even, 2 to 20 (4 is usual). The
    design has ``trajectories (D + 1)`` rows (``7 r`` flights for the six Table 1 factors). Level
    ``k`` is the probability ``(k + 1/2) / levels`` of each factor (see the module docstring).
    """
    names = _random_names(specs)
    r = check_integer("trajectories", trajectories, minimum=MORRIS_MIN_TRAJECTORIES, maximum=MORRIS_MAX_TRAJECTORIES)
    p = check_integer("levels", levels, minimum=2, maximum=MORRIS_MAX_LEVELS)
    if p % 2:
        raise must_be("levels", "an even integer (Morris steps of levels/(2(levels-1)) need it)", p)

    rng = np.random.default_rng(child_seed(seed, 1))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        grid = salib_morris.sample(_problem(names), r, num_levels=p, seed=rng)
    grid = np.asarray(grid, dtype=float)
    unit = (np.rint(grid * (p - 1)) + 0.5) / p  # level k -> midpoint of stratum k
    settings = {"trajectories": r, "levels": p, "seed": _seed_to_data(seed)}
    log.info("Morris design: r=%d, levels=%d, D=%d, %d runs", r, p, len(names), len(unit))
    factors = _readonly(_factor_matrix(specs, names, unit))
    return GsaDesign("morris", dict(specs), names, _readonly(unit), factors, settings)
