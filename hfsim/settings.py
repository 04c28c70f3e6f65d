"""Settings as data: a setting is one field of a frozen dataclass, and a command line is built
from it.

Every setting is one field declared with :func:`setting`: its default, its flag (``--budget`` for
``budget``; a field with a unit suffix names its flag, ``fpm_m`` -> ``--fpm``), its help (where
``{default}`` shows the default), its unit, the argparse type that checks the text of the flag
and the check a Python caller's value passes. :func:`add_settings` adds the flags of a settings
class to a parser and :func:`from_args` builds the settings from the parsed namespace, so that
adding a setting is one field in one dataclass: the flag, its help, its default and the docs'
flag table (``python scripts/flags_doc.py``) follow.

A setting's error names its flag (``--budget must be >= the initial design (18 flights); got
10``), from the CLI and from Python alike: the message is raised once, with that name, and
never rewritten. :class:`Settings` is the base that checks every field when the settings are made.

The settings every flying verb shares (where flights run, the progress display) are
:class:`ExecutorSettings`. The study contract (:mod:`hfsim.studies.core`) builds on this module.
It imports nothing heavy: ``hfsim VERB --help`` builds every parser from it.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
from collections.abc import Callable
from dataclasses import MISSING, dataclass, field, fields
from typing import Any

from .cli_args import fpm, output_folder, size
from .errors import check_integer, check_number

__all__ = ["Setting", "Settings", "setting", "settings_of", "flag_of", "check_settings", "add_settings", "from_args",
           "MADE_BY", "ExecutorSettings", "add_executor_arguments", "executor_from_args", "out_setting", "config_setting",
           "fpm_setting", "SETTING_KEY",
           "Flag", "flag", "out_flag", "verbose_flag", "quiet_flag", "Part", "part", "add_command", "add_command_group",
           "command_group"]

SETTING_KEY = "hfsim.setting"
"""The key of a field's :class:`Setting` in its ``dataclasses.field`` metadata."""


@dataclass(frozen=True)
class Setting:
    """What a settings field says about itself: everything its flag and its docs are made from."""

    help: str
    """The flag's help; ``{default}`` is replaced by the field's default."""
    flag: str | None = None
    """The flag (default: ``--`` and the field's name with dashes); None with `positional`."""
    metavar: str | None = None
    type: Callable[[str], Any] | None = None
    """The argparse type: it parses the flag's text and refuses a bad one with the flag's name."""
    check: Callable[[str, Any], Any] | None = None
    """``check(flag, value) -> value`` for a Python caller's value (None is never checked)."""
    unit: str | None = None
    required: bool = False
    group: str | None = None
    """Settings of one group are mutually exclusive on the command line."""
    positional: bool = False
    switch: bool = False
    """A flag without a value (``store_true``)."""
    const: Any = None
    """Not None: the flag's value is optional, and this is its value when the flag is written alone."""
    choices: tuple | None = None
    """The values the flag accepts (argparse's ``choices``)."""
    aliases: tuple[str, ...] = ()
    """Other spellings of the flag (``--box`` for ``--region``)."""
    repeat: bool = False
    """A flag that may be written several times; its values are a tuple (default ``()``)."""
    cli: bool = True
    """False: a setting of Python callers only (no flag)."""


def setting(default: Any = MISSING, *, help: str, flag: str | None = None, metavar: str | None = None,  # noqa: A002
            type: Callable[[str], Any] | None = None, check: Callable[[str, Any], Any] | None = None,  # noqa: A002
            unit: str | None = None, required: bool = False, group: str | None = None,
            positional: bool = False, switch: bool = False, const: Any = None, choices: tuple | None = None,
            aliases: tuple[str, ...] = (), repeat: bool = False, cli: bool = True):
    """A settings field: ``runs: int = setting(500, help="Monte Carlo runs (default {default})",
    type=size("study-runs", 20), check=...)``."""
    meta = Setting(help=help, flag=flag, metavar=metavar, type=type, check=check, unit=unit, required=required,
                   group=group, positional=positional, switch=switch, const=const, choices=choices,
                   aliases=aliases, repeat=repeat, cli=cli)
    if switch and default is MISSING:
        default = False
    if repeat and default is MISSING:
        default = ()
    return field(default=default, metadata={SETTING_KEY: meta})


def settings_of(cls) -> list[tuple[dataclasses.Field, Setting]]:
    """The (field, setting) pairs of a settings class (or instance), in declaration order."""
    return [(f, f.metadata[SETTING_KEY]) for f in fields(cls) if SETTING_KEY in f.metadata]


def flag_of(cls, name: str) -> str:
    """The flag of the field `name` (``fpm_m`` -> ``--fpm``): the name its errors carry."""
    for f, s in settings_of(cls):
        if f.name == name:
            return _flag(f, s)
    raise KeyError(name)


