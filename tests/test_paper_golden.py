"""The golden of `hfsim paper`'s numbers: every number of its report (tables, verdicts,
intervals), as `hfsim.studies.paper.report.golden_numbers` reads them from the stages' files,
must stay exactly as recorded in tests/golden/paper.json. It is the yardstick of every refactor:
a change that moves a number on purpose regenerates the file and says in its note what moved.

Regenerate (the whole study on its defaults: 2 to 8 minutes on 2 cores, by the machine's load):

    python scripts/paper_golden.py /tmp/paper-golden

which runs `hfsim paper --out /tmp/paper-golden` and writes golden_numbers of it to the file.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cli_helpers import run_hfsim
from hfsim.studies.paper.report import GOLDEN_SECTIONS, golden_numbers

GOLDEN = Path(__file__).parent / "golden" / "paper.json"


def _differences(want, got, path="") -> list[str]:
    """Where two JSON values differ, as 'path: golden -> now' lines (exact comparison)."""
    if isinstance(want, dict) and isinstance(got, dict):
        out = [f"{path}/{k}: missing now" for k in want if k not in got]
        out += [f"{path}/{k}: new" for k in got if k not in want]
        for k in want:
            if k in got:
                out += _differences(want[k], got[k], f"{path}/{k}")
        return out
    if isinstance(want, list) and isinstance(got, list) and len(want) == len(got):
        return [d for i, (a, b) in enumerate(zip(want, got)) for d in _differences(a, b, f"{path}[{i}]")]
    return [] if want == got and type(want) is type(got) else [f"{path}: {want!r} -> {got!r}"]


DATA_KEYED = ("status_counts", "departure_reasons", "cv_scores")
"""Dicts of the golden whose keys are data (the statuses and departure reasons a run saw, the k tried)."""


def _shape(value, key=None):
    """The keys of a golden, down through dicts and into the first row of each list of rows."""
    if isinstance(value, dict) and key not in DATA_KEYED:
        return {k: _shape(v, k) for k, v in value.items()}
    if isinstance(value, list) and value and isinstance(value[0], dict):
        return [_shape(value[0])]
    return None


def test_differences_are_exact():
    assert _differences({"a": [1.0, {"b": 0.1 + 0.2}]}, {"a": [1.0, {"b": 0.3}]}) == [
        "/a[1]/b: 0.30000000000000004 -> 0.3"]
    assert _differences({"a": 1}, {"a": 1.0})  # an int that became a float is a change
    assert _differences({"a": 1, "b": 2}, {"a": 1, "c": 2}) == ["/b: missing now", "/c: new"]


def test_golden_file_has_every_section():
    golden = json.loads(GOLDEN.read_text())
    assert tuple(golden) == GOLDEN_SECTIONS
    assert golden["campaign"]["runs"] == 500  # the defaults
    assert {r["region"] for r in golden["validations"]} == {"prim", "paper", "oblique"}


@pytest.mark.slow
@pytest.mark.jsbsim
def test_paper_defaults_reproduce_the_golden(tmp_path):
    out = tmp_path / "paper"
    proc = run_hfsim("paper", "--out", out, "--quiet", timeout=3600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    now = json.loads(json.dumps(golden_numbers(out)))  # through JSON, as the golden was written
    moved = _differences(json.loads(GOLDEN.read_text()), now)
    assert not moved, "hfsim paper's numbers moved (see this file's docstring to regenerate):\n" + "\n".join(moved)


@pytest.fixture(scope="module")
def small_study(tmp_path_factory):
    """A paper-shaped folder (campaign, tornado, analysis, sensitivity, validation) from the
    robustness study's default variant on linear fake flights: the same stages' files, no JSBSim."""
    from studies.test_robustness import FAST, fake_variants

    from hfsim.campaign import InlineExecutor
    from hfsim.studies.robustness.study import run_robustness

    tmp = tmp_path_factory.mktemp("small-paper")
    variants = tmp / "variants.toml"
    variants.write_text('[variants.default]\ndescription = "as shipped"\n')
    with InlineExecutor() as ex:
        run_robustness(fake_variants(variants), tmp / "study", ex, runs=120, validation_runs=20, quiet=True,
                       analysis_options=FAST)
    return tmp / "study" / "variants" / "default"


@pytest.mark.slow
def test_golden_extraction_of_a_small_run_has_the_golden_keys(small_study):
    golden = json.loads(GOLDEN.read_text())
    small = json.loads(json.dumps(golden_numbers(small_study)))
    assert tuple(small) == GOLDEN_SECTIONS
    want, got = _shape(golden), _shape(small)
    for section in GOLDEN_SECTIONS:
        if got[section] is None or section in ("region_files", "validations"):
            continue  # a stage the small study has no file of, or fewer regions (checked below)
        assert got[section] == want[section], section
    assert set(got["region_files"]) == set(want["region_files"])
    assert got["validations"] == want["validations"]  # the same columns, for the regions it flew
    assert small["campaign"]["runs"] == 120 and small["tornado"]["rows"]
