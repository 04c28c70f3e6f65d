"""hfsim: a JSBSim-backed flight-simulation harness for human-factors studies.

The pilot model, Monte Carlo campaigns and boundary analysis of Yang et al. (2014),
"Human factors quantification via boundary identification of flight performance margin".
"""

import logging

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())


def package_versions(*distributions: str, python: bool = False) -> dict[str, str]:
    """hfsim's version, optionally Python's, and those of the given installed distributions,
    for the record a dataset or a baseline keeps of what made it."""
    import platform
    from importlib import metadata

    out = {"hfsim": __version__}
    if python:
        out["python"] = platform.python_version()
    for dist in distributions:
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out
