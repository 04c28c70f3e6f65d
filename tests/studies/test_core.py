"""The study contract (hfsim.studies.core): one field makes the flag, its help, its default and
the check a Python caller's value passes, with one error message for both."""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import pytest

from hfsim.cli_args import size
from hfsim.errors import ConfigError, check_integer
from hfsim.studies.core import ExecutorSettings, Settings, add_settings, flag_of, from_args, setting


@dataclass(frozen=True)
class _Settings(Settings):
    runs: int = setting(30, metavar="N", type=size("study-runs", 20),
                        check=lambda f, v: check_integer(f, v, minimum=20), help="runs (default {default})")
    margin_m: float | None = setting(None, flag="--margin", unit="m", help="a margin [m]", group="g")
    fraction: float = setting(0.5, help="a fraction (default {default})", group="g")
    loud: bool = setting(switch=True, help="say more")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="t", exit_on_error=False)
    add_settings(parser, _Settings)
    return parser


def test_one_field_makes_the_flag_its_help_and_its_default():
    parser = _parser()
    actions = {a.dest: a for a in parser._actions}
    assert actions["runs"].option_strings == ["--runs"] and actions["runs"].default == 30
    assert actions["runs"].help == "runs (default 30)"
    assert actions["margin_m"].option_strings == ["--margin"]  # the unit suffix is the field's, not the flag's
    assert actions["fraction"].help == "a fraction (default 0.5)"
    assert actions["loud"].default is False
    settings = from_args(_Settings, parser.parse_args(["--runs", "40", "--margin", "3", "--loud"]))
    assert settings == _Settings(runs=40, margin_m="3", loud=True)
    assert from_args(_Settings, parser.parse_args([])) == _Settings()


def test_a_group_is_mutually_exclusive():
    with pytest.raises(argparse.ArgumentError, match="not allowed with argument"):
        _parser().parse_args(["--margin", "3", "--fraction", "0.2"])


def test_the_error_names_the_flag_for_the_cli_and_for_python():
    with pytest.raises(ConfigError, match=r"^--runs must be an integer >= 20; got 3$"):
        _Settings(runs=3)
    assert flag_of(_Settings, "margin_m") == "--margin"
    from hfsim.studies.paper import PaperSettings

    with pytest.raises(ConfigError, match=r"^--fpm must be a finite number > 0 \[m\]; got -1$"):
        PaperSettings(fpm_m=-1)
    with pytest.raises(ConfigError, match=r"^--workers must be an integer >= 1 and <= 4096; got 0$"):
        ExecutorSettings(workers=0)
