"""Nothing mixed, nothing lost, no tracebacks: a full disk, read-only folders, bad Parquet files.

The full-disk test mounts a small tmpfs (it needs root or CAP_SYS_ADMIN; where the mount is
refused it is skipped, saying why). Each bad input is run as a user runs it, through the
``hfsim`` command, and must give one line, exit 2, the file or field named, no traceback.
"""

from __future__ import annotations

import os
import subprocess
import uuid
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from cli_helpers import assert_one_line_error, run_hfsim

from hfsim.dataset import dataset_status, read_runs

pytestmark = pytest.mark.jsbsim


@pytest.fixture
def tiny_fs(tmp_path):
    """A 160 KiB tmpfs, unmounted after the test; `resize(kib)` grows it."""
    mount = tmp_path / f"tiny-{uuid.uuid4().hex[:6]}"
    mount.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=160k", "tmpfs", str(mount)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({proc.stderr.strip() or proc.returncode}); needs root")

    def resize(kib: int) -> None:
        subprocess.run(["mount", "-o", f"remount,size={kib}k", str(mount)], check=True)

    try:
        yield mount, resize
    finally:
        subprocess.run(["umount", "-l", str(mount)], capture_output=True)


@pytest.mark.slow
def test_a_full_disk_fails_cleanly_and_resumes_to_exactly_n_runs(tiny_fs):
    mount, resize = tiny_fs
    out = mount / "d"
    args = ["campaign", "run", "paper", "--runs", "40", "--workers", "1", "--out", out, "--quiet"]
    full = run_hfsim(*args)
    assert_one_line_error(full, "cannot write", "the disk is full", "run the same command again to resume")
    assert not [p for p in out.rglob("*.tmp")]  # no half-written file is left
    before = len(read_runs(out)) if (out / "manifest.json").exists() else 0
    assert before < 40
    resize(20 * 1024)
    again = run_hfsim(*args)
    assert again.returncode == 0, again.stderr
    runs = read_runs(out).column("run_id").to_pylist()
    assert sorted(runs) == list(range(40))  # exactly N unique runs
    assert dataset_status(out)["complete"]


