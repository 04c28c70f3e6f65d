"""The stages of `hfsim paper` and `hfsim study`, run by the one stage runner
(:class:`hfsim.studies.core.StageRecord`)."""

from __future__ import annotations

from ..core import StageRecord, stage_key

__all__ = ["STAGES", "STAGE_TITLES", "STUDY_STAGE_TITLES", "StageRecord", "stage_key"]

STAGES = ("campaign", "tornado", "analysis", "sensitivity", "validation", "report")
"""The stages of `hfsim paper`, in order; each writes the folder of its name."""
STAGE_TITLES = {
    "campaign": "Monte Carlo campaign (Table 1)",
    "tornado": "sensitivity tornado (Table 2, Fig 3)",
    "analysis": "analysis: labels, KDE ranking, k-NN, good regions (Figs 4-7)",
    "sensitivity": "global sensitivity from the campaign's runs (HDMR)",
    "validation": "validation campaigns inside the PRIM box, the paper's box and the oblique region (Fig 8)",
    "report": "report",
}
STUDY_STAGE_TITLES = {
    "campaign": "Monte Carlo campaign",
    "tornado": "sensitivity tornado",
    "analysis": "analysis: labels, KDE ranking, k-NN, good regions",
    "sensitivity": STAGE_TITLES["sensitivity"],
    "validation": "validation campaigns inside the found regions",
    "report": "report",
}
"""The same stages as `hfsim study` names them for a config of its own (no paper tables or figures)."""
