"""The campaign's progress bar: runs done, runs/s, ETA, departed and failed counts (tqdm).

:func:`hfsim.campaign.run.run_campaign` and :func:`hfsim.sensitivity.run_tornado` show one of their
own, unless the caller hands them a bar that spans several of them (`hfsim paper` shows one bar
over all its stages); ``quiet=True`` (``--quiet``) hides it.
"""

from __future__ import annotations

from collections import Counter

from tqdm import tqdm

from ..schema import STATUS_DEPARTED, STATUS_FAILED
from .worker import RunOutcome

__all__ = ["CampaignProgress", "shown"]


class CampaignProgress:
    """A tqdm bar over a campaign's runs, starting from those already on disk."""

    def __init__(self, name: str, total: int, done: int, counts: Counter, *, quiet: bool) -> None:
        self._counts = Counter(counts)
        self._bar = tqdm(
            total=total,
            initial=done,
            desc=name,
            unit="run",
            disable=quiet,
            dynamic_ncols=True,
            smoothing=0.05,
        )
        self._show_counts()

    def _show_counts(self) -> None:
        self._bar.set_postfix(
            departed=self._counts[STATUS_DEPARTED], failed=self._counts[STATUS_FAILED], refresh=False
        )

    def advance(self, runs: int, counts: Counter | None = None) -> None:
        """Count `runs` flown before (a resumed campaign's, a reused stage's)."""
        if counts:
            self._counts.update(counts)
            self._show_counts()
        self._bar.update(runs)

    def describe(self, text: str) -> None:
        """Say what is being flown now (the stage of a study)."""
        self._bar.set_description(text)

    def update(self, outcome: RunOutcome) -> None:
        self._counts[outcome.status] += 1
        if outcome.status in (STATUS_DEPARTED, STATUS_FAILED):
            self._show_counts()
        self._bar.update(1)

    def close(self) -> None:
        self._bar.close()

    def __enter__(self) -> CampaignProgress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _Borrowed:
    """A caller's bar lent to one campaign: counts what was done before, is not closed after."""

    def __init__(self, progress: CampaignProgress, done: int, counts: Counter) -> None:
        self.progress = progress
        progress.advance(done, counts)

    def __enter__(self) -> CampaignProgress:
        return self.progress

    def __exit__(self, *exc) -> None:
        return None


def shown(progress: CampaignProgress | None, name: str, total: int, done: int, counts: Counter, *, quiet: bool):
    """The bar a campaign updates, as a context manager: the caller's `progress` where given, else
    a new one of its own."""
    if progress is not None:
        return _Borrowed(progress, done, counts)
    return CampaignProgress(name, total, done, counts, quiet=quiet)
