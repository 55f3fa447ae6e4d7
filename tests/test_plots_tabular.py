"""Tests of dqn_lessons.plots.tabular: every figure has labelled axes and shows the data."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure

from dqn_lessons.envs import make_frozen_lake
from dqn_lessons.plots.tabular import (
    plot_convergence,
    plot_maximisation_bias,
    plot_policy_comparison,
    plot_q_learning_curve,
    plot_table_growth,
    plot_value_heatmap,
    q_learning_view,
    running_mean,
    table_growth,
    value_iteration_view,
)
from dqn_lessons.tabular import maximisation_bias, optimal_actions, value_iteration


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def assert_labelled(ax):
    assert ax.get_xlabel() and ax.get_ylabel() and ax.get_title()


def heatmap_axes(fig: Figure):
    return [ax for ax in fig.axes if ax.images and ax.get_xlabel() == "column"]


def test_value_heatmap_shows_values_arrows_and_labels():
    env = make_frozen_lake(is_slippery=False)
    result = value_iteration(env.unwrapped.P, 0.9)
    ax = plot_value_heatmap(result.V, result.policy, env.unwrapped.desc)
    assert_labelled(ax)
    np.testing.assert_allclose(ax.images[0].get_array(), result.V.reshape(4, 4))
    texts = [t.get_text() for t in ax.texts]
    assert texts.count("hole") == 4 and texts.count("goal") == 1 and "S" in texts
    (arrows,) = ax.collections
    assert len(arrows.U) == 11  # one arrow per non-terminal cell
    # Actions 0 left, 1 down, 2 right, 3 up become screen directions (y up on the screen).
    for action, (dx, dy) in enumerate([(-1, 0), (0, -1), (1, 0), (0, 1)]):
        ax = plot_value_heatmap(result.V, np.full(16, action), env.unwrapped.desc)
        assert np.all(ax.collections[0].U == dx) and np.all(ax.collections[0].V == dy)


def test_value_heatmap_accepts_strings_and_rejects_bad_shapes():
    ax = plot_value_heatmap(np.arange(4.0), None, ["SF", "HG"])
    assert not ax.collections
    with pytest.raises(ValueError, match="V"):
        plot_value_heatmap(np.zeros(5), None, ["SF", "HG"])
    with pytest.raises(ValueError, match="policy"):
        plot_value_heatmap(np.zeros(4), np.zeros(3, int), ["SF", "HG"])


def test_convergence_plot_is_log_scale_and_skips_zeros():
    ax = plot_convergence(np.array([1.0, 0.1, 0.01, 0.0]), theta=1e-3)
    assert_labelled(ax)
    assert ax.get_yscale() == "log"
    line = ax.lines[0]
    assert np.isnan(line.get_ydata()[-1])
    with pytest.raises(ValueError, match="deltas"):
        plot_convergence(np.array([]))


def test_running_mean_and_learning_curve():
    returns = np.array([0.0, 0.0, 1.0, 1.0, 1.0])
    np.testing.assert_allclose(running_mean(returns, 2), [0.0, 0.0, 0.5, 1.0, 1.0])
    np.testing.assert_allclose(running_mean(returns, 100), np.cumsum(returns) / np.arange(1, 6))
    with pytest.raises(ValueError, match="window"):
        running_mean(returns, 0)
    ax = plot_q_learning_curve(returns, window=2, reference=0.7)
    assert_labelled(ax)
    np.testing.assert_allclose(ax.lines[0].get_ydata(), running_mean(returns, 2))


def test_policy_comparison_shares_colour_scale():
    desc = make_frozen_lake().unwrapped.desc
    fig = plot_policy_comparison(np.zeros(16), np.zeros(16, int), np.ones(16), None, desc)
    axes = heatmap_axes(fig)
    assert len(axes) == 2
    assert axes[0].images[0].get_clim() == axes[1].images[0].get_clim() == (0.0, 1.0)
    for ax in axes:
        assert_labelled(ax)


@pytest.mark.parametrize("slippery", [True, False])
def test_value_iteration_view(slippery):
    fig = value_iteration_view(0.9, slippery)
    assert isinstance(fig, Figure)
    labelled = [ax for ax in fig.axes if ax.get_title()]
    assert len(labelled) == 2
    for ax in labelled:
        assert_labelled(ax)
    assert str(slippery) in labelled[0].get_title()


def test_q_learning_view():
    fig = q_learning_view(alpha=0.5, gamma=0.9, epsilon=0.2, episodes=200, seed=0, slippery=False)
    assert isinstance(fig, Figure)
    labelled = [ax for ax in fig.axes if ax.get_title()]
    assert len(labelled) == 3
    for ax in labelled:
        assert_labelled(ax)
    assert "%" in fig.get_suptitle()
    with pytest.raises(ValueError, match="alpha"):
        q_learning_view(alpha=0.0)


def test_table_growth_plot():
    bins, visited, cells = table_growth([1, 2, 4], steps=300, seed=0)
    assert cells.tolist() == [1, 16, 256]
    assert visited[0] == 1 and np.all(visited <= np.minimum(cells, 300))
    ax = plot_table_growth(bins, visited, cells, steps=300)
    assert_labelled(ax)
    assert ax.get_yscale() == "log"


def test_value_heatmap_draws_ties_as_ties():
    env = make_frozen_lake(is_slippery=False)
    desc = env.unwrapped.desc
    # At γ = 0 only the cell left of the goal (14: move right) has a non-zero action value:
    # every other non-terminal cell is an all-way tie and gets a dot, not a "left" arrow.
    result = value_iteration(env.unwrapped.P, 0.0)
    mask = optimal_actions(result.Q)
    ax = plot_value_heatmap(result.V, mask, desc)
    arrows, dots = ax.collections
    assert len(arrows.U) == 1 and (arrows.U[0], arrows.V[0]) == (1.0, 0.0)
    assert len(dots.get_offsets()) == 10
    # Two tied actions draw two arrows from the centre of the cell.
    mask = np.zeros((16, 4), bool)
    mask[:, 0] = True
    mask[0, 2] = True
    ax = plot_value_heatmap(np.zeros(16), mask, desc)
    arrows, dots = ax.collections
    assert len(arrows.U) == 12 and len(dots.get_offsets()) == 0
    # γ = 0.9: value iteration's ties (e.g. the start: down or right) show as two arrows.
    result = value_iteration(env.unwrapped.P, 0.9)
    ax = plot_value_heatmap(result.V, optimal_actions(result.Q), desc)
    arrows = ax.collections[0]
    assert len(arrows.U) == optimal_actions(result.Q)[[0, 1, 2, 3, 4, 6, 8, 9, 10, 13, 14]].sum()
    assert len(arrows.U) > 11
    with pytest.raises(ValueError, match="mask"):
        plot_value_heatmap(np.zeros(16), np.zeros((16, 4), bool), desc)
    with pytest.raises(ValueError, match="policy"):
        plot_value_heatmap(np.zeros(16), np.zeros((16, 4)), desc)


def test_value_iteration_view_draws_no_left_arrows_at_gamma_zero():
    fig = value_iteration_view(0.0, slippery=False)
    heat = heatmap_axes(fig)[0]
    arrows, dots = heat.collections
    assert np.all(arrows.U != -1.0)  # no lowest-index "left" for tied cells
    assert len(dots.get_offsets()) == 10


def test_maximisation_bias_plot():
    results = {
        "Q-learning": maximisation_bias("q_learning", episodes=10, runs=20, seed=0),
        "double Q-learning": maximisation_bias("double_q_learning", episodes=10, runs=20, seed=0),
    }
    fig = plot_maximisation_bias(results, epsilon=0.1, true_left_value=-0.1)
    left_ax, value_ax = fig.axes
    for ax in (left_ax, value_ax):
        assert_labelled(ax)
    np.testing.assert_allclose(left_ax.lines[0].get_ydata(), 100 * results["Q-learning"].left)
    assert left_ax.lines[-1].get_ydata()[0] == pytest.approx(5.0)
    with pytest.raises(ValueError, match="results"):
        plot_maximisation_bias({}, 0.1, -0.1)
