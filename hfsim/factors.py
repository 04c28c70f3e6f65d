"""The six human factors of the pilot model: names, units, distributions and presets.

Canonical names carry their unit. The Table 1 population (the Monte Carlo distributions) and the
Table 2 baseline with its +-20 % points come from Yang et al. (2014). The paper's Eq 13 prints the
shifted Rayleigh density without the square in the exponent; the density used here is the
Rayleigh one, ``(x - x0)/sigma^2 * exp(-(x - x0)^2 / (2 sigma^2))`` for ``x >= x0``, which is
``scipy.stats.rayleigh(loc=x0, scale=sigma)``.

A distribution is written in TOML as a table with a ``distribution`` key::

    [factors.dwell_time_s]
    distribution = "shifted_rayleigh"   # or rayleigh, normal, uniform, truncnormal, constant
    shift = 0.05
    sigma = 0.2
"""

from __future__ import annotations

import math
from statistics import NormalDist
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from .errors import ConfigError, check_number, must_be, unknown_name

__all__ = [
    "Factor",
    "FACTORS",
    "FACTOR_NAMES",
    "DistributionSpec",
    "parse_distribution",
    "table1_population",
    "table2_baseline",
    "validate_factor_values",
    "pilot_factors",
]


@dataclass(frozen=True)
class Factor:
    """One human factor of the pilot model."""

    name: str
    """Canonical name, with its unit."""
    symbol: str
    """The paper's symbol."""
    unit: str
    label: str
    """A short human-readable label for axes and tables."""
    meaning: str
    nonnegative: bool
    """True where a negative value has no meaning (times, thresholds)."""
    table1: Mapping[str, float | str]
    """The Monte Carlo population of Table 1, as a distribution spec."""
    baseline: float
    """Table 2 baseline."""
    low: float
    """Table 2 low value (baseline - 20 %)."""
    high: float
    """Table 2 high value (baseline + 20 %)."""
    positive: bool = False
    """True where zero is not allowed either (a zero dwell would read the instruments forever)."""
    minimum: float = -math.inf
    """The smallest value a flight accepts. [unit]"""
    maximum: float = math.inf
    """The largest value a flight accepts. [unit]"""

    @property
    def domain(self) -> tuple[float, float]:
        """Where a distribution of the factor may put mass: (0, inf) for a time or threshold,
        the whole line for a signed error. [unit]"""
        return (0.0 if self.nonnegative else -math.inf, math.inf)

    @property
    def value_range(self) -> tuple[float, float]:
        """The values a flight accepts, ``[minimum, maximum]``. [unit]"""
        return (self.minimum, self.maximum)

    @property
    def axis_label(self) -> str:
        return f"{self.label} {self.symbol} [{self.unit}]"


