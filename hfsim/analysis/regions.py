"""Good regions for validation: boxes and oblique regions, their files, statistics and samplers.

A `Region` is what a validation campaign flies in and what ``validations.csv`` has one row of:

* **interval limits** ``low <= x_j <= high`` on some factors (an axis-aligned box; a PRIM
  `~hfsim.analysis.boxes.Box` converts with `as_region`), and
* **half-spaces** ``sum_j a_j x_j <= b`` over named factors in their physical units (a_j in
  1/unit of factor j, b in 1): an oblique region such as the diagonal band of the paper
  campaign in (e_theta, e_de), which a pair of parallel half-spaces ``|a.x - c| <= w`` holds;
* a **surrogate** ``P(good | x) >= level``: the good region a boundary study learned
  (``hfsim boundary run``), as the data of a self-contained predictor
  (:class:`~hfsim.analysis.surrogate_predictor.SurrogatePredictor`: the population, the GPs'
  training points, targets and hyperparameters, the level), so that testing a point needs no
  study code. It samples by rejection like the half-spaces.

A region carries the statistics a validation is judged by: in-sample ``stats`` (coverage,
density, mass over the runs it was found on) and ``held_out`` ones: the density it claims for new
pilots, with an interval (`held_out_stats`: its in-sample density less the selection's optimism,
measured by stratified K-fold cross-validation of the method that found it).

**Files.** ``Region.write`` writes JSON of format ``"hfsim-region"``::

    {"format": "hfsim-region", "name": "oblique", "method": "pca-prim", "fpm_m": 22.3,
     "restrictions": "-0.0125 <= e_theta + 0.0069 rad/deg * e_de <= 0.0106 rad",
     "limits": {"dwell_time_s": {"low": 0.05, "high": 0.47, "low_restricted": false,
                                 "high_restricted": true}},
     "halfspaces": [{"coefficients": {"pitch_observation_error_rad": 38.2,
                                      "elevator_motor_error_deg": 0.264}, "bound": 0.405}, ...],
     "extent": {"pitch_observation_error_rad": {"low": -0.062, "high": 0.057}, ...},
     "stats": {"coverage": 0.9, "density": 0.9, "mass": 0.5, "n_runs": 500, ...},
     "held_out": {"density": 0.86, "coverage": 0.85, "method": "5-fold stratified CV", ...},
     "settings": {...}}

`read_region` reads it, and also a ``box.json`` of format ``"hfsim-box"``, so a validation takes
any region file. ``extent`` is not a restriction: it is the range of the runs the region was found
on, along factors that only half-spaces restrict, for uniform sampling and for plots.

**Samplers** (`sample_region`). ``mode="population"``: the campaign's population (the six
factors' `~hfsim.factors.DistributionSpec`) restricted to the region: each limited factor by
truncated inverse-CDF sampling (exact, no rejection), then rejection of the draws outside the
half-spaces, in batches with a bounded number of draws. The good ratio of such a campaign
estimates the region's density under the population, which is what ``density_held_out``
estimates from the original runs. ``mode="uniform"``: uniform over the region's bounding box
(limits, else extent) intersected with the supports, restricted by rejection; the factors the
region leaves free follow the population. Both never return a point outside the region.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import norm
from sklearn.model_selection import StratifiedKFold

from ..errors import check_integer, check_number, check_optional_object, must_be, unknown_name
from ..factors import DistributionSpec, FACTORS, FACTOR_NAMES, parse_distribution, table1_population
from ..files import json_safe, write_json_atomic
from .boxes import BOX_FORMAT, Box, read_format_file, subset_labels
from .intervals import wilson_interval
from .labels import Labels
from .surrogate_predictor import SurrogatePredictor

__all__ = [
    "HalfSpace", "PAPER_BOX", "REGION_FORMAT", "Region", "SAMPLE_MODES", "as_region", "held_out_stats",
    "paper_region", "read_region", "region_stats", "sample_region",
]

log = logging.getLogger(__name__)

REGION_FORMAT = "hfsim-region"
SAMPLE_MODES = ("population", "uniform")
PAPER_BOX = {
    "pitch_observation_error_rad": (0.0, 0.02),
    "dwell_time_s": (0.05, 0.45),
    "elevator_motor_error_deg": (-0.08, 0.08),
}
"""The paper's validation box (section 4.3; e_theta in [0, 0.02] rad, see NOTES.md). [factor units]"""
DEFAULT_HELD_OUT_FOLDS = 5
DEFAULT_HELD_OUT_REPEATS = 1


def _symbol(name: str) -> str:
    return FACTORS[name].symbol


