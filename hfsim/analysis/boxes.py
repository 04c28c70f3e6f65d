"""The good-region box: by PRIM, and from the k-NN map as the paper does; ``box.json``.

A `Box` restricts some factors to intervals ``low <= x <= high`` (the others are free). Its
statistics over a labelled dataset follow PRIM's vocabulary (Friedman & Fisher 1999):

* coverage: share of all good runs that fall inside the box,
* density: share of good runs among the runs inside the box,
* mass: share of all runs inside the box.

**PRIM** (`prim_box`), written here (no dependency) and tested on planted boxes:

1. *Peeling*: starting from the whole space, remove at each step the `alpha` quantile slab of
   the runs in the box, on the one side of the one factor that leaves the highest density; stop
   when the box's mass would fall below `min_mass`. Every box of this peeling trajectory is kept
   (`PrimResult.box_at` returns any of them, ``hfsim analyze --box-index``).
2. *Selection* (`select_step`): the box of the best ``coverage * density`` among the boxes of the
   trajectory whose density reaches `threshold`, a density floor; where none does, the best
   ``coverage * density`` of all (logged). **The one default box** of `prim_box`, ``hfsim
   analyze`` and ``hfsim paper`` has the floor `DEFAULT_BOX_DENSITY` = 0.9: a good region in the
   paper's sense is one where nine flights in ten or more are good, and ``coverage * density``
   alone accepts a broad box that is not (0.72 good on the paper campaign, against 0.91 with the
   floor, where coverage falls from 0.85 to 0.58: the region is a diagonal band that no box
   fits, see :mod:`hfsim.analysis.oblique`). Among the boxes above the floor, the objective
   prefers the sharp edge of a real boundary to the first box that just reaches the floor (on the
   planted box: density 0.97 at coverage 0.98, rather than 0.92). ``threshold=0`` is no floor.
3. *Pasting*: each restricted side is widened by `paste_alpha` of the box's runs at a time while
   that keeps the density from falling (and, with a floor, above it).
4. *Quasi-p-values*: for each restriction, the one-sided binomial probability of seeing at least
   the box's good runs among its runs if the good rate were that of the box without this
   restriction (as in the EMA Workbench). Restrictions with a quasi-p-value above
   `max_p_value` are released one at a time (the weakest first), since the data do not support
   them, unless that takes the box below its density floor (``details.all_significant`` says
   whether every kept restriction passed).
5. *No box*: where the selected box is the whole space (no peel raises the objective), or every
   restriction is released, PRIM found no structure: ``PrimResult.box`` is None, not an error.

**Reproducibility** (`prim_resample`, Bryant & Lempert 2010): PRIM on random subsamples, as EMA
Workbench's ``resample`` reports it. The held-out density of the box is in
:func:`hfsim.analysis.regions.held_out_stats`.

**k-NN box** (`knn_box`): the paper reads a box off its k-NN maps, inside the region classed
good. Here the k-NN classifier of the top factors is evaluated on a grid whose cells hold equal
shares of the runs along each factor (edges at the marginal quantiles); the box is the block of
cells that holds the most runs while every cell of it that holds runs is classed good
(P(good) >= 0.5).
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from scipy.stats import binom

from ..errors import ConfigError, check_integer, check_number, check_optional_object, must_be, unknown_name
from ..factors import FACTOR_NAMES
from ..files import json_safe, read_json, write_json_atomic
from ..seeds import check_seed
from .knn_boundary import check_factors, stratified_subsample
from .settings import DEFAULT_BOX_DENSITY

if TYPE_CHECKING:  # pandas and the k-NN module are imported on use: `hfsim validate --help` reads Box
    import pandas as pd

    from .knn_boundary import KnnResult
    from .labels import Labels

__all__ = [
    "BOX_FORMAT", "DEFAULT_BOX_DENSITY", "Box", "KnnBoxResult", "PrimFit", "PrimResampleResult", "PrimResult",
    "box_stats", "knn_box", "prim_box", "prim_fit", "prim_resample", "read_box", "select_step", "subset_labels",
]

log = logging.getLogger(__name__)

BOX_FORMAT = "hfsim-box"
DEFAULT_PRIM_MAX_RUNS = 200_000


@dataclass(frozen=True)
class Box:
    """Intervals on some factors; the factors not named are unrestricted."""

    limits: Mapping[str, tuple[float, float]]
    """factor -> (low, high), in the factor's unit."""
    method: str = "manual"
    fpm_m: float | None = None
    """The FPM of the labels the box was found with. [m]"""
    restricted: Mapping[str, tuple[bool, bool]] = field(default_factory=dict)
    """factor -> (low side restricted, high side restricted); an unrestricted side is the sample's extreme."""
    stats: Mapping[str, float] = field(default_factory=dict)
    details: Mapping[str, object] = field(default_factory=dict, repr=False)

    def __post_init__(self):
        for name, (low, high) in self.limits.items():
            if name not in FACTOR_NAMES:
                raise unknown_name("factor in box", name, FACTOR_NAMES)
            for side, v in (("low", low), ("high", high)):
                check_number(f"box.limits.{name}.{side}", v, finite=False)
            if not float(low) < float(high):
                raise must_be(f"box.limits.{name}.high", f"> low ({low})", high)

    @property
    def factors(self) -> tuple[str, ...]:
        return tuple(self.limits)

    def contains(self, runs: pd.DataFrame) -> np.ndarray:
        """True for the rows of `runs` inside the box."""
        inside = np.ones(len(runs), bool)
        for name, (low, high) in self.limits.items():
            if name not in runs.columns:
                raise unknown_name("factor column", name, [c for c in runs.columns if c in FACTOR_NAMES])
            v = runs[name].to_numpy(float)
            inside &= (v >= low) & (v <= high)
        return inside

    def to_dict(self) -> dict:
        limits = {}
        for name, (low, high) in self.limits.items():
            entry = {"low": float(low), "high": float(high)}
            if name in self.restricted:
                entry["low_restricted"], entry["high_restricted"] = map(bool, self.restricted[name])
            limits[name] = entry
        return {
            "format": BOX_FORMAT,
            "method": self.method,
            "fpm_m": self.fpm_m,
            "limits": limits,
            "stats": dict(self.stats),
            **({"details": dict(self.details)} if self.details else {}),
        }

    def write(self, path: str | Path) -> Path:
        return write_json_atomic(json_safe(self.to_dict()), path)

    @classmethod
    def from_dict(cls, data: Mapping, where: str = "box") -> "Box":
        if not isinstance(data, Mapping):
            raise must_be(where, "a JSON object", type(data).__name__)
        if data.get("format", BOX_FORMAT) != BOX_FORMAT:
            raise must_be(f"{where}.format", repr(BOX_FORMAT), data.get("format"))
        limits_in = data.get("limits")
        if not isinstance(limits_in, Mapping) or not limits_in:
            raise must_be(f"{where}.limits", "an object of factor -> {low, high}", limits_in)
        limits, restricted = {}, {}
        for name, entry in limits_in.items():
            if name not in FACTOR_NAMES:
                raise unknown_name("factor in box", str(name), FACTOR_NAMES)
            if isinstance(entry, Mapping):
                low, high = entry.get("low"), entry.get("high")
                restricted[name] = (bool(entry.get("low_restricted", True)), bool(entry.get("high_restricted", True)))
            elif isinstance(entry, (list, tuple)) and len(entry) == 2:
                low, high = entry
            else:
                raise must_be(f"{where}.limits.{name}", "{low, high} or [low, high]", entry)
            limits[name] = (low, high)
        fpm = data.get("fpm_m")
        if fpm is not None and (isinstance(fpm, bool) or not isinstance(fpm, (int, float))):
            raise must_be(f"{where}.fpm_m", "a number or null", fpm)
        return cls(
            limits, str(data.get("method", "manual")), fpm, restricted,
            check_optional_object(f"{where}.stats", data.get("stats")),
            check_optional_object(f"{where}.details", data.get("details")),
        )

    def to_frame(self) -> pd.DataFrame:
        rows = [
            {"factor": n, "low": lo, "high": hi,
             "low_restricted": self.restricted.get(n, (True, True))[0],
             "high_restricted": self.restricted.get(n, (True, True))[1]}
            for n, (lo, hi) in self.limits.items()
        ]
        return pd.DataFrame(rows, columns=["factor", "low", "high", "low_restricted", "high_restricted"])