FACTORS: dict[str, Factor] = {
    f.name: f
    for f in (
        Factor(
            "dwell_time_s", "t_d", "s", "dwell time",
            "Time the pilot's gaze rests on each indicator of the scan before reading it.",
            True, {"distribution": "shifted_rayleigh", "shift": 0.05, "sigma": 0.2},
            0.5, 0.4, 0.6, positive=True, minimum=0.01, maximum=10.0,
        ),
        Factor(
            "pitch_observation_error_rad", "e_theta", "rad", "pitch observation error",
            "Error added to the pitch attitude the pilot reads from the attitude indicator.",
            False, {"distribution": "normal", "mean": 0.0, "sigma": 0.02},
            0.020, 0.016, 0.024, minimum=-0.5, maximum=0.5,
        ),
        Factor(
            "altitude_observation_error_m", "e_h", "m", "altitude observation error",
            "Error added to the altitude the pilot reads from the altimeter.",
            False, {"distribution": "normal", "mean": 0.0, "sigma": 2.0},
            2.0, 1.6, 2.4, minimum=-1000.0, maximum=1000.0,
        ),
        Factor(
            "altitude_threshold_m", "PCT_h", "m", "altitude perception threshold",
            "Altitude perception threshold: the pilot acts only when the perceived altitude "
            "differs from the expected one by at least this much.",
            True, {"distribution": "rayleigh", "sigma": 5.0},
            4.0, 3.2, 4.8, minimum=0.0, maximum=1000.0,
        ),
        Factor(
            "reaction_time_s", "T_RT", "s", "reaction time",
            "Time from a decision to act until the pilot's hand starts the elevator command.",
            True, {"distribution": "shifted_rayleigh", "shift": 0.05, "sigma": 0.1369},
            0.30, 0.24, 0.36, minimum=0.0, maximum=10.0,
        ),
        Factor(
            "elevator_motor_error_deg", "e_de", "deg", "elevator motor error",
            "Error added to the elevator deflection the pilot commands (Eq 10).",
            False, {"distribution": "normal", "mean": 0.0, "sigma": 2.0},
            2.0, 1.6, 2.4, minimum=-25.0, maximum=25.0,
        ),
    )
}
"""The value ranges: a dwell of at least 0.01 s (about one JSBSim step: a shorter one makes the
pilot read the instruments many times per step) and at most 10 s; a reaction time of at most
10 s; a pitch observation error of at most 0.5 rad (29 deg); an altitude observation error or altitude perception threshold of at
most 1000 m; an elevator motor error of at most 25 deg (the elevator's travel). A flight is 70 s: larger
values mean nothing, and huge ones (1e308) would overflow its clock."""

FACTOR_NAMES: tuple[str, ...] = tuple(FACTORS)

# distribution name -> (required parameters, optional parameters with defaults)
_DISTRIBUTIONS: dict[str, tuple[tuple[str, ...], dict[str, float]]] = {
    "shifted_rayleigh": (("sigma",), {"shift": 0.0}),
    "rayleigh": (("sigma",), {"shift": 0.0}),
    "normal": (("sigma",), {"mean": 0.0}),
    "uniform": (("low", "high"), {}),
    "truncnormal": (("sigma", "low", "high"), {"mean": 0.0}),
    "constant": (("value",), {}),
}
DISTRIBUTIONS = _DISTRIBUTIONS
"""{distribution: (required keys, {optional key: default})} of a ``[factors.NAME]`` table."""


