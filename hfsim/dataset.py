"""The one reader of hfsim datasets: manifest, runs, trajectories (the layout of :mod:`hfsim.schema`).

Every reader of a dataset folder goes through here: the campaign store when it resumes, the
analysis, the reports, ``hfsim fly --from`` and ``hfsim campaign status``. A folder that is not a
dataset, a manifest that is not JSON, or a shard that is not a readable Parquet file of the right
schema is one :class:`~hfsim.errors.DatasetError` that names the file and says what to do.

Nothing here imports JSBSim or the flight, so datasets can be read where JSBSim is not installed;
pyarrow and pandas are imported on use.
"""

from __future__ import annotations

import json
import logging
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import DatasetError, HfsimError, check_integer, must_be
from .factors import FACTOR_NAMES, FACTORS, DistributionSpec, parse_distribution
from .schema import (
    LOCK_NAME,
    MANIFEST_FORMAT,
    MANIFEST_NAME,
    RUN_COLUMNS,
    RUNS_DIR,
    SHARD_GLOB,
    STATUS_DEPARTED,
    STATUS_FAILED,
    STATUS_OK,
    STATUSES,
    TRAJECTORIES_DIR,
)

__all__ = [
    "Dataset",
    "dataset_error",
    "dataset_status",
    "factor_supports",
    "is_dataset",
    "load_dataset",
    "load_run",
    "read_manifest",
    "read_runs",
    "read_trajectories",
    "row_seed",
    "shards",
    "status_counts",
]

log = logging.getLogger(__name__)

_ANALYSIS_COLUMNS = ("run_id", *FACTOR_NAMES, "fpi_m", "status", "error")
_REQUIRED_RUN_COLUMNS = ("run_id", "status")


def dataset_error(field: str, requirement: str, got: object) -> DatasetError:
    """The one error template (``<field> must be <requirement>; got <got>``) as a DatasetError."""
    return DatasetError(str(must_be(field, requirement, got)))


def is_dataset(folder: str | Path) -> bool:
    """True where `folder` holds a manifest.json."""
    return (Path(folder) / MANIFEST_NAME).is_file()


def read_manifest(folder: str | Path) -> dict:
    """The manifest of a dataset folder (DatasetError when it is not one)."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise DatasetError(f"{str(folder)!r} is a file, not a dataset folder")
    path = folder / MANIFEST_NAME
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        if not folder.exists():
            raise DatasetError(f"dataset folder {str(folder)!r} does not exist") from None
        raise DatasetError(f"{str(folder)!r} is not an hfsim dataset: it has no {MANIFEST_NAME}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DatasetError(f"{str(path)!r} is not valid JSON ({exc}); the dataset is damaged") from None
    except OSError as exc:
        raise DatasetError(f"{str(path)!r} cannot be read: {exc.strerror or exc}") from None
    if not isinstance(manifest, dict) or manifest.get("format") != MANIFEST_FORMAT:
        raise DatasetError(f"{str(path)!r} is not an hfsim dataset manifest")
    return manifest


def shards(folder: str | Path, sub: str = RUNS_DIR) -> list[Path]:
    """The shard files of ``folder/sub`` (``runs`` or ``trajectories``), in name order."""
    where = Path(folder) / sub
    return sorted(where.glob(SHARD_GLOB)) if where.is_dir() else []


def _bad_shard(path: Path, why: str) -> DatasetError:
    return DatasetError(
        f"{str(path)!r} is not a readable shard of an hfsim dataset ({why}); move it out of the "
        "folder, and resume the campaign to fly its runs again"
    )


def read_schema(path: Path):
    """The Arrow schema of a shard (DatasetError naming it when it is not a Parquet file)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        return pq.read_schema(path)
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise _bad_shard(path, str(exc).splitlines()[0] if str(exc) else type(exc).__name__) from None


def read_shard(path: Path, columns: list[str] | None, required: tuple[str, ...]):
    import pyarrow as pa
    import pyarrow.parquet as pq

    schema = read_schema(path)
    missing = [c for c in (*required, *(columns or ())) if c not in schema.names]
    if missing:
        raise _bad_shard(path, f"it has no column {missing[0]!r}")
    try:
        return pq.read_table(path, columns=columns)
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise _bad_shard(path, str(exc).splitlines()[0] if str(exc) else type(exc).__name__) from None


def _concat(tables: list, folder: Path):
    import pyarrow as pa

    try:
        return pa.concat_tables(tables, promote_options="default")
    except (pa.ArrowException, ValueError) as exc:
        raise DatasetError(f"the shards of {str(folder)!r} do not share one schema: {exc}") from None


