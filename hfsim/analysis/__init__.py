"""Analysis of hfsim datasets: the paper's section 4 (Figs 4-8), step by step.

Reads datasets only and never imports JSBSim or the flight code, so it works where JSBSim is not
installed. Each step is one module with one function and a result object with ``.to_frame()``::

    ds = load_dataset("runs/paper")                       # dataset.py
    labels = label_runs(ds, poor_fraction=0.5)            # labels.py      (Eq 12)
    ranking = rank_factors(labels, metric="tv")           # kde_ranking.py (Fig 4)
    knn = fit_knn(labels, factors=ranking.top(3))         # knn_boundary.py (Fig 5)
    kmap = knn_map(labels, ranking.top(2), k=knn.k)       #                (Figs 6-7, one k)
    prim = prim_box(labels)                               # boxes.py: the default box (density >= 0.9)
    oblique = oblique_region(labels, factors=ranking.ranked_factors)   # oblique.py: PCA-PRIM band
    region = as_region(prim.box, name="prim")             # regions.py: files, samplers, held-out stats
    x = sample_region(region, specs, 200, rng)            #   a validation campaign's factor values
    row = validate_region(region, "runs/val-prim")        # validation.py: a row of validations.csv

`analyze` runs the chain and `write_report` writes the report folder; the figures are in
:mod:`hfsim.analysis.plots` (imported on use, as matplotlib is slow to import).

The names below are imported on first use (PEP 562), so that ``hfsim analyze --help``, which
imports :mod:`hfsim.analysis.cli`, loads neither pandas nor scipy.
"""

from __future__ import annotations

from ..lazy import lazy_exports

_EXPORTS = {
    "boxes": ("DEFAULT_BOX_DENSITY", "Box", "KnnBoxResult", "PrimResampleResult", "PrimResult", "box_stats",
              "knn_box", "prim_box", "prim_resample", "read_box"),
    "..dataset": ("Dataset", "load_dataset"),
    "kde_ranking": ("METRICS", "RankingResult", "rank_factors"),
    "knn_boundary": ("KnnMap", "KnnResult", "fit_knn", "knn_map"),
    "labels": ("Labels", "label_runs"),
    "oblique": ("ObliqueResult", "oblique_region"),
    "regions": ("HalfSpace", "Region", "as_region", "held_out_stats", "paper_region", "read_region",
                "region_stats", "sample_region"),
    "report": ("AnalysisResult", "analyze", "write_region_validations", "write_report"),
    "validation": ("RegionValidation", "validate_region",
                   "validation_table", "write_validations"),
}
_WHERE, __getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = sorted(_WHERE)
