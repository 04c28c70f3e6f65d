"""The dataset on disk while it is written: manifest, Parquet shards, the lock, resume.

Layout and column names are :mod:`hfsim.schema`'s; reading is :mod:`hfsim.dataset`'s. How a
dataset is kept whole:

* **What shapes its flights is pinned.** The manifest holds the study's config and its hash, and
  the content hash of every input that shapes a flight (scenario, aircraft, XML systems, the
  stock airframe, pilot settings, hfsim and jsbsim versions: :func:`hfsim.flight.flight_inputs`).
  Opening a dataset whose config or inputs differ from the caller's is refused, naming what
  changed. A stored run whose factors or seed differ from the run asked for is refused too (the
  design changed).
* **Shards are atomic and small.** The writer buffers finished runs and writes them as a shard
  every :data:`FLUSH_INTERVAL_S` seconds (or :data:`SHARD_RUNS` runs), so a kill loses at most a
  few seconds of flights. Each shard is written under a dot-name (``.part-...tmp``, which
  readers ignore), fsynced and renamed into place, trajectories first and runs last: a runs
  shard on disk means its trajectories are there too. SIGINT and SIGTERM wait while a shard, the
  buffer it came from and the manifest change together.
* **Merges are journalled.** When a writer closes, the unmerged shards are merged; each merge
  is recorded in ``DIR/.merge-journal.json`` (``writing``, then ``committed`` once the merged
  shards are whole) before its sources are removed, and a start completes or undoes a merge
  from the journal alone. Datasets written before the journal are checked row by row before a
  merged shard's ``merged_from`` is trusted. Names read from disk pass
  :func:`hfsim.errors.check_file_name` before they become paths.
* **Resume.** Opening an existing dataset reads its runs; the caller flies only the others.
  Trajectory shards without their runs shard, stray temporary files of dead sessions and
  half-done merges are cleaned first, so every ``run_id`` is once in each table.
* **One writer.** ``DIR/.lock`` is held with ``fcntl.flock`` while a process writes; a second
  writer is refused. The kernel drops the lock when its holder dies, even by SIGKILL.
* **A failed write** (a full disk, a read-only file system, no permission) is one
  :class:`~hfsim.errors.DatasetError` that says what to do; what is on disk stays as it was,
  nothing is left that blocks a resume, and the same command resumes once the cause is fixed.
  A disk that fills in the final merge, when every run is written, is not a failure: the dataset
  stays complete and unmerged, and the next writing command merges it (``docs/operations.md``).
"""

from __future__ import annotations

import datetime as _dt
import fcntl
import functools
import json
import logging
import math
import os
import re
import signal
import socket
import threading
import time
import uuid
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from .. import package_versions
from ..dataset import (
    canonical_hash,
    config_identity,
    merged_from,
    read_manifest,
    read_schema,
    read_shard,
    shards,
)
from ..errors import ConfigError, DatasetError, HfsimError, Terminated, check_file_name, must_be
from ..factors import FACTOR_NAMES
from ..files import write_failed
from ..flight import flight_inputs
from ..scenario import load_scenario
from ..schema import (
    LOCK_NAME,
    MANIFEST_FORMAT,
    MANIFEST_FORMAT_VERSION,
    MANIFEST_NAME,
    MARGIN_COLUMNS,
    MERGED_FROM_KEY,
    MERGE_JOURNAL_KEY,
    MERGE_JOURNAL_NAME,
    RUNS_DIR,
    RUN_COLUMNS,
    SCHEMA_HASH_KEY,
    SCHEMA_IDENTITY_KEY,
    STATUSES,
    TRAJECTORIES_DIR,
    trajectory_columns,
)
from .worker import FlightSpec, RunOutcome, RunTask

EXTREME_COLUMNS = ("nz_min_g", "nz_max_g", *MARGIN_COLUMNS)
"""The run columns a writer keeps in memory beside (status, fpi_m): what a margin score needs."""


def _float_or_nan(value) -> float:
    return math.nan if value is None else float(value)

__all__ = [
    "FILE_OPS",
    "FLUSH_INTERVAL_S",
    "FileOps",
    "SHARD_RUNS",
    "DatasetLock",
    "DatasetSpec",
    "DatasetWriter",
    "run_schema",
    "trajectory_schema",
]

logger = logging.getLogger(__name__)

FLUSH_INTERVAL_S = 2.0
"""Buffered runs are written at least this often: a kill loses at most this much flying. [s]"""
SHARD_RUNS = 200
"""... or as soon as this many runs are buffered."""
MERGE_RUNS = 5000
"""When a session ends, its shards are merged into shards of at most this many runs."""

_MERGED_NAME = re.compile(r"-m\d{4}\.parquet$")
"""The name of a merged shard (``part-SESSION-m0001.parquet``)."""

_ARROW_TYPES = ("int64", "int32", "float64", "string", "bool")


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")



