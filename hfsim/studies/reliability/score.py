"""The response the reliability estimators climb: the margin score times the FPM.

``margin_scorer(envelope, fpm_m)(evaluated) -> (y_m, departed)`` with ``y_m = fpm_m y``
(:func:`hfsim.analysis.margin.margin_score`): a flight fails where ``y_m > fpm_m``, and where the
FPI is the largest term ``y_m`` is the FPI itself, so the level thresholds stay in FPI metres.
An evaluator without extreme columns (an analytic function) gives the FPI term alone, a
departure at +inf.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ...analysis.margin import margin_score

__all__ = ["margin_scorer"]


def margin_scorer(envelope: Mapping[str, float], fpm_m: float):
    """The score of an :class:`~hfsim.studies.batch.Evaluated` batch (see the module)."""
    def score(out) -> tuple[np.ndarray, np.ndarray]:
        runs = {"fpi_m": out.fpi_m, "status": out.status, **(out.extremes or {})}
        return margin_score(runs, envelope, fpm_m).y * fpm_m, np.asarray(out.departed, dtype=bool)

    return score