def read_format_file(path: str | Path, kind: str, existing: str, formats: str) -> tuple[Path, object]:
    """The path and the JSON of the `kind` file `path` (``box file``), which must exist (`existing`
    says what it must be) and, as an object, have a ``format`` key (`formats` says which)."""
    path = Path(path)
    if not path.exists():
        raise must_be(kind, existing, str(path))
    data = read_json(path, kind)
    if isinstance(data, Mapping) and "format" not in data:
        raise ConfigError(f"{kind} {path.name!r} must have {formats}; got no format key")
    return path, data


def read_box(path: str | Path) -> Box:
    """Read a ``box.json``; a one-line `ConfigError` if it is not one or names an unknown factor."""
    path, data = read_format_file(path, "box file", "an existing box.json", f"\"format\": \"{BOX_FORMAT}\"")
    return Box.from_dict(data, where=path.name)


def box_stats(box: Box | Mapping[str, tuple[float, float]], runs: pd.DataFrame, good: np.ndarray) -> dict:
    """Coverage, density, mass and counts of a box over runs labelled `good`."""
    limits = box.limits if isinstance(box, Box) else box
    inside = Box(dict(limits)).contains(runs) if limits else np.ones(len(runs), bool)
    return _stats(inside, good)


def _stats(inside: np.ndarray, good: np.ndarray) -> dict:
    n_in, n_good_in = int(inside.sum()), int((inside & good).sum())
    n, n_good = int(good.size), int(good.sum())
    return {
        "n_runs": n,
        "n_inside": n_in,
        "n_good_inside": n_good_in,
        "coverage": n_good_in / n_good if n_good else float("nan"),
        "density": n_good_in / n_in if n_in else float("nan"),
        "mass": n_in / n if n else float("nan"),
    }


