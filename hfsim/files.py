"""The names of the files that one stage of a study writes and another reads, in one place, and
the one way hfsim writes a small file (atomically, with a one-line error when it cannot).

A dataset's own layout (manifest.json, runs/, trajectories/) is :mod:`hfsim.schema`'s.
"""

from __future__ import annotations

import errno
import json
import math
import os
from collections.abc import Mapping
from pathlib import Path

from .errors import ConfigError, DatasetError

__all__ = [
    "BOX_JSON", "BOX_KNN_JSON", "FEATURE_SCORES_CSV", "REGION_PAPER_JSON", "REGIONS_CSV", "INDEX_HTML", "KNN_JSON", "PRIM_RESAMPLE_CSV",
    "PRIM_TRAJECTORY_CSV", "RANKING_CSV", "REGION_OBLIQUE_JSON", "STAGES_JSON", "SUMMARY_JSON",
    "SUMMARY_MD", "TORNADO_CSV", "TORNADO_PNG", "VALIDATIONS_CSV", "INDICES_CSV", "FINDINGS_CSV",
    "MODEL_JSON", "INDICES_JSON", "INDICES_PNG", "PRIM_TRAJECTORY_PNG", "json_safe", "read_json", "read_toml", "write_failed", "write_json_atomic", "write_text_atomic",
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


def write_text_atomic(text: str, path: str | Path) -> Path:
    """Write `text` to `path` through a temporary file and a rename (never half a file)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except OSError as exc:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        raise write_failed(path, exc) from None
    return path


def json_safe(value: object) -> object:
    """`value` with numpy scalars as Python numbers and non-finite floats as None (JSON's null),
    through mappings (keys as strings), lists and tuples."""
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
