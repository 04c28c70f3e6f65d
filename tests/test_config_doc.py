"""docs/reference/config.md is complete: it is generated from the key table the readers use
(hfsim.config_keys), every key a reader accepts is a row of it, and every key of the shipped
files is documented."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from hfsim.config_doc import config_markdown
from hfsim.config_keys import FILES, key_names, section_names
from hfsim.errors import ConfigError

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "reference" / "config.md"


def test_the_page_is_what_the_key_table_generates():
    assert PAGE.read_text(encoding="utf-8") == config_markdown(), "run: python scripts/config_doc.py"


def test_every_row_says_what_the_key_is():
    for file, sections in FILES.items():
        for s in sections:
            assert s.help, (file, s.name)
            assert s.keys or s.generated_from, (file, s.name)
            for k in s.keys:
                assert k.type and k.help, (file, s.name, k.name)
                assert len({k.name for k in s.keys}) == len(s.keys), (file, s.name)


def test_the_readers_accept_the_table_keys_and_refuse_others():
    from hfsim.aircraft import _AIRCRAFT_KEYS, _ENVELOPE_KEYS, _OPTIONAL_ENVELOPE_KEYS, _SECTIONS, SYSTEM_SETTINGS
    from hfsim.scenario import SCENARIO_KEYS, scenario_from_dict

    assert SCENARIO_KEYS == {s: key_names("scenario", s) for s in section_names("scenario")}
    assert (_AIRCRAFT_KEYS, _ENVELOPE_KEYS + _OPTIONAL_ENVELOPE_KEYS, _SECTIONS) == (
        key_names("aircraft", "aircraft"), key_names("aircraft", "envelope"), section_names("aircraft"))
    assert set(SYSTEM_SETTINGS) <= set(section_names("aircraft"))  # the systems' sections are documented
    with pytest.raises(ConfigError, match=r"unknown key in \[trim\] 'altitude_ft'"):
        scenario_from_dict({"trim": {"altitude_ft": 3000}})
    # a scenario's defaults are the table's
    assert scenario_from_dict({}).altitude_m == 3000.0


def _keys(table: dict, prefix: str = "") -> set[str]:
    return {f"{prefix}{k}" for k in table}


def test_every_key_of_the_shipped_files_is_documented():
    shipped = {
        "campaign": [ROOT / "data" / "campaigns" / "paper.toml"],
        "scenario": sorted((ROOT / "data" / "scenarios").glob("*.toml")),
        "aircraft": sorted((ROOT / "aircraft").glob("*.toml")),
        "variants": sorted((ROOT / "data" / "variants").glob("*.toml")),
    }
    for file, paths in shipped.items():
        for path in paths:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
            for section, table in data.items():
                assert section in section_names(file), (path.name, section)
                keys = next(s for s in FILES[file] if s.name == section)
                if keys.generated_from:
                    continue
                rows = table.values() if keys.named else [table]
                for row in rows:
                    if not isinstance(row, dict):
                        continue
                    unknown = set(row) - set(keys.names)
                    assert not unknown, (path.name, section, unknown)
