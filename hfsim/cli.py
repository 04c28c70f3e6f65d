"""The `hfsim` command line: ``hfsim fly | campaign | tornado | analyze | validate | paper``.

Each command lives beside the code it drives and registers itself here through a module-level
``register(subparsers)`` that adds its parser and sets ``func`` (a callable taking the parsed
namespace and returning an exit code). A user's mistake (`HfsimError`) is printed on one line
and exits 2; argparse's own errors are one line and exit 2 too.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import signal
import sys
import threading
import warnings

from . import __version__
from .errors import HfsimError, Terminated

# module that registers each command, in the order `hfsim --help` lists them
COMMAND_MODULES = (
    "hfsim.fly_cli",
    "hfsim.campaign.cli",
    "hfsim.studies.tornado.cli",
    "hfsim.analysis.cli",
    "hfsim.studies.validation",
    "hfsim.studies.gsa.cli",
    "hfsim.studies.boundary.cli",
    "hfsim.studies.reliability.cli",
    "hfsim.studies.robustness.cli",
    "hfsim.studies.paper.cli",
    "hfsim.studies.identify.cli",
    "hfsim.studies.aircraft_check.cli",
)


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (the command and the message) and exit 2; the
    deepest verb's name is kept (``hfsim campaign run``), so that a user's mistake found after
    parsing names the same verb as a parse error."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message}\n")

    def parse_known_args(self, args=None, namespace=None):
        namespace, extras = super().parse_known_args(args, namespace)
        if not hasattr(namespace, "verb") or len(self.prog) > len(namespace.verb):
            namespace.verb = self.prog
            if not self._subparsers:  # the verb's own parser: record the flags written
                namespace.given = self._flags_given(sys.argv[1:] if args is None else args)
        return namespace, extras

    def _flags_given(self, args) -> dict[str, str]:
        """{dest: flag} of the optional arguments written in `args`, found by parsing them again
        with every default suppressed (so that a flag written at its default value counts)."""
        saved = [(action, action.default) for action in self._actions]
        defaults, self._defaults = self._defaults, {}
        try:
            for action in self._actions:
                action.default = argparse.SUPPRESS
            written, _ = argparse.ArgumentParser.parse_known_args(self, list(args), argparse.Namespace())
        finally:
            for action, default in saved:
                action.default = default
            self._defaults = defaults
        flags = {a.dest: max(a.option_strings, key=len) for a in self._actions if a.option_strings}
        return {dest: flags[dest] for dest in vars(written) if dest in flags}


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="hfsim",
        description="Human-factors flight-simulation studies on JSBSim (Yang et al. 2014).",
    )
    parser.add_argument("--version", action="version", version=f"hfsim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    for module_name in COMMAND_MODULES:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:  # a command whose module is not built yet
            if exc.name == module_name:
                continue
            raise
        module.register(sub)
    return parser


def clear_progress_bars() -> None:
    """Clear every progress bar still drawn (tqdm's, where one was imported), so that what is
    printed next starts on a line of its own."""
    tqdm_module = sys.modules.get("tqdm")
    if tqdm_module is None:
        return
    for bar in list(getattr(tqdm_module.tqdm, "_instances", ())):
        bar.leave = False  # closing clears its line instead of leaving it
        bar.close()


def print_error(verb: str, exc: BaseException) -> None:
    """The one line of a user's mistake: any bar cleared first, the message on one line."""
    clear_progress_bars()
    text = " ".join(line.strip() for line in str(exc).splitlines() if line.strip())  # never over lines
    print(f"{verb}: error: {text}", file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    logging.basicConfig(
        level=logging.INFO if getattr(args, "verbose", False) else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    warnings.formatwarning = _one_line_warning  # a library warning (an untuned airframe): one line on stderr
    if threading.current_thread() is threading.main_thread():  # SIGTERM is stopped like Ctrl-C
        signal.signal(signal.SIGTERM, _terminated)
    try:
        return int(args.func(args) or 0)
    except HfsimError as exc:
        print_error(args.verb, exc)
        return 2
    except Terminated:
        print(f"{args.verb}: terminated (SIGTERM); what finished is kept: run the same command to resume",
              file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print(f"{args.verb}: interrupted", file=sys.stderr)
        return 130


def _one_line_warning(message, category, filename, lineno, line=None) -> str:
    return f"hfsim: warning: {message}\n"


def _terminated(signum, frame):
    raise Terminated()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
