"""The README stays true: its schema, glossary and quick start match the code and CI."""

from __future__ import annotations

import re
from pathlib import Path

from hfsim.factors import FACTORS
from hfsim.schema import RUN_COLUMNS, TRAJECTORY_COLUMNS

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def test_every_dataset_column_is_documented_with_its_unit():
    for columns in (RUN_COLUMNS, TRAJECTORY_COLUMNS):
        for name, (arrow_type, unit, _) in columns.items():
            row = re.search(rf"^\| `{name}` \| {arrow_type} \| ([^|]+) \|", README, re.M)
            assert row, name
            if name not in FACTORS and unit:
                assert row.group(1).strip() == unit, (name, row.group(1))


def test_glossary_names_every_factor_with_symbol_and_unit():
    for name, factor in FACTORS.items():
        assert re.search(rf"^\| `{name}` \| {re.escape(factor.symbol)} \| {factor.unit} \|", README, re.M), name


def test_ci_runs_the_readme_test_command():
    command = 'pip install ".[test]" && python -m pytest'
    assert command in README
    assert command in (ROOT / ".ci" / "run").read_text()
    assert "pip install . && hfsim paper --out out/paper" in README


def test_every_figure_the_readme_shows_exists():
    for src in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", README):
        assert (ROOT / src).is_file(), src
