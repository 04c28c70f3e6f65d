"""The one reader of hfsim datasets: manifest, runs, trajectories (the layout of :mod:`hfsim.schema`).

Every reader of a dataset folder goes through here: the campaign store when it resumes, the
analysis, the reports, ``hfsim fly --from`` and ``hfsim campaign status``. A folder that is not a
dataset, a manifest that is not JSON, or a shard that is not a readable Parquet file of the right
schema is one :class:`~hfsim.errors.DatasetError` that names the file and says what to do.

Nothing here imports JSBSim or the flight, so datasets can be read where JSBSim is not installed;
pyarrow and pandas are imported on use.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import logging
import os
from collections import Counter
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from .errors import DatasetError, HfsimError, check_file_name, check_integer, must_be
from .factors import DistributionSpec, FACTORS, FACTOR_NAMES, parse_distribution
from .schema import (
    LOCK_NAME,
    MANIFEST_FORMAT,
    MANIFEST_NAME,
    MERGED_FROM_KEY,
    MERGE_JOURNAL_NAME,
    RUNS_DIR,
    RUN_COLUMNS,
    SHARD_GLOB,
    STATUSES,
    STATUS_DEPARTED,
    STATUS_FAILED,
    STATUS_OK,
    TRAJECTORIES_DIR,
)

__all__ = [
    "RANDOM_DESIGNS",
    "Dataset",
    "NONRANDOM_NOTE",
    "canonical_hash",
    "check_random_sample",
    "config_identity",
    "dataset_error",
    "dataset_status",
    "factor_supports",
    "is_dataset",
    "is_random_sample",
    "load_dataset",
    "load_run",
    "merged_from",
    "read_manifest",
    "reconciled",
    "read_runs",
    "read_trajectories",
    "row_seed",
    "shards",
    "status_counts",
]

log = logging.getLogger(__name__)

_ANALYSIS_COLUMNS = ("run_id", *FACTOR_NAMES, "fpi_m", "status")
"""The columns `load_dataset` reads by default (no string but the status: see its doc)."""
_REQUIRED_RUN_COLUMNS = ("run_id", "status")


def dataset_error(field: str, requirement: str, got: object) -> DatasetError:
    """The one error template (``<field> must be <requirement>; got <got>``) as a DatasetError."""
    return DatasetError(str(must_be(field, requirement, got)))


def canonical_hash(data: object) -> str:
    """SHA-256 of `data` as canonical JSON (sorted keys): a manifest's ``config_hash``."""
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def config_identity(config: Mapping) -> str:
    """A config's identity: :func:`canonical_hash` of it without ``campaign.runs``. Two configs
    of one identity differ at most in their number of runs, so for a design whose first rows do
    not depend on it (mc, file) the smaller campaign is the start of the larger one."""
    data = dict(config) if isinstance(config, Mapping) else {}
    head = data.get("campaign")
    if isinstance(head, Mapping):
        data["campaign"] = {k: v for k, v in head.items() if k != "runs"}
    return canonical_hash(data)


RANDOM_DESIGNS = ("mc", "lhs", "sobol")
"""The designs whose runs are a random sample of the factors' population."""


def is_random_sample(manifest: Mapping) -> bool:
    """True where a dataset's runs are a random sample of its population: a ``campaign`` with an
    ``mc``, ``lhs`` or ``sobol`` design. Boundary, reliability, tornado, gsa and validation
    datasets, and ``file`` designs, choose their runs, so their rates are not the population's."""
    config = manifest.get("config") if isinstance(manifest, Mapping) else None
    head = config.get("campaign") if isinstance(config, Mapping) else None
    design = head.get("design") if isinstance(head, Mapping) else None
    return manifest.get("kind", "campaign") == "campaign" and design in RANDOM_DESIGNS