def read_runs(folder: str | Path, columns: list[str] | None = None):
    """The runs table of a dataset (every shard, as a pyarrow Table), sorted by run_id.

    `columns` selects columns (every shard must have them). A dataset with no shard yet gives an
    empty table of the schema's columns.
    """
    import pyarrow as pa

    folder = Path(folder)
    read_manifest(folder)
    parts = shards(folder, RUNS_DIR)
    if not parts:
        names = columns or list(RUN_COLUMNS)
        return pa.table({c: pa.array([], type=_arrow_type(c)) for c in names})
    table = _concat([read_shard(p, columns, _REQUIRED_RUN_COLUMNS) for p in parts], folder)
    if "run_id" in table.column_names:
        table = table.sort_by("run_id")
    return table


def _arrow_type(column: str):
    import pyarrow as pa

    typ = RUN_COLUMNS.get(column, ("float64",))[0]
    return getattr(pa, typ)()


def read_trajectories(folder: str | Path, run_ids=None, columns: list[str] | None = None):
    """The trajectories of a dataset (all runs, or those of `run_ids`), sorted by run and time."""
    import pyarrow as pa
    import pyarrow.compute as pc

    folder = Path(folder)
    read_manifest(folder)
    parts = shards(folder, TRAJECTORIES_DIR)
    if not parts:
        raise DatasetError(f"dataset {str(folder)!r} has no trajectories (campaign output.trajectories = false?)")
    cols = None if columns is None else list(dict.fromkeys(["run_id", "time_s", *columns]))
    tables = []
    wanted = None if run_ids is None else pa.array(sorted(int(i) for i in run_ids), type=pa.int64())
    for p in parts:
        t = read_shard(p, cols, ("run_id", "time_s"))
        if wanted is not None:
            t = t.filter(pc.is_in(t.column("run_id"), value_set=wanted))
        tables.append(t)
    return _concat(tables, folder).sort_by([("run_id", "ascending"), ("time_s", "ascending")])


def load_run(folder: str | Path, run_id: int) -> tuple[dict, dict[str, object]]:
    """The manifest of a dataset and the row of one of its runs, to fly it again.

    The row has every column of the runs table; its seed is :func:`row_seed`.
    """
    import pyarrow.compute as pc

    run_id = check_integer("run_id", run_id, minimum=0)
    manifest = read_manifest(folder)
    table = read_runs(folder)
    rows = table.filter(pc.equal(table.column("run_id"), int(run_id))).to_pylist() if table.num_rows else []
    if not rows:
        total = manifest.get("runs_total")
        if isinstance(total, int) and not run_id < total:
            raise must_be("run_id", f"in 0 .. {total - 1}", run_id)
        raise DatasetError(f"run {run_id} of {str(folder)!r} has not been flown yet; resume the campaign")
    return manifest, rows[0]


def row_seed(row: Mapping[str, object]) -> np.random.SeedSequence:
    """The SeedSequence a run was flown with, from its row."""
    return np.random.SeedSequence(int(row["seed_entropy"]), spawn_key=(int(row["seed_spawn_key"]),))


def _is_locked(folder: Path) -> bool:
    """True while a writer holds the dataset's lock."""
    import fcntl
    import os

    path = folder / LOCK_NAME
    if not path.exists():
        return False
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False


def dataset_status(folder: str | Path) -> dict[str, object]:
    """Counts by status, done/total, throughput, sessions and completeness of a dataset folder."""
    folder = Path(folder)
    manifest = read_manifest(folder)
    table = read_runs(folder, columns=["run_id", "status"])
    counts = Counter(table.column("status").to_pylist())
    total = manifest.get("runs_total")
    done = len(set(table.column("run_id").to_pylist()))
    sessions = manifest.get("sessions", [])
    flown = sum(s.get("runs_flown", 0) for s in sessions)
    wall_s = sum(s.get("wall_time_s", 0.0) for s in sessions)
    writing = _is_locked(folder)
    # a session still marked running while nobody holds the lock was killed
    ended = [("killed" if s.get("ended") == "running" and not writing else s.get("ended", "?")) for s in sessions]
    name = manifest.get("name") or (manifest.get("config") or {}).get("campaign", {}).get("name", "?")
    return {
        "name": name,
        "kind": manifest.get("kind", "campaign"),
        "runs_total": total,
        "runs_done": done,
        "counts": {s: counts.get(s, 0) for s in STATUSES},
        "complete": bool(manifest.get("complete")) if total is None else done == total,
        "sessions": len(sessions),
        "session_endings": ended,
        "runs_per_s": flown / wall_s if wall_s > 0 else None,
        "wall_time_s": wall_s,
        "writing": writing,
        "config_hash": manifest.get("config_hash", ""),
    }


def status_counts(runs) -> dict[str, int]:
    """Number of runs of each status (ok, departed, failed) in a runs DataFrame."""
    counts = runs["status"].value_counts()
    return {s: int(counts.get(s, 0)) for s in (STATUS_OK, STATUS_DEPARTED, STATUS_FAILED)}


# --- the analysis's view: a pandas runs table with the factors' supports -----------------------------


