"""Fuzz: hundreds of generated bad inputs across the verbs, each one line on stderr and exit 2.

Bad flag values (negative, zero, NaN, infinite, huge, not numbers, empty) for every numeric flag
of every verb; truncated and corrupted TOML files for every command that reads one; random bytes
in a dataset's shards and manifest. The inputs are drawn from a fixed seed, so the test is the
same every time; each is run through ``hfsim.cli.main`` as the ``hfsim`` command runs it (in
this process, so that a few hundred cases take seconds), and must give exit code 2, exactly one
line on stderr, and no traceback. No input may start a flight.
"""

from __future__ import annotations

import io
import random
import shutil
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest

from hfsim.cli import main
from hfsim.resources import shipped_folder

SEED = 20261213
NOT_NUMBERS = ["nan", "inf", "-inf", "1e999", "abc", "", "1.5.2", "0x10", "--", "1,5"]
"""Never a valid number for any flag ("1e999" is inf; "--" is no value at all)."""
BAD_COUNTS = ["-1", "0", "1.5", "nan", "1e400", "abc", "", "100000000000000000000000"]
"""Never a valid count of runs, workers, resamples (counts start at 1; the last is beyond any bound)."""
BAD_SEEDS = ["-1", "1.5", "nan", "abc", "", "100000000000000000000000"]


def _one_line_exit_2(argv) -> str:
    err, out = io.StringIO(), io.StringIO()
    with redirect_stderr(err), redirect_stdout(out):
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:  # argparse's own errors
            code = exc.code
    text = err.getvalue()
    assert code == 2, (argv, code, text[-800:], out.getvalue()[-300:])
    assert "Traceback" not in text, (argv, text)
    lines = [line for line in text.strip().splitlines() if line.strip()]
    assert len(lines) == 1, (argv, text)
    return lines[0]


def _flag_cases():
    """(argv, flag): each numeric flag of each verb with bad values; others at valid values."""
    rng = random.Random(SEED)
    out_of_range = {  # beyond each factor's value range (hfsim.factors)
        "--dwell-time-s": ["0", "-1", "10.5", "1e308"], "--pitch-observation-error-rad": ["0.51", "-5", "1e308"],
        "--altitude-observation-error-m": ["1001", "-1e308"], "--altitude-threshold-m": ["-0.1", "1e308"],
        "--reaction-time-s": ["-0.1", "11", "1e308"], "--elevator-motor-error-deg": ["26", "-25.5", "1e308"],
    }
    verbs = {
        ("fly", "--out", "{tmp}/fly"): {
            **{f: NOT_NUMBERS + extra for f, extra in out_of_range.items()},
            "--seed": BAD_SEEDS, "--run-id": ["-1", "abc", "1.5"],
        },
        ("campaign", "run", "paper", "--out", "{tmp}/c"): {
            "--runs": BAD_COUNTS + ["100000000000"], "--seed": BAD_SEEDS, "--workers": BAD_COUNTS,
            "--dask-local": BAD_COUNTS,
        },
        ("tornado", "--out", "{tmp}/t"): {
            "--rtol": NOT_NUMBERS + ["-0.1", "1.5", "1e308"], "--atol-m": NOT_NUMBERS + ["-1", "101", "1e308"],
            "--workers": BAD_COUNTS,
        },
        ("analyze", "{ds}", "--out", "{tmp}/a"): {
            "--fpm": NOT_NUMBERS + ["-1"], "--poor-fraction": NOT_NUMBERS + ["0", "1", "-0.5", "2"],
            "--bootstrap": BAD_COUNTS + ["100000000000"], "--permutations": BAD_COUNTS + ["100000000000"],
            "--seed": BAD_SEEDS, "--box-density": NOT_NUMBERS[:5] + ["-0.1", "1.5"],
        },
        ("validate", "{ds}", "--region", "{region}", "--out", "{tmp}/v"): {
            "--runs": BAD_COUNTS, "--seed": BAD_SEEDS, "--fpm": NOT_NUMBERS + ["0", "-3"],
        },
        ("paper", "--out", "{tmp}/p"): {
            "--runs": BAD_COUNTS + ["19", "100000000000"], "--validation-runs": BAD_COUNTS + ["5"],
            "--fpm": NOT_NUMBERS + ["0", "-1"], "--poor-fraction": NOT_NUMBERS[:6] + ["0", "1"],
            "--box-density": NOT_NUMBERS[:5] + ["1.5", "-1"], "--workers": BAD_COUNTS,
        },
    }
    cases = []
    for base, flags in verbs.items():
        for flag, values in flags.items():
            for value in values:
                cases.append((list(base) + [flag, value], flag))
    rng.shuffle(cases)
    return cases


