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
  threshold, both Rayleigh-shaped), the other four constant at the Table 2 baseline.
  ``P = 1 - int_{-3.5}^{3.5} phi(b) (2 Phi(3 + 0.2 b^2) - 1) db = 2.2228e-3``.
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
