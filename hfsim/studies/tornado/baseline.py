"""The tornado's regression baseline: a stored tornado (``data/baselines/tornado.json``), and the
check of a new tornado against it (every FPI within ``atol_m + rtol |reference|``, the same
ranking, the same points)."""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ... import package_versions
from ...errors import ConfigError, check_number, must_be
from ...factors import FACTORS, FACTOR_NAMES
from ...files import read_json, write_failed, write_text_atomic
from ...resources import shipped_folder
from .config import ATOL_M, RTOL, TornadoConfig
from .result import FactorSwing, TornadoResult

__all__ = [
    "BASELINE_FORMAT", "ComparisonRow", "StoredTornado", "TornadoComparison", "compare_tornado",
    "read_baseline", "shipped_baseline", "write_baseline",
]

BASELINE_FORMAT = "hfsim-tornado-baseline"
BASELINE_FORMAT_VERSION = 1


def _versions() -> dict[str, str]:
    return package_versions("jsbsim", "numpy")


def shipped_baseline() -> Path:
    """The baseline that ships with hfsim (``data/baselines/tornado.json``), from any folder."""
    return shipped_folder("baseline") / "tornado.json"


def write_baseline(result: TornadoResult, path: str | Path, *, command: str) -> Path:
    """Store `result` as a baseline JSON file with the versions that made it and `command`, the
    command line that regenerates it."""
    path = Path(path)
    data = {
        "format": BASELINE_FORMAT,
        "format_version": BASELINE_FORMAT_VERSION,
        "command": command,
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "versions": _versions(),
        **result.to_dict(),
    }
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise write_failed(path, exc) from None
    return write_text_atomic(json.dumps(data, indent=2) + "\n", path)


@dataclass(frozen=True)
class StoredTornado:
    """A baseline file, read back: the result it holds and its provenance."""

    result: TornadoResult
    command: str
    versions: dict[str, str]
    created_utc: str
    path: Path


def _float_or_nan(where: str, value: object) -> float:
    if value is None:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise must_be(where, "a number or null", value)
    return float(value)


def read_baseline(path: str | Path) -> StoredTornado:
    """Read a baseline file written by :func:`write_baseline`; any defect is a one-line ConfigError."""
    path = Path(path)
    where = f"baseline file {str(path)!r}"
    if not path.is_file():
        raise ConfigError(f"{where} does not exist (write one with --update)")
    data = read_json(path, "baseline file")
    if not isinstance(data, dict) or data.get("format") != BASELINE_FORMAT:
        got = data.get("format") if isinstance(data, dict) else data
        raise ConfigError(f"{where} is not a tornado baseline: its format must be {BASELINE_FORMAT!r}; got {got!r}")
    for key in ("config", "factors", "baseline_fpi_m", "versions", "command"):
        if key not in data:
            raise ConfigError(f"{where} is not a tornado baseline: it has no {key!r}")
    try:
        config = TornadoConfig.from_dict(data["config"])
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    factors = data["factors"]
    if not isinstance(factors, list) or sorted(f.get("name") for f in factors if isinstance(f, dict)) != sorted(FACTOR_NAMES):
        raise ConfigError(f"{where}: factors must be a list of the six factors; got {factors!r:.80}")
    swings = []
    for i, f in enumerate(sorted(factors, key=lambda f: FACTOR_NAMES.index(f["name"]))):
        def field_(key, i=i):
            return f"{where}: factors[{i}].{key}"

        try:
            swings.append(
                FactorSwing(
                    name=f["name"],
                    low_value=_float_or_nan(field_("low_value"), f["low_value"]),
                    high_value=_float_or_nan(field_("high_value"), f["high_value"]),
                    fpi_low_m=_float_or_nan(field_("fpi_low_m"), f["fpi_low_m"]),
                    fpi_high_m=_float_or_nan(field_("fpi_high_m"), f["fpi_high_m"]),
                    swing_m=_float_or_nan(field_("swing_m"), f["swing_m"]),
                    fpi_low_ci95_m=_float_or_nan(field_("fpi_low_ci95_m"), f.get("fpi_low_ci95_m")),
                    fpi_high_ci95_m=_float_or_nan(field_("fpi_high_ci95_m"), f.get("fpi_high_ci95_m")),
                    swing_ci95_m=_float_or_nan(field_("swing_ci95_m"), f.get("swing_ci95_m")),
                    departed_low=int(f.get("departed_low", 0)),
                    departed_high=int(f.get("departed_high", 0)),
                )
            )
        except KeyError as exc:
            raise ConfigError(f"{where}: factors[{i}] has no {exc.args[0]!r}") from None
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{where}: factors[{i}] is malformed: {exc}") from None
    try:
        result = TornadoResult(
            config=config,
            baseline_fpi_m=_float_or_nan(f"{where}: baseline_fpi_m", data["baseline_fpi_m"]),
            swings=tuple(swings),
            flights_per_point=int(data.get("flights_per_point", 1)),
            baseline_fpi_ci95_m=_float_or_nan(f"{where}: baseline_fpi_ci95_m", data.get("baseline_fpi_ci95_m")),
            departed=int(data.get("departed", 0)),
            departed_baseline=int(data.get("departed_baseline", 0)),
        )
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where} is malformed: {exc}") from None
    versions = data["versions"] if isinstance(data["versions"], dict) else {}
    return StoredTornado(result, str(data["command"]), {str(k): str(v) for k, v in versions.items()},
                         str(data.get("created_utc", "")), path)