CASES = _flag_cases()


@pytest.fixture(scope="module")
def places(tmp_path_factory):
    from hfsim.analysis.synthetic import write_synthetic_dataset

    tmp = tmp_path_factory.mktemp("fuzz")
    from hfsim.analysis import paper_region

    ds = write_synthetic_dataset(tmp / "ds", 300, seed=2)
    region = paper_region().write(tmp / "region_paper.json")
    return {"tmp": str(tmp), "ds": str(ds), "region": str(region)}


def test_there_are_hundreds_of_cases():
    assert len(CASES) >= 200


@pytest.mark.slow
@pytest.mark.parametrize("argv, flag", CASES, ids=[f"{c[0][0]}{c[1]}={c[0][-1]!r}" for c in CASES])
def test_bad_flag_values_are_one_line(argv, flag, places):
    argv = [a.format(**places) for a in argv]
    line = _one_line_exit_2(argv)
    value = argv[-1]
    assert flag.lstrip("-").split("-")[0] in line or value in line or "--" in line, line


def _toml_cases():
    rng = random.Random(SEED + 1)
    sources = {"campaign": shipped_folder("campaign") / "paper.toml",
               "tornado": shipped_folder("campaign") / "tornado.toml",
               "scenario": shipped_folder("scenario") / "paper.toml",
               "aircraft": shipped_folder("aircraft") / "f16.toml"}
    cases = []
    for kind, path in sources.items():
        text = path.read_bytes()
        for k in range(14):
            how = rng.choice(["cut", "byte", "dup", "garble"])
            if how == "cut":
                data = text[: rng.randrange(1, len(text))]
            elif how == "byte":
                i = rng.randrange(len(text))
                data = text[:i] + bytes([rng.choice([0xFF, 0xC3, 0x00, 0x5B, 0x3D, 0x22])]) + text[i + 1:]
            elif how == "dup":
                lines = text.splitlines(keepends=True)
                i = rng.randrange(len(lines))
                data = b"".join(lines[: i + 1] + lines[i:])
            else:
                data = text.replace(b"=", b"==", 1) if k % 2 else text.replace(b"_s", b"_sec", 1)
            cases.append((kind, how, data))
    return cases


TOML_CASES = _toml_cases()


def _argv_for(kind: str, path: Path, tmp: str) -> list[str]:
    if kind == "campaign":
        return ["campaign", "run", path, "--out", f"{tmp}/c-toml", "--runs", "2"]
    if kind == "tornado":
        return ["tornado", path, "--out", f"{tmp}/t-toml"]
    if kind == "scenario":
        return ["fly", "--scenario", path, "--out", f"{tmp}/f-toml"]
    return ["fly", "--aircraft", path, "--out", f"{tmp}/f-toml"]


@pytest.mark.parametrize("kind, how, data", TOML_CASES, ids=[f"{k}-{h}-{i}" for i, (k, h, _) in enumerate(TOML_CASES)])
def test_damaged_toml_files_are_one_line_or_still_valid(kind, how, data, places, tmp_path):
    """A damaged file is refused in one line; a damage that leaves a valid file (a cut at a line
    end, a duplicated comment) is read as the file it still is, which the loader decides."""
    from hfsim.errors import HfsimError

    path = tmp_path / f"{kind}.toml"
    if kind == "aircraft":  # an aircraft file's systems are found beside it
        shutil.copytree(shipped_folder("aircraft") / "systems", tmp_path / "systems")
    path.write_bytes(data)
    loaders = {"campaign": "hfsim.campaign.config:load_campaign", "tornado": "hfsim.studies.tornado.config:load_tornado",
               "scenario": "hfsim.scenario:load_scenario", "aircraft": "hfsim.aircraft:load_aircraft"}
    module, name = loaders[kind].split(":")
    loader = getattr(__import__(module, fromlist=[name]), name)
    try:
        loader(path)
    except HfsimError:
        line = _one_line_exit_2(_argv_for(kind, path, places["tmp"]))
        assert str(path.name) in line or kind in line or "must be" in line or "unknown" in line, line
    else:
        pytest.skip("the damage left a valid file")