def _typical_scale(name: str) -> float:
    """Standard deviation of a factor under Table 1 (normal: sigma; Rayleigh: sigma sqrt((4 - pi)/2)). [unit]"""
    t = FACTORS[name].table1
    sigma = float(t.get("sigma", 1.0))
    return sigma * math.sqrt((4 - math.pi) / 2) if "rayleigh" in str(t.get("distribution")) else sigma


def _g(v: float) -> str:
    return f"{v:.4g}"


@dataclass(frozen=True)
class HalfSpace:
    """``sum_j coefficients[j] * x_j <= bound`` over named factors in their units."""

    coefficients: Mapping[str, float]
    """factor -> a_j. [1/unit of the factor]"""
    bound: float
    """b. [1]"""

    def __post_init__(self):
        if not isinstance(self.coefficients, Mapping) or not self.coefficients:
            raise must_be("halfspace.coefficients", "an object of factor -> number", self.coefficients)
        for name, a in self.coefficients.items():
            if name not in FACTOR_NAMES:
                raise unknown_name("factor in half-space", str(name), FACTOR_NAMES)
            check_number(f"halfspace.coefficients.{name}", a)
        if all(float(a) == 0 for a in self.coefficients.values()):
            raise must_be("halfspace.coefficients", "not all zero", dict(self.coefficients))
        check_number("halfspace.bound", self.bound)

    @property
    def factors(self) -> tuple[str, ...]:
        return tuple(self.coefficients)

    def value(self, values) -> np.ndarray:
        """``sum_j a_j x_j`` of the rows of `values`: a frame with the factor columns, or an (n, 6)
        array in `FACTOR_NAMES` order. [1]"""
        column = _columns(values, self.factors)[1]
        return sum(float(a) * column(n) for n, a in self.coefficients.items())

    def to_dict(self) -> dict:
        return {"coefficients": {n: float(a) for n, a in self.coefficients.items()}, "bound": float(self.bound)}

    @classmethod
    def from_dict(cls, data: Mapping, where: str = "halfspace") -> "HalfSpace":
        if not isinstance(data, Mapping) or "coefficients" not in data or "bound" not in data:
            raise must_be(where, "an object {coefficients: {factor: a}, bound: b}", data)
        coef = data["coefficients"]
        if not isinstance(coef, Mapping):
            raise must_be(f"{where}.coefficients", "an object of factor -> number", coef)
        return cls({str(k): check_number(f"{where}.coefficients.{k}", v) for k, v in coef.items()},
                   check_number(f"{where}.bound", data["bound"]))

    def _normalized(self) -> tuple[str, dict[str, float], float, bool]:
        """(lead factor, coefficients / a_lead, bound / a_lead, flipped): x_lead + ... <= (>=) b'.

        The lead factor is the one whose term varies most over the Table 1 population (the largest
        ``|a_j| * sd_j``), so the bound reads in the unit of the factor that matters most.
        """
        lead = max(self.coefficients, key=lambda n: abs(float(self.coefficients[n])) * _typical_scale(n))
        a0 = float(self.coefficients[lead])
        return lead, {n: float(a) / a0 for n, a in self.coefficients.items()}, float(self.bound) / a0, a0 < 0

    def expression(self) -> str:
        """The left-hand side scaled to the lead factor's unit: ``e_theta + 0.0069 rad/deg * e_de``."""
        lead, coef, _, _ = self._normalized()
        parts = [_symbol(lead)]
        for n, c in coef.items():
            if n == lead or c == 0:
                continue
            unit = f" {FACTORS[lead].unit}/{FACTORS[n].unit}" if FACTORS[n].unit != FACTORS[lead].unit else ""
            parts.append(f"{'-' if c < 0 else '+'} {_g(abs(c))}{unit} * {_symbol(n)}")
        return " ".join(parts)

    def text(self) -> str:
        lead, _, b, flipped = self._normalized()
        return f"{self.expression()} {'>=' if flipped else '<='} {_g(b)} {FACTORS[lead].unit}"


def _bands(halfspaces: Sequence[HalfSpace]) -> list[tuple]:
    """Pair opposite parallel half-spaces into bands: a list of (expression, low, high, unit) or (HalfSpace,)."""
    used, out = set(), []
    for i, h in enumerate(halfspaces):
        if i in used:
            continue
        lead, coef, b, flipped = h._normalized()
        for j in range(i + 1, len(halfspaces)):
            g = halfspaces[j]
            if j in used or set(g.coefficients) != set(h.coefficients):
                continue
            lead_g, coef_g, b_g, flipped_g = g._normalized()
            same = lead_g == lead and all(math.isclose(coef[n], coef_g[n], rel_tol=1e-9, abs_tol=1e-12) for n in coef)
            if same and flipped != flipped_g:
                low, high = (b, b_g) if flipped else (b_g, b)
                used |= {i, j}
                out.append((h.expression(), low, high, FACTORS[lead].unit))
                break
        else:
            used.add(i)
            out.append((h,))
    return out


