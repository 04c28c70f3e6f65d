"""The exceptions of hfsim.

Every mistake a user can make (a bad value in a TOML file, an unknown name, a missing file)
raises a `HfsimError`; the command line prints its message on one line and exits with code 2.
Anything else escaping the library is a bug.

Messages follow one template, built by :func:`must_be`::

    campaign.factors.dwell_time_s.sigma must be > 0; got -0.2
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping

__all__ = [
    "HfsimError",
    "ConfigError",
    "UnknownNameError",
    "TrimError",
    "DatasetError",
    "must_be",
    "unknown_name",
    "check_table",
    "check_name",
    "check_integer",
]


class HfsimError(Exception):
    """Base class of every error that is the user's to fix."""


class ConfigError(HfsimError, ValueError):
    """A configuration value (TOML, CLI flag or Python argument) is invalid."""


class UnknownNameError(ConfigError, KeyError):
    """A name (aircraft, scenario, factor, ...) is not one hfsim knows."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class TrimError(HfsimError):
    """JSBSim could not trim the aircraft at the requested point."""


class DatasetError(HfsimError):
    """A folder is not an hfsim dataset, or does not hold what an analysis needs."""


def must_be(field: str, requirement: str, got: object) -> ConfigError:
    """Build the one-line error ``<field> must be <requirement>; got <got>``."""
    return ConfigError(f"{field} must be {requirement}; got {got!r}")


def unknown_name(kind: str, name: str, known: Iterable[str]) -> UnknownNameError:
    """Build ``unknown <kind> 'x'; did you mean 'y'?`` (or the list of known names)."""
    known = sorted(known)
    close = difflib.get_close_matches(name, known, n=1)
    if close:
        hint = f"did you mean {close[0]!r}?"
    else:
        hint = "known: " + (", ".join(repr(k) for k in known) if known else "none")
    return UnknownNameError(f"unknown {kind} {name!r}; {hint}")


# --- the checks of one configuration value that several readers share -------------------------

def check_table(field: str, value: object) -> dict:
    """A TOML table (a mapping), as a dict."""
    if not isinstance(value, Mapping):
        raise must_be(field, "a table", value)
    return dict(value)


def check_name(field: str, value: object) -> str:
    """A non-empty string (a name or a path)."""
    if value is None:
        raise must_be(field, "given", None)
    if not isinstance(value, str) or not value.strip():
        raise must_be(field, "a non-empty string", value)
    return value


def check_integer(field: str, value: object, *, minimum: int) -> int:
    """An integer >= `minimum` (a float with an integer value is taken)."""
    if value is None:
        raise must_be(field, "given", None)
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise must_be(field, f"an integer >= {minimum}", value)
    return int(value)