@dataclass(frozen=True)
class DistributionSpec:
    """A validated distribution of one factor, optionally truncated to ``bounds``.

    `frozen()` gives the scipy.stats object of the untruncated distribution; `ppf`, `cdf`,
    `sf`, `isf` and `support` are those of the (truncated) distribution itself.
    """

    kind: str
    params: tuple[tuple[str, float], ...]
    bounds: tuple[float, float] | None = None
    """Truncation to [low, high] (``truncate`` in TOML), or None. [unit of the factor]"""

    def get(self, key: str) -> float:
        return dict(self.params)[key]

    def to_dict(self) -> dict[str, object]:
        out: dict[str, object] = {"distribution": self.kind, **dict(self.params)}
        if self.bounds is not None:
            out["truncate"] = list(self.bounds)
        return out

    # The distributions are written in closed form on scipy.special (ndtr, ndtri, log1p,
    # expm1): importing scipy.stats costs a second, which every campaign would pay before its
    # first flight. Each formula is scipy.stats' own, in its order of operations, so the
    # values are bit for bit those of scipy.stats.norm/rayleigh/uniform (tested).

    def _base_cdf(self, x, upper: bool = False):
        """cdf (or, with `upper`, sf) of the untruncated distribution."""
        # on use: reading a config loads no scipy (tests/test_architecture.py)
        import numpy as np
        from scipy import special as sc

        p = dict(self.params)
        if self.kind in ("normal", "truncnormal"):
            z = (x - p["mean"]) / p["sigma"]
            return sc.ndtr(-z if upper else z)
        if self.kind in ("shifted_rayleigh", "rayleigh"):
            r = np.maximum((x - p["shift"]) / p["sigma"], 0.0)
            return np.exp(-0.5 * r * r) if upper else -sc.expm1(-0.5 * r**2)
        lo, hi = p["low"], p["high"]  # uniform
        c = np.clip((x - lo) / (hi - lo), 0.0, 1.0)
        return 1.0 - c if upper else c

    def _base_ppf(self, u, upper: bool = False):
        """ppf (or, with `upper`, isf) of the untruncated distribution."""
        # on use: reading a config loads no scipy (tests/test_architecture.py)
        import numpy as np
        from scipy import special as sc

        p = dict(self.params)
        if self.kind in ("normal", "truncnormal"):
            z = -sc.ndtri(u) if upper else sc.ndtri(u)
            return z * p["sigma"] + p["mean"]
        if self.kind in ("shifted_rayleigh", "rayleigh"):
            r = np.sqrt(-2 * np.log(u)) if upper else np.sqrt(-2 * sc.log1p(-u))
            return r * p["sigma"] + p["shift"]
        lo, hi = p["low"], p["high"]
        return (1.0 - u if upper else u) * (hi - lo) + lo

    @property
    def _bounds(self) -> tuple[float, float] | None:
        """The truncation in force: `bounds`, or a truncnormal's [low, high]."""
        if self.kind == "truncnormal":
            b = (self.get("low"), self.get("high"))
            return b if self.bounds is None else (max(b[0], self.bounds[0]), min(b[1], self.bounds[1]))
        return self.bounds

    def _mass(self):
        """(F(low), F(high), sf(low), sf(high)) of the truncation bounds under the untruncated F."""
        lo, hi = self._bounds
        return (float(self._base_cdf(lo)), float(self._base_cdf(hi)),
                float(self._base_cdf(lo, upper=True)), float(self._base_cdf(hi, upper=True)))

    def _in_upper_tail(self) -> bool:
        """Truncated within the upper half: work with sf/isf there, where they are precise."""
        f_lo, _, _, _ = self._mass()
        return f_lo > 0.5

    def frozen(self):
        """The scipy.stats frozen distribution, untruncated (None for ``constant``)."""
        # on use: reading a config loads no scipy (tests/test_architecture.py)
        from scipy import stats

        p = dict(self.params)
        if self.kind in ("shifted_rayleigh", "rayleigh"):
            return stats.rayleigh(loc=p["shift"], scale=p["sigma"])
        if self.kind == "normal":
            return stats.norm(loc=p["mean"], scale=p["sigma"])
        if self.kind == "uniform":
            return stats.uniform(loc=p["low"], scale=p["high"] - p["low"])
        if self.kind == "truncnormal":
            a = (p["low"] - p["mean"]) / p["sigma"]
            b = (p["high"] - p["mean"]) / p["sigma"]
            return stats.truncnorm(a, b, loc=p["mean"], scale=p["sigma"])
        return None

    def ppf(self, u):
        """Inverse CDF: maps uniforms in (0, 1) to factor values."""
        # on use: reading a config loads no scipy (tests/test_architecture.py)
        import numpy as np

        u = np.asarray(u, dtype=float)
        if self.kind == "constant":
            return np.full_like(u, self.get("value"))
        if self._bounds is None:
            return self._base_ppf(u)
        f_lo, f_hi, sf_lo, sf_hi = self._mass()
        if self._in_upper_tail():
            x = self._base_ppf(sf_lo - u * (sf_lo - sf_hi), upper=True)
        else:
            x = self._base_ppf(f_lo + u * (f_hi - f_lo))
        return np.clip(x, *self._bounds)

    def isf(self, q):
        """Inverse survival function (precise in the upper tail): the value exceeded with
        probability `q`."""
        # on use: reading a config loads no scipy (tests/test_architecture.py)
        import numpy as np

        q = np.asarray(q, dtype=float)
        if self.kind == "constant":
            return np.full_like(q, self.get("value"))
        if self._bounds is None:
            return self._base_ppf(q, upper=True)
        f_lo, f_hi, sf_lo, sf_hi = self._mass()
        if self._in_upper_tail():
            x = self._base_ppf(sf_hi + q * (sf_lo - sf_hi), upper=True)
        else:
            x = self._base_ppf(f_hi - q * (f_hi - f_lo))
        return np.clip(x, *self._bounds)

    def cdf(self, x):
        """Cumulative distribution function at factor values `x` (a step for ``constant``)."""
        # on use: reading a config loads no scipy (tests/test_architecture.py)
        import numpy as np

        x = np.asarray(x, dtype=float)
        if self.kind == "constant":
            return (x >= self.get("value")).astype(float)
        if self._bounds is None:
            return self._base_cdf(x)
        f_lo, f_hi, sf_lo, sf_hi = self._mass()
        if self._in_upper_tail():
            return np.clip(1.0 - (self._base_cdf(x, upper=True) - sf_hi) / (sf_lo - sf_hi), 0.0, 1.0)
        return np.clip((self._base_cdf(x) - f_lo) / (f_hi - f_lo), 0.0, 1.0)

    def sf(self, x):
        """Survival function 1 - cdf, precise in the upper tail."""
        # on use: reading a config loads no scipy (tests/test_architecture.py)
        import numpy as np

        x = np.asarray(x, dtype=float)
        if self.kind == "constant":
            return (x < self.get("value")).astype(float)
        if self._bounds is None:
            return self._base_cdf(x, upper=True)
        f_lo, f_hi, sf_lo, sf_hi = self._mass()
        if self._in_upper_tail():
            return np.clip((self._base_cdf(x, upper=True) - sf_hi) / (sf_lo - sf_hi), 0.0, 1.0)
        return np.clip(1.0 - (self._base_cdf(x) - f_lo) / (f_hi - f_lo), 0.0, 1.0)

    def to_normal(self, x):
        """The standard-normal coordinate of factor values, ``Phi^-1(F(x))``, through the survival
        function in the upper half, so that the upper tail stays exact (u-space of the rare-event
        and boundary studies). [1]"""
        # on use: reading a config loads no scipy (tests/test_architecture.py)
        import numpy as np
        from scipy.stats import norm

        cdf, sf = self.cdf(x), self.sf(x)
        with np.errstate(divide="ignore"):
            return np.where(cdf <= 0.5, norm.ppf(cdf), norm.isf(sf))

    def support(self) -> tuple[float, float]:
        """(low, high) where the distribution has mass; +-inf where open. [unit]"""
        p = dict(self.params)
        if self.kind == "constant":
            return (p["value"], p["value"])
        if self.kind in ("shifted_rayleigh", "rayleigh"):
            lo, hi = p["shift"], math.inf
        elif self.kind == "uniform":
            lo, hi = p["low"], p["high"]
        else:
            lo, hi = -math.inf, math.inf
        bounds = self._bounds
        if bounds is not None:
            lo, hi = max(lo, bounds[0]), min(hi, bounds[1])
        return (float(lo), float(hi))


