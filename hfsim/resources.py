"""Finding and reading hfsim's TOML files: named ones shipped with the package, or paths.

A name (``paper``, ``f16``) is looked up among the files the package ships (the repository's
``aircraft/`` and ``data/`` folders, installed as ``hfsim.aircraft_files`` and
``hfsim.data_files``); anything with a ``.toml`` suffix or a path separator is a path. Where hfsim
is imported from a source checkout (``python -m pytest`` in the repository), the folders are read
where they stand beside ``hfsim/``.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from .errors import ConfigError, unknown_name
from .files import read_toml  # noqa: F401 - the one TOML reader, re-exported for the loaders

__all__ = ["resolve", "read_toml", "known_names", "shipped_folder"]

# kind -> (installed package, folder of the repository, sub-folder)
_PLACES = {
    "aircraft": ("hfsim.aircraft_files", "aircraft", ""),
    "scenario": ("hfsim.data_files", "data", "scenarios"),
    "campaign": ("hfsim.data_files", "data", "campaigns"),
    "baseline": ("hfsim.data_files", "data", "baselines"),
    "variants": ("hfsim.data_files", "data", "variants"),
}


def shipped_folder(kind: str) -> Path:
    """The folder of the files of this kind that ship with hfsim."""
    package, repo_folder, sub = _PLACES[kind]
    try:
        root = Path(str(resources.files(package)))
    except ModuleNotFoundError:
        root = Path(__file__).resolve().parent.parent / repo_folder
        if not root.is_dir():
            raise
    return root / sub if sub else root



def known_names(kind: str) -> list[str]:
    """Names of the files of this kind that ship with hfsim."""
    return sorted(p.stem for p in shipped_folder(kind).glob("*.toml"))


def resolve(kind: str, name_or_path: str | Path, *, noun: str | None = None) -> Path:
    """The file a name or path stands for; an unknown name gets a did-you-mean error that calls
    it a `noun` (default: the kind)."""
    text = str(name_or_path)
    if isinstance(name_or_path, Path) or text.endswith(".toml") or "/" in text or "\\" in text:
        path = Path(text).expanduser()
        if path.is_dir():
            raise ConfigError(f"{kind} file {text!r} is a folder; give the TOML file in it")
        if not path.is_file():
            raise ConfigError(f"{kind} file {text!r} does not exist")
        return path
    path = shipped_folder(kind) / f"{text}.toml"
    if not path.is_file():
        raise unknown_name(noun or kind, text, known_names(kind))
    return path
