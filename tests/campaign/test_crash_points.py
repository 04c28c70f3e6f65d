"""Crash-point harness: the writer is stopped at each of its file operations in turn, and a resume
must give the dataset an uninterrupted session gives.

The model is SQLite's crash tests and ALICE (application-level crash consistency): a *process*
crash, not a power loss (the page cache is not simulated). Every file operation of
:class:`hfsim.campaign.store.DatasetWriter` goes through a :class:`~hfsim.campaign.store.FileOps`;
:class:`CrashingOps` counts them (create, write, fsync, replace, unlink) and, at operation k,
stops: a ``write`` writes half its bytes first (a torn write), any other operation is not done.
From then on every operation raises again, so nothing the dying writer does reaches the disk (its
``close`` included): as after a SIGKILL at that point. Then a normal session resumes, and:

* the dataset has exactly N rows, no run id twice (read from every shard file, not through
  hfsim's reader, which would refuse a duplicate anyway);
* every run and trajectory column equals an uninterrupted session's, sorted by run id, except
  ``wall_time_s`` and ``attempt`` (the shard layout and the manifest's sessions may differ).

Three sweeps: every operation of a 40-run session with its merge; every operation of a session
that resumes a dataset killed half-way and merges it; every operation of a start that recovers a
merge cut short by a kill (both states of the journal). In CI the flight is a fake named in
``FlightSpec.flyer`` by import path; the ``slow`` variant sweeps with real JSBSim flights (each
flown once and remembered, so that a point costs file operations, not flights).
"""

from __future__ import annotations

import dataclasses
import functools
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from hfsim.campaign import DatasetWriter, InlineExecutor, fly_tasks
from hfsim.campaign.config import load_campaign
from hfsim.campaign.run import campaign_spec, campaign_tasks
from hfsim.campaign.store import FILE_OPS, FileOps
from hfsim.campaign.worker import jsbsim_flyer
from hfsim.dataset import dataset_status, read_runs

FAKE = "campaign.fakes:fake_flyer"
RUNS = 40
SHARD_RUNS = 20
IGNORED = ["wall_time_s", "attempt"]


class Crash(BaseException):
    """The process died here (a BaseException: no ``except Exception`` or ``OSError`` takes it)."""


