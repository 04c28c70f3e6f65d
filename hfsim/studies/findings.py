"""The paper's findings: the one table that `hfsim paper`'s comparison and `hfsim robustness` read.

Each :class:`Finding` is one claim of Yang et al. (2014): its key, the title both reports show,
the factors (or the value) the paper reports, and the rule by which a study's row agrees with it
(robustness's ``agrees_<key>`` columns). Both reports order the tornado by the one tie rule,
:func:`tornado_groups`: a swing within max(:data:`TIE_M`, the 95 % half-width of either swing) of
the largest of its group is tied with it. With bias errors a point is one deterministic flight
and has no interval, so the rule is TIE_M = 1 m there (`hfsim paper`'s default).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..factors import FACTORS, FACTOR_NAMES

__all__ = [
    "FINDINGS",
    "PAPER_BOX_GOOD",
    "PAPER_GOOD_RATIO",
    "TIE_M",
    "Finding",
    "agreements",
    "finding",
    "format_order",
    "good_ratio",
    "good_runs",
    "kde_groups",
    "symbol",
    "tie_rule_text",
    "tornado_groups",
]

TIE_M = 1.0
"""Tornado swings within this of the largest of their group (or within their 95 % half-widths,
where wider) are tied: the baseline check resolves FPIs to 0.05 m, but a change of a metre in a
swing is within the spread of the model's readings (see the robustness study). [m]"""
PAPER_BOX_GOOD = (494, 500)
"""The paper's validation: 494 of 500 runs good inside its box (section 4.3)."""
PAPER_GOOD_RATIO = PAPER_BOX_GOOD[0] / PAPER_BOX_GOOD[1]
"""The paper's good ratio inside its box (98.8 %). [1]"""


@dataclass(frozen=True)
class Finding:
    """One finding of the paper, and the rule that says whether a study agrees with it."""

    key: str
    title: str
    factors: tuple[str, ...]
    """The factors the paper names (canonical names; none for the validation)."""
    rule: str
    value: str = ""
    """What the paper reports, where it is a value rather than factors."""

    @property
    def column(self) -> str:
        return f"agrees_{self.key}"

    @property
    def paper(self) -> str:
        """What the paper reports, as the reports show it (factors by their paper symbols)."""
        return self.value or ", ".join(symbol(f) for f in self.factors)


_E_THETA, _E_DE, _T_D = "pitch_observation_error_rad", "elevator_motor_error_deg", "dwell_time_s"
_ROWS = (
    ("most_influential_tornado", "most influential factor (tornado)", (_E_THETA,),
     "yes: e_theta alone heads the tornado order; partly: e_theta is tied for first; no: otherwise; "
     "n/a: the tornado's baseline flight departed"),
    ("least_influential_tornado", "least influential factor (tornado)", ("altitude_threshold_m",),
     "yes: PCT_h alone ends the tornado order; partly: PCT_h is tied for last; no: otherwise; n/a: the "
     "tornado's baseline flight departed"),
    ("best_discriminator_kde", "best discriminator between good and poor (KDE)", (_E_THETA,),
     "yes: e_theta is the first significant factor of the KDE ranking and not tied with the next; "
     "partly: it is tied for first; no: otherwise (or nothing is significant)"),
    ("alike_kde", "factors alike in good and poor runs (KDE: not significant after Holm)",
     ("reaction_time_s", "altitude_observation_error_m"),
     "yes: neither T_RT nor e_h is significant after Holm's adjustment; partly: one of them; no: both are"),
    ("top_three", "top three factors (boundary, Figs 5-8; significant after Holm, by score)",
     (_E_THETA, _E_DE, _T_D),
     "yes: the KDE top three are e_theta, e_de and t_d, in any order, with no tie at the third place; "
     "partly: one or two of them are among the top three (or all three with a tie); no: none"),
)
FINDINGS = tuple(Finding(*row) for row in _ROWS) + (
    Finding("validation_paper_box", "good ratio of a campaign inside the paper's box", (),
            f"yes: the Wilson 95 % interval of the good ratio inside the paper's box contains "
            f"{PAPER_GOOD_RATIO * 100:.1f} %; partly: it lies above the population's good ratio (restricting to "
            "the box helps, less than in the paper); no: otherwise",
            value=f"{PAPER_BOX_GOOD[0]} of {PAPER_BOX_GOOD[1]} ({PAPER_GOOD_RATIO * 100:.1f} %)"),
)
"""The paper's findings that every study is held against, in the order of the reports."""


def finding(key: str) -> Finding:
    """The finding of `key` (one of :data:`FINDINGS`)."""
    return next(f for f in FINDINGS if f.key == key)


def symbol(name: str) -> str:
    """A factor's paper symbol (``e_theta``); any other name as it is."""
    return FACTORS[name].symbol if name in FACTORS else name


def format_order(groups: Sequence[Sequence[str]], *, marks: dict[str, str] | None = None) -> str:
    """``[[a], [b, c]] -> "a > b = c"``, factors by their paper symbols (``none`` when empty)."""
    marks = marks or {}
    parts = [" = ".join(symbol(f) + marks.get(f, "") for f in g) for g in groups if g]
    return " > ".join(parts) or "none"


