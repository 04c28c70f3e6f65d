"""hfsim: a JSBSim-backed flight-simulation harness for human-factors studies.

The pilot model, Monte Carlo campaigns and boundary analysis of Yang et al. (2014),
"Human factors quantification via boundary identification of flight performance margin".

The main names are here, each imported on first use (so that ``import hfsim`` and ``hfsim
--help`` load no numpy, pandas or JSBSim): :func:`experiments` (a campaign's runs as a
DataFrame), :func:`load_campaign`, :func:`run_campaign`, :func:`load_dataset` and :class:`Flyer`.
"""

import importlib
import logging
import platform
from importlib import metadata

__version__ = "0.1.0"
__all__ = ["Flyer", "experiments", "load_campaign", "load_dataset", "package_versions", "run_campaign"]

logging.getLogger(__name__).addHandler(logging.NullHandler())

_EXPORTS = {
    "experiments": ".api",
    "load_campaign": ".campaign.config",
    "run_campaign": ".campaign.run",
    "load_dataset": ".dataset",
    "Flyer": ".flight",
}
"""Each top-level export, and the module that defines it."""


def __getattr__(name: str):  # the one lazy boundary of the package's top level
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def package_versions(*distributions: str, python: bool = False) -> dict[str, str]:
    """hfsim's version, optionally Python's, and those of the given installed distributions,
    for the record a dataset or a baseline keeps of what made it."""
    out = {"hfsim": __version__}
    if python:
        out["python"] = platform.python_version()
    for dist in distributions:
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out
