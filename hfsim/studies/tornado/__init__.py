"""One-at-a-time sensitivity (the paper's Fig 3 tornado) and its regression baseline.

The layers, pvlib style:

* :mod:`.config`: :class:`TornadoConfig` from ``data/campaigns/tornado.toml`` (Table 2, +-20 %);
* :mod:`.design`: the one-at-a-time design, :func:`tornado_points`, :func:`tornado_tasks`;
* :mod:`.run`: :func:`run_tornado` flies it with :func:`hfsim.campaign.fly_tasks` into a dataset
  in its output folder (resumable), :func:`write_tornado` writes ``tornado.csv`` and ``tornado.png``;
* :mod:`.result`: :class:`TornadoResult` (``.to_frame()``, ``.to_dict()``), :func:`tornado_from_fpis`;
* :mod:`.baseline`: :func:`write_baseline`, :func:`read_baseline`, :func:`compare_tornado`;
* :mod:`.plots`: :func:`plot_tornado`; :mod:`.cli`: ``hfsim tornado``.

Each point is one flight when the error factors are per-flight constants (``pilot.error_mode =
"bias"``, the default: the flight is deterministic). With ``error_mode = "noise"`` each point is
the mean FPI of R replicate flights with common random numbers: replicate r has the same seed,
``SeedSequence(seed, spawn_key=(r,))``, at every point, so the noise common to all points cancels
out of their differences. A point's interval is the 95 % Student-t interval of its mean; a
swing's that of the paired differences FPI(high) - FPI(low) over the replicates.

A factor's swing is the range of the FPI over its three points (low, baseline, high). Factors
are ranked by swing, largest first; a NaN swing (a point whose every flight departed) first.
"""

from __future__ import annotations

from ...lazy import lazy_exports

_EXPORTS = {
    "baseline": ("BASELINE_FORMAT", "ComparisonRow", "StoredTornado", "TornadoComparison", "compare_tornado",
                 "read_baseline", "shipped_baseline", "write_baseline"),
    "config": ("ATOL_M", "RTOL", "TornadoConfig", "load_tornado"),
    "design": ("TornadoPoint", "tornado_points", "tornado_tasks"),
    "result": ("FactorSwing", "TornadoResult", "tornado_from_fpis"),
    "run": ("run_tornado", "write_tornado"),
    "plots": ("plot_tornado",),
}
_WHERE, __getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)  # on use: --help waits for no numpy
__all__ = sorted(_WHERE)