def _schema(columns: Mapping[str, str], config_hash: str, identity_hash: str | None = None):
    fields = [pa.field(name, getattr(pa, typ)()) for name, typ in columns.items()]
    metadata = {SCHEMA_HASH_KEY: config_hash.encode(), SCHEMA_IDENTITY_KEY: (identity_hash or config_hash).encode()}
    return pa.schema(fields, metadata=metadata)


def run_schema(config_hash: str, study_columns: Mapping[str, str] | None = None, identity_hash: str | None = None):
    """Arrow schema of ``runs/`` shards: the run columns, then the study's; the metadata carries
    the config hash of the session and the dataset's identity (default: the config hash)."""
    columns = {name: typ for name, (typ, _, _) in RUN_COLUMNS.items()}
    columns.update(study_columns or {})
    return _schema(columns, config_hash, identity_hash)


def trajectory_schema(config_hash: str, signals: tuple[str, ...] | None = None, identity_hash: str | None = None):
    """Arrow schema of ``trajectories/`` shards (run_id, time_s, reference and the signals)."""
    return _schema({name: typ for name, (typ, _, _) in trajectory_columns(signals).items()}, config_hash,
                   identity_hash)


# --- writing files -----------------------------------------------------------------------------------


class FileOps:
    """Every file-level operation of the writer, in one place: create, write, fsync, replace,
    unlink. The crash-point harness (tests/campaign/test_crash_points.py) subclasses it to stop
    the writer at each operation in turn, as a kill would, and checks that a resume gives the
    same dataset."""

    def create(self, path: Path) -> int:
        return os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)

    def write(self, fd: int, data) -> None:
        view = memoryview(data).cast("B")
        while view:
            view = view[os.write(fd, view):]

    def fsync(self, fd: int) -> None:
        os.fsync(fd)

    def replace(self, src: Path, dst: Path) -> None:
        os.replace(src, dst)

    def unlink(self, path: Path) -> None:
        path.unlink(missing_ok=True)


FILE_OPS = FileOps()


def _write_atomic(fs: FileOps, data, path: Path) -> None:
    """Write the bytes `data` to `path` through a dot-named temporary file, fsync and rename:
    a reader (or a resume after a kill) sees the old file or the new one, never half of one."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        fd = fs.create(tmp)
        try:
            fs.write(fd, data)
            fs.fsync(fd)
        finally:
            os.close(fd)
        fs.replace(tmp, path)
    except OSError as exc:
        try:
            fs.unlink(tmp)
        except OSError:
            pass
        raise write_failed(path, exc) from None


def _parquet_bytes(table, path: Path):
    sink = pa.BufferOutputStream()
    try:
        pq.write_table(table, sink)
    except pa.ArrowException as exc:
        raise write_failed(path, exc) from None
    return sink.getvalue()


def _json_bytes(data: object) -> bytes:
    return (json.dumps(data, indent=2) + "\n").encode()


class _DeferSignals:
    """Hold SIGINT and SIGTERM while the writer changes files and its record of them together
    (a shard renamed into place and the buffer it came from emptied; a merge and its journal),
    and deliver them when it is done: a Ctrl-C never leaves a shard written twice or a manifest
    that lags its shards. Only the main thread receives signals; elsewhere this does nothing."""

    _SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self._depth = 0
        self._saved: dict[int, object] = {}
        self._pending: list[int] = []

    def __enter__(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        if self._depth == 0:
            self._pending = []
            self._saved = {s: signal.getsignal(s) for s in self._SIGNALS}
            error = self._install(dict.fromkeys(self._SIGNALS, self._hold))
            if error is not None:  # a signal that came just before: handled as if we were not here
                self._install(self._saved)
                raise error
        self._depth += 1

    def _hold(self, signum, frame) -> None:
        self._pending.append(signum)

    @staticmethod
    def _install(handlers: dict) -> BaseException | None:
        """Install every handler, even where a pending signal's handler raises on the way
        (``signal.signal`` runs pending handlers first); return the first such exception."""
        error = None
        for s, handler in handlers.items():
            while True:
                try:
                    signal.signal(s, handler if handler is not None else signal.SIG_DFL)
                    break
                except BaseException as exc:  # noqa: BLE001 - KeyboardInterrupt or Terminated, raised after
                    error = error or exc
        return error

    def __exit__(self, *exc) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        self._depth -= 1
        if self._depth:
            return
        error = self._install(self._saved)
        pending, self._pending = self._pending, []
        if error is not None:
            raise error
        if pending:
            signal.raise_signal(pending[0])  # the caller's handler runs now, as if it came now


@functools.lru_cache(maxsize=1)
def _version_table() -> tuple:
    return tuple(package_versions("jsbsim", "numpy", "scipy", "pyarrow", python=True).items())


def _versions() -> dict[str, str]:
    """The versions a session runs (read once per process: they do not change while it runs)."""
    return dict(_version_table())


# --- what a dataset is tied to -----------------------------------------------------------------------


@dataclass(frozen=True)
class DatasetSpec:
    """What a dataset is tied to: its study, config, flight and inputs. Written to the manifest.

    Build it with :meth:`for_flight` (which computes the input hashes).
    """

    kind: str
    """The study that writes it: ``campaign``, ``tornado``, ``validation``, ``boundary``, ..."""
    name: str
    config: dict = field(hash=False)
    """The study's config as plain data (a campaign's TOML layout); resuming with another is refused."""
    flight: FlightSpec
    inputs: dict = field(hash=False)
    """name -> content hash (or value) of every input that shapes a flight."""
    runs_total: int | None = None
    """The number of runs when the design knows it (static designs); None for adaptive ones."""
    seed: int | None = None
    columns: dict = field(default_factory=dict, hash=False)
    """The study's own columns of the runs table: name -> arrow type (``int64``, ``float64``, ``string``)."""
    metrics: dict = field(default_factory=dict, hash=False)
    """The scenario's extra metric columns: name -> {worse, unit[, band]} (in the manifest when any)."""
    identity: str | None = None
    """The config's identity (:func:`hfsim.dataset.config_identity`: its hash without ``runs``)
    where a larger ``runs`` extends the dataset (a campaign of an mc or file design); None: the
    config hash, so any change of the config is refused."""
    extensible: bool = False
    """A resume with another ``runs`` (the same identity) extends the dataset; False refuses it
    in one line (lhs, sobol: their points depend on the number of runs)."""
    config_dir: str | None = None
    """The folder of the config file, which its relative paths are read from: in the manifest."""

    def __post_init__(self):
        for name, typ in self.columns.items():
            if name in RUN_COLUMNS:
                raise ValueError(f"study column {name!r} is a run column")
            if typ not in _ARROW_TYPES:
                raise ValueError(f"study column {name!r} has type {typ!r}; use one of {_ARROW_TYPES}")

    @classmethod
    def for_flight(cls, kind: str, name: str, config: Mapping, flight: FlightSpec, **kwargs) -> DatasetSpec:
        """The spec of a dataset of `flight`s, with the scenario's metric columns (``[metrics]``)."""
        metrics = flight_metrics(flight)
        if metrics:
            kwargs["columns"] = {**{m: "float64" for m in metrics}, **kwargs.get("columns", {})}
            kwargs["metrics"] = metrics
        return cls(kind, name, dict(config), flight, inputs_of(flight), **kwargs)

    @property
    def config_hash(self) -> str:
        return canonical_hash(self.config)

    @property
    def inputs_hash(self) -> str:
        return canonical_hash(self.inputs)

    @property
    def identity_hash(self) -> str:
        """What resuming compares and the shards carry: :attr:`identity`, else the config hash."""
        return self.identity or self.config_hash


