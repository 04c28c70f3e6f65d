"""The contract between an adaptive study and its flights: evaluate a batch of points.

An adaptive study (active learning of the boundary, subset simulation, ...) is written as a plain
function that calls an :class:`Evaluator` with a batch of factor values and gets back each
point's FPI and status. The study must be deterministic given what the evaluator returns (seeded
random numbers, no clocks): resuming a study after a kill is running the same function again,
whose evaluator answers the batches already flown from the dataset on disk and flies only the
rest. Two evaluators:

* :class:`FunctionEvaluator` computes the answer from a Python function (tests on analytic limit
  states, no JSBSim);
* the flights evaluator of :mod:`hfsim.campaign` flies each batch into a dataset, one run per
  point, with the batch's study columns (``round``, ``level``, ``chain``, ...) in the runs table.

Run ids are given in call order, 0, 1, 2, ...: the k-th point ever asked for is run k.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ..errors import must_be
from ..factors import FACTOR_NAMES
from ..schema import STATUS_DEPARTED, STATUS_FAILED, STATUS_OK

__all__ = ["Evaluated", "Evaluator", "FunctionEvaluator", "check_batch"]


@dataclass(frozen=True)
class Evaluated:
    """The outcome of a batch, row for row in the order asked."""

    run_id: np.ndarray
    """Run id of each point in the dataset (int64)."""
    fpi_m: np.ndarray
    """Flight performance index of each point; NaN where the status is not ``ok``. [m]"""
    status: np.ndarray
    """``ok``, ``departed`` (left the envelope: the worst outcome) or ``failed`` (an error)."""
    extremes: Mapping[str, np.ndarray] | None = None
    """The runs' load-factor and departure-margin columns (``nz_min_g``, ..., ``altitude_min_m``),
    for a margin score (:func:`hfsim.analysis.margin.margin_score`); None where the evaluator has
    none (an analytic function)."""

    def __len__(self) -> int:
        return int(self.run_id.size)

    @property
    def ok(self) -> np.ndarray:
        return self.status == STATUS_OK

    @property
    def departed(self) -> np.ndarray:
        return self.status == STATUS_DEPARTED

    @property
    def failed(self) -> np.ndarray:
        return self.status == STATUS_FAILED


class Evaluator(Protocol):
    """Flies (or computes) a batch of points."""

    def __call__(self, factors: np.ndarray, columns: Mapping[str, np.ndarray] | None = None) -> Evaluated:
        """`factors` has shape (n, 6), columns in ``FACTOR_NAMES`` order, physical units
        [see glossary]; `columns` are the study's own columns for the runs table (each an
        integer or float array of length n, e.g. ``{"round": ...}``)."""


def check_batch(factors: object, columns: Mapping[str, object] | None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The batch as a float (n, 6) array and its columns as arrays of length n."""
    x = np.asarray(factors, dtype=float)
    if x.ndim != 2 or x.shape[1] != len(FACTOR_NAMES):
        raise must_be("factors", f"an array of shape (n, {len(FACTOR_NAMES)})", x.shape)
    out: dict[str, np.ndarray] = {}
    for name, values in (columns or {}).items():
        v = np.asarray(values)
        if v.shape == ():
            v = np.full(len(x), v)
        if v.shape != (len(x),):
            raise must_be(f"columns[{name!r}]", f"a scalar or an array of length {len(x)}", v.shape)
        out[str(name)] = v
    return x, out


@dataclass
class FunctionEvaluator:
    """Evaluates batches with a function ``fn(factors (n, 6)) -> fpi_m (n,)``, for tests.

    A NaN or infinite FPI is a ``departed`` point. `fn` may instead return a mapping with an
    ``fpi_m`` array and extreme columns (``nz_min_g``, ...), given as :attr:`Evaluated.extremes`. Every batch is kept in :attr:`history`
    (``factors``, ``columns``, ``fpi_m``), so a test can count the calls a method made.
    """

    fn: Callable[[np.ndarray], np.ndarray]
    history: list[dict[str, object]] = field(default_factory=list)

    @property
    def calls(self) -> int:
        """Points evaluated so far."""
        return sum(len(h["fpi_m"]) for h in self.history)

    def __call__(self, factors, columns=None) -> Evaluated:
        x, cols = check_batch(factors, columns)
        out = self.fn(x)
        extremes = None
        if isinstance(out, Mapping):
            extremes = {k: np.asarray(v, dtype=float).reshape(len(x)) for k, v in out.items() if k != "fpi_m"}
            out = out["fpi_m"]
        fpi = np.asarray(out, dtype=float).reshape(len(x))
        start = self.calls
        status = np.where(np.isfinite(fpi), STATUS_OK, STATUS_DEPARTED).astype(object)
        self.history.append({"factors": x.copy(), "columns": cols, "fpi_m": fpi.copy()})
        return Evaluated(np.arange(start, start + len(x), dtype=np.int64),
                         np.where(np.isfinite(fpi), fpi, np.nan), status, extremes)
