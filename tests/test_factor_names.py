"""One name per factor everywhere (issue 23): each of the six factors is shown by its column name,
its display name (``Factor.label``) or the paper's symbol, and by no other name, in the README,
the docs, the reports' and figures' text builders, the CLI help and the error messages."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from hfsim.factors import FACTOR_NAMES, FACTORS

ROOT = Path(__file__).resolve().parents[1]

RETIRED = {
    "dwell_time_s": (r"\bfixation time\b", r"\bscan dwell time\b", r"\bdwell duration\b"),
    "pitch_observation_error_rad": (r"\bpitch misreading\b", r"\bmisread pitch\b", r"\bpitch reading error\b",
                                    r"\battitude observation error\b", r"\bpitch perception error\b"),
    "altitude_observation_error_m": (r"\baltitude misreading\b", r"\baltitude reading error\b",
                                     r"\baltitude perception error\b"),
    "altitude_threshold_m": (r"perceptive[- ]criticality", r"\baltitude threshold\b", r"(?<!altitude )\bperception threshold\b",
                             r"\bperceptual threshold\b", r"\bdetection threshold\b", r"\baltitude dead ?band\b"),
    "reaction_time_s": (r"\bresponse time\b", r"\breaction delay\b"),
    "elevator_motor_error_deg": (r"(?<!elevator )\bmotor error\b", r"\bmisplaced stick\b", r"\bstick error\b"),
}
"""Names the factors went by before, as patterns that no text may use."""


def _texts():
    files = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md")), *sorted((ROOT / "hfsim").rglob("*.py")),
             *sorted((ROOT / "scripts").glob("*.py")), *sorted((ROOT / "data").rglob("*.toml"))]
    for path in files:
        yield path.relative_to(ROOT), path.read_text(encoding="utf-8")


def test_each_factor_has_one_display_name_and_its_symbol():
    labels = [FACTORS[n].label for n in FACTOR_NAMES]
    symbols = [FACTORS[n].symbol for n in FACTOR_NAMES]
    assert len(set(labels)) == len(set(symbols)) == 6
    assert FACTORS["altitude_threshold_m"].label == "altitude perception threshold"
    for name in FACTOR_NAMES:
        f = FACTORS[name]
        assert f.axis_label == f"{f.label} {f.symbol} [{f.unit}]"  # what the tornado and robustness figures show


def test_no_text_calls_a_factor_by_a_retired_name():
    found = []
    for rel, text in _texts():
        flat = re.sub(r"\s+", " ", text)  # a name broken over two lines counts
        for name, patterns in RETIRED.items():
            for pattern in patterns:
                for m in re.finditer(pattern, flat, flags=re.IGNORECASE):
                    found.append(f"{rel}: {m.group(0)!r} for {FACTORS[name].label!r}")
    assert not found, "\n".join(found)


def test_the_fly_help_and_the_readme_name_each_factor_by_its_display_name():
    from cli_helpers import run_hfsim

    proc = run_hfsim("fly", "--help")
    assert proc.returncode == 0
    help_text = re.sub(r"\s+", " ", proc.stdout)
    readme = re.sub(r"\s+", " ", (ROOT / "README.md").read_text())
    for name in FACTOR_NAMES:
        f = FACTORS[name]
        assert f"{f.label} {f.symbol} [{f.unit}]" in help_text, name
    assert "altitude perception threshold" in readme


@pytest.mark.parametrize("symbol", [FACTORS[n].symbol for n in FACTOR_NAMES])
def test_the_papers_symbols_stay_accepted_as_aliases(symbol):
    from hfsim.studies.identify.run import FACTOR_ALIASES

    assert FACTORS[FACTOR_ALIASES[symbol]].symbol == symbol
