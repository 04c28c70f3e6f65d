"""`hfsim paper`: the study of Yang et al. (2014) end to end, as stages of other studies.

:mod:`.settings` (what it can be told), :mod:`.stages` (``stages.json``: what is done),
:mod:`.pipeline` (the stages, on one executor), :mod:`.report` (``report/index.html``),
:mod:`.cli` (the verb).
"""

from __future__ import annotations

import importlib

from .settings import PaperSettings, StudySettings
from .stages import STAGE_TITLES, STAGES

__all__ = ["PaperSettings", "StudySettings", "run_paper", "run_study", "STAGES", "STAGE_TITLES"]


def __getattr__(name: str):
    if name in ("run_paper", "run_study"):  # loaded on use: `hfsim --help` imports this package
        return getattr(importlib.import_module(".pipeline", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
