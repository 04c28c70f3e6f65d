"""The exceptions of hfsim.

Every mistake a user can make (a bad value in a TOML file, an unknown name, a missing file)
raises a `HfsimError`; the command line prints its message on one line and exits with code 2.
Anything else escaping the library is a bug.

Messages follow one template, built by :func:`must_be`::

    campaign.factors.dwell_time_s.sigma must be a finite number > 0; got -0.2
"""

from __future__ import annotations

import difflib
import math
import numbers
import os
from collections.abc import Iterable, Mapping
from pathlib import Path

__all__ = [
    "HfsimError",
    "ConfigError",
    "UnknownNameError",
    "TrimError",
    "DatasetError",
    "must_be",
    "unknown_name",
    "check_table",
    "check_optional_object",
    "check_name",
    "check_integer",
    "check_number",
    "check_output_folder",
    "check_file_name",
    "Terminated",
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


class Terminated(KeyboardInterrupt):
    """SIGTERM (what a batch scheduler sends), raised where Ctrl-C's KeyboardInterrupt would be,
    so that it is handled the same way: what finished is written, and the command resumes."""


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


def check_optional_object(field: str, value: object) -> dict:
    """An optional object of a JSON file (a mapping; None: empty), as a dict."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise must_be(field, "an object", value)
    return dict(value)


def check_name(field: str, value: object) -> str:
    """A non-empty string (a name or a path)."""
    if value is None:
        raise must_be(field, "given", None)
    if not isinstance(value, str) or not value.strip():
        raise must_be(field, "a non-empty string", value)
    return value


def check_file_name(field: str, value: object, folder=None) -> str:
    """A name that becomes one file inside `folder`: one path component, no separator, not ``.``
    or ``..``, no NUL, and (where `folder` is given) the joined path inside it.

    Every name read from data (a shard's metadata, a manifest, a config) passes here before it
    is joined to a folder, so that data never names a file outside the folder it names into.
    """
    if not isinstance(value, str) or not value:
        raise must_be(field, "a file name (a non-empty string)", value)
    seps = {"/", "\\", os.sep, os.altsep or "/"}
    if any(s in value for s in seps) or "\0" in value or value in (".", "..") or value != value.strip():
        raise must_be(field, "a file name (one path component, no separator, not '..')", value)
    if folder is not None:
        base = Path(folder).resolve()
        if (base / value).resolve().parent != base:
            raise must_be(field, f"a file name inside {str(folder)!r}", value)
    return value


def check_integer(field: str, value: object, *, minimum: int, maximum: int | None = None) -> int:
    """An integer in [`minimum`, `maximum`] (a float with an integer value is taken)."""
    return int(check_number(field, value, low=minimum, high=maximum, integer=True))


def _fmt(x: float) -> str:
    """A bound as a person writes it: 10000000, not 1e+07; 0.01, not 0.010000."""
    if isinstance(x, int) or (float(x).is_integer() and abs(x) < 1e16):
        return str(int(x))
    return f"{x:g}"


def _bound(low, high, low_open: bool, high_open: bool) -> str:
    parts = []
    if low is not None:
        parts.append(f"{'>' if low_open else '>='} {_fmt(low)}")
    if high is not None:
        parts.append(f"{'<' if high_open else '<='} {_fmt(high)}")
    return " and ".join(parts)


def check_number(
    field: str,
    value: object,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    integer: bool = False,
    finite: bool = True,
    unit: str = "",
) -> float | int:
    """The one check of a number from a file, a flag or an argument.

    `value` must be a real number (not a bool, not a string), finite unless ``finite=False``,
    an integer if `integer` (a float with an integer value is taken), and within
    [`low`, `high`] (open at an end with `low_open` / `high_open`). The error names `field`
    and what it must be, e.g. ``campaign.runs must be an integer >= 1 and <= 1e+07; got 0``.
    `unit` is added to the requirement (``[m]``). Returns a float, or an int for `integer`.
    """
    bound = _bound(low, high, low_open, high_open)
    what = ("an integer" if integer else ("a finite number" if finite else "a number"))
    requirement = f"{what} {bound}".strip() + (f" [{unit}]" if unit else "")
    if value is None:
        raise must_be(field, "given", None)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise must_be(field, requirement, value)
    if integer:
        if isinstance(value, numbers.Integral):
            number = int(value)
        elif math.isfinite(float(value)) and float(value).is_integer():
            number = int(value)
        else:
            raise must_be(field, requirement, value)
    else:
        number = float(value)
        if math.isnan(number) or (finite and not math.isfinite(number)):
            raise must_be(field, requirement, value)
    if low is not None and (number < low or (low_open and number == low)):
        raise must_be(field, requirement, value)
    if high is not None and (number > high or (high_open and number == high)):
        raise must_be(field, requirement, value)
    return number


def check_output_folder(field: str, path):
    """A folder hfsim can create or write into: not a file, not under a file, writable.

    Checked before any work is done, so that a long campaign never fails at its last step.
    Returns the path (a ``pathlib.Path``).
    """
    path = Path(path).expanduser()
    if path.exists() and not path.is_dir():
        raise must_be(field, "a folder, not a file", str(path))
    existing = first_existing(path)
    if existing.exists() and not existing.is_dir():
        raise must_be(field, f"a folder, not under the file {str(existing)!r}", str(path))
    why = why_unwritable(existing)
    if why:
        raise must_be(field, f"a folder hfsim can write ({why}: {str(existing)!r})", str(path))
    return path


def first_existing(path):
    """`path` itself or the nearest of its parents that exists (the root at the latest)."""
    while not path.exists() and path.parent != path:
        path = path.parent
    return path


def why_unwritable(folder) -> str | None:
    """Why hfsim cannot create files in the existing `folder` (a read-only file system, or no
    permission), or None where it can."""
    if os.access(folder, os.W_OK | os.X_OK):
        return None
    try:
        read_only = bool(os.statvfs(folder).f_flag & os.ST_RDONLY)
    except OSError:
        read_only = False
    return "a read-only file system" if read_only else "no permission to write there"
