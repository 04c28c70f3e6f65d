"""The map between a population's factors and independent standard normals (u-space).

Reliability methods (subset simulation, AK-MCS) work in a space of independent standard normal
variables. Each random factor of a population is mapped through its own CDF,
``u_j = Phi^-1(F_j(x_j))`` and back ``x_j = F_j^-1(Phi(u_j))``, so that a Rayleigh, a shifted
Rayleigh or a truncated factor keeps its exact form. The factors are independent in every hfsim
population, so this (the Nataf transform with no correlation) is exact. Constant factors take no
dimension. Upper tails are mapped through the survival functions, so that u = 8 still gives a
finite, exact factor value.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy.stats import norm

from ..errors import must_be, unknown_name
from ..factors import DistributionSpec, FACTOR_NAMES

__all__ = ["FactorSpace"]


class FactorSpace:
    """The random factors of a population and their standard-normal coordinates.

    Parameters
    ----------
    specs
        One distribution per factor (all six), e.g. ``CampaignConfig.factors``.
    """

    def __init__(self, specs: Mapping[str, DistributionSpec]):
        for name in specs:
            if name not in FACTOR_NAMES:
                raise unknown_name("factor", name, FACTOR_NAMES)
        missing = [n for n in FACTOR_NAMES if n not in specs]
        if missing:
            raise must_be(f"specs.{missing[0]}", "given (all six factors)", None)
        self.specs = dict(specs)
        self.names: tuple[str, ...] = tuple(n for n in FACTOR_NAMES if specs[n].kind != "constant")
        """The random factors, in canonical order: the axes of u-space."""
        self._columns = [FACTOR_NAMES.index(n) for n in self.names]

    @property
    def dim(self) -> int:
        """Number of random factors (dimensions of u-space)."""
        return len(self.names)

    def to_factors(self, u) -> np.ndarray:
        """Factor values (n, 6) in ``FACTOR_NAMES`` order from u-space points (n, dim)."""
        u = np.atleast_2d(np.asarray(u, dtype=float))
        if u.shape[1] != self.dim:
            raise must_be("u", f"an array of shape (n, {self.dim})", u.shape)
        x = np.empty((len(u), len(FACTOR_NAMES)))
        for j, name in enumerate(FACTOR_NAMES):
            spec = self.specs[name]
            if spec.kind == "constant":
                x[:, j] = spec.get("value")
                continue
            uj = u[:, self.names.index(name)]
            lower = uj <= 0
            xj = np.empty(len(uj))
            xj[lower] = spec.ppf(norm.cdf(uj[lower]))
            xj[~lower] = spec.isf(norm.sf(uj[~lower]))
            x[:, j] = xj
        return x

    def to_normal(self, factors) -> np.ndarray:
        """u-space points (n, dim) of factor values (n, 6) in ``FACTOR_NAMES`` order."""
        x = np.atleast_2d(np.asarray(factors, dtype=float))
        if x.shape[1] != len(FACTOR_NAMES):
            raise must_be("factors", f"an array of shape (n, {len(FACTOR_NAMES)})", x.shape)
        u = np.empty((len(x), self.dim))
        for k, name in enumerate(self.names):
            u[:, k] = self.specs[name].to_normal(x[:, FACTOR_NAMES.index(name)])
        return u

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """`n` factor vectors (n, 6) of the population, through u-space."""
        return self.to_factors(rng.standard_normal((int(n), self.dim)))