def tornado_groups(tornado, tie_m: float = TIE_M) -> list[list[str]]:
    """The tornado's factors by swing, largest first, in tied groups (the module's tie rule).

    `tornado` is the frame of ``tornado.csv``. A factor with a NaN swing (a point whose every
    flight departed) heads the order, in a group of its own kind.
    """
    rows = [(str(r.factor), float(r.swing_m), float(getattr(r, "swing_ci95_m", math.nan)))
            for r in tornado.itertuples()]
    order = {n: i for i, n in enumerate(FACTOR_NAMES)}
    lost = sorted((f for f, s, _ in rows if not np.isfinite(s)), key=lambda f: order.get(f, 99))
    kept = sorted(((f, abs(s), c) for f, s, c in rows if np.isfinite(s)), key=lambda r: (-r[1], order.get(r[0], 99)))
    groups: list[list[str]] = [lost] if lost else []
    head = None
    for f, s, c in kept:
        ci = c if np.isfinite(c) else 0.0
        if head is not None and head[1] - s <= max(tie_m, ci, head[2]):
            groups[-1].append(f)
        else:
            groups.append([f])
            head = (f, s, ci)
    return groups


def tie_rule_text(tornado) -> str:
    """The tie rule of `tornado` (the frame of ``tornado.csv``) in words: ``within 1 m`` where its
    swings have no interval (bias errors), else ``within max(1 m, their 95 % intervals)``."""
    intervals = "swing_ci95_m" in tornado and bool(np.isfinite(tornado["swing_ci95_m"].to_numpy(float)).any())
    return f"within max({TIE_M:g} m, their 95 % intervals)" if intervals else f"within {TIE_M:g} m"


def kde_groups(ranking, n: int = 3) -> list[list[str]]:
    """The top `n` significant factors of a ranking (``ranking.csv``'s frame) by score, in tied
    groups (their rank intervals overlap: the same ``tie_group``), and any factor tied with the
    n-th. Empty when no factor is significant."""
    t = ranking.sort_values("rank")
    sig = t[t["significant"].astype(str).str.lower().isin(("true", "1"))]
    items = [(str(r.factor), int(r.tie_group)) for r in sig.itertuples()]
    shown = items[:n]
    for f, g in items[n:]:
        if shown and g == shown[-1][1]:
            shown.append((f, g))
        else:
            break
    groups: list[list[str]] = []
    last = None
    for f, g in shown:
        if groups and g == last:
            groups[-1].append(f)
        else:
            groups.append([f])
        last = g
    return groups


def _verdict(full: bool, some: bool) -> str:
    return "yes" if full else ("partly" if some else "no")


def _first_last(groups: list[list[str]], factor: str, first: bool) -> str:
    if not groups:
        return "no"
    g = groups[0] if first else groups[-1]
    return _verdict(g == [factor], factor in g)


def agreements(tgroups, kgroups, significant: set[str], validation: dict) -> dict[str, str]:
    """The one verdict of each finding (``agrees_<key>``: ``yes``, ``partly``, ``no`` or ``n/a``),
    by the rules of :data:`FINDINGS`, which `hfsim paper`'s comparison and `hfsim robustness` both
    show. `tgroups` are the tornado's tied groups (:func:`tornado_groups`; None where its baseline
    departed), `kgroups` the KDE's (:func:`kde_groups`), `significant` the factors significant
    after Holm, and `validation` the paper's box's ``ratio``, ``low`` and ``high`` with the
    population's good ratio ``population``."""
    (most,), (least,), (best,) = (finding(k).factors for k in
                                  ("most_influential_tornado", "least_influential_tornado", "best_discriminator_kde"))
    out = {
        "most_influential_tornado": _first_last(tgroups, most, True) if tgroups is not None else "n/a",
        "least_influential_tornado": _first_last(tgroups, least, False) if tgroups is not None else "n/a",
        "best_discriminator_kde": _first_last(kgroups, best, True),
    }
    alike = [f for f in finding("alike_kde").factors if f not in significant]
    out["alike_kde"] = _verdict(len(alike) == 2, len(alike) == 1)
    paper_top = set(finding("top_three").factors)
    shown = [f for g in kgroups for f in g]
    top = set(shown[:3])
    out["top_three"] = _verdict(top == paper_top and len(shown) == 3, bool(top & paper_top) or paper_top <= set(shown))
    ratio, low, high, population = (validation.get(k, math.nan) for k in ("ratio", "low", "high", "population"))
    if not (isinstance(ratio, float) and math.isfinite(ratio)):
        out["validation_paper_box"] = "no"
    else:
        out["validation_paper_box"] = _verdict(low <= PAPER_GOOD_RATIO <= high,
                                               math.isfinite(population) and low > population)
    return {f"agrees_{k}": v for k, v in out.items()}


def good_runs(status, fpi_m, fpm_m: float) -> np.ndarray:
    """Which runs are good: ok, with an FPI <= `fpm_m` (a NaN FPI is not)."""
    return (np.asarray(status, dtype=object) == "ok") & (np.nan_to_num(np.asarray(fpi_m, dtype=float), nan=np.inf) <= fpm_m)


def good_ratio(status, fpi_m, fpm_m: float) -> float:
    """The share of the usable runs (not ``failed``) that are good (:func:`good_runs`). [1]"""
    usable = np.asarray(status, dtype=object) != "failed"
    return float(good_runs(status, fpi_m, fpm_m)[usable].mean()) if usable.any() else math.nan