@dataclass(frozen=True)
class Region:
    """A good region: interval limits on some factors and half-spaces (see the module doc)."""

    name: str
    """Its name in validations.csv: ``prim``, ``paper``, ``oblique``, ..."""
    limits: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    """factor -> (low, high), in the factor's unit."""
    restricted: Mapping[str, tuple[bool, bool]] = field(default_factory=dict)
    """factor -> (low side restricted, high side restricted); a free side is the sample's extreme."""
    halfspaces: tuple[HalfSpace, ...] = ()
    extent: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    """Range of the runs the region was found on, along factors only half-spaces restrict (not a
    restriction: the bounding box for uniform sampling and plots). [factor units]"""
    method: str = "manual"
    """What found it: ``prim``, ``pca-prim``, ``logistic``, ``paper``, ``manual``."""
    fpm_m: float | None = None
    """The FPM of the labels it was found with. [m]"""
    stats: Mapping[str, float] = field(default_factory=dict)
    """In-sample: coverage, density, mass, n_runs, n_inside, n_good_inside."""
    held_out: Mapping[str, object] = field(default_factory=dict)
    """On held-out runs: density, coverage, n_inside, n_good_inside, method, folds."""
    settings: Mapping[str, object] = field(default_factory=dict, repr=False)
    """The method's settings (alpha, threshold, rotation, ...)."""
    surrogate: Mapping[str, object] | None = field(default=None, repr=False)
    """A model restriction, P(good) >= level under a boundary study's surrogate: the data of a
    :class:`~hfsim.analysis.surrogate_predictor.SurrogatePredictor` (None: no such restriction)."""
    label_column: str = "fpi_m"
    """The metric column its labels were on (``hfsim analyze --label-column``); its FPM is in that
    column's unit, and ``hfsim validate`` labels on the same column."""

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.strip():
            raise must_be("region.name", "a non-empty string", self.name)
        for what, table in (("limits", self.limits), ("extent", self.extent)):
            for name, pair in table.items():
                if name not in FACTOR_NAMES:
                    raise unknown_name(f"factor in region {what}", str(name), FACTOR_NAMES)
                low, high = (check_number(f"region.{what}.{name}.{s}", v) for s, v in zip(("low", "high"), pair))
                if not low < high:
                    raise must_be(f"region.{what}.{name}.high", f"> low ({low})", high)
        object.__setattr__(self, "halfspaces", tuple(self.halfspaces))
        for h in self.halfspaces:
            if not isinstance(h, HalfSpace):
                raise must_be("region.halfspaces", "a list of HalfSpace", type(h).__name__)
        if not self.limits and not self.halfspaces and self.surrogate is None:
            raise must_be(f"region {self.name!r}", "restricting some factor (limits, half-spaces or a surrogate)",
                          "none")
        if self.surrogate is not None:
            self.predictor  # noqa: B018 - a malformed predictor is refused when the region is made

    @cached_property
    def predictor(self):
        """The surrogate restriction's :class:`~hfsim.analysis.surrogate_predictor.SurrogatePredictor`
        (built once), or None."""
        if self.surrogate is None:
            return None

        return SurrogatePredictor(self.surrogate, where=f"region {self.name!r}.surrogate")

    # --- what it is --------------------------------------------------------------------------

    @property
    def factors(self) -> tuple[str, ...]:
        """Every factor the region restricts, in canonical order."""
        used = set(self.limits) | {n for h in self.halfspaces for n in h.factors}
        if self.surrogate is not None:
            used |= set(self.predictor.axes)
        return tuple(n for n in FACTOR_NAMES if n in used)

    @property
    def density_in_sample(self) -> float:
        return float(self.stats.get("density", float("nan")))

    @property
    def density_held_out(self) -> float:
        value = self.held_out.get("density")
        return float("nan") if value is None else float(value)

    @property
    def coverage(self) -> float:
        return float(self.stats.get("coverage", float("nan")))

    def contains(self, values: pd.DataFrame | np.ndarray) -> np.ndarray:
        """True for the rows inside: a frame with the factor columns, or an (n, 6) array in
        `FACTOR_NAMES` order."""
        n, column = _columns(values, self.factors)  # a frame's columns as they are: no (n, 6) copy
        inside = np.ones(n, bool)
        for name, (low, high) in self.limits.items():
            v = column(name)
            inside &= (v >= low) & (v <= high)
        for h in self.halfspaces:
            inside &= h.value(values) <= h.bound
        if self.surrogate is not None:
            inside &= self.predictor.contains(as_array(values, self.factors))
        return inside

    def restrictions(self) -> str:
        """One line for the validation table: ``e_theta <= 0.0115 rad; -0.01 <= e_theta + ... rad``."""
        parts = []
        for name in FACTOR_NAMES:
            if name not in self.limits:
                continue
            low, high = self.limits[name]
            lo_r, hi_r = self.restricted.get(name, (True, True))
            sym, unit = _symbol(name), FACTORS[name].unit
            if lo_r and hi_r:
                parts.append(f"{sym} in [{_g(low)}, {_g(high)}] {unit}")
            elif hi_r:
                parts.append(f"{sym} <= {_g(high)} {unit}")
            elif lo_r:
                parts.append(f"{sym} >= {_g(low)} {unit}")
        for band in _bands(self.halfspaces):
            if len(band) == 1:
                parts.append(band[0].text())
            else:
                expr, low, high, unit = band
                parts.append(f"{_g(low)} <= {expr} <= {_g(high)} {unit}")
        if self.surrogate is not None:
            n = len(self.surrogate.get("training_run_ids") or self.surrogate["fpi_model"]["u"])
            parts.append(f"P(good) >= {self.predictor.level:g} under the boundary surrogate of {n} flights "
                         f"(FPM {self.predictor.fpm_m:.4g} m)")
        return "; ".join(parts)

    def to_frame(self) -> pd.DataFrame:
        """One row per restriction: kind (interval | halfspace), factors, text, low, high, bound."""
        rows = []
        for name, (low, high) in self.limits.items():
            lo_r, hi_r = self.restricted.get(name, (True, True))
            rows.append({"kind": "interval", "factors": name, "text": name, "low": low, "high": high,
                         "low_restricted": lo_r, "high_restricted": hi_r, "bound": float("nan")})
        for h in self.halfspaces:
            rows.append({"kind": "halfspace", "factors": ", ".join(h.factors), "text": h.text(),
                         "low": float("nan"), "high": float("nan"), "low_restricted": False,
                         "high_restricted": False, "bound": float(h.bound)})
        if self.surrogate is not None:
            rows.append({"kind": "surrogate", "factors": ", ".join(self.predictor.axes),
                         "text": f"P(good) >= {self.predictor.level:g}", "low": self.predictor.level,
                         "high": float("nan"), "low_restricted": True, "high_restricted": False,
                         "bound": float("nan")})
        return pd.DataFrame(rows, columns=["kind", "factors", "text", "low", "high", "low_restricted",
                                           "high_restricted", "bound"])

    # --- statistics --------------------------------------------------------------------------

    def with_stats(self, labels: Labels, *, held_out: Mapping | None = None) -> "Region":
        """The region with its in-sample stats over `labels` (and `held_out` where given)."""
        return replace(self, stats=region_stats(self, labels), fpm_m=labels.fpm_m, label_column=labels.column,
                       held_out=dict(held_out) if held_out is not None else dict(self.held_out))

    def with_held_out(self, held_out: Mapping) -> "Region":
        return replace(self, held_out=dict(held_out))

    # --- files -------------------------------------------------------------------------------

    def to_dict(self) -> dict:
        limits = {}
        for name, (low, high) in self.limits.items():
            lo_r, hi_r = self.restricted.get(name, (True, True))
            limits[name] = {"low": float(low), "high": float(high), "low_restricted": bool(lo_r),
                            "high_restricted": bool(hi_r)}
        return json_safe({
            "format": REGION_FORMAT,
            "name": self.name,
            "method": self.method,
            "fpm_m": self.fpm_m,
            "restrictions": self.restrictions(),
            "limits": limits,
            "halfspaces": [h.to_dict() for h in self.halfspaces],
            "extent": {n: {"low": float(lo), "high": float(hi)} for n, (lo, hi) in self.extent.items()},
            "stats": dict(self.stats),
            "held_out": dict(self.held_out),
            "settings": dict(self.settings),
            **({"surrogate": dict(self.surrogate)} if self.surrogate is not None else {}),
            **self._label_column_dict(),
        })

    def _label_column_dict(self) -> dict:
        """``label_column`` for the file where it is not fpi_m (files of fpi_m labels stay as they were)."""
        return {} if self.label_column == "fpi_m" else {"label_column": self.label_column}

    def to_box(self) -> Box:
        """The region as a `Box` (only for a region without half-spaces or surrogate)."""
        if self.halfspaces:
            raise must_be(f"region {self.name!r}", "without half-spaces to be written as a box", len(self.halfspaces))
        if self.surrogate is not None:
            raise must_be(f"region {self.name!r}", "without a surrogate to be written as a box", "one")
        return Box(dict(self.limits), self.method, self.fpm_m, dict(self.restricted), dict(self.stats),
                   dict(self.settings))

    def write(self, path: str | Path, *, format: str = REGION_FORMAT) -> Path:
        """Write the region file; ``format=BOX_FORMAT`` writes a ``box.json`` that `read_box` reads
        too (a region without half-spaces), with ``name``, ``restrictions`` and ``held_out`` added."""
        if format == BOX_FORMAT:
            data = json_safe({**self.to_box().to_dict(), "name": self.name, "restrictions": self.restrictions(),
                                "held_out": dict(self.held_out), **self._label_column_dict()})
        elif format == REGION_FORMAT:
            data = self.to_dict()
        else:
            raise unknown_name("region file format", str(format), (REGION_FORMAT, BOX_FORMAT))
        return write_json_atomic(data, path)

    @classmethod
    def from_dict(cls, data: Mapping, where: str = "region") -> "Region":
        if not isinstance(data, Mapping):
            raise must_be(where, "a JSON object", type(data).__name__)
        fmt = data.get("format")
        if fmt == BOX_FORMAT:
            box = Box.from_dict(data, where=where)
            held_out = check_optional_object(f"{where}.held_out", data.get("held_out"))
            region = as_region(box, name=data.get("name"), held_out=held_out)
            return replace(region, label_column=_label_column(data, where))
        if fmt != REGION_FORMAT:
            raise must_be(f"{where}.format", f"{REGION_FORMAT!r} or {BOX_FORMAT!r}", fmt)
        limits, restricted = {}, {}
        limits_in = data.get("limits") or {}
        if not isinstance(limits_in, Mapping):
            raise must_be(f"{where}.limits", "an object of factor -> {low, high}", limits_in)
        for name, entry in limits_in.items():
            if not isinstance(entry, Mapping) or "low" not in entry or "high" not in entry:
                raise must_be(f"{where}.limits.{name}", "an object {low, high}", entry)
            limits[str(name)] = (entry["low"], entry["high"])
            restricted[str(name)] = (bool(entry.get("low_restricted", True)), bool(entry.get("high_restricted", True)))
        extent_in = data.get("extent") or {}
        if not isinstance(extent_in, Mapping):
            raise must_be(f"{where}.extent", "an object of factor -> {low, high}", extent_in)
        extent = {}
        for name, entry in extent_in.items():
            if not isinstance(entry, Mapping) or "low" not in entry or "high" not in entry:
                raise must_be(f"{where}.extent.{name}", "an object {low, high}", entry)
            extent[str(name)] = (entry["low"], entry["high"])
        spaces_in = data.get("halfspaces") or []
        if not isinstance(spaces_in, (list, tuple)):
            raise must_be(f"{where}.halfspaces", "a list", spaces_in)
        spaces = tuple(HalfSpace.from_dict(h, f"{where}.halfspaces[{i}]") for i, h in enumerate(spaces_in))
        fpm = data.get("fpm_m")
        if fpm is not None:
            fpm = check_number(f"{where}.fpm_m", fpm)
        name = data.get("name") or "region"
        surrogate = data.get("surrogate")
        if surrogate is not None and not isinstance(surrogate, Mapping):
            raise must_be(f"{where}.surrogate", "a predictor object", type(surrogate).__name__)
        tables = {key: check_optional_object(f"{where}.{key}", data.get(key))
                  for key in ("stats", "held_out", "settings")}
        return cls(str(name), limits, restricted, spaces, extent, str(data.get("method", "manual")), fpm,
                   _from_json(tables["stats"]), _from_json(tables["held_out"]), tables["settings"],
                   None if surrogate is None else dict(surrogate), _label_column(data, where))


