"""The learned P(good) on a 2-D grid of two factors, for the boundary map beside the k-NN map.

Two ways to set the other factors:

* ``"average"`` (default): P(good | a, b) averaged over a fixed sample of the population's other
  factors, which is what a k-NN map of Monte Carlo runs estimates (the share of good runs near
  (a, b), the others varying as in the population), so the two maps are comparable;
* ``"median"``: the others held at their population medians: a slice through the 6-D boundary,
  cheaper and sharper, but not what the k-NN map shows.

A k-NN map (:mod:`hfsim.analysis.knn_boundary`) re-weights its share of good neighbours to equal
class priors, so that its 0.5 contour is the balanced-accuracy boundary. Given `prior_good` (the
k-NN map's ``knn.prior_good``), the averaged P(good) is re-weighted the same way,
``(p / pi) / (p / pi + (1 - p) / (1 - pi))``, and the two maps show the same quantity.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ...errors import check_integer, check_number, must_be, unknown_name
from ...factors import FACTOR_NAMES

__all__ = ["OTHERS_MODES", "BoundaryMap", "boundary_map"]

OTHERS_MODES = ("average", "median")
MAP_SEED = 0x6D6170
"""Seed of the sample of the other factors (``"average"``): fixed, so a map is reproducible."""
GRID_COVERAGE = 0.998
"""Without a k-NN map, each axis spans this central share of the factor's population."""


@dataclass(frozen=True)
class BoundaryMap:
    """P(good) of a boundary study's surrogate on a regular grid of two factors."""

    factors: tuple[str, str]
    grid_x: np.ndarray = field(repr=False)
    """Grid of the first factor. [its unit]"""
    grid_y: np.ndarray = field(repr=False)
    """Grid of the second factor. [its unit]"""
    probability_good: np.ndarray = field(repr=False)
    """P(good), shape (len(grid_y), len(grid_x)). [1]"""
    others: str
    """How the other factors were set: ``"average"`` or ``"median"``."""
    n_average: int
    """Population points averaged over per grid point (1 for ``"median"``)."""
    prior_good: float | None
    """The class prior P(good) was re-weighted from (to equal priors), or None."""

    def to_frame(self):
        gx, gy = np.meshgrid(self.grid_x, self.grid_y)
        fx, fy = self.factors
        return pd.DataFrame({fx: gx.ravel(), fy: gy.ravel(), "probability_good": self.probability_good.ravel()})


def _axis(spec, grid_points: int) -> np.ndarray:
    tail = (1.0 - GRID_COVERAGE) / 2
    lo, hi = (float(v) for v in spec.ppf(np.array([tail, 1.0 - tail])))
    return np.linspace(lo, hi, grid_points)


def boundary_map(
    result,
    factors: tuple[str, str],
    *,
    grid_x: np.ndarray | None = None,
    grid_y: np.ndarray | None = None,
    grid_points: int = 50,
    others: str = "average",
    n_average: int = 128,
    prior_good: float | None = None,
) -> BoundaryMap:
    """P(good) of `result` (a :class:`BoundaryResult` or a :class:`BoundarySurrogate`) on a grid.

    `factors` are two random factors of the study's population. The grid is `grid_x` by `grid_y`
    where given (a k-NN map's, so that the maps share axes [their units]), else `grid_points`
    values spanning the central 99.8 % of each factor. `others`: see the module docstring;
    `n_average` population points are averaged over (``"average"``). `prior_good` [1]: re-weight
    the averaged P(good) from this class prior to equal priors, as a k-NN map does.
    """
    surrogate = getattr(result, "surrogate", result)
    space = surrogate.space
    factors = tuple(factors)
    if len(factors) != 2:
        raise must_be("factors", "a pair of factor names", factors)
    for name in factors:
        if name not in space.names:
            raise unknown_name("random factor of the study", str(name), space.names)
    if factors[0] == factors[1]:
        raise must_be("factors", "two different factors", factors)
    if others not in OTHERS_MODES:
        raise unknown_name("others mode", str(others), OTHERS_MODES)
    grid_points = check_integer("grid_points", grid_points, minimum=10)
    n_average = check_integer("n_average", n_average, minimum=1)
    if prior_good is not None:
        prior_good = check_number("prior_good", prior_good, low=0.0, high=1.0, low_open=True, high_open=True)
    gx = _axis(space.specs[factors[0]], grid_points) if grid_x is None else np.asarray(grid_x, float)
    gy = _axis(space.specs[factors[1]], grid_points) if grid_y is None else np.asarray(grid_y, float)
    mx, my = np.meshgrid(gx, gy)
    grid = np.column_stack([mx.ravel(), my.ravel()])
    ix, iy = FACTOR_NAMES.index(factors[0]), FACTOR_NAMES.index(factors[1])
    if others == "median":
        base = space.to_factors(np.zeros((1, space.dim)))  # u = 0 is every factor's median
        n_average = 1
    else:
        base = space.sample(n_average, np.random.default_rng(MAP_SEED))
    # u-space once: the grid's two coordinates, and each population point's (the map is the
    # same as predicting the factor values row by row, at half the cost)
    ka, kb = space.names.index(factors[0]), space.names.index(factors[1])
    at_grid = np.tile(base[0], (len(grid), 1))
    at_grid[:, ix], at_grid[:, iy] = grid[:, 0], grid[:, 1]
    u_grid = space.to_normal(at_grid)
    p = np.zeros(len(grid))
    for row in space.to_normal(base):  # one population point at a time: memory stays at one grid
        u = np.tile(row, (len(grid), 1))
        u[:, ka], u[:, kb] = u_grid[:, ka], u_grid[:, kb]
        p += surrogate.posterior_u(u).probability_good()
    p /= len(base)
    if prior_good is not None:
        a, b = p / prior_good, (1.0 - p) / (1.0 - prior_good)
        p = a / (a + b)
    return BoundaryMap((factors[0], factors[1]), gx, gy, p.reshape(mx.shape), others, n_average, prior_good)
