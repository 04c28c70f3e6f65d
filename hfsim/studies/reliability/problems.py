"""Reliability problems with known answers, written as FPI functions of the six factors.

Each problem is a population (a :class:`~hfsim.studies.transform.FactorSpace`), an FPI function
``fpi_m(factors (n, 6)) -> (n,)`` for :class:`~hfsim.studies.batch.FunctionEvaluator`, a margin
and the exact failure probability. The limit state ``g(u)`` of the textbook problem is written in
the population's u-space (the factors mapped to standard normals through their own CDFs, so a
Rayleigh factor is as good a standard normal as a Normal one) and the FPI is
``fpm_m - g(u)``: a flight fails (``FPI > fpm_m``) exactly where ``g < 0``.

* :func:`linear_problem`: ``g = beta - u_1`` in the 6-D space of Table 1's shapes,
  ``P = Phi(-beta)``.
* :func:`four_branch_problem`: the four-branch series system (Waarts 2000; otbenchmark's
  ``FourBranchSerialSystemReliability``) in 2-D: two random factors (dwell time and altitude
  perception threshold, both Rayleigh-shaped), the other four constant at the Table 2 baseline.
  ``P = 1 - int_{-3.5}^{3.5} phi(b) (2 Phi(3 + 0.2 b^2) - 1) db = 2.2228e-3``.
* :func:`island_problem`: the structure of the paper's failures in 6-D. The FPI follows
  ``|u_1 + u_2|`` (two half-spaces, ``|u_1 + u_2| / sqrt 2 > b``, half the answer) while a
  departure is a corner island ``u_3 > c and u_4 > c`` (the other half), with a load-factor margin
  ``nz_min_g = -3 min(u_3, u_4) / c`` (departed, FPI NaN, where ``nz_min_g < -3``). Exact
  ``P = 1 - (1 - 2 Phi(-b)) (1 - Phi(-c)^2)``. On the FPI alone (a departure at +inf) the island
  has no slope; on the margin score it has.
* :func:`rp111_problem`: ``|u_1 u_2| > 12.5`` in 6-D (RP111), ``P = (2/pi) int_{12.5}^inf K_0 =
  8.035e-7``: four thin hyperbolic branches.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.stats import norm

from ...factors import FACTORS, parse_distribution, table2_baseline
from ..transform import FactorSpace

__all__ = [
    "FOUR_BRANCH_P",
    "ISLAND_ENVELOPE",
    "RP111_P",
    "island_problem",
    "rp111_problem",
    "Problem",
    "four_branch_g",
    "four_branch_problem",
    "linear_problem",
    "table1_shapes",
]

FOUR_BRANCH_P = 2.222795066194383e-3
"""The four-branch system's failure probability (by quadrature; otbenchmark 0.0022227950661944)."""
FOUR_BRANCH_RANDOM = ("dwell_time_s", "altitude_threshold_m")


@dataclass(frozen=True)
class Problem:
    space: FactorSpace
    fpi_m: Callable[[np.ndarray], np.ndarray]
    fpm_m: float
    p_failure: float
    """The exact answer. [1]"""
    constants: tuple[float, ...] = ()
    """The limit state's constants in u-space (:func:`island_problem`: ``(b, c)``)."""


def table1_shapes() -> dict:
    """The distributions of Table 1 as the paper writes them (untruncated)."""
    return {name: parse_distribution(f"factors.{name}", f.table1) for name, f in FACTORS.items()}


def linear_problem(beta: float, fpm_m: float = 10.0) -> Problem:
    """``g = beta - u_1`` in the 6-D u-space of Table 1's shapes; ``P = Phi(-beta)``."""
    space = FactorSpace(table1_shapes())

    def fpi_m(x: np.ndarray) -> np.ndarray:
        return fpm_m - (beta - space.to_normal(x)[:, 0])

    return Problem(space, fpi_m, fpm_m, float(norm.sf(beta)))


def four_branch_g(u: np.ndarray) -> np.ndarray:
    """The four-branch series system's limit state on (n, 2) standard normals."""
    x1, x2 = u[:, 0], u[:, 1]
    a = 3.0 + 0.1 * (x1 - x2) ** 2
    b = (x1 + x2) / math.sqrt(2.0)
    c = 7.0 / math.sqrt(2.0)
    return np.minimum.reduce([a - b, a + b, (x1 - x2) + c, (x2 - x1) + c])


def four_branch_problem(fpm_m: float = 10.0) -> Problem:
    """The four-branch series system in a 2-D population (see the module)."""
    specs = table1_shapes()
    base = table2_baseline()
    for name in FACTORS:
        if name not in FOUR_BRANCH_RANDOM:
            specs[name] = parse_distribution(f"factors.{name}", {"distribution": "constant", "value": base[name]})
    space = FactorSpace(specs)

    def fpi_m(x: np.ndarray) -> np.ndarray:
        return fpm_m - four_branch_g(space.to_normal(x))

    return Problem(space, fpi_m, fpm_m, FOUR_BRANCH_P)


ISLAND_ENVELOPE = {"nz_min_g": -3.0, "nz_max_g": 9.0}
"""The envelope of :func:`island_problem`'s margin (the F-16's load-factor limits)."""
RP111_P = 8.035084413027197e-07
"""P(|u_1 u_2| > 12.5) = (2 / pi) int_{12.5}^inf K_0(z) dz (scipy quad)."""


def island_problem(p_failure: float, fpm_m: float = 10.0) -> Problem:
    """Two FPI half-spaces and a corner departure island in 6-D, each half of `p_failure`
    (see the module). Its ``fpi_m`` returns a mapping: ``fpi_m`` (NaN where departed) and
    ``nz_min_g``, ``nz_max_g`` (the margin of the island)."""
    space = FactorSpace(table1_shapes())
    half = 1.0 - math.sqrt(1.0 - p_failure)  # (1 - half)^2 = 1 - p_failure
    b = float(norm.isf(half / 2.0))
    c = float(norm.isf(math.sqrt(half)))

    def fpi_m(x: np.ndarray):
        u = space.to_normal(x)
        fpi = fpm_m * np.abs(u[:, 0] + u[:, 1]) / (math.sqrt(2.0) * b)
        nz = -3.0 * np.minimum(u[:, 2], u[:, 3]) / c
        departed = nz < ISLAND_ENVELOPE["nz_min_g"]
        return {"fpi_m": np.where(departed, np.nan, fpi), "nz_min_g": nz, "nz_max_g": np.ones(len(u))}

    exact = 1.0 - (1.0 - 2.0 * norm.sf(b)) * (1.0 - norm.sf(c) ** 2)
    return Problem(space, fpi_m, fpm_m, float(exact), (b, c))


def rp111_problem(fpm_m: float = 10.0) -> Problem:
    """RP111: fails where ``|u_1 u_2| > 12.5`` in 6-D, ``FPI = fpm_m |u_1 u_2| / 12.5``."""
    space = FactorSpace(table1_shapes())

    def fpi_m(x: np.ndarray) -> np.ndarray:
        u = space.to_normal(x)
        return fpm_m * np.abs(u[:, 0] * u[:, 1]) / 12.5

    return Problem(space, fpi_m, fpm_m, RP111_P)
