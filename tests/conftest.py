"""Shared test helpers."""

from __future__ import annotations

import os

import pytest


@pytest.fixture(autouse=True, scope="session")
def _private_model_cache(tmp_path_factory):
    """Compose JSBSim models into a temporary cache, not the user's."""
    old = os.environ.get("HFSIM_CACHE_DIR")
    os.environ["HFSIM_CACHE_DIR"] = str(tmp_path_factory.mktemp("hfsim-cache"))
    yield
    if old is None:
        os.environ.pop("HFSIM_CACHE_DIR", None)
    else:
        os.environ["HFSIM_CACHE_DIR"] = old


def pytest_collection_modifyitems(config, items):
    """Slow tests first (stable otherwise). The suite runs on two pytest-xdist workers, one file
    to a worker at a time (``--dist loadfile``, in pyproject.toml); the long campaign files started
    last would leave one worker idle while the other finishes them."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