def _label_column(data: Mapping, where: str) -> str:
    column = data.get("label_column", "fpi_m")
    if not isinstance(column, str) or not column:
        raise must_be(f"{where}.label_column", "a column name", column)
    return column


def _from_json(obj) -> dict:
    """Stats read back: null as NaN."""
    return {k: (float("nan") if v is None else v) for k, v in dict(obj or {}).items()}


def _columns(values, needed: Sequence[str]):
    """(rows, name -> that factor's values) of a frame or an (n, 6) array, checked as `as_array`."""
    if isinstance(values, pd.DataFrame):
        as_array(values.iloc[:0], needed)  # the missing-column error, on no rows
        return len(values), lambda name: (values[name].to_numpy(float) if name in values.columns
                                          else np.full(len(values), np.nan))
    x = as_array(values, needed)
    return len(x), lambda name: x[:, FACTOR_NAMES.index(name)]


def as_array(values, needed: Sequence[str] = FACTOR_NAMES) -> np.ndarray:
    """An (n, 6) float array in FACTOR_NAMES order from a frame (factors not in it: NaN) or an array."""
    if isinstance(values, pd.DataFrame):
        missing = [n for n in needed if n not in values.columns]
        if missing:
            raise unknown_name("factor column", missing[0], [c for c in values.columns if c in FACTOR_NAMES])
        out = np.full((len(values), len(FACTOR_NAMES)), np.nan)
        for j, name in enumerate(FACTOR_NAMES):
            if name in values.columns:
                out[:, j] = values[name].to_numpy(float)
        return out
    x = np.asarray(values, float)
    if x.ndim != 2 or x.shape[1] != len(FACTOR_NAMES):
        raise must_be("factor values", f"an (n, {len(FACTOR_NAMES)}) array in FACTOR_NAMES order", x.shape)
    return x