class CrashingOps(FileOps):
    """FileOps that stop at operation `at` (1-based; None: never) and are dead after it."""

    def __init__(self, at: int | None = None) -> None:
        self.at = at
        self.ops: list[tuple[str, str]] = []
        self.dead = False
        self._files: dict[int, str] = {}

    def _op(self, kind: str, what: object) -> bool:
        """Count one operation; True where it is the one to crash at."""
        if self.dead:
            raise Crash()
        self.ops.append((kind, self._files.get(what, "") if isinstance(what, int) else _name(what)))
        if len(self.ops) == self.at:
            self.dead = True
            return True
        return False

    def create(self, path):
        if self._op("create", path):
            raise Crash()
        fd = super().create(path)
        self._files[fd] = _name(path)
        return fd

    def write(self, fd, data):
        if self._op("write", fd):
            view = memoryview(data).cast("B")
            super().write(fd, view[: len(view) // 2])  # a torn write
            raise Crash()
        super().write(fd, data)

    def fsync(self, fd):
        if self._op("fsync", fd):
            raise Crash()
        # not flushed to the device: a process crash keeps the page cache (the model here), and
        # a sweep of hundreds of sessions would wait for the disk

    def replace(self, src, dst):
        if self._op("replace", dst):
            raise Crash()
        super().replace(src, dst)

    def unlink(self, path):
        if self._op("unlink", path):
            raise Crash()
        super().unlink(path)


def _name(path) -> str:
    """A file's name as the same operation of another session names it (``runs/part-S-00001...``)."""
    path = Path(path)
    name = re.sub(r"part-\d{8}T\d{6}-[0-9a-f]{6}", "part-S", path.name)
    name = re.sub(r"[.]\d+[.]tmp$", ".tmp", name)
    where = path.parent.name if path.parent.name in ("runs", "trajectories") else "DIR"
    return f"{where}/{name}"


# --- the campaign ------------------------------------------------------------------------------


def _config(runs: int):
    return load_campaign("paper").replace(name="crash", runs=runs, seed=7)


def _flight_named(flyer: str):
    """A campaign spec and tasks whose flight is `flyer` (import path), as FlightSpec.flyer."""

    return functools.partial(_built, flyer)


@functools.lru_cache(maxsize=None)
def _built(flyer: str, runs: int):
    config = _config(runs)
    spec = campaign_spec(config)
    spec = dataclasses.replace(spec, flight=dataclasses.replace(spec.flight, flyer=flyer))
    spec = dataclasses.replace(spec, inputs={**spec.inputs, "flyer": flyer})
    return spec, [dataclasses.replace(t, spec=spec.flight) for t in campaign_tasks(config)]


def _session(folder: Path, build, runs: int, fs: FileOps, upto: int | None = None) -> None:
    """One session: open (or resume) `folder`, fly the missing runs of the first `upto`, merge, close."""
    spec, tasks = build(runs)
    with DatasetWriter(folder, spec, shard_runs=SHARD_RUNS, flush_interval_s=1e9, fs=fs) as store:
        fly_tasks(tasks[:upto], store, InlineExecutor())


def _crash(folder: Path, build, runs: int, at: int | None, **kwargs) -> CrashingOps:
    ops = CrashingOps(at)
    try:
        _session(folder, build, runs, ops, **kwargs)
    except Crash:
        pass
    return ops


def _every_shard(folder: Path, sub: str) -> pd.DataFrame:
    """Every shard file of folder/sub, read without hfsim's reader."""
    files = sorted((folder / sub).glob("part-*.parquet"))
    return pa.concat_tables([pq.read_table(f) for f in files]).to_pandas() if files else pd.DataFrame()


def _state(folder: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    runs = _every_shard(folder, "runs").drop(columns=IGNORED).sort_values("run_id", ignore_index=True)
    traj = _every_shard(folder, "trajectories").sort_values(["run_id", "time_s"], ignore_index=True)
    return runs, traj


def _check(folder: Path, reference, runs: int, point: str) -> None:
    got_runs, got_traj = _state(folder)
    assert got_runs.run_id.tolist() == list(range(runs)), point  # exactly N, none twice
    pd.testing.assert_frame_equal(got_runs, reference[0], obj=f"runs after a crash at {point}")
    pd.testing.assert_frame_equal(got_traj, reference[1], obj=f"trajectories after a crash at {point}")
    status = dataset_status(folder)
    assert status["runs_done"] == runs and status["complete"], point
    assert not (folder / ".merge-journal.json").exists(), point


def _sweep(tmp_path: Path, build, runs: int, base: Path | None, reference, **kwargs) -> int:
    """Crash at each operation of a session on a copy of `base` (None: a new folder), resume,
    check. Returns the number of crash points."""
    count = CrashingOps(None)
    probe = tmp_path / "probe"
    if base is not None:
        shutil.copytree(base, probe)
    _session(probe, build, runs, count, **kwargs)
    shutil.rmtree(probe)
    kinds = {kind for kind, _ in count.ops}
    assert kinds >= {"create", "write", "fsync", "replace"}, kinds
    for k in range(1, len(count.ops) + 1):
        folder = tmp_path / f"at-{k}"
        if base is not None:
            shutil.copytree(base, folder)
        ops = _crash(folder, build, runs, k, **kwargs)
        assert ops.dead and ops.ops == count.ops[:k]  # the same operations, up to the crash
        _session(folder, build, runs, FILE_OPS)  # resume
        _check(folder, reference, runs, f"operation {k} {count.ops[k - 1]}")
        shutil.rmtree(folder)
    return len(count.ops)


def _all_sweeps(tmp_path: Path, build, runs: int) -> dict[str, int]:
    ref_folder = tmp_path / "reference"
    _session(ref_folder, build, runs, FILE_OPS)
    reference = _state(ref_folder)
    counts = {"new session with its merge": _sweep(tmp_path, build, runs, None, reference)}
    # a dataset killed half-way (half the runs in a shard, the session 'running': killed before
    # its closing manifest), then resumed and merged with the other half
    half = tmp_path / "half"
    probe = CrashingOps(None)
    _session(tmp_path / "count-half", build, runs, probe, upto=runs // 2)
    last_create = max(i for i, (kind, _) in enumerate(probe.ops, start=1) if kind == "create")
    _crash(half, build, runs, last_create, upto=runs // 2)
    assert read_runs(half).num_rows == runs // 2
    counts["resumed session with its merge"] = _sweep(tmp_path, build, runs, half, reference)
    # a merge cut short, in each state of its journal: the start that recovers it
    full = CrashingOps(None)
    _session(tmp_path / "count-full", build, runs, full)
    for state in ("writing", "committed"):
        journal_writes = [i for i, (kind, what) in enumerate(full.ops, start=1)
                          if kind == "replace" and what.endswith(".merge-journal.json")]
        # writing: the merged trajectories shard is in place, not the runs one (the merge window);
        # committed: one source is removed, the others not
        at = journal_writes[0] + 5 if state == "writing" else journal_writes[1] + 2
        cut = tmp_path / f"cut-{state}"
        _crash(cut, build, runs, at)
        assert (cut / ".merge-journal.json").exists()
        assert read_runs(cut).num_rows == runs  # readers count each run once, mid-merge
        counts[f"start that recovers a merge cut short ({state})"] = _sweep(tmp_path, build, runs, cut, reference)
    return counts


def test_the_harness_crashes_where_it_says(tmp_path):
    """A crash at the merge window (the merged trajectories shard in place, not the runs one)
    leaves what a SIGKILL there leaves: nothing after it is written."""
    build = _flight_named(FAKE)
    count = CrashingOps(None)
    _session(tmp_path / "a", build, RUNS, count)
    merged = [i for i, (kind, what) in enumerate(count.ops, start=1)
              if kind == "replace" and "trajectories" in what and "-m0001" in what]
    ops = _crash(tmp_path / "b", build, RUNS, merged[0] + 1)
    assert list((tmp_path / "b" / "trajectories").glob("*-m0001.parquet"))
    assert not list((tmp_path / "b" / "runs").glob("*-m0001.parquet"))
    assert ops.dead and len(ops.ops) == merged[0] + 1


@pytest.fixture
def scratch(tmp_path):
    """A folder in memory where there is one (/dev/shm): the sweep is file operations only, and
    the same system calls on a memory file system take microseconds, not milliseconds."""
    shm = Path("/dev/shm")
    if not (shm.is_dir() and os.access(shm, os.W_OK)):
        yield tmp_path
        return
    folder = Path(tempfile.mkdtemp(prefix="hfsim-crash-", dir=shm))
    try:
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)


@pytest.mark.slow
def test_every_crash_point_of_a_session_resumes_to_the_same_dataset(scratch, record_property):
    counts = _all_sweeps(scratch, _flight_named(FAKE), RUNS)
    record_property("crash_points", counts)
    print(f"crash points: {counts} (total {sum(counts.values())})")
    assert counts["new session with its merge"] > 40  # 2 shards, their manifests, a journalled merge


# --- the slow variant: real JSBSim flights, each flown once --------------------------------------

_FLOWN: dict = {}


class _RememberingFlyer:
    def __init__(self, inner):
        self.inner = inner

    def fly(self, factors, seed):
        key = (tuple(sorted(factors.items())), seed.entropy, seed.spawn_key)
        if key not in _FLOWN:
            _FLOWN[key] = self.inner.fly(factors, seed)
        return _FLOWN[key]


def remembered_jsbsim(scenario, aircraft, pilot, **kwargs):
    """The JSBSim flight, each (factors, seed) flown once per process (the harness's slow variant)."""
    return _RememberingFlyer(jsbsim_flyer(scenario, aircraft, pilot, **kwargs))


@pytest.mark.slow
@pytest.mark.jsbsim
def test_every_crash_point_resumes_with_real_flights(scratch):
    counts = _all_sweeps(scratch, _flight_named("campaign.test_crash_points:remembered_jsbsim"), RUNS)
    print(f"crash points with JSBSim flights: {counts} (total {sum(counts.values())})")


# --- a real SIGKILL in the merge window ------------------------------------------------------------


def test_sigkill_in_the_merge_window_keeps_every_trajectory(tmp_path):
    """Issue 19's data loss, with a real SIGKILL: the process dies just after the merged
    trajectories shard is renamed into place, before the merged runs shard."""
    out = tmp_path / "d"
    script = textwrap.dedent(f"""
        import os, signal, sys
        sys.path[:0] = {sys.path!r}
        from hfsim.campaign.store import FileOps
        from campaign.test_crash_points import _flight_named, _session, FAKE

        class KillInTheWindow(FileOps):
            def replace(self, src, dst):
                super().replace(src, dst)
                if dst.parent.name == "trajectories" and "-m0001" in dst.name:
                    os.kill(os.getpid(), signal.SIGKILL)

        _session({str(out)!r}, _flight_named(FAKE), {RUNS}, KillInTheWindow())
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert list((out / "trajectories").glob("*-m0001.parquet"))
    assert not list((out / "runs").glob("*-m0001.parquet"))
    reference = tmp_path / "ref"
    _session(reference, _flight_named(FAKE), RUNS, FILE_OPS)
    _session(out, _flight_named(FAKE), RUNS, FILE_OPS)  # the next start
    _check(out, _state(reference), RUNS, "the merge window")
    assert os.path.exists(out / "manifest.json")
