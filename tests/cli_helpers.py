"""Helpers for tests that run the `hfsim` command as a user would (importable from any test
folder: pyproject puts tests/ on pytest's pythonpath)."""

from __future__ import annotations

import os
import subprocess
import sys


def run_hfsim(*args, cwd=None, timeout=600):
    """Run the `hfsim` command as a user would; return the CompletedProcess (text)."""
    return subprocess.run(
        [sys.executable, "-m", "hfsim", *map(str, args)],
        capture_output=True, text=True, cwd=cwd, timeout=timeout,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )


def assert_one_line_error(proc, *fragments):
    """Exit 2, one line on stderr that contains every fragment, no traceback."""
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