def _flag(f: dataclasses.Field, s: Setting) -> str:
    if s.positional:
        return f.name.upper()
    return s.flag or "--" + f.name.replace("_", "-")


def check_settings(settings) -> None:
    """Run every field's check on its value (a settings class's ``__post_init__`` calls it);
    a checked value that the check normalises (a whole float to an int) is stored back."""
    for f, s in settings_of(settings):
        value = getattr(settings, f.name)
        if s.check is not None and value is not None:
            checked = s.check(_flag(f, s), value)
            if checked is not None and checked is not value:
                object.__setattr__(settings, f.name, checked)


class Settings:
    """The base of a settings dataclass: its fields are checked when it is made
    (:func:`check_settings`)."""

    def __post_init__(self):
        check_settings(self)


def _help(f: dataclasses.Field, s: Setting) -> str:
    default = f.default if f.default is not MISSING else None
    shown = f"{default:g}" if isinstance(default, float) else default
    return s.help.replace("{default}", str(shown))


def add_settings(parser: argparse.ArgumentParser, cls, *, skip: tuple[str, ...] = (),
                 only: tuple[str, ...] | None = None) -> None:
    """Add the flags of the settings class `cls` to `parser`, in its fields' order (a group's
    flags mutually exclusive): those named in `only` (default: all), but those in `skip`."""
    groups: dict[str, argparse._MutuallyExclusiveGroup] = {}
    for f, s in settings_of(cls):
        if not s.cli or f.name in skip or (only is not None and f.name not in only):
            continue
        target = parser
        if s.group is not None:
            if s.group not in groups:
                groups[s.group] = parser.add_mutually_exclusive_group()
            target = groups[s.group]
        default = None if f.default is MISSING else f.default
        names = (_flag(f, s), *s.aliases)
        if s.switch:
            _made_by(target.add_argument(*names, dest=f.name, action="store_true", help=_help(f, s)), cls)
            continue
        options: dict[str, Any] = {"help": _help(f, s), "metavar": s.metavar}
        if s.type is not None:
            options["type"] = s.type
        if s.const is not None:
            options.update(nargs="?", const=s.const)
        if s.choices is not None:
            options["choices"] = s.choices
        if s.repeat:
            options["action"] = "append"
            default = None  # argparse appends to a list of its own; from_args makes it a tuple
        if s.positional:
            if f.default is not MISSING:
                options.update(nargs="?", default=default)
            _made_by(target.add_argument(f.name, **options), cls)
        else:
            _made_by(target.add_argument(*names, dest=f.name, default=default, required=s.required, **options), cls)


MADE_BY = "hfsim_made_by"
"""The attribute of a parser's action that says what made it: the settings class of a setting's
flag, or ``Flag`` for one of the contract's hand-written flags (``--out``, ``--verbose``, ``--quiet``)."""


def _made_by(action: argparse.Action, maker) -> None:
    setattr(action, MADE_BY, maker)


def from_args(cls, args: argparse.Namespace, **extra):
    """The settings `cls` of the parsed namespace `args` (its flags' values), with `extra` fields."""
    values = {f.name: getattr(args, f.name) for f, s in settings_of(cls) if s.cli and hasattr(args, f.name)}
    for f, s in settings_of(cls):
        if s.repeat and f.name in values:
            values[f.name] = tuple(values[f.name] or ())
    values.update(extra)
    return cls(**values)


CONFIG_HELP = ("campaign TOML file or a shipped name: its population, scenario, aircraft and pilot "
               "(default: {default}, the Table 1 population)")


def config_setting(default: str = "paper", *, help: str = CONFIG_HELP):  # noqa: A002
    """The campaign config of a study (the positional ``CONFIG``): a campaign TOML file or a
    shipped name (a :class:`~hfsim.campaign.config.CampaignConfig` from Python)."""
    return setting(default, positional=True, metavar="CONFIG", help=help)


def _positive_m(flag: str, value):
    return check_number(flag, value, low=0.0, low_open=True, unit="m")


def fpm_setting(*, help: str):  # noqa: A002
    """The required flight performance margin ``--fpm M`` of a study (field ``fpm_m``), > 0. [m]"""
    return setting(flag="--fpm", required=True, type=fpm, metavar="M", unit="m", check=_positive_m, help=help)


def out_setting(default: Any = MISSING, *, help: str, required: bool = False, metavar: str = "DIR"):
    """The output folder of a study (``--out``), checked writable before any work is done."""
    return setting(default, help=help, metavar=metavar, type=output_folder("--out"), required=required)


# --- a verb's parser as data ------------------------------------------------------------------


@dataclass(frozen=True)
class Flag:
    """A hand-written flag of a command, not a setting: ``parser.add_argument(*names, **options)``."""

    names: tuple[str, ...]
    options: dict


def flag(*names: str, **options) -> Flag:
    """One :class:`Flag` (argparse's own words)."""
    return Flag(names, options)