def _damaged_datasets(places, tmp_path):
    """Copies of the dataset, each with a shard or its manifest damaged so it cannot be read."""
    rng = random.Random(SEED + 2)
    for i in range(16):
        ds = tmp_path / f"d{i}"
        shutil.copytree(places["ds"], ds)
        shard = rng.choice(sorted((ds / "runs").glob("*.parquet")))
        how = ("footer", "truncate", "random", "manifest")[i % 4]
        if how == "footer":  # the last bytes hold the footer's length and magic number
            data = shard.read_bytes()
            shard.write_bytes(data[:-8] + bytes(rng.randrange(256) for _ in range(8)))
        elif how == "truncate":
            data = shard.read_bytes()
            shard.write_bytes(data[: rng.randrange(1, len(data) - 8)])
        elif how == "random":
            shard.write_bytes(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 5000))))
        else:
            manifest = ds / "manifest.json"
            manifest.write_bytes(bytes([rng.choice(b"x]}7#\xff")]) + manifest.read_bytes())
        yield ds, how


def test_random_bytes_in_a_dataset_are_one_line(places, tmp_path):
    for ds, how in _damaged_datasets(places, tmp_path):
        for argv in (["campaign", "status", ds], ["analyze", ds, "--out", tmp_path / f"r-{ds.name}", "--no-figures"],
                     ["fly", "--from", ds, "--run-id", "0", "--out", tmp_path / f"f-{ds.name}"]):
            line = _one_line_exit_2(argv)
            assert ds.name in line, (how, line)


# --- issue 19: silently wrong input, nested files, size flags, names, flags in the wrong mode ----

DEEP = 20_000
"""TOML nesting of the issue (``junk = [[[[...]]]]``); the JSON files nest 100 000 deep."""


def _campaign_text(**replace_tables) -> str:
    """The shipped paper campaign with some [factors.X] tables or [campaign] keys replaced."""
    text = (shipped_folder("campaign") / "paper.toml").read_text()
    for table, body in replace_tables.items():
        head = f"[factors.{table}]"
        start = text.index(head)
        end = text.find("\n[", start + 1)
        text = text[:start] + head + "\n" + body + "\n" + ("" if end < 0 else text[end:])
    return text


def _design_campaign(folder: Path, design_name: str) -> Path:
    path = folder / f"file-{design_name}.toml"
    path.write_text(_campaign_text().replace('design = "mc"', f'design = "file"\ndesign_file = "{design_name}"'))
    return path


