"""The installed package carries its aircraft, scenarios, campaigns and baseline."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from hfsim.resources import known_names, resolve, shipped_folder

PROBE = """
from hfsim.resources import known_names, shipped_folder
import hfsim
print(hfsim.__file__)
for kind in ("aircraft", "scenario", "campaign"):
    print(kind, ",".join(known_names(kind)))
print("systems", ",".join(sorted(p.name for p in (shipped_folder("aircraft") / "systems").glob("*.xml"))))
print("baseline", (shipped_folder("baseline") / "tornado.json").is_file())
"""


def test_shipped_files_are_found():
    assert "f16" in known_names("aircraft")
    assert {"paper", "tornado"} <= set(known_names("campaign"))
    assert resolve("scenario", "paper").name == "paper.toml"
    assert (shipped_folder("baseline") / "tornado.json").is_file()


def test_the_installed_package_ships_its_data(tmp_path):
    # from an empty folder, Python imports the installed hfsim, not this checkout
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run([sys.executable, "-c", PROBE], cwd=tmp_path, capture_output=True, text=True, env=env)
    if proc.returncode != 0 and "No module named 'hfsim'" in proc.stderr:
        pytest.skip("hfsim is not installed (tests run from the source tree only)")
    assert proc.returncode == 0, proc.stderr
    lines = dict(line.split(" ", 1) for line in proc.stdout.splitlines()[1:])
    assert "f16" in lines["aircraft"].split(",")
    assert "paper" in lines["scenario"].split(",")
    assert {"paper", "tornado"} <= set(lines["campaign"].split(","))
    assert "hfsim_pitch_sas.xml" in lines["systems"]
    assert lines["baseline"] == "True"


def test_every_package_of_the_source_tree_is_installed():
    """pyproject.toml lists the packages by hand (the data folders are mapped into the package):
    a new subpackage missing from the list is absent from a plain `pip install .`, and every verb
    that imports it fails with a traceback there, although an editable install hides it."""
    import tomllib
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    listed = set(tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(root).parts) for p in (root / "hfsim").rglob("__init__.py")}
    assert found - listed == set(), "add these to [tool.setuptools] packages in pyproject.toml"