def as_region(obj: Region | Box, *, name: str | None = None, held_out: Mapping | None = None) -> Region:
    """A `Region` from a Box (its limits, restricted sides, stats; `name` defaults to its method)."""
    if isinstance(obj, Region):
        out = obj if name is None else replace(obj, name=name)
        return out if held_out is None else out.with_held_out(held_out)
    if not isinstance(obj, Box):
        raise must_be("region", "a Region or a Box", type(obj).__name__)
    held = held_out if held_out is not None else obj.details.get("held_out") if obj.details else None
    return Region(
        name or obj.method, dict(obj.limits), dict(obj.restricted), (), {}, obj.method, obj.fpm_m,
        dict(obj.stats), _from_json(held), {k: v for k, v in dict(obj.details).items() if k != "held_out"},
    )


def read_region(path: str | Path) -> Region:
    """Read a region file (``"hfsim-region"``) or a ``box.json`` (``"hfsim-box"``); one-line errors."""
    path, data = read_format_file(path, "region file", "an existing region or box JSON file",
                                  f"\"format\": \"{REGION_FORMAT}\" or \"{BOX_FORMAT}\" (a hand-written box: "
                                  f"\"{BOX_FORMAT}\")")
    return Region.from_dict(data, where=path.name)


def paper_region() -> Region:
    """The paper's own validation box (e_theta in [0, 0.02] rad, t_d in [0.05, 0.45] s, e_de in
    [-0.08, 0.08] deg; the other factors as the population)."""
    return Region("paper", dict(PAPER_BOX), {n: (True, True) for n in PAPER_BOX}, method="paper",
                  settings={"source": "Yang et al. 2014, section 4.3 (e_theta read as [0, 0.02] rad)"})