@dataclass(frozen=True)
class Dataset:
    """The runs of one dataset, as the analysis reads them."""

    path: Path
    """The dataset folder."""
    manifest: Mapping
    """manifest.json as a dict."""
    runs: object = field(repr=False)
    """pandas DataFrame, one row per run: run_id, the factor columns, fpi_m [m], status, error,
    and any other column asked for."""
    factors: tuple[str, ...]
    """Factors that vary in this dataset (constant factors are left out), canonical order."""
    supports: Mapping[str, tuple[float, float]]
    """Support (low, high) of each factor's population, in its unit; +-inf if open."""

    @property
    def config(self) -> Mapping:
        """The campaign configuration stored in the manifest (may be empty)."""
        return self.manifest.get("config") or {}

    def to_frame(self):
        return self.runs.copy()

    @classmethod
    def from_frame(cls, runs, *, path: Path | str = "<memory>", manifest: Mapping | None = None) -> Dataset:
        """Build a dataset from a runs table in memory (checked like a folder would be)."""
        manifest = dict(manifest or {"format": MANIFEST_FORMAT})
        return _build(Path(path), manifest, runs)


def _factor_specs(config: Mapping) -> dict[str, DistributionSpec]:
    """The factor distributions of a campaign config (TOML layout)."""
    tables = config.get("factors") if isinstance(config, Mapping) else None
    specs: dict[str, DistributionSpec] = {}
    if not isinstance(tables, Mapping):
        return specs
    for name, table in tables.items():
        if name not in FACTORS:
            continue
        if isinstance(table, DistributionSpec):
            specs[name] = table
            continue
        try:
            specs[name] = parse_distribution(f"manifest.config.factors.{name}", table)
        except HfsimError as exc:  # an unreadable spec: fall back to Table 1's support
            log.warning("ignoring factor distribution in manifest: %s", exc)
    return specs


def factor_supports(config: Mapping) -> dict[str, tuple[float, float]]:
    """Support of each factor's distribution in a campaign config; Table 1 where not given."""
    specs = _factor_specs(config)
    out: dict[str, tuple[float, float]] = {}
    for name, factor in FACTORS.items():
        spec = specs.get(name) or parse_distribution(f"factors.{name}", factor.table1)
        out[name] = spec.support()
    return out


def load_dataset(path: str | Path, *, columns: tuple[str, ...] = ()) -> Dataset:
    """Read the manifest and the runs table of the dataset folder `path` for analysis.

    `columns` adds columns beyond the analysis's (run_id, the factors, fpi_m, status, error),
    where the runs table has them. Raises `DatasetError` (one line) if the folder is not a
    dataset, or has no runs yet.
    """
    path = Path(path)
    manifest = read_manifest(path)
    if not shards(path, RUNS_DIR):
        raise dataset_error(f"dataset {str(path)!r}", f"a {RUNS_DIR}/ folder with part-*.parquet", "none")
    available = set(read_schema(shards(path, RUNS_DIR)[0]).names)
    wanted = [c for c in (*_ANALYSIS_COLUMNS, *columns) if c in available]
    runs = read_runs(path, columns=list(dict.fromkeys(wanted))).to_pandas()
    return _build(path, manifest, runs)


def _build(path: Path, manifest: Mapping, runs) -> Dataset:
    missing = [c for c in ("fpi_m", "status") if c not in runs.columns]
    if missing:
        raise dataset_error(f"runs table of {str(path)!r}", "with columns fpi_m and status", f"missing {missing}")
    factors_present = [n for n in FACTOR_NAMES if n in runs.columns]
    if not factors_present:
        raise dataset_error(f"runs table of {str(path)!r}", "with factor columns", "none")
    runs = runs.copy()
    if "run_id" not in runs.columns:
        runs.insert(0, "run_id", np.arange(len(runs), dtype=np.int64))
    if "error" not in runs.columns:
        runs["error"] = None
    runs["status"] = runs["status"].astype(object).where(runs["status"].notna(), STATUS_FAILED)
    unknown = sorted(set(runs["status"]) - set(STATUSES))
    if unknown:
        raise dataset_error(f"status in {str(path)!r}", "one of " + ", ".join(STATUSES), unknown[0])
    runs = runs.sort_values("run_id", kind="stable").reset_index(drop=True)
    runs["fpi_m"] = runs["fpi_m"].astype(float)
    usable = runs["status"] != STATUS_FAILED
    varying = []
    for name in factors_present:
        runs[name] = runs[name].astype(float)
        values = runs.loc[usable, name].to_numpy()
        finite = values[np.isfinite(values)]
        if finite.size and np.ptp(finite) > 0:
            varying.append(name)
        else:
            log.info("factor %s is constant in %s; left out of the analysis", name, path)
    supports = factor_supports(manifest.get("config") or {})
    return Dataset(path, dict(manifest), runs, tuple(varying), supports)


