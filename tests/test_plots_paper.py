"""Tests of dqn_lessons.plots.paper: every figure is a labelled Figure naming its seed count."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure

from dqn_lessons.plots.paper import (
    PAPER_REPORTED,
    plot_average_scores,
    plot_differences,
    plot_fig6,
    plot_modE_quant,
    plot_overview,
    plot_overviews,
    plot_running_average,
    running_average_band,
)
from dqn_lessons.plots.training import running_mean
from dqn_lessons.stats import summarise

SEEDS, EPISODES = 4, 300
LEVELS = {"cl1": 240.0, "modE": 220.0, "quant": 250.0, "rec8": 265.0, "norm8": 290.0}


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def run_scored() -> dict[str, list[np.ndarray]]:
    """5 configs × 4 seeds × 300 scored episodes (norm8's last seed shorter: a step cap)."""
    rng = np.random.default_rng(0)
    runs = {}
    for name, level in LEVELS.items():
        runs[name] = []
        for seed in range(SEEDS):
            length = EPISODES - 50 if (name == "norm8" and seed == SEEDS - 1) else EPISODES
            scores = rng.normal(rng.normal(level, 15.0), 80.0, length)
            runs[name].append(np.clip(scores, 9, 4000).astype(np.int64))
    return runs


@pytest.fixture(scope="module")
def run_scores(run_scored) -> dict[str, list[float]]:
    return {name: [float(run.mean()) for run in runs] for name, runs in run_scored.items()}


@pytest.fixture(scope="module")
def rows(run_scores):
    return summarise(run_scores, baseline="cl1", n_resamples=500)


def titles(fig: Figure) -> str:
    return "\n".join([ax.get_title() for ax in fig.axes] + [fig.get_suptitle()])


def assert_labelled(fig: Figure, seeds: str):
    assert isinstance(fig, Figure)
    for ax in fig.axes:
        assert ax.get_xlabel(), "an x axis has no label"
    assert fig.axes[0].get_ylabel(), "the y axis has no label"
    assert seeds in titles(fig), f"{seeds!r} not in the titles {titles(fig)!r}"


def test_plot_average_scores_from_rows_and_from_scores(rows, run_scores):
    fig = plot_average_scores(rows, paper_values=PAPER_REPORTED["fig5"])
    assert_labelled(fig, "4 seeds")
    ax = fig.axes[0]
    assert [t.get_text().split("\n")[0] for t in ax.get_xticklabels()] == list(LEVELS)
    heights = [patch.get_height() for patch in ax.patches]
    assert heights == pytest.approx([np.mean(run_scores[name]) for name in LEVELS])
    dots = sum(len(c.get_offsets()) for c in ax.collections if len(c.get_offsets()) == SEEDS)
    assert dots == SEEDS * len(LEVELS)  # one dot per run
    legend = [text.get_text() for text in ax.get_legend().get_texts()]
    assert any("paper" in text for text in legend)

    ordered = plot_average_scores(run_scores, order=["norm8", "cl1"], n_resamples=200)
    labels = [t.get_text().split("\n")[0] for t in ordered.axes[0].get_xticklabels()]
    assert labels == ["norm8", "cl1"]


def test_plot_average_scores_draws_on_a_given_axes_and_handles_one_run():
    fig, ax = plt.subplots()
    assert plot_average_scores({"cl1": [250.0], "norm8": [260.0, 270.0]}, ax=ax) is fig
    assert "1–2 seeds" in ax.get_title()


def test_plot_modE_quant(run_scores):
    fig = plot_modE_quant(run_scores, paper_values=PAPER_REPORTED["fig9"], n_resamples=200)
    assert_labelled(fig, "4 seeds")
    labels = [t.get_text().split("\n")[0] for t in fig.axes[0].get_xticklabels()]
    assert labels == ["cl1", "modE", "quant"]
    assert "Fig. 9" in fig.axes[0].get_title()


def test_running_average_band_means_over_seeds_and_truncates():
    runs = [np.array([1.0, 3.0, 5.0, 7.0]), np.array([3.0, 5.0, 7.0])]
    mean, low, high = running_average_band(runs, window=2)
    expected = (running_mean(runs[0], 2)[:3] + running_mean(runs[1], 2)) / 2
    assert mean == pytest.approx(expected)
    assert (low <= mean).all() and (mean <= high).all() and (high > low).all()
    cumulative, _, _ = running_average_band(runs[:1], window=None)
    assert cumulative == pytest.approx([1.0, 2.0, 3.0, 4.0])
    one, one_low, one_high = running_average_band(runs[:1], window=2)
    assert (one_low == one).all() and (one_high == one).all()


def test_plot_running_average(run_scored):
    fig = plot_running_average(run_scored, window=50)
    assert_labelled(fig, "4 seeds")
    ax = fig.axes[0]
    assert len(ax.get_lines()) == len(LEVELS)
    for line in ax.get_lines():
        assert np.isfinite(line.get_ydata()).all()
    norm8 = [line for line in ax.get_lines() if line.get_label().startswith("norm8")][0]
    assert len(norm8.get_xdata()) == EPISODES - 50  # cut to the shortest run
    assert "cut to the shortest" in ax.get_title()
    cumulative = plot_running_average(run_scored, window=None, order=["cl1"])
    assert "so far" in cumulative.axes[0].get_ylabel()
    # Each curve is labelled for what it is: the paper's Fig. 6 is the cumulative average.
    assert "cumulative average" in cumulative.axes[0].get_title()
    assert "not the paper's Fig. 6" in ax.get_title()


def test_plot_fig6_draws_the_papers_cumulative_average_beside_a_trailing_mean(run_scored):
    fig = plot_fig6(run_scored, window=50, order=["cl1", "norm8"])
    left, right = fig.axes
    assert "cumulative average" in left.get_title() and "Fig. 6" in left.get_title()
    assert "trailing mean of the last 50" in right.get_title()
    assert "so far" in left.get_ylabel() and "last 50" in right.get_ylabel()
    assert "4 seeds" in fig._suptitle.get_text()
    # Left: the mean over seeds of total / (e + 1), whose last point is the mean run score.
    cl1 = [line for line in left.get_lines() if line.get_label().startswith("cl1")][0]
    runs = run_scored["cl1"]
    length = min(run.size for run in runs)
    expected = np.mean([np.cumsum(r)[:length] / np.arange(1, length + 1) for r in runs], axis=0)
    assert cl1.get_ydata() == pytest.approx(expected)
    right_cl1 = [line for line in right.get_lines() if line.get_label().startswith("cl1")][0]
    expected_trailing, _, _ = running_average_band(runs, window=50)
    assert right_cl1.get_ydata() == pytest.approx(expected_trailing)
    with pytest.raises(ValueError, match="window"):
        plot_fig6(run_scored, window=None)


def test_plot_overview_and_overviews(run_scored):
    run = run_scored["cl1"][0]
    fig = plot_overview(run, window=100, label="cl1, seed 0")
    assert_labelled(fig, "1 seed")
    assert "cl1, seed 0" in fig.axes[0].get_title()
    both = plot_overviews(run, run_scored["norm8"][0])
    assert len(both.axes) == 2
    assert_labelled(both, "1 seed")
    assert "cl1" in titles(both) and "norm8" in titles(both)


def test_plot_differences(rows, run_scores):
    fig = plot_differences(rows)
    assert_labelled(fig, "4 seeds")
    left, right = fig.axes
    variants = [t.get_text() for t in left.get_yticklabels()]
    assert variants == [name for name in LEVELS if name != "cl1"]
    assert "cl1" in left.get_xlabel() and "improvement" in right.get_xlabel()
    again = plot_differences(run_scores, baseline="cl1", n_resamples=200)
    assert len(again.axes) == 2


@pytest.mark.parametrize(
    ("call", "parameter"),
    [
        (lambda: plot_average_scores({}), "data"),
        (lambda: plot_average_scores("cl1"), "data"),
        (lambda: plot_average_scores({"cl1": [1.0, 2.0]}, order=["norm8"]), "order"),
        (lambda: plot_modE_quant({"cl1": [1.0, 2.0]}), "data"),
        (lambda: plot_running_average({}), "run_scored"),
        (lambda: plot_running_average({"cl1": []}), "run_scored"),
        (lambda: plot_running_average({"cl1": [np.array([])]}), "run_scored"),
        (lambda: plot_running_average({"cl1": [np.array([1.0, np.nan])]}), "run_scored"),
        (lambda: plot_running_average({"cl1": [np.ones(3)]}, window=0), "window"),
        (lambda: running_average_band(np.ones(5)), "runs"),
        (lambda: running_average_band([np.ones(3)], confidence=1.5), "confidence"),
        (lambda: plot_overview(np.array([])), "scored"),
        (lambda: plot_overview(np.ones(3), window=None), "window"),
        (lambda: plot_overviews(np.ones(3), np.ones(3), labels=("cl1",)), "labels"),
        (lambda: plot_differences({"cl1": [1.0, 2.0]}, baseline="dqn"), "baseline"),
        (lambda: plot_differences({"cl1": [1.0, 2.0]}), "variant"),
    ],
)
def test_bad_input_raises_value_error_naming_the_parameter(call, parameter):
    with pytest.raises(ValueError, match=parameter):
        call()