def flight_metrics(flight: FlightSpec) -> dict[str, dict[str, object]]:
    """The extra per-run metrics of the flight's scenario: column -> {worse, unit[, band]}
    (none for a test's flyer)."""
    if flight.fake:
        return {}

    return load_scenario(flight.scenario).metric_columns()


def inputs_of(flight: FlightSpec) -> dict[str, str]:
    """The input hashes of a flight spec; a test flyer (``flyer``) is named instead of the
    JSBSim files it does not read."""
    if flight.fake:
        return {"flyer": flight.to_dict()["flyer"], "scenario": str(flight.scenario),
                "aircraft": str(flight.aircraft), "pilot settings": json.dumps(flight.pilot, sort_keys=True)}

    return flight_inputs(flight.scenario, flight.aircraft, flight.pilot)


def _flatten(data: object, prefix: str) -> dict[str, object]:
    """``{"campaign": {"runs": 5}}`` -> ``{"campaign.runs": 5}`` (the error template's names)."""
    if not isinstance(data, dict):
        return {prefix: data}
    out: dict[str, object] = {}
    for key, value in data.items():
        name = prefix if key == prefix else f"{prefix}.{key}"
        out.update(_flatten(value, name))
    return out


def _difference(old: Mapping, new: Mapping, prefix: str) -> str:
    a, b = _flatten(dict(old), prefix), _flatten(dict(new), prefix)
    keys = sorted(k for k in a.keys() | b.keys() if a.get(k) != b.get(k))
    parts = [f"{k} is {a.get(k)!r} there, {b.get(k)!r} here" for k in keys[:3]]
    if len(keys) > 3:
        parts.append(f"and {len(keys) - 3} more")
    return "; ".join(parts) or "the hash differs"


def _short(value: object) -> str:
    text = str(value)
    return text[:12] + "..." if len(text) == 64 else text


class DatasetLock:
    """An exclusive, non-blocking ``flock`` on ``DIR/.lock`` (dropped by the kernel on death)."""

    def __init__(self, folder: Path) -> None:
        self.path = Path(folder) / LOCK_NAME
        self._fd: int | None = None

    def acquire(self) -> None:
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise write_failed(self.path, exc) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 200, 0).decode(errors="replace").strip() or "another process"
            os.close(fd)
            raise DatasetError(
                f"{str(self.path.parent)!r} is being written by another process ({holder}); "
                "wait for it to finish or use another --out"
            ) from None
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()} since {_now()}".encode(), 0)
        except OSError:  # a full disk: the lock itself holds, the note is a courtesy
            pass
        self._fd = fd

    def release(self) -> None:
        if self._fd is not None:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None


