"""hfsim installs and runs without Dask (it is the ``dask`` extra): every command but
``--dask-local`` and ``--scheduler`` works, and those say in one line how to install it."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.jsbsim

BLOCK = 'import sys; sys.modules["dask"] = None; sys.modules["distributed"] = None\n'


def _hfsim_without_dask(*args, cwd=None):
    code = BLOCK + textwrap.dedent(f"""
        from hfsim.cli import main
        code = main({[str(a) for a in args]!r})
        assert "dask" not in sys.modules or sys.modules["dask"] is None
        sys.exit(code)
    """)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=cwd)


@pytest.mark.slow
def test_non_dask_commands_work_without_dask(tmp_path):
    assert _hfsim_without_dask("--help").returncode == 0
    fly = _hfsim_without_dask("fly", "--out", tmp_path / "fly")
    assert fly.returncode == 0, fly.stderr
    campaign = _hfsim_without_dask("campaign", "run", "paper", "--runs", "4", "--workers", "2",
                                   "--out", tmp_path / "c", "--quiet")
    assert campaign.returncode == 0, campaign.stderr
    status = _hfsim_without_dask("campaign", "status", tmp_path / "c")
    assert status.returncode == 0 and "4/4 done" in status.stdout


def test_dask_flags_say_how_to_install_it(tmp_path):
    proc = _hfsim_without_dask("campaign", "run", "paper", "--runs", "4", "--dask-local", "2", "--out", tmp_path / "c")
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert 'pip install "hfsim[dask]"' in lines[0]