def _issue19_files(tmp: Path, places) -> dict[str, list]:
    """{case id: argv}: each case of issue 19 this branch owns, as a user meets it."""
    import json

    import pandas as pd

    from hfsim.factors import FACTOR_NAMES

    tmp.mkdir(parents=True, exist_ok=True)
    (tmp / "deep-array.toml").write_text("junk = " + "[" * DEEP + "]" * DEEP + "\n")
    (tmp / "deep-table.toml").write_text("junk = " + "{a = " * DEEP + "1" + "}" * DEEP + "\n")
    (tmp / "deep.json").write_text("[" * 100_000)
    (tmp / "truncnormal.toml").write_text(_campaign_text(elevator_motor_error_deg=(
        'distribution = "truncnormal"\nmean = 0.0\nsigma = 0.1\nlow = 4.0\nhigh = 5.0')))
    good = pd.DataFrame({n: [0.3, 0.4] for n in FACTOR_NAMES})
    good["pitch_observation_error_rad"] = [0.01, 0.02]
    csv = good.to_csv(index=False).splitlines()
    (tmp / "dup.csv").write_text(csv[0] + ",dwell_time_s\n" + "\n".join(line + ",0.5" for line in csv[1:]) + "\n")
    boolean = good.copy()
    boolean["dwell_time_s"] = [True, False]
    boolean.to_parquet(tmp / "bool.parquet", index=False)
    no_format = json.loads(Path(places["region"]).read_text())
    no_format.pop("format")
    (tmp / "no-format.json").write_text(json.dumps(no_format))
    systems = tmp / "systems"
    if not systems.exists():
        shutil.copytree(shipped_folder("aircraft") / "systems", systems)
    aircraft = (shipped_folder("aircraft") / "f16.toml").read_text()
    (tmp / "bad-name.toml").write_text(aircraft.replace('name = "f16"', 'name = "a/../../../x"', 1))
    ds, region, out = places["ds"], places["region"], str(tmp / "out")
    return {
        # 17 tracebacks and a hang, cases 1, 2, 6, 8 (3-5 are the crash-consistency branch's; 7 below)
        "toml-deep-array": ["campaign", "run", tmp / "deep-array.toml", "--out", f"{out}/c1"],
        "toml-deep-table": ["campaign", "run", tmp / "deep-table.toml", "--out", f"{out}/c2"],
        "json-deep-validate": ["validate", ds, "--region", tmp / "deep.json", "--out", f"{out}/v"],
        "json-deep-reliability": ["reliability", "run", "--fpm", "3", "--region", tmp / "deep.json", "--out", f"{out}/r"],
        "json-deep-tornado": ["tornado", "--check", tmp / "deep.json"],
        "boundary-candidates": ["boundary", "run", "--fpm", "3", "--budget", "50", "--out", f"{out}/b",
                                "--candidates", "10000000000000"],
        "sobol-n": ["gsa", "sobol", "--n", "1125899906842624", "--out", f"{out}/s"],
        "per-level": ["reliability", "run", "--fpm", "3", "--out", f"{out}/r", "--per-level", "1000000000000000"],
        "morris-hang": ["gsa", "morris", "--trajectories", "1000000000000", "--out", f"{out}/m"],
        "aircraft-name": ["fly", "--aircraft", tmp / "bad-name.toml", "--out", f"{out}/f"],
        # silently wrong input
        "truncnormal-40-sigma": ["campaign", "run", tmp / "truncnormal.toml", "--out", f"{out}/c3"],
        "design-duplicate-column": ["campaign", "run", _design_campaign(tmp, "dup.csv"), "--out", f"{out}/c4"],
        "design-boolean-column": ["campaign", "run", _design_campaign(tmp, "bool.parquet"), "--out", f"{out}/c5"],
        "region-without-format": ["validate", ds, "--region", tmp / "no-format.json", "--out", f"{out}/v2"],
        "max-flights-without-target-cov": ["reliability", "run", "--fpm", "3", "--out", f"{out}/r", "--max-flights", "100"],
        "batch-with-subset": ["reliability", "run", "--fpm", "3", "--out", f"{out}/r", "--batch", "4"],
        "analyze-into-dataset": ["analyze", ds, "--out", ds],
        "analyze-inside-dataset": ["analyze", ds, "--out", f"{ds}/report"],
        # flags in a mode where they do nothing
        "tornado-rtol-without-check": ["tornado", "--rtol", "0.01"],
        "validate-runs-analyze-only": ["validate", ds, "--region", region, "--out", f"{out}/v3", "--analyze-only",
                                       "--runs", "5"],
        "fly-factor-with-from": ["fly", "--from", ds, "--run-id", "0", "--dwell-time-s", "0.3", "--out", f"{out}/f2"],
    }


ISSUE19_WORDS = {
    "toml-deep-array": "nested too deep", "toml-deep-table": "nested too deep", "json-deep-validate": "nested too deep",
    "json-deep-reliability": "nested too deep", "json-deep-tornado": "nested too deep",
    "boundary-candidates": "--candidates: must be an integer >= 100 and <= 1000000",
    "sobol-n": "--n: must be an integer >= 64 and <= 524288",
    "per-level": "--per-level: must be an integer >= 10 and <= 1000000",
    "morris-hang": "--trajectories: must be an integer >= 10 and <= 1000000",
    "aircraft-name": "aircraft.name must be a file name",
    "truncnormal-40-sigma": "elevator_motor_error_deg.low and .high must be bounds that hold some",
    "design-duplicate-column": "must name each column once; got the column 'dwell_time_s' 2 times",
    "design-boolean-column": "column dwell_time_s must be numbers, not booleans",
    "region-without-format": 'must have "format"',
    "max-flights-without-target-cov": "--max-flights does nothing without --target-cov",
    "batch-with-subset": "--batch does nothing with --method subset",
    "analyze-into-dataset": "--out must be a folder outside the dataset",
    "analyze-inside-dataset": "--out must be a folder outside the dataset",
    "tornado-rtol-without-check": "--rtol does nothing without --check",
    "validate-runs-analyze-only": "--runs does nothing with --analyze-only",
    "fly-factor-with-from": "--dwell-time-s does nothing with --from",
}


