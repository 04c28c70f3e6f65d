"""The study contract.

* A study's settings are one frozen dataclass of :mod:`hfsim.settings` fields (re-exported here):
  the study's ``cli.py`` builds its flags from it (``add_settings``, ``from_args``), so adding a
  setting to a study is one field in one dataclass, and its flag, help and default follow. A
  setting's error names its flag, from the CLI and from Python alike, and is never rewritten.
* Where flights run is :class:`ExecutorSettings`, shared by every verb that flies.
* A study of several stages runs them through the one stage runner, :class:`StageRecord`
  (``DIR/stages.json``: `hfsim paper` and `hfsim study` keep one, `hfsim robustness` one per
  variant).

This module imports nothing heavy: ``hfsim VERB --help`` builds every parser from it.
"""

from __future__ import annotations

import hashlib
import json
import logging
import shutil
import time
from collections.abc import Callable
from pathlib import Path

from ..files import STAGES_JSON, write_json_atomic
from ..settings import (
    SETTING_KEY,
    ExecutorSettings,
    Setting,
    Settings,
    Flag,
    Part,
    add_command,
    add_command_group,
    add_executor_arguments,
    add_settings,
    check_settings,
    command_group,
    config_setting,
    executor_from_args,
    flag_of,
    from_args,
    flag,
    fpm_setting,
    out_flag,
    out_setting,
    part,
    quiet_flag,
    setting,
    settings_of,
    verbose_flag,
)

__all__ = ["Setting", "Settings", "setting", "settings_of", "flag_of", "check_settings", "add_settings", "from_args",
           "ExecutorSettings", "add_executor_arguments", "executor_from_args", "out_setting", "config_setting",
           "fpm_setting", "SETTING_KEY",
           "Flag", "flag", "out_flag", "verbose_flag", "quiet_flag", "Part", "part", "add_command", "add_command_group", "command_group",
           "StageRecord", "stage_key"]


# --- the one stage runner -------------------------------------------------------------------

log = logging.getLogger(__name__)

def stage_key(*parts: object) -> str:
    """A short hash of a stage's inputs."""
    text = json.dumps(parts, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class StageRecord:
    """The one stage runner: the ``stages.json`` of a study folder (`hfsim paper` and `hfsim
    study` keep one; `hfsim robustness` one per variant). Which stages are done, from which
    inputs (a stage key), in how long.

    A stage whose recorded key differs from its inputs' now (or whose folder it has no record
    of) is stale: its folder is removed and it runs anew. A stage with the same key that never
    finished (interrupted) runs again in the same folder, where its datasets resume.
    """

    def __init__(self, out_dir: Path):
        self.out_dir = out_dir
        self.path = out_dir / STAGES_JSON
        self.data: dict[str, dict] = {}
        if self.path.is_file():
            try:
                self.data = json.loads(self.path.read_text())
            except (json.JSONDecodeError, UnicodeDecodeError):
                self.data = {}

    def done(self, stage: str, key: str) -> bool:
        entry = self.data.get(stage)
        return bool(entry) and entry.get("key") == key and "seconds" in entry

    def start(self, stage: str, key: str) -> None:
        entry = self.data.get(stage)
        folder = self.out_dir / stage
        # a folder this file knows nothing of, or made from other inputs, is not resumed
        if folder.exists() and (entry is None or entry.get("key") != key):
            log.info("stage %s: %s holds results of other inputs; removing it", stage, folder)
            shutil.rmtree(folder)
        self.data[stage] = {"key": key}
        self._write()

    def run(self, stage: str, key: str, body: Callable[[], object]) -> bool:
        """Run the stage `stage` of inputs `key` unless it is done; False when it was reused."""
        if self.done(stage, key):
            log.info("stage %s: reused", stage)
            return False
        self.start(stage, key)
        log.info("stage %s: running", stage)
        t0 = time.perf_counter()
        body()
        self.finish(stage, time.perf_counter() - t0)
        return True

    def finish(self, stage: str, seconds: float) -> None:
        self.data[stage]["seconds"] = seconds
        self._write()

    def forget(self, stage: str) -> None:
        self.data.pop(stage, None)

    def _write(self) -> None:
        write_json_atomic(self.data, self.path)