def out_flag(help: str, **options) -> Flag:  # noqa: A002
    """The required output folder ``--out DIR``, checked writable before any work is done."""
    return flag("--out", **{"required": True, "metavar": "DIR", "type": output_folder("--out"), "help": help,
                            **options})


def verbose_flag(help: str = "log each step") -> Flag:  # noqa: A002
    """``--verbose``: log what the command does."""
    return flag("--verbose", action="store_true", help=help)


def quiet_flag(help: str = "no progress display") -> Flag:  # noqa: A002
    """``--quiet`` of a command that does not fly (a flying one has :class:`ExecutorSettings`'s)."""
    return flag("--quiet", action="store_true", help=help)


@dataclass(frozen=True)
class Part:
    """Some of the flags of a settings class (:func:`add_settings`'s `only` and `skip`)."""

    cls: type
    only: tuple[str, ...] | None = None
    skip: tuple[str, ...] = ()


def part(cls, *, only: tuple[str, ...] | None = None, skip: tuple[str, ...] = ()) -> Part:
    """The flags of `cls` named in `only` (default: all), but those in `skip`."""
    return Part(cls, only, skip)


def add_command(subparsers, name: str, *, help: str, description: str | None = None, flags=(),  # noqa: A002
                func: Callable | None = None) -> argparse.ArgumentParser:
    """The subcommand `name` of `subparsers`, its `flags` in order (a settings class: all its flags;
    a :class:`Part`: some of them; a :class:`Flag`: one hand-written flag), running `func`.

    Its description (``hfsim NAME --help``) is `description`, else the docstring of `func`: one
    text for the command's help and its function's."""
    if description is None and func is not None and func.__doc__:
        description = " ".join(inspect.cleandoc(func.__doc__).split())
    parser = subparsers.add_parser(name, help=help, description=description)
    for item in flags:
        if isinstance(item, Flag):
            _made_by(parser.add_argument(*item.names, **item.options), Flag)
        elif isinstance(item, Part):
            add_settings(parser, item.cls, only=item.only, skip=item.skip)
        else:
            add_settings(parser, item)
    if func is not None:
        parser.set_defaults(func=func)
    return parser


def command_group(name: str, *, help: str):  # noqa: A002
    """A decorator of a verb's ``register(subparsers)`` that adds its subcommands: the verb `name`
    of subcommands (:func:`add_command_group`, its description the docstring of ``register``),
    whose subparsers ``register`` is given."""

    def decorate(register: Callable) -> Callable:
        def register_group(subparsers) -> None:
            description = " ".join(inspect.cleandoc(register.__doc__ or help).split())
            register(add_command_group(subparsers, name, help=help, description=description))

        register_group.__doc__ = register.__doc__
        return register_group

    return decorate


def add_command_group(subparsers, name: str, *, help: str, description: str):  # noqa: A002
    """The verb `name` of subcommands (``hfsim NAME SUBCOMMAND``, one required): its subparsers."""
    parser = subparsers.add_parser(name, help=help, description=description)
    sub = parser.add_subparsers(dest=name.replace("-", "_") + "_command", metavar="SUBCOMMAND",
                                parser_class=type(parser))
    sub.required = True
    return sub


def _workers(flag: str, value):
    return check_integer(flag, value, minimum=1, maximum=4096)


@dataclass(frozen=True)
class ExecutorSettings(Settings):
    """Where a study's flights run, shared by every verb that flies: ``--workers N | --scheduler
    ADDR | --dask-local N``, ``--runs-per-task K`` and ``--quiet``."""

    workers: int | None = setting(None, help="local worker processes (default: one per core)", metavar="N",
                                  type=size("workers"), check=_workers, group="where")
    scheduler: str | None = setting(None, help="address of a Dask scheduler, tcp://HOST:PORT", metavar="ADDR",
                                    group="where")
    dask_local: int | None = setting(None, help="start a Dask LocalCluster of N workers", metavar="N",
                                     type=size("workers"), check=_workers, group="where")
    runs_per_task: int | None = setting(
        None, metavar="K", type=size("runs-per-task"),
        help="runs flown by one task of a worker (default: about 2 s of flying, at most a half of the runs per "
        "worker of each batch)")
    quiet: bool = setting(help="no progress display", switch=True)

    def executor(self):
        """The executor these settings ask for (not started)."""
        from .campaign.executors import make_executor  # heavy (dask); only when a verb flies

        return make_executor(workers=self.workers, scheduler=self.scheduler, dask_local=self.dask_local,
                             runs_per_task=self.runs_per_task)


def add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of :class:`ExecutorSettings`."""
    add_settings(parser, ExecutorSettings)


def executor_from_args(args: argparse.Namespace):
    """The executor the parsed :class:`ExecutorSettings` flags ask for (not started)."""
    return from_args(ExecutorSettings, args).executor()