# --- the writer --------------------------------------------------------------------------------------


class DatasetWriter:
    """Writes one dataset: lock, manifest, resume state and buffered shards.

    Use as a context manager; on exit (normal, error, Ctrl-C or SIGTERM) it writes what it
    holds, merges the unmerged shards, updates the manifest and releases the lock. While open it
    knows every run on disk (:attr:`done_ids`, :meth:`result`), so a study can fly batch after
    batch into it. `fs` is where its file operations go (:class:`FileOps`; tests inject crashes).
    """

    def __init__(
        self,
        folder: str | Path,
        spec: DatasetSpec,
        *,
        shard_runs: int = SHARD_RUNS,
        flush_interval_s: float = FLUSH_INTERVAL_S,
        merge: bool = True,
        fs: FileOps | None = None,
    ) -> None:
        self.folder = Path(folder)
        self.spec = spec
        self.config_hash = spec.config_hash
        self.shard_runs = shard_runs
        self.flush_interval_s = flush_interval_s
        self.merge = merge
        """Merge the unmerged shards when the writer closes (tests switch it off to see the shards)."""
        self.done_ids: set[int] = set()
        self.counts: Counter[str] = Counter()
        self._on_disk: Counter[str] = Counter()  # the statuses of the runs in shards on disk
        self._fs = fs or FILE_OPS
        self._defer = _DeferSignals()
        self._known: dict[int, tuple] = {}  # run_id -> (factors, seed entropy, spawn key)
        self._results: dict[int, tuple[str, float]] = {}  # run_id -> (status, fpi_m)
        self._extremes: dict[int, tuple[float, ...]] = {}  # run_id -> its EXTREME_COLUMNS (NaN if absent)
        self._lock = DatasetLock(self.folder)
        self._rows: list[dict] = []
        self._trajectories: list[tuple[int, dict[str, np.ndarray]]] = []
        self._session_id = f"{time.strftime('%Y%m%dT%H%M%S')}-{uuid.uuid4().hex[:6]}"
        self._seq = 0
        self._unmerged: list[tuple[str, int]] = []  # shards not merged yet (any session's): (name, runs)
        self._last_flush = time.monotonic()
        self._manifest: dict = {}
        self._session: dict | None = None
        self._session_start = 0.0
        self._marked_complete = False
        self._resized: tuple | None = None  # (runs before, runs now) of a resized campaign

    # -- opening ----------------------------------------------------------------------------

    def __enter__(self) -> DatasetWriter:
        self.open()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            ended = "ok"
        elif issubclass(exc_type, Terminated):
            ended = "terminated"
        elif issubclass(exc_type, KeyboardInterrupt):
            ended = "interrupted"
        else:
            ended = "error"
        self.close(ended)

    def open(self) -> None:
        if self.folder.exists() and not self.folder.is_dir():
            raise DatasetError(f"{str(self.folder)!r} exists and is not a folder; use another --out")
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise write_failed(self.folder, exc) from None
        self._lock.acquire()
        try:
            with self._defer:
                self._clean_temporaries()
                self._check_folder()
                for sub in (RUNS_DIR, TRAJECTORIES_DIR):
                    try:
                        (self.folder / sub).mkdir(exist_ok=True)
                    except OSError as exc:
                        raise write_failed(self.folder / sub, exc) from None
                self._recover_merge()
                self._clean_shards()
                self._read_done()
                self._check_resized()
                self._manifest[MERGE_JOURNAL_KEY] = 1
                self._write_manifest()
        except BaseException:
            self._lock.release()
            raise

    def _unlink(self, path: Path) -> None:
        try:
            self._fs.unlink(path)
        except OSError as exc:
            raise write_failed(path, exc) from None

    def _clean_temporaries(self) -> None:
        """Remove the temporary files that dead sessions left (we hold the lock: none is live)."""
        for where in (self.folder, self.folder / RUNS_DIR, self.folder / TRAJECTORIES_DIR):
            if where.is_dir():
                for tmp in sorted(where.glob(".*.tmp")):
                    try:
                        self._fs.unlink(tmp)
                    except OSError:
                        pass

    def _new_manifest(self) -> dict:
        spec = self.spec
        return {
            "format": MANIFEST_FORMAT,
            "format_version": MANIFEST_FORMAT_VERSION,
            "kind": spec.kind,
            "name": spec.name,
            "config": spec.config,
            "config_hash": self.config_hash,
            "identity_hash": spec.identity_hash,
            **({"config_dir": spec.config_dir} if spec.config_dir is not None else {}),
            "flight": spec.flight.to_dict(),
            "inputs": spec.inputs,
            "inputs_hash": spec.inputs_hash,
            "seed": spec.seed,
            "runs_total": spec.runs_total,
            "columns": spec.columns,
            **({"metrics": spec.metrics} if spec.metrics else {}),
            "started_at": _now(),
            "ended_at": None,
            "complete": False,
            "runs_done": 0,
            "counts": dict.fromkeys(STATUSES, 0),
            "sessions": [],
            MERGE_JOURNAL_KEY: 1,
        }

    def _check_folder(self) -> None:
        if not (self.folder / MANIFEST_NAME).exists():
            ours = {LOCK_NAME, RUNS_DIR, TRAJECTORIES_DIR}
            others = [p.name for p in self.folder.iterdir() if p.name not in ours]
            if others or shards(self.folder, RUNS_DIR):
                raise DatasetError(
                    f"{str(self.folder)!r} is not empty and is not an hfsim dataset; use another --out"
                )
            self._manifest = self._new_manifest()
            return
        manifest = read_manifest(self.folder)
        where = str(self.folder)
        if manifest.get("format_version") != MANIFEST_FORMAT_VERSION:
            raise DatasetError(
                f"{where!r} was written by an older hfsim (dataset format {manifest.get('format_version')}); "
                "it can be read, not resumed: use another --out"
            )
        if manifest.get("kind") != self.spec.kind:
            raise ConfigError(f"{where!r} holds a {manifest.get('kind')} dataset, not a {self.spec.kind}; use another --out")
        if manifest.get("config_hash") != self.config_hash and self._same_identity(manifest):
            self._resize(manifest)
        elif manifest.get("config_hash") != self.config_hash:
            raise ConfigError(
                f"{where!r} holds a {self.spec.kind} with another config "
                f"({_difference(manifest.get('config', {}), self.spec.config, self.spec.kind)}); "
                "use another --out, or the dataset's own config to resume it"
            )
        if manifest.get("inputs_hash") != self.spec.inputs_hash:
            old, new = manifest.get("inputs", {}), self.spec.inputs
            changed = [k for k in sorted(old.keys() | new.keys()) if old.get(k) != new.get(k)]
            what = "; ".join(f"{k} was {_short(old.get(k, 'absent'))}, is {_short(new.get(k, 'absent'))}"
                             for k in changed[:3])
            raise ConfigError(
                f"{where!r} was flown with other inputs than these ({what}); its runs would not be "
                "comparable: restore the inputs to resume it, or use another --out"
            )
        if self.spec.config_dir is not None:  # a moved study folder: its config is read from here now
            manifest["config_dir"] = self.spec.config_dir
        manifest["flight"] = self.spec.flight.to_dict()
        self._manifest = manifest

    def _same_identity(self, manifest: Mapping) -> bool:
        """True where the dataset's config and this one differ in ``runs`` only (their identity).
        A manifest written before identities is given the identity of its config."""
        if self.spec.identity is None:
            return False
        stored = manifest.get("identity_hash") or config_identity(manifest.get("config", {}))
        return stored == self.spec.identity

    def _resize(self, manifest: dict) -> None:
        """Take the new number of runs (an extension, or fewer runs that the dataset does not
        exceed: checked once the runs on disk are read); refused where the design depends on it."""
        where = str(self.folder)
        old = (manifest.get("config", {}).get("campaign") or {}).get("runs", manifest.get("runs_total"))
        new = self.spec.runs_total
        if not self.spec.extensible:
            design = (self.spec.config.get("campaign") or {}).get("design", self.spec.kind)
            raise ConfigError(
                f"{where!r} holds {old} runs of an {design} design, which cannot be extended to {new}: its points "
                "depend on the number of runs (the first runs would not be the same); use another --out")
        logger.info("%s: runs %s -> %s (same config otherwise)", where, old, new)
        manifest.update(config=self.spec.config, config_hash=self.config_hash, identity_hash=self.spec.identity,
                        runs_total=new, ended_at=None)
        self._resized = (old, new)

    # -- merges: the journal, and datasets written before it -----------------------------------

    def _journal_path(self) -> Path:
        return self.folder / MERGE_JOURNAL_NAME

    def _write_journal(self, state: str, merged: str, sources: list[str]) -> None:
        data = {"state": state, "merged": merged, "sources": sources}
        _write_atomic(self._fs, _json_bytes(data), self._journal_path())

    def _read_journal(self) -> tuple[str, str, list[str]] | None:
        path = self._journal_path()
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None
        except (OSError, ValueError, RecursionError) as exc:
            raise DatasetError(f"{str(path)!r} cannot be read ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__}); "
                               "the dataset is damaged: move the file out of the folder to resume") from None
        field_name = f"merge journal {str(path)!r}"
        if not isinstance(data, dict) or data.get("state") not in ("writing", "committed"):
            raise DatasetError(str(must_be(f"{field_name} state", "'writing' or 'committed'",
                                           data.get("state") if isinstance(data, dict) else data)))
        sources = data.get("sources")
        if not isinstance(sources, list):
            raise DatasetError(str(must_be(f"{field_name} sources", "a list of shard names", sources)))
        names = [self._shard_name(f"{field_name} sources", n) for n in sources]
        return data["state"], self._shard_name(f"{field_name} merged", data.get("merged")), names

    def _shard_name(self, field_name: str, name: object) -> str:
        try:
            return check_file_name(field_name, name, self.folder / RUNS_DIR)
        except HfsimError as exc:
            raise DatasetError(f"{exc}; the dataset is damaged or not from hfsim: nothing was removed") from None

    def _recover_merge(self) -> None:
        """Complete (committed) or undo (writing) the merge a kill cut short, from its journal alone."""
        journal = self._read_journal()
        if journal is None:
            return
        state, merged, sources = journal
        if state == "committed":  # both merged shards are whole: the sources go
            logger.info("completing the merge into %s", merged)
            doomed = [(sub, n) for sub in (RUNS_DIR, TRAJECTORIES_DIR) for n in sources]
        else:  # the merged shards may be half there: they go, the sources stay
            logger.info("undoing the merge into %s", merged)
            doomed = [(sub, merged) for sub in (RUNS_DIR, TRAJECTORIES_DIR)]
        for sub, name in doomed:
            self._unlink(self.folder / sub / name)
        self._unlink(self._journal_path())

    def _clean_shards(self) -> None:
        """Check every shard's ``merged_from``; in datasets written before the journal, finish or
        drop a merge cut short; drop trajectory shards whose runs shard never landed."""
        legacy = MERGE_JOURNAL_KEY not in self._manifest
        runs = {p.name for p in shards(self.folder, RUNS_DIR)}
        for shard in shards(self.folder, TRAJECTORIES_DIR):
            names = merged_from(shard)  # checked (one line if not a list of names) even if unused
            if shard.name not in runs:
                logger.info("removing orphan trajectory shard %s", shard)
                self._unlink(shard)
        for shard in shards(self.folder, RUNS_DIR):
            names = merged_from(shard)
            if not legacy or not names:
                continue
            present = [n for n in names if n != shard.name and any(
                (self.folder / sub / n).exists() for sub in (RUNS_DIR, TRAJECTORIES_DIR))]
            if not present:
                continue
            if self._merged_holds(shard.name, present):
                logger.info("removing %s, merged into %s", present, shard.name)
                doomed = [(sub, n) for sub in (RUNS_DIR, TRAJECTORIES_DIR) for n in present]
            else:
                logger.warning("%s does not hold the rows of the shards it names; keeping those", shard)
                doomed = [(sub, shard.name) for sub in (RUNS_DIR, TRAJECTORIES_DIR)]
            for sub, name in doomed:
                self._unlink(self.folder / sub / name)

    def _merged_holds(self, merged: str, sources: list[str]) -> bool:
        """True where every row of `sources` (runs and trajectories) is in the merged shard."""
        for sub, keys in ((RUNS_DIR, ["run_id"]), (TRAJECTORIES_DIR, ["run_id", "time_s"])):
            paths = [self.folder / sub / n for n in sources if (self.folder / sub / n).exists()]
            if not paths:
                continue
            if not (self.folder / sub / merged).exists():
                return False
            theirs = [read_shard(p, None, ("run_id",)).to_pandas() for p in paths]
            mine = read_shard(self.folder / sub / merged, None, ("run_id",)).to_pandas()

            theirs = pd.concat(theirs, ignore_index=True)
            if list(theirs.columns) != list(mine.columns):
                return False
            mine = mine[mine["run_id"].isin(set(theirs["run_id"]))]
            theirs = theirs.sort_values(keys, kind="stable", ignore_index=True)
            mine = mine.sort_values(keys, kind="stable", ignore_index=True)
            if not mine.equals(theirs):
                return False
        return True

    def _read_done(self) -> None:
        columns = ["run_id", "status", "fpi_m", "seed_entropy", "seed_spawn_key", *FACTOR_NAMES]
        for shard in shards(self.folder, RUNS_DIR):
            names = read_schema(shard).names  # a shard flown before the margin columns lacks them
            table = read_shard(shard, columns + [c for c in EXTREME_COLUMNS if c in names], ("run_id",))
            data = table.to_pydict()
            for i, run_id in enumerate(data["run_id"]):
                status = data["status"][i]
                if run_id is None or status not in STATUSES:
                    what = ("run_id", "an integer", "null") if run_id is None else (
                        "status", "one of " + ", ".join(STATUSES), repr(status))
                    raise DatasetError(f"{what[0]} in {str(shard)!r} must be {what[1]}; got {what[2]} (the dataset "
                                       "is damaged: move that shard out of the folder and resume)")
                if run_id in self.done_ids:
                    raise DatasetError(
                        f"run {run_id} is in {str(self.folder)!r} twice; the dataset is damaged "
                        f"(one copy is in {shard.name}: move that shard out of the folder and resume)"
                    )
                self.done_ids.add(run_id)
                self.counts[status] += 1
                self._on_disk[status] += 1
                fpi = data["fpi_m"][i]
                self._results[run_id] = (status, np.nan if fpi is None else float(fpi))
                self._extremes[run_id] = tuple(_float_or_nan(data[c][i] if c in data else None)
                                               for c in EXTREME_COLUMNS)
                self._known[run_id] = (tuple(data[n][i] for n in FACTOR_NAMES), str(data["seed_entropy"][i]),
                                       data["seed_spawn_key"][i])
            if not _MERGED_NAME.search(shard.name):
                self._unmerged.append((shard.name, table.num_rows))

    def _check_resized(self) -> None:
        """Fewer runs than the dataset holds are refused (its runs beyond them would be orphans)."""
        total = self.spec.runs_total
        if self._resized is None or total is None or not self.done_ids or max(self.done_ids) < total:
            return
        raise ConfigError(
            f"{self.spec.kind}.runs must be >= {max(self.done_ids) + 1}, the runs {str(self.folder)!r} holds "
            f"already; got {total}")

    # -- what is known ----------------------------------------------------------------------

    def check_tasks(self, tasks: list[RunTask]) -> None:
        """Refuse tasks whose run is on disk with other factor values or another seed."""
        seen: set[int] = set()
        for task in tasks:
            if task.run_id in seen:
                raise ValueError(f"run {task.run_id} is asked for twice in one batch")
            seen.add(task.run_id)
            known = self._known.get(task.run_id)
            if known is None:
                continue
            mine = (tuple(float(v) for v in task.factors), str(task.seed_entropy), int(task.spawn_key[-1]))
            if known != mine:
                raise DatasetError(
                    f"run {task.run_id} of {str(self.folder)!r} was flown with other factor values or "
                    "another seed than this study asks for (its design changed); use another --out"
                )

    def result(self, run_id: int) -> tuple[str, float]:
        """(status, fpi_m) of a run that is written or buffered."""
        return self._results[run_id]

    def extremes(self, run_id: int) -> tuple[float, ...]:
        """The :data:`EXTREME_COLUMNS` of a run that is written or buffered (NaN where absent)."""
        return self._extremes[run_id]

    # -- a session --------------------------------------------------------------------------

    def begin_session(self, executor: dict[str, object]) -> None:
        """Record a session (the executor it flies on and the versions it runs); once per writer."""
        if self._session is not None:
            return
        with self._defer:
            self._session_start = time.monotonic()
            self._session = {
                "id": self._session_id,
                **executor,
                "host": socket.gethostname(),
                "pid": os.getpid(),
                "started_at": _now(),
                "ended_at": None,
                "ended": "running",
                "runs_flown": 0,
                "wall_time_s": 0.0,
                "versions": _versions(),
            }
            self._manifest["sessions"].append(self._session)
            self._write_manifest()

    def add(self, outcome: RunOutcome) -> None:
        """Buffer one outcome; write a shard when the buffer is full or old."""
        run_id = outcome.run_id
        if run_id in self.done_ids:  # cannot happen with one writer; never write a run twice
            logger.warning("run %d was already written; ignoring the second outcome", run_id)
            return
        with self._defer:  # what is known and what is buffered change together
            self.done_ids.add(run_id)
            self.counts[outcome.status] += 1
            row = outcome.row
            fpi = row.get("fpi_m")
            self._results[run_id] = (outcome.status, np.nan if fpi is None else float(fpi))
            self._extremes[run_id] = tuple(_float_or_nan(row.get(c)) for c in EXTREME_COLUMNS)
            self._known[run_id] = (tuple(float(row[n]) for n in FACTOR_NAMES), str(row["seed_entropy"]),
                                   int(row["seed_spawn_key"]))
            self._rows.append(row)
            if outcome.trajectory is not None and self.spec.flight.trajectories:
                self._trajectories.append((run_id, outcome.trajectory))
            if self._session is not None:
                self._session["runs_flown"] += 1
            if len(self._rows) >= self.shard_runs or time.monotonic() - self._last_flush >= self.flush_interval_s:
                self.flush()

    def flush(self) -> None:
        """Write the buffered runs as one shard (trajectories first, runs last) and the manifest.

        Signals wait until the shard, the emptied buffer and the manifest agree."""
        with self._defer:
            self._last_flush = time.monotonic()
            if not self._rows:
                return
            self._seq += 1
            name = f"part-{self._session_id}-{self._seq:05d}.parquet"
            rows = sorted(self._rows, key=lambda r: r["run_id"])
            try:
                if self._trajectories:
                    path = self.folder / TRAJECTORIES_DIR / name
                    _write_atomic(self._fs, _parquet_bytes(self._trajectory_table(), path), path)
                schema = run_schema(self.config_hash, self.spec.columns, self.spec.identity_hash)
                path = self.folder / RUNS_DIR / name
                _write_atomic(self._fs, _parquet_bytes(pa.Table.from_pylist(rows, schema=schema), path), path)
            except DatasetError:
                try:
                    self._fs.unlink(self.folder / TRAJECTORIES_DIR / name)  # no orphan
                except OSError:
                    pass  # the next start removes it
                raise
            self._unmerged.append((name, len(rows)))
            self._on_disk.update(str(r["status"]) for r in rows)
            self._rows, self._trajectories = [], []
            self._write_manifest()

    def _trajectory_table(self):
        parts = sorted(self._trajectories, key=lambda item: item[0])
        n = [len(traj["time_s"]) for _, traj in parts]
        schema = trajectory_schema(self.config_hash, self.spec.flight.signals, self.spec.identity_hash)
        columns = {"run_id": np.repeat(np.array([rid for rid, _ in parts], dtype=np.int64), n)}
        for name in schema.names:
            if name != "run_id":
                columns[name] = np.concatenate([np.asarray(t[name], dtype=float) for _, t in parts])
        return pa.Table.from_pydict(columns, schema=schema)

    def _merge_shards(self) -> None:
        """Merge the unmerged shards (this session's, and any a killed or full-disk session left)
        into shards of up to MERGE_RUNS runs each, one journalled merge at a time:

        1. the journal says ``writing`` (merged shard M, its sources);
        2. M is written, trajectories first, then runs;
        3. the journal says ``committed``;
        4. the sources are removed, then the journal.

        A kill before 3 leaves the sources and a journal that undoes M; after it, a journal that
        completes the merge. Readers never see a run twice: see ``_recover_merge``.
        """
        groups, group, size = [], [], 0
        for name, n in sorted(self._unmerged):
            if group and size + n > MERGE_RUNS:
                groups.append(group)
                group, size = [], 0
            group.append(name)
            size += n
        if group:
            groups.append(group)
        for k, names in enumerate(groups, start=1):
            if len(names) < 2:
                continue
            merged = f"part-{self._session_id}-m{k:04d}.parquet"
            with self._defer:
                self._write_journal("writing", merged, names)
                try:
                    for sub in (TRAJECTORIES_DIR, RUNS_DIR):  # trajectories first, as for every shard
                        paths = [self.folder / sub / n for n in names if (self.folder / sub / n).exists()]
                        if not paths:
                            continue
                        table = pa.concat_tables([pq.read_table(p) for p in paths])
                        meta = dict(table.schema.metadata or {})
                        meta[MERGED_FROM_KEY] = json.dumps(names).encode()
                        path = self.folder / sub / merged
                        _write_atomic(self._fs, _parquet_bytes(table.replace_schema_metadata(meta), path), path)
                    self._write_journal("committed", merged, names)
                except DatasetError:
                    self._undo(merged)
                    raise
                for sub in (RUNS_DIR, TRAJECTORIES_DIR):
                    for n in names:
                        self._unlink(self.folder / sub / n)
                self._unlink(self._journal_path())
                done = set(names)
                self._unmerged = [(n, r) for n, r in self._unmerged if n not in done]

    def _undo(self, merged: str) -> None:
        """Remove a merge's half-written shards and its journal (a disk that filled); what cannot
        be removed now, the journal has the next start remove."""
        try:
            for sub in (RUNS_DIR, TRAJECTORIES_DIR):
                self._fs.unlink(self.folder / sub / merged)
            self._fs.unlink(self._journal_path())
        except OSError:
            pass

    def _write_manifest(self) -> None:
        m = self._manifest
        m["runs_done"] = sum(self._on_disk.values())  # a cache: readers count the shards
        m["counts"] = {s: self._on_disk.get(s, 0) for s in STATUSES}
        m["complete"] = self.complete
        if self._marked_complete:
            m["runs_total"] = len(self.done_ids)
        if self._session is not None:
            self._session["wall_time_s"] = round(time.monotonic() - self._session_start, 3)
        _write_atomic(self._fs, _json_bytes(m), self.folder / MANIFEST_NAME)

    @property
    def complete(self) -> bool:
        """Every run of a static design is written, or an adaptive study said it is done."""
        total = self.spec.runs_total
        return self._marked_complete or (total is not None and len(self.done_ids) >= total)

    def mark_complete(self) -> None:
        """An adaptive study says it is done (its design proposes no more runs)."""
        self._marked_complete = True

    def close(self, ended: str = "ok") -> None:
        with self._defer:
            try:
                self._close(ended)
            finally:
                self._lock.release()

    def _close(self, ended: str) -> None:
        if not self._manifest:
            return
        try:
            self.flush()
        except DatasetError:
            if ended == "ok":
                raise
            # The error that stops the campaign is already reported (usually this same write
            # error); a second line would break the one-line error contract.
            logger.info("could not write the last runs while stopping (%s)", ended)
            return
        merge_error = None
        if ended == "ok" and self.merge:
            try:
                self._merge_shards()
            except DatasetError as exc:  # every run is on disk: only the layout waits
                merge_error = exc
        if self._session is not None:
            self._session["ended"] = ended
            self._session["ended_at"] = _now()
        if self.complete:
            self._manifest["ended_at"] = self._manifest.get("ended_at") or _now()
        try:
            self._write_manifest()
        except DatasetError:
            if ended == "ok" and merge_error is None:
                raise
        if merge_error is not None:
            logger.warning("%s; every run is on disk and the dataset is usable; its shards are merged at "
                           "the next writing command on it", str(merge_error).split("; what was written")[0])
