"""hfsim.seeds: the one check of a seed and the one way a stream is derived; and, over the whole
library (AST), no seed bound written anywhere else and no private name imported across modules."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from hfsim.errors import ConfigError
from hfsim.seeds import MAX_SEED, check_seed, check_seed_value, child, child_state

HFSIM = Path(__file__).resolve().parent.parent / "hfsim"


def _modules():
    for path in sorted(HFSIM.rglob("*.py")):
        yield path.relative_to(HFSIM.parent).as_posix(), ast.parse(path.read_text(encoding="utf-8"))


def test_check_seed_gives_a_seed_sequence_or_one_line():
    sequence = np.random.SeedSequence(7)
    assert check_seed("seed", sequence) is sequence
    assert check_seed("seed", 7).entropy == 7
    assert check_seed("seed", 7.0).entropy == 7
    assert check_seed("seed", MAX_SEED).entropy == MAX_SEED
    for bad in (-1, 1.5, "7", True, MAX_SEED + 1):
        with pytest.raises(ConfigError, match=rf"^seed must be an integer >= 0 and <= {MAX_SEED} or a "
                                              r"numpy.random.SeedSequence; got "):
            check_seed("seed", bad)


def test_check_seed_value_bounds_an_integer_seed():
    assert check_seed_value("campaign.seed", 0) == 0 and check_seed_value("campaign.seed", MAX_SEED) == MAX_SEED
    with pytest.raises(ConfigError, match=rf"^campaign.seed must be an integer >= 0 and <= {MAX_SEED}; got -3$"):
        check_seed_value("campaign.seed", -3)


def test_a_child_is_the_same_however_often_it_is_asked_for():
    root = np.random.SeedSequence(11, spawn_key=(4,))
    a, b = child(root, 2, 5), child(root, 2, 5)
    assert a.spawn_key == (4, 2, 5) and a.entropy == 11
    assert np.array_equal(a.generate_state(4), b.generate_state(4))
    assert child(11, 3).spawn_key == (3,)
    # the same stream as SeedSequence's own spawn (which counts): spawn(3)[2] is child 2
    assert np.array_equal(child(root, 2).generate_state(4), root.spawn(3)[2].generate_state(4))
    assert child_state(root, 2) == int(child(root, 2).generate_state(1)[0])


def _is_two_to_the_63(node: ast.AST) -> bool:
    return (isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow)
            and isinstance(node.left, ast.Constant) and node.left.value == 2
            and isinstance(node.right, ast.Constant) and node.right.value == 63)


def test_no_seed_bound_outside_the_seeds_module():
    """2**63 (the seed bound) is written in hfsim/seeds.py only: every seed is checked there."""
    found = [f"{name}:{node.lineno}" for name, tree in _modules() if name != "hfsim/seeds.py"
             for node in ast.walk(tree) if _is_two_to_the_63(node)
             or (isinstance(node, ast.Constant) and node.value in (2**63, 2**63 - 1))]
    assert found == []


def test_no_private_name_is_imported_across_modules():
    """A leading underscore means 'this module's own': no module of hfsim imports one from
    another module, nor imports a private module."""
    found = []
    for name, tree in _modules():
        for node in ast.walk(tree):
            if not isinstance(node, ast.ImportFrom):
                continue
            parts = (node.module or "").split(".")
            if any(p.startswith("_") and not p.startswith("__") for p in parts):
                found.append(f"{name}:{node.lineno}: from {node.module}")
            found += [f"{name}:{node.lineno}: {alias.name}" for alias in node.names
                      if alias.name.startswith("_") and not alias.name.startswith("__")]
    assert found == []
