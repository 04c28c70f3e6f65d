"""Global sensitivity analysis of the FPI (issue 12): Sobol' and Morris designs flown as
campaigns, and indices from any existing sample (delta, PAWN, RBD-FAST, HDMR).

* :mod:`.designs`: :func:`sobol_design`, :func:`morris_design` -> :class:`GsaDesign` (data: the
  runs to fly, in order, and their study columns);
* :mod:`.indices`: :func:`sobol_indices`, :func:`morris_indices`, :func:`from_data_indices` ->
  :class:`GsaResult` (the rows of ``indices.csv``), :func:`write_indices`;
* :mod:`.study`: :func:`run_sobol`, :func:`run_morris` (a design flown as a resumable dataset of
  kind ``gsa``, then analysed), :func:`indices_from_data` (a dataset read, never written),
  :func:`write_gsa`;
* :mod:`.plots`: :func:`plot_indices`; :mod:`.cli`: ``hfsim gsa sobol | morris | from-data``.

The estimators are SALib's (1.6), imported when a function runs. The names below are imported
on first use (PEP 562), so that ``hfsim gsa --help`` loads none of numpy, SALib or pandas.
"""

from __future__ import annotations

from ...lazy import lazy_exports

_EXPORTS = {
    "designs": ("DESIGN_METHODS", "MORRIS_MIN_TRAJECTORIES", "SOBOL_MIN_N", "GsaDesign", "morris_design",
                "sobol_design", "sobol_runs"),
    "indices": ("DEPARTED_RULES", "FROM_DATA_METHODS", "INDICES_COLUMNS", "INDICES_CSV", "INDICES_FIGURE",
                "INDICES_JSON", "MAIN_INDEX", "METHODS", "MIN_RUNS", "GsaResult", "from_data_indices",
                "morris_indices", "sobol_indices", "write_indices"),
    "units": ("index_unit",),
    "study": ("GSA_KIND", "check_given_data", "gsa_spec", "indices_from_data", "make_design", "run_design",
              "run_morris", "run_sobol", "write_gsa"),
    "plots": ("plot_indices",),
}
_WHERE, __getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = sorted(_WHERE)
