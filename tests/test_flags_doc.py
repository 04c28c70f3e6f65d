"""docs/guide/flags.md is what hfsim.flags_doc generates, and every size flag has its bound there."""

from __future__ import annotations

from pathlib import Path

from hfsim.cli_args import SIZE_LIMITS
from hfsim.flags_doc import FLAG_MODES, flags_markdown, verb_parsers

PAGE = Path(__file__).resolve().parent.parent / "docs" / "guide" / "flags.md"
NOT_SIZES = {"seed", "run_id"}
"""Integer flags that are not sizes: a seed (bounded by 2**63 - 1) and a run id (an index)."""


def test_the_flags_page_is_generated_from_the_parsers():
    assert PAGE.read_text(encoding="utf-8") == flags_markdown(), "run: python scripts/flags_doc.py"


def _sections(page: str) -> dict[str, str]:
    parts = page.split("\n## `")[1:]
    return {"hfsim " + part.split("`", 1)[0].removeprefix("hfsim "): part for part in parts}


def test_every_integer_flag_of_every_verb_is_a_size_with_its_bound_on_the_page():
    sections = _sections(PAGE.read_text(encoding="utf-8"))
    sizes = 0
    for verb, parser in verb_parsers().items():
        for action in parser._actions:
            if getattr(action.type, "minimum", None) is None or action.dest in NOT_SIZES:
                continue  # not an integer flag
            flag = max(action.option_strings, key=len)
            name = getattr(action.type, "size_limit", None)
            assert name in SIZE_LIMITS, f"{verb} {flag} is an integer without a size bound"
            row = next(line for line in sections[verb].splitlines() if line.startswith(f"| `{action.option_strings[0]}`"))
            assert f"| {SIZE_LIMITS[name].maximum} (`{name}`) |" in row, row
            sizes += 1
    assert sizes >= 25  # runs, candidates, n, per-level, trajectories, budget, validation runs, workers, ...
    for name, limit in SIZE_LIMITS.items():
        assert f"| `{name}` | {limit.maximum} | {limit.means} |" in PAGE.read_text(encoding="utf-8")


def test_the_modes_name_flags_that_exist():
    parsers = verb_parsers()
    for verb, modes in FLAG_MODES.items():
        flags = {s for a in parsers[verb]._actions for s in a.option_strings}
        assert set(modes) <= flags, (verb, set(modes) - flags)