@dataclass(frozen=True)
class ComparisonRow:
    """One point of the tornado, now against the reference."""

    factor: str | None
    level: str
    reference_fpi_m: float
    """[m]"""
    fpi_m: float
    """[m]"""
    tolerance_m: float
    """``atol_m + rtol * |reference_fpi_m|``. [m]"""

    @property
    def change_m(self) -> float:
        """fpi_m - reference_fpi_m. [m]"""
        return self.fpi_m - self.reference_fpi_m

    @property
    def change_rel(self) -> float:
        """change_m / |reference_fpi_m|. [1]"""
        return self.change_m / abs(self.reference_fpi_m) if self.reference_fpi_m else math.inf

    @property
    def within(self) -> bool:
        if math.isnan(self.reference_fpi_m) or math.isnan(self.fpi_m):
            return math.isnan(self.reference_fpi_m) and math.isnan(self.fpi_m)
        return abs(self.change_m) <= self.tolerance_m

    @property
    def label(self) -> str:
        return "baseline" if self.factor is None else f"{FACTORS[self.factor].symbol} {self.level}"


@dataclass(frozen=True)
class TornadoComparison:
    """A tornado checked against a reference: every point's FPI, the ranking, the settings."""

    rows: tuple[ComparisonRow, ...]
    reference_ranking: tuple[str, ...]
    ranking: tuple[str, ...]
    rtol: float
    atol_m: float
    """[m]"""
    point_differences: tuple[str, ...] = ()
    """Factor values of the points that differ from the reference's (the points are not the same)."""
    notes: tuple[str, ...] = ()
    """Other differences (flight settings, versions): they do not fail a check by themselves."""

    @property
    def moved(self) -> tuple[ComparisonRow, ...]:
        return tuple(r for r in self.rows if not r.within)

    @property
    def ranking_same(self) -> bool:
        return self.ranking == self.reference_ranking

    @property
    def passed(self) -> bool:
        return self.ranking_same and not self.moved and not self.point_differences

    def to_frame(self):
        """One row per point: ``point``, ``reference_fpi_m``, ``fpi_m``, ``change_m``,
        ``change_rel``, ``tolerance_m``, ``within``."""
        return pd.DataFrame(
            [
                {"point": r.label, "factor": r.factor, "level": r.level, "reference_fpi_m": r.reference_fpi_m,
                 "fpi_m": r.fpi_m, "change_m": r.change_m, "change_rel": r.change_rel,
                 "tolerance_m": r.tolerance_m, "within": r.within}
                for r in self.rows
            ]
        )

    def report(self) -> str:
        """A plain-text table of every point and the verdict (what the CLI prints)."""
        def sym(names):
            return " > ".join(FACTORS[n].symbol for n in names)

        lines = [
            (f"{'point':<14}{'reference [m]':>15}{'now [m]':>12}{'change [m]':>12}{'change':>10}"
             f"{'tol [m]':>9}  status"),
        ]
        for r in self.rows:
            rel = "" if not math.isfinite(r.change_rel) else f"{100 * r.change_rel:+.2f} %"
            lines.append(
                f"{r.label:<14}{r.reference_fpi_m:>15.4f}{r.fpi_m:>12.4f}{r.change_m:>+12.4f}{rel:>10}"
                f"{r.tolerance_m:>9.3f}  {'ok' if r.within else 'MOVED'}"
            )
        lines.append("")
        lines.append(f"ranking now       {sym(self.ranking)}")
        lines.append(f"ranking reference {sym(self.reference_ranking)}"
                     f"  ({'same' if self.ranking_same else 'CHANGED'})")
        for d in self.point_differences:
            lines.append(f"point values differ: {d}")
        for n in self.notes:
            lines.append(f"note: {n}")
        tol = f"|change| <= {self.atol_m:g} m + {self.rtol:g} * |reference|"
        if self.passed:
            lines.append(f"tornado check passed: {len(self.rows)} of {len(self.rows)} FPIs within tolerance ({tol}), ranking unchanged")
        else:
            why = []
            if self.moved:
                why.append(f"{len(self.moved)} of {len(self.rows)} FPIs moved beyond tolerance ({tol})")
            if not self.ranking_same:
                why.append("the ranking changed")
            if self.point_differences:
                why.append("the points' factor values differ from the reference's")
            lines.append("tornado check FAILED: " + "; ".join(why))
        return "\n".join(lines)