@pytest.mark.slow
def test_a_disk_that_fills_in_the_final_merge_leaves_a_complete_dataset_and_exit_0(tiny_fs):
    """Every run on disk, the merge finds the disk full: the dataset is complete and unmerged,
    exit 0 and one line; the next writing command merges it."""
    from hfsim.campaign import LocalExecutor, load_campaign, run_campaign

    mount, resize = tiny_fs
    resize(20 * 1024)
    out = mount / "d"
    with LocalExecutor(1) as executor:  # shards of (at most) three runs, left unmerged
        run_campaign(load_campaign("paper").replace(runs=12), out, executor, quiet=True, shard_runs=3, merge=False)
    before = read_runs(out)
    sizes = [p.stat().st_size for p in (out / "trajectories").glob("part-*.parquet")]
    assert len(sizes) >= 4 and sum(sizes) > 64 * 1024  # the merged shard cannot fit in what is left
    stat = os.statvfs(mount)
    resize((stat.f_blocks - stat.f_bfree) * stat.f_frsize // 1024 + 16)  # room for small files only
    args = ["campaign", "run", "paper", "--runs", "12", "--workers", "1", "--out", out, "--quiet"]
    full = run_hfsim(*args)
    assert full.returncode == 0, full.stderr
    lines = full.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in full.stderr, full.stderr
    assert "the disk is full" in lines[0] and "merged at the next writing command" in lines[0], lines[0]
    assert dataset_status(out)["complete"] and read_runs(out).equals(before)
    assert len(list((out / "runs").glob("part-*.parquet"))) == len(sizes)
    assert not list(out.rglob("*.tmp")) and not (out / ".merge-journal.json").exists()
    resize(20 * 1024)
    again = run_hfsim(*args)
    assert again.returncode == 0 and not again.stderr.strip(), again.stderr
    assert len(list((out / "runs").glob("part-*.parquet"))) == 1  # merged now
    assert read_runs(out).drop_columns(["wall_time_s"]).equals(before.drop_columns(["wall_time_s"]))


def test_a_read_only_output_folder_is_refused_before_any_work(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    os.chmod(ro, 0o555)
    if os.access(ro, os.W_OK):  # root ignores permission bits: use a file instead
        (tmp_path / "afile").write_text("x")
        proc = run_hfsim("campaign", "run", "paper", "--out", tmp_path / "afile" / "d")
        assert_one_line_error(proc, "argument --out: must be a folder, not under the file")
    else:
        proc = run_hfsim("campaign", "run", "paper", "--out", ro / "d")
        assert_one_line_error(proc, "argument --out: must be a folder hfsim can write")


def _dataset(tmp_path) -> Path:
    out = tmp_path / "d"
    proc = run_hfsim("campaign", "run", "paper", "--runs", "6", "--workers", "1", "--out", out, "--quiet")
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.mark.slow
@pytest.mark.parametrize("damage", ["truncated", "random bytes", "foreign schema"])
def test_a_bad_shard_is_named_by_every_reader(tmp_path, damage):
    out = _dataset(tmp_path)
    shard = sorted((out / "runs").glob("part-*.parquet"))[0]
    if damage == "truncated":
        shard.write_bytes(shard.read_bytes()[: shard.stat().st_size // 2])
    elif damage == "random bytes":
        shard.write_bytes(os.urandom(4096))
    else:
        pq.write_table(pa.table({"x": [1, 2, 3]}), shard)
    for args in (["campaign", "status", out], ["analyze", out, "--out", tmp_path / "r"],
                 ["fly", "--from", out, "--run-id", "0", "--out", tmp_path / "f"],
                 ["campaign", "run", "paper", "--runs", "6", "--out", out, "--quiet"]):
        proc = run_hfsim(*args)
        assert_one_line_error(proc, shard.name, "is not a readable shard of an hfsim dataset")


# --- readers that refuse what they cannot trust ---------------------------------------------------


def _cli(*argv) -> tuple[int, str]:
    """Run ``hfsim ARGV`` in this process: (exit code, stderr)."""
    import io
    from contextlib import redirect_stderr, redirect_stdout

    from hfsim.cli import main

    err = io.StringIO()
    with redirect_stderr(err), redirect_stdout(io.StringIO()):
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:
            code = exc.code
    return code, err.getvalue()


def _one_line(argv, *fragments) -> str:
    code, err = _cli(*argv)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, (argv, code, err)
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    return lines[0]


@pytest.fixture
def fake_dataset(tmp_path):
    """A 12-run campaign flown with the fake flight, in three shards."""
    from campaign.fakes import FAKE

    from hfsim.campaign import InlineExecutor, load_campaign, run_campaign

    config = load_campaign("paper").replace(runs=12, name="fake", flyer=FAKE)
    return run_campaign(config, tmp_path / "d", InlineExecutor(), quiet=True, shard_runs=4, merge=False)


def _rewrite_shard(shard: Path, change) -> None:
    table = pq.read_table(shard)
    pq.write_table(change(table).replace_schema_metadata(table.schema.metadata), shard)


def _set_column(table, name, values):
    i = table.schema.get_field_index(name)
    return table.set_column(i, table.schema.field(i), pa.array(values, type=table.schema.field(i).type))


def _damage(out: Path, how: str) -> str:
    """Damage a dataset as issue 19 found; return a fragment of the refusal."""
    import shutil

    first = sorted((out / "runs").glob("part-*.parquet"))[0]
    if how == "duplicated shard":  # a copy under another name
        shutil.copy(first, first.with_name("part-copy.parquet"))
        return "is in two shards"
    if how == "null run id":
        _rewrite_shard(first, lambda t: _set_column(t, "run_id", [None] + t.column("run_id").to_pylist()[1:]))
        return "run_id in"
    if how == "unknown status":
        _rewrite_shard(first, lambda t: _set_column(t, "status", ["weird"] + t.column("status").to_pylist()[1:]))
        return "'weird'"
    raise ValueError(how)


@pytest.mark.parametrize("how", ["duplicated shard", "null run id", "unknown status"])
def test_a_dataset_readers_cannot_count_is_refused_by_every_reader(fake_dataset, tmp_path, how):
    from hfsim.dataset import load_dataset
    from hfsim.errors import DatasetError

    fragment = _damage(fake_dataset, how)
    with pytest.raises(DatasetError, match=fragment):
        load_dataset(fake_dataset)
    with pytest.raises(DatasetError, match=fragment):
        dataset_status(fake_dataset)
    _one_line(["campaign", "status", fake_dataset], fragment)
    _one_line(["analyze", fake_dataset, "--out", tmp_path / "r", "--no-figures"], fragment)


def _edit_manifest(out: Path, change) -> None:
    import json

    path = out / "manifest.json"
    manifest = json.loads(path.read_text())
    change(manifest)
    path.write_text(json.dumps(manifest))


def test_a_config_that_does_not_hash_to_its_hash_is_refused(fake_dataset, tmp_path):
    from hfsim.dataset import load_dataset
    from hfsim.errors import DatasetError

    _edit_manifest(fake_dataset, lambda m: m.update(config=[]))  # the hash left intact (issue 19)
    _one_line(["campaign", "status", fake_dataset], "config must be an object; got []")
    _edit_manifest(fake_dataset, lambda m: m.update(config={"campaign": {"runs": 12}}))
    with pytest.raises(DatasetError, match="config does not hash to config_hash"):
        load_dataset(fake_dataset)
    _one_line(["campaign", "status", fake_dataset], "config does not hash to config_hash")
    _one_line(["analyze", fake_dataset, "--out", tmp_path / "r"], "config")


@pytest.mark.parametrize("field, value, fragment", [
    ("sessions", "abc", "sessions must be a list of objects; got 'abc'"),
    ("sessions", [1, 2], "sessions must be a list of objects; got [1, 2]"),
    ("runs_flown", "x", "sessions[0].runs_flown must be an integer >= 0; got 'x'"),
    ("flight", "x", "flight must be an object; got 'x'"),
])
def test_manifest_fields_of_the_wrong_type_are_one_line(fake_dataset, tmp_path, field, value, fragment):
    if field == "runs_flown":
        _edit_manifest(fake_dataset, lambda m: m["sessions"][0].update(runs_flown=value))
    else:
        _edit_manifest(fake_dataset, lambda m: m.update({field: value}))
    for argv in (["campaign", "status", fake_dataset], ["fly", "--from", fake_dataset, "--run-id", "5", "--out", tmp_path / "f"],
                 ["campaign", "run", "paper", "--runs", "12", "--out", fake_dataset, "--quiet"]):
        _one_line(argv, fragment)


def test_merged_from_that_is_not_json_is_one_line(fake_dataset):
    first = sorted((fake_dataset / "runs").glob("part-*.parquet"))[0]
    table = pq.read_table(first)
    pq.write_table(table.replace_schema_metadata({**table.schema.metadata, b"hfsim.merged_from": b"[not json"}), first)
    from campaign.fakes import FAKE

    from hfsim.campaign import InlineExecutor, load_campaign, run_campaign
    from hfsim.errors import DatasetError

    config = load_campaign("paper").replace(runs=12, name="fake", flyer=FAKE)
    with pytest.raises(DatasetError, match="hfsim.merged_from of .* must be a JSON list of shard names") as info:
        run_campaign(config, fake_dataset, InlineExecutor(), quiet=True)
    assert "\n" not in str(info.value)  # one line (the CLI's case is in tests/test_fuzz_datasets.py)


@pytest.mark.slow
def test_analyze_refuses_a_dataset_that_is_not_a_random_sample(fake_dataset, tmp_path):
    """A boundary study chooses its runs near the boundary: its rates are not the population's."""
    from hfsim.dataset import is_random_sample, read_manifest

    assert is_random_sample(read_manifest(fake_dataset))
    _edit_manifest(fake_dataset, lambda m: m.update(kind="boundary"))
    assert not is_random_sample(read_manifest(fake_dataset))
    _one_line(["analyze", fake_dataset, "--out", tmp_path / "r", "--no-figures"],
              "hfsim analyze:", "a boundary study, not a random sample of the population", "--allow-nonrandom")
    _one_line(["gsa", "from-data", fake_dataset, "--out", tmp_path / "g"], "boundary")
    region = tmp_path / "region.json"
    region.write_text('{"format": "hfsim-region", "kind": "box", "fpm_m": 10, "bounds": {}}')
    code, err = _cli("validate", fake_dataset, "--region", region, "--out", tmp_path / "v")
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    # with the flag the analysis runs (here it stops at the tiny dataset's classes, after the check)
    code, err = _cli("analyze", fake_dataset, "--out", tmp_path / "r", "--no-figures", "--allow-nonrandom")
    assert "not a random sample" not in err, err