# ------------------------------------------------------------------------------------ statistics


def region_stats(region: Region | Box, labels: Labels) -> dict:
    """Coverage, density, mass and counts of a region over labelled runs."""
    region = as_region(region)
    inside = region.contains(labels.runs)
    good = labels.good
    n_in, k_in, n, n_good = int(inside.sum()), int((inside & good).sum()), int(good.size), int(good.sum())
    return {
        "n_runs": n, "n_inside": n_in, "n_good_inside": k_in,
        "coverage": k_in / n_good if n_good else float("nan"),
        "density": k_in / n_in if n_in else float("nan"),
        "mass": n_in / n if n else float("nan"),
    }


def held_out_stats(
    labels: Labels,
    fit: Callable[[Labels], Region | Box | None],
    *,
    folds: int = DEFAULT_HELD_OUT_FOLDS,
    repeats: int = DEFAULT_HELD_OUT_REPEATS,
    region: Region | Box | None = None,
    confidence: float = 0.95,
    seed: int | np.random.SeedSequence = 0,
) -> dict:
    """The density that `region` (default: ``fit(labels)``) claims for new pilots, by stratified
    K-fold cross-validation of `fit` (labels -> region, or None for no region).

    **The claim** (``density``, ``ci_low``, ``ci_high``) is the region's in-sample density
    corrected for the optimism of the selection: each fold fit (on the runs of K-1 folds) has a
    density on its training runs and one on its held-out runs, and their mean difference over the
    folds, weighted by the held-out runs inside, is the optimism ``O``; the claim is
    ``d_in - O``. Its interval is normal, with a variance that adds the binomial variance of the
    region's in-sample density (Agresti-Coull) and that of ``O`` (the spread of the fold
    differences over the number of fold fits). It is what a validation campaign inside this region
    estimates. `repeats` repeats the K-fold split with new shuffles (more fold fits, a steadier ``O``).

    The pooled held-out density of the fold regions (``density_folds`` with its Wilson interval
    ``ci_low_folds``, ``ci_high_folds``; ``n_inside``, ``n_good_inside`` and ``coverage`` count the
    first repeat's held-out runs) was the claim before: it is the density of *other* regions (each
    fold's, fit on fewer runs, narrower or wider than this one) and its Wilson interval treats them
    as one region. On the paper campaign the fold regions were narrower and denser (mass 0.50
    against 0.53), so it claimed 0.945 [0.910, 0.967] for a region whose validation found 0.897.
    Measured on 120 planted populations of the paper's shape (the blurred band of
    :mod:`hfsim.analysis.synthetic`, 500 runs each; :func:`hfsim.analysis.validation.claim_calibration`;
    ``tests/analysis/test_region_calibration.py``): the 95 % interval of this claim covers the
    region's true density in 97.5 % (oblique) and 95.8 % (PRIM) of them (mean error -0.004 and
    -0.013; half-widths 0.048 and 0.069), and a 300-pilot validation bears it out in 95.8 % and
    95.8 %; the pooled-folds claim covered the truth in 79 % and 80 %, and its interval held the
    validation's ratio in 70 % and 73 %; the PRIM box's in-sample density is 0.042 high.
    """
    folds = check_integer("folds", folds, minimum=2)
    repeats = check_integer("repeats", repeats, minimum=1)
    confidence = check_number("confidence", confidence, low=0.0, high=1.0, low_open=True, high_open=True)
    y = labels.good
    smallest = int(min(y.sum(), (~y).sum()))
    k = int(min(folds, smallest))
    method = (f"{k}-fold stratified cross-validation" + (f" x {repeats}" if repeats > 1 else "")
              + ", optimism-corrected")
    nan = float("nan")
    if k < 2:
        return {"method": method, "folds": k, "repeats": repeats, "n_inside": 0, "n_good_inside": 0,
                "density": nan, "coverage": nan, "ci_low": nan, "ci_high": nan, "folds_without_region": k}
    final = fit(labels) if region is None else region
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    rng = np.random.default_rng(ss)
    n_in = k_in = empty = 0
    gaps, weights = [], []
    for r in range(repeats):
        splitter = StratifiedKFold(n_splits=k, shuffle=True, random_state=int(rng.integers(2**31 - 1)))
        for train, test in splitter.split(np.zeros(len(y)), y):
            train_labels = subset_labels(labels, train)
            fold_region = fit(train_labels)
            if fold_region is None:
                empty += 1
                continue
            fold_region = as_region(fold_region)
            inside = fold_region.contains(labels.runs.iloc[test])
            n_f, k_f = int(inside.sum()), int((inside & y[test]).sum())
            if r == 0:
                n_in += n_f
                k_in += k_f
            if n_f:
                gaps.append(region_stats(fold_region, train_labels)["density"] - k_f / n_f)
                weights.append(n_f)
    lo_f, hi_f = wilson_interval(k_in, n_in, confidence)
    out = {"method": method, "folds": k, "repeats": repeats, "n_inside": n_in, "n_good_inside": k_in,
           "coverage": k_in / int(y.sum()), "density_folds": k_in / n_in if n_in else nan,
           "ci_low_folds": lo_f, "ci_high_folds": hi_f, "folds_without_region": empty}
    if final is None or len(gaps) < 2:
        return {**out, "density": nan, "ci_low": nan, "ci_high": nan, "optimism": nan, "optimism_se": nan,
                "density_in_sample": nan}
    st = region_stats(final, labels)
    w = np.asarray(weights, float) / np.sum(weights)
    g = np.asarray(gaps, float)
    optimism = float(w @ g)
    optimism_se = float(np.sqrt(np.sum(w**2 * (g - optimism) ** 2) * len(g) / (len(g) - 1)))
    z = float(_normal_quantile(0.5 + confidence / 2))
    n, kk = st["n_inside"], st["n_good_inside"]
    p_tilde = (kk + z * z / 2) / (n + z * z)
    se = float(np.sqrt(p_tilde * (1 - p_tilde) / (n + z * z) + optimism_se**2))
    density = float(np.clip(st["density"] - optimism, 0.0, 1.0))
    return {**out, "density": density, "ci_low": float(max(density - z * se, 0.0)),
            "ci_high": float(min(density + z * se, 1.0)), "se": se, "optimism": optimism,
            "optimism_se": optimism_se, "fold_fits": len(g), "density_in_sample": float(st["density"])}