# ------------------------------------------------------------------------------------------ PRIM


def _inside(x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    return np.all((x >= lower) & (x <= upper), axis=1)


def _quantile_of_sorted(s: np.ndarray, q: float) -> float:
    """``np.quantile(s, q, method="linear")`` of a sorted 1-d array, bit for bit, in O(1).

    numpy's linear quantile interpolates between the order statistics floor(v) and floor(v) + 1,
    v = (m - 1) * q, with weight v - floor(v); the same quantile of those two values, at that
    weight, is numpy's own interpolation of them (the virtual index of a 2-value array is the
    weight itself), so no copy and no partition of `s` is needed.
    """
    m = s.size
    v = (m - 1) * np.float64(q)
    k = int(np.floor(v))
    if k >= m - 1:
        return float(s[m - 1])
    return float(np.quantile(s[k:k + 2], v - k, method="linear"))


def _peel(x: np.ndarray, y: np.ndarray, alpha: float, min_mass: float) -> tuple[list, list]:
    """The peeling trajectory: a list of (lower, upper) bounds, the whole space first, and the
    (runs, good runs) inside each of its boxes.

    Each step removes, from the runs still inside, those below the alpha-quantile (or above the
    1 - alpha quantile) of one factor: the one of the 2d candidates whose kept runs have the
    highest density, then the most runs. Each factor's column is sorted once; a step reads its
    two quantiles and each candidate's good count from the sorted tails, and then drops the
    peeled runs from every sorted column, so a step costs O(runs inside) with no sort and no
    copy of the data (all 1e7 runs of the 1e7-run benchmark are peeled). The result equals the
    quantiles and means of the runs inside at each step exactly (tests/analysis/test_prim_peel.py).
    """
    n, d = x.shape
    lower, upper = np.full(d, -np.inf), np.full(d, np.inf)
    y = np.asarray(y, bool)
    index_type = np.int32 if n < 2**31 else np.intp
    order = [np.argsort(x[:, j]).astype(index_type, copy=False) for j in range(d)]  # ties: any order
    values = [x[o, j] for j, o in enumerate(order)]
    goods = [y[o] for o in order]
    alive = np.ones(n, bool)
    m, g = n, int(np.count_nonzero(y))
    trajectory = [(lower.copy(), upper.copy())]
    counts = [(m, g)]
    while True:
        best = None  # (density, kept, dim, side, bound, cut)
        for j in range(d):
            s, gs = values[j], goods[j]
            for side, q in (("low", alpha), ("high", 1.0 - alpha)):
                bound = _quantile_of_sorted(s, q)
                if side == "low":  # keep col >= bound: the suffix from `cut`
                    cut = int(np.searchsorted(s, bound, side="left"))
                    kept, good_kept = m - cut, g - int(np.count_nonzero(gs[:cut]))
                else:  # keep col <= bound: the prefix up to `cut`
                    cut = int(np.searchsorted(s, bound, side="right"))
                    kept, good_kept = cut, g - int(np.count_nonzero(gs[cut:]))
                if kept == m or kept < min_mass * n or kept == 0:
                    continue
                dens = float(np.float64(good_kept) / kept)
                if best is None or (dens, kept) > (best[0], best[1]):
                    best = (dens, kept, j, side, bound, cut, good_kept)
        if best is None:
            break
        _, kept, j, side, bound, cut, good_kept = best
        if side == "low":
            lower[j] = bound
            alive[order[j][:cut]] = False
        else:
            upper[j] = bound
            alive[order[j][cut:]] = False
        for i in range(d):
            if i == j:
                part = slice(cut, None) if side == "low" else slice(0, cut)
                order[i], values[i], goods[i] = order[i][part], values[i][part], goods[i][part]
            else:
                keep = alive[order[i]]
                order[i], values[i], goods[i] = order[i][keep], values[i][keep], goods[i][keep]
        m, g = kept, good_kept
        trajectory.append((lower.copy(), upper.copy()))
        counts.append((m, g))
    return trajectory, counts


def _paste(x, y, lower, upper, paste_alpha, max_steps=10_000):
    """Widen restricted sides while the density does not fall (Friedman & Fisher pasting)."""
    lower, upper = lower.copy(), upper.copy()
    for _ in range(max_steps):
        inside = _inside(x, lower, upper)
        n_in = int(inside.sum())
        density = y[inside].mean() if n_in else 0.0
        step = max(1, int(math.ceil(paste_alpha * n_in)))
        best = None
        for j in range(x.shape[1]):
            others = np.all(np.delete((x >= lower) & (x <= upper), j, axis=1), axis=1)
            for side in ("low", "high"):
                bound = lower[j] if side == "low" else upper[j]
                if not np.isfinite(bound):
                    continue
                outside = others & ((x[:, j] < bound) if side == "low" else (x[:, j] > bound))
                cand = x[outside, j]
                if cand.size == 0:
                    continue
                order = np.sort(cand)[::-1] if side == "low" else np.sort(cand)
                new_bound = order[min(step, order.size) - 1]
                if order.size <= step:
                    new_bound = -np.inf if side == "low" else np.inf
                added = outside & ((x[:, j] >= new_bound) if side == "low" else (x[:, j] <= new_bound))
                dens = (y[inside].sum() + y[added].sum()) / (n_in + added.sum())
                if dens >= density and (best is None or dens > best[0]):
                    best = (dens, j, side, new_bound)
        if best is None:
            break
        _, j, side, new_bound = best
        if side == "low":
            lower[j] = new_bound
        else:
            upper[j] = new_bound
    return lower, upper


def _quasi_p_values(x, y, lower, upper) -> np.ndarray:
    """One-sided binomial quasi-p-value of each restricted dimension (NaN where free)."""
    inside = _inside(x, lower, upper)
    n_in, k_in = int(inside.sum()), int(y[inside].sum())
    out = np.full(x.shape[1], np.nan)
    for j in range(x.shape[1]):
        if np.isfinite(lower[j]) or np.isfinite(upper[j]):
            lo, hi = lower.copy(), upper.copy()
            lo[j], hi[j] = -np.inf, np.inf
            relaxed = _inside(x, lo, hi)
            rate = y[relaxed].mean()
            out[j] = float(binom.sf(k_in - 1, n_in, rate)) if n_in else 1.0
    return out


def _trajectory_row(n_in, k_in, y, n_good, lower, upper):
    coverage, density, mass = k_in / n_good, k_in / n_in, n_in / y.size
    restricted = int(np.sum(np.isfinite(lower) | np.isfinite(upper)))
    return {"coverage": coverage, "density": density, "mass": mass, "n_restricted": restricted,
            "objective": coverage * density}


def select_step(trajectory: pd.DataFrame, threshold: float | None) -> tuple[int, bool]:
    """The step of a peeling trajectory that PRIM selects, and whether it reaches `threshold`.

    The step of the best ``coverage * density`` among those whose density reaches `threshold`
    (a density floor; 0 or None: no floor); where no step reaches it, among all steps.
    """
    objective = trajectory["objective"].to_numpy()
    reached = trajectory["density"].to_numpy() >= (threshold or 0.0) - 1e-12
    if reached.any():
        return int(np.where(reached, objective, -np.inf).argmax()), True
    return int(objective.argmax()), False


@dataclass(frozen=True)
class PrimFit:
    """PRIM on a matrix of inputs (the steps of the module doc); `prim_box` and PCA-PRIM use it.

    Bounds are in the columns' units, ``-inf``/``inf`` where a side is free; all free means that
    PRIM found no box.
    """

    lower: np.ndarray
    upper: np.ndarray
    p_values: np.ndarray
    """Quasi-p-value of each column (NaN where free)."""
    step: int
    """The selected step of the trajectory (before pasting and releasing)."""
    threshold_reached: bool
    table: pd.DataFrame
    """The peeling trajectory: step, coverage, density, mass, n_restricted, objective."""
    bounds: tuple[tuple[np.ndarray, np.ndarray], ...]
    """(lower, upper) of every step of the trajectory."""
    released: tuple[int, ...]
    """Columns whose restriction was released for a quasi-p-value above max_p_value."""

    @property
    def found(self) -> bool:
        return bool(np.isfinite(self.lower).any() or np.isfinite(self.upper).any())


def prim_fit(
    x: np.ndarray,
    y: np.ndarray,
    *,
    alpha: float,
    paste_alpha: float,
    min_mass: float,
    threshold: float | None,
    max_p_value: float,
    names: tuple[str, ...] | None = None,
) -> PrimFit:
    """Peel, select, paste and release (see the module doc) on inputs `x` (n, d) and labels `y`."""
    names = names or tuple(f"x{j}" for j in range(x.shape[1]))
    n_good = int(y.sum())
    trajectory, counts = _peel(x, y, alpha, min_mass)
    table = pd.DataFrame([_trajectory_row(n_in, k_in, y, n_good, lo, hi)
                          for (lo, hi), (n_in, k_in) in zip(trajectory, counts)])
    table.insert(0, "step", np.arange(len(table)))
    step, reached = select_step(table, threshold)
    if not reached:
        log.warning("no PRIM box reaches density %.3g (the best is %.3g); taking the best coverage*density",
                    threshold, table["density"].max())
    target = threshold if reached and threshold else None

    def keeps_target(lo: np.ndarray, hi: np.ndarray) -> bool:
        """With a density floor, the box must keep it (pasting and releasing may not undo it)."""
        if target is None:
            return True
        inside = _inside(x, lo, hi)
        return bool(inside.any()) and float(y[inside].mean()) >= target

    peeled_lower, peeled_upper = trajectory[step]
    lower, upper = _paste(x, y, peeled_lower, peeled_upper, paste_alpha)
    if not keeps_target(lower, upper):
        lower, upper = peeled_lower.copy(), peeled_upper.copy()
    p_values = _quasi_p_values(x, y, lower, upper)
    released = []
    while np.isfinite(p_values).any() and np.nanmax(p_values) > max_p_value:
        j = int(np.nanargmax(p_values))
        trial_lower, trial_upper = lower.copy(), upper.copy()
        trial_lower[j], trial_upper[j] = -np.inf, np.inf
        if not keeps_target(trial_lower, trial_upper):
            log.info("PRIM: keeping %s (quasi-p %.3g): without it the box falls below density %.3g",
                     names[j], p_values[j], target)
            break
        log.info("PRIM: releasing %s (quasi-p %.3g > %.3g)", names[j], p_values[j], max_p_value)
        released.append(j)
        lower, upper = trial_lower, trial_upper
        p_values = _quasi_p_values(x, y, lower, upper)
    if not (np.isfinite(lower).any() or np.isfinite(upper).any()):
        log.info("PRIM found no box: %s", "the selected step is the whole space" if step == 0 and not released
                 else "no restriction has a quasi-p-value <= %g" % max_p_value)
    return PrimFit(lower, upper, p_values, step, reached, table, tuple(trajectory), tuple(released))


@dataclass(frozen=True)
class PrimResult:
    """PRIM's peeling trajectory and the selected, pasted good-region box (None: no box found)."""

    box: Box | None
    """The default box: selected (see `threshold`), pasted, weak restrictions released; None
    where no restriction is supported by the data (see the module doc)."""
    factors: tuple[str, ...]
    trajectory: pd.DataFrame = field(repr=False)
    """One row per peeling step: coverage, density, mass, n_restricted, objective (over the runs used)."""
    selected_step: int
    restrictions: pd.DataFrame = field(repr=False)
    """One row per restricted factor of `box`: low, high, quasi_p_value."""
    alpha: float
    paste_alpha: float
    min_mass: float
    n_used: int
    """Runs PRIM ran on: all usable runs (a stratified subsample only if `max_runs` is given and
    exceeded); box.stats are over all runs."""
    threshold: float = DEFAULT_BOX_DENSITY
    """The density floor of the selection (0: none, the best coverage * density)."""
    threshold_reached: bool = False
    max_p_value: float = 0.05
    labels: Labels | None = field(default=None, repr=False)
    bounds: tuple = field(default=(), repr=False)
    """(lower, upper) of each step of the trajectory, one entry per factor, +-inf where free."""

    @property
    def found(self) -> bool:
        """True where PRIM found a box."""
        return self.box is not None

    def to_frame(self) -> pd.DataFrame:
        return self.restrictions.copy()

    def box_at(self, i: int) -> Box:
        """The box of step `i` of the peeling trajectory (as peeled: no pasting, no release).

        Step 0 is the whole space; `i` runs from 1 to ``len(trajectory) - 1``. Its stats are over
        all runs, its quasi-p-values (``details``) over the runs PRIM used.
        """
        last = len(self.trajectory) - 1
        i = check_integer("box index", i, minimum=1, maximum=last)
        if self.labels is None:
            raise must_be("PrimResult.labels", "kept (a result of prim_box)", None)
        lower, upper = self.bounds[int(i)]
        x, y = self.labels.values(self.factors), self.labels.good
        p_values = _quasi_p_values(x, y, lower, upper)
        details = {"step": int(i), "pasted": False, "alpha": self.alpha, "min_mass": self.min_mass}
        box, _ = _box_from_bounds(self.labels, self.factors, lower, upper, p_values, self.max_p_value, details)
        return box


def _box_from_bounds(labels, factors, lower, upper, p_values, max_p_value, details) -> tuple[Box | None, pd.DataFrame]:
    """The Box (free sides at the sample's extremes) and its restrictions table; None if no side is set."""
    values_all = labels.values(factors)
    data_min, data_max = values_all.min(axis=0), values_all.max(axis=0)
    limits, restricted, rows = {}, {}, []
    for j, name in enumerate(factors):
        lo_r, hi_r = bool(np.isfinite(lower[j])), bool(np.isfinite(upper[j]))
        if not (lo_r or hi_r):
            continue
        low = float(lower[j]) if lo_r else float(data_min[j])
        high = float(upper[j]) if hi_r else float(data_max[j])
        limits[name], restricted[name] = (low, high), (lo_r, hi_r)
        rows.append({"factor": name, "low": low, "high": high, "low_restricted": lo_r,
                     "high_restricted": hi_r, "quasi_p_value": float(p_values[j])})
    table = pd.DataFrame(rows, columns=["factor", "low", "high", "low_restricted", "high_restricted", "quasi_p_value"])
    if not limits:
        return None, table
    details = {**details, "quasi_p_values": {r["factor"]: r["quasi_p_value"] for r in rows},
               "all_significant": bool(all(r["quasi_p_value"] <= max_p_value for r in rows))}
    stats = box_stats(limits, labels.runs, labels.good)
    return Box(limits, "prim", labels.fpm_m, restricted, stats, details), table


def check_prim_settings(alpha, paste_alpha, min_mass, threshold, max_p_value) -> None:
    for name, value, hi in (("alpha", alpha, 0.5), ("paste_alpha", paste_alpha, 0.5), ("min_mass", min_mass, 1)):
        check_number(name, value, low=0, high=hi, low_open=True, high_open=True)
    check_number("max_p_value", max_p_value, low=0, high=1, low_open=True)
    if threshold is not None:
        check_number("threshold", threshold, low=0, high=1)


def prim_box(
    labels: Labels,
    *,
    factors: tuple[str, ...] | list[str] | None = None,
    alpha: float = 0.05,
    paste_alpha: float = 0.01,
    min_mass: float = 0.05,
    threshold: float | None = None,
    max_p_value: float = 0.05,
    max_runs: int | None = None,
    seed: int | np.random.SeedSequence = 0,
) -> PrimResult:
    """PRIM box of the good runs over `factors` (default: all varying factors); see the module doc.

    `threshold` is the density floor of the selection: the box of the best coverage * density
    among the boxes of the peeling trajectory whose density reaches it. None (the default) is
    `DEFAULT_BOX_DENSITY` (0.9): the one default box of `prim_box`, ``hfsim analyze`` and
    ``hfsim paper``; 0 is no floor. `result.box` is None where PRIM finds no box (no structure):
    no error. PRIM peels all usable runs (0.6 s of CPU at 1e5, about 3 s at 1e6); `max_runs`
    peels a stratified subsample of that many instead (`seed` draws it), for comparisons.
    """
    factors = check_factors(factors or labels.factors, labels.factors)
    check_prim_settings(alpha, paste_alpha, min_mass, threshold, max_p_value)
    threshold = DEFAULT_BOX_DENSITY if threshold is None else float(threshold)
    rng = np.random.default_rng(seed)
    good_all = labels.good
    if max_runs is None or good_all.size <= check_integer("max_runs", max_runs, minimum=2):
        idx = np.arange(good_all.size)  # all runs: the sorted-column peel costs O(runs) a step
        x, y = labels.values(factors), good_all
    else:
        idx = stratified_subsample(good_all, max_runs, rng)
        x, y = labels.values(factors)[idx], good_all[idx]
    fit = prim_fit(x, y, alpha=alpha, paste_alpha=paste_alpha, min_mass=min_mass, threshold=threshold,
                   max_p_value=max_p_value, names=factors)
    details = {
        "alpha": alpha, "paste_alpha": paste_alpha, "min_mass": min_mass, "threshold": threshold,
        "threshold_reached": fit.threshold_reached, "max_p_value": max_p_value, "selected_step": fit.step,
        "n_used": int(len(idx)), "released": [factors[j] for j in fit.released],
        "selection": ("the best coverage * density (no density floor)" if threshold == 0 else
                      f"the best coverage * density among the boxes with density >= {threshold:g}"
                      if fit.threshold_reached else
                      f"the best coverage * density (no box reaches density {threshold:g})"),
    }
    box, restrictions = _box_from_bounds(labels, factors, fit.lower, fit.upper, fit.p_values, max_p_value, details)
    if box is not None and not box.details["all_significant"]:
        # the box's quasi-p values are in its details and the summary; resamples and CV folds
        # refit boxes many times, so this is not a warning for the user
        log.info("PRIM: a restriction of the box has quasi-p > %.3g; too few runs?", max_p_value)
    return PrimResult(box, factors, fit.table, fit.step, restrictions, alpha, paste_alpha, min_mass, int(len(idx)),
                      threshold, fit.threshold_reached, max_p_value, labels, fit.bounds)


# ---------------------------------------------------------------------------- PRIM resampling


@dataclass(frozen=True)
class PrimResampleResult:
    """How much of a PRIM box is reproduced by PRIM on random subsamples (Bryant & Lempert 2010).

    As EMA Workbench's ``PrimBox.resample`` reports it: for each subsample, the box of its peeling
    trajectory whose coverage (density) is the nearest to the reference box's; a factor's
    *reproduce coverage* (*density*) is the share of subsamples in which that box restricts it. A
    reproducible box has its factors near 100 % and the others near 0 %.
    """

    table: pd.DataFrame
    """One row per factor: factor, in_box, reproduce_coverage_pct, reproduce_density_pct."""
    resamples: pd.DataFrame = field(repr=False)
    """One row per subsample: resample, n_runs, box_found, restricted, same_factors, and the
    coverage and density of its default box on the runs left out of it."""
    n_resamples: int
    fraction: float
    reference_coverage: float
    reference_density: float

    def to_frame(self) -> pd.DataFrame:
        return self.table.copy()

    def to_dict(self) -> dict:
        return {"n_resamples": self.n_resamples, "fraction": self.fraction,
                "reference_coverage": self.reference_coverage, "reference_density": self.reference_density,
                "factors": self.table.to_dict(orient="records")}


def prim_resample(
    labels: Labels,
    prim: PrimResult | None = None,
    *,
    n: int = 10,
    fraction: float = 0.5,
    seed: int | np.random.SeedSequence = 0,
    **settings,
) -> PrimResampleResult:
    """Run PRIM (same settings) on `n` random subsamples of `fraction` of the runs; compare with `prim`.

    `prim` defaults to ``prim_box(labels, **settings)``; with no box found, the reference is the
    whole space (coverage 1). `settings` are `prim_box`'s (factors, alpha, threshold, ...).
    """
    n = check_integer("n", n, minimum=1)
    fraction = check_number("fraction", fraction, low=0.0, high=1.0, low_open=True, high_open=True)
    seeds = check_seed("seed", seed).spawn(n + 1)
    if prim is None:
        prim = prim_box(labels, seed=seeds[0], **settings)
    else:
        settings = {"factors": prim.factors, "alpha": prim.alpha, "paste_alpha": prim.paste_alpha,
                    "min_mass": prim.min_mass, "threshold": prim.threshold, "max_p_value": prim.max_p_value,
                    **settings}
    factors = prim.factors
    ref = prim.box.stats if prim.box is not None else {"coverage": 1.0, "density": float(labels.good.mean())}
    in_box = set(prim.box.limits) if prim.box is not None else set()
    counts = {"coverage": dict.fromkeys(factors, 0), "density": dict.fromkeys(factors, 0)}
    rows = []
    total = len(labels.runs)
    for r in range(n):
        rng = np.random.default_rng(seeds[r + 1])
        take = np.sort(rng.choice(total, size=max(2, int(round(fraction * total))), replace=False))
        sub = subset_labels(labels, take)
        if sub.n_good == 0 or sub.n_poor == 0:  # a tiny dataset: this subsample has one class only
            log.warning("PRIM resample %d: %d good, %d poor runs; skipped", r, sub.n_good, sub.n_poor)
            rows.append({"resample": r, "n_runs": int(take.size), "box_found": False, "restricted": "",
                         "same_factors": not in_box, "coverage_left_out": float("nan"),
                         "density_left_out": float("nan")})
            continue
        res = prim_box(sub, seed=rng.integers(2**31 - 1), **settings)
        t = res.trajectory
        for stat in ("coverage", "density"):
            i = int((t[stat] - ref[stat]).abs().to_numpy().argmin())
            lower, upper = res.bounds[i]
            for j, name in enumerate(res.factors):
                if np.isfinite(lower[j]) or np.isfinite(upper[j]):
                    counts[stat][name] += 1
        left = np.setdiff1d(np.arange(total), take)
        row = {"resample": r, "n_runs": int(take.size), "box_found": res.box is not None,
               "restricted": ", ".join(res.box.limits) if res.box is not None else "",
               "same_factors": (set(res.box.limits) if res.box is not None else set()) == in_box}
        if res.box is not None and left.size:
            st = box_stats(res.box, labels.runs.iloc[left], labels.good[left])
            row.update(coverage_left_out=st["coverage"], density_left_out=st["density"])
        else:
            row.update(coverage_left_out=float("nan"), density_left_out=float("nan"))
        rows.append(row)
    table = pd.DataFrame({
        "factor": list(factors),
        "in_box": [f in in_box for f in factors],
        "reproduce_coverage_pct": [100.0 * counts["coverage"][f] / n for f in factors],
        "reproduce_density_pct": [100.0 * counts["density"][f] / n for f in factors],
    }).sort_values(["in_box", "reproduce_coverage_pct", "reproduce_density_pct"], ascending=False,
                   kind="stable").reset_index(drop=True)
    return PrimResampleResult(table, pd.DataFrame(rows), int(n), float(fraction),
                              float(ref["coverage"]), float(ref["density"]))


def subset_labels(labels: Labels, index: np.ndarray) -> Labels:
    """The labels of some of the runs (rows `index` of ``labels.runs``), FPM unchanged."""
    return dataclasses.replace(labels, runs=labels.runs.iloc[np.asarray(index)].reset_index(drop=True))


# ------------------------------------------------------------------------------------ k-NN box


@dataclass(frozen=True)
class KnnBoxResult:
    """The largest block of k-NN-good grid cells (the paper's box read off the k-NN map)."""

    box: Box
    knn: KnnResult = field(repr=False)
    edges: tuple[np.ndarray, ...] = field(repr=False)
    """Cell edges per factor (marginal quantiles). [factor units]"""
    probability_good: np.ndarray = field(repr=False)
    """P(good) at the cell centres, one axis per factor."""

    def to_frame(self) -> pd.DataFrame:
        return self.box.to_frame()


_KNN_BOX_CELLS = {1: 200, 2: 40, 3: 16}


def knn_box(labels: Labels, knn: KnnResult, *, cells: int | None = None, level: float = 0.5) -> KnnBoxResult:
    """Box of the k-NN map: the block of grid cells all with P(good) >= `level` holding most runs."""
    d = len(knn.factors)
    if d not in _KNN_BOX_CELLS:
        raise must_be("knn.factors", "1 to 3 factors for a k-NN box", knn.factors)
    g = int(cells or _KNN_BOX_CELLS[d])
    values = labels.values(knn.factors)
    qs = np.linspace(0.0, 1.0, g + 1)
    edges = tuple(np.quantile(values[:, j], qs) for j in range(d))
    centres = [np.quantile(values[:, j], (qs[:-1] + qs[1:]) / 2) for j in range(d)]
    mesh = np.meshgrid(*centres, indexing="ij")
    p = knn.probability_good(np.column_stack([m.ravel() for m in mesh])).reshape((g,) * d)
    counts = np.histogramdd(values, bins=list(edges))[0]
    bad = ((p < level) & (counts > 0)).astype(np.int64)  # an empty cell does not bar a box
    bad_sum, run_sum = _prefix(bad), _prefix(counts)
    pairs = np.array([(a, b) for a in range(g) for b in range(a, g)])
    n_bad = _block_sums(bad_sum, pairs, d)
    n_runs = _block_sums(run_sum, pairs, d)
    feasible = n_bad == 0
    if not feasible.any():
        raise must_be("k-NN map", f"a grid cell with P(good) >= {level}", "none")
    flat = int(np.argmax(np.where(feasible, n_runs, -1)))
    choice = np.unravel_index(flat, n_bad.shape)
    limits, restricted = {}, {}
    for j, name in enumerate(knn.factors):
        a, b = pairs[choice[j]]
        lo_r, hi_r = bool(a > 0), bool(b < g - 1)
        if lo_r or hi_r:
            limits[name] = (float(edges[j][a]), float(edges[j][b + 1]))
            restricted[name] = (lo_r, hi_r)
    if not limits:
        raise must_be("k-NN map", "a region classed poor somewhere", "every cell good")
    stats = box_stats(limits, labels.runs, labels.good)
    details = {"k": knn.k, "cells_per_factor": g, "level": level, "factors": list(knn.factors)}
    box = Box(limits, "knn", labels.fpm_m, restricted, stats, details)
    return KnnBoxResult(box, knn, edges, p)


def _prefix(a: np.ndarray) -> np.ndarray:
    s = np.pad(a.astype(float), [(1, 0)] * a.ndim)
    for ax in range(a.ndim):
        s = np.cumsum(s, axis=ax)
    return s


def _block_sums(s: np.ndarray, pairs: np.ndarray, d: int) -> np.ndarray:
    """Sum of cells in every block [a_j, b_j] (one pair index per axis), by inclusion-exclusion."""
    total = 0.0
    for corner in itertools.product((0, 1), repeat=d):
        idx = [pairs[:, 1] + 1 if c else pairs[:, 0] for c in corner]
        sign = (-1) ** (d - sum(corner))
        total = total + sign * s[np.ix_(*idx)]
    return np.rint(total)
