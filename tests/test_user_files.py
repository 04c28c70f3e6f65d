"""The readers of a user's files (TOML configs, region, box and baseline JSON): every failure of the
parser, a nesting too deep for it included, is one ConfigError naming the file; a region or box
file says what it is (``format``)."""

from __future__ import annotations

import json

import pytest

from hfsim.errors import ConfigError
from hfsim.files import read_json, read_toml


@pytest.mark.parametrize("text", ["junk = " + "[" * 20_000 + "]" * 20_000, "junk = " + "{a = " * 20_000 + "1" + "}" * 20_000])
def test_a_toml_nested_too_deep_is_one_line(tmp_path, text):
    path = tmp_path / "c.toml"
    path.write_text(text + "\n")
    with pytest.raises(ConfigError, match=rf"^campaign file '{path}' is not TOML hfsim reads: it is nested too deep$"):
        read_toml(path, "campaign")


def test_a_toml_parser_failure_is_one_line(tmp_path):
    path = tmp_path / "c.toml"
    path.write_bytes(b"a = 1\nb = \xff\n")
    with pytest.raises(ConfigError, match=r"is not UTF-8 text \(byte 10\); TOML files must be UTF-8$"):
        read_toml(path, "campaign")
    path.write_text("a = [1,\n")
    with pytest.raises(ConfigError, match=r"^campaign file .* is not valid TOML: "):
        read_toml(path, "campaign")
    with pytest.raises(ConfigError, match=r"^campaign file .*nowhere.toml' does not exist$"):
        read_toml(tmp_path / "nowhere.toml", "campaign")


@pytest.mark.parametrize("text", ["[" * 100_000, '{"a": ' * 100_000])
def test_a_json_nested_too_deep_is_one_line(tmp_path, text):
    path = tmp_path / "r.json"
    path.write_text(text)
    with pytest.raises(ConfigError, match=r"^region file .* is not JSON hfsim reads: it is nested too deep$"):
        read_json(path, "region file")


def test_a_json_parser_failure_is_one_line(tmp_path):
    path = tmp_path / "r.json"
    path.write_text('{"a": 1,,}')
    with pytest.raises(ConfigError, match=r"^region file .* is not valid JSON: Expecting property name"):
        read_json(path, "region file")
    path.write_bytes(b'{"a": "\xc3"}')
    with pytest.raises(ConfigError, match=r"is not UTF-8 text \(byte 7\); JSON files must be UTF-8$"):
        read_json(path, "region file")


def test_region_and_box_files_must_say_their_format(tmp_path):
    from hfsim.analysis import paper_region, read_region
    from hfsim.analysis.boxes import read_box

    data = json.loads(paper_region().write(tmp_path / "region.json").read_text())
    assert read_region(tmp_path / "region.json").name == "paper"
    data.pop("format")
    (tmp_path / "no-format.json").write_text(json.dumps(data))
    with pytest.raises(ConfigError, match=r"""^region file 'no-format.json' must have "format": "hfsim-region" or """
                       r""""hfsim-box" \(a hand-written box: "hfsim-box"\); got no format key$"""):
        read_region(tmp_path / "no-format.json")
    (tmp_path / "box.json").write_text(json.dumps({"limits": {"dwell_time_s": [0.1, 0.4]}}))
    with pytest.raises(ConfigError, match=r"""^box file 'box.json' must have "format": "hfsim-box"; got no format key$"""):
        read_box(tmp_path / "box.json")
    with pytest.raises(ConfigError, match=r"^region file 'box.json' must have"):
        read_region(tmp_path / "box.json")