def _normal_quantile(q: float) -> float:
    return float(norm.ppf(q))


# -------------------------------------------------------------------------------------- sampling


def _specs(specs) -> dict[str, DistributionSpec]:
    if specs is None:
        return table1_population()
    if not isinstance(specs, Mapping):
        raise must_be("specs", "a mapping of factor -> DistributionSpec", type(specs).__name__)
    out = {}
    for name in FACTOR_NAMES:
        if name not in specs:
            raise must_be(f"specs.{name}", "given (a distribution for each of the six factors)", None)
        spec = specs[name]
        out[name] = spec if isinstance(spec, DistributionSpec) else parse_distribution(f"specs.{name}", spec)
    for name in specs:
        if name not in FACTOR_NAMES:
            raise unknown_name("factor in specs", str(name), FACTOR_NAMES)
    return out


def _draw(spec: DistributionSpec, name: str, low: float, high: float, mode: str, size: int,
          rng: np.random.Generator) -> np.ndarray:
    """Draws of one factor inside [low, high] ∩ support: truncated inverse CDF or uniform."""
    if spec.kind == "constant":
        return np.full(size, spec.get("value"))
    s_lo, s_hi = spec.support()
    lo, hi = max(low, s_lo), min(high, s_hi)
    if mode == "uniform":
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise must_be(f"region.limits.{name}", "finite for uniform sampling (give limits or extent)", (low, high))
        if not lo < hi:
            raise must_be(f"region.limits.{name}", f"overlapping the support {spec.support()}", (low, high))
        return rng.uniform(lo, hi, size)
    c_lo = float(spec.cdf(lo)) if math.isfinite(lo) else 0.0
    c_hi = float(spec.cdf(hi)) if math.isfinite(hi) else 1.0
    if not c_hi > c_lo:
        raise must_be(f"region.limits.{name}", f"holding some of the population's mass (support {spec.support()})",
                      (low, high))
    x = spec.ppf(rng.uniform(c_lo, c_hi, size))
    return np.clip(x, lo, hi)