def sample_kind(manifest: Mapping) -> str:
    """What a dataset's runs are, in words (``a boundary study``, ``a campaign of a file design``)."""
    config = manifest.get("config") if isinstance(manifest, Mapping) else None
    head = config.get("campaign") if isinstance(config, Mapping) else None
    design = head.get("design") if isinstance(head, Mapping) else None
    kind = manifest.get("kind", "campaign")
    return f"a campaign of a {design} design" if kind == "campaign" else f"a {kind} study"


NONRANDOM_NOTE = ("the runs of {where!r} are {what}, not a random sample of the population: rates, "
                  "rankings and densities describe these runs, not the population")
"""What a report says of a dataset read with --allow-nonrandom."""


def check_random_sample(manifest: Mapping, folder: str | Path, verb: str, *, allow_nonrandom: bool = False) -> str | None:
    """Refuse (one line) a dataset that is not a random sample (:func:`is_random_sample`) unless
    `allow_nonrandom`; then return the sentence its report carries (None for a random sample)."""
    if is_random_sample(manifest):
        return None
    note = NONRANDOM_NOTE.format(where=str(folder), what=sample_kind(manifest))
    if not allow_nonrandom:
        raise DatasetError(f"{verb}: {note}; give --allow-nonrandom to read it anyway")
    return note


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
    except RecursionError:
        raise DatasetError(f"{str(path)!r} is not valid JSON (nested too deeply); the dataset is damaged") from None
    if not isinstance(manifest, dict) or manifest.get("format") != MANIFEST_FORMAT:
        raise DatasetError(f"{str(path)!r} is not an hfsim dataset manifest")
    _check_manifest(manifest, path)
    return manifest


def _is_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


_MANIFEST_FIELDS = {  # field -> (check, what it must be); absent fields are not checked
    "kind": (lambda v: isinstance(v, str), "a string"),
    "name": (lambda v: v is None or isinstance(v, str), "a string"),
    "config": (lambda v: isinstance(v, dict), "an object"),
    "config_hash": (lambda v: isinstance(v, str), "a string"),
    "inputs": (lambda v: isinstance(v, dict), "an object"),
    "columns": (lambda v: isinstance(v, dict), "an object"),
    "flight": (lambda v: isinstance(v, dict), "an object"),
    "runs_total": (lambda v: v is None or (_is_int(v) and v >= 0), "an integer >= 0 or null"),
    "runs_done": (lambda v: _is_int(v) and v >= 0, "an integer >= 0"),
    "complete": (lambda v: isinstance(v, bool), "true or false"),
    "counts": (lambda v: isinstance(v, dict) and all(_is_int(x) for x in v.values()), "an object of integers"),
    "sessions": (lambda v: isinstance(v, list) and all(isinstance(x, dict) for x in v), "a list of objects"),
}
_SESSION_FIELDS = {
    "runs_flown": (lambda v: _is_int(v) and v >= 0, "an integer >= 0"),
    "wall_time_s": (lambda v: _is_number(v) and v >= 0, "a number >= 0"),
    "ended": (lambda v: isinstance(v, str), "a string"),
}
_FLIGHT_FIELDS = {
    "scenario": (lambda v: isinstance(v, str), "a string"),
    "aircraft": (lambda v: isinstance(v, str), "a string"),
    "pilot": (lambda v: v is None or isinstance(v, dict), "an object or null"),
}


def _check_fields(data: Mapping, fields: Mapping, where: str) -> None:
    for name, (ok, what) in fields.items():
        if name in data and not ok(data[name]):
            raise dataset_error(f"{where}{name}", what, data[name])


def _check_manifest(manifest: dict, path: Path) -> None:
    """The manifest's fields have the types readers use, and its config hashes to its config_hash
    (else one line naming the field: the manifest was edited or damaged)."""
    where = f"{str(path)!r}: "
    _check_fields(manifest, _MANIFEST_FIELDS, where)
    for i, session in enumerate(manifest.get("sessions", [])):
        _check_fields(session, _SESSION_FIELDS, f"{where}sessions[{i}].")
    if "flight" in manifest:
        _check_fields(manifest["flight"], _FLIGHT_FIELDS, f"{where}flight.")
    if "config" in manifest and "config_hash" in manifest and canonical_hash(manifest["config"]) != manifest["config_hash"]:
        raise DatasetError(f"{str(path)!r}: config does not hash to config_hash "
                           f"{manifest['config_hash'][:12]}...; the manifest was edited or is damaged")


