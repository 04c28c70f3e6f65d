"""Fuzz, datasets: manifests with fields of the wrong type, shards whose ``hfsim.merged_from`` is
not a list of names, readers given what they cannot trust. Each case is one line on stderr and
exit 2, through ``hfsim.cli.main`` (the helpers of tests/test_fuzz.py).

The shared rule of the fuzz tests holds: random damage that leaves a valid file is skipped and
counted, never asserted.
"""

from __future__ import annotations

import json
import random
import shutil
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from test_fuzz import SEED, _one_line_exit_2

from hfsim.dataset import merged_from, read_manifest
from hfsim.errors import HfsimError
from hfsim.schema import MERGED_FROM_KEY

pytestmark = pytest.mark.jsbsim

# (where, field, value): where is "" (the manifest), "session" (its first session) or "flight"
WRONG_TYPES = [
    ("", "sessions", "abc"), ("", "sessions", [1, 2]), ("session", "runs_flown", "x"), ("", "flight", "x"),
    ("", "sessions", {}), ("", "runs_total", "x"), ("", "runs_total", -1), ("", "runs_total", True),
    ("", "runs_done", "x"), ("", "counts", []), ("", "counts", {"ok": "1"}), ("", "config_hash", 5),
    ("", "kind", 5), ("", "complete", "yes"), ("", "inputs", []), ("", "columns", "x"), ("", "config", []),
    ("", "name", 3), ("session", "runs_flown", -1), ("session", "runs_flown", 1.5), ("session", "wall_time_s", "x"),
    ("session", "wall_time_s", -2), ("session", "ended", 5), ("flight", "scenario", 5), ("flight", "aircraft", []),
    ("flight", "pilot", "x"),
]
VALUES = ["abc", "", 0, -1, 1.5, 1e308, True, False, None, [], [1, 2], ["x"], {}, {"a": 1}, [{}], [{"runs_flown": "x"}]]
"""Random values for random fields: some are valid (those cases are skipped and counted)."""


@pytest.fixture(scope="module")
def flown(tmp_path_factory) -> Path:
    """A real 4-run campaign dataset in two shards (so that a resume reads shard metadata)."""
    from hfsim.campaign import LocalExecutor, load_campaign, run_campaign

    out = tmp_path_factory.mktemp("fuzz-datasets") / "d"
    with LocalExecutor(1) as executor:
        run_campaign(load_campaign("paper").replace(runs=4), out, executor, quiet=True, shard_runs=2, merge=False)
    return out


def _copy(flown: Path, tmp_path: Path, name: str) -> Path:
    ds = tmp_path / name
    shutil.copytree(flown, ds)
    return ds


def _readers(ds: Path, tmp_path: Path) -> list[list]:
    return [["campaign", "status", ds], ["fly", "--from", ds, "--run-id", "3", "--out", tmp_path / f"f-{ds.name}"],
            ["campaign", "run", "paper", "--runs", "4", "--workers", "1", "--out", ds, "--quiet"],
            ["analyze", ds, "--out", tmp_path / f"r-{ds.name}", "--no-figures"]]


def _set(manifest: dict, where: str, field: str, value) -> None:
    target = {"": manifest, "session": (manifest.get("sessions") or [{}])[0], "flight": manifest.get("flight")}[where]
    target[field] = value


def _edit(ds: Path, where: str, field: str, value) -> None:
    path = ds / "manifest.json"
    manifest = json.loads(path.read_text())
    _set(manifest, where, field, value)
    path.write_text(json.dumps(manifest))


@pytest.mark.slow
@pytest.mark.parametrize("where, field, value", WRONG_TYPES, ids=[f"{w or 'manifest'}.{f}={v!r}" for w, f, v in WRONG_TYPES])
def test_manifest_fields_of_the_wrong_type_are_one_line(flown, tmp_path, where, field, value):
    ds = _copy(flown, tmp_path, "d")
    _edit(ds, where, field, value)
    for argv in _readers(ds, tmp_path):
        line = _one_line_exit_2(argv)
        assert field in line or "config" in line, (argv, line)


def test_random_values_in_manifest_fields_are_one_line_or_still_valid(flown, tmp_path):
    rng = random.Random(SEED + 19)
    fields = sorted({(w, f) for w, f, _ in WRONG_TYPES})
    skipped = 0
    for i in range(40):
        where, field = rng.choice(fields)
        value = rng.choice(VALUES)
        ds = _copy(flown, tmp_path, f"r{i}")
        _edit(ds, where, field, value)
        try:
            read_manifest(ds)
        except HfsimError:
            for argv in _readers(ds, tmp_path)[:2]:
                _one_line_exit_2(argv)
        else:  # the damage left a valid manifest: skipped and counted, never asserted
            skipped += 1
    print(f"{skipped} of 40 random manifest edits left a valid manifest (skipped)")
    assert skipped < 40


def _set_merged_from(shard: Path, raw: bytes) -> None:
    table = pq.read_table(shard)
    pq.write_table(table.replace_schema_metadata({**table.schema.metadata, MERGED_FROM_KEY: raw}), shard)


MERGED_FROM = [b"[not json", b"{", b'"a"', b"5", b'{"a": 1}', b"[5]", b'["../../victim.txt"]', b'["/etc/passwd"]',
               b'["sub/x.parquet"]', b'[".."]', b'[""]', b"[" * 100000]


@pytest.mark.parametrize("raw", MERGED_FROM, ids=[r[:20].decode() for r in MERGED_FROM])
def test_merged_from_that_is_not_a_list_of_names_is_one_line_on_resume(flown, tmp_path, raw):
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    ds = _copy(flown, tmp_path, "d")
    shard = sorted((ds / "trajectories").glob("part-*.parquet"))[0]
    _set_merged_from(shard, raw)
    before = sorted(p for p in tmp_path.rglob("*") if p.is_file())
    line = _one_line_exit_2(["campaign", "run", "paper", "--runs", "4", "--workers", "1", "--out", ds, "--quiet"])
    assert "hfsim.merged_from" in line and shard.name in line, line
    assert victim.read_text() == "keep me"
    assert sorted(p for p in tmp_path.rglob("*") if p.is_file()) == before  # nothing removed


def test_random_bytes_in_merged_from_are_one_line_or_still_valid(flown, tmp_path):
    rng = random.Random(SEED + 20)
    skipped = 0
    for i in range(12):
        ds = _copy(flown, tmp_path, f"m{i}")
        shard = sorted((ds / "runs").glob("part-*.parquet"))[-1]
        raw = bytes(rng.choice(b'[]"{},.:/ab\\0') for _ in range(rng.randrange(1, 12)))
        _set_merged_from(shard, raw)
        try:
            merged_from(shard)
            valid = True
        except HfsimError:
            valid = False
        if valid:  # a list of plain names: skipped and counted, never asserted
            skipped += 1
            continue
        line = _one_line_exit_2(["campaign", "run", "paper", "--runs", "4", "--workers", "1", "--out", ds, "--quiet"])
        assert shard.name in line, line
    print(f"{skipped} of 12 random merged_from values were a valid list of names (skipped)")