def sample_region(
    region: Region | Box,
    specs: Mapping[str, DistributionSpec] | None,
    n: int,
    rng: np.random.Generator | int | np.random.SeedSequence | None = None,
    *,
    mode: str = "population",
    max_draws: int | None = None,
) -> pd.DataFrame:
    """`n` factor vectors inside `region`: a frame with the six factor columns in canonical order.

    ``mode="population"`` draws the population `specs` (factor -> DistributionSpec or its table;
    None: Table 1) restricted to the region; ``"uniform"`` draws uniformly over the region's
    bounding box (see the module doc). Draws come in batches until `n` are inside, at most
    `max_draws` in all (default ``max(10**6, 1000 n)``); a region of too small a mass is a
    one-line `ConfigError`. Deterministic given `rng`.
    """
    region = as_region(region)
    n = check_integer("n", n, minimum=1)
    if mode not in SAMPLE_MODES:
        raise unknown_name("sampling mode", str(mode), SAMPLE_MODES)
    specs = _specs(specs)
    rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    cap = check_integer("max_draws", max_draws, minimum=1) if max_draws is not None else max(10**6, 1000 * int(n))
    bounded = set(region.limits) | (set(region.factors) if mode == "uniform" else set())
    box = {}
    for name in bounded:
        box[name] = region.limits.get(name) or region.extent.get(name) or (-math.inf, math.inf)
    kept, drawn, n_in = [], 0, 0
    acceptance = 1.0
    while n_in < n:
        if drawn >= cap:
            raise must_be(f"region {region.name!r}", f"of a mass large enough to sample {n} runs in {cap} draws",
                          f"{n_in} inside of {drawn} draws")
        batch = int(min(cap - drawn, max(1000, math.ceil(1.2 * (n - n_in) / max(acceptance, 1e-6)))))
        cols = np.empty((batch, len(FACTOR_NAMES)))
        for j, name in enumerate(FACTOR_NAMES):
            low, high = box.get(name, (-math.inf, math.inf))
            cols[:, j] = _draw(specs[name], name, low, high, mode if name in box else "population", batch, rng)
        inside = region.contains(cols)
        drawn += batch
        n_in += int(inside.sum())
        kept.append(cols[inside])
        acceptance = max(n_in / drawn, 1.0 / drawn)
    values = np.concatenate(kept)[:n]
    log.info("sampled %d runs in region %s (%s mode): %d draws, acceptance %.3g", n, region.name, mode, drawn,
             n_in / drawn)
    return pd.DataFrame(values, columns=list(FACTOR_NAMES))