def shards(folder: str | Path, sub: str = RUNS_DIR) -> list[Path]:
    """The committed shard files of ``folder/sub`` (``runs`` or ``trajectories``), in name order.

    Where a merge is under way (its journal, ``DIR/.merge-journal.json``, exists), its merged
    shard is left out until the journal says ``committed``, and its sources after that: a run is
    never counted twice, in the middle of a merge or after a kill in it."""
    where = Path(folder) / sub
    if not where.is_dir():
        return []
    found = sorted(where.glob(SHARD_GLOB))
    skip = _merge_in_progress(Path(folder))
    return [p for p in found if p.name not in skip] if skip else found


def _merge_in_progress(folder: Path) -> set[str]:
    """The shard names a merge journal says are not (or no longer) committed."""
    path = folder / MERGE_JOURNAL_NAME
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return set()
    except (OSError, ValueError, RecursionError):
        raise DatasetError(f"{str(path)!r} is not a readable merge journal; the dataset is damaged: "
                           "run the writing command again, or move the file out of the folder") from None
    if not isinstance(data, dict) or not isinstance(data.get("sources"), list):
        raise DatasetError(f"{str(path)!r} is not a merge journal of hfsim; the dataset is damaged")
    if data.get("state") == "committed":
        return {str(n) for n in data["sources"]}
    return {str(data.get("merged"))}


def merged_from(path: Path) -> list[str]:
    """The shard names a merged shard's metadata lists (``[]`` for a shard that is not merged);
    each checked to be one file name (one line naming the shard otherwise)."""
    meta = read_schema(path).metadata or {}
    raw = meta.get(MERGED_FROM_KEY)
    if raw is None:
        return []
    field = f"{MERGED_FROM_KEY.decode()} of {str(path)!r}"
    try:
        names = json.loads(raw)
    except (ValueError, RecursionError):
        raise DatasetError(f"{field} must be a JSON list of shard names; got {raw[:40]!r}") from None
    if not isinstance(names, list):
        raise dataset_error(field, "a JSON list of shard names", names)
    for name in names:
        try:
            check_file_name(field, name, path.parent)
        except HfsimError as exc:
            raise DatasetError(f"{exc}; the shard is damaged or not from hfsim: nothing was removed") from None
    return names


def _bad_shard(path: Path, why: str) -> DatasetError:
    return DatasetError(
        f"{str(path)!r} is not a readable shard of an hfsim dataset ({why}); move it out of the "
        "folder, and resume the campaign to fly its runs again"
    )


def read_schema(path: Path):
    """The Arrow schema of a shard (DatasetError naming it when it is not a Parquet file)."""
    try:
        return pq.read_schema(path)
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise _bad_shard(path, str(exc).splitlines()[0] if str(exc) else type(exc).__name__) from None


def read_shard(path: Path, columns: list[str] | None, required: tuple[str, ...]):
    schema = read_schema(path)
    missing = [c for c in (*required, *(columns or ())) if c not in schema.names]
    if missing:
        raise _bad_shard(path, f"it has no column {missing[0]!r}")
    try:
        return pq.read_table(path, columns=columns)
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise _bad_shard(path, str(exc).splitlines()[0] if str(exc) else type(exc).__name__) from None


def _concat(tables: list, folder: Path):
    try:
        return pa.concat_tables(tables, promote_options="default")
    except (pa.ArrowException, ValueError) as exc:
        raise DatasetError(f"the shards of {str(folder)!r} do not share one schema: {exc}") from None


