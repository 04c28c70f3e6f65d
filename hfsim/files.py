"""The names of the files that one stage of a study writes and another reads, in one place, and
the one way hfsim writes a small file (atomically, with a one-line error when it cannot).

A dataset's own layout (manifest.json, runs/, trajectories/) is :mod:`hfsim.schema`'s.
"""

from __future__ import annotations

import errno
import json
import math
import os
from collections.abc import Callable, Mapping
from pathlib import Path

from .errors import ConfigError, DatasetError, must_be

__all__ = [
    "BOX_JSON", "BOX_KNN_JSON", "FEATURE_SCORES_CSV", "REGION_PAPER_JSON", "REGIONS_CSV", "INDEX_HTML", "KNN_JSON", "PRIM_RESAMPLE_CSV",
    "PRIM_TRAJECTORY_CSV", "RANKING_CSV", "REGION_OBLIQUE_JSON", "STAGES_JSON", "SUMMARY_JSON",
    "SUMMARY_MD", "ANALYSIS_JSON", "TORNADO_CSV", "TORNADO_PNG", "VALIDATIONS_CSV", "INDICES_CSV", "FINDINGS_CSV",
    "MODEL_JSON", "INDICES_JSON", "INDICES_PNG", "PRIM_TRAJECTORY_PNG", "factor_columns", "json_safe", "read_json", "read_table", "read_toml",
    "write_atomic", "write_failed", "write_json_atomic", "write_parquet_atomic", "write_text_atomic",
]

# hfsim analyze
RANKING_CSV = "ranking.csv"
KNN_JSON = "knn.json"
BOX_JSON = "box.json"
BOX_KNN_JSON = "box_knn.json"
REGION_OBLIQUE_JSON = "region_oblique.json"
REGION_PAPER_JSON = "region_paper.json"
REGIONS_CSV = "regions.csv"
PRIM_TRAJECTORY_CSV = "prim_trajectory.csv"
PRIM_RESAMPLE_CSV = "prim_resample.csv"
FEATURE_SCORES_CSV = "feature_scores.csv"
SUMMARY_MD = "summary.md"
ANALYSIS_JSON = "analysis.json"
"""What the analysis labelled on (column, direction, unit, FPM) and its label counts."""
PRIM_TRAJECTORY_PNG = "prim_trajectory.png"
# hfsim tornado
TORNADO_CSV = "tornado.csv"
TORNADO_PNG = "tornado.png"
# studies
SUMMARY_JSON = "summary.json"
MODEL_JSON = "model.json"
INDICES_CSV = "indices.csv"
INDICES_JSON = "indices.json"
INDICES_PNG = "indices.png"
VALIDATIONS_CSV = "validations.csv"
FINDINGS_CSV = "findings.csv"
STAGES_JSON = "stages.json"
INDEX_HTML = "index.html"


def write_failed(path: Path, exc: BaseException) -> DatasetError:
    """The one-line error of a write that failed (a full disk, a read-only file system, ...)."""
    code = getattr(exc, "errno", None)
    reason = {errno.ENOSPC: "the disk is full", errno.EROFS: "the file system is read-only",
              errno.EACCES: "permission denied", errno.EDQUOT: "the disk quota is exceeded"}.get(
        code, (getattr(exc, "strerror", None) or str(exc) or type(exc).__name__).splitlines()[0])
    return DatasetError(
        f"cannot write {str(path)!r}: {reason}; what was written before is kept: fix it and "
        "run the same command again to resume"
    )


