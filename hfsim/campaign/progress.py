"""The campaign's progress bar: runs done, runs/s, ETA, departed and failed counts (tqdm).

Only :func:`hfsim.campaign.run.run_campaign` shows it, and ``quiet=True`` (``--quiet``) hides it.
"""

from __future__ import annotations

from collections import Counter

from tqdm import tqdm

from ..schema import STATUS_DEPARTED, STATUS_FAILED
from .worker import RunOutcome

__all__ = ["CampaignProgress"]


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
