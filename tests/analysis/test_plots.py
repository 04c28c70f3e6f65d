"""Figures take result objects and put a unit on every axis; the library prints nothing."""

import re

import pytest

from hfsim.analysis import plots
from hfsim.analysis.boxes import prim_box
from hfsim.analysis.kde_ranking import rank_factors
from hfsim.analysis.knn_boundary import knn_map

UNIT = re.compile(r"\[[^\]]+\]")


def _axes_have_units(fig):
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        labels = [ax.get_xlabel(), ax.get_ylabel()]
        if hasattr(ax, "get_zlabel"):
            labels.append(ax.get_zlabel())
        labels = [lab for lab in labels if lab]
        assert labels, f"axis without labels: {ax}"
        for lab in labels:
            assert UNIT.search(lab), lab


@pytest.fixture(scope="module")
def ranking(planted_labels):
    return rank_factors(planted_labels, n_bootstrap=10, n_permutations=10, seed=0)


def test_figures_have_units(planted_labels, ranking, tmp_path, capsys):
    prim = prim_box(planted_labels, seed=0)
    kmap = knn_map(planted_labels, ranking.top(2), grid_points=40, seed=0)
    figs = [plots.plot_kde(ranking), plots.plot_top3(planted_labels, ranking, prim.box),
            plots.plot_knn_map(kmap, prim.box), plots.plot_prim_trajectory(prim)]
    for i, fig in enumerate(figs):
        _axes_have_units(fig)
        path = plots.save(fig, tmp_path / f"f{i}.png")
        assert path.stat().st_size > 10_000
    assert capsys.readouterr() == ("", "")
