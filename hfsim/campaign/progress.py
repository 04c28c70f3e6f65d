"""The progress bar of a study: runs done, runs/s, ETA, departed and failed counts (tqdm).

A study makes one bar over all the runs it flies (``hfsim paper`` one over all its stages) and
hands it to :func:`hfsim.campaign.fly_tasks`, which counts the runs found on disk and each run
flown. ``quiet=True`` (``--quiet``) hides it. While a bar is open, log records (warnings) are
written above it instead of through it.

The bar is drawn only where stderr is a terminal (tqdm's ``disable=None``). Anywhere else (``2>
log``, a batch scheduler's log file) nothing is redrawn and no carriage return is written: the
bar's stage ends with one line, ``paper: 40/40 runs (departed 2, ok 38) in 12.3 s``.
"""

from __future__ import annotations

import contextlib
import sys
import time
from collections import Counter

from tqdm import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm

from ..schema import STATUS_DEPARTED, STATUS_FAILED
from .worker import RunOutcome

__all__ = ["CampaignProgress"]


class CampaignProgress:
    """A tqdm bar over a study's runs. Use as a context manager."""

    def __init__(self, name: str, total: int | None, *, quiet: bool) -> None:
        self._counts: Counter[str] = Counter()
        self._quiet = quiet
        self._name = name
        self._started = time.perf_counter()
        # disable=None: drawn only on a terminal; a log gets the one line of close()
        self._bar = tqdm(total=total, desc=name, unit="run", disable=True if quiet else None, dynamic_ncols=True,
                         smoothing=0.05)
        self._log_line = not quiet and self._bar.disable
        self._redirect = contextlib.ExitStack()
        self._closed = False
        self._done = 0  # a disabled tqdm counts nothing
        self._show_counts()

    def _show_counts(self) -> None:
        self._bar.set_postfix(
            departed=self._counts[STATUS_DEPARTED], failed=self._counts[STATUS_FAILED], refresh=False
        )

    def advance(self, runs: int, counts: Counter | None = None) -> None:
        """Count `runs` flown before (found on disk, or a reused stage's)."""
        if counts:
            self._counts.update(counts)
            self._show_counts()
        self._done += runs
        self._bar.update(runs)

    def describe(self, text: str) -> None:
        """Say what is being flown now (the stage of a study)."""
        self._bar.set_description(text)

    def set_total(self, total: int) -> None:
        self._bar.total = total
        self._bar.refresh()

    def update(self, outcome: RunOutcome) -> None:
        self._counts[outcome.status] += 1
        if outcome.status in (STATUS_DEPARTED, STATUS_FAILED):
            self._show_counts()
        self._done += 1
        self._bar.update(1)

    def write(self, text: str) -> None:
        """A line above the bar (or on stderr when quiet)."""
        tqdm.write(text)

    def close(self, *, summary: bool = True) -> None:
        """Close the bar; where it is not drawn (not a terminal), write its one line (`summary`)."""
        if self._closed:
            return
        self._closed = True
        self._redirect.close()
        self._bar.close()
        if self._log_line and summary:
            counts = ", ".join(f"{k} {v}" for k, v in sorted(self._counts.items())) or "none flown"
            total = "" if self._bar.total is None else f"/{self._bar.total}"
            print(f"{self._name}: {self._done}{total} runs ({counts}) in {time.perf_counter() - self._started:.1f} s",
                  file=sys.stderr, flush=True)

    def __enter__(self) -> CampaignProgress:
        if not self._bar.disable:
            self._redirect.enter_context(logging_redirect_tqdm())
        return self

    def __exit__(self, exc_type, *exc) -> None:
        self.close(summary=exc_type is None)  # after an error, the error is the one line