def write_atomic(path: str | Path, write: Callable[[Path], object], errors: tuple = (OSError,)) -> Path:
    """Write `path` atomically: `write(tmp)` fills a temporary file beside it, then a rename puts
    it in place, so a reader sees the old file or the new one, never half a file. One of `errors`
    on the way is the one-line :func:`write_failed`; the temporary file is removed."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except errors as exc:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        raise write_failed(path, exc) from None
    return path


def write_text_atomic(text: str, path: str | Path) -> Path:
    """Write `text` to `path` through a temporary file and a rename (never half a file)."""
    return write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_parquet_atomic(frame, path: str | Path) -> Path:
    """Write a pandas DataFrame to `path` as Parquet (no index), atomically."""
    return write_atomic(path, lambda tmp: frame.to_parquet(tmp, index=False))


def read_table(path: str | Path, field: str):
    """The rows of a Parquet or CSV file as a pandas DataFrame: the one reader of a file of points
    (design files, points to predict). No such file, another suffix or an unreadable file is a
    one-line ConfigError naming `field`."""
    from .errors import ConfigError

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{field} {str(path)!r} does not exist")
    suffix = path.suffix.lower()
    if suffix not in (".parquet", ".csv"):
        raise ConfigError(f"{field} {str(path)!r} must be a .parquet or .csv file")
    try:
        _check_column_names(f"{field} {path.name!r}", _column_names(path, suffix))
        if suffix == ".parquet":
            import pyarrow.parquet as pq

            return pq.read_table(path).to_pandas()
        import pandas as pd

        return pd.read_csv(path)
    except ConfigError:
        raise
    except Exception as exc:  # noqa: BLE001 - pyarrow/pandas parse errors of every kind, undecodable bytes
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(f"{field} {str(path)!r} cannot be read as {suffix[1:]}: {first}") from None


def _check_column_names(where: str, columns: list[str]) -> None:
    twice = sorted({c for c in columns if columns.count(c) > 1})
    if twice:
        raise ConfigError(f"{where} must name each column once; got the column {twice[0]!r} "
                          f"{columns.count(twice[0])} times")


def _column_names(path: Path, suffix: str) -> list[str]:
    """The file's own column names, duplicates kept (pandas renames a CSV's second 'x' 'x.1')."""
    if suffix == ".csv":
        import csv

        with open(path, newline="", encoding="utf-8", errors="replace") as fh:
            return [name.strip() for name in next(csv.reader(fh), [])]
    import pyarrow.parquet as pq

    return [str(name) for name in pq.read_schema(path).names]


def json_safe(value: object) -> object:
    """`value` with numpy scalars as Python numbers and non-finite floats as None (JSON's null),
    through mappings (keys as strings), lists, tuples and numpy arrays (as lists): the one JSON
    cleaner of hfsim."""
    import numpy as np

    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, Mapping):
        return {str(k): json_safe(x) for k, x in value.items()}
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, (list, tuple)):
        return [json_safe(x) for x in value]
    return value


def write_json_atomic(data: object, path: str | Path) -> Path:
    """Write `data` as indented JSON to `path`, atomically."""
    return write_text_atomic(json.dumps(data, indent=2) + "\n", path)


# --- reading a user's JSON or TOML file: every failure of the parser is one line ---------------

def _read_text(path: Path, where: str, fmt: str) -> str:
    try:
        return path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{where} does not exist") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{where} is not UTF-8 text (byte {exc.start}); {fmt} files must be UTF-8") from None
    except OSError as exc:
        raise ConfigError(f"{where} cannot be read: {exc.strerror or type(exc).__name__}") from None


def read_json(path: str | Path, what: str) -> object:
    """Parse a JSON file a user gives (a region, a baseline); a missing file, bytes that are not
    UTF-8, a syntax error or a nesting too deep for the parser (``"[" * 100000``) is one
    ConfigError naming `what` and the file."""
    where = f"{what} {str(path)!r}"
    text = _read_text(Path(path), where, "JSON")
    try:
        return json.loads(text)
    except RecursionError:
        raise ConfigError(f"{where} is not JSON hfsim reads: it is nested too deep") from None
    except ValueError as exc:
        raise ConfigError(f"{where} is not valid JSON: {str(exc).splitlines()[0]}") from None


def read_toml(path: str | Path, kind: str) -> dict:
    """Parse a TOML file; a syntax error, bytes that are not UTF-8, a nesting too deep for the
    parser (20 000 ``[``) or an unreadable file is one ConfigError naming the `kind` and file."""
    import tomllib

    where = f"{kind} file {str(path)!r}"
    text = _read_text(Path(path), where, "TOML")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where} is not valid TOML: {str(exc).splitlines()[0]}") from None
    except RecursionError:
        raise ConfigError(f"{where} is not TOML hfsim reads: it is nested too deep") from None


def factor_columns(frame, where: str):
    """The factor values (rows, 6) in ``FACTOR_NAMES`` order of a pandas DataFrame of points
    (one column per factor by canonical name; other columns are ignored), checked: a missing
    column (with a did-you-mean), no rows, a value that is not a finite number or is outside its
    factor's domain is a one-line ConfigError naming `where`, the row and the column."""
    import difflib

    import numpy as np

    from .errors import ConfigError
    from .factors import FACTOR_NAMES, FACTORS, check_factor_value

    columns = [str(c) for c in frame.columns]
    missing = [n for n in FACTOR_NAMES if n not in frame.columns]
    if missing:
        close = difflib.get_close_matches(missing[0], columns, n=1)
        hint = f" (is {close[0]!r} a misspelling?)" if close else ""
        raise ConfigError(f"{where} must have a column {missing[0]!r}{hint}: one per factor, by canonical "
                          f"name; got columns {columns[:8]}")
    if len(frame) == 0:
        raise ConfigError(f"{where} must have at least one row; got none")
    import pandas as pd

    out = np.empty((len(frame), len(FACTOR_NAMES)))
    for j, name in enumerate(FACTOR_NAMES):
        if pd.api.types.is_bool_dtype(frame[name]):  # True would fly as 1.0
            raise must_be(f"{where}, column {name}", "numbers, not booleans", frame[name].iloc[0].item())
        if not pd.api.types.is_numeric_dtype(frame[name]):
            bad = next((i for i, v in enumerate(frame[name]) if not _is_number(v)), None)
            if bad is not None:
                raise must_be(f"{where}, row {bad}, column {name}", "a number", frame[name].iloc[bad])
            raise must_be(f"{where}, column {name}", "a numeric column, not text", str(frame[name].dtype))
        column = frame[name].to_numpy(dtype=float)
        for i in np.flatnonzero(~np.isfinite(column))[:1]:
            raise must_be(f"{where}, row {int(i)}, column {name}", "a finite number", float(column[int(i)]))
        for i, value in enumerate(column.tolist()):  # cheap: the checks are comparisons
            check_factor_value(FACTORS[name], value, f"{where}, row {i}, column {name}")
        out[:, j] = column
    return out


def _is_number(value) -> bool:
    try:
        float(value)
    except (TypeError, ValueError):
        return False
    return True
