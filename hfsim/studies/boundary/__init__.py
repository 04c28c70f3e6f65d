"""The boundary study (issue 13): active learning of the good/poor limit state with few flights.

:func:`learn_boundary` (AK-MCS in batches: a Gaussian process in u-space, the U or EFF learning
function, k-means over the most uncertain candidates) spends a budget of flights through an
:class:`hfsim.studies.batch.Evaluator` and returns a :class:`BoundaryResult`: P(poor) with an
interval that includes the surrogate's uncertainty, the history of rounds, ``predict`` and
``contains`` (the good region {p_good >= 0.9} for a validation campaign), and ``model_dict()``
(model.json), which :func:`rebuild_surrogate` turns back into the same model from the training
rows of the dataset. The figures are in :mod:`hfsim.studies.boundary.plots` (imported on use,
as matplotlib is slow to import). scikit-learn and scipy are imported when a function runs.

:func:`run_boundary` (:mod:`.study`) is the study on a campaign's population, flown as a
resumable dataset with its results in ``DIR/boundary/``: what ``hfsim boundary run`` calls;
:func:`load_boundary` reads a finished study back and :func:`predict_points` predicts P(good)
at any factor values (``hfsim boundary predict``). The good region is a region file
(:mod:`.region`: :func:`good_region`, :func:`read_good_region`) whose predictor
(:mod:`hfsim.analysis.surrogate_predictor`) needs no study code.

The names below are imported on first use (PEP 562), so that ``hfsim --help`` loads no numpy.
"""

from __future__ import annotations

from ...lazy import lazy_exports

_EXPORTS = {
    "active": ("LEARNING_FUNCTIONS", "BoundaryResult", "RoundRecord", "balanced_accuracy", "default_initial",
               "learn_boundary", "learning_eff", "learning_u", "probability_interval", "rebuild_surrogate",
               "sample_good_region"),
    "surrogate": ("BoundarySurrogate", "fit_surrogate"),
    "study": ("BOUNDARY_KIND", "BoundaryStudy", "boundary_study", "load_boundary", "predict_points", "read_points",
              "run_boundary", "write_boundary"),
    "region": ("good_region", "read_good_region"),
    "...analysis.surrogate_predictor": ("SurrogatePredictor",),
}
_WHERE, __getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = sorted(_WHERE)
