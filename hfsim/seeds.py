"""Seeds, in one place: the one check of a seed, its range, and the one way a child is spawned.

A master seed is an integer from 0 to :data:`MAX_SEED` (it is stored as the entropy of every
run's ``numpy.random.SeedSequence``, an int64 column) or a ``numpy.random.SeedSequence``.
A stream of a seed is :func:`child` ``(seed, *key)``: the SeedSequence with the same entropy and
``key`` appended to its spawn key. Unlike ``SeedSequence.spawn`` it does not count, so the same
key gives the same stream however often (and in whatever order) it is asked for.

This module imports numpy only when a function is called (the CLIs' argument parsing uses
:data:`MAX_SEED` before any heavy import).
"""

from __future__ import annotations

from .errors import ConfigError, check_integer, must_be

__all__ = ["MAX_SEED", "check_seed", "check_seed_value", "child", "child_state"]

MAX_SEED = 2**63 - 1
"""The largest seed hfsim accepts."""


def check_seed_value(field: str, value: object) -> int:
    """A seed as an integer, 0 to :data:`MAX_SEED` (one-line ConfigError naming `field`)."""
    return check_integer(field, value, minimum=0, maximum=MAX_SEED)


def check_seed(field: str, seed: object):
    """A master seed: an integer from 0 to :data:`MAX_SEED`, or a ``numpy.random.SeedSequence``
    (returned as is). Returns a ``numpy.random.SeedSequence``."""
    # on use: `hfsim --help` loads no numpy
    import numpy as np

    if isinstance(seed, np.random.SeedSequence):
        return seed
    if seed is None:
        raise must_be(field, "given", None)
    try:
        number = check_seed_value(field, seed)
    except ConfigError:
        raise must_be(field, f"an integer >= 0 and <= {MAX_SEED} or a numpy.random.SeedSequence", seed) from None
    return np.random.SeedSequence(number)


def child(seed, *key: int):
    """The stream `key` of `seed` (a SeedSequence or a seed integer): the same however often it
    is asked for."""
    # on use: `hfsim --help` loads no numpy
    import numpy as np

    seq = check_seed("seed", seed)
    return np.random.SeedSequence(seq.entropy, spawn_key=(*seq.spawn_key, *(int(k) for k in key)),
                                  pool_size=seq.pool_size)


def child_state(seed, *key: int) -> int:
    """One 32-bit word of :func:`child` ``(seed, *key)``: an integer seed for a library that
    takes one (scikit-learn's ``random_state``, k-means). [1]"""
    return int(child(seed, *key).generate_state(1)[0])