@pytest.mark.parametrize("case", sorted(ISSUE19_WORDS))
def test_the_cases_of_issue_19_are_one_line(case, places, tmp_path_factory):
    tmp = Path(places["tmp"]) / "issue19"
    argv = _issue19_files(tmp, places)[case]
    line = _one_line_exit_2(argv)
    assert ISSUE19_WORDS[case] in line, line


def test_a_read_only_baseline_is_refused_before_any_flight(tmp_path):
    """Case 7: ``tornado --check FILE --update`` with FILE on a read-only file system flew all 13
    points, then failed; it is refused before the first flight."""
    import subprocess

    mount = tmp_path / "ro"
    mount.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(mount)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a read-only tmpfs here ({proc.stderr.strip() or proc.returncode}); needs root")
    try:
        out = io.StringIO()
        with redirect_stdout(out):
            line = _one_line_exit_2(["tornado", "--check", mount / "baseline.json", "--update"])
        assert "--check must be a file in a folder hfsim can write (a read-only file system" in line, line
        assert "points" not in out.getvalue()  # no tornado table: nothing was flown
    finally:
        subprocess.run(["umount", "-l", str(mount)], capture_output=True)


def _size_flag_cases():
    """(argv, flag, bound): every size flag of every verb at one more than its bound."""
    from hfsim.flags_doc import verb_parsers

    bases = {
        "hfsim fly": ["fly", "--out", "{tmp}/fly"], "hfsim campaign run": ["campaign", "run", "paper", "--out", "{tmp}/c"],
        "hfsim tornado": ["tornado", "--out", "{tmp}/t"], "hfsim analyze": ["analyze", "{ds}", "--out", "{tmp}/a"],
        "hfsim validate": ["validate", "{ds}", "--region", "{region}", "--out", "{tmp}/v"],
        "hfsim gsa sobol": ["gsa", "sobol", "--n", "64", "--out", "{tmp}/gs"],
        "hfsim gsa morris": ["gsa", "morris", "--trajectories", "10", "--out", "{tmp}/gm"],
        "hfsim gsa from-data": ["gsa", "from-data", "{ds}", "--out", "{tmp}/gd"],
        "hfsim boundary run": ["boundary", "run", "--fpm", "3", "--budget", "50", "--out", "{tmp}/b"],
        "hfsim reliability run": ["reliability", "run", "--fpm", "3", "--out", "{tmp}/r"],
        "hfsim robustness": ["robustness", "--out", "{tmp}/rb"], "hfsim paper": ["paper", "--out", "{tmp}/p"],
        "hfsim study": ["study", "paper", "--out", "{tmp}/s"],
        "hfsim identify": ["identify", "--out", "{tmp}/id"],
    }
    cases = []
    for verb, parser in verb_parsers().items():
        for action in parser._actions:
            if getattr(action.type, "size_limit", None) is None:
                continue
            flag = max(action.option_strings, key=len)
            for value in (action.type.maximum + 1, 10**15):
                cases.append((bases[verb] + [flag, str(value)], flag, action.type.maximum))
    return cases


SIZE_CASES = _size_flag_cases()


@pytest.mark.slow
@pytest.mark.parametrize("argv, flag, bound", SIZE_CASES, ids=[f"{c[0][0]}{c[1]}={c[0][-1]}" for c in SIZE_CASES])
def test_every_size_flag_refuses_past_its_bound_in_one_line(argv, flag, bound, places):
    line = _one_line_exit_2([a.format(**places) for a in argv])
    assert f"argument {flag}: must be an integer >= " in line and f"<= {bound}; got " in line, line