def _points_of(result: TornadoResult) -> dict[tuple[str | None, str], float]:
    """Factor value of each point ((None, baseline) excluded)."""
    out = {}
    for s in result.swings:
        out[(s.name, "low")] = s.low_value
        out[(s.name, "baseline")] = result.config.baseline[s.name]
        out[(s.name, "high")] = s.high_value
    return out


def compare_tornado(
    result: TornadoResult,
    reference: TornadoResult | StoredTornado,
    *,
    rtol: float = RTOL,
    atol_m: float = ATOL_M,
) -> TornadoComparison:
    """Check `result` against `reference`: each FPI within ``atol_m + rtol * |reference|``, the
    same ranking, and the same factor values at every point. [m]"""
    rtol = check_number("rtol", rtol, low=0, high=1)
    atol_m = check_number("atol_m", atol_m, low=0, high=100, unit="m")
    notes: list[str] = []
    if isinstance(reference, StoredTornado):
        mine = _versions()
        for dist, version in reference.versions.items():
            if mine.get(dist) != version:
                notes.append(f"the reference was made with {dist} {version}; this is {dist} {mine.get(dist)}")
        reference = reference.result
    ref_fpis, fpis = reference.fpis(), result.fpis()
    rows = tuple(
        ComparisonRow(factor, level, ref_fpis[(factor, level)], fpis[(factor, level)],
                      atol_m + rtol * abs(ref_fpis[(factor, level)]) if math.isfinite(ref_fpis[(factor, level)]) else atol_m)
        for (factor, level) in ref_fpis
    )
    differences = []
    ref_points, points = _points_of(reference), _points_of(result)
    for key, ref_value in ref_points.items():
        if not math.isclose(points[key], ref_value, rel_tol=1e-12, abs_tol=1e-15):
            differences.append(f"{key[0]} {key[1]} is {points[key]:g}; the reference's is {ref_value:g}")
    a, b = result.config.to_dict(), reference.config.to_dict()
    for key in ("scenario", "aircraft"):
        if a["tornado"][key] != b["tornado"][key]:
            notes.append(f"{key} is {a['tornado'][key]!r}; the reference's is {b['tornado'][key]!r}")
    if result.flights_per_point > 1 or reference.flights_per_point > 1:
        for key in ("replicates", "seed"):
            if a["tornado"][key] != b["tornado"][key]:
                notes.append(f"{key} is {a['tornado'][key]!r}; the reference's is {b['tornado'][key]!r}")
    pa, pb = a.get("pilot") or {}, b.get("pilot") or {}
    for key in sorted(set(pa) | set(pb)):
        if pa.get(key) != pb.get(key):
            notes.append(f"pilot.{key} is {pa.get(key, 'the default')!r}; the reference's is {pb.get(key, 'the default')!r}")
    return TornadoComparison(
        rows=rows,
        reference_ranking=reference.ranking(),
        ranking=result.ranking(),
        rtol=float(rtol),
        atol_m=float(atol_m),
        point_differences=tuple(differences),
        notes=tuple(notes),
    )


