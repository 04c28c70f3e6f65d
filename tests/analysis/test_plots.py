"""Figures take result objects and put a unit on every axis; the library prints nothing; regions
are drawn where they restrict a map's pair and named where they do not."""

import re

import numpy as np
import pytest

from hfsim.analysis import plots
from hfsim.analysis.boxes import prim_box
from hfsim.analysis.kde_ranking import rank_factors
from hfsim.analysis.knn_boundary import knn_map
from hfsim.analysis.oblique import oblique_region
from hfsim.analysis.regions import as_region, paper_region, sample_region
from hfsim.analysis.synthetic import band_fpi_m
from hfsim.analysis.validation import validate_region

UNIT = re.compile(r"\[[^\]]+\]")
TH, DE = "pitch_observation_error_rad", "elevator_motor_error_deg"


def _axes_have_units(fig):
    for ax in fig.axes:
        if not ax.get_visible() or ax.get_label() == "<colorbar>":
            continue
        labels = [ax.get_xlabel(), ax.get_ylabel()]
        if hasattr(ax, "get_zlabel"):
            labels.append(ax.get_zlabel())
        labels = [lab for lab in labels if lab]
        assert labels, f"axis without labels: {ax}"
        for lab in labels:
            assert UNIT.search(lab), lab


def _legend_texts(fig):
    texts = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    for ax in fig.axes:
        if ax.get_legend() is not None:
            texts += [t.get_text() for t in ax.get_legend().get_texts()]
    return texts


@pytest.fixture(scope="module")
def ranking(planted_labels):
    return rank_factors(planted_labels, n_bootstrap=10, n_permutations=10, seed=0)


@pytest.mark.slow
def test_figures_have_units(planted_labels, ranking, tmp_path, capsys):
    prim = prim_box(planted_labels, seed=0)
    kmap = knn_map(planted_labels, ranking.top(2), k=21, k_chosen_on=ranking.top(3), grid_points=40, seed=0)
    figs = [plots.plot_kde(ranking), plots.plot_top3(planted_labels, ranking, prim.box),
            plots.plot_knn_map(kmap, prim.box), plots.plot_prim_trajectory(prim)]
    for i, fig in enumerate(figs):
        _axes_have_units(fig)
        path = plots.save(fig, tmp_path / f"f{i}.png")
        assert path.stat().st_size > 10_000
    assert capsys.readouterr() == ("", "")
    title = figs[2].axes[1].get_title()
    assert "k = 21 (one k for every map, chosen by 5-fold CV on" in title and "balanced accuracy" in title
    assert "k-NN map of $e_\\theta$ [rad] against" in figs[2]._suptitle.get_text()


def test_regions_on_a_map_are_drawn_or_named(band_labels, tmp_path):
    box = prim_box(band_labels, seed=0).box
    oblique = oblique_region(band_labels, factors=(TH, DE, "dwell_time_s"), seed=0).region
    kmap = knn_map(band_labels, (TH, DE), k=15, grid_points=40, seed=0)
    fig = plots.plot_knn_map(kmap, [as_region(box, name="prim"), oblique, paper_region()])
    texts = _legend_texts(fig)
    assert any(t.startswith("PRIM box (prim; coverage") for t in texts)
    assert any(t.startswith("oblique region (pca-prim") for t in texts)
    assert any("the paper's box" in t and "also t_d in [0.05, 0.45] s (not drawn)" in t for t in texts)
    assert not any("knn" in t.lower() and "box" in t.lower() for t in texts)  # no unexplained k-NN box
    ax = fig.axes[1]
    assert len(ax.lines) >= 2 + 4  # the band's two lines and the box's sides
    # a pair the band does not restrict: the region is named, not drawn
    other = knn_map(band_labels, ("dwell_time_s", "reaction_time_s"), k=15, grid_points=30, seed=0)
    fig = plots.plot_knn_map(other, [oblique])
    assert any("restricts neither factor of this pair" in t for t in _legend_texts(fig))
    plots.save(fig, tmp_path / "map.png")


def test_no_box_figures(null_labels, tmp_path):
    prim = prim_box(null_labels, seed=0)
    ranking = rank_factors(null_labels, n_bootstrap=10, n_permutations=10, seed=0)
    fig = plots.plot_top3(null_labels, ranking, prim.box)
    assert "no PRIM box found" in fig.axes[0].get_title()
    fig = plots.plot_prim_trajectory(prim)
    assert fig.axes[0].get_title().endswith("no box found")
    plots.save(fig, tmp_path / "t.png")


def test_top3_names_restrictions_it_cannot_draw(planted_labels, ranking):
    box = prim_box(planted_labels, seed=0).box
    fig = plots.plot_top3(planted_labels, ranking, box)
    hidden = set(box.limits) - set(ranking.top(3))
    title = fig.axes[0].get_title()
    assert hidden and "the box also restricts" in title and "(not drawn)" in title


def test_validation_figure_for_several_regions(band_labels, tmp_path):
    import pandas as pd

    oblique = oblique_region(band_labels, factors=(TH, DE, "dwell_time_s"), seed=0).region
    oblique = oblique.with_held_out({"density": 0.97, "ci_low": 0.95, "ci_high": 0.98, "coverage": 0.96})
    box = as_region(prim_box(band_labels, seed=0).box, name="prim").with_held_out({"density": 0.8})
    vals = []
    for i, region in enumerate((box, paper_region(), oblique)):
        x = sample_region(region, None, 150, np.random.default_rng(i))
        runs = x.assign(run_id=np.arange(150), fpi_m=band_fpi_m(x, np.random.default_rng(10 + i)), status="ok")
        vals.append(validate_region(region, runs, fpm_m=5.0))
    fig = plots.plot_validations(vals)
    _axes_have_units(fig)
    ticks = [t.get_text() for t in fig.axes[0].get_xticklabels()]
    assert ticks == ["prim\n(n = 150)", "paper\n(n = 150)", "oblique\n(n = 150)"]
    assert "validation good ratio" in _legend_texts(fig)
    assert plots.save(fig, tmp_path / "fig8.png").stat().st_size > 20_000
    assert isinstance(vals[0].to_frame(), pd.DataFrame)
