"""The study contract (hfsim.studies.core): one field makes the flag, its help, its default and
the check a Python caller's value passes, with one error message for both."""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import pytest

from hfsim.cli_args import size
from hfsim.errors import ConfigError, check_integer
from hfsim.studies.core import ExecutorSettings, Settings, add_settings, flag_of, from_args, setting, settings_of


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


def _leaf_parsers(parser, prog=""):
    """(prog, parser) of every command that runs (``hfsim campaign status``, ...)."""
    groups = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not groups:
        yield prog, parser
    for group in groups:
        for name, sub in group.choices.items():
            yield from _leaf_parsers(sub, f"{prog} {name}".strip())


def test_every_verb_is_built_from_the_contract():
    """Every flag of every command is a settings field (add_settings), or one of the contract's
    own hand-written flags --out, --verbose, --quiet: no verb adds an argparse argument by hand."""
    from hfsim.cli import build_parser
    from hfsim.settings import MADE_BY, Flag

    leaves = dict(_leaf_parsers(build_parser()))
    assert {"fly", "campaign run", "campaign status", "boundary run", "boundary predict", "reliability run",
            "aircraft list", "aircraft check", "study", "robustness"} <= set(leaves)
    for prog, parser in leaves.items():
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            maker = getattr(action, MADE_BY, None)
            assert maker is not None, f"hfsim {prog}: {action.option_strings or action.dest} is hand-built"
            if maker is Flag:
                assert action.dest in ("out", "verbose", "quiet"), f"hfsim {prog}: {action.dest} is a Flag"
            else:
                assert issubclass(maker, Settings) and action.dest in {f.name for f, _ in settings_of(maker)}