def parse_distribution(field: str, table: Mapping[str, object], factor: Factor | None = None) -> DistributionSpec:
    """Validate one ``[factors.NAME]`` table; `field` names it in errors (``campaign.factors.x``).

    ``truncate = true`` truncates the distribution to the value range of `factor` (its
    physical domain), ``truncate = [low, high]`` to those bounds. With `factor` given, the
    distribution must give only values a flight accepts: its support must lie in the factor's
    domain and its central 1 - 2e-9 of mass in the factor's value range (else the error says
    to truncate it).
    """
    if not isinstance(table, Mapping):
        raise must_be(field, "a table with a 'distribution' key", table)
    kind = table.get("distribution")
    if kind is None:
        raise must_be(f"{field}.distribution", "one of " + ", ".join(sorted(_DISTRIBUTIONS)), None)
    if kind not in _DISTRIBUTIONS:
        raise unknown_name(f"distribution in {field}.distribution", str(kind), _DISTRIBUTIONS)
    required, optional = _DISTRIBUTIONS[kind]
    allowed = set(required) | set(optional) | {"distribution", "truncate"}
    for key in table:
        if key not in allowed:
            raise unknown_name(f"key in {field} ({kind})", key, allowed - {"distribution"})
    params: dict[str, float] = dict(optional)
    for key in required:
        if key not in table:
            raise must_be(f"{field}.{key}", f"given for a {kind} distribution", None)
    for key in table:
        if key not in ("distribution", "truncate"):
            positive = key == "sigma"
            params[key] = check_number(f"{field}.{key}", table[key], low=0 if positive else None, low_open=positive)
    if kind in ("uniform", "truncnormal") and not params["low"] < params["high"]:
        raise must_be(f"{field}.high", f"> low ({params['low']})", params["high"])
    order = [*required, *sorted(optional)]
    bounds = _truncation(f"{field}.truncate", table.get("truncate", False), factor, kind)
    spec = DistributionSpec(str(kind), tuple((k, params[k]) for k in order), bounds)
    if spec._bounds is not None:  # `truncate`, or a truncnormal's own [low, high]: one mass rule
        f_lo, f_hi, sf_lo, sf_hi = spec._mass()
        if not max(f_hi - f_lo, sf_lo - sf_hi) > 1e-300:
            where = f"{field}.truncate" if bounds is not None else f"{field}.low and .high"
            raise must_be(where, f"bounds that hold some of the {kind} distribution's mass "
                          f"(mean {params.get('mean', 0.0):g}, sigma {params.get('sigma', 0.0):g})",
                          list(spec._bounds))
    else:
        _check_finite_values(field, spec)
    if factor is not None:
        _check_population(field, spec, factor)
    return spec