def read_runs(folder: str | Path, columns: list[str] | None = None):
    """The runs table of a dataset (every committed shard, as a pyarrow Table), sorted by run_id.

    `columns` selects columns (every shard must have them). A dataset with no shard yet gives an
    empty table of the schema's columns. A dataset it cannot trust is refused in one line naming
    the shards: a run in two shards, a null run_id, a status that is not one of :data:`STATUSES`.
    """
    folder = Path(folder)
    read_manifest(folder)
    parts = shards(folder, RUNS_DIR)
    if not parts:
        names = columns or list(RUN_COLUMNS)
        return pa.table({c: pa.array([], type=_arrow_type(c)) for c in names})
    wanted = None if columns is None else list(dict.fromkeys([*_REQUIRED_RUN_COLUMNS, *columns]))
    tables = [read_shard(p, wanted, _REQUIRED_RUN_COLUMNS) for p in parts]
    _check_runs(tables, parts, folder)
    table = _concat(tables, folder).sort_by("run_id")
    return table if columns is None else table.select(list(columns))


class _RunCheck:
    """The checks of :func:`read_runs`, made one table (a shard or a row group) at a time: no null
    run id, no unknown status, no run in two places. Memory is one int8 per run id up to the
    largest, not a sort of every id; a duplicate (a damaged dataset) is then located exactly by
    :func:`_check_duplicates`, so the message names the same run and shards as a full sort."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.seen = np.zeros(0, dtype=np.int8)
        self.repeated = False
        self.parts: list[Path] = []

    def add(self, ids: np.ndarray, statuses, part: Path) -> None:
        """Check one table's run ids (int64, no nulls: see :meth:`check_nulls`) and its statuses
        (the distinct values, or None when checked already)."""
        if statuses is not None:
            _check_statuses(statuses, part)
        if not self.parts or self.parts[-1] != part:
            self.parts.append(part)
        if self.repeated or not ids.size:
            return
        lo, hi = int(ids.min()), int(ids.max())
        if lo < 0 or hi > 8 * (self.seen.size + ids.size) + (1 << 20):
            self.repeated = True  # sparse or negative ids: the exact sort decides
            return
        if hi >= self.seen.size:
            grown = np.zeros(max(hi + 1, 2 * self.seen.size), dtype=np.int8)
            grown[: self.seen.size] = self.seen
            self.seen = grown
        if self.seen[ids].any() or np.unique(ids).size != ids.size:
            self.repeated = True
            return
        self.seen[ids] = 1

    def finish(self) -> None:
        """Raise on a run in two places (found exactly, reading the run ids again)."""
        if self.repeated:
            _check_duplicates(self.parts, self.folder)


def _check_null_ids(ids, part: Path) -> None:
    if ids.null_count:
        raise DatasetError(f"run_id in {str(part)!r} must be an integer; got null (the dataset is damaged: "
                           "move that shard out of the folder, and resume to fly its runs again)")


def _check_statuses(statuses, part: Path) -> None:
    unknown = sorted(set(statuses) - set(STATUSES), key=str)
    if unknown:
        raise DatasetError(f"status in {str(part)!r} must be one of {', '.join(STATUSES)}; got {unknown[0]!r} "
                           "(the dataset is damaged: move that shard out of the folder)")


def _check_runs(tables: list, parts: list[Path], folder: Path) -> None:
    """Refuse runs a reader cannot count: null run ids, unknown statuses, a run in two shards."""
    check = _RunCheck(folder)
    for table, part in zip(tables, parts):
        _check_null_ids(table.column("run_id"), part)
        check.add(table.column("run_id").to_numpy(), table.column("status").unique().to_pylist(), part)
    check.finish()


def _check_duplicates(parts: list[Path], folder: Path) -> None:
    """The first run (smallest id) found in two places, named with its shards."""
    tables = [read_shard(p, ["run_id"], ("run_id",)) for p in parts]
    ids = np.concatenate([t.column("run_id").to_numpy() for t in tables])
    owner = np.repeat(np.arange(len(tables)), [t.num_rows for t in tables])
    order = np.argsort(ids, kind="stable")
    repeat = np.flatnonzero(np.diff(ids[order]) == 0)
    if repeat.size:
        i, j = order[repeat[0]], order[repeat[0] + 1]
        a, b = parts[owner[i]].name, parts[owner[j]].name
        where = f"twice in {a}" if a == b else f"in two shards, {a} and {b} (a copied shard?)"
        raise DatasetError(f"run {int(ids[i])} of {str(folder)!r} is {where}; the dataset is damaged: "
                           "move one of them out of the folder")


def _arrow_type(column: str):
    typ = RUN_COLUMNS.get(column, ("float64",))[0]
    return getattr(pa, typ)()


def read_trajectories(folder: str | Path, run_ids=None, columns: list[str] | None = None):
    """The trajectories of a dataset (all runs, or those of `run_ids`), sorted by run and time."""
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
    """Counts by status, done/total, throughput, sessions and completeness of a dataset folder.

    The counts are those of the committed shards (the manifest's are a cache, not read here)."""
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
    head = (manifest.get("config") or {}).get("campaign")
    name = manifest.get("name") or (head.get("name") if isinstance(head, dict) else None) or "?"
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
    """pandas DataFrame, one row per run: run_id, the factor columns, fpi_m [m], status (a
    categorical when read from a folder), and any other column asked for (``error`` among them;
    from a frame in memory, ``error`` is always there)."""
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

    Only the analysis's columns are read (run_id, the factors, fpi_m, status), row group by row
    group into preallocated arrays; `columns` adds others (``error`` among them) where the runs
    table has them. ``status`` is a categorical of :data:`STATUSES` (one byte a run, not a string).
    The checks of :func:`read_runs` (null ids, unknown statuses, a run in two shards) are made
    row group by row group. Raises `DatasetError` (one line) if the folder is not a dataset, or
    has no runs yet.
    """
    path = Path(path)
    manifest = read_manifest(path)
    parts = shards(path, RUNS_DIR)
    if not parts:
        raise dataset_error(f"dataset {str(path)!r}", f"a {RUNS_DIR}/ folder with part-*.parquet", "none")
    available = set(read_schema(parts[0]).names)
    wanted = [c for c in dict.fromkeys((*_ANALYSIS_COLUMNS, *columns)) if c in available]
    runs, counts = _read_columns(path, parts, wanted)
    return _build(path, reconciled(manifest, counts), runs, owned=True)


def _row_groups(part: Path, columns: list[str]):
    """The row groups of one shard, as pyarrow Tables of `columns` (one line naming a bad shard)."""
    schema = read_schema(part)
    missing = [c for c in ("run_id", "status", *columns) if c not in schema.names]
    if missing:
        raise _bad_shard(part, f"it has no column {missing[0]!r}")
    try:
        f = pq.ParquetFile(part)
        for i in range(f.metadata.num_row_groups):
            yield f.read_row_group(i, columns=columns)
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise _bad_shard(part, str(exc).splitlines()[0] if str(exc) else type(exc).__name__) from None


def row_groups(path: str | Path, columns) -> Iterator:
    """The runs of the dataset folder `path` as pyarrow Tables of `columns`, one per row group of
    each committed shard, in shard order (not sorted by run_id): for a reader that streams (a row
    group at a time in memory). The dataset's checks are :func:`load_dataset`'s, not made here."""
    for part in shards(path, RUNS_DIR):
        yield from _row_groups(part, list(columns))


def _rows_of(part: Path) -> int:
    try:
        return int(pq.ParquetFile(part).metadata.num_rows)
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise _bad_shard(part, str(exc).splitlines()[0] if str(exc) else type(exc).__name__) from None


def _read_columns(folder: Path, parts: list[Path], columns: list[str]):
    """The runs of `parts` as a pandas DataFrame of `columns`, sorted by run_id, and the counts by
    status: numeric columns read row group by row group into preallocated arrays, status as
    categorical codes, other string columns only where asked for."""
    n = sum(_rows_of(p) for p in parts)
    numeric = [c for c in columns if c == "run_id" or RUN_COLUMNS.get(c, ("",))[0] == "float64"]
    other = [c for c in columns if c != "status" and c not in numeric]
    arrays = {c: np.empty(n, dtype=np.int64 if c == "run_id" else np.float64) for c in numeric}
    codes = np.empty(n, dtype=np.int8)
    rest: dict[str, list] = {c: [] for c in other}
    check = _RunCheck(folder)
    value_set = pa.array(STATUSES)
    at = 0
    for part in parts:
        for table in _row_groups(part, list(dict.fromkeys(["run_id", "status", *numeric, *other]))):
            rows = table.num_rows
            ids = table.column("run_id")
            _check_null_ids(ids, part)
            code = pc.index_in(table.column("status"), value_set=value_set)
            if code.null_count:
                _check_statuses(table.column("status").unique().to_pylist(), part)
            check.add(ids.to_numpy(), None, part)
            codes[at : at + rows] = code.to_numpy(zero_copy_only=False)
            for c in numeric:
                arrays[c][at : at + rows] = table.column(c).to_numpy(zero_copy_only=False)
            for c in other:
                rest[c].append(table.column(c))
            at += rows
    check.finish()
    ids = arrays["run_id"]
    if ids.size > 1 and not (ids[1:] > ids[:-1]).all():
        order = np.argsort(ids, kind="stable")
        for c in arrays:
            arrays[c] = arrays[c][order]
        codes = codes[order]
    else:
        order = None
    frame = {}
    for c in columns:
        if c in arrays:
            frame[c] = arrays[c]
        elif c == "status":
            frame[c] = pd.Categorical.from_codes(codes, categories=list(STATUSES))
        else:
            values = pa.chunked_array(rest[c]).to_pandas() if rest[c] else pd.Series([], dtype=object)
            frame[c] = values.to_numpy()[order] if order is not None else values.to_numpy()
    runs = pd.DataFrame(frame, copy=False)
    counts = dict(zip(STATUSES, np.bincount(codes, minlength=len(STATUSES)).tolist()))
    return runs, counts


def reconciled(manifest: Mapping, statuses) -> dict:
    """The manifest with its counts (a cache the writer keeps) replaced by those of the runs on
    disk, given their `statuses` (one per run, or a mapping of status to count)."""
    counts = Counter(statuses)
    out = dict(manifest)
    out["runs_done"] = sum(counts.values())
    out["counts"] = {s: counts.get(s, 0) for s in STATUSES}
    total = manifest.get("runs_total")
    if total is not None:
        out["complete"] = out["runs_done"] == total
    return out


def _build(path: Path, manifest: Mapping, runs, *, owned: bool = False) -> Dataset:
    """The Dataset of a runs table. `owned`: `runs` comes from :func:`_read_columns` (sorted,
    float factors, a categorical status) and is used as it is, not copied."""
    missing = [c for c in ("fpi_m", "status") if c not in runs.columns]
    if missing:
        raise dataset_error(f"runs table of {str(path)!r}", "with columns fpi_m and status", f"missing {missing}")
    factors_present = [n for n in FACTOR_NAMES if n in runs.columns]
    if not factors_present:
        raise dataset_error(f"runs table of {str(path)!r}", "with factor columns", "none")
    if not owned:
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
        for name in factors_present:
            runs[name] = runs[name].astype(float)
    usable = (runs["status"] != STATUS_FAILED).to_numpy()
    varying = []
    for name in factors_present:
        values = runs[name].to_numpy()[usable]
        finite = values[np.isfinite(values)]
        if finite.size and np.ptp(finite) > 0:
            varying.append(name)
        else:
            log.info("factor %s is constant in %s; left out of the analysis", name, path)
    supports = factor_supports(manifest.get("config") or {})
    return Dataset(path, dict(manifest), runs, tuple(varying), supports)
