"""The docs stay true and findable: the dataset reference matches the schema, the README stays
short and runnable, every verb has its guide page with its flags, and every link resolves."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from hfsim.cli import build_parser
from hfsim.factors import FACTORS
from hfsim.schema import RUN_COLUMNS, TRAJECTORY_COLUMNS

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
DATASET = (ROOT / "docs" / "reference" / "dataset.md").read_text()
PAGES = sorted([ROOT / "README.md", ROOT / "CONTRIBUTING.md", *(ROOT / "docs").rglob("*.md")])

LAYOUT = ["docs/results.md", "docs/model.md", "docs/reference/dataset.md", "docs/reference/config.md",
          "docs/operations.md", "docs/benchmarks.md", "docs/architecture.md", "docs/guide/flags.md",
          "CONTRIBUTING.md"]
"""The fixed layout of the docs (issue 20), each page linked from the README."""

ELSEWHERE = {"docs/operations.md", "docs/guide/flags.md"}
"""Pages of the layout written on other branches of the same issue: a link to one of them may
dangle until that branch is merged (once the file exists, its links and anchors are checked)."""

LINK = re.compile(r"(!?)\[[^\]]*\]\(([^)\s]+)\)")


def _verbs() -> dict[str, argparse.ArgumentParser]:
    for action in build_parser()._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    raise AssertionError("hfsim has no verbs")


def _parsers(parser: argparse.ArgumentParser):
    """A verb's parser and those of its modes (``campaign run``, ``gsa sobol``, ...)."""
    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                yield from _parsers(sub)


def _anchors(text: str) -> set[str]:
    """GitHub's anchors of a page's headings: lower case, punctuation dropped, spaces to '-'."""
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    return {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-")
            for h in re.findall(r"^#{1,6} (.+)$", text, re.M)}


# --- the dataset reference is the schema ----------------------------------------------------------

def test_every_dataset_column_is_documented_with_its_type_and_unit():
    for columns in (RUN_COLUMNS, TRAJECTORY_COLUMNS):
        for name, (arrow_type, unit, _) in columns.items():
            row = re.search(rf"^\| `{name}` \| {arrow_type} \| ([^|]+) \|", DATASET, re.M)
            assert row, name
            if name not in FACTORS and unit:
                assert row.group(1).strip() == unit, (name, row.group(1))
    documented = set(re.findall(r"^\| `(\w+)` \| (?:int|float|string|double|bool)", DATASET, re.M))
    assert documented == set(RUN_COLUMNS) | set(TRAJECTORY_COLUMNS)  # and no column the schema lacks


def test_glossary_names_every_factor_with_symbol_and_unit():
    for name, factor in FACTORS.items():
        assert re.search(rf"^\| `{name}` \| {re.escape(factor.symbol)} \| {factor.unit} \|", DATASET, re.M), name


# --- the README ---------------------------------------------------------------------------------

def test_readme_is_short():
    assert len(README.splitlines()) <= 200


def test_ci_runs_the_readme_test_command():
    command = 'pip install ".[test]" && python -m pytest'
    assert command in README
    assert command in (ROOT / ".ci" / "run").read_text()
    assert "pip install . && hfsim paper --out out/paper" in README


@pytest.mark.parametrize("term, meaning", [("FPI", "flight performance index"), ("FPM", "flight performance margin"),
                                           ("FPL", "flight performance level")])
def test_readme_defines_each_term_at_its_first_use(term, meaning):
    first = re.search(rf"\b{term}\b", README)
    assert first and README[first.start():first.start() + len(term) + 40].startswith(f"{term}**, the {meaning}")


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_python_imports_of_the_docs_exist(page):
    blocks = re.findall(r"```python\n(.*?)```", page.read_text(), re.S)
    imports = [line for b in blocks for line in b.splitlines() if line.startswith(("from hfsim", "import hfsim"))]
    if page.name == "README.md":
        assert imports
    exec("\n".join(imports), {})


def test_readme_links_the_layout_and_every_verb():
    targets = {t.split("#")[0] for _, t in LINK.findall(README)}
    for page in LAYOUT:
        assert page in targets, page
    for verb in _verbs():
        assert f"docs/guide/{verb}.md" in targets, verb


# --- one guide page per verb, with its flags ------------------------------------------------------

@pytest.mark.parametrize("verb", list(_verbs()))
def test_every_verb_has_a_guide_page_with_every_flag(verb):
    page = ROOT / "docs" / "guide" / f"{verb}.md"
    assert page.is_file(), page
    text = page.read_text()
    assert "## Modes and flags" in text and "(flags.md)" in text  # the bounds are on the flags page
    for parser in _parsers(_verbs()[verb]):
        for action in parser._actions:
            for option in action.option_strings:
                if option not in ("-h", "--help"):
                    assert f"`{option}" in text, (verb, parser.prog, option)


# --- links and figures ----------------------------------------------------------------------------

@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_link_and_figure_resolves(page):
    text = page.read_text()
    for bang, target in LINK.findall(re.sub(r"```.*?```", "", text, flags=re.S)):
        if re.match(r"[a-z]+:", target):  # a web address
            continue
        path, _, anchor = target.partition("#")
        resolved = (page.parent / path).resolve() if path else page
        name = resolved.relative_to(ROOT).as_posix() if resolved.is_relative_to(ROOT) else str(resolved)
        if not resolved.exists() and name in ELSEWHERE:
            continue
        assert resolved.exists(), (page.name, target)
        if bang:
            assert resolved.suffix == ".png", (page.name, target)
        if anchor:
            assert resolved.suffix == ".md", (page.name, target)
            assert anchor in _anchors(resolved.read_text()), (page.name, target)


def test_every_docs_figure_names_the_command_that_made_it():
    for page in PAGES:
        text = page.read_text()
        for match in re.finditer(r"!\[[^\]]*\]\([^)]+\)", text):
            after = text[match.end():match.end() + 300]
            assert re.search(r"Made by `hfsim [^`]+`", after), (page.name, match.group(0))


def test_every_docs_page_is_reachable_from_the_readme():
    seen, todo = set(), [ROOT / "README.md"]
    while todo:
        page = todo.pop()
        if page in seen or not page.is_file() or page.suffix != ".md":
            continue
        seen.add(page)
        for _, target in LINK.findall(page.read_text()):
            if not re.match(r"[a-z]+:", target) and target.split("#")[0]:
                todo.append((page.parent / target.split("#")[0]).resolve())
    missing = [str(p.relative_to(ROOT)) for p in PAGES if p.resolve() not in seen]
    assert not missing, missing