def _check_finite_values(field: str, spec: DistributionSpec) -> None:
    """Refuse parameters whose distribution overflows (a uniform 1e308 wide, a sigma of 1e308):
    its central 1 - 2e-9 of mass must be finite numbers, whatever the factor."""
    if spec.kind == "constant":
        return
    q_lo, q_hi = _extreme_quantiles(spec)
    if not (math.isfinite(q_lo) and math.isfinite(q_hi)):
        raise must_be(field, f"a {spec.kind} distribution of finite values", spec.to_dict())


def _truncation(field: str, value: object, factor: Factor | None, kind: str) -> tuple[float, float] | None:
    if value is False:
        return None
    if kind == "constant":
        raise must_be(field, "false for a constant", value)
    if value is True:
        if factor is None:
            raise must_be(field, "[low, high] (a factor's own range is not known here)", value)
        low, high = factor.value_range
        return (max(low, factor.domain[0]), high)
    if (isinstance(value, (list, tuple)) and len(value) == 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
            and math.isfinite(value[0]) and math.isfinite(value[1]) and value[0] < value[1]):
        return (float(value[0]), float(value[1]))
    raise must_be(field, "true, false or [low, high] with low < high", value)


def _extreme_quantiles(spec: DistributionSpec, u: float = 1e-9) -> tuple[float, float]:
    """The `u` and 1 - `u` quantiles, for the check below only.

    An untruncated distribution's are written with the standard library, so that reading a
    config does not import scipy (a quarter of a second before the workers start); the design's
    own values still come from :meth:`DistributionSpec.ppf`.
    """
    p = dict(spec.params)
    if spec._bounds is None:
        if spec.kind == "normal":
            z = NormalDist().inv_cdf(1.0 - u)
            return p["mean"] - z * p["sigma"], p["mean"] + z * p["sigma"]
        if spec.kind in ("shifted_rayleigh", "rayleigh"):
            r_lo, r_hi = math.sqrt(-2.0 * math.log1p(-u)), math.sqrt(-2.0 * math.log(u))
            shift = p.get("shift", 0.0)
            return shift + r_lo * p["sigma"], shift + r_hi * p["sigma"]
        if spec.kind == "uniform":
            width = p["high"] - p["low"]
            return p["low"] + u * width, p["low"] + (1.0 - u) * width
    q_lo, q_hi = (float(v) for v in spec.ppf([u, 1.0 - u]))
    return q_lo, q_hi


