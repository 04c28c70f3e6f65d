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

from .errors import DatasetError, must_be

__all__ = [
    "BOX_JSON", "BOX_KNN_JSON", "FEATURE_SCORES_CSV", "REGION_PAPER_JSON", "REGIONS_CSV", "INDEX_HTML", "KNN_JSON", "PRIM_RESAMPLE_CSV",
    "PRIM_TRAJECTORY_CSV", "RANKING_CSV", "REGION_OBLIQUE_JSON", "STAGES_JSON", "SUMMARY_JSON",
    "SUMMARY_MD", "TORNADO_CSV", "TORNADO_PNG", "VALIDATIONS_CSV", "INDICES_CSV", "FINDINGS_CSV",
    "MODEL_JSON", "INDICES_JSON", "INDICES_PNG", "PRIM_TRAJECTORY_PNG", "factor_columns", "json_safe", "read_table", "write_atomic", "write_failed", "write_json_atomic",
    "write_parquet_atomic", "write_text_atomic",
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
        if suffix == ".parquet":
            import pyarrow.parquet as pq

            return pq.read_table(path).to_pandas()
        import pandas as pd

        return pd.read_csv(path)
    except Exception as exc:  # noqa: BLE001 - pyarrow/pandas parse errors of every kind, undecodable bytes
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(f"{field} {str(path)!r} cannot be read as {suffix[1:]}: {first}") from None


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
    out = np.empty((len(frame), len(FACTOR_NAMES)))
    for j, name in enumerate(FACTOR_NAMES):
        try:
            column = frame[name].to_numpy(dtype=float)
        except (TypeError, ValueError):
            bad = next(i for i, v in enumerate(frame[name]) if not _is_number(v))
            raise must_be(f"{where}, row {bad}, column {name}", "a number", frame[name].iloc[bad]) from None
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