def _nesting_cases():
    """Random nesting (arrays, inline tables, JSON arrays and objects) at random depths, in a key
    of a valid file; a depth the parser takes leaves a file the loader judges (skipped when valid)."""
    rng = random.Random(SEED + 3)
    cases = []
    for i in range(12):
        depth = rng.choice([50, 900, 5000, 20_000, 100_000])
        kind = ("toml-array", "toml-table", "json-array", "json-object")[i % 4]
        cases.append((kind, depth))
    return cases


NESTING_CASES = _nesting_cases()


@pytest.mark.parametrize("kind, depth", NESTING_CASES, ids=[f"{k}-{d}-{i}" for i, (k, d) in enumerate(NESTING_CASES)])
def test_nested_files_are_one_line_or_still_valid(kind, depth, places, tmp_path):
    from hfsim.errors import HfsimError

    if kind.startswith("toml"):
        inner = "[" * depth + "]" * depth if kind == "toml-array" else "{a = " * depth + "1" + "}" * depth
        path = tmp_path / "c.toml"
        path.write_text(_campaign_text().replace("[output]\n", f"[output]\njunk = {inner}\n", 1))
        argv = ["campaign", "run", path, "--out", tmp_path / "c"]
        from hfsim.campaign.config import load_campaign as load
    else:
        import json

        data = json.loads(Path(places["region"]).read_text())
        inner = "[" * depth + "]" * depth if kind == "json-array" else '{"a": ' * depth + "1" + "}" * depth
        path = tmp_path / "region.json"
        path.write_text(json.dumps(data)[:-1] + f', "junk": {inner}}}')
        argv = ["validate", places["ds"], "--region", path, "--out", tmp_path / "v"]
        from hfsim.analysis import read_region as load
    try:
        load(path)
    except HfsimError:
        line = _one_line_exit_2(argv)
        assert path.name in line or "junk" in line, line
    else:
        pytest.skip("the nesting left a valid file")


def _design_damages():
    rng = random.Random(SEED + 4)
    hows = ("duplicate", "boolean", "text", "drop")
    return [(hows[i % 4], rng.randrange(6), rng.choice([".csv", ".parquet"])) for i in range(12)]


DESIGN_DAMAGES = _design_damages()


@pytest.mark.parametrize("how, column, suffix", DESIGN_DAMAGES,
                         ids=[f"{h}-{c}{s}-{i}" for i, (h, c, s) in enumerate(DESIGN_DAMAGES)])
def test_damaged_design_files_are_one_line_or_still_valid(how, column, suffix, tmp_path):
    """A design file with a factor column duplicated, made boolean or text, or dropped."""
    import pandas as pd

    from hfsim.design import read_design_file
    from hfsim.errors import HfsimError
    from hfsim.factors import FACTOR_NAMES

    name = FACTOR_NAMES[column]
    frame = pd.DataFrame({n: [0.3, 0.4, 0.35] for n in FACTOR_NAMES}).assign(pitch_observation_error_rad=[0.01, 0.0, 0.02])
    if how == "boolean":
        frame[name] = [True, False, True]
    elif how == "text":
        frame[name] = frame[name].map(str)
    elif how == "drop":
        frame = frame.drop(columns=name)
    path = tmp_path / f"points{suffix}"
    if how == "duplicate" and suffix == ".csv":
        text = frame.to_csv(index=False).splitlines()
        path.write_text("\n".join([text[0] + f",{name}"] + [line + ",0.3" for line in text[1:]]) + "\n")
    elif how == "duplicate":
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pandas(frame, preserve_index=False)
        pq.write_table(table.append_column(name, pa.array([0.3, 0.3, 0.3])), path)
    elif suffix == ".csv":
        frame.to_csv(path, index=False)
    else:
        frame.to_parquet(path, index=False)
    try:
        read_design_file(path)
    except HfsimError:
        line = _one_line_exit_2(["campaign", "run", _design_campaign(tmp_path, path.name), "--out", tmp_path / "d"])
        assert path.name in line and name in line, line
        assert not (tmp_path / "d").exists()
    else:  # a text column of a CSV is read as the numbers it holds
        pytest.skip("the damage left a valid file")