def _check_population(field: str, spec: DistributionSpec, factor: Factor) -> None:
    """Refuse a distribution that can give values a flight does not accept."""
    lo, hi = spec.support()
    v_lo, v_hi = factor.value_range
    if spec.kind == "constant":
        check_factor_value(factor, lo, f"{field}.value")
        return
    hint = f"; set truncate = true to keep it within [{v_lo:g}, {v_hi:g}] {factor.unit}"
    if factor.nonnegative and (lo < v_lo or (factor.positive and lo <= 0.0)):  # a time or threshold
        raise ConfigError(
            f"{field} ({spec.kind}) gives values down to {lo:g} {factor.unit}, but {factor.name} "
            f"must be >= {v_lo:g} {factor.unit}{hint}")
    q_lo, q_hi = _extreme_quantiles(spec)
    if q_lo < v_lo or q_hi > v_hi:
        raise ConfigError(
            f"{field} ({spec.kind}) puts mass on [{q_lo:.4g}, {q_hi:.4g}] {factor.unit}, beyond the "
            f"values a flight accepts for {factor.name}, [{v_lo:g}, {v_hi:g}] {factor.unit}{hint}")


def table1_population() -> dict[str, DistributionSpec]:
    """The Monte Carlo population of the paper's Table 1, one spec per factor."""
    return {
        name: parse_distribution(f"factors.{name}", f.table1, f) for name, f in FACTORS.items()
    }


def table2_baseline() -> dict[str, float]:
    """The tornado baseline of the paper's Table 2."""
    return {name: f.baseline for name, f in FACTORS.items()}


def validate_factor_values(
    values: Mapping[str, object],
    field: str = "factors",
    *,
    name_of: Callable[[str], str] | None = None,
) -> dict[str, float]:
    """Check a complete set of six factor values; return them as floats in canonical order.

    Errors name a factor ``<field>.<name>``, or ``name_of(name)`` where given (a CLI flag).
    """
    for key in values:
        if key not in FACTORS:
            raise unknown_name("factor", key, FACTORS)
    out: dict[str, float] = {}
    for name, factor in FACTORS.items():
        where = name_of(name) if name_of else f"{field}.{name}"
        if name not in values:
            raise must_be(where, "given", None)
        out[name] = check_factor_value(factor, check_number(where, values[name]), where)
    return out


def check_factor_value(factor: Factor, value: float, where: str) -> float:
    """`value` if a flight accepts it for `factor` (within its value range), else a one-line error."""
    lo, hi = factor.value_range
    if not lo <= value <= hi:
        raise must_be(where, f">= {lo:g} and <= {hi:g} [{factor.unit}]", value)
    return float(value)


def _check_table1() -> None:  # pragma: no cover - import-time sanity of the constants above
    for name, f in FACTORS.items():
        if not (f.low < f.baseline < f.high):
            raise ConfigError(f"factor table broken for {name}")


_check_table1()


def pilot_factors(factors: Mapping[str, float]) -> tuple[float, ...]:
    """The six factor values of one pilot as floats, in ``FACTOR_NAMES`` order (dwell time, pitch,
    altitude errors, altitude perception threshold, reaction time, elevator motor error); the dwell time must be > 0
    (infinite allowed: a pilot who never looks away)."""
    dwell_time_s = check_number("factors.dwell_time_s", float(factors["dwell_time_s"]), low=0, low_open=True,
                                finite=False)
    return (dwell_time_s, *(float(factors[name]) for name in FACTOR_NAMES[1:]))
